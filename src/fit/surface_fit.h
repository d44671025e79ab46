// Fitting a shape model to a surface (thesis Sec. 6.2, Alg. 6.1): a 3D scan of a head or a
// pathological skull R, and the instance S(b, T) = T(mean + P b) minimising the squared
// symmetric surface distance of eq. 6.2 plus a Mahalanobis regulariser:
//
//   E(b, T) = 1/|S| sum_i A_i d(p_i, R)^2 + 1/|R| sum_j A_j d(q_j, S)^2 + alpha sum_k b_k^2/lambda_k
//
// The thesis alternates ICP for T and quasi-Newton for b; here each step is one Gauss-Newton
// step on T and b together with point-to-plane residuals on closest-point pairs refreshed at
// every step (point-to-point pairs crawl where the surfaces must slide along each other), the
// R -> S pairs taken to the nearest vertex of S's closest triangle as in the thesis's gradient.
// The energy reported and tested for convergence is the point-to-point one above. Restricted
// to a region of interest of the model (the unaffected regions) when asked: only ROI vertices
// of S, and only points of R whose closest point on S lies in the ROI, count.
// alpha = noise_sd^2 / m: the prior of m vertex residuals with that noise.
//
// Modelling code (heap and an Embree device); `ssmkit fit` runs it. The fixed-memory kernel
// version behind ssm_fit_surface is not built yet.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "mesh/triangle_mesh.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "query/surface_distance.h"

namespace ssm::fit {

struct SurfaceFitOptions {
  std::vector<uint8_t> roi;  // per model vertex, nonzero = in the region of interest; empty: all
  double noise_sd_mm = 1.0;
  bool estimate_scale = true;
  uint32_t max_iterations = 60;   // alternations of T and b
  double tolerance = 1e-4;        // relative change of E to stop at
  unsigned threads = 0;
};

struct SurfaceFitReport {
  model::Similarity transform;        // model frame -> the target's frame
  double energy = 0;
  double mahalanobis = 0;
  uint32_t iterations = 0;
  bool converged = false;
  query::SurfaceDistanceReport distance;  // fitted S vs R over the ROI (Table 6.1 statistics)
};

// target: a triangle mesh (a scan or a surface). weights: d floats out; fitted: the fitted
// instance T(mean + P b), 3m floats out. Errors: kInvalidArgument (sizes, options, a target
// without triangles), kNonFinite, kNotConverged (out of iterations: results are the last
// iterate and the report says so).
[[nodiscard]] Status fit_surface(const model::ModelView& model, MeshView target,
                                 const SurfaceFitOptions& options, std::vector<float>* weights,
                                 std::vector<float>* fitted, SurfaceFitReport* report,
                                 Diagnostics& diag);

}  // namespace ssm::fit
