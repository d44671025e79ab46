// The age- and sex-conditioned prior through the C ABI (ssm.h: the options' age_months and sex,
// the results' prior_* fields): the norms of that age and sex, the same calipers giving a
// 3-month-old girl and a 20-month-old boy templates ordered as their norms, the age/sex-mean
// template (no readings), the kernel's numbers bit for bit, ranges by age, older callers
// (no age fields: the plain prior), no allocation per call.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <string>
#include <vector>

#include "cranio/age_norms.h"
#include "fit/head_model.h"
#include "fit/measurement_fit.h"
#include "ssm/ssm.h"
#include "support/alloc_counter.h"

namespace {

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

constexpr ssm_measurement_value kCalipers[2] = {{SSM_MEASUREMENT_NASION_OCCIPUT, 150, 0},
                                                {SSM_MEASUREMENT_VERTEX_HEIGHT, 76, 0}};

TEST(AbiAgePrior, SameCalipersFollowTheNormsOfTheirAgeAndSex) {
  const ssm::fit::testing::HeadModel head = ssm::fit::testing::head_model();
  const uint32_t d = head.view.mode_count;
  Opened opened(head.bytes);
  std::vector<float> weights(d), girl_weights(d), boy_weights(d);
  ssm_template_set_options options;
  ASSERT_EQ(ssm_template_set_options_default(&options), SSM_OK);
  ssm_template_set_result plain, girl, boy;
  plain.struct_size = girl.struct_size = boy.struct_size = sizeof(ssm_template_set_result);
  ASSERT_EQ(ssm_template_from_measurement_set(opened.model, kCalipers, 2, &options, weights.data(),
                                              d, nullptr, 0, nullptr, 0, &plain),
            SSM_OK)
      << ssm_last_error(opened.context);
  EXPECT_EQ(plain.age_prior_applied, 0u);
  EXPECT_EQ(plain.prior_head_circumference_mm, 0.0);
  {
    ssm::test::AllocationCounter counter;
    options.age_months = 3;
    options.sex = SSM_SEX_FEMALE;
    ASSERT_EQ(
        ssm_template_from_measurement_set(opened.model, kCalipers, 2, &options, girl_weights.data(),
                                          d, nullptr, 0, nullptr, 0, &girl),
        SSM_OK)
        << ssm_last_error(opened.context);
    options.age_months = 20;
    options.sex = SSM_SEX_MALE;
    ASSERT_EQ(
        ssm_template_from_measurement_set(opened.model, kCalipers, 2, &options, boy_weights.data(),
                                          d, nullptr, 0, nullptr, 0, &boy),
        SSM_OK)
        << ssm_last_error(opened.context);
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  // The norms of the WHO 2006 rows (girls 3 months 37.20 / 39.53 / 41.87 cm, boys 20 months
  // 45.17 / 47.69 / 50.21 cm) and of the growth curve.
  EXPECT_EQ(girl.age_prior_applied, 1u);
  EXPECT_DOUBLE_EQ(girl.prior_head_circumference_mm, 395.3);
  EXPECT_NEAR(girl.prior_head_circumference_sd_mm, 10 * (41.87 - 37.20) / (2 * 1.880793608), 1e-9);
  EXPECT_DOUBLE_EQ(boy.prior_head_circumference_mm, 476.9);
  EXPECT_NEAR(boy.prior_head_circumference_sd_mm, 10 * (50.21 - 45.17) / (2 * 1.880793608), 1e-9);
  ssm::cranio::AgeNorms norms;
  ASSERT_TRUE(ssm::cranio::age_norms(20, ssm::cranio::WhoSex::kMale, &norms));
  EXPECT_EQ(boy.prior_cephalic_index, norms.cephalic_index);
  EXPECT_EQ(boy.prior_cephalic_index_sd, 6.3);
  EXPECT_GT(boy.prior_head_length_mm, girl.prior_head_length_mm);
  EXPECT_GT(boy.prior_head_breadth_mm, girl.prior_head_breadth_mm);
  // Same calipers, different templates, ordered as the circumference norms; the plain one
  // between them here (its circumference lies between the two norms' bone values).
  const int hc = SSM_MEASUREMENT_HEAD_CIRCUMFERENCE;
  EXPECT_NE(std::memcmp(girl_weights.data(), boy_weights.data(), d * sizeof(float)), 0);
  EXPECT_LT(girl.template_mm[hc], plain.template_mm[hc]);
  EXPECT_GT(boy.template_mm[hc], plain.template_mm[hc]);
  EXPECT_NEAR(boy.prior_template_cephalic_index,
              100 * boy.template_mm[SSM_MEASUREMENT_HEAD_BREADTH] /
                  boy.template_mm[SSM_MEASUREMENT_HEAD_LENGTH],
              1e-9);

  // The kernel's solve with the same options: the same bits.
  std::vector<std::byte> memory(ssm::fit::MeasurementFitter::workspace_bytes(head.view));
  ssm::Arena arena(memory.data(), memory.size());
  ssm::fit::MeasurementFitter fitter;
  ssm::Diagnostics diag;
  ASSERT_EQ(fitter.init(head.view, arena, diag), ssm::Status::kOk);
  const ssm::fit::MeasurementInput inputs[2] = {{ssm::cranio::kNasionOcciput, 150, 0},
                                                {ssm::cranio::kVertexHeight, 76, 0}};
  ssm::fit::MeasurementSetOptions kernel_options;
  kernel_options.age_months = 20;
  kernel_options.sex = ssm::cranio::WhoSex::kMale;
  ssm::fit::MeasurementSetReport report;
  ASSERT_EQ(fitter.solve_set(inputs, kernel_options, weights, &report, diag), ssm::Status::kOk);
  EXPECT_EQ(std::memcmp(weights.data(), boy_weights.data(), d * sizeof(float)), 0);
  EXPECT_EQ(report.age_prior.breadth_mm, boy.prior_head_breadth_mm);
  EXPECT_EQ(report.age_prior.length_sd_mm, boy.prior_head_length_sd_mm);
}

TEST(AbiAgePrior, TheAgeSexMeanRangesAndOlderCallers) {
  const ssm::fit::testing::HeadModel head = ssm::fit::testing::head_model();
  const uint32_t d = head.view.mode_count;
  Opened opened(head.bytes);
  std::vector<float> weights(d);
  ssm_template_set_options options;
  ASSERT_EQ(ssm_template_set_options_default(&options), SSM_OK);
  ssm_template_set_result result;
  result.struct_size = sizeof result;
  // No readings without an age: refused; with one: the age and sex's mean (values may be NULL).
  EXPECT_EQ(ssm_template_from_measurement_set(opened.model, nullptr, 0, &options, weights.data(), d,
                                              nullptr, 0, nullptr, 0, &result),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::strstr(ssm_last_error(opened.context), "value_count is 0"), nullptr);
  options.age_months = 20;
  options.sex = SSM_SEX_MALE;
  {
    ssm::test::AllocationCounter counter;
    ASSERT_EQ(ssm_template_from_measurement_set(opened.model, nullptr, 0, &options, weights.data(),
                                                d, nullptr, 0, nullptr, 0, &result),
              SSM_OK)
        << ssm_last_error(opened.context);
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  EXPECT_EQ(result.count, 0u);
  EXPECT_NEAR(result.template_mm[SSM_MEASUREMENT_HEAD_CIRCUMFERENCE],
              476.9 - 2 * M_PI * options.soft_tissue_mm, 0.05);

  // A circumference far below the 20-month boys' norm is refused with the age in the message.
  const ssm_measurement_value small[2] = {{SSM_MEASUREMENT_HEAD_CIRCUMFERENCE, 330, 0},
                                          {SSM_MEASUREMENT_NASION_OCCIPUT, 120, 0}};
  EXPECT_EQ(ssm_template_from_measurement_set(opened.model, small, 2, &options, weights.data(), d,
                                              nullptr, 0, nullptr, 0, &result),
            SSM_ERROR_IMPLAUSIBLE);
  const std::string message = ssm_last_error(opened.context);
  EXPECT_NE(message.find("head_circumference = 330"), std::string::npos) << message;
  EXPECT_NE(message.find("20-month boys"), std::string::npos) << message;

  // The thesis's three: an age conditions them too; a caller of the first options layout
  // (no age fields) keeps the plain prior.
  const double skin[3] = {128, 150, 80};
  ssm_template_options thesis;
  ASSERT_EQ(ssm_template_options_default(&thesis), SSM_OK);
  thesis.age_months = 3;
  thesis.sex = SSM_SEX_FEMALE;
  ssm_template_result aged, older;
  aged.struct_size = older.struct_size = sizeof(ssm_template_result);
  std::vector<float> aged_weights(d), older_weights(d);
  {
    ssm::test::AllocationCounter counter;
    ASSERT_EQ(ssm_template_from_measurements(opened.model, skin, &thesis, aged_weights.data(), d,
                                             nullptr, 0, nullptr, 0, &aged),
              SSM_OK)
        << ssm_last_error(opened.context);
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  EXPECT_EQ(aged.age_prior_applied, 1u);
  EXPECT_DOUBLE_EQ(aged.prior_head_circumference_mm, 395.3);
  thesis.struct_size = offsetof(ssm_template_options, age_months);
  ASSERT_EQ(ssm_template_from_measurements(opened.model, skin, &thesis, older_weights.data(), d,
                                           nullptr, 0, nullptr, 0, &older),
            SSM_OK);
  EXPECT_EQ(older.age_prior_applied, 0u);
  EXPECT_NE(std::memcmp(aged_weights.data(), older_weights.data(), d * sizeof(float)), 0);
}

}  // namespace
