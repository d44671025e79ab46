// The liver displacement rule (Alg. 5.3) and its intensity parameters (Alg. 5.4, 5.5): on a
// blurred step edge liver -> fat and liver -> a brighter organ the rule lands on the edge
// (within one profile sample) from anywhere the liver run is long enough; a profile inside a
// tumour moves with weight 0.75; a profile of fat only is pulled inward by step 7; a
// profile without liver stays. Alg. 5.4/5.5 against hand-computed ranges, and end to end from
// the histograms of a liver ball with a tumour (EM of the existing mixture code).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "segment/liver_displacement.h"
#include "support/analytic_meshes.h"
#include "support/volumes.h"

namespace ssm {
namespace {

constexpr int kSamples = 50;
constexpr double kLength = 50;
constexpr double kSpacing = kLength / (kSamples - 1);

double position(int index) { return (static_cast<double>(index) / (kSamples - 1) - 0.5) * kLength; }

// inside (s < edge) `inner`, outside `outer`, blurred by a Gaussian of sigma 1.5 mm.
std::vector<double> step_profile(double edge, double inner, double outer, double noise = 0,
                                 unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise > 0 ? noise : 1);
  std::vector<double> p(kSamples);
  for (int i = 0; i < kSamples; ++i) {
    const double t = 0.5 * std::erfc((position(i) - edge) / (std::sqrt(2.0) * 1.5));
    p[static_cast<size_t>(i)] = outer + (inner - outer) * t + (noise > 0 ? n(rng) : 0);
  }
  return p;
}

LiverIntensityModel liver_model() {
  LiverIntensityModel m;
  m.liver_mean = 110;
  m.liver_tolerance = 20;
  m.min_gradient = 10;
  m.minimum = 0;
  return m;
}

TEST(LiverDisplacement, LandsOnALiverToFatEdge) {
  const LiverIntensityModel model = liver_model();
  for (double edge = -12; edge <= 22; edge += 0.37) {
    const std::vector<double> p =
        step_profile(edge, 110, -100, 2, static_cast<unsigned>(edge * 10 + 500));
    const ProfileDecision d = liver_profile_decision(p, kSpacing, model);
    EXPECT_EQ(d.weight, 1) << edge;
    EXPECT_FALSE(d.in_tumour);
    EXPECT_LE(std::fabs(position(d.index) - edge), kSpacing) << edge;
  }
}

TEST(LiverDisplacement, LandsOnALiverToBrightOrganEdge) {
  const LiverIntensityModel model = liver_model();
  for (double edge = -10; edge <= 20; edge += 0.53) {
    const ProfileDecision d = liver_profile_decision(step_profile(edge, 110, 200), kSpacing, model);
    EXPECT_EQ(d.weight, 1) << edge;
    EXPECT_LE(std::fabs(position(d.index) - edge), kSpacing) << edge;
  }
}

TEST(LiverDisplacement, TumourFatOnlyAndNoLiverProfiles) {
  LiverIntensityModel model = liver_model();
  model.tumour = true;
  model.tumour_mean = 45;
  model.tumour_tolerance = 20;
  // the vertex inside a tumour that borders fat at +8 mm: the edge's middle (-27.5 HU) is
  // below g_min = 0, so step 10 stops at the last sample above g_min, where the blurred edge
  // crosses 0 HU: 145 Phi(d / 1.5) = 100 at d = 0.74 mm inside the edge
  ProfileDecision d = liver_profile_decision(step_profile(8, 45, -100), kSpacing, model);
  EXPECT_TRUE(d.in_tumour);
  EXPECT_EQ(d.weight, 0.75);
  EXPECT_LE(position(d.index), 8 - 0.74);
  EXPECT_GT(position(d.index), 8 - 0.74 - kSpacing);
  // without the tumour in the model the same profile has no liver: no move (w = 0)
  d = liver_profile_decision(step_profile(8, 45, -100), kSpacing, liver_model());
  EXPECT_EQ(d.weight, 0);
  // fat only (below g_min): step 7 pulls the vertex to the start of the dark run
  d = liver_profile_decision(std::vector<double>(kSamples, -100.0), kSpacing, liver_model());
  EXPECT_EQ(d.weight, 0.75);
  EXPECT_EQ(d.index, 0);
  // soft tissue (40 HU) only: neither liver nor below g_min - no move
  d = liver_profile_decision(std::vector<double>(kSamples, 40.0), kSpacing, liver_model());
  EXPECT_EQ(d.weight, 0);
  // liver in too short a run (fewer than N_p / 5 samples): not inside
  d = liver_profile_decision(step_profile(-20, 110, 40), kSpacing, liver_model());
  EXPECT_EQ(d.weight, 0);
}

TEST(LiverDisplacement, SphereSurfaceMovesToTheBallEdge) {
  // liver ball of 20 mm in fat, blurred; surfaces of 15 and 25 mm move to 20 mm
  Image image = test::zero_volume(64, 64, 64, 1, 1, 1);
  image.origin[0] = image.origin[1] = image.origin[2] = -31.5;
  for (size_t z = 0; z < 64; ++z) {
    for (size_t y = 0; y < 64; ++y) {
      for (size_t x = 0; x < 64; ++x) {
        const double r = std::hypot(x - 31.5, y - 31.5, z - 31.5);
        const double t = 0.5 * std::erfc((r - 20) / (std::sqrt(2.0) * 1.5));
        test::voxel(image, x, y, z) = static_cast<float>(-100 + 210 * t);
      }
    }
  }
  Diagnostics diag;
  for (double radius : {15.0, 25.0}) {
    const test::SimpleMesh sphere = test::icosphere(3, radius);
    std::vector<geometry::Vec3d> moves;
    std::vector<double> weights;
    ASSERT_EQ(liver_displacements(image, sphere.positions, sphere.triangles, {40, 40},
                                  liver_model(), &moves, &weights, diag),
              Status::kOk)
        << diag.message();
    for (size_t v = 0; v < moves.size(); ++v) {
      const geometry::Vec3d x{sphere.positions[3 * v] + moves[v].x,
                              sphere.positions[3 * v + 1] + moves[v].y,
                              sphere.positions[3 * v + 2] + moves[v].z};
      EXPECT_EQ(weights[v], 1) << v;
      EXPECT_NEAR(geometry::norm(x), 20.0, 40.0 / 39) << radius << " " << v;
    }
  }
  EXPECT_EQ(liver_displacements(image, {}, {}, {0, 40}, liver_model(), nullptr, nullptr, diag),
            Status::kInvalidArgument);
}

TEST(LiverIntensities, AlgorithmsFiveFourAndFiveFiveByHand) {
  // liver 110 +- 15 (weight 0.8), tumour 45 +- 8 (0.2): h = 0.0533, 0.025
  const std::vector<GaussianComponent> h1 = {{0.2, 45, 8}, {0.8, 110, 15}};
  PeakAnalysis a;
  Diagnostics diag;
  ASSERT_EQ(analyse_liver_peaks(h1, &a, diag), Status::kOk);
  // N = {liver}; width = 15 * max(1, min(3, 50)) = 45
  EXPECT_DOUBLE_EQ(a.lower, 65);
  EXPECT_DOUBLE_EQ(a.upper, 155);
  ASSERT_TRUE(a.tumour);  // 45 < 65, h = 0.025 > 0.05 r
  EXPECT_DOUBLE_EQ(a.tumour_mean, 45);
  LiverIntensityModel m;
  ASSERT_EQ(estimate_liver_intensities(h1, h1, &m, diag), Status::kOk);
  EXPECT_TRUE(m.tumour);
  EXPECT_DOUBLE_EQ(m.tumour_mean, 45);
  EXPECT_DOUBLE_EQ(m.tumour_tolerance, 20);  // min(20, 24)
  EXPECT_DOUBLE_EQ(m.liver_mean, 110);
  EXPECT_DOUBLE_EQ(m.liver_tolerance, 45);
  EXPECT_DOUBLE_EQ(m.min_gradient, 22.5);

  // a nearby small peak widens the liver range: 125 +- 5 (weight 0.05): |110 - 125| < 20,
  // h = 0.01 > 0.02 h_i; ratio^2 = 0.0352, 50 x = 1.76: width 8.8, upper max(155, 133.8)
  const std::vector<GaussianComponent> near = {{0.8, 110, 15}, {0.05, 125, 5}};
  ASSERT_EQ(analyse_liver_peaks(near, &a, diag), Status::kOk);
  EXPECT_DOUBLE_EQ(a.upper, 155);
  EXPECT_FALSE(a.tumour);
  // H2 sees fat-side tissue at 60 (weight 0.3, SD 20) that Alg. 5.5 does not take as tumour
  // when H1 had none: 60 > 0.5 (65 + 155) - 30 = 80 is false
  const std::vector<GaussianComponent> h1_clean = {{1.0, 110, 15}};
  const std::vector<GaussianComponent> h2 = {{0.3, 60, 10}, {0.7, 110, 15}};
  ASSERT_EQ(estimate_liver_intensities(h1_clean, h2, &m, diag), Status::kOk);
  EXPECT_FALSE(m.tumour);
  EXPECT_DOUBLE_EQ(m.liver_mean, 110);
  EXPECT_EQ(analyse_liver_peaks({}, &a, diag), Status::kInvalidArgument);
}

TEST(LiverIntensities, FromTheHistogramsOfALiverBallWithATumour) {
  // liver ball 18 mm (110 +- 10 HU) with a tumour ball 10 mm (45 +- 10 HU), fat around (-100):
  // Alg. 5.4 finds only a "big" tumour (peak height > 5 % of the liver peaks' sum)
  Image image = test::zero_volume(48, 48, 48, 1, 1, 1);
  std::vector<unsigned char> mask(image.pixel_count(), 0);
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 10.0f);
  for (size_t z = 0; z < 48; ++z) {
    for (size_t y = 0; y < 48; ++y) {
      for (size_t x = 0; x < 48; ++x) {
        const double r = std::hypot(x - 23.5, y - 23.5, z - 23.5);
        const double rt = std::hypot(x - 27.5, y - 23.5, z - 23.5);
        float v = -100;
        if (r < 18) v = rt < 10 ? 45 : 110;
        test::voxel(image, x, y, z) = v + noise(rng);
        mask[(z * 48 + y) * 48 + x] = r < 16 ? 1 : 0;  // the current surface: 2 mm inside
      }
    }
  }
  Histogram h1, h2;
  Diagnostics diag;
  ASSERT_EQ(histogram_inside(image, mask, 5, 0, 300, 2, &h1, &h2, diag), Status::kOk);
  double c1 = 0, c2 = 0;
  for (double c : h1.counts) c1 += c;
  for (double c : h2.counts) c2 += c;
  EXPECT_GT(c2, c1);  // the grown region holds more liver
  std::vector<GaussianComponent> g1, g2;
  ASSERT_EQ(fit_gaussian_mixture(h1, {}, &g1, diag), Status::kOk);
  ASSERT_EQ(fit_gaussian_mixture(h2, {}, &g2, diag), Status::kOk);
  LiverIntensityModel m;
  ASSERT_EQ(estimate_liver_intensities(g1, g2, &m, diag), Status::kOk);
  ASSERT_TRUE(m.tumour);
  EXPECT_NEAR(m.tumour_mean, 45, 8);
  EXPECT_LT(m.liver_mean - m.liver_tolerance, 95);  // the range covers the liver's values
  EXPECT_GT(m.liver_mean + m.liver_tolerance, 125);
  EXPECT_GT(m.liver_mean - m.liver_tolerance, 45);  // but not the tumour's mean
  EXPECT_EQ(histogram_inside(image, {}, 5, 0, 300, 2, &h1, &h2, diag), Status::kInvalidArgument);
}

}  // namespace
}  // namespace ssm
