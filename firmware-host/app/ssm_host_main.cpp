// ssm-host: the operating-room session program. Takes the configured cranial measurements (the
// thesis's three, or any registry set with --measure) from an allowlisted caliper whose
// instrument is allowed for each, or typed (the tape; any value in a session without a caliper),
// two agreeing readings each, logs everything to an append-only audit log and writes the
// accepted values and the cranial template (head frame by default) atomically; or takes one scan
// (scanner or vendor file) and fits the model to it.
#include "../../tools/common/output_paths.h"
#include "scan_session.h"
#include "session.h"

#include <unistd.h>

#include <climits>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "common/argument_parser.h"
#include "common/regular_file.h"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;
constexpr int kExitDeclined = 3;

// The registry's measurements (the C ABI's), one a line, for the help text.
std::string registry_names() {
  size_t count = 0;
  (void)ssm_measurement_count(&count);
  std::string names;
  for (size_t i = 0; i < count; ++i) {
    ssm_measurement_info info{};
    info.struct_size = sizeof info;
    if (ssm_measurement_describe(static_cast<int32_t>(i), &info) != SSM_OK) continue;
    names += std::string("                       ") + info.name + " (" + info.abbreviation + ", " +
             info.instrument_name + ")\n";
  }
  return names;
}

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssm-host [options]                 the measurement session\n"
      "       ssm-host --scan --allowlist FILE [scan options]\n"
      "       ssm-host --scan-import FILE [scan options]\n"
      "  --allowlist FILE   devices to use (lines '<driver> <hid|usb> <vid>:<pid> [serial]',\n"
      "                     driver wedge|digimatic|itn|scanner, or 'opto serial <tty path>\n"
      "                     [baud=N] [request=?|PRI] [unit=mm|in] [ident=CMD|none]';\n"
      "                     a caliper line may end in\n"
      "                     instrument=spreading_caliper[,sliding_caliper], default\n"
      "                     both); the first caliper entry is used. Without it,\n"
      "                     readings are typed in.\n"
      "  --measure NAME[:SD][,NAME[:SD]...]  what the session measures, in order: two or\n"
      "                     more registry measurements:\n"
      "%s"
      "                     SD the reading SD in mm given to the template (default the\n"
      "                     registry's); default the thesis's three (porion_width,\n"
      "                     nasion_occiput, vertex_height). Tape measurements are typed;\n"
      "                     caliper ones come from the caliper (typed without one).\n"
      "  --frame head|model the template STL in the head frame of its landmarks\n"
      "                     (default; origin the porion midpoint, x lateral, y forward,\n"
      "                     z up) or the model frame\n"
      "  --script FILE|-    non-interactive: typed readings come from FILE (or stdin), no\n"
      "                     confirmation question; for automation and tests\n"
      "  --out FILE         report JSON (default measurements.json; scan-fit.json in scan mode)\n"
      "  --model FILE.ssm   the shape model; default, the shipped infant neurocranium,\n"
      "                     found in $SSM_MODEL_PATH, then <program>/../share/ssmkit/models:\n"
      "                     %s\n"
      "  --no-template      measurements only (or the scan's cloud only): no model, no template\n"
      "  --template-out FILE  the template mesh, binary STL (default template.stl;\n"
      "                     scan-template.stl in scan mode)\n"
      "  --audit FILE       append-only JSON-lines audit log (default ssm-host-audit.jsonl)\n"
      "  --age-months N, --sex F|M  the child's age (whole months 1..24) and sex: the\n"
      "                     report gives the template's head circumference against the\n"
      "                     WHO 2006 centiles (both or neither)\n"
      "  --tolerance MM     agreement tolerance (default 1)\n"
      "  --readings N       agreeing readings per measurement (default 2, at least 2)\n"
      "  --timeout-ms N     wait per reading (default 60000; 10000 with --script)\n"
      "  --range KEY=MIN:MAX  plausibility bounds in mm for a measurement of the session\n"
      "                     (its registry name; width_auditory_canals for porion_width)\n"
      "Scan mode (instead of the measurement session): the cloud is written, then the model is\n"
      "fitted to it (C ABI ssm_fit_surface). The scan must be in the model's frame, roughly:\n"
      "head facing as the model's (no registration is done here).\n"
      "  --scan             capture one scan from the allowlist's scanner entry\n"
      "  --scan-import FILE take the scan from a vendor export (PLY, STL, OBJ) instead\n"
      "  --scan-out FILE    point cloud, ASCII PLY (default scan.ply)\n"
      "  --allow-gaps       keep a scan with missing frames (flagged in files and log)\n"
      "  --normals          ask the scanner for normals\n"
      "  --scan-id N        scan id sent with START (default 1)\n"
      "  --frame-timeout-ms N  silence that ends a capture (default 2000)\n"
      "  --roi R1,R2,...    fit only these model regions (union; e.g. the unaffected ones)\n"
      "  --max-scan-points N  larger scans are refused (default %u)\n"
      "  --fit-max-iterations N  Gauss-Newton steps of the fit (default: the kernel's, 60)\n"
      "Exit: 0 written, 1 session failed, 2 usage, 3 operator declined.\n",
      registry_names().c_str(), ssmhost::default_model_path().c_str(),
      ssmhost::kDefaultMaxScanPoints);
}

// A --range bound; the error names the option and the text.
bool parse_mm(const char* option, const std::string& text, double min, double max,
              ssmtools::Interval interval, double* out) {
  std::string error;
  if (!ssmtools::parse_decimal_double(text, min, max, option, out, &error, interval)) {
    std::fprintf(stderr, "ssm-host: %s\n", error.c_str());
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ssmhost;
  SessionOptions options;
  std::string allowlist, script, audit_path = "ssm-host-audit.jsonl";
  bool script_mode = false;
  bool timeout_set = false;
  bool scan_mode = false;
  ScanSessionOptions scan_options;
  std::string scan_import;
  bool out_set = false, template_out_set = false, no_template = false, model_set = false;
  std::vector<std::string> measure_items;  // --measure, in order
  std::vector<std::string> ranges;         // --range, applied to the set once it is known
  ssmtools::ArgumentParser parser;
  parser.flag("--scan", &scan_mode);
  parser.value("--scan-out", &scan_options.output_path);
  parser.value("--scan-import", &scan_import);
  parser.flag("--allow-gaps", &scan_options.capture.assembly.allow_gaps);
  parser.flag("--normals", &scan_options.capture.normals);
  parser.whole("--scan-id", 0, UINT32_MAX, &scan_options.capture.scan_id);
  parser.whole("--frame-timeout-ms", 1, INT_MAX, &scan_options.capture.frame_timeout_ms);
  parser.value("--allowlist", &allowlist);
  parser.custom("--script", [&](const char* text, std::string*) {
    script = text;
    script_mode = true;
    return true;
  });
  parser.custom("--model", [&](const char* text, std::string*) {
    options.model_path = text;
    model_set = true;
    return true;
  });
  parser.flag("--no-template", &no_template);
  parser.custom("--template-out", [&](const char* text, std::string*) {
    options.template_path = text;
    template_out_set = true;
    return true;
  });
  parser.custom("--out", [&](const char* text, std::string*) {
    options.output_path = text;
    out_set = true;
    return true;
  });
  parser.custom("--roi", [&](const char* text, std::string* error) {
    const std::string list = text;
    size_t start = 0;
    for (;;) {
      const size_t comma = list.find(',', start);
      scan_options.fit.roi.push_back(
          list.substr(start, comma == std::string::npos ? comma : comma - start));
      if (scan_options.fit.roi.back().empty()) {
        *error = "--roi wants region names separated by commas";
        return false;
      }
      if (comma == std::string::npos) return true;
      start = comma + 1;
    }
  });
  parser.whole("--max-scan-points", 1, 100000000, &scan_options.fit.max_points);
  parser.whole("--fit-max-iterations", 1, 10000, &scan_options.fit.max_iterations);
  parser.value("--audit", &audit_path);
  parser.number("--tolerance", 0, ssmtools::kNoBound, &options.tolerance_mm,
                ssmtools::Interval::kOpenBelow);
  parser.whole("--readings", 2, 10, &options.readings_required);
  parser.custom("--timeout-ms", [&](const char* text, std::string* error) {
    timeout_set = true;
    return ssmtools::parse_decimal_uint_as(text, 1, INT_MAX, "--timeout-ms",
                                           &options.read_timeout_ms, error);
  });
  parser.custom("--range", [&](const char* text, std::string*) {
    ranges.push_back(text);  // applied to the measurement set once it is known
    return true;
  });
  parser.custom("--measure", [&](const char* text, std::string* error) {
    const std::string list = text;
    size_t start = 0;
    for (;;) {
      const size_t comma = list.find(',', start);
      const size_t length = comma == std::string::npos ? comma : comma - start;
      measure_items.push_back(list.substr(start, length));
      if (measure_items.back().empty()) {
        *error = "--measure wants registry names separated by commas";
        return false;
      }
      if (comma == std::string::npos) return true;
      start = comma + 1;
    }
  });
  parser.whole("--age-months", 1, 24, &options.age_months);
  parser.custom("--sex", [&](const char* text, std::string* error) {
    const std::string sex = text;
    if (sex != "F" && sex != "M") {
      *error = "--sex '" + sex + "': expected F or M";
      return false;
    }
    options.sex = sex[0];
    return true;
  });
  parser.custom("--frame", [&](const char* text, std::string* error) {
    const std::string frame = text;
    if (frame != "head" && frame != "model") {
      *error = "--frame '" + frame + "': expected head or model";
      return false;
    }
    options.head_frame = frame == "head";
    return true;
  });
  parser.unknown_word("or incomplete option");
  parser.missing_value_is_unknown();
  switch (parser.parse_or_report("ssm-host", argc - 1, argv + 1)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError:
      if (parser.stopped_at_unknown()) usage(stderr);
      return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (!measure_items.empty()) {
    Error set_error;
    if (measurement_set_from_names(measure_items, &options.measurements, &set_error) != SSM_OK) {
      std::fprintf(stderr, "ssm-host: %s\n", set_error.message.c_str());
      return kExitUsage;
    }
  }
  for (const std::string& spec : ranges) {
    const size_t eq = spec.find('='), colon = spec.find(':');
    bool ok = eq != std::string::npos && colon != std::string::npos && colon > eq;
    const int m = ok ? find_session_measurement(options.measurements, spec.substr(0, eq)) : -1;
    double lo = 0, hi = 0;
    if (m >= 0) {
      const std::string name = "--range " + spec.substr(0, eq);
      if (!parse_mm((name + " MIN").c_str(), spec.substr(eq + 1, colon - eq - 1),
                    -ssmtools::kNoBound, ssmtools::kNoBound, ssmtools::Interval::kClosed, &lo) ||
          !parse_mm((name + " MAX").c_str(), spec.substr(colon + 1), -ssmtools::kNoBound,
                    ssmtools::kNoBound, ssmtools::Interval::kClosed, &hi)) {
        return kExitUsage;
      }
    }
    ok = ok && m >= 0 && lo < hi;
    if (!ok) {
      std::fprintf(stderr,
                   "ssm-host: --range wants KEY=MIN:MAX with a measurement of the "
                   "session, MIN < MAX\n");
      return kExitUsage;
    }
    options.measurements[static_cast<size_t>(m)].min_mm = lo;
    options.measurements[static_cast<size_t>(m)].max_mm = hi;
  }
  if (script_mode) {
    options.confirm = false;
    if (!timeout_set) options.read_timeout_ms = 10000;
    options.reconnect_wait_ms = 200;
    options.reconnect_timeout_ms = 10000;
  }

  if ((options.age_months >= 0) != (options.sex != 0)) {
    std::fprintf(stderr, "ssm-host: --age-months and --sex go together\n");
    return kExitUsage;
  }
  if (no_template && model_set) {
    std::fprintf(stderr, "ssm-host: --no-template and --model exclude each other\n");
    return kExitUsage;
  }
  if (!no_template && !model_set) {
    std::string error;
    const std::string found = ssmtools::default_model_path(&error);
    if (found.empty()) {
      std::fprintf(stderr, "ssm-host: %s\n", error.c_str());
      return kExitFailed;
    }
    options.model_path = found;
  }
  const bool scanning = scan_mode || !scan_import.empty();
  if (scanning && options.age_months >= 0) {
    std::fprintf(stderr,
                 "ssm-host: --age-months and --sex are for the measurement session (the scan "
                 "fit reports no head indices)\n");
    return kExitUsage;
  }
  if (!scanning && !scan_options.fit.roi.empty()) {
    std::fprintf(stderr, "ssm-host: --roi is for scan mode (--scan, --scan-import)\n");
    return kExitUsage;
  }
  if (no_template) options.model_path.clear();
  scan_options.fit.enabled = !no_template;
  scan_options.fit.model_path = options.model_path;
  if (template_out_set) scan_options.fit.template_path = options.template_path;
  if (out_set) scan_options.fit.report_path = options.output_path;

  {
    // No output may be another output or an input (by identity: ./F, links), checked before
    // the audit log is opened: nothing is written when they collide.
    ssm_tools::PathUses paths;
    paths.input("--allowlist", allowlist);
    if (script_mode && script != "-") paths.input("--script", script);
    if (!options.model_path.empty()) paths.input("--model", options.model_path);
    paths.input("--scan-import", scan_import);
    paths.output("--audit", audit_path);
    if (scanning) {
      paths.output("--scan-out", scan_options.output_path);
      if (scan_options.fit.enabled) paths.output("--template-out", scan_options.fit.template_path);
      if (scan_options.fit.enabled) paths.output("--out", scan_options.fit.report_path);
    } else {
      if (!options.model_path.empty()) paths.output("--template-out", options.template_path);
      paths.output("--out", options.output_path);
    }
    if (!ssm_tools::paths_are_distinct("ssm-host", paths)) return kExitUsage;
  }

  Error error;
  AuditLog audit;
  if (audit.open(audit_path, &error) != SSM_OK) {
    std::fprintf(stderr, "ssm-host: %s\n", error.message.c_str());
    return kExitFailed;
  }
  if (!audit.repair_note().empty())
    std::fprintf(stderr, "ssm-host: warning: %s\n", audit.repair_note().c_str());

  if (!scan_import.empty()) {
    if (run_import_session(scan_import.c_str(), scan_options, &audit, stderr, &error) != SSM_OK) {
      std::fprintf(stderr, "ssm-host: %s: %s\n", ssm_status_name(error.status),
                   error.message.c_str());
      return kExitFailed;
    }
    return kExitOk;
  }
  if (scan_mode) {
    std::vector<AllowEntry> entries;
    if (allowlist.empty() || read_allowlist_file(allowlist.c_str(), &entries, &error) != SSM_OK) {
      std::fprintf(stderr, "ssm-host: --scan needs --allowlist with a scanner entry%s%s\n",
                   error.message.empty() ? "" : ": ", error.message.c_str());
      return kExitUsage;
    }
    for (const AllowEntry& e : entries) {
      if (e.driver != DriverKind::kScanner) continue;
      const ssm_status s = run_scan_session(scan_options, e, &audit, stderr, &error);
      if (s != SSM_OK) {
        std::fprintf(stderr, "ssm-host: %s: %s\n", ssm_status_name(s), error.message.c_str());
        return kExitFailed;
      }
      return kExitOk;
    }
    std::fprintf(stderr, "ssm-host: %s names no scanner\n", allowlist.c_str());
    return kExitUsage;
  }

  std::unique_ptr<ReadingSource> caliper;
  FILE* script_file = nullptr;
  if (!allowlist.empty()) {
    std::vector<AllowEntry> entries;
    if (read_allowlist_file(allowlist.c_str(), &entries, &error) != SSM_OK) {
      std::fprintf(stderr, "ssm-host: %s\n", error.message.c_str());
      return kExitUsage;
    }
    for (const AllowEntry& e : entries) {
      if (!caliper && e.driver != DriverKind::kScanner) {
        caliper = make_caliper(e, &audit_device_event, &audit);
      }
    }
    if (!caliper) {
      std::fprintf(stderr, "ssm-host: %s names no caliper\n", allowlist.c_str());
      return kExitUsage;
    }
  }
  // Typed input: every reading in typed mode; with a caliper, the tape's values.
  if (script_mode && script != "-") {
    std::string why;
    script_file = ssmtools::fopen_regular_file(script.c_str(), "r", &why);
    if (script_file == nullptr) {
      std::fprintf(stderr, "ssm-host: script %s\n", why.c_str());
      return kExitUsage;
    }
  }
  TypedSource keyboard(script_file ? script_file : stdin);

  SessionResult result;
  const ssm_status s =
      run_session(options, caliper.get(), &keyboard, &audit, stderr, stdin, &result, &error);
  if (script_file != nullptr) std::fclose(script_file);
  if (s != SSM_OK) {
    std::fprintf(stderr, "ssm-host: %s: %s\n", ssm_status_name(s), error.message.c_str());
    return s == SSM_ERROR_INVALID_ARGUMENT ? kExitDeclined : kExitFailed;
  }
  if (options.model_path.empty()) {
    std::printf("wrote %s (no template: --no-template)\n", options.output_path.c_str());
  } else {
    std::printf("wrote %s and %s\n", options.template_path.c_str(), options.output_path.c_str());
  }
  return kExitOk;
}
