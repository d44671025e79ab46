#include "reconstruction/defect_study.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <utility>

#include "core/arena.h"
#include "core/result.h"
#include "fit/fit_prior.h"
#include "fit/surface_fit.h"
#include "mesh/triangle_mesh.h"
#include "model/model_builder.h"
#include "model/model_file.h"
#include "model/procrustes.h"
#include "query/heap_scene.h"
#include "query/query_device.h"
#include "query/surface_distance.h"

namespace ssm::reconstruction {
namespace {

// Fitted surface (defect region of it) -> the true surface.
Status region_distance(query::QueryDevice& device, const std::vector<float>& fitted,
                       const TriangleMesh& truth, const std::vector<uint8_t>& region,
                       query::DistanceSummary* out, Diagnostics& diag) {
  query::HeapScene a, b;
  const auto m = static_cast<uint32_t>(fitted.size() / 3);
  SSM_TRY(a.build(device, fitted.data(), m, truth.triangles, diag));
  SSM_TRY(b.build(device, truth.positions.data(), static_cast<uint32_t>(truth.vertex_count()),
                  truth.triangles, diag));
  std::vector<std::byte> scratch(query::surface_distance_scratch_bytes(m, m));
  Arena arena(scratch.data(), scratch.size());
  query::SurfaceDistanceOptions options;
  options.roi_a = region.data();
  options.roi_b = region.data();
  query::SurfaceDistanceReport report;
  SSM_TRY(query::surface_distance(a.scene(), b.scene(), options, arena, &report, diag));
  *out = report.a_to_b;
  return Status::kOk;
}

// The model of every shape but `skip` (none when skip >= shapes.size()), opened as a view of
// `bytes`.
Status build_view(const std::vector<Eigen::Matrix3Xd>& shapes, size_t skip,
                  const std::vector<uint32_t>& triangles, model::ModelContents* contents,
                  std::vector<std::byte>* bytes, model::ModelView* view, Diagnostics& diag) {
  std::vector<Eigen::Matrix3Xd> others;
  for (size_t o = 0; o < shapes.size(); ++o) {
    if (o != skip) others.push_back(shapes[o]);
  }
  model::BuildOptions build;
  build.date = "1970-01-01T00:00:00Z";
  SSM_TRY(model::build_model(others, triangles, build, contents, nullptr, diag));
  if (view == nullptr) return Status::kOk;
  SSM_TRY(model::serialize_model(*contents, bytes, diag));
  return model::open_model_view(*bytes, view, diag);
}

}  // namespace

Status find_face_regions(const Eigen::Matrix3Xd& mean, const std::vector<uint32_t>& triangles,
                         FaceRegions* regions, Diagnostics& diag) {
  const Eigen::Index m = mean.cols();
  // Boundary vertices: on an edge used by one triangle.
  std::vector<std::pair<uint32_t, uint32_t>> edges;
  for (size_t t = 0; t < triangles.size() / 3; ++t) {
    for (int k = 0; k < 3; ++k) {
      uint32_t a = triangles[3 * t + k], b = triangles[3 * t + (k + 1) % 3];
      edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(edges.begin(), edges.end());
  Eigen::Vector3d rim = Eigen::Vector3d::Zero();
  size_t rim_count = 0;
  for (size_t e = 0; e < edges.size();) {
    size_t f = e;
    while (f < edges.size() && edges[f] == edges[e]) ++f;
    if (f - e == 1) {
      rim += mean.col(edges[e].first) + mean.col(edges[e].second);
      rim_count += 2;
    }
    e = f;
  }
  if (rim_count == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "the shapes have no boundary (a face is an open surface)");
  }
  rim /= static_cast<double>(rim_count);
  const Eigen::Vector3d centre = mean.rowwise().mean();
  const Eigen::Vector3d forward = (centre - rim).normalized();
  Eigen::Index tip = 0;
  ((mean.colwise() - centre).transpose() * forward).maxCoeff(&tip);
  // Principal axes across forward.
  Eigen::Matrix3Xd across = mean.colwise() - centre;
  across -= forward * (forward.transpose() * across);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(across * across.transpose());
  // Of the two principal axes across forward, the lateral one is the axis of mirror symmetry:
  // the shape mirrored across the plane through its centre normal to it lies on itself.
  auto mirror_error = [&](const Eigen::Vector3d& axis) {
    double sum = 0;
    for (Eigen::Index i = 0; i < m; ++i) {
      const Eigen::Vector3d p = mean.col(i) - 2 * (mean.col(i) - centre).dot(axis) * axis;
      sum += std::sqrt((mean.colwise() - p).colwise().squaredNorm().minCoeff());
    }
    return sum / static_cast<double>(m);
  };
  const Eigen::Vector3d first = eigen.eigenvectors().col(2), second = eigen.eigenvectors().col(1);
  const double first_error = mirror_error(first), second_error = mirror_error(second);
  Eigen::Vector3d vertical = first_error < second_error ? second : first;
  const Eigen::VectorXd height = (mean.colwise() - centre).transpose() * vertical;
  Eigen::Index low = 0, high = 0;
  height.minCoeff(&low);
  height.maxCoeff(&high);
  if ((mean.col(low) - mean.col(tip)).norm() > (mean.col(high) - mean.col(tip)).norm()) {
    vertical = -vertical;  // the end nearer the nose tip is the bottom
  }
  const Eigen::Vector3d lateral = vertical.cross(forward);
  Eigen::Index chin = -1;
  double lowest = INFINITY;
  for (Eigen::Index i = 0; i < m; ++i) {
    const Eigen::Vector3d r = mean.col(i) - centre;
    if (std::fabs(r.dot(lateral)) < kStripHalfWidthMm && r.dot(vertical) < lowest) {
      lowest = r.dot(vertical);
      chin = i;
    }
  }
  const Eigen::Vector3d cheek_point = mean.col(tip) + kCheekOffsetMm * lateral;
  Eigen::Index cheek = 0;
  (mean.colwise() - cheek_point).colwise().squaredNorm().minCoeff(&cheek);
  if (chin < 0) return diag.fail(Status::kInvalidArgument, "no vertex in the central strip");
  const Eigen::Index anchors[kDefectRegionCount] = {chin, tip, cheek};
  regions->masks.assign(kDefectRegionCount, std::vector<uint8_t>(static_cast<size_t>(m), 0));
  for (int r = 0; r < kDefectRegionCount; ++r) {
    regions->anchors[r] = static_cast<uint32_t>(anchors[r]);
    for (Eigen::Index i = 0; i < m; ++i) {
      regions->masks[r][i] = (mean.col(i) - mean.col(anchors[r])).norm() < kRegionRadiusMm ? 1 : 0;
    }
  }
  regions->tip_ahead_mm = (mean.col(tip) - centre).dot(forward);
  regions->chin_to_tip_mm = (mean.col(chin) - mean.col(tip)).norm();
  regions->cheek_to_tip_mm = (mean.col(cheek) - mean.col(tip)).norm();
  regions->lateral_mirror_error_mm = std::min(first_error, second_error);
  regions->vertical_mirror_error_mm = std::max(first_error, second_error);
  regions->face_height_mm = height.maxCoeff() - height.minCoeff();
  return Status::kOk;
}

Status population_face_regions(const std::vector<Eigen::Matrix3Xd>& shapes,
                               const std::vector<uint32_t>& triangles, FaceRegions* regions,
                               Diagnostics& diag) {
  model::ModelContents all;
  SSM_TRY(build_view(shapes, shapes.size(), triangles, &all, nullptr, nullptr, diag));
  const Eigen::Matrix3Xd mean =
      Eigen::Map<const Eigen::Matrix3Xf>(all.mean.data(), 3, all.point_count).cast<double>();
  return find_face_regions(mean, triangles, regions, diag);
}

Status defect_study(const std::vector<Eigen::Matrix3Xd>& shapes,
                    const std::vector<uint32_t>& triangles, const std::vector<std::string>& names,
                    const FaceRegions& regions, const DefectStudyOptions& options,
                    DefectStudyResult* result, Diagnostics& diag) {
  if (shapes.size() < 4 || names.size() != shapes.size()) {
    return diag.fail(Status::kInvalidArgument,
                     "defect study: %zu shapes and %zu names (needs at least 4 shapes, one name "
                     "each)",
                     shapes.size(), names.size());
  }
  for (size_t s = 1; s < shapes.size(); ++s) {
    if (shapes[s].cols() != shapes[0].cols()) {
      return diag.fail(Status::kInvalidArgument,
                       "defect study: %s has %td vertices, %s has %td (not corresponded)",
                       names[s].c_str(), shapes[s].cols(), names[0].c_str(), shapes[0].cols());
    }
  }
  if (regions.masks.size() != kDefectRegionCount) {
    return diag.fail(Status::kInvalidArgument, "defect study: %zu region masks (needs %d)",
                     regions.masks.size(), kDefectRegionCount);
  }
  for (const std::vector<uint8_t>& mask : regions.masks) {
    if (mask.size() != static_cast<size_t>(shapes[0].cols())) {
      return diag.fail(Status::kInvalidArgument,
                       "defect study: a region mask has %zu entries, the shapes %td vertices",
                       mask.size(), shapes[0].cols());
    }
  }
  DefectStudyResult out;
  query::QueryDevice device;
  SSM_TRY(device.create(1, diag));
  const size_t n =
      options.left_out == 0 ? shapes.size() : std::min<size_t>(options.left_out, shapes.size());
  out.fit.assign(kDefectRegionCount, std::vector<RegionReconstruction>(n));
  out.baseline.assign(kDefectRegionCount, std::vector<RegionReconstruction>(n));
  for (size_t s = 0; s < n; ++s) {
    model::ModelContents contents;
    std::vector<std::byte> bytes;
    model::ModelView view;
    if (build_view(shapes, s, triangles, &contents, &bytes, &view, diag) != Status::kOk) {
      return diag.add_context("model without %s: ", names[s].c_str());
    }
    for (int r = 0; r < kDefectRegionCount; ++r) {
      const std::vector<uint8_t>& region = regions.masks[r];
      // The shapes are corresponded but not aligned, and the fit starts from the model's frame:
      // shape s is first moved rigidly onto the model's mean by its unaffected vertices (the
      // correspondence a user would give as landmarks), and measured there, in mm.
      std::vector<double> unaffected(region.size());
      for (size_t v = 0; v < region.size(); ++v) unaffected[v] = region[v] ? 0.0 : 1.0;
      const Eigen::Matrix3Xd model_mean =
          Eigen::Map<const Eigen::Matrix3Xf>(view.mean.data(), 3,
                                             static_cast<Eigen::Index>(view.point_count))
              .cast<double>();
      model::AffineTransform pose;
      if (model::align_pair(shapes[s], model_mean, unaffected, model::TransformKind::kRigid, &pose,
                            diag) != Status::kOk) {
        return diag.add_context("%s: ", names[s].c_str());
      }
      const Eigen::Matrix3Xd moved = pose.apply(shapes[s]);
      TriangleMesh truth;
      truth.triangles = triangles;
      for (Eigen::Index i = 0; i < moved.cols(); ++i) {
        for (int c = 0; c < 3; ++c) truth.positions.push_back(static_cast<float>(moved(c, i)));
      }
      // The target: shape s without the triangles touching the region.
      TriangleMesh target;
      target.positions = truth.positions;
      for (size_t t = 0; t < triangles.size() / 3; ++t) {
        const uint32_t* c = &triangles[3 * t];
        if (region[c[0]] || region[c[1]] || region[c[2]]) continue;
        target.triangles.insert(target.triangles.end(), c, c + 3);
      }
      for (int pass = 0; pass < 2; ++pass) {
        fit::SurfaceFitOptions fit_options;
        fit_options.roi.resize(region.size());
        for (size_t v = 0; v < region.size(); ++v) fit_options.roi[v] = region[v] ? 0 : 1;
        fit_options.mahalanobis_policy = fit::MahalanobisPolicy::kConstrain;
        if (pass == 1) fit_options.noise_sd_mm = kBaselineNoiseMm;
        std::vector<float> weights, fitted;
        fit::SurfaceFitReport report;
        const Status status =
            fit::fit_surface(view, target.view(), fit_options, &weights, &fitted, &report, diag);
        if (status != Status::kOk && status != Status::kNotConverged) {
          return diag.add_context("%s without its %s: ", names[s].c_str(), kDefectRegionNames[r]);
        }
        RegionReconstruction& into = pass == 0 ? out.fit[r][s] : out.baseline[r][s];
        into.mahalanobis = report.mahalanobis;
        into.verdict = status == Status::kNotConverged ? "not converged"
                                                       : fit::fit_verdict_name(report.verdict);
        SSM_TRY(region_distance(device, fitted, truth, region, &into.distance, diag));
      }
    }
  }
  *result = std::move(out);
  return Status::kOk;
}

}  // namespace ssm::reconstruction
