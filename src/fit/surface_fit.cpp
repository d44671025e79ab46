#include "fit/surface_fit.h"

#include <cmath>

#include "core/arena.h"
#include "fit/surface_fitter.h"

namespace ssm::fit {
Status fit_surface(const model::ModelView& model, MeshView target, const SurfaceFitOptions& options,
                   std::vector<float>* weights, std::vector<float>* fitted,
                   SurfaceFitReport* report, Diagnostics& diag) {
  if (weights == nullptr || fitted == nullptr) {
    return diag.fail(Status::kNullArgument, "fit_surface: weights and fitted are required");
  }
  if (model.triangles.empty()) {
    return diag.fail(Status::kInvalidArgument, "fit_surface: the model has no triangles");
  }
  if (target.vertex_count() == 0) {
    return diag.fail(Status::kInvalidArgument, "fit_surface: the target is empty");
  }
  if (target.vertex_count() > UINT32_MAX || target.face_count() > UINT32_MAX) {
    return diag.fail(Status::kInvalidArgument,
                     "fit_surface: the target has more than 2^32 "
                     "points or triangles");
  }
  // The kernel in memory sized for exactly this target.
  const auto n = static_cast<uint32_t>(target.vertex_count());
  const auto t = static_cast<uint32_t>(target.face_count());
  std::vector<std::byte> memory(SurfaceFitter::workspace_bytes(model, n, t));
  Arena arena(memory.data(), memory.size());
  SurfaceFitter fitter;
  if (fitter.init(model, n, t, arena, diag, options.threads) != Status::kOk) {
    return diag.add_context("fit_surface: ");
  }
  SurfaceFitterOptions kernel_options;
  kernel_options.noise_sd_mm = options.noise_sd_mm;
  kernel_options.estimate_scale = options.estimate_scale;
  kernel_options.max_iterations = options.max_iterations;
  kernel_options.tolerance = options.tolerance;
  kernel_options.coarse_points = options.coarse_points;
  kernel_options.max_mahalanobis = options.max_mahalanobis;
  kernel_options.mahalanobis_policy = options.mahalanobis_policy;
  kernel_options.skin = options.skin;
  kernel_options.soft_tissue_mm = options.soft_tissue_mm;
  kernel_options.align = options.align;
  kernel_options.target_units_mm = options.target_units_mm;
  kernel_options.robust = options.robust;
  kernel_options.landmarks = options.landmarks;
  kernel_options.landmark_weight = options.landmark_weight;
  weights->assign(model.mode_count, 0.0f);
  fitted->assign(3 * size_t{model.point_count}, 0.0f);
  SurfaceFitResult result;
  const Status status = fitter.fit(target.positions, target.triangles, options.roi, kernel_options,
                                   *weights, *fitted, &result, diag);
  // A shape refused by the plausibility bound still has its report (the verdict, the distance).
  const bool refused_shape =
      status == Status::kImplausible && result.verdict == FitVerdict::kImplausible;
  if (status != Status::kOk && status != Status::kNotConverged) {
    weights->clear();
    fitted->clear();
    if (!refused_shape) return diag.add_context("fit_surface: ");
  }
  if (report != nullptr) {
    SurfaceFitReport out;
    out.transform = result.transform;
    out.energy = result.energy;
    out.mahalanobis = result.mahalanobis;
    out.iterations = result.iterations;
    out.converged = result.converged;
    out.noise_sd_mm = result.noise_sd_mm;
    out.max_mahalanobis = result.max_mahalanobis;
    out.verdict = result.verdict;
    out.constrain_steps = result.constrain_steps;
    out.distance.a_to_b = result.model_to_target;
    out.distance.b_to_a = result.target_to_model;
    out.distance.average_symmetric = result.average_symmetric;
    out.distance.rms_symmetric = result.rms_symmetric;
    out.distance.max_symmetric = result.max_symmetric;
    out.distance.squared_symmetric = result.model_to_target.rms * result.model_to_target.rms +
                                     result.target_to_model.rms * result.target_to_model.rms;
    out.kernel = result;
    *report = out;
  }
  return status == Status::kOk ? Status::kOk : diag.add_context("fit_surface: ");
}

}  // namespace ssm::fit
