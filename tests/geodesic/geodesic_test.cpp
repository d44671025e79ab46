// Geodesic building blocks: connectivity, surface points and curves, Dijkstra (against
// Bellman-Ford), shortest paths on flat meshes (against Euclidean / analytic lengths), walls,
// weights, bad input and the no-allocation rule.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "geodesic/dijkstra.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/geodesic_test_support.h"
#include "geodesic/shortest_path.h"
#include "geodesic/surface_point.h"
#include "mesh/mesh_test_support.h"
#include "support/alloc_counter.h"

namespace ssm {
namespace {

using geodesic::DualGraphDijkstra;
using geodesic::EdgeGraphDijkstra;
using geodesic::GeodesicMesh;
using geodesic::kNone;
using geodesic::ShortestPath;
using geodesic::ShortestPathReport;
using geodesic::SurfaceCurve;
using geodesic::SurfacePoint;

constexpr double kInf = std::numeric_limits<double>::infinity();

GeodesicMesh build(const TriangleMesh& mesh) {
  GeodesicMesh g;
  Diagnostics diag;
  EXPECT_EQ(g.build(mesh.view(), diag), Status::kOk) << diag.message();
  return g;
}

// Grid [0,1]^2 with the cells [i0,i1) x [j0,j1) removed (a square hole).
TriangleMesh grid_with_hole(int n, int i0, int i1, int j0, int j1) {
  TriangleMesh full = test::make_grid(n);
  TriangleMesh mesh;
  mesh.positions = full.positions;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      if (i >= i0 && i < i1 && j >= j0 && j < j1) continue;
      const size_t cell = static_cast<size_t>(j * n + i);
      mesh.triangles.insert(mesh.triangles.end(),
                            full.triangles.begin() + static_cast<long>(6 * cell),
                            full.triangles.begin() + static_cast<long>(6 * cell + 6));
    }
  }
  return mesh;
}

TEST(GeodesicMesh, TorusIsClosedAndAngleDefectsSumToZero) {
  const TriangleMesh torus = test::make_torus(24, 12);
  const GeodesicMesh mesh = build(torus);
  EXPECT_EQ(mesh.edge_count(), 3u * 24 * 12);
  double defect = 0.0;
  for (uint32_t h = 0; h < mesh.halfedge_count(); ++h) {
    ASSERT_NE(mesh.twin(h), kNone);
    EXPECT_EQ(mesh.twin(mesh.twin(h)), h);
    EXPECT_EQ(mesh.origin(mesh.twin(h)), mesh.target(h));
  }
  for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
    EXPECT_FALSE(mesh.is_boundary_vertex(v));
    EXPECT_EQ(mesh.vertex_faces(v).size(), 6u);
    defect += 2 * std::numbers::pi - mesh.angle_sum(v);
  }
  EXPECT_NEAR(defect, 0.0, 1e-9);
}

TEST(GeodesicMesh, GridBoundaryVerticesAreWalls) {
  const int n = 5;
  const GeodesicMesh mesh = build(test::make_grid(n));
  size_t boundary = 0;
  for (uint32_t v = 0; v < mesh.vertex_count(); ++v) boundary += mesh.is_boundary_vertex(v);
  EXPECT_EQ(boundary, 4u * n);
  size_t walls = 0;
  for (uint32_t h = 0; h < mesh.halfedge_count(); ++h) walls += mesh.twin(h) == kNone;
  EXPECT_EQ(walls, 4u * n);
  // Interior vertices of a flat grid have angle sum 2 pi.
  EXPECT_NEAR(mesh.angle_sum(static_cast<uint32_t>(2 * (n + 1) + 2)), 2 * std::numbers::pi, 1e-6);
}

TEST(GeodesicMesh, RejectsBadInput) {
  Diagnostics diag;
  GeodesicMesh mesh;
  TriangleMesh bad = test::make_tetrahedron();
  bad.triangles[4] = 9;
  EXPECT_EQ(mesh.build(bad.view(), diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("face 1"), std::string::npos) << diag.message();
  bad = test::make_tetrahedron();
  bad.positions[5] = std::nanf("");
  EXPECT_EQ(mesh.build(bad.view(), diag), Status::kNonFinite);
  bad = test::make_tetrahedron();
  bad.triangles[1] = bad.triangles[0];
  EXPECT_EQ(mesh.build(bad.view(), diag), Status::kInvalidArgument);
  EXPECT_EQ(mesh.build(TriangleMesh{}.view(), diag), Status::kInvalidArgument);
  ASSERT_EQ(mesh.build(test::make_tetrahedron().view(), diag), Status::kOk);
  std::vector<double> weights(3, 1.0);
  EXPECT_EQ(mesh.set_vertex_weights(weights, diag), Status::kInvalidArgument);
  weights.assign(4, 1.0);
  weights[2] = -1.0;
  EXPECT_EQ(mesh.set_vertex_weights(weights, diag), Status::kInvalidArgument);
}

TEST(GeodesicPoints, PositionsCanonicalFormsAndValidation) {
  const TriangleMesh grid = test::make_grid(2);
  const GeodesicMesh mesh = build(grid);
  Diagnostics diag;
  const SurfacePoint p = SurfacePoint::in_face(0, 0.2, 0.3, 0.5);
  EXPECT_EQ(geodesic::validate_point(mesh, p, diag), Status::kOk);
  const Eigen::Vector3d expected = 0.2 * mesh.position(mesh.corner_vertex(0, 0)) +
                                   0.3 * mesh.position(mesh.corner_vertex(0, 1)) +
                                   0.5 * mesh.position(mesh.corner_vertex(0, 2));
  EXPECT_LT((geodesic::point_position(mesh, p) - expected).norm(), 1e-15);
  // A face point with a zero weight is an edge point at the same place; two zeros make a vertex.
  const SurfacePoint on_edge =
      geodesic::canonical_point(mesh, SurfacePoint::in_face(0, 0.0, 0.25, 0.75));
  EXPECT_EQ(on_edge.kind, geodesic::PointKind::kEdge);
  EXPECT_LT((geodesic::point_position(mesh, on_edge) -
             geodesic::point_position(mesh, SurfacePoint::in_face(0, 0.0, 0.25, 0.75)))
                .norm(),
            1e-15);
  const SurfacePoint corner =
      geodesic::canonical_point(mesh, SurfacePoint::in_face(0, 0.0, 1.0, 0.0));
  EXPECT_EQ(corner.kind, geodesic::PointKind::kVertex);
  EXPECT_EQ(corner.index, mesh.corner_vertex(0, 1));
  EXPECT_EQ(geodesic::validate_point(mesh, SurfacePoint::in_face(0, 0.5, 0.6, -0.1), diag),
            Status::kInvalidArgument);
  EXPECT_EQ(geodesic::validate_point(mesh, SurfacePoint::in_face(0, 0.5, 0.6, 0.1), diag),
            Status::kInvalidArgument);
  EXPECT_EQ(geodesic::validate_point(mesh, SurfacePoint::in_face(99, 1, 0, 0), diag),
            Status::kInvalidArgument);
  EXPECT_EQ(geodesic::validate_point(mesh, SurfacePoint::on_edge(0, std::nan("")), diag),
            Status::kNonFinite);
  EXPECT_EQ(geodesic::validate_point(mesh, SurfacePoint::on_edge(0, 1.5), diag),
            Status::kInvalidArgument);
  EXPECT_EQ(geodesic::validate_point(mesh, SurfacePoint::vertex(1000), diag),
            Status::kInvalidArgument);
  // An edge point lies on both faces of its edge.
  uint32_t h = 0;
  while (mesh.twin(h) == kNone) ++h;
  uint32_t faces[4];
  EXPECT_EQ(geodesic::faces_of(mesh, SurfacePoint::on_edge(h, 0.5), faces), 2u);
  EXPECT_TRUE(geodesic::point_on_face(mesh, SurfacePoint::on_edge(h, 0.5),
                                      GeodesicMesh::face_of(mesh.twin(h))));
}

// Bellman-Ford over the same edges: the brute-force oracle of the edge-graph search.
std::vector<double> bellman_ford_vertices(const GeodesicMesh& mesh,
                                          const std::vector<std::pair<uint32_t, double>>& seeds) {
  std::vector<double> d(mesh.vertex_count(), kInf);
  for (auto [v, offset] : seeds) d[v] = std::min(d[v], offset);
  for (bool changed = true; changed;) {
    changed = false;
    for (uint32_t h = 0; h < mesh.halfedge_count(); ++h) {
      const uint32_t a = mesh.origin(h), b = mesh.target(h);
      const double l = (mesh.position(a) - mesh.position(b)).norm();
      if (d[a] + l < d[b] - 1e-15) {
        d[b] = d[a] + l;
        changed = true;
      }
      if (d[b] + l < d[a] - 1e-15) {
        d[a] = d[b] + l;
        changed = true;
      }
    }
  }
  return d;
}

TEST(GeodesicDijkstra, EdgeGraphMatchesBellmanFordAndExitsEarly) {
  const TriangleMesh sphere = test::noisy_sphere(3, 0.05, 1);
  const GeodesicMesh mesh = build(sphere);
  EdgeGraphDijkstra dijkstra;
  Diagnostics diag;
  ASSERT_EQ(dijkstra.create(mesh, diag), Status::kOk);
  // From a face point: seeds at the corners with their straight distances.
  const SurfacePoint source = SurfacePoint::in_face(17, 0.2, 0.5, 0.3);
  ASSERT_EQ(dijkstra.run(source, nullptr, 0.0, diag), Status::kOk);
  std::vector<std::pair<uint32_t, double>> seeds;
  const Eigen::Vector3d p = geodesic::point_position(mesh, source);
  for (int k = 0; k < 3; ++k) {
    const uint32_t v = mesh.corner_vertex(17, k);
    seeds.push_back({v, (mesh.position(v) - p).norm()});
  }
  const std::vector<double> brute = bellman_ford_vertices(mesh, seeds);
  for (uint32_t v = 0; v < mesh.vertex_count(); ++v)
    ASSERT_NEAR(dijkstra.distance(v), brute[v], 1e-9) << v;
  const size_t full = dijkstra.reached_count();
  // Early exit at a nearby vertex target reaches fewer vertices and agrees on the distance.
  const uint32_t goal = mesh.neighbours(mesh.corner_vertex(17, 0))[0];
  const SurfacePoint target = SurfacePoint::vertex(goal);
  ASSERT_EQ(dijkstra.run(source, &target, 0.0, diag), Status::kOk);
  EXPECT_NEAR(dijkstra.distance_to_target(), brute[goal], 1e-12);
  EXPECT_LT(dijkstra.reached_count(), full / 4);
  uint32_t path[64];
  const size_t n = dijkstra.vertex_path(goal, path);
  ASSERT_GE(n, 1u);
  EXPECT_EQ(path[n - 1], goal);
  double along = 0.0;
  for (size_t i = 0; i + 1 < n; ++i)
    along += (mesh.position(path[i + 1]) - mesh.position(path[i])).norm();
  EXPECT_NEAR(along + dijkstra.distance(path[0]), brute[goal], 1e-12);
}

TEST(GeodesicDijkstra, DualGraphMatchesBellmanFord) {
  const TriangleMesh sphere = test::noisy_sphere(2, 0.05, 2);
  const GeodesicMesh mesh = build(sphere);
  DualGraphDijkstra dijkstra;
  Diagnostics diag;
  ASSERT_EQ(dijkstra.create(mesh, diag), Status::kOk);
  const SurfacePoint source = SurfacePoint::in_face(5, 0.3, 0.3, 0.4);
  ASSERT_EQ(dijkstra.run(source, nullptr, diag), Status::kOk);
  // Oracle in 3D: centroid -> edge midpoint -> centroid.
  auto centroid = [&](uint32_t f) {
    return (mesh.position(mesh.corner_vertex(f, 0)) + mesh.position(mesh.corner_vertex(f, 1)) +
            mesh.position(mesh.corner_vertex(f, 2))) /
           3.0;
  };
  std::vector<double> d(mesh.face_count(), kInf);
  d[5] = 0.0;
  for (bool changed = true; changed;) {
    changed = false;
    for (uint32_t h = 0; h < mesh.halfedge_count(); ++h) {
      const uint32_t t = mesh.twin(h);
      const uint32_t f = GeodesicMesh::face_of(h), g = GeodesicMesh::face_of(t);
      const Eigen::Vector3d mid =
          0.5 * (mesh.position(mesh.origin(h)) + mesh.position(mesh.target(h)));
      const double w = (centroid(f) - mid).norm() + (centroid(g) - mid).norm();
      if (d[f] + w < d[g] - 1e-15) {
        d[g] = d[f] + w;
        changed = true;
      }
    }
  }
  for (uint32_t f = 0; f < mesh.face_count(); ++f)
    ASSERT_NEAR(dijkstra.distance(f), d[f], 1e-9) << f;
  const SurfacePoint target = SurfacePoint::in_face(200, 0.3, 0.3, 0.4);
  ASSERT_EQ(dijkstra.run(source, &target, diag), Status::kOk);
  ASSERT_EQ(dijkstra.target_face(), 200u);
  std::vector<uint32_t> crossings(mesh.face_count());
  uint32_t seed = kNone;
  const long count = dijkstra.face_path(200, &seed, crossings);
  ASSERT_GT(count, 0);
  EXPECT_EQ(seed, 5u);
  uint32_t face = seed;
  for (long i = 0; i < count; ++i) {
    ASSERT_EQ(GeodesicMesh::face_of(crossings[static_cast<size_t>(i)]), face);
    face = GeodesicMesh::face_of(mesh.twin(crossings[static_cast<size_t>(i)]));
  }
  EXPECT_EQ(face, 200u);
}

void expect_straight_curve(const GeodesicMesh& mesh, const SurfaceCurve& curve, double length) {
  Diagnostics diag;
  ASSERT_EQ(geodesic::validate_curve(mesh, curve, diag), Status::kOk) << diag.message();
  EXPECT_NEAR(geodesic::curve_length(mesh, curve), length, 1e-9);
  EXPECT_NEAR(geodesic::curve_length_3d(mesh, curve), length, 1e-6);
  const Eigen::Vector3d a = geodesic::point_position(mesh, curve.points.front());
  const Eigen::Vector3d b = geodesic::point_position(mesh, curve.points.back());
  for (const SurfacePoint& p : curve.points) {
    const Eigen::Vector3d q = geodesic::point_position(mesh, p);
    EXPECT_LT((q - a).cross(b - a).norm(), 1e-6 * std::max(1.0, (b - a).norm()));
  }
}

TEST(GeodesicShortestPath, FlatGridGivesStraightSegments) {
  const TriangleMesh grid = test::make_grid(12);
  const GeodesicMesh mesh = build(grid);
  ShortestPath path;
  Diagnostics diag;
  ASSERT_EQ(path.create(mesh, diag), Status::kOk);
  SurfaceCurve curve;
  std::mt19937 rng(4);
  for (int i = 0; i < 200; ++i) {
    const SurfacePoint a = test::random_point(mesh, rng), b = test::random_point(mesh, rng);
    ShortestPathReport report;
    ASSERT_EQ(path.run(a, b, &curve, &report, diag), Status::kOk) << diag.message();
    const double exact =
        (geodesic::point_position(mesh, a) - geodesic::point_position(mesh, b)).norm();
    EXPECT_NEAR(report.length, exact, 1e-9);
    expect_straight_curve(mesh, curve, exact);
    // The plain dual-graph strip of the thesis reaches the same straight segment.
    geodesic::ShortestPathOptions dual;
    dual.initial_strip = geodesic::InitialStrip::kDualGraph;
    ASSERT_EQ(path.run(a, b, &curve, &report, diag, dual), Status::kOk) << diag.message();
    EXPECT_NEAR(report.length, exact, 1e-9);
  }
}

TEST(GeodesicShortestPath, DiagonalThroughVerticesAndAlongEdges) {
  const int n = 8;
  const GeodesicMesh mesh = build(test::make_grid(n));
  ShortestPath path;
  Diagnostics diag;
  ASSERT_EQ(path.create(mesh, diag), Status::kOk);
  SurfaceCurve curve;
  ShortestPathReport report;
  // The grid's diagonals run from (i, j) to (i + 1, j + 1): the path is all vertices.
  const uint32_t last = static_cast<uint32_t>((n + 1) * (n + 1) - 1);
  ASSERT_EQ(path.run(SurfacePoint::vertex(0), SurfacePoint::vertex(last), &curve, &report, diag),
            Status::kOk);
  EXPECT_NEAR(report.length, std::sqrt(2.0), 1e-12);
  // Every diagonal vertex is on the curve (other points may sit on the diagonal edges where the
  // strip crosses them: the curve runs along those edges).
  size_t vertices = 0;
  for (const SurfacePoint& p : curve.points) vertices += p.kind == geodesic::PointKind::kVertex;
  EXPECT_EQ(vertices, static_cast<size_t>(n + 1));
  expect_straight_curve(mesh, curve, std::sqrt(2.0));
  // Along the boundary edge y = 0.
  ASSERT_EQ(path.run(SurfacePoint::vertex(0), SurfacePoint::vertex(n), &curve, &report, diag),
            Status::kOk);
  EXPECT_NEAR(report.length, 1.0, 1e-12);
  expect_straight_curve(mesh, curve, 1.0);
}

TEST(GeodesicShortestPath, BendsRoundTheCornersOfAHole) {
  // Hole [0.3, 0.7] x [0.25, 0.75] in the unit square, n = 20: from (0.1, 0.5) to (0.9, 0.5) the
  // shortest way passes two corners of the hole.
  const int n = 20;
  const TriangleMesh holed = grid_with_hole(n, 6, 14, 5, 15);
  const GeodesicMesh mesh = build(holed);
  ShortestPath path;
  Diagnostics diag;
  ASSERT_EQ(path.create(mesh, diag), Status::kOk);
  SurfaceCurve curve;
  ShortestPathReport report;
  const uint32_t a = 10 * (n + 1) + 2, b = 10 * (n + 1) + 18;
  ASSERT_EQ(path.run(SurfacePoint::vertex(a), SurfacePoint::vertex(b), &curve, &report, diag),
            Status::kOk)
      << diag.message();
  const double expected = 2 * std::sqrt(0.2 * 0.2 + 0.25 * 0.25) + 0.4;
  EXPECT_NEAR(report.length, expected, 1e-6);
  ASSERT_EQ(geodesic::validate_curve(mesh, curve, diag), Status::kOk) << diag.message();
  EXPECT_NEAR(geodesic::curve_length(mesh, curve), expected, 1e-6);
  // Both hole corners on the chosen side are on the path.
  const uint32_t lower_left = 5 * (n + 1) + 6, upper_left = 15 * (n + 1) + 6;
  bool touches = false;
  for (const SurfacePoint& p : curve.points) {
    touches = touches || (p.kind == geodesic::PointKind::kVertex &&
                          (p.index == lower_left || p.index == upper_left));
  }
  EXPECT_TRUE(touches);
}

TEST(GeodesicShortestPath, DegenerateTrianglesAndUnreachableTargets) {
  // A unit square whose bottom edge carries a flat (zero-area) sliver: 0 (0,0), 1 (1,0), 4 (0.5,0).
  TriangleMesh mesh = test::make_mesh({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5f, 0, 0},
                                      {0, 4, 3, 4, 1, 2, 4, 2, 3, 0, 1, 4});
  const GeodesicMesh g = build(mesh);
  ShortestPath path;
  Diagnostics diag;
  ASSERT_EQ(path.create(g, diag), Status::kOk);
  SurfaceCurve curve;
  ShortestPathReport report;
  ASSERT_EQ(path.run(SurfacePoint::in_face(0, 0.6, 0.2, 0.2),
                     SurfacePoint::in_face(1, 0.2, 0.2, 0.6), &curve, &report, diag),
            Status::kOk)
      << diag.message();
  const double exact = (geodesic::point_position(g, SurfacePoint::in_face(0, 0.6, 0.2, 0.2)) -
                        geodesic::point_position(g, SurfacePoint::in_face(1, 0.2, 0.2, 0.6)))
                           .norm();
  EXPECT_NEAR(report.length, exact, 1e-9);
  ASSERT_EQ(path.run(SurfacePoint::vertex(0), SurfacePoint::vertex(1), &curve, &report, diag),
            Status::kOk);
  EXPECT_NEAR(report.length, 1.0, 1e-9);

  // Two separate tetrahedra: no path.
  TriangleMesh two = test::make_tetrahedron();
  const TriangleMesh other = test::make_tetrahedron(3.0f);
  for (float x : other.positions) two.positions.push_back(x);
  for (uint32_t i : other.triangles) two.triangles.push_back(i + 4);
  const GeodesicMesh apart = build(two);
  ShortestPath path2;
  ASSERT_EQ(path2.create(apart, diag), Status::kOk);
  EXPECT_EQ(path2.run(SurfacePoint::vertex(0), SurfacePoint::vertex(5), &curve, &report, diag),
            Status::kNotFound);
  EXPECT_EQ(
      path2.run(SurfacePoint::vertex(0), SurfacePoint::in_face(9, 1, 1, 1), &curve, &report, diag),
      Status::kInvalidArgument);
}

TEST(GeodesicShortestPath, UniformWeightScalesLengths) {
  const TriangleMesh sphere = test::noisy_sphere(3, 0.03, 9);
  GeodesicMesh mesh = build(sphere);
  ShortestPath path;
  Diagnostics diag;
  ASSERT_EQ(path.create(mesh, diag), Status::kOk);
  SurfaceCurve curve;
  std::mt19937 rng(8);
  std::vector<std::pair<SurfacePoint, SurfacePoint>> pairs;
  std::vector<double> plain;
  for (int i = 0; i < 20; ++i) {
    pairs.push_back({test::random_point(mesh, rng), test::random_point(mesh, rng)});
    ShortestPathReport report;
    ASSERT_EQ(path.run(pairs.back().first, pairs.back().second, &curve, &report, diag),
              Status::kOk);
    plain.push_back(report.length);
  }
  ASSERT_EQ(mesh.set_vertex_weights(std::vector<double>(mesh.vertex_count(), 2.5), diag),
            Status::kOk);
  for (size_t i = 0; i < pairs.size(); ++i) {
    ShortestPathReport report;
    ASSERT_EQ(path.run(pairs[i].first, pairs[i].second, &curve, &report, diag), Status::kOk);
    EXPECT_NEAR(report.length, 2.5 * plain[i], 1e-9 * plain[i]);
    EXPECT_NEAR(geodesic::curve_length(mesh, curve), report.length, 1e-9);
  }
}

TEST(GeodesicShortestPath, QueriesDoNotAllocateAfterSetUp) {
  const TriangleMesh torus = test::to_triangle_mesh(test::torus(2.0, 0.7, 48, 24));
  const GeodesicMesh mesh = build(torus);
  Diagnostics diag;
  ShortestPath path;
  EdgeGraphDijkstra edges;
  DualGraphDijkstra dual;
  ASSERT_EQ(path.create(mesh, diag), Status::kOk);
  ASSERT_EQ(edges.create(mesh, diag), Status::kOk);
  ASSERT_EQ(dual.create(mesh, diag), Status::kOk);
  SurfaceCurve curve;
  path.reserve_curve(&curve);
  std::mt19937 rng(21);
  std::vector<SurfacePoint> points;
  for (int i = 0; i < 40; ++i) points.push_back(test::random_point(mesh, rng));
  geodesic::ShortestPathOptions dual_strip;
  dual_strip.initial_strip = geodesic::InitialStrip::kDualGraph;
  test::AllocationCounter counter;
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    ShortestPathReport report;
    ASSERT_EQ(path.run(points[i], points[i + 1], &curve, &report, diag), Status::kOk);
    ASSERT_EQ(path.run(points[i], points[i + 1], &curve, &report, diag, dual_strip), Status::kOk);
    ASSERT_EQ(edges.run(points[i], &points[i + 1], 0.0, diag), Status::kOk);
    ASSERT_EQ(dual.run(points[i], &points[i + 1], diag), Status::kOk);
  }
  // A rooted tree and queries against it (the line-search path of the matching).
  for (size_t i = 0; i + 1 < points.size(); i += 8) {
    ASSERT_EQ(path.set_root(points[i], diag), Status::kOk);
    for (size_t j = i + 1; j < points.size() && j < i + 8; ++j) {
      ShortestPathReport report;
      ASSERT_EQ(path.run_from_root(points[j], j % 2 == 0, &curve, &report, diag), Status::kOk);
    }
  }
  EXPECT_EQ(counter.allocations(), 0u);
}

}  // namespace
}  // namespace ssm
