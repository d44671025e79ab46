// ssmkit defect-study --dir FACES [--report R.json] [--table T.md]
// The thesis's reconstruction protocol (Lamecker 2008, Sec. 6.3, Table 6.1) on a corresponded
// population, leave one out: the protocol and the regions are in
// src/reconstruction/defect_study.h; this command reads the meshes and writes the tables.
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
#include "reconstruction/defect_study.h"

namespace ssmkit {
namespace {

using ssm::reconstruction::kDefectRegionCount;
using ssm::reconstruction::kDefectRegionNames;
using Stats = ssm::reconstruction::RegionReconstruction;

void usage(FILE* out) {
  std::fprintf(
      out,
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

std::string stats_json(const Stats& s) {
  const ssm::query::DistanceSummary& d = s.distance;
  return "{\"mean_mm\": " + json_number(d.mean) + ", \"median_mm\": " + json_number(d.median) +
         ", \"max_mm\": " + json_number(d.max) +
         ", \"fraction_above_2mm\": " + json_number(d.fraction_above[0]) +
         ", \"fraction_above_3mm\": " + json_number(d.fraction_above[1]) +
         ", \"fraction_above_4mm\": " + json_number(d.fraction_above[2]) +
         ", \"mahalanobis\": " + json_number(s.mahalanobis) +
         ", \"verdict\": " + json_string(s.verdict.c_str()) + "}";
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
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError:
      std::fprintf(stderr, "ssmkit defect-study: %s\n", parse_error.c_str());
      return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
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
    std::fprintf(stderr, "ssmkit defect-study: --dir %s holds %zu meshes (needs at least 4)\n", dir,
                 files.size());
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
    shapes.push_back(
        Eigen::Map<const Eigen::Matrix3Xf>(meshes[s].positions.data(), 3,
                                           static_cast<Eigen::Index>(meshes[s].vertex_count()))
            .cast<double>());
    names.push_back(std::filesystem::path(files[s]).stem().string());
  }
  const std::vector<uint32_t>& triangles = meshes[0].triangles;
  ssm::reconstruction::FaceRegions regions;
  if (ssm::reconstruction::population_face_regions(shapes, triangles, &regions, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit defect-study: %s\n", diag.message());
    return kExitDataError;
  }
  std::printf(
      "regions        nose tip %.1f mm ahead of the centre; chin %.1f mm and cheek %.1f mm "
      "from the nose tip; mirror error %.2f mm about the lateral axis (%.2f about the "
      "vertical); face %.0f mm high\n",
      regions.tip_ahead_mm, regions.chin_to_tip_mm, regions.cheek_to_tip_mm,
      regions.lateral_mirror_error_mm, regions.vertical_mirror_error_mm, regions.face_height_mm);
  ssm::reconstruction::DefectStudyOptions options;
  options.left_out = left_out;
  ssm::reconstruction::DefectStudyResult study;
  if (ssm::reconstruction::defect_study(shapes, triangles, names, regions, options, &study, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit defect-study: %s\n", diag.message());
    return kExitDataError;
  }
  const size_t n = study.fit[0].size();
  const auto& fit = study.fit;
  const auto& base = study.baseline;
  // Output: per region a table, per shape a row; the last row the mean over shapes.
  std::string json = "{\"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
                     ", \"dir\": " + json_string(dir) +
                     ", \"shapes\": " + std::to_string(shapes.size()) +
                     ", \"left_out\": " + std::to_string(n) + ", \"regions\": {";
  std::string table =
      "<!-- written by: ssmkit defect-study --dir " + std::string(dir) + " --table FILE -->\n";
  for (int r = 0; r < kDefectRegionCount; ++r) {
    std::printf("%s\n", kDefectRegionNames[r]);
    table += std::string("\n### ") + kDefectRegionNames[r] +
             "\n\n| left out | mean | median | max | "
             "> 2 mm | > 3 mm | > 4 mm | SD | verdict | mean-shape mean | mean-shape max |\n"
             "|---|---|---|---|---|---|---|---|---|---|---|\n";
    json += std::string(r ? ", " : "") + json_string(kDefectRegionNames[r]) + ": [";
    double sum[6] = {0, 0, 0, 0, 0, 0}, base_mean = 0, base_max = 0;
    for (size_t s = 0; s < n; ++s) {
      const Stats& f = fit[r][s];
      const Stats& b = base[r][s];
      const ssm::query::DistanceSummary& fd = f.distance;
      const ssm::query::DistanceSummary& bd = b.distance;
      char row[400];
      std::snprintf(row, sizeof row,
                    "| %s | %.2f | %.2f | %.2f | %.1f %% | %.1f %% | %.1f %% | %.2f | %s | %.2f | "
                    "%.2f |\n",
                    names[s].c_str(), fd.mean, fd.median, fd.max, 100 * fd.fraction_above[0],
                    100 * fd.fraction_above[1], 100 * fd.fraction_above[2], f.mahalanobis,
                    f.verdict.c_str(), bd.mean, bd.max);
      table += row;
      std::printf(
          "  %-8s fit mean %.2f median %.2f max %.2f mm, beyond 2/3/4 mm %.1f/%.1f/%.1f %% "
          "(%.2f SD, %s); mean shape %.2f mm\n",
          names[s].c_str(), fd.mean, fd.median, fd.max, 100 * fd.fraction_above[0],
          100 * fd.fraction_above[1], 100 * fd.fraction_above[2], f.mahalanobis, f.verdict.c_str(),
          bd.mean);
      sum[0] += fd.mean;
      sum[1] += fd.median;
      sum[2] += fd.max;
      for (int k = 0; k < 3; ++k) sum[3 + k] += fd.fraction_above[k];
      base_mean += bd.mean;
      base_max += bd.max;
      json += std::string(s ? ", " : "") + "{\"left_out\": " + json_string(names[s].c_str()) +
              ", \"fit\": " + stats_json(f) + ", \"mean_shape\": " + stats_json(b) + "}";
    }
    const double k = static_cast<double>(n);
    char row[400];
    std::snprintf(row, sizeof row,
                  "| **mean** | **%.2f** | %.2f | %.2f | %.1f %% | %.1f %% | %.1f %% | | | "
                  "**%.2f** | %.2f |\n",
                  sum[0] / k, sum[1] / k, sum[2] / k, 100 * sum[3] / k, 100 * sum[4] / k,
                  100 * sum[5] / k, base_mean / k, base_max / k);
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
