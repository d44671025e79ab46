// The shipped default model (data/models/infant-neurocranium.ssm) through the C ABI: it opens
// in caller memory, carries the landmarks and the four regions the template and the ROI fit
// need, and a template from typical 6-month readings reproduces them with zero allocations per
// call.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "mesh/mesh_test_support.h"
#include "ssm/ssm.h"
#include "support/alloc_counter.h"

namespace {

// The shipped model opened through the C ABI in caller memory (closed on destruction).
class DefaultModel : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string bytes =
        ssm::test::read_bytes(std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm");
    ASSERT_FALSE(bytes.empty()) << "data/models/infant-neurocranium.ssm is missing";
    // The reader wants the bytes 4-byte aligned: copy them into float storage.
    image_.resize((bytes.size() + 3) / 4);
    std::memcpy(image_.data(), bytes.data(), bytes.size());
    ssm_context_options options;
    ssm_context_options_default(&options);
    size_t model_bytes = 0;
    ASSERT_EQ(ssm_model_memory_required(image_.data(), bytes.size(), &model_bytes), SSM_OK);
    options.arena_bytes = model_bytes;
    size_t context_bytes = 0;
    ASSERT_EQ(ssm_context_memory_required(&options, &context_bytes), SSM_OK);
    memory_.resize(context_bytes);
    ASSERT_EQ(ssm_context_create(memory_.data(), memory_.size(), &options, &context), SSM_OK);
    ASSERT_EQ(ssm_model_open(context, image_.data(), bytes.size(), &model), SSM_OK)
        << ssm_last_error(context);
    info.struct_size = sizeof info;
    ASSERT_EQ(ssm_model_info(model, &info), SSM_OK);
  }
  void TearDown() override {
    if (model != nullptr) ssm_model_close(model);
    if (context != nullptr) ssm_context_destroy(context);
  }

  ssm_context* context = nullptr;
  ssm_model* model = nullptr;
  ssm_model_properties info{};

 private:
  std::vector<float> image_;
  std::vector<std::byte> memory_;
};

TEST_F(DefaultModel, OpensAndMakesATemplateWithoutAllocation) {
  EXPECT_GT(info.point_count, 5000u);
  EXPECT_GE(info.mode_count, 10u);

  const uint32_t m = info.point_count, d = info.mode_count;
  std::vector<float> weights(d), vertices(3 * size_t{m}), sd(m);
  const double skin[3] = {95, 114, 111};  // the demo's 6-month readings
  ssm_template_result result;
  result.struct_size = sizeof result;
  ASSERT_EQ(ssm_template_from_measurements(model, skin, nullptr, weights.data(), d, vertices.data(),
                                           vertices.size(), sd.data(), sd.size(), &result),
            SSM_OK)
      << ssm_last_error(context);
  {
    ssm::test::AllocationCounter counter;
    for (int round = 0; round < 3; ++round) {
      ASSERT_EQ(
          ssm_template_from_measurements(model, skin, nullptr, weights.data(), d, vertices.data(),
                                         vertices.size(), sd.data(), sd.size(), &result),
          SSM_OK);
    }
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  for (int i = 0; i < SSM_MEASUREMENT_COUNT; ++i) EXPECT_NEAR(result.residual_mm[i], 0.0, 0.05);
}

// A severe scaphocephaly (evaluate-model's scaphocephaly variant 4, severity 1.20: narrow and
// long) walked the old highest-vertex active set through several passes: 52 iterations in all,
// so the old default of 50 refused it as not converged. The template must come out, the most
// plausible healthy shape near these values; the smooth-maximum solve needs far fewer.
TEST_F(DefaultModel, TemplateOfASevereScaphocephalyConverges) {
  std::vector<float> weights(info.mode_count);
  ssm_template_options template_options;
  ASSERT_EQ(ssm_template_options_default(&template_options), SSM_OK);
  for (double& t : template_options.soft_tissue_mm) t = 0;  // bone-level values
  const double bone[3] = {89.13417918077154, 150.63254865790839, 127.49159450155665};
  ssm_template_result result;
  result.struct_size = sizeof result;
  ASSERT_EQ(ssm_template_from_measurements(model, bone, &template_options, weights.data(),
                                           weights.size(), nullptr, 0, nullptr, 0, &result),
            SSM_OK)
      << ssm_last_error(context);
  EXPECT_TRUE(result.converged);
  EXPECT_LT(result.iterations, 50u);
  EXPECT_LE(result.iterations, template_options.max_iterations);
  for (int i = 0; i < SSM_MEASUREMENT_COUNT; ++i) EXPECT_LT(std::abs(result.residual_mm[i]), 2.0);
}

}  // namespace
