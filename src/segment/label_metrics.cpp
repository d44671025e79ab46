// Label-map comparison and the MICCAI 2007 scores (label_metrics.h).
#include "segment/label_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/result.h"

namespace ssm {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// 1-D squared distance transform of f (sampled every h) into d: Felzenszwalb & Huttenlocher,
// "Distance transforms of sampled functions" (2012), Alg. 1, with positions i * h.
void transform_line(const double* f, size_t n, double h, double* d, std::vector<size_t>& v,
                    std::vector<double>& z) {
  v.resize(n);
  z.resize(n + 1);
  size_t k = 0;
  size_t first = 0;
  while (first < n && f[first] == kInfinity) ++first;
  if (first == n) {
    for (size_t i = 0; i < n; ++i) d[i] = kInfinity;
    return;
  }
  v[0] = first;
  z[0] = -kInfinity;
  z[1] = kInfinity;
  for (size_t q = first + 1; q < n; ++q) {
    if (f[q] == kInfinity) continue;
    const double xq = static_cast<double>(q) * h;
    double s;
    while (true) {
      const double xv = static_cast<double>(v[k]) * h;
      s = ((f[q] + xq * xq) - (f[v[k]] + xv * xv)) / (2 * (xq - xv));
      if (s <= z[k]) {  // never for k == 0: z[0] = -inf
        --k;
      } else {
        break;
      }
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = kInfinity;
  }
  k = 0;
  for (size_t q = 0; q < n; ++q) {
    const double xq = static_cast<double>(q) * h;
    while (z[k + 1] < xq) ++k;
    const double dx = xq - static_cast<double>(v[k]) * h;
    d[q] = dx * dx + f[v[k]];
  }
}

Status check_map(const Image& image, const char* what, Diagnostics& diag) {
  if (image.channels != 1 || image.values.size() != image.pixel_count() || image.dimension < 2) {
    return diag.fail(Status::kInvalidArgument,
                     "compare_label_maps: the %s is not a single-channel label map", what);
  }
  return Status::kOk;
}

}  // namespace

double challenge_score(double value, double rater) {
  if (!std::isfinite(value)) return 0;
  return std::max(0.0, 100.0 - 25.0 * std::fabs(value) / rater);
}

void squared_distance_transform(const std::vector<unsigned char>& mask, const size_t size[3],
                                const double spacing[3], std::vector<double>* out) {
  const size_t nx = size[0], ny = size[1], nz = size[2];
  out->assign(mask.size(), 0.0);
  for (size_t i = 0; i < mask.size(); ++i) (*out)[i] = mask[i] ? 0.0 : kInfinity;
  const size_t strides[3] = {1, nx, nx * ny};
  std::vector<double> f, d;
  std::vector<size_t> v;
  std::vector<double> z;
  for (int axis = 0; axis < 3; ++axis) {
    const size_t n = size[axis];
    if (n < 2) continue;
    f.resize(n);
    d.resize(n);
    const int a = axis == 0 ? 1 : 0, b = axis == 2 ? 1 : 2;
    for (size_t j = 0; j < size[b]; ++j) {
      for (size_t i = 0; i < size[a]; ++i) {
        const size_t start = i * strides[a] + j * strides[b];
        for (size_t q = 0; q < n; ++q) f[q] = (*out)[start + q * strides[axis]];
        transform_line(f.data(), n, spacing[axis], d.data(), v, z);
        for (size_t q = 0; q < n; ++q) (*out)[start + q * strides[axis]] = d[q];
      }
    }
  }
  (void)nz;
}

std::vector<unsigned char> border_voxels(const std::vector<unsigned char>& mask,
                                         const size_t size[3]) {
  const long nx = static_cast<long>(size[0]), ny = static_cast<long>(size[1]),
             nz = static_cast<long>(size[2]);
  std::vector<unsigned char> border(mask.size(), 0);
  auto inside = [&](long x, long y, long z) {
    if (x < 0 || y < 0 || z < 0 || x >= nx || y >= ny || z >= nz) return false;
    return mask[static_cast<size_t>((z * ny + y) * nx + x)] != 0;
  };
  for (long z = 0; z < nz; ++z) {
    for (long y = 0; y < ny; ++y) {
      for (long x = 0; x < nx; ++x) {
        if (!inside(x, y, z)) continue;
        bool edge = false;
        for (int dz = -1; dz <= 1 && !edge; ++dz) {
          for (int dy = -1; dy <= 1 && !edge; ++dy) {
            for (int dx = -1; dx <= 1 && !edge; ++dx) {
              const int manhattan = std::abs(dx) + std::abs(dy) + std::abs(dz);
              if (manhattan == 0 || manhattan == 3) continue;  // 18-neighbourhood
              edge = !inside(x + dx, y + dy, z + dz);
            }
          }
        }
        border[static_cast<size_t>((z * ny + y) * nx + x)] = edge ? 1 : 0;
      }
    }
  }
  return border;
}

Status compare_label_maps(const Image& segmentation, const Image& reference, int label,
                          LabelMetrics* out, Diagnostics& diag) {
  SSM_TRY(check_map(segmentation, "segmentation", diag));
  SSM_TRY(check_map(reference, "reference", diag));
  for (int a = 0; a < 3; ++a) {
    if (segmentation.size[a] != reference.size[a] ||
        std::fabs(segmentation.spacing[a] - reference.spacing[a]) > 1e-6 * reference.spacing[a]) {
      return diag.fail(Status::kInvalidArgument,
                       "compare_label_maps: the grids differ on axis %d (%zu voxels of %g mm "
                       "against %zu of %g mm)",
                       a, segmentation.size[a], segmentation.spacing[a], reference.size[a],
                       reference.spacing[a]);
    }
  }
  const size_t n = reference.values.size();
  std::vector<unsigned char> a(n), b(n);
  auto member = [label](float v) { return label < 0 ? v != 0 : v == static_cast<float>(label); };
  LabelMetrics m;
  for (size_t i = 0; i < n; ++i) {
    a[i] = member(segmentation.values[i]) ? 1 : 0;
    b[i] = member(reference.values[i]) ? 1 : 0;
    m.segmentation_voxels += a[i];
    m.reference_voxels += b[i];
    m.intersection_voxels += a[i] & b[i];
  }
  if (m.reference_voxels == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "compare_label_maps: the reference has no voxel of label %d", label);
  }
  const double va = static_cast<double>(m.segmentation_voxels);
  const double vb = static_cast<double>(m.reference_voxels);
  const double vi = static_cast<double>(m.intersection_voxels);
  m.volume_overlap_error = 100.0 * (1.0 - vi / (va + vb - vi));
  m.relative_volume_difference = 100.0 * (va - vb) / vb;
  m.dice = 2.0 * vi / (va + vb);
  const std::vector<unsigned char> border_a = border_voxels(a, reference.size);
  const std::vector<unsigned char> border_b = border_voxels(b, reference.size);
  for (size_t i = 0; i < n; ++i) {
    m.segmentation_border_voxels += border_a[i];
    m.reference_border_voxels += border_b[i];
  }
  if (m.segmentation_voxels == 0) {
    m.average_distance = m.rms_distance = m.maximum_distance = kInfinity;
  } else {
    std::vector<double> to_a, to_b;
    squared_distance_transform(border_a, reference.size, reference.spacing, &to_a);
    squared_distance_transform(border_b, reference.size, reference.spacing, &to_b);
    double sum = 0, sum2 = 0, maximum = 0;
    for (size_t i = 0; i < n; ++i) {
      if (border_a[i]) {
        const double d2 = to_b[i];
        sum += std::sqrt(d2);
        sum2 += d2;
        maximum = std::max(maximum, d2);
      }
      if (border_b[i]) {
        const double d2 = to_a[i];
        sum += std::sqrt(d2);
        sum2 += d2;
        maximum = std::max(maximum, d2);
      }
    }
    const double count =
        static_cast<double>(m.segmentation_border_voxels + m.reference_border_voxels);
    m.average_distance = sum / count;
    m.rms_distance = std::sqrt(sum2 / count);
    m.maximum_distance = std::sqrt(maximum);
  }
  m.voe_score = challenge_score(m.volume_overlap_error, RaterReference::kVolumeOverlapError);
  m.rvd_score =
      challenge_score(m.relative_volume_difference, RaterReference::kRelativeVolumeDifference);
  m.asd_score = challenge_score(m.average_distance, RaterReference::kAverageDistance);
  m.rmssd_score = challenge_score(m.rms_distance, RaterReference::kRmsDistance);
  m.msd_score = challenge_score(m.maximum_distance, RaterReference::kMaximumDistance);
  m.total_score = (m.voe_score + m.rvd_score + m.asd_score + m.rmssd_score + m.msd_score) / 5;
  *out = m;
  return Status::kOk;
}

}  // namespace ssm
