// ssmkit norms-check: the model's distribution of every registry measurement (sampled, at the
// bone and at the skin) against the published infant norms (cranio_model::check_measurement_norms,
// which documents the method and the sources); prints a Markdown table.
#include <cstdio>
#include <string>
#include <vector>

#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "cranio_model/default_model.h"
#include "cranio_model/measurement_norms.h"
#include "model/model_file.h"
#include "template_outputs.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit norms-check [--model FILE] [--heads N] [--population-seed S]\n"
      "                          [--samples N] [--seed S] [--soft-tissue MM]\n"
      "\n"
      "The population the model describes against the published infant norms. Generates N\n"
      "healthy heads (default 200) with the default model's recipe (docs/cranio-population.md;\n"
      "population seed S, default the recipe's), takes every registry measurement on each by\n"
      "its exact definition at the bone and at the skin (bone + the measurement's soft-tissue\n"
      "factor x MM, default 3 mm), and prints per measurement the mean +- SD against the\n"
      "published norm: the offset in norm SDs and the SD ratio, agreeing when |offset| <=\n"
      "0.25 and the ratio is within 0.8-1.2. Measurements without a published norm say so.\n"
      "The model carries shape but not size, so its own samples (--samples, default 2000,\n"
      "--seed) are compared in the size-free proportions: cephalic index and\n"
      "nasion_occiput / head_length. docs/measurement-norms.md. Default model: %s\n",
      default_model_for_help().c_str());
}

const char* agreement(const ssm::cranio_model::MeasurementNormRow& r) {
  if (!r.norm.available) return "no norm";
  if (r.mean_agrees && r.sd_agrees) return "yes";
  if (r.mean_agrees) return "mean only";
  if (r.sd_agrees) return "SD only";
  return "no";
}

void print_row(const char* what, const ssm::cranio_model::MeasurementNormRow& r) {
  if (r.norm.available) {
    std::printf("| %s%s | %.1f +- %.1f | %.1f +- %.1f | %.1f +- %.1f | %+.2f | %.2f | %s | %s |\n",
                r.name.c_str(), what, r.bone_mean, r.bone_sd, r.skin_mean, r.skin_sd, r.norm.mean,
                r.norm.sd, r.mean_offset_in_norm_sd, r.sd_ratio, agreement(r), r.norm.source);
  } else {
    std::printf("| %s%s | %.1f +- %.1f | %.1f +- %.1f | - | - | - | %s | %s |\n", r.name.c_str(),
                what, r.bone_mean, r.bone_sd, r.skin_mean, r.skin_sd, agreement(r), r.norm.source);
  }
}

}  // namespace

int norms_check_command(int argc, char** argv) {
  const char* model_path = nullptr;
  ssm::cranio_model::MeasurementNormsOptions options;
  const ssm::cranio_model::DefaultModelRecipe recipe;
  options.population.seed = recipe.seed;
  options.population.min_frequency = recipe.min_frequency;
  options.population.max_frequency = recipe.max_frequency;
  ssmtools::ArgumentParser parser;
  parser.value("--model", &model_path);
  parser.whole("--heads", 1, 100000, &options.population_count);
  parser.whole("--population-seed", 0, UINT64_MAX, &options.population.seed);
  parser.whole("--samples", 1, 1000000, &options.model_samples);
  parser.whole("--seed", 0, UINT64_MAX, &options.model_seed);
  parser.number("--soft-tissue", 0, 30, &options.soft_tissue_mm, ssmtools::Interval::kOpenAbove,
                "--soft-tissue (mm)");
  switch (parser.parse_or_report("ssmkit norms-check", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  std::string default_model;
  if (model_path == nullptr) {
    if (!resolve_default_model("ssmkit norms-check", &default_model)) return kExitDataError;
    model_path = default_model.c_str();
  }
  ssm::Diagnostics diag;
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  if (ssm::model::read_file_bytes(model_path, &bytes, diag) != ssm::Status::kOk ||
      ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit norms-check: model %s: %s\n", model_path, diag.message());
    return kExitDataError;
  }
  ssm::cranio_model::MeasurementNormsReport report;
  if (ssm::cranio_model::check_measurement_norms(view, options, &report, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit norms-check: %s\n", diag.message());
    return kExitDataError;
  }
  std::printf(
      "population: %u generated healthy heads (seed %llu, frequency %d-%d); soft tissue %g mm\n"
      "model: %s, %u shapes sampled at its mean size (seed %llu), %u not measurable\n\n"
      "| measurement | bone | skin | norm (skin) | offset (norm SD) | SD ratio | agrees | "
      "norm source |\n"
      "|---|---|---|---|---|---|---|---|\n",
      report.population_count, static_cast<unsigned long long>(options.population.seed),
      options.population.min_frequency, options.population.max_frequency, options.soft_tissue_mm,
      model_path, report.model_samples, static_cast<unsigned long long>(options.model_seed),
      report.model_refused);
  for (const auto& r : report.population) print_row("", r);
  print_row(" (model shapes)", report.model_cephalic_index);
  std::printf(
      "\nnasion_occiput / head_length at the bone: population %.3f +- %.3f, model shapes %.3f +- "
      "%.3f\n",
      report.population_nop_over_length_mean, report.population_nop_over_length_sd,
      report.model_nop_over_length_mean, report.model_nop_over_length_sd);
  return kExitOk;
}

}  // namespace ssmkit
