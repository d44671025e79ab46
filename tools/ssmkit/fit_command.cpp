// ssmkit fit --target SCAN --out FITTED.stl [--model FILE] [--roi REGIONS] [--report R.json]
// Scan -> template (thesis Alg. 6.1): the model instance closest to a surface (a head scan or a
// pathological skull) in the squared symmetric surface distance of eq. 6.2, optionally only
// over named model regions (the unaffected ones), with the Table 6.1 statistics. The target may
// be in any pose, in mm, cm or m, and have more anatomy than the model (fit/surface_fitter.h).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "../common/output_paths.h"
#include "../common/output_set.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "core/file_io.h"
#include "fit/surface_fit.h"
#include "json_text.h"
#include "mesh/mesh_io.h"
#include "model/model_file.h"
#include "population/population_files.h"
#include "template_outputs.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit fit --target SCAN --out FITTED.stl [--model FILE] [--roi R1,R2,...]\n"
      "                  [--noise MM] [--max-mahalanobis SD] [--mahalanobis refuse|constrain]\n"
      "                  [--skin] [--units auto|mm|cm|m] [--no-align] [--no-robust]\n"
      "                  [--landmarks L.json] [--threads N] [--report R.json]\n"
      "\n"
      "Fits the model to a surface (a 3D scan, or a pathological skull surface): pose and\n"
      "shape minimising the squared symmetric surface distance (thesis eq. 6.2) plus a\n"
      "Mahalanobis prior. The target (.ply .obj .stl .off .vtk .vtp) is a triangle mesh or\n"
      "a point cloud (vertices only), in any pose and position; it may hold more than the\n"
      "model (face, skull base, neck) and have holes.\n"
      "  --units U     the target's units: auto (default: mm, cm or m from its size, the\n"
      "                report says which), mm, cm or m; the output is in the target's units\n"
      "  --no-align    no automatic start: the target must face roughly like the model\n"
      "  --no-robust   every pair pulls (default: pairs with anatomy the model does not\n"
      "                cover, beyond a robust distance bound or facing away, do not)\n"
      "  --landmarks F JSON as `ssmkit cut` reads (`ssmkit population` writes it) with\n"
      "                porion_left, porion_right and nasion on the target: the start, and\n"
      "                soft constraints of the fit\n"
      "  --roi R1,R2   fit only to these model regions (e.g. the unaffected ones)\n"
      "  --noise MM    residual noise of the prior's weighting (default: the model's own,\n"
      "                the mean variance its PCA discarded - 7.2 mm for the cranial model)\n"
      "  --max-mahalanobis SD  plausibility bound on the fitted shape (default: the larger\n"
      "                of 5 and the model population's 99.9 %% distance - 6.14 for the\n"
      "                cranial model)\n"
      "  --mahalanobis P  beyond the bound: refuse (default, exit 1) or constrain (fit again\n"
      "                with a stronger prior until within it; the report says \"constrained\")\n"
      "  --skin        the target is skin (a 3D head scan): the bone is fitted a soft-tissue\n"
      "                thickness (%.0f mm per region, an assumption) inside it along the\n"
      "                normals; the output is the bone\n"
      "  --threads N   threads for the closest-point queries, 1-64 (default 1; 0: one per\n"
      "                CPU); the fit is the same to the bit for any N\n"
      "  --report F    JSON: Table 6.1 statistics (mean, median, max, area beyond 2/3/4 mm),\n"
      "                transform, weights\n"
      "Default model: %s\n",
      ssm::fit::kDefaultSoftTissueMm, default_model_for_help().c_str());
}

std::string summary_json(const ssm::query::DistanceSummary& s) {
  return "{\"mean_mm\": " + json_number(s.mean) + ", \"median_mm\": " + json_number(s.median) +
         ", \"rms_mm\": " + json_number(s.rms) + ", \"max_mm\": " + json_number(s.max) +
         ", \"fraction_above_2mm\": " + json_number(s.fraction_above[0]) +
         ", \"fraction_above_3mm\": " + json_number(s.fraction_above[1]) +
         ", \"fraction_above_4mm\": " + json_number(s.fraction_above[2]) + "}";
}

}  // namespace

int fit_command(int argc, char** argv) {
  const char* target_path = nullptr;
  const char* out = nullptr;
  const char* model_path = nullptr;
  const char* roi_text = nullptr;
  const char* report_path = nullptr;
  const char* landmarks_path = nullptr;
  bool no_align = false, no_robust = false;
  ssm::fit::SurfaceFitOptions options;
  ssmtools::ArgumentParser parser;
  parser.value("--target", &target_path);
  parser.value("--out", &out);
  parser.value("--model", &model_path);
  parser.value("--roi", &roi_text);
  parser.value("--report", &report_path);
  parser.number("--noise", 0, 100, &options.noise_sd_mm, ssmtools::Interval::kOpen, "--noise (mm)");
  parser.number("--max-mahalanobis", 0, 1000, &options.max_mahalanobis,
                ssmtools::Interval::kOpenBelow, "--max-mahalanobis (SD)");
  parser.custom("--mahalanobis", [&options](const char* text, std::string* error) {
    if (std::strcmp(text, "refuse") == 0) {
      options.mahalanobis_policy = ssm::fit::MahalanobisPolicy::kRefuse;
    } else if (std::strcmp(text, "constrain") == 0) {
      options.mahalanobis_policy = ssm::fit::MahalanobisPolicy::kConstrain;
    } else {
      *error = std::string("--mahalanobis is '") + text + "' (must be refuse or constrain)";
      return false;
    }
    return true;
  });
  parser.flag("--skin", &options.skin);
  parser.flag("--no-align", &no_align);
  parser.flag("--no-robust", &no_robust);
  parser.value("--landmarks", &landmarks_path);
  parser.custom("--units", [&options](const char* text, std::string* error) {
    const struct {
      const char* name;
      double mm;
    } units[] = {{"auto", 0}, {"mm", 1}, {"cm", 10}, {"m", 1000}};
    for (const auto& u : units) {
      if (std::strcmp(text, u.name) == 0) {
        options.target_units_mm = u.mm;
        return true;
      }
    }
    *error = std::string("--units is '") + text + "' (must be auto, mm, cm or m)";
    return false;
  });
  parser.whole("--threads", 0, 64, &options.threads);
  switch (parser.parse_or_report("ssmkit fit", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (target_path == nullptr || out == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  if (ssm::mesh_format_from_path(out) != ssm::MeshFormat::kStl) {
    std::fprintf(stderr, "ssmkit fit: --out %s: the fitted shape is written as STL (.stl)\n", out);
    return kExitUsage;
  }
  std::string default_model;
  if (model_path == nullptr) {
    if (!resolve_default_model("ssmkit fit", &default_model)) return kExitDataError;
    model_path = default_model.c_str();
  }
  {
    ssm_tools::PathUses paths;
    paths.input("--target", target_path);
    paths.input("--model", model_path);
    paths.input("--landmarks", landmarks_path);
    paths.output("--out", out);
    paths.output("--report", report_path);
    std::string collision;
    if (!paths.check(&collision)) {
      std::fprintf(stderr, "ssmkit fit: %s\n", collision.c_str());
      return kExitUsage;
    }
  }
  ssm::Diagnostics diag;
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  if (ssm::model::read_file_bytes(model_path, &bytes, diag) != ssm::Status::kOk ||
      ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit fit: model %s: %s\n", model_path, diag.message());
    return kExitDataError;
  }
  std::string roi_names;
  if (roi_text != nullptr) {
    options.roi.assign(view.point_count, 0);
    std::string list = roi_text;
    size_t start = 0;
    while (start <= list.size()) {
      const size_t comma = list.find(',', start);
      const std::string name =
          list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      bool found = false;
      for (size_t r = 0; r < view.regions.size(); ++r) {
        if (view.string(view.regions[r].name_offset, view.regions[r].name_length) == name) {
          for (uint32_t v : view.region(r)) options.roi[v] = 1;
          found = true;
        }
      }
      if (!found) {
        std::string known;
        for (const auto& region : view.regions) {
          known += (known.empty() ? "" : ", ") +
                   std::string(view.string(region.name_offset, region.name_length));
        }
        std::fprintf(stderr, "ssmkit fit: --roi: the model has no region '%s' (it has: %s)\n",
                     name.c_str(), known.empty() ? "none" : known.c_str());
        return kExitUsage;
      }
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    roi_names = roi_text;
  }
  options.align = !no_align;
  options.robust = !no_robust;
  if (landmarks_path != nullptr) {
    std::vector<ssm::cranio::Landmark> landmarks;
    if (ssm::cranio::read_landmarks_json(landmarks_path, &landmarks, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit fit: %s\n", diag.message());
      return kExitDataError;
    }
    for (const char* name : {"porion_left", "porion_right", "nasion"}) {
      bool found = false;
      for (const auto& landmark : landmarks) {
        if (landmark.name != name) continue;
        options.landmarks.insert(options.landmarks.end(),
                                 {landmark.position.x, landmark.position.y, landmark.position.z});
        found = true;
        break;
      }
      if (!found) {
        std::fprintf(stderr,
                     "ssmkit fit: --landmarks %s: no landmark '%s' (the fit uses porion_left, "
                     "porion_right and nasion)\n",
                     landmarks_path, name);
        return kExitDataError;
      }
    }
  }
  ssm::TriangleMesh target;
  ssm::ReadOptions read_options;
  read_options.allow_point_cloud = true;  // scanner exports are often bare point clouds
  if (ssm::read_mesh(target_path, &target, diag, read_options) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit fit: %s\n", diag.message());
    return kExitDataError;
  }
  std::vector<float> weights, fitted;
  ssm::fit::SurfaceFitReport report;
  if (ssm::fit::fit_surface(view, target.view(), options, &weights, &fitted, &report, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit fit: %s\n", diag.message());
    if (report.verdict == ssm::fit::FitVerdict::kImplausible) {
      std::fprintf(stderr,
                   "ssmkit fit: verdict implausible (%.2f SD, bound %.2f SD; "
                   "--mahalanobis constrain fits within the bound instead)\n",
                   report.mahalanobis, report.max_mahalanobis);
    }
    return kExitDataError;
  }
  ssm::TriangleMesh mesh;
  mesh.positions = fitted;
  mesh.triangles.assign(view.triangles.begin(), view.triangles.end());
  const auto& dist = report.distance;
  const ssm::fit::SurfaceFitResult& k = report.kernel;
  const std::string start =
      k.alignment_chosen == ssm::fit::kLandmarkStart ? std::string("landmarks")
      : k.alignment_hypotheses == 0                  ? std::string("centroids")
      : k.alignment_chosen == 0
          ? std::string("automatic, no turn")
          : "automatic, principal-axis match " + std::to_string(k.alignment_chosen);
  std::string json =
      "{\"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
      ", \"model\": " + json_string(model_path) + ", \"target\": " + json_string(target_path) +
      ", \"roi\": " + json_string(roi_names.c_str()) +
      ", \"iterations\": " + std::to_string(report.iterations) +
      ", \"energy_mm2\": " + json_number(report.energy) +
      ", \"mahalanobis\": " + json_number(report.mahalanobis) +
      ", \"max_mahalanobis\": " + json_number(report.max_mahalanobis) +
      ", \"verdict\": " + json_string(ssm::fit::fit_verdict_name(report.verdict)) +
      ", \"constrain_steps\": " + std::to_string(report.constrain_steps) +
      ", \"noise_sd_mm\": " + json_number(report.noise_sd_mm) +
      ", \"skin\": " + (options.skin ? "true" : "false") +
      ", \"scale\": " + json_number(report.transform.scale) +
      ", \"target_units_mm\": " + json_number(k.target_units_mm) +
      ", \"units_detected\": " + (k.units_detected ? "true" : "false") +
      ", \"start\": " + json_string(start.c_str()) +
      ", \"alignment_hypotheses\": " + std::to_string(k.alignment_hypotheses) +
      ", \"landmark_rms_mm\": " + json_number(k.landmark_rms_mm) +
      ", \"target_usage\": {\"used_fraction\": " + json_number(k.target_used_fraction) +
      ", \"used_points\": " + std::to_string(k.target_used) +
      ", \"outside_roi\": " + std::to_string(k.target_outside_roi) +
      ", \"on_model_boundary\": " + std::to_string(k.target_on_model_boundary) +
      ", \"beyond_bound\": " + std::to_string(k.target_beyond_bound) +
      ", \"normal_mismatch\": " + std::to_string(k.target_normal_mismatch) +
      ", \"robust_bound_mm\": " + json_number(k.robust_bound_mm) +
      ", \"model_used_fraction\": " + json_number(k.model_used_fraction) + "}" +
      ", \"fitted_to_target\": " + summary_json(dist.a_to_b) +
      ", \"target_to_fitted\": " + summary_json(dist.b_to_a) +
      ", \"average_symmetric_mm\": " + json_number(dist.average_symmetric) +
      ", \"rms_symmetric_mm\": " + json_number(dist.rms_symmetric) +
      ", \"max_symmetric_mm\": " + json_number(dist.max_symmetric) + ", \"weights\": [";
  for (size_t k = 0; k < weights.size(); ++k) json += (k ? ", " : "") + json_number(weights[k]);
  // The STL and the report as one set (tools/common/output_set.h): the report last, with the
  // STL's size and CRC-32C in "outputs"; a failure before the renames touches neither.
  ssm_tools::OutputSet set;
  std::string stl;
  if (ssm::encode_mesh(out, mesh, &stl, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit fit: %s\n", diag.message());
    return kExitDataError;
  }
  set.add("--out", out, std::move(stl));
  json += "], \"outputs\": " + set.outputs_json() + "}\n";
  if (report_path != nullptr) set.report("--report", report_path, std::move(json));
  std::string error;
  if (!set.write(&error)) {
    std::fprintf(stderr, "ssmkit fit: %s\n", error.c_str());
    return kExitDataError;
  }
  std::printf(
      "fitted         %s (%u vertices%s) in %u iterations, %.2f SD from the mean shape "
      "(bound %.2f, noise %.2f mm): %s\n",
      out, view.point_count, options.skin ? ", the bone under the skin" : "", report.iterations,
      report.mahalanobis, report.max_mahalanobis, report.noise_sd_mm,
      ssm::fit::fit_verdict_name(report.verdict));
  if (report.verdict == ssm::fit::FitVerdict::kConstrained) {
    std::printf(
        "WARNING        the shape was held to the plausibility bound: the prior's noise "
        "was raised %u times to %.2f mm; the fit follows the target less closely\n",
        report.constrain_steps, report.noise_sd_mm);
  }
  std::printf(
      "fitted->target mean %.3f  median %.3f  max %.3f mm; beyond 2/3/4 mm: %.1f%% / "
      "%.1f%% / %.1f%%\n",
      dist.a_to_b.mean, dist.a_to_b.median, dist.a_to_b.max, 100 * dist.a_to_b.fraction_above[0],
      100 * dist.a_to_b.fraction_above[1], 100 * dist.a_to_b.fraction_above[2]);
  std::printf(
      "target         units %g mm (%s), start: %s; %.1f%% of its area used (points left out: "
      "%u outside the ROI, %u nearest the model's boundary, %u beyond %.2f mm, %u facing "
      "away)\n",
      k.target_units_mm, k.units_detected ? "detected" : "given", start.c_str(),
      100 * k.target_used_fraction, k.target_outside_roi, k.target_on_model_boundary,
      k.target_beyond_bound, k.robust_bound_mm, k.target_normal_mismatch);
  std::printf("symmetric      ASD %.3f  RMSD %.3f  MSD %.3f mm\n", dist.average_symmetric,
              dist.rms_symmetric, dist.max_symmetric);
  return kExitOk;
}

}  // namespace ssmkit
