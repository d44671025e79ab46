// The Sylvac/TESA Opto driver over the real serial transport, against a real pseudo-terminal:
// the host opens the slave end (a tty, so open / tcgetattr / tcsetattr / poll / read / write are
// the real calls) and a thread plays the instrument on the master end. Parity and stop bits are
// accepted by a pty but have no physical effect; the test checks they were set.
#include "fake_opto.h"
#include "head_model_support.h"
#include "session.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "text_support.h"

namespace ssmhost {
namespace {

using testing::count;
using testing::read_all;

using testing::FakeOpto;
using testing::kHangUp;

struct TempDir {
  std::string path;
  TempDir() {
    char tmpl[] = "/tmp/ssm-host-opto-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() { (void)std::system(("rm -rf " + path).c_str()); }
};

struct Events {
  std::vector<std::string> lines;  // "event|device|serial|detail"
  static void log(void* user, const char* event, const DeviceInfo& info, const char* detail) {
    static_cast<Events*>(user)->lines.push_back(std::string(event) + "|" + info.id() + "|" +
                                                info.serial + "|" + (detail ? detail : ""));
  }
  size_t count_of(const std::string& event) const {
    size_t n = 0;
    for (const std::string& l : lines) n += l.rfind(event + "|", 0) == 0;
    return n;
  }
};

std::unique_ptr<ReadingSource> opto_caliper(const std::string& line, Events* events) {
  std::vector<AllowEntry> entries;
  Error e;
  EXPECT_EQ(parse_allowlist(line, &entries, &e), SSM_OK) << e.message;
  EXPECT_EQ(entries.size(), 1u);
  return make_caliper(entries.at(0), &Events::log, events);
}

TEST(OptoSerial, ReadingsIdentificationAndTermios) {
  TempDir dir;
  FakeOpto opto(dir.path);
  Events events;
  auto caliper = opto_caliper("opto serial " + opto.link() + "\n", &events);
  opto.reply("+123.456\r");
  opto.reply("-0.125\r");
  opto.reply(" 95.40\r\n");  // a space is a plus sign; a trailing LF is not part of the next reply
  opto.reply("+0.010\r");
  Reading r;
  Error e;
  const int64_t before = now_ns();
  ASSERT_EQ(caliper->next(1000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 123.456);
  EXPECT_EQ(r.device, "serial:" + opto.link());
  EXPECT_EQ(r.serial, "SY289.1");
  EXPECT_EQ(r.raw, "+123.456\\r");
  EXPECT_GE(r.timestamp_ns, before);
  EXPECT_LE(r.timestamp_ns, now_ns());
  ASSERT_EQ(caliper->next(1000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, -0.125);
  ASSERT_EQ(caliper->next(1000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 95.4);
  ASSERT_EQ(caliper->next(1000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 0.01);
  EXPECT_EQ(opto.requests(), (std::vector<std::string>{"ID?", "?", "?", "?", "?"}));
  ASSERT_EQ(events.count_of("opened"), 1u);
  ASSERT_EQ(events.count_of("identified"), 1u);
  EXPECT_EQ(events.lines[1], "identified|serial:" + opto.link() + "|SY289.1|reply SY289.1\\r");

  // The port as the host left it: raw, 2 stop bits, even (not odd) parity, 4800 baud, no flow
  // control. The pty driver forces CS8 and clears PARENB whatever is asked (drivers/tty/pty.c),
  // so 7 data bits and the parity enable are checked on the settings themselves below.
  const termios t = opto.slave_termios();
  EXPECT_TRUE(t.c_cflag & CSTOPB);
  EXPECT_FALSE(t.c_cflag & PARODD);
  EXPECT_TRUE(t.c_cflag & CLOCAL);
  EXPECT_TRUE(t.c_cflag & CREAD);
  EXPECT_FALSE(t.c_cflag & CRTSCTS);
  EXPECT_FALSE(t.c_lflag & (ICANON | ECHO | ISIG | IEXTEN));
  EXPECT_FALSE(t.c_iflag & (ICRNL | IXON | ISTRIP | IGNPAR));
  EXPECT_TRUE(t.c_iflag & INPCK);
  EXPECT_TRUE(t.c_iflag & PARMRK);
  EXPECT_FALSE(t.c_oflag & OPOST);
  EXPECT_EQ(t.c_cc[VMIN], 1);
  EXPECT_EQ(t.c_cc[VTIME], 0);
  EXPECT_EQ(cfgetispeed(&t), static_cast<speed_t>(B4800));
  EXPECT_EQ(cfgetospeed(&t), static_cast<speed_t>(B4800));
  termios want = t;
  want.c_cflag |= PARODD | CS8;  // what serial_settings must clear
  ASSERT_TRUE(serial_settings(&want, 4800));
  EXPECT_EQ(want.c_cflag & CSIZE, static_cast<tcflag_t>(CS7));
  EXPECT_TRUE(want.c_cflag & PARENB);
  EXPECT_FALSE(want.c_cflag & PARODD);
  EXPECT_TRUE(want.c_cflag & CSTOPB);
  EXPECT_FALSE(serial_settings(&want, 4801));
}

TEST(OptoSerial, PriRequestBaudAndInchMode) {
  TempDir dir;
  FakeOpto opto(dir.path);
  opto.set_identification("ERR1\r");  // an instrument that does not know the command
  Events events;
  auto caliper =
      opto_caliper("opto serial " + opto.link() + " baud=9600 request=PRI unit=in\n", &events);
  opto.reply("+4.5000\r");
  opto.reply("-0.0100\r");
  opto.reply("+100.00 mm\r");  // an explicit suffix wins over the configured unit
  Reading r;
  Error e;
  ASSERT_EQ(caliper->next(1000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 4.5 * 25.4);
  EXPECT_EQ(r.serial, "");  // not identified
  ASSERT_EQ(caliper->next(1000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, -0.01 * 25.4);
  ASSERT_EQ(caliper->next(1000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 100.0);
  EXPECT_EQ(opto.requests(), (std::vector<std::string>{"ID?", "PRI", "PRI", "PRI"}));
  ASSERT_EQ(events.count_of("identified"), 1u);
  EXPECT_NE(events.lines[1].find("not identified (ID?): Opto ERR1"), std::string::npos)
      << events.lines[1];
  const termios t = opto.slave_termios();
  EXPECT_EQ(cfgetispeed(&t), static_cast<speed_t>(B9600));
  EXPECT_EQ(cfgetospeed(&t), static_cast<speed_t>(B9600));
}

TEST(OptoSerial, ErrorRepliesMapToStatuses) {
  TempDir dir;
  FakeOpto opto(dir.path);
  Events events;
  auto caliper = opto_caliper("opto serial " + opto.link() + " ident=none\n", &events);
  const struct {
    const char* reply;
    ssm_status status;
    const char* says;
  } cases[] = {{"ERR0\r", SSM_ERROR_DEVICE, "sensor"},
               {"ERR1\r", SSM_ERROR_DEVICE, "command not understood"},
               {"ERR2\r", SSM_ERROR_CHECKSUM, "parity"},
               {"ERR3\r", SSM_ERROR_IMPLAUSIBLE, "out of range"},
               {"ERR7\r", SSM_ERROR_DEVICE, "ERR7"}};
  for (const auto& c : cases) {
    opto.reply(c.reply);
    Reading r;
    Error e;
    EXPECT_EQ(caliper->next(1000, &r, &e), c.status) << c.reply;
    EXPECT_NE(e.message.find(c.says), std::string::npos) << e.message;
    EXPECT_EQ(r.raw, escape_bytes(std::string(c.reply))) << c.reply;
    EXPECT_EQ(r.device, "serial:" + opto.link());
  }
  EXPECT_EQ(opto.requests().front(), "?");  // ident=none: no identification asked
  EXPECT_EQ(events.count_of("identified"), 0u);
}

TEST(OptoSerial, GarbageAndShortLinesAreRejected) {
  TempDir dir;
  FakeOpto opto(dir.path);
  Events events;
  auto caliper = opto_caliper("opto serial " + opto.link() + "\n", &events);
  const struct {
    std::string reply;
    ssm_status status;
  } cases[] = {{"abc\r", SSM_ERROR_MALFORMED},
               {"+12\r", SSM_ERROR_MALFORMED},  // no fraction: truncated
               {"+12.\r", SSM_ERROR_MALFORMED},
               {"+\r", SSM_ERROR_MALFORMED},
               {"\r", SSM_ERROR_MALFORMED},
               {"12.5\r", SSM_ERROR_MALFORMED},  // no sign
               {"+1x2.5\r", SSM_ERROR_MALFORMED},
               {"SY289.1\r", SSM_ERROR_MALFORMED},  // identification where a value belongs
               {std::string(40, '1') + "\r", SSM_ERROR_MALFORMED},  // longer than a reply
               {std::string("+12\xFF", 4) + std::string(1, '\0') + "3.4\r",
                SSM_ERROR_CHECKSUM},                  // PARMRK mark
               {"+1\xB2.5\r", SSM_ERROR_MALFORMED}};  // an 8-bit byte
  for (const auto& c : cases) {
    opto.reply(c.reply);
    Reading r;
    Error e;
    EXPECT_EQ(caliper->next(1000, &r, &e), c.status) << escape_bytes(c.reply) << ": " << e.message;
    EXPECT_EQ(r.value_mm, 0.0);
  }
  // After all that the next good reply is read as it is.
  opto.reply("+150.25\r");
  Reading r;
  Error e;
  ASSERT_EQ(caliper->next(1000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 150.25);
}

TEST(OptoSerial, EchoedCommandIsSkipped) {
  TempDir dir;
  FakeOpto opto(dir.path);
  opto.set_echo(true);
  Events events;
  auto caliper = opto_caliper("opto serial " + opto.link() + "\n", &events);
  opto.reply("+88.80\r");
  opto.reply("?\r");  // an answer that is the echo again: only one echo is skipped
  Reading r;
  Error e;
  ASSERT_EQ(caliper->next(1000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 88.8);
  EXPECT_EQ(r.serial, "SY289.1");  // the identification came after its echo too
  EXPECT_EQ(r.raw, "?\\r+88.80\\r");
  EXPECT_EQ(caliper->next(1000, &r, &e), SSM_ERROR_MALFORMED);
}

TEST(OptoSerial, ReplyWithoutCrAndSilenceTimeOut) {
  TempDir dir;
  FakeOpto opto(dir.path);
  opto.set_identification("");  // silent to the identification request too
  Events events;
  auto caliper = opto_caliper("opto serial " + opto.link() + "\n", &events);
  Reading r;
  Error e;
  opto.reply("+123.4");  // no CR, then nothing
  auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(caliper->next(300, &r, &e), SSM_ERROR_TIMEOUT);
  auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0)
          .count();
  EXPECT_NE(e.message.find("no complete reply"), std::string::npos) << e.message;
  EXPECT_EQ(r.raw, "+123.4");  // the partial reply is kept for the log
  EXPECT_GE(ms, 295);
  EXPECT_LT(ms, 300 + 500 + 300);  // the open's identification wait (500 ms) + the reading's
  ASSERT_EQ(events.count_of("identified"), 1u);
  EXPECT_NE(events.lines[1].find("not identified"), std::string::npos);

  // Silence: nothing at all.
  t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(caliper->next(250, &r, &e), SSM_ERROR_TIMEOUT);
  ms = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0)
           .count();
  EXPECT_EQ(r.raw, "");
  EXPECT_GE(ms, 245);  // the deadline is kept in whole milliseconds
  EXPECT_LT(ms, 250 + 200);

  // The late end of the first reply must not be glued to the next one.
  opto.reply("5\r");  // answers the next request; it is a stale tail only if glued
  EXPECT_EQ(caliper->next(300, &r, &e), SSM_ERROR_MALFORMED)
      << "'5' alone has no sign: " << e.message;
  opto.reply("+100.00\r");
  ASSERT_EQ(caliper->next(300, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 100.0);
}

TEST(OptoSerial, HangUpMidReadThenReplug) {
  TempDir dir;
  FakeOpto opto(dir.path);
  Events events;
  auto caliper = opto_caliper("opto serial " + opto.link() + "\n", &events);
  opto.reply("+101.50\r");
  opto.reply(std::string("+12") + kHangUp);  // part of a reply, then the adapter is pulled
  Reading r;
  Error e;
  ASSERT_EQ(caliper->next(1000, &r, &e), SSM_OK) << e.message;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(caliper->next(5000, &r, &e), SSM_ERROR_DISCONNECTED) << e.message;
  EXPECT_LT(
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0)
          .count(),
      2000)
      << "a hang-up must not wait for the timeout";
  EXPECT_NE(e.message.find("disconnected"), std::string::npos) << e.message;
  EXPECT_EQ(r.raw, "+12");
  EXPECT_EQ(r.value_mm, 0.0);
  ASSERT_EQ(events.count_of("disconnected"), 1u);
  // Gone: the node no longer exists.
  EXPECT_EQ(caliper->next(200, &r, &e), SSM_ERROR_NOT_FOUND) << e.message;
  EXPECT_EQ(r.device, "serial:" + opto.link());
  // Back (a new pty behind the same link, as a re-plugged adapter behind its by-id link).
  opto.replug();
  opto.reply("+101.60\r");
  ASSERT_EQ(caliper->next(1000, &r, &e), SSM_OK) << e.message;
  EXPECT_DOUBLE_EQ(r.value_mm, 101.6);
  EXPECT_EQ(r.serial, "SY289.1");
  EXPECT_EQ(events.count_of("opened"), 2u);
  EXPECT_EQ(events.count_of("identified"), 2u);
}

// The transport on its own: a write that cannot finish times out, and a write after hang-up
// fails with EIO (what the kernel answers on a hung-up tty) -> disconnected.
TEST(OptoSerial, TransportWriteTimeoutAndEio) {
  const int master = posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(grantpt(master), 0);
  ASSERT_EQ(unlockpt(master), 0);
  DeviceInfo info;
  info.transport = Transport::kSerial;
  info.path = ptsname(master);
  info.baud = 4800;
  const TransportOps& ops = serial_transport();
  DeviceHandle* h = nullptr;
  Error e;
  ASSERT_EQ(ops.open(info, &h, &e), SSM_OK) << e.message;
  // Nobody reads the master: the pty's buffers fill and the write stops at the deadline.
  const std::vector<uint8_t> big(1 << 20, '?');
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(ops.write(h, 0, big.data(), big.size(), 150, &e), SSM_ERROR_TIMEOUT);
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0)
          .count();
  EXPECT_NE(e.message.find("of 1048576 bytes sent within 150 ms"), std::string::npos) << e.message;
  EXPECT_GE(ms, 145);
  EXPECT_LT(ms, 1000);
  uint8_t buf[8];
  size_t n = 99;
  EXPECT_EQ(ops.read(h, 0, buf, sizeof buf, &n, 50, &e), SSM_ERROR_TIMEOUT);
  EXPECT_EQ(n, 0u);
  close(master);  // hang-up
  const uint8_t q[2] = {'?', '\r'};
  EXPECT_EQ(ops.write(h, 0, q, 2, 100, &e), SSM_ERROR_DISCONNECTED);
  EXPECT_NE(e.message.find(std::strerror(EIO)), std::string::npos) << e.message;
  EXPECT_EQ(ops.read(h, 0, buf, sizeof buf, &n, 100, &e), SSM_ERROR_DISCONNECTED);
  EXPECT_EQ(ops.control(h, 0, 0, 0, 0, nullptr, 0, nullptr, 10, &e), SSM_ERROR_UNSUPPORTED);
  ops.close(h);
  // The node went with its master: opening it again is "not found".
  EXPECT_EQ(ops.open(info, &h, &e), SSM_ERROR_NOT_FOUND) << e.message;
  info.baud = 1234;
  EXPECT_EQ(ops.open(info, &h, &e), SSM_ERROR_INVALID_ARGUMENT);
}

TEST(OptoSerial, NotATtyOrMissing) {
  TempDir dir;
  Events events;
  {
    std::ofstream f(dir.path + "/plain");
    f << "x";
  }
  auto plain = opto_caliper("opto serial " + dir.path + "/plain\n", &events);
  Reading r;
  Error e;
  EXPECT_EQ(plain->next(100, &r, &e), SSM_ERROR_DEVICE);
  EXPECT_NE(e.message.find("not a serial port"), std::string::npos) << e.message;
  auto missing = opto_caliper("opto serial " + dir.path + "/ttyNONE\n", &events);
  EXPECT_EQ(missing->next(100, &r, &e), SSM_ERROR_NOT_FOUND);
  EXPECT_EQ(r.device, "serial:" + dir.path + "/ttyNONE");
  std::vector<DeviceInfo> found;
  EXPECT_EQ(serial_transport().enumerate(&found, &e), SSM_OK);
  for (const DeviceInfo& d : found) EXPECT_EQ(d.transport, Transport::kSerial);
}

// ssm-host with an allowlist naming the emulated Opto port: three measurements, the template
// from the default model (no --model), checked against the kernel from Python and byte for
// byte against `ssmkit template`; every reading in the audit log with port and identification.
TEST(SsmHostProgram, OptoCaliperSessionToTemplate) {
  TempDir dir;
  FakeOpto opto(dir.path);
  {
    std::ofstream a(dir.path + "/allow.conf");
    a << "# the Opto caliper on its USB-serial adapter\nopto serial " << opto.link()
      << " request=PRI\n";
  }
  for (const char* v :
       {"+95.50\r", "ERR3\r", "+95.20\r", "+114.00\r", "+114.40\r", "+110.00\r", "+111.00\r"}) {
    opto.reply(v);
  }
  const std::string run = std::string(SSM_HOST_BIN) + " --frame model --script - --allowlist " +
                          dir.path + "/allow.conf --timeout-ms 3000 --template-out " + dir.path +
                          "/t.stl --out " + dir.path + "/m.json --audit " + dir.path +
                          "/a.jsonl </dev/null 2>" + dir.path + "/err.txt >/dev/null";
  ASSERT_EQ(std::system(run.c_str()), 0) << read_all(dir.path + "/err.txt");
  const double w = (95.5 + 95.2) / 2, n = (114 + 114.4) / 2, v = (110 + 111) / 2.0;
  EXPECT_TRUE(same_as_ssmkit_template("", dir.path + "/t.stl", w, n, v));
  EXPECT_EQ(check_template_stl(default_model_path(), dir.path + "/t.stl", w, n, v), 0);
  const std::string out = read_all(dir.path + "/m.json");
  EXPECT_NE(out.find("\"width_auditory_canals\": 95.35"), std::string::npos) << out;
  EXPECT_NE(out.find("\"nasion_occiput\": 114.2"), std::string::npos) << out;
  EXPECT_NE(out.find("\"vertex_height\": 110.5"), std::string::npos) << out;
  EXPECT_NE(out.find("\"model\": " + json_string(default_model_path())), std::string::npos) << out;
  const std::string log = read_all(dir.path + "/a.jsonl");
  EXPECT_EQ(count(log, "\"event\":\"reading\""), 7u) << log;
  EXPECT_EQ(count(log, "\"device\":\"serial:" + opto.link() + "\",\"serial\":\"SY289.1\""), 7u + 1u)
      << log;
  EXPECT_EQ(count(log, "\"status\":\"SSM_ERROR_IMPLAUSIBLE\",\"decision\":\"rejected\""), 1u)
      << log;
  EXPECT_EQ(count(log, "\"event\":\"device_identified\""), 1u) << log;
  EXPECT_EQ(count(log, "\"event\":\"measurement_accepted\""), 3u) << log;
  std::vector<std::string> want = {"ID?"};
  for (int i = 0; i < 7; ++i) want.push_back("PRI");
  EXPECT_EQ(opto.requests(), want);
}

}  // namespace
}  // namespace ssmhost
