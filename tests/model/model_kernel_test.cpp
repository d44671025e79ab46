// The run-time model over a view: instances S(b, T), projection of complete and partial shapes
// (against dense Eigen solves), pose estimation, the prior, and zero heap use after init.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "core/arena.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "model_test_support.h"
#include "support/alloc_counter.h"

namespace {

using ssm::Diagnostics;
using ssm::Status;
using ssm::model::ModelView;
using ssm::model::Pose;
using ssm::model::Projection;
using ssm::model::ProjectOptions;
using ssm::model::Similarity;

bool contains(const char* text, const std::string& fragment) {
  return std::string(text).find(fragment) != std::string::npos;
}

// A model file in memory with its view and an initialised projector.
struct Fixture {
  std::vector<std::byte> bytes;
  ModelView view;
  std::vector<std::byte> arena_block;
  ssm::Arena arena;
  ssm::model::Projector projector;

  Fixture(uint32_t points, uint32_t modes, uint64_t seed) {
    const auto contents = ssm::model::testing::small_model(points, modes, seed);
    Diagnostics diag;
    EXPECT_EQ(ssm::model::serialize_model(contents, &bytes, diag), Status::kOk) << diag.message();
    EXPECT_EQ(ssm::model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
    arena_block.resize(ssm::model::Projector::workspace_bytes(view));
    new (&arena) ssm::Arena(arena_block.data(), arena_block.size());
    EXPECT_EQ(projector.init(view, arena, diag), Status::kOk) << diag.message();
  }

  Eigen::MatrixXd modes() const {
    return Eigen::Map<const Eigen::MatrixXf>(view.modes.data(), 3 * view.point_count,
                                             view.mode_count)
        .cast<double>();
  }
  Eigen::VectorXd mean() const {
    return Eigen::Map<const Eigen::VectorXf>(view.mean.data(), 3 * view.point_count).cast<double>();
  }
  Eigen::VectorXd variances() const {
    return Eigen::Map<const Eigen::VectorXf>(view.variances.data(), view.mode_count).cast<double>();
  }
};

Similarity random_similarity(std::mt19937_64& rng) {
  Similarity t;
  t.scale = 1.3;
  t.rotation = ssm::model::testing::random_rotation(rng);
  t.translation = Eigen::Vector3d(10, -20, 5);
  return t;
}

std::vector<float> random_weights(const ModelView& view, std::mt19937_64& rng) {
  std::vector<float> b(view.mode_count);
  ssm::model::sample_weights(view.variances, rng, b);
  return b;
}

TEST(ModelKernel, InstanceIsTransformedMeanPlusModes) {
  Fixture f(50, 6, 1);
  std::mt19937_64 rng(2);
  const auto b = random_weights(f.view, rng);
  const Similarity t = random_similarity(rng);
  std::vector<float> points(150);
  Diagnostics diag;
  ASSERT_EQ(ssm::model::model_instance(f.view, b, t, points, diag), Status::kOk) << diag.message();
  const Eigen::VectorXd shape =
      f.mean() + f.modes() * Eigen::Map<const Eigen::VectorXf>(b.data(), 6).cast<double>();
  for (int j = 0; j < 50; ++j) {
    const Eigen::Vector3d expected = t.apply(shape.segment<3>(3 * j));
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(points[3 * j + c], expected(c), 1e-4);
    }
  }
  // Fewer weights than modes: the rest are zero; no weights at all: the mean.
  std::vector<float> mean_shape(150);
  ASSERT_EQ(ssm::model::model_instance(f.view, {}, Similarity{}, mean_shape, diag), Status::kOk);
  for (int i = 0; i < 150; ++i) {
    EXPECT_EQ(mean_shape[i], f.view.mean[i]);
  }
}

TEST(ModelKernel, InstanceRejectsBadArgumentsWithMessages) {
  Fixture f(10, 3, 3);
  std::vector<float> points(30);
  Diagnostics diag;
  std::vector<float> too_many(4, 0.0f);
  EXPECT_EQ(ssm::model::model_instance(f.view, too_many, {}, points, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "4 weights, but the model has 3 modes")) << diag.message();
  std::vector<float> small(29);
  EXPECT_EQ(ssm::model::model_instance(f.view, {}, {}, small, diag), Status::kBufferTooSmall);
  std::vector<float> nan_weights = {0, NAN};
  EXPECT_EQ(ssm::model::model_instance(f.view, nan_weights, {}, points, diag), Status::kNonFinite);
  Similarity reflection;
  reflection.rotation = Eigen::Vector3d(1, 1, -1).asDiagonal();
  EXPECT_EQ(ssm::model::model_instance(f.view, {}, reflection, points, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "reflection")) << diag.message();
  Similarity sheared;
  sheared.rotation(0, 1) = 0.1;
  EXPECT_EQ(ssm::model::model_instance(f.view, {}, sheared, points, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "not orthonormal")) << diag.message();
  Similarity zero_scale;
  zero_scale.scale = 0;
  EXPECT_EQ(ssm::model::model_instance(f.view, {}, zero_scale, points, diag),
            Status::kInvalidArgument);
}

TEST(ModelKernel, ProjectionOfAnInstanceRecoversItsWeights) {
  Fixture f(200, 8, 4);
  std::mt19937_64 rng(5);
  const auto b = random_weights(f.view, rng);
  std::vector<float> points(600);
  Diagnostics diag;
  ASSERT_EQ(ssm::model::model_instance(f.view, b, {}, points, diag), Status::kOk);
  std::vector<float> recovered(8);
  Projection projection;
  ASSERT_EQ(f.projector.project(points, {}, {}, recovered, &projection, diag), Status::kOk)
      << diag.message();
  for (int k = 0; k < 8; ++k) {
    EXPECT_NEAR(recovered[k], b[k], 1e-4) << k;
  }
  EXPECT_LT(projection.rms_residual, 1e-4);
  EXPECT_EQ(projection.iterations, 1u);
  EXPECT_TRUE(projection.converged);
  EXPECT_NEAR(projection.mahalanobis, ssm::model::mahalanobis_distance(f.view.variances, b), 1e-4);
}

// Against the textbook solution computed densely in double: (P_S^T P_S + s2 L^-1) b = P_S^T r.
Eigen::VectorXd dense_solution(const Fixture& f, const std::vector<float>& points,
                               const std::vector<uint32_t>& ids, double noise_variance) {
  const Eigen::MatrixXd modes = f.modes();
  const Eigen::VectorXd mean = f.mean();
  const size_t count = ids.empty() ? f.view.point_count : ids.size();
  Eigen::MatrixXd rows(3 * count, modes.cols());
  Eigen::VectorXd residual(3 * count);
  for (size_t j = 0; j < count; ++j) {
    const size_t id = ids.empty() ? j : ids[j];
    rows.middleRows(3 * j, 3) = modes.middleRows(3 * id, 3);
    for (int c = 0; c < 3; ++c) {
      residual(3 * j + c) = points[3 * j + c] - mean(3 * id + c);
    }
  }
  Eigen::MatrixXd system = rows.transpose() * rows;
  system.diagonal() += noise_variance * f.variances().cwiseInverse();
  return system.ldlt().solve(rows.transpose() * residual);
}

TEST(ModelKernel, ProjectionMatchesADenseLeastSquaresSolve) {
  Fixture f(300, 10, 6);
  std::mt19937_64 rng(7);
  // A shape off the model's span (noise everywhere).
  std::vector<float> shape(900);
  std::normal_distribution<float> noise(0.0f, 0.5f);
  std::vector<float> b = random_weights(f.view, rng);
  Diagnostics diag;
  ASSERT_EQ(ssm::model::model_instance(f.view, b, {}, shape, diag), Status::kOk);
  for (float& x : shape) {
    x += noise(rng);
  }
  std::vector<uint32_t> all(300);
  std::iota(all.begin(), all.end(), 0u);
  std::vector<uint32_t> few = {3, 17, 42, 99, 150, 151, 200, 299};
  std::vector<uint32_t> most;  // 90 %: the Gram matrix is P^T P minus the missing rows
  for (uint32_t v = 0; v < 300; ++v) {
    if (v % 10 != 4) {
      most.push_back(v);
    }
  }
  std::reverse(most.begin(), most.end());  // any order
  struct Case {
    const char* name;
    std::vector<uint32_t> ids;
    double noise_variance;
  };
  const Case cases[] = {{"complete", {}, 0.0},      {"complete, prior", {}, 2.0},
                        {"all ids", all, 0.0},      {"few points, prior", few, 0.5},
                        {"most points", most, 0.0}, {"most points, prior", most, 3.0}};
  for (const Case& c : cases) {
    std::vector<float> points;
    if (c.ids.empty()) {
      points = shape;
    } else {
      for (uint32_t id : c.ids) {
        points.insert(points.end(), shape.begin() + 3 * id, shape.begin() + 3 * id + 3);
      }
    }
    ProjectOptions options;
    options.noise_variance = c.noise_variance;
    std::vector<float> weights(10);
    Projection projection;
    ASSERT_EQ(f.projector.project(points, c.ids, options, weights, &projection, diag), Status::kOk)
        << c.name << ": " << diag.message();
    const Eigen::VectorXd expected = dense_solution(f, points, c.ids, c.noise_variance);
    for (int k = 0; k < 10; ++k) {
      EXPECT_NEAR(weights[k], expected(k), 1e-4 * (1 + std::fabs(expected(k))))
          << c.name << " " << k;
    }
  }
}

TEST(ModelKernel, PoseAndWeightsAreRecoveredTogether) {
  Fixture f(120, 5, 8);
  std::mt19937_64 rng(9);
  for (Pose pose : {Pose::kRigid, Pose::kSimilarity}) {
    const auto b = random_weights(f.view, rng);
    Similarity t = random_similarity(rng);
    if (pose == Pose::kRigid) {
      t.scale = 1;
    }
    std::vector<float> points(360);
    Diagnostics diag;
    ASSERT_EQ(ssm::model::model_instance(f.view, b, t, points, diag), Status::kOk);
    ProjectOptions options;
    options.pose = pose;
    std::vector<float> weights(5);
    Projection projection;
    ASSERT_EQ(f.projector.project(points, {}, options, weights, &projection, diag), Status::kOk)
        << diag.message();
    EXPECT_TRUE(projection.converged);
    EXPECT_GT(projection.iterations, 1u);
    for (int k = 0; k < 5; ++k) {
      EXPECT_NEAR(weights[k], b[k], 2e-3) << k;
    }
    EXPECT_NEAR(projection.transform.scale, t.scale, 1e-4);
    EXPECT_LT((projection.transform.rotation - t.rotation).cwiseAbs().maxCoeff(), 1e-4);
    EXPECT_LT((projection.transform.translation - t.translation).cwiseAbs().maxCoeff(), 1e-3);
    EXPECT_LT(projection.rms_residual, 1e-3);

    // The same from 40 of the 120 points, given in another order.
    std::vector<uint32_t> ids;
    std::vector<float> partial;
    for (int v = 119; v >= 0; v -= 3) {
      ids.push_back(static_cast<uint32_t>(v));
      partial.insert(partial.end(), points.begin() + 3 * v, points.begin() + 3 * v + 3);
    }
    ASSERT_EQ(f.projector.project(partial, ids, options, weights, &projection, diag), Status::kOk)
        << diag.message();
    for (int k = 0; k < 5; ++k) {
      EXPECT_NEAR(weights[k], b[k], 2e-3) << k;
    }
    EXPECT_LT(projection.rms_residual, 1e-3);
  }
}

TEST(ModelKernel, ProjectionRejectsBadArgumentsAndRecovers) {
  Fixture f(20, 6, 10);
  std::vector<float> weights(6);
  Diagnostics diag;
  const std::vector<float> two_points(6, 1.0f);
  // 3 coordinates cannot determine 6 modes without the prior.
  const std::vector<float> one_point = {1, 2, 3};
  const std::vector<uint32_t> one_id = {4};
  EXPECT_EQ(f.projector.project(one_point, one_id, {}, weights, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "do not determine the 6 modes")) << diag.message();
  ProjectOptions prior;
  prior.noise_variance = 1.0;
  EXPECT_EQ(f.projector.project(one_point, one_id, prior, weights, nullptr, diag), Status::kOk)
      << diag.message();

  const std::vector<uint32_t> duplicate = {5, 5};
  EXPECT_EQ(f.projector.project(two_points, duplicate, prior, weights, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "point id 5 appears twice")) << diag.message();
  const std::vector<uint32_t> outside = {3, 20};
  EXPECT_EQ(f.projector.project(two_points, outside, prior, weights, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "point id 20 (entry 1) is not a vertex")) << diag.message();
  // After the failures the workspace is clean: id 3 and 5 are usable again.
  const std::vector<uint32_t> again = {3, 5};
  EXPECT_EQ(f.projector.project(two_points, again, prior, weights, nullptr, diag), Status::kOk)
      << diag.message();

  EXPECT_EQ(f.projector.project(std::vector<float>(59), {}, {}, weights, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "complete shape of 20 points")) << diag.message();
  std::vector<float> nan_points(60, 0.0f);
  nan_points[7] = NAN;
  EXPECT_EQ(f.projector.project(nan_points, {}, {}, weights, nullptr, diag), Status::kNonFinite);
  std::vector<float> few_weights(5);
  EXPECT_EQ(f.projector.project(std::vector<float>(60), {}, {}, few_weights, nullptr, diag),
            Status::kBufferTooSmall);
  ProjectOptions pose;
  pose.pose = Pose::kSimilarity;
  EXPECT_EQ(f.projector.project(two_points, again, pose, weights, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "at least 3 points")) << diag.message();
  ProjectOptions negative;
  negative.noise_variance = -1;
  EXPECT_EQ(f.projector.project(std::vector<float>(60), {}, negative, weights, nullptr, diag),
            Status::kInvalidArgument);
  ProjectOptions bad_pose;
  bad_pose.pose = static_cast<Pose>(9);
  EXPECT_EQ(f.projector.project(std::vector<float>(60), {}, bad_pose, weights, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "pose 9")) << diag.message();
}

TEST(ModelKernel, InitRefusesSmallArenasAndNonOrthonormalModes) {
  auto contents = ssm::model::testing::small_model(10, 3, 11);
  std::vector<std::byte> bytes;
  ModelView view;
  Diagnostics diag;
  ASSERT_EQ(ssm::model::serialize_model(contents, &bytes, diag), Status::kOk);
  ASSERT_EQ(ssm::model::open_model_view(bytes, &view, diag), Status::kOk);
  std::vector<std::byte> block(ssm::model::Projector::workspace_bytes(view) / 2);
  ssm::Arena small(block.data(), block.size());
  ssm::model::Projector projector;
  EXPECT_EQ(projector.init(view, small, diag), Status::kOutOfMemory);
  EXPECT_TRUE(contains(diag.message(), "bytes needed")) << diag.message();
  EXPECT_EQ(small.used(), 0u);  // nothing kept on failure

  std::vector<float> scaled(contents.modes);
  for (float& x : scaled) {
    x *= 1.1f;  // still finite, no longer unit length
  }
  contents.modes = scaled;
  std::vector<std::byte> refused;
  EXPECT_EQ(ssm::model::serialize_model(contents, &refused, diag), Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "MODES are not orthonormal")) << diag.message();
  view.modes = scaled;  // a view made by other means than open_model_view
  std::vector<std::byte> enough(ssm::model::Projector::workspace_bytes(view));
  ssm::Arena arena(enough.data(), enough.size());
  EXPECT_EQ(projector.init(view, arena, diag), Status::kMalformed);
  EXPECT_TRUE(contains(diag.message(), "not orthonormal")) << diag.message();
}

// The kernel promise: after init, instance and every projection path run without the heap.
TEST(ModelKernel, InstanceAndProjectionAllocateNothing) {
  Fixture f(2000, 20, 12);
  std::mt19937_64 rng(13);
  const auto b = random_weights(f.view, rng);
  const Similarity t = random_similarity(rng);
  std::vector<float> points(6000);
  std::vector<float> weights(20);
  std::vector<uint32_t> few = {1, 50, 999, 1500, 1999};
  std::vector<float> few_points(15, 1.0f);
  std::vector<uint32_t> most;
  std::vector<float> most_points;
  for (uint32_t v = 0; v < 2000; v += 1) {
    if (v % 7 != 0) {
      most.push_back(v);
      most_points.insert(most_points.end(), {0.5f, 1.0f, 2.0f});
    }
  }
  ProjectOptions prior;
  prior.noise_variance = 1.0;
  ProjectOptions pose;
  pose.pose = Pose::kSimilarity;
  Projection projection;
  Diagnostics diag;

  ssm::test::AllocationCounter counter;
  for (int round = 0; round < 3; ++round) {
    ASSERT_EQ(ssm::model::model_instance(f.view, b, t, points, diag), Status::kOk);
    ASSERT_EQ(f.projector.project(points, {}, pose, weights, &projection, diag), Status::kOk);
    ASSERT_EQ(ssm::model::model_instance(f.view, b, {}, points, diag), Status::kOk);
    ASSERT_EQ(f.projector.project(points, {}, {}, weights, &projection, diag), Status::kOk);
    ASSERT_EQ(f.projector.project(few_points, few, prior, weights, &projection, diag), Status::kOk);
    ASSERT_EQ(f.projector.project(most_points, most, {}, weights, &projection, diag), Status::kOk);
    ASSERT_EQ(f.projector.project(few_points, few, {}, weights, &projection, diag),
              Status::kInvalidArgument);  // error paths too
  }
  EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
}

TEST(ModelKernel, PriorDensityAndSampling) {
  const std::vector<float> variances = {9, 4, 1};
  const std::vector<float> b = {3, -2, 0.5f};
  EXPECT_NEAR(ssm::model::mahalanobis_distance(variances, b), std::sqrt(1 + 1 + 0.25), 1e-12);
  constexpr double kTwoPi = 2 * std::numbers::pi;
  const double log_normaliser = std::log(kTwoPi * 9) + std::log(kTwoPi * 4) + std::log(kTwoPi);
  EXPECT_NEAR(ssm::model::log_density(variances, b), -0.5 * (2.25 + log_normaliser), 1e-12);
  EXPECT_NEAR(ssm::model::log_density(variances, {}), -0.5 * log_normaliser, 1e-12);
  // Sample variances within 4 standard errors (relative sqrt(2 / n)), means within 4 SE too.
  std::mt19937_64 rng(14);
  const int n = 20000;
  std::vector<double> sum(3, 0.0);
  std::vector<double> sum_squares(3, 0.0);
  std::vector<float> draw(3);
  for (int i = 0; i < n; ++i) {
    ssm::model::sample_weights(variances, rng, draw);
    for (int k = 0; k < 3; ++k) {
      sum[k] += draw[k];
      sum_squares[k] += double{draw[k]} * draw[k];
    }
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(sum[k] / n, 0.0, 4 * std::sqrt(variances[k] / n)) << k;
    EXPECT_NEAR(sum_squares[k] / n / variances[k], 1.0, 4 * std::sqrt(2.0 / n)) << k;
  }
}

}  // namespace
