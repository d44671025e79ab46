// The operating-room session: the configured measurements in order, each from at least two
// agreeing readings, every reading and decision in the audit log, then one final call
// (finish_session, session_finish.cpp) that turns the accepted values into the output.
#pragma once

#include "audit_log.h"
#include "calipers.h"
#include "kernel_model.h"

#include <cstdio>
#include <string>
#include <vector>

namespace ssmhost {

// One measurement the session asks for: a registry entry (ssm_measurement_describe) with the
// host's plausibility bounds and the reading SD the template is given.
struct SessionMeasurement {
  int32_t id = 0;      // registry id
  std::string name;    // registry name: the audit log's "measurement"
  std::string key;     // the report's key (the registry name; porion_width keeps the
                       // report's v1 name width_auditory_canals)
  std::string prompt;  // what the operator is asked for
  ssm_instrument instrument = SSM_INSTRUMENT_SPREADING_CALIPER;
  std::string instrument_name;  // "spreading_caliper", "sliding_caliper", "tape"
  uint32_t version = 0;         // of the registry's definition on the model
  double min_mm = 0.0;          // plausibility bounds: catch slips, unit mix-ups, a caliper left
  double max_mm = 0.0;          // closed; they are not clinical norms
  double sd_mm = 0.0;           // the reading SD given to the template
};

// The default set: the three distances of the cranial template (thesis, sec. 6: width between
// the entries of the auditory canals, nasion to occiput, vertex above the midpoint of the
// auditory canals), with the thesis solver's reading SD (ssm_template_options_default), so the
// template is the one `ssmkit template --width --length --height` makes.
std::vector<SessionMeasurement> thesis_measurement_set();

// A set from registry names, each "NAME" or "NAME:SD" (SD in mm; default the registry's reading
// SD), looked up with ssm_measurement_find: at least two, none twice. An unknown name is refused
// by name with the registry's names (SSM_ERROR_NOT_FOUND); a bad SD or a repeated or missing
// name: SSM_ERROR_INVALID_ARGUMENT.
ssm_status measurement_set_from_names(const std::vector<std::string>& items,
                                      std::vector<SessionMeasurement>* out, Error* error);

// The index in `set` of the measurement a --range KEY names (its registry name or report key),
// or -1.
int find_session_measurement(const std::vector<SessionMeasurement>& set, const std::string& key);

struct SessionOptions {
  double tolerance_mm = 1.0;  // readings that form a measurement differ by at most this
  int readings_required = 2;  // agreeing readings per measurement
  int max_readings = 12;      // readings (accepted or not) per measurement before giving up
  int max_timeouts = 5;       // reading timeouts in a row before giving up
  int read_timeout_ms = 60000;
  int reconnect_wait_ms = 500;        // pause before looking for an unplugged caliper again
  int reconnect_timeout_ms = 120000;  // how long an unplugged caliper may stay away
  bool confirm = true;                // ask before using the values (off in --script mode)
  std::string output_path = "measurements.json";
  // .ssm with the cranial landmarks (porion_left/right, nasion, occiput); empty: measurements
  // only, no template (--no-template)
  std::string model_path = default_model_path();
  std::string template_path = "template.stl";
  // What is measured, in this order (--measure; default the thesis's three).
  std::vector<SessionMeasurement> measurements = thesis_measurement_set();
  // With a keyboard-wedge caliper, how long after each typed line the caliper is listened to:
  // a line it typed comes with its own report, and is then refused as typed.
  int wedge_echo_ms = 300;
  // The template STL in the head frame of its landmarks (origin the porion midpoint, x lateral,
  // y forward, z up; default) or in the model frame (--frame model).
  bool head_frame = true;
  // For the WHO 2006 head-circumference band of the template (--age-months, --sex): whole
  // months 1..24 and 'F' or 'M', both or neither (-1 and 0: not given).
  int age_months = -1;
  char sex = 0;
};

struct AcceptedMeasurement {
  double value_mm = 0.0;          // mean of the agreeing readings
  std::vector<Reading> readings;  // the agreeing readings
  std::string source;             // the device id the readings came from, or "typed"
};

struct SessionResult {
  std::vector<AcceptedMeasurement> measurements;  // in the order of options.measurements
  bool confirmed = false;
};

// Runs the session. `caliper` (may be null: typed mode) is the allowlisted instrument;
// `keyboard` (may be null) the typed input. Each measurement is read from the caliper when the
// caliper's instruments (allowlist `instrument=`) include the measurement's registry
// instrument; from the keyboard when it is a tape measurement, or when there is no caliper (a
// site that types what it reads). Anything else is refused before the first reading, naming
// the measurement and the device (SSM_ERROR_UNSUPPORTED, logged as `measurement_refused`). A
// typed line that arrives with a reading of a keyboard-wedge caliper (which types into the same
// terminal) is refused as the caliper's, naming the measurement and the device.
// `prompts` gets the operator's prompts (stderr / terminal); `confirm_in` answers the final
// "use these values?" (ignored when options.confirm is false).
// Exit conditions: SSM_OK (output written), SSM_ERROR_TIMEOUT / DISCONNECTED / NOT_FOUND / IO
// (no usable readings), SSM_ERROR_NOT_CONVERGED (readings never agreed), SSM_ERROR_INVALID_ARGUMENT
// (operator declined), SSM_ERROR_UNSUPPORTED (no allowed instrument for a measurement).
ssm_status run_session(const SessionOptions& options, ReadingSource* caliper,
                       ReadingSource* keyboard, AuditLog* audit, FILE* prompts, FILE* confirm_in,
                       SessionResult* result, Error* error);
// One source: a keyboard (TypedSource) is typed mode, anything else the caliper.
ssm_status run_session(const SessionOptions& options, ReadingSource* source, AuditLog* audit,
                       FILE* prompts, FILE* confirm_in, SessionResult* result, Error* error);

// The single last step (session_finish.cpp): accepted measurements -> unless model_path is
// empty, the template (ssm_template_from_measurement_set) as binary STL in the frame
// options.head_frame names; always the report JSON.
ssm_status finish_session(const SessionOptions& options, const SessionResult& result,
                          AuditLog* audit, Error* error);

// A device-layer log hook that writes device events into an AuditLog (user = AuditLog*).
void audit_device_event(void* user, const char* event, const DeviceInfo& info, const char* detail);

}  // namespace ssmhost
