// The shape model fitted to a scan in fixed memory (thesis Sec. 6.2, Alg. 6.1, eq. 6.2): the
// kernel behind ssm_fit_surface, and the one implementation fit_surface() wraps.
//
//   E(b, T) = sum_v w_v d(x_v, R)^2 + sum_j w_j d(q_j, S)^2 + alpha sum_k b_k^2 / lambda_k
//
// x_v = T(mean + P b)_v the model instance S, q_j the target R's points; w_v: one third of the
// adjacent triangle areas of the mean (ROI vertices only), normalised to 1; w_j: the same on a
// mesh target, 1/n on a point cloud, normalised over the points whose partner is in the ROI.
// alpha = noise_sd^2 / m: the prior of m vertex residuals with that noise.
//
// Each iteration is one Gauss-Newton step on the similarity pose (log-scale, rotation vector,
// translation, applied on the left) and the shape weights together - not the thesis's ICP
// alternating with L-BFGS on b: with closest points refreshed at every step, a joint step
// converges in a few tens of iterations where the alternation needs hundreds of cheap ones,
// and its normal equations are only (7+d)^2. The residuals are point-to-plane (the surfaces
// slide along each other; point-to-point pairs crawl there):
//   model -> mesh target:  n_t . (x_v - c_v), c_v the closest point, n_t its triangle's normal;
//   model -> point cloud:  n_v . (x_v - c_v), c_v the nearest point, n_v the instance's own
//                          vertex normal (a cloud has no normals; point-to-point pairs would
//                          pin the model to the discrete points);
//   target -> model:       n_f . (x_l - q_j), f the model triangle closest to q_j and l its
//                          corner with the largest barycentric weight (the thesis's gradient
//                          assigns q_j to the nearest vertex); q_j lies in the plane of f when
//                          it lies on S, so exact targets have zero residuals.
// Many pairs share a model vertex, so the normal equations are aggregated per vertex: each
// vertex carries M_v = sum w n n^T and g_v = sum w n r, factored M_v = F^T F (F <= 3 rows), and
// J^T J = sum_v (F J_v)^T (F J_v) is accumulated by blocked rank updates: 3m rows of 7+d
// instead of (m + n) rows. The energy reported and tested for convergence is the
// point-to-surface one above (exact closest-point distances).
//
// Coarse to fine: while a point target has more than `coarse_points` points, the first
// iterations use an even subsample of them; once that converges, all points.
//
// Closest points come from bvh::ClosestPointTree: the model's tree is built once on the mean
// and refitted every iteration; the target's is built per call into init-time capacity; every
// query starts from the distance to its partner of the previous iteration.
//
// Kernel code: init() takes everything from an Arena (workspace_bytes()); fit() allocates
// nothing. Not thread-safe (the workspace is shared by calls).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "bvh/closest_point_tree.h"
#include "core/arena.h"
#include "core/diagnostics.h"
#include "core/status.h"
#include "model/model_file.h"
#include "model/shape_model.h"

namespace ssm::fit {

struct SurfaceFitterOptions {
  double noise_sd_mm = 1.0;
  bool estimate_scale = true;
  uint32_t max_iterations = 60;  // Gauss-Newton steps
  double tolerance = 1e-4;       // relative change of E to stop at, plus a floor of
                                 // tolerance x noise_sd^2 + 1e-9 (mm^2)
  uint32_t coarse_points = 8000; // subsample target size for the first iterations; 0: never
};

// Table 6.1 statistics of one direction (vertex or point samples; weights as in E).
struct FitDistanceSummary {
  double mean = 0;
  double median = 0;  // weighted: the distance below which half the weight lies
  double rms = 0;
  double max = 0;
  double weight = 0;  // total weight of the samples (mm^2 of area, or points for a cloud)
  double fraction_above[3] = {0, 0, 0};  // weight fraction farther than 2, 3 and 4 mm
  uint32_t sample_count = 0;
};
inline constexpr double kFitDistanceThresholds[3] = {2.0, 3.0, 4.0};

struct SurfaceFitResult {
  model::Similarity transform;  // model frame -> the target's frame
  double energy = 0;            // E at the last evaluated iterate (mm^2)
  double mahalanobis = 0;       // of the final weights
  uint32_t iterations = 0;      // Gauss-Newton steps taken
  uint32_t coarse_iterations = 0;  // ... of them on the target subsample
  bool converged = false;
  // The fitted instance against the target: model vertices (ROI only) -> target, and every
  // target point -> the model surface.
  FitDistanceSummary model_to_target;
  FitDistanceSummary target_to_model;
  double average_symmetric = 0;  // weighted mean over both sides' samples
  double rms_symmetric = 0;
  double max_symmetric = 0;
};

class SurfaceFitter {
 public:
  // Arena bytes init() takes: the model's part plus room for targets of up to max_points
  // points and max_triangles triangles. 0 for a model without triangles.
  static size_t workspace_bytes(const model::ModelView& view, uint32_t max_points,
                                uint32_t max_triangles);

  // kInvalidArgument: the model has no triangles or max_points == 0; kOutOfMemory.
  [[nodiscard]] Status init(const model::ModelView& view, uint32_t max_points,
                            uint32_t max_triangles, Arena& arena, Diagnostics& diag);
  bool ready() const { return point_count_ != 0; }
  uint32_t max_points() const { return max_points_; }
  uint32_t max_triangles() const { return max_triangles_; }

  // target_positions: 3n floats; target_triangles: 3t ids (< n), empty for a point cloud.
  // roi: m bytes (nonzero = in the region of interest) or empty for all. weights: d floats out;
  // fitted: 3m floats out (the instance in the target's frame) or empty. result may be null.
  // Errors (outputs untouched unless said): kInvalidArgument (sizes, ids, options, an empty
  // ROI, a target without area), kNonFinite (a coordinate), kBufferTooSmall (n or t beyond the
  // capacity of init: the message names both), kNotConverged (out of iterations: the outputs
  // hold the last iterate). Allocates nothing.
  [[nodiscard]] Status fit(std::span<const float> target_positions,
                           std::span<const uint32_t> target_triangles,
                           std::span<const uint8_t> roi, const SurfaceFitterOptions& options,
                           std::span<float> weights, std::span<float> fitted,
                           SurfaceFitResult* result, Diagnostics& diag);

 private:
  void place(const model::Similarity& transform);
  void update_model_normals();
  // Pairs both directions at the current instance, fills the per-vertex aggregates (when
  // `aggregate`) and returns the data term; stride > 1 subsamples the target points.
  double pair(std::span<const float> target, std::span<const uint32_t> triangles,
              std::span<const uint8_t> roi, uint32_t stride, bool aggregate);
  // One Gauss-Newton step from the aggregates; false when the step is not finite.
  bool step(model::Similarity* transform, bool estimate_scale, double alpha);
  // Final distances of the current instance, both directions (Table 6.1 statistics).
  void measure(std::span<const float> target, std::span<const uint8_t> roi,
               SurfaceFitResult* result);

  model::ModelView view_;
  uint32_t point_count_ = 0;  // m
  uint32_t mode_count_ = 0;   // d
  uint32_t max_points_ = 0;
  uint32_t max_triangles_ = 0;
  double* modes_ = nullptr;          // d x 3m column-major: vertex-major copy of P (double)
  double* mean_ = nullptr;           // 3m
  double* shape_ = nullptr;          // 3m: mean + P b
  double* placed_ = nullptr;         // 3m: T(mean + P b)
  double* model_area_ = nullptr;     // m: from the mean
  double* model_normals_ = nullptr;  // 3 per model triangle, unit, of the instance
  double* aggregate_ = nullptr;      // 9 per vertex (M_v as xx yy zz xy xz yz, g_v) forward
  double* reverse_ = nullptr;        // 9 per vertex, target -> model (normalised after)
  double* y_ = nullptr;              // 3m: (sR)^T g_v, for the shape gradient P^T y
  double* vertex_normals_ = nullptr; // 3m: unit, of the instance
  double* rows_ = nullptr;           // (7+d) x kChunk: a block of Jacobian rows (columns here)
  double* normal_ = nullptr;         // (7+d)^2
  double* factor_ = nullptr;         // (7+d)^2
  double* gradient_ = nullptr;       // 7+d
  double* b_ = nullptr;              // d
  uint32_t* model_partner_ = nullptr;   // m: last target element per vertex
  uint32_t* target_partner_ = nullptr;  // max_points: last model triangle per target point
  double* target_weight_ = nullptr;     // max_points
  double* sample_distance_ = nullptr;   // max(m, max_points)
  double* sample_weight_ = nullptr;     // max(m, max_points)
  bvh::ClosestPointTree<double> model_tree_;
  bvh::ClosestPointTree<float> target_tree_;
  bool target_is_mesh_ = false;
  double model_total_ = 0;
  double reverse_scale_ = 0;  // 1 / the weight of the target points paired into the ROI
};

}  // namespace ssm::fit
