// geodesic/shortest_path/<impl>: one shortest geodesic between a random source and a random
// target per item, on a 100,352-triangle torus (R 2, r 0.7, 224 x 224 quads). ssm: strip
// unfolding from a Steiner-graph strip (geodesic/shortest_path.h), set-up (mesh connectivity,
// workspaces) outside the loop. cgal: CGAL 5.5 Surface_mesh_shortest_path (exact, Epick), one
// source added and its sequence tree built per pair (that is what one source / one target costs
// there), the Surface_mesh built outside the loop. Same pairs, same order.
// geodesic/shortest_path_dual/ssm: the same with the thesis' plain dual-graph strip.
// geodesic/straightest/ssm: a straightest-geodesic walk of length 2 (about 3 tube radii).
#include <benchmark/benchmark.h>

#include <memory>
#include <random>
#include <vector>

#include "geodesic/cgal_geodesic_oracle.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/geodesic_test_support.h"
#include "geodesic/shortest_path.h"
#include "geodesic/straightest.h"
#include "support/analytic_meshes.h"

namespace {

using ssm::geodesic::SurfacePoint;

struct GeodesicFixture {
  ssm::TriangleMesh triangles;
  ssm::geodesic::GeodesicMesh mesh;
  std::vector<std::pair<SurfacePoint, SurfacePoint>> pairs;
  GeodesicFixture() {
    triangles = ssm::test::to_triangle_mesh(ssm::test::torus(2.0, 0.7, 224, 224));
    ssm::Diagnostics diag;
    if (mesh.build(triangles.view(), diag) != ssm::Status::kOk) std::abort();
    std::mt19937 rng(42);
    for (int i = 0; i < 256; ++i) {
      pairs.push_back({ssm::test::random_point(mesh, rng), ssm::test::random_point(mesh, rng)});
    }
  }
};

GeodesicFixture& fixture() {
  static GeodesicFixture f;
  return f;
}

void run_ssm(benchmark::State& state, ssm::geodesic::InitialStrip strip) {
  GeodesicFixture& f = fixture();
  ssm::Diagnostics diag;
  ssm::geodesic::ShortestPath path;
  if (path.create(f.mesh, diag) != ssm::Status::kOk) std::abort();
  ssm::geodesic::SurfaceCurve curve;
  path.reserve_curve(&curve);
  ssm::geodesic::ShortestPathOptions options;
  options.initial_strip = strip;
  size_t i = 0;
  double total = 0.0;
  for (auto _ : state) {
    const auto& pair = f.pairs[i++ % f.pairs.size()];
    ssm::geodesic::ShortestPathReport report;
    if (path.run(pair.first, pair.second, &curve, &report, diag, options) != ssm::Status::kOk) {
      state.SkipWithError(diag.message());
      break;
    }
    total += report.length;
    benchmark::DoNotOptimize(total);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
  state.counters["faces"] = static_cast<double>(f.mesh.face_count());
}

void BM_ShortestPathSsm(benchmark::State& state) {
  run_ssm(state, ssm::geodesic::InitialStrip::kSteinerGraph);
}
void BM_ShortestPathDualSsm(benchmark::State& state) {
  run_ssm(state, ssm::geodesic::InitialStrip::kDualGraph);
}

void BM_ShortestPathCgal(benchmark::State& state) {
  GeodesicFixture& f = fixture();
  ssm::test::CgalGeodesicOracle oracle(f.triangles);
  size_t i = 0;
  double total = 0.0;
  for (auto _ : state) {
    const auto& pair = f.pairs[i++ % f.pairs.size()];
    oracle.set_source(f.mesh, pair.first);
    total += oracle.distance_to(f.mesh, pair.second);
    benchmark::DoNotOptimize(total);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
  state.counters["faces"] = static_cast<double>(f.mesh.face_count());
}

void BM_StraightestSsm(benchmark::State& state) {
  GeodesicFixture& f = fixture();
  ssm::Diagnostics diag;
  size_t i = 0;
  for (auto _ : state) {
    const auto& pair = f.pairs[i++ % f.pairs.size()];
    const Eigen::Vector3d a = ssm::geodesic::point_position(f.mesh, pair.first);
    const Eigen::Vector3d b = ssm::geodesic::point_position(f.mesh, pair.second);
    ssm::geodesic::StraightestResult result;
    if (ssm::geodesic::straightest_geodesic(f.mesh, pair.first, b - a, 2.0, Eigen::Vector3d::Zero(),
                                            &result, nullptr, diag) != ssm::Status::kOk) {
      state.SkipWithError(diag.message());
      break;
    }
    benchmark::DoNotOptimize(result.end_position);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
}

BENCHMARK(BM_ShortestPathSsm)->Name("geodesic/shortest_path/ssm")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ShortestPathCgal)
    ->Name("geodesic/shortest_path/cgal")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);
BENCHMARK(BM_ShortestPathDualSsm)
    ->Name("geodesic/shortest_path_dual/ssm")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StraightestSsm)->Name("geodesic/straightest/ssm")->Unit(benchmark::kMicrosecond);

}  // namespace
