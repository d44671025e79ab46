// xray/<what>/<mesh>/<impl>: thickness images (src/xray) on the query engine.
// The big mesh is a closed, head-sized hollow shell with a body inside it (353,280 triangles:
// a bumpy outer ellipsoid of 327,680, an inward-facing inner one of 20,480 and a 5,120
// ellipsoid in the cavity, so central rays cross the surface six times), imaged 1024 x 1024
// in a clinical geometry (source-detector 1000 mm, object at 600 mm, 0.4 mm pixels).
// Rows: the same image on 1 thread (the baseline) and on 2; and on a small mesh, the engine
// beside brute force (every ray against every triangle), both single-threaded.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <vector>

#include "query/query_device.h"
#include "query/triangle_scene.h"
#include "support/analytic_meshes.h"
#include "xray/thickness_image.h"

namespace {

using ssm::test::SimpleMesh;

SimpleMesh head_shell() {
  const double outer[3] = {70, 85, 65}, inner[3] = {62, 77, 57}, body[3] = {20, 30, 25};
  SimpleMesh m = ssm::test::ellipsoid_mesh(7, outer, 0.04);
  ssm::test::append_mesh(m, ssm::test::ellipsoid_mesh(5, inner, 0.04, 0, true));
  ssm::test::append_mesh(m, ssm::test::ellipsoid_mesh(4, body, 0.0, 10));
  return m;
}

double process_cpu_seconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

struct Setup {
  Setup(const SimpleMesh& mesh, unsigned threads)
      : memory(new std::byte[size_t{512} << 20]), arena(memory.get(), size_t{512} << 20) {
    if (device.create(threads, diag) != ssm::Status::kOk ||
        scene.build(device, mesh.positions.data(), mesh.vertex_count(), mesh.triangles.data(),
                    mesh.triangle_count(), {}, arena, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "%s\n", diag.message());
      std::exit(1);
    }
  }
  std::unique_ptr<std::byte[]> memory;
  ssm::Arena arena;
  ssm::query::QueryDevice device;
  ssm::query::TriangleScene scene;
  ssm::Diagnostics diag;
};

ssm::xray::Camera camera(uint32_t pixels, double field_mm) {
  const double source[3] = {0, 0, -600};
  const double direction[3] = {0, 0, 1};
  const double up[3] = {0, -1, 0};
  const double size[2] = {field_mm / pixels, field_mm / pixels};
  const double principal[2] = {0.5 * (pixels - 1), 0.5 * (pixels - 1)};
  ssm::xray::Camera c;
  ssm::Diagnostics diag;
  if (ssm::xray::make_camera(source, direction, 1000, up, size, pixels, pixels, principal, &c,
                             diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "%s\n", diag.message());
    std::exit(1);
  }
  return c;
}

void thickness_image(benchmark::State& state, unsigned threads) {
  static const SimpleMesh mesh = head_shell();
  Setup s(mesh, threads);
  const ssm::xray::Camera c = camera(1024, 410);
  std::vector<float> image(size_t{c.width} * c.height);
  ssm::xray::ThicknessImageReport report;
  // CPU time of all threads of the process: on a loaded machine the wall time says how busy
  // the machine was; this says how the work split (1 thread: CPU = wall on an idle core).
  const double cpu_start = process_cpu_seconds();
  for (auto _ : state) {
    if (ssm::xray::thickness_image(s.scene, c, image.data(), image.size(), &report, s.diag) !=
        ssm::Status::kOk) {
      state.SkipWithError(s.diag.message());
      return;
    }
    benchmark::DoNotOptimize(image.data());
  }
  state.counters["process_cpu_ms"] =
      1e3 * (process_cpu_seconds() - cpu_start) / double(state.iterations());
  state.SetItemsProcessed(state.iterations() * int64_t(image.size()));
  state.counters["triangles"] = mesh.triangle_count();
  state.counters["threads"] = s.device.thread_count();
  state.counters["covered"] = double(report.covered) / double(image.size());
  state.counters["unresolved"] = double(report.unresolved);
}

// Every triangle per ray (Moeller-Trumbore in double), as the tests' oracle.
double brute(const SimpleMesh& m, const double o[3], const double d[3], std::vector<double>& ts) {
  ts.clear();
  for (uint32_t f = 0; f < m.triangle_count(); ++f) {
    const float* a = &m.positions[3 * m.triangles[3 * f]];
    const float* b = &m.positions[3 * m.triangles[3 * f + 1]];
    const float* c = &m.positions[3 * m.triangles[3 * f + 2]];
    const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double s[3] = {o[0] - a[0], o[1] - a[1], o[2] - a[2]};
    const double h[3] = {d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2],
                         d[0] * e2[1] - d[1] * e2[0]};
    const double det = e1[0] * h[0] + e1[1] * h[1] + e1[2] * h[2];
    if (det == 0) continue;
    const double u = (s[0] * h[0] + s[1] * h[1] + s[2] * h[2]) / det;
    const double q[3] = {s[1] * e1[2] - s[2] * e1[1], s[2] * e1[0] - s[0] * e1[2],
                         s[0] * e1[1] - s[1] * e1[0]};
    const double v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) / det;
    const double t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) / det;
    if (u >= 0 && v >= 0 && u + v <= 1 && t > 0) ts.push_back(t);
  }
  std::sort(ts.begin(), ts.end());
  double length = 0;
  for (size_t i = 0; i + 1 < ts.size(); i += 2) length += ts[i + 1] - ts[i];
  return length;
}

const SimpleMesh& small_mesh() {
  static const SimpleMesh m = [] {
    const double outer[3] = {70, 85, 65}, inner[3] = {62, 77, 57};
    SimpleMesh s = ssm::test::ellipsoid_mesh(3, outer, 0.04);  // 1,280 + 1,280 triangles
    ssm::test::append_mesh(s, ssm::test::ellipsoid_mesh(3, inner, 0.04, 0, true));
    return s;
  }();
  return m;
}

void small_ssm(benchmark::State& state) {
  Setup s(small_mesh(), 1);
  const ssm::xray::Camera c = camera(128, 410);
  std::vector<float> image(size_t{c.width} * c.height);
  for (auto _ : state) {
    if (ssm::xray::thickness_image(s.scene, c, image.data(), image.size(), nullptr, s.diag) !=
        ssm::Status::kOk) {
      state.SkipWithError(s.diag.message());
      return;
    }
    benchmark::DoNotOptimize(image.data());
  }
  state.SetItemsProcessed(state.iterations() * int64_t(image.size()));
}

void small_brute(benchmark::State& state) {
  const ssm::xray::Camera c = camera(128, 410);
  std::vector<float> image(size_t{c.width} * c.height);
  std::vector<double> ts;
  for (auto _ : state) {
    for (uint32_t y = 0; y < c.height; ++y) {
      for (uint32_t x = 0; x < c.width; ++x) {
        double o[3], d[3];
        ssm::xray::back_project(c, x, y, o, d);
        image[size_t{y} * c.width + x] = static_cast<float>(brute(small_mesh(), o, d, ts));
      }
    }
    benchmark::DoNotOptimize(image.data());
  }
  state.SetItemsProcessed(state.iterations() * int64_t(image.size()));
}

BENCHMARK_CAPTURE(thickness_image, 1t, 1u)
    ->Name("xray/thickness_image_1024/shell353k/ssm_1thread")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(thickness_image, 2t, 2u)
    ->Name("xray/thickness_image_1024/shell353k/ssm_2threads")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(small_ssm)
    ->Name("xray/thickness_image_128/shell2560/ssm_1thread")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(small_brute)
    ->Name("xray/thickness_image_128/shell2560/brute")
    ->Unit(benchmark::kMillisecond);

}  // namespace
