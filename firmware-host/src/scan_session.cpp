#include "scan_session.h"

#include "cloud_import.h"
#include "session.h"

#include <cstring>

namespace ssmhost {

std::string scan_to_ply(const scanstream::Scan& scan, const std::vector<std::string>& comments) {
  const size_t n = scan.xyz.size() / 3;
  const bool normals = !scan.normals.empty();
  std::string out = "ply\nformat ascii 1.0\n";
  for (const std::string& c : comments) out += "comment " + c + "\n";
  out += "element vertex " + std::to_string(n) +
         "\nproperty float x\nproperty float y\nproperty float z\n";
  if (normals) out += "property float nx\nproperty float ny\nproperty float nz\n";
  out += "end_header\n";
  char buf[160];
  for (size_t i = 0; i < n; ++i) {
    // %.9g: a float32 reads back bit-exactly.
    int len = std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g", scan.xyz[3 * i], scan.xyz[3 * i + 1],
                            scan.xyz[3 * i + 2]);
    out.append(buf, static_cast<size_t>(len));
    if (normals) {
      len = std::snprintf(buf, sizeof buf, " %.9g %.9g %.9g", scan.normals[3 * i],
                          scan.normals[3 * i + 1], scan.normals[3 * i + 2]);
      out.append(buf, static_cast<size_t>(len));
    }
    out += "\n";
  }
  return out;
}

ssm_status run_scan_session(const ScanSessionOptions& options, const AllowEntry& scanner,
                            AuditLog* audit, FILE* prompts, Error* error) {
  Port port(scanner, &audit_device_event, audit);
  ssm_status s =
      audit->append(JsonLine()
                        .field("event", "scan_start")
                        .field("scan_id", static_cast<long long>(options.capture.scan_id))
                        .field("allow_gaps", options.capture.assembly.allow_gaps ? "yes" : "no"),
                    error);
  if (s != SSM_OK) return s;
  std::fprintf(prompts, "Scanning (scan id %u)...\n", options.capture.scan_id);
  scanstream::Scan scan;
  scanstream::AssemblyStats stats;
  Error capture_error;
  const ssm_status cs = scanner_capture(&port, options.capture, &scan, &stats, &capture_error);
  if (cs == SSM_OK) stats = scan.stats;
  std::string missing;
  for (size_t i = 0; i < scan.missing_frames.size(); ++i) {
    missing += (i ? "," : "") + std::to_string(scan.missing_frames[i]);
  }
  JsonLine result;
  result.field("event", "scan_result")
      .field("device", port.info().id())
      .field("serial", port.info().serial)
      .field("status", ssm_status_name(cs))
      .field("frames_accepted", static_cast<long long>(stats.frames_accepted))
      .field("duplicates", static_cast<long long>(stats.duplicates))
      .field("out_of_order", static_cast<long long>(stats.out_of_order))
      .field("corrupt", static_cast<long long>(stats.corrupt))
      .field("conflicts", static_cast<long long>(stats.conflicts))
      .field("points", static_cast<long long>(scan.xyz.size() / 3))
      .field("missing_frames", missing)
      .field("decision",
             cs != SSM_OK ? "refused" : (scan.complete ? "complete" : "incomplete, flagged"));
  if (cs != SSM_OK) result.field("detail", capture_error.message);
  s = audit->append(result, error);
  if (s != SSM_OK) return s;
  if (cs != SSM_OK) {
    if (error != nullptr) *error = capture_error;
    return cs;
  }
  std::vector<std::string> comments = {"ssm scanner stream v1, scanner " + port.info().id() +
                                       " serial " + port.info().serial};
  if (!scan.complete) {
    comments.push_back("INCOMPLETE SCAN: missing frames " + missing);
    std::fprintf(prompts,
                 "WARNING: scan incomplete, missing frames %s (kept because gaps are allowed)\n",
                 missing.c_str());
  }
  s = write_file_atomic(options.output_path, scan_to_ply(scan, comments), error);
  if (s != SSM_OK) return s;
  std::fprintf(prompts, "wrote %zu points to %s\n", scan.xyz.size() / 3,
               options.output_path.c_str());
  if (!options.fit.enabled) return SSM_OK;
  ScanOrigin origin;
  origin.source = "scanner";
  origin.detail = port.info().id() + " serial " + port.info().serial;
  origin.cloud_path = options.output_path;
  origin.complete = scan.complete;
  origin.missing_frames = scan.missing_frames;
  return fit_scan(options.fit, scan.xyz, origin, audit, prompts, error);
}

ssm_status run_import_session(const char* input_path, const ScanSessionOptions& options,
                              AuditLog* audit, FILE* prompts, Error* error) {
  PointCloud cloud;
  Error import_error;
  const ssm_status is = import_point_cloud(input_path, &cloud, &import_error);
  JsonLine line;
  line.field("event", "scan_import").field("file", input_path).field("status", ssm_status_name(is));
  if (is == SSM_OK) {
    line.field("format", cloud.format)
        .field("points", static_cast<long long>(cloud.xyz.size() / 3))
        .field("normals", cloud.normals.empty() ? "no" : "yes")
        .field("decision", "imported");
  } else {
    line.field("decision", "refused").field("detail", import_error.message);
  }
  ssm_status s = audit->append(line, error);
  if (s != SSM_OK) return s;
  if (is != SSM_OK) {
    if (error != nullptr) *error = import_error;
    return is;
  }
  scanstream::Scan scan;
  scan.xyz = std::move(cloud.xyz);
  scan.normals = std::move(cloud.normals);
  scan.complete = true;
  s = write_file_atomic(
      options.output_path,
      scan_to_ply(scan, {std::string("imported from ") + cloud.format + " file " + input_path}),
      error);
  if (s != SSM_OK) return s;
  std::fprintf(prompts, "imported %zu points from %s to %s\n", scan.xyz.size() / 3, input_path,
               options.output_path.c_str());
  if (!options.fit.enabled) return SSM_OK;
  ScanOrigin origin;
  origin.source = "import";
  origin.detail = std::string(cloud.format) + " file " + input_path;
  origin.cloud_path = options.output_path;
  return fit_scan(options.fit, scan.xyz, origin, audit, prompts, error);
}

}  // namespace ssmhost
