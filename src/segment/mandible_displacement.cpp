#include "segment/mandible_displacement.h"

#include <algorithm>
#include <cmath>

#include "core/result.h"

namespace ssm {

using geometry::Vec3d;

MandibleDecision mandible_profile_decision(std::span<const double> profile,
                                           const MandibleRuleOptions& options) {
  MandibleDecision d;
  const int count = static_cast<int>(profile.size());
  if (count < 3) return d;
  // step 2
  std::vector<double> p(profile.begin(), profile.end());
  if (options.smoothing_samples > 0) {
    const int reach = static_cast<int>(std::ceil(3 * options.smoothing_samples));
    std::vector<double> kernel(static_cast<size_t>(2 * reach + 1));
    double sum = 0;
    for (int k = -reach; k <= reach; ++k) {
      const double t = k / options.smoothing_samples;
      kernel[static_cast<size_t>(k + reach)] = std::exp(-0.5 * t * t);
      sum += kernel[static_cast<size_t>(k + reach)];
    }
    for (int i = 0; i < count; ++i) {
      double v = 0;
      for (int k = -reach; k <= reach; ++k) {
        const int j = std::clamp(i + k, 0, count - 1);
        v += kernel[static_cast<size_t>(k + reach)] * profile[static_cast<size_t>(j)];
      }
      p[static_cast<size_t>(i)] = v / sum;
    }
  }
  auto at = [&](int i) { return p[static_cast<size_t>(i)]; };
  // step 3: local maxima (a plateau counts once, at its first sample), the two largest
  int first = -1, second = -1;
  for (int i = 1; i + 1 < count; ++i) {
    if (!(at(i) > at(i - 1))) continue;
    int j = i;
    while (j + 1 < count && at(j + 1) == at(i)) ++j;
    if (j + 1 >= count || !(at(j + 1) < at(i)) || !(at(i) > options.minimum_peak)) continue;
    if (first < 0 || at(i) > at(first)) {
      second = first;
      first = i;
    } else if (second < 0 || at(i) > at(second)) {
      second = i;
    }
  }
  if (first < 0) return d;
  // step 4
  int outer = first;
  d.peaks = 1;
  if (second >= 0 && at(second) >= options.significant_ratio * at(first)) {
    outer = std::max(first, second);
    d.peaks = 2;
  }
  // step 5: from the outer peak outwards to the steepest descent
  auto slope = [&](int i) {
    return 0.5 * (at(std::min(count - 1, i + 1)) - at(std::max(0, i - 1)));
  };
  int i = outer + 1;
  while (i + 1 < count && slope(i + 1) < slope(i)) ++i;
  if (i + 1 >= count || !(slope(i) < 0)) return d;  // no inflection inside the profile
  d.index = i;
  d.weight = 1;
  return d;
}

Status mandible_displacements(const Image& image, std::span<const float> positions,
                              std::span<const uint32_t> triangles, const ProfileGeometry& geometry,
                              const MandibleRuleOptions& options, std::vector<Vec3d>* out,
                              std::vector<double>* weights, Diagnostics& diag) {
  if (geometry.samples < 3 || !(geometry.length > 0) || !(options.smoothing_samples >= 0) ||
      !(options.significant_ratio >= 0 && options.significant_ratio <= 1)) {
    return diag.fail(Status::kInvalidArgument,
                     "mandible displacements: need N_p >= 3, L > 0, smoothing >= 0 and a ratio "
                     "in [0, 1] (got %d, %g mm, %g, %g)",
                     geometry.samples, geometry.length, options.smoothing_samples,
                     options.significant_ratio);
  }
  return profile_displacements(
      image, positions, triangles, geometry,
      [&](std::span<const double> profile) {
        const MandibleDecision d = mandible_profile_decision(profile, options);
        return ProfileMove{profile_sample_offset(geometry, d.index), d.weight};
      },
      out, weights, diag);
}

}  // namespace ssm
