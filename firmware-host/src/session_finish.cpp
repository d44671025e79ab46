// The one last step of a session: the accepted measurements -> the cranial template through the
// C ABI (ssm_template_from_measurement_set: registry id, value, SD per measurement), written as
// a binary STL in the head frame (or the model frame), and the report, as one set (old or new
// together). The model is --model or the shipped default; with --no-template (model_path
// empty) only the measurements are written.
#include "../../tools/common/output_set.h"
#include "kernel_model.h"
#include "session.h"
#include "stl_file.h"

namespace ssmhost {
namespace {

const char* who_band_name(int32_t band) {
  switch (band) {
    case SSM_WHO_BAND_BELOW_P3: return "below the 3rd centile";
    case SSM_WHO_BAND_P3_TO_P97: return "3rd-97th centile";
    case SSM_WHO_BAND_ABOVE_P97: return "above the 97th centile";
    default: return "unknown";
  }
}

struct TemplateOutcome {
  bool computed = false;
  ssm_template_set_result result{};
  std::string stl;
  uint32_t triangles = 0;
};

// Opens the model in a context of its own and calls the kernel once.
ssm_status compute_template(const SessionOptions& options, const SessionResult& session,
                            TemplateOutcome* out, Error* error) {
  KernelModel km;
  ssm_status s = km.open(options.model_path, 0, error);
  if (s != SSM_OK) return s;
  const ssm_model_properties& info = km.info();
  if (info.triangle_count == 0) {
    return fail(error, SSM_ERROR_UNSUPPORTED,
                "model %s has no triangles: no template mesh to write", options.model_path.c_str());
  }
  std::vector<ssm_measurement_value> values;
  for (size_t m = 0; m < options.measurements.size(); ++m) {
    const SessionMeasurement& spec = options.measurements[m];
    values.push_back({spec.id, session.measurements[m].value_mm, spec.sd_mm});
  }
  std::vector<float> weights(info.mode_count), vertices(3 * static_cast<size_t>(info.point_count));
  ssm_template_set_options to;
  (void)ssm_template_set_options_default(&to);
  to.head_frame = options.head_frame ? 1u : 0u;
  to.age_months = options.age_months;
  to.sex = options.sex == 'F'   ? SSM_SEX_FEMALE
           : options.sex == 'M' ? SSM_SEX_MALE
                                : SSM_SEX_UNKNOWN;
  out->result.struct_size = sizeof out->result;
  s = ssm_template_from_measurement_set(km.model(), values.data(), values.size(), &to,
                                        weights.data(), weights.size(), vertices.data(),
                                        vertices.size(), nullptr, 0, &out->result);
  // The kernel's message names the function already.
  if (s != SSM_OK) return fail(error, s, "%s", ssm_last_error(km.context()));
  out->computed = true;
  out->triangles = info.triangle_count;
  out->stl = binary_stl(vertices.data(), info.triangles, info.triangle_count);
  return SSM_OK;
}

// The landmarks (porion_left, porion_right, nasion, occiput) in the output frame: the kernel
// gives them in the model frame with the head frame (origin, lateral, forward, up).
void output_landmarks(const ssm_template_set_result& r, bool head_frame, double out[12]) {
  for (int l = 0; l < 4; ++l) {
    for (int c = 0; c < 3; ++c) {
      if (!head_frame) {
        out[3 * l + c] = r.landmarks_mm[3 * l + c];
        continue;
      }
      double v = 0.0;
      for (int k = 0; k < 3; ++k)
        v += (r.landmarks_mm[3 * l + k] - r.head_frame[k]) * r.head_frame[3 * (c + 1) + k];
      out[3 * l + c] = v;
    }
  }
}

std::string landmarks_json(const double p[12]) {
  const char* names[4] = {"porion_left", "porion_right", "nasion", "occiput"};
  std::string json = "{";
  for (int l = 0; l < 4; ++l) {
    json += std::string(l ? ", " : "") + json_string(names[l]) + ": " + json_array(p + 3 * l, 3);
  }
  return json + "}";
}

// The template's head indices and WHO band (the kernel's read-outs, ssm.h), or null when the
// template's sections do not give them.
std::string head_json(const ssm_template_set_result& r) {
  if (r.indices_measured == 0) return "null";
  std::string json =
      "{\"head_circumference_bone_mm\": " + json_number(r.head_circumference_bone_mm) +
      ", \"head_circumference_skin_mm\": " + json_number(r.head_circumference_skin_mm) +
      ", \"cephalic_index\": " + json_number(r.indices_cephalic_index) +
      ", \"cvai_percent\": " + json_number(r.cvai_percent) +
      ", \"max_width_mm\": " + json_number(r.max_width_mm) +
      ", \"max_length_mm\": " + json_number(r.max_length_mm);
  if (r.who_band != SSM_WHO_BAND_UNKNOWN) {
    json += ", \"who_2006\": {\"p3_mm\": " + json_number(r.who_p3_mm) +
            ", \"p50_mm\": " + json_number(r.who_p50_mm) +
            ", \"p97_mm\": " + json_number(r.who_p97_mm) +
            ", \"band\": " + json_string(who_band_name(r.who_band)) + "}";
  }
  if (r.age_prior_applied != 0) {
    // Why the template is what it is for this age and sex: the norms that conditioned its prior.
    json += ", \"age_sex_prior\": {\"head_circumference_skin_mm\": " +
            json_number(r.prior_head_circumference_mm) +
            ", \"head_circumference_sd_mm\": " + json_number(r.prior_head_circumference_sd_mm) +
            ", \"head_circumference_source\": \"WHO 2006\", \"cephalic_index\": " +
            json_number(r.prior_cephalic_index) +
            ", \"cephalic_index_sd\": " + json_number(r.prior_cephalic_index_sd) +
            ", \"cephalic_index_source\": \"normative cranial growth curves (Liu et al. "
            "2023)\", \"template_cephalic_index\": " +
            json_number(r.prior_template_cephalic_index) + "}";
  }
  return json + "}";
}

std::string frame_json(const double f[12]) {
  return "{\"origin\": " + json_array(f, 3) + ", \"lateral\": " + json_array(f + 3, 3) +
         ", \"forward\": " + json_array(f + 6, 3) + ", \"up\": " + json_array(f + 9, 3) + "}";
}

}  // namespace

ssm_status finish_session(const SessionOptions& options, const SessionResult& result,
                          AuditLog* audit, Error* error) {
  const std::vector<SessionMeasurement>& set = options.measurements;
  if (result.measurements.size() != set.size()) {
    return fail(error, SSM_ERROR_INVALID_ARGUMENT, "%zu measurements accepted for a set of %zu",
                result.measurements.size(), set.size());
  }
  const char* frame = options.head_frame ? "head" : "model";
  TemplateOutcome outcome;
  ssm_status s = SSM_OK;
  // A refused template still leaves the accepted measurements in the report (nothing the
  // surgeon measured is lost); the session then ends with the kernel's status.
  ssm_status template_status = SSM_OK;
  Error template_error;
  std::string template_note = "not computed: measurements only (--no-template)";
  double landmarks[12] = {};
  if (!options.model_path.empty()) {
    template_status = compute_template(options, result, &outcome, &template_error);
    const size_t n = outcome.result.count;
    JsonLine line;
    line.field("event", "template")
        .field("model", options.model_path)
        .field("status", ssm_status_name(template_status));
    if (template_status == SSM_OK) {
      output_landmarks(outcome.result, options.head_frame, landmarks);
      const double* o = outcome.result.head_frame;
      line.field("frame", frame)
          .raw_field("fitted_mm", json_array(outcome.result.fitted_mm, n))
          .raw_field("residual_mm", json_array(outcome.result.residual_mm, n))
          .raw_field("sd_mm", json_array(outcome.result.sd_mm, n))
          .field("scale", outcome.result.scale)
          .field("mahalanobis", outcome.result.mahalanobis)
          .raw_field("porion_midpoint_model_mm", json_array(o, 3))
          .field("decision", "computed");
    } else {
      line.field("decision", "refused").field("detail", template_error.message);
      template_note = std::string("refused: ") + ssm_status_name(template_status) + ": " +
                      template_error.message;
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
  ssm_tools::OutputSet files;
  if (outcome.computed) files.add("--template-out", options.template_path, outcome.stl);

  std::string json = "{\n  \"format\": \"ssm-host measurements v1\",\n  \"measurements_mm\": {";
  for (size_t m = 0; m < set.size(); ++m) {
    json += std::string(m ? ",\n" : "\n") + "    " + json_string(set[m].key) + ": " +
            json_number(result.measurements[m].value_mm);
  }
  // What each value is: the registry's measurement and definition version, the instrument, how
  // it was entered and the SD the template was given.
  json += "\n  },\n  \"measurements\": [";
  for (size_t m = 0; m < set.size(); ++m) {
    const SessionMeasurement& spec = set[m];
    json += std::string(m ? ",\n" : "\n") + "    {\"key\": " + json_string(spec.key) +
            ", \"registry_name\": " + json_string(spec.name) +
            ", \"registry_id\": " + std::to_string(spec.id) +
            ", \"definition_version\": " + std::to_string(spec.version) +
            ", \"instrument\": " + json_string(spec.instrument_name) + ", \"entry\": " +
            json_string(result.measurements[m].source == "typed" ? "typed" : "device") +
            ", \"device\": " + json_string(result.measurements[m].source) +
            ", \"value_mm\": " + json_number(result.measurements[m].value_mm) +
            ", \"sd_mm\": " + json_number(spec.sd_mm) + "}";
  }
  json += "\n  ],\n  \"readings\": {";
  for (size_t m = 0; m < set.size(); ++m) {
    json += std::string(m ? ",\n" : "\n") + "    " + json_string(set[m].key) + ": [";
    const auto& readings = result.measurements[m].readings;
    for (size_t k = 0; k < readings.size(); ++k) {
      const Reading& r = readings[k];
      json += std::string(k ? ", " : "") + "{\"value_mm\": " + json_number(r.value_mm) +
              ", \"device\": " + json_string(r.device) + ", \"serial\": " + json_string(r.serial) +
              ", \"time\": " + json_string(iso8601_utc(r.timestamp_ns)) + "}";
    }
    json += "]";
  }
  json +=
      "\n  },\n  \"tolerance_mm\": " + json_number(options.tolerance_mm) + ",\n  \"template\": ";
  if (outcome.computed) {
    const ssm_template_set_result& r = outcome.result;
    const size_t n = r.count;
    json += "{\"file\": " + json_string(options.template_path) +
            ", \"model\": " + json_string(options.model_path) +
            ", \"triangles\": " + std::to_string(outcome.triangles) +
            ", \"bone_mm\": " + json_array(r.bone_mm, n) +
            ", \"fitted_mm\": " + json_array(r.fitted_mm, n) +
            ", \"residual_mm\": " + json_array(r.residual_mm, n) +
            ", \"sd_mm\": " + json_array(r.sd_mm, n) + ", \"scale\": " + json_number(r.scale) +
            ", \"mahalanobis\": " + json_number(r.mahalanobis) +
            ", \"iterations\": " + std::to_string(r.iterations) +
            ", \"converged\": " + std::to_string(r.converged) +
            ",\n    \"frame\": " + json_string(frame) +
            ", \"landmarks_mm\": " + landmarks_json(landmarks) +
            ",\n    \"head_frame_in_model_frame\": " + frame_json(r.head_frame) +
            ",\n    \"head\": " + head_json(r) + "},\n";
  } else {
    json += "null,\n  \"template_status\": " + json_string(template_note) + ",\n";
  }
  json += "  \"outputs\": " + files.outputs_json() + "\n}\n";
  files.report("--out", options.output_path, std::move(json));
  std::string set_error;
  s = files.write(&set_error) ? SSM_OK : fail(error, SSM_ERROR_IO, "%s", set_error.c_str());
  JsonLine line;
  line.field("event", "session_result")
      .field("status", ssm_status_name(s))
      .field("output", options.output_path);
  for (size_t m = 0; m < set.size(); ++m)
    line.field(set[m].key.c_str(), result.measurements[m].value_mm);
  line.field("template", outcome.computed            ? options.template_path
                         : template_status != SSM_OK ? std::string("none (refused)")
                                                     : std::string("none (--no-template)"));
  if (outcome.computed) line.field("frame", frame);
  if (outcome.computed && outcome.result.indices_measured != 0) {
    const ssm_template_set_result& r = outcome.result;
    line.field("head_circumference_skin_mm", r.head_circumference_skin_mm)
        .field("cvai_percent", r.cvai_percent)
        .field("cephalic_index", r.indices_cephalic_index);
    if (r.who_band != SSM_WHO_BAND_UNKNOWN) line.field("who_band", who_band_name(r.who_band));
  }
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
