// ssmkit xray pathology-study: the cranial case on generated pathological skulls writes its
// table, report and pictures (one skull per synostosis, small images); bad options refused by
// name.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "cli_test_support.h"
#include "core/file_io.h"

namespace ssm::test {
namespace {

TEST(CliXrayPathology, StudyWritesTheTableAndEveryCase) {
  const std::string dir = cli_scratch("CliXrayPathology");
  const std::string model = std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";
  const CliResult run = ssmkit(
      dir, "xray pathology-study --model '" + model +
               "' --per-pathology 1 --pixels 32 --levels 2 --modes 3 --spacing 3 "
               "--table '" +
               dir + "/t.md' --report '" + dir + "/r.json' --pictures '" + dir + "/pictures'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::string table, report;
  Diagnostics diag;
  ASSERT_EQ(read_whole_file((dir + "/t.md").c_str(), &table, diag), Status::kOk);
  ASSERT_EQ(read_whole_file((dir + "/r.json").c_str(), &report, diag), Status::kOk);
  for (const char* row : {"| mean shape at T |", "| fitted (AP + lateral) |", "Healthy template"}) {
    EXPECT_NE(table.find(row), std::string::npos) << table;
  }
  for (const char* name : {"scaphocephaly", "trigonocephaly", "brachycephaly",
                           "anterior_plagiocephaly", "posterior_plagiocephaly"}) {
    EXPECT_NE(report.find("\"pathology\": \"" + std::string(name) + "\""), std::string::npos)
        << name;
  }
  EXPECT_NE(report.find("\"template_from_estimate_asd_mm\""), std::string::npos);
  EXPECT_NE(report.find("\"outputs\""), std::string::npos);
  // One picture per skull: RGB, the AP and lateral views side by side (2 x 32 by 32 pixels;
  // the PNG header's width and height, big-endian, at bytes 16 and 20).
  for (const char* name : {"scaphocephaly", "trigonocephaly", "brachycephaly",
                           "anterior_plagiocephaly", "posterior_plagiocephaly"}) {
    const std::string path = dir + "/pictures/xray-pathology-" + std::string(name) + "-0.png";
    std::string png;
    ASSERT_EQ(read_whole_file(path.c_str(), &png, diag), Status::kOk) << path;
    ASSERT_GT(png.size(), 26u);
    const auto word = [&](size_t at) {
      uint32_t v = 0;
      for (size_t k = 0; k < 4; ++k) v = (v << 8) | static_cast<unsigned char>(png[at + k]);
      return v;
    };
    EXPECT_EQ(word(16), 64u) << path;
    EXPECT_EQ(word(20), 32u) << path;
    EXPECT_EQ(static_cast<unsigned char>(png[25]), 2u) << path << ": colour type RGB";
  }
  EXPECT_NE(run.out.find("pictures       5 in"), std::string::npos) << run.out;
  const CliResult small = ssmkit(dir, "xray pathology-study --model '" + model + "' --pixels 8");
  EXPECT_EQ(small.exit_code, 2);
  EXPECT_NE(small.err.find("--pixels"), std::string::npos) << small.err;
  const CliResult missing = ssmkit(dir, "xray pathology-study --model '" + dir + "/none.ssm'");
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.err.find("none.ssm"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace ssm::test
