// ssmkit xray study --dir MESHES [--pixels N] [--levels N] [--modes N] [--coronal-axis A]
//                   [--sagittal-axis A] [--cases N] [--report R.json] [--table T.md]
// The validation protocol of shape from X-ray projections (Lamecker 2008, Sec. 7.4,
// Table 7.1) on a corresponded population: the protocol is in src/xray_study/projection_study.h;
// this command reads the meshes and writes the table.
#include <Eigen/Core>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "../common/output_paths.h"
#include "../common/output_set.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "json_text.h"
#include "mesh/mesh_io.h"
#include "xray_study/projection_study.h"

namespace ssmkit {
namespace {

using ssm::xray::kProjectionExperimentCount;
using ssm::xray::ProjectionExperiment;

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit xray study --dir DIR [--pixels N] [--levels N] [--modes N]\n"
      "                         [--coronal-axis A] [--sagittal-axis A] [--cases N]\n"
      "                         [--threads N] [--report R.json] [--table T.md]\n"
      "\n"
      "The validation protocol of shape from X-ray projections (thesis Sec. 7.4, Table 7.1)\n"
      "on the corresponded meshes in DIR (*.stl, *.ply, *.obj, *.off; same vertex count and\n"
      "triangles; at least 4), aligned (similarity Procrustes) and rotated to the principal\n"
      "axes of their mean (axis 0 the largest spread). For each shape: its silhouettes along\n"
      "--coronal-axis (default 2) and --sagittal-axis (default 0), N x N pixels (--pixels,\n"
      "64), are fitted (b, camera and pose known; --levels pyramid levels, default 2; at most\n"
      "--modes modes, default 8) by the model of all shapes (LI) and by the model of the\n"
      "others (LO), with the coronal view alone (CO) and both views (CO-SA); SO fits the\n"
      "others' model to the shape's surface. Errors: the symmetric surface distance to the\n"
      "true shape (area-weighted mean, median, max, mm), mean +- SD over the shapes.\n"
      "  --cases N   reconstruct only the first N shapes (name order; default all)\n"
      "  --report F  JSON: every shape and experiment\n"
      "  --table F   Markdown: the table\n");
}

std::string error_json(const ssm::xray::SurfaceError& e) {
  return "{\"mean_mm\": " + json_number(e.mean) + ", \"median_mm\": " + json_number(e.median) +
         ", \"max_mm\": " + json_number(e.max) + "}";
}

}  // namespace

int xray_study_command(int argc, char** argv) {
  const char* dir = nullptr;
  const char* report_path = nullptr;
  const char* table_path = nullptr;
  ssm::xray::ProjectionStudyOptions options;
  options.fit.levels = 2;
  uint32_t cases = 0;  // 0: all
  uint32_t coronal = 2, sagittal = 0;
  ssmtools::ArgumentParser parser;
  parser.value("--dir", &dir);
  parser.value("--report", &report_path);
  parser.value("--table", &table_path);
  parser.whole("--pixels", 8, 4096, &options.pixels);
  parser.whole("--levels", 1, 8, &options.fit.levels);
  parser.whole("--modes", 1, 1000, &options.fit.modes);
  parser.whole("--coronal-axis", 0, 2, &coronal);
  parser.whole("--sagittal-axis", 0, 2, &sagittal);
  parser.whole("--cases", 1, 100000, &cases);
  parser.whole("--threads", 1, 256, &options.threads);
  std::string parse_error;
  switch (parser.parse(argc, argv, &parse_error)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError:
      std::fprintf(stderr, "ssmkit xray study: %s\n", parse_error.c_str());
      return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (dir == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  if (coronal == sagittal) {
    std::fprintf(stderr, "ssmkit xray study: --coronal-axis and --sagittal-axis are both %u\n",
                 coronal);
    return kExitUsage;
  }
  options.coronal_axis = static_cast<int>(coronal);
  options.sagittal_axis = static_cast<int>(sagittal);
  {
    ssm_tools::PathUses paths;
    paths.input("--dir", dir);
    paths.output("--report", report_path);
    paths.output("--table", table_path);
    std::string collision;
    if (!paths.check(&collision)) {
      std::fprintf(stderr, "ssmkit xray study: %s\n", collision.c_str());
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
    std::fprintf(stderr, "ssmkit xray study: --dir %s: %s\n", dir, ec.message().c_str());
    return kExitDataError;
  }
  std::sort(files.begin(), files.end());
  if (files.size() < 4) {
    std::fprintf(stderr, "ssmkit xray study: --dir %s holds %zu meshes (needs at least 4)\n", dir,
                 files.size());
    return kExitDataError;
  }
  ssm::Diagnostics diag;
  std::vector<ssm::TriangleMesh> meshes(files.size());
  std::vector<Eigen::Matrix3Xd> shapes;
  std::vector<std::string> names;
  for (size_t s = 0; s < files.size(); ++s) {
    if (ssm::read_mesh(files[s].c_str(), &meshes[s], diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit xray study: %s\n", diag.message());
      return kExitDataError;
    }
    if (meshes[s].triangles != meshes[0].triangles) {
      std::fprintf(stderr, "ssmkit xray study: %s: not corresponded with %s (other triangles)\n",
                   files[s].c_str(), files[0].c_str());
      return kExitDataError;
    }
    shapes.push_back(
        Eigen::Map<const Eigen::Matrix3Xf>(meshes[s].positions.data(), 3,
                                           static_cast<Eigen::Index>(meshes[s].vertex_count()))
            .cast<double>());
    names.push_back(std::filesystem::path(files[s]).stem().string());
  }
  for (uint32_t s = 0; s < std::min<size_t>(cases, shapes.size()); ++s) options.cases.push_back(s);
  ssm::xray::ProjectionStudyResult study;
  if (ssm::xray::run_projection_study(shapes, meshes[0].triangles, options, &study, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray study: %s\n", diag.message());
    return kExitDataError;
  }
  std::printf(
      "population     %zu shapes, mean extents %.1f / %.1f / %.1f mm along axes 0 / 1 / 2; "
      "%u x %u pixels (%.2f mm at the detector), %u levels; modes fitted LI %u, LO %u\n",
      shapes.size(), study.extents[0], study.extents[1], study.extents[2], options.pixels,
      options.pixels, study.cameras[0].pixel_size[0], options.fit.levels, study.modes_leave_all_in,
      study.modes_leave_one_out);
  std::string json =
      "{\"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
      ", \"dir\": " + json_string(dir) + ", \"shapes\": " + std::to_string(shapes.size()) +
      ", \"pixels\": " + std::to_string(options.pixels) +
      ", \"levels\": " + std::to_string(options.fit.levels) +
      ", \"modes_leave_all_in\": " + std::to_string(study.modes_leave_all_in) +
      ", \"modes_leave_one_out\": " + std::to_string(study.modes_leave_one_out) + ", \"cases\": [";
  for (size_t c = 0; c < study.cases.size(); ++c) {
    const ssm::xray::ProjectionStudyCase& k = study.cases[c];
    json += std::string(c ? ", " : "") + "{\"shape\": " + json_string(names[k.shape].c_str());
    std::printf("  %-8s", names[k.shape].c_str());
    for (int e = 0; e < kProjectionExperimentCount; ++e) {
      const char* name =
          ssm::xray::projection_experiment_name(static_cast<ProjectionExperiment>(e));
      json += ", " + json_string(name) + ": " + error_json(k.error[e]);
      std::printf(" %s %.2f", name, k.error[e].mean);
    }
    std::printf(" mm (mean)\n");
    json += ", \"evaluations\": " + std::to_string(k.evaluations) + "}";
  }
  json += "], \"table\": {";
  std::string table = "<!-- written by: ssmkit xray study --dir " + std::string(dir) +
                      " --pixels " + std::to_string(options.pixels) + " --levels " +
                      std::to_string(options.fit.levels) + " --modes " +
                      std::to_string(options.fit.modes) +
                      " --table FILE -->\n\n"
                      "| test | mean [mm] | median [mm] | max [mm] |\n|---|---|---|---|\n";
  for (int e = 0; e < kProjectionExperimentCount; ++e) {
    const ssm::xray::ProjectionStudyRow& r = study.rows[e];
    const char* name = ssm::xray::projection_experiment_name(static_cast<ProjectionExperiment>(e));
    char row[300];
    std::snprintf(row, sizeof row, "| %s | %.2f +- %.2f | %.2f +- %.2f | %.2f +- %.2f |\n", name,
                  r.mean, r.mean_sd, r.median, r.median_sd, r.max, r.max_sd);
    table += row;
    std::printf("%-11s    mean %.2f +- %.2f, median %.2f +- %.2f, max %.2f +- %.2f mm\n", name,
                r.mean, r.mean_sd, r.median, r.median_sd, r.max, r.max_sd);
    json +=
        std::string(e ? ", " : "") + json_string(name) + ": {\"mean_mm\": " + json_number(r.mean) +
        ", \"mean_sd_mm\": " + json_number(r.mean_sd) +
        ", \"median_mm\": " + json_number(r.median) +
        ", \"median_sd_mm\": " + json_number(r.median_sd) + ", \"max_mm\": " + json_number(r.max) +
        ", \"max_sd_mm\": " + json_number(r.max_sd) + "}";
  }
  ssm_tools::OutputSet set;
  if (table_path != nullptr) set.add("--table", table_path, std::move(table));
  json += "}, \"outputs\": " + set.outputs_json() + "}\n";
  if (report_path != nullptr) set.report("--report", report_path, std::move(json));
  std::string error;
  if (!set.write(&error)) {
    std::fprintf(stderr, "ssmkit xray study: %s\n", error.c_str());
    return kExitDataError;
  }
  return kExitOk;
}

}  // namespace ssmkit
