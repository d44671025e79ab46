// The audit log under a full disk, a file size limit and a crash's leftovers: whole lines only,
// errors that name errno's text, a broken tail kept on a line of its own; and ssm-host's
// outputs: paths that collide refused before anything is written, the template and the report
// written as one set.
#include "audit_log.h"

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "../../tools/common/output_set.h"
#include "head_model_support.h"
#include "text_support.h"

namespace ssmhost {
namespace {

using testing::read_all;

struct Dir {
  std::string path;
  Dir() {
    char tmpl[] = "/tmp/ssm-host-audit-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~Dir() { (void)std::system(("rm -rf " + path).c_str()); }
};

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line)) out.push_back(line);
  return out;
}

// How many lines of `path` are not one JSON object each (Python's json module decides); -1 if
// the check could not run.
int lines_that_are_not_json_objects(const std::string& path) {
  const std::string script = path + ".check.py";
  write_text(script,
             "import json, sys\n"
             "bad = 0\n"
             "for line in open(sys.argv[1], 'rb').read().decode('utf-8').split('\\n')[:-1]:\n"
             "    try:\n"
             "        bad += not isinstance(json.loads(line), dict)\n"
             "    except ValueError:\n"
             "        bad += 1\n"
             "sys.exit(bad)\n");
  const int status =
      std::system((std::string(SSM_HOST_PYTHON) + " " + script + " " + path).c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

JsonLine record(int i) {
  JsonLine line;
  line.field("event", "reading")
      .field("index", static_cast<long long>(i))
      .field("detail", "a reading of the width between the auditory canals, typed in");
  return line;
}

TEST(AuditLog, AFullDiskLeavesWholeLinesAndNamesTheError) {
  Dir dir;
  const std::string log = dir.path + "/audit.jsonl";
  {
    AuditLog audit;
    ASSERT_EQ(audit.open(log, nullptr), SSM_OK);
    for (int i = 0; i < 3; ++i) ASSERT_EQ(audit.append(record(i), nullptr), SSM_OK);
  }
  struct stat info;
  ASSERT_EQ(stat(log.c_str(), &info), 0);
  // A child whose files may not grow past 250 more bytes (the disk is "full" there, mid-line:
  // a record is about 140 bytes): with SIGXFSZ ignored, the write past the limit is short and
  // the next one fails with EFBIG.
  int pipe_fds[2];
  ASSERT_EQ(pipe(pipe_fds), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(pipe_fds[0]);
    signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{static_cast<rlim_t>(info.st_size + 250),
                       static_cast<rlim_t>(info.st_size + 250)};
    if (setrlimit(RLIMIT_FSIZE, &limit) != 0) _exit(4);
    AuditLog audit;
    Error error;
    if (audit.open(log, &error) != SSM_OK) _exit(5);
    for (int i = 3; i < 100; ++i) {
      if (audit.append(record(i), &error) != SSM_OK) {
        (void)!write(pipe_fds[1], error.message.data(), error.message.size());
        _exit(0);
      }
    }
    _exit(3);  // the limit never hit
  }
  close(pipe_fds[1]);
  std::string message;
  char buffer[512];
  for (ssize_t n; (n = read(pipe_fds[0], buffer, sizeof buffer)) > 0;)
    message.append(buffer, static_cast<size_t>(n));
  close(pipe_fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << "the file size limit did not stop the log";
  EXPECT_NE(message.find("File too large"), std::string::npos) << message;
  EXPECT_NE(message.find("the partial record was removed"), std::string::npos) << message;
  EXPECT_EQ(message.find("Success"), std::string::npos) << message;

  std::string text = read_all(log);
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n') << "a half line stayed in the log";
  EXPECT_EQ(lines_that_are_not_json_objects(log), 0) << text;
  const size_t kept = lines_of(text).size();
  EXPECT_GE(kept, 4u);

  // The next session (space again): its first record is a line of its own.
  AuditLog next;
  ASSERT_EQ(next.open(log, nullptr), SSM_OK);
  EXPECT_TRUE(next.repair_note().empty());
  ASSERT_EQ(next.append(record(1000), nullptr), SSM_OK);
  text = read_all(log);
  EXPECT_EQ(lines_of(text).size(), kept + 1);
  EXPECT_EQ(lines_that_are_not_json_objects(log), 0) << text;
}

TEST(AuditLog, NoSpaceLeftIsNamedNeverSuccess) {
  AuditLog audit;
  ASSERT_EQ(audit.open("/dev/full", nullptr), SSM_OK);
  Error error;
  EXPECT_EQ(audit.append(record(0), &error), SSM_ERROR_IO);
  EXPECT_NE(error.message.find("No space left on device"), std::string::npos) << error.message;
  EXPECT_EQ(error.message.find("Success"), std::string::npos) << error.message;
}

TEST(AuditLog, AFileWithoutFinalNewlineKeepsItsBrokenTailOnALineOfItsOwn) {
  Dir dir;
  const std::string log = dir.path + "/audit.jsonl";
  const std::string whole = "{\"time\":\"2026-01-01T00:00:00Z\",\"event\":\"session_start\"}\n";
  const std::string broken = "{\"time\":\"2026-01-01T00:00:01Z\",\"event\":\"";
  write_text(log, whole + broken);
  AuditLog audit;
  ASSERT_EQ(audit.open(log, nullptr), SSM_OK);
  EXPECT_NE(audit.repair_note().find("incomplete line"), std::string::npos) << audit.repair_note();
  ASSERT_EQ(audit.append(record(7), nullptr), SSM_OK);
  const std::string text = read_all(log);
  const std::vector<std::string> lines = lines_of(text);
  ASSERT_EQ(lines.size(), 4u) << text;
  EXPECT_EQ(lines[0] + "\n", whole);
  EXPECT_EQ(lines[1], broken);  // kept as it was, identifiable
  EXPECT_NE(lines[2].find("\"event\":\"audit_log_repaired\""), std::string::npos) << lines[2];
  EXPECT_NE(lines[3].find("\"index\":7"), std::string::npos) << lines[3];
  EXPECT_EQ(text.back(), '\n');
  EXPECT_EQ(lines_that_are_not_json_objects(log), 1) << text;  // only the broken tail
}

// ssm-host with `arguments`, in `dir`; the exit status and stderr.
struct HostRun {
  int exit_code = -1;
  std::string err;
};
HostRun ssm_host(const Dir& dir, const std::string& arguments) {
  const std::string command = std::string(SSM_HOST_BIN) + " " + arguments + " >" + dir.path +
                              "/stdout 2>" + dir.path + "/stderr";
  const int status = std::system(command.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_all(dir.path + "/stderr")};
}

void expect_refused(const Dir& dir, const std::string& arguments, const char* a, const char* b,
                    const std::string& kept_file) {
  const std::string before = read_all(kept_file);
  const HostRun run = ssm_host(dir, arguments);
  EXPECT_EQ(run.exit_code, 2) << arguments << "\n" << run.err;
  EXPECT_NE(run.err.find(a), std::string::npos) << run.err;
  EXPECT_NE(run.err.find(b), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("same file"), std::string::npos) << run.err;
  EXPECT_EQ(read_all(kept_file), before) << kept_file << " changed by " << arguments;
}

TEST(SsmHostOutputs, CollidingPathsAreRefusedBeforeAnythingIsWritten) {
  Dir dir;
  const std::string d = dir.path;
  write_text(d + "/script.txt", "121.0\n121.4\n148\n148.2\n147\n147.1\n");
  write_text(d + "/a.jsonl", "{\"event\":\"an earlier session\"}\n");
  const std::string script = " --script " + d + "/script.txt --no-template";
  expect_refused(dir, script + " --audit " + d + "/a.jsonl --out " + d + "/./a.jsonl", "--audit",
                 "--out", d + "/a.jsonl");
  expect_refused(dir, script + " --audit " + d + "/a.jsonl --out " + d + "/script.txt", "--script",
                 "--out", d + "/script.txt");
  const std::string model = d + "/head.ssm";
  ASSERT_TRUE(make_head_model(model));
  ASSERT_EQ(symlink(model.c_str(), (d + "/model-link.stl").c_str()), 0);
  expect_refused(dir,
                 " --script " + d + "/script.txt --model " + model + " --audit " + d +
                     "/a.jsonl --out " + d + "/m.json --template-out " + d + "/model-link.stl",
                 "--model", "--template-out", model);
  write_text(d + "/export.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  ASSERT_EQ(link((d + "/export.obj").c_str(), (d + "/export-link.ply").c_str()), 0);
  expect_refused(dir,
                 " --scan-import " + d + "/export.obj --no-template --audit " + d +
                     "/a.jsonl --scan-out " + d + "/export-link.ply",
                 "--scan-import", "--scan-out", d + "/export.obj");
  // Nothing was logged by any of them.
  EXPECT_EQ(read_all(d + "/a.jsonl"), "{\"event\":\"an earlier session\"}\n");
  struct stat st;
  EXPECT_NE(stat((d + "/m.json").c_str(), &st), 0);
}

TEST(SsmHostOutputs, TheTemplateAndTheReportAreOneSet) {
  Dir dir;
  const std::string d = dir.path;
  const std::string model = d + "/head.ssm";
  ASSERT_TRUE(make_head_model(model));
  write_text(d + "/script.txt", "126\n126.3\n150\n150.4\n75\n75.2\n");
  write_text(d + "/m.json", "the report of yesterday");
  // The template's directory does not exist: the report is not replaced either.
  HostRun run =
      ssm_host(dir, "--script " + d + "/script.txt --model " + model + " --template-out " + d +
                        "/missing/t.stl --out " + d + "/m.json --audit " + d + "/a.jsonl");
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find("--template-out"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("No such file or directory"), std::string::npos) << run.err;
  EXPECT_EQ(read_all(d + "/m.json"), "the report of yesterday");
  EXPECT_EQ(std::system(("ls -A " + d + " | grep -q '\\.tmp\\.'").c_str()) == 0, false);

  // A whole set: the report lists the template's size and CRC-32C.
  run = ssm_host(dir, "--script " + d + "/script.txt --model " + model + " --template-out " + d +
                          "/t.stl --out " + d + "/m.json --audit " + d + "/a.jsonl");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string stl = read_all(d + "/t.stl");
  char crc[16];
  std::snprintf(crc, sizeof crc, "%08x", ssm_tools::crc32c_of(stl.data(), stl.size()));
  const std::string report = read_all(d + "/m.json");
  EXPECT_NE(
      report.find(
          "\"outputs\": {\"checksum\": \"crc32c\", \"files\": [{\"option\": \"--template-out\", "
          "\"path\": \"" +
          d + "/t.stl\", \"bytes\": " + std::to_string(stl.size()) + ", \"crc32c\": \"" + crc +
          "\"}]}"),
      std::string::npos)
      << report;
  EXPECT_EQ(lines_that_are_not_json_objects(d + "/a.jsonl"), 0);
}

}  // namespace
}  // namespace ssmhost
