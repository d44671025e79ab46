#include "xray/image_features.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ssm::xray {

namespace {

// Stands in for "no feature" inside the transform: larger than any squared distance of an
// image, small enough that sums and differences of two of them stay finite and exact enough.
constexpr double kFar = 1e20;

// The 1-D squared distance transform of f (n samples) into d: d(p) = min_q (p - q)^2 + f(q).
// v: n parabola locations, z: n + 1 boundaries (Felzenszwalb & Huttenlocher, Alg. 1).
void transform_line(const double* f, size_t n, double* d, double* v, double* z) {
  size_t k = 0;
  v[0] = 0;
  z[0] = -std::numeric_limits<double>::infinity();
  z[1] = std::numeric_limits<double>::infinity();
  for (size_t q = 1; q < n; ++q) {
    const double x = static_cast<double>(q);
    const double fq = f[q] + x * x;
    double s = 0;
    // z[0] = -inf: the loop never pops the first parabola.
    for (;;) {
      const double r = v[k];
      s = (fq - (f[static_cast<size_t>(r)] + r * r)) / (2 * (x - r));
      if (s > z[k]) break;
      --k;
    }
    ++k;
    v[k] = x;
    z[k] = s;
    z[k + 1] = std::numeric_limits<double>::infinity();
  }
  k = 0;
  for (size_t p = 0; p < n; ++p) {
    const double x = static_cast<double>(p);
    while (z[k + 1] < x) ++k;
    const double r = v[k];
    d[p] = (x - r) * (x - r) + f[static_cast<size_t>(r)];
  }
}

}  // namespace

size_t silhouette(const float* thickness, size_t count, uint8_t* mask) {
  size_t inside = 0;
  for (size_t i = 0; i < count; ++i) {
    mask[i] = thickness[i] > 0 ? 1 : 0;
    inside += mask[i];
  }
  return inside;
}

size_t contour(const uint8_t* mask, uint32_t width, uint32_t height, uint8_t* out) {
  size_t pixels = 0;
  for (uint32_t y = 0; y < height; ++y) {
    for (uint32_t x = 0; x < width; ++x) {
      const size_t i = size_t{y} * width + x;
      uint8_t edge = 0;
      if (mask[i] != 0) {
        edge = x == 0 || y == 0 || x + 1 == width || y + 1 == height || mask[i - 1] == 0 ||
                       mask[i + 1] == 0 || mask[i - width] == 0 || mask[i + width] == 0
                   ? 1
                   : 0;
      }
      out[i] = edge;
      pixels += edge;
    }
  }
  return pixels;
}

size_t distance_transform_scratch(uint32_t width, uint32_t height) {
  const size_t n = std::max(width, height);
  return 4 * n + 1;  // f, d, v: n each; z: n + 1
}

Status squared_distance_transform(const uint8_t* features, uint32_t width, uint32_t height,
                                  float* out, double* scratch, size_t scratch_count,
                                  Diagnostics& diag) {
  if (features == nullptr || out == nullptr || scratch == nullptr) {
    return diag.fail(Status::kNullArgument, "distance transform: a buffer is NULL");
  }
  if (width == 0 || height == 0) {
    return diag.fail(Status::kInvalidArgument, "distance transform: image is %u x %u", width,
                     height);
  }
  const size_t needed = distance_transform_scratch(width, height);
  if (scratch_count < needed) {
    return diag.fail(Status::kBufferTooSmall,
                     "distance transform: scratch holds %zu doubles, %u x %u needs %zu",
                     scratch_count, width, height, needed);
  }
  const size_t n = std::max(width, height);
  double* f = scratch;
  double* d = f + n;
  double* v = d + n;
  double* z = v + n;
  // Columns first, into out (values up to height^2 or kFar, which float holds as ~1e20).
  for (uint32_t x = 0; x < width; ++x) {
    for (uint32_t y = 0; y < height; ++y) {
      f[y] = features[size_t{y} * width + x] != 0 ? 0.0 : kFar;
    }
    transform_line(f, height, d, v, z);
    for (uint32_t y = 0; y < height; ++y) out[size_t{y} * width + x] = static_cast<float>(d[y]);
  }
  // Then rows; a column without features kept ~kFar, so the sum stays ~kFar.
  for (uint32_t y = 0; y < height; ++y) {
    float* row = out + size_t{y} * width;
    for (uint32_t x = 0; x < width; ++x) f[x] = std::min(static_cast<double>(row[x]), kFar);
    transform_line(f, width, d, v, z);
    for (uint32_t x = 0; x < width; ++x) {
      row[x] =
          d[x] >= 0.5 * kFar ? std::numeric_limits<float>::infinity() : static_cast<float>(d[x]);
    }
  }
  return Status::kOk;
}

Status contour_distance(const uint8_t* mask_a, const uint8_t* mask_b, uint32_t width,
                        uint32_t height, const ContourBuffers& b, ContourDistance* out,
                        Diagnostics& diag) {
  if (mask_a == nullptr || mask_b == nullptr || out == nullptr || b.contour_a == nullptr ||
      b.contour_b == nullptr || b.distance_a == nullptr || b.distance_b == nullptr) {
    return diag.fail(Status::kNullArgument, "contour distance: a buffer is NULL");
  }
  ContourDistance result;
  result.pixels_a = contour(mask_a, width, height, b.contour_a);
  result.pixels_b = contour(mask_b, width, height, b.contour_b);
  if (result.pixels_a == 0 || result.pixels_b == 0) {
    const bool both = result.pixels_a == 0 && result.pixels_b == 0;
    result.d = both ? 0 : std::numeric_limits<double>::infinity();
    result.rms = result.d;
    result.max = result.d;
    *out = result;
    return Status::kOk;
  }
  Status status = squared_distance_transform(b.contour_a, width, height, b.distance_a, b.scratch,
                                             b.scratch_count, diag);
  if (status != Status::kOk) return status;
  status = squared_distance_transform(b.contour_b, width, height, b.distance_b, b.scratch,
                                      b.scratch_count, diag);
  if (status != Status::kOk) return status;
  double sum = 0;
  double largest = 0;
  const size_t pixels = size_t{width} * height;
  for (size_t i = 0; i < pixels; ++i) {
    if (b.contour_a[i] != 0) {
      sum += b.distance_b[i];
      largest = std::max(largest, static_cast<double>(b.distance_b[i]));
    }
    if (b.contour_b[i] != 0) {
      sum += b.distance_a[i];
      largest = std::max(largest, static_cast<double>(b.distance_a[i]));
    }
  }
  result.d = sum;
  result.rms = std::sqrt(sum / static_cast<double>(result.pixels_a + result.pixels_b));
  result.max = std::sqrt(largest);
  *out = result;
  return Status::kOk;
}

void downsample_mean(const float* in, uint32_t width, uint32_t height, float* out) {
  const uint32_t w = coarser_size(width);
  const uint32_t h = coarser_size(height);
  for (uint32_t j = 0; j < h; ++j) {
    for (uint32_t i = 0; i < w; ++i) {
      double sum = 0;
      int n = 0;
      for (uint32_t y = 2 * j; y < std::min(2 * j + 2, height); ++y) {
        for (uint32_t x = 2 * i; x < std::min(2 * i + 2, width); ++x) {
          sum += in[size_t{y} * width + x];
          ++n;
        }
      }
      out[size_t{j} * w + i] = static_cast<float>(sum / n);
    }
  }
}

void downsample_any(const uint8_t* in, uint32_t width, uint32_t height, uint8_t* out) {
  const uint32_t w = coarser_size(width);
  const uint32_t h = coarser_size(height);
  for (uint32_t j = 0; j < h; ++j) {
    for (uint32_t i = 0; i < w; ++i) {
      uint8_t any = 0;
      for (uint32_t y = 2 * j; y < std::min(2 * j + 2, height); ++y) {
        for (uint32_t x = 2 * i; x < std::min(2 * i + 2, width); ++x) {
          any = static_cast<uint8_t>(any | (in[size_t{y} * width + x] != 0 ? 1 : 0));
        }
      }
      out[size_t{j} * w + i] = any;
    }
  }
}

void overlay_picture(const float* values, uint32_t width, uint32_t height, float max_value,
                     const uint8_t* contour_a, const uint8_t* contour_b, uint8_t* rgb) {
  const size_t pixels = size_t{width} * height;
  const float scale = max_value > 0 ? 255.0f / max_value : 0.0f;
  for (size_t i = 0; i < pixels; ++i) {
    const float g = values[i] * scale;
    const auto gray = static_cast<uint8_t>(std::isnan(g) ? 0 : std::clamp(g, 0.0f, 255.0f));
    uint8_t* p = rgb + 3 * i;
    p[0] = p[1] = p[2] = gray;
    const bool a = contour_a != nullptr && contour_a[i] != 0;
    const bool b = contour_b != nullptr && contour_b[i] != 0;
    if (a || b) {
      p[0] = a ? 255 : 0;
      p[1] = b ? 255 : 0;
      p[2] = 0;
    }
  }
}

}  // namespace ssm::xray
