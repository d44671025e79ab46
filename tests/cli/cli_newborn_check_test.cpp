// ssmkit newborn-check: one table row per age and sex on the shipped model, and bad inputs
// refused by name. (The numbers themselves: NewbornVault.* and docs/newborn-vault.md.)
#include <gtest/gtest.h>

#include <string>

#include "cli_test_support.h"

namespace ssm::test {
namespace {

TEST(CliNewbornCheck, PrintsARowPerAgeAndSexAndRefusesBadInputs) {
  const std::string dir = cli_scratch("CliNewbornCheck");
  const std::string data = std::string(SSM_SOURCE_DIR) + "/tests/data/";
  const std::string args = "newborn-check --vault '" + data + "infant-newborn-vault' --growth '" +
                           data + "infant-normative-growth'";
  const CliResult run = ssmkit(dir, args);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  size_t rows = 0;
  for (size_t at = run.out.find("\n| "); at != std::string::npos;
       at = run.out.find("\n| ", at + 1)) {
    ++rows;
  }
  EXPECT_EQ(rows, 11u) << run.out;  // the header and 5 ages x 2 sexes
  EXPECT_NE(run.out.find("| 20 | M |"), std::string::npos) << run.out;

  const CliResult no_vault = ssmkit(dir, "newborn-check --vault '" + dir + "/none' --growth '" +
                                             data + "infant-normative-growth'");
  EXPECT_EQ(no_vault.exit_code, 1);
  EXPECT_NE(no_vault.err.find("InitialShapeImage.mha"), std::string::npos) << no_vault.err;
  const CliResult no_growth = ssmkit(
      dir, "newborn-check --vault '" + data + "infant-newborn-vault' --growth '" + dir + "'");
  EXPECT_EQ(no_growth.exit_code, 1);
  EXPECT_NE(no_growth.err.find("ICV.csv"), std::string::npos) << no_growth.err;
  EXPECT_EQ(ssmkit(dir, "newborn-check --vault x").exit_code, 2);
  EXPECT_EQ(ssmkit(dir, "newborn-check --bogus 1").exit_code, 2);
}

}  // namespace
}  // namespace ssm::test
