#include "session.h"

#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "common/number_parse.h"

namespace ssmhost {
namespace {

void sleep_ms(int ms) {
  timespec ts{ms / 1000, (ms % 1000) * 1000000L};
  nanosleep(&ts, nullptr);
}

ssm_status log_line(AuditLog* audit, const JsonLine& line, Error* error) {
  return audit->append(line, error);
}

// A reading's record: the measurement by its registry name and definition version, the
// instrument it is, how it was entered (typed at the keyboard or from the device), the device.
JsonLine reading_line(const SessionMeasurement& m, const Reading& r, bool typed, ssm_status status,
                      const char* decision, const std::string& detail) {
  JsonLine line;
  line.field("event", "reading")
      .field("measurement", m.name)
      .field("definition_version", static_cast<long long>(m.version))
      .field("instrument", m.instrument_name)
      .field("entry", typed ? "typed" : "device")
      .field("sd_mm", m.sd_mm)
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

// The registry's entry `id` (ssm_measurement_describe) as a session measurement with the host's
// plausibility bounds for it.
ssm_status describe(int32_t id, SessionMeasurement* out, Error* error) {
  ssm_measurement_info info{};
  info.struct_size = sizeof info;
  const ssm_status s = ssm_measurement_describe(id, &info);
  if (s != SSM_OK) return fail(error, s, "registry measurement %d: %s", id, ssm_status_name(s));
  out->id = id;
  out->name = info.name;
  out->key = out->name;
  out->instrument = info.instrument;
  out->instrument_name = info.instrument_name;
  out->version = info.version;
  out->sd_mm = info.reading_sd_mm;
  out->prompt = std::string(info.abbreviation) + ", " + info.anatomical;
  // Sanity bounds (mm) against slips and unit mix-ups (a circumference typed in cm, a caliper
  // left closed), chosen for this program, wider than the kernel's accepted ranges; a
  // measurement the host has no bounds for gets the registry's accepted range.
  struct Bounds {
    int32_t id;
    const char* key;
    const char* prompt;
    double min_mm, max_mm;
  };
  static constexpr Bounds kBounds[] = {
      {SSM_MEASUREMENT_PORION_WIDTH, "width_auditory_canals",
       "width between the entries of the auditory canals", 60.0, 200.0},
      {SSM_MEASUREMENT_NASION_OCCIPUT, nullptr, "distance from nasion to occiput", 80.0, 260.0},
      {SSM_MEASUREMENT_VERTEX_HEIGHT, nullptr,
       "height of the vertex above the midpoint between the auditory canals", 50.0, 200.0},
      {SSM_MEASUREMENT_HEAD_BREADTH, nullptr, "maximum head breadth (eu-eu)", 60.0, 200.0},
      {SSM_MEASUREMENT_HEAD_LENGTH, nullptr, "maximum head length (g-op)", 80.0, 260.0},
      {SSM_MEASUREMENT_HEAD_CIRCUMFERENCE, nullptr,
       "occipitofrontal head circumference with the tape", 200.0, 700.0},
  };
  out->min_mm = info.min_mm;
  out->max_mm = info.max_mm;
  for (const Bounds& b : kBounds) {
    if (b.id != id) continue;
    if (b.key != nullptr) out->key = b.key;
    out->prompt = b.prompt;
    out->min_mm = b.min_mm;
    out->max_mm = b.max_mm;
  }
  return SSM_OK;
}

// Who may give a reading for `m`: the caliper when its allowlisted instruments include m's, the
// keyboard for the tape or when there is no caliper. Null, with *why, when nobody may.
ReadingSource* source_for(const SessionMeasurement& m, ReadingSource* caliper,
                          ReadingSource* keyboard, std::string* why) {
  if (caliper != nullptr && (caliper->instruments() & instrument_bit(m.instrument)) != 0)
    return caliper;
  const bool typed_ok = m.instrument == SSM_INSTRUMENT_TAPE || caliper == nullptr;
  if (keyboard != nullptr && typed_ok) return keyboard;
  if (caliper != nullptr) {
    *why = m.name + " is a " + m.instrument_name + " measurement and the caliper " +
           caliper->device() + " (" + caliper->name() + ") is allowed for " +
           instrument_list(caliper->instruments()) + " only" +
           (m.instrument == SSM_INSTRUMENT_TAPE
                ? "; a tape value is typed, and there is no keyboard input"
                : "; typed entry is for the tape");
  } else {
    *why = m.name + " (" + m.instrument_name + ") has no input: neither a caliper nor typed entry";
  }
  return nullptr;
}

}  // namespace

std::vector<SessionMeasurement> thesis_measurement_set() {
  std::vector<SessionMeasurement> set(3);
  ssm_template_options thesis;
  (void)ssm_template_options_default(&thesis);
  for (int32_t id = 0; id < 3; ++id) {
    (void)describe(id, &set[static_cast<size_t>(id)], nullptr);  // ids 0..2 always exist
    set[static_cast<size_t>(id)].sd_mm = thesis.measurement_sd_mm;
  }
  return set;
}

ssm_status measurement_set_from_names(const std::vector<std::string>& items,
                                      std::vector<SessionMeasurement>* out, Error* error) {
  out->clear();
  for (const std::string& item : items) {
    const size_t colon = item.find(':');
    const std::string name = item.substr(0, colon);
    int32_t id = -1;
    if (name.empty() || ssm_measurement_find(name.c_str(), &id) != SSM_OK) {
      size_t count = 0;
      (void)ssm_measurement_count(&count);
      std::string known;
      for (size_t i = 0; i < count; ++i) {
        ssm_measurement_info info{};
        info.struct_size = sizeof info;
        if (ssm_measurement_describe(static_cast<int32_t>(i), &info) == SSM_OK) {
          known += std::string(known.empty() ? "" : ", ") + info.name;
        }
      }
      return fail(error, SSM_ERROR_NOT_FOUND,
                  "--measure: unknown measurement '%s' (the registry has %s)", name.c_str(),
                  known.c_str());
    }
    SessionMeasurement m;
    ssm_status s = describe(id, &m, error);
    if (s != SSM_OK) return s;
    if (colon != std::string::npos) {
      std::string why;
      const std::string what = "--measure " + name + " SD";
      if (!ssmtools::parse_decimal_double(item.substr(colon + 1), 0, 100, what.c_str(), &m.sd_mm,
                                          &why, ssmtools::Interval::kOpenBelow)) {
        return fail(error, SSM_ERROR_INVALID_ARGUMENT, "%s", why.c_str());
      }
    }
    for (const SessionMeasurement& other : *out) {
      if (other.id == id)
        return fail(error, SSM_ERROR_INVALID_ARGUMENT, "--measure: %s is given twice",
                    name.c_str());
    }
    out->push_back(m);
  }
  if (out->size() < 2) {
    return fail(error, SSM_ERROR_INVALID_ARGUMENT,
                "--measure: a template needs two or more measurements, %zu given", out->size());
  }
  return SSM_OK;
}

int find_session_measurement(const std::vector<SessionMeasurement>& set, const std::string& key) {
  for (size_t i = 0; i < set.size(); ++i) {
    if (set[i].name == key || set[i].key == key) return static_cast<int>(i);
  }
  return -1;
}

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
  const bool typed = source != nullptr && source->keyboard();
  return run_session(options, typed ? nullptr : source, typed ? source : nullptr, audit, prompts,
                     confirm_in, result, error);
}

ssm_status run_session(const SessionOptions& options, ReadingSource* caliper,
                       ReadingSource* keyboard, AuditLog* audit, FILE* prompts, FILE* confirm_in,
                       SessionResult* result, Error* error) {
  if (options.readings_required < 2 || !(options.tolerance_mm > 0.0) ||
      !std::isfinite(options.tolerance_mm)) {
    return fail(error, SSM_ERROR_INVALID_ARGUMENT, "need >= 2 readings and a positive tolerance");
  }
  const std::vector<SessionMeasurement>& set = options.measurements;
  if (set.size() < 2)
    return fail(error, SSM_ERROR_INVALID_ARGUMENT, "a session needs two or more measurements");
  std::string names;
  for (const SessionMeasurement& m : set) names += (names.empty() ? "" : ",") + m.name;
  JsonLine start;
  start.field("event", "session_start")
      .field("source", caliper != nullptr    ? caliper->name()
                       : keyboard != nullptr ? keyboard->name()
                                             : "none")
      .field("measurements", names)
      .field("tolerance_mm", options.tolerance_mm)
      .field("readings_required", static_cast<long long>(options.readings_required));
  if (caliper != nullptr) {
    start.field("caliper", caliper->device())
        .field("caliper_instruments", instrument_list(caliper->instruments()));
  }
  ssm_status s = log_line(audit, start, error);
  if (s != SSM_OK) return s;

  // Every measurement has an allowed input before the first reading is taken: a session that
  // could not finish does not start.
  std::vector<ReadingSource*> sources(set.size());
  for (size_t m = 0; m < set.size(); ++m) {
    std::string why;
    sources[m] = source_for(set[m], caliper, keyboard, &why);
    if (sources[m] != nullptr) continue;
    JsonLine refused;
    refused.field("event", "measurement_refused")
        .field("measurement", set[m].name)
        .field("definition_version", static_cast<long long>(set[m].version))
        .field("instrument", set[m].instrument_name)
        .field("device", caliper != nullptr ? caliper->device() : std::string("none"))
        .field("device_instruments",
               caliper != nullptr ? instrument_list(caliper->instruments()) : std::string("none"))
        .field("decision", "refused")
        .field("detail", why);
    if ((s = log_line(audit, refused, error)) != SSM_OK) return s;
    return fail(error, SSM_ERROR_UNSUPPORTED, "%s", why.c_str());
  }

  result->measurements.assign(set.size(), AcceptedMeasurement{});
  for (size_t m = 0; m < set.size(); ++m) {
    const SessionMeasurement& spec = set[m];
    ReadingSource* source = sources[m];
    const bool typed = source->keyboard();
    std::vector<Reading> plausible;  // in order of arrival
    int readings = 0;
    int timeouts = 0;
    int64_t away_since_ns = 0;
    ssm_status last_fault = SSM_OK;
    bool done = false;
    std::fprintf(
        prompts,
        "\n[%zu/%zu] Measure the %s (mm, %s%s). %d agreeing readings needed (within %s mm).\n",
        m + 1, set.size(), spec.prompt.c_str(), spec.instrument_name.c_str(),
        typed && caliper != nullptr ? ", type the value" : "", options.readings_required,
        json_number(options.tolerance_mm).c_str());
    // A keyboard-wedge caliper types into the same terminal: what it typed before this prompt
    // is not the tape's value.
    if (typed && caliper != nullptr) source->flush_terminal();
    while (!done) {
      if (readings >= options.max_readings) {
        if ((s = log_line(audit,
                          JsonLine()
                              .field("event", "measurement_failed")
                              .field("measurement", spec.name)
                              .field("detail", "readings did not agree"),
                          error)) != SSM_OK)
          return s;
        return fail(error, SSM_ERROR_NOT_CONVERGED,
                    "%s: %d readings without %d agreeing within %s mm", spec.name.c_str(), readings,
                    options.readings_required, json_number(options.tolerance_mm).c_str());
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
          if ((s = log_line(audit,
                            JsonLine()
                                .field("event", "device_fault")
                                .field("measurement", spec.name)
                                .field("device", r.device)
                                .field("serial", r.serial)
                                .field("raw", r.raw)
                                .field("status", ssm_status_name(rs))
                                .field("decision", "no reading")
                                .field("detail", read_error.message),
                            error)) != SSM_OK)
            return s;
          std::fprintf(prompts, "\n  %s: %s\n", ssm_status_name(rs), read_error.message.c_str());
        }
        last_fault = rs;
        if (rs == SSM_ERROR_IO)
          return fail(error, rs, "%s: %s", spec.name.c_str(), read_error.message.c_str());
        if (gone) {
          if (away_since_ns == 0) away_since_ns = now_ns();
          if (now_ns() - away_since_ns >
              static_cast<int64_t>(options.reconnect_timeout_ms) * 1000000) {
            return fail(error, rs, "%s: device did not come back within %d ms: %s",
                        spec.name.c_str(), options.reconnect_timeout_ms,
                        read_error.message.c_str());
          }
          if (!repeat) std::fprintf(prompts, "  Reconnect the caliper; waiting.\n");
          sleep_ms(options.reconnect_wait_ms);
        } else if (++timeouts >= options.max_timeouts) {
          return fail(error, rs, "%s: %d timeouts in a row: %s", spec.name.c_str(), timeouts,
                      read_error.message.c_str());
        }
        continue;
      }
      timeouts = 0;
      away_since_ns = 0;
      last_fault = SSM_OK;
      ++readings;
      if (typed && caliper != nullptr && caliper->types_into_terminal()) {
        // A keyboard-wedge caliper types its values into the terminal too: a line typed while
        // it sends one is the caliper's, not the tape's (hidraw keeps the report queued, so it
        // is found after the line as well). Both are logged and neither is used.
        Reading echo;
        Error echo_error;
        const ssm_status es = caliper->next(options.wedge_echo_ms, &echo, &echo_error);
        const bool sent = es != SSM_ERROR_TIMEOUT && es != SSM_ERROR_DISCONNECTED &&
                          es != SSM_ERROR_NOT_FOUND && es != SSM_ERROR_IO;
        if (sent) {
          const std::string why = spec.name + " is typed (" + spec.instrument_name +
                                  "); the line came with a reading of the caliper " + echo.device +
                                  " (" + caliper->name() + "), which types into the terminal: " +
                                  "refused as the caliper's - type the tape's value by hand";
          s = log_line(audit, reading_line(spec, r, true, SSM_ERROR_UNSUPPORTED, "rejected", why),
                       error);
          if (s != SSM_OK) return s;
          s = log_line(audit,
                       reading_line(spec, echo, false, es == SSM_OK ? SSM_ERROR_UNSUPPORTED : es,
                                    "rejected", "a caliper reading during a typed measurement"),
                       error);
          if (s != SSM_OK) return s;
          std::fprintf(prompts, "\n  rejected: %s.\n", why.c_str());
          continue;
        }
      }
      if (rs != SSM_OK) {
        if ((s = log_line(audit, reading_line(spec, r, typed, rs, "rejected", read_error.message),
                          error)) != SSM_OK) {
          return s;
        }
        std::fprintf(prompts, "\n  rejected (%s): %s - measure again.\n", ssm_status_name(rs),
                     read_error.message.c_str());
        continue;
      }
      const double lo = spec.min_mm;
      const double hi = spec.max_mm;
      if (!(r.value_mm >= lo && r.value_mm <= hi)) {
        char why[128];
        std::snprintf(why, sizeof why, "%s mm is outside the plausible %s..%s mm",
                      json_number(r.value_mm).c_str(), json_number(lo).c_str(),
                      json_number(hi).c_str());
        s = log_line(audit, reading_line(spec, r, typed, SSM_ERROR_IMPLAUSIBLE, "rejected", why),
                     error);
        if (s != SSM_OK) return s;
        std::fprintf(prompts, "\n  rejected: %s - measure again.\n", why);
        continue;
      }
      plausible.push_back(r);
      // The last `readings_required` plausible readings must agree; older ones fall away, so a
      // slip is outvoted by measuring again rather than averaged in.
      const size_t need = static_cast<size_t>(options.readings_required);
      if (plausible.size() < need) {
        s = log_line(audit, reading_line(spec, r, typed, SSM_OK, "recorded", ""), error);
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
        std::snprintf(why, sizeof why, "last %zu readings span %.3f mm > tolerance %s mm", need,
                      hi_v - lo_v, json_number(options.tolerance_mm).c_str());
        s = log_line(audit, reading_line(spec, r, typed, SSM_OK, "disagrees", why), error);
        if (s != SSM_OK) return s;
        std::fprintf(prompts, "%s mm - %s; measure again.\n", json_number(r.value_mm).c_str(), why);
        continue;
      }
      AcceptedMeasurement& a = result->measurements[m];
      a.readings.assign(plausible.end() - static_cast<long>(need), plausible.end());
      a.value_mm = sum / static_cast<double>(need);
      a.source = typed ? std::string("typed") : r.device;
      s = log_line(audit, reading_line(spec, r, typed, SSM_OK, "agrees", ""), error);
      if (s != SSM_OK) return s;
      s = log_line(audit,
                   JsonLine()
                       .field("event", "measurement_accepted")
                       .field("measurement", spec.name)
                       .field("definition_version", static_cast<long long>(spec.version))
                       .field("instrument", spec.instrument_name)
                       .field("entry", typed ? "typed" : "device")
                       .field("device", a.source)
                       .field("value_mm", a.value_mm)
                       .field("sd_mm", spec.sd_mm)
                       .field("spread_mm", hi_v - lo_v)
                       .field("readings", static_cast<long long>(need)),
                   error);
      if (s != SSM_OK) return s;
      std::fprintf(prompts, "%s mm - accepted %s = %s mm\n", json_number(r.value_mm).c_str(),
                   spec.name.c_str(), json_number(a.value_mm).c_str());
      done = true;
    }
  }

  std::fprintf(prompts, "\nValues to use:\n");
  for (size_t m = 0; m < set.size(); ++m) {
    std::fprintf(prompts, "  %-24s %s mm\n", set[m].name.c_str(),
                 json_number(result->measurements[m].value_mm).c_str());
  }
  if (options.confirm) {
    std::fprintf(prompts, "Use these values? [y/N] ");
    std::fflush(prompts);
    // A keyboard-wedge caliper also types into the terminal; drop whatever it typed so that
    // only the answer typed now counts.
    if (confirm_in != nullptr && isatty(fileno(confirm_in))) tcflush(fileno(confirm_in), TCIFLUSH);
    char answer[16] = {};
    const bool yes = confirm_in != nullptr &&
                     std::fgets(answer, sizeof answer, confirm_in) != nullptr &&
                     (answer[0] == 'y' || answer[0] == 'Y');
    if ((s = log_line(audit,
                      JsonLine()
                          .field("event", "confirmation")
                          .field("decision", yes ? "confirmed" : "declined"),
                      error)) != SSM_OK)
      return s;
    if (!yes)
      return fail(error, SSM_ERROR_INVALID_ARGUMENT, "the operator did not confirm the values");
  }
  result->confirmed = true;
  return finish_session(options, *result, audit, error);
}

}  // namespace ssmhost
