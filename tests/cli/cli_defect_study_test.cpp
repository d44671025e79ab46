// ssmkit defect-study on the real Scalismo faces (tests/data/scalismo-faces): the thesis's
// Sec. 6.3 protocol, leave one out over the 11 faces, chin, nose and one cheek removed in turn.
// The model of the other ten, fitted to the rest of the face, must reconstruct the defect region
// closer to the true face than the others' mean shape placed by pose alone - on average over the
// faces, per region - and the Table 6.1 statistics are in the report for every face.
#include <gtest/gtest.h>

#include <string>

#include "cli_test_support.h"
#include "support/sanitized.h"

namespace ssm {
namespace {

using test::CliResult;
using test::json_value;
using test::ssmkit;

TEST(CliDefectStudy, ReconstructionBeatsTheMeanShapeInEveryRegion) {
  const std::string dir = test::cli_scratch("CliDefectStudy");
  // Under the sanitizers only the first three faces are left out (each still against the model
  // of the other ten).
  const int left_out = test::kSanitized ? 3 : 11;
  const CliResult run =
      ssmkit(dir, "defect-study --left-out " + std::to_string(left_out) + " --dir '" +
                      SSM_SOURCE_DIR + "/tests/data/scalismo-faces' --report '" + dir +
                      "/r.json' --table '" + dir + "/t.md'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string report = test::read_bytes(dir + "/r.json");
  EXPECT_EQ(json_value(report, "shapes"), 11) << report;
  for (const char* region : {"chin", "nose", "cheek"}) {
    SCOPED_TRACE(region);
    size_t at = report.find(std::string("\"") + region + "\": [");
    ASSERT_NE(at, std::string::npos) << report;
    double fit = 0, base = 0;
    int faces = 0;
    for (;;) {
      const size_t entry = report.find("\"left_out\"", at);
      const size_t next_region = report.find("]", at);
      if (entry == std::string::npos || entry > next_region) break;
      const size_t fit_at = report.find("\"fit\"", entry);
      const size_t base_at = report.find("\"mean_shape\"", entry);
      fit += json_value(report, "mean_mm", fit_at);
      base += json_value(report, "mean_mm", base_at);
      for (const char* key : {"median_mm", "max_mm", "fraction_above_2mm", "fraction_above_3mm",
                              "fraction_above_4mm"}) {
        EXPECT_GE(json_value(report, key, fit_at), 0) << key;
      }
      ++faces;
      at = base_at + 1;
    }
    EXPECT_EQ(faces, left_out);
    EXPECT_LT(fit / faces, base / faces)
        << "reconstruction " << fit / faces << " mm, mean shape " << base / faces << " mm";
  }
  const std::string table = test::read_bytes(dir + "/t.md");
  for (const char* heading : {"### chin", "### nose", "### cheek"}) {
    EXPECT_NE(table.find(heading), std::string::npos) << table;
  }
}

}  // namespace
}  // namespace ssm
