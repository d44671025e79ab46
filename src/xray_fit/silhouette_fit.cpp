#include "xray_fit/silhouette_fit.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "xray/image_features.h"
#include "xray/thickness_image.h"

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

// One pyramid level: the targets and the rendered silhouettes at its resolution, and the
// buffers of the contour distance.
struct Level {
  std::vector<SilhouetteView> targets;
  std::vector<SilhouetteView> rendered;
  std::vector<uint8_t> contour_a, contour_b;
  std::vector<float> distance_a, distance_b;
  std::vector<double> scratch;
};

struct Score {
  double d = std::numeric_limits<double>::infinity();  // eq. 7.3 summed over the views
  double rms = std::numeric_limits<double>::infinity();
};

Status score(Renderer& renderer, const model::Similarity& transform, std::span<const float> b,
             Level& level, Score* out, Diagnostics& diag) {
  Status status = renderer.render(transform, b, level.rendered, diag);
  if (status != Status::kOk) return status;
  double sum = 0;
  double pixels = 0;
  for (size_t v = 0; v < level.targets.size(); ++v) {
    const Camera& c = level.targets[v].camera;
    const size_t n = size_t{c.width} * c.height;
    level.contour_a.resize(n);
    level.contour_b.resize(n);
    level.distance_a.resize(n);
    level.distance_b.resize(n);
    level.scratch.resize(distance_transform_scratch(c.width, c.height));
    const ContourBuffers buffers{level.contour_a.data(),  level.contour_b.data(),
                                 level.distance_a.data(), level.distance_b.data(),
                                 level.scratch.data(),    level.scratch.size()};
    ContourDistance d;
    status = contour_distance(level.rendered[v].mask.data(), level.targets[v].mask.data(), c.width,
                              c.height, buffers, &d, diag);
    if (status != Status::kOk) return status;
    sum += d.d;
    pixels += static_cast<double>(d.pixels_a + d.pixels_b);
  }
  out->d = sum;
  out->rms = std::isfinite(sum) && pixels > 0 ? std::sqrt(sum / pixels) : sum;
  return Status::kOk;
}

void clamp_to_ball(std::span<const float> variances, double radius, std::vector<float>& b) {
  const double m = model::mahalanobis_distance(variances.first(b.size()), b);
  if (m > radius) {
    for (float& x : b) x = static_cast<float>(x * radius / m);
  }
}

// The search's parameters: b (`modes` weights) and, when the pose is fitted, a rigid
// correction p = (translation, rotation vector) of the given transform about `centre`.
struct Parameters {
  std::vector<float> b;
  double pose[6] = {0, 0, 0, 0, 0, 0};
};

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
  if (targets.empty()) {
    return diag.fail(Status::kInvalidArgument, "silhouette fit: no target views");
  }
  if (options.modes == 0 || options.modes > view.mode_count) {
    return diag.fail(Status::kInvalidArgument,
                     "silhouette fit: %u modes requested, the model has %u", options.modes,
                     view.mode_count);
  }
  if (start.size() > options.modes) {
    return diag.fail(Status::kInvalidArgument,
                     "silhouette fit: %zu start weights for %u fitted modes", start.size(),
                     options.modes);
  }
  if (options.fit_pose &&
      (!(options.pose_translation_mm > 0) || !(options.pose_rotation_rad > 0) ||
       !std::isfinite(options.pose_translation_mm + options.pose_rotation_rad))) {
    return diag.fail(Status::kInvalidArgument,
                     "silhouette fit: pose steps %g mm and %g rad must be positive",
                     options.pose_translation_mm, options.pose_rotation_rad);
  }
  if (options.levels == 0 || !(options.start_interval > 0) || !(options.min_interval > 0) ||
      !(options.max_mahalanobis > 0)) {
    return diag.fail(Status::kInvalidArgument,
                     "silhouette fit: levels, start_interval, min_interval and max_mahalanobis "
                     "must be positive");
  }
  for (size_t v = 0; v < targets.size(); ++v) {
    Status status = validate_camera(targets[v].camera, diag);
    if (status != Status::kOk) return diag.add_context("silhouette fit: view %zu: ", v);
    const size_t n = size_t{targets[v].camera.width} * targets[v].camera.height;
    if (targets[v].mask.size() != n) {
      return diag.fail(Status::kInvalidArgument,
                       "silhouette fit: view %zu has a mask of %zu pixels for a %u x %u camera", v,
                       targets[v].mask.size(), targets[v].camera.width, targets[v].camera.height);
    }
    if (std::none_of(targets[v].mask.begin(), targets[v].mask.end(),
                     [](uint8_t m) { return m != 0; })) {
      return diag.fail(Status::kInvalidArgument, "silhouette fit: view %zu is empty", v);
    }
  }
  // The pyramid, finest first.
  std::vector<Level> levels(options.levels);
  for (uint32_t l = 0; l < options.levels; ++l) {
    for (size_t v = 0; v < targets.size(); ++v) {
      SilhouetteView target;
      if (l == 0) {
        target = targets[v];
      } else {
        const SilhouetteView& fine = levels[l - 1].targets[v];
        target.camera = coarser_camera(fine.camera);
        target.mask.resize(size_t{target.camera.width} * target.camera.height);
        downsample_any(fine.mask.data(), fine.camera.width, fine.camera.height, target.mask.data());
      }
      SilhouetteView rendered;
      rendered.camera = target.camera;
      levels[l].targets.push_back(std::move(target));
      levels[l].rendered.push_back(std::move(rendered));
    }
  }
  Renderer renderer;
  renderer.init(view);
  Status status = Status::kOk;
  const std::span<const float> variances = view.variances.first(options.modes);
  // The centroid of the transformed mean: the pose correction's centre of rotation.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (uint32_t i = 0; i < view.point_count; ++i) {
    centre += Eigen::Vector3d(view.mean[3 * i], view.mean[3 * i + 1], view.mean[3 * i + 2]);
  }
  centre = transform.apply(centre / std::max<uint32_t>(1, view.point_count));
  const uint32_t pose_count = options.fit_pose ? 6 : 0;
  const uint32_t count = options.modes + pose_count;
  // Parameter k moves by h * unit[k] per interval: an SD for a mode, the steps for the pose.
  std::vector<double> unit(count);
  for (uint32_t k = 0; k < options.modes; ++k) unit[k] = std::sqrt(double(variances[k]));
  for (uint32_t k = 0; k < pose_count; ++k) {
    unit[options.modes + k] = k < 3 ? options.pose_translation_mm : options.pose_rotation_rad;
  }
  const auto get = [&](const Parameters& x, uint32_t k) {
    return k < options.modes ? double(x.b[k]) : x.pose[k - options.modes];
  };
  const auto set = [&](Parameters& x, uint32_t k, double value) {
    if (k < options.modes) {
      x.b[k] = static_cast<float>(value);
    } else {
      x.pose[k - options.modes] = value;
    }
  };
  const auto evaluate = [&](const Parameters& x, Level& level, Score* out) {
    // Without the pose, the given transform itself (bit for bit).
    const model::Similarity t = options.fit_pose ? corrected(transform, centre, x.pose) : transform;
    return score(renderer, t, x.b, level, out, diag);
  };
  Parameters x;
  x.b.assign(options.modes, 0.0f);
  std::copy(start.begin(), start.end(), x.b.begin());
  clamp_to_ball(variances, options.max_mahalanobis, x.b);
  SilhouetteFitReport result;
  Score full;
  status = evaluate(x, levels[0], &full);
  if (status != Status::kOk) return status;
  result.start_rms = full.rms;
  ++result.evaluations;
  Parameters trial, best_x;
  std::vector<double> slope(count);
  for (uint32_t l = options.levels; l-- > 0;) {
    Level& level = levels[l];
    SilhouetteFitLevel summary;
    summary.width = level.targets[0].camera.width;
    Score current;
    status = evaluate(x, level, &current);
    if (status != Status::kOk) return status;
    ++result.evaluations;
    summary.start_rms = current.rms;
    double h = options.start_interval;
    // Halve the interval per level: the coarse levels have found the large moves.
    for (uint32_t k = options.levels - 1; k > l; --k) h *= 0.5;
    h = std::max(h, options.min_interval);
    for (uint32_t iteration = 0;
         iteration < options.max_iterations_per_level && h >= options.min_interval; ++iteration) {
      ++summary.iterations;
      Score best = current;
      best_x = x;
      // D at the bounds of the interval, per parameter.
      for (uint32_t k = 0; k < count; ++k) {
        double bound[2] = {0, 0};
        for (int side = 0; side < 2; ++side) {
          trial = x;
          set(trial, k, get(x, k) + (side == 0 ? h : -h) * unit[k]);
          clamp_to_ball(variances, options.max_mahalanobis, trial.b);
          Score s;
          status = evaluate(trial, level, &s);
          if (status != Status::kOk) return status;
          ++result.evaluations;
          bound[side] = s.d;
          if (s.d < best.d) {
            best = s;
            best_x = trial;
          }
        }
        // A bound without a silhouette (infinite D) says "not this way".
        const double plus = std::isfinite(bound[0]) ? bound[0] : 2 * current.d + 1;
        const double minus = std::isfinite(bound[1]) ? bound[1] : 2 * current.d + 1;
        slope[k] = 0.5 * (plus - minus);
      }
      // The search direction: against the interval slopes, in units, longest component h.
      double largest = 0;
      for (double v : slope) largest = std::max(largest, std::fabs(v));
      if (largest > 0) {
        for (const double t : {1.0, 0.5, 0.25}) {
          trial = x;
          for (uint32_t k = 0; k < count; ++k) {
            set(trial, k, get(x, k) - t * h * unit[k] * slope[k] / largest);
          }
          clamp_to_ball(variances, options.max_mahalanobis, trial.b);
          Score s;
          status = evaluate(trial, level, &s);
          if (status != Status::kOk) return status;
          ++result.evaluations;
          if (s.d < best.d) {
            best = s;
            best_x = trial;
          }
        }
      }
      if (best.d < current.d) {
        current = best;
        x = best_x;
      } else {
        h *= 0.5;
      }
    }
    summary.end_rms = current.rms;
    result.levels.push_back(summary);
  }
  status = evaluate(x, levels[0], &full);
  if (status != Status::kOk) return status;
  ++result.evaluations;
  result.end_rms = full.rms;
  result.weights = x.b;
  result.transform = options.fit_pose ? corrected(transform, centre, x.pose) : transform;
  std::copy(x.pose, x.pose + 6, result.pose);
  *report = std::move(result);
  return Status::kOk;
}

}  // namespace ssm::xray
