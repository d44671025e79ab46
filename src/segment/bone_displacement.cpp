#include "segment/bone_displacement.h"

#include <cmath>

#include "core/result.h"

namespace ssm {

using geometry::Vec3d;

BoneSurfaceDecision bone_surface_decision(std::span<const double> p, double spacing, double level) {
  BoneSurfaceDecision d;
  const size_t n = p.size();
  if (n < 2) return d;
  const double centre = 0.5 * static_cast<double>(n - 1);  // the vertex, in samples
  double best = 0;
  for (size_t i = 0; i + 1 < n; ++i) {
    if (!(p[i] >= level && p[i + 1] < level)) continue;
    const double t = (p[i] - level) / (p[i] - p[i + 1]);  // in (0, 1]
    const double at = static_cast<double>(i) + t;
    if (!d.found || std::fabs(at - centre) < std::fabs(best - centre)) {
      d.found = true;
      best = at;
    }
  }
  if (d.found) d.offset = (best - centre) * spacing;
  return d;
}

Status bone_displacements(const Image& image, std::span<const float> positions,
                          std::span<const uint32_t> triangles, const ProfileGeometry& geometry,
                          double level, std::vector<Vec3d>* out, std::vector<double>* weights,
                          Diagnostics& diag) {
  if (geometry.samples < 2 || !(geometry.length > 0) || !std::isfinite(level)) {
    return diag.fail(Status::kInvalidArgument,
                     "bone displacements: need N_p >= 2, L > 0 and a finite level (got %d, %g "
                     "mm, %g HU)",
                     geometry.samples, geometry.length, level);
  }
  const double spacing = geometry.length / (geometry.samples - 1);
  return profile_displacements(
      image, positions, triangles, geometry,
      [&](std::span<const double> profile) {
        const BoneSurfaceDecision d = bone_surface_decision(profile, spacing, level);
        return d.found ? ProfileMove{d.offset, 1.0} : ProfileMove{};
      },
      out, weights, diag);
}

}  // namespace ssm
