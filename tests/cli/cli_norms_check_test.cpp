// ssmkit norms-check: a row per registry measurement and the cephalic index, the missing norms
// said as missing, and bad arguments refused. (The numbers: MeasurementNorms.* and
// docs/measurement-norms.md.)
#include <gtest/gtest.h>

#include <string>

#include "cli_test_support.h"

namespace ssm::test {
namespace {

TEST(CliNormsCheck, PrintsARowPerMeasurementAndRefusesBadArguments) {
  const std::string dir = cli_scratch("CliNormsCheck");
  const CliResult run = ssmkit(dir, "norms-check --heads 2 --samples 20");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  size_t rows = 0;
  for (size_t at = run.out.find("\n| "); at != std::string::npos;
       at = run.out.find("\n| ", at + 1)) {
    ++rows;
  }
  EXPECT_EQ(rows, 9u) << run.out;  // the header, 6 measurements, the index twice
  EXPECT_NE(run.out.find("| porion_width |"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("no published infant norm here"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("| head_circumference |"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("WHO 2006"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("cephalic_index (model shapes)"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("2 generated healthy heads"), std::string::npos) << run.out;

  EXPECT_EQ(ssmkit(dir, "norms-check --samples 0").exit_code, 2);
  EXPECT_EQ(ssmkit(dir, "norms-check --soft-tissue 30").exit_code, 2);
  EXPECT_EQ(ssmkit(dir, "norms-check --bogus 1").exit_code, 2);
  const CliResult no_model = ssmkit(dir, "norms-check --model '" + dir + "/none.ssm'");
  EXPECT_EQ(no_model.exit_code, 1);
  EXPECT_NE(no_model.err.find("none.ssm"), std::string::npos) << no_model.err;
}

}  // namespace
}  // namespace ssm::test
