// The model through the C ABI: open in place (zero copy), info/metadata/landmarks/regions,
// instance and projection without heap use, arena accounting, and error reporting.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "model/model_file.h"
#include "model_test_support.h"
#include "ssm/ssm.h"
#include "support/alloc_counter.h"

namespace {

bool contains(const char* text, const std::string& fragment) {
  return std::string(text).find(fragment) != std::string::npos;
}

struct Context {
  std::vector<unsigned char> block;
  ssm_context* context = nullptr;

  explicit Context(size_t arena_bytes) {
    ssm_context_options options;
    EXPECT_EQ(ssm_context_options_default(&options), SSM_OK);
    options.arena_bytes = arena_bytes;
    size_t bytes = 0;
    EXPECT_EQ(ssm_context_memory_required(&options, &bytes), SSM_OK);
    block.resize(bytes);
    EXPECT_EQ(ssm_context_create(block.data(), bytes, &options, &context), SSM_OK);
  }
  ~Context() { (void)ssm_context_destroy(context); }
  size_t arena_used() const {
    ssm_memory_usage usage{};
    usage.struct_size = sizeof usage;
    EXPECT_EQ(ssm_context_memory_usage(context, &usage), SSM_OK);
    return usage.arena_used;
  }
};

std::vector<std::byte> model_bytes(uint32_t points, uint32_t modes, uint64_t seed) {
  std::vector<std::byte> bytes;
  ssm::Diagnostics diag;
  EXPECT_EQ(ssm::model::serialize_model(ssm::model::testing::small_model(points, modes, seed),
                                        &bytes, diag),
            ssm::Status::kOk);
  return bytes;
}

TEST(ModelAbi, OpensInPlaceAndDescribesTheModel) {
  const auto bytes = model_bytes(12, 4, 1);
  size_t required = 0;
  ASSERT_EQ(ssm_model_memory_required(bytes.data(), bytes.size(), &required), SSM_OK);
  Context c(required);  // exactly what it says is enough
  ssm_model* model = nullptr;
  ASSERT_EQ(ssm_model_open(c.context, bytes.data(), bytes.size(), &model), SSM_OK)
      << ssm_last_error(c.context);
  EXPECT_LE(c.arena_used(), required);

  ssm_model_properties info{};
  info.struct_size = sizeof info;
  ASSERT_EQ(ssm_model_info(model, &info), SSM_OK);
  EXPECT_EQ(info.format_version, static_cast<uint32_t>(SSM_MODEL_FORMAT_VERSION));
  EXPECT_EQ(info.point_count, 12u);
  EXPECT_EQ(info.mode_count, 4u);
  EXPECT_EQ(info.triangle_count, 10u);
  EXPECT_EQ(info.landmark_count, 2u);
  EXPECT_EQ(info.region_count, 2u);
  EXPECT_EQ(info.metadata_count, 2u);
  EXPECT_EQ(info.training_shape_count, 5u);
  // No copies: the arrays are inside the caller's bytes.
  const auto* begin = reinterpret_cast<const unsigned char*>(bytes.data());
  for (const void* p :
       {static_cast<const void*>(info.mean), static_cast<const void*>(info.modes),
        static_cast<const void*>(info.variances), static_cast<const void*>(info.triangles)}) {
    EXPECT_GE(static_cast<const unsigned char*>(p), begin);
    EXPECT_LT(static_cast<const unsigned char*>(p), begin + bytes.size());
  }
  EXPECT_EQ(info.variances[0], 16.0f);
  EXPECT_EQ(info.variances[1], 4.0f);

  const char* key = nullptr;
  const char* value = nullptr;
  ASSERT_EQ(ssm_model_metadata(model, 0, &key, &value), SSM_OK);
  EXPECT_STREQ(key, "builder");
  EXPECT_STREQ(value, "model tests");
  EXPECT_EQ(ssm_model_metadata(model, 2, &key, &value), SSM_ERROR_NOT_FOUND);
  EXPECT_TRUE(contains(ssm_last_error(c.context), "index 2, but the model has 2 entries"));

  ssm_landmark landmark{};
  landmark.struct_size = sizeof landmark;
  ASSERT_EQ(ssm_model_landmark(model, 1, &landmark), SSM_OK);
  EXPECT_STREQ(landmark.name, "vertex");
  EXPECT_EQ(landmark.kind, SSM_LANDMARK_SURFACE_POINT);
  EXPECT_EQ(landmark.element, 0u);
  EXPECT_EQ(landmark.barycentric[2], 0.5f);
  landmark.struct_size = 4;
  EXPECT_EQ(ssm_model_landmark(model, 0, &landmark), SSM_ERROR_VERSION_MISMATCH);

  const char* name = nullptr;
  const uint32_t* vertices = nullptr;
  size_t count = 0;
  ASSERT_EQ(ssm_model_region(model, 1, &name, &vertices, &count), SSM_OK);
  EXPECT_STREQ(name, "right");
  ASSERT_EQ(count, 1u);
  EXPECT_EQ(vertices[0], 11u);
  EXPECT_EQ(ssm_model_region(model, 2, &name, &vertices, &count), SSM_ERROR_NOT_FOUND);

  ASSERT_EQ(ssm_model_close(model), SSM_OK);
  EXPECT_EQ(c.arena_used(), 0u);  // the last thing taken is given back
  EXPECT_EQ(ssm_model_close(model), SSM_ERROR_INVALID_HANDLE);
  EXPECT_TRUE(contains(ssm_last_error(nullptr), "model was closed"));
  EXPECT_EQ(ssm_model_info(model, &info), SSM_ERROR_INVALID_HANDLE);
}

TEST(ModelAbi, InstanceAndProjectionAllocateNothing) {
  const auto bytes = model_bytes(3000, 30, 2);
  Context c(size_t{8} << 20);
  ssm_model* model = nullptr;
  ASSERT_EQ(ssm_model_open(c.context, bytes.data(), bytes.size(), &model), SSM_OK)
      << ssm_last_error(c.context);
  std::vector<float> b(30);
  for (int k = 0; k < 30; ++k) {
    b[k] = 0.1f * static_cast<float>(k % 7) - 0.3f;
  }
  ssm_similarity transform = {1.2, {0, -1, 0, 1, 0, 0, 0, 0, 1}, {5, 6, 7}};
  std::vector<float> points(9000);
  std::vector<float> weights(30);
  ssm_project_options options;
  ASSERT_EQ(ssm_model_project_options_default(&options), SSM_OK);
  options.pose = SSM_POSE_SIMILARITY;
  ssm_projection projection{};
  projection.struct_size = sizeof projection;
  const uint32_t ids[] = {0, 10, 20, 30, 40, 50, 60, 70, 80, 90, 100, 110};
  std::vector<float> landmarks(3 * 12);

  ssm::test::AllocationCounter counter;
  ASSERT_EQ(ssm_model_instance(model, b.data(), b.size(), &transform, points.data(), points.size()),
            SSM_OK);
  ASSERT_EQ(ssm_model_project(model, points.data(), nullptr, 3000, &options, weights.data(),
                              weights.size(), &projection),
            SSM_OK)
      << ssm_last_error(c.context);
  for (int j = 0; j < 12; ++j) {
    std::memcpy(&landmarks[3 * j], &points[3 * ids[j]], 3 * sizeof(float));
  }
  ssm_project_options partial = options;
  partial.noise_variance = 0.01;
  ASSERT_EQ(ssm_model_project(model, landmarks.data(), ids, 12, &partial, weights.data(),
                              weights.size(), nullptr),
            SSM_OK)
      << ssm_last_error(c.context);
  EXPECT_EQ(
      ssm_model_project(model, landmarks.data(), ids, 12, nullptr, weights.data(), 29, nullptr),
      SSM_ERROR_BUFFER_TOO_SMALL);
  EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();

  // And the full projection found the instance's weights and pose.
  ASSERT_EQ(ssm_model_project(model, points.data(), nullptr, 3000, &options, weights.data(),
                              weights.size(), &projection),
            SSM_OK);
  for (int k = 0; k < 30; ++k) {
    EXPECT_NEAR(weights[k], b[k], 1e-3) << k;
  }
  EXPECT_NEAR(projection.transform.scale, 1.2, 1e-5);
  EXPECT_NEAR(projection.transform.rotation[1], -1.0, 1e-5);
  EXPECT_NEAR(projection.transform.translation[2], 7.0, 1e-3);
  EXPECT_EQ(projection.converged, 1u);
  EXPECT_LT(projection.rms_residual, 1e-3);
  EXPECT_EQ(ssm_model_close(model), SSM_OK);
}

TEST(ModelAbi, BadInputsGiveStatusesAndMessages) {
  auto bytes = model_bytes(10, 3, 3);
  Context c(1 << 20);
  ssm_model* model = reinterpret_cast<ssm_model*>(&c);  // must be reset to NULL
  EXPECT_EQ(ssm_model_open(nullptr, bytes.data(), bytes.size(), &model), SSM_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(ssm_model_open(c.context, nullptr, bytes.size(), &model), SSM_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(model, nullptr);
  EXPECT_TRUE(contains(ssm_last_error(c.context), "ssm_model_open: data is NULL"));
  EXPECT_EQ(ssm_model_open(c.context, bytes.data(), bytes.size(), nullptr),
            SSM_ERROR_NULL_ARGUMENT);

  auto corrupted = bytes;
  corrupted[500] ^= std::byte{0x10};
  EXPECT_EQ(ssm_model_open(c.context, corrupted.data(), corrupted.size(), &model),
            SSM_ERROR_CHECKSUM);
  EXPECT_TRUE(contains(ssm_last_error(c.context), "ssm_model_open: .ssm file: payload checksum"))
      << ssm_last_error(c.context);
  EXPECT_EQ(ssm_model_open(c.context, bytes.data(), bytes.size() - 1, &model), SSM_ERROR_MALFORMED);
  EXPECT_TRUE(contains(ssm_last_error(c.context), "truncated"));
  size_t required = 0;
  EXPECT_EQ(ssm_model_memory_required(corrupted.data(), corrupted.size(), &required),
            SSM_ERROR_CHECKSUM);
  EXPECT_TRUE(contains(ssm_last_error(nullptr), "ssm_model_memory_required"));
  EXPECT_EQ(ssm_model_memory_required(bytes.data(), bytes.size(), nullptr),
            SSM_ERROR_NULL_ARGUMENT);

  Context tiny(256);
  EXPECT_EQ(ssm_model_open(tiny.context, bytes.data(), bytes.size(), &model),
            SSM_ERROR_OUT_OF_MEMORY);
  EXPECT_TRUE(contains(ssm_last_error(tiny.context), "ssm_model_memory_required"))
      << ssm_last_error(tiny.context);
  EXPECT_EQ(tiny.arena_used(), 0u);

  ASSERT_EQ(ssm_model_open(c.context, bytes.data(), bytes.size(), &model), SSM_OK);
  std::vector<float> points(30);
  std::vector<float> weights(3);
  EXPECT_EQ(ssm_model_instance(model, nullptr, 2, nullptr, points.data(), 30),
            SSM_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(ssm_model_instance(model, nullptr, 0, nullptr, nullptr, 30), SSM_ERROR_NULL_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(c.context), "out_points is NULL"));
  EXPECT_EQ(ssm_model_instance(model, nullptr, 0, nullptr, points.data(), 29),
            SSM_ERROR_BUFFER_TOO_SMALL);
  EXPECT_TRUE(contains(ssm_last_error(c.context), "ssm_model_instance: the output holds 29"));
  const float nan_weight[] = {NAN};
  EXPECT_EQ(ssm_model_instance(model, nan_weight, 1, nullptr, points.data(), 30),
            SSM_ERROR_NON_FINITE);
  ssm_similarity mirror = {1, {-1, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 0, 0}};
  EXPECT_EQ(ssm_model_instance(model, nullptr, 0, &mirror, points.data(), 30),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(c.context), "ssm_model_instance: transform: rotation has"))
      << ssm_last_error(c.context);
  ssm_similarity nan_scale = {NAN, {1, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 0, 0}};
  EXPECT_EQ(ssm_model_instance(model, nullptr, 0, &nan_scale, points.data(), 30),
            SSM_ERROR_NON_FINITE);

  EXPECT_EQ(ssm_model_project(model, nullptr, nullptr, 10, nullptr, weights.data(), 3, nullptr),
            SSM_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(ssm_model_project(model, points.data(), nullptr, 10, nullptr, nullptr, 3, nullptr),
            SSM_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(
      ssm_model_project(model, points.data(), nullptr, 9, nullptr, weights.data(), 3, nullptr),
      SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(c.context), "point_count is 9, not the model's 10"));
  EXPECT_EQ(
      ssm_model_project(model, points.data(), nullptr, 0, nullptr, weights.data(), 3, nullptr),
      SSM_ERROR_INVALID_ARGUMENT);
  ssm_project_options options;
  ASSERT_EQ(ssm_model_project_options_default(&options), SSM_OK);
  options.struct_size = 3;
  EXPECT_EQ(
      ssm_model_project(model, points.data(), nullptr, 10, &options, weights.data(), 3, nullptr),
      SSM_ERROR_VERSION_MISMATCH);
  ssm_projection projection{};
  projection.struct_size = 8;
  EXPECT_EQ(
      ssm_model_project(model, points.data(), nullptr, 10, nullptr, weights.data(), 3, &projection),
      SSM_ERROR_VERSION_MISMATCH);
  EXPECT_EQ(ssm_model_project_options_default(nullptr), SSM_ERROR_NULL_ARGUMENT);

  EXPECT_EQ(ssm_model_info(model, nullptr), SSM_ERROR_NULL_ARGUMENT);
  ssm_model_properties info{};
  info.struct_size = 1;
  EXPECT_EQ(ssm_model_info(model, &info), SSM_ERROR_VERSION_MISMATCH);
  const char* key = nullptr;
  EXPECT_EQ(ssm_model_metadata(model, 0, &key, nullptr), SSM_ERROR_NULL_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(c.context), "out_value is NULL"));
  EXPECT_EQ(ssm_model_landmark(model, 0, nullptr), SSM_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(ssm_model_region(model, 0, nullptr, nullptr, nullptr), SSM_ERROR_NULL_ARGUMENT);

  // Not a model at all.
  std::vector<unsigned char> garbage(4096, 0x5a);
  auto* fake = reinterpret_cast<ssm_model*>(garbage.data());
  EXPECT_EQ(ssm_model_info(fake, &info), SSM_ERROR_INVALID_HANDLE);
  EXPECT_TRUE(contains(ssm_last_error(nullptr), "not an ssm_model"));
  EXPECT_EQ(ssm_model_close(nullptr), SSM_ERROR_NULL_ARGUMENT);

  // A model outliving its context is refused, not used.
  ASSERT_EQ(ssm_context_destroy(c.context), SSM_OK);
  EXPECT_EQ(ssm_model_instance(model, nullptr, 0, nullptr, points.data(), 30),
            SSM_ERROR_INVALID_HANDLE);
  EXPECT_TRUE(contains(ssm_last_error(nullptr), "context was destroyed"));
  c.context = nullptr;
}

// A finite but huge scale used to give OK with every coordinate infinite.
TEST(ModelAbi, AnInstanceThatOverflowsFloatIsRefused) {
  const auto bytes = model_bytes(12, 4, 3);
  size_t required = 0;
  ASSERT_EQ(ssm_model_memory_required(bytes.data(), bytes.size(), &required), SSM_OK);
  Context c(required);
  ssm_model* model = nullptr;
  ASSERT_EQ(ssm_model_open(c.context, bytes.data(), bytes.size(), &model), SSM_OK);
  ssm_similarity transform{};
  transform.scale = 1e300;
  transform.rotation[0] = transform.rotation[4] = transform.rotation[8] = 1;
  std::vector<float> points(36, 7.0f);
  EXPECT_EQ(ssm_model_instance(model, nullptr, 0, &transform, points.data(), points.size()),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(c.context), "overflows float32: the transform (scale 1e+300"))
      << ssm_last_error(c.context);
  for (float x : points) EXPECT_TRUE(std::isnan(x));
  transform.scale = 2;
  EXPECT_EQ(ssm_model_instance(model, nullptr, 0, &transform, points.data(), points.size()),
            SSM_OK);
  EXPECT_EQ(ssm_model_close(model), SSM_OK);
}

}  // namespace
