#include "xray_study/pathology_case.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

#include "core/arena.h"
#include "core/result.h"
#include "cranio/head_indices.h"
#include "cranio/measurements.h"
#include "fit/measurement_fit.h"
#include "mesh/triangle_mesh.h"
#include "model/shape_model.h"
#include "query/query_device.h"
#include "xray/drr.h"
#include "xray_fit/projection_fit.h"
#include "xray_fit/silhouette_fit.h"
#include "xray_study/skull_volume.h"

namespace ssm::xray {

namespace {

using BaseMatrix = Eigen::Matrix<double, 3, 4>;
constexpr const char* kBaseLandmarks[4] = {"porion_left", "porion_right", "nasion", "occiput"};
constexpr double kMuWater = 0.02;  // 1/mm, the DRR's Hounsfield scale

bool model_base(const model::ModelView& view, std::span<const float> x, BaseMatrix* out) {
  for (int k = 0; k < 4; ++k) {
    const uint32_t index = view.find_landmark(kBaseLandmarks[k]);
    if (index == model::ModelView::kNotFound) return false;
    double p[3];
    view.landmark_position(index, x, p);
    out->col(k) = Eigen::Vector3d(p[0], p[1], p[2]);
  }
  return true;
}

bool instance_base(const cranio::Instance& instance, BaseMatrix* out) {
  int found = 0;
  for (int k = 0; k < 4; ++k) {
    for (const auto& l : instance.landmarks) {
      if (l.name == kBaseLandmarks[k]) {
        out->col(k) = Eigen::Vector3d(l.position.x, l.position.y, l.position.z);
        ++found;
        break;
      }
    }
  }
  return found == 4;
}

cranio::BaseLandmarks base_of(const BaseMatrix& p) {
  auto v = [&](int k) { return cranio::Vec3{p(0, k), p(1, k), p(2, k)}; };
  return {v(0), v(1), v(2), v(3)};
}

// The map of `from` onto `to` (least squares over the four landmarks): rigid, or a similarity
// (the model's shapes were aligned by similarity Procrustes: its size is in T).
model::Similarity landmark_map(const BaseMatrix& from, const BaseMatrix& to, bool scale) {
  const Eigen::Matrix4d m = Eigen::umeyama(from, to, scale);
  model::Similarity t;
  const Eigen::Matrix3d sr = m.topLeftCorner<3, 3>();
  t.scale = std::cbrt(sr.determinant());
  t.rotation = sr / t.scale;
  t.translation = m.topRightCorner<3, 1>();
  return t;
}

std::vector<float> transformed(std::span<const float> x, const model::Similarity& t) {
  std::vector<float> out(x.size());
  for (size_t i = 0; i + 2 < x.size(); i += 3) {
    const Eigen::Vector3d p = t.apply(Eigen::Vector3d(x[i], x[i + 1], x[i + 2]));
    for (int k = 0; k < 3; ++k) out[i + k] = static_cast<float>(p[k]);
  }
  return out;
}

// A view of the skull along `direction` through its bounding-box centre: source 600 mm before
// it, detector 400 mm behind it covering 1.5 x the largest extent; image rows run down `up`.
Status view_of(const cranio::Instance& skull, const cranio::Vec3& direction, const cranio::Vec3& up,
               uint32_t pixels, Camera* camera, Diagnostics& diag) {
  const auto& p = skull.mesh.positions;
  double low[3] = {1e30, 1e30, 1e30}, high[3] = {-1e30, -1e30, -1e30};
  for (size_t i = 0; i + 2 < p.size(); i += 3) {
    for (int k = 0; k < 3; ++k) {
      low[k] = std::min(low[k], double(p[i + k]));
      high[k] = std::max(high[k], double(p[i + k]));
    }
  }
  const double d[3] = {direction.x, direction.y, direction.z};
  const double u[3] = {up.x, up.y, up.z};
  double source[3], extent = 0;
  for (int k = 0; k < 3; ++k) {
    source[k] = 0.5 * (low[k] + high[k]) - 600 * d[k];
    extent = std::max(extent, high[k] - low[k]);
  }
  const double pixel = 1.5 * extent * 1000 / 600 / pixels;
  const double size[2] = {pixel, pixel};
  const double principal[2] = {0.5 * (pixels - 1), 0.5 * (pixels - 1)};
  return make_camera(source, d, 1000, u, size, pixels, pixels, principal, camera, diag);
}

PathologyCaseRow summarise(const std::vector<PathologyCase>& cases, bool fitted) {
  PathologyCaseRow out;
  const double n = static_cast<double>(cases.size());
  auto stats = [&](auto field, double* mean, double* sd) {
    double sum = 0;
    for (const PathologyCase& c : cases) sum += field(fitted ? c.fitted : c.mean_shape);
    *mean = sum / n;
    double squares = 0;
    for (const PathologyCase& c : cases) {
      const double x = field(fitted ? c.fitted : c.mean_shape) - *mean;
      squares += x * x;
    }
    *sd = cases.size() > 1 ? std::sqrt(squares / (n - 1)) : 0.0;
  };
  stats([](const SurfaceError& e) { return e.mean; }, &out.mean, &out.mean_sd);
  stats([](const SurfaceError& e) { return e.median; }, &out.median, &out.median_sd);
  stats([](const SurfaceError& e) { return e.max; }, &out.max, &out.max_sd);
  return out;
}

template <typename T>
bool parse_metadata(std::string_view text, T* out) {
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), *out);
  return error == std::errc() && end == text.data() + text.size();
}

}  // namespace

Status run_pathology_cases(const model::ModelView& view, const PathologyCaseOptions& options,
                           PathologyCaseStudy* out, Diagnostics& diag) {
  *out = PathologyCaseStudy{};
  if (options.per_pathology == 0 || options.pixels < 16 || options.pixels > 1024 ||
      options.levels == 0 || options.levels > kMaxFitLevels || options.modes == 0 ||
      options.modes > view.mode_count || !(options.spacing >= 0.5) || !(options.spacing <= 5) ||
      !(options.min_thickness_mm >= 0)) {
    return diag.fail(Status::kInvalidArgument,
                     "pathology cases: per_pathology %u (>= 1), pixels %u (16..1024), levels %u "
                     "(1..%u), modes %u (1..%u), spacing %g mm (0.5..5), min_thickness %g mm "
                     "(>= 0)",
                     options.per_pathology, options.pixels, options.levels, kMaxFitLevels,
                     options.modes, view.mode_count, options.spacing, options.min_thickness_mm);
  }
  cranio::PopulationOptions population;
  uint32_t trained = 0;
  const std::string_view seed_text = view.metadata_value("population_seed");
  const std::string_view count_text = view.metadata_value("population_count");
  if (!parse_metadata(seed_text, &population.seed) || !parse_metadata(count_text, &trained)) {
    return diag.fail(Status::kMalformed,
                     "pathology cases: the model has no valid population_seed / "
                     "population_count metadata (not built by build-default-model)");
  }
  const std::vector<float> mean(view.mean.begin(), view.mean.end());
  const std::span<const uint32_t> triangles = view.triangles;
  BaseMatrix mean_base;
  if (!model_base(view, mean, &mean_base)) {
    return diag.fail(Status::kMalformed,
                     "pathology cases: the model lacks the porion/nasion/occiput landmarks");
  }
  query::QueryDevice device;
  SSM_TRY(device.create(std::max(1u, options.threads), diag));
  std::vector<std::byte> workspace(fit::MeasurementFitter::workspace_bytes(view));
  Arena arena(workspace.data(), workspace.size());
  fit::MeasurementFitter fitter;
  SSM_TRY(fitter.init(view, arena, diag));
  fit::MeasurementOptions measurement_options;
  for (double& t : measurement_options.soft_tissue_mm) t = 0;  // bone-level values

  // The template from three bone measurements, rigidly aligned onto the healthy skull, and its
  // mean symmetric distance to it; NaN with `refusal` when the template is refused.
  const auto template_distance = [&](const double bone[3], const cranio::Instance& healthy,
                                     const BaseMatrix& healthy_base, std::string* refusal,
                                     double* asd) -> Status {
    std::vector<float> weights(view.mode_count);
    std::vector<float> vertices(3 * size_t{view.point_count});
    fit::MeasurementFitReport report;
    Diagnostics local;
    if (fitter.solve(bone, measurement_options, weights, &report, local) != Status::kOk ||
        fitter.vertices(vertices, local) != Status::kOk) {
      *refusal = local.message();
      *asd = std::numeric_limits<double>::quiet_NaN();
      return Status::kOk;
    }
    BaseMatrix base;
    model_base(view, vertices, &base);
    const std::vector<float> aligned =
        transformed(vertices, landmark_map(base, healthy_base, false));
    SurfaceError e;
    SSM_TRY(surface_error(device, aligned, triangles, healthy.mesh.positions,
                          healthy.mesh.triangles, &e, diag));
    *asd = e.mean;
    return Status::kOk;
  };

  std::vector<cranio::Pathology> pathologies = options.pathologies;
  if (pathologies.empty()) {
    for (int p = 1; p < cranio::kPathologyCount; ++p) {
      pathologies.push_back(static_cast<cranio::Pathology>(p));
    }
  }
  uint32_t next_healthy = trained;
  for (const cranio::Pathology pathology : pathologies) {
    for (uint32_t k = 0; k < options.per_pathology; ++k) {
      PathologyCase c;
      c.pathology = pathology;
      c.healthy_index = next_healthy++;
      c.variant = k;
      const char* name = cranio::pathology_name(pathology);
      cranio::InstanceParameters healthy_parameters, sick_parameters;
      cranio::Instance healthy, skull;
      if (cranio::sample_instance_parameters(population, c.healthy_index, &healthy_parameters,
                                             diag) != Status::kOk ||
          cranio::pathological_parameters(population, healthy_parameters, pathology, k,
                                          &sick_parameters, diag) != Status::kOk ||
          cranio::generate_instance(population, healthy_parameters, &healthy, diag) !=
              Status::kOk ||
          cranio::generate_instance(population, sick_parameters, &skull, diag) != Status::kOk) {
        return diag.add_context("pathology cases: %s %u: ", name, k);
      }
      BaseMatrix skull_base, healthy_base;
      if (!instance_base(skull, &skull_base) || !instance_base(healthy, &healthy_base)) {
        return diag.fail(Status::kInternal, "pathology cases: %s %u: a base landmark is missing",
                         name, k);
      }
      // The views: AP along the head frame's forward axis, lateral along its lateral axis.
      cranio::HeadFrame frame;
      SSM_TRY(cranio::head_frame(base_of(skull_base), &frame, diag));
      std::vector<SilhouetteView> targets(2);
      SSM_TRY(view_of(skull, frame.forward, frame.up, options.pixels, &targets[0].camera, diag));
      SSM_TRY(view_of(skull, frame.lateral, frame.up, options.pixels, &targets[1].camera, diag));
      // The thickness images: DRRs of the simulated CT over the bone's attenuation.
      SkullVolumeOptions volume_options;
      volume_options.spacing = options.spacing;
      volume_options.threads = std::max(1u, options.threads);
      SkullVolume volume;
      SSM_TRY(skull_volume(
          skull.mesh.positions.data(), static_cast<uint32_t>(skull.mesh.vertex_count()),
          skull.mesh.triangles.data(), static_cast<uint32_t>(skull.mesh.triangles.size() / 3),
          volume_options, &volume, diag));
      const double mu_bone = kMuWater * (1 + volume_options.bone_hu / 1000);
      DrrOptions drr;
      drr.values = VolumeValues::kHounsfield;
      drr.mu_water = kMuWater;
      for (SilhouetteView& t : targets) {
        const size_t n = size_t{t.camera.width} * t.camera.height;
        std::vector<float> thickness(n);
        DrrReport report;
        SSM_TRY(drr_line_integrals(volume.view, t.camera, drr, thickness.data(), n, nullptr,
                                   &report, diag));
        t.mask.resize(n);
        for (size_t i = 0; i < n; ++i) {
          t.mask[i] = thickness[i] / mu_bone > options.min_thickness_mm ? 1 : 0;
        }
        if (options.keep_images) {
          PathologyCaseView kept;
          kept.camera = t.camera;
          kept.thickness_mm.resize(n);
          for (size_t i = 0; i < n; ++i) {
            kept.thickness_mm[i] = static_cast<float>(thickness[i] / mu_bone);
          }
          kept.target = t.mask;
          c.views.push_back(std::move(kept));
        }
      }
      // The fit: b from the mean, T from the landmarks (a similarity), corrected rigidly.
      const model::Similarity t = landmark_map(mean_base, skull_base, true);
      SilhouetteFitOptions fit_options;
      fit_options.modes = options.modes;
      fit_options.levels = options.levels;
      fit_options.fit_pose = true;
      fit_options.threads = options.threads;
      SilhouetteFitReport report;
      if (fit_silhouettes(view, t, targets, {}, fit_options, &report, diag) != Status::kOk) {
        return diag.add_context("pathology cases: %s %u: fit: ", name, k);
      }
      if (options.keep_images) {
        // The estimate's and the start's silhouettes in the targets' cameras.
        std::vector<SilhouetteView> fitted_views = targets, start_views = targets;
        SSM_TRY(project_silhouettes(view, report.transform, report.weights, fitted_views, diag));
        SSM_TRY(project_silhouettes(view, t, {}, start_views, diag));
        for (size_t v = 0; v < c.views.size(); ++v) {
          c.views[v].fitted = std::move(fitted_views[v].mask);
          c.views[v].mean_at_t = std::move(start_views[v].mask);
        }
      }
      c.contour_rms_start = report.start_rms;
      c.contour_rms_end = report.end_rms;
      c.evaluations = report.evaluations;
      c.mahalanobis =
          model::mahalanobis_distance(view.variances.first(options.modes), report.weights);
      std::vector<float> fitted(3 * size_t{view.point_count});
      std::vector<float> at_mean(fitted.size());
      SSM_TRY(model::model_instance(view, report.weights, report.transform, fitted, diag));
      SSM_TRY(model::model_instance(view, {}, t, at_mean, diag));
      SSM_TRY(surface_error(device, fitted, triangles, skull.mesh.positions, skull.mesh.triangles,
                            &c.fitted, diag));
      SSM_TRY(surface_error(device, at_mean, triangles, skull.mesh.positions, skull.mesh.triangles,
                            &c.mean_shape, diag));
      // The measurements of the estimate (any frame: they are rigid invariants).
      BaseMatrix fitted_base;
      model_base(view, fitted, &fitted_base);
      cranio::Measurements measured;
      if (cranio::measure_head(MeshView{fitted, triangles}, base_of(fitted_base), &measured,
                               diag) != Status::kOk) {
        return diag.add_context("pathology cases: %s %u: measuring the estimate: ", name, k);
      }
      c.measured_mm[0] = measured.porion_width;
      c.measured_mm[1] = measured.nasion_occiput;
      c.measured_mm[2] = measured.vertex_height;
      c.truth_mm[0] = skull.measurements.porion_width;
      c.truth_mm[1] = skull.measurements.nasion_occiput;
      c.truth_mm[2] = skull.measurements.vertex_height;
      std::string refusal;
      SSM_TRY(template_distance(c.measured_mm, healthy, healthy_base, &c.refusal,
                                &c.template_xray_asd_mm));
      SSM_TRY(
          template_distance(c.truth_mm, healthy, healthy_base, &refusal, &c.template_truth_asd_mm));
      if (c.refusal.empty()) c.refusal = refusal;
      out->cases.push_back(c);
    }
  }
  out->mean_shape = summarise(out->cases, false);
  out->fitted = summarise(out->cases, true);
  double sum_xray = 0, sum_truth = 0;
  uint32_t accepted = 0;
  for (const PathologyCase& c : out->cases) {
    if (std::isfinite(c.template_xray_asd_mm) && std::isfinite(c.template_truth_asd_mm)) {
      sum_xray += c.template_xray_asd_mm;
      sum_truth += c.template_truth_asd_mm;
      ++accepted;
    }
  }
  out->template_xray_asd_mm = accepted > 0 ? sum_xray / accepted : NAN;
  out->template_truth_asd_mm = accepted > 0 ? sum_truth / accepted : NAN;
  return Status::kOk;
}

}  // namespace ssm::xray
