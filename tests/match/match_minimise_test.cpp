// Minimisation of F_h (Alg. 3.1 as a Gauss-Seidel smoother): planar cases with a known map,
// where the optimum is F_h = 0 at the map's image of the fixed side's points.
#include <cmath>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "geodesic/geodesic_mesh.h"
#include "geodesic/shortest_path.h"
#include "match/cell_areas.h"
#include "match/embedded_complex.h"
#include "match/match_test_support.h"
#include "match/minimise.h"
#include "match/stretching.h"
#include "support/sanitized.h"

namespace ssm::match {
namespace {

using geodesic::SurfacePoint;

using Side = test::MatchFixtureSide;
using test::transformed;

std::vector<SurfacePoint> corners(uint32_t nx, uint32_t ny) {
  return {SurfacePoint::vertex(0), SurfacePoint::vertex(nx),
          SurfacePoint::vertex(ny * (nx + 1) + nx), SurfacePoint::vertex(ny * (nx + 1))};
}

struct MapCase {
  Eigen::Matrix3d linear;
  StretchingWeights weights;
};

// M: the fan on the unit square with P fixed; M~: its image under a known map with P~ started
// elsewhere. The minimiser must bring P~ to the image of P.
TEST(MatchMinimise, FindsTheKnownPlanarMapOfOneVertex) {
  Eigen::Matrix3d similarity =
      1.7 * Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Matrix3d affine;
  affine << 1.6, 0.3, 0, 0, 0.9, 0, 0, 0, 1;
  // A similarity keeps length and area ratios (lambda_L = lambda_A = 1); a general affine map
  // keeps only area ratios (lambda_L = 0).
  const MapCase cases[2] = {{similarity, {1.0, 1.0}}, {affine, {0.0, 1.0}}};
  const correspond::CellComplex k = test::fan_complex(true);
  const uint32_t n = 8;
  const TriangleMesh plane = test::plane_grid(1.0, 1.0, n, n);
  for (const MapCase& c : cases) {
    std::vector<SurfacePoint> pts = corners(n, n), start = corners(n, n);
    pts.push_back(test::plane_point(plane, 0.37, 0.61));
    start.push_back(test::plane_point(plane, 0.66, 0.28));
    const Eigen::Vector3d shift(0.4, -2.0, 1.0);
    Side m(plane, k, pts), mt(transformed(plane, c.linear, shift), k, start);
    m.surface.fixed.assign(5, 1);
    MinimiseOptions options;
    options.weights = c.weights;
    MinimiseReport report;
    Diagnostics diag;
    ASSERT_EQ(minimise_stretching(m.surface, mt.surface, options, &report, diag), Status::kOk)
        << diag.message();
    EXPECT_GT(report.initial, 1e-2);
    EXPECT_LT(report.final, 1e-12);
    EXPECT_TRUE(report.converged);
    const Eigen::Vector3d expected = c.linear * m.position(4) + shift;
    // The map error: ~0 (float vertex positions of the meshes: ~1e-7).
    EXPECT_LT((mt.position(4) - expected).norm(), 1e-5) << report.sweeps << " sweeps";
    EXPECT_GT(report.moves, 0u);
  }
}

// Two free vertices on M~ (the ladder complex) under a similarity.
// P~ starts on a mesh vertex (as a landmark does): the minimiser leaves the vertex along the
// steepest descent over its cone of directions and finds the map.
TEST(MatchMinimise, MovesAVertexStartedOnAMeshVertex) {
  const Eigen::Matrix3d similarity =
      1.7 * Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const correspond::CellComplex k = test::fan_complex(true);
  const uint32_t n = 8;
  const TriangleMesh plane = test::plane_grid(1.0, 1.0, n, n);
  std::vector<SurfacePoint> pts = corners(n, n), start = corners(n, n);
  pts.push_back(test::plane_point(plane, 0.37, 0.61));
  start.push_back(SurfacePoint::vertex(2 * (n + 1) + 5));  // the mesh vertex (0.625, 0.25)
  const Eigen::Vector3d shift(0.4, -2.0, 1.0);
  Side m(plane, k, pts), mt(transformed(plane, similarity, shift), k, start);
  m.surface.fixed.assign(5, 1);
  MinimiseOptions options;
  MinimiseReport report;
  Diagnostics diag;
  ASSERT_EQ(minimise_stretching(m.surface, mt.surface, options, &report, diag), Status::kOk)
      << diag.message();
  EXPECT_GT(report.initial, 1e-2);
  EXPECT_LT(report.final, 1e-12);
  EXPECT_GT(report.moves, 0u);
  EXPECT_LT((mt.position(4) - (similarity * m.position(4) + shift)).norm(), 1e-5);
}

TEST(MatchMinimise, FindsTheKnownPlanarMapOfTwoVertices) {
  const correspond::CellComplex k = test::ladder_complex();
  // Under the sanitizers a coarser grid (each F_h evaluation cuts the whole mesh).
  const uint32_t nx = test::kSanitized ? 6 : 12, ny = nx / 2;
  const TriangleMesh plane = test::plane_grid(2.0, 1.0, nx, ny);
  const Eigen::Matrix3d similarity =
      0.8 * Eigen::AngleAxisd(-1.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<SurfacePoint> pts = corners(nx, ny), start = corners(nx, ny);
  pts.push_back(test::plane_point(plane, 0.61, 0.43));
  pts.push_back(test::plane_point(plane, 1.37, 0.58));
  start.push_back(test::plane_point(plane, 0.45, 0.62));
  start.push_back(test::plane_point(plane, 1.55, 0.35));
  Side m(plane, k, pts), mt(transformed(plane, similarity, Eigen::Vector3d::Zero()), k, start);
  m.surface.fixed.assign(6, 1);
  MinimiseOptions options;
  options.h_min = 1e-8;  // the line search's resolution; the map error is checked at 1e-5
  MinimiseReport report;
  Diagnostics diag;
  ASSERT_EQ(minimise_stretching(m.surface, mt.surface, options, &report, diag), Status::kOk)
      << diag.message();
  EXPECT_GT(report.initial, 1e-2);
  EXPECT_LT(report.final, 1e-12);
  for (uint32_t v : {4u, 5u}) {
    EXPECT_LT((mt.position(v) - similarity * m.position(v)).norm(), 1e-5) << v;
  }
}

// Boundary sliding: the unit square cut in two by a geodesic from E on the bottom side to F on
// the top (boundary edges AE, EB, BC, CF, FD, DA). M~ is the image of a differently tessellated
// square (side 2, 20 x 20 squares) under a similarity, its E~ and F~ started at other boundary
// vertices. F_h = 0 only at the map's image (all length ratios equal: E~, F~ at the midpoints);
// it is a boundary mesh vertex of M~, so sliding must reach it exactly. Without sliding nothing
// moves.
TEST(MatchMinimise, BoundaryVerticesSlideToTheKnownPlanarMap) {
  correspond::CellComplex k;
  k.vertices = {"A", "B", "C", "D", "E", "F"};
  test::add_edge(&k, "AE", 0, 4, true);  // 1
  test::add_edge(&k, "EB", 4, 1, true);  // 2
  test::add_edge(&k, "BC", 1, 2, true);  // 3
  test::add_edge(&k, "CF", 2, 5, true);  // 4
  test::add_edge(&k, "FD", 5, 3, true);  // 5
  test::add_edge(&k, "DA", 3, 0, true);  // 6
  test::add_edge(&k, "EF", 4, 5);        // 7
  k.cells = {{"AEFD", {1, 7, 5, 6}}, {"EBCF", {2, 3, 4, -7}}};
  const uint32_t n = 10, nt = 20;
  const TriangleMesh plane = test::plane_grid(1.0, 1.0, n, n);
  const Eigen::Matrix3d similarity =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d shift(0.3, -1.0, 0.5);
  const TriangleMesh square = transformed(test::plane_grid(2.0, 2.0, nt, nt), similarity, shift);
  std::vector<SurfacePoint> pts = corners(n, n), start = corners(nt, nt);
  pts.push_back(SurfacePoint::vertex(5));                    // E (0.5, 0)
  pts.push_back(SurfacePoint::vertex(n * (n + 1) + 5));      // F (0.5, 1)
  start.push_back(SurfacePoint::vertex(16));                 // E~ at (1.6, 0) of the side 2
  start.push_back(SurfacePoint::vertex(nt * (nt + 1) + 6));  // F~ at (0.6, 2)
  for (const bool slide : {false, true}) {
    Side m(plane, k, pts), mt(square, k, start);
    m.surface.fixed.assign(6, 1);
    mt.surface.fixed = {1, 1, 1, 1, 0, 0};
    MinimiseOptions options;
    options.slide_boundary = slide;
    MinimiseReport report;
    Diagnostics diag;
    ASSERT_EQ(minimise_stretching(m.surface, mt.surface, options, &report, diag), Status::kOk)
        << diag.message();
    EXPECT_GT(report.initial, 1e-2);
    if (!slide) {
      EXPECT_EQ(report.moves, 0u);
      EXPECT_EQ(report.final, report.initial);
      continue;
    }
    EXPECT_LT(report.final, 1e-12) << report.sweeps << " sweeps";
    EXPECT_TRUE(report.converged);
    const SurfacePoint e = geodesic::canonical_point(mt.geo, mt.emb.points[4]);
    const SurfacePoint f = geodesic::canonical_point(mt.geo, mt.emb.points[5]);
    EXPECT_EQ(e.kind, geodesic::PointKind::kVertex);
    EXPECT_EQ(e.index, 10u);  // (1, 0)
    EXPECT_EQ(f.kind, geodesic::PointKind::kVertex);
    EXPECT_EQ(f.index, nt * (nt + 1) + 10);  // (1, 2)
    for (uint32_t v : {4u, 5u}) {
      EXPECT_LT((mt.position(v) - (2.0 * similarity * m.position(v) + shift)).norm(), 1e-5) << v;
    }
    // The boundary curves follow: E~'s two boundary edges end at it and have the arc lengths.
    EXPECT_NEAR(mt.emb.edges[0].length, 1.0, 1e-6);
    EXPECT_NEAR(mt.emb.edges[1].length, 1.0, 1e-6);
    double sum = 0.0;
    for (double a : mt.areas.cell_area) sum += a;
    EXPECT_NEAR(mt.areas.cell_area[0], 2.0, 1e-6);
    EXPECT_NEAR(sum, 4.0, 1e-6);
  }
}

}  // namespace
}  // namespace ssm::match
