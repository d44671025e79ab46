// The device layer against emulated hardware: the REAL libhidapi-hidraw and libusb-1.0 talk to
// umockdev's emulated /dev/hidraw0 and usbdevfs nodes. Run under umockdev-wrapper (ctest does).
#include "calipers.h"
#include "cloud_import.h"
#include "head_model_support.h"
#include "scan_session.h"
#include "scanner_device.h"
#include "umockdev_support.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>
#include <random>
#include <thread>

namespace ssmhost {
namespace {

using testing::ControlReply;
using testing::HidrawDevice;
using testing::Setup;
using testing::UsbDevice;

#define REQUIRE_UMOCKDEV()                                                         \
  if (!testing::in_mock_environment()) {                                           \
    GTEST_SKIP() << "not under umockdev-wrapper (ctest runs these tests with it)"; \
  }

using Clock = std::chrono::steady_clock;
long ms_since(Clock::time_point t) {
  return static_cast<long>(
      std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t).count());
}

std::vector<uint8_t> key(uint8_t usage, uint8_t mods = 0) {
  return {mods, 0, usage, 0, 0, 0, 0, 0};
}
const std::vector<uint8_t> kUp(8, 0);

uint8_t usage_of(char c) {
  if (c >= '1' && c <= '9') return static_cast<uint8_t>(0x1E + c - '1');
  if (c == '0') return 0x27;
  if (c == '.') return 0x37;
  if (c == '-') return 0x2D;
  if (c == '\r') return 0x28;
  if (c == 'x') return 0x1B;  // a stray key
  return 0;
}

void type_on(HidrawDevice* dev, const std::string& text) {
  for (char c : text) {
    dev->push(key(usage_of(c)));
    dev->push(kUp);
  }
}

struct LogCapture {
  std::vector<std::string> events;
  static void fn(void* user, const char* event, const DeviceInfo& info, const char* detail) {
    static_cast<LogCapture*>(user)->events.push_back(std::string(event) + " " + info.id() + " " +
                                                     info.serial + " " + detail);
  }
  bool has(const std::string& prefix) const {
    for (const auto& e : events) {
      if (e.rfind(prefix, 0) == 0) return true;
    }
    return false;
  }
};

AllowEntry entry(const char* line) {
  std::vector<AllowEntry> out;
  Error e;
  EXPECT_EQ(parse_allowlist(line, &out, &e), SSM_OK) << e.message;
  return out.empty() ? AllowEntry{} : out[0];
}

// ---------------------------------------------------------------------------------------------
// hidraw: keyboard-wedge caliper and Digimatic bridge
// ---------------------------------------------------------------------------------------------

TEST(UmockdevHid, EnumerationSeesTheEmulatedDevice) {
  REQUIRE_UMOCKDEV();
  HidrawDevice dev("wedge");
  std::vector<DeviceInfo> found;
  Error e;
  ASSERT_EQ(hid_transport().enumerate(&found, &e), SSM_OK) << e.message;
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].vid, 0x1209);
  EXPECT_EQ(found[0].pid, 0xC0DE);
  EXPECT_EQ(found[0].serial, "WDG0042");
  EXPECT_EQ(found[0].path, "/dev/hidraw0");
}

TEST(UmockdevHid, WedgeCaliperReadings) {
  REQUIRE_UMOCKDEV();
  HidrawDevice dev("wedge");
  LogCapture log;
  auto caliper = make_caliper(entry("wedge hid 1209:c0de"), &LogCapture::fn, &log);
  type_on(&dev, "152.34\r");
  Reading r;
  Error e;
  ASSERT_EQ(caliper->next(2000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 152.34);
  EXPECT_EQ(r.device, "hid:1209:c0de");
  EXPECT_EQ(r.serial, "WDG0042");
  EXPECT_EQ(r.raw, "152.34\\r");
  EXPECT_GT(r.timestamp_ns, 0);
  EXPECT_TRUE(log.has("opened hid:1209:c0de"));
  // Held key (repeated reports) and a second reading on the same handle.
  dev.push(key(usage_of('9')));
  dev.push(key(usage_of('9')));
  dev.push(key(usage_of('9')));
  dev.push(kUp);
  type_on(&dev, "8\r");
  ASSERT_EQ(caliper->next(2000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 98.0);
}

TEST(UmockdevHid, WedgeGarbageShortReportsAndTimeout) {
  REQUIRE_UMOCKDEV();
  HidrawDevice dev("wedge");
  auto caliper = make_caliper(entry("wedge hid 1209:c0de"), nullptr, nullptr);
  Reading r;
  Error e;
  type_on(&dev, "15x2\r");
  EXPECT_EQ(caliper->next(2000, &r, &e), SSM_ERROR_MALFORMED);
  EXPECT_EQ(r.raw, "15<0x1B>2\\r");
  // A short report (5 bytes) is refused, not padded into a key press.
  dev.push({0, 0, 0x1E, 0, 0});
  EXPECT_EQ(caliper->next(2000, &r, &e), SSM_ERROR_MALFORMED);
  EXPECT_NE(e.message.find("5 bytes"), std::string::npos) << e.message;
  // The stream recovers on the next whole report.
  type_on(&dev, "7\r");
  ASSERT_EQ(caliper->next(2000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 7.0);
  // Nothing typed: TIMEOUT after the timeout, not before, not much later.
  const auto t0 = Clock::now();
  EXPECT_EQ(caliper->next(300, &r, &e), SSM_ERROR_TIMEOUT);
  const long waited = ms_since(t0);
  EXPECT_GE(waited, 250);
  EXPECT_LT(waited, 3000);
  // Digits without Enter: also a timeout, and the partial line is not a reading.
  type_on(&dev, "12");
  EXPECT_EQ(caliper->next(300, &r, &e), SSM_ERROR_TIMEOUT);
  EXPECT_EQ(r.raw, "12");
  type_on(&dev, "7\r");
  ASSERT_EQ(caliper->next(2000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 7.0);  // not 127
}

TEST(UmockdevHid, WedgeUnplugMidReadThenReplug) {
  REQUIRE_UMOCKDEV();
  HidrawDevice dev("wedge");
  LogCapture log;
  auto caliper = make_caliper(entry("wedge hid 1209:c0de"), &LogCapture::fn, &log);
  Reading r;
  Error e;
  type_on(&dev, "1\r");
  ASSERT_EQ(caliper->next(2000, &r, &e), SSM_OK) << e.message;
  type_on(&dev, "15");  // half a reading, then the cable is pulled
  std::thread puller([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    dev.unplug();
  });
  const auto t0 = Clock::now();
  const ssm_status s = caliper->next(6000, &r, &e);
  puller.join();
  EXPECT_EQ(s, SSM_ERROR_DISCONNECTED) << ssm_status_name(s) << " " << e.message;
  EXPECT_LT(ms_since(t0), 5000);
  EXPECT_TRUE(log.has("disconnected hid:1209:c0de"));
  // While unplugged: not found, cleanly.
  EXPECT_EQ(caliper->next(200, &r, &e), SSM_ERROR_NOT_FOUND) << e.message;
  dev.replug();
  type_on(&dev, "42\r");
  ASSERT_EQ(caliper->next(2000, &r, &e), SSM_OK) << ssm_status_name(e.status) << " " << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 42.0);  // the half reading before the unplug is gone
}

TEST(UmockdevHid, AllowlistIgnoresOtherDevices) {
  REQUIRE_UMOCKDEV();
  HidrawDevice dev("wedge");
  LogCapture log;
  auto wrong_serial = make_caliper(entry("wedge hid 1209:c0de OTHER"), &LogCapture::fn, &log);
  Reading r;
  Error e;
  EXPECT_EQ(wrong_serial->next(200, &r, &e), SSM_ERROR_NOT_FOUND);
  EXPECT_NE(e.message.find("OTHER"), std::string::npos);
  EXPECT_TRUE(log.has("ignored hid:1209:c0de WDG0042 not in allowlist"));
  auto right_serial = make_caliper(entry("wedge hid 1209:c0de WDG0042"), nullptr, nullptr);
  type_on(&dev, "3\r");
  EXPECT_EQ(right_serial->next(2000, &r, &e), SSM_OK) << e.message;
}

TEST(UmockdevHid, DigimaticBridgeReports) {
  REQUIRE_UMOCKDEV();
  HidrawDevice dev("digimatic");
  auto caliper = make_caliper(entry("digimatic hid 1209:d161"), nullptr, nullptr);
  Reading r;
  Error e;
  dev.push({0xD1, 0xFF, 0xFF, 0x08, 0x21, 0x43, 0x35, 0x00});  // FFFF 8 012345 3 0 = -12.345 mm
  ASSERT_EQ(caliper->next(2000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, -12.345);
  EXPECT_EQ(r.serial, "DGM0007");
  EXPECT_EQ(r.raw, "D1 FF FF 08 21 43 35 00");
  dev.push({0xDE, 0x01, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(caliper->next(2000, &r, &e), SSM_ERROR_TIMEOUT);
  dev.push({0xD1, 0xFF, 0xFF, 0x00, 0xA0, 0x00, 0x32, 0x00});  // a nibble of 0xA
  EXPECT_EQ(caliper->next(2000, &r, &e), SSM_ERROR_MALFORMED);
  dev.push({0xD1, 0xFF});
  EXPECT_EQ(caliper->next(2000, &r, &e), SSM_ERROR_MALFORMED);
}

// ---------------------------------------------------------------------------------------------
// libusb: Mitutoyo USB-ITN in vendor mode
// ---------------------------------------------------------------------------------------------

std::vector<uint8_t> padded(const std::string& s) {
  std::vector<uint8_t> r(s.begin(), s.end());
  r.resize(8, 0);
  return r;
}

// A USB-ITN cable: vendor mode handshake, then "1\r" -> the reply frames in `replies`.
// Declared before the emulated device so that it outlives it.
struct Testbed {
  UMockdevTestbed* tb = umockdev_testbed_new();
  ~Testbed() { g_clear_object(&tb); }
};

struct ItnCable {
  Testbed bed;
  UMockdevTestbed* tb = bed.tb;
  UsbDevice dev{tb, "itn", "/dev/bus/usb/001/004", "ITN0815", "USB-ITN"};
  std::deque<std::vector<std::vector<uint8_t>>> replies;
  bool stall_command = false;
  bool stall_reply = false;
  std::mutex m;

  ItnCable() {
    dev.on_control = [this](const Setup& s, const std::vector<uint8_t>& out) {
      ControlReply r;
      if (s.request_type == 0x40 && s.request == 1 && s.value == 0xA5A5) return r;
      if (s.request_type == 0xC0 && s.request == 2) {
        r.data = {0x01};
        return r;
      }
      if (s.request_type == 0x40 && s.request == 3 && out == std::vector<uint8_t>{'1', '\r'}) {
        std::lock_guard<std::mutex> lock(m);
        if (stall_command) {
          r.stall = true;
          return r;
        }
        if (stall_reply) {
          r.then_stall.push_back(0x81);
          stall_reply = false;
        } else if (!replies.empty()) {
          for (auto& rep : replies.front()) r.then_send.push_back({0x81, rep});
          replies.pop_front();
        }
        return r;
      }
      r.stall = true;
      return r;
    };
  }
  void reply(std::vector<std::vector<uint8_t>> reports) {
    std::lock_guard<std::mutex> lock(m);
    replies.push_back(std::move(reports));
  }
};

TEST(UmockdevUsb, ItnVendorModeReading) {
  REQUIRE_UMOCKDEV();
  ItnCable cable;
  std::vector<DeviceInfo> found;
  Error e;
  ASSERT_EQ(usb_transport().enumerate(&found, &e), SSM_OK) << e.message;
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].serial, "ITN0815");  // read with a GET_DESCRIPTOR the emulator answered
  EXPECT_EQ(found[0].product, "USB-ITN");

  auto caliper = make_caliper(entry("itn usb 0fe7:4001"), nullptr, nullptr);
  cable.reply({padded("01A+0001"), padded("2.345\r")});
  Reading r;
  ASSERT_EQ(caliper->next(2000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 12.345);
  EXPECT_EQ(r.device, "usb:0fe7:4001");
  EXPECT_EQ(r.serial, "ITN0815");
  EXPECT_EQ(r.raw, "01A+00012.345\\r");
  // The control sequence the cable saw, in order (string descriptor reads aside).
  std::vector<std::string> seen;
  for (const auto& [s, data] : cable.dev.controls()) {
    if (s.request_type == 0x80) continue;
    char b[64];
    std::snprintf(b, sizeof b, "%02X/%02X/%04X/%zu", s.request_type, s.request, s.value,
                  data.size());
    seen.push_back(b);
  }
  EXPECT_EQ(seen, (std::vector<std::string>{"40/01/A5A5/0", "C0/02/0000/0", "40/03/0000/2"}));
}

TEST(UmockdevUsb, ItnErrorsStallsTimeoutsAndGarbage) {
  REQUIRE_UMOCKDEV();
  ItnCable cable;
  auto caliper = make_caliper(entry("itn usb 0fe7:4001"), nullptr, nullptr);
  Reading r;
  Error e;
  cable.reply({padded("911\r")});
  EXPECT_EQ(caliper->next(2000, &r, &e), SSM_ERROR_TIMEOUT);
  EXPECT_NE(e.message.find("911"), std::string::npos);
  cable.reply({padded("918\r")});
  EXPECT_EQ(caliper->next(2000, &r, &e), SSM_ERROR_DEVICE);
  cable.reply({padded("01A+12x4"), padded("\r")});
  EXPECT_EQ(caliper->next(2000, &r, &e), SSM_ERROR_MALFORMED);
  EXPECT_EQ(r.raw, "01A+12x4\\r");
  // A reply without CR: the read times out, nothing is accepted.
  cable.reply({padded("01A+0001")});
  auto t0 = Clock::now();
  EXPECT_EQ(caliper->next(400, &r, &e), SSM_ERROR_TIMEOUT) << e.message;
  EXPECT_LT(ms_since(t0), 2000);
  // The late rest of that reply, then a new request: the new reply is the one decoded.
  cable.dev.push_in(0x81, padded("2.000\r"));
  cable.reply({padded("01A+0003"), padded("3.000\r")});
  ASSERT_EQ(caliper->next(2000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 33.0);
  // Silence: no reply at all.
  t0 = Clock::now();
  EXPECT_EQ(caliper->next(300, &r, &e), SSM_ERROR_TIMEOUT) << e.message;
  EXPECT_GE(ms_since(t0), 250);
  EXPECT_LT(ms_since(t0), 2000);
  // A stalled command request.
  {
    std::lock_guard<std::mutex> lock(cable.m);
    cable.stall_command = true;
  }
  EXPECT_EQ(caliper->next(1000, &r, &e), SSM_ERROR_DEVICE);
  EXPECT_NE(e.message.find("stall"), std::string::npos) << e.message;
  {
    std::lock_guard<std::mutex> lock(cable.m);
    cable.stall_command = false;
  }
  // The interrupt endpoint stalls instead of answering.
  {
    std::lock_guard<std::mutex> lock(cable.m);
    cable.stall_reply = true;
  }
  EXPECT_EQ(caliper->next(1000, &r, &e), SSM_ERROR_DEVICE) << e.message;
  // And afterwards a good reading on the same handle.
  cable.reply({padded("01A-0000"), padded(".500\r")});
  ASSERT_EQ(caliper->next(2000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, -0.5);
}

TEST(UmockdevUsb, ItnUnplugMidReadThenReplug) {
  REQUIRE_UMOCKDEV();
  ItnCable cable;
  auto caliper = make_caliper(entry("itn usb 0fe7:4001"), nullptr, nullptr);
  Reading r;
  Error e;
  cable.reply({padded("01A+0001")});  // half a frame, then the cable goes
  std::thread puller([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    cable.dev.set_disconnected(true);
  });
  auto t0 = Clock::now();
  const ssm_status s = caliper->next(6000, &r, &e);
  puller.join();
  EXPECT_EQ(s, SSM_ERROR_DISCONNECTED) << ssm_status_name(s) << " " << e.message;
  EXPECT_LT(ms_since(t0), 5000);
  cable.dev.remove();
  EXPECT_EQ(caliper->next(200, &r, &e), SSM_ERROR_NOT_FOUND)
      << ssm_status_name(e.status) << " " << e.message;
  cable.dev.add();
  cable.dev.set_disconnected(false);
  cable.reply({padded("01A+0150"), padded(".070\r")});
  ASSERT_EQ(caliper->next(2000, &r, &e), SSM_OK) << ssm_status_name(e.status) << " " << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 150.07);
}

// ---------------------------------------------------------------------------------------------
// libusb: scanner streaming "ssm scanner stream v1"
// ---------------------------------------------------------------------------------------------

namespace ss = scanstream;

struct Scanner {
  Testbed bed;
  UMockdevTestbed* tb = bed.tb;
  UsbDevice dev{tb, "scanner", "/dev/bus/usb/001/003", "SCN0001", "Handheld 3D Scanner"};
  std::vector<std::vector<uint8_t>> stream;  // what START sends
  uint32_t started_id = 0;
  int stops = 0;

  Scanner() {
    dev.on_control = [this](const Setup& s, const std::vector<uint8_t>& out) {
      ControlReply r;
      if (s.request_type == ss::kRequestTypeIn && s.request == ss::kRequestIdentify) {
        ss::Identity id;
        id.version = ss::kVersion;
        id.max_points_per_frame = 200;
        id.capabilities = 1;
        std::strcpy(id.serial, "SCN0001");
        std::strcpy(id.model, "Handheld 3D Scanner");
        r.data.resize(ss::kIdentifyBytes);
        ss::encode_identity(id, r.data.data());
        return r;
      }
      if (s.request_type == ss::kRequestTypeOut && s.request == ss::kRequestStart &&
          out.size() == 4) {
        std::memcpy(&started_id, out.data(), 4);
        for (auto& f : stream) r.then_send.push_back({0x81, f});
        return r;
      }
      if (s.request_type == ss::kRequestTypeOut && s.request == ss::kRequestStop) {
        ++stops;
        return r;
      }
      r.stall = true;
      return r;
    };
  }
};

std::vector<float> cloud(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-100.f, 100.f);
  std::vector<float> xyz(3 * n);
  for (float& v : xyz) v = u(rng);
  return xyz;
}

std::vector<std::vector<uint8_t>> frames(const std::vector<float>& xyz, uint32_t id, size_t per) {
  std::vector<std::vector<uint8_t>> out;
  const size_t n = xyz.size() / 3;
  uint32_t seq = 0;
  for (size_t first = 0; first < n; first += per, ++seq) {
    out.push_back(ss::encode_points_frame(id, seq, xyz.data() + 3 * first, nullptr,
                                          static_cast<uint32_t>(std::min(per, n - first))));
  }
  out.push_back(ss::encode_end_frame(id, seq, seq, n, false));
  return out;
}

TEST(UmockdevScanner, CleanStreamDuplicatesAndReordering) {
  REQUIRE_UMOCKDEV();
  Scanner sc;
  const auto xyz = cloud(1000, 1);
  sc.stream = frames(xyz, 77, 200);                       // 5 point frames + end
  std::swap(sc.stream[1], sc.stream[2]);                  // out of order
  sc.stream.insert(sc.stream.begin() + 3, sc.stream[3]);  // a duplicate
  Port port(entry("scanner usb 1234:5678"));
  CaptureOptions opt;
  opt.scan_id = 77;
  opt.frame_timeout_ms = 1000;
  ss::Scan scan;
  Error e;
  ASSERT_EQ(scanner_capture(&port, opt, &scan, nullptr, &e), SSM_OK) << e.message;
  EXPECT_EQ(sc.started_id, 77u);
  EXPECT_EQ(sc.stops, 1);
  EXPECT_TRUE(scan.complete);
  EXPECT_EQ(scan.xyz, xyz);
  EXPECT_EQ(scan.stats.duplicates, 1u);
  EXPECT_EQ(scan.stats.out_of_order, 1u);
  EXPECT_EQ(port.info().serial, "SCN0001");
}

TEST(UmockdevScanner, LostAndCorruptFramesRefusedOrFlagged) {
  REQUIRE_UMOCKDEV();
  Scanner sc;
  const auto xyz = cloud(1000, 2);
  sc.stream = frames(xyz, 5, 200);
  sc.stream.erase(sc.stream.begin() + 1);       // lost frame 1
  sc.stream[2][ss::kHeaderBytes + 17] ^= 0x04;  // CRC error in frame 3
  Port port(entry("scanner usb 1234:5678"));
  CaptureOptions opt;
  opt.scan_id = 5;
  opt.frame_timeout_ms = 1000;
  ss::Scan scan;
  ss::AssemblyStats stats;
  Error e;
  EXPECT_EQ(scanner_capture(&port, opt, &scan, &stats, &e), SSM_ERROR_MALFORMED);
  EXPECT_NE(e.message.find("2 of 5 frames missing (first: 1)"), std::string::npos) << e.message;
  opt.assembly.allow_gaps = true;
  ASSERT_EQ(scanner_capture(&port, opt, &scan, &stats, &e), SSM_OK) << e.message;
  EXPECT_FALSE(scan.complete);
  EXPECT_EQ(scan.missing_frames, (std::vector<uint32_t>{1, 3}));
  EXPECT_EQ(scan.stats.corrupt, 1u);
  EXPECT_EQ(scan.xyz.size(), 600u * 3);
}

TEST(UmockdevScanner, StallTimeoutAndUnplugMidStream) {
  REQUIRE_UMOCKDEV();
  Scanner sc;
  const auto xyz = cloud(600, 3);
  auto all = frames(xyz, 9, 200);
  Port port(entry("scanner usb 1234:5678"));
  CaptureOptions opt;
  opt.scan_id = 9;
  opt.frame_timeout_ms = 300;
  ss::Scan scan;
  ss::AssemblyStats stats;
  Error e;
  // No end frame: the capture times out after the frame timeout.
  sc.stream.assign(all.begin(), all.end() - 1);
  auto t0 = Clock::now();
  EXPECT_EQ(scanner_capture(&port, opt, &scan, &stats, &e), SSM_ERROR_TIMEOUT) << e.message;
  EXPECT_LT(ms_since(t0), 2000);
  EXPECT_EQ(stats.frames_accepted, 3u);
  // A stalled bulk endpoint before the first frame.
  sc.stream = all;
  sc.dev.stall_next_in(0x81);
  EXPECT_EQ(scanner_capture(&port, opt, &scan, &stats, &e), SSM_ERROR_DEVICE) << e.message;
  // Drain what the stalled capture left queued, then unplug mid-stream.
  sc.dev.set_disconnected(false);
  while (sc.dev.in_queue(0x81) > 0) {
    size_t n = 0;
    std::vector<uint8_t> buf(ss::kMaxFrameBytes);
    if (port.read(0x81, buf.data(), buf.size(), &n, 200, &e) != SSM_OK) break;
  }
  sc.stream.assign(all.begin(), all.begin() + 1);
  std::thread puller([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    sc.dev.set_disconnected(true);
  });
  opt.frame_timeout_ms = 6000;
  t0 = Clock::now();
  EXPECT_EQ(scanner_capture(&port, opt, &scan, &stats, &e), SSM_ERROR_DISCONNECTED) << e.message;
  puller.join();
  EXPECT_LT(ms_since(t0), 5000);
  EXPECT_FALSE(port.is_open());
}

}  // namespace
}  // namespace ssmhost

namespace ssmhost {
namespace {

// The scan mode of ssm-host: a refused scan, then a flagged incomplete one: its PLY, the model
// fitted to it (the default model; the stream carries a synthetic scan of a known instance of
// it) checked against the kernel called from Python, and the report and log saying it is
// incomplete.
TEST(UmockdevScanner, ScanSessionWritesPlyAndFitsIncompleteScan) {
  if (!testing::in_mock_environment()) GTEST_SKIP() << "needs umockdev-wrapper";
  char tmpl[] = "/tmp/ssm-host-scan-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  ASSERT_TRUE(make_scan_cloud(default_model_path(), dir + "/head.ply", 2000, 11, 0.2));
  PointCloud head;
  Error e;
  ASSERT_EQ(import_point_cloud((dir + "/head.ply").c_str(), &head, &e), SSM_OK) << e.message;
  const std::vector<float>& xyz = head.xyz;
  Scanner sc;
  sc.stream = frames(xyz, 3, 200);  // 10 point frames + end
  sc.stream.erase(sc.stream.begin() + 1);
  AuditLog audit;
  ASSERT_EQ(audit.open(dir + "/audit.jsonl", nullptr), SSM_OK);
  ScanSessionOptions o;
  o.capture.scan_id = 3;
  o.capture.frame_timeout_ms = 1000;
  o.output_path = dir + "/scan.ply";
  o.fit.template_path = dir + "/scan-template.stl";
  o.fit.report_path = dir + "/scan-fit.json";
  FILE* prompts = std::fopen("/dev/null", "w");
  EXPECT_EQ(run_scan_session(o, entry("scanner usb 1234:5678"), &audit, prompts, &e),
            SSM_ERROR_MALFORMED);
  for (const std::string& path : {o.output_path, o.fit.template_path, o.fit.report_path}) {
    FILE* f = std::fopen(path.c_str(), "r");
    EXPECT_EQ(f, nullptr) << path;  // refused: no file
    if (f) std::fclose(f);
  }
  o.capture.assembly.allow_gaps = true;
  ASSERT_EQ(run_scan_session(o, entry("scanner usb 1234:5678"), &audit, prompts, &e), SSM_OK)
      << e.message;
  std::fclose(prompts);
  std::ifstream ply(o.output_path);
  std::stringstream text;
  text << ply.rdbuf();
  EXPECT_NE(text.str().find("comment INCOMPLETE SCAN: missing frames 1\n"), std::string::npos);
  EXPECT_NE(text.str().find("element vertex 1800\n"), std::string::npos);
  // The first vertex reads back as the float that was sent.
  const std::string body = text.str().substr(text.str().find("end_header\n") + 11);
  float x = 0, y = 0, z = 0;
  ASSERT_EQ(std::sscanf(body.c_str(), "%g %g %g", &x, &y, &z), 3);
  EXPECT_EQ(x, xyz[0]);
  EXPECT_EQ(z, xyz[2]);
  // The fitted template: the kernel's own fit of the same 1,800 points, float for float; a
  // tenth of the scan missing still leaves the surface on the sampled instance.
  EXPECT_EQ(check_scan_fit(default_model_path(), o.output_path, o.fit.template_path,
                           "--truth " + dir + "/head.ply.truth --max-surface-distance 0.15"),
            0);
  std::ifstream reportf(o.fit.report_path);
  std::stringstream report;
  report << reportf.rdbuf();
  EXPECT_NE(
      report.str().find("\"source\": \"scanner\", \"from\": \"usb:1234:5678 serial SCN0001\""),
      std::string::npos)
      << report.str();
  EXPECT_NE(report.str().find(
                "\"points\": 1800, \"complete\": false, \"missing_frames\": [1], \"warning\": "
                "\"INCOMPLETE SCAN: missing frames 1;"),
            std::string::npos)
      << report.str();
  std::ifstream logf(dir + "/audit.jsonl");
  std::stringstream log;
  log << logf.rdbuf();
  EXPECT_NE(log.str().find("\"decision\":\"refused\""), std::string::npos) << log.str();
  EXPECT_NE(log.str().find("\"missing_frames\":\"1\",\"decision\":\"incomplete, flagged\""),
            std::string::npos)
      << log.str();
  EXPECT_NE(log.str().find("\"event\":\"scan_fit\""), std::string::npos) << log.str();
  EXPECT_NE(log.str().find("\"complete\":\"no, missing frames 1\""), std::string::npos)
      << log.str();
  EXPECT_NE(log.str().find("\"decision\":\"fitted, scan incomplete\""), std::string::npos)
      << log.str();
  (void)std::system(("rm -rf " + dir).c_str());
}

}  // namespace
}  // namespace ssmhost
