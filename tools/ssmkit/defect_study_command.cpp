// ssmkit defect-study --dir FACES [--report R.json] [--table T.md]
// The thesis's reconstruction protocol (Lamecker 2008, Sec. 6.3, Table 6.1) on a corresponded
// population: leave one shape out, remove a region of it (a stand-in for a defect), build the
// model of the others (similarity GPA + PCA, model/model_builder.h), fit it to the unaffected
// part only (Alg. 6.1 with an ROI, fit/surface_fit.h) and measure the fitted surface in the
// defect region against the true shape; the baseline is the others' mean shape, fitted with a
// prior so strong that only the similarity pose moves.
//
// Regions (on the generalized Procrustes mean of all shapes, so the same vertex ids in every
// shape; written for faces):
//   forward f = from the centroid of the surface's boundary loop to the centroid of its vertices
//     (a face bulges forward from its rim); nose tip = the vertex farthest along f;
//   lateral l = of the two principal axes across f, the one the mean is mirror-symmetric about;
//   vertical v = the other, pointing away from the end of the face nearer to the nose tip (the
//     nose lies below the face's middle); l is then re-taken as v x f;
//   nose  = vertices within 25 mm of the nose tip;
//   chin  = vertices within 25 mm of the lowest vertex (along v) of the central strip |l| < 15 mm;
//   cheek = vertices within 25 mm of the vertex nearest to the nose tip + 45 mm along l (one side).
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "../common/output_paths.h"
#include "../common/output_set.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "fit/fit_prior.h"
#include "fit/surface_fit.h"
#include "json_text.h"
#include "mesh/mesh_io.h"
#include "model/model_builder.h"
#include "model/model_file.h"
#include "model/procrustes.h"
#include "query/heap_scene.h"
#include "query/query_device.h"
#include "query/surface_distance.h"

namespace ssmkit {
namespace {

constexpr const char* kRegions[] = {"chin", "nose", "cheek"};
constexpr int kRegionCount = 3;
constexpr double kRegionRadiusMm = 25.0;
constexpr double kStripHalfWidthMm = 15.0;
constexpr double kCheekOffsetMm = 45.0;
constexpr double kBaselineNoiseMm = 1e4;  // prior weight 1e8 / m: the shape stays the mean

void usage(FILE* out) {
  std::fprintf(out,
      "usage: ssmkit defect-study --dir DIR [--left-out N] [--report R.json] [--table T.md]\n"
      "\n"
      "The reconstruction protocol of the thesis (Sec. 6.3, Table 6.1) on the corresponded\n"
      "meshes in DIR (*.stl, *.ply, *.obj, *.off; same vertex count and triangles; at least\n"
      "4): each shape left out in turn, its chin, nose or one cheek removed, the model of\n"
      "the others fitted to the rest (default prior, --mahalanobis constrain), and the\n"
      "fitted defect region compared with the true shape: mean, median, max, area beyond\n"
      "2/3/4 mm, beside the others' mean shape fitted by pose alone (the baseline).\n"
      "  --left-out N leave out only the first N shapes (name order; default all)\n"
      "  --report F   JSON: every shape and region\n"
      "  --table F    Markdown: one table per region\n");
}

struct Stats {
  ssm::query::DistanceSummary d;
  double mahalanobis = 0;
  std::string verdict;
};

// Fitted surface (defect region of it) -> the true surface.
bool region_distance(ssm::query::QueryDevice& device, const std::vector<float>& fitted,
                     const ssm::TriangleMesh& truth, const std::vector<uint8_t>& region,
                     ssm::query::DistanceSummary* out, ssm::Diagnostics& diag) {
  ssm::query::HeapScene a, b;
  const auto m = static_cast<uint32_t>(fitted.size() / 3);
  if (a.build(device, fitted.data(), m, truth.triangles, diag) != ssm::Status::kOk ||
      b.build(device, truth.positions.data(), static_cast<uint32_t>(truth.vertex_count()),
              truth.triangles, diag) != ssm::Status::kOk) {
    return false;
  }
  std::vector<std::byte> scratch(ssm::query::surface_distance_scratch_bytes(m, m));
  ssm::Arena arena(scratch.data(), scratch.size());
  ssm::query::SurfaceDistanceOptions options;
  options.roi_a = region.data();
  options.roi_b = region.data();
  ssm::query::SurfaceDistanceReport report;
  if (ssm::query::surface_distance(a.scene(), b.scene(), options, arena, &report, diag) !=
      ssm::Status::kOk) {
    return false;
  }
  *out = report.a_to_b;
  return true;
}

std::string stats_json(const Stats& s) {
  return "{\"mean_mm\": " + json_number(s.d.mean) + ", \"median_mm\": " + json_number(s.d.median) +
         ", \"max_mm\": " + json_number(s.d.max) + ", \"fraction_above_2mm\": " +
         json_number(s.d.fraction_above[0]) + ", \"fraction_above_3mm\": " +
         json_number(s.d.fraction_above[1]) + ", \"fraction_above_4mm\": " +
         json_number(s.d.fraction_above[2]) + ", \"mahalanobis\": " + json_number(s.mahalanobis) +
         ", \"verdict\": " + json_string(s.verdict.c_str()) + "}";
}

// The three region masks from the mean shape (see the file comment).
bool define_regions(const Eigen::Matrix3Xd& mean, const std::vector<uint32_t>& triangles,
                    std::vector<std::vector<uint8_t>>* regions, std::string* error) {
  const Eigen::Index m = mean.cols();
  ssm::TriangleMesh mesh;
  for (Eigen::Index i = 0; i < m; ++i) {
    for (int c = 0; c < 3; ++c) mesh.positions.push_back(static_cast<float>(mean(c, i)));
  }
  mesh.triangles = triangles;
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
    *error = "the shapes have no boundary (a face is an open surface)";
    return false;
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
  if (chin < 0) {
    *error = "no vertex in the central strip";
    return false;
  }
  const Eigen::Index anchors[kRegionCount] = {chin, tip, cheek};
  regions->assign(kRegionCount, std::vector<uint8_t>(static_cast<size_t>(m), 0));
  for (int r = 0; r < kRegionCount; ++r) {
    for (Eigen::Index i = 0; i < m; ++i) {
      (*regions)[r][i] = (mean.col(i) - mean.col(anchors[r])).norm() < kRegionRadiusMm ? 1 : 0;
    }
  }
  std::printf("regions        nose tip %.1f mm ahead of the centre; chin %.1f mm and cheek %.1f mm "
              "from the nose tip; mirror error %.2f mm about the lateral axis (%.2f about the "
              "vertical); face %.0f mm high\n", (mean.col(tip) - centre).dot(forward),
              (mean.col(chin) - mean.col(tip)).norm(), (mean.col(cheek) - mean.col(tip)).norm(),
              std::min(first_error, second_error), std::max(first_error, second_error),
              height.maxCoeff() - height.minCoeff());
  return true;
}

}  // namespace

int defect_study_command(int argc, char** argv) {
  const char* dir = nullptr;
  const char* report_path = nullptr;
  const char* table_path = nullptr;
  uint32_t left_out = 0;  // 0: all
  ssmtools::ArgumentParser parser;
  parser.value("--dir", &dir);
  parser.value("--report", &report_path);
  parser.whole("--left-out", 1, 100000, &left_out);
  parser.value("--table", &table_path);
  std::string parse_error;
  switch (parser.parse(argc, argv, &parse_error)) {
    case ssmtools::ArgumentParser::Outcome::kHelp:
      usage(stdout);
      return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError:
      std::fprintf(stderr, "ssmkit defect-study: %s\n", parse_error.c_str());
      return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk:
      break;
  }
  if (dir == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  {
    ssm_tools::PathUses paths;
    paths.input("--dir", dir);
    paths.output("--report", report_path);
    paths.output("--table", table_path);
    std::string collision;
    if (!paths.check(&collision)) {
      std::fprintf(stderr, "ssmkit defect-study: %s\n", collision.c_str());
      return kExitUsage;
    }
  }
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string ext = entry.path().extension().string();
    if (ext == ".stl" || ext == ".ply" || ext == ".obj" || ext == ".off") {
      files.push_back(entry.path().string());
    }
  }
  if (ec) {
    std::fprintf(stderr, "ssmkit defect-study: --dir %s: %s\n", dir, ec.message().c_str());
    return kExitDataError;
  }
  std::sort(files.begin(), files.end());
  if (files.size() < 4) {
    std::fprintf(stderr, "ssmkit defect-study: --dir %s holds %zu meshes (needs at least 4)\n",
                 dir, files.size());
    return kExitDataError;
  }
  ssm::Diagnostics diag;
  std::vector<ssm::TriangleMesh> meshes(files.size());
  std::vector<Eigen::Matrix3Xd> shapes;
  std::vector<std::string> names;
  for (size_t s = 0; s < files.size(); ++s) {
    if (ssm::read_mesh(files[s].c_str(), &meshes[s], diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit defect-study: %s\n", diag.message());
      return kExitDataError;
    }
    if (meshes[s].triangles != meshes[0].triangles) {
      std::fprintf(stderr, "ssmkit defect-study: %s: not corresponded with %s (other triangles)\n",
                   files[s].c_str(), files[0].c_str());
      return kExitDataError;
    }
    shapes.push_back(Eigen::Map<const Eigen::Matrix3Xf>(
                         meshes[s].positions.data(), 3,
                         static_cast<Eigen::Index>(meshes[s].vertex_count())).cast<double>());
    names.push_back(std::filesystem::path(files[s]).stem().string());
  }
  const std::vector<uint32_t>& triangles = meshes[0].triangles;
  // Regions on the mean of all shapes.
  std::vector<std::vector<uint8_t>> regions;
  {
    ssm::model::BuildOptions build;
    build.date = "1970-01-01T00:00:00Z";
    ssm::model::ModelContents all;
    if (ssm::model::build_model(shapes, triangles, build, &all, nullptr, diag) !=
        ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit defect-study: %s\n", diag.message());
      return kExitDataError;
    }
    const Eigen::Matrix3Xd mean =
        Eigen::Map<const Eigen::Matrix3Xf>(all.mean.data(), 3, all.point_count).cast<double>();
    std::string error;
    if (!define_regions(mean, triangles, &regions, &error)) {
      std::fprintf(stderr, "ssmkit defect-study: %s\n", error.c_str());
      return kExitDataError;
    }
  }
  ssm::query::QueryDevice device;
  if (device.create(1, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit defect-study: %s\n", diag.message());
    return kExitDataError;
  }
  const size_t n = left_out == 0 ? shapes.size() : std::min<size_t>(left_out, shapes.size());
  // results[r][s]: reconstruction and baseline.
  std::vector<std::vector<Stats>> fit(kRegionCount, std::vector<Stats>(n));
  std::vector<std::vector<Stats>> base(kRegionCount, std::vector<Stats>(n));
  for (size_t s = 0; s < n; ++s) {
    std::vector<Eigen::Matrix3Xd> others;
    for (size_t o = 0; o < shapes.size(); ++o) {
      if (o != s) others.push_back(shapes[o]);
    }
    ssm::model::BuildOptions build;
    build.date = "1970-01-01T00:00:00Z";
    ssm::model::ModelContents contents;
    std::vector<std::byte> bytes;
    ssm::model::ModelView view;
    if (ssm::model::build_model(others, triangles, build, &contents, nullptr, diag) !=
            ssm::Status::kOk ||
        ssm::model::serialize_model(contents, &bytes, diag) != ssm::Status::kOk ||
        ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit defect-study: model without %s: %s\n", names[s].c_str(),
                   diag.message());
      return kExitDataError;
    }
    for (int r = 0; r < kRegionCount; ++r) {
      const std::vector<uint8_t>& region = regions[r];
      // The shapes are corresponded but not aligned, and the fit starts from the model's frame:
      // shape s is first moved rigidly onto the model's mean by its unaffected vertices (the
      // correspondence a user would give as landmarks), and measured there, in mm.
      std::vector<double> unaffected(region.size());
      for (size_t v = 0; v < region.size(); ++v) unaffected[v] = region[v] ? 0.0 : 1.0;
      const Eigen::Matrix3Xd model_mean = Eigen::Map<const Eigen::Matrix3Xf>(
          view.mean.data(), 3, static_cast<Eigen::Index>(view.point_count)).cast<double>();
      ssm::model::AffineTransform pose;
      if (ssm::model::align_pair(shapes[s], model_mean, unaffected,
                                 ssm::model::TransformKind::kRigid, &pose, diag) !=
          ssm::Status::kOk) {
        std::fprintf(stderr, "ssmkit defect-study: %s: %s\n", names[s].c_str(), diag.message());
        return kExitDataError;
      }
      const Eigen::Matrix3Xd moved = pose.apply(shapes[s]);
      ssm::TriangleMesh truth;
      truth.triangles = triangles;
      for (Eigen::Index i = 0; i < moved.cols(); ++i) {
        for (int c = 0; c < 3; ++c) truth.positions.push_back(static_cast<float>(moved(c, i)));
      }
      // The target: shape s without the triangles touching the region.
      ssm::TriangleMesh target;
      target.positions = truth.positions;
      for (size_t t = 0; t < triangles.size() / 3; ++t) {
        const uint32_t* c = &triangles[3 * t];
        if (region[c[0]] || region[c[1]] || region[c[2]]) continue;
        target.triangles.insert(target.triangles.end(), c, c + 3);
      }
      for (int pass = 0; pass < 2; ++pass) {
        ssm::fit::SurfaceFitOptions options;
        options.roi.resize(region.size());
        for (size_t v = 0; v < region.size(); ++v) options.roi[v] = region[v] ? 0 : 1;
        options.mahalanobis_policy = ssm::fit::MahalanobisPolicy::kConstrain;
        if (pass == 1) options.noise_sd_mm = kBaselineNoiseMm;
        std::vector<float> weights, fitted;
        ssm::fit::SurfaceFitReport report;
        const ssm::Status status =
            ssm::fit::fit_surface(view, target.view(), options, &weights, &fitted, &report, diag);
        if (status != ssm::Status::kOk && status != ssm::Status::kNotConverged) {
          std::fprintf(stderr, "ssmkit defect-study: %s without its %s: %s\n", names[s].c_str(),
                       kRegions[r], diag.message());
          return kExitDataError;
        }
        Stats& out = pass == 0 ? fit[r][s] : base[r][s];
        out.mahalanobis = report.mahalanobis;
        out.verdict = status == ssm::Status::kNotConverged
                          ? "not converged"
                          : ssm::fit::fit_verdict_name(report.verdict);
        if (!region_distance(device, fitted, truth, region, &out.d, diag)) {
          std::fprintf(stderr, "ssmkit defect-study: %s\n", diag.message());
          return kExitDataError;
        }
      }
    }
  }
  // Output: per region a table, per shape a row; the last row the mean over shapes.
  std::string json = "{\"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
                     ", \"dir\": " + json_string(dir) + ", \"shapes\": " +
                     std::to_string(shapes.size()) + ", \"left_out\": " + std::to_string(n) +
                     ", \"regions\": {";
  std::string table =
      "<!-- written by: ssmkit defect-study --dir " + std::string(dir) + " --table FILE -->\n";
  for (int r = 0; r < kRegionCount; ++r) {
    std::printf("%s\n", kRegions[r]);
    table += std::string("\n### ") + kRegions[r] + "\n\n| left out | mean | median | max | "
             "> 2 mm | > 3 mm | > 4 mm | SD | verdict | mean-shape mean | mean-shape max |\n"
             "|---|---|---|---|---|---|---|---|---|---|---|\n";
    json += std::string(r ? ", " : "") + json_string(kRegions[r]) + ": [";
    double sum[6] = {0, 0, 0, 0, 0, 0}, base_mean = 0, base_max = 0;
    for (size_t s = 0; s < n; ++s) {
      const Stats& f = fit[r][s];
      const Stats& b = base[r][s];
      char row[400];
      std::snprintf(row, sizeof row,
                    "| %s | %.2f | %.2f | %.2f | %.1f %% | %.1f %% | %.1f %% | %.2f | %s | %.2f | "
                    "%.2f |\n", names[s].c_str(), f.d.mean, f.d.median, f.d.max,
                    100 * f.d.fraction_above[0], 100 * f.d.fraction_above[1],
                    100 * f.d.fraction_above[2], f.mahalanobis, f.verdict.c_str(), b.d.mean,
                    b.d.max);
      table += row;
      std::printf("  %-8s fit mean %.2f median %.2f max %.2f mm, beyond 2/3/4 mm %.1f/%.1f/%.1f %% "
                  "(%.2f SD, %s); mean shape %.2f mm\n", names[s].c_str(), f.d.mean, f.d.median,
                  f.d.max, 100 * f.d.fraction_above[0], 100 * f.d.fraction_above[1],
                  100 * f.d.fraction_above[2], f.mahalanobis, f.verdict.c_str(), b.d.mean);
      sum[0] += f.d.mean;
      sum[1] += f.d.median;
      sum[2] += f.d.max;
      for (int k = 0; k < 3; ++k) sum[3 + k] += f.d.fraction_above[k];
      base_mean += b.d.mean;
      base_max += b.d.max;
      json += std::string(s ? ", " : "") + "{\"left_out\": " + json_string(names[s].c_str()) +
              ", \"fit\": " + stats_json(f) + ", \"mean_shape\": " + stats_json(b) + "}";
    }
    const double k = static_cast<double>(n);
    char row[400];
    std::snprintf(row, sizeof row,
                  "| **mean** | **%.2f** | %.2f | %.2f | %.1f %% | %.1f %% | %.1f %% | | | "
                  "**%.2f** | %.2f |\n", sum[0] / k, sum[1] / k, sum[2] / k, 100 * sum[3] / k,
                  100 * sum[4] / k, 100 * sum[5] / k, base_mean / k, base_max / k);
    table += row;
    std::printf("  mean     fit %.2f mm, mean shape %.2f mm\n", sum[0] / k, base_mean / k);
    json += "]";
  }
  ssm_tools::OutputSet set;
  if (table_path != nullptr) set.add("--table", table_path, std::move(table));
  json += "}, \"outputs\": " + set.outputs_json() + "}\n";
  if (report_path != nullptr) set.report("--report", report_path, std::move(json));
  std::string error;
  if (!set.write(&error)) {
    std::fprintf(stderr, "ssmkit defect-study: %s\n", error.c_str());
    return kExitDataError;
  }
  return kExitOk;
}

}  // namespace ssmkit
