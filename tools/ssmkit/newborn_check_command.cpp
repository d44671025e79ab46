// ssmkit newborn-check: the model against the real newborn mean cranial vault scaled to each
// age by the normative intracranial-volume curve (cranio_model::check_against_newborn_vault,
// which documents the method); prints one Markdown table row per age and sex.
#include <cstdio>
#include <string>
#include <vector>

#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "cranio_model/newborn_vault.h"
#include "model/model_file.h"
#include "template_outputs.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit newborn-check --vault DIR --growth DIR [--model FILE]\n"
      "\n"
      "Fits the model to the real newborn mean cranial vault (DIR: InitialShapeImage.mha,\n"
      "SphericalMaskImage.mha, averageBoneSegmentationSphericalImage.mha,\n"
      "InitialLandmarks.vtp; tests/data/infant-newborn-vault) scaled to 0, 3, 6, 12 and 20\n"
      "months by the intracranial-volume curve (--growth DIR: ICV.csv and CI.csv;\n"
      "tests/data/infant-normative-growth), and prints per age and sex: the fit's\n"
      "Mahalanobis distance and mean distances, the mean shape's after a similarity\n"
      "alignment, the distance of the model's nasion from the vault's, and the\n"
      "nasion-occiput / maximal length ratio and cephalic index of the vault and the fit\n"
      "(the vault's occiput and porions are the fitted model's). docs/newborn-vault.md.\n"
      "Default model: %s\n",
      default_model_for_help().c_str());
}

}  // namespace

int newborn_check_command(int argc, char** argv) {
  const char* model_path = nullptr;
  const char* vault_dir = nullptr;
  const char* growth_dir = nullptr;
  ssmtools::ArgumentParser parser;
  parser.value("--model", &model_path);
  parser.value("--vault", &vault_dir);
  parser.value("--growth", &growth_dir);
  switch (parser.parse_or_report("ssmkit newborn-check", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (vault_dir == nullptr || growth_dir == nullptr) {
    std::fprintf(stderr, "ssmkit newborn-check: --vault and --growth are required\n");
    return kExitUsage;
  }
  std::string default_model;
  if (model_path == nullptr) {
    if (!resolve_default_model("ssmkit newborn-check", &default_model)) return kExitDataError;
    model_path = default_model.c_str();
  }
  ssm::Diagnostics diag;
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  if (ssm::model::read_file_bytes(model_path, &bytes, diag) != ssm::Status::kOk ||
      ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit newborn-check: model %s: %s\n", model_path, diag.message());
    return kExitDataError;
  }
  ssm::cranio_model::NewbornVault vault;
  ssm::cranio_model::GrowthCurve icv, ci;
  if (ssm::cranio_model::read_newborn_vault(vault_dir, 4, &vault, diag) != ssm::Status::kOk ||
      ssm::cranio_model::read_growth_curve(std::string(growth_dir) + "/ICV.csv", &icv, diag) !=
          ssm::Status::kOk ||
      ssm::cranio_model::read_growth_curve(std::string(growth_dir) + "/CI.csv", &ci, diag) !=
          ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit newborn-check: %s\n", diag.message());
    return kExitDataError;
  }
  std::vector<ssm::cranio_model::VaultAgeCheck> rows;
  if (ssm::cranio_model::check_against_newborn_vault(view, vault, icv, ci, {}, &rows, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit newborn-check: model %s: %s\n", model_path, diag.message());
    return kExitDataError;
  }
  std::printf("model: %s\nvault: %s (real-data-derived newborn mean, %zu vertices)\n\n", model_path,
              vault_dir, vault.mesh.positions.size() / 3);
  std::printf(
      "| age (months) | sex | scale | fit: SD | vault->fit mm | fit->vault mm | fit nasion "
      "offset mm | mean shape (SD): vault->mean mm | mean->vault mm | mean nasion offset mm | "
      "n-op/length vault | fit | CI vault | fit | CI norm |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  bool all_ok = true;
  for (const auto& r : rows) {
    if (!r.fit_ok) all_ok = false;
    std::printf(
        "| %g | %s | %.3f | %.2f%s | %.2f | %.2f | %.1f | %.2f (%.2f) | %.2f | %.1f | %.3f | %.3f "
        "| "
        "%.1f | %.1f | %.1f |\n",
        r.age_months, r.sex == ssm::cranio::Sex::kMale ? "M" : "F", r.scale_to_age, r.mahalanobis,
        r.fit_ok ? "" : " (not converged)", r.vault_to_model_mm, r.model_to_vault_mm,
        r.model_nasion_to_vault_nasion_mm, r.mean_vault_to_model_mm, r.mean_mahalanobis,
        r.mean_model_to_vault_mm, r.mean_nasion_to_vault_nasion_mm,
        r.vault.nasion_occiput_over_length, r.fitted.nasion_occiput_over_length,
        r.vault.cephalic_index, r.fitted.cephalic_index, r.norm_cephalic_index);
  }
  for (const auto& r : rows) {
    if (!r.fit_error.empty()) {
      std::fprintf(stderr, "ssmkit newborn-check: %g months: %s\n", r.age_months,
                   r.fit_error.c_str());
    }
  }
  return all_ok ? kExitOk : kExitDataError;
}

}  // namespace ssmkit
