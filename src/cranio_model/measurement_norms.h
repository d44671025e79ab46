// The distribution of every registry measurement in the population a cranial model describes,
// against the published infant norms: the table that says whether a caliper or tape value a
// clinician enters lies where the model has been calibrated.
//
// Two parts, because the model itself carries shape but not size (it is built from
// similarity-aligned shapes, and the template's scale is free by default):
// - The population: healthy heads from the generator (the recipe of the default model,
//   docs/cranio-population.md, with more instances), every registry measurement by its exact
//   definition (cranio/measurement_registry.h) on each head's own landmarks, at the bone and at
//   the skin (the bone value plus the measurement's soft-tissue factor times the soft-tissue
//   thickness, the template's assumption in fit/soft_tissue.h). The cephalic index is
//   100 x head_breadth / head_length at the skin.
// - The model: shapes sampled from it (b_k = sqrt(lambda_k) z_k, z standard normal) at its mean
//   size, and the proportions that do not depend on size: the cephalic index and
//   nasion_occiput / head_length.
//
// The norms (published_measurement_norm(); sources in docs/measurement-norms.md):
// - head_breadth, head_length, vertex_height, cephalic index: the normal group (n = 65, 0-2
//   years) of a published infant head shape model built from head surfaces taken from CTs and
//   3-D stereophotographs (Heutinck et al., "Statistical shape modelling for the analysis of
//   head shape variations", J Craniomaxillofac Surg 2021, its abstract): head surfaces, so the
//   skin level. The source does not define its "height" further; it is compared with
//   vertex_height (po-v).
// - head_circumference: the WHO 2006 head circumference-for-age standard, mixed over the
//   population the default model describes (ages uniform in 1-24 months, girls and boys alike):
//   who_head_circumference_mixture().
// - porion_width and nasion_occiput: no published infant norm is in this project. They are
//   reported with the norm marked missing, never as agreeing.
//
// Modelling code (heap).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "cranio/measurement_registry.h"
#include "model/model_file.h"
#include "population/population.h"

namespace ssm::cranio_model {

// The rows of the check: the registry's measurements in id order, then the cephalic index.
inline constexpr int kCephalicIndexRow = cranio::kRegistryMeasurementCount;
inline constexpr int kNormRowCount = cranio::kRegistryMeasurementCount + 1;

struct PublishedNorm {
  bool available = false;
  double mean = 0, sd = 0;  // at the skin (mm; the cephalic index in %)
  const char* source = "";  // short citation (docs/measurement-norms.md has the full one)
};

// The norm of row `row` (a registry id or kCephalicIndexRow).
PublishedNorm published_measurement_norm(int row);

// The WHO 2006 head circumference of a population with ages uniform in [first_month,
// last_month] (1 <= first <= last <= 24) and girls and boys alike: mean and SD (mm) of the
// mixture. Each age's distribution is the normal through the table's median with the SD
// (p97 - p3) / (2 x 1.880794) (the z of the 97th centile), the centiles interpolated linearly
// between whole months.
struct NormalMoments {
  double mean = 0, sd = 0;
};
NormalMoments who_head_circumference_mixture(double first_month, double last_month);

struct MeasurementNormsOptions {
  // The population: `population_count` healthy heads of the generator with `population`'s
  // options (seed, size model, resolution); 0 heads: the model's part alone.
  cranio::PopulationOptions population;
  uint32_t population_count = 200;
  // The model: this many shapes sampled with this seed.
  uint32_t model_samples = 2000;
  uint64_t model_seed = 1;
  double soft_tissue_mm = 3.0;  // skin to bone at every caliper contact and all round the tape
};

struct MeasurementNormRow {
  std::string name;                   // the registry name, or "cephalic_index"
  double bone_mean = 0, bone_sd = 0;  // at the bone (the index: at the skin too)
  double skin_mean = 0, skin_sd = 0;  // at the skin: what a caliper or tape reads
  PublishedNorm norm;
  // With a norm: (skin_mean - norm.mean) / norm.sd and skin_sd / norm.sd, and whether they
  // agree: |offset| <= 0.25 and the SD ratio within [0.8, 1.2].
  double mean_offset_in_norm_sd = 0, sd_ratio = 0;
  bool mean_agrees = false, sd_agrees = false;
};

struct MeasurementNormsReport {
  uint32_t population_count = 0;
  std::vector<MeasurementNormRow> population;  // kNormRowCount rows (none for 0 heads)
  double population_nop_over_length_mean = 0, population_nop_over_length_sd = 0;  // bone
  uint32_t model_samples = 0;
  uint32_t model_refused = 0;  // samples whose measurements could not be taken
  MeasurementNormRow model_cephalic_index;
  double model_nop_over_length_mean = 0, model_nop_over_length_sd = 0;  // bone
};

// Errors: kNotFound (a landmark of the model or of a generated head, named), kInvalidArgument
// (a model without modes, 0 model samples, a soft tissue outside [0, 30) mm, more than
// 1 % of the model's samples not measurable), the generator's and the measurement's errors.
[[nodiscard]] Status check_measurement_norms(const model::ModelView& view,
                                             const MeasurementNormsOptions& options,
                                             MeasurementNormsReport* out, Diagnostics& diag);

}  // namespace ssm::cranio_model
