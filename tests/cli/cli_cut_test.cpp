// ssmkit cut on a generated skull with its own landmarks file: it keeps the whole cap (the
// generator cut it there), writes a valid mesh, and refuses a landmarks file without the
// occiput or landmarks that miss the mesh, by name. (The geometry: CranialCut.*.)
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "cli_test_support.h"

namespace ssm::test {
namespace {

TEST(CliCut, CutsAGeneratedSkullAtItsOwnLandmarksAndRefusesBadLandmarks) {
  const std::string dir = cli_scratch("CliCut");
  ASSERT_EQ(ssmkit(dir,
                   "population --count 1 --seed 5 --min-frequency 20 --max-frequency 20 "
                   "--out '" +
                       dir + "/pop'")
                .exit_code,
            0);
  const std::string mesh = dir + "/pop/healthy_0000.ply";
  const std::string landmarks = dir + "/pop/healthy_0000.landmarks.json";
  const CliResult run = ssmkit(
      dir, "cut --mesh '" + mesh + "' --landmarks '" + landmarks + "' --out '" + dir + "/cap.ply'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("100.0 % of the area"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find(" 0 removed below it"), std::string::npos) << run.out;
  const CliResult info = ssmkit(dir, "info '" + dir + "/cap.ply'");
  EXPECT_EQ(info.exit_code, 0) << info.err;
  EXPECT_NE(info.out.find("boundary loops        1"), std::string::npos) << info.out;

  // Without the occiput.
  const std::string partial = dir + "/partial.json";
  std::FILE* f = std::fopen(partial.c_str(), "w");
  std::fputs(
      "{\"format\": \"ssmkit-landmarks\", \"format_version\": 1, \"units\": \"mm\", "
      "\"landmarks\": [{\"name\": \"nasion\", \"position\": [0, 60, 0]}, "
      "{\"name\": \"porion_left\", \"position\": [50, 0, 0]}, "
      "{\"name\": \"porion_right\", \"position\": [-50, 0, 0]}]}",
      f);
  std::fclose(f);
  const CliResult no_occiput = ssmkit(
      dir, "cut --mesh '" + mesh + "' --landmarks '" + partial + "' --out '" + dir + "/x.ply'");
  EXPECT_EQ(no_occiput.exit_code, 1);
  EXPECT_NE(no_occiput.err.find("no landmark 'occiput'"), std::string::npos) << no_occiput.err;
  EXPECT_EQ(ssmkit(dir, "cut --mesh '" + mesh + "' --out '" + dir + "/x.ply'").exit_code, 2);
  EXPECT_EQ(
      ssmkit(dir, "cut --mesh '" + mesh + "' --landmarks '" + landmarks + "' --out '" + mesh + "'")
          .exit_code,
      2);  // the output would overwrite the input
}

}  // namespace
}  // namespace ssm::test
