#include "xray_study/projection_study.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <utility>

#include "core/arena.h"
#include "core/result.h"
#include "fit/surface_fit.h"
#include "mesh/triangle_mesh.h"
#include "model/model_builder.h"
#include "model/model_file.h"
#include "model/procrustes.h"
#include "model/shape_model.h"
#include "query/heap_scene.h"
#include "query/query_device.h"
#include "query/surface_distance.h"
#include "xray/thickness_image.h"

namespace ssm::xray {

const char* projection_experiment_name(ProjectionExperiment e) {
  switch (e) {
    case ProjectionExperiment::kLeaveAllInCoronal: return "LI (CO)";
    case ProjectionExperiment::kLeaveAllInTwoViews: return "LI (CO-SA)";
    case ProjectionExperiment::kLeaveOneOutCoronal: return "LO (CO)";
    case ProjectionExperiment::kLeaveOneOutTwoViews: return "LO (CO-SA)";
    case ProjectionExperiment::kSurfaceOptimisation: return "SO";
  }
  return "?";
}

namespace {

std::vector<float> as_floats(const Eigen::Matrix3Xd& points) {
  std::vector<float> out(3 * static_cast<size_t>(points.cols()));
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    for (int c = 0; c < 3; ++c)
      out[3 * static_cast<size_t>(i) + c] = static_cast<float>(points(c, i));
  }
  return out;
}

// The model of every shape but `skip` (none when skip >= shapes.size()), already aligned, opened
// as a view of `bytes`.
Status build_view(const std::vector<Eigen::Matrix3Xd>& shapes, size_t skip,
                  std::span<const uint32_t> triangles, std::vector<std::byte>* bytes,
                  model::ModelView* view, Diagnostics& diag) {
  std::vector<Eigen::Matrix3Xd> others;
  for (size_t o = 0; o < shapes.size(); ++o) {
    if (o != skip) others.push_back(shapes[o]);
  }
  model::BuildOptions build;
  build.align = false;  // one frame for truth, cameras and every model (T known)
  build.date = "1970-01-01T00:00:00Z";
  model::ModelContents contents;
  SSM_TRY(model::build_model(others, triangles, build, &contents, nullptr, diag));
  SSM_TRY(model::serialize_model(contents, bytes, diag));
  return model::open_model_view(*bytes, view, diag);
}

// Per vertex one third of the area of its triangles: the surface distance's sample weights.
std::vector<double> vertex_areas(std::span<const float> p, std::span<const uint32_t> triangles) {
  std::vector<double> area(p.size() / 3, 0.0);
  for (size_t t = 0; t + 2 < triangles.size(); t += 3) {
    const float* a = &p[3 * size_t{triangles[t]}];
    const float* b = &p[3 * size_t{triangles[t + 1]}];
    const float* c = &p[3 * size_t{triangles[t + 2]}];
    const Eigen::Vector3d u(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
    const Eigen::Vector3d v(c[0] - a[0], c[1] - a[1], c[2] - a[2]);
    const double third = u.cross(v).norm() / 6.0;
    for (int k = 0; k < 3; ++k) area[triangles[t + k]] += third;
  }
  return area;
}

}  // namespace

Status surface_error(query::QueryDevice& device, std::span<const float> fitted,
                     std::span<const uint32_t> fitted_triangles, std::span<const float> truth,
                     std::span<const uint32_t> truth_triangles, SurfaceError* out,
                     Diagnostics& diag) {
  const auto ma = static_cast<uint32_t>(fitted.size() / 3);
  const auto mb = static_cast<uint32_t>(truth.size() / 3);
  query::HeapScene a, b;
  SSM_TRY(a.build(device, fitted.data(), ma, fitted_triangles, diag));
  SSM_TRY(b.build(device, truth.data(), mb, truth_triangles, diag));
  std::vector<std::byte> scratch(query::surface_distance_scratch_bytes(ma, mb));
  Arena arena(scratch.data(), scratch.size());
  std::vector<float> to_truth(ma), to_fitted(mb);
  query::SurfaceDistanceOptions options;
  options.per_vertex_a = to_truth.data();
  options.per_vertex_b = to_fitted.data();
  query::SurfaceDistanceReport report;
  SSM_TRY(query::surface_distance(a.scene(), b.scene(), options, arena, &report, diag));
  // The median over both sides' samples, weighted as the mean is.
  const std::vector<double> wa = vertex_areas(fitted, fitted_triangles),
                            wb = vertex_areas(truth, truth_triangles);
  std::vector<std::pair<double, double>> samples;
  samples.reserve(size_t{ma} + mb);
  double total = 0;
  for (uint32_t v = 0; v < ma; ++v) {
    if (wa[v] > 0 && std::isfinite(to_truth[v])) samples.emplace_back(to_truth[v], wa[v]);
  }
  for (uint32_t v = 0; v < mb; ++v) {
    if (wb[v] > 0 && std::isfinite(to_fitted[v])) samples.emplace_back(to_fitted[v], wb[v]);
  }
  std::sort(samples.begin(), samples.end());
  for (const auto& s : samples) total += s.second;
  double cumulative = 0;
  out->median = 0;
  for (const auto& s : samples) {
    cumulative += s.second;
    if (cumulative >= 0.5 * total) {
      out->median = s.first;
      break;
    }
  }
  out->mean = report.average_symmetric;
  out->max = report.max_symmetric;
  return Status::kOk;
}

namespace {

// A view along principal axis `axis` of the frame, through the mean's bounding-box centre.
Status view_along(const Eigen::Matrix3Xd& mean, int axis, uint32_t pixels, Camera* camera,
                  double* extent, Diagnostics& diag) {
  const Eigen::Vector3d low = mean.rowwise().minCoeff(), high = mean.rowwise().maxCoeff();
  const Eigen::Vector3d centre = 0.5 * (low + high);
  *extent = (high - low).maxCoeff();
  double direction[3] = {0, 0, 0}, up[3] = {0, 0, 0}, source[3];
  direction[axis] = 1;
  up[axis == 0 ? 1 : 0] = 1;  // image rows along the largest other axis
  for (int k = 0; k < 3; ++k) source[k] = centre[k] - 600 * direction[k];
  const double pixel = 1.5 * *extent * 1000 / 600 / pixels;
  const double size[2] = {pixel, pixel};
  const double principal[2] = {0.5 * (pixels - 1), 0.5 * (pixels - 1)};
  return make_camera(source, direction, 1000, up, size, pixels, pixels, principal, camera, diag);
}

ProjectionStudyRow summarise(const std::vector<ProjectionStudyCase>& cases, int row) {
  ProjectionStudyRow out;
  const double n = static_cast<double>(cases.size());
  auto stats = [&](auto field, double* mean, double* sd) {
    double sum = 0;
    for (const ProjectionStudyCase& c : cases) sum += field(c.error[row]);
    *mean = sum / n;
    double squares = 0;
    for (const ProjectionStudyCase& c : cases) {
      squares += (field(c.error[row]) - *mean) * (field(c.error[row]) - *mean);
    }
    *sd = cases.size() > 1 ? std::sqrt(squares / (n - 1)) : 0.0;
  };
  stats([](const SurfaceError& e) { return e.mean; }, &out.mean, &out.mean_sd);
  stats([](const SurfaceError& e) { return e.median; }, &out.median, &out.median_sd);
  stats([](const SurfaceError& e) { return e.max; }, &out.max, &out.max_sd);
  return out;
}

}  // namespace

Status run_projection_study(std::span<const Eigen::Matrix3Xd> shapes,
                            std::span<const uint32_t> triangles,
                            const ProjectionStudyOptions& options, ProjectionStudyResult* result,
                            Diagnostics& diag) {
  if (result == nullptr) {
    return diag.fail(Status::kNullArgument, "projection study: result is NULL");
  }
  if (shapes.size() < 4) {
    return diag.fail(Status::kInvalidArgument,
                     "projection study: %zu shapes, at least 4 are needed (a leave-one-out model "
                     "of at least 2 modes)",
                     shapes.size());
  }
  const Eigen::Index m = shapes[0].cols();
  for (size_t s = 0; s < shapes.size(); ++s) {
    if (shapes[s].cols() != m || m < 3) {
      return diag.fail(Status::kInvalidArgument,
                       "projection study: shape %zu has %lld points, shape 0 has %lld", s,
                       static_cast<long long>(shapes[s].cols()), static_cast<long long>(m));
    }
  }
  if (triangles.empty() || triangles.size() % 3 != 0) {
    return diag.fail(Status::kInvalidArgument,
                     "projection study: %zu triangle indices (a silhouette needs triangles)",
                     triangles.size());
  }
  for (const uint32_t t : triangles) {
    if (t >= static_cast<uint64_t>(m)) {
      return diag.fail(Status::kInvalidArgument,
                       "projection study: triangle index %u, the shapes have %lld points", t,
                       static_cast<long long>(m));
    }
  }
  const int axes[2] = {options.coronal_axis, options.sagittal_axis};
  if (axes[0] < 0 || axes[0] > 2 || axes[1] < 0 || axes[1] > 2 || axes[0] == axes[1]) {
    return diag.fail(Status::kInvalidArgument,
                     "projection study: coronal axis %d and sagittal axis %d must be two "
                     "different axes of 0, 1, 2",
                     axes[0], axes[1]);
  }
  if (options.pixels < 8) {
    return diag.fail(Status::kInvalidArgument, "projection study: %u pixels, at least 8",
                     options.pixels);
  }
  std::vector<uint32_t> cases = options.cases;
  if (cases.empty()) {
    for (uint32_t s = 0; s < shapes.size(); ++s) cases.push_back(s);
  }
  for (const uint32_t s : cases) {
    if (s >= shapes.size()) {
      return diag.fail(Status::kInvalidArgument, "projection study: case %u, there are %zu shapes",
                       s, shapes.size());
    }
  }

  // The frame: aligned shapes, the mean's principal axes as coordinate axes.
  model::ProcrustesResult gpa;
  const Status aligned = model::generalized_procrustes(shapes, {}, &gpa, diag);
  if (aligned != Status::kOk && aligned != Status::kNotConverged) {
    return diag.add_context("projection study: alignment: ");
  }
  const Eigen::Vector3d centroid = gpa.mean.rowwise().mean();
  const Eigen::Matrix3Xd centred = gpa.mean.colwise() - centroid;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(centred * centred.transpose());
  Eigen::Matrix3d rotation;  // rows: the axes, largest spread first
  for (int k = 0; k < 3; ++k) rotation.row(k) = eigen.eigenvectors().col(2 - k).transpose();
  if (rotation.determinant() < 0) rotation.row(2) *= -1;
  std::vector<Eigen::Matrix3Xd> frame(shapes.size());
  for (size_t s = 0; s < shapes.size(); ++s) {
    frame[s] = rotation * (gpa.aligned[s].colwise() - centroid);
  }
  const Eigen::Matrix3Xd mean = rotation * centred;

  ProjectionStudyResult out;
  for (int k = 0; k < 3; ++k) out.extents[k] = mean.row(k).maxCoeff() - mean.row(k).minCoeff();
  for (int v = 0; v < 2; ++v) {
    SSM_TRY(view_along(mean, axes[v], options.pixels, &out.cameras[v], &out.mean_extent, diag));
  }
  query::QueryDevice device;
  SSM_TRY(device.create(std::max(1u, options.threads), diag));

  std::vector<std::byte> all_bytes;
  model::ModelView all;
  if (build_view(frame, shapes.size(), triangles, &all_bytes, &all, diag) != Status::kOk) {
    return diag.add_context("projection study: the model of all shapes: ");
  }
  out.modes_leave_all_in = std::min(options.fit.modes, all.mode_count);
  for (const uint32_t s : cases) {
    ProjectionStudyCase c;
    c.shape = s;
    const std::vector<float> truth = as_floats(frame[s]);
    std::vector<SilhouetteView> targets(2);
    for (int v = 0; v < 2; ++v) {
      targets[v].camera = out.cameras[v];
      targets[v].mask.resize(size_t{options.pixels} * options.pixels);
      SSM_TRY(rasterize_silhouette(out.cameras[v], truth.data(), static_cast<uint32_t>(m),
                                   triangles.data(), static_cast<uint32_t>(triangles.size() / 3),
                                   targets[v].mask.data(), targets[v].mask.size(), nullptr, nullptr,
                                   diag));
    }
    std::vector<std::byte> others_bytes;
    model::ModelView others;
    if (build_view(frame, s, triangles, &others_bytes, &others, diag) != Status::kOk) {
      return diag.add_context("projection study: the model without shape %u: ", s);
    }
    out.modes_leave_one_out = std::min(options.fit.modes, others.mode_count);
    std::vector<float> points(3 * static_cast<size_t>(m));
    for (int e = 0; e < 4; ++e) {
      const model::ModelView& view = e < 2 ? all : others;
      SilhouetteFitOptions fit = options.fit;
      fit.modes = std::min(options.fit.modes, view.mode_count);
      const std::span<const SilhouetteView> used(targets.data(), e % 2 == 0 ? 1 : 2);
      SilhouetteFitReport report;
      if (fit_silhouettes(view, {}, used, {}, fit, &report, diag) != Status::kOk) {
        return diag.add_context("projection study: shape %u, %s: ", s,
                                projection_experiment_name(static_cast<ProjectionExperiment>(e)));
      }
      SSM_TRY(model::model_instance(view, report.weights, {}, points, diag));
      SSM_TRY(surface_error(device, points, triangles, truth, triangles, &c.error[e], diag));
      c.contour_rms[e] = report.end_rms;
      c.evaluations += report.evaluations;
    }
    // SO: the leave-one-out model fitted to the true surface itself.
    fit::SurfaceFitOptions surface;
    surface.mahalanobis_policy = fit::MahalanobisPolicy::kConstrain;
    surface.threads = std::max(1u, options.threads);
    std::vector<float> weights, fitted;
    fit::SurfaceFitReport surface_report;
    const MeshView target{truth, triangles};
    const Status so =
        fit::fit_surface(others, target, surface, &weights, &fitted, &surface_report, diag);
    if (so != Status::kOk && so != Status::kNotConverged) {
      return diag.add_context("projection study: shape %u, SO: ", s);
    }
    SSM_TRY(surface_error(device, fitted, triangles, truth, triangles,
                          &c.error[static_cast<int>(ProjectionExperiment::kSurfaceOptimisation)],
                          diag));
    out.cases.push_back(c);
  }
  for (int r = 0; r < kProjectionExperimentCount; ++r) out.rows[r] = summarise(out.cases, r);
  *result = std::move(out);
  return Status::kOk;
}

}  // namespace ssm::xray
