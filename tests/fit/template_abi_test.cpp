// ssm_template_from_measurements and ssm_template_from_measurement_set through the C ABI: a
// template from a model opened in caller memory, zero allocations per call, the head frame and
// landmarks it returns, the registry, and the errors the ABI adds (handles, buffers, structs).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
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
    EXPECT_EQ(ssm_model_memory_required(head.bytes.data(), head.bytes.size(), &model_bytes),
              SSM_OK);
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
  EXPECT_EQ(result.indices_measured, 1u) << "the counted calls included the head indices";
  for (int i = 0; i < SSM_MEASUREMENT_COUNT; ++i) {
    EXPECT_NEAR(result.residual_mm[i], 0.0, 0.05);
    EXPECT_DOUBLE_EQ(result.bone_mm[i], skin[i] - (i == 2 ? 3.0 : 6.0));
  }
  // Without the optional outputs, and with default options.
  ASSERT_EQ(ssm_template_from_measurements(opened.model, skin, nullptr, weights.data(), d, nullptr,
                                           0, nullptr, 0, nullptr),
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
  EXPECT_EQ(ssm_template_from_measurements(opened.model, skin, nullptr, weights.data(), d, nullptr,
                                           0, nullptr, 0, &result),
            SSM_ERROR_VERSION_MISMATCH);
  ssm_template_options options;
  ssm_template_options_default(&options);
  options.measurement_sd_mm = 0;
  EXPECT_EQ(ssm_template_from_measurements(opened.model, skin, &options, weights.data(), d, nullptr,
                                           0, nullptr, 0, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(ssm_template_from_measurements(nullptr, skin, nullptr, weights.data(), d, nullptr, 0,
                                           nullptr, 0, nullptr),
            SSM_ERROR_NULL_ARGUMENT);

  Opened bare(false);
  EXPECT_EQ(ssm_template_from_measurements(bare.model, skin, nullptr, weights.data(), d, nullptr, 0,
                                           nullptr, 0, nullptr),
            SSM_ERROR_NOT_FOUND);
  EXPECT_NE(std::string(ssm_last_error(bare.context)).find("porion_left"), std::string::npos);
}

TEST(TemplateAbi, RegistryEnumeratesEveryMeasurement) {
  size_t count = 0;
  ASSERT_EQ(ssm_measurement_count(&count), SSM_OK);
  ASSERT_EQ(count, 6u);
  for (size_t id = 0; id < count; ++id) {
    ssm_measurement_info info;
    info.struct_size = sizeof info;
    ASSERT_EQ(ssm_measurement_describe(static_cast<int32_t>(id), &info), SSM_OK);
    EXPECT_EQ(info.id, static_cast<int32_t>(id));
    int32_t found = -1;
    ASSERT_EQ(ssm_measurement_find(info.name, &found), SSM_OK);
    EXPECT_EQ(found, info.id);
    EXPECT_GT(std::strlen(info.anatomical), 20u);
    EXPECT_GT(std::strlen(info.on_model), 5u);
    EXPECT_GT(info.reading_sd_mm, 0);
    EXPECT_GE(info.version, 1u);
  }
  ssm_measurement_info info;
  info.struct_size = sizeof info;
  ASSERT_EQ(ssm_measurement_describe(SSM_MEASUREMENT_HEAD_CIRCUMFERENCE, &info), SSM_OK);
  EXPECT_STREQ(info.name, "head_circumference");
  EXPECT_EQ(info.instrument, SSM_INSTRUMENT_TAPE);
  EXPECT_STREQ(info.instrument_name, "tape");
  EXPECT_EQ(info.skin_contacts, 0u);
  ASSERT_EQ(ssm_measurement_describe(SSM_MEASUREMENT_HEAD_LENGTH, &info), SSM_OK);
  EXPECT_STREQ(info.abbreviation, "g-op");
  EXPECT_EQ(info.instrument, SSM_INSTRUMENT_SPREADING_CALIPER);
  EXPECT_EQ(info.skin_contacts, 2u);
}

TEST(TemplateAbi, MeasurementSetInFixedMemoryWithTheHeadFrame) {
  Opened opened;
  const uint32_t m = opened.head.view.point_count;
  const uint32_t d = opened.head.view.mode_count;
  std::vector<float> weights(d), vertices(3 * m), head(3 * m), sd(m), sd_thesis(m);
  // The thesis's three through the set: the same measurements as the three-value call (and so
  // the same bone-level targets: 2 contacts, one for the vertex height, 3 mm each).
  const ssm_measurement_value thesis[3] = {{SSM_MEASUREMENT_PORION_WIDTH, 127, 0.25},
                                           {SSM_MEASUREMENT_NASION_OCCIPUT, 152, 0.25},
                                           {SSM_MEASUREMENT_VERTEX_HEIGHT, 84, 0.25}};
  ssm_template_set_options options;
  ASSERT_EQ(ssm_template_set_options_default(&options), SSM_OK);
  ssm_template_set_result result;
  result.struct_size = sizeof result;
  {
    ssm::test::AllocationCounter counter;
    for (int round = 0; round < 5; ++round) {
      ASSERT_EQ(ssm_template_from_measurement_set(opened.model, thesis, 3, &options, weights.data(),
                                                  d, vertices.data(), vertices.size(), sd.data(),
                                                  sd.size(), &result),
                SSM_OK)
          << ssm_last_error(opened.context);
    }
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  EXPECT_EQ(result.converged, 1u);
  EXPECT_EQ(result.count, 3u);
  EXPECT_EQ(result.indices_measured, 1u) << "the counted calls included the head indices";
  ssm_template_result three;
  three.struct_size = sizeof three;
  std::vector<float> weights_three(d), vertices_three(3 * m);
  const double skin[3] = {127, 152, 84};
  ASSERT_EQ(ssm_template_from_measurements(opened.model, skin, nullptr, weights_three.data(), d,
                                           vertices_three.data(), vertices_three.size(),
                                           sd_thesis.data(), sd_thesis.size(), &three),
            SSM_OK);
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(result.bone_mm[i], three.bone_mm[i]);
    EXPECT_NEAR(result.fitted_mm[i], three.fitted_mm[i], 1e-6);
    EXPECT_NEAR(result.template_mm[i], three.fitted_mm[i], 1e-6);
  }
  for (size_t k = 0; k < vertices.size(); ++k) ASSERT_NEAR(vertices[k], vertices_three[k], 1e-3);
  for (uint32_t v = 0; v < m; ++v) ASSERT_NEAR(sd[v], sd_thesis[v], 1e-3);

  // The head frame: orthonormal and right-handed, its origin the porion midpoint; the template
  // written in it puts the landmarks on its axes.
  const double* f = result.head_frame;
  auto dot = [](const double* a, const double* b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  };
  for (int r = 1; r <= 3; ++r) {
    EXPECT_NEAR(dot(f + 3 * r, f + 3 * r), 1.0, 1e-12);
    for (int s2 = r + 1; s2 <= 3; ++s2) EXPECT_NEAR(dot(f + 3 * r, f + 3 * s2), 0.0, 1e-12);
  }
  const double cross_z[3] = {f[4] * f[8] - f[5] * f[7], f[5] * f[6] - f[3] * f[8],
                             f[3] * f[7] - f[4] * f[6]};  // lateral x forward
  EXPECT_NEAR(dot(cross_z, f + 9), 1.0, 1e-12);
  const double* lm = result.landmarks_mm;
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(f[c], 0.5 * (lm[c] + lm[3 + c]), 1e-9);
  const double to_nasion[3] = {lm[6] - f[0], lm[7] - f[1], lm[8] - f[2]};
  EXPECT_GT(dot(to_nasion, f + 6), 0);          // forward points to the nasion
  EXPECT_NEAR(dot(to_nasion, f + 9), 0, 1e-9);  // which lies in the porion-nasion plane
  options.head_frame = 1;
  ASSERT_EQ(ssm_template_from_measurement_set(opened.model, thesis, 3, &options, weights.data(), d,
                                              head.data(), head.size(), nullptr, 0, &result),
            SSM_OK);
  for (uint32_t v = 0; v < m; ++v) {
    const double q[3] = {vertices[3 * v] - f[0], vertices[3 * v + 1] - f[1],
                         vertices[3 * v + 2] - f[2]};
    for (int r = 0; r < 3; ++r) ASSERT_NEAR(head[3 * v + r], dot(q, f + 3 + 3 * r), 1e-3);
  }
  // The porions as surface points of the template, then in the head frame: on the lateral axis.
  const double half_width = 0.5 * result.fitted_mm[0];
  const double left[3] = {lm[0] - f[0], lm[1] - f[1], lm[2] - f[2]};
  EXPECT_NEAR(std::fabs(dot(left, f + 3)), half_width, 1e-9);
  EXPECT_NEAR(dot(left, f + 6), 0.0, 1e-9);
  EXPECT_NEAR(dot(left, f + 9), 0.0, 1e-9);

  // Head circumference, length and breadth: a template whose own measurements are the inputs
  // (bone level: 2 pi x 3 mm of tape, 2 x 3 mm for the calipers).
  const ssm_measurement_value clinical[3] = {{SSM_MEASUREMENT_HEAD_CIRCUMFERENCE, 432, 0},
                                             {SSM_MEASUREMENT_HEAD_LENGTH, 148, 0},
                                             {SSM_MEASUREMENT_HEAD_BREADTH, 120, 0}};
  options.head_frame = 0;
  {
    ssm::test::AllocationCounter counter;
    ASSERT_EQ(ssm_template_from_measurement_set(opened.model, clinical, 3, &options, weights.data(),
                                                d, vertices.data(), vertices.size(), sd.data(),
                                                sd.size(), &result),
              SSM_OK)
        << ssm_last_error(opened.context);
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  EXPECT_NEAR(result.bone_mm[0], 432 - 6 * M_PI, 1e-9);
  EXPECT_NEAR(result.bone_mm[1], 142, 1e-9);
  EXPECT_DOUBLE_EQ(result.sd_mm[0], 1.0);
  EXPECT_DOUBLE_EQ(result.sd_mm[1], 0.5);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::fabs(result.residual_mm[i]), 2.0) << i;
    EXPECT_DOUBLE_EQ(result.template_mm[result.id[i]], result.fitted_mm[i]);
  }
}

TEST(TemplateAbi, MeasurementSetErrorsNameTheReading) {
  Opened opened;
  const uint32_t d = opened.head.view.mode_count;
  std::vector<float> weights(d, -7.0f);
  const ssm_measurement_value twice[2] = {{SSM_MEASUREMENT_HEAD_LENGTH, 148, 0},
                                          {SSM_MEASUREMENT_HEAD_LENGTH, 150, 0}};
  EXPECT_EQ(ssm_template_from_measurement_set(opened.model, twice, 2, nullptr, weights.data(), d,
                                              nullptr, 0, nullptr, 0, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(ssm_last_error(opened.context)).find("head_length is given twice"),
            std::string::npos);
  const ssm_measurement_value huge[2] = {{SSM_MEASUREMENT_HEAD_LENGTH, 148, 0},
                                         {SSM_MEASUREMENT_HEAD_CIRCUMFERENCE, 4320, 0}};
  EXPECT_EQ(ssm_template_from_measurement_set(opened.model, huge, 2, nullptr, weights.data(), d,
                                              nullptr, 0, nullptr, 0, nullptr),
            SSM_ERROR_IMPLAUSIBLE);
  EXPECT_NE(std::string(ssm_last_error(opened.context)).find("head_circumference"),
            std::string::npos);
  for (float w : weights) ASSERT_EQ(w, -7.0f);
  Opened bare(false);
  EXPECT_EQ(ssm_template_from_measurement_set(bare.model, twice, 2, nullptr, weights.data(), d,
                                              nullptr, 0, nullptr, 0, nullptr),
            SSM_ERROR_NOT_FOUND);
}

}  // namespace
