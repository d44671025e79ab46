// Canny edges against the analytic edge of a disc (every edge pixel within a pixel of the
// circle, the circle covered all round, no edges elsewhere, also under noise), the region the
// edges enclose against the disc, no allocation, bad input refused by name.
#include "xray/canny.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "support/alloc_counter.h"

namespace ssm::xray {
namespace {

constexpr uint32_t kSize = 72;
constexpr double kCx = 35.3, kCy = 34.6, kRadius = 22.0;

// A disc of value 1000 on 0, each pixel its covered fraction (8 x 8 samples).
std::vector<float> disc_image() {
  std::vector<float> image(size_t{kSize} * kSize);
  for (uint32_t y = 0; y < kSize; ++y) {
    for (uint32_t x = 0; x < kSize; ++x) {
      int inside = 0;
      for (int j = 0; j < 8; ++j) {
        for (int i = 0; i < 8; ++i) {
          const double u = x - 0.5 + (i + 0.5) / 8, v = y - 0.5 + (j + 0.5) / 8;
          inside += std::hypot(u - kCx, v - kCy) <= kRadius;
        }
      }
      image[size_t{y} * kSize + x] = 1000.0f * static_cast<float>(inside) / 64.0f;
    }
  }
  return image;
}

struct Buffers {
  std::vector<float> scratch = std::vector<float>(canny_scratch_floats(kSize, kSize));
  std::vector<uint32_t> stack = std::vector<uint32_t>(size_t{kSize} * kSize);
  std::vector<uint8_t> edges = std::vector<uint8_t>(size_t{kSize} * kSize);
};

void expect_on_circle(const std::vector<uint8_t>& edges, const char* what) {
  size_t count = 0;
  for (uint32_t y = 0; y < kSize; ++y) {
    for (uint32_t x = 0; x < kSize; ++x) {
      if (!edges[size_t{y} * kSize + x]) continue;
      ++count;
      EXPECT_LE(std::fabs(std::hypot(x - kCx, y - kCy) - kRadius), 1.0)
          << what << ": edge pixel " << x << ", " << y << " off the circle";
    }
  }
  // All round: every point of the circle has an edge pixel within 1.5 pixels.
  for (int k = 0; k < 360; ++k) {
    const double a = k * 3.14159265358979323846 / 180;
    const double px = kCx + kRadius * std::cos(a), py = kCy + kRadius * std::sin(a);
    double nearest = 1e9;
    for (uint32_t y = 0; y < kSize; ++y) {
      for (uint32_t x = 0; x < kSize; ++x) {
        if (edges[size_t{y} * kSize + x]) nearest = std::min(nearest, std::hypot(x - px, y - py));
      }
    }
    EXPECT_LE(nearest, 1.5) << what << ": no edge near angle " << k;
  }
  // One pixel thick: about the circumference, not a band.
  EXPECT_LT(count, 2 * 2 * 3.1416 * kRadius) << what;
  EXPECT_GT(count, 0.9 * 2 * 3.1416 * kRadius) << what;
}

TEST(XrayCanny, EdgesOfADiscLieOnItsCircle) {
  const std::vector<float> image = disc_image();
  Buffers b;
  Diagnostics diag;
  size_t count = 0;
  {
    test::AllocationCounter counter;
    ASSERT_EQ(canny_edges(image.data(), kSize, kSize, {}, b.scratch.data(), b.scratch.size(),
                          b.stack.data(), b.stack.size(), b.edges.data(), &count, diag),
              Status::kOk)
        << diag.message();
    EXPECT_EQ(counter.allocations(), 0u);
  }
  expect_on_circle(b.edges, "clean");
  // The enclosed region is the disc: pixels farther than a pixel from the circle agree.
  std::vector<uint8_t> mask(image.size());
  {
    test::AllocationCounter counter;
    enclosed_region(b.edges.data(), kSize, kSize, 0, b.stack.data(), mask.data());
    EXPECT_EQ(counter.allocations(), 0u);
  }
  for (uint32_t y = 0; y < kSize; ++y) {
    for (uint32_t x = 0; x < kSize; ++x) {
      const double r = std::hypot(x - kCx, y - kCy);
      if (std::fabs(r - kRadius) > 1.0) {
        EXPECT_EQ(mask[size_t{y} * kSize + x], r < kRadius ? 1 : 0) << x << ", " << y;
      }
    }
  }
  // A closed outline gives the same region with gap closing; an outline cut open by 2 pixels
  // leaks without it and is closed with gap = 1.
  std::vector<uint8_t> closed(image.size()), cut = b.edges;
  enclosed_region(b.edges.data(), kSize, kSize, 1, b.stack.data(), closed.data());
  for (uint32_t y = 0; y < kSize; ++y) {
    for (uint32_t x = 0; x < kSize; ++x) {
      const size_t i = size_t{y} * kSize + x;
      if (closed[i] == mask[i]) continue;
      // Only pixels next to an edge (in stair corners the outside's way back is blocked) may
      // join the region.
      EXPECT_EQ(closed[i], 1) << x << ", " << y;
      bool next_to_edge = false;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const long u = long{x} + dx, v = long{y} + dy;
          if (u >= 0 && v >= 0 && u < long{kSize} && v < long{kSize}) {
            next_to_edge |= b.edges[static_cast<size_t>(v) * kSize + static_cast<size_t>(u)] != 0;
          }
        }
      }
      EXPECT_TRUE(next_to_edge) << x << ", " << y;
    }
  }
  size_t removed = 0;
  for (uint32_t y = 0; y < kSize; ++y) {
    for (uint32_t x = 0; x < kSize; ++x) {
      // The edge pixels right of the centre within 1 row of it: a gap of 2-3 rows.
      if (x > kCx && std::fabs(y - kCy) < 1.5 && cut[size_t{y} * kSize + x]) {
        cut[size_t{y} * kSize + x] = 0;
        ++removed;
      }
    }
  }
  EXPECT_GT(removed, 0u);
  EXPECT_EQ(enclosed_region(cut.data(), kSize, kSize, 0, b.stack.data(), closed.data()), 0u);
  enclosed_region(cut.data(), kSize, kSize, 2, b.stack.data(), closed.data());
  for (uint32_t y = 0; y < kSize; ++y) {
    for (uint32_t x = 0; x < kSize; ++x) {
      const double r = std::hypot(x - kCx, y - kCy);
      if (std::fabs(r - kRadius) > 2.0) {
        EXPECT_EQ(closed[size_t{y} * kSize + x], r < kRadius ? 1 : 0) << x << ", " << y;
      }
    }
  }
  // Gaussian noise of 3 % of the contrast: smoothing and hysteresis keep the edge on the circle.
  std::vector<float> noisy = image;
  std::mt19937 random(7);
  std::normal_distribution<float> noise(0.0f, 30.0f);
  for (float& v : noisy) v += noise(random);
  CannyOptions options;
  options.sigma = 1.5;
  options.low = 0.2;
  options.high = 0.4;
  ASSERT_EQ(canny_edges(noisy.data(), kSize, kSize, options, b.scratch.data(), b.scratch.size(),
                        b.stack.data(), b.stack.size(), b.edges.data(), &count, diag),
            Status::kOk);
  expect_on_circle(b.edges, "noisy");
  // A flat image has no edges.
  std::vector<float> flat(image.size(), 5.0f);
  ASSERT_EQ(canny_edges(flat.data(), kSize, kSize, {}, b.scratch.data(), b.scratch.size(),
                        b.stack.data(), b.stack.size(), b.edges.data(), &count, diag),
            Status::kOk);
  EXPECT_EQ(count, 0u);
}

TEST(XrayCanny, BadInputIsRefusedByName) {
  const std::vector<float> image = disc_image();
  Buffers b;
  Diagnostics diag;
  auto run = [&](const float* im, uint32_t w, const CannyOptions& o, size_t scratch, size_t stack) {
    return canny_edges(im, w, kSize, o, b.scratch.data(), scratch, b.stack.data(), stack,
                       b.edges.data(), nullptr, diag);
  };
  const size_t s = b.scratch.size(), t = b.stack.size();
  EXPECT_EQ(run(image.data(), 0, {}, s, t), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("0 x"), std::string::npos) << diag.message();
  EXPECT_EQ(run(image.data(), kSize, {}, s - 1, t), Status::kBufferTooSmall);
  EXPECT_NE(std::string(diag.message()).find("scratch"), std::string::npos) << diag.message();
  EXPECT_EQ(run(image.data(), kSize, {}, s, t - 1), Status::kBufferTooSmall);
  EXPECT_NE(std::string(diag.message()).find("stack"), std::string::npos) << diag.message();
  CannyOptions o;
  o.low = 0.5;
  o.high = 0.2;
  EXPECT_EQ(run(image.data(), kSize, o, s, t), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("low"), std::string::npos) << diag.message();
  o = {};
  o.sigma = 11;
  EXPECT_EQ(run(image.data(), kSize, o, s, t), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("sigma"), std::string::npos) << diag.message();
  std::vector<float> bad = image;
  bad[5 * kSize + 3] = NAN;
  EXPECT_EQ(run(bad.data(), kSize, {}, s, t), Status::kNonFinite);
  EXPECT_NE(std::string(diag.message()).find("(3, 5)"), std::string::npos) << diag.message();
}

}  // namespace
}  // namespace ssm::xray
