// The outputs of `ssmkit template` (and later `ssmkit fit`): the STL for printing, the JSON
// report, the uncertainty PLY and the picture - written as one set (tools/common/output_set.h):
// all new or all as before, the report last with the others' sizes and CRC-32C in "outputs".
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "common/data_search.h"
#include "cranio/measurement_registry.h"
#include "fit/measurement_fit.h"
#include "mesh/triangle_mesh.h"
#include "model/model_file.h"

namespace ssmkit {

// The shipped default model, found on the data search path (common/data_search.h) when no
// --model is given. For help texts: its path, or why there is none.
inline std::string default_model_for_help() {
  std::string error;
  const std::string path = ssmtools::default_model_path(&error);
  return path.empty() ? "none found: " + error : path;
}

// For commands: the default model's path into *path, or false after printing why there is none
// (prefixed with the command's name).
inline bool resolve_default_model(const char* command, std::string* path) {
  std::string error;
  *path = ssmtools::default_model_path(&error);
  if (path->empty()) std::fprintf(stderr, "%s: %s\n", command, error.c_str());
  return !path->empty();
}

struct TemplateResult {
  ssm::TriangleMesh mesh;  // the template, model frame, mm
  std::vector<float> sd;   // posterior SD per vertex, mm
  std::vector<float> weights;
  ssm::fit::MeasurementFitReport fit;  // the thesis's three (--width/--length/--height)
  ssm::fit::MeasurementOptions options;
  bool from_set = false;  // --measure: set_fit and set_options instead
  ssm::fit::MeasurementSetReport set_fit;
  ssm::fit::MeasurementSetOptions set_options;
  std::string model_path, model_name;
  uint32_t model_crc32c = 0;
  int age_months = -1;
  char sex = 0;
  // Filled by describe_template.
  double sd_mean = 0, sd_max = 0;
  double mahalanobis = 0;
  // The head frame of the template's landmarks in the model frame: origin, lateral, forward,
  // up (src/cranio/measurement_registry.h). describe_template() then rewrites the mesh into
  // it, so the files are in the head frame; landmarks[] are in the head frame too.
  double head_frame[4][3] = {};
  double landmarks[4][3] = {};    // porion_left, porion_right, nasion, occiput (output frame)
  bool head_frame_output = true;  // false (--frame model): the files stay in the model frame
  double registry_mm[ssm::cranio::kRegistryMeasurementCount] = {};  // of the template, bone
  // Head indices of the template (src/cranio/measurements.h); `indices_error` says why they
  // are missing when measured is false.
  bool measured = false;
  std::string indices_error;
  double head_circumference_bone_mm = 0, head_circumference_skin_mm = 0;
  double cephalic_index = 0, cvai = 0, max_width_mm = 0, max_length_mm = 0;
  // WHO 2006 head circumference centiles for the given age and sex (skin level).
  double who_p3_cm = 0, who_p50_cm = 0, who_p97_cm = 0;
  std::string who_band;  // "below the 3rd centile", "3rd-97th centile", "above the 97th centile"
};

// Derived values: uncertainty statistics, the landmarks and the head frame (exact surface
// points), every registry measurement; then the mesh is rewritten into the head frame. Prints
// an error and returns false when the template has no usable head frame.
bool describe_template(const ssm::model::ModelView& view, TemplateResult* result);

// Writes the STL (always) and the optional files (null = not wanted) as one set. Prints the
// error; on failure no target was touched (unless a rename itself failed, which it names).
bool write_template_outputs(const char* stl, const char* report, const char* uncertainty,
                            const char* picture, const TemplateResult& result);

void print_template_summary(const TemplateResult& result, const char* stl);

// The report as one JSON object.
std::string template_report_json(const TemplateResult& result);

}  // namespace ssmkit
