// Measurements -> template against oracles: a synthetic head-like model (an ellipsoidal cap
// with smooth modes, ground truth known), the measurements re-measured on the template by brute
// force over all vertices, the posterior against a dense covariance computation, zero
// allocations per call, and bad input.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "fit/measurement_fit.h"
#include "fit/head_model.h"
#include "model/model_file.h"
#include "support/alloc_counter.h"
#include "support/analytic_meshes.h"

namespace ssm::fit {
namespace {

using testing::head_model;
using testing::HeadModel;

Eigen::Matrix3Xd instance(const model::ModelView& view, const Eigen::VectorXd& b, double scale) {
  const Eigen::Index m = view.point_count;
  Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXf>(view.mean.data(), 3 * m).cast<double>();
  for (Eigen::Index k = 0; k < b.size(); ++k) {
    x += b(k) *
         Eigen::Map<const Eigen::VectorXf>(view.modes.data() + k * 3 * m, 3 * m).cast<double>();
  }
  return scale * Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, m);
}

uint32_t landmark_vertex(const model::ModelView& view, const char* name) {
  for (const auto& l : view.landmarks) {
    if (view.string(l.name_offset, l.name_length) == name) return l.element;
  }
  ADD_FAILURE() << name;
  return 0;
}

// The three measurements by their definitions, over every vertex (the oracle).
Eigen::Vector3d brute_force_measurements(const model::ModelView& view, const Eigen::Matrix3Xd& x) {
  const Eigen::Vector3d left = x.col(landmark_vertex(view, "porion_left"));
  const Eigen::Vector3d right = x.col(landmark_vertex(view, "porion_right"));
  const Eigen::Vector3d nasion = x.col(landmark_vertex(view, "nasion"));
  const Eigen::Vector3d occiput = x.col(landmark_vertex(view, "occiput"));
  const Eigen::Vector3d origin = (left + right) / 2;
  Eigen::Vector3d up = (left - right).cross(nasion - origin).normalized();
  const Eigen::VectorXd heights = up.transpose() * (x.colwise() - origin);
  const double height =
      heights.maxCoeff() >= -heights.minCoeff() ? heights.maxCoeff() : -heights.minCoeff();
  return {(left - right).norm(), (nasion - occiput).norm(), height};
}

struct Fitter {
  std::vector<std::byte> memory;
  Arena arena;
  MeasurementFitter fitter;
  explicit Fitter(const model::ModelView& view)
      : memory(MeasurementFitter::workspace_bytes(view)), arena(memory.data(), memory.size()) {
    Diagnostics diag;
    EXPECT_EQ(fitter.init(view, arena, diag), Status::kOk) << diag.message();
  }
};

TEST(MeasurementFit, TemplateReproducesTheMeasurementsAndBeatsTheMean) {
  const HeadModel model = head_model();
  Fitter f(model.view);
  const uint32_t d = model.view.mode_count;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  MeasurementOptions options;  // 3 mm of soft tissue at every contact point
  double template_error = 0, mean_error = 0;
  constexpr int kCases = 20;
  for (int n = 0; n < kCases; ++n) {
    Eigen::VectorXd b_true(d);
    for (uint32_t k = 0; k < d; ++k) b_true(k) = std::sqrt(model.view.variances[k]) * normal(rng);
    const double scale_true = std::exp(0.08 * normal(rng));
    const Eigen::Matrix3Xd truth = instance(model.view, b_true, scale_true);
    const Eigen::Vector3d bone = brute_force_measurements(model.view, truth);
    const double skin[3] = {bone(0) + 6, bone(1) + 6, bone(2) + 3};

    std::vector<float> weights(d);
    MeasurementFitReport report;
    Diagnostics diag;
    ASSERT_EQ(f.fitter.solve(skin, options, weights, &report, diag), Status::kOk) << diag.message();
    std::vector<float> vertices(3 * model.view.point_count);
    ASSERT_EQ(f.fitter.vertices(vertices, diag), Status::kOk);
    const Eigen::Matrix3Xd fitted =
        Eigen::Map<const Eigen::Matrix3Xf>(vertices.data(), 3, model.view.point_count)
            .cast<double>();
    const Eigen::Vector3d measured = brute_force_measurements(model.view, fitted);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(measured(i), bone(i), 0.05) << measurement_name(i) << " case " << n;
      EXPECT_NEAR(report.fitted_mm[i], measured(i), 1e-3) << measurement_name(i);
      EXPECT_NEAR(report.bone_mm[i], bone(i), 1e-9);
    }
    EXPECT_TRUE(report.converged);
    EXPECT_LT(report.mahalanobis, 4.0);

    // The plain mean shape at the least-squares scale of the same measurements.
    const Eigen::Matrix3Xd mean = instance(model.view, Eigen::VectorXd::Zero(d), 1.0);
    const Eigen::Vector3d g = brute_force_measurements(model.view, mean);
    const double scale = g.dot(bone) / g.squaredNorm();
    template_error += (fitted - truth).colwise().norm().mean() / kCases;
    mean_error += (scale * mean - truth).colwise().norm().mean() / kCases;
  }
  // Three measurements pin three of five modes and the scale: the template is far closer.
  EXPECT_LT(template_error, 0.6 * mean_error) << template_error << " vs " << mean_error;
}

TEST(MeasurementFit, PosteriorMatchesADenseComputationAndAllocatesNothing) {
  const HeadModel model = head_model();
  Fitter f(model.view);
  const uint32_t d = model.view.mode_count;
  const uint32_t m = model.view.point_count;
  const double skin[3] = {128, 150, 80};
  MeasurementOptions options;
  options.log_scale_sd = 0.1;
  std::vector<float> weights(d), vertices(3 * m), sd(m);
  MeasurementFitReport report;
  Diagnostics diag;
  {
    test::AllocationCounter counter;
    for (int round = 0; round < 3; ++round) {
      ASSERT_EQ(f.fitter.solve(skin, options, weights, &report, diag), Status::kOk)
          << diag.message();
      ASSERT_EQ(f.fitter.vertices(vertices, diag), Status::kOk);
      ASSERT_EQ(f.fitter.posterior_sd(sd, diag), Status::kOk);
    }
    EXPECT_EQ(counter.allocations(), 0u) << test::allocation_counter_mechanism();
  }

  // Dense oracle: Sigma = (A^T A + D)^-1 over (b, log s) with A from finite differences of the
  // brute-force measurements, then Cov(x_v) = J_v Sigma J_v^T.
  Eigen::VectorXd theta(d + 1);
  for (uint32_t k = 0; k < d; ++k) theta(k) = weights[k];
  theta(d) = std::log(report.scale);
  auto measure = [&](const Eigen::VectorXd& t) {
    return brute_force_measurements(model.view, instance(model.view, t.head(d), std::exp(t(d))));
  };
  Eigen::MatrixXd a(3, d + 1);
  for (uint32_t k = 0; k <= d; ++k) {
    const double h = k < d ? 1e-3 * std::sqrt(model.view.variances[k]) : 1e-6;
    Eigen::VectorXd plus = theta, minus = theta;
    plus(k) += h;
    minus(k) -= h;
    a.col(k) = (measure(plus) - measure(minus)) / (2 * h) / options.measurement_sd_mm;
  }
  Eigen::MatrixXd precision = a.transpose() * a;
  for (uint32_t k = 0; k < d; ++k) precision(k, k) += 1.0 / model.view.variances[k];
  precision(d, d) += 1.0 / (options.log_scale_sd * options.log_scale_sd);
  const Eigen::MatrixXd sigma = precision.ldlt().solve(Eigen::MatrixXd::Identity(d + 1, d + 1));
  const Eigen::Matrix3Xd x = instance(model.view, theta.head(d), report.scale);
  for (uint32_t v = 0; v < m; v += 97) {
    Eigen::MatrixXd jv(3, d + 1);
    for (uint32_t k = 0; k < d; ++k) {
      for (int c = 0; c < 3; ++c) jv(c, k) = report.scale * model.view.modes[k * 3 * m + 3 * v + c];
    }
    jv.col(d) = x.col(v);
    const double expected = std::sqrt((jv * sigma * jv.transpose()).trace());
    EXPECT_NEAR(sd[v], expected, 2e-3 * expected + 1e-3) << "vertex " << v;
  }
  // The measurements constrain the template most near the measured points.
  const uint32_t nasion = landmark_vertex(model.view, "nasion");
  float largest = 0;
  for (float s : sd) largest = std::max(largest, s);
  EXPECT_LT(sd[nasion], largest);
}

TEST(MeasurementFit, BadInputNamesTheMeasurementAndTheRange) {
  const HeadModel model = head_model();
  Fitter f(model.view);
  std::vector<float> weights(model.view.mode_count);
  MeasurementOptions options;
  MeasurementFitReport report;
  Diagnostics diag;
  const double nan_width[3] = {NAN, 150, 80};
  EXPECT_EQ(f.fitter.solve(nan_width, options, weights, &report, diag), Status::kNonFinite);
  EXPECT_NE(std::string(diag.message()).find("porion_width"), std::string::npos) << diag.message();
  const double negative[3] = {128, -150, 80};
  EXPECT_EQ(f.fitter.solve(negative, options, weights, &report, diag), Status::kImplausible);
  EXPECT_NE(std::string(diag.message()).find("nasion_occiput"), std::string::npos);
  EXPECT_NE(std::string(diag.message()).find("64.3..238.3"), std::string::npos) << diag.message();
  const double huge[3] = {128, 150, 400};
  EXPECT_EQ(f.fitter.solve(huge, options, weights, &report, diag), Status::kImplausible);
  EXPECT_NE(std::string(diag.message()).find("vertex_height"), std::string::npos);
  // Each within its range, together impossible for this model (a head far wider than long).
  const double impossible[3] = {190, 70, 160};
  EXPECT_EQ(f.fitter.solve(impossible, options, weights, &report, diag), Status::kImplausible);
  EXPECT_NE(std::string(diag.message()).find("together"), std::string::npos) << diag.message();
  std::vector<float> vertices(3 * model.view.point_count);
  EXPECT_NE(f.fitter.vertices(vertices, diag), Status::kOk) << "no template after a failure";
  MeasurementOptions tissue = options;
  tissue.soft_tissue_mm[kOcciput] = -1;
  const double fine[3] = {128, 150, 80};
  EXPECT_EQ(f.fitter.solve(fine, tissue, weights, &report, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("occiput"), std::string::npos);
  std::vector<float> few(2);
  EXPECT_EQ(f.fitter.solve(fine, options, few, &report, diag), Status::kBufferTooSmall);

  const HeadModel bare = head_model(false);
  std::vector<std::byte> memory(MeasurementFitter::workspace_bytes(bare.view));
  Arena arena(memory.data(), memory.size());
  MeasurementFitter fitter;
  EXPECT_EQ(fitter.init(bare.view, arena, diag), Status::kNotFound);
  EXPECT_NE(std::string(diag.message()).find("porion_left"), std::string::npos);
  std::vector<std::byte> small(64);
  Arena tiny(small.data(), small.size());
  EXPECT_EQ(fitter.init(model.view, tiny, diag), Status::kOutOfMemory);
}

}  // namespace
}  // namespace ssm::fit
