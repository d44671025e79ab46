// Handles through the C ABI: a closed, destroyed or re-used handle is always INVALID_HANDLE
// (never the new object in its slot, also across context destroy + re-create in one block);
// concurrent calls on one object are refused with BUSY, never answered wrongly; rays Embree
// cannot trace and instances outside the float range are refused by name.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "fit/head_model.h"
#include "ssm/ssm.h"
#include "support/analytic_meshes.h"

namespace {

bool contains(const char* text, const char* part) {
  return text != nullptr && std::strstr(text, part) != nullptr;
}

struct Block {
  std::vector<unsigned char> memory;
  ssm_context_options options;
  explicit Block(size_t arena_bytes, unsigned threads = 1) {
    ssm_context_options_default(&options);
    options.arena_bytes = arena_bytes;
    options.thread_count = threads;
    size_t bytes = 0;
    EXPECT_EQ(ssm_context_memory_required(&options, &bytes), SSM_OK);
    memory.resize(bytes);
  }
  ssm_context* create() {
    ssm_context* context = nullptr;
    EXPECT_EQ(ssm_context_create(memory.data(), memory.size(), &options, &context), SSM_OK)
        << ssm_last_error(nullptr);
    return context;
  }
};

uintptr_t slot_of(const void* handle) { return reinterpret_cast<uintptr_t>(handle) & 4095u; }

ssm_scene* make_scene(ssm_context* context, const ssm::test::SimpleMesh& mesh) {
  ssm_scene* scene = nullptr;
  EXPECT_EQ(ssm_scene_create(context, mesh.positions.data(), mesh.vertex_count(),
                             mesh.triangles.data(), mesh.triangle_count(), nullptr, &scene),
            SSM_OK)
      << ssm_last_error(context);
  return scene;
}

TEST(AbiHandles, ReusedModelSlotKeepsTheStaleHandleInvalid) {
  const auto head = ssm::fit::testing::head_model(true);
  size_t model_bytes = 0;
  ASSERT_EQ(ssm_model_memory_required(head.bytes.data(), head.bytes.size(), &model_bytes), SSM_OK);
  Block block(2 * model_bytes + (1u << 20));
  ssm_context* context = block.create();
  ssm_model* stale = nullptr;
  ASSERT_EQ(ssm_model_open(context, head.bytes.data(), head.bytes.size(), &stale), SSM_OK);
  ASSERT_EQ(ssm_model_close(stale), SSM_OK);
  // Open and close until a new model lands in the stale handle's slot (and arena space).
  ssm_model* fresh = nullptr;
  for (int i = 0; i < 10000; ++i) {
    ASSERT_EQ(ssm_model_open(context, head.bytes.data(), head.bytes.size(), &fresh), SSM_OK);
    if (slot_of(fresh) == slot_of(stale)) break;
    ASSERT_EQ(ssm_model_close(fresh), SSM_OK);
    fresh = nullptr;
  }
  ASSERT_NE(fresh, nullptr);
  ASSERT_NE(fresh, stale);
  ssm_model_properties info{};
  info.struct_size = sizeof info;
  EXPECT_EQ(ssm_model_info(stale, &info), SSM_ERROR_INVALID_HANDLE);
  EXPECT_TRUE(contains(ssm_last_error(nullptr), "ssm_model_info: model is stale"))
      << ssm_last_error(nullptr);
  // A stale close does not close the new model.
  EXPECT_EQ(ssm_model_close(stale), SSM_ERROR_INVALID_HANDLE);
  EXPECT_EQ(ssm_model_info(fresh, &info), SSM_OK);
  EXPECT_EQ(ssm_model_close(fresh), SSM_OK);
  EXPECT_EQ(ssm_model_close(fresh), SSM_ERROR_INVALID_HANDLE);
  EXPECT_TRUE(contains(ssm_last_error(nullptr), "model was closed")) << ssm_last_error(nullptr);
  EXPECT_EQ(ssm_context_destroy(context), SSM_OK);
}

TEST(AbiHandles, ReusedSceneSlotKeepsTheStaleHandleInvalid) {
  const auto mesh = ssm::test::icosphere(1);
  Block block(size_t{16} << 20);
  ssm_context* context = block.create();
  ssm_scene* stale = make_scene(context, mesh);
  ASSERT_EQ(ssm_scene_destroy(stale), SSM_OK);
  ssm_scene* fresh = nullptr;
  for (int i = 0; i < 10000; ++i) {
    fresh = make_scene(context, mesh);
    ASSERT_NE(fresh, nullptr);
    if (slot_of(fresh) == slot_of(stale)) break;
    ASSERT_EQ(ssm_scene_destroy(fresh), SSM_OK);
    fresh = nullptr;
  }
  ASSERT_NE(fresh, nullptr);
  ssm_scene_info info{};
  info.struct_size = sizeof info;
  EXPECT_EQ(ssm_scene_get_info(stale, &info), SSM_ERROR_INVALID_HANDLE);
  EXPECT_TRUE(contains(ssm_last_error(nullptr), "scene is stale")) << ssm_last_error(nullptr);
  EXPECT_EQ(ssm_scene_destroy(stale), SSM_ERROR_INVALID_HANDLE);
  EXPECT_EQ(ssm_scene_get_info(fresh, &info), SSM_OK);
  EXPECT_EQ(ssm_context_destroy(context), SSM_OK);
  EXPECT_EQ(ssm_scene_get_info(fresh, &info), SSM_ERROR_INVALID_HANDLE);
  EXPECT_TRUE(contains(ssm_last_error(nullptr), "scene's context was destroyed"))
      << ssm_last_error(nullptr);
}

TEST(AbiHandles, RecreatedContextInTheSameBlockDoesNotReviveOldHandles) {
  const auto head = ssm::fit::testing::head_model(true);
  const auto mesh = ssm::test::icosphere(1);
  Block block(size_t{32} << 20);
  ssm_context* first = block.create();
  // Not over a live context: its handles would act on the new one.
  ssm_context* over = nullptr;
  EXPECT_EQ(ssm_context_create(block.memory.data(), block.memory.size(), &block.options, &over),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(nullptr), "holds a live context"));
  ssm_model* old_model = nullptr;
  ASSERT_EQ(ssm_model_open(first, head.bytes.data(), head.bytes.size(), &old_model), SSM_OK);
  ssm_scene* old_scene = make_scene(first, mesh);
  ASSERT_EQ(ssm_context_destroy(first), SSM_OK);

  // The same block, the same layout: the new objects sit exactly where the old ones did.
  ssm_context* second = block.create();
  ssm_model* new_model = nullptr;
  ASSERT_EQ(ssm_model_open(second, head.bytes.data(), head.bytes.size(), &new_model), SSM_OK);
  ssm_scene* new_scene = make_scene(second, mesh);
  EXPECT_NE(first, second);
  EXPECT_NE(old_model, new_model);

  ssm_model_properties info{};
  info.struct_size = sizeof info;
  EXPECT_EQ(ssm_model_info(old_model, &info), SSM_ERROR_INVALID_HANDLE);
  EXPECT_TRUE(contains(ssm_last_error(nullptr), "model's context was destroyed"));
  EXPECT_EQ(ssm_model_close(old_model), SSM_ERROR_INVALID_HANDLE);
  ssm_scene_info scene_info{};
  scene_info.struct_size = sizeof scene_info;
  EXPECT_EQ(ssm_scene_get_info(old_scene, &scene_info), SSM_ERROR_INVALID_HANDLE);
  EXPECT_EQ(ssm_scene_destroy(old_scene), SSM_ERROR_INVALID_HANDLE);
  ssm_memory_usage usage{};
  usage.struct_size = sizeof usage;
  EXPECT_EQ(ssm_context_memory_usage(first, &usage), SSM_ERROR_INVALID_HANDLE);
  EXPECT_TRUE(contains(ssm_last_error(nullptr), "context was destroyed"));
  EXPECT_EQ(ssm_context_destroy(first), SSM_ERROR_INVALID_HANDLE);
  // None of that touched the new context's objects.
  EXPECT_EQ(ssm_model_info(new_model, &info), SSM_OK);
  EXPECT_EQ(ssm_scene_get_info(new_scene, &scene_info), SSM_OK);
  EXPECT_EQ(ssm_context_memory_usage(second, &usage), SSM_OK);
  EXPECT_GT(usage.arena_used, 0u);
  EXPECT_EQ(ssm_context_destroy(second), SSM_OK);
}

TEST(AbiHandles, MadeUpHandlesAreRefusedWithoutBeingRead) {
  // Values a careless caller might pass: never dereferenced, so none of them can crash.
  const uintptr_t values[] = {1, 8, 4096, 0xdeadbeef, uintptr_t{0x7fff12345678}, UINTPTR_MAX};
  for (const uintptr_t value : values) {
    ssm_model_properties info{};
    info.struct_size = sizeof info;
    EXPECT_EQ(ssm_model_info(reinterpret_cast<ssm_model*>(value), &info), SSM_ERROR_INVALID_HANDLE);
    EXPECT_TRUE(contains(ssm_last_error(nullptr), "model is not an ssm_model"));
    EXPECT_EQ(ssm_clear_error(reinterpret_cast<ssm_context*>(value)), SSM_ERROR_INVALID_HANDLE);
    EXPECT_TRUE(contains(ssm_last_error(nullptr), "context is not an ssm_context"));
    EXPECT_EQ(ssm_scene_destroy(reinterpret_cast<ssm_scene*>(value)), SSM_ERROR_INVALID_HANDLE);
    EXPECT_STREQ(ssm_last_error(reinterpret_cast<ssm_context*>(value)), ssm_last_error(nullptr));
  }
}

TEST(AbiHandles, HandleOfOneKindIsNotAnother) {
  const auto mesh = ssm::test::icosphere(1);
  Block block(size_t{16} << 20);
  ssm_context* context = block.create();
  ssm_scene* scene = make_scene(context, mesh);
  ssm_model_properties info{};
  info.struct_size = sizeof info;
  EXPECT_EQ(ssm_model_info(reinterpret_cast<ssm_model*>(scene), &info), SSM_ERROR_INVALID_HANDLE);
  EXPECT_EQ(ssm_model_close(reinterpret_cast<ssm_model*>(context)), SSM_ERROR_INVALID_HANDLE);
  EXPECT_EQ(ssm_context_destroy(reinterpret_cast<ssm_context*>(scene)), SSM_ERROR_INVALID_HANDLE);
  EXPECT_EQ(ssm_scene_destroy(scene), SSM_OK);
  EXPECT_EQ(ssm_context_destroy(context), SSM_OK);
}

// Many threads on one model: each call gives the single-threaded answer bit for bit, or BUSY.
TEST(AbiConcurrency, SharedTemplateModelIsExactOrBusy) {
  const auto head = ssm::fit::testing::head_model(true);
  size_t model_bytes = 0;
  ASSERT_EQ(ssm_model_memory_required(head.bytes.data(), head.bytes.size(), &model_bytes), SSM_OK);
  Block block(model_bytes + (1u << 20));
  ssm_context* context = block.create();
  ssm_model* model = nullptr;
  ASSERT_EQ(ssm_model_open(context, head.bytes.data(), head.bytes.size(), &model), SSM_OK);
  const uint32_t m = head.view.point_count;
  const uint32_t d = head.view.mode_count;
  constexpr int kInputs = 4;
  const double skins[kInputs][3] = {{127, 152, 84}, {120, 140, 80}, {133, 160, 88}, {125, 150, 86}};
  std::vector<std::vector<float>> expected(kInputs, std::vector<float>(3 * size_t{m}));
  for (int k = 0; k < kInputs; ++k) {
    std::vector<float> weights(d);
    ASSERT_EQ(
        ssm_template_from_measurements(model, skins[k], nullptr, weights.data(), d,
                                       expected[k].data(), expected[k].size(), nullptr, 0, nullptr),
        SSM_OK)
        << ssm_last_error(context);
  }
  constexpr int kThreads = 8;
  constexpr int kCalls = 200;
  std::atomic<int> exact{0}, busy{0}, wrong{0}, other{0};
  std::atomic<bool> busy_message_ok{true};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      std::vector<float> weights(d), vertices(3 * size_t{m});
      for (int call = 0; call < kCalls; ++call) {
        const int k = (t + call) % kInputs;
        const ssm_status status =
            ssm_template_from_measurements(model, skins[k], nullptr, weights.data(), d,
                                           vertices.data(), vertices.size(), nullptr, 0, nullptr);
        if (status == SSM_ERROR_BUSY) {
          ++busy;
          if (!contains(ssm_last_error(nullptr),
                        "ssm_template_from_measurements: model is in use by another call")) {
            busy_message_ok = false;
          }
        } else if (status != SSM_OK) {
          ++other;
        } else if (std::memcmp(vertices.data(), expected[k].data(),
                               vertices.size() * sizeof(float)) == 0) {
          ++exact;
        } else {
          ++wrong;
        }
      }
    });
  }
  for (auto& thread : threads) thread.join();
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_EQ(other.load(), 0);
  EXPECT_EQ(exact + busy, kThreads * kCalls);
  EXPECT_GT(exact.load(), 0);
  EXPECT_TRUE(busy_message_ok.load());
  // The guard is released after every call: the model works single-threaded again.
  std::vector<float> weights(d), vertices(3 * size_t{m});
  EXPECT_EQ(ssm_template_from_measurements(model, skins[0], nullptr, weights.data(), d,
                                           vertices.data(), vertices.size(), nullptr, 0, nullptr),
            SSM_OK);
  EXPECT_EQ(ssm_model_close(model), SSM_OK);
  EXPECT_EQ(ssm_context_destroy(context), SSM_OK);
}

// Queries of one scene, and calls that change the context while they run.
TEST(AbiConcurrency, SharedSceneQueriesAreExactOrBusy) {
  const auto mesh = ssm::test::icosphere(3);
  Block block(size_t{32} << 20, 2);
  ssm_context* context = block.create();
  ssm_scene* scene = make_scene(context, mesh);
  constexpr size_t kRays = 2000;
  std::vector<float> origins(3 * kRays), directions(3 * kRays);
  for (size_t i = 0; i < kRays; ++i) {
    const double a = 0.01 * static_cast<double>(i);
    origins[3 * i] = static_cast<float>(3 * std::cos(a));
    origins[3 * i + 1] = static_cast<float>(3 * std::sin(a));
    origins[3 * i + 2] = static_cast<float>(0.001 * static_cast<double>(i) - 1);
    for (int k = 0; k < 3; ++k) directions[3 * i + k] = -origins[3 * i + k];
  }
  std::vector<float> expected(kRays);
  ASSERT_EQ(ssm_scene_first_hits(scene, origins.data(), directions.data(), kRays, INFINITY,
                                 expected.data(), nullptr, nullptr, nullptr),
            SSM_OK);
  std::atomic<int> exact{0}, busy{0}, wrong{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 6; ++t) {
    threads.emplace_back([&, t] {
      std::vector<float> hits(kRays);
      for (int call = 0; call < 60; ++call) {
        ssm_status status;
        if (t == 5 && call % 4 == 0) {
          // A context-changing call: refused while any query of the context runs.
          ssm_model* model = nullptr;
          status = ssm_model_open(context, "x", 1, &model);
          if (status == SSM_ERROR_BUSY)
            ++busy;
          else if (status != SSM_ERROR_MALFORMED && status != SSM_ERROR_BUFFER_TOO_SMALL)
            ++wrong;
          continue;
        }
        status = ssm_scene_first_hits(scene, origins.data(), directions.data(), kRays, INFINITY,
                                      hits.data(), nullptr, nullptr, nullptr);
        if (status == SSM_ERROR_BUSY) {
          ++busy;
        } else if (status == SSM_OK &&
                   std::memcmp(hits.data(), expected.data(), kRays * sizeof(float)) == 0) {
          ++exact;
        } else {
          ++wrong;
        }
      }
    });
  }
  for (auto& thread : threads) thread.join();
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_GT(exact.load(), 0);
  EXPECT_EQ(ssm_context_destroy(context), SSM_OK);
}

// Rays Embree cannot trace (a component beyond its +-1.844e18) are refused by name instead of
// aborting the process in Embree's assertion.
TEST(AbiRays, HugeRayComponentsAreRefusedNotTraced) {
  const auto mesh = ssm::test::icosphere(2);
  Block block(size_t{16} << 20);
  ssm_context* context = block.create();
  ssm_scene* scene = make_scene(context, mesh);
  float t = 0;
  uint32_t triangle = 0;
  const float origin[3] = {0, 0, 3};
  const float huge_direction[3] = {0, 0, -2e18f};
  EXPECT_EQ(ssm_scene_first_hits(scene, origin, huge_direction, 1, INFINITY, &t, &triangle, nullptr,
                                 nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(context),
                       "ssm_scene_first_hits: ray 0 direction z is -2e+18, outside +-1e+18"))
      << ssm_last_error(context);
  // Named by index in a batch.
  const float origins[6] = {0, 0, 3, 2e18f, 0, 3};
  const float directions[6] = {0, 0, -1, 0, 0, -1};
  float ts[2];
  EXPECT_EQ(
      ssm_scene_first_hits(scene, origins, directions, 2, INFINITY, ts, nullptr, nullptr, nullptr),
      SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(context), "ray 1 origin x is 2e+18"))
      << ssm_last_error(context);
  float thickness[2];
  EXPECT_EQ(ssm_scene_thickness(scene, origins, directions, 2, thickness, nullptr, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(context), "ssm_scene_thickness: ray 1 origin x"));
  size_t count = 7;
  float all_t[8];
  EXPECT_EQ(ssm_scene_all_hits(scene, origin, huge_direction, all_t, nullptr, 8, &count),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(count, 0u);
  const float huge_origin[3] = {0, 0, -1.9e18f};
  const float down[3] = {0, 0, 1};
  EXPECT_EQ(ssm_scene_all_hits(scene, huge_origin, down, all_t, nullptr, 8, &count),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(context), "ssm_scene_all_hits: ray 0 origin z"));
  // At the bound: traced, and answered exactly.
  const float far_origin[3] = {0, 0, 1e18f};
  const float far_direction[3] = {0, 0, -1e18f};
  ASSERT_EQ(ssm_scene_first_hits(scene, far_origin, far_direction, 1, INFINITY, &t, &triangle,
                                 nullptr, nullptr),
            SSM_OK)
      << ssm_last_error(context);
  // Non-finite stays NON_FINITE; a tiny direction is fine for thickness (normalised in double).
  const float nan_direction[3] = {0, NAN, -1};
  EXPECT_EQ(ssm_scene_first_hits(scene, origin, nan_direction, 1, INFINITY, &t, nullptr, nullptr,
                                 nullptr),
            SSM_ERROR_NON_FINITE);
  EXPECT_TRUE(contains(ssm_last_error(context), "ray 0 direction y is not finite"));
  const float tiny[3] = {0, 0, -1e-30f};
  ASSERT_EQ(ssm_scene_thickness(scene, origin, tiny, 1, thickness, nullptr, nullptr), SSM_OK)
      << ssm_last_error(context);
  const float unit[3] = {0, 0, -1};
  float unit_thickness = 0;
  ASSERT_EQ(ssm_scene_thickness(scene, origin, unit, 1, &unit_thickness, nullptr, nullptr), SSM_OK);
  EXPECT_EQ(thickness[0], unit_thickness);
  EXPECT_GT(unit_thickness, 1.9f);
  EXPECT_EQ(ssm_context_destroy(context), SSM_OK);
}

TEST(AbiRays, SceneVerticesBeyondEmbreeRangeAreRefused) {
  auto mesh = ssm::test::icosphere(1);
  mesh.positions[3 * 5 + 1] = 3e18f;
  Block block(size_t{16} << 20);
  ssm_context* context = block.create();
  ssm_scene* scene = nullptr;
  EXPECT_EQ(ssm_scene_create(context, mesh.positions.data(), mesh.vertex_count(),
                             mesh.triangles.data(), mesh.triangle_count(), nullptr, &scene),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(context), "vertex 5 coordinate y is 3e+18"))
      << ssm_last_error(context);
  EXPECT_EQ(ssm_context_destroy(context), SSM_OK);
}

TEST(AbiInstance, InstanceOutsideTheFloatRangeIsRefused) {
  const auto head = ssm::fit::testing::head_model(true);
  size_t model_bytes = 0;
  ASSERT_EQ(ssm_model_memory_required(head.bytes.data(), head.bytes.size(), &model_bytes), SSM_OK);
  Block block(model_bytes + (1u << 20));
  ssm_context* context = block.create();
  ssm_model* model = nullptr;
  ASSERT_EQ(ssm_model_open(context, head.bytes.data(), head.bytes.size(), &model), SSM_OK);
  const size_t floats = 3 * size_t{head.view.point_count};
  std::vector<float> points(floats);
  ssm_similarity transform = {1e300, {1, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 0, 0}};
  EXPECT_EQ(ssm_model_instance(model, nullptr, 0, &transform, points.data(), floats),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(context), "scale 1e+300"));
  EXPECT_TRUE(contains(ssm_last_error(context), "outside the float range"));
  for (const float value : points) EXPECT_TRUE(std::isnan(value));
  transform.scale = 1;
  transform.translation[1] = 1e300;
  EXPECT_EQ(ssm_model_instance(model, nullptr, 0, &transform, points.data(), floats),
            SSM_ERROR_INVALID_ARGUMENT);
  transform.translation[1] = 0;
  transform.scale = 2;
  ASSERT_EQ(ssm_model_instance(model, nullptr, 0, &transform, points.data(), floats), SSM_OK);
  for (const float value : points) EXPECT_TRUE(std::isfinite(value));
  EXPECT_EQ(ssm_context_destroy(context), SSM_OK);
}

}  // namespace
