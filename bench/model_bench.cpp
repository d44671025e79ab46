// model/<what>/<impl>: building a model (GPA + PCA) from 100 shapes x 20k points, and the
// kernel's instance and projection with 50 modes. The naive baselines in the same run:
// "eigen_dense" forms and solves the normal equations (P^T P) b = P^T (x - mean) with Eigen
// on every call, as code without a precomputed factorisation would.
#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "core/arena.h"
#include "core/diagnostics.h"
#include "model/model_builder.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "model/model_test_support.h"

namespace {

constexpr Eigen::Index kPoints = 20000;
constexpr size_t kShapes = 100;
constexpr uint32_t kModes = 50;

using ssm::model::testing::random_orthonormal;

// 100 shapes around a 80 mm sphere of points, 30 modes of variation, each shape under its own
// random similarity transform: what `ssmkit build` gets from corresponded scans.
const std::vector<Eigen::Matrix3Xd>& population() {
  static const std::vector<Eigen::Matrix3Xd> shapes = [] {
    std::mt19937_64 rng(1);
    std::normal_distribution<double> normal;
    Eigen::Matrix3Xd mean(3, kPoints);
    for (Eigen::Index j = 0; j < kPoints; ++j) {
      mean.col(j) = 80 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    }
    const Eigen::MatrixXd modes = random_orthonormal(3 * kPoints, 30, rng);
    std::vector<Eigen::Matrix3Xd> result;
    for (size_t i = 0; i < kShapes; ++i) {
      Eigen::VectorXd shape = Eigen::Map<const Eigen::VectorXd>(mean.data(), 3 * kPoints);
      for (Eigen::Index k = 0; k < 30; ++k) {
        shape += (400.0 / double(k + 1)) * normal(rng) * modes.col(k);
      }
      const Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
      const Eigen::Matrix3d rotation = q.normalized().toRotationMatrix();
      const double scale = 0.9 + 0.2 * std::uniform_real_distribution<double>()(rng);
      result.push_back(
          (scale * rotation * Eigen::Map<const Eigen::Matrix3Xd>(shape.data(), 3, kPoints))
              .colwise() +
          Eigen::Vector3d(normal(rng), normal(rng), normal(rng)) * 20);
    }
    return result;
  }();
  return shapes;
}

void build(benchmark::State& state) {
  const auto& shapes = population();
  ssm::model::BuildOptions options;
  ssm::model::BuildReport report;
  for (auto _ : state) {
    ssm::model::ModelContents model;
    ssm::Diagnostics diag;
    if (ssm::model::build_model(shapes, {}, options, &model, &report, diag) != ssm::Status::kOk) {
      state.SkipWithError(diag.message());
      return;
    }
    benchmark::DoNotOptimize(model.modes.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(kShapes));
  state.counters["alignment_s"] = report.seconds_alignment;
  state.counters["pca_s"] = report.seconds_pca;
  state.counters["gpa_iterations"] = report.alignment_iterations;
  state.counters["modes"] = static_cast<double>(report.modes);
}
BENCHMARK(build)->Name("model/build_100x20k/ssm")->Unit(benchmark::kMillisecond)->MinTime(2.0);

// A 20k-point, 50-mode model opened in place, with its projector.
struct KernelModel {
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  std::vector<std::byte> block;
  ssm::Arena arena;
  ssm::model::Projector projector;
  std::vector<float> weights;
  std::vector<float> shape;        // an instance in the model frame
  std::vector<float> posed_shape;  // the same under a similarity
  ssm::model::Similarity pose;

  KernelModel() {
    std::mt19937_64 rng(2);
    std::normal_distribution<double> normal;
    ssm::model::ModelContents contents;
    contents.point_count = kPoints;
    for (Eigen::Index i = 0; i < 3 * kPoints; ++i) {
      contents.mean.push_back(static_cast<float>(80 * normal(rng)));
    }
    const Eigen::MatrixXd modes = random_orthonormal(3 * kPoints, kModes, rng);
    for (Eigen::Index i = 0; i < modes.size(); ++i) {
      contents.modes.push_back(static_cast<float>(modes.data()[i]));
    }
    for (uint32_t k = 0; k < kModes; ++k) {
      contents.variances.push_back(10000.0f / static_cast<float>(k + 1));
      contents.total_variance += contents.variances.back();
    }
    ssm::Diagnostics diag;
    if (ssm::model::serialize_model(contents, &bytes, diag) != ssm::Status::kOk ||
        ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "model_bench: %s\n", diag.message());
      std::abort();
    }
    block.resize(ssm::model::Projector::workspace_bytes(view));
    new (&arena) ssm::Arena(block.data(), block.size());
    if (projector.init(view, arena, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "model_bench: %s\n", diag.message());
      std::abort();
    }
    weights.resize(kModes);
    ssm::model::sample_weights(view.variances, rng, weights);
    shape.resize(3 * kPoints);
    posed_shape.resize(3 * kPoints);
    pose.scale = 1.1;
    pose.rotation =
        Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    pose.translation = Eigen::Vector3d(5, -7, 11);
    (void)ssm::model::model_instance(view, weights, {}, shape, diag);
    (void)ssm::model::model_instance(view, weights, pose, posed_shape, diag);
  }
};

KernelModel& kernel_model() {
  static KernelModel model;
  return model;
}

void instance(benchmark::State& state) {
  KernelModel& m = kernel_model();
  std::vector<float> out(3 * kPoints);
  ssm::Diagnostics diag;
  for (auto _ : state) {
    if (ssm::model::model_instance(m.view, m.weights, m.pose, out, diag) != ssm::Status::kOk) {
      state.SkipWithError(diag.message());
      return;
    }
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(instance)->Name("model/instance_20k_50modes/ssm")->Unit(benchmark::kMicrosecond);

// The weights only (eq. 4.11 through the precomputed factorisation): one pass over the modes.
// With a Projection requested the RMS residual costs a second pass (project_with_residual).
template <bool kWithResidual>
void project(benchmark::State& state) {
  KernelModel& m = kernel_model();
  std::vector<float> b(kModes);
  ssm::model::Projection projection;
  ssm::Diagnostics diag;
  for (auto _ : state) {
    if (m.projector.project(m.shape, {}, {}, b, kWithResidual ? &projection : nullptr, diag) !=
        ssm::Status::kOk) {
      state.SkipWithError(diag.message());
      return;
    }
    benchmark::DoNotOptimize(b.data());
  }
  state.SetItemsProcessed(state.iterations());
  double worst = 0;
  for (uint32_t k = 0; k < kModes; ++k) {
    worst = std::max(worst, std::abs(double{b[k]} - m.weights[k]));
  }
  state.counters["max_weight_error"] = worst;
}
BENCHMARK(project<false>)->Name("model/project_20k_50modes/ssm")->Unit(benchmark::kMicrosecond);
BENCHMARK(project<true>)
    ->Name("model/project_with_residual_20k_50modes/ssm")
    ->Unit(benchmark::kMicrosecond);

void project_dense(benchmark::State& state) {
  KernelModel& m = kernel_model();
  const Eigen::Map<const Eigen::MatrixXf> modes(m.view.modes.data(), 3 * kPoints, kModes);
  const Eigen::Map<const Eigen::VectorXf> mean(m.view.mean.data(), 3 * kPoints);
  const Eigen::Map<const Eigen::VectorXf> shape(m.shape.data(), 3 * kPoints);
  Eigen::VectorXf b;
  for (auto _ : state) {
    const Eigen::MatrixXf normal = modes.transpose() * modes;
    b = normal.ldlt().solve(modes.transpose() * (shape - mean));
    benchmark::DoNotOptimize(b.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(project_dense)
    ->Name("model/project_20k_50modes/eigen_dense")
    ->Unit(benchmark::kMicrosecond);

void project_pose(benchmark::State& state) {
  KernelModel& m = kernel_model();
  std::vector<float> b(kModes);
  ssm::model::ProjectOptions options;
  options.pose = ssm::model::Pose::kSimilarity;
  ssm::model::Projection projection;
  ssm::Diagnostics diag;
  for (auto _ : state) {
    if (m.projector.project(m.posed_shape, {}, options, b, &projection, diag) != ssm::Status::kOk) {
      state.SkipWithError(diag.message());
      return;
    }
    benchmark::DoNotOptimize(b.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["iterations"] = projection.iterations;
  state.counters["rms_residual"] = projection.rms_residual;
}
BENCHMARK(project_pose)->Name("model/project_pose_20k_50modes/ssm")->Unit(benchmark::kMicrosecond);

// The caliper case: a dozen landmarks with the Mahalanobis prior.
void project_landmarks(benchmark::State& state) {
  KernelModel& m = kernel_model();
  std::vector<uint32_t> ids;
  std::vector<float> points;
  for (uint32_t j = 0; j < 12; ++j) {
    const uint32_t id = j * (kPoints / 12);
    ids.push_back(id);
    points.insert(points.end(), m.shape.begin() + 3 * id, m.shape.begin() + 3 * id + 3);
  }
  std::vector<float> b(kModes);
  ssm::model::ProjectOptions options;
  options.noise_variance = 1.0;
  ssm::Diagnostics diag;
  for (auto _ : state) {
    if (m.projector.project(points, ids, options, b, nullptr, diag) != ssm::Status::kOk) {
      state.SkipWithError(diag.message());
      return;
    }
    benchmark::DoNotOptimize(b.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(project_landmarks)
    ->Name("model/project_12_landmarks_50modes/ssm")
    ->Unit(benchmark::kMicrosecond);

}  // namespace
