// query/<what>/<impl>: the query engine (ssm) side by side with CGAL's AABB tree (cgal, 5.5,
// Simple_cartesian<double>, accelerate_distance_queries) and a brute-force loop (brute), on the
// same queries in the same run. Single-threaded calls unless the name says batch.
// Meshes: an 82k-triangle icosphere (synthetic, radius 1) and Debian libcgal-demo's femur.off
// (real anatomy; extracted to build/data by scripts/setup... or on first use here).
#include <benchmark/benchmark.h>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "mesh/mesh_io.h"
#include "query/batch_queries.h"
#include "query/triangle_scene.h"
#include "support/analytic_meshes.h"

namespace {

using ssm::test::SimpleMesh;

// ---- meshes and queries ----------------------------------------------------------------------

SimpleMesh femur() {
  const std::string dir = std::string(SSM_BINARY_DIR) + "/data/cgal";
  const std::string path = dir + "/data/meshes/femur.off";
  if (std::system(("test -f " + path + " || (mkdir -p " + dir +
                   " && tar -xzf /usr/share/doc/libcgal-demo/data.tar.gz -C " + dir +
                   " data/meshes/femur.off)")
                      .c_str()) != 0) {
    std::fprintf(stderr, "cannot extract femur.off from libcgal-demo (run scripts/setup)\n");
    std::exit(1);
  }
  ssm::TriangleMesh mesh;
  ssm::Diagnostics diag;
  if (ssm::read_mesh(path.c_str(), &mesh, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "%s\n", diag.message());
    std::exit(1);
  }
  return SimpleMesh{mesh.positions, mesh.triangles};
}

const SimpleMesh& mesh_by_name(const std::string& name) {
  static const SimpleMesh sphere = ssm::test::icosphere(6);  // 81,920 triangles
  static const SimpleMesh real = femur();
  return name == "femur" ? real : sphere;
}

void bounds(const SimpleMesh& mesh, float low[3], float high[3]) {
  for (int k = 0; k < 3; ++k) low[k] = high[k] = mesh.positions[k];
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    low[i % 3] = std::min(low[i % 3], mesh.positions[i]);
    high[i % 3] = std::max(high[i % 3], mesh.positions[i]);
  }
}

// "near": vertices pushed along a random direction by up to 5% of the box diagonal
// (for the sphere that is the shell 0.95-1.05 of the notes); "box": uniform in the bounding box.
std::vector<float> make_queries(const SimpleMesh& mesh, bool near, size_t count) {
  std::mt19937 rng(42);
  float low[3], high[3];
  bounds(mesh, low, high);
  const float diagonal =
      std::sqrt((high[0] - low[0]) * (high[0] - low[0]) + (high[1] - low[1]) * (high[1] - low[1]) +
                (high[2] - low[2]) * (high[2] - low[2]));
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::normal_distribution<float> normal;
  std::vector<float> queries(3 * count);
  for (size_t q = 0; q < count; ++q) {
    if (near) {
      const size_t v = rng() % mesh.vertex_count();
      float d[3] = {normal(rng), normal(rng), normal(rng)};
      const float n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      const float s = 0.025f * diagonal * (2 * unit(rng) - 1) / n;
      for (int k = 0; k < 3; ++k) queries[3 * q + k] = mesh.positions[3 * v + k] + s * d[k];
    } else {
      for (int k = 0; k < 3; ++k) queries[3 * q + k] = low[k] + unit(rng) * (high[k] - low[k]);
    }
  }
  return queries;
}

// Query indices in the Morton order of the scene's batch calls (ties by index, as theirs).
std::vector<uint32_t> morton_order(const ssm::query::TriangleScene& scene,
                                   const std::vector<float>& queries) {
  std::vector<uint64_t> keys(queries.size() / 3);
  for (size_t i = 0; i < keys.size(); ++i) {
    keys[i] = uint64_t{scene.morton_code(&queries[3 * i])} << 32 | i;
  }
  std::sort(keys.begin(), keys.end());
  std::vector<uint32_t> order(keys.size());
  for (size_t i = 0; i < keys.size(); ++i) order[i] = static_cast<uint32_t>(keys[i]);
  return order;
}

// ---- ssm -------------------------------------------------------------------------------------

struct SsmScene {
  explicit SsmScene(const SimpleMesh& mesh, unsigned threads = 1, bool rings = false)
      : memory(new std::byte[size_t{64} << 20]), arena(memory.get(), size_t{64} << 20) {
    ssm::query::SceneOptions options;
    options.ring_certificates = rings;
    ssm::Diagnostics diag;
    if (device.create(threads, diag) != ssm::Status::kOk ||
        scene.build(device, mesh.positions.data(), mesh.vertex_count(), mesh.triangles.data(),
                    mesh.triangle_count(), options, arena, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "scene: %s\n", diag.message());
      std::exit(1);
    }
  }
  std::unique_ptr<std::byte[]> memory;
  ssm::Arena arena;
  ssm::query::QueryDevice device;
  ssm::query::TriangleScene scene;
};

void closest_ssm(benchmark::State& state, std::string mesh_name, bool near) {
  const SimpleMesh& mesh = mesh_by_name(mesh_name);
  SsmScene s(mesh);
  const auto queries = make_queries(mesh, near, 1 << 16);
  size_t q = 0;
  for (auto _ : state) {
    ssm::query::ClosestPoint c;
    s.scene.closest_point(&queries[3 * q], std::numeric_limits<float>::infinity(), &c);
    benchmark::DoNotOptimize(c);
    q = (q + 1) & ((1 << 16) - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

void closest_brute(benchmark::State& state, std::string mesh_name, bool near) {
  const SimpleMesh& mesh = mesh_by_name(mesh_name);
  SsmScene s(mesh);
  const auto queries = make_queries(mesh, near, 1 << 10);
  size_t q = 0;
  for (auto _ : state) {
    ssm::query::ClosestPoint c;
    s.scene.brute_force_closest_point(&queries[3 * q], std::numeric_limits<float>::infinity(), &c);
    benchmark::DoNotOptimize(c);
    q = (q + 1) & ((1 << 10) - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

void closest_ssm_batch(benchmark::State& state, std::string mesh_name) {
  const SimpleMesh& mesh = mesh_by_name(mesh_name);
  SsmScene s(mesh, 0);
  const auto queries = make_queries(mesh, true, 1 << 16);
  std::vector<float> distances(1 << 16);
  for (auto _ : state) {
    ssm::query::closest_points(s.scene, queries.data(), 1 << 16,
                               std::numeric_limits<float>::infinity(), false,
                               {nullptr, nullptr, nullptr, distances.data()});
    benchmark::DoNotOptimize(distances.data());
  }
  state.SetItemsProcessed(state.iterations() * (1 << 16));
  state.counters["threads"] = s.device.thread_count();
}

// One batch call over the 64k queries on 1 thread: the call sorts them into Morton order
// itself (sort included in the time). rings: the scene has ring certificates (SceneOptions).
void closest_ssm_batch1(benchmark::State& state, std::string mesh_name, bool near,
                        bool rings = false) {
  const SimpleMesh& mesh = mesh_by_name(mesh_name);
  SsmScene s(mesh, 1, rings);
  const auto queries = make_queries(mesh, near, 1 << 16);
  std::vector<float> points(3 << 16), distances(1 << 16);
  std::vector<uint32_t> triangles(1 << 16);
  for (auto _ : state) {
    ssm::query::closest_points(s.scene, queries.data(), 1 << 16,
                               std::numeric_limits<float>::infinity(), false,
                               {points.data(), triangles.data(), nullptr, distances.data()});
    benchmark::DoNotOptimize(distances.data());
  }
  state.SetItemsProcessed(state.iterations() * (1 << 16));
  if (rings) {
    // Untimed: the share of queries a ring certificate settled, from the same hinted calls in
    // the same Morton order as the batch makes them.
    const std::vector<uint32_t> order = morton_order(s.scene, queries);
    uint32_t hint = ssm::query::kInvalidId;
    size_t from_ring = 0;
    for (const uint32_t q : order) {
      ssm::query::ClosestPoint c;
      s.scene.closest_point(&queries[3 * q], std::numeric_limits<float>::infinity(), &c, &hint);
      from_ring += c.from_ring;
    }
    state.counters["from_ring"] = double(from_ring) / order.size();
  }
}

// Rays from a sphere of radius 3 x the mesh size toward random points inside the box.
std::vector<ssm::query::Ray> make_rays(const SimpleMesh& mesh, size_t count) {
  std::mt19937 rng(7);
  float low[3], high[3];
  bounds(mesh, low, high);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::normal_distribution<float> normal;
  std::vector<ssm::query::Ray> rays(count);
  for (auto& ray : rays) {
    float d[3] = {normal(rng), normal(rng), normal(rng)};
    const float n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    float target[3];
    float length = 0;
    for (int k = 0; k < 3; ++k) {
      const float centre = 0.5f * (low[k] + high[k]);
      const float extent = high[k] - low[k];
      ray.origin[k] = centre + 3 * extent * d[k] / n;
      target[k] = low[k] + unit(rng) * extent;
      ray.direction[k] = target[k] - ray.origin[k];
      length += ray.direction[k] * ray.direction[k];
    }
    for (int k = 0; k < 3; ++k) ray.direction[k] /= std::sqrt(length);
  }
  return rays;
}

void first_hit_ssm(benchmark::State& state, std::string mesh_name) {
  const SimpleMesh& mesh = mesh_by_name(mesh_name);
  SsmScene s(mesh);
  const auto rays = make_rays(mesh, 1 << 16);
  size_t r = 0;
  for (auto _ : state) {
    ssm::query::RayHit hit;
    benchmark::DoNotOptimize(s.scene.first_hit(rays[r], &hit));
    r = (r + 1) & ((1 << 16) - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

void thickness_ssm(benchmark::State& state, std::string mesh_name) {
  const SimpleMesh& mesh = mesh_by_name(mesh_name);
  SsmScene s(mesh);
  const auto rays = make_rays(mesh, 1 << 16);
  size_t r = 0;
  for (auto _ : state) {
    ssm::query::ThicknessResult result;
    benchmark::DoNotOptimize(s.scene.thickness(rays[r], 0, &result));
    r = (r + 1) & ((1 << 16) - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

// ---- CGAL ------------------------------------------------------------------------------------

using Kernel = CGAL::Simple_cartesian<double>;
using Triangle = Kernel::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, Iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

struct CgalTree {
  explicit CgalTree(const SimpleMesh& mesh) {
    for (size_t t = 0; t < mesh.triangle_count(); ++t) {
      Kernel::Point_3 p[3];
      for (int c = 0; c < 3; ++c) {
        const float* v = &mesh.positions[3 * mesh.triangles[3 * t + c]];
        p[c] = Kernel::Point_3(v[0], v[1], v[2]);
      }
      triangles.emplace_back(p[0], p[1], p[2]);
    }
    tree.insert(triangles.begin(), triangles.end());
    tree.build();
    tree.accelerate_distance_queries();
  }
  std::vector<Triangle> triangles;
  Tree tree;
};

void closest_cgal(benchmark::State& state, std::string mesh_name, bool near) {
  const SimpleMesh& mesh = mesh_by_name(mesh_name);
  CgalTree cgal(mesh);
  const auto queries = make_queries(mesh, near, 1 << 16);
  size_t q = 0;
  for (auto _ : state) {
    const Kernel::Point_3 p(queries[3 * q], queries[3 * q + 1], queries[3 * q + 2]);
    benchmark::DoNotOptimize(cgal.tree.closest_point_and_primitive(p));
    q = (q + 1) & ((1 << 16) - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

// CGAL on the same queries pre-sorted into the Morton order our batch call uses (sorting not
// timed): the like-for-like peer of closest_ssm_batch1, since CGAL has no batch call.
void closest_cgal_sorted(benchmark::State& state, std::string mesh_name, bool near) {
  const SimpleMesh& mesh = mesh_by_name(mesh_name);
  CgalTree cgal(mesh);
  const auto queries = make_queries(mesh, near, 1 << 16);
  std::vector<float> sorted(queries.size());
  {
    SsmScene s(mesh, 1);
    const std::vector<uint32_t> order = morton_order(s.scene, queries);
    for (size_t i = 0; i < order.size(); ++i) {
      for (int k = 0; k < 3; ++k) sorted[3 * i + k] = queries[3 * order[i] + k];
    }
  }
  size_t q = 0;
  for (auto _ : state) {
    const Kernel::Point_3 p(sorted[3 * q], sorted[3 * q + 1], sorted[3 * q + 2]);
    benchmark::DoNotOptimize(cgal.tree.closest_point_and_primitive(p));
    q = (q + 1) & ((1 << 16) - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

void first_hit_cgal(benchmark::State& state, std::string mesh_name) {
  const SimpleMesh& mesh = mesh_by_name(mesh_name);
  CgalTree cgal(mesh);
  const auto rays = make_rays(mesh, 1 << 16);
  size_t r = 0;
  for (auto _ : state) {
    const auto& ray = rays[r];
    const Kernel::Ray_3 cgal_ray(
        Kernel::Point_3(ray.origin[0], ray.origin[1], ray.origin[2]),
        Kernel::Vector_3(ray.direction[0], ray.direction[1], ray.direction[2]));
    benchmark::DoNotOptimize(cgal.tree.first_intersection(cgal_ray));
    r = (r + 1) & ((1 << 16) - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

void build_ssm(benchmark::State& state, std::string mesh_name, bool rings = false) {
  const SimpleMesh& mesh = mesh_by_name(mesh_name);
  for (auto _ : state) {
    SsmScene s(mesh, 1, rings);
    benchmark::DoNotOptimize(s.scene.triangle_count());
  }
  state.SetItemsProcessed(state.iterations());
}

void build_cgal(benchmark::State& state, std::string mesh_name) {
  const SimpleMesh& mesh = mesh_by_name(mesh_name);
  for (auto _ : state) {
    CgalTree cgal(mesh);
    benchmark::DoNotOptimize(cgal.tree.size());
  }
  state.SetItemsProcessed(state.iterations());
}

#define SSM_QUERY_BENCH(fn, name, ...) \
  BENCHMARK_CAPTURE(fn, name, __VA_ARGS__)->Name(name)->Unit(benchmark::kMicrosecond)

SSM_QUERY_BENCH(closest_ssm, "query/closest_point_near_sphere82k/ssm", "sphere", true);
SSM_QUERY_BENCH(closest_cgal, "query/closest_point_near_sphere82k/cgal", "sphere", true);
SSM_QUERY_BENCH(closest_brute, "query/closest_point_near_sphere82k/brute", "sphere", true);
SSM_QUERY_BENCH(closest_ssm, "query/closest_point_box_sphere82k/ssm", "sphere", false);
SSM_QUERY_BENCH(closest_cgal, "query/closest_point_box_sphere82k/cgal", "sphere", false);
SSM_QUERY_BENCH(closest_ssm, "query/closest_point_near_femur/ssm", "femur", true);
SSM_QUERY_BENCH(closest_cgal, "query/closest_point_near_femur/cgal", "femur", true);
SSM_QUERY_BENCH(closest_brute, "query/closest_point_near_femur/brute", "femur", true);
SSM_QUERY_BENCH(closest_ssm, "query/closest_point_box_femur/ssm", "femur", false);
SSM_QUERY_BENCH(closest_cgal, "query/closest_point_box_femur/cgal", "femur", false);
SSM_QUERY_BENCH(closest_ssm_batch1, "query/closest_point_near_sphere82k_batch1/ssm", "sphere",
                true);
SSM_QUERY_BENCH(closest_ssm_batch1, "query/closest_point_near_sphere82k_batch1/ssm_rings", "sphere",
                true, true);
SSM_QUERY_BENCH(closest_cgal_sorted, "query/closest_point_near_sphere82k_batch1/cgal_sorted",
                "sphere", true);
SSM_QUERY_BENCH(closest_ssm_batch1, "query/closest_point_box_sphere82k_batch1/ssm", "sphere",
                false);
SSM_QUERY_BENCH(closest_ssm_batch1, "query/closest_point_box_sphere82k_batch1/ssm_rings", "sphere",
                false, true);
SSM_QUERY_BENCH(closest_cgal_sorted, "query/closest_point_box_sphere82k_batch1/cgal_sorted",
                "sphere", false);
SSM_QUERY_BENCH(closest_ssm_batch1, "query/closest_point_near_femur_batch1/ssm", "femur", true);
SSM_QUERY_BENCH(closest_ssm_batch1, "query/closest_point_near_femur_batch1/ssm_rings", "femur",
                true, true);
SSM_QUERY_BENCH(closest_cgal_sorted, "query/closest_point_near_femur_batch1/cgal_sorted", "femur",
                true);
SSM_QUERY_BENCH(closest_ssm_batch1, "query/closest_point_box_femur_batch1/ssm", "femur", false);
SSM_QUERY_BENCH(closest_cgal_sorted, "query/closest_point_box_femur_batch1/cgal_sorted", "femur",
                false);
SSM_QUERY_BENCH(closest_ssm_batch, "query/closest_point_near_sphere82k_batch/ssm", "sphere");
SSM_QUERY_BENCH(first_hit_ssm, "query/first_hit_sphere82k/ssm", "sphere");
SSM_QUERY_BENCH(first_hit_cgal, "query/first_hit_sphere82k/cgal", "sphere");
SSM_QUERY_BENCH(first_hit_ssm, "query/first_hit_femur/ssm", "femur");
SSM_QUERY_BENCH(first_hit_cgal, "query/first_hit_femur/cgal", "femur");
SSM_QUERY_BENCH(thickness_ssm, "query/thickness_sphere82k/ssm", "sphere");
SSM_QUERY_BENCH(build_ssm, "query/build_sphere82k/ssm", "sphere");
SSM_QUERY_BENCH(build_ssm, "query/build_sphere82k/ssm_rings", "sphere", true);
SSM_QUERY_BENCH(build_cgal, "query/build_sphere82k/cgal", "sphere");

}  // namespace
