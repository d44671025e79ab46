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
  return std::system(
             (python_env() + SSM_HOST_TESTS_DIR + "/make_head_model.py " + path + " >/dev/null")
                 .c_str()) == 0;
}
inline int check_template_stl(const std::string& model, const std::string& stl, double w, double n,
                              double v) {
  char args[128];
  std::snprintf(args, sizeof args, " %.17g %.17g %.17g", w, n, v);
  return std::system(
      (python_env() + SSM_HOST_TESTS_DIR + "/check_template_stl.py " + model + " " + stl + args)
          .c_str());
}

// tests/check_template_set_stl.py: a measurement-set template STL against
// ssm_template_from_measurement_set called from Python with `readings` ("NAME=MM:SD ...") in
// `frame` ("head" or "model"), float32 bit for bit.
inline int check_template_set_stl(const std::string& model, const std::string& stl,
                                  const std::string& frame, const std::string& readings) {
  return std::system((python_env() + SSM_HOST_TESTS_DIR + "/check_template_set_stl.py " + model +
                      " " + stl + " " + frame + " " + readings)
                         .c_str());
}

// `ssmkit template` (the CLI over ssm_core) for the same model and values; true when its STL and
// `stl` are the same bytes. An empty `model`: ssmkit is run without --model (its default).
inline bool same_as_ssmkit_template(const std::string& model, const std::string& stl, double w,
                                    double n, double v) {
  char args[160];
  // ssm-host writes the kernel's template in the model frame: ssmkit's in the same frame.
  std::snprintf(args, sizeof args,
                " template --frame model --width %.17g --length %.17g --height %.17g", w, n, v);
  const std::string reference = stl + ".ssmkit.stl";
  const std::string model_arg = model.empty() ? "" : " --model " + model;
  if (std::system(
          (std::string(SSM_HOST_SSMKIT) + args + model_arg + " --out " + reference + " >/dev/null")
              .c_str()) != 0) {
    return false;
  }
  return std::system(("cmp -s " + reference + " " + stl).c_str()) == 0;
}

// A synthetic scan of a known instance of `model` (tests/make_scan_cloud.py): `points` points
// with Gaussian noise of `noise_mm`, a vertex-only binary PLY at `ply`, the instance at ply.truth.
inline bool make_scan_cloud(const std::string& model, const std::string& ply, int points, int seed,
                            double noise_mm) {
  char args[96];
  std::snprintf(args, sizeof args, " %d %d %.17g", points, seed, noise_mm);
  return std::system(
             (python_env() + SSM_HOST_TESTS_DIR + "/make_scan_cloud.py " + model + " " + ply + args)
                 .c_str()) == 0;
}

// tests/check_scan_fit.py: the fitted STL against ssm_fit_surface called from Python on the same
// cloud (`extra`: --roi, --truth FILE --max-mean-error MM, ...). Its one-line summary goes to
// stdout.
inline int check_scan_fit(const std::string& model, const std::string& cloud,
                          const std::string& stl, const std::string& extra = "") {
  return std::system((python_env() + SSM_HOST_TESTS_DIR + "/check_scan_fit.py " + model + " " +
                      cloud + " " + stl + " " + extra)
                         .c_str());
}
