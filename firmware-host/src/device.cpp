#include "device.h"

#include <hidapi/hidapi.h>
#include <libusb-1.0/libusb.h>

#include <dirent.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <cwchar>

#include "common/number_parse.h"
#include "common/regular_file.h"

namespace ssmhost {

const char* transport_name(Transport t) {
  switch (t) {
    case Transport::kHid: return "hid";
    case Transport::kUsb: return "usb";
    case Transport::kSerial: return "serial";
  }
  return "?";
}

std::string DeviceInfo::id() const {
  if (transport == Transport::kSerial) return "serial:" + path;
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
    case DriverKind::kOpto: return "opto";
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
    case LIBUSB_ERROR_NO_DEVICE:
      return fail(error, SSM_ERROR_DISCONNECTED, "%s: device disconnected", what);
    case LIBUSB_ERROR_PIPE: return fail(error, SSM_ERROR_DEVICE, "%s: endpoint stalled", what);
    case LIBUSB_ERROR_OVERFLOW:
      return fail(error, SSM_ERROR_MALFORMED, "%s: device sent more than asked", what);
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
    if (libusb_get_bus_number(list[i]) == info.bus &&
        libusb_get_device_address(list[i]) == info.address) {
      found = list[i];
    }
  }
  ssm_status status = SSM_OK;
  if (found == nullptr) {
    status =
        fail(error, SSM_ERROR_NOT_FOUND, "%s at %s is gone", info.id().c_str(), info.path.c_str());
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
      if (rc != 0 && rc != LIBUSB_ERROR_NOT_FOUND)
        status = usb_status(rc, "detach kernel driver", error);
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

int usb_transfer(UsbHandle* h, uint8_t endpoint, uint8_t* data, int length, int* done,
                 int timeout_ms) {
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
  if (static_cast<size_t>(done) != size)
    return fail(error, SSM_ERROR_DEVICE, "short write: %d of %zu", done, size);
  return SSM_OK;
}

ssm_status usb_control_op(DeviceHandle* handle, uint8_t request_type, uint8_t request,
                          uint16_t value, uint16_t index, uint8_t* data, uint16_t length,
                          size_t* transferred, int timeout_ms, Error* error) {
  auto* h = reinterpret_cast<UsbHandle*>(handle);
  const int rc =
      libusb_control_transfer(h->device, request_type, request, value, index, data, length,
                              timeout_ms <= 0 ? 1u : static_cast<unsigned>(timeout_ms));
  if (rc < 0) {
    char what[64];
    std::snprintf(what, sizeof what, "control request 0x%02X/0x%02X", request_type, request);
    return usb_status(rc, what, error);
  }
  if (transferred != nullptr) *transferred = static_cast<size_t>(rc);
  return SSM_OK;
}

// ---------------------------------------------------------------------------------------------
// POSIX serial port (termios)
// ---------------------------------------------------------------------------------------------

struct SerialHandle {
  int fd = -1;
  std::string path;
};

// What a USB-serial adapter that was pulled out (or a pty whose other end closed) answers.
bool serial_gone(int err) { return err == EIO || err == ENODEV || err == ENXIO || err == EBADF; }

bool baud_constant(int baud, speed_t* out) {
  struct Rate {
    int baud;
    speed_t code;
  };
  static const Rate rates[] = {{1200, B1200},   {2400, B2400},     {4800, B4800},
                               {9600, B9600},   {19200, B19200},   {38400, B38400},
                               {57600, B57600}, {115200, B115200}, {230400, B230400}};
  for (const Rate& r : rates) {
    if (r.baud == baud) {
      *out = r.code;
      return true;
    }
  }
  return false;
}

ssm_status serial_enumerate_op(std::vector<DeviceInfo>* out, Error*) {
  out->clear();
  DIR* dev = opendir("/dev");
  if (dev == nullptr) return SSM_OK;  // no /dev: nothing plugged in
  while (dirent* e = readdir(dev)) {
    const std::string name = e->d_name;
    if (name.rfind("ttyUSB", 0) != 0 && name.rfind("ttyACM", 0) != 0) continue;
    DeviceInfo info;
    info.transport = Transport::kSerial;
    info.path = "/dev/" + name;
    out->push_back(info);
  }
  closedir(dev);
  return SSM_OK;
}

ssm_status serial_open_op(const DeviceInfo& info, DeviceHandle** out, Error* error) {
  speed_t speed;
  if (!baud_constant(info.baud, &speed)) {
    return fail(error, SSM_ERROR_INVALID_ARGUMENT, "%s: unsupported baud rate %d",
                info.path.c_str(), info.baud);
  }
  // O_NOCTTY: an instrument must never become our controlling terminal. O_NONBLOCK: open does
  // not wait for carrier, and reads are bounded by poll() below.
  const int fd = ::open(info.path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    // A node that is missing or whose adapter is going away is "not plugged in".
    const ssm_status st = (err == ENOENT || serial_gone(err)) ? SSM_ERROR_NOT_FOUND : SSM_ERROR_IO;
    return fail(error, st, "cannot open %s: %s", info.path.c_str(), std::strerror(err));
  }
  termios tio{};
  if (!isatty(fd) || tcgetattr(fd, &tio) != 0) {
    const int err = errno;
    ::close(fd);
    return fail(error, SSM_ERROR_DEVICE, "%s is not a serial port: %s", info.path.c_str(),
                std::strerror(err));
  }
  if (!serial_settings(&tio, info.baud) || tcsetattr(fd, TCSANOW, &tio) != 0) {
    const int err = errno;
    ::close(fd);
    return fail(error, serial_gone(err) ? SSM_ERROR_NOT_FOUND : SSM_ERROR_DEVICE,
                "cannot configure %s: %s", info.path.c_str(), std::strerror(err));
  }
  (void)tcflush(fd, TCIOFLUSH);  // nothing from before we opened it belongs to us
  *out = reinterpret_cast<DeviceHandle*>(new SerialHandle{fd, info.path});
  return SSM_OK;
}

}  // namespace

bool serial_settings(void* tio_ptr, int baud) {
  auto* tio = static_cast<termios*>(tio_ptr);
  speed_t speed = B4800;
  if (!baud_constant(baud, &speed)) return false;
  // cfmakeraw by hand (it would set 8 data bits): no line editing, echo, signals or CR/NL
  // translation, no flow control, no output processing.
  tio->c_iflag &= ~static_cast<tcflag_t>(IGNBRK | BRKINT | IGNPAR | ISTRIP | INLCR | IGNCR | ICRNL |
                                         IXON | IXOFF | IXANY);
  // Check parity and mark a bad byte (or a break) as 0xFF 0x00 <byte>: with 7 data bits 0xFF
  // never arrives otherwise, so a driver can refuse a damaged line instead of seeing a digit
  // silently vanish (without PARMRK the kernel would deliver a bare NUL).
  tio->c_iflag |= INPCK | PARMRK;
  tio->c_oflag &= ~static_cast<tcflag_t>(OPOST);
  tio->c_lflag &= ~static_cast<tcflag_t>(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
  tio->c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARODD | CRTSCTS);
  tio->c_cflag |= CS7 | PARENB | CSTOPB | CREAD | CLOCAL;
  // VMIN 1 with O_NONBLOCK: "no data" is EAGAIN, so a read of 0 bytes can only mean hang-up.
  tio->c_cc[VMIN] = 1;
  tio->c_cc[VTIME] = 0;
  return cfsetispeed(tio, speed) == 0 && cfsetospeed(tio, speed) == 0;
}

namespace {

int64_t monotonic_ms() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000 + ts.tv_nsec / 1000000;
}

// Waits for `events` until the deadline: 1 ready, 0 timed out, -1 gone (error filled in).
int serial_wait(SerialHandle* h, short events, int64_t deadline_ms, const char* what,
                Error* error) {
  for (;;) {
    const int64_t left = deadline_ms - monotonic_ms();
    pollfd p{h->fd, events, 0};
    const int r = poll(&p, 1, left <= 0 ? 0 : static_cast<int>(left));
    if (r < 0) {
      if (errno == EINTR) continue;
      fail(error, SSM_ERROR_DISCONNECTED, "%s %s: poll: %s", what, h->path.c_str(),
           std::strerror(errno));
      return -1;
    }
    if (r == 0) return 0;
    if (p.revents & events) return 1;  // data first: bytes that came before a hang-up still count
    if (p.revents & (POLLHUP | POLLERR | POLLNVAL)) {
      fail(error, SSM_ERROR_DISCONNECTED, "%s %s: the port hung up (device disconnected)", what,
           h->path.c_str());
      return -1;
    }
  }
}

ssm_status serial_read_op(DeviceHandle* handle, uint8_t, uint8_t* buffer, size_t capacity,
                          size_t* received, int timeout_ms, Error* error) {
  auto* h = reinterpret_cast<SerialHandle*>(handle);
  *received = 0;
  const int64_t deadline = monotonic_ms() + (timeout_ms < 0 ? 0 : timeout_ms);
  for (;;) {
    const int w = serial_wait(h, POLLIN, deadline, "read", error);
    if (w < 0) return SSM_ERROR_DISCONNECTED;
    if (w == 0)
      return fail(error, SSM_ERROR_TIMEOUT, "nothing from %s within %d ms", h->path.c_str(),
                  timeout_ms);
    const ssize_t n = ::read(h->fd, buffer, capacity);
    if (n > 0) {
      *received = static_cast<size_t>(n);
      return SSM_OK;
    }
    if (n == 0)
      return fail(error, SSM_ERROR_DISCONNECTED, "read %s: end of file (device disconnected)",
                  h->path.c_str());
    if (errno == EINTR || errno == EAGAIN) continue;
    if (serial_gone(errno)) {
      return fail(error, SSM_ERROR_DISCONNECTED, "read %s: %s (device disconnected)",
                  h->path.c_str(), std::strerror(errno));
    }
    return fail(error, SSM_ERROR_DEVICE, "read %s: %s", h->path.c_str(), std::strerror(errno));
  }
}

ssm_status serial_write_op(DeviceHandle* handle, uint8_t, const uint8_t* data, size_t size,
                           int timeout_ms, Error* error) {
  auto* h = reinterpret_cast<SerialHandle*>(handle);
  const int64_t deadline = monotonic_ms() + (timeout_ms < 0 ? 0 : timeout_ms);
  size_t done = 0;
  while (done < size) {
    const int w = serial_wait(h, POLLOUT, deadline, "write", error);
    if (w < 0) return SSM_ERROR_DISCONNECTED;
    if (w == 0) {
      return fail(error, SSM_ERROR_TIMEOUT, "write %s: %zu of %zu bytes sent within %d ms",
                  h->path.c_str(), done, size, timeout_ms);
    }
    const ssize_t n = ::write(h->fd, data + done, size - done);
    if (n > 0) {
      done += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    const int err = n < 0 ? errno : EIO;
    if (serial_gone(err)) {
      return fail(error, SSM_ERROR_DISCONNECTED, "write %s: %s (device disconnected)",
                  h->path.c_str(), std::strerror(err));
    }
    return fail(error, SSM_ERROR_DEVICE, "write %s: %s", h->path.c_str(), std::strerror(err));
  }
  return SSM_OK;
}

ssm_status serial_control_op(DeviceHandle*, uint8_t, uint8_t, uint16_t, uint16_t, uint8_t*,
                             uint16_t, size_t*, int, Error* error) {
  return fail(error, SSM_ERROR_UNSUPPORTED, "a serial port has no control requests");
}

void serial_close_op(DeviceHandle* handle) {
  auto* h = reinterpret_cast<SerialHandle*>(handle);
  if (h == nullptr) return;
  ::close(h->fd);
  delete h;
}

const TransportOps kHidOps = {Transport::kHid, hid_enumerate_op, hid_open_op, hid_read_op,
                              hid_write_op,    hid_control_op,   hid_close_op};
const TransportOps kUsbOps = {Transport::kUsb, usb_enumerate_op, usb_open_op, usb_read_op,
                              usb_write_op,    usb_control_op,   usb_close_op};
const TransportOps kSerialOps = {Transport::kSerial, serial_enumerate_op, serial_open_op,
                                 serial_read_op,     serial_write_op,     serial_control_op,
                                 serial_close_op};

bool parse_hex16(std::string_view s, uint16_t* out) {
  if (s.empty() || s.size() > 4) return false;
  unsigned v = 0;
  for (char c : s) {
    int d;
    if (c >= '0' && c <= '9')
      d = c - '0';
    else if (c >= 'a' && c <= 'f')
      d = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F')
      d = c - 'A' + 10;
    else
      return false;
    v = v * 16 + static_cast<unsigned>(d);
  }
  *out = static_cast<uint16_t>(v);
  return true;
}

}  // namespace

const TransportOps& hid_transport() { return kHidOps; }
const TransportOps& usb_transport() { return kUsbOps; }
const TransportOps& serial_transport() { return kSerialOps; }
const TransportOps& transport_ops(Transport t) {
  switch (t) {
    case Transport::kHid: return kHidOps;
    case Transport::kUsb: return kUsbOps;
    case Transport::kSerial: return kSerialOps;
  }
  return kHidOps;
}

std::string instrument_list(uint32_t instruments) {
  std::string out;
  for (ssm_instrument i :
       {SSM_INSTRUMENT_SPREADING_CALIPER, SSM_INSTRUMENT_SLIDING_CALIPER, SSM_INSTRUMENT_TAPE}) {
    if ((instruments & instrument_bit(i)) == 0) continue;
    out += std::string(out.empty() ? "" : ",") +
           (i == SSM_INSTRUMENT_SPREADING_CALIPER ? "spreading_caliper"
            : i == SSM_INSTRUMENT_SLIDING_CALIPER ? "sliding_caliper"
                                                  : "tape");
  }
  return out.empty() ? "none" : out;
}

namespace {

// `instrument=KIND[,KIND]`: the registry's caliper kinds. The tape is refused: every driver here
// reads a caliper, and a tape value is typed.
ssm_status parse_instruments(std::string_view list, int line_number, uint32_t* out, Error* error) {
  *out = 0;
  while (true) {
    const size_t comma = list.find(',');
    const std::string_view kind = list.substr(0, comma);
    if (kind == "spreading_caliper") {
      *out |= instrument_bit(SSM_INSTRUMENT_SPREADING_CALIPER);
    } else if (kind == "sliding_caliper") {
      *out |= instrument_bit(SSM_INSTRUMENT_SLIDING_CALIPER);
    } else if (kind == "tape") {
      return fail(
          error, SSM_ERROR_MALFORMED,
          "allowlist line %d: instrument tape: the drivers read calipers; a tape measure is typed",
          line_number);
    } else {
      return fail(
          error, SSM_ERROR_MALFORMED,
          "allowlist line %d: instrument '%.*s' is not spreading_caliper or sliding_caliper",
          line_number, static_cast<int>(kind.size()), kind.data());
    }
    if (comma == std::string_view::npos) return SSM_OK;
    list = list.substr(comma + 1);
  }
}

// `opto serial <path> [key=value ...]` (words[0..1] already checked).
ssm_status parse_serial_entry(const std::vector<std::string_view>& words, int line_number,
                              AllowEntry* e, Error* error) {
  if (words[2].empty() || words[2][0] != '/') {
    return fail(error, SSM_ERROR_MALFORMED,
                "allowlist line %d: serial port '%.*s' must be an absolute path", line_number,
                static_cast<int>(words[2].size()), words[2].data());
  }
  e->path = std::string(words[2]);
  for (size_t i = 3; i < words.size(); ++i) {
    const std::string_view w = words[i];
    const size_t eq = w.find('=');
    const std::string_view key = w.substr(0, eq);
    const std::string_view value =
        eq == std::string_view::npos ? std::string_view() : w.substr(eq + 1);
    bool ok = eq != std::string_view::npos && !value.empty();
    if (ok && key == "baud") {
      int baud = 0;
      ok = ssmtools::parse_decimal_uint_as(value, 0, 9999999, "baud", &baud, nullptr);
      speed_t ignored;
      ok = ok && baud_constant(baud, &ignored);
      e->baud = baud;
      if (!ok) {
        return fail(error, SSM_ERROR_MALFORMED,
                    "allowlist line %d: baud must be one of 1200 2400 4800 9600 19200 38400 57600 "
                    "115200 230400",
                    line_number);
      }
    } else if (ok && key == "request") {
      if (value != "?" && value != "PRI") {
        return fail(error, SSM_ERROR_MALFORMED, "allowlist line %d: request must be ? or PRI",
                    line_number);
      }
      e->request = std::string(value);
    } else if (ok && key == "unit") {
      if (value != "mm" && value != "in") {
        return fail(error, SSM_ERROR_MALFORMED, "allowlist line %d: unit must be mm or in",
                    line_number);
      }
      e->inch = value == "in";
    } else if (ok && key == "ident") {
      for (char c : value) ok = ok && c > 0x20 && c < 0x7F;
      if (!ok)
        return fail(error, SSM_ERROR_MALFORMED, "allowlist line %d: ident must be printable",
                    line_number);
      e->ident = value == "none" ? "" : std::string(value);
    } else {
      return fail(
          error, SSM_ERROR_MALFORMED,
          "allowlist line %d: '%.*s' is not baud=N, request=?|PRI, unit=mm|in or ident=CMD|none",
          line_number, static_cast<int>(w.size()), w.data());
    }
  }
  return SSM_OK;
}

}  // namespace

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
    uint32_t instruments = kCaliperInstruments;
    bool instruments_named = false;
    for (size_t w = 0; w < words.size(); ++w) {
      if (words[w].substr(0, 11) != "instrument=") continue;
      if (instruments_named) {
        return fail(error, SSM_ERROR_MALFORMED, "allowlist line %d: instrument= is given twice",
                    line_number);
      }
      instruments_named = true;
      const ssm_status s = parse_instruments(words[w].substr(11), line_number, &instruments, error);
      if (s != SSM_OK) return s;
      words.erase(words.begin() + static_cast<long>(w));
      --w;
    }
    if (instruments_named && words[0] == "scanner") {
      return fail(error, SSM_ERROR_MALFORMED,
                  "allowlist line %d: instrument= is for calipers, not the scanner", line_number);
    }
    if (words.size() >= 2 && (words[0] == "opto" || words[1] == "serial")) {
      if (words[0] != "opto" || words[1] != "serial") {
        return fail(error, SSM_ERROR_MALFORMED,
                    "allowlist line %d: driver opto needs transport serial and only it",
                    line_number);
      }
      if (words.size() < 3) {
        return fail(error, SSM_ERROR_MALFORMED,
                    "allowlist line %d: expected 'opto serial <tty path> [key=value ...]'",
                    line_number);
      }
      AllowEntry e;
      e.driver = DriverKind::kOpto;
      e.transport = Transport::kSerial;
      e.instruments = instruments;
      const ssm_status s = parse_serial_entry(words, line_number, &e, error);
      if (s != SSM_OK) return s;
      out->push_back(e);
      continue;
    }
    if (words.size() < 3 || words.size() > 4) {
      return fail(error, SSM_ERROR_MALFORMED,
                  "allowlist line %d: expected '<driver> <hid|usb> <vid>:<pid> [serial]'",
                  line_number);
    }
    AllowEntry e;
    if (words[0] == "wedge")
      e.driver = DriverKind::kWedge;
    else if (words[0] == "digimatic")
      e.driver = DriverKind::kDigimatic;
    else if (words[0] == "itn")
      e.driver = DriverKind::kItn;
    else if (words[0] == "scanner")
      e.driver = DriverKind::kScanner;
    else
      return fail(error, SSM_ERROR_MALFORMED, "allowlist line %d: unknown driver '%.*s'",
                  line_number, static_cast<int>(words[0].size()), words[0].data());
    if (words[1] == "hid")
      e.transport = Transport::kHid;
    else if (words[1] == "usb")
      e.transport = Transport::kUsb;
    else
      return fail(error, SSM_ERROR_MALFORMED,
                  "allowlist line %d: transport must be hid or usb (serial for opto)", line_number);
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
    e.instruments = instruments;
    out->push_back(e);
  }
  return SSM_OK;
}

ssm_status read_allowlist_file(const char* path, std::vector<AllowEntry>* out, Error* error) {
  std::string why;
  FILE* f = ssmtools::fopen_regular_file(path, "rb", &why);
  if (f == nullptr) return fail(error, SSM_ERROR_IO, "allowlist %s", why.c_str());
  std::string text;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0 && text.size() < (1u << 20))
    text.append(buf, n);
  std::fclose(f);
  const ssm_status s = parse_allowlist(text, out, error);
  if (s != SSM_OK && error != nullptr) error->message = std::string(path) + ": " + error->message;
  return s;
}

bool allow_matches(const AllowEntry& e, const DeviceInfo& info) {
  if (e.transport == Transport::kSerial)
    return info.transport == Transport::kSerial && info.path == e.path;
  return e.transport == info.transport && e.vid == info.vid && e.pid == info.pid &&
         (e.serial.empty() || e.serial == info.serial);
}

ssm_status Port::acquire(Error* error) {
  if (handle_ != nullptr) return SSM_OK;
  if (entry_.transport == Transport::kSerial) {
    // The allowlist names the port itself: there is nothing to choose between, and the other
    // ttys of the machine (consoles, modems) are none of our business, so none are logged.
    DeviceInfo info;
    info.transport = Transport::kSerial;
    info.path = entry_.path;
    info.baud = entry_.baud;
    struct stat st {};
    if (::stat(info.path.c_str(), &st) != 0) {
      return fail(error, SSM_ERROR_NOT_FOUND, "no opto serial port %s is connected: %s",
                  info.path.c_str(), std::strerror(errno));
    }
    const ssm_status o = ops_->open(info, &handle_, error);
    if (o != SSM_OK) {
      handle_ = nullptr;
      return o;
    }
    info_ = info;
    if (log_ != nullptr) log_(log_user_, "opened", info_, info_.path.c_str());
    return SSM_OK;
  }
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
        log_(log_user_, "ignored", d,
             allow_matches(entry_, d) ? "second allowed device" : "not in allowlist");
      }
    }
  }
  if (chosen == nullptr) {
    return fail(error, SSM_ERROR_NOT_FOUND, "no %s %s device %04x:%04x%s%s is connected",
                driver_name(entry_.driver), transport_name(entry_.transport), entry_.vid,
                entry_.pid, entry_.serial.empty() ? "" : " serial ", entry_.serial.c_str());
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
    if (log_ != nullptr)
      log_(log_user_, "disconnected", info_, error ? error->message.c_str() : "");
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

ssm_status Port::write(uint8_t endpoint, const uint8_t* data, size_t size, int timeout_ms,
                       Error* error) {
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
