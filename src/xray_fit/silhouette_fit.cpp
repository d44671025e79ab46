#include "xray_fit/silhouette_fit.h"

#include <algorithm>
#include <cstddef>

#include "xray/thickness_image.h"
#include "xray_fit/projection_fit.h"

namespace ssm::xray {

namespace {

// Projects instances of the model: S(b, T) into a points buffer, then each view's silhouette
// by filling the projected triangles (rasterize_silhouette: no scene build per instance).
class Renderer {
 public:
  void init(const model::ModelView& view) {
    view_ = view;
    points_.assign(3 * size_t{view.point_count}, 0.0f);
  }

  Status render(const model::Similarity& transform, std::span<const float> weights,
                std::span<SilhouetteView> views, Diagnostics& diag) {
    Status status = model::model_instance(view_, weights, transform, points_, diag);
    if (status != Status::kOk) return status;
    for (SilhouetteView& v : views) {
      v.mask.resize(size_t{v.camera.width} * v.camera.height);
      status =
          rasterize_silhouette(v.camera, points_.data(), view_.point_count, view_.triangles.data(),
                               static_cast<uint32_t>(view_.triangle_count()), v.mask.data(),
                               v.mask.size(), nullptr, nullptr, diag);
      if (status != Status::kOk) return status;
    }
    return Status::kOk;
  }

 private:
  model::ModelView view_;
  std::vector<float> points_;
};

}  // namespace

Status project_silhouettes(const model::ModelView& view, const model::Similarity& transform,
                           std::span<const float> weights, std::span<SilhouetteView> views,
                           Diagnostics& diag) {
  Renderer renderer;
  renderer.init(view);
  return renderer.render(transform, weights, views, diag);
}

Status fit_silhouettes(const model::ModelView& view, const model::Similarity& transform,
                       std::span<const SilhouetteView> targets, std::span<const float> start,
                       const SilhouetteFitOptions& options, SilhouetteFitReport* report,
                       Diagnostics& diag) {
  if (report == nullptr) {
    return diag.fail(Status::kNullArgument, "silhouette fit: report is NULL");
  }
  if (targets.empty() || targets.size() > kMaxFitViews) {
    return diag.fail(Status::kInvalidArgument, "silhouette fit: %zu target views (give 1 to %u)",
                     targets.size(), kMaxFitViews);
  }
  if (options.modes > view.mode_count) {
    return diag.fail(Status::kInvalidArgument,
                     "silhouette fit: %u modes requested, the model has %u", options.modes,
                     view.mode_count);
  }
  if (options.modes == 0 && !options.fit_pose && !options.fit_intrinsics) {
    return diag.fail(Status::kInvalidArgument,
                     "silhouette fit: 0 modes with neither the pose nor the intrinsics fitted");
  }
  Camera cameras[kMaxFitViews];
  for (size_t v = 0; v < targets.size(); ++v) {
    Status status = validate_camera(targets[v].camera, diag);
    if (status != Status::kOk) return diag.add_context("silhouette fit: view %zu: ", v);
    const size_t n = size_t{targets[v].camera.width} * targets[v].camera.height;
    if (targets[v].mask.size() != n) {
      return diag.fail(Status::kInvalidArgument,
                       "silhouette fit: view %zu has a mask of %zu pixels for a %u x %u camera", v,
                       targets[v].mask.size(), targets[v].camera.width, targets[v].camera.height);
    }
    cameras[v] = targets[v].camera;
  }
  // The fixed-memory kernel on a heap workspace.
  ProjectionFitOptions kernel;
  kernel.modes = options.modes;
  kernel.levels = options.levels;
  kernel.max_iterations_per_level = options.max_iterations_per_level;
  kernel.start_interval = options.start_interval;
  kernel.min_interval = options.min_interval;
  kernel.max_mahalanobis = options.max_mahalanobis;
  kernel.fit_pose = options.fit_pose;
  kernel.pose_translation_mm = options.pose_translation_mm;
  kernel.pose_rotation_rad = options.pose_rotation_rad;
  kernel.fit_intrinsics = options.fit_intrinsics;
  kernel.intrinsic_distance_mm = options.intrinsic_distance_mm;
  kernel.intrinsic_principal_px = options.intrinsic_principal_px;
  const uint32_t view_count = static_cast<uint32_t>(targets.size());
  size_t bytes = 0;
  Status status =
      ProjectionFitter::workspace_bytes(view, cameras, view_count, kernel, &bytes, diag);
  if (status != Status::kOk) return diag.add_context("silhouette fit: ");
  std::vector<std::byte> memory(bytes);
  ProjectionFitter fitter;
  status = fitter.init(view, cameras, view_count, kernel, memory.data(), memory.size(), diag);
  if (status != Status::kOk) return diag.add_context("silhouette fit: ");
  for (uint32_t v = 0; v < view_count; ++v) {
    std::copy(targets[v].mask.begin(), targets[v].mask.end(), fitter.target(v));
  }
  std::vector<float> weights(options.modes);
  ProjectionFitResult result;
  status = fitter.fit(transform, start, weights.data(), &result, diag);
  if (status != Status::kOk) return diag.add_context("silhouette fit: ");
  SilhouetteFitReport out;
  out.weights = std::move(weights);
  for (uint32_t l = 0; l < result.level_count; ++l) {
    const ProjectionFitLevel& level = result.levels[l];
    out.levels.push_back({level.width, level.start_rms, level.end_rms, level.iterations});
  }
  out.evaluations = result.evaluations;
  out.start_rms = result.start_rms;
  out.end_rms = result.end_rms;
  out.transform = result.transform;
  std::copy(result.pose, result.pose + 6, out.pose);
  for (uint32_t v = 0; v < view_count; ++v) {
    out.intrinsics.push_back(
        {result.intrinsics[v][0], result.intrinsics[v][1], result.intrinsics[v][2]});
    out.cameras.push_back(result.cameras[v]);
  }
  *report = std::move(out);
  return Status::kOk;
}

}  // namespace ssm::xray
