#include "umockdev_support.h"

#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace ssmhost::testing {

bool in_mock_environment() {
  // umockdev_in_mock_environment() only turns true once a testbed exists; what matters here is
  // whether the preload library that redirects /sys and /dev is in place.
  const char* preload = std::getenv("LD_PRELOAD");
  return preload != nullptr && std::strstr(preload, "libumockdev-preload") != nullptr;
}

std::string data_file(const char* name) { return std::string(SSM_HOST_TEST_DATA) + "/" + name; }

namespace {
std::string syspath_of(const std::string& file) {
  // The first "P:" line is the device node's own sysfs path.
  FILE* f = std::fopen(file.c_str(), "r");
  if (f == nullptr) throw std::runtime_error("cannot open " + file);
  char line[512];
  std::string path;
  while (std::fgets(line, sizeof line, f) != nullptr) {
    if (std::strncmp(line, "P: ", 3) == 0) {
      path = line + 3;
      while (!path.empty() && (path.back() == '\n' || path.back() == '\r')) path.pop_back();
      break;
    }
  }
  std::fclose(f);
  return "/sys" + path;
}

void add_file(UMockdevTestbed* tb, const std::string& file) {
  GError* err = nullptr;
  if (!umockdev_testbed_add_from_file(tb, file.c_str(), &err)) {
    std::string msg = err ? err->message : "?";
    g_clear_error(&err);
    throw std::runtime_error("umockdev add " + file + ": " + msg);
  }
}
}  // namespace

HidrawDevice::HidrawDevice(const char* name) : name_(name) { create(); }

void HidrawDevice::create() {
  testbed_ = umockdev_testbed_new();
  const std::string dev = data_file((name_ + ".umockdev").c_str());
  add_file(testbed_, dev);
  syspath_ = syspath_of(dev);
  GError* err = nullptr;
  if (!umockdev_testbed_load_ioctl(testbed_, "/dev/hidraw0",
                                   data_file((name_ + ".ioctl").c_str()).c_str(), &err)) {
    std::string msg = err ? err->message : "?";
    g_clear_error(&err);
    throw std::runtime_error("umockdev load_ioctl: " + msg);
  }
}

HidrawDevice::~HidrawDevice() { g_clear_object(&testbed_); }

void HidrawDevice::push(const std::vector<uint8_t>& bytes) {
  const int fd = umockdev_testbed_get_dev_fd(testbed_, "/dev/hidraw0");
  if (fd < 0) throw std::runtime_error("no fd for /dev/hidraw0");
  if (write(fd, bytes.data(), bytes.size()) != static_cast<ssize_t>(bytes.size())) {
    throw std::runtime_error("short write to the emulated hidraw node");
  }
}

void HidrawDevice::unplug() {
  // umockdev backs the node with a PTY; removing the sysfs entry alone does not wake a reader.
  // Hanging up the PTY master is what a vanished hidraw node looks like to poll(): POLLHUP.
  // dup2 closes the master but keeps the descriptor number, which the testbed closes later.
  const int fd = umockdev_testbed_get_dev_fd(testbed_, "/dev/hidraw0");
  const int null_fd = open("/dev/null", O_RDWR);
  if (fd >= 0 && null_fd >= 0) dup2(null_fd, fd);
  if (null_fd >= 0) close(null_fd);
  umockdev_testbed_remove_device(testbed_, syspath_.c_str());
}

void HidrawDevice::replug() {
  // The testbed cannot re-create a node it once made: a new testbed is a new plug-in.
  g_clear_object(&testbed_);
  create();
}

// ---------------------------------------------------------------------------------------------

UsbDevice::UsbDevice(UMockdevTestbed* testbed, const char* name, const char* devnode,
                     std::string serial, std::string product)
    : testbed_(testbed),
      name_(name),
      devnode_(devnode),
      serial_(std::move(serial)),
      product_(std::move(product)) {
  handler_ = umockdev_ioctl_base_new();
  g_object_connect(handler_, "signal-after::handle-ioctl", G_CALLBACK(&UsbDevice::handle), this,
                   nullptr);
  add();
}

UsbDevice::~UsbDevice() {
  GError* err = nullptr;
  umockdev_testbed_detach_ioctl(testbed_, devnode_.c_str(), &err);
  g_clear_error(&err);
  std::lock_guard<std::mutex> lock(mutex_);
  for (Urb& u : pending_) umockdev_ioctl_data_unref(u.data);
  for (Urb& u : completed_) umockdev_ioctl_data_unref(u.data);
  g_clear_object(&handler_);
}

void UsbDevice::add() {
  GError* err = nullptr;
  // The handler first, so the node is live when the add uevent goes out.
  if (!umockdev_testbed_attach_ioctl(testbed_, devnode_.c_str(), handler_, &err)) {
    std::string msg = err ? err->message : "?";
    g_clear_error(&err);
    throw std::runtime_error("attach_ioctl: " + msg);
  }
  const std::string file = data_file((name_ + ".umockdev").c_str());
  add_file(testbed_, file);
  syspath_ = syspath_of(file);
}

void UsbDevice::remove() {
  set_disconnected(true);
  umockdev_testbed_remove_device(testbed_, syspath_.c_str());
  GError* err = nullptr;
  umockdev_testbed_detach_ioctl(testbed_, devnode_.c_str(), &err);
  g_clear_error(&err);
}

void UsbDevice::push_in(uint8_t endpoint, std::vector<uint8_t> data) {
  std::lock_guard<std::mutex> lock(mutex_);
  queues_[endpoint].push_back(Item{std::move(data), false});
}

void UsbDevice::stall_next_in(uint8_t endpoint) {
  std::lock_guard<std::mutex> lock(mutex_);
  queues_[endpoint].push_back(Item{{}, true});
}

void UsbDevice::set_disconnected(bool gone) {
  std::lock_guard<std::mutex> lock(mutex_);
  gone_ = gone;
}

size_t UsbDevice::in_queue(uint8_t endpoint) {
  std::lock_guard<std::mutex> lock(mutex_);
  return queues_[endpoint].size();
}

std::vector<std::pair<Setup, std::vector<uint8_t>>> UsbDevice::controls() {
  std::lock_guard<std::mutex> lock(mutex_);
  return controls_;
}

gboolean UsbDevice::handle(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self) {
  return static_cast<UsbDevice*>(self)->handle_ioctl(client);
}

namespace {
std::vector<uint8_t> string_descriptor(const std::string& s) {
  std::vector<uint8_t> d{static_cast<uint8_t>(2 + 2 * s.size()), 3};
  for (char c : s) {
    d.push_back(static_cast<uint8_t>(c));
    d.push_back(0);
  }
  return d;
}
}  // namespace

bool UsbDevice::fill(Urb* u) {
  auto* urb = reinterpret_cast<usbdevfs_urb*>(u->data->data);
  auto* buffer = static_cast<uint8_t*>(urb->buffer);
  if (u->control) {
    if (u->reply.stall) {
      urb->status = -EPIPE;
      urb->actual_length = 0;
      return true;
    }
    const size_t room = static_cast<size_t>(urb->buffer_length) - 8;
    const size_t n = std::min(room, u->reply.data.size());
    if (n > 0) std::memcpy(buffer + 8, u->reply.data.data(), n);
    urb->actual_length = static_cast<int>((buffer[0] & 0x80) ? n : room);
    urb->status = 0;
    return true;
  }
  auto& q = queues_[u->endpoint];
  if (q.empty()) return false;
  Item item = std::move(q.front());
  q.pop_front();
  if (item.stall) {
    urb->status = -EPIPE;
    urb->actual_length = 0;
    return true;
  }
  const size_t n = std::min(static_cast<size_t>(urb->buffer_length), item.data.size());
  std::memcpy(buffer, item.data.data(), n);
  urb->actual_length = static_cast<int>(n);
  urb->status = item.data.size() > n ? -EOVERFLOW : 0;
  return true;
}

gboolean UsbDevice::handle_ioctl(UMockdevIoctlClient* client) {
  const unsigned long request = umockdev_ioctl_client_get_request(client);
  UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
  std::lock_guard<std::mutex> lock(mutex_);
  switch (request) {
    case USBDEVFS_GET_CAPABILITIES: {
      UMockdevIoctlData* d = umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), nullptr);
      *reinterpret_cast<guint32*>(d->data) =
          USBDEVFS_CAP_BULK_CONTINUATION | USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
          USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;
      umockdev_ioctl_data_unref(d);
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    case USBDEVFS_CLAIMINTERFACE:
    case USBDEVFS_RELEASEINTERFACE:
    case USBDEVFS_CLEAR_HALT:
    case USBDEVFS_RESET:
    case USBDEVFS_RESETEP:
    case USBDEVFS_DISCONNECT_CLAIM:
      if (gone_) {
        umockdev_ioctl_client_complete(client, -1, ENODEV);
      } else {
        umockdev_ioctl_client_complete(client, 0, 0);
      }
      return TRUE;
    case USBDEVFS_GETDRIVER: umockdev_ioctl_client_complete(client, -1, ENODATA); return TRUE;
    case USBDEVFS_SUBMITURB: {
      if (gone_) {
        umockdev_ioctl_client_complete(client, -1, ENODEV);
        return TRUE;
      }
      UMockdevIoctlData* urb_data =
          umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr);
      auto* urb = reinterpret_cast<usbdevfs_urb*>(urb_data->data);
      UMockdevIoctlData* buf =
          umockdev_ioctl_data_resolve(urb_data, G_STRUCT_OFFSET(usbdevfs_urb, buffer),
                                      static_cast<gsize>(urb->buffer_length), nullptr);
      if (buf != nullptr) umockdev_ioctl_data_unref(buf);  // the parent keeps it
      Urb u{urb_data, urb->type == USBDEVFS_URB_TYPE_CONTROL, urb->endpoint, {}};
      if (u.control) {
        const auto* b = static_cast<const uint8_t*>(urb->buffer);
        Setup s{b[0], b[1], static_cast<uint16_t>(b[2] | (b[3] << 8)),
                static_cast<uint16_t>(b[4] | (b[5] << 8)),
                static_cast<uint16_t>(b[6] | (b[7] << 8))};
        std::vector<uint8_t> out;
        if ((s.request_type & 0x80) == 0) out.assign(b + 8, b + 8 + s.length);
        controls_.push_back({s, out});
        if (s.request_type == 0x80 && s.request == 6 && (s.value >> 8) == 3) {
          const uint8_t index = s.value & 0xFF;
          if (index == 0)
            u.reply.data = {4, 3, 0x09, 0x04};
          else if (index == 1)
            u.reply.data = string_descriptor("FakeCo");
          else if (index == 2)
            u.reply.data = string_descriptor(product_);
          else if (index == 3)
            u.reply.data = string_descriptor(serial_);
          else
            u.reply.stall = true;
        } else if (on_control) {
          u.reply = on_control(s, out);
          for (auto& [ep, bytes] : u.reply.then_send) queues_[ep].push_back(Item{bytes, false});
          for (uint8_t ep : u.reply.then_stall) queues_[ep].push_back(Item{{}, true});
        } else {
          u.reply.stall = true;
        }
        completed_.push_back(u);
      } else {
        pending_.push_back(u);
      }
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    case USBDEVFS_REAPURB:
    case USBDEVFS_REAPURBNDELAY: {
      if (completed_.empty() && gone_ && !pending_.empty()) {
        // What the kernel does to in-flight URBs when the device goes: they complete with
        // -ESHUTDOWN. (The real usbfs node also polls POLLERR; umockdev's node is a plain
        // file, so this completion is what tells libusb.)
        Urb u = pending_.front();
        pending_.erase(pending_.begin());
        auto* urb = reinterpret_cast<usbdevfs_urb*>(u.data->data);
        urb->status = -ESHUTDOWN;
        urb->actual_length = 0;
        completed_.push_back(u);
      }
      if (completed_.empty()) {
        for (size_t i = 0; i < pending_.size(); ++i) {
          if (fill(&pending_[i])) {
            completed_.push_back(pending_[i]);
            pending_.erase(pending_.begin() + static_cast<long>(i));
            break;
          }
        }
      } else if (completed_.front().control) {
        fill(&completed_.front());
      }
      if (completed_.empty()) {
        umockdev_ioctl_client_complete(client, -1, gone_ ? ENODEV : EAGAIN);
        return TRUE;
      }
      Urb u = completed_.front();
      completed_.pop_front();
      UMockdevIoctlData* ptr = umockdev_ioctl_data_resolve(arg, 0, sizeof(gpointer), nullptr);
      umockdev_ioctl_data_set_ptr(ptr, 0, u.data);
      umockdev_ioctl_data_unref(ptr);
      umockdev_ioctl_data_unref(u.data);
      umockdev_ioctl_client_complete(client, 0, 0);
      return TRUE;
    }
    case USBDEVFS_DISCARDURB: {
      // The argument is the urb's address itself (size 0): compare, never resolve.
      const gulong addr = reinterpret_cast<gulong>(*reinterpret_cast<void**>(arg->data));
      for (size_t i = 0; i < pending_.size(); ++i) {
        if (pending_[i].data->client_addr == addr) {
          Urb u = pending_[i];
          pending_.erase(pending_.begin() + static_cast<long>(i));
          auto* urb = reinterpret_cast<usbdevfs_urb*>(u.data->data);
          urb->status = -ENOENT;
          urb->actual_length = 0;
          completed_.push_front(u);
          umockdev_ioctl_client_complete(client, 0, 0);
          return TRUE;
        }
      }
      umockdev_ioctl_client_complete(client, -1, EINVAL);
      return TRUE;
    }
    default: return FALSE;
  }
}

}  // namespace ssmhost::testing
