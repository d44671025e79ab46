// The silhouette term's distances behind the C ABI (thesis Sec. 7.3, eq. 7.2-7.3):
// ssm_distance_transform against a brute-force transform (the minimum over every feature
// pixel), ssm_contour_distance against the brute-force D of two contours, and neither call
// allocating.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "ssm/ssm.h"
#include "ssm/ssm.hpp"
#include "support/alloc_counter.h"

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// The squared distance from every pixel to its nearest feature pixel, by trying them all.
std::vector<double> brute_force_transform(const std::vector<uint8_t>& features, uint32_t width,
                                          uint32_t height) {
  std::vector<double> out(features.size(), std::numeric_limits<double>::infinity());
  for (uint32_t y = 0; y < height; ++y) {
    for (uint32_t x = 0; x < width; ++x) {
      double best = std::numeric_limits<double>::infinity();
      for (uint32_t fy = 0; fy < height; ++fy) {
        for (uint32_t fx = 0; fx < width; ++fx) {
          if (features[size_t{fy} * width + fx] == 0) continue;
          const double dx = double(x) - fx, dy = double(y) - fy;
          best = std::min(best, dx * dx + dy * dy);
        }
      }
      out[size_t{y} * width + x] = best;
    }
  }
  return out;
}

// The contour of eq. 7.3 as the ABI defines it: mask pixels with a 4-neighbour outside the
// mask, pixels beyond the border counting as outside.
std::vector<uint8_t> brute_force_contour(const std::vector<uint8_t>& mask, uint32_t width,
                                         uint32_t height) {
  std::vector<uint8_t> out(mask.size(), 0);
  const auto inside = [&](int64_t x, int64_t y) {
    return x >= 0 && y >= 0 && x < width && y < height && mask[size_t(y) * width + x] != 0;
  };
  for (uint32_t y = 0; y < height; ++y) {
    for (uint32_t x = 0; x < width; ++x) {
      const int64_t i = x, j = y;
      out[size_t{y} * width + x] = inside(i, j) && (!inside(i - 1, j) || !inside(i + 1, j) ||
                                                    !inside(i, j - 1) || !inside(i, j + 1));
    }
  }
  return out;
}

// Random blobs: a few discs of random centre and radius, plus `noise` random pixels.
std::vector<uint8_t> random_mask(std::mt19937& rng, uint32_t width, uint32_t height, int discs,
                                 int noise) {
  std::vector<uint8_t> mask(size_t{width} * height, 0);
  std::uniform_real_distribution<double> ux(0, width), uy(0, height), ur(1, 0.4 * width + 1);
  for (int d = 0; d < discs; ++d) {
    const double cx = ux(rng), cy = uy(rng), r = ur(rng);
    for (uint32_t y = 0; y < height; ++y) {
      for (uint32_t x = 0; x < width; ++x) {
        if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r) mask[size_t{y} * width + x] = 1;
      }
    }
  }
  std::uniform_int_distribution<size_t> pixel(0, mask.size() - 1);
  for (int k = 0; k < noise; ++k) mask[pixel(rng)] = 1;
  return mask;
}

class AbiDistance : public ::testing::Test {
 protected:
  void SetUp() override {
    ssm_context_options options = ssm::api::context_options();
    options.arena_bytes = size_t{1} << 20;
    context_ = ssm::api::Context::create(&options);
    ASSERT_TRUE(context_.ok()) << context_.error();
  }
  std::vector<std::byte> workspace(uint32_t width, uint32_t height) {
    size_t bytes = 0;
    EXPECT_EQ(ssm_distance_transform_workspace_bytes(width, height, &bytes), SSM_OK);
    return std::vector<std::byte>(bytes);
  }
  ssm::api::Context context_;
};

TEST_F(AbiDistance, TransformEqualsTheBruteForceTransformExactly) {
  std::mt19937 rng(11);
  // Square, wide, tall, single rows and columns, one pixel; sparse and dense features.
  const uint32_t sizes[][2] = {{1, 1}, {1, 17}, {23, 1}, {16, 16}, {37, 9}, {8, 41}, {48, 45}};
  int images = 0;
  for (const auto& size : sizes) {
    const uint32_t w = size[0], h = size[1];
    for (int density : {1, 5, 40}) {
      std::vector<uint8_t> features(size_t{w} * h, 0);
      std::bernoulli_distribution set(density / 100.0);
      for (uint8_t& f : features) f = set(rng) ? 7 : 0;  // any nonzero byte is a feature
      if (std::count(features.begin(), features.end(), 7) == 0) features[features.size() / 2] = 1;
      std::vector<std::byte> space = workspace(w, h);
      std::vector<float> out(features.size(), -1.0f);
      size_t feature_count = 0;
      ASSERT_EQ(ssm_distance_transform(context_.get(), features.data(), w, h, space.data(),
                                       space.size(), out.data(), out.size(), &feature_count),
                SSM_OK)
          << context_.error();
      const std::vector<double> truth = brute_force_transform(features, w, h);
      EXPECT_EQ(feature_count, size_t(std::count_if(features.begin(), features.end(),
                                                    [](uint8_t f) { return f != 0; })));
      for (size_t i = 0; i < out.size(); ++i) {
        ASSERT_EQ(double(out[i]), truth[i])
            << w << " x " << h << " density " << density << "%, pixel " << i;
      }
      ++images;
    }
  }
  EXPECT_EQ(images, 21);
  // No feature: +inf everywhere.
  std::vector<uint8_t> none(12 * 7, 0);
  std::vector<std::byte> space = workspace(12, 7);
  std::vector<float> out(none.size(), 0.0f);
  size_t feature_count = 1;
  ASSERT_EQ(ssm_distance_transform(context_.get(), none.data(), 12, 7, space.data(), space.size(),
                                   out.data(), out.size(), &feature_count),
            SSM_OK);
  EXPECT_EQ(feature_count, 0u);
  for (float v : out) EXPECT_EQ(v, kInf);
  // The largest exact image: a feature in one corner, the far corner's distance an integer.
  size_t bytes = 0;
  EXPECT_EQ(ssm_distance_transform_workspace_bytes(2896, 2896, &bytes), SSM_OK);
  EXPECT_EQ(ssm_distance_transform_workspace_bytes(2897, 1, &bytes), SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(ssm_last_error(nullptr)).find("2897 x 1"), std::string::npos)
      << ssm_last_error(nullptr);
}

TEST_F(AbiDistance, ContourDistanceEqualsTheBruteForceD) {
  std::mt19937 rng(5);
  const uint32_t sizes[][2] = {{16, 16}, {40, 23}, {19, 44}};
  for (const auto& size : sizes) {
    const uint32_t w = size[0], h = size[1];
    for (int trial = 0; trial < 4; ++trial) {
      const std::vector<uint8_t> a = random_mask(rng, w, h, 1 + trial % 3, trial);
      const std::vector<uint8_t> b = random_mask(rng, w, h, 1 + (trial + 1) % 3, 0);
      const std::vector<uint8_t> sa = brute_force_contour(a, w, h);
      const std::vector<uint8_t> sb = brute_force_contour(b, w, h);
      const std::vector<double> da = brute_force_transform(sa, w, h);
      const std::vector<double> db = brute_force_transform(sb, w, h);
      double d = 0, largest = 0;
      size_t na = 0, nb = 0;
      for (size_t i = 0; i < a.size(); ++i) {
        if (sa[i]) d += db[i], largest = std::max(largest, db[i]), ++na;
        if (sb[i]) d += da[i], largest = std::max(largest, da[i]), ++nb;
      }
      ASSERT_GT(na, 0u);
      ASSERT_GT(nb, 0u);
      std::vector<std::byte> space = workspace(w, h);
      std::vector<float> out_a(a.size()), out_b(a.size());
      ssm_contour_distance_report report;
      report.struct_size = sizeof report;
      ASSERT_EQ(
          ssm_contour_distance(context_.get(), a.data(), b.data(), w, h, space.data(), space.size(),
                               out_a.data(), out_b.data(), out_a.size(), &report),
          SSM_OK)
          << context_.error();
      EXPECT_EQ(report.struct_size, sizeof report);
      EXPECT_EQ(report.contour_pixels_a, na);
      EXPECT_EQ(report.contour_pixels_b, nb);
      EXPECT_EQ(report.d, d);  // sums of integers: exact
      EXPECT_DOUBLE_EQ(report.rms_px, std::sqrt(d / double(na + nb)));
      EXPECT_DOUBLE_EQ(report.hausdorff_px, std::sqrt(largest));
      for (size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(double(out_a[i]), da[i]) << "distance image a, pixel " << i;
        ASSERT_EQ(double(out_b[i]), db[i]) << "distance image b, pixel " << i;
      }
      // Symmetric, and 0 against itself.
      ssm_contour_distance_report swapped = report, self = report;
      ASSERT_EQ(ssm_contour_distance(context_.get(), b.data(), a.data(), w, h, space.data(),
                                     space.size(), nullptr, nullptr, 0, &swapped),
                SSM_OK);
      EXPECT_EQ(swapped.d, report.d);
      ASSERT_EQ(ssm_contour_distance(context_.get(), a.data(), a.data(), w, h, space.data(),
                                     space.size(), nullptr, nullptr, 0, &self),
                SSM_OK);
      EXPECT_EQ(self.d, 0.0);
    }
  }
}

TEST_F(AbiDistance, AnEmptyContourGivesInfinityAndItsDistanceImage) {
  const uint32_t w = 20, h = 14;
  std::vector<uint8_t> empty(size_t{w} * h, 0), square(size_t{w} * h, 0);
  for (uint32_t y = 4; y < 9; ++y)
    for (uint32_t x = 6; x < 13; ++x) square[size_t{y} * w + x] = 1;
  std::vector<std::byte> space = workspace(w, h);
  std::vector<float> out_a(empty.size(), -1.0f), out_b(empty.size(), -1.0f);
  ssm_contour_distance_report report;
  report.struct_size = sizeof report;
  ASSERT_EQ(ssm_contour_distance(context_.get(), empty.data(), square.data(), w, h, space.data(),
                                 space.size(), out_a.data(), out_b.data(), out_a.size(), &report),
            SSM_OK);
  EXPECT_EQ(report.contour_pixels_a, 0u);
  EXPECT_EQ(report.contour_pixels_b, 2u * (7 + 5) - 4);
  EXPECT_EQ(report.d, std::numeric_limits<double>::infinity());
  const std::vector<double> truth = brute_force_transform(brute_force_contour(square, w, h), w, h);
  for (size_t i = 0; i < out_a.size(); ++i) {
    EXPECT_EQ(out_a[i], kInf);
    ASSERT_EQ(double(out_b[i]), truth[i]) << "pixel " << i;
  }
  ASSERT_EQ(ssm_contour_distance(context_.get(), empty.data(), empty.data(), w, h, space.data(),
                                 space.size(), nullptr, nullptr, 0, &report),
            SSM_OK);
  EXPECT_EQ(report.d, 0.0);
}

TEST_F(AbiDistance, TransformAndContourDistanceAllocateNothing) {
  std::mt19937 rng(2);
  const uint32_t w = 64, h = 48;
  const std::vector<uint8_t> a = random_mask(rng, w, h, 2, 3);
  const std::vector<uint8_t> b = random_mask(rng, w, h, 2, 0);
  std::vector<std::byte> space = workspace(w, h);
  std::vector<float> out_a(a.size()), out_b(a.size());
  ssm_contour_distance_report report;
  report.struct_size = sizeof report;
  size_t features = 0;
  ssm::test::AllocationCounter counter;
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(ssm_distance_transform(context_.get(), a.data(), w, h, space.data(), space.size(),
                                     out_a.data(), out_a.size(), &features),
              SSM_OK);
    ASSERT_EQ(ssm_contour_distance(context_.get(), a.data(), b.data(), w, h, space.data(),
                                   space.size(), out_a.data(), out_b.data(), out_a.size(), &report),
              SSM_OK);
  }
  // A failing call records its message in a fixed buffer.
  EXPECT_EQ(ssm_distance_transform(context_.get(), a.data(), w, h, space.data(), 8, out_a.data(),
                                   out_a.size(), nullptr),
            SSM_ERROR_BUFFER_TOO_SMALL);
  EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  EXPECT_GT(features, 0u);
  EXPECT_GT(report.d, 0.0);
}

}  // namespace
