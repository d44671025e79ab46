// Sessions against an emulated keyboard-wedge caliper (real libhidapi-hidraw under umockdev):
// a complete one with three measurements, a stray-key reading, the cable pulled and re-plugged
// between measurements, then the output file, the template from the shipped default model (no
// model is named, as in the operating room) and an audit log with every reading; and one with a
// tape value typed beside the wedge.
#include "head_model_support.h"
#include "session.h"
#include "umockdev_support.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include "text_support.h"

namespace ssmhost {
namespace {

using testing::count;
using testing::read_all;

// Waits until the audit log holds `n` copies of `what` (the session thread writes it).
bool wait_for(const std::string& log, const std::string& what, size_t n) {
  for (int i = 0; i < 500; ++i) {
    if (count(read_all(log), what) >= n) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

void type_on(testing::HidrawDevice* dev, const std::string& text) {
  for (char c : text) {
    uint8_t usage = 0;
    if (c >= '1' && c <= '9') usage = static_cast<uint8_t>(0x1E + c - '1');
    if (c == '0') usage = 0x27;
    if (c == '.') usage = 0x37;
    if (c == '\r') usage = 0x28;
    if (c == 'x') usage = 0x1B;
    dev->push({0, 0, usage, 0, 0, 0, 0, 0});
    dev->push(std::vector<uint8_t>(8, 0));
  }
}

TEST(UmockdevSession, ThreeMeasurementsFromAnEmulatedCaliperWithReplug) {
  if (!testing::in_mock_environment()) GTEST_SKIP() << "needs umockdev-wrapper";
  char tmpl[] = "/tmp/ssm-host-session-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const std::string log = dir + "/audit.jsonl";

  testing::HidrawDevice dev("wedge");
  AuditLog audit;
  ASSERT_EQ(audit.open(log, nullptr), SSM_OK);
  std::vector<AllowEntry> entries;
  ASSERT_EQ(parse_allowlist("wedge hid 1209:c0de WDG0042\n", &entries, nullptr), SSM_OK);
  auto caliper = make_caliper(entries[0], &audit_device_event, &audit);

  SessionOptions options;  // model_path: the default model
  options.output_path = dir + "/measurements.json";
  options.template_path = dir + "/template.stl";
  options.confirm = false;
  options.head_frame = false;  // the model frame, as the kernel from Python writes it
  options.read_timeout_ms = 3000;
  options.reconnect_wait_ms = 50;
  SessionResult result;
  Error error;
  ssm_status status = SSM_ERROR_INTERNAL;
  FILE* prompts = std::fopen("/dev/null", "w");
  std::thread session([&] {
    status = run_session(options, caliper.get(), &audit, prompts, nullptr, &result, &error);
  });

  type_on(&dev, "95.5\r13x\r95.2\r");
  ASSERT_TRUE(wait_for(log, "\"event\":\"measurement_accepted\"", 1));
  dev.unplug();
  ASSERT_TRUE(wait_for(log, "\"event\":\"device_disconnected\"", 1));
  ASSERT_TRUE(wait_for(log, "\"status\":\"SSM_ERROR_NOT_FOUND\"", 1));  // the session keeps looking
  dev.replug();
  ASSERT_TRUE(wait_for(log, "\"event\":\"device_opened\"", 2));
  type_on(&dev, "114\r114.4\r");
  ASSERT_TRUE(wait_for(log, "\"event\":\"measurement_accepted\"", 2));
  type_on(&dev, "110\r111\r");
  session.join();
  std::fclose(prompts);
  ASSERT_EQ(status, SSM_OK) << error.message;

  EXPECT_DOUBLE_EQ(result.measurements[0].value_mm, (95.5 + 95.2) / 2);
  EXPECT_DOUBLE_EQ(result.measurements[1].value_mm, 114.2);
  EXPECT_DOUBLE_EQ(result.measurements[2].value_mm, 110.5);
  const std::string out = read_all(options.output_path);
  EXPECT_NE(out.find("\"width_auditory_canals\": 95.35"), std::string::npos) << out;
  EXPECT_NE(out.find("\"nasion_occiput\": 114.2"), std::string::npos) << out;
  EXPECT_NE(out.find("\"vertex_height\": 110.5"), std::string::npos) << out;
  EXPECT_NE(out.find("\"serial\": \"WDG0042\""), std::string::npos);
  // The template from these caliper readings is the kernel's template for the same values.
  EXPECT_NE(out.find("\"model\": " + json_string(default_model_path())), std::string::npos) << out;
  EXPECT_EQ(check_template_stl(default_model_path(), options.template_path, (95.5 + 95.2) / 2,
                               (114 + 114.4) / 2, (110 + 111) / 2.0),
            0);
  // ... and byte for byte what `ssmkit template` (no --model: its default) writes for them.
  EXPECT_TRUE(same_as_ssmkit_template("", options.template_path, (95.5 + 95.2) / 2,
                                      (114 + 114.4) / 2, (110 + 111) / 2.0));

  const std::string text = read_all(log);
  EXPECT_EQ(count(text, "\"event\":\"reading\""), 7u) << text;  // every reading, kept or not
  std::stringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    if (line.find("\"event\":\"reading\"") == std::string::npos) continue;
    EXPECT_NE(line.find("\"device\":\"hid:1209:c0de\",\"serial\":\"WDG0042\",\"raw\":"),
              std::string::npos)
        << line;
  }
  EXPECT_NE(text.find("\"raw\":\"95.5\\\\r\",\"value_mm\":95.5,\"status\":\"SSM_OK\",\"decision\":"
                      "\"recorded\""),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("\"raw\":\"13<0x1B>\\\\r\",\"value_mm\":null,\"status\":\"SSM_ERROR_"
                      "MALFORMED\",\"decision\":\"rejected\""),
            std::string::npos)
      << text;
  EXPECT_EQ(count(text, "\"decision\":\"agrees\""), 3u);
  EXPECT_EQ(count(text, "\"event\":\"session_result\",\"status\":\"SSM_OK\""), 1u);
  (void)std::system(("rm -rf " + dir).c_str());
}

// The emulated wedge beside typed input: the vertex height from the wedge, the head
// circumference typed (a pipe plays the terminal). A line that arrives while the wedge sends a
// value - what a wedge typing into the terminal looks like - is refused as the caliper's; the
// two lines typed by hand after it make the measurement.
TEST(UmockdevSession, WedgeValueDuringTheTypedTapeIsRefused) {
  if (!testing::in_mock_environment()) GTEST_SKIP() << "needs umockdev-wrapper";
  char tmpl[] = "/tmp/ssm-host-session-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const std::string log = dir + "/audit.jsonl";
  testing::HidrawDevice dev("wedge");
  AuditLog audit;
  ASSERT_EQ(audit.open(log, nullptr), SSM_OK);
  std::vector<AllowEntry> entries;
  ASSERT_EQ(parse_allowlist("wedge hid 1209:c0de WDG0042 instrument=sliding_caliper\n", &entries,
                            nullptr),
            SSM_OK);
  auto caliper = make_caliper(entries[0], &audit_device_event, &audit);
  int pipe_fds[2];
  ASSERT_EQ(pipe(pipe_fds), 0);
  FILE* typed_in = fdopen(pipe_fds[0], "r");
  TypedSource keyboard(typed_in);
  SessionOptions options;
  Error set_error;
  ASSERT_EQ(measurement_set_from_names({"vertex_height", "head_circumference"},
                                       &options.measurements, &set_error),
            SSM_OK)
      << set_error.message;
  options.model_path.clear();
  options.output_path = dir + "/measurements.json";
  options.confirm = false;
  options.read_timeout_ms = 3000;
  SessionResult result;
  Error error;
  ssm_status status = SSM_ERROR_INTERNAL;
  FILE* prompts = std::fopen("/dev/null", "w");
  std::thread session([&] {
    status =
        run_session(options, caliper.get(), &keyboard, &audit, prompts, nullptr, &result, &error);
  });
  auto type = [&](const std::string& text) {
    ASSERT_EQ(write(pipe_fds[1], text.data(), text.size()), static_cast<ssize_t>(text.size()));
  };
  type_on(&dev, "110\r110.5\r");
  ASSERT_TRUE(wait_for(log, "\"event\":\"measurement_accepted\"", 1));
  type_on(&dev, "431\r");  // the wedge pressed: its report, and its keys in the "terminal"
  type("431\n");
  ASSERT_TRUE(wait_for(log, "\"status\":\"SSM_ERROR_UNSUPPORTED\"", 1));
  type("431\n431.4\n");
  session.join();
  std::fclose(prompts);
  std::fclose(typed_in);
  close(pipe_fds[1]);
  ASSERT_EQ(status, SSM_OK) << error.message;
  EXPECT_DOUBLE_EQ(result.measurements[0].value_mm, 110.25);
  EXPECT_EQ(result.measurements[0].source, "hid:1209:c0de");
  EXPECT_DOUBLE_EQ(result.measurements[1].value_mm, 431.2);
  EXPECT_EQ(result.measurements[1].source, "typed");
  const std::string text = read_all(log);
  EXPECT_EQ(count(text, "the line came with a reading of the caliper hid:1209:c0de (wedge)"), 1u)
      << text;
  EXPECT_EQ(
      count(
          text,
          "\"measurement\":\"head_circumference\",\"definition_version\":1,\"instrument\":\"tape\","
          "\"entry\":\"device\",\"sd_mm\":1,\"device\":\"hid:1209:c0de\",\"serial\":\"WDG0042\","
          "\"raw\":\"431\\\\r\""),
      1u)
      << text;
  EXPECT_EQ(
      count(text, "\"event\":\"measurement_accepted\",\"measurement\":\"head_circumference\""), 1u);
  (void)std::system(("rm -rf " + dir).c_str());
}

}  // namespace
}  // namespace ssmhost
