// ssmkit fit's defaults and plausibility bound as a user meets them, on the generator's
// pathologies (`ssmkit population --count 10 --seed 7 --pathologies`): the ROI fit of an
// anterior plagiocephaly with no --noise converges plausibly; a trigonocephaly fitted whole is
// refused naming its distance, or with --mahalanobis constrain held to the bound and flagged;
// the report carries the verdict; bad option values are refused before anything is read.
#include <gtest/gtest.h>

#include <string>

#include "cli_test_support.h"

namespace ssm {
namespace {

using test::CliResult;
using test::exists;
using test::json_value;
using test::ssmkit;

bool contains(const std::string& text, const std::string& fragment) {
  return text.find(fragment) != std::string::npos;
}

const std::string& population_dir() {
  static const std::string dir = [] {
    const std::string d = test::cli_scratch("CliFitPlausibility");
    const CliResult run =
        ssmkit(d, "population --count 10 --seed 7 --pathologies --threads 2 --out '" + d + "/pop'");
    EXPECT_EQ(run.exit_code, 0) << run.err;
    return d;
  }();
  return dir;
}

TEST(CliFitPlausibility, DefaultRoiFitOfAnAnteriorPlagiocephalyIsPlausible) {
  const std::string dir = population_dir();
  const CliResult run = ssmkit(dir, "fit --target '" + dir +
                                        "/pop/anterior_plagiocephaly_00_of_0006.ply' --roi "
                                        "left_upper,right_upper --out '" +
                                        dir + "/a.stl' --report '" + dir + "/a.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string report = test::read_bytes(dir + "/a.json");
  EXPECT_TRUE(contains(report, "\"verdict\": \"plausible\"")) << report;
  EXPECT_LT(json_value(report, "mahalanobis"), 5.0) << report;
  EXPECT_NEAR(json_value(report, "max_mahalanobis"), 6.15, 0.01) << report;
  EXPECT_NEAR(json_value(report, "noise_sd_mm"), 7.2, 0.05) << report;
  EXPECT_TRUE(contains(run.out, "plausible")) << run.out;
}

TEST(CliFitPlausibility, AnImplausibleShapeIsRefusedOrConstrained) {
  const std::string dir = population_dir();
  const std::string target = "fit --target '" + dir + "/pop/trigonocephaly_01_of_0003.ply'";
  CliResult run = ssmkit(dir, target + " --out '" + dir + "/t.stl' --report '" + dir + "/t.json'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_TRUE(contains(run.err, "verdict implausible")) << run.err;
  EXPECT_TRUE(contains(run.err, "beyond max_mahalanobis 6.15")) << run.err;
  EXPECT_FALSE(exists(dir + "/t.stl"));
  EXPECT_FALSE(exists(dir + "/t.json"));

  run = ssmkit(dir, target + " --mahalanobis constrain --out '" + dir + "/t.stl' --report '" + dir +
                        "/t.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(contains(run.out, "WARNING")) << run.out;
  const std::string report = test::read_bytes(dir + "/t.json");
  EXPECT_TRUE(contains(report, "\"verdict\": \"constrained\"")) << report;
  EXPECT_LE(json_value(report, "mahalanobis"), json_value(report, "max_mahalanobis")) << report;
  EXPECT_GT(json_value(report, "constrain_steps"), 0) << report;

  // A looser bound of the user's lets it through as plausible.
  run = ssmkit(dir, target + " --max-mahalanobis 20 --out '" + dir + "/t2.stl' --report '" + dir +
                        "/t2.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(contains(test::read_bytes(dir + "/t2.json"), "\"verdict\": \"plausible\""));
}

TEST(CliFitPlausibility, BadValuesAreRefusedByName) {
  const std::string dir = population_dir();
  const std::string target =
      "fit --target '" + dir + "/pop/healthy_0000.ply' --out '" + dir + "/never.stl'";
  for (const char* bad : {"--mahalanobis clamp", "--max-mahalanobis 0", "--max-mahalanobis -1",
                          "--max-mahalanobis nan", "--noise 0"}) {
    SCOPED_TRACE(bad);
    const CliResult run = ssmkit(dir, target + " " + bad);
    EXPECT_EQ(run.exit_code, 2);
    const std::string flag = std::string(bad).substr(0, std::string(bad).find(' '));
    EXPECT_TRUE(contains(run.err, flag)) << run.err;
    EXPECT_FALSE(exists(dir + "/never.stl"));
  }
}

}  // namespace
}  // namespace ssm
