// Model-based image segmentation (Lamecker 2008, Sec. 5.3, Alg. 5.1) and constrained free-form
// deformation (Sec. 5.5.3, Alg. 5.2), driven by the liver displacements of Alg. 5.3.
//
// Alg. 5.1, one stage: R^i = S(b^i, T^i) = T^i(mean + P b^i); the displacements Delta R of
// Alg. 5.3 at R^i; then (b^{i+1}, T^{i+1}) = argmin |(R^i + Delta R) - S(b, T)|^2 (eq. 5.2)
// over the pose only (rigid + isotropic scale; Umeyama's closed form with b fixed) or over pose
// and the first `modes` shape weights (the model's projection with a similarity pose and the
// Mahalanobis prior sigma^2 = noise_variance; every weight then limited to +-weight_limit
// sqrt(lambda_k), and the pose fitted again for the limited weights). The scale stays within
// [min_scale, max_scale] times the stage's starting scale (Table 5.1 step 4: [0.5, 1.5]). Stops
// when the mean absolute coordinate change of the surface falls below epsilon (the "|S^i - S^{i+1}|
// > 3m epsilon" of step 4 read with the 1-norm), or after max_iterations. The hierarchy of Sec. 5.3
// is the caller's sequence of stages: pose before shape, few modes before many, coarse images
// before fine ones.
//
// Alg. 5.2, one stage: starting from R* (the band's centre surface), per iteration the
// displacements Delta r (Alg. 5.3) and the smoothing vectors Delta s (to the 1-ring
// barycentre), combined as v = w_r Delta r + w_s Delta s with w_s = 0.15 (1 - c_rs), w_r =
// 1 - w_s, c_rs = cos(angle(Delta r, Delta s)); item (2), a zero vector: Delta s = 0 gives
// w_s = 0, w_r = 1; Delta r = 0 gives w_r = 0 and w_s = 0.15 (c_rs := 0 in the formula; read so
// because a full Laplacian step, w_s = 1, shrinks the surface wherever it already sits on the
// edge). v is trimmed so that the vertex stays within r_B of its position on
// R* (the narrow band). Vertices are moved one after the other; a move whose new triangles
// would intersect a non-adjacent triangle of the current surface is halved up to 4 times and
// otherwise dropped, so a surface without self-intersections keeps none (exact
// triangle-triangle tests against the triangles in a uniform grid of the band).
//
// Modelling code: uses the heap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "image/image.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "segment/liver_displacement.h"
#include "segment/profiles.h"

namespace ssm {

struct ModelState {
  std::vector<float> weights;  // b (mode_count values)
  model::Similarity pose;      // T
};

struct SsmStageOptions {
  bool shape = false;  // false: pose only
  uint32_t modes = 0;  // shape weights used (<= the model's)
  ProfileGeometry profile;
  double epsilon = 0.1;  // mm
  int max_iterations = 30;
  double min_scale = 0.5, max_scale = 1.5;  // relative to the stage's start
  double weight_limit = 3;                  // |b_k| <= limit sqrt(lambda_k)
  double noise_variance = 1;  // mm^2, the projection's Mahalanobis prior (shape stages)
};

struct StageReport {
  int iterations = 0;
  bool converged = false;
  double last_change = 0;     // mean absolute coordinate change, mm
  double moved_fraction = 0;  // vertices with w > 0 in the last iteration
  size_t rejected_moves = 0;  // CFFD: moves dropped to avoid self-intersection
};

// The instance T(mean + P b) (3m floats).
Status model_positions(const model::ModelView& view, const ModelState& state,
                       std::vector<float>* out, Diagnostics& diag);

// One stage of Alg. 5.1 on `image` (the diffused volume). kInvalidArgument: modes beyond the
// model's, a state whose weights are not mode_count values, bad profile geometry.
Status fit_model_stage(const model::ModelView& view, const Image& image,
                       const LiverIntensityModel& intensities, const SsmStageOptions& options,
                       ModelState* state, StageReport* report, Diagnostics& diag);

// Alg. 5.1 step 2's displacement strategy: Delta R (one vector per vertex) and w per vertex
// (w > 0 counts as moved) at the current surface.
using DisplacementRule = std::function<Status(
    std::span<const float> positions, std::span<const uint32_t> triangles,
    std::vector<geometry::Vec3d>* displacements, std::vector<double>* weights, Diagnostics& diag)>;

// The same stage with any displacement strategy (the liver's above is Alg. 5.3 with
// `options.profile`; here the rule samples what it needs and `options.profile` is not used).
Status fit_model_stage(const model::ModelView& view, const DisplacementRule& rule,
                       const SsmStageOptions& options, ModelState* state, StageReport* report,
                       Diagnostics& diag);

struct FreeFormOptions {
  ProfileGeometry profile;
  double band_radius = 10;  // r_B, mm
  double epsilon = 0.04;    // mm
  int max_iterations = 30;
};

// One stage of Alg. 5.2: `positions` (3m) moves; `band_centre` (3m) is R*.
Status free_form_stage(const Image& image, const LiverIntensityModel& intensities,
                       std::span<const float> band_centre, std::span<const uint32_t> triangles,
                       const FreeFormOptions& options, std::vector<float>* positions,
                       StageReport* report, Diagnostics& diag);

// Whether two triangles intersect (share no vertex; exact up to floating point: Moller's
// interval test with the coplanar case by edge and containment tests).
bool triangles_intersect(const geometry::Vec3d a[3], const geometry::Vec3d b[3]);

// Pairs of non-adjacent intersecting triangles of a mesh (brute force over a uniform grid).
size_t self_intersections(std::span<const float> positions, std::span<const uint32_t> triangles);

}  // namespace ssm
