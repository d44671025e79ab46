// The skin-scan part of SurfaceFitter (surface_fitter.h, SurfaceFitterOptions::skin): the bone
// instance moved out along its vertex normals by the soft tissue, as the surface the skin
// target is paired with.
//
// The offset is held fixed within a Gauss-Newton step (its Jacobian is the bone's: the normals
// turn slowly with the shape), and recomputed at every iterate, so the fixed point is the bone
// whose offset surface is closest to the skin in E.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

#include "fit/surface_fitter.h"

namespace ssm::fit {

using Eigen::Map;
using Eigen::Vector3d;

Status SurfaceFitter::load_thickness(const SurfaceFitterOptions& options, Diagnostics& diag) {
  const uint32_t m = point_count_;
  if (!options.soft_tissue_mm.empty()) {
    if (options.soft_tissue_mm.size() != m) {
      return diag.fail(Status::kInvalidArgument,
                       "surface fit: option soft_tissue_mm has %zu values, the model %u vertices",
                       options.soft_tissue_mm.size(), m);
    }
    for (uint32_t v = 0; v < m; ++v) {
      const double t = options.soft_tissue_mm[v];
      if (!(t >= 0 && t < kMaxSoftTissueMm)) {
        return diag.fail(Status::kInvalidArgument,
                         "surface fit: option soft_tissue_mm[%u] is %g mm (must be finite and in "
                         "[0, %g))",
                         v, t, kMaxSoftTissueMm);
      }
      thickness_[v] = t;
    }
  } else {
    soft_tissue_per_vertex(view_, std::span<double>(thickness_, m));
  }
  // Outwards is where the mean's triangles face when it encloses a positive volume (a closed
  // or nearly closed skull: the signed volume of its cone over the centroid).
  Vector3d centre = Vector3d::Zero();
  for (uint32_t v = 0; v < m; ++v) centre += Map<const Vector3d>(mean_ + 3 * size_t{v});
  centre /= m;
  double volume = 0;
  for (size_t t = 0; t < view_.triangle_count(); ++t) {
    const uint32_t* c = &view_.triangles[3 * t];
    const Vector3d a = Map<const Vector3d>(mean_ + 3 * size_t{c[0]}) - centre;
    const Vector3d b = Map<const Vector3d>(mean_ + 3 * size_t{c[1]}) - centre;
    const Vector3d e = Map<const Vector3d>(mean_ + 3 * size_t{c[2]}) - centre;
    volume += a.dot(b.cross(e));
  }
  if (volume < 0) {
    for (uint32_t v = 0; v < m; ++v) thickness_[v] = -thickness_[v];
  }
  return Status::kOk;
}

void SurfaceFitter::place_compared(const model::Similarity& transform, bool skin) {
  place(transform);
  if (skin) {
    update_model_normals();
    for (uint32_t v = 0; v < point_count_; ++v) {
      Map<Vector3d>(placed_ + 3 * size_t{v}) +=
          thickness_[v] * Map<const Vector3d>(vertex_normals_ + 3 * size_t{v});
    }
  }
  model_tree_.refit();
  update_model_normals();
}

}  // namespace ssm::fit
