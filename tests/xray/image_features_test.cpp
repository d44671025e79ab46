// Silhouettes, contours, the exact distance transform and eq. 7.3 against brute force; the
// pyramid against exact linear images; no allocation.
#include "xray/image_features.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "support/alloc_counter.h"
#include "xray/camera.h"

namespace ssm::xray {
namespace {

std::vector<float> brute_squared_distance(const std::vector<uint8_t>& features, uint32_t w,
                                          uint32_t h) {
  std::vector<float> out(size_t{w} * h, std::numeric_limits<float>::infinity());
  for (uint32_t y = 0; y < h; ++y) {
    for (uint32_t x = 0; x < w; ++x) {
      for (uint32_t fy = 0; fy < h; ++fy) {
        for (uint32_t fx = 0; fx < w; ++fx) {
          if (features[size_t{fy} * w + fx] == 0) continue;
          const double dx = double(x) - fx, dy = double(y) - fy;
          out[size_t{y} * w + x] =
              std::min(out[size_t{y} * w + x], static_cast<float>(dx * dx + dy * dy));
        }
      }
    }
  }
  return out;
}

TEST(XrayFeatures, DistanceTransformEqualsBruteForceExactly) {
  std::mt19937 rng(11);
  const uint32_t sizes[][2] = {{1, 1}, {1, 17}, {23, 1}, {31, 29}, {64, 40}, {7, 90}};
  const double densities[] = {0.0, 0.002, 0.03, 0.5, 1.0};
  for (const auto& size : sizes) {
    for (const double density : densities) {
      const uint32_t w = size[0], h = size[1];
      std::bernoulli_distribution feature(density);
      std::vector<uint8_t> mask(size_t{w} * h);
      for (uint8_t& m : mask) m = feature(rng) ? 1 : 0;
      std::vector<float> out(mask.size());
      std::vector<double> scratch(distance_transform_scratch(w, h));
      Diagnostics diag;
      ASSERT_EQ(squared_distance_transform(mask.data(), w, h, out.data(), scratch.data(),
                                           scratch.size(), diag),
                Status::kOk)
          << diag.message();
      EXPECT_EQ(out, brute_squared_distance(mask, w, h)) << w << " x " << h << " at " << density;
    }
  }
  // A single feature in a corner: the far corner is w^2 + h^2 away.
  std::vector<uint8_t> corner(200 * 150, 0);
  corner[0] = 1;
  std::vector<float> out(corner.size());
  std::vector<double> scratch(distance_transform_scratch(200, 150));
  Diagnostics diag;
  ASSERT_EQ(squared_distance_transform(corner.data(), 200, 150, out.data(), scratch.data(),
                                       scratch.size(), diag),
            Status::kOk);
  EXPECT_EQ(out.back(), 199.0f * 199 + 149 * 149);
  EXPECT_EQ(
      squared_distance_transform(corner.data(), 200, 150, out.data(), scratch.data(), 10, diag),
      Status::kBufferTooSmall);
}

std::vector<uint8_t> disk(uint32_t w, uint32_t h, double cx, double cy, double r) {
  std::vector<uint8_t> mask(size_t{w} * h);
  for (uint32_t y = 0; y < h; ++y) {
    for (uint32_t x = 0; x < w; ++x) {
      mask[size_t{y} * w + x] = (x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r ? 1 : 0;
    }
  }
  return mask;
}

struct Buffers {
  Buffers(uint32_t w, uint32_t h)
      : ca(size_t{w} * h),
        cb(size_t{w} * h),
        da(size_t{w} * h),
        db(size_t{w} * h),
        scratch(distance_transform_scratch(w, h)) {
    b = {ca.data(), cb.data(), da.data(), db.data(), scratch.data(), scratch.size()};
  }
  std::vector<uint8_t> ca, cb;
  std::vector<float> da, db;
  std::vector<double> scratch;
  ContourBuffers b;
};

TEST(XrayFeatures, ContourDistanceEqualsBruteForceEquation73) {
  const uint32_t w = 70, h = 60;
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> centre(15, 45), radius(5, 14);
  Buffers buffers(w, h);
  for (int trial = 0; trial < 10; ++trial) {
    // Two blobs each: union of two disks.
    auto blob = [&]() {
      std::vector<uint8_t> a = disk(w, h, centre(rng), centre(rng), radius(rng));
      const std::vector<uint8_t> b = disk(w, h, centre(rng), centre(rng), radius(rng));
      for (size_t i = 0; i < a.size(); ++i) a[i] |= b[i];
      return a;
    };
    const std::vector<uint8_t> a = blob(), b = blob();
    ContourDistance d;
    Diagnostics diag;
    ASSERT_EQ(contour_distance(a.data(), b.data(), w, h, buffers.b, &d, diag), Status::kOk)
        << diag.message();
    // Brute force: the contours by their definition, then every pair.
    auto contour_of = [&](const std::vector<uint8_t>& m) {
      std::vector<std::pair<int, int>> out;
      for (int y = 0; y < int(h); ++y) {
        for (int x = 0; x < int(w); ++x) {
          if (!m[size_t(y) * w + x]) continue;
          bool edge = false;
          const int n[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
          for (const auto& o : n) {
            const int nx = x + o[0], ny = y + o[1];
            edge |= nx < 0 || ny < 0 || nx >= int(w) || ny >= int(h) || !m[size_t(ny) * w + nx];
          }
          if (edge) out.push_back({x, y});
        }
      }
      return out;
    };
    const auto sa = contour_of(a), sb = contour_of(b);
    double sum = 0, largest = 0;
    auto one_way = [&](const auto& from, const auto& to) {
      for (const auto& p : from) {
        double best = INFINITY;
        for (const auto& q : to) {
          best = std::min(best, double(p.first - q.first) * (p.first - q.first) +
                                    double(p.second - q.second) * (p.second - q.second));
        }
        sum += best;
        largest = std::max(largest, best);
      }
    };
    one_way(sa, sb);
    one_way(sb, sa);
    EXPECT_EQ(d.pixels_a, sa.size());
    EXPECT_EQ(d.pixels_b, sb.size());
    EXPECT_EQ(d.d, sum);
    EXPECT_EQ(d.max, std::sqrt(largest));
    EXPECT_DOUBLE_EQ(d.rms, std::sqrt(sum / double(sa.size() + sb.size())));
    // Symmetric, and zero against itself.
    ContourDistance back, self;
    ASSERT_EQ(contour_distance(b.data(), a.data(), w, h, buffers.b, &back, diag), Status::kOk);
    EXPECT_EQ(back.d, d.d);
    ASSERT_EQ(contour_distance(a.data(), a.data(), w, h, buffers.b, &self, diag), Status::kOk);
    EXPECT_EQ(self.d, 0.0);
  }
  // A shift by 3 pixels of a large disk: every contour pixel is about 3 away (<= 3).
  const std::vector<uint8_t> a = disk(w, h, 30, 30, 20), b = disk(w, h, 30, 33, 20);
  ContourDistance d;
  Diagnostics diag;
  ASSERT_EQ(contour_distance(a.data(), b.data(), w, h, buffers.b, &d, diag), Status::kOk);
  EXPECT_LE(d.max, 3.0);
  EXPECT_GT(d.rms, 1.0);
  // One silhouette empty: infinitely far; both empty: equal.
  const std::vector<uint8_t> none(size_t{w} * h, 0);
  ASSERT_EQ(contour_distance(a.data(), none.data(), w, h, buffers.b, &d, diag), Status::kOk);
  EXPECT_TRUE(std::isinf(d.d));
  ASSERT_EQ(contour_distance(none.data(), none.data(), w, h, buffers.b, &d, diag), Status::kOk);
  EXPECT_EQ(d.d, 0.0);
}

TEST(XrayFeatures, SilhouetteIsThePositiveThickness) {
  const std::vector<float> t = {0.0f, 1.5f, -0.0f, NAN, 1e-30f, 0.0f};
  std::vector<uint8_t> mask(t.size());
  EXPECT_EQ(silhouette(t.data(), t.size(), mask.data()), 2u);
  EXPECT_EQ(mask, (std::vector<uint8_t>{0, 1, 0, 0, 1, 0}));
}

TEST(XrayFeatures, PyramidAveragesBlocksWhereTheCoarseCameraCentresThem) {
  // A linear image f = a + b x + c y: the block mean is f at the block centre, which is where
  // coarser_camera() puts the coarse pixel.
  const uint32_t w = 64, h = 48;
  std::vector<float> fine(size_t{w} * h);
  auto f = [](double x, double y) { return 5 + 0.25 * x - 0.125 * y; };
  for (uint32_t y = 0; y < h; ++y) {
    for (uint32_t x = 0; x < w; ++x) fine[size_t{y} * w + x] = static_cast<float>(f(x, y));
  }
  Camera camera;
  camera.width = w;
  camera.height = h;
  camera.source[2] = -100;
  const Camera coarse = coarser_camera(camera);
  std::vector<float> half(size_t{coarse.width} * coarse.height);
  downsample_mean(fine.data(), w, h, half.data());
  for (uint32_t j = 0; j < coarse.height; ++j) {
    for (uint32_t i = 0; i < coarse.width; ++i) {
      double p[3];
      detector_point(coarse, i, j, p);  // fine pixel coordinates, since the fine camera is unit
      EXPECT_FLOAT_EQ(half[size_t{j} * coarse.width + i], static_cast<float>(f(p[0], p[1])));
    }
  }
  // Odd sizes: the last column averages only what exists; the mask level is the silhouette
  // of the mean level.
  std::mt19937 rng(13);
  std::bernoulli_distribution on(0.3);
  const uint32_t ow = 7, oh = 5;
  std::vector<float> t(ow * oh);
  for (float& v : t) v = on(rng) ? 2.0f : 0.0f;
  std::vector<uint8_t> mask(t.size());
  silhouette(t.data(), t.size(), mask.data());
  std::vector<float> tm(4 * 3);
  std::vector<uint8_t> mm(4 * 3), sm(4 * 3);
  downsample_mean(t.data(), ow, oh, tm.data());
  downsample_any(mask.data(), ow, oh, mm.data());
  silhouette(tm.data(), tm.size(), sm.data());
  EXPECT_EQ(mm, sm);
  EXPECT_FLOAT_EQ(tm[8], (t[4 * ow + 0] + t[4 * ow + 1]) / 2);
  EXPECT_FLOAT_EQ(tm[3], (t[6] + t[ow + 6]) / 2);
  EXPECT_FLOAT_EQ(tm[11], t[4 * ow + 6]);
}

TEST(XrayFeatures, OverlayDrawsContoursOverTheGrayImage) {
  const std::vector<float> v = {0, 5, 10, 20, NAN, 10};
  const std::vector<uint8_t> a = {0, 0, 1, 1, 0, 0}, b = {0, 0, 0, 1, 1, 0};
  std::vector<uint8_t> rgb(18);
  overlay_picture(v.data(), 3, 2, 10, a.data(), b.data(), rgb.data());
  EXPECT_EQ(rgb, (std::vector<uint8_t>{0, 0, 0, 127, 127, 127, 255, 0, 0, 255, 255, 0, 0, 255, 0,
                                       255, 255, 255}));
}

TEST(XrayFeatures, ContourDistanceAllocatesNothing) {
  const uint32_t w = 128, h = 96;
  const std::vector<uint8_t> a = disk(w, h, 60, 50, 30), b = disk(w, h, 64, 45, 28);
  Buffers buffers(w, h);
  std::vector<float> half(64 * 48);
  std::vector<float> t(size_t{w} * h, 1.0f);
  ContourDistance d;
  Diagnostics diag;
  test::AllocationCounter counter;
  const Status status = contour_distance(a.data(), b.data(), w, h, buffers.b, &d, diag);
  downsample_mean(t.data(), w, h, half.data());
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_EQ(status, Status::kOk);
  EXPECT_GT(d.d, 0);
}

}  // namespace
}  // namespace ssm::xray
