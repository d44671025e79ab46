#include "xray_fit/projection_fit.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/arena.h"
#include "xray/image_features.h"
#include "xray/thickness_image.h"

namespace ssm::xray {

namespace {

constexpr size_t kAlign = 64;
constexpr uint32_t kPoseCount = 6;
constexpr uint32_t kExtraCount = kPoseCount + kMaxFitViews * kIntrinsicsPerView;

// Lays out the workspace twice with the same calls: counting (arena null) and taking memory.
struct Layout {
  Arena* arena = nullptr;
  size_t bytes = 0;
  bool failed = false;

  template <typename T>
  T* take(size_t count) {
    bytes += count * sizeof(T) + kAlign;
    if (arena == nullptr) return nullptr;
    std::span<T> out;
    if (arena->allocate_array(count, &out) != Status::kOk) {
      failed = true;
      return nullptr;
    }
    return out.data();
  }
};

uint32_t fitted_pose(const ProjectionFitOptions& o) { return o.fit_pose ? kPoseCount : 0; }
uint32_t fitted_intrinsics(const ProjectionFitOptions& o, uint32_t views) {
  return o.fit_intrinsics ? views * kIntrinsicsPerView : 0;
}

Status check(const model::ModelView& view, const Camera* cameras, uint32_t view_count,
             const ProjectionFitOptions& options, Diagnostics& diag) {
  if (view_count == 0 || view_count > kMaxFitViews || cameras == nullptr) {
    return diag.fail(Status::kInvalidArgument, "projection fit: %u views (give 1 to %u)",
                     view_count, kMaxFitViews);
  }
  if (view.triangle_count() == 0) {
    return diag.fail(Status::kUnsupported,
                     "projection fit: the model has no triangles (silhouettes need a surface)");
  }
  const bool other = options.fit_pose || options.fit_intrinsics;
  if ((options.modes == 0 && !other) || options.modes > view.mode_count) {
    return diag.fail(Status::kInvalidArgument,
                     "projection fit: %u modes requested, the model has %u (0 only with the "
                     "pose or the intrinsics fitted)",
                     options.modes, view.mode_count);
  }
  if (options.levels == 0 || options.levels > kMaxFitLevels) {
    return diag.fail(Status::kInvalidArgument, "projection fit: %u levels (give 1 to %u)",
                     options.levels, kMaxFitLevels);
  }
  if (!(options.start_interval > 0) || !(options.min_interval > 0) ||
      !(options.max_mahalanobis > 0) ||
      !std::isfinite(options.start_interval + options.min_interval + options.max_mahalanobis)) {
    return diag.fail(Status::kInvalidArgument,
                     "projection fit: start_interval %g, min_interval %g and max_mahalanobis %g "
                     "must be positive and finite",
                     options.start_interval, options.min_interval, options.max_mahalanobis);
  }
  if (options.fit_pose &&
      (!(options.pose_translation_mm > 0) || !(options.pose_rotation_rad > 0) ||
       !std::isfinite(options.pose_translation_mm + options.pose_rotation_rad))) {
    return diag.fail(Status::kInvalidArgument,
                     "projection fit: pose steps %g mm and %g rad must be positive",
                     options.pose_translation_mm, options.pose_rotation_rad);
  }
  if (options.fit_intrinsics &&
      (!(options.intrinsic_distance_mm > 0) || !(options.intrinsic_principal_px > 0) ||
       !std::isfinite(options.intrinsic_distance_mm + options.intrinsic_principal_px))) {
    return diag.fail(Status::kInvalidArgument,
                     "projection fit: intrinsic steps %g mm and %g px must be positive",
                     options.intrinsic_distance_mm, options.intrinsic_principal_px);
  }
  for (uint32_t v = 0; v < view_count; ++v) {
    if (validate_camera(cameras[v], diag) != Status::kOk) {
      return diag.add_context("projection fit: view %u: ", v);
    }
  }
  return Status::kOk;
}

// The workspace: the same sequence of takes for counting and for carving.
void lay_out(const model::ModelView& view, const Camera* cameras, uint32_t view_count,
             const ProjectionFitOptions& options, Layout& layout, uint8_t* targets[][kMaxFitLevels],
             uint8_t** rendered, uint8_t** contour_a, uint8_t** contour_b, float** distance_a,
             float** distance_b, double** scratch, size_t* scratch_count, uint32_t** stack,
             float** points, float* b[3], double* extra[3], double** unit, double** slope) {
  size_t largest = 0;
  size_t scratch_needed = 0;
  for (uint32_t v = 0; v < view_count; ++v) {
    uint32_t w = cameras[v].width, h = cameras[v].height;
    largest = std::max(largest, size_t{w} * h);
    for (uint32_t l = 0; l < options.levels; ++l) {
      targets[v][l] = layout.take<uint8_t>(size_t{w} * h);
      scratch_needed = std::max(scratch_needed, distance_transform_scratch(w, h));
      w = coarser_size(w);
      h = coarser_size(h);
    }
  }
  *rendered = layout.take<uint8_t>(largest);
  *contour_a = layout.take<uint8_t>(largest);
  *contour_b = layout.take<uint8_t>(largest);
  *distance_a = layout.take<float>(largest);
  *distance_b = layout.take<float>(largest);
  *scratch = layout.take<double>(scratch_needed);
  *scratch_count = scratch_needed;
  *stack = layout.take<uint32_t>(largest);
  *points = layout.take<float>(3 * size_t{view.point_count});
  const uint32_t count = options.modes + kExtraCount;
  for (int i = 0; i < 3; ++i) {
    b[i] = layout.take<float>(std::max<uint32_t>(1, options.modes));
    extra[i] = layout.take<double>(kExtraCount);
  }
  *unit = layout.take<double>(count);
  *slope = layout.take<double>(count);
}

void clamp_to_ball(std::span<const float> variances, double radius, float* b) {
  const std::span<float> weights(b, variances.size());
  const double m = model::mahalanobis_distance(variances, weights);
  if (m > radius) {
    for (float& x : weights) x = static_cast<float>(x * radius / m);
  }
}

model::Similarity corrected(const model::Similarity& given, const Eigen::Vector3d& centre,
                            const double pose[6]) {
  const Eigen::Vector3d t(pose[0], pose[1], pose[2]), w(pose[3], pose[4], pose[5]);
  const double angle = w.norm();
  const Eigen::Matrix3d r = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                      : Eigen::Matrix3d::Identity();
  model::Similarity out = given;
  out.rotation = r * given.rotation;
  out.translation = r * (given.translation - centre) + centre + t;
  return out;
}

}  // namespace

Camera with_intrinsics(const Camera& camera, const double change[kIntrinsicsPerView]) {
  double normal[3];
  double distance = 0;
  detector_normal(camera, normal, &distance);
  Camera out = camera;
  for (int k = 0; k < 3; ++k) {
    out.detector_origin[k] += change[0] * normal[k] -
                              change[1] * camera.pixel_size[0] * camera.axis_u[k] -
                              change[2] * camera.pixel_size[1] * camera.axis_v[k];
  }
  return out;
}

Status ProjectionFitter::workspace_bytes(const model::ModelView& view, const Camera* cameras,
                                         uint32_t view_count, const ProjectionFitOptions& options,
                                         size_t* bytes, Diagnostics& diag) {
  *bytes = 0;
  const Status status = check(view, cameras, view_count, options, diag);
  if (status != Status::kOk) return status;
  Layout layout;
  uint8_t* targets[kMaxFitViews][kMaxFitLevels];
  uint8_t *rendered, *contour_a, *contour_b;
  float *distance_a, *distance_b, *points;
  double *scratch, *unit, *slope;
  size_t scratch_count;
  uint32_t* stack;
  float* b[3];
  double* extra[3];
  lay_out(view, cameras, view_count, options, layout, targets, &rendered, &contour_a, &contour_b,
          &distance_a, &distance_b, &scratch, &scratch_count, &stack, &points, b, extra, &unit,
          &slope);
  *bytes = layout.bytes + kAlign;
  return Status::kOk;
}

Status ProjectionFitter::init(const model::ModelView& view, const Camera* cameras,
                              uint32_t view_count, const ProjectionFitOptions& options,
                              void* memory, size_t size, Diagnostics& diag) {
  size_t needed = 0;
  Status status = workspace_bytes(view, cameras, view_count, options, &needed, diag);
  if (status != Status::kOk) return status;
  if (memory == nullptr || size < needed) {
    return diag.fail(Status::kBufferTooSmall,
                     "projection fit: the workspace holds %zu bytes, this fit needs %zu", size,
                     needed);
  }
  Arena arena(memory, size);
  Layout layout;
  layout.arena = &arena;
  lay_out(view, cameras, view_count, options, layout, targets_, &rendered_, &contour_a_,
          &contour_b_, &distance_a_, &distance_b_, &scratch_, &scratch_count_, &stack_, &points_,
          b_, extra_, &unit_, &slope_);
  if (layout.failed) {
    return diag.fail(Status::kInternal, "projection fit: the workspace layout did not fit");
  }
  view_ = view;
  options_ = options;
  view_count_ = view_count;
  for (uint32_t v = 0; v < view_count; ++v) cameras_[v] = cameras[v];
  return Status::kOk;
}

Camera ProjectionFitter::level_camera(uint32_t v, const double* intrinsics, uint32_t level) const {
  Camera camera = options_.fit_intrinsics
                      ? with_intrinsics(cameras_[v], intrinsics + kIntrinsicsPerView * v)
                      : cameras_[v];
  for (uint32_t l = 0; l < level; ++l) camera = coarser_camera(camera);
  return camera;
}

Status ProjectionFitter::render(const model::Similarity& transform, std::span<const float> weights,
                                const Camera* cameras, uint8_t* const* masks, Diagnostics& diag) {
  Status status = model::model_instance(
      view_, weights, transform, std::span<float>(points_, 3 * size_t{view_.point_count}), diag);
  if (status != Status::kOk) return status;
  for (uint32_t v = 0; v < view_count_; ++v) {
    const size_t n = size_t{cameras[v].width} * cameras[v].height;
    status = rasterize_silhouette(cameras[v], points_, view_.point_count, view_.triangles.data(),
                                  static_cast<uint32_t>(view_.triangle_count()), masks[v], n,
                                  nullptr, nullptr, diag);
    if (status != Status::kOk) return status;
  }
  return Status::kOk;
}

Status ProjectionFitter::score(const model::Similarity& transform, const float* b,
                               const double* intrinsics, uint32_t level, Score* out,
                               Diagnostics& diag) {
  Status status =
      model::model_instance(view_, std::span<const float>(b, options_.modes), transform,
                            std::span<float>(points_, 3 * size_t{view_.point_count}), diag);
  if (status != Status::kOk) return status;
  double sum = 0;
  double pixels = 0;
  for (uint32_t v = 0; v < view_count_; ++v) {
    const Camera c = level_camera(v, intrinsics, level);
    const size_t n = size_t{c.width} * c.height;
    status = rasterize_silhouette(c, points_, view_.point_count, view_.triangles.data(),
                                  static_cast<uint32_t>(view_.triangle_count()), rendered_, n,
                                  nullptr, nullptr, diag);
    if (status != Status::kOk) return status;
    const ContourBuffers buffers{contour_a_,  contour_b_, distance_a_,
                                 distance_b_, scratch_,   scratch_count_};
    ContourDistance d;
    status = contour_distance(rendered_, targets_[v][level], c.width, c.height, buffers, &d, diag);
    if (status != Status::kOk) return status;
    sum += d.d;
    pixels += static_cast<double>(d.pixels_a + d.pixels_b);
  }
  out->d = sum;
  out->rms = std::isfinite(sum) && pixels > 0 ? std::sqrt(sum / pixels) : sum;
  return Status::kOk;
}

Status ProjectionFitter::fit(const model::Similarity& transform, std::span<const float> start,
                             float* out_weights, ProjectionFitResult* result_out,
                             Diagnostics& diag) {
  if (result_out == nullptr || (out_weights == nullptr && options_.modes > 0)) {
    return diag.fail(Status::kNullArgument, "projection fit: %s is NULL",
                     result_out == nullptr ? "the result" : "the weights");
  }
  if (rendered_ == nullptr) {
    return diag.fail(Status::kInvalidArgument, "projection fit: the fitter was not initialised");
  }
  if (start.size() > options_.modes) {
    return diag.fail(Status::kInvalidArgument,
                     "projection fit: %zu start weights for %u fitted modes", start.size(),
                     options_.modes);
  }
  for (const float x : start) {
    if (!std::isfinite(x)) {
      return diag.fail(Status::kNonFinite, "projection fit: a start weight is not finite (%g)",
                       double(x));
    }
  }
  for (uint32_t v = 0; v < view_count_; ++v) {
    const Camera& c = cameras_[v];
    const size_t n = size_t{c.width} * c.height;
    uint8_t* mask = targets_[v][0];
    bool any = false;
    for (size_t i = 0; i < n; ++i) {
      mask[i] = mask[i] != 0 ? 1 : 0;
      any = any || mask[i] != 0;
    }
    if (!any) return diag.fail(Status::kInvalidArgument, "projection fit: view %u is empty", v);
    uint32_t w = c.width, h = c.height;
    for (uint32_t l = 1; l < options_.levels; ++l) {
      downsample_any(targets_[v][l - 1], w, h, targets_[v][l]);
      w = coarser_size(w);
      h = coarser_size(h);
    }
  }
  const uint32_t modes = options_.modes;
  const std::span<const float> variances = view_.variances.first(modes);
  // The centroid of the transformed mean: the pose correction's centre of rotation.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (uint32_t i = 0; i < view_.point_count; ++i) {
    centre += Eigen::Vector3d(view_.mean[3 * i], view_.mean[3 * i + 1], view_.mean[3 * i + 2]);
  }
  centre = transform.apply(centre / std::max<uint32_t>(1, view_.point_count));
  const uint32_t pose_count = fitted_pose(options_);
  const uint32_t intrinsic_count = fitted_intrinsics(options_, view_count_);
  const uint32_t count = modes + pose_count + intrinsic_count;
  // Parameter k moves by h * unit[k] per interval: an SD for a mode, the steps for the rest.
  // Its storage: b for the modes, extra[0..5] the pose, extra[6..] the intrinsics.
  const auto slot = [&](uint32_t k) {
    return k < modes + pose_count ? k - modes : kPoseCount + (k - modes - pose_count);
  };
  for (uint32_t k = 0; k < count; ++k) {
    if (k < modes) {
      unit_[k] = std::sqrt(double(variances[k]));
    } else if (k < modes + pose_count) {
      unit_[k] = k - modes < 3 ? options_.pose_translation_mm : options_.pose_rotation_rad;
    } else {
      unit_[k] = (k - modes - pose_count) % kIntrinsicsPerView == 0
                     ? options_.intrinsic_distance_mm
                     : options_.intrinsic_principal_px;
    }
  }
  float* x_b = b_[0];
  float* trial_b = b_[1];
  float* best_b = b_[2];
  double* x_e = extra_[0];
  double* trial_e = extra_[1];
  double* best_e = extra_[2];
  const auto get = [&](const float* b, const double* e, uint32_t k) {
    return k < modes ? double(b[k]) : e[slot(k)];
  };
  const auto set = [&](float* b, double* e, uint32_t k, double value) {
    if (k < modes) {
      b[k] = static_cast<float>(value);
    } else {
      e[slot(k)] = value;
    }
  };
  const auto copy = [&](const float* from_b, const double* from_e, float* to_b, double* to_e) {
    std::copy(from_b, from_b + modes, to_b);
    std::copy(from_e, from_e + kExtraCount, to_e);
  };
  const auto evaluate = [&](const float* b, const double* e, uint32_t level, Score* out) {
    // Without the pose, the given transform itself (bit for bit).
    const model::Similarity t = options_.fit_pose ? corrected(transform, centre, e) : transform;
    return score(t, b, e + kPoseCount, level, out, diag);
  };
  std::fill(x_b, x_b + modes, 0.0f);
  std::copy(start.begin(), start.end(), x_b);
  std::fill(x_e, x_e + kExtraCount, 0.0);
  clamp_to_ball(variances, options_.max_mahalanobis, x_b);
  ProjectionFitResult result;
  result.converged = true;
  Score full;
  Status status = evaluate(x_b, x_e, 0, &full);
  if (status != Status::kOk) return status;
  result.start_rms = full.rms;
  ++result.evaluations;
  for (uint32_t l = options_.levels; l-- > 0;) {
    ProjectionFitLevel summary;
    summary.width = level_camera(0, x_e + kPoseCount, l).width;
    Score current;
    status = evaluate(x_b, x_e, l, &current);
    if (status != Status::kOk) return status;
    ++result.evaluations;
    summary.start_rms = current.rms;
    double h = options_.start_interval;
    // Halve the interval per level: the coarse levels have found the large moves.
    for (uint32_t k = options_.levels - 1; k > l; --k) h *= 0.5;
    h = std::max(h, options_.min_interval);
    uint32_t iteration = 0;
    for (; iteration < options_.max_iterations_per_level && h >= options_.min_interval;
         ++iteration) {
      ++summary.iterations;
      Score best = current;
      copy(x_b, x_e, best_b, best_e);
      // D at the bounds of the interval, per parameter.
      for (uint32_t k = 0; k < count; ++k) {
        double bound[2] = {0, 0};
        for (int side = 0; side < 2; ++side) {
          copy(x_b, x_e, trial_b, trial_e);
          set(trial_b, trial_e, k, get(x_b, x_e, k) + (side == 0 ? h : -h) * unit_[k]);
          clamp_to_ball(variances, options_.max_mahalanobis, trial_b);
          Score s;
          status = evaluate(trial_b, trial_e, l, &s);
          if (status != Status::kOk) return status;
          ++result.evaluations;
          bound[side] = s.d;
          if (s.d < best.d) {
            best = s;
            copy(trial_b, trial_e, best_b, best_e);
          }
        }
        // A bound without a silhouette (infinite D) says "not this way".
        const double plus = std::isfinite(bound[0]) ? bound[0] : 2 * current.d + 1;
        const double minus = std::isfinite(bound[1]) ? bound[1] : 2 * current.d + 1;
        slope_[k] = 0.5 * (plus - minus);
      }
      // The search direction: against the interval slopes, in units, longest component h.
      double largest = 0;
      for (uint32_t k = 0; k < count; ++k) largest = std::max(largest, std::fabs(slope_[k]));
      if (largest > 0) {
        for (const double t : {1.0, 0.5, 0.25}) {
          copy(x_b, x_e, trial_b, trial_e);
          for (uint32_t k = 0; k < count; ++k) {
            set(trial_b, trial_e, k, get(x_b, x_e, k) - t * h * unit_[k] * slope_[k] / largest);
          }
          clamp_to_ball(variances, options_.max_mahalanobis, trial_b);
          Score s;
          status = evaluate(trial_b, trial_e, l, &s);
          if (status != Status::kOk) return status;
          ++result.evaluations;
          if (s.d < best.d) {
            best = s;
            copy(trial_b, trial_e, best_b, best_e);
          }
        }
      }
      if (best.d < current.d) {
        current = best;
        copy(best_b, best_e, x_b, x_e);
      } else {
        h *= 0.5;
      }
    }
    if (h >= options_.min_interval) result.converged = false;
    summary.end_rms = current.rms;
    result.iterations += summary.iterations;
    result.levels[result.level_count++] = summary;
  }
  status = evaluate(x_b, x_e, 0, &full);
  if (status != Status::kOk) return status;
  ++result.evaluations;
  result.end_rms = full.rms;
  result.contour_distance = full.d;
  result.mahalanobis = model::mahalanobis_distance(variances, std::span<const float>(x_b, modes));
  result.transform = options_.fit_pose ? corrected(transform, centre, x_e) : transform;
  std::copy(x_e, x_e + kPoseCount, result.pose);
  for (uint32_t v = 0; v < view_count_; ++v) {
    for (uint32_t k = 0; k < kIntrinsicsPerView; ++k) {
      result.intrinsics[v][k] = x_e[kPoseCount + kIntrinsicsPerView * v + k];
    }
    result.cameras[v] = level_camera(v, x_e + kPoseCount, 0);
  }
  std::copy(x_b, x_b + modes, out_weights);
  *result_out = result;
  return Status::kOk;
}

}  // namespace ssm::xray
