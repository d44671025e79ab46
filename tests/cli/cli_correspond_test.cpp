// ssmkit correspond, build-default-model and evaluate-model as a user runs them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "cli_test_support.h"
#include "core/crc32c.h"
#include "support/sanitized.h"

namespace ssm::test {
namespace {

const std::string kComplex =
    std::string(SSM_SOURCE_DIR) + "/data/complexes/infant-neurocranium.json";
const std::string kDefaultModel =
    std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";

TEST(CliCorrespond, BatchOfGeneratedSkullsWithTruthThenBuild) {
  const std::string dir = cli_scratch("CliCorrespond");
  ASSERT_EQ(
      ssmkit(dir, "population --count 4 --seed 3 --min-frequency 14 --max-frequency 18 --out '" +
                      dir + "/pop'")
          .exit_code,
      0);
  const std::string list = dir + "/targets.txt";
  std::FILE* f = std::fopen(list.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs("# targets\npop/healthy_0001.ply\npop/healthy_0002.ply\npop/healthy_0003.ply\n", f);
  std::fclose(f);
  const CliResult run =
      ssmkit(dir, "correspond --complex '" + kComplex + "' --reference '" + dir +
                      "/pop/healthy_0000.ply' --targets '" + list + "' --out-dir '" + dir +
                      "/corr' --truth --report '" + dir + "/r.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string report = read_bytes(dir + "/r.json");
  EXPECT_LT(json_value(report, "mean_error_mm"), 5.0) << report;
  EXPECT_GT(json_value(report, "mean_error_mm"), 0.0) << report;
  EXPECT_TRUE(exists(dir + "/corr/reference.ply"));
  EXPECT_TRUE(exists(dir + "/corr/healthy_0003.ply"));
  // The outputs are in correspondence: `ssmkit build` takes them as they are.
  const CliResult build = ssmkit(dir, "build --shapes '" + dir + "/corr/shapes.txt' --out '" + dir +
                                          "/m.ssm' --date 2026-01-01");
  EXPECT_EQ(build.exit_code, 0) << build.err;
}

TEST(CliCorrespond, SingleTargetAndBadInput) {
  const std::string dir = cli_scratch("CliCorrespond");
  ASSERT_EQ(
      ssmkit(dir, "population --count 2 --seed 4 --min-frequency 12 --max-frequency 14 --out '" +
                      dir + "/pop'")
          .exit_code,
      0);
  const std::string ref = dir + "/pop/healthy_0000.ply", target = dir + "/pop/healthy_0001.ply";
  const CliResult ok = ssmkit(dir, "correspond --complex '" + kComplex + "' --reference '" + ref +
                                       "' --target '" + target + "' --out '" + dir + "/t.ply'");
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_TRUE(exists(dir + "/t.ply"));
  // Missing landmarks file: named, nothing written.
  const CliResult missing = ssmkit(
      dir, "correspond --complex '" + kComplex + "' --reference '" + ref + "' --target '" + target +
               "' --target-landmarks '" + dir + "/none.json' --out '" + dir + "/u.ply'");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("none.json"), std::string::npos) << missing.err;
  EXPECT_FALSE(exists(dir + "/u.ply"));
  // A complex naming a landmark the files do not have.
  const std::string bad = dir + "/bad.json";
  std::string text = read_bytes(kComplex);
  // Every mention renamed, so the complex is valid but names a landmark no file has.
  ASSERT_NE(text.find("\"coronal_apex\""), std::string::npos);
  for (size_t at = text.find("\"coronal_apex\""); at != std::string::npos;
       at = text.find("\"coronal_apex\"", at)) {
    text.replace(at, 14, "\"no_such_mark\"");
  }
  std::FILE* f = std::fopen(bad.c_str(), "w");
  std::fputs(text.c_str(), f);
  std::fclose(f);
  const CliResult unknown =
      ssmkit(dir, "correspond --complex '" + bad + "' --reference '" + ref + "' --target '" +
                      target + "' --out '" + dir + "/v.ply'");
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_NE(unknown.err.find("no_such_mark"), std::string::npos) << unknown.err;
  EXPECT_FALSE(exists(dir + "/v.ply"));
  // Usage errors.
  EXPECT_EQ(ssmkit(dir, "correspond --complex '" + kComplex + "'").exit_code, 2);
}

TEST(CliDefaultModel, RebuildsTheShippedModelBitForBit) {
  if (kSanitized) GTEST_SKIP() << "a full population build; the normal run checks it";
  const std::string dir = cli_scratch("CliDefaultModel");
  const CliResult run =
      ssmkit(dir, "build-default-model --out '" + dir + "/model.ssm' --threads 2");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string rebuilt = read_bytes(dir + "/model.ssm");
  const std::string shipped = read_bytes(kDefaultModel);
  ASSERT_FALSE(shipped.empty());
  EXPECT_EQ(rebuilt.size(), shipped.size());
  EXPECT_EQ(crc32c(rebuilt.data(), rebuilt.size()), crc32c(shipped.data(), shipped.size()))
      << "data/models/infant-neurocranium.ssm is not what `ssmkit build-default-model` builds";
}

TEST(CliDefaultModel, TemplateRunsOnTheDefaultModel) {
  const std::string dir = cli_scratch("CliDefaultModel");
  // No --model: the shipped default.
  const CliResult run = ssmkit(dir, "template --width 95 --length 114 --height 111 --out '" + dir +
                                        "/t.stl' --report '" + dir + "/t.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string report = read_bytes(dir + "/t.json");
  EXPECT_NE(report.find("infant-neurocranium"), std::string::npos) << report;
  EXPECT_TRUE(exists(dir + "/t.stl"));
}

// The number after `"key": ` in `text` from `from` on; NaN for null or a missing key.
double json_value(const std::string& text, size_t from, const std::string& key) {
  const size_t at = text.find("\"" + key + "\": ", from);
  if (at == std::string::npos) return std::nan("");
  const char* start = text.c_str() + at + key.size() + 4;
  char* end = nullptr;
  const double value = std::strtod(start, &end);
  return end == start ? std::nan("") : value;
}

// Whether the template from measurements or the ROI scan fit is closer to the healthy skull than
// the input, by the report's means. `prefix` "" = whole skull, "deformed_" = the regions the
// pathology deforms. The template is compared with the input over the variants it was not
// refused for.
bool some_path_is_closer(const std::string& report, size_t at, const std::string& prefix,
                         std::string* why) {
  const double input = json_value(report, at, prefix + "asd_input_mm");
  const double input_where_template =
      json_value(report, at, prefix + "asd_input_where_template_mm");
  const double from_measurements = json_value(report, at, prefix + "asd_template_mm");
  const double scan_fit = json_value(report, at, prefix + "asd_scan_fit_mm");
  *why = prefix + "template " + std::to_string(from_measurements) + " vs input " +
         std::to_string(input_where_template) + ", scan fit " + std::to_string(scan_fit) +
         " vs input " + std::to_string(input) + " mm";
  return from_measurements < input_where_template || scan_fit < input;
}

// The cranial template's acceptance criteria on the default model, as evaluate-model reports it (6
// variants each, means). In the regions each pathology deforms - the part the surgeon reshapes, and
// where the thesis measures its reconstructions (Table 6.1, "within a region of interest") - the
// template from the measurements or the ROI scan fit is closer to the healthy counterpart than the
// pathological input for every pathology. Over the whole skull too for all but trigonocephaly,
// whose input differs from the healthy skull by about what a template misses on a healthy one
// (docs/cranial-template.md). Held-out templates reproduce their measurements and beat the mean.
TEST(CliEvaluateModel, EveryPathologyTemplateIsCloserToHealthyThanTheInput) {
  if (kSanitized) GTEST_SKIP() << "30 scan fits; the normal run checks it";
  const std::string dir = cli_scratch("CliEvaluateModel");
  const CliResult run = ssmkit(
      dir, "evaluate-model --held-out 3 --per-pathology 6 --report '" + dir + "/evaluation.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string report = read_bytes(dir + "/evaluation.json");
  EXPECT_LT(json_value(report, 0, "asd_template_mean_mm"),
            json_value(report, 0, "asd_mean_shape_mean_mm"))
      << report;
  EXPECT_LT(json_value(report, 0, "max_residual_mm"), 0.5) << report;
  for (const char* pathology : {"scaphocephaly", "trigonocephaly", "brachycephaly",
                                "anterior_plagiocephaly", "posterior_plagiocephaly"}) {
    const size_t at = report.find("\"pathology\": \"" + std::string(pathology) + "\"");
    ASSERT_NE(at, std::string::npos) << pathology << " missing:\n" << report;
    std::string why;
    EXPECT_TRUE(some_path_is_closer(report, at, "deformed_", &why)) << pathology << ": " << why;
    if (std::string(pathology) != "trigonocephaly") {
      EXPECT_TRUE(some_path_is_closer(report, at, "", &why)) << pathology << ": " << why;
    }
  }
}

}  // namespace
}  // namespace ssm::test
