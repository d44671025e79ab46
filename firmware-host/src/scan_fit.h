// After a scan is accepted: the model (the shipped default or --model) fitted to the point
// cloud through the C ABI (ssm_fit_surface, thesis Alg. 6.1), the fitted template written as
// binary STL and the fit's result as a report JSON, both atomically, and a `scan_fit` line in
// the audit log. The scan must be roughly in the model's frame (head facing as the model's):
// the fitter refines a pose, it does not register an arbitrary one.
#pragma once

#include "audit_log.h"
#include "kernel_model.h"

#include <cstdio>
#include <vector>

namespace ssmhost {

// The largest scan the host fits: the model is opened with capacity for exactly the scan's
// points, and the kernel's default capacity (about 25 MB of arena at this size) is the bound.
inline constexpr uint32_t kDefaultMaxScanPoints = SSM_FIT_DEFAULT_MAX_POINTS;

struct ScanFitOptions {
  bool enabled = true;  // false: --no-template, the cloud only
  std::string model_path = default_model_path();
  std::string template_path = "scan-template.stl";
  std::string report_path = "scan-fit.json";
  std::vector<std::string> roi;                 // model region names; empty: the whole model
  uint32_t max_points = kDefaultMaxScanPoints;  // larger scans are refused
  uint32_t max_iterations = 0;                  // Gauss-Newton steps; 0: the kernel's default
};

// Where the cloud came from, for the report and the log.
struct ScanOrigin {
  std::string source;      // "scanner" or "import"
  std::string detail;      // device id and serial, or the imported file
  std::string cloud_path;  // the PLY written for the scan
  bool complete = true;    // false: a scan with missing frames kept by --allow-gaps
  std::vector<uint32_t> missing_frames;
};

// Fits and writes. Errors (each logged as a refused `scan_fit`, no STL and no report written):
// INVALID_ARGUMENT (more points than options.max_points), NOT_FOUND (an --roi region), IO (the
// model file), and the kernel's (NOT_CONVERGED, BUFFER_TOO_SMALL, NON_FINITE, ...).
ssm_status fit_scan(const ScanFitOptions& options, const std::vector<float>& xyz,
                    const ScanOrigin& origin, AuditLog* audit, FILE* prompts, Error* error);

}  // namespace ssmhost
