// ssm-host --scan-import with degenerate scans (one point, thousands of copies of one point,
// points on a line or a plane): the kernel refuses them before fitting, the session logs the
// refusal with the kernel's reason, exits 1 and writes no template and no report.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>

#include "text_support.h"

namespace ssmhost {
namespace {

using testing::read_all;

struct TempDir {
  std::string path;
  TempDir() {
    char tmpl[] = "/tmp/ssm-host-refusal-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() { (void)std::system(("rm -rf " + path).c_str()); }
};

TEST(SsmHostScanRefusal, DegenerateScansAreLoggedAsRefusedAndWriteNoTemplate) {
  TempDir dir;
  std::string one = "v 10 20 30\n", copies, line, plane;
  for (int i = 0; i < 3000; ++i) copies += "v 1.5 -2 7\n";
  for (int i = 0; i < 400; ++i) {
    const double t = i * 0.4 - 80;
    line += "v " + std::to_string(t) + " " + std::to_string(0.5 * t) + " 3\n";
    const double a = i * 2.39996, r = 70 * std::sqrt(i / 400.0);
    plane +=
        "v " + std::to_string(r * std::cos(a)) + " " + std::to_string(r * std::sin(a)) + " 12\n";
  }
  const struct {
    const char* name;
    const std::string* cloud;
    const char* logged;
  } cases[] = {
      {"one", &one,
       "\"status\":\"SSM_ERROR_INVALID_ARGUMENT\",\"decision\":\"refused\",\"detail\":\"ssm_fit_"
       "surface: surface fit: the target has 1 point, 1 distinct"},
      {"copies", &copies,
       "\"status\":\"SSM_ERROR_INVALID_ARGUMENT\",\"decision\":\"refused\",\"detail\":\"ssm_fit_"
       "surface: surface fit: the target has 3000 points, 1 distinct"},
      {"line", &line,
       "\"status\":\"SSM_ERROR_INVALID_ARGUMENT\",\"decision\":\"refused\",\"detail\":\"ssm_fit_"
       "surface: surface fit: the target's 400 points lie on a line"},
      {"plane", &plane,
       "\"status\":\"SSM_ERROR_IMPLAUSIBLE\",\"decision\":\"refused\",\"detail\":\"ssm_fit_surface:"
       " surface fit: the target's 400 points lie in a plane"},
  };
  for (const auto& c : cases) {
    const std::string input = dir.path + "/" + c.name + ".obj";
    {
      std::ofstream s(input);
      s << *c.cloud;
    }
    const std::string stl = dir.path + "/" + c.name + ".stl",
                      report = dir.path + "/" + c.name + ".json";
    const std::string audit = dir.path + "/" + c.name + ".jsonl";
    const std::string command = std::string(SSM_HOST_BIN) + " --scan-import " + input +
                                " --scan-out " + dir.path + "/" + c.name + ".ply --template-out " +
                                stl + " --out " + report + " --audit " + audit +
                                " 2>/dev/null >/dev/null";
    const int status = std::system(command.c_str());
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << c.name << ": " << status;
    struct stat st;
    EXPECT_NE(stat(stl.c_str(), &st), 0) << c.name;
    EXPECT_NE(stat(report.c_str(), &st), 0) << c.name;
    const std::string log = read_all(audit);
    EXPECT_NE(log.find(c.logged), std::string::npos) << c.name << ": " << log;
    EXPECT_EQ(log.find("\"decision\":\"fitted"), std::string::npos) << c.name << ": " << log;
  }
}

}  // namespace
}  // namespace ssmhost
