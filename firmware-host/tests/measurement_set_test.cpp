// The session's measurement set from the registry (--measure; names through
// ssm_measurement_find), the instruments allowed per measurement (a caliper's allowlisted kinds,
// the tape typed), the audit log's registry name and definition version per reading, and the
// template in the head frame - checked against the frame's definition on the template's own
// landmarks and against `ssmkit template` for the same values.
#include "fake_opto.h"
#include "head_model_support.h"
#include "session.h"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <deque>
#include <fstream>
#include <sstream>

#include "text_support.h"

namespace ssmhost {
namespace {

using testing::count;
using testing::FakeOpto;
using testing::read_all;

struct TempDir {
  std::string path;
  TempDir() {
    char tmpl[] = "/tmp/ssm-host-set-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() { (void)std::system(("rm -rf " + path).c_str()); }
};

bool exists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}

ssm_measurement_info describe_id(int32_t id) {
  ssm_measurement_info info{};
  info.struct_size = sizeof info;
  EXPECT_EQ(ssm_measurement_describe(id, &info), SSM_OK);
  return info;
}

// A caliper that hands out queued values, allowed for `instruments`.
class QueuedCaliper final : public ReadingSource {
 public:
  QueuedCaliper(uint32_t instruments, std::deque<double> values, bool wedge = false)
      : instruments_(instruments), values_(std::move(values)), wedge_(wedge) {}
  ssm_status next(int, Reading* out, Error* error) override {
    *out = Reading{};
    out->device = device();
    out->serial = "Q1";
    out->timestamp_ns = now_ns();
    if (values_.empty()) return fail(error, SSM_ERROR_TIMEOUT, "no value queued");
    out->value_mm = values_.front();
    out->raw = json_number(out->value_mm);
    values_.pop_front();
    ++taken_;
    return SSM_OK;
  }
  const char* name() const override { return "queued"; }
  uint32_t instruments() const override { return instruments_; }
  std::string device() const override { return "fake:caliper"; }
  bool types_into_terminal() const override { return wedge_; }
  int taken() const { return taken_; }

 private:
  uint32_t instruments_;
  std::deque<double> values_;
  bool wedge_;
  int taken_ = 0;
};

std::vector<SessionMeasurement> set_of(const std::vector<std::string>& names) {
  std::vector<SessionMeasurement> set;
  Error e;
  EXPECT_EQ(measurement_set_from_names(names, &set, &e), SSM_OK) << e.message;
  return set;
}

struct SetRun {
  ssm_status status = SSM_ERROR_INTERNAL;
  SessionResult result;
  Error error;
  std::string audit;
};

// A measurements-only session (no model) with `caliper` (may be null) and typed `typed` input
// (null: no keyboard).
SetRun run_with(const std::vector<std::string>& names, ReadingSource* caliper, const char* typed,
                const TempDir& dir) {
  SessionOptions o;
  o.measurements = set_of(names);
  o.model_path.clear();
  o.output_path = dir.path + "/m.json";
  o.confirm = false;
  o.read_timeout_ms = 500;
  o.max_timeouts = 1;
  std::string input = typed ? typed : "";
  FILE* in = typed ? fmemopen(input.data(), input.size(), "r") : nullptr;
  TypedSource keyboard(in);
  FILE* prompts = std::fopen("/dev/null", "w");
  AuditLog audit;
  EXPECT_EQ(audit.open(dir.path + "/audit.jsonl", nullptr), SSM_OK);
  SetRun run;
  run.status = run_session(o, caliper, typed ? &keyboard : nullptr, &audit, prompts, nullptr,
                           &run.result, &run.error);
  std::fclose(prompts);
  if (in) std::fclose(in);
  run.audit = read_all(dir.path + "/audit.jsonl");
  return run;
}

// The lines of `log` that contain every one of `parts`.
size_t lines_with(const std::string& log, const std::vector<std::string>& parts) {
  std::stringstream ss(log);
  size_t n = 0;
  for (std::string line; std::getline(ss, line);) {
    bool all = true;
    for (const std::string& p : parts) all = all && line.find(p) != std::string::npos;
    n += all;
  }
  return n;
}

TEST(MeasurementSet, NamesAreLookedUpInTheRegistry) {
  std::vector<SessionMeasurement> set;
  Error e;
  ASSERT_EQ(measurement_set_from_names({"head_circumference", "head_length:0.8", "head_breadth"},
                                       &set, &e),
            SSM_OK)
      << e.message;
  ASSERT_EQ(set.size(), 3u);
  const int32_t ids[3] = {SSM_MEASUREMENT_HEAD_CIRCUMFERENCE, SSM_MEASUREMENT_HEAD_LENGTH,
                          SSM_MEASUREMENT_HEAD_BREADTH};
  for (size_t i = 0; i < 3; ++i) {
    const ssm_measurement_info info = describe_id(ids[i]);
    EXPECT_EQ(set[i].id, ids[i]);
    EXPECT_EQ(set[i].name, info.name);
    EXPECT_EQ(set[i].version, info.version);
    EXPECT_EQ(set[i].instrument, info.instrument);
    EXPECT_EQ(set[i].instrument_name, info.instrument_name);
  }
  EXPECT_EQ(set[0].instrument, SSM_INSTRUMENT_TAPE);
  EXPECT_EQ(set[0].sd_mm,
            describe_id(SSM_MEASUREMENT_HEAD_CIRCUMFERENCE).reading_sd_mm);  // the registry's
  EXPECT_EQ(set[1].sd_mm, 0.8);                                              // given
  // Every registry measurement can be asked for by its name.
  size_t n = 0;
  ASSERT_EQ(ssm_measurement_count(&n), SSM_OK);
  std::vector<std::string> all;
  for (size_t i = 0; i < n; ++i) all.push_back(describe_id(static_cast<int32_t>(i)).name);
  ASSERT_EQ(measurement_set_from_names(all, &set, &e), SSM_OK) << e.message;
  EXPECT_EQ(set.size(), n);

  // Refusals name what was wrong.
  EXPECT_EQ(measurement_set_from_names({"head_circumference", "head_lenght"}, &set, &e),
            SSM_ERROR_NOT_FOUND);
  EXPECT_NE(e.message.find("unknown measurement 'head_lenght'"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("head_length"), std::string::npos) << e.message;  // the known names
  EXPECT_EQ(measurement_set_from_names({"head_length"}, &set, &e), SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(e.message.find("two or more"), std::string::npos) << e.message;
  EXPECT_EQ(measurement_set_from_names({"head_length", "head_breadth", "head_length"}, &set, &e),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(e.message.find("head_length is given twice"), std::string::npos) << e.message;
  for (const char* bad : {"head_length:0", "head_length:x", "head_length:101", "head_length:"}) {
    EXPECT_EQ(measurement_set_from_names({bad, "head_breadth"}, &set, &e),
              SSM_ERROR_INVALID_ARGUMENT)
        << bad;
    EXPECT_NE(e.message.find("--measure head_length SD"), std::string::npos)
        << bad << ": " << e.message;
  }
  // The default set is the thesis's three with the thesis solver's reading SD.
  ssm_template_options thesis;
  ASSERT_EQ(ssm_template_options_default(&thesis), SSM_OK);
  const std::vector<SessionMeasurement> d = thesis_measurement_set();
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(d[0].name, "porion_width");
  EXPECT_EQ(d[0].key, "width_auditory_canals");
  EXPECT_EQ(d[1].name, "nasion_occiput");
  EXPECT_EQ(d[2].name, "vertex_height");
  for (const SessionMeasurement& m : d) EXPECT_EQ(m.sd_mm, thesis.measurement_sd_mm);
}

// A caliper allowed for the sliding caliper only: the vertex height comes from it, the tape's
// circumference is typed - never taken from the caliper, which still has values queued.
TEST(MeasurementSet, EachMeasurementFromAnAllowedInstrument) {
  TempDir dir;
  QueuedCaliper caliper(instrument_bit(SSM_INSTRUMENT_SLIDING_CALIPER),
                        {110.0, 110.5, 431.0, 431.2});
  const SetRun run =
      run_with({"vertex_height", "head_circumference"}, &caliper, "43.1\n431\n431.4\n", dir);
  ASSERT_EQ(run.status, SSM_OK) << run.error.message;
  EXPECT_EQ(caliper.taken(), 2);
  EXPECT_DOUBLE_EQ(run.result.measurements[0].value_mm, 110.25);
  EXPECT_DOUBLE_EQ(run.result.measurements[1].value_mm, 431.2);
  EXPECT_EQ(run.result.measurements[1].source, "typed");
  const std::string hc_version =
      std::to_string(describe_id(SSM_MEASUREMENT_HEAD_CIRCUMFERENCE).version);
  const std::string vh_version = std::to_string(describe_id(SSM_MEASUREMENT_VERTEX_HEIGHT).version);
  // Every reading: registry name, definition version, instrument, entry, SD, device.
  EXPECT_EQ(lines_with(
                run.audit,
                {"\"event\":\"reading\",\"measurement\":\"vertex_height\",\"definition_version\":" +
                 vh_version +
                 ",\"instrument\":\"sliding_caliper\",\"entry\":\"device\","
                 "\"sd_mm\":0.5,\"device\":\"fake:caliper\""}),
            2u)
      << run.audit;
  // The cm typed as mm is rejected, and logged as typed like the two that count.
  EXPECT_EQ(
      lines_with(
          run.audit,
          {"\"event\":\"reading\",\"measurement\":\"head_circumference\",\"definition_version\":" +
           hc_version +
           ",\"instrument\":\"tape\",\"entry\":\"typed\",\"sd_mm\":1,"
           "\"device\":\"typed\""}),
      3u)
      << run.audit;
  EXPECT_EQ(lines_with(run.audit, {"\"measurement\":\"head_circumference\"", "\"raw\":\"43.1\"",
                                   "\"decision\":\"rejected\""}),
            1u)
      << run.audit;
  EXPECT_EQ(lines_with(run.audit,
                       {"\"event\":\"measurement_accepted\",\"measurement\":\"head_circumference\"",
                        "\"entry\":\"typed\"", "\"value_mm\":431.2", "\"sd_mm\":1"}),
            1u)
      << run.audit;
  EXPECT_EQ(
      lines_with(
          run.audit,
          {"\"event\":\"session_start\"", "\"measurements\":\"vertex_height,head_circumference\"",
           "\"caliper\":\"fake:caliper\",\"caliper_instruments\":\"sliding_caliper\""}),
      1u)
      << run.audit;
  const std::string report = read_all(dir.path + "/m.json");
  EXPECT_NE(report.find("{\"key\": \"head_circumference\", \"registry_name\": "
                        "\"head_circumference\", \"registry_id\": 5, "
                        "\"definition_version\": " +
                        hc_version +
                        ", \"instrument\": \"tape\", \"entry\": \"typed\", "
                        "\"device\": \"typed\", \"value_mm\": 431.2, \"sd_mm\": 1}"),
            std::string::npos)
      << report;
}

// A measurement whose instrument the caliper is not allowed to be: refused before any reading,
// naming the measurement and the device; nothing is read or written.
TEST(MeasurementSet, DisallowedInstrumentIsRefused) {
  TempDir dir;
  QueuedCaliper sliding(instrument_bit(SSM_INSTRUMENT_SLIDING_CALIPER),
                        {148.0, 148.2, 124.0, 124.2});
  const SetRun run =
      run_with({"head_length", "head_breadth"}, &sliding, "148\n148.2\n124\n124.2\n", dir);
  EXPECT_EQ(run.status, SSM_ERROR_UNSUPPORTED);
  EXPECT_NE(run.error.message.find(
                "head_length is a spreading_caliper measurement and the caliper fake:caliper"),
            std::string::npos)
      << run.error.message;
  EXPECT_NE(run.error.message.find("allowed for sliding_caliper only"), std::string::npos)
      << run.error.message;
  EXPECT_EQ(sliding.taken(), 0);
  EXPECT_EQ(count(run.audit, "\"event\":\"reading\""), 0u);
  EXPECT_EQ(lines_with(run.audit,
                       {"\"event\":\"measurement_refused\",\"measurement\":\"head_length\"",
                        "\"instrument\":\"spreading_caliper\",\"device\":\"fake:caliper\","
                        "\"device_instruments\":\"sliding_caliper\",\"decision\":\"refused\""}),
            1u)
      << run.audit;
  EXPECT_FALSE(exists(dir.path + "/m.json"));
  // The tape with a caliper but no keyboard: no input may give it.
  TempDir other;
  QueuedCaliper both(kCaliperInstruments, {148.0, 148.2, 431.0, 431.2});
  const SetRun tape = run_with({"head_length", "head_circumference"}, &both, nullptr, other);
  EXPECT_EQ(tape.status, SSM_ERROR_UNSUPPORTED);
  EXPECT_NE(tape.error.message.find("head_circumference is a tape measurement"), std::string::npos)
      << tape.error.message;
  EXPECT_EQ(both.taken(), 0);
}

// A keyboard-wedge caliper types into the terminal: a typed tape line that comes with one of
// its readings is refused as the caliper's (both logged), and the tape value is typed again.
TEST(MeasurementSet, WedgeCaliperValueTypedDuringTheTapeIsRefused) {
  TempDir dir;
  // 148.0 and 148.2: the head length; 431.0: the caliper pressed while the tape is typed.
  QueuedCaliper wedge(kCaliperInstruments, {148.0, 148.2, 431.0}, true);
  const SetRun run =
      run_with({"head_length", "head_circumference"}, &wedge, "431\n431\n431.4\n", dir);
  ASSERT_EQ(run.status, SSM_OK) << run.error.message;
  EXPECT_EQ(wedge.taken(), 3);
  EXPECT_DOUBLE_EQ(run.result.measurements[0].value_mm, 148.1);
  EXPECT_DOUBLE_EQ(run.result.measurements[1].value_mm, 431.2);  // the two typed after it
  EXPECT_EQ(
      lines_with(run.audit, {"\"measurement\":\"head_circumference\"", "\"entry\":\"typed\"",
                             "\"status\":\"SSM_ERROR_UNSUPPORTED\",\"decision\":\"rejected\"",
                             "the line came with a reading of the caliper fake:caliper (queued)"}),
      1u)
      << run.audit;
  EXPECT_EQ(lines_with(run.audit, {"\"measurement\":\"head_circumference\"", "\"entry\":\"device\"",
                                   "\"device\":\"fake:caliper\"", "\"raw\":\"431\"",
                                   "\"decision\":\"rejected\""}),
            1u)
      << run.audit;
  EXPECT_EQ(lines_with(run.audit,
                       {"\"event\":\"measurement_accepted\",\"measurement\":\"head_circumference\"",
                        "\"entry\":\"typed\"", "\"value_mm\":431.2"}),
            1u)
      << run.audit;
}

// The STL's vertices (the model's triangle order) and the template's landmarks on them.
struct StlTemplate {
  std::vector<float> corners;   // 9 floats per triangle
  std::vector<float> vertices;  // 3 per model vertex
};
bool read_stl(const std::string& path, const KernelModel& km, StlTemplate* out) {
  const std::string bytes = read_all(path);
  const ssm_model_properties& info = km.info();
  if (bytes.size() != 84 + 50 * size_t{info.triangle_count}) return false;
  out->corners.resize(9 * size_t{info.triangle_count});
  out->vertices.assign(3 * size_t{info.point_count}, NAN);
  for (uint32_t t = 0; t < info.triangle_count; ++t) {
    std::memcpy(&out->corners[9 * size_t{t}], bytes.data() + 84 + 50 * size_t{t} + 12, 36);
    for (int c = 0; c < 3; ++c) {
      const uint32_t v = info.triangles[3 * size_t{t} + c];
      for (int k = 0; k < 3; ++k)
        out->vertices[3 * size_t{v} + k] = out->corners[9 * size_t{t} + 3 * c + k];
    }
  }
  return true;
}
std::array<double, 3> landmark(const KernelModel& km, const StlTemplate& t, const char* name) {
  uint32_t index = 0;
  std::array<double, 3> p{NAN, NAN, NAN};
  EXPECT_EQ(ssm_model_find_landmark(km.model(), name, &index), SSM_OK) << name;
  EXPECT_EQ(ssm_model_landmark_position(km.model(), index, t.vertices.data(), t.vertices.size(),
                                        p.data()),
            SSM_OK);
  return p;
}

// The head frame's definition on the template's own landmarks: the porion midpoint at the
// origin, the porions on the x axis (porion_left at +x), the nasion in the plane z = 0 at +y.
void expect_head_frame(const KernelModel& km, const StlTemplate& t) {
  const auto left = landmark(km, t, "porion_left"), right = landmark(km, t, "porion_right");
  const auto nasion = landmark(km, t, "nasion");
  constexpr double kTol = 1e-3;  // mm; float32 vertices of a ~150 mm head
  for (int c = 0; c < 3; ++c) EXPECT_NEAR((left[c] + right[c]) / 2, 0.0, kTol) << c;
  EXPECT_GT(left[0], 30.0);
  EXPECT_NEAR(left[1], 0.0, kTol);
  EXPECT_NEAR(left[2], 0.0, kTol);
  EXPECT_GT(nasion[1], 30.0);
  EXPECT_NEAR(nasion[2], 0.0, kTol);
}

// `ssmkit template` with `args` (its default model); its STL's corners, or empty.
std::vector<float> ssmkit_corners(const std::string& args, const std::string& stl,
                                  const KernelModel& km) {
  if (std::system(
          (std::string(SSM_HOST_SSMKIT) + " template " + args + " --out " + stl + " >/dev/null")
              .c_str()) != 0) {
    return {};
  }
  StlTemplate t;
  return read_stl(stl, km, &t) ? t.corners : std::vector<float>{};
}
double max_difference(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size() || a.empty()) return INFINITY;
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i)
    worst = std::max(worst, std::fabs(double{a[i]} - double{b[i]}));
  return worst;
}

// The session of the paediatric charts: head circumference by tape (typed), head length and
// breadth from the emulated Opto caliper on its pty. The template is in the head frame, as
// `ssmkit template --measure` writes it for the same values.
TEST(SsmHostProgram, TapeTypedCalipersFromTheOptoHeadFrame) {
  TempDir dir;
  FakeOpto opto(dir.path);
  {
    std::ofstream a(dir.path + "/allow.conf");
    a << "opto serial " << opto.link() << " request=PRI instrument=spreading_caliper\n";
  }
  for (const char* v : {"+148.00\r", "+148.40\r", "+124.50\r", "+124.90\r"}) opto.reply(v);
  {
    std::ofstream s(dir.path + "/tape.txt");
    s << "43.0\n430\n430.6\n";  // cm typed as mm first: rejected
  }
  const std::string base =
      std::string(SSM_HOST_BIN) + " --measure head_circumference,head_length,head_breadth" +
      " --allowlist " + dir.path + "/allow.conf --timeout-ms 3000 --audit " + dir.path + "/a.jsonl";
  ASSERT_EQ(
      std::system((base + " --script " + dir.path + "/tape.txt --template-out " + dir.path +
                   "/t.stl --out " + dir.path + "/m.json 2>" + dir.path + "/err.txt >/dev/null")
                      .c_str()),
      0)
      << read_all(dir.path + "/err.txt");
  // The caliper was asked for the two caliper measurements' four readings only.
  EXPECT_EQ(opto.requests(), (std::vector<std::string>{"ID?", "PRI", "PRI", "PRI", "PRI"}));
  const std::string log = read_all(dir.path + "/a.jsonl");
  const std::string device = "\"device\":\"serial:" + opto.link() + "\",\"serial\":\"SY289.1\"";
  for (int32_t id : {SSM_MEASUREMENT_HEAD_LENGTH, SSM_MEASUREMENT_HEAD_BREADTH}) {
    const ssm_measurement_info info = describe_id(id);
    EXPECT_EQ(
        lines_with(
            log,
            {"\"event\":\"reading\",\"measurement\":\"" + std::string(info.name) +
             "\",\"definition_version\":" + std::to_string(info.version) +
             ",\"instrument\":\"spreading_caliper\",\"entry\":\"device\",\"sd_mm\":0.5," + device}),
        2u)
        << info.name << "\n"
        << log;
  }
  const ssm_measurement_info hc = describe_id(SSM_MEASUREMENT_HEAD_CIRCUMFERENCE);
  EXPECT_EQ(
      lines_with(
          log,
          {"\"event\":\"reading\",\"measurement\":\"head_circumference\",\"definition_version\":" +
           std::to_string(hc.version) +
           ",\"instrument\":\"tape\",\"entry\":\"typed\",\"sd_mm\":1,"
           "\"device\":\"typed\""}),
      3u)
      << log;
  EXPECT_EQ(lines_with(log, {"\"event\":\"template\"", "\"frame\":\"head\"",
                             "\"sd_mm\":[1, 0.5, 0.5]", "\"decision\":\"computed\""}),
            1u)
      << log;
  EXPECT_EQ(
      lines_with(log, {"\"event\":\"session_result\",\"status\":\"SSM_OK\"", "\"frame\":\"head\""}),
      1u)
      << log;
  const std::string report = read_all(dir.path + "/m.json");
  EXPECT_NE(report.find("\"measurements_mm\": {\n    \"head_circumference\": 430.3,\n    "
                        "\"head_length\": 148.2,\n"
                        "    \"head_breadth\": 124.7\n  }"),
            std::string::npos)
      << report;
  EXPECT_NE(report.find("\"frame\": \"head\", \"landmarks_mm\": {\"porion_left\": ["),
            std::string::npos)
      << report;

  // The kernel from Python for the same readings and SDs, in the head frame: the same floats.
  const std::string readings =
      "head_circumference=430.3:1 head_length=148.2:0.5 head_breadth=124.7:0.5";
  EXPECT_EQ(check_template_set_stl(default_model_path(), dir.path + "/t.stl", "head", readings), 0);
  KernelModel km;
  ASSERT_EQ(km.open(default_model_path(), 0, nullptr), SSM_OK);
  StlTemplate t;
  ASSERT_TRUE(read_stl(dir.path + "/t.stl", km, &t));
  expect_head_frame(km, t);
  // The oracle: ssmkit's template for the same values. ssmkit takes the head frame from the
  // float32 mesh, the kernel from its double landmarks: the same frame to rounding.
  const std::string values =
      " --measure head_circumference=430.3 --measure head_length=148.2 --measure "
      "head_breadth=124.7";
  const double head_difference =
      max_difference(t.corners, ssmkit_corners(values, dir.path + "/k.stl", km));
  EXPECT_LT(head_difference, 1e-3) << "mm";
  std::printf(
      "[ measured ] head frame: ssm-host vs ssmkit template max vertex difference %.3g mm\n",
      head_difference);

  // --frame model: the same session in the model frame is ssmkit's --frame model, bit for bit.
  // (A second instrument on a fresh pty: a pty the first run configured and closed refuses the
  // next tcsetattr with EINVAL.)
  ASSERT_EQ(mkdir((dir.path + "/second").c_str(), 0700), 0);
  FakeOpto second(dir.path + "/second");
  {
    std::ofstream a(dir.path + "/allow2.conf");
    a << "opto serial " << second.link() << " request=PRI instrument=spreading_caliper\n";
  }
  for (const char* v : {"+148.00\r", "+148.40\r", "+124.50\r", "+124.90\r"}) second.reply(v);
  const std::string second_base =
      std::string(SSM_HOST_BIN) +
      " --measure head_circumference,head_length,head_breadth --allowlist " + dir.path +
      "/allow2.conf --timeout-ms 3000 --audit " + dir.path + "/a.jsonl";
  ASSERT_EQ(std::system((second_base + " --frame model --script " + dir.path +
                         "/tape.txt --template-out " + dir.path + "/model.stl --out " + dir.path +
                         "/model.json 2>" + dir.path + "/err.txt >/dev/null")
                            .c_str()),
            0)
      << read_all(dir.path + "/err.txt");
  StlTemplate in_model;
  ASSERT_TRUE(read_stl(dir.path + "/model.stl", km, &in_model));
  EXPECT_EQ(max_difference(in_model.corners,
                           ssmkit_corners("--frame model" + values, dir.path + "/km.stl", km)),
            0.0);
  EXPECT_NE(read_all(dir.path + "/model.json").find("\"frame\": \"model\""), std::string::npos);
  EXPECT_EQ(
      check_template_set_stl(default_model_path(), dir.path + "/model.stl", "model", readings), 0);
  // The model-frame template moved into the head frame the report gives is the head-frame one.
  const std::string model_report = read_all(dir.path + "/model.json");
  const size_t at = model_report.find("\"head_frame_in_model_frame\": {\"origin\": [");
  ASSERT_NE(at, std::string::npos) << model_report;
  double f[12];
  ASSERT_EQ(
      std::sscanf(
          model_report.c_str() + at,
          "\"head_frame_in_model_frame\": {\"origin\": [%lf, %lf, %lf], "
          "\"lateral\": [%lf, %lf, %lf], \"forward\": [%lf, %lf, %lf], \"up\": [%lf, %lf, %lf]}",
          &f[0], &f[1], &f[2], &f[3], &f[4], &f[5], &f[6], &f[7], &f[8], &f[9], &f[10], &f[11]),
      12);
  double worst = 0;
  for (size_t i = 0; i < t.corners.size(); i += 3) {
    for (int axis = 0; axis < 3; ++axis) {
      double v = 0;
      for (int k = 0; k < 3; ++k) v += (in_model.corners[i + k] - f[k]) * f[3 * (axis + 1) + k];
      worst = std::max(worst, std::fabs(v - t.corners[i + axis]));
    }
  }
  EXPECT_LT(worst, 1e-3) << "mm";
}

// The default session (the thesis's three, typed) now writes the head frame: the frame's
// definition holds on the STL, and it is `ssmkit template --width --length --height`'s (whose
// default is the head frame too) for the same values. Readings carry the registry's names.
TEST(SsmHostProgram, DefaultSessionWritesTheHeadFrame) {
  TempDir dir;
  {
    std::ofstream s(dir.path + "/script.txt");
    s << "95\n95.4\n114\n114.3\n111\n111.2\n";
  }
  ASSERT_EQ(std::system((std::string(SSM_HOST_BIN) + " --script " + dir.path +
                         "/script.txt --template-out " + dir.path + "/t.stl --out " + dir.path +
                         "/m.json --audit " + dir.path + "/a.jsonl 2>/dev/null >/dev/null")
                            .c_str()),
            0);
  KernelModel km;
  ASSERT_EQ(km.open(default_model_path(), 0, nullptr), SSM_OK);
  StlTemplate t;
  ASSERT_TRUE(read_stl(dir.path + "/t.stl", km, &t));
  expect_head_frame(km, t);
  char values[128];
  std::snprintf(values, sizeof values, "--width %.17g --length %.17g --height %.17g",
                (95 + 95.4) / 2, (114 + 114.3) / 2, (111 + 111.2) / 2);
  EXPECT_LT(max_difference(t.corners, ssmkit_corners(values, dir.path + "/k.stl", km)), 1e-3);
  const std::string log = read_all(dir.path + "/a.jsonl");
  for (const char* name : {"porion_width", "nasion_occiput", "vertex_height"}) {
    EXPECT_EQ(lines_with(log, {"\"event\":\"reading\",\"measurement\":\"" + std::string(name) +
                                   "\",\"definition_version\":1,",
                               "\"entry\":\"typed\",\"sd_mm\":0.25,"}),
              2u)
        << name << "\n"
        << log;
  }
  const std::string report = read_all(dir.path + "/m.json");
  EXPECT_NE(report.find("\"width_auditory_canals\": 95.2"), std::string::npos)
      << report;  // the v1 key stays
  EXPECT_NE(report.find("\"frame\": \"head\""), std::string::npos) << report;
}

// A number in a JSON text: the value after "key": (searched from `from`); NAN when absent.
double json_number_after(const std::string& json, const std::string& key, size_t from = 0) {
  const size_t at = json.find("\"" + key + "\": ", from);
  return at == std::string::npos ? NAN : std::atof(json.c_str() + at + key.size() + 4);
}

// With --age-months and --sex the report carries the template's head indices and WHO band (the
// kernel's read-outs through ssm_template_set_result), the audit log its summary; they are
// `ssmkit template`'s numbers for the same readings and SDs (the same computation, bit for bit).
TEST(SsmHostProgram, ReportsTheHeadIndicesAndTheWhoBand) {
  TempDir dir;
  {
    std::ofstream s(dir.path + "/script.txt");
    s << "95\n95.4\n114\n114.3\n111\n111.2\n";
  }
  ASSERT_EQ(
      std::system((std::string(SSM_HOST_BIN) + " --age-months 6 --sex F --script " + dir.path +
                   "/script.txt --template-out " + dir.path + "/t.stl --out " + dir.path +
                   "/m.json --audit " + dir.path + "/a.jsonl 2>" + dir.path + "/err.txt >/dev/null")
                      .c_str()),
      0)
      << read_all(dir.path + "/err.txt");
  const std::string report = read_all(dir.path + "/m.json");
  const size_t head = report.find("\"head\": {\"head_circumference_bone_mm\": ");
  ASSERT_NE(head, std::string::npos) << report;
  char values[256];
  std::snprintf(values, sizeof values,
                " template --measure porion_width=%.17g:0.25 --measure nasion_occiput=%.17g:0.25 "
                "--measure vertex_height=%.17g:0.25 --age-months 6 --sex F",
                (95 + 95.4) / 2, (114 + 114.3) / 2, (111 + 111.2) / 2);
  ASSERT_EQ(std::system((std::string(SSM_HOST_SSMKIT) + values + " --out " + dir.path +
                         "/k.stl --report " + dir.path + "/k.json >/dev/null")
                            .c_str()),
            0);
  const std::string reference = read_all(dir.path + "/k.json");
  const size_t reference_head = reference.find("\"head\": {");
  ASSERT_NE(reference_head, std::string::npos) << reference;
  for (const char* key : {"head_circumference_bone_mm", "head_circumference_skin_mm",
                          "cephalic_index", "cvai_percent", "max_width_mm", "max_length_mm"}) {
    const double host = json_number_after(report, key, head);
    EXPECT_TRUE(std::isfinite(host)) << key << "\n" << report;
    EXPECT_EQ(host, json_number_after(reference, key, reference_head)) << key;
  }
  EXPECT_NEAR(json_number_after(report, "head_circumference_skin_mm", head) -
                  json_number_after(report, "head_circumference_bone_mm", head),
              6 * M_PI, 1e-9);
  // The 6-month girls' row of WHO 2006 (cm): 39.75 / 42.20 / 44.65, here in mm.
  const size_t who = report.find(
      "\"who_2006\": {\"p3_mm\": 397.5, \"p50_mm\": 422, "
      "\"p97_mm\": 446.5, \"band\": \"");
  ASSERT_NE(who, std::string::npos) << report;
  const size_t band_at = report.find("\"band\": \"", who) + 9;
  const std::string band = report.substr(band_at, report.find('"', band_at) - band_at);
  const size_t reference_band = reference.find("\"band\": \"", reference_head) + 9;
  EXPECT_EQ(band, reference.substr(reference_band, band.size())) << report << reference;
  // The norms that conditioned the prior, as ssmkit's report gives them (girls, 6 months).
  const size_t prior = report.find("\"age_sex_prior\": {", head);
  ASSERT_NE(prior, std::string::npos) << report;
  EXPECT_EQ(json_number_after(report, "head_circumference_skin_mm", prior), 422.0);
  EXPECT_EQ(json_number_after(report, "cephalic_index", prior),
            json_number_after(reference, "mean", reference.find("\"age_sex_prior\"")));
  const std::string log = read_all(dir.path + "/a.jsonl");
  EXPECT_EQ(lines_with(
                log, {"\"event\":\"session_result\"", "\"head_circumference_skin_mm\":",
                      "\"cvai_percent\":", "\"cephalic_index\":", "\"who_band\":\"" + band + "\""}),
            1u)
      << log;

  // Without age and sex: the indices, no band.
  ASSERT_EQ(std::system((std::string(SSM_HOST_BIN) + " --script " + dir.path +
                         "/script.txt --template-out " + dir.path + "/u.stl --out " + dir.path +
                         "/n.json --audit " + dir.path + "/b.jsonl 2>/dev/null >/dev/null")
                            .c_str()),
            0);
  const std::string plain = read_all(dir.path + "/n.json");
  EXPECT_NE(plain.find("\"head\": {\"head_circumference_bone_mm\": "), std::string::npos) << plain;
  EXPECT_EQ(plain.find("who_2006"), std::string::npos) << plain;
}

// Unknown names, bad sets and bad frames are usage errors named on stderr; nothing is written.
TEST(SsmHostProgram, MeasurementSetUsageErrors) {
  TempDir dir;
  const std::string empty = dir.path + "/empty.txt";
  std::ofstream(empty).close();
  const std::pair<const char*, const char*> cases[] = {
      {"--measure head_circumference,brain_volume", "unknown measurement 'brain_volume'"},
      {"--measure head_length", "two or more measurements, 1 given"},
      {"--measure head_length,,head_breadth", "--measure wants registry names separated by commas"},
      {"--measure head_length,head_breadth --range porion_width=1:2",
       "--range wants KEY=MIN:MAX with a measurement"},
      {"--frame skull", "--frame 'skull': expected head or model"},
      {"--age-months 6", "--age-months and --sex go together"},
      {"--sex M", "--age-months and --sex go together"},
      {"--age-months 30 --sex M", "--age-months"},
      {"--age-months 6 --sex X", "--sex 'X': expected F or M"},
  };
  for (const auto& [args, message] : cases) {
    const std::string cmd = std::string(SSM_HOST_BIN) + " " + args + " --script " + empty +
                            " --audit " + dir.path + "/a.jsonl --out " + dir.path + "/m.json 2>" +
                            dir.path + "/err.txt >/dev/null";
    EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 2) << args;
    EXPECT_NE(read_all(dir.path + "/err.txt").find(message), std::string::npos)
        << args << ": " << read_all(dir.path + "/err.txt");
    EXPECT_FALSE(exists(dir.path + "/a.jsonl")) << args;
  }
  // The program refuses a caliper that may not take a measurement of the set: exit 1, logged.
  FakeOpto opto(dir.path);
  {
    std::ofstream a(dir.path + "/allow.conf");
    a << "opto serial " << opto.link() << " instrument=sliding_caliper\n";
  }
  const std::string refused =
      std::string(SSM_HOST_BIN) + " --measure vertex_height,head_breadth --allowlist " + dir.path +
      "/allow.conf --script " + empty + " --audit " + dir.path + "/a.jsonl --out " + dir.path +
      "/m.json 2>" + dir.path + "/err.txt >/dev/null";
  EXPECT_EQ(WEXITSTATUS(std::system(refused.c_str())), 1);
  const std::string err = read_all(dir.path + "/err.txt");
  EXPECT_NE(err.find("head_breadth is a spreading_caliper measurement and the caliper serial:" +
                     opto.link()),
            std::string::npos)
      << err;
  EXPECT_NE(read_all(dir.path + "/a.jsonl")
                .find("\"event\":\"measurement_refused\",\"measurement\":\"head_breadth\""),
            std::string::npos);
  EXPECT_FALSE(exists(dir.path + "/m.json"));
  EXPECT_TRUE(opto.requests().empty());  // the caliper was never asked for a value
}

}  // namespace
}  // namespace ssmhost
