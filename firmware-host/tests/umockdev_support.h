// Emulated devices for the real libhidapi-hidraw and libusb-1.0, in-process with umockdev.
// Run the test program under umockdev-wrapper (or LD_PRELOAD=libumockdev-preload.so.0).
#pragma once

#include <umockdev.h>

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace ssmhost::testing {

bool in_mock_environment();
std::string data_file(const char* name);

// A testbed with one hidraw device (/dev/hidraw0) from tests/data/<name>.umockdev + .ioctl.
class HidrawDevice {
 public:
  explicit HidrawDevice(const char* name);
  ~HidrawDevice();
  void push(const std::vector<uint8_t>& bytes);  // what the device "sends"
  void unplug();
  void replug();
  UMockdevTestbed* testbed() { return testbed_; }

 private:
  void create();
  std::string name_;
  UMockdevTestbed* testbed_ = nullptr;
  std::string syspath_;
};

struct ControlReply {
  bool stall = false;
  std::vector<uint8_t> data;  // IN data (truncated to wLength)
  // Transfers the device queues on IN endpoints as a consequence (e.g. frames after START).
  std::vector<std::pair<uint8_t, std::vector<uint8_t>>> then_send;
  std::vector<uint8_t> then_stall;  // endpoints whose next IN transfer stalls, after then_send
};

struct Setup {
  uint8_t request_type, request;
  uint16_t value, index, length;
};

// A programmable usbdevfs device: control requests answered by a callback, IN transfers served
// from per-endpoint queues, and faults (stall, disconnect, silence) on demand.
class UsbDevice {
 public:
  UsbDevice(UMockdevTestbed* testbed, const char* name, const char* devnode, std::string serial,
            std::string product);
  ~UsbDevice();

  std::function<ControlReply(const Setup&, const std::vector<uint8_t>& out_data)> on_control;

  void push_in(uint8_t endpoint, std::vector<uint8_t> data);
  void stall_next_in(uint8_t endpoint);
  void set_disconnected(bool gone);
  void remove();  // take the device out of sysfs (unplugged for enumeration too)
  void add();     // and back
  std::vector<std::pair<Setup, std::vector<uint8_t>>> controls();  // requests seen so far
  size_t in_queue(uint8_t endpoint);

 private:
  struct Item {
    std::vector<uint8_t> data;
    bool stall = false;
  };
  struct Urb {
    UMockdevIoctlData* data;  // owned ref
    bool control;
    uint8_t endpoint;
    ControlReply reply;  // control only
  };
  static gboolean handle(UMockdevIoctlBase* base, UMockdevIoctlClient* client, gpointer self);
  gboolean handle_ioctl(UMockdevIoctlClient* client);
  bool fill(Urb* urb);  // completes an urb if it can; false when it must wait

  UMockdevTestbed* testbed_;
  std::string name_, devnode_, serial_, product_, syspath_;
  UMockdevIoctlBase* handler_ = nullptr;
  std::mutex mutex_;
  bool gone_ = false;
  std::map<uint8_t, std::deque<Item>> queues_;
  std::vector<Urb> pending_;
  std::deque<Urb> completed_;
  std::vector<std::pair<Setup, std::vector<uint8_t>>> controls_;
};

}  // namespace ssmhost::testing
