#include "session.h"

#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace ssmhost {
namespace {

void sleep_ms(int ms) {
  timespec ts{ms / 1000, (ms % 1000) * 1000000L};
  nanosleep(&ts, nullptr);
}

ssm_status log_line(AuditLog* audit, const JsonLine& line, Error* error) {
  return audit->append(line, error);
}

JsonLine reading_line(const char* measurement, const Reading& r, ssm_status status,
                      const char* decision, const std::string& detail) {
  JsonLine line;
  line.field("event", "reading")
      .field("measurement", measurement)
      .field("device", r.device)
      .field("serial", r.serial)
      .field("raw", r.raw);
  if (status == SSM_OK) {
    line.field("value_mm", r.value_mm);
  } else {
    line.raw_field("value_mm", "null");
  }
  line.field("status", ssm_status_name(status)).field("decision", decision);
  if (!detail.empty()) line.field("detail", detail);
  return line;
}

}  // namespace

void audit_device_event(void* user, const char* event, const DeviceInfo& info, const char* detail) {
  auto* audit = static_cast<AuditLog*>(user);
  JsonLine line;
  line.field("event", std::string("device_") + event)
      .field("device", info.id())
      .field("serial", info.serial)
      .field("product", info.product)
      .field("detail", detail ? detail : "");
  Error ignored;
  (void)audit->append(line, &ignored);  // a device event that cannot be logged changes nothing
}

ssm_status run_session(const SessionOptions& options, ReadingSource* source, AuditLog* audit,
                       FILE* prompts, FILE* confirm_in, SessionResult* result, Error* error) {
  if (options.readings_required < 2 || !(options.tolerance_mm > 0.0) || !std::isfinite(options.tolerance_mm)) {
    return fail(error, SSM_ERROR_INVALID_ARGUMENT, "need >= 2 readings and a positive tolerance");
  }
  ssm_status s = log_line(audit,
                          JsonLine()
                              .field("event", "session_start")
                              .field("source", source->name())
                              .field("tolerance_mm", options.tolerance_mm)
                              .field("readings_required", static_cast<long long>(options.readings_required)),
                          error);
  if (s != SSM_OK) return s;

  for (size_t m = 0; m < kMeasurements.size(); ++m) {
    const MeasurementSpec& spec = kMeasurements[m];
    std::vector<Reading> plausible;  // in order of arrival
    int readings = 0;
    int timeouts = 0;
    int64_t away_since_ns = 0;
    ssm_status last_fault = SSM_OK;
    bool done = false;
    std::fprintf(prompts, "\n[%zu/3] Measure the %s (mm). %d agreeing readings needed (within %s mm).\n",
                 m + 1, spec.prompt, options.readings_required, json_number(options.tolerance_mm).c_str());
    while (!done) {
      if (readings >= options.max_readings) {
        if ((s = log_line(audit, JsonLine().field("event", "measurement_failed").field("measurement", spec.key)
                            .field("detail", "readings did not agree"), error)) != SSM_OK) return s;
        return fail(error, SSM_ERROR_NOT_CONVERGED, "%s: %d readings without %d agreeing within %s mm",
                    spec.key, readings, options.readings_required, json_number(options.tolerance_mm).c_str());
      }
      std::fprintf(prompts, "  reading %zu> ", plausible.size() + 1);
      std::fflush(prompts);
      Reading r;
      Error read_error;
      const ssm_status rs = source->next(options.read_timeout_ms, &r, &read_error);
      const bool gone = rs == SSM_ERROR_DISCONNECTED || rs == SSM_ERROR_NOT_FOUND;
      if (rs == SSM_ERROR_TIMEOUT || gone || rs == SSM_ERROR_IO) {
        // No complete reading: a device or input fault, not a measurement. A partial frame
        // (digits without Enter, a reply without CR) is logged and never used. While a device
        // stays away only the first "not found" of the wait is logged.
        const bool repeat = rs == SSM_ERROR_NOT_FOUND && last_fault == SSM_ERROR_NOT_FOUND;
        if (!repeat) {
          if ((s = log_line(audit, JsonLine().field("event", "device_fault").field("measurement", spec.key)
                              .field("device", r.device).field("serial", r.serial).field("raw", r.raw)
                              .field("status", ssm_status_name(rs)).field("decision", "no reading")
                              .field("detail", read_error.message), error)) != SSM_OK) return s;
          std::fprintf(prompts, "\n  %s: %s\n", ssm_status_name(rs), read_error.message.c_str());
        }
        last_fault = rs;
        if (rs == SSM_ERROR_IO) return fail(error, rs, "%s: %s", spec.key, read_error.message.c_str());
        if (gone) {
          if (away_since_ns == 0) away_since_ns = now_ns();
          if (now_ns() - away_since_ns > static_cast<int64_t>(options.reconnect_timeout_ms) * 1000000) {
            return fail(error, rs, "%s: device did not come back within %d ms: %s", spec.key,
                        options.reconnect_timeout_ms, read_error.message.c_str());
          }
          if (!repeat) std::fprintf(prompts, "  Reconnect the caliper; waiting.\n");
          sleep_ms(options.reconnect_wait_ms);
        } else if (++timeouts >= options.max_timeouts) {
          return fail(error, rs, "%s: %d timeouts in a row: %s", spec.key, timeouts, read_error.message.c_str());
        }
        continue;
      }
      timeouts = 0;
      away_since_ns = 0;
      last_fault = SSM_OK;
      ++readings;
      if (rs != SSM_OK) {
        if ((s = log_line(audit, reading_line(spec.key, r, rs, "rejected", read_error.message), error)) != SSM_OK) return s;
        std::fprintf(prompts, "\n  rejected (%s): %s - measure again.\n", ssm_status_name(rs),
                     read_error.message.c_str());
        continue;
      }
      const double lo = options.min_mm[m];
      const double hi = options.max_mm[m];
      if (!(r.value_mm >= lo && r.value_mm <= hi)) {
        char why[128];
        std::snprintf(why, sizeof why, "%s mm is outside the plausible %s..%s mm", json_number(r.value_mm).c_str(),
                      json_number(lo).c_str(), json_number(hi).c_str());
        if ((s = log_line(audit, reading_line(spec.key, r, SSM_ERROR_IMPLAUSIBLE, "rejected", why), error)) != SSM_OK) return s;
        std::fprintf(prompts, "\n  rejected: %s - measure again.\n", why);
        continue;
      }
      plausible.push_back(r);
      // The last `readings_required` plausible readings must agree; older ones fall away, so a
      // slip is outvoted by measuring again rather than averaged in.
      const size_t need = static_cast<size_t>(options.readings_required);
      if (plausible.size() < need) {
        s = log_line(audit, reading_line(spec.key, r, SSM_OK, "recorded", ""), error);
        if (s != SSM_OK) return s;
        std::fprintf(prompts, "%s mm\n", json_number(r.value_mm).c_str());
        continue;
      }
      double lo_v = r.value_mm, hi_v = r.value_mm, sum = 0.0;
      for (size_t k = plausible.size() - need; k < plausible.size(); ++k) {
        lo_v = std::min(lo_v, plausible[k].value_mm);
        hi_v = std::max(hi_v, plausible[k].value_mm);
        sum += plausible[k].value_mm;
      }
      // A relative epsilon so that 100.1 and 101.1 (spread 1.0000000000000142 in binary) count
      // as the 1 mm they are.
      if (hi_v - lo_v > options.tolerance_mm * (1.0 + 1e-9)) {
        char why[160];
        std::snprintf(why, sizeof why, "last %zu readings span %.3f mm > tolerance %s mm", need, hi_v - lo_v,
                      json_number(options.tolerance_mm).c_str());
        s = log_line(audit, reading_line(spec.key, r, SSM_OK, "disagrees", why), error);
        if (s != SSM_OK) return s;
        std::fprintf(prompts, "%s mm - %s; measure again.\n", json_number(r.value_mm).c_str(), why);
        continue;
      }
      AcceptedMeasurement& a = result->measurements[m];
      a.readings.assign(plausible.end() - static_cast<long>(need), plausible.end());
      a.value_mm = sum / static_cast<double>(need);
      s = log_line(audit, reading_line(spec.key, r, SSM_OK, "agrees", ""), error);
      if (s != SSM_OK) return s;
      s = log_line(audit, JsonLine().field("event", "measurement_accepted").field("measurement", spec.key)
                              .field("value_mm", a.value_mm).field("spread_mm", hi_v - lo_v)
                              .field("readings", static_cast<long long>(need)), error);
      if (s != SSM_OK) return s;
      std::fprintf(prompts, "%s mm - accepted %s = %s mm\n", json_number(r.value_mm).c_str(), spec.key,
                   json_number(a.value_mm).c_str());
      done = true;
    }
  }

  std::fprintf(prompts, "\nValues to use:\n");
  for (size_t m = 0; m < kMeasurements.size(); ++m) {
    std::fprintf(prompts, "  %-24s %s mm\n", kMeasurements[m].key, json_number(result->measurements[m].value_mm).c_str());
  }
  if (options.confirm) {
    std::fprintf(prompts, "Use these values? [y/N] ");
    std::fflush(prompts);
    // A keyboard-wedge caliper also types into the terminal; drop whatever it typed so that
    // only the answer typed now counts.
    if (confirm_in != nullptr && isatty(fileno(confirm_in))) tcflush(fileno(confirm_in), TCIFLUSH);
    char answer[16] = {};
    const bool yes = confirm_in != nullptr && std::fgets(answer, sizeof answer, confirm_in) != nullptr &&
                     (answer[0] == 'y' || answer[0] == 'Y');
    if ((s = log_line(audit, JsonLine().field("event", "confirmation").field("decision", yes ? "confirmed" : "declined"), error)) != SSM_OK) return s;
    if (!yes) return fail(error, SSM_ERROR_INVALID_ARGUMENT, "the operator did not confirm the values");
  }
  result->confirmed = true;
  return finish_session(options, *result, audit, error);
}

}  // namespace ssmhost
