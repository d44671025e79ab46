// The fixed-memory closest-point tree against brute force over every element: triangles of a
// perturbed sphere with degenerate ones mixed in, bare points, queries near and far, after a
// refit, with warm-start radii, and with the heap untouched by build, refit and queries.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "bvh/closest_point_tree.h"
#include "geometry/point_triangle.h"
#include "support/alloc_counter.h"
#include "support/analytic_meshes.h"

namespace ssm::bvh {
namespace {

struct Soup {
  std::vector<double> positions;
  std::vector<uint32_t> triangles;
};

// An icosphere with jittered vertices plus degenerate triangles: a needle (collinear corners)
// and a point (three equal corners) inside and outside the sphere.
Soup soup(uint64_t seed) {
  const test::SimpleMesh sphere = test::icosphere(3, 40.0);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-1.5, 1.5);
  Soup out;
  for (float c : sphere.positions) out.positions.push_back(c + jitter(rng));
  out.triangles = sphere.triangles;
  const auto base = static_cast<uint32_t>(out.positions.size() / 3);
  const double extra[] = {0,  0, 0, 5,  5, 5, 10, 10, 10,  // collinear
                          60, 0, 0, 60, 0, 0, 60, 0,  0};  // one point
  out.positions.insert(out.positions.end(), std::begin(extra), std::end(extra));
  out.triangles.insert(out.triangles.end(),
                       {base, base + 1, base + 2, base + 3, base + 4, base + 5});
  return out;
}

ClosestHit brute_triangles(const Soup& s, const double p[3]) {
  ClosestHit best;
  best.squared_distance = INFINITY;
  for (uint32_t t = 0; t < s.triangles.size() / 3; ++t) {
    auto corner = [&](int k) {
      const double* q = &s.positions[3 * size_t{s.triangles[3 * t + k]}];
      return geometry::Vec3d{q[0], q[1], q[2]};
    };
    const geometry::TrianglePoint c =
        geometry::closest_point_on_triangle({p[0], p[1], p[2]}, corner(0), corner(1), corner(2));
    if (c.squared_distance < best.squared_distance) {
      best.squared_distance = c.squared_distance;
      best.element = t;
    }
  }
  return best;
}

std::vector<double> queries(uint64_t seed, size_t count) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> radius(0, 1);
  std::vector<double> out;
  for (size_t i = 0; i < count; ++i) {
    double d[3] = {normal(rng), normal(rng), normal(rng)};
    const double length = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    // Half near the surface (radius 40 +- 3), half anywhere out to 200.
    const double r = i % 2 == 0 ? 37 + 6 * radius(rng) : 200 * radius(rng);
    for (double c : d) out.push_back(r * c / length);
  }
  return out;
}

struct Tree {
  std::vector<std::byte> memory;
  Arena arena;
  ClosestPointTree<double> tree;
  explicit Tree(uint32_t capacity)
      : memory(ClosestPointTree<double>::bytes_required(capacity)),
        arena(memory.data(), memory.size()) {
    EXPECT_EQ(tree.init(capacity, arena), Status::kOk);
  }
};

TEST(ClosestPointTree, TrianglesMatchBruteForceBeforeAndAfterRefit) {
  Soup s = soup(1);
  const auto count = static_cast<uint32_t>(s.triangles.size() / 3);
  Tree t(count + 10);
  const std::vector<double> points = queries(2, 600);
  std::vector<ClosestHit> hits(points.size() / 3);
  size_t allocations = 0;
  for (int round = 0; round < 2; ++round) {
    {
      test::AllocationCounter counter;
      if (round == 0) {
        ASSERT_EQ(t.tree.build_triangles(s.positions.data(), s.triangles.data(), count),
                  Status::kOk);
      } else {
        t.tree.refit();
      }
      for (size_t i = 0; i < hits.size(); ++i) {
        ASSERT_TRUE(t.tree.closest(&points[3 * i], INFINITY, &hits[i]));
      }
      allocations += counter.allocations();
    }
    EXPECT_LE(t.tree.node_count(), count + 1);
    for (size_t i = 0; i < hits.size(); ++i) {
      const ClosestHit truth = brute_triangles(s, &points[3 * i]);
      // Equal distances may come from different triangles (shared edges): compare distances.
      ASSERT_DOUBLE_EQ(hits[i].squared_distance, truth.squared_distance) << "query " << i;
      ClosestHit again;
      ASSERT_DOUBLE_EQ(t.tree.squared_distance_to(&points[3 * i], hits[i].element, &again),
                       truth.squared_distance);
    }
    // Move every vertex (same topology) for the refit round: a squash and a shift.
    for (size_t v = 0; v < s.positions.size() / 3; ++v) {
      s.positions[3 * v] = 1.3 * s.positions[3 * v] + 7;
      s.positions[3 * v + 2] *= 0.6;
    }
  }
  EXPECT_EQ(allocations, 0u) << test::allocation_counter_mechanism();
}

TEST(ClosestPointTree, PointsMatchBruteForce) {
  const Soup s = soup(3);
  const auto count = static_cast<uint32_t>(s.positions.size() / 3);
  Tree t(count);
  ASSERT_EQ(t.tree.build_points(s.positions.data(), count), Status::kOk);
  const std::vector<double> points = queries(4, 600);
  for (size_t i = 0; i < points.size() / 3; ++i) {
    const double* p = &points[3 * i];
    double best = INFINITY;
    for (uint32_t v = 0; v < count; ++v) {
      double sum = 0;
      for (int c = 0; c < 3; ++c)
        sum += (p[c] - s.positions[3 * v + c]) * (p[c] - s.positions[3 * v + c]);
      best = std::min(best, sum);
    }
    ClosestHit hit;
    ASSERT_TRUE(t.tree.closest(p, INFINITY, &hit));
    ASSERT_DOUBLE_EQ(hit.squared_distance, best);
  }
}

TEST(ClosestPointTree, StartRadiusPrunesButNeverChangesTheAnswer) {
  const Soup s = soup(5);
  const auto count = static_cast<uint32_t>(s.triangles.size() / 3);
  Tree t(count);
  ASSERT_EQ(t.tree.build_triangles(s.positions.data(), s.triangles.data(), count), Status::kOk);
  const std::vector<double> points = queries(6, 300);
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<uint32_t> any(0, count - 1);
  for (size_t i = 0; i < points.size() / 3; ++i) {
    const double* p = &points[3 * i];
    ClosestHit full, warm, guess;
    ASSERT_TRUE(t.tree.closest(p, INFINITY, &full));
    // The distance to any triangle is an upper bound; the true closest one attains it.
    const double bound = std::sqrt(t.tree.squared_distance_to(p, any(rng), &guess));
    ASSERT_TRUE(t.tree.closest(p, bound, &warm));
    ASSERT_DOUBLE_EQ(warm.squared_distance, full.squared_distance);
    ASSERT_TRUE(t.tree.closest(p, std::sqrt(full.squared_distance), &warm));
    ASSERT_DOUBLE_EQ(warm.squared_distance, full.squared_distance);
    // A radius below the answer finds nothing.
    if (full.squared_distance > 1e-6) {
      EXPECT_FALSE(t.tree.closest(p, 0.5 * std::sqrt(full.squared_distance), &warm));
    }
  }
}

TEST(ClosestPointTree, CapacityAndEmptyInputAreRefused) {
  const Soup s = soup(9);
  Tree t(10);
  EXPECT_EQ(t.tree.build_triangles(s.positions.data(), s.triangles.data(), 11),
            Status::kInvalidArgument);
  EXPECT_EQ(t.tree.build_points(s.positions.data(), 0), Status::kInvalidArgument);
  ClosestHit hit;
  const double p[3] = {0, 0, 0};
  EXPECT_FALSE(t.tree.closest(p, INFINITY, &hit));
  std::vector<std::byte> small(64);
  Arena arena(small.data(), small.size());
  ClosestPointTree<float> tiny;
  EXPECT_EQ(tiny.init(1000, arena), Status::kOutOfMemory);
}

}  // namespace
}  // namespace ssm::bvh
