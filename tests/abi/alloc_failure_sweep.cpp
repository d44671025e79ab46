// The allocation-failure sweep: every create/open/build of the C ABI (and ssm_surface_distance,
// which takes scratch from the arena) is run once counting its allocations (arena allocations,
// Embree's through the device memory monitor, the handle-table slot), then once for each k with
// the k-th of them failing. Each run must end in SSM_ERROR_OUT_OF_MEMORY with a message, leave
// the arena where it was and the context usable (the same call then succeeds); under ASan/LSan
// nothing may leak.
//
// Its own program (not ssm-tests): it links the C ABI statically, so that arming the injection
// counter of core/arena.h reaches the ABI's allocations (libssm.so's copy cannot be armed).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "core/arena.h"
#include "fit/head_model.h"
#include "ssm/ssm.h"
#include "support/analytic_meshes.h"

namespace {

struct Block {
  std::vector<unsigned char> memory;
  ssm_context_options options;
  explicit Block(size_t arena_bytes) {
    ssm_context_options_default(&options);
    options.arena_bytes = arena_bytes;
    options.thread_count = 1;  // Embree's allocations in a fixed order
    size_t bytes = 0;
    EXPECT_EQ(ssm_context_memory_required(&options, &bytes), SSM_OK);
    memory.resize(bytes);
  }
};

size_t arena_used(ssm_context* context) {
  ssm_memory_usage usage{};
  usage.struct_size = sizeof usage;
  EXPECT_EQ(ssm_context_memory_usage(context, &usage), SSM_OK);
  return usage.arena_used;
}

// A call under test in a prepared context: `run` makes the object (returning its status),
// `undo` releases it after a success.
struct Subject {
  std::string name;
  std::function<void(ssm_context*)> prepare;  // before counting (e.g. a first scene)
  std::function<ssm_status(ssm_context*)> run;
  std::function<void()> undo;
};

// Returns the number of injection points (allocations of one successful call).
size_t sweep(Block& block, const Subject& subject) {
  size_t points = 0;
  {
    ssm_context* context = nullptr;
    EXPECT_EQ(
        ssm_context_create(block.memory.data(), block.memory.size(), &block.options, &context),
        SSM_OK);
    subject.prepare(context);
    ssm::fault::arm(0);
    const ssm_status status = subject.run(context);
    points = ssm::fault::disarm();
    EXPECT_EQ(status, SSM_OK) << subject.name << ": " << ssm_last_error(context);
    if (status == SSM_OK) subject.undo();
    EXPECT_EQ(ssm_context_destroy(context), SSM_OK);
  }
  EXPECT_GT(points, 0u) << subject.name;
  for (size_t k = 1; k <= points; ++k) {
    ssm_context* context = nullptr;
    if (ssm_context_create(block.memory.data(), block.memory.size(), &block.options, &context) !=
        SSM_OK) {
      ADD_FAILURE() << ssm_last_error(nullptr);
      return points;
    }
    subject.prepare(context);
    const size_t before = arena_used(context);
    ssm::fault::arm(k);
    const ssm_status status = subject.run(context);
    const size_t counted = ssm::fault::disarm();
    EXPECT_EQ(status, SSM_ERROR_OUT_OF_MEMORY)
        << subject.name << ", allocation " << k << " of " << points
        << " failed: " << ssm_status_name(status) << " " << ssm_last_error(context);
    if (status == SSM_OK) subject.undo();
    EXPECT_GE(counted, k) << subject.name;
    EXPECT_NE(std::strlen(ssm_last_error(context)) + std::strlen(ssm_last_error(nullptr)), 0u);
    EXPECT_EQ(arena_used(context), before) << subject.name << ", allocation " << k;
    // The context is still usable: the same call now succeeds.
    const ssm_status again = subject.run(context);
    EXPECT_EQ(again, SSM_OK) << subject.name << " after failing allocation " << k << ": "
                             << ssm_last_error(context);
    if (again == SSM_OK) subject.undo();
    EXPECT_EQ(ssm_context_destroy(context), SSM_OK);
  }
  std::printf("[ sweep   ] %s: %zu injection points\n", subject.name.c_str(), points);
  return points;
}

const ssm::fit::testing::HeadModel& head() {
  static const auto model = ssm::fit::testing::head_model(true);
  return model;
}

TEST(AllocationFailure, ContextCreate) {
  Block block(size_t{1} << 20);
  size_t points = 0;
  {
    ssm::fault::arm(0);
    ssm_context* context = nullptr;
    ASSERT_EQ(
        ssm_context_create(block.memory.data(), block.memory.size(), &block.options, &context),
        SSM_OK);
    points = ssm::fault::disarm();
    ASSERT_EQ(ssm_context_destroy(context), SSM_OK);
  }
  ASSERT_GT(points, 0u);
  for (size_t k = 1; k <= points; ++k) {
    ssm_context* context = nullptr;
    ssm::fault::arm(k);
    const ssm_status status =
        ssm_context_create(block.memory.data(), block.memory.size(), &block.options, &context);
    ssm::fault::disarm();
    EXPECT_EQ(status, SSM_ERROR_OUT_OF_MEMORY)
        << "allocation " << k << ": " << ssm_last_error(nullptr);
    EXPECT_EQ(context, nullptr);
    EXPECT_NE(std::strstr(ssm_last_error(nullptr), "ssm_context_create"), nullptr);
    // The block is still good for a context.
    ASSERT_EQ(
        ssm_context_create(block.memory.data(), block.memory.size(), &block.options, &context),
        SSM_OK);
    ASSERT_EQ(ssm_context_destroy(context), SSM_OK);
  }
  std::printf("[ sweep   ] ssm_context_create: %zu injection points\n", points);
}

TEST(AllocationFailure, ModelOpen) {
  Block block(size_t{64} << 20);
  ssm_model* model = nullptr;
  sweep(block, {"ssm_model_open", [](ssm_context*) {},
                [&](ssm_context* c) {
                  return ssm_model_open(c, head().bytes.data(), head().bytes.size(), &model);
                },
                [&] { EXPECT_EQ(ssm_model_close(model), SSM_OK); }});
}

TEST(AllocationFailure, ModelOpenWithFitCapacity) {
  Block block(size_t{128} << 20);
  ssm_model* model = nullptr;
  sweep(block, {"ssm_model_open_with_options (fit capacity)", [](ssm_context*) {},
                [&](ssm_context* c) {
                  ssm_model_open_options options;
                  ssm_model_open_options_default(&options);
                  options.max_fit_points = 5000;
                  options.max_fit_triangles = 10000;
                  return ssm_model_open_with_options(c, head().bytes.data(), head().bytes.size(),
                                                     &options, &model);
                },
                [&] { EXPECT_EQ(ssm_model_close(model), SSM_OK); }});
}

ssm_status create_scene(ssm_context* c, const ssm::test::SimpleMesh& mesh, ssm_scene** out) {
  return ssm_scene_create(c, mesh.positions.data(), mesh.vertex_count(), mesh.triangles.data(),
                          mesh.triangle_count(), nullptr, out);
}

TEST(AllocationFailure, SceneCreateWithNewDevice) {
  const auto mesh = ssm::test::icosphere(2);
  Block block(size_t{16} << 20);
  ssm_scene* scene = nullptr;
  sweep(block, {"ssm_scene_create (first scene: the device starts)", [](ssm_context*) {},
                [&](ssm_context* c) { return create_scene(c, mesh, &scene); },
                [&] { EXPECT_EQ(ssm_scene_destroy(scene), SSM_OK); }});
}

TEST(AllocationFailure, SceneCreate) {
  const auto mesh = ssm::test::icosphere(3);
  const auto first = ssm::test::icosphere(1);
  Block block(size_t{32} << 20);
  ssm_scene* scene = nullptr;
  sweep(block, {"ssm_scene_create (next scene)",
                [&](ssm_context* c) {
                  ssm_scene* s = nullptr;
                  ASSERT_EQ(create_scene(c, first, &s), SSM_OK);
                },
                [&](ssm_context* c) { return create_scene(c, mesh, &scene); },
                [&] { EXPECT_EQ(ssm_scene_destroy(scene), SSM_OK); }});
}

TEST(AllocationFailure, SurfaceDistance) {
  const auto mesh_a = ssm::test::icosphere(2);
  const auto mesh_b = ssm::test::icosphere(2, 1.1);
  Block block(size_t{32} << 20);
  ssm_scene* a = nullptr;
  ssm_scene* b = nullptr;
  sweep(block, {"ssm_surface_distance (arena scratch)",
                [&](ssm_context* c) {
                  ASSERT_EQ(create_scene(c, mesh_a, &a), SSM_OK);
                  ASSERT_EQ(create_scene(c, mesh_b, &b), SSM_OK);
                },
                [&](ssm_context*) {
                  ssm_surface_distance_report report{};
                  report.struct_size = sizeof report;
                  return ssm_surface_distance(a, b, nullptr, nullptr, nullptr, nullptr, &report);
                },
                [] {}});
}

}  // namespace
