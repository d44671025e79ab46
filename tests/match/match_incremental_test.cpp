// Incremental cell areas (update_cell_areas): after random moves of the complex vertices of the
// shipped suture complex on a generated infant cap, re-cutting only the moved vertex's star
// gives exactly what cutting the whole mesh gives (areas to round-off, same validity verdict).
#include <algorithm>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "correspond/cell_complex.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/shortest_path.h"
#include "match/cell_areas.h"
#include "match/embedded_complex.h"
#include "population/population.h"
#include "support/sanitized.h"

namespace ssm::match {
namespace {

using geodesic::SurfacePoint;

// The faces sorted polygon lists compare equal up to the order inside one face.
void expect_same(const CellAreas& a, const CellAreas& b) {
  ASSERT_EQ(a.cell_area.size(), b.cell_area.size());
  for (size_t c = 0; c < a.cell_area.size(); ++c) {
    EXPECT_NEAR(a.cell_area[c], b.cell_area[c], 1e-13 * b.mesh_area) << "cell " << c;
  }
  EXPECT_EQ(a.euler, b.euler);
  EXPECT_EQ(a.face_cell, b.face_cell);
  EXPECT_EQ(a.split_faces, b.split_faces);
  ASSERT_EQ(a.polygons.size(), b.polygons.size());
  auto sorted = [](std::vector<CellPolygon> p) {
    std::sort(p.begin(), p.end(), [](const CellPolygon& x, const CellPolygon& y) {
      if (x.face != y.face) return x.face < y.face;
      if (x.cell != y.cell) return x.cell < y.cell;
      return x.area < y.area;
    });
    return p;
  };
  const std::vector<CellPolygon> pa = sorted(a.polygons), pb = sorted(b.polygons);
  for (size_t i = 0; i < pa.size(); ++i) {
    ASSERT_EQ(pa[i].face, pb[i].face) << i;
    EXPECT_EQ(pa[i].cell, pb[i].cell) << i;
    EXPECT_EQ(pa[i].corners, pb[i].corners) << i;
    EXPECT_NEAR(pa[i].area, pb[i].area, 1e-15 * b.mesh_area) << i;
  }
}

TEST(MatchIncremental, StarUpdatesEqualAFullRecomputationAfterRandomMoves) {
  correspond::CellComplex k;
  Diagnostics diag;
  ASSERT_EQ(correspond::read_complex_json(
                (std::string(SSM_SOURCE_DIR) + "/data/complexes/infant-neurocranium-sutures.json")
                    .c_str(),
                &k, diag),
            Status::kOk)
      << diag.message();
  cranio::PopulationOptions options;
  options.min_frequency = 16;
  options.max_frequency = 22;
  cranio::InstanceParameters params;
  ASSERT_EQ(cranio::sample_instance_parameters(options, 1, &params, diag), Status::kOk);
  cranio::Instance inst;
  ASSERT_EQ(cranio::generate_instance(options, params, &inst, diag), Status::kOk);
  std::vector<SurfacePoint> points;
  for (const std::string& name : k.vertices) {
    const cranio::Landmark* found = nullptr;
    for (const auto& l : inst.landmarks) {
      if (l.name == name) found = &l;
    }
    ASSERT_TRUE(found != nullptr && found->vertex >= 0) << name;
    points.push_back(SurfacePoint::vertex(static_cast<uint32_t>(found->vertex)));
  }
  geodesic::GeodesicMesh geo;
  ASSERT_EQ(geo.build(inst.mesh.view(), diag), Status::kOk);
  geodesic::ShortestPath paths;
  ASSERT_EQ(paths.create(geo, diag), Status::kOk);
  EmbeddedComplex emb;
  ASSERT_EQ(embed_complex(geo, k, points, paths, &emb, diag), Status::kOk) << diag.message();
  CellAreas incremental;
  ASSERT_EQ(compute_cell_areas(emb, &incremental, diag), Status::kOk) << diag.message();
  EXPECT_EQ(incremental.recut_faces, geo.face_count());
  // The vertices on no boundary edge may move.
  std::vector<uint32_t> free;
  for (uint32_t v = 0; v < k.vertices.size(); ++v) {
    bool on_boundary = false;
    for (const auto& e : k.edges) {
      on_boundary = on_boundary || (e.boundary && (e.a == v || e.b == v));
    }
    if (!on_boundary) free.push_back(v);
  }
  ASSERT_EQ(free.size(), 6u);  // bregma, lambda, pterion and asterion on both sides
  std::mt19937 rng(7);
  const int moves = test::kSanitized ? 12 : 40;
  int valid = 0, rejected = 0;
  size_t recut = 0;
  for (int m = 0; m < moves; ++m) {
    const uint32_t v = free[rng() % free.size()];
    // A random point a few faces away: a random walk over faces from the vertex's point.
    const SurfacePoint p = geodesic::canonical_point(geo, emb.points[v]);
    uint32_t f = p.kind == geodesic::PointKind::kVertex
                     ? geo.vertex_faces(p.index)[rng() % geo.vertex_faces(p.index).size()]
                     : (p.kind == geodesic::PointKind::kFace ? p.index : geo.face_of(p.index));
    // Every fourth move to any face of the mesh: mostly across other curves (invalid).
    if (m % 4 == 3) f = static_cast<uint32_t>(rng() % geo.face_count());
    const int steps = static_cast<int>(rng() % 6);
    for (int s = 0; s < steps; ++s) {
      const uint32_t tw = geo.twin(3 * f + rng() % 3);
      if (tw != geodesic::kNone) f = geo.face_of(tw);
    }
    std::uniform_real_distribution<double> u(0.05, 1.0);
    const double b0 = u(rng), b1 = u(rng), b2 = u(rng);
    const EmbeddedComplex before = emb;
    emb.points[v] =
        SurfacePoint::in_face(f, b0 / (b0 + b1 + b2), b1 / (b0 + b1 + b2), b2 / (b0 + b1 + b2));
    ASSERT_EQ(update_vertex_edges(emb, v, paths, diag), Status::kOk) << diag.message();
    CellAreas full;
    Diagnostics full_diag, inc_diag;
    const Status full_status = compute_cell_areas(emb, &full, full_diag);
    CellAreas updated = incremental;
    const Status inc_status = update_cell_areas(emb, v, &updated, inc_diag);
    ASSERT_EQ(inc_status, full_status) << full_diag.message() << " / " << inc_diag.message();
    if (full_status != Status::kOk) {
      EXPECT_EQ(std::string(inc_diag.message()), std::string(full_diag.message()));
      emb = before;  // undo the invalid move
      ++rejected;
      continue;
    }
    expect_same(updated, full);
    double sum = 0.0;
    for (double a : updated.cell_area) sum += a;
    EXPECT_NEAR(sum, updated.mesh_area, 1e-13 * updated.mesh_area);
    recut += updated.recut_faces;
    incremental = std::move(updated);  // chain: the next update starts from this one
    ++valid;
  }
  std::printf("%d valid moves, %d rejected, %.0f of %zu faces re-cut on average\n", valid, rejected,
              static_cast<double>(recut) / std::max(valid, 1), geo.face_count());
  EXPECT_GE(valid, moves / 2);
  EXPECT_GT(rejected, 0);  // some long moves cross other curves: both say so
  // The star of a suture vertex is three or four of the eight bones: well under the mesh.
  EXPECT_LT(recut, static_cast<size_t>(valid) * geo.face_count() * 3 / 4);
}

}  // namespace
}  // namespace ssm::match
