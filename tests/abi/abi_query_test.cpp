// The query engine through the C ABI: results agree with the C++ oracle, and after
// ssm_scene_create no query call touches the heap (1e5 calls, counted).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "ssm/ssm.h"
#include "ssm/ssm.hpp"
#include "support/alloc_counter.h"
#include "support/analytic_meshes.h"

namespace {

struct SceneFixture {
  explicit SceneFixture(const ssm::test::SimpleMesh& mesh, unsigned threads = 2) {
    ssm_context_options options = ssm::api::context_options();
    options.arena_bytes = size_t{128} << 20;
    options.thread_count = threads;
    context = ssm::api::Context::create(&options);
    EXPECT_TRUE(context.ok()) << context.error();
    EXPECT_EQ(ssm_scene_create(context.get(), mesh.positions.data(), mesh.vertex_count(),
                               mesh.triangles.data(), mesh.triangle_count(), nullptr, &scene),
              SSM_OK)
        << context.error();
  }
  ssm::api::Context context;
  ssm_scene* scene = nullptr;
};

TEST(AbiQuery, QueriesAllocateNothingAfterCreate) {
  const auto mesh = ssm::test::icosphere(4);
  SceneFixture f(mesh);
  const auto other_mesh = ssm::test::icosphere(3, 1.2);
  ssm_scene* other = nullptr;
  ASSERT_EQ(
      ssm_scene_create(f.context.get(), other_mesh.positions.data(), other_mesh.vertex_count(),
                       other_mesh.triangles.data(), other_mesh.triangle_count(), nullptr, &other),
      SSM_OK);
  const size_t n = 100000;
  std::mt19937 rng(2);
  std::normal_distribution<float> normal;
  std::vector<float> points(3 * n), origins(3 * n), directions(3 * n);
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) points[3 * i + k] = normal(rng);
    const float r =
        std::sqrt(points[3 * i] * points[3 * i] + points[3 * i + 1] * points[3 * i + 1] +
                  points[3 * i + 2] * points[3 * i + 2]);
    for (int k = 0; k < 3; ++k) {
      origins[3 * i + k] = 3 * points[3 * i + k] / r;  // on the sphere of radius 3
      directions[3 * i + k] = -points[3 * i + k];      // towards the centre, length r
    }
  }
  std::vector<float> closest(3 * n), barycentrics(3 * n), distances(n), t(n), thickness(n);
  std::vector<uint32_t> triangles(n), crossings(n);
  std::vector<float> per_vertex(mesh.vertex_count());
  ssm_surface_distance_report report{};
  report.struct_size = sizeof report;
  float hits_t[16];
  size_t hit_count = 0;
  size_t unresolved = 0;
  // One warm-up call of each kind before counting.
  ASSERT_EQ(ssm_scene_closest_points(f.scene, points.data(), 1, INFINITY, 1, closest.data(),
                                     triangles.data(), barycentrics.data(), distances.data()),
            SSM_OK);

  ssm::test::AllocationCounter counter;
  ASSERT_EQ(ssm_scene_closest_points(f.scene, points.data(), n, INFINITY, 0, closest.data(),
                                     triangles.data(), barycentrics.data(), distances.data()),
            SSM_OK);
  ASSERT_EQ(ssm_scene_closest_points(f.scene, points.data(), n, INFINITY, 1, nullptr, nullptr,
                                     nullptr, distances.data()),
            SSM_OK);
  ASSERT_EQ(ssm_scene_first_hits(f.scene, origins.data(), directions.data(), n, INFINITY, t.data(),
                                 triangles.data(), barycentrics.data(), closest.data()),
            SSM_OK);
  ASSERT_EQ(ssm_scene_thickness(f.scene, origins.data(), directions.data(), n, thickness.data(),
                                crossings.data(), &unresolved),
            SSM_OK);
  for (int i = 0; i < 1000; ++i) {
    ASSERT_EQ(ssm_scene_all_hits(f.scene, &origins[3 * i], &directions[3 * i], hits_t, nullptr, 16,
                                 &hit_count),
              SSM_OK);
  }
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(
        ssm_surface_distance(f.scene, other, nullptr, nullptr, per_vertex.data(), nullptr, &report),
        SSM_OK);
  }
  // Failing calls must not allocate either (their message goes to a fixed buffer).
  const float nan_point[3] = {NAN, 0, 0};
  ASSERT_EQ(ssm_scene_closest_points(f.scene, nan_point, 1, INFINITY, 0, nullptr, nullptr, nullptr,
                                     nullptr),
            SSM_ERROR_NON_FINITE);
  EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();

  EXPECT_EQ(unresolved, 0u);
  for (size_t i = 0; i < n; i += 97) {
    const double r = std::sqrt(double{points[3 * i]} * points[3 * i] +
                               double{points[3 * i + 1]} * points[3 * i + 1] +
                               double{points[3 * i + 2]} * points[3 * i + 2]);
    ASSERT_NEAR(std::fabs(distances[i]), std::fabs(r - 1), 5e-3) << i;
    ASSERT_NEAR(t[i], 2 / r, 5e-3 / r) << i;  // 2 units of length, t in units of |direction|
    ASSERT_NEAR(thickness[i], 2.0, 5e-3) << i;
    ASSERT_EQ(crossings[i], 2u);
  }
  EXPECT_NEAR(report.a_to_b.mean, 0.2, 5e-3);
}

TEST(AbiQuery, SceneInfoMemoryAndLifo) {
  const auto mesh = ssm::test::icosphere(3);
  SceneFixture f(mesh);
  ssm_scene_info info{};
  info.struct_size = sizeof info;
  ASSERT_EQ(ssm_scene_get_info(f.scene, &info), SSM_OK);
  EXPECT_EQ(info.triangle_count, 1280u);
  EXPECT_EQ(info.closed, 1);
  ssm_scene_memory memory{};
  memory.struct_size = sizeof memory;
  ASSERT_EQ(ssm_scene_memory_required(f.context.get(), info.vertex_count, info.triangle_count,
                                      nullptr, &memory),
            SSM_OK);
  EXPECT_GE(memory.arena_bytes, info.arena_bytes);
  EXPECT_GE(memory.embree_peak_bytes, info.embree_peak_bytes);

  ssm_memory_usage usage{};
  usage.struct_size = sizeof usage;
  ASSERT_EQ(ssm_context_memory_usage(f.context.get(), &usage), SSM_OK);
  const size_t used_with_one = usage.arena_used;
  ssm_scene* second = nullptr;
  ASSERT_EQ(ssm_scene_create(f.context.get(), mesh.positions.data(), mesh.vertex_count(),
                             mesh.triangles.data(), mesh.triangle_count(), nullptr, &second),
            SSM_OK);
  ASSERT_EQ(ssm_scene_destroy(second), SSM_OK);
  ASSERT_EQ(ssm_context_memory_usage(f.context.get(), &usage), SSM_OK);
  EXPECT_EQ(usage.arena_used, used_with_one) << "the newest scene's space is reused";
  EXPECT_EQ(ssm_scene_destroy(second), SSM_ERROR_INVALID_HANDLE);
}

TEST(AbiQuery, ArenaTooSmallForSceneIsReported) {
  ssm_context_options options = ssm::api::context_options();
  options.arena_bytes = 1024;
  ssm::api::Context context = ssm::api::Context::create(&options);
  ASSERT_TRUE(context.ok());
  const auto mesh = ssm::test::icosphere(3);
  ssm_scene* scene = nullptr;
  EXPECT_EQ(ssm_scene_create(context.get(), mesh.positions.data(), mesh.vertex_count(),
                             mesh.triangles.data(), mesh.triangle_count(), nullptr, &scene),
            SSM_ERROR_OUT_OF_MEMORY);
  EXPECT_EQ(scene, nullptr);
  EXPECT_NE(std::string(context.error()).find("ssm_scene_create"), std::string::npos)
      << context.error();
}

// ring_certificates: the same answers to the bit (batch, 2 threads), more arena, a named error
// for a bad value; and a caller built against the first options layout (struct_size 32, with
// whatever happens to lie past it) still gets the default 0.
TEST(AbiQuery, RingCertificatesOptionKeepsResultsAndOldLayoutsWork) {
  const auto mesh = ssm::test::icosphere(4);
  SceneFixture f(mesh);
  ssm_scene_options options;
  ASSERT_EQ(ssm_scene_options_default(&options), SSM_OK);
  EXPECT_EQ(options.ring_certificates, 0u);
  options.ring_certificates = 1;
  ssm_scene_memory plain{}, certified{};
  plain.struct_size = certified.struct_size = sizeof(ssm_scene_memory);
  ASSERT_EQ(ssm_scene_memory_required(f.context.get(), mesh.vertex_count(), mesh.triangle_count(),
                                      nullptr, &plain),
            SSM_OK);
  ASSERT_EQ(ssm_scene_memory_required(f.context.get(), mesh.vertex_count(), mesh.triangle_count(),
                                      &options, &certified),
            SSM_OK);
  EXPECT_GE(certified.arena_bytes, plain.arena_bytes + 128 * size_t{mesh.triangle_count()});
  ssm_scene* scene = nullptr;
  ASSERT_EQ(ssm_scene_create(f.context.get(), mesh.positions.data(), mesh.vertex_count(),
                             mesh.triangles.data(), mesh.triangle_count(), &options, &scene),
            SSM_OK)
      << f.context.error();
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> shell(0.97f, 1.03f);
  std::normal_distribution<float> normal;
  const size_t n = 20000;
  std::vector<float> points(3 * n);
  for (size_t i = 0; i < n; ++i) {
    float d[3] = {normal(rng), normal(rng), normal(rng)};
    const float r = shell(rng) / std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int k = 0; k < 3; ++k) points[3 * i + k] = r * d[k];
  }
  std::vector<float> closest_a(3 * n), closest_b(3 * n), distances_a(n), distances_b(n);
  std::vector<uint32_t> triangles_a(n), triangles_b(n);
  ASSERT_EQ(ssm_scene_closest_points(f.scene, points.data(), n, INFINITY, 0, closest_a.data(),
                                     triangles_a.data(), nullptr, distances_a.data()),
            SSM_OK);
  ASSERT_EQ(ssm_scene_closest_points(scene, points.data(), n, INFINITY, 0, closest_b.data(),
                                     triangles_b.data(), nullptr, distances_b.data()),
            SSM_OK);
  EXPECT_EQ(triangles_a, triangles_b);
  EXPECT_EQ(distances_a, distances_b);
  EXPECT_EQ(closest_a, closest_b);

  options.ring_certificates = 2;
  ssm_scene* refused = nullptr;
  EXPECT_EQ(ssm_scene_create(f.context.get(), mesh.positions.data(), mesh.vertex_count(),
                             mesh.triangles.data(), mesh.triangle_count(), &options, &refused),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(f.context.error()).find("ring_certificates 2"), std::string::npos)
      << f.context.error();

  // The first layout: 32 bytes; the padding and the new field hold garbage.
  ASSERT_EQ(ssm_scene_options_default(&options), SSM_OK);
  options.struct_size = 32;
  options.reserved = 0xDEADBEEFu;
  options.ring_certificates = 0xDEADBEEFu;
  ssm_scene* old_layout = nullptr;
  ASSERT_EQ(ssm_scene_create(f.context.get(), mesh.positions.data(), mesh.vertex_count(),
                             mesh.triangles.data(), mesh.triangle_count(), &options, &old_layout),
            SSM_OK)
      << f.context.error();
  // The arena of the scene built with the defaults (no rings), up to alignment; the ring
  // scene holds 128 bytes more per triangle.
  ssm_scene_info info{}, default_info{};
  info.struct_size = default_info.struct_size = sizeof info;
  ASSERT_EQ(ssm_scene_get_info(old_layout, &info), SSM_OK);
  ASSERT_EQ(ssm_scene_get_info(f.scene, &default_info), SSM_OK);
  EXPECT_LE(info.arena_bytes, default_info.arena_bytes + 64);
  ASSERT_EQ(ssm_scene_get_info(scene, &info), SSM_OK);
  EXPECT_GE(info.arena_bytes + 64, default_info.arena_bytes + 128 * size_t{mesh.triangle_count()});
  EXPECT_EQ(ssm_scene_destroy(old_layout), SSM_OK);
  EXPECT_EQ(ssm_scene_destroy(scene), SSM_OK);
}

}  // namespace
