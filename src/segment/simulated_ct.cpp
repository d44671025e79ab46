// The simulated contrast CT (simulated_ct.h).
#include "segment/simulated_ct.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/result.h"
#include "image/diffusion.h"
#include "segment/label_metrics.h"

namespace ssm {
namespace {

enum Tissue : uint8_t { kAir, kFat, kSoft, kLiver, kTumour, kOrgan, kVessel };

// Standard normal samples: Box-Muller on a fixed generator.
class Normal {
 public:
  explicit Normal(uint64_t seed) : rng_(seed) {}
  double next() {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    constexpr double kScale = 1.0 / 18446744073709551616.0;  // 2^-64
    const double u1 = (static_cast<double>(rng_()) + 0.5) * kScale;
    const double u2 = (static_cast<double>(rng_()) + 0.5) * kScale;
    const double r = std::sqrt(-2 * std::log(u1));
    spare_ = r * std::sin(2 * M_PI * u2);
    have_spare_ = true;
    return r * std::cos(2 * M_PI * u2);
  }

 private:
  std::mt19937_64 rng_;
  double spare_ = 0;
  bool have_spare_ = false;
};

}  // namespace

Status simulate_contrast_ct(const Image& labels, const SimulatedCtOptions& o, Image* ct,
                            Image* truth, Diagnostics& diag, SimulatedCtReport* report) {
  if (labels.dimension != 3 || labels.channels != 1 ||
      labels.values.size() != labels.pixel_count()) {
    return diag.fail(Status::kInvalidArgument,
                     "simulate_contrast_ct: the labels are not a single-channel 3-D map");
  }
  if (!(o.body_margin >= 0) || !(o.texture_sigma > 0) || !(o.tumour_radius >= 0) ||
      !(o.psf_fwhm_voxels >= 0) || !(o.noise_sd >= 0) || !std::isfinite(o.noise_sd) ||
      !std::isfinite(o.tumour_radius) || !std::isfinite(o.body_margin)) {
    return diag.fail(Status::kInvalidArgument,
                     "simulate_contrast_ct: an option is negative or not finite (margin %g, "
                     "texture %g, tumour %g, PSF %g, noise %g)",
                     o.body_margin, o.texture_sigma, o.tumour_radius, o.psf_fwhm_voxels,
                     o.noise_sd);
  }
  const size_t nx = labels.size[0], ny = labels.size[1], nz = labels.size[2];
  const size_t n = labels.values.size();
  const double* h = labels.spacing;
  // 1. Classes; the labels' box in x and y.
  std::vector<uint8_t> tissue(n, kAir);
  size_t box[4] = {nx, 0, ny, 0};
  std::vector<unsigned char> outside_liver(n, 1);
  SimulatedCtReport r;
  for (size_t i = 0; i < n; ++i) {
    const float v = labels.values[i];
    if (v == 0) continue;
    const size_t x = i % nx, y = i / nx % ny;
    box[0] = std::min(box[0], x);
    box[1] = std::max(box[1], x);
    box[2] = std::min(box[2], y);
    box[3] = std::max(box[3], y);
    if (v == static_cast<float>(o.liver_label)) {
      tissue[i] = kLiver;
      outside_liver[i] = 0;
      ++r.liver_voxels;
    } else {
      tissue[i] = v == static_cast<float>(o.organ_label) ? kOrgan : kVessel;
    }
  }
  if (r.liver_voxels == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "simulate_contrast_ct: no voxel has the liver label %d", o.liver_label);
  }
  Image field = labels;
  field.values.resize(n);
  {
    Normal normal(o.seed ^ 0x5eed7e47u);
    for (float& v : field.values) v = static_cast<float>(normal.next());
    SSM_TRY(gaussian_smooth(&field, o.texture_sigma, diag));
  }
  const double cx = 0.5 * (box[0] + box[1]) * h[0], cy = 0.5 * (box[2] + box[3]) * h[1];
  const double ax = 0.5 * (box[1] - box[0]) * h[0] + o.body_margin;
  const double ay = 0.5 * (box[3] - box[2]) * h[1] + o.body_margin;
  for (size_t i = 0; i < n; ++i) {
    if (tissue[i] != kAir) continue;
    const double dx = ((i % nx) * h[0] - cx) / ax, dy = ((i / nx % ny) * h[1] - cy) / ay;
    if (dx * dx + dy * dy <= 1) tissue[i] = field.values[i] > 0 ? kSoft : kFat;
  }
  // 2. The tumour at the deepest liver voxel.
  if (o.tumour_radius > 0) {
    std::vector<double> depth2;
    squared_distance_transform(outside_liver, labels.size, labels.spacing, &depth2);
    // Depth: distance to the nearest non-liver voxel, or to just beyond the grid's faces.
    auto depth = [&](size_t i) {
      const size_t index[3] = {i % nx, i / nx % ny, i / (nx * ny)};
      double d = std::sqrt(depth2[i]);
      for (int a = 0; a < 3; ++a) {
        const double to_face =
            (static_cast<double>(std::min(index[a], labels.size[a] - 1 - index[a])) + 1) * h[a];
        d = std::min(d, to_face);
      }
      return d;
    };
    size_t deepest = n;
    double deepest_depth = -1;
    for (size_t i = 0; i < n; ++i) {
      if (outside_liver[i]) continue;
      const double d = depth(i);
      if (d > deepest_depth) {
        deepest_depth = d;
        deepest = i;
      }
    }
    r.liver_depth = deepest_depth;
    r.tumour_radius = std::min(o.tumour_radius, 0.6 * r.liver_depth);
    const size_t tx = deepest % nx, ty = deepest / nx % ny, tz = deepest / (nx * ny);
    r.tumour_center[0] = tx * h[0];
    r.tumour_center[1] = ty * h[1];
    r.tumour_center[2] = tz * h[2];
    for (size_t i = 0; i < n; ++i) {
      if (tissue[i] != kLiver) continue;
      const double dx = ((i % nx) - static_cast<double>(tx)) * h[0];
      const double dy = ((i / nx % ny) - static_cast<double>(ty)) * h[1];
      const double dz = ((i / (nx * ny)) - static_cast<double>(tz)) * h[2];
      if (dx * dx + dy * dy + dz * dz <= r.tumour_radius * r.tumour_radius) {
        tissue[i] = kTumour;
        ++r.tumour_voxels;
      }
    }
    // Report the centre in world coordinates.
    double world[3];
    for (int c = 0; c < 3; ++c) {
      world[c] = labels.origin[c];
      const double index[3] = {static_cast<double>(tx), static_cast<double>(ty),
                               static_cast<double>(tz)};
      for (int a = 0; a < 3; ++a) world[c] += index[a] * h[a] * labels.axis[a][c];
    }
    for (int c = 0; c < 3; ++c) r.tumour_center[c] = world[c];
  }
  // 3. Intensities, 4. PSF, 5. noise, 6. HU.
  const double hu[7] = {o.air_hu,    o.fat_hu,   o.soft_tissue_hu, o.liver_hu,
                        o.tumour_hu, o.organ_hu, o.vessel_hu};
  Image image = labels;
  image.stored_type = PixelType::kInt16;
  for (size_t i = 0; i < n; ++i) image.values[i] = static_cast<float>(hu[tissue[i]]);
  if (o.psf_fwhm_voxels > 0) {
    const double sigma[3] = {o.psf_fwhm_voxels / 2.3548 * h[0], o.psf_fwhm_voxels / 2.3548 * h[1],
                             o.psf_fwhm_voxels / 2.3548 * h[2]};
    SSM_TRY(gaussian_smooth_axes(&image, sigma, diag));
  }
  Normal normal(o.seed);
  for (float& v : image.values) {
    const double noisy = std::nearbyint(v + o.noise_sd * normal.next());
    v = static_cast<float>(std::clamp(noisy, -1024.0, 3071.0));
  }
  Image labels_out = labels;
  labels_out.stored_type = PixelType::kUInt8;
  for (size_t i = 0; i < n; ++i) {
    labels_out.values[i] = tissue[i] == kLiver ? 1.0f : tissue[i] == kTumour ? 2.0f : 0.0f;
  }
  (void)nz;
  *ct = std::move(image);
  *truth = std::move(labels_out);
  if (report != nullptr) *report = r;
  return Status::kOk;
}

}  // namespace ssm
