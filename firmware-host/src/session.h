// The operating-room session: three measurements in order, each from at least two agreeing
// readings, every reading and decision in the audit log, then one final call
// (finish_session, session_finish.cpp) that turns the accepted values into the output.
#pragma once

#include "audit_log.h"
#include "calipers.h"
#include "kernel_model.h"

#include <array>
#include <cstdio>

namespace ssmhost {

struct MeasurementSpec {
  const char* key;     // JSON key
  const char* prompt;  // what the operator is asked for
  double min_mm;       // plausibility bounds: catch slips, unit mix-ups, a caliper left closed;
  double max_mm;       // they are not clinical norms
};

// The three distances of the cranial template (thesis, sec. 6: width between the entries of
// the auditory canals, nasion to occiput, vertex above the midpoint of the auditory canals).
inline constexpr std::array<MeasurementSpec, 3> kMeasurements = {{
    {"width_auditory_canals", "width between the entries of the auditory canals", 60.0, 200.0},
    {"nasion_occiput", "distance from nasion to occiput", 80.0, 260.0},
    {"vertex_height", "height of the vertex above the midpoint between the auditory canals", 50.0, 200.0},
}};

struct SessionOptions {
  double tolerance_mm = 1.0;      // readings that form a measurement differ by at most this
  int readings_required = 2;      // agreeing readings per measurement
  int max_readings = 12;          // readings (accepted or not) per measurement before giving up
  int max_timeouts = 5;           // reading timeouts in a row before giving up
  int read_timeout_ms = 60000;
  int reconnect_wait_ms = 500;    // pause before looking for an unplugged caliper again
  int reconnect_timeout_ms = 120000;  // how long an unplugged caliper may stay away
  bool confirm = true;            // ask before using the values (off in --script mode)
  std::string output_path = "measurements.json";
  // .ssm with the cranial landmarks (porion_left/right, nasion, occiput); empty: measurements
  // only, no template (--no-template)
  std::string model_path = default_model_path();
  std::string template_path = "template.stl";
  std::array<double, 3> min_mm = {kMeasurements[0].min_mm, kMeasurements[1].min_mm, kMeasurements[2].min_mm};
  std::array<double, 3> max_mm = {kMeasurements[0].max_mm, kMeasurements[1].max_mm, kMeasurements[2].max_mm};
};

struct AcceptedMeasurement {
  double value_mm = 0.0;           // mean of the agreeing readings
  std::vector<Reading> readings;   // the agreeing readings
};

struct SessionResult {
  std::array<AcceptedMeasurement, 3> measurements;
  bool confirmed = false;
};

// Runs the session. `prompts` gets the operator's prompts (stderr / terminal); `confirm_in`
// answers the final "use these values?" (ignored when options.confirm is false).
// Exit conditions: SSM_OK (output written), SSM_ERROR_TIMEOUT / DISCONNECTED / NOT_FOUND / IO
// (no usable readings), SSM_ERROR_NOT_CONVERGED (readings never agreed), SSM_ERROR_INVALID_ARGUMENT
// (operator declined).
ssm_status run_session(const SessionOptions& options, ReadingSource* source, AuditLog* audit,
                       FILE* prompts, FILE* confirm_in, SessionResult* result, Error* error);

// The single last step (session_finish.cpp): accepted measurements -> unless model_path is
// empty, the template (ssm_template_from_measurements) as binary STL; always the report JSON.
ssm_status finish_session(const SessionOptions& options, const SessionResult& result,
                          AuditLog* audit, Error* error);

// A device-layer log hook that writes device events into an AuditLog (user = AuditLog*).
void audit_device_event(void* user, const char* event, const DeviceInfo& info, const char* detail);

}  // namespace ssmhost
