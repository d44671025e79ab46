// Incremental cell areas (update_cell_areas): after random moves of the complex vertices of the
// shipped suture complex on a generated infant cap, re-cutting only the moved vertex's star
// gives exactly what cutting the whole mesh gives (areas to round-off, same validity verdict).
// Incremental geodesics (GeodesicTrees): the moved vertex's curves taken from shortest-path
// trees rooted at their fixed ends are the curves a new shortest-path run gives.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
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

struct SutureCap {
  correspond::CellComplex k;
  cranio::Instance inst;
  geodesic::GeodesicMesh geo;
  std::vector<SurfacePoint> points;
};

void make_suture_cap(SutureCap* cap) {
  Diagnostics diag;
  ASSERT_EQ(correspond::read_complex_json(
                (std::string(SSM_SOURCE_DIR) + "/data/complexes/infant-neurocranium-sutures.json")
                    .c_str(),
                &cap->k, diag),
            Status::kOk)
      << diag.message();
  cranio::PopulationOptions options;
  options.min_frequency = 16;
  options.max_frequency = 22;
  cranio::InstanceParameters params;
  ASSERT_EQ(cranio::sample_instance_parameters(options, 1, &params, diag), Status::kOk);
  ASSERT_EQ(cranio::generate_instance(options, params, &cap->inst, diag), Status::kOk);
  for (const std::string& name : cap->k.vertices) {
    const cranio::Landmark* found = nullptr;
    for (const auto& l : cap->inst.landmarks) {
      if (l.name == name) found = &l;
    }
    ASSERT_TRUE(found != nullptr && found->vertex >= 0) << name;
    cap->points.push_back(SurfacePoint::vertex(static_cast<uint32_t>(found->vertex)));
  }
  ASSERT_EQ(cap->geo.build(cap->inst.mesh.view(), diag), Status::kOk);
}

// A random point `steps` face steps from p's face (any face of the mesh when far).
SurfacePoint random_point_near(const geodesic::GeodesicMesh& geo, const SurfacePoint& p_in,
                               int steps, bool far, std::mt19937& rng) {
  const SurfacePoint p = geodesic::canonical_point(geo, p_in);
  uint32_t f = p.kind == geodesic::PointKind::kVertex
                   ? geo.vertex_faces(p.index)[rng() % geo.vertex_faces(p.index).size()]
                   : (p.kind == geodesic::PointKind::kFace ? p.index : geo.face_of(p.index));
  if (far) f = static_cast<uint32_t>(rng() % geo.face_count());
  for (int s = 0; s < steps; ++s) {
    const uint32_t tw = geo.twin(3 * f + rng() % 3);
    if (tw != geodesic::kNone) f = geo.face_of(tw);
  }
  std::uniform_real_distribution<double> u(0.05, 1.0);
  const double b0 = u(rng), b1 = u(rng), b2 = u(rng);
  return SurfacePoint::in_face(f, b0 / (b0 + b1 + b2), b1 / (b0 + b1 + b2), b2 / (b0 + b1 + b2));
}

// Largest distance between corresponding points (infinity when the point counts or faces differ);
// `reversed`: b runs the other way.
double curve_distance(const geodesic::GeodesicMesh& geo, const geodesic::SurfaceCurve& a,
                      const geodesic::SurfaceCurve& b, bool reversed) {
  const size_t n = a.points.size();
  if (b.points.size() != n) return std::numeric_limits<double>::infinity();
  double worst = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const geodesic::SurfacePoint& q = b.points[reversed ? n - 1 - i : i];
    worst = std::max(
        worst,
        (geodesic::point_position(geo, a.points[i]) - geodesic::point_position(geo, q)).norm());
  }
  for (size_t i = 0; i + 1 < n; ++i) {
    if (a.segment_faces[i] != b.segment_faces[reversed ? n - 2 - i : i]) {
      return std::numeric_limits<double>::infinity();
    }
  }
  return worst;
}

TEST(MatchIncremental, TreeGeodesicsEqualAFullRecomputationAfterRandomMoves) {
  SutureCap cap;
  ASSERT_NO_FATAL_FAILURE(make_suture_cap(&cap));
  Diagnostics diag;
  geodesic::ShortestPath paths;
  ASSERT_EQ(paths.create(cap.geo, diag), Status::kOk);
  GeodesicTrees trees;
  ASSERT_EQ(trees.create(cap.geo, max_pieces_at_a_vertex(cap.k), diag), Status::kOk);
  EmbeddedComplex full, incremental;
  ASSERT_EQ(embed_complex(cap.geo, cap.k, cap.points, paths, &full, diag), Status::kOk)
      << diag.message();
  incremental = full;
  std::vector<uint32_t> free;
  for (uint32_t v = 0; v < cap.k.vertices.size(); ++v) {
    bool on_boundary = false;
    for (const auto& e : cap.k.edges) {
      on_boundary = on_boundary || (e.boundary && (e.a == v || e.b == v));
    }
    if (!on_boundary) free.push_back(v);
  }
  double area = 0.0;
  for (uint32_t f = 0; f < cap.geo.face_count(); ++f) {
    Eigen::Vector2d c[3];
    cap.geo.layout_face(f, c);
    const Eigen::Vector2d x = c[1] - c[0], y = c[2] - c[0];
    area += 0.5 * std::abs(x.x() * y.y() - x.y() * y.x());
  }
  const double tolerance = 1e-9 * std::sqrt(area);
  std::mt19937 rng(11);
  // Visits of random vertices, each a run of trial positions round its point as in a line
  // search (the trees of its fixed neighbours reused), every fifth far across the mesh.
  const int visits = test::kSanitized ? 4 : 14, trials = test::kSanitized ? 3 : 8;
  size_t curves = 0, identical = 0, differ = 0;
  double worst_length = 0.0;
  for (int visit = 0; visit < visits; ++visit) {
    const uint32_t v = free[rng() % free.size()];
    const SurfacePoint start = full.points[v];
    for (int t = 0; t < trials; ++t) {
      const SurfacePoint p =
          random_point_near(cap.geo, start, static_cast<int>(rng() % 8), t % 5 == 4, rng);
      full.points[v] = incremental.points[v] = p;
      ASSERT_EQ(update_vertex_edges(full, v, paths, diag), Status::kOk) << diag.message();
      ASSERT_EQ(update_vertex_edges(incremental, v, trees, diag), Status::kOk) << diag.message();
      for (size_t e = 0; e < full.edges.size(); ++e) {
        const EmbeddedEdge& a = full.edges[e];
        const EmbeddedEdge& b = incremental.edges[e];
        ++curves;
        const double d = curve_distance(cap.geo, a.curve, b.curve, false);
        worst_length = std::max(worst_length, std::abs(a.length - b.length));
        if (d == 0.0 && a.length == b.length) ++identical;
        if (d <= tolerance && std::abs(a.length - b.length) <= 1e-12 * a.length) continue;
        // Not the curve of the run from the moving end: the graph searches broke a near-tie
        // between two strips differently, and the strips led to two locally shortest geodesics
        // (seen: a run from the fixed end gives a third). Then the lengths agree to 1e-6.
        ++differ;
        EXPECT_NEAR(b.length, a.length, 1e-6 * a.length) << "edge " << e;
        const correspond::ComplexEdge& edge = cap.k.edges[e];
        geodesic::SurfaceCurve from_fixed;
        paths.reserve_curve(&from_fixed);
        if (edge.via.empty()) {
          const bool moving_is_a = edge.a == v;
          ASSERT_EQ(
              paths.run(full.points[moving_is_a ? edge.b : edge.a],
                        full.points[moving_is_a ? edge.a : edge.b], &from_fixed, nullptr, diag),
              Status::kOk);
        }
        std::printf("edge %zu: lengths %.12g (run), %.12g (tree), %.12g (run from the fixed end)\n",
                    e, a.length, b.length, geodesic::curve_length(cap.geo, from_fixed));
      }
    }
    // Leave the vertex at its last trial point (the next visit's neighbours moved).
  }
  std::printf(
      "%zu curves: %zu bit-identical, %zu other than the moving end's run, worst length "
      "difference %.3g; %zu trees for %zu pieces\n",
      curves, identical, differ, worst_length, trees.roots_set(), trees.queries());
  // Ties are rare: almost every curve is exactly the moving end's run.
  EXPECT_LE(differ * 100, curves);
  // A visit re-roots at most the vertex's pieces; the trials reuse them.
  EXPECT_LT(trees.roots_set() * 2, trees.queries());
}

TEST(MatchIncremental, RootedShortestPathsEqualPlainRunsBothWays) {
  SutureCap cap;
  ASSERT_NO_FATAL_FAILURE(make_suture_cap(&cap));
  Diagnostics diag;
  geodesic::ShortestPath plain, rooted;
  ASSERT_EQ(plain.create(cap.geo, diag), Status::kOk);
  ASSERT_EQ(rooted.create(cap.geo, diag), Status::kOk);
  std::mt19937 rng(3);
  geodesic::SurfaceCurve a, b;
  plain.reserve_curve(&a);
  rooted.reserve_curve(&b);
  const int roots = test::kSanitized ? 2 : 6, queries = test::kSanitized ? 4 : 12;
  for (int r = 0; r < roots; ++r) {
    // Roots of every kind: a mesh vertex, a face point, an edge point.
    SurfacePoint root = random_point_near(cap.geo, cap.points[0], 0, true, rng);
    if (r % 3 == 0) root = SurfacePoint::vertex(static_cast<uint32_t>(rng() % 1000));
    if (r % 3 == 2) root = SurfacePoint::on_edge(3 * root.index + 1, 0.37);
    ASSERT_EQ(rooted.set_root(root, diag), Status::kOk) << diag.message();
    EXPECT_TRUE(rooted.rooted_at(root));
    for (int q = 0; q < queries; ++q) {
      SurfacePoint other =
          random_point_near(cap.geo, root, static_cast<int>(rng() % 30), q % 4 == 3, rng);
      if (q % 5 == 1) other = SurfacePoint::vertex(static_cast<uint32_t>(rng() % 1000));
      if (q == 0) other = root;  // the two ends coincide
      const bool other_is_source = q % 2 == 0;
      const SurfacePoint& source = other_is_source ? other : root;
      const SurfacePoint& target = other_is_source ? root : other;
      geodesic::ShortestPathReport ra, rb;
      ASSERT_EQ(plain.run(source, target, &a, &ra, diag), Status::kOk) << diag.message();
      ASSERT_EQ(rooted.run_from_root(other, other_is_source, &b, &rb, diag), Status::kOk)
          << diag.message();
      EXPECT_NEAR(ra.length, rb.length, 1e-12 * std::max(ra.length, 1.0)) << r << " " << q;
      ASSERT_EQ(a.points.size(), b.points.size()) << r << " " << q;
      EXPECT_EQ(a.segment_faces, b.segment_faces) << r << " " << q;
      for (size_t i = 0; i < a.points.size(); ++i) {
        EXPECT_LE((geodesic::point_position(cap.geo, a.points[i]) -
                   geodesic::point_position(cap.geo, b.points[i]))
                      .norm(),
                  1e-9)
            << r << " " << q << " point " << i;
      }
    }
  }
  // A plain run drops the tree.
  ASSERT_EQ(rooted.run(cap.points[0], cap.points[1], &b, nullptr, diag), Status::kOk);
  EXPECT_FALSE(rooted.rooted_at(cap.points[0]));
  EXPECT_NE(rooted.run_from_root(cap.points[1], true, &b, nullptr, diag), Status::kOk);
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
    // The form a line search uses: the result beside an unchanged `before`.
    const CellAreas kept = incremental;
    CellAreas beside;
    Diagnostics beside_diag;
    ASSERT_EQ(update_cell_areas(emb, v, incremental, &beside, beside_diag), full_status);
    CellAreas cells;  // only what F_h needs
    Diagnostics cells_diag;
    ASSERT_EQ(update_cell_areas(emb, v, incremental, &cells, cells_diag, true), full_status);
    EXPECT_EQ(incremental.cell_area, kept.cell_area);
    EXPECT_EQ(incremental.face_cell, kept.face_cell);
    EXPECT_EQ(incremental.polygons.size(), kept.polygons.size());
    if (full_status != Status::kOk) {
      EXPECT_EQ(std::string(inc_diag.message()), std::string(full_diag.message()));
      EXPECT_EQ(std::string(beside_diag.message()), std::string(full_diag.message()));
      emb = before;  // undo the invalid move
      ++rejected;
      continue;
    }
    expect_same(updated, full);
    expect_same(beside, full);
    EXPECT_EQ(cells.cell_area, beside.cell_area);
    EXPECT_EQ(cells.euler, beside.euler);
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

// The cut keeps its buffers from one computation to the next (per thread): results must not
// depend on what was cut before, on another mesh of another size or on the same one.
TEST(MatchIncremental, CellAreasDoNotDependOnEarlierComputationsOnOtherMeshes) {
  SutureCap cap, finer;
  make_suture_cap(&cap);
  ASSERT_FALSE(HasFatalFailure());
  {
    Diagnostics diag;
    ASSERT_EQ(correspond::read_complex_json(
                  (std::string(SSM_SOURCE_DIR) + "/data/complexes/infant-neurocranium-sutures.json")
                      .c_str(),
                  &finer.k, diag),
              Status::kOk);
    cranio::PopulationOptions options;  // a finer cap than make_suture_cap's (16-22)
    options.min_frequency = 24;
    options.max_frequency = 26;
    cranio::InstanceParameters params;
    ASSERT_EQ(cranio::sample_instance_parameters(options, 2, &params, diag), Status::kOk);
    ASSERT_EQ(cranio::generate_instance(options, params, &finer.inst, diag), Status::kOk);
    for (const std::string& name : finer.k.vertices) {
      int32_t vertex = -1;
      for (const auto& l : finer.inst.landmarks) {
        if (l.name == name) vertex = l.vertex;
      }
      ASSERT_GE(vertex, 0) << name;
      finer.points.push_back(SurfacePoint::vertex(static_cast<uint32_t>(vertex)));
    }
    ASSERT_EQ(finer.geo.build(finer.inst.mesh.view(), diag), Status::kOk);
  }
  ASSERT_NE(cap.geo.face_count(), finer.geo.face_count());
  Diagnostics diag;
  geodesic::ShortestPath cap_paths, finer_paths;
  ASSERT_EQ(cap_paths.create(cap.geo, diag), Status::kOk);
  ASSERT_EQ(finer_paths.create(finer.geo, diag), Status::kOk);
  EmbeddedComplex cap_emb, finer_emb;
  ASSERT_EQ(embed_complex(cap.geo, cap.k, cap.points, cap_paths, &cap_emb, diag), Status::kOk)
      << diag.message();
  ASSERT_EQ(embed_complex(finer.geo, finer.k, finer.points, finer_paths, &finer_emb, diag),
            Status::kOk)
      << diag.message();
  CellAreas first, other, again;
  ASSERT_EQ(compute_cell_areas(cap_emb, &first, diag), Status::kOk) << diag.message();
  ASSERT_EQ(compute_cell_areas(finer_emb, &other, diag), Status::kOk) << diag.message();
  ASSERT_EQ(compute_cell_areas(cap_emb, &again, diag), Status::kOk) << diag.message();
  // Bit for bit, in the same order.
  EXPECT_EQ(again.cell_area, first.cell_area);
  EXPECT_EQ(again.face_cell, first.face_cell);
  EXPECT_EQ(again.euler, first.euler);
  ASSERT_EQ(again.polygons.size(), first.polygons.size());
  for (size_t i = 0; i < first.polygons.size(); ++i) {
    EXPECT_EQ(again.polygons[i].face, first.polygons[i].face) << i;
    EXPECT_EQ(again.polygons[i].cell, first.polygons[i].cell) << i;
    EXPECT_EQ(again.polygons[i].area, first.polygons[i].area) << i;
  }
  // And an update on one mesh after a cut of the other equals the full cut.
  const uint32_t bregma = static_cast<uint32_t>(
      std::find(cap.k.vertices.begin(), cap.k.vertices.end(), "bregma") - cap.k.vertices.begin());
  ASSERT_LT(bregma, cap.k.vertices.size());
  std::mt19937 rng(3);
  cap_emb.points[bregma] = random_point_near(cap.geo, cap_emb.points[bregma], 2, false, rng);
  ASSERT_EQ(update_vertex_edges(cap_emb, bregma, cap_paths, diag), Status::kOk);
  CellAreas full, updated;
  ASSERT_EQ(compute_cell_areas(cap_emb, &full, diag), Status::kOk) << diag.message();
  ASSERT_EQ(compute_cell_areas(finer_emb, &other, diag), Status::kOk) << diag.message();
  ASSERT_EQ(update_cell_areas(cap_emb, bregma, first, &updated, diag), Status::kOk)
      << diag.message();
  EXPECT_LT(updated.recut_faces, cap.geo.face_count());
  expect_same(updated, full);
}

}  // namespace
}  // namespace ssm::match
