#include "xray/canny.h"

#include <algorithm>
#include <cmath>

namespace ssm::xray {

namespace {

constexpr int kMaxRadius = 30;  // ceil(3 * kMaxCannySigma)

// Separable Gaussian: in -> tmp (along rows) -> out (along columns), borders replicated.
void gaussian(const float* in, uint32_t w, uint32_t h, double sigma, float* tmp, float* out) {
  const size_t n = size_t{w} * h;
  if (!(sigma > 0)) {
    std::copy(in, in + n, out);
    return;
  }
  const int radius = std::min(kMaxRadius, static_cast<int>(std::ceil(3 * sigma)));
  double kernel[kMaxRadius + 1];
  double total = 0;
  for (int k = 0; k <= radius; ++k) {
    kernel[k] = std::exp(-0.5 * k * k / (sigma * sigma));
    total += k == 0 ? kernel[k] : 2 * kernel[k];
  }
  for (int k = 0; k <= radius; ++k) kernel[k] /= total;
  const auto clamp = [](long i, uint32_t size) {
    return static_cast<size_t>(std::clamp(i, 0L, static_cast<long>(size) - 1));
  };
  for (uint32_t y = 0; y < h; ++y) {
    const float* row = in + size_t{y} * w;
    for (uint32_t x = 0; x < w; ++x) {
      double s = kernel[0] * row[x];
      for (int k = 1; k <= radius; ++k) {
        s += kernel[k] * (row[clamp(long{x} - k, w)] + row[clamp(long{x} + k, w)]);
      }
      tmp[size_t{y} * w + x] = static_cast<float>(s);
    }
  }
  for (uint32_t y = 0; y < h; ++y) {
    for (uint32_t x = 0; x < w; ++x) {
      double s = kernel[0] * tmp[size_t{y} * w + x];
      for (int k = 1; k <= radius; ++k) {
        s += kernel[k] * (tmp[clamp(long{y} - k, h) * w + x] + tmp[clamp(long{y} + k, h) * w + x]);
      }
      out[size_t{y} * w + x] = static_cast<float>(s);
    }
  }
}

}  // namespace

Status canny_edges(const float* image, uint32_t width, uint32_t height, const CannyOptions& options,
                   float* scratch, size_t scratch_count, uint32_t* stack, size_t stack_count,
                   uint8_t* edges, size_t* edge_count, Diagnostics& diag) {
  if (image == nullptr || scratch == nullptr || stack == nullptr || edges == nullptr) {
    return diag.fail(Status::kNullArgument, "Canny: image, scratch, stack or edges is NULL");
  }
  if (width == 0 || height == 0) {
    return diag.fail(Status::kInvalidArgument, "Canny: the image is %u x %u", width, height);
  }
  const size_t n = size_t{width} * height;
  if (scratch_count < canny_scratch_floats(width, height)) {
    return diag.fail(Status::kBufferTooSmall, "Canny: scratch holds %zu floats, %zu needed",
                     scratch_count, canny_scratch_floats(width, height));
  }
  if (stack_count < n) {
    return diag.fail(Status::kBufferTooSmall, "Canny: stack holds %zu entries, %zu needed",
                     stack_count, n);
  }
  if (!std::isfinite(options.sigma) || options.sigma < 0 || options.sigma > kMaxCannySigma) {
    return diag.fail(Status::kInvalidArgument, "Canny: sigma %g (0 to %g pixels)", options.sigma,
                     kMaxCannySigma);
  }
  if (!std::isfinite(options.low) || !std::isfinite(options.high) || options.low < 0 ||
      options.low > options.high) {
    return diag.fail(Status::kInvalidArgument,
                     "Canny: thresholds low %g, high %g (need 0 <= low <= high)", options.low,
                     options.high);
  }
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(image[i])) {
      return diag.fail(Status::kNonFinite, "Canny: pixel (%zu, %zu) is not finite", i % width,
                       i / width);
    }
  }
  float* smooth = scratch;
  float* magnitude = scratch + n;
  float* tmp = scratch + 2 * n;
  gaussian(image, width, height, options.sigma, tmp, smooth);
  // Sobel gradient; the direction sector (0: x, 1: diagonal +, 2: y, 3: diagonal -) in tmp.
  const auto at = [&](long x, long y) {
    x = std::clamp(x, 0L, static_cast<long>(width) - 1);
    y = std::clamp(y, 0L, static_cast<long>(height) - 1);
    return double{smooth[static_cast<size_t>(y) * width + static_cast<size_t>(x)]};
  };
  double largest = 0;
  for (long y = 0; y < height; ++y) {
    for (long x = 0; x < width; ++x) {
      const double gx = (at(x + 1, y - 1) + 2 * at(x + 1, y) + at(x + 1, y + 1)) -
                        (at(x - 1, y - 1) + 2 * at(x - 1, y) + at(x - 1, y + 1));
      const double gy = (at(x - 1, y + 1) + 2 * at(x, y + 1) + at(x + 1, y + 1)) -
                        (at(x - 1, y - 1) + 2 * at(x, y - 1) + at(x + 1, y - 1));
      const double m = 0.125 * std::hypot(gx, gy);  // per pixel for a unit ramp
      const size_t i = static_cast<size_t>(y) * width + static_cast<size_t>(x);
      magnitude[i] = static_cast<float>(m);
      largest = std::max(largest, m);
      // Angle of the gradient in [0, 180): sectors of 45 degrees centred on 0, 45, 90, 135.
      double angle = std::atan2(gy, gx) * 180.0 / 3.14159265358979323846;
      if (angle < 0) angle += 180;
      tmp[i] = static_cast<float>(static_cast<int>((angle + 22.5) / 45.0) % 4);
    }
  }
  const double scale = options.relative ? largest : 1.0;
  const double low = options.low * scale, high = options.high * scale;
  // Non-maximum suppression: 2 = strong, 1 = weak candidate, 0 = none.
  static constexpr int kStep[4][2] = {{1, 0}, {1, 1}, {0, 1}, {-1, 1}};
  const auto mag = [&](long x, long y) {
    if (x < 0 || y < 0 || x >= static_cast<long>(width) || y >= static_cast<long>(height))
      return 0.0;
    return double{magnitude[static_cast<size_t>(y) * width + static_cast<size_t>(x)]};
  };
  size_t top = 0;
  for (long y = 0; y < height; ++y) {
    for (long x = 0; x < width; ++x) {
      const size_t i = static_cast<size_t>(y) * width + static_cast<size_t>(x);
      const double m = magnitude[i];
      edges[i] = 0;
      if (!(m > 0) || m < low) continue;
      const int s = static_cast<int>(tmp[i]);
      const double ahead = mag(x + kStep[s][0], y + kStep[s][1]);
      const double behind = mag(x - kStep[s][0], y - kStep[s][1]);
      // Ties: keep the pixel on the lower-index side of a plateau only (no doubled edges).
      if (m < ahead || m <= behind) continue;
      if (m >= high) {
        edges[i] = 2;
        stack[top++] = static_cast<uint32_t>(i);
      } else {
        edges[i] = 1;
      }
    }
  }
  // Hysteresis: grow the strong edges through 8-connected weak pixels.
  while (top > 0) {
    const uint32_t i = stack[--top];
    const long x = i % width, y = i / width;
    for (long dy = -1; dy <= 1; ++dy) {
      for (long dx = -1; dx <= 1; ++dx) {
        const long u = x + dx, v = y + dy;
        if (u < 0 || v < 0 || u >= static_cast<long>(width) || v >= static_cast<long>(height)) {
          continue;
        }
        const size_t j = static_cast<size_t>(v) * width + static_cast<size_t>(u);
        if (edges[j] == 1) {
          edges[j] = 2;
          stack[top++] = static_cast<uint32_t>(j);
        }
      }
    }
  }
  size_t count = 0;
  for (size_t i = 0; i < n; ++i) {
    edges[i] = edges[i] == 2 ? 1 : 0;
    count += edges[i];
  }
  if (edge_count != nullptr) *edge_count = count;
  return Status::kOk;
}

size_t enclosed_region(const uint8_t* edges, uint32_t width, uint32_t height, uint32_t gap,
                       uint32_t* stack, uint8_t* mask) {
  const size_t n = size_t{width} * height;
  constexpr uint8_t kBlocked = 1, kOutside = 2;
  // Blocked: within `gap` pixels (Chebyshev) of an edge pixel, by separable dilation.
  for (size_t i = 0; i < n; ++i) mask[i] = edges[i] ? kBlocked : 0;
  for (uint32_t pass = 0; pass < gap; ++pass) {
    for (size_t i = 0; i < n; ++i) {
      if (mask[i] & kBlocked) mask[i] |= 4;  // blocked before this pass
    }
    for (uint32_t y = 0; y < height; ++y) {
      for (uint32_t x = 0; x < width; ++x) {
        bool near = false;
        for (int dy = -1; dy <= 1 && !near; ++dy) {
          for (int dx = -1; dx <= 1 && !near; ++dx) {
            const long u = long{x} + dx, v = long{y} + dy;
            if (u < 0 || v < 0 || u >= long{width} || v >= long{height}) continue;
            near = (mask[static_cast<size_t>(v) * width + static_cast<size_t>(u)] & 4) != 0;
          }
        }
        if (near) mask[size_t{y} * width + x] |= kBlocked;
      }
    }
    for (size_t i = 0; i < n; ++i) mask[i] &= static_cast<uint8_t>(~4u);
  }
  // Outside: reached from the border through 4-connected unblocked pixels.
  size_t top = 0;
  const auto seed = [&](size_t i, uint8_t passable) {
    if (!(mask[i] & kOutside) && !(mask[i] & passable)) {
      mask[i] |= kOutside;
      stack[top++] = static_cast<uint32_t>(i);
    }
  };
  const auto flood = [&](uint8_t blocking) {
    while (top > 0) {
      const uint32_t i = stack[--top];
      const uint32_t x = i % width, y = i / width;
      if (x > 0) seed(i - 1, blocking);
      if (x + 1 < width) seed(i + 1, blocking);
      if (y > 0) seed(i - width, blocking);
      if (y + 1 < height) seed(i + width, blocking);
    }
  };
  for (uint32_t x = 0; x < width; ++x) {
    seed(x, kBlocked);
    seed(size_t{height - 1} * width + x, kBlocked);
  }
  for (uint32_t y = 0; y < height; ++y) {
    seed(size_t{y} * width, kBlocked);
    seed(size_t{y} * width + width - 1, kBlocked);
  }
  flood(kBlocked);
  // Give back the dilation: the outside grows `gap` steps into non-edge pixels, which
  // returns it to the edges where they are closed and cannot cross a gap of <= 2 gap pixels.
  for (uint32_t pass = 0; pass < gap; ++pass) {
    for (size_t i = 0; i < n; ++i) {
      if (mask[i] & kOutside) mask[i] |= 4;
    }
    for (uint32_t y = 0; y < height; ++y) {
      for (uint32_t x = 0; x < width; ++x) {
        const size_t i = size_t{y} * width + x;
        if ((mask[i] & kOutside) || edges[i]) continue;
        bool near = false;
        for (int dy = -1; dy <= 1 && !near; ++dy) {
          for (int dx = -1; dx <= 1 && !near; ++dx) {
            if ((dx != 0) == (dy != 0)) continue;  // 4-neighbours
            const long u = long{x} + dx, v = long{y} + dy;
            if (u < 0 || v < 0 || u >= long{width} || v >= long{height}) continue;
            near = (mask[static_cast<size_t>(v) * width + static_cast<size_t>(u)] & 4) != 0;
          }
        }
        if (near) mask[i] |= kOutside;
      }
    }
    for (size_t i = 0; i < n; ++i) mask[i] &= static_cast<uint8_t>(~4u);
  }
  // The outline: edge pixels with a 4-neighbour outside (or on the border); not part of the
  // region. Edges inside it (an inner table) are.
  size_t count = 0;
  for (uint32_t y = 0; y < height; ++y) {
    for (uint32_t x = 0; x < width; ++x) {
      const size_t i = size_t{y} * width + x;
      bool in = !(mask[i] & kOutside);
      if (in && edges[i]) {
        const bool border = x == 0 || y == 0 || x + 1 == width || y + 1 == height;
        in = !border && !(mask[i - 1] & kOutside) && !(mask[i + 1] & kOutside) &&
             !(mask[i - width] & kOutside) && !(mask[i + width] & kOutside);
      }
      mask[i] |= in ? 8 : 0;
    }
  }
  for (size_t i = 0; i < n; ++i) {
    mask[i] = (mask[i] & 8) ? 1 : 0;
    count += mask[i];
  }
  return count;
}

}  // namespace ssm::xray
