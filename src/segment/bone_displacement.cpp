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
  VoxelFrame frame;
  SSM_TRY(frame.init(image, diag));
  const size_t m = positions.size() / 3;
  const std::vector<Vec3d> normals = vertex_normals(positions, triangles);
  const double spacing = geometry.length / (geometry.samples - 1);
  std::vector<double> profile(static_cast<size_t>(geometry.samples));
  out->assign(m, Vec3d{});
  if (weights != nullptr) weights->assign(m, 0.0);
  for (size_t v = 0; v < m; ++v) {
    if (geometry::squared_norm(normals[v]) == 0) continue;
    const Vec3d x{positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]};
    sample_profile(image, frame, x, normals[v], geometry, profile);
    const BoneSurfaceDecision d = bone_surface_decision(profile, spacing, level);
    if (!d.found) continue;
    (*out)[v] = normals[v] * d.offset;
    if (weights != nullptr) (*weights)[v] = 1;
  }
  return Status::kOk;
}

}  // namespace ssm
