// 3-D shape from one or two X-ray projections (Lamecker 2008, Sec. 7.2, eq. 7.1 with D of
// eq. 7.3), in fixed memory: the weights b of S(b, T), optionally a rigid correction of the
// pose T and the camera intrinsics K of each view, whose projected silhouettes match the
// targets best. The search of Sec. 7.2 (see silhouette_fit.h): D at the bounds of a large
// interval about the current parameters gives the search direction, a step along it (or the
// best bound) is taken when it lowers D, else the interval is halved; on a pyramid, coarse
// first.
//
// The intrinsics of a view (eq. 7.1's K) are three parameters relative to its given camera,
// with the source and the detector's orientation fixed: the source-detector distance changes
// by d mm (the detector moves along its normal) and the principal point by (du, dv) pixels
// (the detector slides in its plane by -du pixel_size[0] axis_u - dv pixel_size[1] axis_v).
//
// Kernel code: the fitter lives in caller memory (workspace_bytes), and fit() allocates
// nothing. The C ABI's ssm_xray_fit and the heap-side fit_silhouettes both run it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/diagnostics.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "xray/camera.h"

namespace ssm::xray {

inline constexpr uint32_t kMaxFitViews = 2;
inline constexpr uint32_t kMaxFitLevels = 8;
inline constexpr uint32_t kIntrinsicsPerView = 3;  // distance (mm), principal point (u, v px)

struct ProjectionFitOptions {
  uint32_t modes = 8;   // leading modes fitted (0 only when the pose or K is fitted)
  uint32_t levels = 3;  // pyramid levels; level 0 is the targets' resolution
  uint32_t max_iterations_per_level = 30;
  double start_interval = 1.0;   // interval half-width h, in standard deviations
  double min_interval = 0.05;    // a level ends when h falls below this
  double max_mahalanobis = 3.0;  // b is kept inside this Mahalanobis ball
  // The pose: a rigid correction of the given T about the centroid of the transformed mean;
  // per unit of h the translation moves pose_translation_mm per axis, the rotation
  // pose_rotation_rad per axis.
  bool fit_pose = false;
  double pose_translation_mm = 5.0;
  double pose_rotation_rad = 0.05;
  // The intrinsics of every view; per unit of h the distance moves intrinsic_distance_mm and
  // the principal point intrinsic_principal_px (pixels of the targets' resolution).
  bool fit_intrinsics = false;
  double intrinsic_distance_mm = 20.0;
  double intrinsic_principal_px = 4.0;
};

struct ProjectionFitLevel {
  uint32_t width = 0;    // of the first view at this level
  double start_rms = 0;  // RMS contour distance (pixels of this level), all views
  double end_rms = 0;
  uint32_t iterations = 0;
};

struct ProjectionFitResult {
  ProjectionFitLevel levels[kMaxFitLevels];  // coarsest first
  uint32_t level_count = 0;
  uint32_t evaluations = 0;             // instances projected
  uint32_t iterations = 0;              // over all levels
  bool converged = false;               // every level ended with h below min_interval (not the cap)
  double start_rms = 0;                 // at full resolution, at the start
  double end_rms = 0;                   // at full resolution, fitted
  double contour_distance = 0;          // D of eq. 7.3 summed over the views, fitted (pixels^2)
  double mahalanobis = 0;               // of the fitted b
  model::Similarity transform;          // the fitted T (the given one without fit_pose)
  double pose[6] = {0, 0, 0, 0, 0, 0};  // its correction: translation mm, rotation vector
  // Per view: the fitted intrinsics' change (distance mm, principal point u, v px) and camera.
  double intrinsics[kMaxFitViews][kIntrinsicsPerView] = {};
  Camera cameras[kMaxFitViews];
};

class ProjectionFitter {
 public:
  // Bytes of caller memory init() needs for this model, these cameras and options; 0 with a
  // message for options or cameras init() would refuse.
  [[nodiscard]] static Status workspace_bytes(const model::ModelView& view, const Camera* cameras,
                                              uint32_t view_count,
                                              const ProjectionFitOptions& options, size_t* bytes,
                                              Diagnostics& diag);

  // Lays the fitter out in `memory` (any alignment; kept by the caller while the fitter is
  // used). kInvalidArgument naming the problem: no view or more than kMaxFitViews, a bad
  // camera, modes = 0 with nothing else to fit or more than the model has, levels outside
  // 1..kMaxFitLevels, non-positive intervals or steps; kUnsupported for a model without
  // triangles; kBufferTooSmall when `size` is below workspace_bytes().
  [[nodiscard]] Status init(const model::ModelView& view, const Camera* cameras,
                            uint32_t view_count, const ProjectionFitOptions& options, void* memory,
                            size_t size, Diagnostics& diag);

  // The target silhouette of view v at full resolution (width x height bytes, 0 / 1): the
  // caller fills it before fit(). Scratch of width x height bytes and uint32 of the largest
  // view, free for the caller until fit() (e.g. enclosed_region's input and stack).
  uint8_t* target(uint32_t v) { return targets_[v][0]; }
  uint8_t* scratch_mask() { return rendered_; }
  uint32_t* scratch_stack() { return stack_; }

  // Fits from `start` (at most `modes` weights, the rest 0; empty: the mean) and T.
  // out_weights: `modes` floats. kInvalidArgument for an empty target silhouette or too many
  // start weights; other kernel errors as they come. Allocates nothing.
  [[nodiscard]] Status fit(const model::Similarity& transform, std::span<const float> start,
                           float* out_weights, ProjectionFitResult* result, Diagnostics& diag);

  // The silhouettes of S(b, T) in the views' cameras (each target-sized buffer `masks[v]`).
  [[nodiscard]] Status render(const model::Similarity& transform, std::span<const float> weights,
                              const Camera* cameras, uint8_t* const* masks, Diagnostics& diag);

 private:
  struct Score {
    double d = 0;
    double rms = 0;
  };
  Status score(const model::Similarity& transform, const float* b, const double* intrinsics,
               uint32_t level, Score* out, Diagnostics& diag);
  Camera level_camera(uint32_t v, const double* intrinsics, uint32_t level) const;

  model::ModelView view_;
  ProjectionFitOptions options_;
  uint32_t view_count_ = 0;
  Camera cameras_[kMaxFitViews];
  uint8_t* targets_[kMaxFitViews][kMaxFitLevels] = {};
  uint8_t* rendered_ = nullptr;  // the largest view's size, reused per view and level
  uint8_t* contour_a_ = nullptr;
  uint8_t* contour_b_ = nullptr;
  float* distance_a_ = nullptr;
  float* distance_b_ = nullptr;
  double* scratch_ = nullptr;
  size_t scratch_count_ = 0;
  uint32_t* stack_ = nullptr;
  float* points_ = nullptr;
  float* b_[3] = {};       // current, trial, best: `modes` each
  double* extra_[3] = {};  // pose and intrinsics of current, trial, best
  double* unit_ = nullptr;
  double* slope_ = nullptr;
};

// Camera `camera` with its intrinsics changed by (distance mm, principal point u, v px).
Camera with_intrinsics(const Camera& camera, const double change[kIntrinsicsPerView]);

}  // namespace ssm::xray
