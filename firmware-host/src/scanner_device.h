// The scanner bridge over libusb: identify, start, collect bulk frames into the assembler,
// stop (docs/scanner-stream-v1.md).
#pragma once

#include "device.h"
#include "scanner_protocol.h"

namespace ssmhost {

ssm_status scanner_identify(Port* port, scanstream::Identity* out, Error* error);

struct CaptureOptions {
  uint32_t scan_id = 1;
  bool normals = false;
  scanstream::AssemblyOptions assembly;
  int frame_timeout_ms = 2000;  // silence longer than this between frames ends the capture
};

// On failure *stats (if not null) says what was received before it.
ssm_status scanner_capture(Port* port, const CaptureOptions& options, scanstream::Scan* out,
                           scanstream::AssemblyStats* stats, Error* error);

}  // namespace ssmhost
