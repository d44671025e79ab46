// The fixed-memory surface fitter: exact targets T(mean + P b) recovered (mesh and point
// cloud), a noisy scan-like cloud, zero heap allocations per fit, and bad input named.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "fit/head_model.h"
#include "fit/surface_fitter.h"
#include "support/alloc_counter.h"

namespace ssm::fit {
namespace {

struct Posed {
  std::vector<float> weights;   // the true b
  model::Similarity transform;  // the true T
  std::vector<float> points;    // T(mean + P b) on the model's vertices
};

// scale 1 for the exactness tests: the synthetic head model's three stretch modes span a
// uniform scaling, so with the scale estimated s and b are not unique (the prior alone picks
// one); a rigid pose and b are.
Posed posed(const model::ModelView& view, uint64_t seed, double scale = 1.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Posed out;
  for (uint32_t k = 0; k < view.mode_count; ++k) {
    out.weights.push_back(static_cast<float>(0.8 * std::sqrt(view.variances[k]) * normal(rng)));
  }
  out.transform.scale = scale;
  out.transform.rotation =
      Eigen::AngleAxisd(0.25, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
  out.transform.translation = Eigen::Vector3d(20, -35, 8);
  out.points.resize(3 * size_t{view.point_count});
  Diagnostics diag;
  EXPECT_EQ(model::model_instance(view, out.weights, out.transform, out.points, diag), Status::kOk);
  return out;
}

struct Kernel {
  std::vector<std::byte> memory;
  Arena arena;
  SurfaceFitter fitter;
  Kernel(const model::ModelView& view, uint32_t max_points, uint32_t max_triangles)
      : memory(SurfaceFitter::workspace_bytes(view, max_points, max_triangles)),
        arena(memory.data(), memory.size()) {
    Diagnostics diag;
    EXPECT_EQ(fitter.init(view, max_points, max_triangles, arena, diag), Status::kOk)
        << diag.message();
  }
};

void expect_recovered(const model::ModelView& view, const Posed& truth,
                      const std::vector<float>& weights, const std::vector<float>& fitted,
                      const SurfaceFitResult& result) {
  EXPECT_TRUE(result.converged);
  EXPECT_NEAR(result.transform.scale, truth.transform.scale, 1e-4);
  EXPECT_LT((result.transform.rotation - truth.transform.rotation).norm(), 1e-4);
  EXPECT_LT((result.transform.translation - truth.transform.translation).norm(), 1e-2);
  for (uint32_t k = 0; k < view.mode_count; ++k) {
    EXPECT_NEAR(weights[k], truth.weights[k], 1e-3 * std::sqrt(view.variances[k])) << "mode " << k;
  }
  double worst = 0;
  for (size_t i = 0; i < fitted.size(); ++i)
    worst = std::max(worst, double{std::fabs(fitted[i] - truth.points[i])});
  EXPECT_LT(worst, 1e-3);
  EXPECT_LT(result.max_symmetric, 1e-3);
}

TEST(SurfaceFitter, RecoversAnExactMeshTarget) {
  const testing::HeadModel head = testing::head_model(false, 4, 5);
  const model::ModelView& view = head.view;
  const Posed truth = posed(view, 11);
  Kernel kernel(view, view.point_count, static_cast<uint32_t>(view.triangle_count()));
  SurfaceFitterOptions options;
  options.noise_sd_mm = 1e-3;  // the prior's pull on b is then far below the tolerance
  options.tolerance = 1e-12;
  options.estimate_scale = false;
  std::vector<float> weights(view.mode_count), fitted(3 * size_t{view.point_count});
  SurfaceFitResult result;
  Diagnostics diag;
  size_t allocations = 0;
  {
    test::AllocationCounter counter;
    ASSERT_EQ(kernel.fitter.fit(truth.points, view.triangles, {}, options, weights, fitted, &result,
                                diag),
              Status::kOk)
        << diag.message();
    allocations = counter.allocations();
  }
  EXPECT_EQ(allocations, 0u) << test::allocation_counter_mechanism();
  std::printf("exact mesh target: %u iterations, max symmetric distance %.2e mm\n",
              result.iterations, result.max_symmetric);
  expect_recovered(view, truth, weights, fitted, result);
}

TEST(SurfaceFitter, RecoversAnExactPointCloud) {
  const testing::HeadModel head = testing::head_model(false, 4, 5);
  const model::ModelView& view = head.view;
  const Posed truth = posed(view, 12);
  Kernel kernel(view, view.point_count, 0);
  SurfaceFitterOptions options;
  options.noise_sd_mm = 1e-3;
  options.tolerance = 1e-12;
  options.estimate_scale = false;
  std::vector<float> weights(view.mode_count), fitted(3 * size_t{view.point_count});
  SurfaceFitResult result;
  Diagnostics diag;
  size_t allocations = 0;
  {
    test::AllocationCounter counter;
    ASSERT_EQ(kernel.fitter.fit(truth.points, {}, {}, options, weights, fitted, &result, diag),
              Status::kOk)
        << diag.message();
    allocations = counter.allocations();
  }
  EXPECT_EQ(allocations, 0u) << test::allocation_counter_mechanism();
  std::printf("exact point cloud: %u iterations, max symmetric distance %.2e mm\n",
              result.iterations, result.max_symmetric);
  expect_recovered(view, truth, weights, fitted, result);
}

// Points uniform on the instance's triangles plus normal noise.
std::vector<float> scan_cloud(const model::ModelView& view, const Posed& truth, int count,
                              double noise_sd, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0, 1);
  std::normal_distribution<double> noise(0, noise_sd);
  std::uniform_int_distribution<size_t> pick(0, view.triangle_count() - 1);
  std::vector<float> cloud;
  for (int i = 0; i < count; ++i) {
    const uint32_t* c = &view.triangles[3 * pick(rng)];
    double r1 = uniform(rng), r2 = uniform(rng);
    if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
    for (int k = 0; k < 3; ++k) {
      const double p = (1 - r1 - r2) * truth.points[3 * c[0] + k] +
                       r1 * truth.points[3 * c[1] + k] + r2 * truth.points[3 * c[2] + k];
      cloud.push_back(static_cast<float>(p + noise(rng)));
    }
  }
  return cloud;
}

// A scan-like cloud: points sampled uniformly on the posed instance's triangles (not at its
// vertices) with 0.3 mm noise, more points than the coarse subsample.
TEST(SurfaceFitter, FitsANoisyScanCloud) {
  const testing::HeadModel head = testing::head_model(false, 4, 5);
  const model::ModelView& view = head.view;
  const Posed truth = posed(view, 13, 1.1);
  const std::vector<float> cloud = scan_cloud(view, truth, 20000, 0.3, 14);
  Kernel kernel(view, 20000, 0);
  std::vector<float> weights(view.mode_count), fitted(3 * size_t{view.point_count});
  SurfaceFitResult result;
  Diagnostics diag;
  ASSERT_EQ(
      kernel.fitter.fit(cloud, {}, {}, SurfaceFitterOptions{}, weights, fitted, &result, diag),
      Status::kOk)
      << diag.message();
  double error = 0;
  for (uint32_t v = 0; v < view.point_count; ++v) {
    error += std::sqrt(std::pow(fitted[3 * v] - truth.points[3 * v], 2) +
                       std::pow(fitted[3 * v + 1] - truth.points[3 * v + 1], 2) +
                       std::pow(fitted[3 * v + 2] - truth.points[3 * v + 2], 2));
  }
  error /= view.point_count;
  std::printf(
      "noisy cloud (20k points, 0.3 mm): %u iterations, mean vertex error %.3f mm, "
      "target->model mean %.3f mm\n",
      result.iterations, error, result.target_to_model.mean);
  EXPECT_LT(error, 0.3);
  // The points sit 0.3 mm (normal noise) off the surface: about 0.8 x 0.3 on average.
  EXPECT_NEAR(result.target_to_model.mean, 0.8 * 0.3, 0.08);
}

// The query threads change nothing but the time: a 2-thread fit is bit-identical to the
// 1-thread one and allocates nothing; and the fast schedule (coarse levels, over-relaxed
// creeping steps, stop when E stops falling on every point) reaches an energy no worse than
// the plain schedule's (SurfaceFitterOptions::baseline()) by more than 1 %.
TEST(SurfaceFitter, ThreadsAndScheduleKeepTheFit) {
  const testing::HeadModel head = testing::head_model(false, 4, 5);
  const model::ModelView& view = head.view;
  const Posed truth = posed(view, 16, 1.05);
  const std::vector<float> cloud = scan_cloud(view, truth, 30000, 0.3, 17);
  Kernel one(view, 30000, 0);
  std::vector<std::byte> memory(SurfaceFitter::workspace_bytes(view, 30000, 0));
  Arena arena(memory.data(), memory.size());
  SurfaceFitter two;
  Diagnostics diag;
  ASSERT_EQ(two.init(view, 30000, 0, arena, diag, 2), Status::kOk) << diag.message();
  std::vector<float> weights_one(view.mode_count), weights_two(view.mode_count);
  std::vector<float> fitted_one(3 * size_t{view.point_count}), fitted_two(fitted_one.size());
  SurfaceFitResult result_one, result_two, result_baseline;
  ASSERT_EQ(one.fitter.fit(cloud, {}, {}, SurfaceFitterOptions{}, weights_one, fitted_one,
                           &result_one, diag),
            Status::kOk)
      << diag.message();
  size_t allocations = 0;
  {
    test::AllocationCounter counter;
    ASSERT_EQ(
        two.fit(cloud, {}, {}, SurfaceFitterOptions{}, weights_two, fitted_two, &result_two, diag),
        Status::kOk)
        << diag.message();
    allocations = counter.allocations();
  }
  EXPECT_EQ(allocations, 0u) << test::allocation_counter_mechanism();
  EXPECT_EQ(weights_one, weights_two);
  EXPECT_EQ(fitted_one, fitted_two);
  EXPECT_EQ(result_one.energy, result_two.energy);
  EXPECT_EQ(result_one.iterations, result_two.iterations);
  std::vector<float> weights(view.mode_count), fitted(fitted_one.size());
  ASSERT_EQ(one.fitter.fit(cloud, {}, {}, SurfaceFitterOptions::baseline(), weights, fitted,
                           &result_baseline, diag),
            Status::kOk)
      << diag.message();
  std::printf(
      "30k-point cloud: %u iterations (%u coarse), E %.6f mm^2; baseline schedule %u "
      "iterations (%u coarse), E %.6f mm^2\n",
      result_one.iterations, result_one.coarse_iterations, result_one.energy,
      result_baseline.iterations, result_baseline.coarse_iterations, result_baseline.energy);
  EXPECT_GT(result_one.coarse_iterations, 0u);
  EXPECT_LE(result_one.energy, 1.01 * result_baseline.energy);
  double error = 0;
  for (uint32_t v = 0; v < view.point_count; ++v) {
    error += std::sqrt(std::pow(fitted_one[3 * v] - truth.points[3 * v], 2) +
                       std::pow(fitted_one[3 * v + 1] - truth.points[3 * v + 1], 2) +
                       std::pow(fitted_one[3 * v + 2] - truth.points[3 * v + 2], 2));
  }
  EXPECT_LT(error / view.point_count, 0.3);
}

TEST(SurfaceFitter, BadInputIsNamed) {
  const testing::HeadModel head = testing::head_model(false, 3, 0);
  const model::ModelView& view = head.view;
  const Posed truth = posed(view, 15);
  Kernel kernel(view, view.point_count, 10);
  std::vector<float> weights(view.mode_count), fitted(3 * size_t{view.point_count});
  Diagnostics diag;
  const SurfaceFitterOptions options;
  auto message = [&] { return std::string(diag.message()); };
  EXPECT_EQ(kernel.fitter.fit({}, {}, {}, options, weights, fitted, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(message().find("at least one point"), std::string::npos) << message();
  EXPECT_EQ(kernel.fitter.fit(std::span<const float>(truth.points).first(7), {}, {}, options,
                              weights, fitted, nullptr, diag),
            Status::kInvalidArgument);
  std::vector<float> big(3 * size_t{view.point_count + 1}, 1.0f);
  EXPECT_EQ(kernel.fitter.fit(big, {}, {}, options, weights, fitted, nullptr, diag),
            Status::kBufferTooSmall);
  EXPECT_NE(message().find("at most"), std::string::npos) << message();
  EXPECT_EQ(
      kernel.fitter.fit(truth.points, view.triangles, {}, options, weights, fitted, nullptr, diag),
      Status::kBufferTooSmall);
  EXPECT_NE(message().find("triangles"), std::string::npos) << message();
  const uint32_t bad_triangle[3] = {0, 1, view.point_count};
  EXPECT_EQ(
      kernel.fitter.fit(truth.points, bad_triangle, {}, options, weights, fitted, nullptr, diag),
      Status::kInvalidArgument);
  std::vector<uint8_t> roi(3, 1);
  EXPECT_EQ(kernel.fitter.fit(truth.points, {}, roi, options, weights, fitted, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(message().find("ROI"), std::string::npos) << message();
  roi.assign(view.point_count, 0);
  EXPECT_EQ(kernel.fitter.fit(truth.points, {}, roi, options, weights, fitted, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(message().find("empty ROI"), std::string::npos) << message();
  std::vector<float> broken = truth.points;
  broken[5] = NAN;
  EXPECT_EQ(kernel.fitter.fit(broken, {}, {}, options, weights, fitted, nullptr, diag),
            Status::kNonFinite);
  EXPECT_NE(message().find("point 1"), std::string::npos) << message();
  EXPECT_EQ(kernel.fitter.fit(truth.points, {}, {}, options,
                              std::span<float>(weights).first(view.mode_count - 1), fitted, nullptr,
                              diag),
            Status::kBufferTooSmall);
  SurfaceFitterOptions no_noise;
  no_noise.noise_sd_mm = -1;  // 0 is the model's own noise
  EXPECT_EQ(kernel.fitter.fit(truth.points, {}, {}, no_noise, weights, fitted, nullptr, diag),
            Status::kInvalidArgument);
  SurfaceFitterOptions shrinking;
  shrinking.overrelaxation = 0.5;
  EXPECT_EQ(kernel.fitter.fit(truth.points, {}, {}, shrinking, weights, fitted, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(message().find("overrelaxation"), std::string::npos) << message();
}

// Units from the RMS radii (model 70 mm): mm, cm and m within a factor of 2 of the model's size;
// a target no unit brings that close stays in mm (the fit then refuses it by its scale band).
TEST(DetectUnits, PicksMillimetresCentimetresOrMetresOnlyWithinAFactorOfTwo) {
  EXPECT_EQ(detect_units(70, 70), 1.0);
  EXPECT_EQ(detect_units(130, 70), 1.0);
  EXPECT_EQ(detect_units(7.5, 70), 10.0);
  EXPECT_EQ(detect_units(0.068, 70), 1000.0);
  EXPECT_EQ(detect_units(0.3, 70), 1.0);  // 300 mm as metres: 4.3 times the model
  EXPECT_EQ(detect_units(200, 70), 1.0);  // nearest is mm anyway
  EXPECT_EQ(detect_units(0, 70), 1.0);
}

}  // namespace
}  // namespace ssm::fit
