// The multi-level hierarchy (Sec. 3.6.2, Fig. 3.5): refinement steps checked against planar
// geometry (a 1:4 split at the midpoints quarters a triangle, a fan keeps the cell's area), and
// the minimisation over two levels on a planar similarity with differently tessellated sides,
// where the optimum is known on every level (F_h = 0 at the map's image of the fixed side).
#include <cmath>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "correspond/cell_complex.h"
#include "match/cell_areas.h"
#include "match/embedded_complex.h"
#include "match/match_test_support.h"
#include "match/multilevel.h"
#include "support/sanitized.h"

namespace ssm::match {
namespace {

using geodesic::SurfacePoint;
using Side = test::MatchFixtureSide;

std::vector<SurfacePoint> corners(uint32_t nx, uint32_t ny) {
  return {SurfacePoint::vertex(0), SurfacePoint::vertex(nx),
          SurfacePoint::vertex(ny * (nx + 1) + nx), SurfacePoint::vertex(ny * (nx + 1))};
}

// Refines both sides of (a, b) once and embeds the result on a's mesh.
struct Refined {
  RefinedComplex r;
  EmbeddedComplex emb;
  CellAreas areas;
};
void refine_and_embed(const Side& a, const Side& b, Side& host, int which, Refined* out) {
  Diagnostics diag;
  ASSERT_EQ(refine_complex(a.emb, a.areas, b.emb, b.areas, &out->r, diag), Status::kOk)
      << diag.message();
  ASSERT_EQ(
      embed_complex(host.geo, out->r.complex, out->r.points[which], host.paths, &out->emb, diag),
      Status::kOk)
      << diag.message();
  ASSERT_EQ(compute_cell_areas(out->emb, &out->areas, diag), Status::kOk) << diag.message();
}

TEST(MatchMultilevel, OneToFourRefinementQuartersPlanarTriangles) {
  const correspond::CellComplex k = test::fan_complex(true);
  const uint32_t n = 8;  // boundary midpoints on mesh vertices for two 1:4 steps
  const TriangleMesh plane = test::plane_grid(1.0, 1.0, n, n);
  std::vector<SurfacePoint> pts = corners(n, n);
  pts.push_back(test::plane_point(plane, 0.37, 0.61));
  Side m(plane, k, pts), mt(plane, k, pts);
  Refined r1;
  refine_and_embed(m, mt, m, 0, &r1);
  EXPECT_FALSE(r1.r.fanned);
  EXPECT_EQ(r1.r.complex.vertices.size(), 5u + 8u);
  EXPECT_EQ(r1.r.complex.edges.size(), 2u * 8u + 3u * 4u);
  ASSERT_EQ(r1.r.complex.cells.size(), 16u);
  for (size_t c = 0; c < 16; ++c) {
    // Children 4c .. 4c + 3 of parent c: straight midpoints quarter a planar triangle.
    EXPECT_NEAR(r1.areas.cell_area[c], m.areas.cell_area[c / 4] / 4, 1e-12) << c;
  }
  // The midpoint of P's spoke to A, from the curve, is the straight midpoint.
  const Eigen::Vector3d expected = 0.5 * (m.position(4) + m.position(0));
  bool found = false;
  for (size_t v = 5; v < r1.r.complex.vertices.size(); ++v) {
    if (r1.r.complex.vertices[v] != "mid(PA)") continue;
    found = true;
    EXPECT_LT((geodesic::point_position(m.geo, r1.r.points[0][v]) - expected).norm(), 1e-7);
  }
  EXPECT_TRUE(found);
  // A second step: 64 cells, each a sixteenth of its level-1 ancestor.
  Side m2(plane, r1.r.complex, r1.r.points[0]), mt2(plane, r1.r.complex, r1.r.points[1]);
  Refined r2;
  refine_and_embed(m2, mt2, m2, 0, &r2);
  ASSERT_EQ(r2.r.complex.cells.size(), 64u);
  double sum = 0.0;
  for (size_t c = 0; c < 64; ++c) {
    EXPECT_NEAR(r2.areas.cell_area[c], m.areas.cell_area[c / 16] / 16, 1e-12) << c;
    sum += r2.areas.cell_area[c];
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
}

TEST(MatchMultilevel, PolygonalCellsGetACentreJoinedToTheirCorners) {
  const correspond::CellComplex k = test::ladder_complex();
  const uint32_t nx = 12, ny = 6;
  const TriangleMesh plane = test::plane_grid(2.0, 1.0, nx, ny);
  std::vector<SurfacePoint> pts = corners(nx, ny);
  pts.push_back(test::plane_point(plane, 0.61, 0.43));
  pts.push_back(test::plane_point(plane, 1.37, 0.58));
  Side m(plane, k, pts), mt(plane, k, pts);
  Refined r;
  refine_and_embed(m, mt, m, 0, &r);
  EXPECT_TRUE(r.r.fanned);
  // APD and BCQ stay; ABQP and DPQC become four triangles round a centre each.
  EXPECT_EQ(r.r.complex.vertices.size(), 6u + 2u);
  EXPECT_EQ(r.r.complex.edges.size(), 9u + 8u);
  ASSERT_EQ(r.r.complex.cells.size(), 2u + 8u);
  for (const auto& cell : r.r.complex.cells) EXPECT_EQ(cell.edges.size(), 3u) << cell.name;
  // The children of a quad tile it: their areas sum to the parent's.
  auto child_sum = [&](const std::string& parent) {
    double s = 0.0;
    for (size_t c = 0; c < r.r.complex.cells.size(); ++c) {
      if (r.r.complex.cells[c].name.rfind(parent + ".", 0) == 0) s += r.areas.cell_area[c];
    }
    return s;
  };
  EXPECT_NEAR(child_sum("ABQP"), m.areas.cell_area[1], 1e-12);
  EXPECT_NEAR(child_sum("DPQC"), m.areas.cell_area[3], 1e-12);
  // The centre lies inside its cell, at a face centre well away from the cell's curves.
  const Eigen::Vector3d centre = geodesic::point_position(m.geo, r.r.points[0][6]);
  EXPECT_GT(centre.y(), 0.0);
  EXPECT_LT(centre.y(), 0.61);
  // Refined once more: every cell a triangle now, so 1:4 (boundary midpoints on mesh vertices).
  Side m2(plane, r.r.complex, r.r.points[0]), mt2(plane, r.r.complex, r.r.points[1]);
  Refined r2;
  refine_and_embed(m2, mt2, m2, 0, &r2);
  EXPECT_FALSE(r2.r.fanned);
  EXPECT_EQ(r2.r.complex.cells.size(), 40u);
  double sum = 0.0;
  for (double a : r2.areas.cell_area) sum += a;
  EXPECT_NEAR(sum, 2.0, 1e-12);
}

TEST(MatchMultilevel, RejectsABoundaryEdgeWithoutAMeshVertexForItsMidpoint) {
  const correspond::CellComplex k = test::fan_complex(true);
  const TriangleMesh plane = test::plane_grid(1.0, 1.0, 1, 1);  // corners only
  std::vector<SurfacePoint> pts = corners(1, 1);
  pts.push_back(test::plane_point(plane, 0.4, 0.55));
  Side m(plane, k, pts), mt(plane, k, pts);
  RefinedComplex r;
  Diagnostics diag;
  EXPECT_EQ(refine_complex(m.emb, m.areas, mt.emb, mt.areas, &r, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("boundary edge 'AB'"), std::string::npos)
      << diag.message();
}

// M fixed on every level, M~ its image under a similarity on another tessellation: level 1
// finds P~, Q~; level 2 adds the cell centres, placed on each side by its own mesh (so not at
// the map's image), and the minimiser moves M~'s to the images.
TEST(MatchMultilevel, TwoLevelsFindTheKnownPlanarMapOnEachLevel) {
  const correspond::CellComplex k = test::ladder_complex();
  const uint32_t nx = test::kSanitized ? 8 : 12, nxt = test::kSanitized ? 6 : 10;
  const TriangleMesh plane = test::plane_grid(2.0, 1.0, nx, nx / 2);
  const TriangleMesh other = test::plane_grid(2.0, 1.0, nxt, nxt / 2);
  const Eigen::Matrix3d similarity =
      0.8 * Eigen::AngleAxisd(-1.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d shift(0.3, 1.0, -0.5);
  const TriangleMesh image = test::transformed(other, similarity, shift);
  std::vector<SurfacePoint> start[2] = {corners(nx, nx / 2), corners(nxt, nxt / 2)};
  start[0].push_back(test::plane_point(plane, 0.61, 0.43));
  start[0].push_back(test::plane_point(plane, 1.37, 0.58));
  start[1].push_back(test::plane_point(other, 0.45, 0.62));
  start[1].push_back(test::plane_point(other, 1.55, 0.35));
  geodesic::GeodesicMesh geo[2];
  geodesic::ShortestPath paths[2];
  Diagnostics diag;
  ASSERT_EQ(geo[0].build(plane.view(), diag), Status::kOk);
  ASSERT_EQ(geo[1].build(image.view(), diag), Status::kOk);
  MultilevelResult result;
  for (int s = 0; s < 2; ++s) {
    ASSERT_EQ(paths[s].create(geo[s], diag), Status::kOk);
    result.sides[s].mesh = &geo[s];
    result.sides[s].paths = &paths[s];
  }
  MultilevelOptions options;
  options.levels = 2;
  options.fixed_side = 0;
  options.minimise.h_min = 1e-8;
  options.progress = stdout;  // one line per level
  const std::vector<uint8_t> no_flags[2];
  ASSERT_EQ(minimise_multilevel(k, start, no_flags, options, &result, diag), Status::kOk)
      << diag.message();
  ASSERT_EQ(result.levels.size(), 2u);
  ASSERT_EQ(result.complexes.size(), 2u);
  EXPECT_EQ(result.levels[1].vertices, 8u);
  EXPECT_EQ(result.levels[1].cells, 10u);
  for (const LevelReport& level : result.levels) {
    EXPECT_GT(level.prolonged, 1e-4);  // each level starts away from its optimum
    EXPECT_LT(level.minimise.final, 1e-12);
    EXPECT_TRUE(level.minimise.converged);
  }
  const MultilevelSide &m = result.sides[0], &mt = result.sides[1];
  for (uint32_t v = 4; v < 8; ++v) {
    const Eigen::Vector3d p = geodesic::point_position(geo[0], m.embedded.points[v]);
    const Eigen::Vector3d q = geodesic::point_position(geo[1], mt.embedded.points[v]);
    EXPECT_LT((q - (similarity * p + shift)).norm(), 1e-5) << result.complexes[1]->vertices[v];
  }
}

}  // namespace
}  // namespace ssm::match
