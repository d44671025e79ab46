// One scan from the scanner bridge into a point-cloud file (ASCII PLY), with every outcome in
// the audit log. A scan with missing frames is refused unless gaps are allowed, and then the
// file says so in its header and the log lists the missing frames. An accepted scan is then
// fitted (scan_fit.h) unless fitting is off.
#pragma once

#include "audit_log.h"
#include "scan_fit.h"
#include "scanner_device.h"

#include <cstdio>

namespace ssmhost {

struct ScanSessionOptions {
  CaptureOptions capture;
  std::string output_path = "scan.ply";
  ScanFitOptions fit;  // after the cloud is written: the model fitted to it
};

ssm_status run_scan_session(const ScanSessionOptions& options, const AllowEntry& scanner,
                            AuditLog* audit, FILE* prompts, Error* error);

// The same path for a file a vendor tool exported (PLY / STL / OBJ, see cloud_import.h): the
// points are read, logged, written out and fitted as the scan would be.
ssm_status run_import_session(const char* input_path, const ScanSessionOptions& options,
                              AuditLog* audit, FILE* prompts, Error* error);

// The PLY text for a scan (vertices, normals when present); `comments` go into the header.
std::string scan_to_ply(const scanstream::Scan& scan, const std::vector<std::string>& comments);

}  // namespace ssmhost
