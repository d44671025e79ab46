// template/<what>/<impl>: measurements -> cranial template on a synthetic head model (icosphere
// level 5: 10,242 vertices, 50 modes) and on the shipped default model
// (data/models/infant-neurocranium.ssm, "default_model"). "ssm" is the kernel (Woodbury LM steps
// over vertex candidates, fixed memory); "naive_dense" is what code without the kernel's structure
// would do in the same run: Gauss-Newton with a finite-difference Jacobian, every evaluation
// forming the whole instance and searching every vertex for the vertex, and a dense LDLT per step.
#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "core/arena.h"
#include "fit/head_model.h"
#include "fit/measurement_fit.h"
#include "model/model_file.h"

namespace {

const ssm::fit::testing::HeadModel& head() {
  static const ssm::fit::testing::HeadModel model = ssm::fit::testing::head_model(true, 5, 45);
  return model;
}

constexpr double kSkin[3] = {127, 152, 84};

// The shipped default model, read once (nullptr if the file is missing or invalid).
const ssm::model::ModelView* default_model() {
  static std::vector<std::byte> bytes;
  static ssm::model::ModelView view;
  static const bool ok = [] {
    ssm::Diagnostics diag;
    return ssm::model::read_file_bytes(SSM_SOURCE_DIR "/data/models/infant-neurocranium.ssm",
                                       &bytes, diag) == ssm::Status::kOk &&
           ssm::model::open_model_view(bytes, &view, diag) == ssm::Status::kOk;
  }();
  return ok ? &view : nullptr;
}

struct Kernel {
  std::vector<std::byte> memory;
  ssm::Arena arena;
  ssm::fit::MeasurementFitter fitter;
  explicit Kernel(const ssm::model::ModelView& view)
      : memory(ssm::fit::MeasurementFitter::workspace_bytes(view)),
        arena(memory.data(), memory.size()) {
    ssm::Diagnostics diag;
    if (fitter.init(view, arena, diag) != ssm::Status::kOk) std::abort();
  }
};

// kOutputs 0: weights, 1: + vertices, 2: + posterior SD.
void run_template(benchmark::State& state, const ssm::model::ModelView& view, const double skin[3],
                  int outputs) {
  Kernel kernel(view);
  std::vector<float> weights(view.mode_count), vertices(3 * view.point_count), sd(view.point_count);
  ssm::fit::MeasurementOptions options;
  ssm::fit::MeasurementFitReport report;
  ssm::Diagnostics diag;
  for (auto _ : state) {
    if (kernel.fitter.solve(skin, options, weights, &report, diag) != ssm::Status::kOk) {
      state.SkipWithError(diag.message());
      break;
    }
    if (outputs >= 1 && kernel.fitter.vertices(vertices, diag) != ssm::Status::kOk) std::abort();
    if (outputs >= 2 && kernel.fitter.posterior_sd(sd, diag) != ssm::Status::kOk) std::abort();
    benchmark::DoNotOptimize(weights.data());
  }
  state.counters["iterations"] = report.iterations;
  state.SetItemsProcessed(state.iterations());
}

template <int kOutputs>
void from_measurements(benchmark::State& state) {
  run_template(state, head().view, kSkin, kOutputs);
}

// Typical skin readings of a 6-month-old in the generated population (the demo's values).
constexpr double kDefaultSkin[3] = {95, 114, 111};

template <int kOutputs>
void default_model_from_measurements(benchmark::State& state) {
  const ssm::model::ModelView* view = default_model();
  if (view == nullptr) {
    state.SkipWithError("data/models/infant-neurocranium.ssm is missing or invalid");
    for (auto _ : state) {
    }
    return;
  }
  run_template(state, *view, kDefaultSkin, kOutputs);
}
BENCHMARK(default_model_from_measurements<0>)
    ->Name("template/from_measurements_default_model/ssm")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(default_model_from_measurements<1>)
    ->Name("template/from_measurements_vertices_default_model/ssm")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(default_model_from_measurements<2>)
    ->Name("template/from_measurements_vertices_sd_default_model/ssm")
    ->Unit(benchmark::kMicrosecond);

BENCHMARK(from_measurements<0>)
    ->Name("template/from_measurements_10k_50modes/ssm")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(from_measurements<1>)
    ->Name("template/from_measurements_vertices_10k_50modes/ssm")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(from_measurements<2>)
    ->Name("template/from_measurements_vertices_sd_10k_50modes/ssm")
    ->Unit(benchmark::kMicrosecond);

// The naive baseline: same objective, same measurement definitions, no structure exploited.
Eigen::Vector3d measure_all(const Eigen::MatrixXd& modes, const Eigen::VectorXd& mean,
                            const Eigen::VectorXd& theta, const uint32_t ids[4]) {
  const Eigen::Index d = modes.cols();
  const Eigen::VectorXd x = std::exp(theta(d)) * (mean + modes * theta.head(d));
  const Eigen::Map<const Eigen::Matrix3Xd> points(x.data(), 3, x.size() / 3);
  const Eigen::Vector3d left = points.col(ids[0]), right = points.col(ids[1]);
  const Eigen::Vector3d nasion = points.col(ids[2]), occiput = points.col(ids[3]);
  const Eigen::Vector3d origin = (left + right) / 2;
  const Eigen::Vector3d up = (left - right).cross(nasion - origin).normalized();
  const double height = (up.transpose() * (points.colwise() - origin)).maxCoeff();
  return {(left - right).norm(), (nasion - occiput).norm(), height};
}

void naive_dense(benchmark::State& state) {
  const auto& view = head().view;
  const Eigen::Index d = view.mode_count, m3 = 3 * Eigen::Index{view.point_count};
  const Eigen::MatrixXd modes =
      Eigen::Map<const Eigen::MatrixXf>(view.modes.data(), m3, d).cast<double>();
  const Eigen::VectorXd mean =
      Eigen::Map<const Eigen::VectorXf>(view.mean.data(), m3).cast<double>();
  uint32_t ids[4];
  for (int l = 0; l < 4; ++l) ids[l] = view.landmarks[l].element;
  const Eigen::Vector3d bone(kSkin[0] - 6, kSkin[1] - 6, kSkin[2] - 3);
  const double sigma = 0.25;
  Eigen::VectorXd prior(d + 1);
  for (Eigen::Index k = 0; k < d; ++k) prior(k) = 1.0 / view.variances[k];
  prior(d) = 0.01;
  for (auto _ : state) {
    Eigen::VectorXd theta = Eigen::VectorXd::Zero(d + 1);
    for (int iteration = 0; iteration < 10; ++iteration) {
      const Eigen::Vector3d g = measure_all(modes, mean, theta, ids);
      Eigen::MatrixXd jacobian(3, d + 1);
      for (Eigen::Index k = 0; k <= d; ++k) {
        Eigen::VectorXd step = theta;
        step(k) += 1e-4;
        jacobian.col(k) = (measure_all(modes, mean, step, ids) - g) / 1e-4 / sigma;
      }
      const Eigen::MatrixXd normal =
          jacobian.transpose() * jacobian + Eigen::MatrixXd(prior.asDiagonal());
      const Eigen::VectorXd gradient =
          jacobian.transpose() * ((g - bone) / sigma) + prior.cwiseProduct(theta);
      theta -= normal.ldlt().solve(gradient);
    }
    benchmark::DoNotOptimize(theta.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(naive_dense)
    ->Name("template/from_measurements_10k_50modes/naive_dense")
    ->Unit(benchmark::kMillisecond);

}  // namespace
