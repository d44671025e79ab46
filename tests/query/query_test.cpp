// Query engine against oracles: brute force for closest points (exact equality), analytic
// bounds for chords of a sphere, the analytic torus (quartic roots) for chords of a torus,
// and allocation counting for the no-heap promise.
#include <gtest/gtest.h>

#include <unsupported/Eigen/Polynomials>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/arena.h"
#include "query/batch_queries.h"
#include "query/query_device.h"
#include "query/surface_distance.h"
#include "query/triangle_scene.h"
#include "support/alloc_counter.h"
#include "support/analytic_meshes.h"

namespace ssm::query {
namespace {

using test::SimpleMesh;

constexpr float kInfinity = std::numeric_limits<float>::infinity();

struct Fixture {
  explicit Fixture(unsigned threads = 2, size_t arena_bytes = size_t{256} << 20)
      : memory(new std::byte[arena_bytes]), arena(memory.get(), arena_bytes) {
    Diagnostics diag;
    EXPECT_EQ(device.create(threads, diag), Status::kOk) << diag.message();
  }
  Status build(TriangleScene& scene, const SimpleMesh& mesh, SceneOptions options = {}) {
    return scene.build(device, mesh.positions.data(), mesh.vertex_count(), mesh.triangles.data(),
                       mesh.triangle_count(), options, arena, diag);
  }
  std::unique_ptr<std::byte[]> memory;
  Arena arena;
  QueryDevice device;
  Diagnostics diag;
};

void random_unit(std::mt19937& rng, float out[3]) {
  std::normal_distribution<float> normal;
  float length = 0;
  do {
    for (int k = 0; k < 3; ++k) out[k] = normal(rng);
    length = std::sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2]);
  } while (length < 1e-6f);
  for (int k = 0; k < 3; ++k) out[k] /= length;
}

void expect_same(const ClosestPoint& fast, const ClosestPoint& brute, size_t query) {
  ASSERT_EQ(fast.triangle, brute.triangle) << "query " << query;
  ASSERT_EQ(fast.distance, brute.distance) << "query " << query;
  for (int k = 0; k < 3; ++k) ASSERT_EQ(fast.point[k], brute.point[k]) << "query " << query;
  ASSERT_EQ(fast.u, brute.u) << "query " << query;
  ASSERT_EQ(fast.v, brute.v) << "query " << query;
}

TEST(QueryClosestPoint, EqualsBruteForceExactlyOnSphere) {
  Fixture f;
  const SimpleMesh mesh = test::icosphere(3);  // 1,280 triangles
  TriangleScene scene;
  ASSERT_EQ(f.build(scene, mesh), Status::kOk) << f.diag.message();
  EXPECT_TRUE(scene.closed());
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> shell(0.9f, 1.1f);
  std::uniform_real_distribution<float> far(10.0f, 1000.0f);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::vector<float> queries;
  for (int i = 0; i < 4000; ++i) {  // near the surface, far away, deep inside
    float d[3];
    random_unit(rng, d);
    const float r = i % 4 == 0 ? far(rng) : (i % 4 == 1 ? 0.2f * unit(rng) : shell(rng));
    queries.insert(queries.end(), {r * d[0], r * d[1], r * d[2]});
  }
  for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {  // exactly on vertices
    queries.insert(queries.end(), mesh.positions.begin() + 3 * v,
                   mesh.positions.begin() + 3 * v + 3);
  }
  for (uint32_t t = 0; t < mesh.triangle_count(); t += 3) {  // on edges (float midpoints)
    const float* a = &mesh.positions[3 * mesh.triangles[3 * t]];
    const float* b = &mesh.positions[3 * mesh.triangles[3 * t + 1]];
    queries.insert(queries.end(),
                   {0.5f * (a[0] + b[0]), 0.5f * (a[1] + b[1]), 0.5f * (a[2] + b[2])});
  }
  for (size_t q = 0; q < queries.size() / 3; ++q) {
    ClosestPoint fast, brute;
    ASSERT_TRUE(scene.closest_point(&queries[3 * q], kInfinity, &fast));
    ASSERT_TRUE(scene.brute_force_closest_point(&queries[3 * q], kInfinity, &brute));
    expect_same(fast, brute, q);
    if (q >= 4000 && q < 4000 + mesh.vertex_count()) {
      ASSERT_EQ(fast.distance, 0.0f);
    }
  }
}

TEST(QueryClosestPoint, EqualsBruteForceWithDegenerateTrianglesAndRadius) {
  Fixture f;
  SimpleMesh mesh = test::icosphere(2);
  // Degenerate triangles: coincident corners, collinear corners, a needle.
  const auto base = mesh.vertex_count();
  mesh.positions.insert(mesh.positions.end(), {2, 0, 0, 2, 0, 0,         2, 0, 0,    // a point
                                               0, 2, 0, 0, 3, 0,         0, 4, 0,    // collinear
                                               0, 0, 2, 0, 0, 2.000001f, 1, 1, 2});  // needle
  for (uint32_t k = 0; k < 9; k += 3) {
    mesh.triangles.insert(mesh.triangles.end(), {base + k, base + k + 1, base + k + 2});
  }
  TriangleScene scene;
  ASSERT_EQ(f.build(scene, mesh), Status::kOk) << f.diag.message();
  EXPECT_FALSE(scene.closed());
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> box(-5.0f, 5.0f);
  for (int q = 0; q < 5000; ++q) {
    const float p[3] = {box(rng), box(rng), box(rng)};
    const float radius = q % 2 == 0 ? kInfinity : 0.5f;
    ClosestPoint fast, brute;
    const bool found = scene.closest_point(p, radius, &fast);
    ASSERT_EQ(found, scene.brute_force_closest_point(p, radius, &brute)) << q;
    if (found) {
      expect_same(fast, brute, q);
      ASSERT_LE(fast.distance, radius);
    }
  }
  // Right on the degenerate point triangle and on the collinear one.
  const float on_point[3] = {2, 0, 0};
  ClosestPoint hit;
  ASSERT_TRUE(scene.closest_point(on_point, kInfinity, &hit));
  EXPECT_EQ(hit.distance, 0.0f);
  const float on_line[3] = {0.5f, 3.5f, 0};
  ASSERT_TRUE(scene.closest_point(on_line, kInfinity, &hit));
  EXPECT_FLOAT_EQ(hit.distance, 0.5f);
}

// A hint only seeds the search: with the previous query's record, a random record, or an
// out-of-range value, the answer is still brute force's, bit for bit (ties included: queries on
// vertices and edges, degenerate triangles, a finite radius with nothing inside).
TEST(QueryClosestPoint, HintedQueriesEqualBruteForce) {
  Fixture f;
  SimpleMesh mesh = test::icosphere(3);
  const auto base = mesh.vertex_count();
  mesh.positions.insert(mesh.positions.end(),
                        {2, 0, 0, 2, 0, 0, 2, 0, 0, 0, 2, 0, 0, 3, 0, 0, 4, 0});
  mesh.triangles.insert(mesh.triangles.end(),
                        {base, base + 1, base + 2, base + 3, base + 4, base + 5});
  // Three triangles on one edge (non-manifold) and their open boundary: the hinted walk moves
  // across manifold edges only.
  const auto fan = mesh.vertex_count();
  mesh.positions.insert(mesh.positions.end(),
                        {1.5f, 0, 0, 1.5f, 1, 0, 2, 0, 1, 1, 0, 1, 1.5f, 0, -1});
  mesh.triangles.insert(mesh.triangles.end(),
                        {fan, fan + 1, fan + 2, fan + 1, fan, fan + 3, fan, fan + 1, fan + 4});
  for (const bool rings : {false, true}) {
    SCOPED_TRACE(rings ? "ring certificates" : "no ring certificates");
    TriangleScene scene;
    SceneOptions options;
    options.ring_certificates = rings;
    ASSERT_EQ(f.build(scene, mesh, options), Status::kOk) << f.diag.message();
    ASSERT_EQ(scene.ring_certificates(), rings);
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> box(-2.5f, 2.5f);
    std::uniform_int_distribution<uint32_t> any_record(0, mesh.triangle_count() - 1);
    uint32_t chained = kInvalidId;
    for (int q = 0; q < 6000; ++q) {
      float p[3] = {box(rng), box(rng), box(rng)};
      if (q % 5 == 0) {  // on a vertex or an edge midpoint
        const uint32_t t = any_record(rng);
        const float* a = &mesh.positions[3 * mesh.triangles[3 * t]];
        const float* b = &mesh.positions[3 * mesh.triangles[3 * t + 1]];
        for (int k = 0; k < 3; ++k) p[k] = q % 10 == 0 ? a[k] : 0.5f * (a[k] + b[k]);
      }
      const float radius = q % 3 == 0 ? 0.3f : kInfinity;
      ClosestPoint brute;
      const bool expected = scene.brute_force_closest_point(p, radius, &brute);
      uint32_t random_hint = any_record(rng);
      uint32_t bad_hint = mesh.triangle_count() + 7;
      for (uint32_t* hint : {&chained, &random_hint, &bad_hint}) {
        const uint32_t before = *hint;
        ClosestPoint fast;
        ASSERT_EQ(scene.closest_point(p, radius, &fast, hint), expected) << q;
        if (expected) {
          expect_same(fast, brute, q);
          ASSERT_LT(*hint, mesh.triangle_count()) << q;
        } else {
          ASSERT_EQ(*hint, before) << q;
        }
      }
    }
  }
}

// The batch call visits queries in Morton order, in blocks (here 1000 queries, so several
// blocks and a partial one); every slot must still hold brute force's answer for its query.
TEST(QueryClosestPoint, MortonOrderedBatchEqualsBruteForce) {
  for (const unsigned threads : {1u, 2u}) {
    Fixture f(threads);
    const SimpleMesh mesh = test::icosphere(3);
    TriangleScene scene;
    SceneOptions options;
    options.sort_block = 1000;
    options.ring_certificates = threads == 2;  // the certified path, also from the pool
    ASSERT_EQ(f.build(scene, mesh, options), Status::kOk) << f.diag.message();
    std::mt19937 rng(21);
    std::uniform_real_distribution<float> box(-1.5f, 1.5f);
    const size_t count = 3500;
    std::vector<float> points(3 * count);
    for (float& x : points) x = box(rng);
    for (size_t k = 0; k < 3; ++k) points[3 * 17 + k] = mesh.positions[3 * 5 + k];  // on a vertex
    std::vector<float> closest(3 * count), distances(count), barycentrics(3 * count);
    std::vector<uint32_t> triangles(count);
    closest_points(scene, points.data(), count, kInfinity, false,
                   {closest.data(), triangles.data(), barycentrics.data(), distances.data()});
    for (size_t q = 0; q < count; ++q) {
      ClosestPoint brute;
      ASSERT_TRUE(scene.brute_force_closest_point(&points[3 * q], kInfinity, &brute));
      ASSERT_EQ(triangles[q], brute.triangle) << "query " << q << ", " << threads << " threads";
      ASSERT_EQ(distances[q], brute.distance) << "query " << q;
      for (int k = 0; k < 3; ++k) ASSERT_EQ(closest[3 * q + k], brute.point[k]) << "query " << q;
      ASSERT_EQ(barycentrics[3 * q + 1], brute.u) << "query " << q;
      ASSERT_EQ(barycentrics[3 * q + 2], brute.v) << "query " << q;
    }
    EXPECT_EQ(distances[17], 0.0f);
  }
}

TEST(QueryClosestPoint, SignedDistanceOnClosedSphere) {
  Fixture f;
  const SimpleMesh mesh = test::icosphere(4);
  TriangleScene scene;
  ASSERT_EQ(f.build(scene, mesh), Status::kOk);
  ASSERT_TRUE(scene.closed());
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> radius(0.0f, 2.0f);
  int checked = 0;
  for (int q = 0; q < 20000; ++q) {
    float d[3];
    random_unit(rng, d);
    const float r = radius(rng);
    if (std::fabs(r - 1.0f) < 2e-3f) continue;  // within the tessellation error of the sphere
    const float p[3] = {r * d[0], r * d[1], r * d[2]};
    ClosestPoint c;
    ASSERT_TRUE(scene.signed_closest_point(p, kInfinity, &c));
    ASSERT_EQ(c.distance < 0, r < 1.0f) << "r = " << r;
    ASSERT_NEAR(std::fabs(c.distance), std::fabs(r - 1.0f), 2e-3f);
    ++checked;
  }
  EXPECT_GT(checked, 19000);
  // Points just off vertices and edges (where the pseudonormals decide the sign).
  for (uint32_t v = 0; v < mesh.vertex_count(); v += 7) {
    const float* x = &mesh.positions[3 * v];
    for (float scale : {0.999f, 1.001f}) {
      const float p[3] = {scale * x[0], scale * x[1], scale * x[2]};
      ClosestPoint c;
      ASSERT_TRUE(scene.signed_closest_point(p, kInfinity, &c));
      ASSERT_EQ(c.distance < 0, scale < 1) << "vertex " << v;
    }
  }
}

// Chords of a convex polyhedron inscribed in a sphere lie between the chords of its inscribed
// and circumscribed spheres: an exact oracle without tessellation tolerance.
TEST(QueryThickness, SphereChordsWithinExactBoundsOverAMillionRays) {
  Fixture f;
  const SimpleMesh mesh = test::icosphere(5);  // 20,480 triangles
  TriangleScene scene;
  ASSERT_EQ(f.build(scene, mesh), Status::kOk);
  double inner = 1.0;
  for (uint32_t t = 0; t < mesh.triangle_count(); ++t) {
    const float* a = &mesh.positions[3 * mesh.triangles[3 * t]];
    const float* b = &mesh.positions[3 * mesh.triangles[3 * t + 1]];
    const float* c = &mesh.positions[3 * mesh.triangles[3 * t + 2]];
    const Vec3d n = cross(Vec3d{b[0] - a[0], b[1] - a[1], b[2] - a[2]},
                          Vec3d{c[0] - a[0], c[1] - a[1], c[2] - a[2]});
    inner = std::min(inner, dot(n, Vec3d{a[0], a[1], a[2]}) / std::sqrt(squared_norm(n)));
  }
  double outer = 0;
  for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
    const float* x = &mesh.positions[3 * v];
    outer =
        std::max(outer, std::sqrt(double{x[0]} * x[0] + double{x[1]} * x[1] + double{x[2]} * x[2]));
  }
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  const int kRays = 1000000;
  int outliers = 0;
  int hits = 0;
  int aimed = 0;
  for (int i = 0; i < kRays; ++i) {
    Ray ray;
    float from[3];
    random_unit(rng, from);
    for (int k = 0; k < 3; ++k) ray.origin[k] = 3.0f * from[k];
    float target[3];
    if (i % 10 == 0) {  // aim at a vertex or an edge midpoint: the double-count cases
      const uint32_t t = static_cast<uint32_t>(rng() % mesh.triangle_count());
      const float* a = &mesh.positions[3 * mesh.triangles[3 * t]];
      const float* b = &mesh.positions[3 * mesh.triangles[3 * t + 1]];
      const float w = (i % 20 == 0) ? 0.0f : 0.5f;
      for (int k = 0; k < 3; ++k) target[k] = (1 - w) * a[k] + w * b[k];
      ++aimed;
    } else {
      float d[3];
      random_unit(rng, d);
      const float r = 1.2f * std::cbrt(unit(rng));
      for (int k = 0; k < 3; ++k) target[k] = r * d[k];
    }
    double length = 0;
    for (int k = 0; k < 3; ++k) {
      ray.direction[k] = target[k] - ray.origin[k];
      length += double{ray.direction[k]} * ray.direction[k];
    }
    length = std::sqrt(length);
    for (int k = 0; k < 3; ++k) ray.direction[k] = static_cast<float>(ray.direction[k] / length);
    // Impact parameter b: distance from the centre to the ray's line.
    const double along =
        -(double{ray.origin[0]} * ray.direction[0] + double{ray.origin[1]} * ray.direction[1] +
          double{ray.origin[2]} * ray.direction[2]);
    double b2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double x = ray.origin[k] + along * ray.direction[k];
      b2 += x * x;
    }
    // A retried ray is shifted sideways by up to 4 perturbation steps: widen b by that much.
    const double shift = 4.0 * scene.ray_perturbation();
    const double b_near = std::max(0.0, std::sqrt(b2) - shift);
    const double b_far = std::sqrt(b2) + shift;
    const double upper = b_near < outer ? 2 * std::sqrt(outer * outer - b_near * b_near) : 0;
    const double lower = b_far < inner ? 2 * std::sqrt(inner * inner - b_far * b_far) : 0;
    ThicknessResult result;
    ASSERT_EQ(scene.thickness(ray, 0, &result), Status::kOk);
    const double tolerance = 1e-5;
    const bool crossings_ok = result.crossings == 0 || result.crossings == 2 ||
                              (result.crossings == 1 && result.thickness == 0);
    if (result.thickness < lower - tolerance || result.thickness > upper + tolerance ||
        !crossings_ok) {
      if (++outliers <= 5) {
        ADD_FAILURE() << "ray " << i << ": thickness " << result.thickness << " not in [" << lower
                      << ", " << upper << "], crossings " << result.crossings;
      }
    }
    hits += result.crossings > 0;
  }
  EXPECT_EQ(outliers, 0);
  EXPECT_GT(hits, kRays / 2);
  EXPECT_EQ(aimed, kRays / 10);
}

// Real intersections of a ray with the analytic torus ((|xy| - R)^2 + z^2 = r^2): a quartic in t.
std::vector<double> torus_roots(const double o[3], const double d[3], double major, double minor,
                                bool* near_tangent) {
  const double od = o[0] * d[0] + o[1] * d[1] + o[2] * d[2];
  const double oo = o[0] * o[0] + o[1] * o[1] + o[2] * o[2];
  const double k = oo + major * major - minor * minor;
  // (t^2 + 2 od t + k)^2 = 4 R^2 ((ox + t dx)^2 + (oy + t dy)^2), |d| = 1.
  const double dxy2 = d[0] * d[0] + d[1] * d[1];
  const double odxy = o[0] * d[0] + o[1] * d[1];
  const double oxy2 = o[0] * o[0] + o[1] * o[1];
  Eigen::Matrix<double, 5, 1> c;
  c[4] = 1;
  c[3] = 4 * od;
  c[2] = 4 * od * od + 2 * k - 4 * major * major * dxy2;
  c[1] = 4 * od * k - 8 * major * major * odxy;
  c[0] = k * k - 4 * major * major * oxy2;
  Eigen::PolynomialSolver<double, 4> solver(c);
  std::vector<double> roots;
  *near_tangent = false;
  for (const auto& root : solver.roots()) {
    if (std::fabs(root.imag()) < 1e-6) {
      roots.push_back(root.real());
    } else if (std::fabs(root.imag()) < 0.05) {
      *near_tangent = true;  // a near miss: a tessellated surface may or may not be hit
    }
  }
  std::sort(roots.begin(), roots.end());
  return roots;
}

TEST(QueryThickness, TorusChordsMatchAnalyticOverAMillionRays) {
  Fixture f;
  const double major = 1.0, minor = 0.4;
  const SimpleMesh mesh = test::torus(major, minor, 400, 160);  // 128,000 triangles
  TriangleScene scene;
  ASSERT_EQ(f.build(scene, mesh), Status::kOk);
  ASSERT_TRUE(scene.closed());
  // The mesh's deviation from the torus: largest at the triangles' centroids.
  double deviation = 0;
  for (uint32_t t = 0; t < mesh.triangle_count(); ++t) {
    double c[3] = {0, 0, 0};
    for (int v = 0; v < 3; ++v)
      for (int k = 0; k < 3; ++k) c[k] += mesh.positions[3 * mesh.triangles[3 * t + v] + k] / 3.0;
    const double rho = std::sqrt(c[0] * c[0] + c[1] * c[1]);
    deviation = std::max(deviation, std::fabs(std::hypot(rho - major, c[2]) - minor));
  }
  const double kMinCosine = 0.3;  // skip grazing crossings, where chords are ill-conditioned
  std::mt19937 rng(23);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  const int kRays = 1000000;
  int outliers = 0, checked = 0;
  for (int i = 0; i < kRays; ++i) {
    Ray ray;
    float from[3], d[3];
    random_unit(rng, from);
    random_unit(rng, d);
    const float r = 1.4f * std::cbrt(unit(rng));
    for (int k = 0; k < 3; ++k) {
      ray.origin[k] = 3.0f * from[k];
      ray.direction[k] = r * d[k] - ray.origin[k];
    }
    const float n =
        std::sqrt(ray.direction[0] * ray.direction[0] + ray.direction[1] * ray.direction[1] +
                  ray.direction[2] * ray.direction[2]);
    for (int k = 0; k < 3; ++k) ray.direction[k] /= n;
    const double o[3] = {ray.origin[0], ray.origin[1], ray.origin[2]};
    const double dir[3] = {ray.direction[0], ray.direction[1], ray.direction[2]};
    bool near_tangent = false;
    const std::vector<double> roots = torus_roots(o, dir, major, minor, &near_tangent);
    bool grazing = near_tangent;
    for (double t : roots) {
      const double p[3] = {o[0] + t * dir[0], o[1] + t * dir[1], o[2] + t * dir[2]};
      const double rho = std::sqrt(p[0] * p[0] + p[1] * p[1]);
      const double normal[3] = {(rho - major) * p[0] / rho, (rho - major) * p[1] / rho, p[2]};
      const double cosine = (normal[0] * dir[0] + normal[1] * dir[1] + normal[2] * dir[2]) / minor;
      grazing = grazing || std::fabs(cosine) < kMinCosine;
    }
    if (grazing) continue;
    double expected = 0;
    for (size_t k = 0; k + 1 < roots.size(); k += 2) expected += roots[k + 1] - roots[k];
    ThicknessResult result;
    ASSERT_EQ(scene.thickness(ray, 0, &result), Status::kOk);
    ++checked;
    const double tolerance = 2.0 * roots.size() * deviation / kMinCosine + 1e-5;
    if (std::fabs(result.thickness - expected) > tolerance || result.crossings != roots.size()) {
      if (++outliers <= 5) {
        ADD_FAILURE() << "ray " << i << ": thickness " << result.thickness << " expected "
                      << expected << " (tolerance " << tolerance << "), crossings "
                      << result.crossings << " expected " << roots.size();
      }
    }
  }
  EXPECT_EQ(outliers, 0);
  EXPECT_GT(checked, kRays * 7 / 10) << "too many grazing rays skipped";
}

TEST(QueryRays, FirstHitAndAllHitsOnSphere) {
  Fixture f;
  const SimpleMesh mesh = test::icosphere(5);
  TriangleScene scene;
  ASSERT_EQ(f.build(scene, mesh), Status::kOk);
  std::mt19937 rng(9);
  for (int i = 0; i < 10000; ++i) {
    float d[3];
    random_unit(rng, d);
    Ray ray;
    for (int k = 0; k < 3; ++k) {
      ray.origin[k] = 5 * d[k];
      ray.direction[k] = -d[k];
    }
    RayHit hit;
    ASSERT_TRUE(scene.first_hit(ray, &hit));
    ASSERT_NEAR(hit.t, 4.0f, 1e-3f);
    ASSERT_LT(hit.facing, 0.0f);
    RayHit hits[8];
    size_t count = 0;
    ASSERT_EQ(scene.all_hits(ray, hits, 8, &count), Status::kOk);
    ASSERT_EQ(count, 2u);
    ASSERT_NEAR(hits[1].t, 6.0f, 1e-3f);
    ASSERT_GT(hits[1].facing, 0.0f);
    ASSERT_EQ(scene.all_hits(ray, hits, 1, &count), Status::kBufferTooSmall);
    Ray away = ray;
    for (int k = 0; k < 3; ++k) away.direction[k] = d[k];
    ASSERT_FALSE(scene.first_hit(away, &hit));
  }
  // From random points inside: thickness is the distance to the exit (sphere within 1e-3).
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (int i = 0; i < 10000; ++i) {
    float o[3], d[3];
    random_unit(rng, o);
    random_unit(rng, d);
    const float r = 0.95f * std::cbrt(unit(rng));
    Ray ray;
    double od = 0, oo = 0;
    for (int k = 0; k < 3; ++k) {
      ray.origin[k] = r * o[k];
      ray.direction[k] = d[k];
      od += double{ray.origin[k]} * d[k];
      oo += double{ray.origin[k]} * ray.origin[k];
    }
    const double exit = -od + std::sqrt(od * od - oo + 1.0);
    ThicknessResult result;
    ASSERT_EQ(scene.thickness(ray, 0, &result), Status::kOk);
    ASSERT_EQ(result.crossings, 1u);
    ASSERT_NEAR(result.thickness, exit, 1e-3) << i;
  }
  Ray inside;
  inside.origin[0] = inside.origin[1] = inside.origin[2] = 0;
  inside.direction[0] = 1;
  inside.direction[1] = inside.direction[2] = 0;
  ThicknessResult result;
  ASSERT_EQ(scene.thickness(inside, 0, &result), Status::kOk);
  EXPECT_NEAR(result.thickness, 1.0f, 1e-3f);
  EXPECT_EQ(result.crossings, 1u);
}

// Embree asserts (and Debian's build aborts) on a ray component beyond +-1.844e18: no C++ entry
// point hands it one, and check_rays() names the ray and component.
TEST(QueryRays, OutOfRangeRaysNeverReachEmbree) {
  Fixture f(1);
  const SimpleMesh mesh = test::icosphere(2);
  TriangleScene scene;
  ASSERT_EQ(f.build(scene, mesh), Status::kOk);
  Ray ray;
  for (int k = 0; k < 3; ++k) ray.origin[k] = ray.direction[k] = 0;
  ray.origin[2] = 3;
  ray.direction[2] = -2e18f;
  RayHit hit;
  EXPECT_FALSE(scene.first_hit(ray, &hit));
  RayHit hits[8];
  size_t count = 5;
  EXPECT_EQ(scene.all_hits(ray, hits, 8, &count), Status::kInvalidArgument);
  EXPECT_EQ(count, 0u);
  ThicknessResult thickness;
  ray.direction[2] = -1;
  ray.origin[0] = -1e30f;
  EXPECT_EQ(scene.thickness(ray, 0, &thickness), Status::kInvalidArgument);
  EXPECT_TRUE(std::isnan(thickness.thickness));
  float t = 0;
  first_hits(scene, ray.origin, ray.direction, 1, kInfinity, {&t, nullptr, nullptr, nullptr});
  EXPECT_TRUE(std::isinf(t));

  Diagnostics diag;
  const float origins[6] = {0, 0, 3, 0, 0, 3};
  const float directions[6] = {0, 0, -1, 0, 1.9e18f, -1};
  EXPECT_EQ(check_rays(origins, directions, 2, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("ray 1 direction y is 1.9e+18, outside +-1e+18"),
            std::string::npos)
      << diag.message();
  EXPECT_EQ(check_rays(origins, directions, 1, diag), Status::kOk);
  // At the bound: traced.
  ray.origin[0] = 0;
  ray.origin[2] = kMaxRayCoordinate;
  ray.direction[2] = -kMaxRayCoordinate;
  EXPECT_TRUE(scene.first_hit(ray, &hit));
}

TEST(QueryScene, RejectsBadMeshesWithMessages) {
  Fixture f;
  SimpleMesh mesh = test::icosphere(1);
  TriangleScene scene;
  mesh.positions[7] = std::nanf("");
  EXPECT_EQ(f.build(scene, mesh), Status::kNonFinite);
  EXPECT_NE(std::string(f.diag.message()).find("vertex 2"), std::string::npos) << f.diag.message();
  mesh = test::icosphere(1);
  mesh.triangles[5] = 1000;
  EXPECT_EQ(f.build(scene, mesh), Status::kInvalidArgument);
  EXPECT_NE(std::string(f.diag.message()).find("triangle 1 refers to vertex 1000"),
            std::string::npos);
  SimpleMesh empty;
  EXPECT_EQ(f.build(scene, empty), Status::kNullArgument);
  SceneOptions options;
  options.quality = static_cast<RTCBuildQuality>(7);
  EXPECT_EQ(f.build(scene, test::icosphere(1), options), Status::kInvalidArgument);
  Fixture small(1, 4096);
  EXPECT_EQ(small.build(scene, test::icosphere(3)), Status::kOutOfMemory);
  EXPECT_NE(std::string(small.diag.message()).find("raise arena_bytes"), std::string::npos);
}

TEST(QueryScene, MemoryBudgetRefusesCleanlyAndPeakIsReported) {
  Fixture f(1);
  const SimpleMesh mesh = test::icosphere(5);
  const int64_t baseline = f.device.bytes_in_use();
  int64_t peak = 0;
  {
    TriangleScene scene;
    ASSERT_EQ(f.build(scene, mesh), Status::kOk);
    peak = scene.embree_peak_bytes();
    EXPECT_GT(scene.embree_steady_bytes(), 0);
    EXPECT_GE(peak, scene.embree_steady_bytes());
    EXPECT_EQ(f.device.bytes_in_use() - baseline, scene.embree_steady_bytes());
  }
  EXPECT_EQ(f.device.bytes_in_use(), baseline) << "Embree memory returned on release";
  const Arena::Mark mark = f.arena.mark();
  {
    SceneOptions tight;
    tight.memory_budget_bytes = static_cast<size_t>(peak / 4);
    TriangleScene scene;
    EXPECT_EQ(f.build(scene, mesh, tight), Status::kOutOfMemory);
    EXPECT_NE(std::string(f.diag.message()).find("memory budget"), std::string::npos)
        << f.diag.message();
    EXPECT_EQ(f.arena.mark(), mark) << "a failed build gives its arena space back";
    EXPECT_EQ(f.device.bytes_in_use(), baseline);
  }
  {
    SceneOptions enough;
    enough.memory_budget_bytes = static_cast<size_t>(peak);
    TriangleScene scene;
    EXPECT_EQ(f.build(scene, mesh, enough), Status::kOk) << f.diag.message();
    EXPECT_LE(scene.embree_peak_bytes(), peak);
  }
  size_t steady = 0, estimated_peak = 0;
  TriangleScene::embree_bytes_estimate(mesh.triangle_count(), SceneOptions{}, &steady,
                                       &estimated_peak);
  EXPECT_GE(static_cast<int64_t>(estimated_peak), peak) << "the estimate is an upper bound here";
}

TEST(QuerySurfaceDistance, ConcentricSpheresAndIdentity) {
  Fixture f;
  const SimpleMesh unit = test::icosphere(4, 10.0);  // radius 10 mm
  const SimpleMesh bigger = test::icosphere(3, 13.0);
  TriangleScene a, b, a_again;
  ASSERT_EQ(f.build(a, unit), Status::kOk);
  ASSERT_EQ(f.build(b, bigger), Status::kOk);
  ASSERT_EQ(f.build(a_again, unit), Status::kOk);
  SurfaceDistanceReport report;
  std::vector<float> per_vertex(unit.vertex_count());
  SurfaceDistanceOptions options;
  options.per_vertex_a = per_vertex.data();
  ASSERT_EQ(surface_distance(a, b, options, f.arena, &report, f.diag), Status::kOk);
  // Vertices of A lie on r = 10; B lies between its inner radius and 13.
  EXPECT_NEAR(report.a_to_b.mean, 3.0, 0.15);
  EXPECT_NEAR(report.b_to_a.mean, 3.0, 0.05);
  EXPECT_NEAR(report.a_to_b.median, report.a_to_b.mean, 0.15);
  EXPECT_LE(report.a_to_b.mean, report.a_to_b.rms + 1e-9);
  EXPECT_LE(report.a_to_b.rms, report.a_to_b.max + 1e-9);
  EXPECT_NEAR(report.a_to_b.weight, 4 * M_PI * 100, 4 * M_PI * 100 * 0.01);
  EXPECT_EQ(report.b_to_a.fraction_above[0], 1.0);  // all beyond 2 mm
  EXPECT_EQ(report.b_to_a.fraction_above[2], 0.0);  // none beyond 4 mm
  EXPECT_NEAR(report.average_symmetric, 3.0, 0.1);
  EXPECT_EQ(report.max_symmetric, std::max(report.a_to_b.max, report.b_to_a.max));
  EXPECT_NEAR(report.squared_symmetric,
              report.a_to_b.rms * report.a_to_b.rms + report.b_to_a.rms * report.b_to_a.rms, 1e-9);
  for (float d : per_vertex) ASSERT_NEAR(d, 3.0f, 0.2f);

  ASSERT_EQ(surface_distance(a, a_again, {}, f.arena, &report, f.diag), Status::kOk);
  EXPECT_EQ(report.max_symmetric, 0.0);

  // ROI: only the upper half of A is sampled; outside it the per-vertex output is NaN.
  std::vector<uint8_t> roi(unit.vertex_count());
  for (uint32_t v = 0; v < unit.vertex_count(); ++v) roi[v] = unit.positions[3 * v + 2] > 0;
  options.roi_a = roi.data();
  ASSERT_EQ(surface_distance(a, b, options, f.arena, &report, f.diag), Status::kOk);
  EXPECT_NEAR(report.a_to_b.weight, 2 * M_PI * 100, 2 * M_PI * 100 * 0.05);
  for (uint32_t v = 0; v < unit.vertex_count(); ++v)
    ASSERT_EQ(std::isnan(per_vertex[v]), roi[v] == 0);
  std::fill(roi.begin(), roi.end(), 0);
  EXPECT_EQ(surface_distance(a, b, options, f.arena, &report, f.diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(f.diag.message()).find("empty ROI"), std::string::npos);
}

// Two sheets 0.02 apart (less than their triangles' size), a few per mille out of plane: the
// ring balls of one sheet reach the other, so their clearances must see it.
SimpleMesh two_close_sheets(uint32_t n, float gap, std::mt19937& rng) {
  std::uniform_real_distribution<float> jitter(-0.002f, 0.002f);
  SimpleMesh mesh;
  for (int sheet = 0; sheet < 2; ++sheet) {
    const uint32_t base = mesh.vertex_count();
    for (uint32_t i = 0; i <= n; ++i) {
      for (uint32_t j = 0; j <= n; ++j) {
        const float z = (sheet == 0 ? 0.5f : -0.5f) * gap + jitter(rng);
        mesh.positions.insert(mesh.positions.end(), {float(i) / n, float(j) / n, z});
      }
    }
    for (uint32_t i = 0; i < n; ++i) {
      for (uint32_t j = 0; j < n; ++j) {
        const uint32_t a = base + i * (n + 1) + j, b = a + n + 1;
        if (sheet == 0) {
          mesh.triangles.insert(mesh.triangles.end(), {a, b, b + 1, a, b + 1, a + 1});
        } else {
          mesh.triangles.insert(mesh.triangles.end(), {a, b + 1, b, a, a + 1, b + 1});
        }
      }
    }
  }
  return mesh;
}

// Ring certificates answer most near-surface queries of a sorted batch without a traversal;
// the answers stay brute force's, bit for bit, also where another sheet passes close by, near
// a vertex whose ring is too large to certify (a fan of 40 triangles), on vertices and edges.
TEST(QueryClosestPoint, RingCertificatesEqualBruteForceAndSkipTheTraversal) {
  Fixture f(1);
  std::mt19937 rng(29);
  struct Case {
    const char* name;
    SimpleMesh mesh;
    float offset;  // queries: random vertices moved up to this far in a random direction
    double min_from_ring;
    double max_from_ring;
  };
  SimpleMesh sheets = two_close_sheets(24, 0.02f, rng);
  SimpleMesh fan;
  fan.positions = {0, 0, 0.3f};
  for (uint32_t k = 0; k < 40; ++k) {
    const double angle = 2 * M_PI * k / 40;
    fan.positions.insert(fan.positions.end(),
                         {float(std::cos(angle)), float(std::sin(angle)), 0.0f});
  }
  for (uint32_t k = 0; k < 40; ++k)
    fan.triangles.insert(fan.triangles.end(), {0, 1 + k, 1 + (k + 1) % 40});
  // Every triangle of the fan shares the apex, so every ring holds all 40 (over capacity) and
  // none certifies: all go through the BVH.
  Case cases[] = {{"sphere", test::icosphere(4), 0.03f, 0.8, 1.0},
                  {"two close sheets", std::move(sheets), 0.03f, 0.05, 0.5},
                  {"fan", std::move(fan), 0.2f, 0.0, 0.0}};
  for (Case& c : cases) {
    SCOPED_TRACE(c.name);
    TriangleScene scene;
    SceneOptions options;
    options.ring_certificates = true;
    ASSERT_EQ(f.build(scene, c.mesh, options), Status::kOk) << f.diag.message();
    std::vector<float> points;
    std::uniform_int_distribution<uint32_t> any_vertex(0, c.mesh.vertex_count() - 1);
    std::uniform_real_distribution<float> length(0.0f, c.offset);
    for (int q = 0; q < 3000; ++q) {
      const float* v = &c.mesh.positions[3 * any_vertex(rng)];
      float d[3];
      random_unit(rng, d);
      const float s = q % 7 == 0 ? 0.0f : length(rng);  // every 7th exactly on a vertex
      points.insert(points.end(), {v[0] + s * d[0], v[1] + s * d[1], v[2] + s * d[2]});
    }
    // Sequential hinted calls in Morton order, as the batch makes them.
    std::vector<uint64_t> order(points.size() / 3);
    for (size_t i = 0; i < order.size(); ++i) {
      order[i] = uint64_t{scene.morton_code(&points[3 * i])} << 32 | i;
    }
    std::sort(order.begin(), order.end());
    uint32_t hint = kInvalidId;
    size_t from_ring = 0;
    for (const uint64_t entry : order) {
      const float* p = &points[3 * (entry & 0xFFFFFFFFu)];
      ClosestPoint fast, brute;
      ASSERT_TRUE(scene.closest_point(p, kInfinity, &fast, &hint));
      ASSERT_TRUE(scene.brute_force_closest_point(p, kInfinity, &brute));
      expect_same(fast, brute, entry & 0xFFFFFFFFu);
      from_ring += fast.from_ring;
    }
    const double fraction = double(from_ring) / order.size();
    std::printf("%s: %.3f of the sorted queries answered from a ring\n", c.name, fraction);
    EXPECT_GE(fraction, c.min_from_ring);
    EXPECT_LE(fraction, c.max_from_ring);
    // The batch call (sorts itself) agrees.
    std::vector<float> distances(order.size());
    std::vector<uint32_t> triangles(order.size());
    closest_points(scene, points.data(), order.size(), kInfinity, false,
                   {nullptr, triangles.data(), nullptr, distances.data()});
    for (size_t q = 0; q < order.size(); ++q) {
      ClosestPoint brute;
      ASSERT_TRUE(scene.brute_force_closest_point(&points[3 * q], kInfinity, &brute));
      ASSERT_EQ(triangles[q], brute.triangle) << q;
      ASSERT_EQ(distances[q], brute.distance) << q;
    }
  }
}

TEST(QueryNoAllocation, HundredThousandQueriesAllocateNothing) {
  Fixture f;
  const SimpleMesh mesh = test::icosphere(4);
  TriangleScene scene, other, certified;
  ASSERT_EQ(f.build(scene, mesh), Status::kOk);
  SceneOptions rings;
  rings.ring_certificates = true;
  ASSERT_EQ(f.build(certified, mesh, rings), Status::kOk);
  ASSERT_EQ(f.build(other, test::icosphere(3, 1.1)), Status::kOk);
  std::mt19937 rng(1);
  std::vector<float> points(3 * 100000);
  for (size_t i = 0; i < points.size() / 3; ++i) random_unit(rng, &points[3 * i]);
  SurfaceDistanceReport report;
  std::vector<float> distances(points.size() / 3);
  std::vector<float> hit_t(points.size() / 3);
  std::vector<float> directions(points.size());
  for (size_t i = 0; i < points.size(); ++i) directions[i] = -points[i];
  // Warm up once (first calls may touch lazily initialised state in the runtime, also on the
  // pool's worker threads).
  ClosestPoint c;
  ASSERT_TRUE(scene.closest_point(points.data(), kInfinity, &c));
  closest_points(scene, points.data(), distances.size(), kInfinity, false,
                 {nullptr, nullptr, nullptr, distances.data()});
  closest_points(certified, points.data(), distances.size(), kInfinity, false,
                 {nullptr, nullptr, nullptr, distances.data()});
  first_hits(scene, points.data(), directions.data(), hit_t.size(), kInfinity,
             {hit_t.data(), nullptr, nullptr, nullptr});
  test::AllocationCounter counter;
  size_t found = 0;
  for (size_t i = 0; i < points.size() / 3; ++i) {
    found += scene.closest_point(&points[3 * i], kInfinity, &c);
    Ray ray;
    for (int k = 0; k < 3; ++k) {
      ray.origin[k] = 2 * points[3 * i + k];
      ray.direction[k] = -points[3 * i + k];
    }
    RayHit hit;
    found += scene.first_hit(ray, &hit);
    ThicknessResult thickness;
    found += scene.thickness(ray, 0, &thickness) == Status::kOk;
  }
  for (int round = 0; round < 10; ++round) {
    ASSERT_EQ(surface_distance(scene, other, {}, f.arena, &report, f.diag), Status::kOk);
  }
  // Batch closest points (the Morton-ordered path, 2 threads) and batch first hits.
  for (int round = 0; round < 3; ++round) {
    closest_points(scene, points.data(), distances.size(), kInfinity, round == 1,
                   {nullptr, nullptr, nullptr, distances.data()});
    closest_points(certified, points.data(), distances.size(), kInfinity, round == 1,
                   {nullptr, nullptr, nullptr, distances.data()});
    first_hits(scene, points.data(), directions.data(), hit_t.size(), kInfinity,
               {hit_t.data(), nullptr, nullptr, nullptr});
  }
  EXPECT_EQ(counter.allocations(), 0u) << test::allocation_counter_mechanism();
  EXPECT_EQ(found, 3 * points.size() / 3);
}

}  // namespace
}  // namespace ssm::query
