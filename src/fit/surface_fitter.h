// The shape model fitted to a scan in fixed memory (thesis Sec. 6.2, Alg. 6.1, eq. 6.2): the
// kernel behind ssm_fit_surface, and the one implementation fit_surface() wraps.
//
//   E(b, T) = sum_v w_v d(x_v, R)^2 + sum_j w_j d(q_j, S)^2 + alpha sum_k b_k^2 / lambda_k
//
// x_v = T(mean + P b)_v the model instance S, q_j the target R's points; w_v: one third of the
// adjacent triangle areas of the mean (ROI vertices only), normalised to 1; w_j: the same on a
// mesh target, 1/n on a point cloud, normalised over the points that count. alpha =
// noise_sd^2 / m: the prior of m vertex residuals with that noise.
//
// The ROI applies to both directions: the first sum runs over ROI vertices only, and a target
// point counts only when its closest point on the instance lies on a triangle whose three
// corners are all in the ROI (so the scan's pathological part, which lies nearest the excluded
// part of the model, and points nearest the ROI's border pull nothing). With an ROI (and
// roi_whole_first) the fit runs in two stages: the whole model on the whole target first
// (pose, scale, shape from all of the scan), then the ROI alone from there with the scale held
// - half a skull alone lets the scale trade against the shape modes. The start pose always
// matches the whole mean to the whole target (centroids, RMS radii): the target is a scan of
// the whole head, the ROI says which part of it to trust. With `align` (the default) that start
// is fitted first and then challenged by the hypotheses of fit/initial_alignment.h: the target
// may be in any pose, and a turned fit is taken only when it scores clearly better (fit()).
//
// Units: a target in cm or m (detect_units, or target_units_mm) is scaled into the workspace;
// the fit, its bounds and every distance reported are in mm; transform and fitted are in the
// target's units.
//
// Partial overlap (`robust`, the default): a real scan has anatomy the model does not cover
// (face, skull base, neck, a table) and holes where the model has surface. A target point
// pulls only when its closest model point is interior (not on the model's open boundary),
// within the robust bound (6 x 1.4826 x the median model -> target distance of the current
// pairing, at least 4 mm; pulls fade over its outer half, so pairs within 3 robust SD or 2 mm
// pull fully) and the normals agree (< 60 degrees; the target's triangles count as
// outward when they enclose a positive volume about its centroid, so inward-oriented meshes
// are fine, and the inner table of a skull never pairs with the model); a model vertex pulls
// unless its partner's normal disagrees or its partner is on the target's open boundary (a hole)
// while the vertex lies more than 3 edge rings from the model's own rim. Each direction is
// renormalised over the pairs that pull; the result counts the target
// points left out by reason.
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
// Coarse to fine: a target with more than `coarse_points` points is first fitted on an even
// subsample of about coarse_points of them (every k-th in the target tree's leaf order, so the
// subsample is spread in space) and, before that (coarse_levels 2), on an eighth of those
// against every 8th model vertex; each level runs until E settles, then the next finer one
// starts, the points left out warm-started from a spatial neighbour's partner. On every point
// after a coarse level the pairs keep shuffling and E wanders by ~1e-4 relative: there a step
// that does not lower E ends the fit (stop_when_fine_rises). A fit that creeps - successive
// steps pointing the same way (cosine > 0.7) - has its step lengthened by `overrelaxation`.
// None of this changes E; SurfaceFitterOptions::baseline() is the plain schedule.
//
// Closest points come from bvh::ClosestPointTree: the model's tree is built once on the mean
// and refitted every iteration; the target's is built per call into init-time capacity; every
// query starts from the distance to its partner of the previous iteration.
//
// Kernel code: init() takes everything from an Arena (workspace_bytes()) and starts the query
// threads, if any; fit() allocates nothing. The closest-point queries of a pairing run on the
// pool (each writes its own sample's slots); sums and aggregates are formed afterwards in one
// thread in a fixed order, so results are bit-identical for any thread count. Not thread-safe
// (the workspace is shared by calls).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>

#include "bvh/closest_point_tree.h"
#include "fit/initial_alignment.h"
#include "core/arena.h"
#include "core/diagnostics.h"
#include "core/status.h"
#include "core/thread_pool.h"
#include "fit/fit_prior.h"
#include "fit/soft_tissue.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "query/distance_summary.h"

namespace ssm::fit {

// What SurfaceFitter::fit accepts and returns (documented in ssm.h for ssm_fit_surface too):
//
// Target coordinates: |x| <= kMaxTargetCoordinate (model units, mm), refused up front
// (kInvalidArgument) beyond: squared differences of such coordinates summed over any point
// count the fitter takes stay far inside float range (the target tree is float), so nothing
// overflows; no scan is a thousand kilometres across.
inline constexpr double kMaxTargetCoordinate = 1e9;
//
// Target extent, refused up front: fewer than 3 distinct points (kInvalidArgument: a point or
// a segment cannot fix a similarity), points on a line (kInvalidArgument), or points on a plane
// (kImplausible). With s1 >= s2 >= s3 the principal standard deviations of the target's points
// (weighted as in E) and m1 >= m2 >= m3 those of the model's mean shape, the target is
// collinear when s2 / s1 < kDegenerateExtentRatio * m2 / m1 and coplanar when
// s3 / s1 < kDegenerateExtentRatio * m3 / m1: a hundred times flatter than the model itself.
inline constexpr double kDegenerateExtentRatio = 0.01;
//
// The result: every output finite (kNonFinite otherwise) and the similarity scale in
// [kMinPlausibleScale, kMaxPlausibleScale] (kImplausible otherwise). The model's modes carry
// its population's variation of shape and size in the training units, so a scan of what the
// model describes, in those units, is fitted at a scale near 1 (the shipped cranial model's
// test scans at 0.95-1.1); a factor of 2 either way means another object or other units
// (metres give 0.001, inches 25.4, the CGAL femur on the cranial model 0.0027). On these
// refusals the outputs are untouched.
inline constexpr double kMinPlausibleScale = 0.5;
inline constexpr double kMaxPlausibleScale = 2.0;

// SurfaceFitResult::alignment_chosen of a fit started from the caller's landmarks.
inline constexpr uint32_t kLandmarkStart = 100;

struct SurfaceFitterOptions {
  // Residual noise of the prior's weighting, alpha = noise_sd^2 / m (mm); 0: the model's own
  // (model_noise_sd_mm, fit/fit_prior.h: 7.2 mm for the shipped cranial model).
  double noise_sd_mm = 0;
  // The plausibility bound on the fitted shape (fit/fit_prior.h): Mahalanobis distance at most
  // this, else refused (kRefuse) or fitted again with a stronger prior (kConstrain); 0: the
  // model's default (default_max_mahalanobis: 6.14 SD for the shipped cranial model).
  double max_mahalanobis = 0;
  MahalanobisPolicy mahalanobis_policy = MahalanobisPolicy::kRefuse;
  // A skin scan: the target is the skin; the fitted surface compared with it is the bone
  // instance moved outwards along its vertex normals by a soft-tissue thickness per vertex
  // Pose-free start (fit/initial_alignment.h): principal-axis hypotheses scored by trimmed
  // ICP on the model's support; the plain start (centroids, RMS radii, no rotation) is always
  // fitted, and a candidate's fit replaces it only when clearly better (see fit()). false: the
  // plain start only.
  bool align = true;
  // Millimetres per target unit: 0 detects 1 (mm), 10 (cm) or 1000 (m) from the size
  // (detect_units); > 0 is taken as given. The fit runs in mm; outputs are in target units.
  double target_units_mm = 0;
  // Partial overlap: pairs that pair the model with anatomy it does not cover do not pull
  // (see pair(): boundaries, a robust distance bound on target points, disagreeing normals).
  // false: every pair.
  bool robust = true;
  // Optional landmarks picked on the target (target units): porion left, porion right and
  // nasion, 9 values in that order (the caliper end points; the model must have landmarks of
  // those names), or empty. They give the start (the similarity taking the mean's three
  // landmarks onto them, instead of the aligner's hypotheses) and stay as soft constraints:
  // E gains landmark_weight x the mean squared distance of the instance's landmarks to them
  // (mm^2; 0.05 makes a 5 mm landmark error cost about what a 1 mm RMS surface residual does).
  std::span<const double> landmarks;
  double landmark_weight = 0.05;
  // (soft_tissue_mm, m values in [0, kMaxSoftTissueMm), or empty for the table of
  // fit/soft_tissue.h). The outputs (weights, fitted vertices) are the bone; the distances of
  // the result are those of the skin surface to the target.
  bool skin = false;
  std::span<const float> soft_tissue_mm;
  bool estimate_scale = true;
  uint32_t max_iterations = 60;      // Gauss-Newton steps
  double tolerance = 1e-4;           // relative change of E to stop at, plus a floor of
                                     // tolerance x noise_sd^2 + 1e-9 (mm^2)
  uint32_t coarse_points = 8000;     // subsample target size for the first iterations; 0: never
  uint32_t coarse_levels = 2;        // 1: that subsample only; 2: first an eighth of it against
                                     // every 8th model vertex (see fit())
  bool roi_whole_first = true;       // with an ROI: first fit everything, then the ROI at that
                                     // scale (see fit())
  bool stop_when_fine_rises = true;  // after coarse levels: stop on every point once a step
                                     // does not lower E (see fit())
  double overrelaxation = 2.0;  // step factor when successive steps agree (cosine > 0.7); 1: off

  // The schedule before the 50k-point work: one coarse level, plain steps.
  static SurfaceFitterOptions baseline() {
    SurfaceFitterOptions out;
    out.coarse_levels = 1;
    out.overrelaxation = 1.0;
    out.stop_when_fine_rises = false;
    out.align = false;
    out.target_units_mm = 1;
    out.robust = false;
    return out;
  }
};

struct SurfaceFitResult {
  model::Similarity transform;     // model frame -> the target's frame
  double energy = 0;               // E at the last evaluated iterate (mm^2)
  double mahalanobis = 0;          // of the final weights
  uint32_t iterations = 0;         // Gauss-Newton steps taken
  uint32_t coarse_iterations = 0;  // ... of them on the target subsample
  bool converged = false;
  // The fitted instance against the target: model vertices (ROI only) -> target, and every
  // target point -> the model surface.
  // Table 6.1 statistics of each direction (weights as in E).
  query::DistanceSummary model_to_target;
  query::DistanceSummary target_to_model;
  double average_symmetric = 0;  // weighted mean over both sides' samples
  double rms_symmetric = 0;
  double max_symmetric = 0;
  // The plausibility of the shape (fit/fit_prior.h): the noise the prior finally used (the
  // requested or the model's, raised under kConstrain), the bound, and the verdict.
  double noise_sd_mm = 0;
  double max_mahalanobis = 0;
  FitVerdict verdict = FitVerdict::kPlausible;
  uint32_t constrain_steps = 0;  // times the noise was raised by sqrt(2) (kConstrain)
  // Units and start: mm per target unit used, whether detected; the alignment's choice.
  double target_units_mm = 1;
  bool units_detected = false;
  uint32_t alignment_hypotheses = 0;  // tried (0: alignment off)
  uint32_t alignment_chosen = 0;      // 0: the plain start; 1..24 a principal-axis match;
                                      // kLandmarkStart: the given landmarks
  // Target usage at the fitted instance (weights as target_to_model.weight; counts of points):
  // used, and why the rest pulled nothing - closest model point outside the ROI, on the
  // model's open boundary, farther than the robust bound, or with disagreeing normals.
  double target_used_fraction = 0;  // weight fraction of the target that pulls
  uint32_t target_used = 0;
  uint32_t target_outside_roi = 0;
  uint32_t target_on_model_boundary = 0;
  uint32_t target_beyond_bound = 0;
  uint32_t target_normal_mismatch = 0;
  double robust_bound_mm = 0;      // the distance bound of the last pairing (0: none)
  double model_used_fraction = 0;  // weight fraction of the model vertices that pull
  // With landmarks: the RMS distance of the instance's landmarks to the given ones (mm).
  double landmark_rms_mm = 0;
};

class SurfaceFitter {
 public:
  // Arena bytes init() takes: the model's part plus room for targets of up to max_points
  // points and max_triangles triangles. 0 for a model without triangles.
  static size_t workspace_bytes(const model::ModelView& view, uint32_t max_points,
                                uint32_t max_triangles);

  // kInvalidArgument: the model has no triangles or max_points == 0; kOutOfMemory.
  // threads: threads for the closest-point queries of fit(), the caller's included (1: none
  // started; 0: one per online CPU). The workers start here, so fit() still allocates nothing.
  [[nodiscard]] Status init(const model::ModelView& view, uint32_t max_points,
                            uint32_t max_triangles, Arena& arena, Diagnostics& diag,
                            unsigned threads = 1);
  // Runs fit()'s closest-point queries on `pool` (started by its owner, who keeps it alive and
  // idle outside fit() calls) instead of the fitter's own; nullptr goes back to the own pool.
  // The results are the same bits for any thread count.
  void use_pool(ThreadPool* pool) { pool_ = pool != nullptr ? pool : &own_pool_; }
  bool ready() const { return point_count_ != 0; }
  uint32_t max_points() const { return max_points_; }
  uint32_t max_triangles() const { return max_triangles_; }

  // target_positions: 3n floats; target_triangles: 3t ids (< n), empty for a point cloud.
  // roi: m bytes (nonzero = in the region of interest) or empty for all. weights: d floats out;
  // fitted: 3m floats out (the instance in the target's frame) or empty. result may be null.
  // Errors (outputs untouched unless said): kInvalidArgument (sizes, ids, options - the
  // message names the field -, an empty ROI, a target without area, coordinates beyond
  // kMaxTargetCoordinate, fewer than 3 distinct or collinear points), kImplausible (a coplanar
  // target, a fitted scale outside [kMinPlausibleScale, kMaxPlausibleScale]), kNonFinite (a
  // coordinate, or a result that is not finite), kBufferTooSmall (n or t beyond the capacity of
  // init: the message names both), kNotConverged (out of iterations: the outputs hold the last
  // iterate), kImplausible also for a shape beyond options.max_mahalanobis (policy kRefuse, or
  // kConstrain out of steps): then `result` is filled (verdict kImplausible) but weights and
  // fitted are untouched. Allocates nothing.
  [[nodiscard]] Status fit(std::span<const float> target_positions,
                           std::span<const uint32_t> target_triangles, std::span<const uint8_t> roi,
                           const SurfaceFitterOptions& options, std::span<float> weights,
                           std::span<float> fitted, SurfaceFitResult* result, Diagnostics& diag);

 private:
  void place(const model::Similarity& transform);
  // place(), then (skin fits) the instance moved out to the skin by thickness_, the tree and
  // normals refreshed: the surface the target is paired with (surface_fitter_skin.cpp).
  void place_compared(const model::Similarity& transform, bool skin);
  // thickness_ from options (per vertex, or the table); kInvalidArgument names a bad value.
  Status load_thickness(const SurfaceFitterOptions& options, Diagnostics& diag);
  void update_model_normals();
  // Pairs both directions at the current instance, fills the per-vertex aggregates (when
  // `aggregate`) and returns the data term; stride > 1 subsamples the target points.
  double pair(std::span<const float> target, std::span<const uint32_t> triangles,
              std::span<const uint8_t> roi, uint32_t stride, uint32_t vertex_stride,
              bool aggregate);
  // The closest-point queries of pair() over [begin, end) of its samples (pool workers).
  void query_forward(size_t begin, size_t end);
  void query_reverse(size_t begin, size_t end);
  // One Gauss-Newton step from the aggregates (times `overrelaxation` when it points like the
  // previous one); false when the step is not finite.
  bool step(model::Similarity* transform, bool estimate_scale, double alpha, double overrelaxation);
  // kInvalidArgument / kImplausible for a target too degenerate to fit (see
  // kDegenerateExtentRatio); target_centre and target_total as fit() computed them.
  Status check_target_extent(std::span<const float> target, const Eigen::Vector3d& target_centre,
                             double target_total, Diagnostics& diag) const;
  // Final distances of the current instance, both directions (Table 6.1 statistics).
  void measure(std::span<const float> target, std::span<const uint8_t> roi,
               SurfaceFitResult* result);

  // Robust pairing (options.robust): whether the closest point with barycentrics (u, v) on
  // triangle `t` lies on an open boundary (flags from mark_boundary()).
  static bool on_boundary(const uint8_t* triangle_edges, const uint8_t* vertex_flags,
                          const uint32_t* corners, double u, double v);
  // The robust distance bound from the forward distances of the current pairing (mm).
  double robust_bound(uint32_t vertex_stride, std::span<const uint8_t> roi);

  model::ModelView view_;
  uint32_t point_count_ = 0;  // m
  uint32_t mode_count_ = 0;   // d
  uint32_t max_points_ = 0;
  uint32_t max_triangles_ = 0;
  double* modes_ = nullptr;             // d x 3m column-major: vertex-major copy of P (double)
  double* mean_ = nullptr;              // 3m
  double* shape_ = nullptr;             // 3m: mean + P b
  double* placed_ = nullptr;            // 3m: T(mean + P b)
  double* model_area_ = nullptr;        // m: from the mean
  double* model_normals_ = nullptr;     // 3 per model triangle, unit, of the instance
  double* aggregate_ = nullptr;         // 9 per vertex (M_v as xx yy zz xy xz yz, g_v) forward
  double* reverse_ = nullptr;           // 9 per vertex, target -> model (normalised after)
  double* y_ = nullptr;                 // 3m: (sR)^T g_v, for the shape gradient P^T y
  double* vertex_normals_ = nullptr;    // 3m: unit, of the instance
  double* rows_ = nullptr;              // (7+d) x kChunk: a block of Jacobian rows (columns here)
  double* normal_ = nullptr;            // (7+d)^2
  double* factor_ = nullptr;            // (7+d)^2
  double* gradient_ = nullptr;          // 7+d
  double* previous_step_ = nullptr;     // 7+d
  double* b_ = nullptr;                 // d
  double* saved_b_ = nullptr;           // d: the plain start's fit while a candidate runs
  double* thickness_ = nullptr;         // m: soft tissue per vertex of a skin fit (mm), signed so
                                        // that + thickness_ x the area normal points outwards
  uint32_t* model_partner_ = nullptr;   // m: last target element per vertex
  uint32_t* target_partner_ = nullptr;  // max_points: last model triangle per target point
  double* target_weight_ = nullptr;     // max_points
  double* sample_distance_ = nullptr;   // max(m, max_points)
  double* sample_weight_ = nullptr;     // max(m, max_points)
  double* forward_squared_ = nullptr;   // m: squared distance of the last pairing per vertex
  double* backward_squared_ = nullptr;  // max_points: ... per target point
  double* forward_point_ = nullptr;     // 3m: the partner point of the last pairing per vertex
  uint8_t* reverse_corner_ = nullptr;   // max_points: dominant corner (0-2) of the partner
  // Units, start and robust pairing.
  InitialAligner aligner_;
  float* scaled_target_ = nullptr;             // 3 max_points: the target in mm (units != 1)
  float* target_normals_ = nullptr;            // 3 max_points: unit vertex normals of a mesh target
  double* forward_bary_ = nullptr;             // 2m: (u, v) of each vertex's target partner point
  double* reverse_bary_ = nullptr;             // 2 max_points: (u, v) of each point's model partner
  uint8_t* model_edge_boundary_ = nullptr;     // per model triangle: bit k = edge (c_k, c_k+1)
  uint8_t* model_vertex_boundary_ = nullptr;   // m: 1 on the rim, 2-4 within 3 rings of it
  uint8_t* target_edge_boundary_ = nullptr;    // max_triangles
  uint8_t* target_vertex_boundary_ = nullptr;  // max_points
  uint64_t* edge_keys_ = nullptr;              // 3 max(model, target triangles): boundary scratch
  bool robust_ = false;
  double bound_squared_ = INFINITY;  // of the current pairing
  double orientation_ = 1;           // +1 / -1: target triangles face out / in
  uint32_t used_count_ = 0, roi_count_ = 0, boundary_count_ = 0, far_count_ = 0,
           normal_count_ = 0;  // target points of the last full pairing, by reason
  double used_weight_ = 0, target_weight_total_ = 0, model_used_weight_ = 0;
  // Landmarks of the model (porion left, porion right, nasion; kNone when absent) and of the
  // current fit (mm), with their weight in E (0: none given).
  static constexpr int kLandmarks = 3;
  uint32_t model_landmark_[kLandmarks] = {};
  Eigen::Vector3d target_landmark_[kLandmarks];
  double landmark_weight_ = 0;
  // The landmarks' term at the current instance; with `aggregate`, its pulls are added to the
  // forward aggregates (at each landmark's dominant corner, point-to-point).
  double landmark_term(bool aggregate);
  Eigen::Vector3d landmark_point(int k) const;
  // The pairing in progress, for the pool's workers.
  struct PairJob {
    const float* target = nullptr;
    std::span<const uint8_t> roi;
    uint32_t stride = 1;
    uint32_t vertex_stride = 1;
  };
  PairJob job_;
  ThreadPool own_pool_;
  ThreadPool* pool_ = &own_pool_;  // own_pool_ or the one given to use_pool()
  bvh::ClosestPointTree<double> model_tree_;
  bvh::ClosestPointTree<float> target_tree_;
  bool target_is_mesh_ = false;
  double model_total_ = 0;
  bool paired_all_ = false;   // the last pair() visited every sample at the current instance
  double reverse_scale_ = 0;  // 1 / the weight of the target points paired into the ROI
  double forward_scale_ = 1;  // 1 / the weight of the model vertices paired (subsamples)
};

}  // namespace ssm::fit
