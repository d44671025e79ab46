// ssmkit xray pathology-study [--model M] [--per-pathology N] [--pixels N] [--levels N]
//                             [--modes N] [--spacing MM] [--min-thickness MM] [--threads N]
//                             [--report R.json] [--table T.md] [--pictures DIR]
// The cranial case of shape from X-ray projections on generated pathological skulls: the
// protocol is in src/xray_study/pathology_case.h; this command runs it and writes the table.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "../common/output_paths.h"
#include "../common/output_set.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "image/png_io.h"
#include "json_text.h"
#include "model/model_file.h"
#include "template_outputs.h"
#include "xray/image_features.h"
#include "xray_study/pathology_case.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit xray pathology-study [--model FILE] [--per-pathology N] [--pixels N]\n"
      "                                   [--levels N] [--modes N] [--spacing MM]\n"
      "                                   [--min-thickness MM] [--threads N]\n"
      "                                   [--report R.json] [--table T.md]\n"
      "                                   [--pictures DIR]\n"
      "\n"
      "The cranial case of shape from X-ray projections (thesis Sec. 7.4, Table 7.1; the\n"
      "template of Sec. 6.4) on generated pathological skulls: for each of the generator's five\n"
      "synostoses, --per-pathology (default 2) variants of held-out healthy skulls of the\n"
      "model's population (the model must come from build-default-model). Each skull is made a\n"
      "simulated CT (--spacing, default 1.5 mm; a 3 mm bone shell of 1000 HU), its AP and\n"
      "lateral DRRs over the bone's attenuation are its bone-thickness images (N x N pixels,\n"
      "--pixels, 96); the pixels with more than --min-thickness (1 mm) of bone are the\n"
      "silhouettes. The model (--modes 9, --levels 3) is fitted from the mean at the pose of\n"
      "the four base landmarks, the pose corrected rigidly. Reported: the 3-D symmetric surface\n"
      "error of the estimate and of the mean against the skull (mean, median, max; mean +- SD\n"
      "over the cases, mm), and the healthy template from the estimate's three bone\n"
      "measurements (porion width, nasion-occiput, vertex height) against the healthy\n"
      "counterpart, next to the template from the true skull's measurements.\n"
      "  --model F   the model (default %s)\n"
      "  --report F  JSON: every case\n"
      "  --table F   Markdown: the table\n"
      "  --pictures DIR  per skull DIR/xray-pathology-<pathology>-<variant>.png (the directory\n"
      "             is made): the AP and lateral bone-thickness images side by side (gray, 0 to\n"
      "             the largest thickness), the target silhouette's contour green, the\n"
      "             estimate's red (yellow where they coincide), the mean's at the landmark T\n"
      "             (the fit's start) blue\n",
      default_model_for_help().c_str());
}

std::string error_json(const ssm::xray::SurfaceError& e) {
  return "{\"mean_mm\": " + json_number(e.mean) + ", \"median_mm\": " + json_number(e.median) +
         ", \"max_mm\": " + json_number(e.max) + "}";
}

std::string row_text(const char* name, const ssm::xray::PathologyCaseRow& r) {
  char row[300];
  std::snprintf(row, sizeof row, "| %s | %.2f +- %.2f | %.2f +- %.2f | %.2f +- %.2f |\n", name,
                r.mean, r.mean_sd, r.median, r.median_sd, r.max, r.max_sd);
  return row;
}

// The picture of one case: its views side by side (xray fit --picture's colours), the start's
// contour blue where neither of the others is drawn.
std::vector<uint8_t> case_picture(const ssm::xray::PathologyCase& c, uint32_t* width,
                                  uint32_t* height) {
  *width = 0;
  *height = 0;
  for (const auto& v : c.views) {
    *width += v.camera.width;
    *height = std::max(*height, v.camera.height);
  }
  std::vector<uint8_t> rgb(3 * size_t{*width} * *height, 0);
  uint32_t left = 0;
  for (const auto& v : c.views) {
    const uint32_t w = v.camera.width, h = v.camera.height;
    const size_t n = size_t{w} * h;
    std::vector<uint8_t> target(n), fitted(n), start(n), part(3 * n);
    ssm::xray::contour(v.target.data(), w, h, target.data());
    ssm::xray::contour(v.fitted.data(), w, h, fitted.data());
    ssm::xray::contour(v.mean_at_t.data(), w, h, start.data());
    float largest = 0;
    for (const float t : v.thickness_mm) largest = std::max(largest, t);
    ssm::xray::overlay_picture(v.thickness_mm.data(), w, h, largest, fitted.data(), target.data(),
                               part.data());
    for (size_t i = 0; i < n; ++i) {
      if (start[i] != 0 && target[i] == 0 && fitted[i] == 0) {
        part[3 * i] = 0;
        part[3 * i + 1] = 96;
        part[3 * i + 2] = 255;
      }
    }
    for (uint32_t j = 0; j < h; ++j) {
      std::copy_n(&part[3 * (size_t{j} * w)], 3 * size_t{w}, &rgb[3 * (size_t{j} * *width + left)]);
    }
    left += w;
  }
  return rgb;
}

}  // namespace

int xray_pathology_study_command(int argc, char** argv) {
  const char* model_path = nullptr;
  const char* report_path = nullptr;
  const char* table_path = nullptr;
  const char* pictures = nullptr;
  ssm::xray::PathologyCaseOptions options;
  ssmtools::ArgumentParser parser;
  parser.value("--model", &model_path);
  parser.value("--report", &report_path);
  parser.value("--table", &table_path);
  parser.value("--pictures", &pictures);
  parser.whole("--per-pathology", 1, 100, &options.per_pathology);
  parser.whole("--pixels", 16, 1024, &options.pixels);
  parser.whole("--levels", 1, 8, &options.levels);
  parser.whole("--modes", 1, 1000, &options.modes);
  parser.number("--spacing", 0.5, 5, &options.spacing);
  parser.number("--min-thickness", 0, 20, &options.min_thickness_mm);
  parser.whole("--threads", 1, 256, &options.threads);
  std::string parse_error;
  switch (parser.parse(argc, argv, &parse_error)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError:
      std::fprintf(stderr, "ssmkit xray pathology-study: %s\n", parse_error.c_str());
      return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  std::string default_model;
  if (model_path == nullptr) {
    if (!resolve_default_model("ssmkit xray pathology-study", &default_model)) {
      return kExitDataError;
    }
    model_path = default_model.c_str();
  }
  {
    ssm_tools::PathUses paths;
    paths.input("--model", model_path);
    paths.output("--report", report_path);
    paths.output("--table", table_path);
    std::string collision;
    if (!paths.check(&collision)) {
      std::fprintf(stderr, "ssmkit xray pathology-study: %s\n", collision.c_str());
      return kExitUsage;
    }
  }
  ssm::Diagnostics diag;
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  if (ssm::model::read_file_bytes(model_path, &bytes, diag) != ssm::Status::kOk ||
      ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray pathology-study: model %s: %s\n", model_path, diag.message());
    return kExitDataError;
  }
  if (options.modes > view.mode_count) options.modes = view.mode_count;
  options.keep_images = pictures != nullptr;
  if (pictures != nullptr) {
    std::error_code error;
    std::filesystem::create_directories(pictures, error);
    if (error) {
      std::fprintf(stderr, "ssmkit xray pathology-study: --pictures %s: %s\n", pictures,
                   error.message().c_str());
      return kExitDataError;
    }
  }
  ssm::xray::PathologyCaseStudy study;
  if (ssm::xray::run_pathology_cases(view, options, &study, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray pathology-study: %s\n", diag.message());
    return kExitDataError;
  }
  std::string json = "{\"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
                     ", \"model\": " + json_string(model_path) +
                     ", \"pixels\": " + std::to_string(options.pixels) +
                     ", \"levels\": " + std::to_string(options.levels) +
                     ", \"modes\": " + std::to_string(options.modes) +
                     ", \"min_thickness_mm\": " + json_number(options.min_thickness_mm) +
                     ", \"cases\": [";
  for (size_t c = 0; c < study.cases.size(); ++c) {
    const ssm::xray::PathologyCase& k = study.cases[c];
    const char* name = ssm::cranio::pathology_name(k.pathology);
    std::printf(
        "  %-24s %u  mean shape %.2f mm -> fitted %.2f mm (median %.2f, max %.2f); contour "
        "%.2f -> %.2f px; template from the estimate %.2f mm, from the skull %.2f mm%s%s\n",
        name, k.variant, k.mean_shape.mean, k.fitted.mean, k.fitted.median, k.fitted.max,
        k.contour_rms_start, k.contour_rms_end, k.template_xray_asd_mm, k.template_truth_asd_mm,
        k.refusal.empty() ? "" : "; refused: ", k.refusal.c_str());
    json += std::string(c ? ", " : "") + "{\"pathology\": " + json_string(name) +
            ", \"variant\": " + std::to_string(k.variant) +
            ", \"healthy_index\": " + std::to_string(k.healthy_index) +
            ", \"mean_shape\": " + error_json(k.mean_shape) +
            ", \"fitted\": " + error_json(k.fitted) +
            ", \"contour_rms_start_px\": " + json_number(k.contour_rms_start) +
            ", \"contour_rms_end_px\": " + json_number(k.contour_rms_end) +
            ", \"evaluations\": " + std::to_string(k.evaluations) +
            ", \"mahalanobis\": " + json_number(k.mahalanobis) + ", \"measured_mm\": [" +
            json_number(k.measured_mm[0]) + ", " + json_number(k.measured_mm[1]) + ", " +
            json_number(k.measured_mm[2]) + "], \"truth_mm\": [" + json_number(k.truth_mm[0]) +
            ", " + json_number(k.truth_mm[1]) + ", " + json_number(k.truth_mm[2]) +
            "], \"template_from_estimate_asd_mm\": " + json_number(k.template_xray_asd_mm) +
            ", \"template_from_skull_asd_mm\": " + json_number(k.template_truth_asd_mm) +
            ", \"refusal\": " + json_string(k.refusal.c_str()) + "}";
  }
  std::string table = "<!-- written by: ssmkit xray pathology-study --per-pathology " +
                      std::to_string(options.per_pathology) + " --pixels " +
                      std::to_string(options.pixels) + " --levels " +
                      std::to_string(options.levels) + " --modes " + std::to_string(options.modes) +
                      " --table FILE -->\n\n"
                      "| test | mean [mm] | median [mm] | max [mm] |\n|---|---|---|---|\n";
  table += row_text("mean shape at T", study.mean_shape);
  table += row_text("fitted (AP + lateral)", study.fitted);
  char line[300];
  std::snprintf(line, sizeof line,
                "\nHealthy template against the healthy counterpart (mean symmetric distance): "
                "from the X-ray estimate's measurements %.2f mm, from the skull's own %.2f mm "
                "(%zu cases).\n",
                study.template_xray_asd_mm, study.template_truth_asd_mm, study.cases.size());
  table += line;
  std::printf("%s", table.c_str());
  json += "], \"mean_shape\": {\"mean_mm\": " + json_number(study.mean_shape.mean) +
          ", \"mean_sd_mm\": " + json_number(study.mean_shape.mean_sd) +
          "}, \"fitted\": {\"mean_mm\": " + json_number(study.fitted.mean) +
          ", \"mean_sd_mm\": " + json_number(study.fitted.mean_sd) +
          ", \"median_mm\": " + json_number(study.fitted.median) +
          ", \"median_sd_mm\": " + json_number(study.fitted.median_sd) +
          ", \"max_mm\": " + json_number(study.fitted.max) +
          ", \"max_sd_mm\": " + json_number(study.fitted.max_sd) +
          "}, \"template_from_estimate_asd_mm\": " + json_number(study.template_xray_asd_mm) +
          ", \"template_from_skull_asd_mm\": " + json_number(study.template_truth_asd_mm);
  ssm_tools::OutputSet set;
  if (table_path != nullptr) set.add("--table", table_path, std::move(table));
  json += ", \"outputs\": " + set.outputs_json() + "}\n";
  if (report_path != nullptr) set.report("--report", report_path, std::move(json));
  std::string error;
  if (!set.write(&error)) {
    std::fprintf(stderr, "ssmkit xray pathology-study: %s\n", error.c_str());
    return kExitDataError;
  }
  if (pictures != nullptr) {
    for (const ssm::xray::PathologyCase& c : study.cases) {
      const std::string path = std::string(pictures) + "/xray-pathology-" +
                               ssm::cranio::pathology_name(c.pathology) + "-" +
                               std::to_string(c.variant) + ".png";
      uint32_t width = 0, height = 0;
      const std::vector<uint8_t> rgb = case_picture(c, &width, &height);
      if (ssm::write_png_rgb8(path.c_str(), rgb.data(), width, height, diag) != ssm::Status::kOk) {
        std::fprintf(stderr, "ssmkit xray pathology-study: %s\n", diag.message());
        return kExitDataError;
      }
    }
    std::printf("pictures       %zu in %s\n", study.cases.size(), pictures);
  }
  return kExitOk;
}

}  // namespace ssmkit
