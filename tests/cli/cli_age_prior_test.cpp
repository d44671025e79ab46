// The age/sex-conditioned template as a user runs it on the shipped default model: the same
// caliper values at 3 and 20 months give different templates and the report says why (the norms
// used, their values at that age and sex); a reading implausible for the age is refused by name;
// `ssmkit template-study` (held-out generated skulls): templates from readings beat the
// age/sex-mean template, and the study repeats to the bit (the library's run against the
// command's report). Relations only: the default model may be rebuilt.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include "cli/cli_test_support.h"
#include "core/diagnostics.h"
#include "cranio/age_norms.h"
#include "cranio_model/evaluation.h"
#include "model/model_file.h"
#include "support/sanitized.h"

namespace ssm {
namespace {

using test::json_value;

// The text of the JSON object that starts at "KEY": {.
std::string object_after(const std::string& json, const std::string& key) {
  const size_t at = json.find("\"" + key + "\": {");
  EXPECT_NE(at, std::string::npos) << key << " in " << json;
  if (at == std::string::npos) return "";
  int depth = 0;
  for (size_t i = json.find('{', at); i < json.size(); ++i) {
    depth += json[i] == '{' ? 1 : json[i] == '}' ? -1 : 0;
    if (depth == 0) return json.substr(at, i + 1 - at);
  }
  return "";
}

TEST(CliAgePrior, SameCalipersAtThreeAndTwentyMonthsGiveDifferentTemplatesAndSayWhy) {
  const std::string dir = test::cli_scratch("CliAgePrior");
  const std::string calipers = "template --width 95 --length 114 --height 111 ";
  struct Run {
    const char* age = "";
    std::string report = "", stl = "", out = "";
  };
  std::vector<Run> runs(3);
  runs[0].age = "--age-months 3 --sex F";
  runs[1].age = "--age-months 20 --sex M";
  for (size_t k = 0; k < runs.size(); ++k) {
    const std::string base = dir + "/t" + std::to_string(k);
    const test::CliResult run = test::ssmkit(
        dir, calipers + runs[k].age + " --out '" + base + ".stl' --report '" + base + ".json'");
    ASSERT_EQ(run.exit_code, 0) << run.err;
    runs[k].report = test::read_bytes(base + ".json");
    runs[k].stl = test::read_bytes(base + ".stl");
    runs[k].out = run.out;
  }
  const Run& girl = runs[0];
  const Run& boy = runs[1];
  const Run& plain = runs[2];
  EXPECT_NE(girl.stl, boy.stl) << "the same calipers at 3 and 20 months";
  // Why: the report names the norms and their values at that age and sex.
  for (const auto& [run, age, sex, hc] : {std::tuple{&girl, 3, cranio::WhoSex::kFemale, 395.3},
                                          std::tuple{&boy, 20, cranio::WhoSex::kMale, 476.9}}) {
    const std::string prior = object_after(run->report, "age_sex_prior");
    EXPECT_NE(prior.find("\"applied\": true"), std::string::npos) << prior;
    EXPECT_NE(prior.find("WHO 2006"), std::string::npos) << prior;
    EXPECT_NE(prior.find("Liu et al. 2023"), std::string::npos) << prior;
    cranio::AgeNorms norms;
    ASSERT_TRUE(cranio::age_norms(age, sex, &norms));
    EXPECT_EQ(json_value(prior, "skin_mm"), norms.head_circumference_mm);
    EXPECT_NEAR(norms.head_circumference_mm, hc, 1e-9);
    EXPECT_EQ(json_value(prior, "sd_mm"), norms.head_circumference_sd_mm);
    EXPECT_EQ(json_value(prior, "mean"), norms.cephalic_index);
    EXPECT_EQ(json_value(prior, "sd"), 6.3);
    EXPECT_NE(run->out.find("age/sex prior  " + std::to_string(age) + " months"), std::string::npos)
        << run->out;
  }
  EXPECT_NE(object_after(plain.report, "age_sex_prior").find("\"applied\": false"),
            std::string::npos);
  // The templates' circumferences follow the norms: the plain template's (about 410 mm at the
  // bone for these calipers) lies between the girls' norm (376 mm at the bone) and the boys'
  // (458 mm), and each conditioned template moved towards its own.
  const double hc_girl =
      json_value(girl.report, "head_circumference", girl.report.find("template_measurements"));
  const double hc_boy =
      json_value(boy.report, "head_circumference", boy.report.find("template_measurements"));
  const double hc_plain =
      json_value(plain.report, "head_circumference", plain.report.find("template_measurements"));
  EXPECT_LT(hc_girl, hc_plain);
  EXPECT_GT(hc_boy, hc_plain);

  // A tape measure implausible at 20 months (but inside the 0-2 year range) is refused by name.
  const test::CliResult refused = test::ssmkit(
      dir,
      "template --measure head_circumference=330 --measure head_length=150 --age-months 20 "
      "--sex M --out '" +
          dir + "/r.stl'");
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.err.find("head_circumference = 330"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("20-month boys"), std::string::npos) << refused.err;
  EXPECT_FALSE(test::exists(dir + "/r.stl"));
}

TEST(CliTemplateStudy, ReadingsBeatTheAgeSexMeanAndTheStudyRepeats) {
  const std::string dir = test::cli_scratch("CliTemplateStudy");
  const int held_out = test::kSanitized ? 1 : 2;
  const std::string model_path =
      std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";
  const test::CliResult run =
      test::ssmkit(dir, "template-study --model '" + model_path + "' --held-out " +
                            std::to_string(held_out) + " --report '" + dir + "/s.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string report = test::read_bytes(dir + "/s.json");
  auto set_mean = [&](const std::string& set, bool aged) {
    const size_t at =
        report.find("{\"set\": \"" + set + "\", \"age_sex_prior\": " + (aged ? "true" : "false"));
    EXPECT_NE(at, std::string::npos) << set << " " << aged << "\n" << report;
    return json_value(report, "mean_mm", at);
  };
  const double baseline = set_mean("age_sex_mean", true);
  for (const char* set : {"hc_length_breadth", "thesis"}) {
    for (bool aged : {true, false}) {
      EXPECT_LT(set_mean(set, aged), baseline) << set << " " << aged;
    }
  }
  EXPECT_NE(run.out.find("age/sex mean (no readings)"), std::string::npos) << run.out;

  // The library on the first skull: the command's numbers, to the bit.
  Diagnostics diag;
  std::vector<std::byte> bytes;
  model::ModelView view;
  ASSERT_EQ(model::read_file_bytes(model_path, &bytes, diag), Status::kOk) << diag.message();
  ASSERT_EQ(model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
  cranio_model::TemplateStudyOptions options;
  options.held_out = 1;
  cranio_model::TemplateStudy study;
  ASSERT_EQ(cranio_model::run_template_study(view, options, &study, diag), Status::kOk)
      << diag.message();
  ASSERT_EQ(study.skulls.size(), 1u);
  const auto& skull = study.skulls[0];
  const size_t first = report.find("\"skulls\": [");
  EXPECT_EQ(json_value(report, "instance", first), skull.instance);
  EXPECT_EQ(json_value(report, "age_sex_mean_asd_mm", first), skull.asd_mm[0][0]);
  EXPECT_EQ(json_value(report, "hc_length_breadth_asd_mm", first), skull.asd_mm[1][0]);
  EXPECT_EQ(json_value(report, "thesis_no_age_asd_mm", first), skull.asd_mm[2][1]);
}

}  // namespace
}  // namespace ssm
