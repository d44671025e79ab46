// Model quality (Sec. 4.3.1) against oracles: exact recovery where the model spans the
// population, compactness from the variances, specificity by its brute-force definition, and
// the reason for surface distances (sliding along the surface is not a shape error).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "model/model_builder.h"
#include "model/model_quality.h"
#include "model/shape_model.h"
#include "model_test_support.h"
#include "support/analytic_meshes.h"

namespace ssm::model {
namespace {

using testing::random_rotation;

// An ellipsoid (icosphere level 2 of radius 50, 162 vertices, axes scaled by 1.2, 0.9, 0.75 so
// that its pose is well defined) deformed by three smooth modes: stretch along x, along y, and a
// bump around +z. Synthetic: the true distribution is known.
struct SpherePopulation {
  std::vector<uint32_t> triangles;
  Eigen::VectorXd mean;
  Eigen::MatrixXd modes;  // 3m x 3, orthonormal
  std::vector<Eigen::Matrix3Xd> shapes;
};

SpherePopulation sphere_population(size_t count, uint64_t seed, bool random_pose) {
  const ssm::test::SimpleMesh sphere = ssm::test::icosphere(2, 50.0);
  SpherePopulation out;
  out.triangles = sphere.triangles;
  const Eigen::Index m = sphere.vertex_count();
  const Eigen::Matrix3Xd base =
      Eigen::Vector3d(1.2, 0.9, 0.75).asDiagonal() *
      Eigen::Map<const Eigen::Matrix3Xf>(sphere.positions.data(), 3, m).cast<double>();
  out.mean = Eigen::Map<const Eigen::VectorXd>(base.data(), 3 * m);
  Eigen::MatrixXd fields(3 * m, 3);
  for (Eigen::Index j = 0; j < m; ++j) {
    const Eigen::Vector3d p = base.col(j).normalized();
    fields.block<3, 1>(3 * j, 0) = Eigen::Vector3d(p.x(), 0, 0);
    fields.block<3, 1>(3 * j, 1) = Eigen::Vector3d(0, p.y(), 0);
    fields.block<3, 1>(3 * j, 2) = std::exp(-4 * (1 - p.z())) * p;
  }
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(fields);
  out.modes = qr.householderQ() * Eigen::MatrixXd::Identity(3 * m, 3);
  const double sd[3] = {40.0, 25.0, 15.0};
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  for (size_t i = 0; i < count; ++i) {
    Eigen::VectorXd shape = out.mean;
    for (int k = 0; k < 3; ++k) shape += sd[k] * normal(rng) * out.modes.col(k);
    Eigen::Matrix3Xd points = Eigen::Map<const Eigen::Matrix3Xd>(shape.data(), 3, m);
    if (random_pose) {
      const double scale = 0.8 + 0.4 * std::uniform_real_distribution<double>()(rng);
      const Eigen::Vector3d shift(normal(rng) * 20, normal(rng) * 20, normal(rng) * 20);
      points = ((scale * random_rotation(rng)) * points).colwise() + shift;
    }
    out.shapes.push_back(points);
  }
  return out;
}

struct BuiltModel {
  std::vector<std::byte> bytes;
  ModelView view;
};

BuiltModel build(const std::vector<Eigen::Matrix3Xd>& shapes,
                 const std::vector<uint32_t>& triangles, bool align = true) {
  BuildOptions options;
  options.align = align;
  ModelContents contents;
  Diagnostics diag;
  BuiltModel out;
  EXPECT_EQ(build_model(shapes, triangles, options, &contents, nullptr, diag), Status::kOk)
      << diag.message();
  EXPECT_EQ(serialize_model(contents, &out.bytes, diag), Status::kOk) << diag.message();
  EXPECT_EQ(open_model_view(out.bytes, &out.view, diag), Status::kOk) << diag.message();
  return out;
}

TEST(ModelQuality, FitRecoversAShapeTheModelCanRepresent) {
  std::mt19937_64 rng(7);
  const SpherePopulation population = sphere_population(1, 3, false);
  const Eigen::Index m = population.mean.size() / 3;
  const Eigen::Vector3d b_true(30.0, -12.0, 8.0);
  const Eigen::VectorXd inside = population.mean + population.modes * b_true;
  const Eigen::Matrix3Xd local = Eigen::Map<const Eigen::Matrix3Xd>(inside.data(), 3, m);
  for (TransformKind kind :
       {TransformKind::kRigid, TransformKind::kSimilarity, TransformKind::kAffine}) {
    Eigen::Matrix3d linear = random_rotation(rng);
    if (kind == TransformKind::kSimilarity) linear *= 1.7;
    if (kind == TransformKind::kAffine)
      linear = linear * Eigen::Vector3d(1.3, 0.9, 1.1).asDiagonal();
    const Eigen::Matrix3Xd target = (linear * local).colwise() + Eigen::Vector3d(5, -40, 12);
    Eigen::Matrix3Xd fitted;
    Eigen::VectorXd b;
    Diagnostics diag;
    ASSERT_EQ(fit_model_to_shape(population.mean, population.modes, target, true, kind, &fitted, &b,
                                 diag),
              Status::kOk)
        << diag.message();
    EXPECT_LT((fitted - target).cwiseAbs().maxCoeff(), 1e-6) << transform_kind_name(kind);
    if (kind != TransformKind::kAffine) {  // affine absorbs the two stretch modes' directions
      EXPECT_LT((b - b_true).norm(), 1e-6) << transform_kind_name(kind);
    }
  }
}

TEST(ModelQuality, LeaveOneOutIsExactOnceTheModesSpanThePopulation) {
  // Shapes in one frame, no alignment: the population is exactly three-dimensional, and every
  // leave-one-out model of 9 shapes spans it, so three modes reproduce the left-out shape
  // exactly - by both measures.
  const SpherePopulation population = sphere_population(10, 11, false);
  const BuiltModel model = build(population.shapes, population.triangles, false);
  QualityOptions options;
  options.align = false;
  options.specificity_samples = 5;
  QualityReport report;
  Diagnostics diag;
  ASSERT_EQ(evaluate_model_quality(model.view, population.shapes, options, &report, diag),
            Status::kOk)
      << diag.message();
  ASSERT_EQ(report.generalization.size(), 8u);  // n - 2 modes in each leave-one-out model
  const double size = 50;
  EXPECT_GT(report.generalization[0].point_mean, 1e-2 * size);
  EXPECT_GT(report.generalization[1].point_mean, 1e-3 * size);
  for (size_t c = 2; c < report.generalization.size(); ++c) {
    EXPECT_LT(report.generalization[c].point_mean, 1e-5 * size) << c;
    EXPECT_LT(report.generalization[c].surface_mean, 1e-4 * size) << c;
  }
  for (size_t c = 1; c < report.generalization.size(); ++c) {
    EXPECT_LE(report.generalization[c].point_mean, report.generalization[c - 1].point_mean + 1e-9);
  }
  EXPECT_GT(report.generalization[0].surface_mean, 0.0);
  EXPECT_LE(report.generalization[0].surface_mean, report.generalization[0].point_mean);
}

TEST(ModelQuality, LeaveOneOutWithPosesMeasuresInTheShapesOwnFrame) {
  // The same kind of population in random similarity poses. Size normalisation by Procrustes
  // makes the aligned population slightly non-linear (a stretch changes the RMS size), so
  // three modes are no longer exact, but nearly: far below the one-mode error.
  const SpherePopulation population = sphere_population(10, 11, true);
  const BuiltModel model = build(population.shapes, population.triangles);
  QualityOptions options;
  options.specificity_samples = 5;
  options.mode_counts = {1, 3};
  QualityReport report;
  Diagnostics diag;
  ASSERT_EQ(evaluate_model_quality(model.view, population.shapes, options, &report, diag),
            Status::kOk)
      << diag.message();
  ASSERT_EQ(report.generalization.size(), 2u);
  EXPECT_GT(report.generalization[0].point_mean, 1.0);
  EXPECT_LT(report.generalization[1].point_mean, 0.05 * report.generalization[0].point_mean);
  EXPECT_LT(report.generalization[1].point_mean, 2e-3 * 50);
}

TEST(ModelQuality, CompactnessIsTheCumulativeVarianceFraction) {
  const SpherePopulation population = sphere_population(8, 5, true);
  const BuiltModel model = build(population.shapes, population.triangles);
  QualityOptions options;
  options.specificity_samples = 2;
  options.surface_distances = false;
  options.mode_counts = {1, 3};
  QualityReport report;
  Diagnostics diag;
  ASSERT_EQ(evaluate_model_quality(model.view, population.shapes, options, &report, diag),
            Status::kOk)
      << diag.message();
  ASSERT_EQ(report.compactness.size(), model.view.mode_count);
  double sum = 0;
  for (size_t k = 0; k < report.compactness.size(); ++k) {
    sum += model.view.variances[k];
    EXPECT_NEAR(report.compactness[k], sum / model.view.total_variance, 1e-12);
  }
  EXPECT_NEAR(report.compactness.back(), 1.0, 1e-5);  // all modes kept
  EXPECT_GT(report.compactness[2], 0.999);            // three modes hold the population
  ASSERT_EQ(report.generalization.size(), 2u);
  EXPECT_EQ(report.generalization[1].modes, 3u);
  EXPECT_FALSE(report.has_surface_distances);
}

TEST(ModelQuality, SpecificityFollowsItsDefinition) {
  const SpherePopulation population = sphere_population(9, 21, true);
  const BuiltModel model = build(population.shapes, population.triangles);
  QualityOptions options;
  options.specificity_samples = 20;
  options.mode_counts = {2};
  options.seed = 99;
  options.specificity_candidates = 9;  // all shapes: the exact nearest by surface distance
  QualityReport all;
  Diagnostics diag;
  ASSERT_EQ(evaluate_model_quality(model.view, population.shapes, options, &all, diag), Status::kOk)
      << diag.message();
  options.specificity_candidates = 1;
  QualityReport one;
  ASSERT_EQ(evaluate_model_quality(model.view, population.shapes, options, &one, diag), Status::kOk)
      << diag.message();

  // Brute force: the same samples (same seed), every training shape aligned to the mean.
  const Eigen::Index m = model.view.point_count;
  const Eigen::VectorXd mean =
      Eigen::Map<const Eigen::VectorXf>(model.view.mean.data(), 3 * m).cast<double>();
  const Eigen::Matrix3Xd mean_points = Eigen::Map<const Eigen::Matrix3Xd>(mean.data(), 3, m);
  std::vector<Eigen::Matrix3Xd> aligned;
  for (const auto& shape : population.shapes) {
    AffineTransform transform;
    ASSERT_EQ(align_pair(shape, mean_points, {}, TransformKind::kSimilarity, &transform, diag),
              Status::kOk);
    aligned.push_back(transform.apply(shape));
  }
  std::mt19937_64 rng(99);
  std::vector<double> nearest;
  std::vector<float> b(2);
  for (int s = 0; s < 20; ++s) {
    sample_weights(model.view.variances.subspan(0, 2), rng, b);
    Eigen::VectorXd sample = mean;
    for (int k = 0; k < 2; ++k) {
      for (Eigen::Index r = 0; r < 3 * m; ++r) {
        sample(r) += static_cast<double>(model.view.modes[k * 3 * m + r]) * b[k];
      }
    }
    const Eigen::Matrix3Xd points = Eigen::Map<const Eigen::Matrix3Xd>(sample.data(), 3, m);
    double best = INFINITY;
    for (const auto& shape : aligned)
      best = std::min(best, (points - shape).colwise().norm().mean());
    nearest.push_back(best);
  }
  double mean_nearest = 0;
  for (double v : nearest) mean_nearest += v / 20;
  ASSERT_EQ(all.specificity.size(), 1u);
  EXPECT_NEAR(all.specificity[0].point_mean, mean_nearest, 1e-6 * mean_nearest);
  EXPECT_EQ(one.specificity[0].point_mean, all.specificity[0].point_mean);
  // The minimum over more candidates can only be smaller.
  EXPECT_LE(all.specificity[0].surface_mean, one.specificity[0].surface_mean + 1e-12);
  EXPECT_GT(all.specificity[0].surface_mean, 0.0);
}

TEST(ModelQuality, SurfaceDistanceDoesNotCountSlidingAlongTheSurface) {
  // The same sphere with its vertices slid tangentially by a random amount per shape: a
  // miscorrespondence, not a shape change. Point-to-point error sees the sliding; the surface
  // distance sees only the chordal error of the slid vertices.
  const ssm::test::SimpleMesh sphere = ssm::test::icosphere(3, 50.0);
  const Eigen::Index m = sphere.vertex_count();
  const Eigen::Matrix3Xd base =
      Eigen::Map<const Eigen::Matrix3Xf>(sphere.positions.data(), 3, m).cast<double>();
  std::mt19937_64 rng(4);
  std::normal_distribution<double> normal;
  std::vector<Eigen::Matrix3Xd> shapes;
  for (int i = 0; i < 8; ++i) {
    Eigen::Matrix3Xd slid = base;
    for (Eigen::Index j = 0; j < m; ++j) {
      const Eigen::Vector3d axis =
          Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
      slid.col(j) = Eigen::AngleAxisd(0.03 * normal(rng), axis) * base.col(j);
    }
    shapes.push_back(slid);
  }
  const BuiltModel model = build(shapes, sphere.triangles);
  QualityOptions options;
  options.mode_counts = {1};
  options.specificity_samples = 3;
  QualityReport report;
  Diagnostics diag;
  ASSERT_EQ(evaluate_model_quality(model.view, shapes, options, &report, diag), Status::kOk)
      << diag.message();
  const QualityPoint& g = report.generalization[0];
  EXPECT_GT(g.point_mean, 0.5);  // ~ 50 mm * 0.03 rad * sqrt(2/3)... of sliding
  EXPECT_LT(g.surface_mean, 0.25 * g.point_mean);
}

TEST(ModelQuality, BadInputIsRefusedWithAReason) {
  const SpherePopulation population = sphere_population(4, 1, false);
  const BuiltModel model = build(population.shapes, population.triangles);
  QualityReport report;
  Diagnostics diag;
  QualityOptions options;
  std::vector<Eigen::Matrix3Xd> two(population.shapes.begin(), population.shapes.begin() + 2);
  EXPECT_EQ(evaluate_model_quality(model.view, two, options, &report, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("at least 3"), std::string::npos);

  std::vector<Eigen::Matrix3Xd> shapes = population.shapes;
  const Eigen::Matrix3Xd shorter = shapes[2].leftCols(10);  // (a block of itself would alias)
  shapes[2] = shorter;
  EXPECT_EQ(evaluate_model_quality(model.view, shapes, options, &report, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("shape 2"), std::string::npos);

  shapes = population.shapes;
  shapes[1](0, 5) = NAN;
  EXPECT_EQ(evaluate_model_quality(model.view, shapes, options, &report, diag), Status::kNonFinite);

  options.mode_counts = {2, 1};
  EXPECT_EQ(evaluate_model_quality(model.view, population.shapes, options, &report, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("ascending"), std::string::npos);

  options.mode_counts = {};
  options.specificity_samples = 0;
  EXPECT_EQ(evaluate_model_quality(model.view, population.shapes, options, &report, diag),
            Status::kInvalidArgument);
}

}  // namespace
}  // namespace ssm::model
