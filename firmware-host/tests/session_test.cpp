// The session logic with typed input (the real TypedSource over an in-memory stream) and the
// ssm-host program in --script mode: agreement, plausibility, rejections, audit log, output.
#include "head_model_support.h"
#include "session.h"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "text_support.h"

namespace ssmhost {
namespace {

using testing::read_all;
std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line)) out.push_back(line);
  return out;
}

using testing::count;

struct TempDir {
  std::string path;
  TempDir() {
    char tmpl[] = "/tmp/ssm-host-test-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() { (void)std::system(("rm -rf " + path).c_str()); }
};

struct SessionRun {
  ssm_status status;
  SessionResult result;
  Error error;
  std::string audit;
};

SessionRun run_typed(const std::string& input, SessionOptions options, const TempDir& dir) {
  SessionRun run;
  options.output_path = dir.path + "/m.json";
  options.template_path = dir.path + "/t.stl";
  options.confirm = false;
  options.read_timeout_ms = 1000;
  FILE* in = fmemopen(const_cast<char*>(input.data()), input.size(), "r");
  FILE* prompts = std::fopen("/dev/null", "w");
  TypedSource source(in);
  AuditLog audit;
  EXPECT_EQ(audit.open(dir.path + "/audit.jsonl", nullptr), SSM_OK);
  run.status = run_session(options, &source, &audit, prompts, nullptr, &run.result, &run.error);
  std::fclose(in);
  std::fclose(prompts);
  run.audit = read_all(dir.path + "/audit.jsonl");
  return run;
}

TEST(Session, AgreementPlausibilityAndRejections) {
  TempDir dir;
  // width: 94.0 then 95.5 disagree, 95.2 agrees with 95.5 -> 95.35
  // nasion-occiput: 11.4 (implausible: cm typed as mm?), "1x" malformed, 114, 114.4 -> 114.2
  // vertex: 110, 111 (exactly 1 mm) -> 110.5
  const SessionRun run = run_typed("94.0\n95.5\n95.2\n11.4\n1x\n114\n114.4\n110\n111\n", {}, dir);
  ASSERT_EQ(run.status, SSM_OK) << run.error.message;
  EXPECT_DOUBLE_EQ(run.result.measurements[0].value_mm, (95.5 + 95.2) / 2);
  EXPECT_DOUBLE_EQ(run.result.measurements[1].value_mm, 114.2);
  EXPECT_DOUBLE_EQ(run.result.measurements[2].value_mm, 110.5);
  // Every reading is in the log with its decision; the log is one JSON object per line.
  EXPECT_EQ(count(run.audit, "\"event\":\"reading\""), 9u);
  EXPECT_EQ(count(run.audit, "\"decision\":\"disagrees\""), 1u);
  EXPECT_EQ(count(run.audit, "\"status\":\"SSM_ERROR_IMPLAUSIBLE\""), 1u);
  EXPECT_EQ(count(run.audit, "\"status\":\"SSM_ERROR_MALFORMED\""), 1u);
  EXPECT_EQ(count(run.audit, "\"event\":\"measurement_accepted\""), 3u);
  EXPECT_NE(run.audit.find("\"raw\":\"11.4\""), std::string::npos);
  for (const std::string& line : lines_of(run.audit)) {
    EXPECT_EQ(line.rfind("{\"time\":\"20", 0), 0u) << line;
    EXPECT_EQ(line.back(), '}') << line;
  }
  const std::string out = read_all(dir.path + "/m.json");
  EXPECT_NE(out.find("\"width_auditory_canals\": 95.35"), std::string::npos) << out;
  EXPECT_NE(out.find("\"vertex_height\": 110.5"), std::string::npos) << out;
  // No model named: the shipped default model gives the template.
  EXPECT_NE(
      out.find("\"template\": {\"file\": " + json_string(dir.path + "/t.stl") +
               ", \"model\": " + json_string(default_model_path()) + ", \"triangles\": 16199"),
      std::string::npos)
      << out;
  EXPECT_NE(run.audit.find("\"event\":\"template\",\"model\":" + json_string(default_model_path())),
            std::string::npos);
  struct stat st;
  ASSERT_EQ(stat((dir.path + "/t.stl").c_str(), &st), 0);
  EXPECT_EQ(st.st_size, 84 + 50 * 16199);
}

TEST(Session, MeasurementsOnlyWithoutAModel) {
  TempDir dir;
  SessionOptions o;
  o.model_path.clear();  // what --no-template does
  const SessionRun run = run_typed("95\n95.4\n114\n114.3\n111\n111.2\n", o, dir);
  ASSERT_EQ(run.status, SSM_OK) << run.error.message;
  const std::string out = read_all(dir.path + "/m.json");
  EXPECT_NE(out.find("\"template\": null"), std::string::npos) << out;
  EXPECT_NE(out.find("measurements only (--no-template)"), std::string::npos) << out;
  EXPECT_EQ(run.audit.find("\"event\":\"template\""), std::string::npos);
  struct stat st;
  EXPECT_NE(stat((dir.path + "/t.stl").c_str(), &st), 0);
}

TEST(Session, AuditLogIsAppendedNeverTruncated) {
  TempDir dir;
  const std::string input = "95\n95.5\n114\n114.5\n111\n111.5\n";
  const SessionRun first = run_typed(input, {}, dir);
  ASSERT_EQ(first.status, SSM_OK);
  const SessionRun second = run_typed(input, {}, dir);
  ASSERT_EQ(second.status, SSM_OK);
  EXPECT_EQ(second.audit.substr(0, first.audit.size()), first.audit);
  EXPECT_EQ(count(second.audit, "\"event\":\"session_start\""), 2u);
}

TEST(Session, ReadingsThatNeverAgreeOrInputThatEndsFail) {
  TempDir dir;
  SessionOptions o;
  o.max_readings = 4;
  const SessionRun never = run_typed("100\n110\n120\n130\n140\n", o, dir);
  EXPECT_EQ(never.status, SSM_ERROR_NOT_CONVERGED);
  EXPECT_NE(never.audit.find("measurement_failed"), std::string::npos);
  struct stat st;
  EXPECT_NE(stat((dir.path + "/m.json").c_str(), &st), 0);  // nothing written
  const SessionRun short_input = run_typed("120\n120.5\n150\n", {}, dir);
  EXPECT_EQ(short_input.status, SSM_ERROR_IO);
  EXPECT_NE(stat((dir.path + "/m.json").c_str(), &st), 0);
}

TEST(Session, ToleranceAndReadingCountAreConfigurable) {
  TempDir dir;
  SessionOptions o;
  o.tolerance_mm = 0.2;
  o.readings_required = 3;
  const SessionRun run =
      run_typed("95\n95.1\n95.5\n95.4\n95.45\n114\n114.1\n114.2\n111\n111.2\n111.1\n", o, dir);
  ASSERT_EQ(run.status, SSM_OK) << run.error.message;
  EXPECT_DOUBLE_EQ(run.result.measurements[0].value_mm, (95.5 + 95.4 + 95.45) / 3);
  EXPECT_EQ(run.result.measurements[0].readings.size(), 3u);
}

TEST(Session, AtomicWriteLeavesNoTempFile) {
  TempDir dir;
  ASSERT_EQ(write_file_atomic(dir.path + "/x.json", "one", nullptr), SSM_OK);
  ASSERT_EQ(write_file_atomic(dir.path + "/x.json", "two", nullptr), SSM_OK);
  EXPECT_EQ(read_all(dir.path + "/x.json"), "two");
  EXPECT_EQ(std::system(("test $(ls " + dir.path + " | wc -l) -eq 1").c_str()), 0);
  EXPECT_EQ(write_file_atomic("/nonexistent-dir/x.json", "z", nullptr), SSM_ERROR_IO);
}

TEST(Session, JsonHelpers) {
  EXPECT_EQ(json_string("a\"b\\c\r\x01"), "\"a\\\"b\\\\c\\r\\u0001\"");
  EXPECT_EQ(json_number(152.34), "152.34");
  EXPECT_EQ(json_number(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(std::stod(json_number(1.0 / 3.0)), 1.0 / 3.0);
}

// The program itself, non-interactive.
TEST(SsmHostProgram, ScriptModeWritesMeasurementsAndLog) {
  TempDir dir;
  {
    std::ofstream s(dir.path + "/script.txt");
    s << "121.0\n121.4\n148\n148.2 mm\n5.8 in\n5.81 in\n";
  }
  const std::string cmd = std::string(SSM_HOST_BIN) + " --script " + dir.path +
                          "/script.txt --out " + dir.path + "/m.json --template-out " + dir.path +
                          "/t.stl --audit " + dir.path + "/a.jsonl 2>/dev/null >/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string out = read_all(dir.path + "/m.json");
  EXPECT_NE(out.find("\"width_auditory_canals\": 121.2"), std::string::npos) << out;
  EXPECT_NE(out.find("\"nasion_occiput\": 148.1"), std::string::npos) << out;
  const double vertex = (5.8 * 25.4 + 5.81 * 25.4) / 2;
  EXPECT_NE(out.find("\"vertex_height\": " + json_number(vertex)), std::string::npos) << out;
  EXPECT_EQ(count(read_all(dir.path + "/a.jsonl"), "\"event\":\"reading\""), 6u);
  EXPECT_NE(out.find("\"template\": {\"file\": "), std::string::npos) << out;  // the default model

  // --no-template: the same session, measurements only.
  const std::string only = std::string(SSM_HOST_BIN) + " --script " + dir.path +
                           "/script.txt --no-template --out " + dir.path +
                           "/o.json --template-out " + dir.path + "/o.stl --audit " + dir.path +
                           "/a.jsonl 2>/dev/null >/dev/null";
  ASSERT_EQ(std::system(only.c_str()), 0);
  EXPECT_NE(read_all(dir.path + "/o.json").find("\"template\": null"), std::string::npos);
  struct stat st;
  EXPECT_NE(stat((dir.path + "/o.stl").c_str(), &st), 0);
  EXPECT_EQ(WEXITSTATUS(std::system(
                (std::string(SSM_HOST_BIN) + " --no-template --model x.ssm 2>/dev/null").c_str())),
            2);

  // Bad usage and a failing session give their exit codes.
  EXPECT_EQ(
      WEXITSTATUS(std::system((std::string(SSM_HOST_BIN) + " --tolerance -1 2>/dev/null").c_str())),
      2);
  {
    std::ofstream s(dir.path + "/short.txt");
    s << "121.0\n";
  }
  const std::string fails = std::string(SSM_HOST_BIN) + " --script " + dir.path +
                            "/short.txt --out " + dir.path + "/n.json --audit " + dir.path +
                            "/b.jsonl 2>/dev/null >/dev/null";
  EXPECT_EQ(WEXITSTATUS(std::system(fails.c_str())), 1);
}

TEST(SsmHostProgram, TemplateThroughTheCAbi) {
  TempDir dir;
  const std::string model = dir.path + "/head.ssm";
  ASSERT_TRUE(make_head_model(model));
  {
    std::ofstream s(dir.path + "/script.txt");
    s << "126\n126.3\n150\n150.4\n75\n75.2\n";
  }
  // The model frame, as the kernel from Python and `ssmkit template --frame model` write it.
  const std::string run = std::string(SSM_HOST_BIN) + " --frame model --script " + dir.path +
                          "/script.txt --model " + model + " --template-out " + dir.path +
                          "/t.stl --out " + dir.path + "/m.json --audit " + dir.path +
                          "/a.jsonl 2>/dev/null >/dev/null";
  ASSERT_EQ(std::system(run.c_str()), 0);
  EXPECT_EQ(check_template_stl(model, dir.path + "/t.stl", (126 + 126.3) / 2, (150 + 150.4) / 2,
                               (75 + 75.2) / 2),
            0);
  EXPECT_TRUE(same_as_ssmkit_template(model, dir.path + "/t.stl", (126 + 126.3) / 2,
                                      (150 + 150.4) / 2, (75 + 75.2) / 2));
  const std::string out = read_all(dir.path + "/m.json");
  EXPECT_NE(out.find("\"triangles\": 2208"), std::string::npos) << out;
  EXPECT_NE(out.find("\"converged\": 1"), std::string::npos) << out;
  EXPECT_NE(read_all(dir.path + "/a.jsonl").find("\"event\":\"template\""), std::string::npos);

  // A combination the kernel finds implausible: the session fails, no template is written.
  {
    std::ofstream s(dir.path + "/odd.txt");
    s << "126\n126.3\n150\n150.4\n500\n500.2\n";
  }
  const std::string odd = std::string(SSM_HOST_BIN) + " --script " + dir.path +
                          "/odd.txt --range vertex_height=50:600 --model " + model +
                          " --template-out " + dir.path + "/odd.stl --out " + dir.path +
                          "/odd.json --audit " + dir.path + "/a.jsonl 2>/dev/null >/dev/null";
  EXPECT_EQ(WEXITSTATUS(std::system(odd.c_str())), 1);
  struct stat st;
  EXPECT_NE(stat((dir.path + "/odd.stl").c_str(), &st), 0);
  EXPECT_NE(read_all(dir.path + "/a.jsonl")
                .find("\"status\":\"SSM_ERROR_IMPLAUSIBLE\",\"decision\":\"refused\""),
            std::string::npos);
  // The measurements are not lost: the report holds them and says why there is no template.
  const std::string odd_report = read_all(dir.path + "/odd.json");
  EXPECT_NE(odd_report.find("\"vertex_height\": 500.1"), std::string::npos) << odd_report;
  EXPECT_NE(odd_report.find("\"template\": null"), std::string::npos) << odd_report;
  EXPECT_NE(odd_report.find("\"template_status\": \"refused: SSM_ERROR_IMPLAUSIBLE: "),
            std::string::npos)
      << odd_report;
}

// No --model: the shipped default model, byte for byte what `ssmkit template` writes without
// --model for the same values, and the kernel's template called from Python.
TEST(SsmHostProgram, TemplateWithTheDefaultModel) {
  TempDir dir;
  {
    std::ofstream s(dir.path + "/script.txt");
    s << "95\n95.4\n114\n114.3\n111\n111.2\n";
  }
  const std::string run = std::string(SSM_HOST_BIN) + " --frame model --script " + dir.path +
                          "/script.txt --template-out " + dir.path + "/t.stl --out " + dir.path +
                          "/m.json --audit " + dir.path + "/a.jsonl 2>/dev/null >/dev/null";
  ASSERT_EQ(std::system(run.c_str()), 0);
  const double w = (95 + 95.4) / 2, n = (114 + 114.3) / 2, v = (111 + 111.2) / 2;
  EXPECT_TRUE(same_as_ssmkit_template("", dir.path + "/t.stl", w, n, v));
  EXPECT_EQ(check_template_stl(default_model_path(), dir.path + "/t.stl", w, n, v), 0);
  const std::string out = read_all(dir.path + "/m.json");
  EXPECT_NE(out.find("\"model\": " + json_string(default_model_path()) + ", \"triangles\": 16199"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("\"bone_mm\": [89.2, 108.15, 108.1]"), std::string::npos)
      << out;  // 3 mm soft tissue per end
  EXPECT_NE(out.find("\"converged\": 1"), std::string::npos) << out;
  EXPECT_NE(read_all(dir.path + "/a.jsonl")
                .find("\"event\":\"template\",\"model\":" + json_string(default_model_path()) +
                      ",\"status\":\"SSM_OK\""),
            std::string::npos);
}

TEST(SsmHostProgram, ScanImportOfAVendorFile) {
  TempDir dir;
  {
    std::ofstream s(dir.path + "/export.obj");
    s << "v 1 2 3\nv 4 5 6\nv 7 8 9.5\nf 1 2 3\n";
  }
  // The cloud only (--no-template): the import path itself.
  const std::string cmd = std::string(SSM_HOST_BIN) + " --scan-import " + dir.path +
                          "/export.obj --no-template --scan-out " + dir.path +
                          "/scan.ply --audit " + dir.path + "/a.jsonl 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string ply = read_all(dir.path + "/scan.ply");
  EXPECT_NE(ply.find("element vertex 3\n"), std::string::npos) << ply;
  EXPECT_NE(ply.find("end_header\n1 2 3\n4 5 6\n7 8 9.5\n"), std::string::npos) << ply;
  EXPECT_NE(read_all(dir.path + "/a.jsonl").find("\"format\":\"obj\",\"points\":3"),
            std::string::npos);
  EXPECT_EQ(read_all(dir.path + "/a.jsonl").find("scan_fit"), std::string::npos);
  // With the fit: three points are no head; the kernel's refusal ends the session with exit 1,
  // logged, and no template.
  const std::string fit = std::string(SSM_HOST_BIN) + " --scan-import " + dir.path +
                          "/export.obj --scan-out " + dir.path + "/scan.ply --template-out " +
                          dir.path + "/f.stl --out " + dir.path + "/f.json --audit " + dir.path +
                          "/a.jsonl 2>/dev/null >/dev/null";
  EXPECT_EQ(WEXITSTATUS(std::system(fit.c_str())), 1);
  struct stat st;
  EXPECT_NE(stat((dir.path + "/f.stl").c_str(), &st), 0);
  EXPECT_NE(stat((dir.path + "/f.json").c_str(), &st), 0);
  EXPECT_NE(read_all(dir.path + "/a.jsonl").find("\"event\":\"scan_fit\""), std::string::npos);
  {
    std::ofstream s(dir.path + "/broken.stl");
    s << "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0\n";
  }
  const std::string bad = std::string(SSM_HOST_BIN) + " --scan-import " + dir.path +
                          "/broken.stl --scan-out " + dir.path + "/b.ply --audit " + dir.path +
                          "/a.jsonl 2>/dev/null";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), 1);
  EXPECT_NE(read_all(dir.path + "/a.jsonl").find("\"decision\":\"refused\""), std::string::npos);
}

// The number after "key": in `text`, searched from `from` (NaN when absent).
double json_value(const std::string& text, const std::string& key, size_t from = 0) {
  const size_t at = text.find("\"" + key + "\": ", from);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(text.c_str() + at + key.size() + 4, nullptr);
}

// A vendor export of a known instance of the default model (3,000 points, 0.2 mm noise, a
// small pose): the host fits it back, its STL is the kernel's own fit of the same cloud called
// from Python, float for float, and the fitted surface lies on the sampled instance.
TEST(SsmHostProgram, ScanImportFitsTheModel) {
  TempDir dir;
  const std::string cloud = dir.path + "/export.ply";
  ASSERT_TRUE(make_scan_cloud(default_model_path(), cloud, 3000, 2, 0.2));
  const std::string base = std::string(SSM_HOST_BIN) + " --scan-import " + cloud + " --scan-out " +
                           dir.path + "/scan.ply --audit " + dir.path + "/a.jsonl";
  ASSERT_EQ(std::system((base + " --template-out " + dir.path + "/fit.stl --out " + dir.path +
                         "/fit.json 2>/dev/null >/dev/null")
                            .c_str()),
            0);
  // Measured (seeds 2, 4, 6 with 2,000-3,000 points at 0.2 mm noise): scan -> template mean
  // 0.161-0.164 mm, the noise's own mean |N(0, 0.2)| = 0.160; fitted vs sampled surface ASD
  // 0.030-0.046 mm. The bounds leave about 3x room.
  EXPECT_EQ(check_scan_fit(default_model_path(), dir.path + "/scan.ply", dir.path + "/fit.stl",
                           "--truth " + cloud + ".truth --max-surface-distance 0.15"),
            0);
  const std::string report = read_all(dir.path + "/fit.json");
  EXPECT_NE(report.find("\"format\": \"ssm-host scan fit v1\""), std::string::npos);
  EXPECT_NE(report.find("\"points\": 3000, \"complete\": true, \"missing_frames\": []"),
            std::string::npos)
      << report;
  EXPECT_NE(report.find("\"model\": " + json_string(default_model_path())), std::string::npos);
  EXPECT_NE(report.find("\"converged\": 1"), std::string::npos);
  const size_t t2m = report.find("\"target_to_model\": {");
  ASSERT_NE(t2m, std::string::npos) << report;
  EXPECT_LT(json_value(report, "mean_mm", t2m), 0.25);
  EXPECT_EQ(json_value(report, "samples", t2m), 3000);
  EXPECT_EQ(json_value(report, "samples", report.find("\"model_to_target\": {")), 8209);
  // The pose make_scan_cloud.py put the instance in: scale 1.02, translation (1.5, -2, 1) mm.
  EXPECT_NEAR(json_value(report, "scale"), 1.02, 0.005);
  const size_t tr = report.find("\"translation_mm\": [");
  ASSERT_NE(tr, std::string::npos);
  double t[3];
  ASSERT_EQ(std::sscanf(report.c_str() + tr + 18, "[%lf, %lf, %lf]", &t[0], &t[1], &t[2]), 3);
  EXPECT_NEAR(t[0], 1.5, 0.3);
  EXPECT_NEAR(t[1], -2.0, 0.3);
  EXPECT_NEAR(t[2], 1.0, 0.3);
  const std::string log = read_all(dir.path + "/a.jsonl");
  EXPECT_NE(log.find("\"event\":\"scan_fit\",\"model\":" + json_string(default_model_path())),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("\"decision\":\"fitted\""), std::string::npos) << log;
  // The plausibility of the shape is on record with the verdict (the default model's bound).
  EXPECT_NE(log.find("\"verdict\":\"plausible\""), std::string::npos) << log;
  EXPECT_NE(log.find("\"max_mahalanobis\":6.15"), std::string::npos) << log;
  EXPECT_NE(report.find("\"verdict\": \"plausible\""), std::string::npos) << report;

  // A region of interest (the model's named regions): the kernel's ROI fit, the same in Python.
  ASSERT_EQ(std::system((base + " --roi left_upper,right_upper --template-out " + dir.path +
                         "/roi.stl --out " + dir.path + "/roi.json 2>/dev/null >/dev/null")
                            .c_str()),
            0);
  EXPECT_EQ(check_scan_fit(default_model_path(), dir.path + "/scan.ply", dir.path + "/roi.stl",
                           "--roi left_upper,right_upper"),
            0);
  const std::string roi = read_all(dir.path + "/roi.json");
  EXPECT_NE(roi.find("\"roi\": [\"left_upper\", \"right_upper\"]"), std::string::npos) << roi;
  // Model -> target samples are the ROI's vertices: the union of the two regions (they overlap).
  KernelModel km;
  ASSERT_EQ(km.open(default_model_path(), 0, nullptr), SSM_OK);
  std::vector<uint8_t> mask;
  ASSERT_EQ(km.region_mask({"left_upper", "right_upper"}, &mask, nullptr), SSM_OK);
  size_t in_roi = 0;
  for (uint8_t m : mask) in_roi += m;
  EXPECT_GT(in_roi, 2485u);
  EXPECT_LT(in_roi, 2380u + 2485u);
  EXPECT_EQ(json_value(roi, "samples", roi.find("\"model_to_target\": {")),
            static_cast<double>(in_roi));

  // Refusals, each logged, exit 1, no STL: the kernel out of iterations, a scan over the
  // host's limit, an unknown region.
  struct stat st;
  const std::pair<const char*, const char*> refusals[] = {
      {" --fit-max-iterations 1",
       "\"status\":\"SSM_ERROR_NOT_CONVERGED\",\"decision\":\"refused\""},
      {" --max-scan-points 2999",
       "\"status\":\"SSM_ERROR_INVALID_ARGUMENT\",\"decision\":\"refused\",\"detail\":\"the scan "
       "has 3000 points, the host fits at most 2999"},
      {" --roi left_upper,nowhere",
       "\"status\":\"SSM_ERROR_NOT_FOUND\",\"decision\":\"refused\",\"detail\":\"the model has no "
       "region 'nowhere'"},
  };
  for (const auto& [option, logged] : refusals) {
    const std::string stl = dir.path + "/refused.stl";
    EXPECT_EQ(WEXITSTATUS(std::system((base + option + " --template-out " + stl + " --out " +
                                       dir.path + "/refused.json 2>/dev/null >/dev/null")
                                          .c_str())),
              1)
        << option;
    EXPECT_NE(stat(stl.c_str(), &st), 0) << option;
    EXPECT_NE(stat((dir.path + "/refused.json").c_str(), &st), 0) << option;
    EXPECT_NE(read_all(dir.path + "/a.jsonl").find(logged), std::string::npos) << option;
  }
}

}  // namespace
}  // namespace ssmhost
