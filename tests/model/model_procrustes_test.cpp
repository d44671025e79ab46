// Pairwise alignment against Eigen::umeyama, and generalized Procrustes analysis (Alg. 4.1).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "model/procrustes.h"
#include "model_test_support.h"

namespace {

using ssm::Diagnostics;
using ssm::Status;
using ssm::model::AffineTransform;
using ssm::model::TransformKind;
using ssm::model::testing::random_points;
using ssm::model::testing::random_rotation;

bool contains(const char* text, const std::string& fragment) {
  return std::string(text).find(fragment) != std::string::npos;
}

TEST(ModelProcrustes, PairMatchesEigenUmeyama) {
  std::mt19937_64 rng(7);
  for (int round = 0; round < 20; ++round) {
    const Eigen::Matrix3Xd source = random_points(50, rng, 10.0);
    const double scale = 0.5 + round * 0.1;
    const Eigen::Matrix3d rotation = random_rotation(rng);
    const Eigen::Vector3d translation(round, -2.0 * round, 3.0);
    // Noise so that the fit is not exact and the estimators' weighting matters.
    const Eigen::Matrix3Xd target =
        ((scale * rotation * source).colwise() + translation) + random_points(50, rng, 0.3);
    for (bool with_scale : {false, true}) {
      AffineTransform ours;
      Diagnostics diag;
      ASSERT_EQ(ssm::model::align_pair(
                    source, target, {},
                    with_scale ? TransformKind::kSimilarity : TransformKind::kRigid, &ours, diag),
                Status::kOk)
          << diag.message();
      const Eigen::Matrix4d eigen = Eigen::umeyama(source, target, with_scale);
      EXPECT_LT((ours.homogeneous() - eigen).cwiseAbs().maxCoeff(), 1e-9)
          << "round " << round << " with_scale " << with_scale;
    }
  }
}

TEST(ModelProcrustes, ReflectedTargetsGiveProperRotations) {
  std::mt19937_64 rng(11);
  const Eigen::Matrix3Xd source = random_points(30, rng, 5.0);
  const Eigen::Matrix3d mirror = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  const Eigen::Matrix3Xd target = random_rotation(rng) * mirror * source;
  for (TransformKind kind : {TransformKind::kRigid, TransformKind::kSimilarity}) {
    AffineTransform ours;
    Diagnostics diag;
    ASSERT_EQ(ssm::model::align_pair(source, target, {}, kind, &ours, diag), Status::kOk);
    const double scale = std::cbrt(ours.linear.determinant());
    EXPECT_GT(ours.linear.determinant(), 0) << "a reflection was returned";
    const Eigen::Matrix3d rotation = ours.linear / scale;
    EXPECT_LT((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    const Eigen::Matrix4d eigen =
        Eigen::umeyama(source, target, kind == TransformKind::kSimilarity);
    EXPECT_LT((ours.homogeneous() - eigen).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(ModelProcrustes, WeightsActLikeRepeatedPointsAndZeroWeightsAreIgnored) {
  std::mt19937_64 rng(3);
  const Eigen::Matrix3Xd source = random_points(40, rng, 8.0);
  const Eigen::Matrix3d rotation = random_rotation(rng);
  Eigen::Matrix3Xd target = ((1.3 * rotation * source).colwise() + Eigen::Vector3d(1, 2, 3)) +
                            random_points(40, rng, 0.2);
  // Zero-weight points may be anything: they must not move the result.
  std::vector<double> weights(40, 1.0);
  Eigen::Matrix3Xd corrupted = target;
  for (int j = 30; j < 40; ++j) {
    weights[j] = 0.0;
    corrupted.col(j) = Eigen::Vector3d(1e4, -1e4, 1e4);
  }
  Diagnostics diag;
  AffineTransform with_outliers;
  AffineTransform clean;
  ASSERT_EQ(ssm::model::align_pair(source, corrupted, weights, TransformKind::kSimilarity,
                                   &with_outliers, diag),
            Status::kOk);
  ASSERT_EQ(ssm::model::align_pair(source.leftCols(30), target.leftCols(30), {},
                                   TransformKind::kSimilarity, &clean, diag),
            Status::kOk);
  EXPECT_LT((with_outliers.homogeneous() - clean.homogeneous()).cwiseAbs().maxCoeff(), 1e-10);

  // Weight 3 on a point = that point three times, unweighted; checked against Eigen.
  std::vector<double> triple(40, 1.0);
  triple[0] = 3.0;
  Eigen::Matrix3Xd source_repeated(3, 42);
  Eigen::Matrix3Xd target_repeated(3, 42);
  source_repeated << source, source.col(0), source.col(0);
  target_repeated << target, target.col(0), target.col(0);
  AffineTransform weighted;
  ASSERT_EQ(
      ssm::model::align_pair(source, target, triple, TransformKind::kSimilarity, &weighted, diag),
      Status::kOk);
  EXPECT_LT((weighted.homogeneous() - Eigen::umeyama(source_repeated, target_repeated, true))
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
}

TEST(ModelProcrustes, AffineRecoversAnAffineMap) {
  std::mt19937_64 rng(5);
  const Eigen::Matrix3Xd source = random_points(25, rng, 4.0);
  Eigen::Matrix3d linear;
  linear << 1.2, 0.3, -0.1, 0.05, 0.8, 0.2, -0.3, 0.1, 1.5;
  const Eigen::Vector3d translation(5, -1, 2);
  const Eigen::Matrix3Xd target = (linear * source).colwise() + translation;
  AffineTransform ours;
  Diagnostics diag;
  ASSERT_EQ(ssm::model::align_pair(source, target, {}, TransformKind::kAffine, &ours, diag),
            Status::kOk);
  EXPECT_LT((ours.linear - linear).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((ours.translation - translation).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(ModelProcrustes, DegenerateAndInvalidPairsFailWithMessages) {
  std::mt19937_64 rng(9);
  const Eigen::Matrix3Xd points = random_points(10, rng, 1.0);
  AffineTransform out;
  Diagnostics diag;
  const Eigen::Matrix3Xd same_place = Eigen::Matrix3Xd::Constant(3, 10, 2.0);
  EXPECT_EQ(ssm::model::align_pair(same_place, points, {}, TransformKind::kSimilarity, &out, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "one place")) << diag.message();

  Eigen::Matrix3Xd planar = points;
  planar.row(2).setZero();
  EXPECT_EQ(ssm::model::align_pair(planar, points, {}, TransformKind::kAffine, &out, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "coplanar")) << diag.message();
  // Rigid alignment of planar points is fine.
  EXPECT_EQ(ssm::model::align_pair(planar, points, {}, TransformKind::kRigid, &out, diag),
            Status::kOk);

  EXPECT_EQ(
      ssm::model::align_pair(points, points.leftCols(9), {}, TransformKind::kRigid, &out, diag),
      Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "10 source points but 9 target points")) << diag.message();

  std::vector<double> weights(10, 1.0);
  weights[4] = -1;
  EXPECT_EQ(ssm::model::align_pair(points, points, weights, TransformKind::kRigid, &out, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "weight 4 is -1")) << diag.message();
  EXPECT_EQ(ssm::model::align_pair(points, points, std::vector<double>(10, 0.0),
                                   TransformKind::kRigid, &out, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "sum to 0")) << diag.message();
  EXPECT_EQ(ssm::model::align_pair(points, points, std::vector<double>(3, 1.0),
                                   TransformKind::kRigid, &out, diag),
            Status::kInvalidArgument);

  Eigen::Matrix3Xd with_nan = points;
  with_nan(1, 3) = NAN;
  EXPECT_EQ(ssm::model::align_pair(points, with_nan, {}, TransformKind::kRigid, &out, diag),
            Status::kNonFinite);
  EXPECT_TRUE(contains(diag.message(), "target")) << diag.message();
}

// n copies of one shape under random similarity transforms.
std::vector<Eigen::Matrix3Xd> transformed_copies(const Eigen::Matrix3Xd& base, size_t n,
                                                 std::mt19937_64& rng) {
  std::uniform_real_distribution<double> scale(0.5, 2.0);
  std::vector<Eigen::Matrix3Xd> shapes;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d translation = random_points(1, rng, 100.0).col(0);
    shapes.push_back((scale(rng) * random_rotation(rng) * base).colwise() + translation);
  }
  return shapes;
}

double rms_radius(const Eigen::Matrix3Xd& points) {
  const Eigen::Vector3d centroid = points.rowwise().mean();
  return std::sqrt((points.colwise() - centroid).colwise().squaredNorm().mean());
}

TEST(ModelProcrustes, GpaAlignsTransformedCopiesExactly) {
  std::mt19937_64 rng(21);
  const Eigen::Matrix3Xd base = random_points(60, rng, 20.0);
  const auto shapes = transformed_copies(base, 8, rng);
  ssm::model::ProcrustesOptions options;
  ssm::model::ProcrustesResult result;
  Diagnostics diag;
  ASSERT_EQ(ssm::model::generalized_procrustes(shapes, options, &result, diag), Status::kOk)
      << diag.message();
  EXPECT_TRUE(result.converged);
  EXPECT_LE(result.iterations, 5);
  for (const auto& aligned : result.aligned) {
    EXPECT_LT((aligned - result.mean).cwiseAbs().maxCoeff(), 1e-9 * 20);
  }
  double average_radius = 0;
  for (const auto& shape : shapes) {
    average_radius += rms_radius(shape) / static_cast<double>(shapes.size());
  }
  EXPECT_NEAR(rms_radius(result.mean), average_radius, 1e-9 * average_radius);
  EXPECT_LT(result.mean.rowwise().mean().norm(), 1e-9);
  for (size_t i = 0; i < shapes.size(); ++i) {
    EXPECT_LT((result.transforms[i].apply(shapes[i]) - result.aligned[i]).cwiseAbs().maxCoeff(),
              1e-12 * 1e3);
  }
}

// Aligning again after moving every input by its own similarity gives the same aligned shapes,
// up to one global similarity (the gauge): GPA depends on shape, not on pose.
TEST(ModelProcrustes, GpaIsInvariantToThePosesOfTheInputs) {
  const auto population = ssm::model::testing::gaussian_population(80, 12, {25, 9, 4}, 0.1, 31);
  std::mt19937_64 rng(32);
  std::vector<Eigen::Matrix3Xd> moved;
  std::uniform_real_distribution<double> scale(0.7, 1.4);
  for (const auto& shape : population.shapes) {
    moved.push_back((scale(rng) * random_rotation(rng) * shape).colwise() +
                    random_points(1, rng, 50.0).col(0));
  }
  for (TransformKind kind : {TransformKind::kRigid, TransformKind::kSimilarity}) {
    if (kind == TransformKind::kRigid) {
      // Rigid alignment cannot undo scale: move by rotations and translations only.
      moved.clear();
      for (const auto& shape : population.shapes) {
        moved.push_back((random_rotation(rng) * shape).colwise() +
                        random_points(1, rng, 50.0).col(0));
      }
    }
    ssm::model::ProcrustesOptions options;
    options.kind = kind;
    ssm::model::ProcrustesResult first;
    ssm::model::ProcrustesResult second;
    Diagnostics diag;
    ASSERT_EQ(ssm::model::generalized_procrustes(population.shapes, options, &first, diag),
              Status::kOk)
        << diag.message();
    ASSERT_EQ(ssm::model::generalized_procrustes(moved, options, &second, diag), Status::kOk)
        << diag.message();
    AffineTransform gauge;
    ASSERT_EQ(ssm::model::align_pair(second.mean, first.mean, {}, TransformKind::kSimilarity,
                                     &gauge, diag),
              Status::kOk);
    for (size_t i = 0; i < population.shapes.size(); ++i) {
      EXPECT_LT((gauge.apply(second.aligned[i]) - first.aligned[i]).cwiseAbs().maxCoeff(), 1e-6)
          << ssm::model::transform_kind_name(kind) << " shape " << i;
    }
  }
}

TEST(ModelProcrustes, GpaMeanNeitherDriftsNorShrinksWithMoreIterations) {
  const auto population = ssm::model::testing::gaussian_population(50, 10, {30, 10}, 0.5, 41);
  for (TransformKind kind :
       {TransformKind::kRigid, TransformKind::kSimilarity, TransformKind::kAffine}) {
    ssm::model::ProcrustesOptions options;
    options.kind = kind;
    options.tolerance = 1e-300;  // never met: run exactly max_iterations
    ssm::model::ProcrustesResult short_run;
    ssm::model::ProcrustesResult long_run;
    Diagnostics diag;
    options.max_iterations = 10;
    EXPECT_EQ(ssm::model::generalized_procrustes(population.shapes, options, &short_run, diag),
              Status::kNotConverged);
    EXPECT_TRUE(contains(diag.message(), "after 10 iterations")) << diag.message();
    options.max_iterations = 60;
    EXPECT_EQ(ssm::model::generalized_procrustes(population.shapes, options, &long_run, diag),
              Status::kNotConverged);
    const char* name = ssm::model::transform_kind_name(kind);
    EXPECT_LT((short_run.mean - long_run.mean).cwiseAbs().maxCoeff(), 1e-6) << name;
    EXPECT_NEAR(rms_radius(long_run.mean), rms_radius(short_run.mean), 1e-9) << name;
    EXPECT_LT(long_run.mean.rowwise().mean().norm(), 1e-9) << name;
    // The orientation stays that of the reference shape (no rotation drift).
    AffineTransform to_reference;
    ASSERT_EQ(ssm::model::align_pair(long_run.mean, population.shapes[0], {}, TransformKind::kRigid,
                                     &to_reference, diag),
              Status::kOk);
    const double angle = std::acos(std::clamp((to_reference.linear.trace() - 1) / 2, -1.0, 1.0));
    EXPECT_LT(angle, 0.05) << name;
    if (kind == TransformKind::kRigid) {
      // Rigid normalisation keeps eq. 4.6 monotone.
      for (size_t i = 1; i < long_run.cost.size(); ++i) {
        EXPECT_LE(long_run.cost[i], long_run.cost[i - 1] * (1 + 1e-12)) << "iteration " << i;
      }
    }
    if (kind == TransformKind::kAffine) {
      // The mean keeps the reference's second moment (up to rotation): its eigenvalues.
      const auto moments = [](const Eigen::Matrix3Xd& p) {
        const Eigen::Matrix3Xd c = p.colwise() - p.rowwise().mean();
        return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(c * c.transpose() /
                                                              static_cast<double>(c.cols()))
            .eigenvalues()
            .eval();
      };
      EXPECT_LT((moments(long_run.mean) - moments(population.shapes[0])).cwiseAbs().maxCoeff(),
                1e-9 * moments(population.shapes[0]).maxCoeff());
    }
  }
}

TEST(ModelProcrustes, AffineGpaAlignsAffineCopies) {
  std::mt19937_64 rng(51);
  const Eigen::Matrix3Xd base = random_points(40, rng, 10.0);
  std::vector<Eigen::Matrix3Xd> shapes;
  std::uniform_real_distribution<double> entry(-0.3, 0.3);
  for (int i = 0; i < 6; ++i) {
    Eigen::Matrix3d linear = Eigen::Matrix3d::Identity();
    for (int e = 0; e < 9; ++e) {
      linear.data()[e] += entry(rng);
    }
    shapes.push_back((linear * base).colwise() + Eigen::Vector3d(i, 2 * i, -i));
  }
  ssm::model::ProcrustesOptions options;
  options.kind = TransformKind::kAffine;
  ssm::model::ProcrustesResult result;
  Diagnostics diag;
  ASSERT_EQ(ssm::model::generalized_procrustes(shapes, options, &result, diag), Status::kOk)
      << diag.message();
  for (const auto& aligned : result.aligned) {
    EXPECT_LT((aligned - result.mean).cwiseAbs().maxCoeff(), 1e-8);
  }
}

TEST(ModelProcrustes, GpaWeightsIgnoreZeroWeightPoints) {
  auto population = ssm::model::testing::gaussian_population(40, 8, {16, 4}, 0.1, 61);
  std::vector<double> weights(40, 1.0);
  auto corrupted = population.shapes;
  for (auto& shape : corrupted) {
    for (int j = 35; j < 40; ++j) {
      weights[j] = 0;
      shape.col(j) += Eigen::Vector3d(500, -300, 800);
    }
  }
  std::vector<Eigen::Matrix3Xd> kept;
  for (const auto& shape : population.shapes) {
    kept.push_back(shape.leftCols(35));
  }
  ssm::model::ProcrustesOptions weighted;
  weighted.weights = weights;
  ssm::model::ProcrustesResult with_zero_weights;
  ssm::model::ProcrustesResult without_points;
  Diagnostics diag;
  ASSERT_EQ(ssm::model::generalized_procrustes(corrupted, weighted, &with_zero_weights, diag),
            Status::kOk)
      << diag.message();
  ASSERT_EQ(ssm::model::generalized_procrustes(kept, {}, &without_points, diag), Status::kOk);
  for (size_t i = 0; i < kept.size(); ++i) {
    EXPECT_LT((with_zero_weights.aligned[i].leftCols(35) - without_points.aligned[i])
                  .cwiseAbs()
                  .maxCoeff(),
              1e-7);
  }
}

TEST(ModelProcrustes, GpaRejectsInvalidInputWithMessages) {
  std::mt19937_64 rng(71);
  std::vector<Eigen::Matrix3Xd> shapes = {random_points(10, rng, 1), random_points(10, rng, 1),
                                          random_points(9, rng, 1)};
  ssm::model::ProcrustesResult result;
  Diagnostics diag;
  EXPECT_EQ(ssm::model::generalized_procrustes(shapes, {}, &result, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "shape 2 has 9 points")) << diag.message();
  shapes.pop_back();
  EXPECT_EQ(ssm::model::generalized_procrustes(std::span(shapes).first(1), {}, &result, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "at least 2 shapes")) << diag.message();
  ssm::model::ProcrustesOptions options;
  options.reference = 5;
  EXPECT_EQ(ssm::model::generalized_procrustes(shapes, options, &result, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "reference shape 5")) << diag.message();
  options = {};
  options.tolerance = NAN;
  EXPECT_EQ(ssm::model::generalized_procrustes(shapes, options, &result, diag),
            Status::kInvalidArgument);
  shapes[1](0, 0) = INFINITY;
  EXPECT_EQ(ssm::model::generalized_procrustes(shapes, {}, &result, diag), Status::kNonFinite);
  EXPECT_TRUE(contains(diag.message(), "shape 1")) << diag.message();
}

}  // namespace
