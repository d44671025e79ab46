// 3-D shape from X-ray silhouettes (Lamecker 2008, Sec. 7.2, eq. 7.1 with D of eq. 7.3): the
// shape weights b of S(b, T) whose projected silhouettes match given silhouettes best, for one
// or more calibrated views, with the camera K known and the pose T known (as in the thesis's
// experiments, Sec. 7.4) or corrected rigidly with b (options.fit_pose), and K itself fitted
// per view when the calibration is only nominal (options.fit_intrinsics).
//
// The search (Sec. 7.2): D has many local minima, so instead of its gradient the search
// direction comes from D at the bounds of a large interval about the current b (per mode k,
// b +- h sqrt(lambda_k) e_k); a step along it (and the best interval bound itself) is taken
// when it lowers D, else the interval is halved. This runs on a pyramid: coarse silhouettes
// first (coarser_camera, downsample_any), each level starting from the last level's b.
// Each evaluation fills the instance's projected triangles (rasterize_silhouette, the same
// silhouette as one first-hit ray per pixel), so open surfaces (a skull cap) work as well as
// closed ones.
//
// Modelling code: uses the heap (the search itself is the fixed-memory ProjectionFitter of
// projection_fit.h on a heap workspace).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "xray/camera.h"

namespace ssm::xray {

// A target: the silhouette (0/1 mask, camera.width x camera.height) seen by a camera.
struct SilhouetteView {
  Camera camera;
  std::vector<uint8_t> mask;
};

struct SilhouetteFitOptions {
  uint32_t modes = 8;   // leading modes fitted (at most the model's)
  uint32_t levels = 3;  // pyramid levels; level 0 is the targets' resolution
  uint32_t max_iterations_per_level = 30;
  double start_interval = 1.0;   // interval half-width h, in standard deviations
  double min_interval = 0.05;    // a level ends when h falls below this
  double max_mahalanobis = 3.0;  // b is kept inside this Mahalanobis ball
  unsigned threads = 2;          // the query device's threads
  // The pose T too (eq. 7.1): a rigid correction of the given transform, rotation about the
  // centroid of the transformed mean, searched with b by the same interval steps; per unit of
  // the interval h, the translation moves pose_translation_mm along each axis and the rotation
  // pose_rotation_rad about each axis.
  bool fit_pose = false;
  double pose_translation_mm = 5.0;
  double pose_rotation_rad = 0.05;
  // The intrinsics K of every view too (eq. 7.1; projection_fit.h): the source-detector
  // distance (the detector moves along its normal) and the principal point (the detector
  // slides in its plane), the source and the detector's orientation kept; per unit of h the
  // distance moves intrinsic_distance_mm and the principal point intrinsic_principal_px.
  bool fit_intrinsics = false;
  double intrinsic_distance_mm = 20.0;
  double intrinsic_principal_px = 4.0;
};

struct SilhouetteFitLevel {
  uint32_t width = 0;    // of the first view at this level
  double start_rms = 0;  // RMS contour distance (pixels of this level), all views
  double end_rms = 0;
  uint32_t iterations = 0;
};

struct SilhouetteFitReport {
  std::vector<float> weights;              // the fitted b (options.modes values)
  std::vector<SilhouetteFitLevel> levels;  // coarsest first
  uint32_t evaluations = 0;                // instances projected
  double start_rms = 0;                    // at full resolution, b = start
  double end_rms = 0;                      // at full resolution, fitted b
  model::Similarity transform;             // the fitted T (the given one without fit_pose)
  double pose[6] = {0, 0, 0, 0, 0, 0};     // its correction: translation mm, rotation vector
  // Per view: the fitted change of K (distance mm, principal point u, v px; 0 unless
  // fit_intrinsics) and the camera with it (the given one without fit_intrinsics).
  std::vector<std::array<double, 3>> intrinsics;
  std::vector<Camera> cameras;
};

// Fits b from `start` (may be empty: the mean), T fixed unless options.fit_pose, K unless
// options.fit_intrinsics. kInvalidArgument for no views, a mask of the wrong size, an empty
// target silhouette, more modes than the model has or 0 with neither the pose nor K fitted,
// non-positive pose or intrinsic steps.
[[nodiscard]] Status fit_silhouettes(const model::ModelView& view,
                                     const model::Similarity& transform,
                                     std::span<const SilhouetteView> targets,
                                     std::span<const float> start,
                                     const SilhouetteFitOptions& options,
                                     SilhouetteFitReport* report, Diagnostics& diag);

// The silhouettes of S(b, T) in the given cameras (masks resized to each camera): the
// truth-side helper of experiments and tests.
[[nodiscard]] Status project_silhouettes(const model::ModelView& view,
                                         const model::Similarity& transform,
                                         std::span<const float> weights,
                                         std::span<SilhouetteView> views, Diagnostics& diag);

}  // namespace ssm::xray
