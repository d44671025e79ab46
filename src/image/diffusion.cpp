// Gaussian smoothing, gradient magnitude and AOS nonlinear diffusion (diffusion.h).
#include "image/diffusion.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/result.h"

namespace ssm {
namespace {

// Runs body(begin, end) over [0, count) on the pool, or here.
template <typename Body>
void for_range(ThreadPool* pool, size_t count, const Body& body) {
  if (pool == nullptr || pool->size() <= 1 || count < 2) {
    body(size_t{0}, count);
    return;
  }
  auto trampoline = [](void* user, size_t begin, size_t end, unsigned) {
    (*static_cast<const Body*>(user))(begin, end);
  };
  pool->parallel_for(count, std::max<size_t>(1, count / (8 * pool->size())), trampoline,
                     const_cast<Body*>(&body));
}

Status check_volume(const Image& image, const char* what, Diagnostics& diag) {
  if (image.dimension < 2 || image.channels != 1 || image.values.size() != image.pixel_count()) {
    return diag.fail(Status::kInvalidArgument,
                     "%s: needs a single-channel image whose value count is its pixel count", what);
  }
  for (int a = 0; a < 3; ++a) {
    if (!(image.spacing[a] > 0) || !std::isfinite(image.spacing[a])) {
      return diag.fail(Status::kInvalidArgument, "%s: spacing %d is %g", what, a, image.spacing[a]);
    }
  }
  return Status::kOk;
}

// Lines along `axis`: the number of lines, their length, the stride between neighbours and
// the first index of line `line`.
struct Lines {
  size_t count, length, stride;
  size_t first[2];  // strides of the two other axes, in line order
  size_t other_size0;
  size_t start(size_t line) const {
    return (line % other_size0) * first[0] + (line / other_size0) * first[1];
  }
};

Lines lines_along(const Image& image, int axis) {
  const size_t nx = image.size[0], ny = image.size[1], nz = image.size[2];
  const size_t strides[3] = {1, nx, nx * ny};
  Lines l{};
  l.length = image.size[axis];
  l.stride = strides[axis];
  const int a = axis == 0 ? 1 : 0, b = axis == 2 ? 1 : 2;
  l.first[0] = strides[a];
  l.first[1] = strides[b];
  l.other_size0 = image.size[a];
  l.count = image.size[a] * image.size[b];
  (void)nz;
  return l;
}

void smooth_axis(const Image& image, int axis, double sigma_mm, const std::vector<float>& in,
                 std::vector<float>* out, ThreadPool* pool) {
  const Lines l = lines_along(image, axis);
  const double sigma = sigma_mm / image.spacing[axis];  // voxels
  const int radius = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
  std::vector<double> kernel(static_cast<size_t>(2 * radius + 1));
  for (int i = -radius; i <= radius; ++i) {
    kernel[static_cast<size_t>(i + radius)] = std::exp(-0.5 * i * i / (sigma * sigma));
  }
  double norm = 0;
  for (const double w : kernel) norm += w;
  for (double& w : kernel) w /= norm;
  for_range(pool, l.count, [&](size_t begin, size_t end) {
    // Each line is gathered once into a buffer padded with its border values, so the taps read
    // contiguous memory whatever the axis.
    const size_t r = static_cast<size_t>(radius);
    std::vector<double> padded(l.length + 2 * r);
    for (size_t line = begin; line < end; ++line) {
      const size_t s = l.start(line);
      for (size_t i = 0; i < l.length; ++i) padded[r + i] = in[s + i * l.stride];
      for (size_t i = 0; i < r; ++i) {
        padded[i] = padded[r];
        padded[r + l.length + i] = padded[r + l.length - 1];
      }
      for (size_t i = 0; i < l.length; ++i) {
        const double* window = padded.data() + i;
        double sum = 0;
        for (size_t k = 0; k < kernel.size(); ++k) sum += kernel[k] * window[k];
        (*out)[s + i * l.stride] = static_cast<float>(sum);
      }
    }
  });
}

void smooth(const Image& image, double sigma, std::vector<float>* values, ThreadPool* pool) {
  std::vector<float> scratch(values->size());
  for (int axis = 0; axis < 3; ++axis) {
    if (image.size[axis] < 2 || sigma <= 0) continue;
    smooth_axis(image, axis, sigma, *values, &scratch, pool);
    values->swap(scratch);
  }
}

// |grad u|^2 at every voxel into `out`.
void gradient_squared(const Image& image, const std::vector<float>& u, std::vector<float>* out,
                      ThreadPool* pool) {
  const size_t nx = image.size[0], ny = image.size[1], nz = image.size[2];
  const size_t strides[3] = {1, nx, nx * ny};
  for_range(pool, ny * nz, [&](size_t begin, size_t end) {
    for (size_t row = begin; row < end; ++row) {
      const size_t y = row % ny, z = row / ny;
      const size_t index3[3] = {0, y, z};
      for (size_t x = 0; x < nx; ++x) {
        const size_t i = row * nx + x;
        const size_t position[3] = {x, index3[1], index3[2]};
        double sum = 0;
        for (int a = 0; a < 3; ++a) {
          const size_t n = image.size[a];
          if (n < 2) continue;
          const size_t p = position[a];
          const size_t lo = p == 0 ? i : i - strides[a];
          const size_t hi = p + 1 == n ? i : i + strides[a];
          const double span = (p == 0 || p + 1 == n ? 1.0 : 2.0) * image.spacing[a];
          const double d = (static_cast<double>(u[hi]) - u[lo]) / span;
          sum += d * d;
        }
        (*out)[i] = static_cast<float>(sum);
      }
    }
  });
}

}  // namespace

DiffusionParameters table51_pass(int pass) {
  DiffusionParameters p;
  p.sigma = pass == 1 ? 3.0 : 1.0;
  p.lambda = std::sqrt(10.0);  // eq. 5.4 compares |grad u_sigma|^2 with lambda = 10
  return p;
}

double diffusivity(double gradient_magnitude, double lambda) {
  if (gradient_magnitude <= 0) return 1.0;
  const double r = gradient_magnitude / lambda;
  const double r2 = r * r, r4 = r2 * r2;
  return 1.0 - std::exp(-3.315 / (r4 * r4));
}

Status gaussian_smooth(Image* image, double sigma, Diagnostics& diag, ThreadPool* pool) {
  SSM_TRY(check_volume(*image, "gaussian_smooth", diag));
  if (!(sigma >= 0) || !std::isfinite(sigma)) {
    return diag.fail(Status::kInvalidArgument, "gaussian_smooth: sigma %g (must be >= 0)", sigma);
  }
  smooth(*image, sigma, &image->values, pool);
  return Status::kOk;
}

Status gaussian_smooth_axes(Image* image, const double sigma[3], Diagnostics& diag,
                            ThreadPool* pool) {
  SSM_TRY(check_volume(*image, "gaussian_smooth_axes", diag));
  for (int axis = 0; axis < 3; ++axis) {
    if (!(sigma[axis] >= 0) || !std::isfinite(sigma[axis])) {
      return diag.fail(Status::kInvalidArgument,
                       "gaussian_smooth_axes: sigma %g on axis %d (must be >= 0)", sigma[axis],
                       axis);
    }
  }
  std::vector<float> scratch(image->values.size());
  for (int axis = 0; axis < 3; ++axis) {
    if (image->size[axis] < 2 || sigma[axis] <= 0) continue;
    smooth_axis(*image, axis, sigma[axis], image->values, &scratch, pool);
    image->values.swap(scratch);
  }
  return Status::kOk;
}

Status gradient_magnitude(const Image& image, Image* out, Diagnostics& diag, ThreadPool* pool) {
  SSM_TRY(check_volume(image, "gradient_magnitude", diag));
  std::vector<float> g(image.values.size());
  gradient_squared(image, image.values, &g, pool);
  for (float& v : g) v = std::sqrt(v);
  Image result = image;
  result.values = std::move(g);
  result.stored_type = PixelType::kFloat32;
  *out = std::move(result);
  return Status::kOk;
}

Status diffuse(Image* image, const DiffusionParameters& p, Diagnostics& diag, ThreadPool* pool) {
  SSM_TRY(check_volume(*image, "diffuse", diag));
  auto positive = [&](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v)) {
      return diag.fail(Status::kInvalidArgument, "diffuse: %s = %g (must be finite and > 0)", name,
                       v);
    }
    return Status::kOk;
  };
  SSM_TRY(positive(p.time, "time"));
  SSM_TRY(positive(p.time_step, "time_step"));
  SSM_TRY(positive(p.lambda, "lambda"));
  if (!(p.sigma >= 0) || !std::isfinite(p.sigma)) {
    return diag.fail(Status::kInvalidArgument, "diffuse: sigma = %g (must be >= 0)", p.sigma);
  }
  const size_t count = image->values.size();
  std::vector<float> smoothed(count), g(count), next(count);
  const int steps = static_cast<int>(std::ceil(p.time / p.time_step - 1e-9));
  int axes = 0;
  for (int a = 0; a < 3; ++a) axes += image->size[a] > 1 ? 1 : 0;
  for (int step = 0; step < steps; ++step) {
    const double tau = std::min(p.time_step, p.time - step * p.time_step);
    // Diffusivity from the smoothed image.
    smoothed = image->values;
    smooth(*image, p.sigma, &smoothed, pool);
    gradient_squared(*image, smoothed, &g, pool);
    for (float& v : g) v = static_cast<float>(diffusivity(std::sqrt(v), p.lambda));
    std::fill(next.begin(), next.end(), 0.0f);
    const std::vector<float>& u = image->values;
    for (int axis = 0; axis < 3; ++axis) {
      if (image->size[axis] < 2) continue;
      const Lines l = lines_along(*image, axis);
      const double k = axes * tau / (image->spacing[axis] * image->spacing[axis]);
      for_range(pool, l.count, [&](size_t begin, size_t end) {
        std::vector<double> lower(l.length), diagonal(l.length), upper(l.length), rhs(l.length);
        for (size_t line = begin; line < end; ++line) {
          const size_t s = l.start(line);
          // (I - axes tau A) x = u on the line: Thomas algorithm (diagonally dominant).
          for (size_t i = 0; i < l.length; ++i) {
            const size_t at = s + i * l.stride;
            const double left = i == 0 ? 0.0 : 0.5 * (g[at] + g[at - l.stride]);
            const double right = i + 1 == l.length ? 0.0 : 0.5 * (g[at] + g[at + l.stride]);
            lower[i] = -k * left;
            upper[i] = -k * right;
            diagonal[i] = 1.0 + k * (left + right);
            rhs[i] = u[at];
          }
          for (size_t i = 1; i < l.length; ++i) {
            const double m = lower[i] / diagonal[i - 1];
            diagonal[i] -= m * upper[i - 1];
            rhs[i] -= m * rhs[i - 1];
          }
          rhs[l.length - 1] /= diagonal[l.length - 1];
          for (size_t i = l.length - 1; i-- > 0;) {
            rhs[i] = (rhs[i] - upper[i] * rhs[i + 1]) / diagonal[i];
          }
          for (size_t i = 0; i < l.length; ++i) {
            next[s + i * l.stride] += static_cast<float>(rhs[i] / axes);
          }
        }
      });
    }
    image->values.swap(next);
  }
  image->stored_type = PixelType::kFloat32;
  return Status::kOk;
}

}  // namespace ssm
