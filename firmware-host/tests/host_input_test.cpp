// Bad input to ssm-host: FIFOs in place of the script, the model (read only after all readings
// were taken), the allowlist or a vendor export are refused at once instead of blocking; option
// numbers go through the one decimal parser (no wrap, no inf, usage errors exit 2); a binary
// file of no known format is named as such.
#include "cloud_import.h"
#include "device.h"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "text_support.h"

namespace ssmhost {
namespace {

using testing::read_all;

struct TempDir {
  std::string path;
  TempDir() {
    char tmpl[] = "/tmp/ssm-host-input-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() { (void)std::system(("rm -rf " + path).c_str()); }
};

std::string make_fifo(const TempDir& dir, const std::string& name) {
  const std::string path = dir.path + "/" + name;
  EXPECT_EQ(::mkfifo(path.c_str(), 0600), 0) << path;
  return path;
}

struct HostRun {
  int exit_code = -1;  // -1: killed at the deadline (it blocked) or by a signal
  std::string err;
};

// ssm-host ARGUMENTS with stdin from /dev/null, killed after `seconds`.
HostRun ssm_host(const TempDir& dir, const std::string& arguments, int seconds = 30) {
  const std::string command = "timeout -s KILL " + std::to_string(seconds) + " " +
                              std::string(SSM_HOST_BIN) + " " + arguments + " < /dev/null > " +
                              dir.path + "/stdout 2> " + dir.path + "/stderr";
  const int status = std::system(command.c_str());
  HostRun run;
  run.exit_code = WIFEXITED(status) && WEXITSTATUS(status) != 137 ? WEXITSTATUS(status) : -1;
  run.err = read_all(dir.path + "/stderr");
  return run;
}

TEST(SsmHostInput, ScriptFifoIsRefusedInsteadOfBlocking) {
  TempDir dir;
  const std::string fifo = make_fifo(dir, "script.txt");
  const HostRun run = ssm_host(dir, "--script " + fifo + " --no-template --out " + dir.path +
                                        "/m.json --audit " + dir.path + "/a.jsonl");
  EXPECT_EQ(run.exit_code, 2) << "blocked or crashed: " << run.err;
  EXPECT_NE(run.err.find("script.txt is a FIFO, not a regular file"), std::string::npos) << run.err;
}

TEST(SsmHostInput, AuditLogFifoIsRefusedInsteadOfBlocking) {
  TempDir dir;
  {
    std::ofstream s(dir.path + "/script.txt");
    s << "126\n126.3\n150\n150.4\n75\n75.2\n";
  }
  const std::string fifo = make_fifo(dir, "audit.jsonl");
  const HostRun run = ssm_host(dir, "--script " + dir.path + "/script.txt --no-template --out " +
                                        dir.path + "/m.json --audit " + fifo);
  EXPECT_NE(run.exit_code, 0) << "blocked or crashed: " << run.err;
  EXPECT_NE(run.err.find("audit.jsonl is a FIFO, not a regular file"), std::string::npos)
      << run.err;
  struct stat st;
  EXPECT_NE(stat((dir.path + "/m.json").c_str(), &st), 0) << "a report without its audit log";
}

TEST(SsmHostInput, ModelFifoIsRefusedAfterTheReadings) {
  TempDir dir;
  {
    std::ofstream s(dir.path + "/script.txt");
    s << "126\n126.3\n150\n150.4\n75\n75.2\n";
  }
  const std::string fifo = make_fifo(dir, "head.ssm");
  const HostRun run = ssm_host(dir, "--script " + dir.path + "/script.txt --model " + fifo +
                                        " --template-out " + dir.path + "/t.stl --out " + dir.path +
                                        "/m.json --audit " + dir.path + "/a.jsonl");
  EXPECT_EQ(run.exit_code, 1) << "blocked or crashed: " << run.err;
  const std::string report = read_all(dir.path + "/m.json");
  const std::string log = read_all(dir.path + "/a.jsonl");
  EXPECT_NE((run.err + report + log).find("head.ssm is a FIFO, not a regular file"),
            std::string::npos)
      << run.err << report << log;
  struct stat st;
  EXPECT_NE(stat((dir.path + "/t.stl").c_str(), &st), 0);
}

TEST(SsmHostInput, OptionNumbersAreDecimalRangeCheckedAndUsageErrorsExit2) {
  TempDir dir;
  struct Case {
    const char* arguments;
    const char* message;
  };
  const Case cases[] = {
      // 2^32 + 1 wrapped to 1 ms through atoi.
      {"--timeout-ms 4294967297", "--timeout-ms 4294967297 is outside [1, 2147483647]"},
      // inf passed the old check and the session refused it later with exit 3.
      {"--tolerance inf", "--tolerance 'inf' is not a finite number"},
      {"--tolerance nan", "--tolerance 'nan' is not a finite number"},
      {"--tolerance 0", "--tolerance 0 is not greater than 0"},
      {"--tolerance 0x1",
       "--tolerance '0x1' is not a decimal number (hexadecimal is not accepted)"},
      {"--readings 0x3", "--readings '0x3' is not a decimal whole number"},
      {"--readings 11", "--readings 11 is outside [2, 10]"},
      {"--scan-id 4294967296", "--scan-id 4294967296 is outside [0, 4294967295]"},
      {"--frame-timeout-ms -5", "--frame-timeout-ms '-5' is not a whole number"},
      {"--max-scan-points 1e6", "--max-scan-points '1e6' is not a whole number in [1, 100000000]"},
      {"--fit-max-iterations ' 5'", "--fit-max-iterations ' 5' is not a decimal whole number"},
      {"--range vertex_height=50:inf", "--range vertex_height MAX 'inf' is not a finite number"},
      {"--range vertex_height=0x10:90", "--range vertex_height MIN '0x10' is not a decimal number"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.arguments);
    const HostRun run =
        ssm_host(dir, std::string(c.arguments) + " --audit " + dir.path + "/a.jsonl");
    EXPECT_EQ(run.exit_code, 2) << run.err;
    EXPECT_NE(run.err.find(c.message), std::string::npos) << run.err;
  }
}

TEST(SsmHostInput, AllowlistAndVendorExportFifosAreRefused) {
  TempDir dir;
  const std::string allowlist = make_fifo(dir, "allow.txt");
  std::vector<AllowEntry> entries;
  Error error;
  EXPECT_EQ(read_allowlist_file(allowlist.c_str(), &entries, &error), SSM_ERROR_IO);
  EXPECT_NE(error.message.find("allow.txt is a FIFO, not a regular file"), std::string::npos)
      << error.message;
  const std::string scan = make_fifo(dir, "scan.ply");
  PointCloud cloud;
  EXPECT_EQ(import_point_cloud(scan.c_str(), &cloud, &error), SSM_ERROR_IO);
  EXPECT_NE(error.message.find("scan.ply is a FIFO, not a regular file"), std::string::npos)
      << error.message;
  const HostRun run = ssm_host(dir, "--scan-import " + scan + " --scan-out " + dir.path +
                                        "/out.ply --audit " + dir.path + "/a.jsonl");
  EXPECT_NE(run.exit_code, 0);
  EXPECT_NE(run.exit_code, -1) << "blocked: " << run.err;
}

TEST(SsmHostInput, GarbageStlIsNotCalledAnObj) {
  std::mt19937 rng(20241213);
  std::vector<uint8_t> garbage(700);
  for (uint8_t& b : garbage) b = static_cast<uint8_t>(rng());
  PointCloud cloud;
  Error error;
  EXPECT_EQ(parse_point_cloud(garbage.data(), garbage.size(), &cloud, &error), SSM_ERROR_MALFORMED);
  EXPECT_NE(error.message.find("not a PLY, STL or OBJ point cloud"), std::string::npos)
      << error.message;
  EXPECT_NE(error.message.find("but has 700 bytes"), std::string::npos) << error.message;
  EXPECT_EQ(error.message.find("OBJ without vertices"), std::string::npos) << error.message;
  // Shorter than a binary STL header.
  EXPECT_EQ(parse_point_cloud(garbage.data(), 40, &cloud, &error), SSM_ERROR_MALFORMED);
  EXPECT_NE(error.message.find("shorter than a binary STL header"), std::string::npos)
      << error.message;
  // A text file without vertices is still an OBJ without vertices.
  const std::string text = "# nothing here\n";
  EXPECT_EQ(
      parse_point_cloud(reinterpret_cast<const uint8_t*>(text.data()), text.size(), &cloud, &error),
      SSM_ERROR_MALFORMED);
  EXPECT_NE(error.message.find("OBJ without vertices"), std::string::npos) << error.message;
}

TEST(SsmHostInput, VendorCoordinatesAreDecimal) {
  PointCloud cloud;
  Error error;
  const std::string hex = "v 0x1 0 0\nv 1 0 0\nv 0 1 0\n";
  EXPECT_EQ(
      parse_point_cloud(reinterpret_cast<const uint8_t*>(hex.data()), hex.size(), &cloud, &error),
      SSM_ERROR_MALFORMED);
  EXPECT_NE(error.message.find("line 1"), std::string::npos) << error.message;
  const std::string inf = "v inf 0 0\nv 1 0 0\nv 0 1 0\n";
  EXPECT_EQ(
      parse_point_cloud(reinterpret_cast<const uint8_t*>(inf.data()), inf.size(), &cloud, &error),
      SSM_ERROR_NON_FINITE);
  const std::string ok = "v 1e1 -0.5 0\nv 1 0 0\nv 0 1 0\n";
  ASSERT_EQ(
      parse_point_cloud(reinterpret_cast<const uint8_t*>(ok.data()), ok.size(), &cloud, &error),
      SSM_OK)
      << error.message;
  EXPECT_EQ(cloud.xyz[0], 10.0f);
}

}  // namespace
}  // namespace ssmhost
