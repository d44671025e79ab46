// Fitting a shape model to a surface (thesis Sec. 6.2, Alg. 6.1): a 3D scan of a head or a
// pathological skull R, and the instance S(b, T) = T(mean + P b) minimising the squared
// symmetric surface distance of eq. 6.2 plus a Mahalanobis regulariser, restricted to a region
// of interest of the model (the unaffected regions) when asked.
//
// The modelling entry point (`ssmkit fit`): a heap-sized wrapper over the fixed-memory kernel
// fit::SurfaceFitter (fit/surface_fitter.h has the maths), which ssm_fit_surface runs in memory
// fixed at ssm_model_open. Targets may be meshes or point clouds (no triangles).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "fit/fit_prior.h"
#include "mesh/triangle_mesh.h"
#include "model/model_file.h"
#include "fit/surface_fitter.h"
#include "model/shape_model.h"
#include "query/surface_distance.h"

namespace ssm::fit {

struct SurfaceFitOptions {
  std::vector<uint8_t> roi;    // per model vertex, nonzero = in the region of interest; empty: all
  double noise_sd_mm = 0;      // 0: the model's own (fit/fit_prior.h)
  double max_mahalanobis = 0;  // 0: the model's default (fit/fit_prior.h)
  MahalanobisPolicy mahalanobis_policy = MahalanobisPolicy::kRefuse;
  bool skin = false;                  // the target is skin (SurfaceFitterOptions::skin)
  std::vector<float> soft_tissue_mm;  // per model vertex with skin; empty: fit/soft_tissue.h
  bool estimate_scale = true;
  uint32_t max_iterations = 60;   // alternations of T and b
  double tolerance = 1e-4;        // relative change of E to stop at
  uint32_t coarse_points = 8000;  // see SurfaceFitterOptions
  // Threads for the closest-point queries, the caller's included (1: none; 0: one per online
  // CPU). The results are the same bits for any count (SurfaceFitter).
  unsigned threads = 1;
  bool align = true;           // see SurfaceFitterOptions: pose-free start
  double target_units_mm = 0;  // 0: detect mm / cm / m from the size
  bool robust = true;          // partial overlap: trimmed pairs
  // Landmarks on the target: porion left, porion right, nasion (9 values, target units) or
  // empty; the start and soft constraints (SurfaceFitterOptions::landmarks).
  std::vector<double> landmarks;
  double landmark_weight = 0.05;
};

struct SurfaceFitReport {
  model::Similarity transform;  // model frame -> the target's frame
  double energy = 0;
  double mahalanobis = 0;
  uint32_t iterations = 0;
  bool converged = false;
  double noise_sd_mm = 0;  // the prior's noise finally used
  double max_mahalanobis = 0;
  FitVerdict verdict = FitVerdict::kPlausible;
  uint32_t constrain_steps = 0;
  // Fitted S (ROI vertices) -> R and every point of R -> S (Table 6.1 statistics), from the
  // kernel's exact closest points; area = the samples' total weight.
  query::SurfaceDistanceReport distance;
  // Everything the kernel reported (units, alignment, target usage by reason).
  SurfaceFitResult kernel;
};

// target: a triangle mesh (a scan or a surface) or a point cloud (no triangles). weights: d
// floats out; fitted: the fitted instance T(mean + P b), 3m floats out. Errors:
// kInvalidArgument (sizes, options, an empty target or ROI), kNonFinite, kNotConverged (out of
// iterations: results are the last iterate and the report says so), kImplausible (also a shape
// beyond max_mahalanobis: the report is filled, verdict kImplausible, weights and fitted empty).
[[nodiscard]] Status fit_surface(const model::ModelView& model, MeshView target,
                                 const SurfaceFitOptions& options, std::vector<float>* weights,
                                 std::vector<float>* fitted, SurfaceFitReport* report,
                                 Diagnostics& diag);

}  // namespace ssm::fit
