// The template's head indices and WHO band through the C ABI (ssm.h, the fields both template
// results append): the same numbers as `ssmkit template`'s report for the same model and
// inputs (both run the one computation, fit/template_readouts.h), in memory reserved at open
// (no allocation per call, also without a vertex buffer of the caller's), an older caller's
// structs (options without age and sex, results of the first layout), refused WHO inputs, and
// a model without triangles (no indices, the rest as before).
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <string>
#include <vector>

#include "cli/cli_test_support.h"
#include "fit/head_model.h"
#include "model/model_file.h"
#include "ssm/ssm.h"
#include "support/alloc_counter.h"

namespace {

using ssm::test::json_value;

struct Opened {
  std::vector<std::byte> context_memory;
  ssm_context* context = nullptr;
  ssm_model* model = nullptr;

  explicit Opened(const std::vector<std::byte>& bytes) {
    ssm_context_options options;
    ssm_context_options_default(&options);
    size_t model_bytes = 0;
    EXPECT_EQ(ssm_model_memory_required(bytes.data(), bytes.size(), &model_bytes), SSM_OK);
    options.arena_bytes = model_bytes;
    size_t size = 0;
    EXPECT_EQ(ssm_context_memory_required(&options, &size), SSM_OK);
    context_memory.resize(size);
    EXPECT_EQ(ssm_context_create(context_memory.data(), size, &options, &context), SSM_OK);
    EXPECT_EQ(ssm_model_open(context, bytes.data(), bytes.size(), &model), SSM_OK)
        << ssm_last_error(context);
  }
  ~Opened() {
    ssm_model_close(model);
    ssm_context_destroy(context);
  }
};

std::string write_model(const std::string& dir, const ssm::fit::testing::HeadModel& head) {
  const std::string path = dir + "/head.ssm";
  ssm::Diagnostics diag;
  EXPECT_EQ(ssm::model::write_model_file(path, head.contents, diag), ssm::Status::kOk)
      << diag.message();
  return path;
}

// The "head" object of an ssmkit template report against a template result's fields.
template <typename Result>
void expect_report_equals(const std::string& report, const Result& r, int expected_band) {
  const size_t head = report.find("\"head\": {");
  ASSERT_NE(head, std::string::npos) << report;
  ASSERT_EQ(r.indices_measured, 1u);
  // json_number writes the shortest text that reads back as the same double: equal bits.
  EXPECT_EQ(json_value(report, "head_circumference_bone_mm", head), r.head_circumference_bone_mm);
  EXPECT_EQ(json_value(report, "head_circumference_skin_mm", head), r.head_circumference_skin_mm);
  EXPECT_EQ(json_value(report, "cephalic_index", head), r.indices_cephalic_index);
  EXPECT_EQ(json_value(report, "cvai_percent", head), r.cvai_percent);
  EXPECT_EQ(json_value(report, "max_width_mm", head), r.max_width_mm);
  EXPECT_EQ(json_value(report, "max_length_mm", head), r.max_length_mm);
  EXPECT_EQ(r.who_band, expected_band);
  const size_t who = report.find("\"who_2006\": {", head);
  ASSERT_NE(who, std::string::npos) << report;
  EXPECT_DOUBLE_EQ(10 * json_value(report, "p3_cm", who), r.who_p3_mm);
  EXPECT_DOUBLE_EQ(10 * json_value(report, "p50_cm", who), r.who_p50_mm);
  EXPECT_DOUBLE_EQ(10 * json_value(report, "p97_cm", who), r.who_p97_mm);
  const char* band = expected_band == SSM_WHO_BAND_BELOW_P3    ? "below the 3rd centile"
                     : expected_band == SSM_WHO_BAND_ABOVE_P97 ? "above the 97th centile"
                                                               : "3rd-97th centile";
  EXPECT_NE(report.find(std::string("\"band\": \"") + band + "\"", who), std::string::npos)
      << report;
}

// The band by the WHO centiles the result gives (the table's own row).
template <typename Result>
int band_of(const Result& r) {
  const double skin_cm = r.head_circumference_skin_mm / 10;
  return skin_cm < r.who_p3_mm / 10    ? SSM_WHO_BAND_BELOW_P3
         : skin_cm > r.who_p97_mm / 10 ? SSM_WHO_BAND_ABOVE_P97
                                       : SSM_WHO_BAND_P3_TO_P97;
}

TEST(AbiTemplateReadouts, EqualTheCliReportForTheSameInputs) {
  const std::string dir = ssm::test::cli_scratch("AbiTemplateReadouts");
  const ssm::fit::testing::HeadModel head = ssm::fit::testing::head_model();
  const std::string model_path = write_model(dir, head);
  const uint32_t d = head.view.mode_count;
  Opened opened(head.bytes);
  std::vector<float> weights(d);

  // The thesis's three, a 6-month-old girl.
  ssm::test::CliResult run = ssm::test::ssmkit(
      dir, "template --width 127 --length 152 --height 84 --model '" + model_path + "' --out '" +
               dir + "/t.stl' --report '" + dir + "/t.json' --age-months 6 --sex F");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string thesis_report = ssm::test::read_bytes(dir + "/t.json");
  const double skin[3] = {127, 152, 84};
  ssm_template_options options;
  ASSERT_EQ(ssm_template_options_default(&options), SSM_OK);
  EXPECT_EQ(options.age_months, -1);
  EXPECT_EQ(options.sex, SSM_SEX_UNKNOWN);
  options.age_months = 6;
  options.sex = SSM_SEX_FEMALE;
  ssm_template_result result;
  result.struct_size = sizeof result;
  {
    // No vertex buffer: the read-outs use the model's own memory. Nothing is allocated.
    ssm::test::AllocationCounter counter;
    ASSERT_EQ(ssm_template_from_measurements(opened.model, skin, &options, weights.data(), d,
                                             nullptr, 0, nullptr, 0, &result),
              SSM_OK)
        << ssm_last_error(opened.context);
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  // The 6-month girls' row of the WHO table (cm): 3rd 39.75, 50th 42.20, 97th 44.65.
  EXPECT_DOUBLE_EQ(result.who_p3_mm, 397.5);
  EXPECT_DOUBLE_EQ(result.who_p50_mm, 422.0);
  EXPECT_DOUBLE_EQ(result.who_p97_mm, 446.5);
  EXPECT_NEAR(result.head_circumference_skin_mm - result.head_circumference_bone_mm, 6 * M_PI,
              1e-9);
  EXPECT_NEAR(result.indices_cephalic_index, 100 * result.max_width_mm / result.max_length_mm,
              1e-9);
  expect_report_equals(thesis_report, result, band_of(result));

  // A registry set, a 12-month-old boy, 2.5 mm of soft tissue.
  run = ssm::test::ssmkit(dir,
                          "template --measure head_length=148 --measure head_breadth=120 "
                          "--measure head_circumference=432 --soft-tissue 2.5 --model '" +
                              model_path + "' --out '" + dir + "/s.stl' --report '" + dir +
                              "/s.json' --age-months 12 --sex M");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string set_report = ssm::test::read_bytes(dir + "/s.json");
  const ssm_measurement_value readings[3] = {{SSM_MEASUREMENT_HEAD_LENGTH, 148, 0},
                                             {SSM_MEASUREMENT_HEAD_BREADTH, 120, 0},
                                             {SSM_MEASUREMENT_HEAD_CIRCUMFERENCE, 432, 0}};
  ssm_template_set_options set_options;
  ASSERT_EQ(ssm_template_set_options_default(&set_options), SSM_OK);
  set_options.soft_tissue_mm = 2.5;
  set_options.age_months = 12;
  set_options.sex = SSM_SEX_MALE;
  ssm_template_set_result set;
  set.struct_size = sizeof set;
  {
    ssm::test::AllocationCounter counter;
    ASSERT_EQ(ssm_template_from_measurement_set(opened.model, readings, 3, &set_options,
                                                weights.data(), d, nullptr, 0, nullptr, 0, &set),
              SSM_OK)
        << ssm_last_error(opened.context);
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  EXPECT_DOUBLE_EQ(set.who_p50_mm, 460.7);  // boys, 12 months: 46.07 cm
  EXPECT_NEAR(set.head_circumference_skin_mm - set.head_circumference_bone_mm, 5 * M_PI, 1e-9);
  expect_report_equals(set_report, set, band_of(set));
  // The template reproduces the circumference reading (the registry's convex-hull definition)
  // within its residual bound; the section through glabella and opisthocranion of this
  // ellipsoid-like head is close to it.
  EXPECT_NEAR(set.head_circumference_skin_mm, 432, 0.02 * 432);
}

TEST(AbiTemplateReadouts, OlderCallersAndRefusedInputs) {
  const ssm::fit::testing::HeadModel head = ssm::fit::testing::head_model();
  const uint32_t d = head.view.mode_count;
  Opened opened(head.bytes);
  std::vector<float> weights(d);
  const double skin[3] = {127, 152, 84};

  // Options of the first layout (no age, no sex): no WHO band, the indices still there.
  ssm_template_options options;
  ASSERT_EQ(ssm_template_options_default(&options), SSM_OK);
  options.age_months = 6;  // beyond the older caller's struct: not read
  options.sex = SSM_SEX_MALE;
  options.struct_size = offsetof(ssm_template_options, age_months);
  ssm_template_result result;
  result.struct_size = sizeof result;
  ASSERT_EQ(ssm_template_from_measurements(opened.model, skin, &options, weights.data(), d, nullptr,
                                           0, nullptr, 0, &result),
            SSM_OK)
      << ssm_last_error(opened.context);
  EXPECT_EQ(result.indices_measured, 1u);
  EXPECT_EQ(result.who_band, SSM_WHO_BAND_UNKNOWN);
  EXPECT_EQ(result.who_p50_mm, 0.0);
  EXPECT_GT(result.head_circumference_bone_mm, 300);

  // An older set caller: its struct ends after head_frame, and its tail padding (where
  // age_months now lies) holds whatever its stack held.
  ssm_template_set_options set_options;
  ASSERT_EQ(ssm_template_set_options_default(&set_options), SSM_OK);
  set_options.age_months = 77;
  set_options.sex = 9;
  set_options.struct_size =
      (offsetof(ssm_template_set_options, head_frame) + sizeof(uint32_t) + alignof(double) - 1) /
      alignof(double) * alignof(double);
  ASSERT_LT(set_options.struct_size, offsetof(ssm_template_set_options, sex) + sizeof(uint32_t));
  const ssm_measurement_value two[2] = {{SSM_MEASUREMENT_HEAD_LENGTH, 148, 0},
                                        {SSM_MEASUREMENT_HEAD_BREADTH, 120, 0}};
  ssm_template_set_result set_result;
  set_result.struct_size = sizeof set_result;
  ASSERT_EQ(ssm_template_from_measurement_set(opened.model, two, 2, &set_options, weights.data(), d,
                                              nullptr, 0, nullptr, 0, &set_result),
            SSM_OK)
      << ssm_last_error(opened.context);
  EXPECT_EQ(set_result.indices_measured, 1u);
  EXPECT_EQ(set_result.who_band, SSM_WHO_BAND_UNKNOWN);

  // A result of the first layout: its fields, nothing beyond.
  std::vector<unsigned char> older(sizeof(ssm_template_result), 0xAB);
  const size_t first = offsetof(ssm_template_result, head_circumference_bone_mm);
  std::memcpy(older.data(), &first, sizeof first);
  ASSERT_EQ(ssm_template_from_measurements(opened.model, skin, nullptr, weights.data(), d, nullptr,
                                           0, nullptr, 0,
                                           reinterpret_cast<ssm_template_result*>(older.data())),
            SSM_OK);
  size_t written = 0;
  std::memcpy(&written, older.data(), sizeof written);
  EXPECT_EQ(written, first);
  for (size_t i = first; i < older.size(); ++i) ASSERT_EQ(older[i], 0xAB) << "byte " << i;
  ssm_template_result first_layout;
  std::memcpy(&first_layout, older.data(), first);
  EXPECT_EQ(first_layout.fitted_mm[1], result.fitted_mm[1]);

  // Refused WHO inputs name the field.
  struct Bad {
    int32_t age;
    uint32_t sex;
    const char* names;
  };
  for (const Bad& bad :
       {Bad{0, SSM_SEX_FEMALE, "age_months is 0"}, Bad{25, SSM_SEX_MALE, "age_months is 25"},
        Bad{6, 7, "sex is 7"}, Bad{6, SSM_SEX_UNKNOWN, "go together"},
        Bad{-1, SSM_SEX_MALE, "go together"}}) {
    ASSERT_EQ(ssm_template_options_default(&options), SSM_OK);
    options.age_months = bad.age;
    options.sex = bad.sex;
    EXPECT_EQ(ssm_template_from_measurements(opened.model, skin, &options, weights.data(), d,
                                             nullptr, 0, nullptr, 0, &result),
              SSM_ERROR_INVALID_ARGUMENT)
        << bad.names;
    EXPECT_NE(std::strstr(ssm_last_error(opened.context), bad.names), nullptr)
        << ssm_last_error(opened.context);
    ssm_template_set_options set_options;
    ASSERT_EQ(ssm_template_set_options_default(&set_options), SSM_OK);
    set_options.age_months = bad.age;
    set_options.sex = bad.sex;
    const ssm_measurement_value readings[2] = {{SSM_MEASUREMENT_HEAD_LENGTH, 148, 0},
                                               {SSM_MEASUREMENT_HEAD_BREADTH, 120, 0}};
    ssm_template_set_result set;
    set.struct_size = sizeof set;
    EXPECT_EQ(ssm_template_from_measurement_set(opened.model, readings, 2, &set_options,
                                                weights.data(), d, nullptr, 0, nullptr, 0, &set),
              SSM_ERROR_INVALID_ARGUMENT)
        << bad.names;
    EXPECT_NE(std::strstr(ssm_last_error(opened.context), "ssm_template_set_options"), nullptr)
        << ssm_last_error(opened.context);
  }
}

TEST(AbiTemplateReadouts, AModelWithoutTrianglesHasNoIndices) {
  ssm::fit::testing::HeadModel head = ssm::fit::testing::head_model();
  head.contents.triangles.clear();
  std::vector<std::byte> bytes;
  ssm::Diagnostics diag;
  ASSERT_EQ(ssm::model::serialize_model(head.contents, &bytes, diag), ssm::Status::kOk)
      << diag.message();
  Opened opened(bytes);
  const uint32_t d = head.view.mode_count;
  std::vector<float> weights(d);
  const double skin[3] = {127, 152, 84};
  ssm_template_result result;
  result.struct_size = sizeof result;
  ASSERT_EQ(ssm_template_from_measurements(opened.model, skin, nullptr, weights.data(), d, nullptr,
                                           0, nullptr, 0, &result),
            SSM_OK)
      << ssm_last_error(opened.context);
  EXPECT_EQ(result.converged, 1u);
  EXPECT_EQ(result.indices_measured, 0u);
  EXPECT_EQ(result.who_band, SSM_WHO_BAND_UNKNOWN);
  EXPECT_EQ(result.head_circumference_bone_mm, 0.0);
}

}  // namespace
