// The session logic with typed input (the real TypedSource over an in-memory stream) and the
// ssm-host program in --script mode: agreement, plausibility, rejections, audit log, output.
#include "head_model_support.h"
#include "session.h"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

namespace ssmhost {
namespace {

std::string read_all(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line)) out.push_back(line);
  return out;
}

size_t count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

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
  // width: 130.0 then 131.5 disagree, 131.2 agrees with 131.5 -> 131.35
  // nasion-occiput: 15.2 (implausible: cm typed as mm?), "1x" malformed, 160, 160.4 -> 160.2
  // vertex: 110, 111 (exactly 1 mm) -> 110.5
  const SessionRun run = run_typed("130.0\n131.5\n131.2\n15.2\n1x\n160\n160.4\n110\n111\n", {}, dir);
  ASSERT_EQ(run.status, SSM_OK) << run.error.message;
  EXPECT_DOUBLE_EQ(run.result.measurements[0].value_mm, (131.5 + 131.2) / 2);
  EXPECT_DOUBLE_EQ(run.result.measurements[1].value_mm, 160.2);
  EXPECT_DOUBLE_EQ(run.result.measurements[2].value_mm, 110.5);
  // Every reading is in the log with its decision; the log is one JSON object per line.
  EXPECT_EQ(count(run.audit, "\"event\":\"reading\""), 9u);
  EXPECT_EQ(count(run.audit, "\"decision\":\"disagrees\""), 1u);
  EXPECT_EQ(count(run.audit, "\"status\":\"SSM_ERROR_IMPLAUSIBLE\""), 1u);
  EXPECT_EQ(count(run.audit, "\"status\":\"SSM_ERROR_MALFORMED\""), 1u);
  EXPECT_EQ(count(run.audit, "\"event\":\"measurement_accepted\""), 3u);
  EXPECT_NE(run.audit.find("\"raw\":\"15.2\""), std::string::npos);
  for (const std::string& line : lines_of(run.audit)) {
    EXPECT_EQ(line.rfind("{\"time\":\"20", 0), 0u) << line;
    EXPECT_EQ(line.back(), '}') << line;
  }
  const std::string out = read_all(dir.path + "/m.json");
  EXPECT_NE(out.find("\"width_auditory_canals\": 131.35"), std::string::npos) << out;
  EXPECT_NE(out.find("\"vertex_height\": 110.5"), std::string::npos) << out;
  EXPECT_NE(out.find("\"template\": null"), std::string::npos);
  EXPECT_NE(out.find("no model given"), std::string::npos);
}

TEST(Session, AuditLogIsAppendedNeverTruncated) {
  TempDir dir;
  const std::string input = "120\n120.5\n150\n150.5\n100\n100.5\n";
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
  const SessionRun run = run_typed("120\n120.1\n120.5\n120.4\n120.45\n150\n150.1\n150.2\n100\n100.2\n100.1\n", o, dir);
  ASSERT_EQ(run.status, SSM_OK) << run.error.message;
  EXPECT_DOUBLE_EQ(run.result.measurements[0].value_mm, (120.5 + 120.4 + 120.45) / 3);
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
  const std::string cmd = std::string(SSM_HOST_BIN) + " --script " + dir.path + "/script.txt --out " + dir.path +
                          "/m.json --audit " + dir.path + "/a.jsonl 2>/dev/null >/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string out = read_all(dir.path + "/m.json");
  EXPECT_NE(out.find("\"width_auditory_canals\": 121.2"), std::string::npos) << out;
  EXPECT_NE(out.find("\"nasion_occiput\": 148.1"), std::string::npos) << out;
  const double vertex = (5.8 * 25.4 + 5.81 * 25.4) / 2;
  EXPECT_NE(out.find("\"vertex_height\": " + json_number(vertex)), std::string::npos) << out;
  EXPECT_EQ(count(read_all(dir.path + "/a.jsonl"), "\"event\":\"reading\""), 6u);

  // Bad usage and a failing session give their exit codes.
  EXPECT_EQ(WEXITSTATUS(std::system((std::string(SSM_HOST_BIN) + " --tolerance -1 2>/dev/null").c_str())), 2);
  {
    std::ofstream s(dir.path + "/short.txt");
    s << "121.0\n";
  }
  const std::string fails = std::string(SSM_HOST_BIN) + " --script " + dir.path + "/short.txt --out " + dir.path +
                            "/n.json --audit " + dir.path + "/b.jsonl 2>/dev/null >/dev/null";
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
  const std::string run = std::string(SSM_HOST_BIN) + " --script " + dir.path + "/script.txt --model " + model +
                          " --template-out " + dir.path + "/t.stl --out " + dir.path + "/m.json --audit " + dir.path +
                          "/a.jsonl 2>/dev/null >/dev/null";
  ASSERT_EQ(std::system(run.c_str()), 0);
  EXPECT_EQ(check_template_stl(model, dir.path + "/t.stl", (126 + 126.3) / 2, (150 + 150.4) / 2, (75 + 75.2) / 2), 0);
  EXPECT_TRUE(same_as_ssmkit_template(model, dir.path + "/t.stl", (126 + 126.3) / 2, (150 + 150.4) / 2, (75 + 75.2) / 2));
  const std::string out = read_all(dir.path + "/m.json");
  EXPECT_NE(out.find("\"triangles\": 2208"), std::string::npos) << out;
  EXPECT_NE(out.find("\"converged\": 1"), std::string::npos) << out;
  EXPECT_NE(read_all(dir.path + "/a.jsonl").find("\"event\":\"template\""), std::string::npos);

  // A combination the kernel finds implausible: the session fails, no template is written.
  {
    std::ofstream s(dir.path + "/odd.txt");
    s << "126\n126.3\n150\n150.4\n500\n500.2\n";
  }
  const std::string odd = std::string(SSM_HOST_BIN) + " --script " + dir.path + "/odd.txt --range vertex_height=50:600 --model " +
                          model + " --template-out " + dir.path + "/odd.stl --out " + dir.path + "/odd.json --audit " +
                          dir.path + "/a.jsonl 2>/dev/null >/dev/null";
  EXPECT_EQ(WEXITSTATUS(std::system(odd.c_str())), 1);
  struct stat st;
  EXPECT_NE(stat((dir.path + "/odd.stl").c_str(), &st), 0);
  EXPECT_NE(read_all(dir.path + "/a.jsonl").find("\"status\":\"SSM_ERROR_IMPLAUSIBLE\",\"decision\":\"refused\""),
            std::string::npos);
}

TEST(SsmHostProgram, ScanImportOfAVendorFile) {
  TempDir dir;
  {
    std::ofstream s(dir.path + "/export.obj");
    s << "v 1 2 3\nv 4 5 6\nv 7 8 9.5\nf 1 2 3\n";
  }
  const std::string cmd = std::string(SSM_HOST_BIN) + " --scan-import " + dir.path + "/export.obj --scan-out " +
                          dir.path + "/scan.ply --audit " + dir.path + "/a.jsonl 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string ply = read_all(dir.path + "/scan.ply");
  EXPECT_NE(ply.find("element vertex 3\n"), std::string::npos) << ply;
  EXPECT_NE(ply.find("end_header\n1 2 3\n4 5 6\n7 8 9.5\n"), std::string::npos) << ply;
  EXPECT_NE(read_all(dir.path + "/a.jsonl").find("\"format\":\"obj\",\"points\":3"), std::string::npos);
  {
    std::ofstream s(dir.path + "/broken.stl");
    s << "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0\n";
  }
  const std::string bad = std::string(SSM_HOST_BIN) + " --scan-import " + dir.path + "/broken.stl --scan-out " +
                          dir.path + "/b.ply --audit " + dir.path + "/a.jsonl 2>/dev/null";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), 1);
  EXPECT_NE(read_all(dir.path + "/a.jsonl").find("\"decision\":\"refused\""), std::string::npos);
}

}  // namespace
}  // namespace ssmhost
