// The mandible's twin-peak rule (Sec. 5.4) on profiles of blurred cortical bars whose outer
// edge - the inflection point of the blurred profile - is known: twin peaks of similar height
// go to the outer bar's outer edge, a significantly smaller peak is discarded (either side), a
// single peak goes to its outer edge, a profile without a peak gives no displacement; on a
// volume, icosphere surfaces inside and outside a blurred bone shell move to its outer radius.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "segment/mandible_displacement.h"
#include "support/analytic_meshes.h"
#include "support/volumes.h"

namespace ssm {
namespace {

constexpr int kSamples = 81;
constexpr double kLength = 40;  // 0.5 mm between samples

double position(int i) { return (static_cast<double>(i) / (kSamples - 1) - 0.5) * kLength; }
int index_of(double s) {
  return static_cast<int>(std::lround((s / kLength + 0.5) * (kSamples - 1)));
}

double blurred_bar(double s, double from, double to, double height, double sigma) {
  const double k = 1 / (std::sqrt(2.0) * sigma);
  return height * 0.5 * (std::erf((s - from) * k) - std::erf((s - to) * k));
}

struct Bar {
  double from, to, height;
};

std::vector<double> profile(const std::vector<Bar>& bars, double noise = 0) {
  std::vector<double> p(kSamples);
  for (int i = 0; i < kSamples; ++i) {
    for (const Bar& b : bars) p[i] += blurred_bar(position(i), b.from, b.to, b.height, 1.0);
    p[i] += noise * (((i * 7919) % 13) / 6.0 - 1);  // deterministic, within +-noise
  }
  return p;
}

TEST(MandibleRule, TwinPeaksGoToTheOuterEdgeOfTheOuterBar) {
  // inner cortex [-6, -3] mm, marrow 200 [-3, 2], outer cortex [2, 5]
  const MandibleRuleOptions options;
  for (double outer_height : {900.0, 1000.0, 1200.0}) {
    const std::vector<double> p = profile({{-6, -3, 1000}, {-3, 2, 200}, {2, 5, outer_height}}, 0);
    const MandibleDecision d = mandible_profile_decision(p, options);
    EXPECT_EQ(d.peaks, 2) << outer_height;
    EXPECT_EQ(d.weight, 1);
    EXPECT_EQ(d.index, index_of(5)) << outer_height;
  }
  // with noise of +-5 HU the smoothing keeps it within a sample
  const MandibleDecision noisy =
      mandible_profile_decision(profile({{-6, -3, 1000}, {-3, 2, 200}, {2, 5, 900}}, 5), options);
  EXPECT_NEAR(noisy.index, index_of(5), 1);
}

TEST(MandibleRule, ASignificantlySmallerPeakIsDiscarded) {
  const MandibleRuleOptions options;  // ratio 0.5
  // the outer peak is small (350 against 1000): from the inner peak to its outer edge, -3 mm
  const MandibleDecision small_outer =
      mandible_profile_decision(profile({{-6, -3, 1000}, {-3, 2, 200}, {2, 5, 350}}), options);
  EXPECT_EQ(small_outer.peaks, 1);
  EXPECT_EQ(small_outer.index, index_of(-3));
  // the inner one is small: the outer bar's edge
  const MandibleDecision small_inner =
      mandible_profile_decision(profile({{-6, -3, 300}, {-3, 2, 200}, {2, 5, 900}}), options);
  EXPECT_EQ(small_inner.peaks, 1);
  EXPECT_EQ(small_inner.index, index_of(5));
  // a ratio of 0.3 keeps both: the outer one again
  MandibleRuleOptions lenient;
  lenient.significant_ratio = 0.3;
  EXPECT_EQ(mandible_profile_decision(profile({{-6, -3, 1000}, {-3, 2, 200}, {2, 5, 350}}), lenient)
                .index,
            index_of(5));
}

TEST(MandibleRule, SinglePeakAndNoPeak) {
  const MandibleRuleOptions options;
  const MandibleDecision single = mandible_profile_decision(profile({{-4, 3, 1000}}), options);
  EXPECT_EQ(single.peaks, 1);
  EXPECT_EQ(single.weight, 1);
  EXPECT_EQ(single.index, index_of(3));
  std::vector<double> ramp(kSamples), flat(kSamples, 40);
  for (int i = 0; i < kSamples; ++i) ramp[i] = 10.0 * i;
  EXPECT_EQ(mandible_profile_decision(ramp, options).weight, 0);
  EXPECT_EQ(mandible_profile_decision(flat, options).weight, 0);
  // a peak below the bone threshold is no peak
  MandibleRuleOptions bone;
  bone.minimum_peak = 500;
  EXPECT_EQ(mandible_profile_decision(profile({{-4, 3, 300}}), bone).weight, 0);
  // a peak whose outer flank leaves the profile: no inflection inside it
  EXPECT_EQ(mandible_profile_decision(profile({{10, 40, 1000}}), options).weight, 0);
}

TEST(MandibleRule, SurfacesMoveToTheOuterRadiusOfABoneShell) {
  // marrow (250) inside r = 17 mm, cortex (1000) from 17 to 20 mm, soft tissue (0) outside,
  // blurred by 1 mm; 0.8 mm voxels
  Image image = test::zero_volume(64, 64, 64, 0.8, 0.8, 0.8);
  image.origin[0] = image.origin[1] = image.origin[2] = -31.5 * 0.8;
  for (size_t z = 0; z < 64; ++z) {
    for (size_t y = 0; y < 64; ++y) {
      for (size_t x = 0; x < 64; ++x) {
        const double r = 0.8 * std::hypot(x - 31.5, y - 31.5, z - 31.5);
        test::voxel(image, x, y, z) = static_cast<float>(blurred_bar(r, -17, 17, 250, 1.0) +
                                                         blurred_bar(r, 17, 20, 1000, 1.0));
      }
    }
  }
  Diagnostics diag;
  for (double radius : {15.5, 22.0}) {
    const test::SimpleMesh sphere = test::icosphere(3, radius);
    std::vector<geometry::Vec3d> moves;
    std::vector<double> weights;
    ASSERT_EQ(mandible_displacements(image, sphere.positions, sphere.triangles, {20, 41}, {},
                                     &moves, &weights, diag),
              Status::kOk)
        << diag.message();
    for (size_t v = 0; v < moves.size(); ++v) {
      const geometry::Vec3d x{sphere.positions[3 * v] + moves[v].x,
                              sphere.positions[3 * v + 1] + moves[v].y,
                              sphere.positions[3 * v + 2] + moves[v].z};
      EXPECT_EQ(weights[v], 1) << v;
      EXPECT_NEAR(geometry::norm(x), 20.0, 0.5) << radius << " " << v;
    }
  }
  MandibleRuleOptions bad;
  bad.significant_ratio = 2;
  EXPECT_EQ(mandible_displacements(image, {}, {}, {20, 41}, bad, nullptr, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("ratio"), std::string::npos) << diag.message();
}

}  // namespace
}  // namespace ssm
