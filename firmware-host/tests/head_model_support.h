// Test helpers shared by the session tests.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

// The synthetic head model (tests/make_head_model.py, written with the independent .ssm writer
// of tests/abi) and the checker that compares a template STL with the kernel called from Python.
inline std::string python_env() {
  return std::string("SSM_LIBRARY=") + SSM_HOST_LIBSSM + " " + SSM_HOST_PYTHON + " ";
}
inline bool make_head_model(const std::string& path) {
  return std::system((python_env() + SSM_HOST_TESTS_DIR + "/make_head_model.py " + path + " >/dev/null").c_str()) == 0;
}
inline int check_template_stl(const std::string& model, const std::string& stl, double w, double n, double v) {
  char args[128];
  std::snprintf(args, sizeof args, " %.17g %.17g %.17g", w, n, v);
  return std::system((python_env() + SSM_HOST_TESTS_DIR + "/check_template_stl.py " + model + " " + stl + args).c_str());
}

// `ssmkit template` (the CLI over ssm_core) for the same model and values; true when its STL and
// `stl` are the same bytes.
inline bool same_as_ssmkit_template(const std::string& model, const std::string& stl, double w, double n, double v) {
  char args[160];
  std::snprintf(args, sizeof args, " template --width %.17g --length %.17g --height %.17g", w, n, v);
  const std::string reference = stl + ".ssmkit.stl";
  if (std::system((std::string(SSM_HOST_SSMKIT) + args + " --model " + model + " --out " + reference + " >/dev/null").c_str()) != 0) {
    return false;
  }
  return std::system(("cmp -s " + reference + " " + stl).c_str()) == 0;
}
