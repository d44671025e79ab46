// EM for 1-D Gaussian mixtures on histograms (Sec. 5.5.5): samples from known mixtures, binned,
// give back their weights, means and SDs; the log-likelihood never decreases; ten components on
// a two-component histogram still describe it; bad input is refused by name.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "segment/gaussian_mixture.h"

namespace ssm {
namespace {

Histogram sample_histogram(const std::vector<GaussianComponent>& truth, size_t samples,
                           unsigned seed, double lower, double upper, double width) {
  std::mt19937_64 rng(seed);
  std::vector<double> cumulative;
  double total = 0;
  for (const GaussianComponent& c : truth) cumulative.push_back(total += c.weight);
  std::uniform_real_distribution<double> pick(0, total);
  std::normal_distribution<double> standard(0, 1);
  std::vector<float> values(samples);
  for (float& v : values) {
    const double u = pick(rng);
    size_t k = 0;
    while (k + 1 < truth.size() && u > cumulative[k]) ++k;
    v = static_cast<float>(truth[k].mean + truth[k].sd * standard(rng));
  }
  Histogram h;
  Diagnostics diag;
  EXPECT_EQ(make_histogram(values, lower, upper, width, &h, diag), Status::kOk);
  return h;
}

TEST(GaussianMixture, RecoversAKnownThreeComponentMixture) {
  // Liver-like CT numbers: tumour, liver, a brighter vessel peak.
  const std::vector<GaussianComponent> truth = {{0.2, 60, 8}, {0.5, 110, 12}, {0.3, 170, 6}};
  const Histogram h = sample_histogram(truth, 200000, 1, 0, 300, 1.0);
  std::vector<GaussianComponent> fit;
  MixtureOptions options;
  options.components = 3;
  MixtureReport report;
  Diagnostics diag;
  ASSERT_EQ(fit_gaussian_mixture(h, options, &fit, diag, &report), Status::kOk) << diag.message();
  ASSERT_EQ(fit.size(), 3u);
  EXPECT_TRUE(report.converged);
  EXPECT_FALSE(report.log_likelihood_decreased);
  for (size_t k = 0; k < 3; ++k) {
    SCOPED_TRACE(k);
    std::printf("component %zu: weight %.4f mean %.3f sd %.3f (truth %.2f %.1f %.1f)\n", k,
                fit[k].weight, fit[k].mean, fit[k].sd, truth[k].weight, truth[k].mean, truth[k].sd);
    EXPECT_NEAR(fit[k].weight, truth[k].weight, 0.01);
    EXPECT_NEAR(fit[k].mean, truth[k].mean, 0.5);
    EXPECT_NEAR(fit[k].sd, truth[k].sd, 0.03 * truth[k].sd + 0.1);
  }
}

TEST(GaussianMixture, CoarseBinsStillGiveTheSdThroughSheppardsCorrection) {
  const std::vector<GaussianComponent> truth = {{0.6, 40, 5}, {0.4, 90, 7}};
  const Histogram h = sample_histogram(truth, 100000, 2, 0, 150, 4.0);
  std::vector<GaussianComponent> fit;
  MixtureOptions options;
  options.components = 2;
  Diagnostics diag;
  ASSERT_EQ(fit_gaussian_mixture(h, options, &fit, diag), Status::kOk);
  ASSERT_EQ(fit.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    EXPECT_NEAR(fit[k].weight, truth[k].weight, 0.01);
    EXPECT_NEAR(fit[k].mean, truth[k].mean, 0.5);
    EXPECT_NEAR(fit[k].sd, truth[k].sd, 0.04 * truth[k].sd);
  }
}

TEST(GaussianMixture, TenComponentsDescribeATwoComponentHistogram) {
  const std::vector<GaussianComponent> truth = {{0.7, 100, 14}, {0.3, 160, 5}};
  const Histogram h = sample_histogram(truth, 100000, 3, 0, 300, 1.0);
  Diagnostics diag;
  MixtureOptions two, ten;
  two.components = 2;
  ten.components = 10;
  std::vector<GaussianComponent> fit2, fit10;
  MixtureReport r2, r10;
  ASSERT_EQ(fit_gaussian_mixture(h, two, &fit2, diag, &r2), Status::kOk);
  ASSERT_EQ(fit_gaussian_mixture(h, ten, &fit10, diag, &r10), Status::kOk);
  EXPECT_FALSE(r10.log_likelihood_decreased);
  EXPECT_LE(fit10.size(), 10u);
  double weight = 0;
  for (const GaussianComponent& c : fit10) weight += c.weight;
  EXPECT_NEAR(weight, 1.0, 1e-9);
  // More components fit at least as well (up to the convergence tolerance).
  EXPECT_GE(r10.log_likelihood, r2.log_likelihood - 1e-4);
  // The ten-component density agrees with the truth's where the data are.
  std::vector<GaussianComponent> truth_copy = truth;
  for (double x = 80; x <= 175; x += 5) {
    EXPECT_NEAR(mixture_density(fit10, x), mixture_density(truth_copy, x), 0.002) << x;
  }
  // The highest peak height w / sd (Alg. 5.4 step 1) is the narrow, lighter component's:
  // 0.3 / 5 = 0.06 against 0.7 / 14 = 0.05.
  const GaussianComponent* peak = &fit2[0];
  for (const GaussianComponent& c : fit2) {
    if (c.peak_height() > peak->peak_height()) peak = &c;
  }
  EXPECT_NEAR(peak->mean, 160, 1);
}

TEST(GaussianMixture, RefusesBadInput) {
  Histogram h;
  h.counts = {1, 2, 3};
  std::vector<GaussianComponent> fit;
  Diagnostics diag;
  MixtureOptions options;
  options.components = 11;
  EXPECT_EQ(fit_gaussian_mixture(h, options, &fit, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("11 components"), std::string::npos);
  options.components = 2;
  h.counts[1] = -1;
  EXPECT_EQ(fit_gaussian_mixture(h, options, &fit, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("bin 1"), std::string::npos);
  h.counts = {0, 0};
  EXPECT_EQ(fit_gaussian_mixture(h, options, &fit, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("empty"), std::string::npos);
  const std::vector<float> values = {1, 2};
  EXPECT_EQ(make_histogram(values, 5, 5, 1, &h, diag), Status::kInvalidArgument);
}

// Coinciding components are one peak: their merge keeps the weight, the mean and the variance
// of their sum (moment matching, computed by hand), and the density of identical copies;
// components farther apart than the tolerance stay as they are.
TEST(GaussianMixture, MergingCoincidentComponentsKeepsTheMoments) {
  std::vector<GaussianComponent> split = {
      {0.1, 109.3, 1.0}, {0.3, 40.0, 2.0}, {0.2, 109.3, 1.0}, {0.2, 109.3, 1.0}, {0.2, 150, 3}};
  const std::vector<GaussianComponent> before = split;
  merge_coincident_components(&split, 2.0);
  ASSERT_EQ(split.size(), 3u);
  EXPECT_DOUBLE_EQ(split[0].mean, 40.0);
  EXPECT_NEAR(split[1].weight, 0.5, 1e-12);
  EXPECT_NEAR(split[1].mean, 109.3, 1e-12);
  EXPECT_NEAR(split[1].sd, 1.0, 1e-6);
  EXPECT_NEAR(split[1].peak_height(), 0.5, 1e-6);  // each copy alone had h = 0.1 or 0.2
  EXPECT_DOUBLE_EQ(split[2].mean, 150.0);
  for (double x = 30; x < 160; x += 0.7) {
    EXPECT_NEAR(mixture_density(split, x), mixture_density(before, x), 1e-9) << x;
  }
  // two different components within the tolerance: weights 0.25 / 0.75, means 10 / 11,
  // SDs 1 / 2: mean 10.75, second moment 0.25 (1 + 100) + 0.75 (4 + 121) = 119
  std::vector<GaussianComponent> near = {{0.75, 11, 2}, {0.25, 10, 1}};
  merge_coincident_components(&near, 1.5);
  ASSERT_EQ(near.size(), 1u);
  EXPECT_NEAR(near[0].weight, 1.0, 1e-12);
  EXPECT_NEAR(near[0].mean, 10.75, 1e-12);
  EXPECT_NEAR(near[0].sd, std::sqrt(119 - 10.75 * 10.75), 1e-12);
  std::vector<GaussianComponent> apart = {{0.5, 10, 1}, {0.5, 12, 1}};
  merge_coincident_components(&apart, 1.5);
  EXPECT_EQ(apart.size(), 2u);
}

}  // namespace
}  // namespace ssm
