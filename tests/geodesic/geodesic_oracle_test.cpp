// Shortest geodesics against CGAL's exact Surface_mesh_shortest_path and, on the sphere, against
// the great circle. The acceptance rule: within 0.5 % of the exact length for >= 99 %
// of pairs and never shorter than exact minus 1e-6 relative.
//
// The pair count per mesh is small by default so the suite stays fast; set SSM_GEODESIC_PAIRS
// (e.g. 1000) to run the full comparison. The failures are printed with their numbers.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <string>

#include "geodesic/cgal_geodesic_oracle.h"
#include "geodesic/geodesic_test_support.h"
#include "geodesic/shortest_path.h"
#include "mesh/mesh_io.h"
#include "mesh/mesh_test_support.h"

namespace ssm {
namespace {

using geodesic::GeodesicMesh;
using geodesic::ShortestPath;
using geodesic::ShortestPathReport;
using geodesic::SurfaceCurve;
using geodesic::SurfacePoint;

size_t pair_count(size_t default_count) {
  if (const char* text = std::getenv("SSM_GEODESIC_PAIRS")) {
    const long n = std::strtol(text, nullptr, 10);
    if (n > 0) return static_cast<size_t>(n);
  }
#if defined(__SANITIZE_ADDRESS__)
  return std::max<size_t>(default_count / 4, 8);
#else
  return default_count;
#endif
}

struct OracleStats {
  size_t pairs = 0;
  size_t within = 0;     // within 0.5 % above exact
  size_t too_short = 0;  // shorter than exact by more than 1e-6 relative
  size_t errors = 0;     // run() failed
  double worst_excess = 0.0;
  double worst_deficit = 0.0;
  double seconds_ours = 0.0;
};

// Sources are shared by several targets each, since CGAL builds one tree per source.
// With `metric`, a mesh of the same connectivity as `triangle_mesh`, our paths run on
// `triangle_mesh` with edge weights that give every edge the length it has in `metric`: that
// weighted metric is exactly the metric of `metric`'s embedding, so CGAL's exact distances on
// `metric` are the oracle of the weighted paths.
OracleStats compare_with_cgal(const char* name, const TriangleMesh& triangle_mesh, size_t pairs,
                              uint32_t seed, const TriangleMesh* metric = nullptr) {
  OracleStats stats;
  GeodesicMesh mesh;
  Diagnostics diag;
  EXPECT_EQ(mesh.build(triangle_mesh.view(), diag), Status::kOk) << diag.message();
  if (metric != nullptr) {
    std::vector<double> weights(mesh.edge_count());
    for (size_t e = 0; e < weights.size(); ++e) {
      const uint32_t h = mesh.edge_halfedge(static_cast<uint32_t>(e));
      const auto at = [&](const TriangleMesh& m, uint32_t v) {
        return Eigen::Vector3d(m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]);
      };
      const uint32_t u = mesh.origin(h), v = mesh.target(h);
      weights[e] = (at(*metric, u) - at(*metric, v)).norm() /
                   (at(triangle_mesh, u) - at(triangle_mesh, v)).norm();
    }
    const auto [lowest, highest] = std::minmax_element(weights.begin(), weights.end());
    std::printf("%s: edge weights %.3f .. %.3f\n", name, *lowest, *highest);
    EXPECT_EQ(mesh.set_edge_weights(weights, diag), Status::kOk) << diag.message();
  }
  test::CgalGeodesicOracle oracle(metric != nullptr ? *metric : triangle_mesh);
  EXPECT_TRUE(oracle.ok()) << name << ": CGAL refused a face";
  ShortestPath path;
  EXPECT_EQ(path.create(mesh, diag), Status::kOk) << diag.message();
  SurfaceCurve curve;
  path.reserve_curve(&curve);
  std::mt19937 rng(seed);
  const size_t per_source = 25;
  for (size_t done = 0; done < pairs;) {
    const SurfacePoint source = test::random_point(mesh, rng);
    oracle.set_source(mesh, source);
    for (size_t j = 0; j < per_source && done < pairs; ++j, ++done) {
      const SurfacePoint target = test::random_point(mesh, rng);
      const double exact = oracle.distance_to(mesh, target);
      ShortestPathReport report;
      const auto start = std::chrono::steady_clock::now();
      const Status status = path.run(source, target, &curve, &report, diag);
      stats.seconds_ours +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      ++stats.pairs;
      if (status != Status::kOk) {
        ++stats.errors;
        std::printf("  %s pair %zu: %s\n", name, done, diag.message());
        continue;
      }
      const double scale = std::max(exact, 1e-12);
      const double relative = (report.length - exact) / scale;
      if (relative <= 0.005) ++stats.within;
      if (relative < -1e-6) ++stats.too_short;
      stats.worst_excess = std::max(stats.worst_excess, relative);
      stats.worst_deficit = std::min(stats.worst_deficit, relative);
      if (relative > 0.005 || relative < -1e-6) {
        std::printf(
            "  %s pair %zu: ours %.9g exact %.9g (%+.4f %%), %d rounds, %d redirections, "
            "%zu strip faces, %zu bends, min bend angle %.6f\n",
            name, done, report.length, exact, 100 * relative, report.iterations,
            report.redirections, report.strip_faces, report.bend_vertices, report.min_bend_angle);
      }
    }
  }
  std::printf(
      "%s: %zu pairs, %zu within 0.5%% (%.2f %%), %zu shorter than exact, %zu errors, "
      "worst %+.5f %% / %+.2e, ours %.3f ms per pair\n",
      name, stats.pairs, stats.within,
      100.0 * static_cast<double>(stats.within) / static_cast<double>(stats.pairs), stats.too_short,
      stats.errors, 100 * stats.worst_excess, stats.worst_deficit,
      1e3 * stats.seconds_ours / static_cast<double>(stats.pairs));
  return stats;
}

void expect_acceptance(const OracleStats& stats) {
  EXPECT_EQ(stats.errors, 0u);
  EXPECT_EQ(stats.too_short, 0u);
  EXPECT_GE(static_cast<double>(stats.within), 0.99 * static_cast<double>(stats.pairs));
}

TEST(GeodesicOracle, CgalBarycentricOrderMatchesOurs) {
  const TriangleMesh triangle_mesh = test::to_triangle_mesh(test::icosphere(1));
  GeodesicMesh mesh;
  Diagnostics diag;
  ASSERT_EQ(mesh.build(triangle_mesh.view(), diag), Status::kOk);
  test::CgalGeodesicOracle oracle(triangle_mesh);
  ASSERT_TRUE(oracle.ok());
  std::mt19937 rng(3);
  for (int i = 0; i < 50; ++i) {
    const SurfacePoint p = test::random_point(mesh, rng);
    const auto q = oracle.cgal_point(mesh, p);
    const Eigen::Vector3d ours = geodesic::point_position(mesh, p);
    EXPECT_NEAR(ours.x(), q.x(), 1e-12);
    EXPECT_NEAR(ours.y(), q.y(), 1e-12);
    EXPECT_NEAR(ours.z(), q.z(), 1e-12);
  }
}

TEST(GeodesicOracle, IcosphereMatchesCgalAndGreatCircle) {
  const TriangleMesh sphere = test::to_triangle_mesh(test::icosphere(4));
  expect_acceptance(compare_with_cgal("icosphere(4)", sphere, pair_count(100), 11));

  // Vertices lie on the unit sphere: the mesh geodesic between two vertices approaches the great
  // circle arc as the mesh is refined (level 5: edges ~ 0.03 rad).
  const TriangleMesh fine = test::to_triangle_mesh(test::icosphere(5));
  GeodesicMesh mesh;
  Diagnostics diag;
  ASSERT_EQ(mesh.build(fine.view(), diag), Status::kOk);
  ShortestPath path;
  ASSERT_EQ(path.create(mesh, diag), Status::kOk);
  SurfaceCurve curve;
  std::mt19937 rng(5);
  std::uniform_int_distribution<uint32_t> pick(0, static_cast<uint32_t>(mesh.vertex_count() - 1));
  size_t within = 0;
  const size_t n = pair_count(60);
  for (size_t i = 0; i < n; ++i) {
    const uint32_t a = pick(rng), b = pick(rng);
    ShortestPathReport report;
    ASSERT_EQ(path.run(SurfacePoint::vertex(a), SurfacePoint::vertex(b), &curve, &report, diag),
              Status::kOk)
        << diag.message();
    const Eigen::Vector3d pa = mesh.position(a).normalized(), pb = mesh.position(b).normalized();
    const double arc = std::acos(std::clamp(pa.dot(pb), -1.0, 1.0));
    if (std::abs(report.length - arc) <= 0.005 * std::max(arc, 1e-9)) ++within;
  }
  EXPECT_GE(static_cast<double>(within), 0.99 * static_cast<double>(n));
}

TEST(GeodesicOracle, TorusMatchesCgal) {
  const TriangleMesh torus = test::to_triangle_mesh(test::torus(2.0, 0.7, 64, 32));
  expect_acceptance(compare_with_cgal("torus(64x32)", torus, pair_count(100), 12));
}

TEST(GeodesicOracle, NoisySphereMatchesCgal) {
  const TriangleMesh sphere = test::noisy_sphere(4, 0.03, 7);
  expect_acceptance(compare_with_cgal("noisy icosphere(4)", sphere, pair_count(100), 13));
}

TEST(GeodesicOracle, WeightedMetricMatchesCgalOnTheEmbeddingItDescribes) {
  // The unit icosphere, weighted so that every edge has its length on a bumpy ellipsoid of the
  // same connectivity (weights 0.5-1.6, saddles where the bumps meet): the weighted shortest
  // paths must match CGAL's exact paths on the ellipsoid itself.
  const TriangleMesh sphere = test::to_triangle_mesh(test::icosphere(4));
  TriangleMesh bumpy = sphere;
  for (size_t v = 0; v < bumpy.vertex_count(); ++v) {
    const double x = sphere.positions[3 * v], y = sphere.positions[3 * v + 1],
                 z = sphere.positions[3 * v + 2];
    const double bump = 1.0 + 0.12 * std::sin(4.0 * x) * std::cos(3.0 * y);
    bumpy.positions[3 * v] = static_cast<float>(1.5 * x * bump);
    bumpy.positions[3 * v + 1] = static_cast<float>(0.6 * y * bump);
    bumpy.positions[3 * v + 2] = static_cast<float>(1.0 * z * bump);
  }
  expect_acceptance(
      compare_with_cgal("weighted icosphere(4)", sphere, pair_count(100), 15, &bumpy));
}

TEST(GeodesicOracle, RealMeshesMatchCgal) {
  for (const char* name : {"femur.off", "head.off"}) {
    SCOPED_TRACE(name);
    const std::string file = test::cgal_mesh(name);
    TriangleMesh mesh;
    Diagnostics diag;
    ASSERT_EQ(read_mesh(file.c_str(), &mesh, diag), Status::kOk) << diag.message();
    expect_acceptance(compare_with_cgal(name, mesh, pair_count(100), 14));
  }
}

}  // namespace
}  // namespace ssm
