// Caliper drivers: the device glue between a Port and a pure decoder, plus typed input. Each
// produces Readings stamped with device id, serial and time; failures keep what was received
// (raw) so the audit log can show it.
#pragma once

#include "decoders.h"
#include "device.h"

#include <cstdio>
#include <memory>

namespace ssmhost {

struct Reading {
  double value_mm = 0.0;
  std::string device;  // DeviceInfo::id(), or "typed"
  std::string serial;
  int64_t timestamp_ns = 0;
  std::string raw;  // what came over the wire, escaped (escape_bytes)
};

class ReadingSource {
 public:
  virtual ~ReadingSource() = default;
  // Waits up to timeout_ms for one reading. On failure *out still has device, time and raw.
  // TIMEOUT: nothing (complete) arrived; DISCONNECTED: the device went away (call again later
  // to re-find it); NOT_FOUND: no allowed device is plugged in; MALFORMED / DEVICE / ...: a
  // reading arrived but was rejected.
  virtual ssm_status next(int timeout_ms, Reading* out, Error* error) = 0;
  virtual const char* name() const = 0;
  // Typed entry at a keyboard (or a script) rather than an instrument's own output.
  virtual bool keyboard() const { return false; }
  // The instruments (instrument_bit) this source's device is allowed to be: an allowlisted
  // caliper's entry; 0 for the keyboard (what it may enter is the session's rule).
  virtual uint32_t instruments() const { return 0; }
  // The device as the audit log names it ("serial:/dev/...", "hid:1209:c0de", "typed").
  virtual std::string device() const = 0;
  // Drops input typed before a prompt (see TypedSource); nothing for a device.
  virtual void flush_terminal() {}
  // A keyboard-wedge caliper: besides its own reports it types each value into the terminal, so
  // a line typed there may be the caliper's.
  virtual bool types_into_terminal() const { return false; }
};

// Lines typed on a stream (stdin or a script), "152.3" or "6 in"; unit default mm.
class TypedSource final : public ReadingSource {
 public:
  explicit TypedSource(FILE* in) : in_(in) {}
  ssm_status next(int timeout_ms, Reading* out, Error* error) override;
  const char* name() const override { return "typed"; }
  bool keyboard() const override { return true; }
  std::string device() const override { return "typed"; }
  // Drops whatever a terminal holds unread (a keyboard-wedge caliper types there too), so that
  // only what is typed after the prompt counts. Nothing for a file or a pipe.
  void flush_terminal() override;

 private:
  FILE* in_;  // read through its descriptor when it has one (do not mix with stdio reads)
  std::string pending_;
  bool eof_ = false;
};

// A caliper behind an allowlisted device. Builds the driver named by the entry.
std::unique_ptr<ReadingSource> make_caliper(const AllowEntry& entry, DeviceLogFn log, void* user);

// USB-ITN vendor-mode requests (docs/devices.md).
namespace itn {
inline constexpr uint8_t kOut = 0x40;
inline constexpr uint8_t kIn = 0xC0;
inline constexpr uint8_t kRequestMode = 0x01;
inline constexpr uint16_t kVendorModeValue = 0xA5A5;
inline constexpr uint8_t kRequestStatus = 0x02;
inline constexpr uint8_t kRequestCommand = 0x03;
inline constexpr uint8_t kInterruptIn = 0x81;
inline constexpr size_t kReportSize = 8;
}  // namespace itn

}  // namespace ssmhost
