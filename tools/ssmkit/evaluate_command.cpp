// ssmkit evaluate-model: the acceptance experiments of the cranial template
// (cranio_model::evaluate_cranial_model, which documents them) on a model built from a
// generated population (the default model unless --model); this command reads the options,
// prints each skull's and each pathology's distances and writes the JSON report.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "../common/output_paths.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "core/file_io.h"
#include "cranio_model/evaluation.h"
#include "json_text.h"
#include "model/model_file.h"
#include "population/population.h"
#include "template_outputs.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit evaluate-model [--model FILE] [--held-out N] [--per-pathology K]\n"
      "                             [--roi-noise-sd MM] [--report R.json]\n"
      "\n"
      "Runs the cranial-template experiments on skulls the model was not built from: N\n"
      "held-out healthy instances of the model's population (default 20; template from the\n"
      "three measurements vs the mean shape, mean symmetric surface distance to the truth)\n"
      "and K variants of each pathology (default 2; template and ROI scan fit vs the\n"
      "pathological input, distance to the healthy counterpart, over the whole skull and\n"
      "over the regions the pathology deforms). --held-out 0 runs the\n"
      "pathologies only. --roi-noise-sd: the scan fit's noise_sd_mm (its prior weight;\n"
      "default 8 mm: the unaffected regions of a synostosis are not healthy to 1 mm).\n"
      "Synthetic data (docs/cranio-population.md).\n"
      "Default model: %s\n",
      default_model_for_help().c_str());
}

struct Stats {
  std::vector<double> values;
  double mean() const {
    double s = 0;
    for (double v : values) s += v;
    return values.empty() ? NAN : s / static_cast<double>(values.size());
  }
  double sd() const {
    if (values.size() < 2) return 0;
    const double m = mean();
    double s = 0;
    for (double v : values) s += (v - m) * (v - m);
    return std::sqrt(s / static_cast<double>(values.size() - 1));
  }
  double max() const {
    double m = 0;
    for (double v : values) m = std::max(m, v);
    return m;
  }
};

}  // namespace

int evaluate_command(int argc, char** argv) {
  const char* model_path = nullptr;
  const char* report_path = nullptr;
  ssm::cranio_model::EvaluationOptions options;
  ssmtools::ArgumentParser parser;
  parser.value("--model", &model_path);
  parser.value("--report", &report_path);
  parser.whole("--held-out", 0, 1000, &options.held_out);
  parser.whole("--per-pathology", 0, 100, &options.per_pathology);
  parser.number("--roi-noise-sd", 0, ssmtools::kNoBound, &options.roi_noise_sd_mm,
                ssmtools::Interval::kOpenBelow, "--roi-noise-sd (mm)");
  switch (parser.parse_or_report("ssmkit evaluate-model", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  std::string default_model;
  if (model_path == nullptr) {
    if (!resolve_default_model("ssmkit evaluate-model", &default_model)) return kExitDataError;
    model_path = default_model.c_str();
  }
  {
    ssm_tools::PathUses paths;
    paths.input("--model", model_path);
    paths.output("--report", report_path);
    if (!ssm_tools::paths_are_distinct("ssmkit evaluate-model", paths)) return kExitUsage;
  }
  ssm::Diagnostics diag;
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  if (ssm::model::read_file_bytes(model_path, &bytes, diag) != ssm::Status::kOk ||
      ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit evaluate-model: model %s: %s\n", model_path, diag.message());
    return kExitDataError;
  }
  ssm::cranio_model::ModelEvaluation evaluation;
  if (ssm::cranio_model::evaluate_cranial_model(view, options, &evaluation, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit evaluate-model: model %s: %s\n", model_path, diag.message());
    return kExitDataError;
  }

  // 1. Held-out healthy skulls.
  Stats template_asd, mean_asd, worst_residual;
  std::string held_json;
  for (size_t k = 0; k < evaluation.held_out.size(); ++k) {
    const ssm::cranio_model::HeldOutSkull& skull = evaluation.held_out[k];
    const double* r = skull.residual_mm;
    template_asd.values.push_back(skull.asd_template_mm);
    mean_asd.values.push_back(skull.asd_mean_shape_mm);
    worst_residual.values.push_back(std::max({std::fabs(r[0]), std::fabs(r[1]), std::fabs(r[2])}));
    std::printf(
        "held-out %u: width %.1f length %.1f height %.1f mm; residuals %+.3f %+.3f %+.3f "
        "mm; ASD template %.2f mm, mean shape %.2f mm\n",
        skull.instance, skull.bone_mm[0], skull.bone_mm[1], skull.bone_mm[2], r[0], r[1], r[2],
        skull.asd_template_mm, skull.asd_mean_shape_mm);
    held_json += std::string(k ? ",\n    " : "\n    ") +
                 "{\"instance\": " + std::to_string(skull.instance) + ", \"residual_mm\": [" +
                 json_number(r[0]) + ", " + json_number(r[1]) + ", " + json_number(r[2]) +
                 "], \"asd_template_mm\": " + json_number(skull.asd_template_mm) +
                 ", \"asd_mean_shape_mm\": " + json_number(skull.asd_mean_shape_mm) + "}";
  }
  if (options.held_out > 0) {
    std::printf(
        "held-out summary (%u skulls): ASD template %.2f +- %.2f mm, mean shape %.2f +- "
        "%.2f mm; largest measurement residual %.3f mm\n",
        options.held_out, template_asd.mean(), template_asd.sd(), mean_asd.mean(), mean_asd.sd(),
        worst_residual.max());
  }

  // 2. Pathologies.
  std::string pathology_json;
  for (const ssm::cranio_model::PathologyEvaluation& p : evaluation.pathologies) {
    const char* name = ssm::cranio::pathology_name(p.pathology);
    Stats input_d, template_d, scan_d, input_a, template_a, scan_a;
    // The input again over the variants whose template was not refused, to compare like with
    // like.
    Stats input_accepted_d, input_accepted_a;
    std::string affected_list;
    for (const std::string& region : p.affected_regions) {
      affected_list += (affected_list.empty() ? "" : ",") + region;
    }
    for (const ssm::cranio_model::PathologyVariant& v : p.variants) {
      std::string scan_detail;
      if (v.scan_ran) {
        scan_detail = "; scan fit: " + std::to_string(v.scan_iterations) + " iterations" +
                      (v.scan_converged ? "" : " (not converged)") + ", scale " +
                      json_number(v.scan_scale) + ", Mahalanobis " +
                      json_number(v.scan_mahalanobis) + ", ROI to scan " +
                      json_number(v.scan_roi_to_target_mm) + " mm";
      }
      input_d.values.push_back(v.asd_input_mm);
      input_a.values.push_back(v.deformed_asd_input_mm);
      if (!v.template_refused) {
        template_d.values.push_back(v.asd_template_mm);
        template_a.values.push_back(v.deformed_asd_template_mm);
        input_accepted_d.values.push_back(v.asd_input_mm);
        input_accepted_a.values.push_back(v.deformed_asd_input_mm);
      }
      if (std::isfinite(v.asd_scan_mm)) scan_d.values.push_back(v.asd_scan_mm);
      if (std::isfinite(v.deformed_asd_scan_mm)) scan_a.values.push_back(v.deformed_asd_scan_mm);
      std::printf(
          "%s %u (side %+d, severity %.2f): ASD to the healthy skull: input %.2f mm, "
          "template from measurements %.2f mm, ROI scan fit %s%s\n",
          name, v.variant, v.side, v.severity, v.asd_input_mm, v.asd_template_mm,
          std::isfinite(v.asd_scan_mm) ? (json_number(v.asd_scan_mm) + " mm").c_str() : "n/a",
          scan_detail.c_str());
      if (v.template_refused) {
        std::printf("%s %u: the template from measurements was refused: %s\n", name, v.variant,
                    v.refusal.c_str());
      }
      std::printf(
          "%s %u: in the deformed regions (%s): input %.2f mm, template from measurements "
          "%.2f mm, ROI scan fit %s\n",
          name, v.variant, affected_list.c_str(), v.deformed_asd_input_mm,
          v.deformed_asd_template_mm,
          std::isfinite(v.deformed_asd_scan_mm)
              ? (json_number(v.deformed_asd_scan_mm) + " mm").c_str()
              : "n/a");
    }
    const size_t refused = options.per_pathology - template_d.values.size();
    auto mean_or_nan = [](const Stats& stats) { return stats.values.empty() ? NAN : stats.mean(); };
    std::string refused_note;
    if (refused > 0) {
      refused_note = " (template refused for " + std::to_string(refused) + "; over the other " +
                     std::to_string(template_d.values.size()) + " the input is " +
                     json_number(mean_or_nan(input_accepted_d)) + " / " +
                     json_number(mean_or_nan(input_accepted_a)) + " mm)";
    }
    std::printf(
        "%s summary (%u variants): ASD input %.2f, template %.2f, ROI scan fit %s mm; "
        "deformed regions (%s): input %.2f, template %.2f, ROI scan fit %s mm%s\n",
        name, options.per_pathology, input_d.mean(), mean_or_nan(template_d),
        scan_d.values.empty() ? "n/a" : json_number(scan_d.mean()).c_str(), affected_list.c_str(),
        input_a.mean(), mean_or_nan(template_a),
        scan_a.values.empty() ? "n/a" : json_number(scan_a.mean()).c_str(), refused_note.c_str());
    pathology_json +=
        std::string(pathology_json.empty() ? "\n    " : ",\n    ") +
        "{\"pathology\": " + json_string(name) +
        ", \"variants\": " + std::to_string(options.per_pathology) +
        ", \"asd_input_mm\": " + json_number(input_d.mean()) +
        ", \"templates_refused\": " + std::to_string(refused) +
        ", \"asd_input_where_template_mm\": " + json_number(mean_or_nan(input_accepted_d)) +
        ", \"asd_template_mm\": " + json_number(mean_or_nan(template_d)) +
        ", \"asd_scan_fit_mm\": " + json_number(scan_d.values.empty() ? NAN : scan_d.mean()) +
        ", \"deformed_regions\": " + json_string(affected_list.c_str()) +
        ", \"deformed_asd_input_mm\": " + json_number(input_a.mean()) +
        ", \"deformed_asd_input_where_template_mm\": " +
        json_number(mean_or_nan(input_accepted_a)) +
        ", \"deformed_asd_template_mm\": " + json_number(mean_or_nan(template_a)) +
        ", \"deformed_asd_scan_fit_mm\": " +
        json_number(scan_a.values.empty() ? NAN : scan_a.mean()) + "}";
  }

  if (report_path != nullptr) {
    std::string json = "{\n  \"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
                       ",\n  \"model\": " + json_string(model_path) +
                       ",\n  \"held_out\": {\"count\": " + std::to_string(options.held_out) +
                       ", \"asd_template_mean_mm\": " + json_number(template_asd.mean()) +
                       ", \"asd_template_sd_mm\": " + json_number(template_asd.sd()) +
                       ", \"asd_mean_shape_mean_mm\": " + json_number(mean_asd.mean()) +
                       ", \"asd_mean_shape_sd_mm\": " + json_number(mean_asd.sd()) +
                       ", \"max_residual_mm\": " + json_number(worst_residual.max()) +
                       ", \"skulls\": [" + held_json + "]},\n  \"pathologies\": [" +
                       pathology_json + "]\n}\n";
    if (ssm::write_file_atomically(report_path, json, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit evaluate-model: %s: %s\n", report_path, diag.message());
      return kExitDataError;
    }
  }
  return kExitOk;
}

}  // namespace ssmkit
