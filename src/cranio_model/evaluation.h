// The acceptance experiments of the cranial template (thesis Sec. 6.4, with the reconstruction
// protocol of Sec. 6.3 and the distances of Table 6.1) on a model built from a generated
// population (cranio_model::build_default_model; the model's population_seed and
// population_count metadata say which skulls it was built from):
//  1. held-out healthy skulls (instances of that population beyond the ones the model was
//     built from): the template from their three bone-level measurements, its measurement
//     residuals re-measured on the template, and its mean symmetric surface distance to the true
//     skull next to the plain mean shape's (both rigidly aligned to the skull: the
//     measurements fix the size, so no scaling is allowed);
//  2. each pathology: the pathological skull, the template from its measurements and the model
//     fitted to its unaffected regions (the scan path), each compared with the healthy
//     counterpart, over the whole skull and over the regions the pathology deforms.
// Synthetic data only (docs/cranio-population.md). Modelling code (heap).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "model/model_file.h"
#include "population/population.h"

namespace ssm::cranio_model {

struct EvaluationOptions {
  uint32_t held_out = 20;      // healthy skulls beyond the model's population
  uint32_t per_pathology = 2;  // variants of each pathology
  // The scan fit's noise_sd_mm (its prior weight): the unaffected regions of a synostosis are
  // not healthy to 1 mm.
  double roi_noise_sd_mm = 8.0;
  unsigned threads = 0;  // closest-point queries; 0 = one per online CPU
};

struct HeldOutSkull {
  uint32_t instance = 0;         // population index
  double bone_mm[3] = {};        // its porion width, nasion-occiput, vertex height
  double residual_mm[3] = {};    // the template re-measured minus bone_mm
  double asd_template_mm = 0;    // rigidly aligned template -> skull, symmetric mean
  double asd_mean_shape_mm = 0;  // the mean shape likewise
};

struct PathologyVariant {
  uint32_t variant = 0;
  int side = 0;
  double severity = 0;
  // Mean symmetric distances to the healthy counterpart, whole skull and deformed regions;
  // NaN where the path did not run (template refused, no unaffected region for the scan fit).
  double asd_input_mm = 0, deformed_asd_input_mm = 0;
  double asd_template_mm = 0, deformed_asd_template_mm = 0;
  double asd_scan_mm = 0, deformed_asd_scan_mm = 0;
  bool template_refused = false;
  std::string refusal;  // the template's error when refused
  // The ROI scan fit, when it ran.
  bool scan_ran = false;
  uint32_t scan_iterations = 0;
  bool scan_converged = false;
  double scan_scale = 0, scan_mahalanobis = 0, scan_roi_to_target_mm = 0;
};

struct PathologyEvaluation {
  cranio::Pathology pathology = cranio::Pathology::kNone;
  std::vector<std::string> affected_regions;    // where the distances "deformed_" are taken
  std::vector<std::string> unaffected_regions;  // the scan fit's ROI (empty: no scan fit)
  std::vector<PathologyVariant> variants;
};

struct ModelEvaluation {
  std::vector<HeldOutSkull> held_out;
  std::vector<PathologyEvaluation> pathologies;  // every pathology of the generator, in order
};

// The model regions a pathology leaves unaffected (the scan fit's ROI; empty: none is) and
// those it deforms (the complement; all four when none is unaffected). Why each: evaluation.cpp.
std::vector<std::string> unaffected_regions(cranio::Pathology pathology);
std::vector<std::string> affected_regions(cranio::Pathology pathology);

// 1 for each model vertex in one of the named regions, else 0.
std::vector<uint8_t> model_region_mask(const model::ModelView& view,
                                       const std::vector<std::string>& names);

// Runs both experiments. kMalformed: the model lacks the population metadata or the base
// landmarks (porion_left/right, nasion, occiput); other errors name the skull and the step.
[[nodiscard]] Status evaluate_cranial_model(const model::ModelView& view,
                                            const EvaluationOptions& options, ModelEvaluation* out,
                                            Diagnostics& diag);

// The template study: on held-out skulls (as above) with their generator's age and sex,
// templates from several reading sets, each with the prior conditioned on the skull's age
// (rounded to a whole month, 1..24) and sex and without, against the template of the age and
// sex's mean (no readings): the mean symmetric surface distance of each to the true skull
// (rigidly aligned, no scaling). The readings are the true skull's registry measurements
// (exact definitions, cranio/measurement_registry.h) taken to the skin with soft_tissue_mm, so
// the fit's bone-level targets are the skull's own; the circumference norm is brought to the
// bone by the same thickness.
enum class StudySet : int {
  kAgeSexMean = 0,                  // no readings, the age/sex-conditioned prior alone
  kCircumferenceLengthBreadth = 1,  // head_circumference, head_length, head_breadth
  kThesis = 2,                      // porion_width, nasion_occiput, vertex_height
};
inline constexpr int kStudySetCount = 3;
const char* study_set_name(StudySet set);  // "age_sex_mean", "hc_length_breadth", "thesis"

struct TemplateStudyOptions {
  uint32_t held_out = 20;
  double soft_tissue_mm = 3.0;
  unsigned threads = 0;
};

struct TemplateStudySkull {
  uint32_t instance = 0;
  double age_months = 0;  // the generator's
  int age_whole_months = 0;
  bool male = false;
  // Per set; [set][0] with the age/sex prior, [set][1] without (the age/sex mean has none:
  // NaN). NaN also where the template was refused (refused[set][k] true, refusal says why).
  double asd_mm[kStudySetCount][2] = {};
  bool refused[kStudySetCount][2] = {};
  std::string refusal[kStudySetCount][2];
};

struct TemplateStudy {
  std::vector<TemplateStudySkull> skulls;
};

// kMalformed as evaluate_cranial_model(). Deterministic: the skulls depend only on the model's
// population metadata and the options.
[[nodiscard]] Status run_template_study(const model::ModelView& view,
                                        const TemplateStudyOptions& options, TemplateStudy* out,
                                        Diagnostics& diag);

}  // namespace ssm::cranio_model
