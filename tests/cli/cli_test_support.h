// Running build/bin/ssmkit from the CLI tests as a user would: exit status, stdout, stderr.
#pragma once

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdlib>
#include <string>

#include "mesh/mesh_test_support.h"

namespace ssm::test {

struct CliResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

// Runs `ssmkit ARGUMENTS` with stdout and stderr captured in files of `dir`.
inline CliResult ssmkit(const std::string& dir, const std::string& arguments) {
  const std::string command = std::string(SSM_BINARY_DIR) + "/bin/ssmkit " + arguments + " > '" +
                              dir + "/out' 2> '" + dir + "/err'";
  const int status = std::system(command.c_str());
  CliResult run;
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.out = read_bytes(dir + "/out");
  run.err = read_bytes(dir + "/err");
  return run;
}

// The same with a deadline: a run still going after `seconds` is killed (exit_code -1, since
// `timeout -s KILL` ends with status 137), so a command that blocks fails its test instead of
// hanging the suite.
inline CliResult ssmkit_with_deadline(const std::string& dir, const std::string& arguments,
                                      int seconds = 20) {
  const std::string command = "timeout -s KILL " + std::to_string(seconds) + " " +
                              std::string(SSM_BINARY_DIR) + "/bin/ssmkit " + arguments + " > '" +
                              dir + "/out' 2> '" + dir + "/err'";
  const int status = std::system(command.c_str());
  CliResult result;
  result.exit_code = WIFEXITED(status) && WEXITSTATUS(status) != 137 ? WEXITSTATUS(status) : -1;
  result.out = read_bytes(dir + "/out");
  result.err = read_bytes(dir + "/err");
  return result;
}

// An empty folder for the running test: SUITE.TestName (ctest runs tests in parallel).
inline std::string cli_scratch(const std::string& suite) {
  return scratch_dir(suite + "." + ::testing::UnitTest::GetInstance()->current_test_info()->name());
}

// The number after "KEY": in a JSON text, searching from `from` (a failure if absent).
inline double json_value(const std::string& json, const std::string& key, size_t from = 0) {
  const size_t at = json.find("\"" + key + "\": ", from);
  EXPECT_NE(at, std::string::npos) << key << " in " << json;
  return at == std::string::npos ? 0 : std::atof(json.c_str() + at + key.size() + 4);
}

inline bool exists(const std::string& path) {
  struct stat info;
  return stat(path.c_str(), &info) == 0;
}

}  // namespace ssm::test
