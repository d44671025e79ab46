// fit/surface/<target>/<impl>: a scan fit with a synthetic head model (icosphere level 5:
// 10,242 vertices, 50 modes) to a posed, randomly shaped instance.
//   50k_points/ssm       the fixed-memory kernel (fit::SurfaceFitter) on a 50,000-point cloud
//                        sampled on the instance's triangles with 0.5 mm noise;
//   41k_mesh/ssm         the kernel on the instance split 1-to-4 (40,962 vertices, 81,920
//                        triangles) - a mesh target, which the previous code also accepts;
//   41k_mesh/embree_rebuild  the modelling fit_surface() as it was before the kernel (kept
//                        here verbatim as the peer): Embree scenes with the model instance
//                        rebuilt every iteration, one dense Jacobian row per pair.
// Both run single-threaded. items_per_second = fits per second.
//
// fit/surface_cloud50k/<impl>: the shipped default model (data/models/infant-neurocranium.ssm,
// 8,208 vertices, 15 modes) fitted to 50,000 points sampled area-uniformly (seed 7) on a
// held-out generated skull (the model's population seed, the first index after the skulls it
// was built from), moved by a small pose offset (4 degrees, 3 mm). The target is < 0.5 s.
//   ssm        the kernel with its default options (the automatic start included);
//   no_align   the same with options.align off (the plain start): the difference to ssm is the
//              automatic start's share (principal-axis hypotheses and the start trials);
//   upside_down  the default options on the cloud turned 180 degrees and moved 100 mm;
//   ssm_2threads  the same with a second thread for the closest-point queries (wall time: the
//              CPU column counts the main thread only);
//   baseline   the kernel with the schedule it had before (SurfaceFitterOptions::baseline():
//              one coarse level, plain steps; single-threaded).
//   abi_1thread / abi_2threads  the same cloud through the C ABI (ssm_fit_surface, default
//              ssm_fit_options) on a model opened in a context with thread_count 1 / 2 (wall
//              time).
// Counters: iterations, coarse_iterations, energy_mm2, the final mean symmetric and
// target->model distances.
#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "core/arena.h"
#include "population/population.h"
#include "fit/head_model.h"
#include "fit/surface_fitter.h"
#include "mesh/triangle_mesh.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "query/heap_scene.h"
#include "query/query_device.h"
#include "ssm/ssm.h"

namespace {

using namespace ssm;

const fit::testing::HeadModel& head() {
  static const fit::testing::HeadModel model = fit::testing::head_model(false, 5, 45);
  return model;
}

struct Targets {
  std::vector<float> instance;  // the truth on the model's vertices
  std::vector<float> cloud;     // 50k noisy points on its surface
  TriangleMesh mesh;            // the instance split 1-to-4
};

const Targets& targets() {
  static const Targets out = [] {
    const model::ModelView& view = head().view;
    Targets t;
    std::mt19937_64 rng(2026);
    std::normal_distribution<double> normal;
    std::vector<float> b;
    for (uint32_t k = 0; k < view.mode_count; ++k)
      b.push_back(static_cast<float>(0.8 * std::sqrt(view.variances[k]) * normal(rng)));
    model::Similarity pose;
    pose.scale = 1.05;
    pose.rotation =
        Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
    pose.translation = Eigen::Vector3d(20, -35, 8);
    t.instance.resize(3 * size_t{view.point_count});
    Diagnostics diag;
    if (model::model_instance(view, b, pose, t.instance, diag) != Status::kOk) std::abort();
    std::uniform_real_distribution<double> uniform(0, 1);
    std::uniform_int_distribution<size_t> pick(0, view.triangle_count() - 1);
    for (int i = 0; i < 50000; ++i) {
      const uint32_t* c = &view.triangles[3 * pick(rng)];
      double r1 = uniform(rng), r2 = uniform(rng);
      if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
      for (int k = 0; k < 3; ++k) {
        t.cloud.push_back(static_cast<float>((1 - r1 - r2) * t.instance[3 * c[0] + k] +
                                             r1 * t.instance[3 * c[1] + k] +
                                             r2 * t.instance[3 * c[2] + k] + 0.5 * normal(rng)));
      }
    }
    t.mesh.positions = t.instance;
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> midpoint;
    auto middle = [&](uint32_t a, uint32_t c) {
      const auto key = std::minmax(a, c);
      auto [it, inserted] = midpoint.try_emplace(key, static_cast<uint32_t>(t.mesh.vertex_count()));
      if (inserted) {
        for (int k = 0; k < 3; ++k)
          t.mesh.positions.push_back(0.5f * (t.instance[3 * a + k] + t.instance[3 * c + k]));
      }
      return it->second;
    };
    for (size_t i = 0; i < view.triangles.size(); i += 3) {
      const uint32_t a = view.triangles[i], c1 = view.triangles[i + 1], c2 = view.triangles[i + 2];
      const uint32_t ab = middle(a, c1), bc = middle(c1, c2), ca = middle(c2, a);
      t.mesh.triangles.insert(t.mesh.triangles.end(),
                              {a, ab, ca, ab, c1, bc, ca, bc, c2, ab, bc, ca});
    }
    return t;
  }();
  return out;
}

double mean_vertex_error(const std::vector<float>& fitted) {
  const std::vector<float>& truth = targets().instance;
  double sum = 0;
  for (size_t v = 0; v < truth.size() / 3; ++v) {
    sum += std::sqrt(std::pow(fitted[3 * v] - truth[3 * v], 2) +
                     std::pow(fitted[3 * v + 1] - truth[3 * v + 1], 2) +
                     std::pow(fitted[3 * v + 2] - truth[3 * v + 2], 2));
  }
  return sum / double(truth.size() / 3);
}

template <bool kMesh>
void kernel_fit(benchmark::State& state) {
  const model::ModelView& view = head().view;
  const Targets& t = targets();
  const std::span<const float> points =
      kMesh ? std::span<const float>(t.mesh.positions) : std::span<const float>(t.cloud);
  const std::span<const uint32_t> triangles =
      kMesh ? std::span<const uint32_t>(t.mesh.triangles) : std::span<const uint32_t>();
  std::vector<std::byte> memory(fit::SurfaceFitter::workspace_bytes(view, 200000, 400000));
  Arena arena(memory.data(), memory.size());
  fit::SurfaceFitter fitter;
  Diagnostics diag;
  if (fitter.init(view, 200000, 400000, arena, diag) != Status::kOk) {
    state.SkipWithError(diag.message());
    return;
  }
  std::vector<float> weights(view.mode_count), fitted(3 * size_t{view.point_count});
  fit::SurfaceFitResult result;
  for (auto _ : state) {
    const Status status = fitter.fit(points, triangles, {}, fit::SurfaceFitterOptions{}, weights,
                                     fitted, &result, diag);
    if (status != Status::kOk) {
      state.SkipWithError(diag.message());
      break;
    }
    benchmark::DoNotOptimize(weights.data());
  }
  state.counters["iterations"] = result.iterations;
  state.counters["coarse_iterations"] = result.coarse_iterations;
  state.counters["mean_vertex_error_mm"] = mean_vertex_error(fitted);
  state.counters["target_points"] = double(points.size() / 3);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(kernel_fit<false>)->Name("fit/surface/50k_points/ssm")->Unit(benchmark::kMillisecond);
BENCHMARK(kernel_fit<true>)->Name("fit/surface/41k_mesh/ssm")->Unit(benchmark::kMillisecond);

// ---- The default model on a 50k-point cloud of a held-out skull -------------------------

struct DefaultModelCase {
  std::vector<std::byte> bytes;
  model::ModelView view;
  std::vector<float> cloud;
  bool ok = false;
};

const DefaultModelCase& default_case() {
  static const DefaultModelCase out = [] {
    DefaultModelCase c;
    Diagnostics diag;
    if (model::read_file_bytes(SSM_SOURCE_DIR "/data/models/infant-neurocranium.ssm", &c.bytes,
                               diag) != Status::kOk ||
        model::open_model_view(c.bytes, &c.view, diag) != Status::kOk) {
      return c;
    }
    cranio::PopulationOptions population;
    population.seed =
        std::strtoull(std::string(c.view.metadata_value("population_seed")).c_str(), nullptr, 10);
    const auto trained = static_cast<uint32_t>(
        std::strtoul(std::string(c.view.metadata_value("population_count")).c_str(), nullptr, 10));
    cranio::InstanceParameters parameters;
    cranio::Instance skull;
    if (cranio::sample_instance_parameters(population, trained, &parameters, diag) != Status::kOk ||
        cranio::generate_instance(population, parameters, &skull, diag) != Status::kOk) {
      return c;
    }
    const std::vector<float>& x = skull.mesh.positions;
    const std::vector<uint32_t>& f = skull.mesh.triangles;
    // Area-uniform: triangles by cumulative area, then a uniform point inside.
    std::vector<double> cumulative;
    double total = 0;
    for (size_t t = 0; t < f.size(); t += 3) {
      const Eigen::Vector3d a(x[3 * f[t]], x[3 * f[t] + 1], x[3 * f[t] + 2]);
      const Eigen::Vector3d b(x[3 * f[t + 1]], x[3 * f[t + 1] + 1], x[3 * f[t + 1] + 2]);
      const Eigen::Vector3d e(x[3 * f[t + 2]], x[3 * f[t + 2] + 1], x[3 * f[t + 2] + 2]);
      total += 0.5 * (b - a).cross(e - a).norm();
      cumulative.push_back(total);
    }
    const Eigen::Matrix3d turn =
        Eigen::AngleAxisd(4.0 * M_PI / 180, Eigen::Vector3d(0.2, 1, 0.4).normalized())
            .toRotationMatrix();
    const Eigen::Vector3d shift(3, -2, 1.5);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> uniform(0, 1);
    for (int i = 0; i < 50000; ++i) {
      const size_t t =
          3 * size_t(std::lower_bound(cumulative.begin(), cumulative.end(), uniform(rng) * total) -
                     cumulative.begin());
      double r1 = uniform(rng), r2 = uniform(rng);
      if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        p[k] =
            (1 - r1 - r2) * x[3 * f[t] + k] + r1 * x[3 * f[t + 1] + k] + r2 * x[3 * f[t + 2] + k];
      }
      p = turn * p + shift;
      for (int k = 0; k < 3; ++k) c.cloud.push_back(static_cast<float>(p[k]));
    }
    c.ok = true;
    return c;
  }();
  return out;
}

void cloud50k_fit(benchmark::State& state, const fit::SurfaceFitterOptions& options,
                  unsigned threads, bool upside_down = false) {
  const DefaultModelCase& c = default_case();
  if (!c.ok) {
    state.SkipWithError("the default model or the held-out skull is unavailable");
    return;
  }
  const auto n = static_cast<uint32_t>(c.cloud.size() / 3);
  std::vector<float> cloud = c.cloud;
  if (upside_down) {  // turned 180 degrees about the lateral axis and moved 100 mm
    for (size_t i = 0; i < cloud.size(); i += 3) {
      cloud[i] += 100;
      cloud[i + 1] = -cloud[i + 1];
      cloud[i + 2] = -cloud[i + 2] - 50;
    }
  }
  std::vector<std::byte> memory(fit::SurfaceFitter::workspace_bytes(c.view, n, 0));
  Arena arena(memory.data(), memory.size());
  fit::SurfaceFitter fitter;
  Diagnostics diag;
  if (fitter.init(c.view, n, 0, arena, diag, threads) != Status::kOk) {
    state.SkipWithError(diag.message());
    return;
  }
  std::vector<float> weights(c.view.mode_count), fitted(3 * size_t{c.view.point_count});
  fit::SurfaceFitResult result;
  for (auto _ : state) {
    const Status status = fitter.fit(cloud, {}, {}, options, weights, fitted, &result, diag);
    if (status != Status::kOk) {
      state.SkipWithError(diag.message());
      break;
    }
    benchmark::DoNotOptimize(weights.data());
  }
  state.counters["iterations"] = result.iterations;
  state.counters["coarse_iterations"] = result.coarse_iterations;
  state.counters["energy_mm2"] = result.energy;
  state.counters["asd_mm"] = result.average_symmetric;
  state.counters["target_to_model_mm"] = result.target_to_model.mean;
  state.counters["model_to_target_mm"] = result.model_to_target.mean;
  state.SetItemsProcessed(state.iterations());
}

void cloud50k_ssm(benchmark::State& state) { cloud50k_fit(state, fit::SurfaceFitterOptions{}, 1); }
void cloud50k_ssm_2threads(benchmark::State& state) {
  cloud50k_fit(state, fit::SurfaceFitterOptions{}, 2);
}
void cloud50k_no_align(benchmark::State& state) {
  fit::SurfaceFitterOptions options;
  options.align = false;
  cloud50k_fit(state, options, 1);
}
void cloud50k_upside_down(benchmark::State& state) {
  cloud50k_fit(state, fit::SurfaceFitterOptions{}, 1, true);
}
void cloud50k_baseline(benchmark::State& state) {
  cloud50k_fit(state, fit::SurfaceFitterOptions::baseline(), 1);
}
// Through the C ABI: context, model opened from the file's bytes with room for the cloud.
void cloud50k_abi(benchmark::State& state, uint32_t threads) {
  const DefaultModelCase& c = default_case();
  if (!c.ok) {
    state.SkipWithError("the default model or the held-out skull is unavailable");
    return;
  }
  const auto n = static_cast<uint32_t>(c.cloud.size() / 3);
  ssm_model_open_options open_options;
  ssm_model_open_options_default(&open_options);
  open_options.max_fit_points = n;
  open_options.max_fit_triangles = 0;
  size_t model_bytes = 0;
  ssm_context_options context_options;
  ssm_context_options_default(&context_options);
  context_options.thread_count = threads;
  size_t block_bytes = 0;
  if (ssm_model_memory_required_with_options(c.bytes.data(), c.bytes.size(), &open_options,
                                             &model_bytes) != SSM_OK) {
    state.SkipWithError(ssm_last_error(nullptr));
    return;
  }
  context_options.arena_bytes = model_bytes;
  ssm_context_memory_required(&context_options, &block_bytes);
  std::vector<std::byte> block(block_bytes);
  ssm_context* context = nullptr;
  ssm_model* model = nullptr;
  if (ssm_context_create(block.data(), block.size(), &context_options, &context) != SSM_OK ||
      ssm_model_open_with_options(context, c.bytes.data(), c.bytes.size(), &open_options, &model) !=
          SSM_OK) {
    state.SkipWithError(ssm_last_error(context));
    if (context != nullptr) ssm_context_destroy(context);
    return;
  }
  std::vector<float> weights(c.view.mode_count);
  ssm_fit_result result;
  result.struct_size = sizeof result;
  for (auto _ : state) {
    if (ssm_fit_surface(model, c.cloud.data(), n, nullptr, 0, nullptr, 0, nullptr, weights.data(),
                        weights.size(), nullptr, 0, &result) != SSM_OK) {
      state.SkipWithError(ssm_last_error(context));
      break;
    }
    benchmark::DoNotOptimize(weights.data());
  }
  state.counters["iterations"] = result.iterations;
  state.counters["asd_mm"] = result.average_symmetric;
  state.SetItemsProcessed(state.iterations());
  ssm_model_close(model);
  ssm_context_destroy(context);
}
void cloud50k_abi_1thread(benchmark::State& state) { cloud50k_abi(state, 1); }
void cloud50k_abi_2threads(benchmark::State& state) { cloud50k_abi(state, 2); }

BENCHMARK(cloud50k_ssm)->Name("fit/surface_cloud50k/ssm")->Unit(benchmark::kMillisecond);
BENCHMARK(cloud50k_no_align)->Name("fit/surface_cloud50k/no_align")->Unit(benchmark::kMillisecond);
BENCHMARK(cloud50k_upside_down)
    ->Name("fit/surface_cloud50k/upside_down")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(cloud50k_abi_1thread)
    ->Name("fit/surface_cloud50k/abi_1thread")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(cloud50k_abi_2threads)
    ->Name("fit/surface_cloud50k/abi_2threads")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(cloud50k_ssm_2threads)
    ->Name("fit/surface_cloud50k/ssm_2threads")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(cloud50k_baseline)->Name("fit/surface_cloud50k/baseline")->Unit(benchmark::kMillisecond);

// ---- The previous modelling implementation, verbatim but for its distance report -----------

struct PreviousOptions {
  std::vector<uint8_t> roi;
  double noise_sd_mm = 1.0;
  bool estimate_scale = true;
  uint32_t max_iterations = 60;
  double tolerance = 1e-4;
};

// One third of the adjacent triangles' area per vertex (the A_i of eq. 6.2).
std::vector<double> vertex_areas(std::span<const float> positions,
                                 std::span<const uint32_t> triangles) {
  std::vector<double> areas(positions.size() / 3, 0.0);
  for (size_t t = 0; t + 2 < triangles.size(); t += 3) {
    const float* a = &positions[3 * size_t{triangles[t]}];
    const float* b = &positions[3 * size_t{triangles[t + 1]}];
    const float* c = &positions[3 * size_t{triangles[t + 2]}];
    const Eigen::Vector3d u(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
    const Eigen::Vector3d v(c[0] - a[0], c[1] - a[1], c[2] - a[2]);
    const double third = u.cross(v).norm() / 6.0;
    for (int k = 0; k < 3; ++k) areas[triangles[t + k]] += third;
  }
  return areas;
}

Status previous_fit_surface(const model::ModelView& model, MeshView target,
                            const PreviousOptions& options, std::vector<float>* weights,
                            uint32_t* iterations, Diagnostics& diag) {
  const uint32_t m = model.point_count;
  const uint32_t d = model.mode_count;
  const auto n = static_cast<uint32_t>(target.vertex_count());
  if (model.triangles.empty()) {
    return diag.fail(Status::kInvalidArgument, "fit_surface: the model has no triangles");
  }
  if (target.face_count() == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "fit_surface: the target has no triangles (a point cloud needs a surface "
                     "for the model-to-target distance; mesh it first)");
  }
  if (!options.roi.empty() && options.roi.size() != m) {
    return diag.fail(Status::kInvalidArgument,
                     "fit_surface: ROI has %zu entries, the model %u "
                     "vertices",
                     options.roi.size(), m);
  }
  if (!(options.noise_sd_mm > 0) || options.max_iterations == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "fit_surface: needs noise_sd_mm > 0 and max_iterations > 0");
  }
  for (float c : target.positions) {
    if (!std::isfinite(c))
      return diag.fail(Status::kNonFinite,
                       "fit_surface: the target has a NaN or infinite coordinate");
  }
  auto in_roi = [&](uint32_t v) { return options.roi.empty() || options.roi[v] != 0; };

  query::QueryDevice device;
  if (device.create(1, diag) != Status::kOk) return diag.add_context("fit_surface: ");
  query::HeapScene target_scene, model_scene;
  if (target_scene.build(device, target.positions.data(), n, target.triangles, diag) !=
      Status::kOk) {
    return diag.add_context("fit_surface: target: ");
  }

  const Eigen::Map<const Eigen::MatrixXf> modes_f(model.modes.data(), 3 * Eigen::Index{m}, d);
  const Eigen::MatrixXd modes = modes_f.cast<double>();
  const Eigen::VectorXd mean =
      Eigen::Map<const Eigen::VectorXf>(model.mean.data(), 3 * Eigen::Index{m}).cast<double>();
  const std::vector<double> model_area = vertex_areas(model.mean, model.triangles);
  const std::vector<double> target_area = vertex_areas(target.positions, target.triangles);
  double model_total = 0, target_total = 0;
  for (uint32_t v = 0; v < m; ++v) model_total += in_roi(v) ? model_area[v] : 0.0;
  for (double a : target_area) target_total += a;
  if (!(model_total > 0) || !(target_total > 0)) {
    return diag.fail(Status::kInvalidArgument,
                     "fit_surface: the model ROI or the target has "
                     "no area");
  }
  const double alpha = options.noise_sd_mm * options.noise_sd_mm / m;

  // Start: centroids matched, sizes matched by RMS radius, no rotation (the target should face
  // roughly like the model; rotations of a few tens of degrees are recovered by ICP).
  Eigen::Vector3d model_centre = Eigen::Vector3d::Zero(), target_centre = Eigen::Vector3d::Zero();
  double model_weight = 0;
  for (uint32_t v = 0; v < m; ++v) {
    if (!in_roi(v)) continue;
    model_centre += model_area[v] * mean.segment<3>(3 * v);
    model_weight += model_area[v];
  }
  model_centre /= model_weight;
  for (uint32_t j = 0; j < n; ++j) {
    target_centre +=
        target_area[j] * Eigen::Vector3d(target.positions[3 * j], target.positions[3 * j + 1],
                                         target.positions[3 * j + 2]);
  }
  target_centre /= target_total;
  double model_radius = 0, target_radius = 0;
  for (uint32_t v = 0; v < m; ++v) {
    if (in_roi(v))
      model_radius += model_area[v] * (mean.segment<3>(3 * v) - model_centre).squaredNorm();
  }
  for (uint32_t j = 0; j < n; ++j) {
    const Eigen::Vector3d q(target.positions[3 * j], target.positions[3 * j + 1],
                            target.positions[3 * j + 2]);
    target_radius += target_area[j] * (q - target_centre).squaredNorm();
  }
  model::Similarity transform;
  transform.scale = options.estimate_scale
                        ? std::sqrt((target_radius / target_total) / (model_radius / model_weight))
                        : 1.0;
  transform.translation = target_centre - transform.scale * model_centre;

  // Unit face normals of a mesh (for the point-to-plane residuals).
  auto face_normals = [](std::span<const float> positions, std::span<const uint32_t> triangles,
                         std::vector<Eigen::Vector3d>* out) {
    out->resize(triangles.size() / 3);
    for (size_t t = 0; t < out->size(); ++t) {
      const float* a = &positions[3 * size_t{triangles[3 * t]}];
      const float* b = &positions[3 * size_t{triangles[3 * t + 1]}];
      const float* c = &positions[3 * size_t{triangles[3 * t + 2]}];
      const Eigen::Vector3d n = Eigen::Vector3d(b[0] - a[0], b[1] - a[1], b[2] - a[2])
                                    .cross(Eigen::Vector3d(c[0] - a[0], c[1] - a[1], c[2] - a[2]));
      const double length = n.norm();
      (*out)[t] = length > 0 ? Eigen::Vector3d(n / length) : Eigen::Vector3d::Zero();
    }
  };
  std::vector<Eigen::Vector3d> target_normals, model_normals;
  face_normals(target.positions, target.triangles, &target_normals);

  struct Pair {
    uint32_t vertex;         // model vertex
    Eigen::Vector3d point;   // its partner on / of the target
    Eigen::Vector3d normal;  // the surface normal the residual is measured along
    double weight;
  };
  Eigen::VectorXd b = Eigen::VectorXd::Zero(d);
  std::vector<float> placed(3 * size_t{m});
  std::vector<Pair> pairs;
  double previous = INFINITY, energy = INFINITY;
  uint32_t iteration = 0;
  bool converged = false;
  const Eigen::Index unknowns = 7 + Eigen::Index{d};
  for (; iteration < options.max_iterations; ++iteration) {
    const Eigen::VectorXd shape = mean + modes * b;
    for (uint32_t v = 0; v < m; ++v) {
      const Eigen::Vector3d x = transform.apply(shape.segment<3>(3 * v));
      for (int c = 0; c < 3; ++c) placed[3 * size_t{v} + c] = static_cast<float>(x[c]);
    }
    if (model_scene.build(device, placed.data(), m, model.triangles, diag) != Status::kOk) {
      return diag.add_context("fit_surface: model instance: ");
    }
    face_normals(placed, model.triangles, &model_normals);
    auto placed_at = [&](uint32_t v) {
      return Eigen::Vector3d(placed[3 * size_t{v}], placed[3 * size_t{v} + 1],
                             placed[3 * size_t{v} + 2]);
    };
    // Closest-point pairs, both directions (eq. 6.2); the energy is the point-to-point one.
    pairs.clear();
    double data_energy = 0;
    for (uint32_t v = 0; v < m; ++v) {
      if (!in_roi(v) || model_area[v] <= 0) continue;
      query::ClosestPoint hit;
      if (!target_scene.scene().closest_point(&placed[3 * size_t{v}], INFINITY, &hit)) continue;
      const double w = model_area[v] / model_total;
      pairs.push_back({v, Eigen::Vector3d(hit.point[0], hit.point[1], hit.point[2]),
                       target_normals[hit.triangle], w});
      data_energy += w * double{hit.distance} * hit.distance;
    }
    double used_area = 0;
    const size_t first_reverse = pairs.size();
    for (uint32_t j = 0; j < n; ++j) {
      query::ClosestPoint hit;
      if (!model_scene.scene().closest_point(&target.positions[3 * size_t{j}], INFINITY, &hit))
        continue;
      const uint32_t* t = &model.triangles[3 * size_t{hit.triangle}];
      const float bary[3] = {1 - hit.u - hit.v, hit.u, hit.v};
      const int corner =
          bary[0] >= bary[1] ? (bary[0] >= bary[2] ? 0 : 2) : (bary[1] >= bary[2] ? 1 : 2);
      const uint32_t l = t[corner];
      if (!in_roi(l)) continue;
      pairs.push_back({l,
                       Eigen::Vector3d(target.positions[3 * j], target.positions[3 * j + 1],
                                       target.positions[3 * j + 2]),
                       model_normals[hit.triangle], target_area[j]});
      used_area += target_area[j];
    }
    for (size_t p = first_reverse; p < pairs.size(); ++p) {
      pairs[p].weight /= used_area;
      data_energy += pairs[p].weight * (pairs[p].point - placed_at(pairs[p].vertex)).squaredNorm();
    }
    double prior = 0;
    for (uint32_t k = 0; k < d; ++k) prior += b[k] * b[k] / model.variances[k];
    energy = data_energy + alpha * prior;
    // Relative change, with a floor of 1e-9 mm^2 for exact fits (the energy then reaches
    // round-off and its relative change is noise).
    if (std::isfinite(previous) &&
        std::fabs(previous - energy) <= options.tolerance * previous + 1e-9) {
      converged = true;
      break;
    }
    previous = energy;

    // One Gauss-Newton step on pose and shape together with point-to-plane residuals
    // r = n . (T(y_v) - c): the squared distance to the partner's tangent plane, which lets the
    // surfaces slide along each other (point-to-point ICP crawls there). Unknowns: log-scale,
    // rotation vector, translation (all applied on the left of T) and the change of b.
    Eigen::MatrixXd rows(static_cast<Eigen::Index>(pairs.size()), unknowns);
    Eigen::VectorXd residual(static_cast<Eigen::Index>(pairs.size()));
    const Eigen::Matrix3d rotation_scale = transform.scale * transform.rotation;
    for (size_t p = 0; p < pairs.size(); ++p) {
      const Pair& pair = pairs[p];
      const double root = std::sqrt(pair.weight);
      const Eigen::Vector3d x = placed_at(pair.vertex);
      const auto row = static_cast<Eigen::Index>(p);
      rows(row, 0) = options.estimate_scale ? root * pair.normal.dot(x) : 0.0;
      rows.block<1, 3>(row, 1) = root * x.cross(pair.normal).transpose();
      rows.block<1, 3>(row, 4) = root * pair.normal.transpose();
      rows.block(row, 7, 1, d) = root * (rotation_scale.transpose() * pair.normal).transpose() *
                                 modes.middleRows<3>(3 * pair.vertex);
      residual(row) = root * pair.normal.dot(x - pair.point);
    }
    Eigen::MatrixXd normal = rows.transpose() * rows;
    Eigen::VectorXd gradient = rows.transpose() * residual;
    for (uint32_t k = 0; k < d; ++k) {
      normal(7 + k, 7 + k) += alpha / model.variances[k];
      gradient(7 + k) += alpha * b[k] / model.variances[k];
    }
    // A whisper of damping keeps the pose block regular (e.g. without scale estimation).
    const double damping = 1e-9 * normal.diagonal().cwiseAbs().maxCoeff();
    normal.diagonal().array() += damping;
    if (!options.estimate_scale) normal(0, 0) += 1e12;
    const Eigen::VectorXd step = -normal.ldlt().solve(gradient);
    if (!step.allFinite()) return diag.fail(Status::kNonFinite, "fit_surface: the step diverged");
    const double grow = std::exp(step(0));
    const Eigen::Vector3d omega = step.segment<3>(1);
    const Eigen::Matrix3d turn =
        omega.norm() > 0 ? Eigen::AngleAxisd(omega.norm(), omega.normalized()).toRotationMatrix()
                         : Eigen::Matrix3d::Identity();
    transform.scale *= grow;
    transform.rotation = turn * transform.rotation;
    transform.translation = grow * (turn * transform.translation) + step.segment<3>(4);
    b += step.tail(d);
  }

  weights->assign(d, 0.0f);
  for (uint32_t k = 0; k < d; ++k) (*weights)[k] = static_cast<float>(b[k]);
  *iterations = iteration;
  (void)converged;
  return Status::kOk;
}

void previous_fit(benchmark::State& state) {
  const model::ModelView& view = head().view;
  const Targets& t = targets();
  std::vector<float> weights;
  uint32_t iterations = 0;
  Diagnostics diag;
  for (auto _ : state) {
    if (previous_fit_surface(view, t.mesh.view(), PreviousOptions{}, &weights, &iterations, diag) !=
        Status::kOk) {
      state.SkipWithError(diag.message());
      break;
    }
    benchmark::DoNotOptimize(weights.data());
  }
  state.counters["iterations"] = iterations;
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(previous_fit)
    ->Name("fit/surface/41k_mesh/embree_rebuild")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

}  // namespace
