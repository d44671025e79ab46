// ssm_template_from_measurements through the C ABI: a template from a model opened in caller
// memory, zero allocations per call, and the errors the ABI adds (handles, buffers, structs).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "fit/head_model.h"
#include "ssm/ssm.h"
#include "support/alloc_counter.h"

namespace {

struct Opened {
  std::vector<std::byte> context_memory;
  ssm_context* context = nullptr;
  ssm_model* model = nullptr;
  ssm::fit::testing::HeadModel head;

  explicit Opened(bool landmarks = true) : head(ssm::fit::testing::head_model(landmarks)) {
    ssm_context_options options;
    ssm_context_options_default(&options);
    size_t model_bytes = 0;
    EXPECT_EQ(ssm_model_memory_required(head.bytes.data(), head.bytes.size(), &model_bytes), SSM_OK);
    options.arena_bytes = model_bytes;
    size_t bytes = 0;
    EXPECT_EQ(ssm_context_memory_required(&options, &bytes), SSM_OK);
    context_memory.resize(bytes);
    EXPECT_EQ(ssm_context_create(context_memory.data(), bytes, &options, &context), SSM_OK);
    EXPECT_EQ(ssm_model_open(context, head.bytes.data(), head.bytes.size(), &model), SSM_OK)
        << ssm_last_error(context);
  }
  ~Opened() {
    ssm_model_close(model);
    ssm_context_destroy(context);
  }
};

TEST(TemplateAbi, TemplateInFixedMemoryWithoutAllocation) {
  Opened opened;
  const uint32_t m = opened.head.view.point_count;
  const uint32_t d = opened.head.view.mode_count;
  std::vector<float> weights(d), vertices(3 * m), sd(m);
  const double skin[3] = {127, 152, 84};
  ssm_template_options options;
  ASSERT_EQ(ssm_template_options_default(&options), SSM_OK);
  ssm_template_result result;
  result.struct_size = sizeof result;
  {
    ssm::test::AllocationCounter counter;
    for (int round = 0; round < 5; ++round) {
      ASSERT_EQ(ssm_template_from_measurements(opened.model, skin, &options, weights.data(), d,
                                               vertices.data(), vertices.size(), sd.data(),
                                               sd.size(), &result),
                SSM_OK)
          << ssm_last_error(opened.context);
    }
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  EXPECT_EQ(result.converged, 1u);
  for (int i = 0; i < SSM_MEASUREMENT_COUNT; ++i) {
    EXPECT_NEAR(result.residual_mm[i], 0.0, 0.05);
    EXPECT_DOUBLE_EQ(result.bone_mm[i], skin[i] - (i == 2 ? 3.0 : 6.0));
  }
  // Without the optional outputs, and with default options.
  ASSERT_EQ(ssm_template_from_measurements(opened.model, skin, nullptr, weights.data(), d,
                                           nullptr, 0, nullptr, 0, nullptr),
            SSM_OK);
}

TEST(TemplateAbi, ErrorsNameTheProblemAndLeaveBuffersAlone) {
  Opened opened;
  const uint32_t m = opened.head.view.point_count;
  const uint32_t d = opened.head.view.mode_count;
  std::vector<float> weights(d, -7.0f), vertices(3 * m, -7.0f);
  const double implausible[3] = {127, 152, 400};
  EXPECT_EQ(ssm_template_from_measurements(opened.model, implausible, nullptr, weights.data(), d,
                                           vertices.data(), vertices.size(), nullptr, 0, nullptr),
            SSM_ERROR_IMPLAUSIBLE);
  EXPECT_NE(std::string(ssm_last_error(opened.context)).find("vertex_height"), std::string::npos);
  for (float w : weights) ASSERT_EQ(w, -7.0f);
  for (float v : vertices) ASSERT_EQ(v, -7.0f);
  const double skin[3] = {127, 152, 84};
  EXPECT_EQ(ssm_template_from_measurements(opened.model, skin, nullptr, weights.data(), d - 1,
                                           nullptr, 0, nullptr, 0, nullptr),
            SSM_ERROR_BUFFER_TOO_SMALL);
  EXPECT_EQ(ssm_template_from_measurements(opened.model, skin, nullptr, weights.data(), d,
                                           vertices.data(), 3 * m - 1, nullptr, 0, nullptr),
            SSM_ERROR_BUFFER_TOO_SMALL);
  EXPECT_EQ(ssm_template_from_measurements(opened.model, nullptr, nullptr, weights.data(), d,
                                           nullptr, 0, nullptr, 0, nullptr),
            SSM_ERROR_NULL_ARGUMENT);
  ssm_template_result result;
  result.struct_size = 8;
  EXPECT_EQ(ssm_template_from_measurements(opened.model, skin, nullptr, weights.data(), d,
                                           nullptr, 0, nullptr, 0, &result),
            SSM_ERROR_VERSION_MISMATCH);
  ssm_template_options options;
  ssm_template_options_default(&options);
  options.measurement_sd_mm = 0;
  EXPECT_EQ(ssm_template_from_measurements(opened.model, skin, &options, weights.data(), d,
                                           nullptr, 0, nullptr, 0, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(ssm_template_from_measurements(nullptr, skin, nullptr, weights.data(), d, nullptr, 0,
                                           nullptr, 0, nullptr),
            SSM_ERROR_NULL_ARGUMENT);

  Opened bare(false);
  EXPECT_EQ(ssm_template_from_measurements(bare.model, skin, nullptr, weights.data(), d, nullptr,
                                           0, nullptr, 0, nullptr),
            SSM_ERROR_NOT_FOUND);
  EXPECT_NE(std::string(ssm_last_error(bare.context)).find("porion_left"), std::string::npos);
}

}  // namespace
