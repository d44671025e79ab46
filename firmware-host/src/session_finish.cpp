// The one last step of a session: the accepted measurements -> the cranial template through the
// C ABI (ssm_template_from_measurements), written as a binary STL, and the report, as one set
// (old or new together). The model is --model or the shipped default; with --no-template (model_path
// empty) only the measurements are written.
#include "../../tools/common/output_set.h"
#include "kernel_model.h"
#include "session.h"
#include "stl_file.h"

namespace ssmhost {
namespace {

struct TemplateOutcome {
  bool computed = false;
  ssm_template_result result{};
  std::string stl;
  uint32_t triangles = 0;
};

// Opens the model in a context of its own and calls the kernel once.
ssm_status compute_template(const SessionOptions& options, const double measurements[3],
                            TemplateOutcome* out, Error* error) {
  KernelModel km;
  ssm_status s = km.open(options.model_path, 0, error);
  if (s != SSM_OK) return s;
  const ssm_model_properties& info = km.info();
  if (info.triangle_count == 0) {
    return fail(error, SSM_ERROR_UNSUPPORTED, "model %s has no triangles: no template mesh to write",
                options.model_path.c_str());
  }
  std::vector<float> weights(info.mode_count), vertices(3 * static_cast<size_t>(info.point_count));
  ssm_template_options to;
  (void)ssm_template_options_default(&to);
  out->result.struct_size = sizeof out->result;
  s = ssm_template_from_measurements(km.model(), measurements, &to, weights.data(), weights.size(),
                                     vertices.data(), vertices.size(), nullptr, 0, &out->result);
  // The kernel's message names the function already.
  if (s != SSM_OK) return fail(error, s, "%s", ssm_last_error(km.context()));
  out->computed = true;
  out->triangles = info.triangle_count;
  out->stl = binary_stl(vertices.data(), info.triangles, info.triangle_count);
  return SSM_OK;
}

}  // namespace

ssm_status finish_session(const SessionOptions& options, const SessionResult& result,
                          AuditLog* audit, Error* error) {
  const double measurements[3] = {result.measurements[0].value_mm, result.measurements[1].value_mm,
                                  result.measurements[2].value_mm};
  TemplateOutcome outcome;
  ssm_status s = SSM_OK;
  // A refused template still leaves the accepted measurements in the report (nothing the
  // surgeon measured is lost); the session then ends with the kernel's status.
  ssm_status template_status = SSM_OK;
  Error template_error;
  std::string template_note = "not computed: measurements only (--no-template)";
  if (!options.model_path.empty()) {
    template_status = compute_template(options, measurements, &outcome, &template_error);
    JsonLine line;
    line.field("event", "template").field("model", options.model_path).field("status", ssm_status_name(template_status));
    if (template_status == SSM_OK) {
      line.raw_field("fitted_mm", json_array(outcome.result.fitted_mm, 3))
          .raw_field("residual_mm", json_array(outcome.result.residual_mm, 3))
          .field("scale", outcome.result.scale)
          .field("mahalanobis", outcome.result.mahalanobis)
          .field("decision", "computed");
    } else {
      line.field("decision", "refused").field("detail", template_error.message);
      template_note = std::string("refused: ") + ssm_status_name(template_status) + ": " + template_error.message;
    }
    Error log_error;
    const ssm_status logged = audit->append(line, &log_error);
    if (logged != SSM_OK) {
      if (error != nullptr) *error = log_error;
      return logged;
    }
  }
  // The template and the report are written as one set (tools/common/output_set.h): both to
  // temporaries first, then renamed, the report last with the template's size and CRC-32C in
  // "outputs"; a failure before the renames leaves both files as they were.
  ssm_tools::OutputSet set;
  if (outcome.computed) set.add("--template-out", options.template_path, outcome.stl);

  std::string json = "{\n  \"format\": \"ssm-host measurements v1\",\n  \"measurements_mm\": {";
  for (size_t m = 0; m < kMeasurements.size(); ++m) {
    json += std::string(m ? ",\n" : "\n") + "    " + json_string(kMeasurements[m].key) + ": " +
            json_number(result.measurements[m].value_mm);
  }
  json += "\n  },\n  \"readings\": {";
  for (size_t m = 0; m < kMeasurements.size(); ++m) {
    json += std::string(m ? ",\n" : "\n") + "    " + json_string(kMeasurements[m].key) + ": [";
    const auto& readings = result.measurements[m].readings;
    for (size_t k = 0; k < readings.size(); ++k) {
      const Reading& r = readings[k];
      json += std::string(k ? ", " : "") + "{\"value_mm\": " + json_number(r.value_mm) +
              ", \"device\": " + json_string(r.device) + ", \"serial\": " + json_string(r.serial) +
              ", \"time\": " + json_string(iso8601_utc(r.timestamp_ns)) + "}";
    }
    json += "]";
  }
  json += "\n  },\n  \"tolerance_mm\": " + json_number(options.tolerance_mm) + ",\n  \"template\": ";
  if (outcome.computed) {
    const ssm_template_result& r = outcome.result;
    json += "{\"file\": " + json_string(options.template_path) + ", \"model\": " + json_string(options.model_path) +
            ", \"triangles\": " + std::to_string(outcome.triangles) +
            ", \"bone_mm\": " + json_array(r.bone_mm, 3) + ", \"fitted_mm\": " + json_array(r.fitted_mm, 3) +
            ", \"residual_mm\": " + json_array(r.residual_mm, 3) + ", \"scale\": " + json_number(r.scale) +
            ", \"mahalanobis\": " + json_number(r.mahalanobis) + ", \"iterations\": " + std::to_string(r.iterations) +
            ", \"converged\": " + std::to_string(r.converged) + "},\n";
  } else {
    json += "null,\n  \"template_status\": " + json_string(template_note) + ",\n";
  }
  json += "  \"outputs\": " + set.outputs_json() + "\n}\n";
  set.report("--out", options.output_path, std::move(json));
  std::string set_error;
  s = set.write(&set_error) ? SSM_OK : fail(error, SSM_ERROR_IO, "%s", set_error.c_str());
  JsonLine line;
  line.field("event", "session_result").field("status", ssm_status_name(s)).field("output", options.output_path);
  for (size_t m = 0; m < kMeasurements.size(); ++m) line.field(kMeasurements[m].key, result.measurements[m].value_mm);
  line.field("template", outcome.computed ? options.template_path
                                           : template_status != SSM_OK ? std::string("none (refused)")
                                                                       : std::string("none (--no-template)"));
  Error log_error;
  const ssm_status logged = audit->append(line, &log_error);
  if (s != SSM_OK) return s;
  if (logged != SSM_OK) {
    if (error != nullptr) *error = log_error;
    return logged;
  }
  if (template_status != SSM_OK) {
    if (error != nullptr) *error = template_error;
    return template_status;
  }
  return SSM_OK;
}

}  // namespace ssmhost
