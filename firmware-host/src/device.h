// The device layer: one small table of operations per transport (hidapi's hidraw backend,
// libusb, and a POSIX serial port), an allowlist of VID:PID (+ optional serial) or of serial port
// paths read from a config file, and a Port that finds, opens and - after a disconnect -
// re-finds an allowed device.
#pragma once

#include "host_error.h"

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace ssmhost {

enum class Transport { kHid, kUsb, kSerial };
const char* transport_name(Transport t);

struct DeviceInfo {
  Transport transport = Transport::kHid;
  uint16_t vid = 0;
  uint16_t pid = 0;
  std::string serial;  // from enumeration (hidapi: HID_UNIQ; libusb: iSerialNumber)
  std::string manufacturer;
  std::string product;
  std::string path;  // hidapi: /dev/hidrawN; libusb: "usb:<bus>:<address>"; serial: the tty
  int baud = 0;      // serial only
  int interface_number = -1;
  uint8_t bus = 0;
  uint8_t address = 0;
  // "hid:0fe7:4001" or "serial:/dev/ttyUSB0" - what the audit log calls the device.
  std::string id() const;
};

struct DeviceHandle;  // one per transport, opaque

// The operations every transport provides. `endpoint` is ignored by hidraw (one input stream,
// output reports for writes). Reads return SSM_ERROR_TIMEOUT when nothing came in time,
// SSM_ERROR_DISCONNECTED when the device went away, SSM_ERROR_DEVICE on a stall or I/O error.
struct TransportOps {
  Transport transport;
  ssm_status (*enumerate)(std::vector<DeviceInfo>* out, Error* error);
  ssm_status (*open)(const DeviceInfo& info, DeviceHandle** out, Error* error);
  ssm_status (*read)(DeviceHandle* handle, uint8_t endpoint, uint8_t* buffer, size_t capacity,
                     size_t* received, int timeout_ms, Error* error);
  ssm_status (*write)(DeviceHandle* handle, uint8_t endpoint, const uint8_t* data, size_t size,
                      int timeout_ms, Error* error);
  // Control transfer (libusb only; hidraw answers SSM_ERROR_UNSUPPORTED). For IN requests
  // (request_type bit 7) `data` receives up to `length` bytes.
  ssm_status (*control)(DeviceHandle* handle, uint8_t request_type, uint8_t request, uint16_t value,
                        uint16_t index, uint8_t* data, uint16_t length, size_t* transferred,
                        int timeout_ms, Error* error);
  void (*close)(DeviceHandle* handle);
};

const TransportOps& hid_transport();
const TransportOps& usb_transport();
// POSIX termios: raw, 7 data bits, even parity, 2 stop bits (the Opto serial format) at
// DeviceInfo::baud. Enumeration lists /dev/ttyUSB* and /dev/ttyACM*; a Port opens the path its
// allowlist entry names. A vanished adapter (EIO, ENODEV, ENXIO, hang-up, end of file) is
// SSM_ERROR_DISCONNECTED.
const TransportOps& serial_transport();
// The settings serial_transport() opens a port with, applied to *tio (a struct termios from
// tcgetattr): raw, 7 data bits, even parity, 2 stop bits, receiver on, modem lines ignored.
// False for a baud rate it does not know (1200 .. 230400).
bool serial_settings(void* tio, int baud);
const TransportOps& transport_ops(Transport t);

// ---------------------------------------------------------------------------------------------
// Allowlist. One device per line:   <driver> <hid|usb> <vid>:<pid> [serial]
// driver: wedge | digimatic | itn | scanner. '#' starts a comment. Hex ids, 1-4 digits.
// A serial-port instrument:          opto serial <absolute tty path> [key=value ...]
// keys: baud=N (default 4800), request=?|PRI (default ?), unit=mm|in (replies without a unit
// suffix; default mm), ident=<command>|none (identification command, default ID?).
// ---------------------------------------------------------------------------------------------

enum class DriverKind { kWedge, kDigimatic, kItn, kScanner, kOpto };
const char* driver_name(DriverKind k);

// Registry instruments (ssm_instrument) as bits: the measurements a caliper entry may take.
inline constexpr uint32_t instrument_bit(ssm_instrument i) {
  return 1u << static_cast<unsigned>(i);
}
// An entry without `instrument=`: either caliper kind (as every caliper took the thesis's three
// before entries named one). Never the tape: these drivers read calipers; a tape value is typed.
inline constexpr uint32_t kCaliperInstruments = instrument_bit(SSM_INSTRUMENT_SPREADING_CALIPER) |
                                                instrument_bit(SSM_INSTRUMENT_SLIDING_CALIPER);
// "spreading_caliper,sliding_caliper" for a mask (the registry's instrument names).
std::string instrument_list(uint32_t instruments);

struct AllowEntry {
  DriverKind driver = DriverKind::kWedge;
  Transport transport = Transport::kHid;
  uint16_t vid = 0;
  uint16_t pid = 0;
  std::string serial;  // empty: any
  // serial transport only
  std::string path;  // the tty (a /dev/serial/by-id link names one adapter for good)
  int baud = 4800;
  std::string request = "?";  // value request, sent with a CR
  bool inch = false;          // the instrument shows inches (replies without a suffix)
  std::string ident = "ID?";  // identification request; empty: do not ask
  // `instrument=spreading_caliper,sliding_caliper` (any entry): what the instrument is
  uint32_t instruments = kCaliperInstruments;
};

ssm_status parse_allowlist(std::string_view text, std::vector<AllowEntry>* out, Error* error);
ssm_status read_allowlist_file(const char* path, std::vector<AllowEntry>* out, Error* error);
bool allow_matches(const AllowEntry& entry, const DeviceInfo& info);

// Called for devices that enumeration found but the allowlist does not name, and for state
// changes (opened, disconnected). `event` is "ignored", "opened", "disconnected".
using DeviceLogFn = void (*)(void* user, const char* event, const DeviceInfo& info,
                             const char* detail);

// ---------------------------------------------------------------------------------------------
// Port: the device an allowlist entry names, opened on demand and dropped on disconnect.
// ---------------------------------------------------------------------------------------------

class Port {
 public:
  Port(AllowEntry entry, DeviceLogFn log = nullptr, void* log_user = nullptr)
      : entry_(std::move(entry)),
        ops_(&transport_ops(entry_.transport)),
        log_(log),
        log_user_(log_user) {}
  ~Port() { close(); }
  Port(const Port&) = delete;
  Port& operator=(const Port&) = delete;

  // Enumerates, logs devices that are not allowed, opens the first allowed one.
  // SSM_ERROR_NOT_FOUND when none is plugged in.
  ssm_status acquire(Error* error);
  bool is_open() const { return handle_ != nullptr; }
  void close();

  // As TransportOps, but on SSM_ERROR_DISCONNECTED the handle is closed (so acquire() can
  // find the device again when it comes back).
  ssm_status read(uint8_t endpoint, uint8_t* buffer, size_t capacity, size_t* received,
                  int timeout_ms, Error* error);
  ssm_status write(uint8_t endpoint, const uint8_t* data, size_t size, int timeout_ms,
                   Error* error);
  ssm_status control(uint8_t request_type, uint8_t request, uint16_t value, uint16_t index,
                     uint8_t* data, uint16_t length, size_t* transferred, int timeout_ms,
                     Error* error);

  const DeviceInfo& info() const { return info_; }
  const AllowEntry& entry() const { return entry_; }

 private:
  ssm_status after(ssm_status s, const Error* error);

  AllowEntry entry_;
  const TransportOps* ops_;
  DeviceLogFn log_;
  void* log_user_;
  DeviceHandle* handle_ = nullptr;
  DeviceInfo info_;
  std::vector<std::string> ignored_;  // devices already logged as ignored (logged once each)
};

}  // namespace ssmhost
