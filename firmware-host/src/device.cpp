#include "device.h"

#include <hidapi/hidapi.h>
#include <libusb-1.0/libusb.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <cwchar>

namespace ssmhost {

const char* transport_name(Transport t) { return t == Transport::kHid ? "hid" : "usb"; }

std::string DeviceInfo::id() const {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%s:%04x:%04x", transport_name(transport), vid, pid);
  return buf;
}

const char* driver_name(DriverKind k) {
  switch (k) {
    case DriverKind::kWedge: return "wedge";
    case DriverKind::kDigimatic: return "digimatic";
    case DriverKind::kItn: return "itn";
    case DriverKind::kScanner: return "scanner";
  }
  return "?";
}

namespace {

std::string narrow(const wchar_t* w) {
  std::string out;
  if (w == nullptr) return out;
  for (; *w != 0; ++w) out += (*w >= 0x20 && *w < 0x7F) ? static_cast<char>(*w) : '?';
  return out;
}

// ---------------------------------------------------------------------------------------------
// hidapi (hidraw backend)
// ---------------------------------------------------------------------------------------------

struct HidHandle {
  hid_device* device = nullptr;
};

ssm_status hid_ready(Error* error) {
  static int state = hid_init();  // once; hid_init is idempotent but not free
  if (state != 0) return fail(error, SSM_ERROR_DEVICE, "hid_init failed");
  return SSM_OK;
}

ssm_status hid_enumerate_op(std::vector<DeviceInfo>* out, Error* error) {
  out->clear();
  if (hid_ready(error) != SSM_OK) return error ? error->status : SSM_ERROR_DEVICE;
  hid_device_info* list = hid_enumerate(0, 0);
  for (hid_device_info* d = list; d != nullptr; d = d->next) {
    DeviceInfo info;
    info.transport = Transport::kHid;
    info.vid = d->vendor_id;
    info.pid = d->product_id;
    info.serial = narrow(d->serial_number);
    info.manufacturer = narrow(d->manufacturer_string);
    info.product = narrow(d->product_string);
    info.path = d->path ? d->path : "";
    info.interface_number = d->interface_number;
    out->push_back(info);
  }
  hid_free_enumeration(list);
  return SSM_OK;
}

ssm_status hid_open_op(const DeviceInfo& info, DeviceHandle** out, Error* error) {
  if (hid_ready(error) != SSM_OK) return error ? error->status : SSM_ERROR_DEVICE;
  hid_device* dev = hid_open_path(info.path.c_str());
  if (dev == nullptr) {
    return fail(error, SSM_ERROR_NOT_FOUND, "cannot open %s (%s): %s", info.path.c_str(),
                info.id().c_str(), narrow(hid_error(nullptr)).c_str());
  }
  auto* h = new HidHandle{dev};
  *out = reinterpret_cast<DeviceHandle*>(h);
  return SSM_OK;
}

ssm_status hid_read_op(DeviceHandle* handle, uint8_t, uint8_t* buffer, size_t capacity,
                       size_t* received, int timeout_ms, Error* error) {
  auto* h = reinterpret_cast<HidHandle*>(handle);
  *received = 0;
  const int n = hid_read_timeout(h->device, buffer, capacity, timeout_ms);
  if (n == 0) return fail(error, SSM_ERROR_TIMEOUT, "no HID report within %d ms", timeout_ms);
  if (n < 0) {
    // hidraw reports a vanished device as a read or poll error; nothing else makes a
    // readable hidraw node fail.
    return fail(error, SSM_ERROR_DISCONNECTED, "HID read failed (device disconnected): %s",
                narrow(hid_error(h->device)).c_str());
  }
  *received = static_cast<size_t>(n);
  return SSM_OK;
}

ssm_status hid_write_op(DeviceHandle* handle, uint8_t, const uint8_t* data, size_t size, int,
                        Error* error) {
  auto* h = reinterpret_cast<HidHandle*>(handle);
  const int n = hid_write(h->device, data, size);
  if (n < 0) {
    return fail(error, SSM_ERROR_DISCONNECTED, "HID write failed: %s",
                narrow(hid_error(h->device)).c_str());
  }
  return SSM_OK;
}

ssm_status hid_control_op(DeviceHandle*, uint8_t, uint8_t, uint16_t, uint16_t, uint8_t*, uint16_t,
                          size_t*, int, Error* error) {
  return fail(error, SSM_ERROR_UNSUPPORTED,
              "hidraw cannot send vendor control requests; configure the device as usb");
}

void hid_close_op(DeviceHandle* handle) {
  auto* h = reinterpret_cast<HidHandle*>(handle);
  if (h == nullptr) return;
  hid_close(h->device);
  delete h;
}

// ---------------------------------------------------------------------------------------------
// libusb
// ---------------------------------------------------------------------------------------------

// Each open device owns its own libusb context: a fresh context scans the bus when it is
// created, so a re-plugged device is found without depending on hot-plug event timing.
struct UsbHandle {
  libusb_context* context = nullptr;
  libusb_device_handle* device = nullptr;
  int interface_number = 0;
  bool claimed = false;
  uint8_t endpoint_type[32] = {};  // LIBUSB_TRANSFER_TYPE_* by endpoint (IN in the upper half)
};

ssm_status usb_status(int rc, const char* what, Error* error) {
  switch (rc) {
    case LIBUSB_ERROR_TIMEOUT: return fail(error, SSM_ERROR_TIMEOUT, "%s: timed out", what);
    case LIBUSB_ERROR_NO_DEVICE: return fail(error, SSM_ERROR_DISCONNECTED, "%s: device disconnected", what);
    case LIBUSB_ERROR_PIPE: return fail(error, SSM_ERROR_DEVICE, "%s: endpoint stalled", what);
    case LIBUSB_ERROR_OVERFLOW: return fail(error, SSM_ERROR_MALFORMED, "%s: device sent more than asked", what);
    case LIBUSB_ERROR_NOT_FOUND: return fail(error, SSM_ERROR_NOT_FOUND, "%s: not found", what);
    case LIBUSB_ERROR_ACCESS: return fail(error, SSM_ERROR_IO, "%s: permission denied", what);
    default: return fail(error, SSM_ERROR_DEVICE, "%s: %s", what, libusb_error_name(rc));
  }
}

std::string usb_string(libusb_device_handle* h, uint8_t index) {
  if (index == 0) return "";
  unsigned char buf[128];
  const int n = libusb_get_string_descriptor_ascii(h, index, buf, sizeof buf);
  if (n <= 0) return "";
  return std::string(reinterpret_cast<char*>(buf), static_cast<size_t>(n));
}

ssm_status usb_enumerate_op(std::vector<DeviceInfo>* out, Error* error) {
  out->clear();
  libusb_context* ctx = nullptr;
  int rc = libusb_init(&ctx);
  if (rc != 0) return usb_status(rc, "libusb_init", error);
  libusb_device** list = nullptr;
  const ssize_t count = libusb_get_device_list(ctx, &list);
  if (count < 0) {
    libusb_exit(ctx);
    return usb_status(static_cast<int>(count), "libusb_get_device_list", error);
  }
  for (ssize_t i = 0; i < count; ++i) {
    libusb_device_descriptor desc{};
    if (libusb_get_device_descriptor(list[i], &desc) != 0) continue;
    DeviceInfo info;
    info.transport = Transport::kUsb;
    info.vid = desc.idVendor;
    info.pid = desc.idProduct;
    info.bus = libusb_get_bus_number(list[i]);
    info.address = libusb_get_device_address(list[i]);
    char path[32];
    std::snprintf(path, sizeof path, "usb:%03u:%03u", info.bus, info.address);
    info.path = path;
    info.interface_number = 0;
    // Strings need the device opened; a device we may not open keeps empty strings.
    libusb_device_handle* h = nullptr;
    if (libusb_open(list[i], &h) == 0) {
      info.serial = usb_string(h, desc.iSerialNumber);
      info.manufacturer = usb_string(h, desc.iManufacturer);
      info.product = usb_string(h, desc.iProduct);
      libusb_close(h);
    }
    out->push_back(info);
  }
  libusb_free_device_list(list, 1);
  libusb_exit(ctx);
  return SSM_OK;
}

void usb_close_op(DeviceHandle* handle) {
  auto* h = reinterpret_cast<UsbHandle*>(handle);
  if (h == nullptr) return;
  if (h->device != nullptr) {
    if (h->claimed) libusb_release_interface(h->device, h->interface_number);
    libusb_close(h->device);
  }
  if (h->context != nullptr) libusb_exit(h->context);
  delete h;
}

ssm_status usb_open_op(const DeviceInfo& info, DeviceHandle** out, Error* error) {
  auto* h = new UsbHandle;
  h->interface_number = info.interface_number < 0 ? 0 : info.interface_number;
  int rc = libusb_init(&h->context);
  if (rc != 0) {
    delete h;
    return usb_status(rc, "libusb_init", error);
  }
  libusb_device** list = nullptr;
  const ssize_t count = libusb_get_device_list(h->context, &list);
  libusb_device* found = nullptr;
  for (ssize_t i = 0; i < count; ++i) {
    if (libusb_get_bus_number(list[i]) == info.bus && libusb_get_device_address(list[i]) == info.address) {
      found = list[i];
    }
  }
  ssm_status status = SSM_OK;
  if (found == nullptr) {
    status = fail(error, SSM_ERROR_NOT_FOUND, "%s at %s is gone", info.id().c_str(), info.path.c_str());
  } else if ((rc = libusb_open(found, &h->device)) != 0) {
    status = usb_status(rc, "libusb_open", error);
  } else {
    libusb_config_descriptor* config = nullptr;
    if (libusb_get_active_config_descriptor(found, &config) == 0) {
      for (int i = 0; i < config->bNumInterfaces; ++i) {
        for (int a = 0; a < config->interface[i].num_altsetting; ++a) {
          const libusb_interface_descriptor& alt = config->interface[i].altsetting[a];
          if (alt.bInterfaceNumber != h->interface_number) continue;
          for (int e = 0; e < alt.bNumEndpoints; ++e) {
            const uint8_t addr = alt.endpoint[e].bEndpointAddress;
            h->endpoint_type[(addr & 0x0F) | ((addr & 0x80) ? 16 : 0)] =
                alt.endpoint[e].bmAttributes & 0x03;
          }
        }
      }
      libusb_free_config_descriptor(config);
    }
    // Vendor mode needs the interface away from usbhid; "not supported" means there is no
    // kernel driver concept here (or none bound), which is fine.
    if (libusb_kernel_driver_active(h->device, h->interface_number) == 1) {
      rc = libusb_detach_kernel_driver(h->device, h->interface_number);
      if (rc != 0 && rc != LIBUSB_ERROR_NOT_FOUND) status = usb_status(rc, "detach kernel driver", error);
    }
    if (status == SSM_OK) {
      rc = libusb_claim_interface(h->device, h->interface_number);
      if (rc != 0) {
        status = usb_status(rc, "claim interface", error);
      } else {
        h->claimed = true;
      }
    }
  }
  if (list != nullptr) libusb_free_device_list(list, 1);
  if (status != SSM_OK) {
    usb_close_op(reinterpret_cast<DeviceHandle*>(h));
    return status;
  }
  *out = reinterpret_cast<DeviceHandle*>(h);
  return SSM_OK;
}

int usb_transfer(UsbHandle* h, uint8_t endpoint, uint8_t* data, int length, int* done, int timeout_ms) {
  const uint8_t type = h->endpoint_type[(endpoint & 0x0F) | ((endpoint & 0x80) ? 16 : 0)];
  const unsigned timeout = timeout_ms <= 0 ? 1u : static_cast<unsigned>(timeout_ms);
  if (type == LIBUSB_TRANSFER_TYPE_INTERRUPT) {
    return libusb_interrupt_transfer(h->device, endpoint, data, length, done, timeout);
  }
  return libusb_bulk_transfer(h->device, endpoint, data, length, done, timeout);
}

ssm_status usb_read_op(DeviceHandle* handle, uint8_t endpoint, uint8_t* buffer, size_t capacity,
                       size_t* received, int timeout_ms, Error* error) {
  auto* h = reinterpret_cast<UsbHandle*>(handle);
  *received = 0;
  int done = 0;
  const int rc = usb_transfer(h, static_cast<uint8_t>(endpoint | 0x80), buffer,
                              static_cast<int>(capacity), &done, timeout_ms);
  if (rc == LIBUSB_ERROR_PIPE) libusb_clear_halt(h->device, static_cast<uint8_t>(endpoint | 0x80));
  if (rc != 0) {
    char what[48];
    std::snprintf(what, sizeof what, "read endpoint 0x%02X", endpoint | 0x80);
    return usb_status(rc, what, error);
  }
  *received = static_cast<size_t>(done);
  return SSM_OK;
}

ssm_status usb_write_op(DeviceHandle* handle, uint8_t endpoint, const uint8_t* data, size_t size,
                        int timeout_ms, Error* error) {
  auto* h = reinterpret_cast<UsbHandle*>(handle);
  int done = 0;
  std::vector<uint8_t> copy(data, data + size);  // libusb takes a non-const buffer
  const int rc = usb_transfer(h, static_cast<uint8_t>(endpoint & 0x7F), copy.data(),
                              static_cast<int>(size), &done, timeout_ms);
  if (rc != 0) return usb_status(rc, "write", error);
  if (static_cast<size_t>(done) != size) return fail(error, SSM_ERROR_DEVICE, "short write: %d of %zu", done, size);
  return SSM_OK;
}

ssm_status usb_control_op(DeviceHandle* handle, uint8_t request_type, uint8_t request,
                          uint16_t value, uint16_t index, uint8_t* data, uint16_t length,
                          size_t* transferred, int timeout_ms, Error* error) {
  auto* h = reinterpret_cast<UsbHandle*>(handle);
  const int rc = libusb_control_transfer(h->device, request_type, request, value, index, data,
                                         length, timeout_ms <= 0 ? 1u : static_cast<unsigned>(timeout_ms));
  if (rc < 0) {
    char what[64];
    std::snprintf(what, sizeof what, "control request 0x%02X/0x%02X", request_type, request);
    return usb_status(rc, what, error);
  }
  if (transferred != nullptr) *transferred = static_cast<size_t>(rc);
  return SSM_OK;
}

const TransportOps kHidOps = {Transport::kHid, hid_enumerate_op, hid_open_op, hid_read_op,
                              hid_write_op, hid_control_op, hid_close_op};
const TransportOps kUsbOps = {Transport::kUsb, usb_enumerate_op, usb_open_op, usb_read_op,
                              usb_write_op, usb_control_op, usb_close_op};

bool parse_hex16(std::string_view s, uint16_t* out) {
  if (s.empty() || s.size() > 4) return false;
  unsigned v = 0;
  for (char c : s) {
    int d;
    if (c >= '0' && c <= '9') d = c - '0';
    else if (c >= 'a' && c <= 'f') d = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F') d = c - 'A' + 10;
    else return false;
    v = v * 16 + static_cast<unsigned>(d);
  }
  *out = static_cast<uint16_t>(v);
  return true;
}

}  // namespace

const TransportOps& hid_transport() { return kHidOps; }
const TransportOps& usb_transport() { return kUsbOps; }
const TransportOps& transport_ops(Transport t) { return t == Transport::kHid ? kHidOps : kUsbOps; }

ssm_status parse_allowlist(std::string_view text, std::vector<AllowEntry>* out, Error* error) {
  out->clear();
  int line_number = 0;
  while (!text.empty()) {
    const size_t eol = text.find('\n');
    std::string_view line = text.substr(0, eol);
    text = eol == std::string_view::npos ? std::string_view() : text.substr(eol + 1);
    ++line_number;
    const size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    std::vector<std::string_view> words;
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
      const size_t start = i;
      while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
      if (i > start) words.push_back(line.substr(start, i - start));
    }
    if (words.empty()) continue;
    if (words.size() < 3 || words.size() > 4) {
      return fail(error, SSM_ERROR_MALFORMED,
                  "allowlist line %d: expected '<driver> <hid|usb> <vid>:<pid> [serial]'", line_number);
    }
    AllowEntry e;
    if (words[0] == "wedge") e.driver = DriverKind::kWedge;
    else if (words[0] == "digimatic") e.driver = DriverKind::kDigimatic;
    else if (words[0] == "itn") e.driver = DriverKind::kItn;
    else if (words[0] == "scanner") e.driver = DriverKind::kScanner;
    else return fail(error, SSM_ERROR_MALFORMED, "allowlist line %d: unknown driver '%.*s'", line_number,
                     static_cast<int>(words[0].size()), words[0].data());
    if (words[1] == "hid") e.transport = Transport::kHid;
    else if (words[1] == "usb") e.transport = Transport::kUsb;
    else return fail(error, SSM_ERROR_MALFORMED, "allowlist line %d: transport must be hid or usb", line_number);
    const size_t colon = words[2].find(':');
    if (colon == std::string_view::npos || !parse_hex16(words[2].substr(0, colon), &e.vid) ||
        !parse_hex16(words[2].substr(colon + 1), &e.pid)) {
      return fail(error, SSM_ERROR_MALFORMED, "allowlist line %d: '%.*s' is not <vid>:<pid> in hex",
                  line_number, static_cast<int>(words[2].size()), words[2].data());
    }
    const bool hid_driver = e.driver == DriverKind::kWedge || e.driver == DriverKind::kDigimatic;
    if (hid_driver != (e.transport == Transport::kHid)) {
      return fail(error, SSM_ERROR_MALFORMED, "allowlist line %d: driver %s needs transport %s",
                  line_number, driver_name(e.driver), hid_driver ? "hid" : "usb");
    }
    if (words.size() == 4) e.serial = std::string(words[3]);
    out->push_back(e);
  }
  return SSM_OK;
}

ssm_status read_allowlist_file(const char* path, std::vector<AllowEntry>* out, Error* error) {
  FILE* f = std::fopen(path, "rb");
  if (f == nullptr) return fail(error, SSM_ERROR_IO, "cannot open allowlist %s: %s", path, std::strerror(errno));
  std::string text;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0 && text.size() < (1u << 20)) text.append(buf, n);
  std::fclose(f);
  const ssm_status s = parse_allowlist(text, out, error);
  if (s != SSM_OK && error != nullptr) error->message = std::string(path) + ": " + error->message;
  return s;
}

bool allow_matches(const AllowEntry& e, const DeviceInfo& info) {
  return e.transport == info.transport && e.vid == info.vid && e.pid == info.pid &&
         (e.serial.empty() || e.serial == info.serial);
}

ssm_status Port::acquire(Error* error) {
  if (handle_ != nullptr) return SSM_OK;
  std::vector<DeviceInfo> devices;
  const ssm_status s = ops_->enumerate(&devices, error);
  if (s != SSM_OK) return s;
  const DeviceInfo* chosen = nullptr;
  for (const DeviceInfo& d : devices) {
    if (chosen == nullptr && allow_matches(entry_, d)) {
      chosen = &d;
    } else if (log_ != nullptr) {
      // Once per device: a session waiting for a re-plug enumerates again and again.
      const std::string key = d.path + "|" + d.id() + "|" + d.serial;
      bool seen = false;
      for (const std::string& k : ignored_) seen = seen || k == key;
      if (!seen) {
        ignored_.push_back(key);
        log_(log_user_, "ignored", d, allow_matches(entry_, d) ? "second allowed device" : "not in allowlist");
      }
    }
  }
  if (chosen == nullptr) {
    return fail(error, SSM_ERROR_NOT_FOUND, "no %s %s device %04x:%04x%s%s is connected",
                driver_name(entry_.driver), transport_name(entry_.transport), entry_.vid, entry_.pid,
                entry_.serial.empty() ? "" : " serial ", entry_.serial.c_str());
  }
  const ssm_status o = ops_->open(*chosen, &handle_, error);
  if (o != SSM_OK) {
    handle_ = nullptr;
    return o;
  }
  info_ = *chosen;
  if (log_ != nullptr) log_(log_user_, "opened", info_, info_.path.c_str());
  return SSM_OK;
}

void Port::close() {
  if (handle_ != nullptr) ops_->close(handle_);
  handle_ = nullptr;
}

ssm_status Port::after(ssm_status s, const Error* error) {
  if (s == SSM_ERROR_DISCONNECTED) {
    if (log_ != nullptr) log_(log_user_, "disconnected", info_, error ? error->message.c_str() : "");
    close();
  }
  return s;
}

ssm_status Port::read(uint8_t endpoint, uint8_t* buffer, size_t capacity, size_t* received,
                      int timeout_ms, Error* error) {
  *received = 0;
  if (handle_ == nullptr) return fail(error, SSM_ERROR_DISCONNECTED, "device is not connected");
  return after(ops_->read(handle_, endpoint, buffer, capacity, received, timeout_ms, error), error);
}

ssm_status Port::write(uint8_t endpoint, const uint8_t* data, size_t size, int timeout_ms, Error* error) {
  if (handle_ == nullptr) return fail(error, SSM_ERROR_DISCONNECTED, "device is not connected");
  return after(ops_->write(handle_, endpoint, data, size, timeout_ms, error), error);
}

ssm_status Port::control(uint8_t request_type, uint8_t request, uint16_t value, uint16_t index,
                         uint8_t* data, uint16_t length, size_t* transferred, int timeout_ms,
                         Error* error) {
  if (handle_ == nullptr) return fail(error, SSM_ERROR_DISCONNECTED, "device is not connected");
  return after(ops_->control(handle_, request_type, request, value, index, data, length,
                             transferred, timeout_ms, error),
               error);
}

}  // namespace ssmhost
