// The one last step of a session. When libssm gains ssm_template_from_measurements (issue 7),
// this is the only function that changes: open the model, call it with the three values, write
// the template mesh and the report atomically, log the result.
#include "session.h"

namespace ssmhost {

ssm_status finish_session(const SessionOptions& options, const SessionResult& result,
                          AuditLog* audit, Error* error) {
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
  json += "\n  },\n  \"tolerance_mm\": " + json_number(options.tolerance_mm) +
          ",\n  \"template\": null,\n  \"template_status\": " +
          json_string("not computed: libssm has no ssm_template_from_measurements yet (issue 7)") + "\n}\n";
  const ssm_status s = write_file_atomic(options.output_path, json, error);
  JsonLine line;
  line.field("event", "session_result").field("status", ssm_status_name(s)).field("output", options.output_path);
  for (size_t m = 0; m < kMeasurements.size(); ++m) line.field(kMeasurements[m].key, result.measurements[m].value_mm);
  line.field("template", "missing: ssm_template_from_measurements not in the C ABI yet");
  Error log_error;
  const ssm_status logged = audit->append(line, &log_error);
  if (s != SSM_OK) return s;
  if (logged != SSM_OK) {
    if (error != nullptr) *error = log_error;
    return logged;
  }
  return SSM_OK;
}

}  // namespace ssmhost
