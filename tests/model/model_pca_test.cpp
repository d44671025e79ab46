// PCA (Alg. 4.2): recovery of a known Gaussian shape distribution, the Gram route (eq. 4.9)
// against the direct route, and mode selection at an exact variance threshold.
#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>
#include <string>
#include <vector>

#include "model/model_builder.h"
#include "model/pca.h"
#include "model_test_support.h"

namespace {

using ssm::Diagnostics;
using ssm::Status;
using ssm::model::PcaOptions;
using ssm::model::PcaResult;
using ssm::model::PcaRoute;

bool contains(const char* text, const std::string& fragment) {
  return std::string(text).find(fragment) != std::string::npos;
}

// Variances and mode subspaces recovered within sampling error. With n samples a sample
// variance has relative standard error sqrt(2 / (n - 1)); we allow 4 of them. The angle between
// an estimated and a true mode is of order sqrt(l_k l_j / (n (l_k - l_j)^2)) (< 0.03 rad here),
// so |cos| > 0.995 is 3-4 standard errors away.
TEST(ModelPca, RecoversAKnownGaussianShapeDistribution) {
  const std::vector<double> variances = {400, 100, 36, 16, 4};
  const size_t n = 2000;
  const double noise_sd = 0.05;
  const auto population = ssm::model::testing::gaussian_population(100, n, variances, noise_sd, 1);
  const Eigen::MatrixXd columns = ssm::model::shapes_as_columns(population.shapes);
  PcaOptions options;
  options.max_modes = 8;
  PcaResult result;
  Diagnostics diag;
  ASSERT_EQ(ssm::model::principal_components(columns, options, &result, diag), Status::kOk)
      << diag.message();
  EXPECT_EQ(result.route, PcaRoute::kDirect);  // 3m = 300 < n = 2000
  ASSERT_EQ(result.variances.size(), 8);
  const double relative_tolerance = 4 * std::sqrt(2.0 / (n - 1));
  for (size_t k = 0; k < variances.size(); ++k) {
    EXPECT_NEAR(result.variances(k) / variances[k], 1.0, relative_tolerance) << "mode " << k;
    const double cosine = std::fabs(result.modes.col(k).dot(population.modes.col(k)));
    EXPECT_GT(cosine, 0.995) << "mode " << k;
  }
  // The remaining modes are the isotropic noise: variance noise_sd^2 (up to the spread of the
  // largest of 295 noise eigenvalues, well below 3x).
  for (Eigen::Index k = 5; k < 8; ++k) {
    EXPECT_LT(result.variances(k), 3 * noise_sd * noise_sd) << "mode " << k;
  }
  // The 5-mode subspace: sum of squared cosines of the principal angles.
  const double captured = (population.modes.transpose() * result.modes.leftCols(5)).squaredNorm();
  EXPECT_GT(captured, 5 - 0.02);
  // The mean: E|mean_hat - mean|^2 = trace(C) / n; allow 3x.
  const double expected_error = (result.total_variance) / static_cast<double>(n);
  EXPECT_LT((result.mean - population.mean).squaredNorm(), 3 * expected_error);
}

void expect_routes_agree(Eigen::Index points, size_t shapes, uint64_t seed) {
  const auto population =
      ssm::model::testing::gaussian_population(points, shapes, {50, 20, 10, 5, 2}, 0.5, seed);
  const Eigen::MatrixXd columns = ssm::model::shapes_as_columns(population.shapes);
  PcaOptions options;
  PcaResult gram;
  PcaResult direct;
  Diagnostics diag;
  options.route = PcaRoute::kGram;
  ASSERT_EQ(ssm::model::principal_components(columns, options, &gram, diag), Status::kOk)
      << diag.message();
  options.route = PcaRoute::kDirect;
  ASSERT_EQ(ssm::model::principal_components(columns, options, &direct, diag), Status::kOk)
      << diag.message();
  EXPECT_EQ(gram.route, PcaRoute::kGram);
  EXPECT_EQ(direct.route, PcaRoute::kDirect);
  ASSERT_EQ(gram.variances.size(), direct.variances.size());
  EXPECT_EQ(gram.rank, std::min<size_t>(shapes - 1, 3 * points));
  for (Eigen::Index k = 0; k < gram.variances.size(); ++k) {
    EXPECT_NEAR(gram.variances(k), direct.variances(k), 1e-5 * direct.variances(0)) << "mode " << k;
    EXPECT_LT((gram.modes.col(k) - direct.modes.col(k)).cwiseAbs().maxCoeff(), 1e-5)
        << "mode " << k;
  }
  EXPECT_NEAR(gram.total_variance, direct.total_variance, 1e-12 * direct.total_variance);
}

TEST(ModelPca, GramAndDirectRoutesAgree) {
  expect_routes_agree(20, 80, 2);  // 3m = 60 < n: direct is the natural route
  expect_routes_agree(40, 50, 3);  // 3m = 120 > n: Gram is the natural route
  // And the automatic choice follows 3m > n.
  const auto population = ssm::model::testing::gaussian_population(40, 50, {5, 1}, 0.1, 4);
  PcaResult result;
  Diagnostics diag;
  ASSERT_EQ(ssm::model::principal_components(ssm::model::shapes_as_columns(population.shapes), {},
                                             &result, diag),
            Status::kOk);
  EXPECT_EQ(result.route, PcaRoute::kGram);
}

TEST(ModelPca, ModesAreOrthonormalSortedAndReconstructTheTrainingSet) {
  const auto population = ssm::model::testing::gaussian_population(30, 12, {9, 4, 1}, 0.3, 5);
  const Eigen::MatrixXd columns = ssm::model::shapes_as_columns(population.shapes);
  PcaResult result;
  Diagnostics diag;
  ASSERT_EQ(ssm::model::principal_components(columns, {}, &result, diag), Status::kOk);
  const Eigen::Index d = result.variances.size();
  EXPECT_EQ(d, 11);  // n - 1
  EXPECT_LT((result.modes.transpose() * result.modes - Eigen::MatrixXd::Identity(d, d))
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
  for (Eigen::Index k = 1; k < d; ++k) {
    EXPECT_GE(result.variances(k - 1), result.variances(k));
  }
  EXPECT_NEAR(result.variances.sum(), result.total_variance, 1e-10 * result.total_variance);
  // With all modes, eq. 4.11 reproduces every training shape exactly.
  for (Eigen::Index i = 0; i < columns.cols(); ++i) {
    const Eigen::VectorXd b = result.modes.transpose() * (columns.col(i) - result.mean);
    EXPECT_LT((result.mean + result.modes * b - columns.col(i)).cwiseAbs().maxCoeff(), 1e-9);
  }
  // Cross-check the variances against an SVD of the deviations: sigma_k^2 / (n - 1).
  const Eigen::MatrixXd deviations = columns.colwise() - result.mean;
  Eigen::BDCSVD<Eigen::MatrixXd> svd(deviations);
  for (Eigen::Index k = 0; k < d; ++k) {
    const double sigma = svd.singularValues()(k);
    EXPECT_NEAR(result.variances(k), sigma * sigma / 11.0, 1e-9 * result.variances(0));
  }
}

TEST(ModelPca, ModeCountAtAnExactThresholdIsNotOffByOne) {
  const std::vector<double> variances = {4, 2, 1, 1};
  // Cumulative fractions: 0.5, 0.75, 0.875, 1.
  EXPECT_EQ(ssm::model::choose_mode_count(variances, 8, 0, 0.5), 1u);
  EXPECT_EQ(ssm::model::choose_mode_count(variances, 8, 0, 0.75), 2u);
  EXPECT_EQ(ssm::model::choose_mode_count(variances, 8, 0, 0.7500001), 3u);
  EXPECT_EQ(ssm::model::choose_mode_count(variances, 8, 0, 0.7499999), 2u);
  EXPECT_EQ(ssm::model::choose_mode_count(variances, 8, 0, 0.875), 3u);
  EXPECT_EQ(ssm::model::choose_mode_count(variances, 8, 0, 1.0), 4u);
  EXPECT_EQ(ssm::model::choose_mode_count(variances, 8, 0, 1e-9), 1u);
  EXPECT_EQ(ssm::model::choose_mode_count(variances, 8, 1, 0.75), 1u);
  EXPECT_EQ(ssm::model::choose_mode_count(variances, 8, 3, 1.0), 3u);
  // A total larger than the listed variances (modes dropped as rank-deficient): all of them.
  EXPECT_EQ(ssm::model::choose_mode_count(variances, 10, 0, 1.0), 4u);

  // The same thresholds through PCA, on data built to have variances exactly 4, 2, 1, 1:
  // deviations U diag(s) V^T with V orthogonal to the all-ones vector (zero-mean columns).
  const Eigen::Index n = 6;
  std::mt19937_64 rng(6);
  const Eigen::MatrixXd u = ssm::model::testing::random_orthonormal(12, 4, rng);
  const Eigen::MatrixXd centred_basis = ssm::model::testing::random_orthonormal(n, 5, rng);
  Eigen::MatrixXd with_ones(n, 5);
  with_ones.col(0) = Eigen::VectorXd::Ones(n) / std::sqrt(double(n));
  with_ones.rightCols(4) = centred_basis.leftCols(4);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(with_ones);
  const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(n, 5);
  const Eigen::MatrixXd v = q.rightCols(4);  // orthonormal, orthogonal to the ones vector
  const Eigen::Vector4d s = (Eigen::Vector4d(4, 2, 1, 1) * double(n - 1)).cwiseSqrt();
  Eigen::MatrixXd shapes = u * s.asDiagonal() * v.transpose();
  shapes.colwise() += Eigen::VectorXd::LinSpaced(12, -3, 5);
  const struct {
    double fraction;
    Eigen::Index modes;
  } cases[] = {{0.5, 1}, {0.75, 2}, {0.875, 3}, {1.0, 4}};
  for (const auto& c : cases) {
    PcaOptions options;
    options.variance_fraction = c.fraction;
    PcaResult result;
    Diagnostics diag;
    ASSERT_EQ(ssm::model::principal_components(shapes, options, &result, diag), Status::kOk);
    EXPECT_EQ(result.variances.size(), c.modes) << "fraction " << c.fraction;
    EXPECT_NEAR(result.total_variance, 8.0, 1e-12);
  }
}

TEST(ModelPca, RejectsInvalidInputWithMessages) {
  PcaResult result;
  Diagnostics diag;
  EXPECT_EQ(ssm::model::principal_components(Eigen::MatrixXd::Random(10, 5), {}, &result, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "10 rows")) << diag.message();
  EXPECT_EQ(ssm::model::principal_components(Eigen::MatrixXd::Random(9, 1), {}, &result, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "at least 2 shapes")) << diag.message();
  PcaOptions options;
  for (double bad : {0.0, -0.5, 1.5, static_cast<double>(NAN)}) {
    options.variance_fraction = bad;
    EXPECT_EQ(
        ssm::model::principal_components(Eigen::MatrixXd::Random(9, 4), options, &result, diag),
        Status::kInvalidArgument);
    EXPECT_TRUE(contains(diag.message(), "variance_fraction")) << diag.message();
  }
  Eigen::MatrixXd with_nan = Eigen::MatrixXd::Random(9, 4);
  with_nan(3, 2) = NAN;
  EXPECT_EQ(ssm::model::principal_components(with_nan, {}, &result, diag), Status::kNonFinite);
  const Eigen::MatrixXd identical = Eigen::VectorXd::Random(9).replicate(1, 4);
  EXPECT_EQ(ssm::model::principal_components(identical, {}, &result, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "identical")) << diag.message();
  options = {};
  options.route = PcaRoute::kDirect;
  EXPECT_EQ(ssm::model::principal_components(Eigen::MatrixXd::Random(3 * 6000, 3), options, &result,
                                             diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "use the Gram route")) << diag.message();
}

// Copies of one shape in different poses: alignment leaves them differing by ~1e-15 relative,
// which used to build a "model" with one mode of variance ~1e-30. Variation at round-off level
// relative to the data (kPcaRelativeVarianceFloor) is no variation: the set is refused by name.
TEST(ModelPca, CopiesOfOneShapeAreRefusedAsIdenticalUpToRoundOff) {
  std::mt19937_64 rng(5);
  const Eigen::Matrix3Xd shape = ssm::model::testing::random_points(40, rng, 50.0);
  std::vector<Eigen::Matrix3Xd> copies;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Matrix3d rotation = ssm::model::testing::random_rotation(rng);
    copies.push_back((rotation * shape).colwise() + Eigen::Vector3d(3.0 * i, -2.0, 7.5 * i));
  }
  ssm::model::BuildOptions options;
  ssm::model::ModelContents model;
  Diagnostics diag;
  EXPECT_EQ(ssm::model::build_model(copies, {}, options, &model, nullptr, diag),
            Status::kInvalidArgument)
      << (model.variances.empty() ? 0.0 : static_cast<double>(model.variances[0]));
  EXPECT_TRUE(contains(diag.message(), "all 3 shapes are identical up to round-off"))
      << diag.message();
  EXPECT_TRUE(model.variances.empty());

  // Real variation, however small against the size, still makes a model: one point moved by
  // 0.16 mm (variance ~1e-8 of the squared size, far above the 1e-14 floor).
  std::vector<Eigen::Matrix3Xd> nearly = copies;
  nearly[1].col(0) += Eigen::Vector3d(0, 0, 5e-4 * std::sqrt(40.0) * 50.0);
  ASSERT_EQ(ssm::model::build_model(nearly, {}, options, &model, nullptr, diag), Status::kOk)
      << diag.message();
  EXPECT_GE(model.variances.size(), 1u);
}

// A round-off mode next to a real one is not kept, even when the real one is small.
TEST(ModelPca, ModesAtRoundOffLevelAreNotKept) {
  std::mt19937_64 rng(9);
  const Eigen::Matrix3Xd base = ssm::model::testing::random_points(30, rng, 50.0);
  const Eigen::VectorXd flat = Eigen::Map<const Eigen::VectorXd>(base.data(), 90);
  Eigen::MatrixXd shapes = flat.replicate(1, 4);
  // Exactly representable offsets along coordinate 0: one real mode, variance ~ 1e-6 of size.
  const double step[4] = {-1.5, -0.5, 0.5, 1.5};
  for (int i = 0; i < 4; ++i) shapes(0, i) += 40.0 * step[i];
  PcaResult result;
  Diagnostics diag;
  ASSERT_EQ(ssm::model::principal_components(shapes, {}, &result, diag), Status::kOk)
      << diag.message();
  EXPECT_EQ(result.rank, 1u);
  EXPECT_EQ(result.variances.size(), 1);
  // Only round-off: a second component of 1e-12 mm (ratio ~1e-30 of the size) is refused alone.
  Eigen::MatrixXd tiny = flat.replicate(1, 4);
  for (int i = 0; i < 4; ++i) tiny(5, i) += 1e-12 * step[i];
  EXPECT_EQ(ssm::model::principal_components(tiny, {}, &result, diag), Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "identical up to round-off")) << diag.message();
}

}  // namespace
