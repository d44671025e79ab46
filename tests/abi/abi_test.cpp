// The C ABI from C++ through ssm.hpp, and the fixed-memory promise: context calls never touch
// the heap (they run inside the caller's block).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "fit/head_model.h"
#include "model/model_file.h"
#include "ssm/ssm.h"
#include "ssm/ssm.hpp"
#include "support/alloc_counter.h"
#include "support/analytic_meshes.h"

namespace {

TEST(AbiContext, WrapperCreatesAndReportsErrors) {
  ssm_context_options options = ssm::api::context_options();
  options.arena_bytes = 1 << 20;
  ssm::api::Context context = ssm::api::Context::create(&options);
  ASSERT_TRUE(context.ok()) << context.error();
  EXPECT_EQ(context.status(), SSM_OK);
  ssm_memory_usage usage{};
  usage.struct_size = sizeof usage;
  ASSERT_EQ(ssm_context_memory_usage(context.get(), &usage), SSM_OK);
  EXPECT_EQ(usage.arena_capacity, size_t{1} << 20);

  ssm::api::Context moved = std::move(context);
  EXPECT_FALSE(context.ok());
  EXPECT_TRUE(moved.ok());

  options.struct_size = 1;
  ssm::api::Context failed = ssm::api::Context::create(&options);
  EXPECT_FALSE(failed.ok());
  EXPECT_EQ(failed.status(), SSM_ERROR_VERSION_MISMATCH);
  EXPECT_NE(std::string(failed.error()).find("struct_size is 1"), std::string::npos);
}

TEST(AbiContext, CreateQueryDestroyAllocateNothing) {
  ssm_context_options options;
  ASSERT_EQ(ssm_context_options_default(&options), SSM_OK);
  options.arena_bytes = 4096;
  size_t bytes = 0;
  ASSERT_EQ(ssm_context_memory_required(&options, &bytes), SSM_OK);
  std::vector<unsigned char> block(bytes + 3);

  ssm::test::AllocationCounter counter;
  for (int round = 0; round < 1000; ++round) {
    ssm_context* context = nullptr;
    // An odd offset: any block alignment must work.
    ASSERT_EQ(ssm_context_create(block.data() + 3, bytes, &options, &context), SSM_OK);
    ssm_memory_usage usage{};
    usage.struct_size = sizeof usage;
    ASSERT_EQ(ssm_context_memory_usage(context, &usage), SSM_OK);
    ASSERT_EQ(ssm_context_memory_usage(context, nullptr), SSM_ERROR_NULL_ARGUMENT);
    ASSERT_NE(ssm_last_error(context)[0], '\0');
    ASSERT_EQ(ssm_clear_error(context), SSM_OK);
    uint32_t crc = 0;
    ASSERT_EQ(ssm_crc32c(block.data(), 64, 0, &crc), SSM_OK);
    ASSERT_EQ(ssm_context_destroy(context), SSM_OK);
    ASSERT_EQ(ssm_context_destroy(context), SSM_ERROR_INVALID_HANDLE);
  }
  EXPECT_EQ(counter.allocations(), 0u);
}

TEST(AbiContext, TooSmallBlocksAreRefusedWithAMessage) {
  size_t bytes = 0;
  ASSERT_EQ(ssm_context_memory_required(nullptr, &bytes), SSM_OK);
  std::vector<unsigned char> block(4096);
  for (size_t size : {size_t{0}, size_t{1}, size_t{100}, size_t{4096}}) {
    ssm_context* context = reinterpret_cast<ssm_context*>(&size);  // must be reset to NULL
    EXPECT_EQ(ssm_context_create(block.data(), size, nullptr, &context),
              SSM_ERROR_BUFFER_TOO_SMALL);
    EXPECT_EQ(context, nullptr);
    const std::string message = ssm_last_error(nullptr);
    EXPECT_NE(message.find(std::to_string(size) + " bytes"), std::string::npos) << message;
    EXPECT_NE(message.find(std::to_string(bytes)), std::string::npos) << message;
  }
}

TEST(AbiContext, OlderOptionsStructSizesAreAcceptedNewerRefused) {
  ssm_context_options options;
  ASSERT_EQ(ssm_context_options_default(&options), SSM_OK);
  size_t bytes = 0;
  options.struct_size = sizeof options + 8;
  EXPECT_EQ(ssm_context_memory_required(&options, &bytes), SSM_ERROR_VERSION_MISMATCH);
  EXPECT_NE(std::string(ssm_last_error(nullptr)).find("accepts"), std::string::npos);
  options.arena_bytes = SIZE_MAX;
  options.struct_size = sizeof options;
  EXPECT_EQ(ssm_context_memory_required(&options, &bytes), SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(ssm_last_error(nullptr)).find("arena_bytes"), std::string::npos);
}

TEST(AbiContext, LogCallbackReceivesMessages) {
  std::vector<std::string> messages;
  ssm_context_options options = ssm::api::context_options();
  options.arena_bytes = 0;
  options.log_level = SSM_LOG_DEBUG;
  options.log_user = &messages;
  options.log_callback = [](void* user, ssm_log_level, const char* message) {
    static_cast<std::vector<std::string>*>(user)->push_back(message);
  };
  {
    ssm::api::Context context = ssm::api::Context::create(&options);
    ASSERT_TRUE(context.ok());
    EXPECT_EQ(ssm_context_memory_usage(context.get(), nullptr), SSM_ERROR_NULL_ARGUMENT);
  }
  ASSERT_EQ(messages.size(), 3u);
  EXPECT_NE(messages[0].find("ssm_context_create"), std::string::npos);
  EXPECT_NE(messages[1].find("out_usage is NULL"), std::string::npos);
  EXPECT_NE(messages[2].find("ssm_context_destroy"), std::string::npos);
}

TEST(AbiStatus, TableMatchesHeaderEnumerators) {
  // Parse the header's enum: each "SSM_X = n," line must be what ssm_status_name(n) returns.
  std::FILE* header = std::fopen(SSM_SOURCE_DIR "/include/ssm/ssm.h", "r");
  ASSERT_NE(header, nullptr);
  char line[512];
  int matched = 0;
  bool in_status_enum = false;
  while (std::fgets(line, sizeof line, header) != nullptr) {
    if (std::strstr(line, "typedef enum ssm_status {") != nullptr) in_status_enum = true;
    if (std::strstr(line, "} ssm_status;") != nullptr) in_status_enum = false;
    char name[128];
    int value = -1;
    if (in_status_enum && std::sscanf(line, " %127[A-Z_] = %d,", name, &value) == 2 &&
        std::strcmp(name, "SSM_STATUS_COUNT") != 0) {
      EXPECT_STREQ(ssm_status_name(static_cast<ssm_status>(value)), name);
      ++matched;
    }
  }
  std::fclose(header);
  EXPECT_EQ(matched, SSM_STATUS_COUNT);
}

}  // namespace

namespace {

TEST(AbiCppWrapper, ModelOpensInItsOwnContextAndLooksUpByName) {
  ssm::fit::testing::HeadModel head = ssm::fit::testing::head_model(true);
  head.contents.regions.push_back({"front", {0, 5, 9}});
  std::vector<std::byte> bytes;
  ssm::Diagnostics diag;
  ASSERT_EQ(ssm::model::serialize_model(head.contents, &bytes, diag), ssm::Status::kOk);

  // Odd storage: the wrapper copies into aligned memory of its own.
  std::vector<unsigned char> unaligned(bytes.size() + 1);
  std::memcpy(unaligned.data() + 1, bytes.data(), bytes.size());
  const ssm_model_open_options fit = ssm::api::model_open_options();
  ssm::api::Model model = ssm::api::Model::open(unaligned.data() + 1, bytes.size(), &fit);
  ASSERT_TRUE(model.ok()) << model.error();
  EXPECT_EQ(model.info().point_count, head.contents.point_count);
  EXPECT_EQ(model.info().region_count, 1u);
  uint32_t index = 99;
  ASSERT_EQ(model.find_landmark("nasion", &index), SSM_OK);
  EXPECT_EQ(index, 2u);
  EXPECT_EQ(model.find_landmark("glabella", &index), SSM_ERROR_NOT_FOUND);
  EXPECT_NE(std::string(model.error()).find("no landmark named \"glabella\""), std::string::npos)
      << model.error();
  std::vector<uint8_t> mask(model.info().point_count, 0);
  ASSERT_EQ(model.add_region("front", mask.data(), mask.size()), SSM_OK);
  EXPECT_EQ(std::count(mask.begin(), mask.end(), 1), 3);
  EXPECT_EQ(mask[5], 1);
  EXPECT_EQ(model.add_region("back", mask.data(), mask.size()), SSM_ERROR_NOT_FOUND);
  EXPECT_EQ(model.add_region("front", mask.data(), 2), SSM_ERROR_BUFFER_TOO_SMALL);

  // The model works: an instance through the handle. Then it moves, and closes once.
  std::vector<float> points(3 * size_t{model.info().point_count});
  ASSERT_EQ(ssm_model_instance(model.get(), nullptr, 0, nullptr, points.data(), points.size()),
            SSM_OK);
  EXPECT_EQ(points[0], head.contents.mean[0]);
  ssm::api::Model moved = std::move(model);
  EXPECT_FALSE(model.ok());
  ASSERT_TRUE(moved.ok());

  // A scene in the model's context.
  const ssm::test::SimpleMesh sphere = ssm::test::icosphere(1);
  ssm::api::Scene scene =
      ssm::api::Scene::create(moved.context(), sphere.positions.data(), sphere.vertex_count(),
                              sphere.triangles.data(), sphere.triangle_count());
  ssm::api::Scene no_scene = ssm::api::Scene::create(moved.context(), nullptr, 0, nullptr, 0);
  EXPECT_FALSE(no_scene.ok());
  EXPECT_EQ(no_scene.status(), SSM_ERROR_NULL_ARGUMENT) << no_scene.error();
  // The model's context was sized for the model alone: a scene needs its own arena room.
  EXPECT_FALSE(scene.ok());
  EXPECT_EQ(scene.status(), SSM_ERROR_OUT_OF_MEMORY) << scene.error();

  // Bad bytes: the status and the reason, no handle.
  std::vector<unsigned char> garbage(256, 0x5a);
  ssm::api::Model bad = ssm::api::Model::open(garbage.data(), garbage.size(), nullptr);
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.status(), SSM_ERROR_MALFORMED);
  EXPECT_NE(std::string(bad.error()).find("magic"), std::string::npos) << bad.error();
}

TEST(AbiCppWrapper, SceneInACallersContext) {
  ssm_context_options options = ssm::api::context_options();
  options.arena_bytes = size_t{4} << 20;
  ssm::api::Context context = ssm::api::Context::create(&options);
  ASSERT_TRUE(context.ok()) << context.error();
  const ssm::test::SimpleMesh sphere = ssm::test::icosphere(2, 10.0);
  ssm::api::Scene scene =
      ssm::api::Scene::create(context.get(), sphere.positions.data(), sphere.vertex_count(),
                              sphere.triangles.data(), sphere.triangle_count());
  ASSERT_TRUE(scene.ok()) << scene.error();
  const float far[3] = {0, 0, 30};
  float closest[3];
  ASSERT_EQ(ssm_scene_closest_points(scene.get(), far, 1, INFINITY, 0, closest, nullptr, nullptr,
                                     nullptr),
            SSM_OK);
  EXPECT_NEAR(closest[2], 10.0f, 0.2f);
  ssm::api::Scene moved = std::move(scene);
  EXPECT_FALSE(scene.ok());
  moved.reset();
  EXPECT_FALSE(moved.ok());
  ssm_memory_usage usage{};
  usage.struct_size = sizeof usage;
  ASSERT_EQ(ssm_context_memory_usage(context.get(), &usage), SSM_OK);
  EXPECT_EQ(usage.arena_used, 0u) << "the destroyed scene gave its arena back";
}

}  // namespace
