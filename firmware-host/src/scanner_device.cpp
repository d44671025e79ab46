#include "scanner_device.h"

namespace ssmhost {

using namespace scanstream;

ssm_status scanner_identify(Port* port, Identity* out, Error* error) {
  if (!port->is_open()) {
    const ssm_status s = port->acquire(error);
    if (s != SSM_OK) return s;
  }
  uint8_t reply[kIdentifyBytes] = {};
  size_t got = 0;
  const ssm_status s = port->control(kRequestTypeIn, kRequestIdentify, 0, 0, reply, kIdentifyBytes,
                                     &got, 1000, error);
  if (s != SSM_OK) return s;
  return parse_identity(reply, got, out, error);
}

ssm_status scanner_capture(Port* port, const CaptureOptions& options, Scan* out,
                           AssemblyStats* stats, Error* error) {
  Identity id;
  ssm_status s = scanner_identify(port, &id, error);
  if (s != SSM_OK) return s;
  if (options.normals && (id.capabilities & 1) == 0) {
    return fail(error, SSM_ERROR_UNSUPPORTED, "scanner %s does not send normals", id.serial);
  }
  uint8_t scan_id[4];
  for (int i = 0; i < 4; ++i) scan_id[i] = static_cast<uint8_t>(options.scan_id >> (8 * i));
  s = port->control(kRequestTypeOut, kRequestStart, options.normals ? kFlagNormals : 0, 0, scan_id,
                    4, nullptr, 1000, error);
  if (s != SSM_OK) return s;

  Assembler assembler(options.scan_id, options.assembly);
  std::vector<uint8_t> buffer(kMaxFrameBytes);
  ssm_status transport = SSM_OK;
  while (!assembler.end_seen()) {
    size_t n = 0;
    Error read_error;
    transport = port->read(kBulkInEndpoint, buffer.data(), buffer.size(), &n,
                           options.frame_timeout_ms, &read_error);
    if (transport != SSM_OK) {
      if (error != nullptr) *error = read_error;
      break;
    }
    assembler.feed(buffer.data(), n, nullptr);  // corrupt frames are counted, and show as gaps
  }
  if (stats != nullptr) *stats = assembler.stats();
  if (transport != SSM_ERROR_DISCONNECTED && port->is_open()) {
    Error ignored;
    // Best effort: after a timeout or stall the device may not answer; the capture already failed.
    (void)port->control(kRequestTypeOut, kRequestStop, 0, 0, nullptr, 0, nullptr, 500, &ignored);
  }
  if (transport != SSM_OK) {
    if (error != nullptr) {
      const AssemblyStats& st = assembler.stats();
      error->message +=
          " (after " + std::to_string(st.frames_accepted) + " frames; scan discarded)";
    }
    return transport;
  }
  return assembler.finish(out, error);
}

}  // namespace ssmhost
