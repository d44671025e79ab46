#include "scan_fit.h"

#include "../../tools/common/output_set.h"
#include "stl_file.h"

namespace ssmhost {
namespace {

std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ",") + n;
  return s;
}

// One direction of Table 6.1.
std::string distances_json(const ssm_fit_distances& d) {
  return "{\"mean_mm\": " + json_number(d.mean) + ", \"median_mm\": " + json_number(d.median) +
         ", \"rms_mm\": " + json_number(d.rms) + ", \"max_mm\": " + json_number(d.max) +
         ", \"above_2mm\": " + json_number(d.fraction_above[0]) +
         ", \"above_3mm\": " + json_number(d.fraction_above[1]) +
         ", \"above_4mm\": " + json_number(d.fraction_above[2]) +
         ", \"weight\": " + json_number(d.weight) +
         ", \"samples\": " + std::to_string(d.sample_count) + "}";
}

struct FitOutcome {
  ssm_fit_result result{};
  std::vector<float> weights;
  std::string stl;
  uint32_t triangles = 0;
};

ssm_status compute_fit(const ScanFitOptions& options, const std::vector<float>& xyz,
                       FitOutcome* out, Error* error) {
  const size_t n = xyz.size() / 3;
  if (n > options.max_points) {
    return fail(
        error, SSM_ERROR_INVALID_ARGUMENT,
        "the scan has %zu points, the host fits at most %u (--max-scan-points; thin the scan)", n,
        options.max_points);
  }
  KernelModel km;
  // Capacity for exactly this scan: the arena the fit takes grows with it.
  ssm_status s = km.open(options.model_path, static_cast<uint32_t>(n == 0 ? 1 : n), error);
  if (s != SSM_OK) return s;
  const ssm_model_properties& info = km.info();
  std::vector<uint8_t> roi;
  if (!options.roi.empty()) {
    s = km.region_mask(options.roi, &roi, error);
    if (s != SSM_OK) return s;
  }
  ssm_fit_options fo;
  (void)ssm_fit_options_default(&fo);
  if (options.max_iterations != 0) fo.max_iterations = options.max_iterations;
  out->weights.assign(info.mode_count, 0.0f);
  std::vector<float> vertices(3 * static_cast<size_t>(info.point_count));
  out->result.struct_size = sizeof out->result;
  // A point cloud: no target triangles.
  s = ssm_fit_surface(km.model(), xyz.data(), n, nullptr, 0, roi.empty() ? nullptr : roi.data(),
                      roi.size(), &fo, out->weights.data(), out->weights.size(), vertices.data(),
                      vertices.size(), &out->result);
  if (s != SSM_OK) return fail(error, s, "%s", ssm_last_error(km.context()));
  out->triangles = info.triangle_count;
  out->stl = binary_stl(vertices.data(), info.triangles, info.triangle_count);
  return SSM_OK;
}

// ssm_fit_result.verdict as the audit log and the report spell it.
const char* verdict_name(uint32_t verdict) {
  switch (verdict) {
    case SSM_FIT_PLAUSIBLE: return "plausible";
    case SSM_FIT_CONSTRAINED: return "constrained";
    case SSM_FIT_IMPLAUSIBLE: return "implausible";
    default: return "unknown";
  }
}

}  // namespace

ssm_status fit_scan(const ScanFitOptions& options, const std::vector<float>& xyz,
                    const ScanOrigin& origin, AuditLog* audit, FILE* prompts, Error* error) {
  std::string missing;
  for (size_t i = 0; i < origin.missing_frames.size(); ++i) {
    missing += (i ? "," : "") + std::to_string(origin.missing_frames[i]);
  }
  std::fprintf(prompts, "Fitting the model to %zu points...\n", xyz.size() / 3);
  FitOutcome outcome;
  Error fit_error;
  const ssm_status fs = compute_fit(options, xyz, &outcome, &fit_error);
  const ssm_fit_result& r = outcome.result;
  JsonLine line;
  line.field("event", "scan_fit")
      .field("model", options.model_path)
      .field("cloud", origin.cloud_path)
      .field("points", static_cast<long long>(xyz.size() / 3))
      .field("complete", origin.complete ? "yes" : "no, missing frames " + missing)
      .field("roi", options.roi.empty() ? std::string("all") : join(options.roi))
      .field("status", ssm_status_name(fs));
  if (fs == SSM_OK) {
    line.field("iterations", static_cast<long long>(r.iterations))
        .field("converged", static_cast<long long>(r.converged))
        .field("scale", r.transform.scale)
        .raw_field("translation_mm", json_array(r.transform.translation, 3))
        .field("mahalanobis", r.mahalanobis)
        .field("max_mahalanobis", r.max_mahalanobis)
        .field("verdict", verdict_name(r.verdict))
        .field("noise_sd_mm", r.noise_sd_mm)
        .field("model_to_target_mean_mm", r.model_to_target.mean)
        .field("target_to_model_mean_mm", r.target_to_model.mean)
        .field("average_symmetric_mm", r.average_symmetric)
        .field("max_symmetric_mm", r.max_symmetric)
        .field("template", options.template_path)
        .field("decision", origin.complete ? "fitted" : "fitted, scan incomplete");
  } else {
    // A shape refused by the plausibility bound: its distance and the bound are on record.
    if (fs == SSM_ERROR_IMPLAUSIBLE && r.verdict == SSM_FIT_IMPLAUSIBLE) {
      line.field("mahalanobis", r.mahalanobis)
          .field("max_mahalanobis", r.max_mahalanobis)
          .field("verdict", verdict_name(r.verdict));
    }
    line.field("decision", "refused").field("detail", fit_error.message);
  }
  Error log_error;
  const ssm_status logged = audit->append(line, &log_error);
  if (fs != SSM_OK) {
    if (error != nullptr) *error = fit_error;
    return fs;
  }
  if (logged != SSM_OK) {
    if (error != nullptr) *error = log_error;
    return logged;
  }

  // The template and the report as one set (tools/common/output_set.h), the report last with
  // the template's size and CRC-32C in "outputs".
  ssm_tools::OutputSet set;
  set.add("--template-out", options.template_path, outcome.stl);
  std::string json = "{\n  \"format\": \"ssm-host scan fit v1\",\n  \"scan\": {\"source\": " +
                     json_string(origin.source) + ", \"from\": " + json_string(origin.detail) +
                     ", \"cloud\": " + json_string(origin.cloud_path) +
                     ", \"points\": " + std::to_string(xyz.size() / 3) +
                     ", \"complete\": " + (origin.complete ? "true" : "false") +
                     ", \"missing_frames\": [";
  for (size_t i = 0; i < origin.missing_frames.size(); ++i) {
    json += (i ? ", " : "") + std::to_string(origin.missing_frames[i]);
  }
  json += "]";
  if (!origin.complete) {
    json += ", \"warning\": " + json_string("INCOMPLETE SCAN: missing frames " + missing +
                                            "; the fit saw only the frames that arrived");
  }
  json += "},\n  \"model\": " + json_string(options.model_path) + ",\n  \"roi\": ";
  if (options.roi.empty()) {
    json += "\"all\"";
  } else {
    json += "[";
    for (size_t i = 0; i < options.roi.size(); ++i)
      json += (i ? ", " : "") + json_string(options.roi[i]);
    json += "]";
  }
  json += ",\n  \"fit\": {\"file\": " + json_string(options.template_path) +
          ", \"triangles\": " + std::to_string(outcome.triangles) +
          ",\n    \"transform\": {\"scale\": " + json_number(r.transform.scale) +
          ", \"rotation\": " + json_array(r.transform.rotation, 9) +
          ", \"translation_mm\": " + json_array(r.transform.translation, 3) + "}" +
          ",\n    \"iterations\": " + std::to_string(r.iterations) +
          ", \"converged\": " + std::to_string(r.converged) +
          ", \"energy_mm2\": " + json_number(r.energy) +
          ", \"mahalanobis\": " + json_number(r.mahalanobis) +
          ", \"max_mahalanobis\": " + json_number(r.max_mahalanobis) +
          ", \"verdict\": " + json_string(verdict_name(r.verdict)) +
          ", \"noise_sd_mm\": " + json_number(r.noise_sd_mm) +
          ",\n    \"model_to_target\": " + distances_json(r.model_to_target) +
          ",\n    \"target_to_model\": " + distances_json(r.target_to_model) +
          ",\n    \"average_symmetric_mm\": " + json_number(r.average_symmetric) +
          ", \"rms_symmetric_mm\": " + json_number(r.rms_symmetric) +
          ", \"max_symmetric_mm\": " + json_number(r.max_symmetric) + ",\n    \"weights\": [";
  for (size_t k = 0; k < outcome.weights.size(); ++k)
    json += (k ? ", " : "") + json_number(outcome.weights[k]);
  json += "]},\n  \"outputs\": " + set.outputs_json() + "\n}\n";
  set.report("--out", options.report_path, std::move(json));
  std::string set_error;
  if (!set.write(&set_error)) return fail(error, SSM_ERROR_IO, "%s", set_error.c_str());
  std::fprintf(prompts,
               "fitted the model in %u iterations: scan -> template mean %.3f mm, template -> scan "
               "mean %.3f mm; wrote %s and %s\n",
               r.iterations, r.target_to_model.mean, r.model_to_target.mean,
               options.template_path.c_str(), options.report_path.c_str());
  if (!origin.complete) {
    std::fprintf(prompts,
                 "WARNING: the template was fitted to an INCOMPLETE scan (missing frames %s)\n",
                 missing.c_str());
  }
  return SSM_OK;
}

}  // namespace ssmhost
