// ssmkit template-study: templates from {head circumference, length, breadth} and from the
// thesis's three, with and without the age/sex-conditioned prior, against the template of the
// age and sex's mean, on held-out generated skulls (cranio_model::run_template_study, which
// documents the protocol); prints the table and writes the JSON report.
#include <algorithm>
#include <cmath>
#include <cstdio>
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
#include "template_outputs.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit template-study [--model FILE] [--held-out N] [--soft-tissue MM]\n"
      "                             [--report R.json]\n"
      "\n"
      "On N held-out healthy instances of the model's population (default 20), with the\n"
      "generator's age (rounded to a whole month) and sex: the template from the skull's own\n"
      "head_circumference, head_length and head_breadth, and from the thesis's porion_width,\n"
      "nasion_occiput and vertex_height, each with the prior conditioned on age and sex and\n"
      "without, against the template of the age and sex's mean (no readings). Mean, median\n"
      "and max of the mean symmetric surface distance to the true skull (rigid alignment, no\n"
      "scaling). The readings are taken to the skin with --soft-tissue (default 3 mm) and\n"
      "fitted with it. Synthetic data (docs/cranio-population.md).\n"
      "Default model: %s\n",
      default_model_for_help().c_str());
}

struct Summary {
  std::vector<double> values;
  size_t refused = 0;
  double mean() const {
    double s = 0;
    for (double v : values) s += v;
    return values.empty() ? NAN : s / static_cast<double>(values.size());
  }
  double median() const {
    if (values.empty()) return NAN;
    std::vector<double> sorted = values;
    std::sort(sorted.begin(), sorted.end());
    const size_t n = sorted.size();
    return n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
  }
  double max() const {
    return values.empty() ? NAN : *std::max_element(values.begin(), values.end());
  }
};

}  // namespace

int template_study_command(int argc, char** argv) {
  const char* model_path = nullptr;
  const char* report_path = nullptr;
  ssm::cranio_model::TemplateStudyOptions options;
  ssmtools::ArgumentParser parser;
  parser.value("--model", &model_path);
  parser.value("--report", &report_path);
  parser.whole("--held-out", 1, 1000, &options.held_out);
  parser.number("--soft-tissue", 0, 30, &options.soft_tissue_mm, ssmtools::Interval::kOpenAbove,
                "--soft-tissue (mm)");
  switch (parser.parse_or_report("ssmkit template-study", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  std::string default_model;
  if (model_path == nullptr) {
    if (!resolve_default_model("ssmkit template-study", &default_model)) return kExitDataError;
    model_path = default_model.c_str();
  }
  {
    ssm_tools::PathUses paths;
    paths.input("--model", model_path);
    paths.output("--report", report_path);
    if (!ssm_tools::paths_are_distinct("ssmkit template-study", paths)) return kExitUsage;
  }
  ssm::Diagnostics diag;
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  if (ssm::model::read_file_bytes(model_path, &bytes, diag) != ssm::Status::kOk ||
      ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit template-study: model %s: %s\n", model_path, diag.message());
    return kExitDataError;
  }
  ssm::cranio_model::TemplateStudy study;
  if (ssm::cranio_model::run_template_study(view, options, &study, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit template-study: model %s: %s\n", model_path, diag.message());
    return kExitDataError;
  }
  using ssm::cranio_model::kStudySetCount;
  using ssm::cranio_model::StudySet;
  Summary summary[kStudySetCount][2];
  std::string skulls_json;
  for (size_t k = 0; k < study.skulls.size(); ++k) {
    const auto& skull = study.skulls[k];
    std::printf("held-out %u (%.1f months, %s):", skull.instance, skull.age_months,
                skull.male ? "M" : "F");
    skulls_json += std::string(k ? ",\n    " : "\n    ") +
                   "{\"instance\": " + std::to_string(skull.instance) +
                   ", \"age_months\": " + json_number(skull.age_months) +
                   ", \"age_whole_months\": " + std::to_string(skull.age_whole_months) +
                   ", \"sex\": \"" + (skull.male ? "M" : "F") + "\"";
    for (int set = 0; set < kStudySetCount; ++set) {
      const char* name = ssm::cranio_model::study_set_name(static_cast<StudySet>(set));
      for (int c = 0; c < 2; ++c) {
        if (set == 0 && c == 1) continue;
        const std::string key = std::string(name) + (c == 0 ? "" : "_no_age");
        if (skull.refused[set][c]) {
          ++summary[set][c].refused;
          std::printf(" %s refused (%s);", key.c_str(), skull.refusal[set][c].c_str());
        } else {
          summary[set][c].values.push_back(skull.asd_mm[set][c]);
          std::printf(" %s %.2f;", key.c_str(), skull.asd_mm[set][c]);
        }
        skulls_json +=
            ", \"" + key + "_asd_mm\": " +
            (skull.refused[set][c] ? std::string("null") : json_number(skull.asd_mm[set][c]));
      }
    }
    std::printf("\n");
    skulls_json += "}";
  }
  std::printf("\nmean symmetric surface distance to the true skull (mm), %zu held-out skulls:\n",
              study.skulls.size());
  std::printf("%-34s %6s %6s %6s %8s\n", "template", "mean", "median", "max", "refused");
  std::string sets_json;
  const char* labels[kStudySetCount][2] = {
      {"age/sex mean (no readings)", ""},
      {"HC + length + breadth, age/sex", "HC + length + breadth, plain prior"},
      {"thesis's three, age/sex", "thesis's three, plain prior"}};
  for (int set = 0; set < kStudySetCount; ++set) {
    const char* name = ssm::cranio_model::study_set_name(static_cast<StudySet>(set));
    for (int c = 0; c < 2; ++c) {
      if (set == 0 && c == 1) continue;
      const Summary& s = summary[set][c];
      std::printf("%-34s %6.2f %6.2f %6.2f %8zu\n", labels[set][c], s.mean(), s.median(), s.max(),
                  s.refused);
      sets_json += std::string(sets_json.empty() ? "\n    " : ",\n    ") + "{\"set\": \"" + name +
                   "\", \"age_sex_prior\": " + (c == 0 ? "true" : "false") +
                   ", \"mean_mm\": " + json_number(s.mean()) +
                   ", \"median_mm\": " + json_number(s.median()) +
                   ", \"max_mm\": " + json_number(s.max()) +
                   ", \"refused\": " + std::to_string(s.refused) + "}";
    }
  }
  if (report_path != nullptr) {
    const std::string json = "{\n  \"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
                             ",\n  \"model\": " + json_string(model_path) +
                             ",\n  \"held_out\": " + std::to_string(study.skulls.size()) +
                             ",\n  \"soft_tissue_mm\": " + json_number(options.soft_tissue_mm) +
                             ",\n  \"sets\": [" + sets_json + "],\n  \"skulls\": [" + skulls_json +
                             "]\n}\n";
    if (ssm::write_file_atomically(report_path, json, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit template-study: %s: %s\n", report_path, diag.message());
      return kExitDataError;
    }
  }
  return kExitOk;
}

}  // namespace ssmkit
