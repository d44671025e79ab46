// UvLocator against brute force over all triangles, vertex round trips, snapping at the boundary;
// distortion statistics against hand-computed cases.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "param/param_test_support.h"
#include "param/parameterization.h"

namespace ssm::param {
namespace {

struct Mapped {
  test::Patch patch;
  std::vector<double> uv;
};

Mapped hemisphere_on_polygon() {
  Mapped m{test::sphere_cap(4, 0.0), {}};
  Diagnostics diag;
  std::vector<uint32_t> loop, corners;
  std::vector<double> fractions, boundary;
  EXPECT_EQ(boundary_loop(m.patch.view(), &loop, diag), Status::kOk);
  const size_t n = loop.size();
  test::corners_by_arc(m.patch, loop, {loop[0], loop[n / 3], loop[2 * n / 3]}, &corners,
                       &fractions);
  EXPECT_EQ(place_boundary(m.patch.view(), loop, corners, fractions, BaseDomain::kPolygon,
                           &boundary, diag),
            Status::kOk);
  EXPECT_EQ(parameterize_mean_value(m.patch.view(), loop, boundary, &m.uv, nullptr, diag),
            Status::kOk);
  return m;
}

// Barycentric weights of (u, v) in face f, and the distance from the point to the triangle.
void brute_force(const std::vector<double>& uv, const std::vector<uint32_t>& triangles, size_t f,
                 double u, double v, double w[3], double* distance) {
  const double* q[3] = {&uv[2 * size_t{triangles[3 * f]}], &uv[2 * size_t{triangles[3 * f + 1]}],
                        &uv[2 * size_t{triangles[3 * f + 2]}]};
  const double det =
      (q[1][0] - q[0][0]) * (q[2][1] - q[0][1]) - (q[1][1] - q[0][1]) * (q[2][0] - q[0][0]);
  for (int k = 0; k < 3; ++k) {
    const double* a = q[(k + 1) % 3];
    const double* b = q[(k + 2) % 3];
    w[k] = ((a[0] - u) * (b[1] - v) - (a[1] - v) * (b[0] - u)) / det;
  }
  if (w[0] >= 0 && w[1] >= 0 && w[2] >= 0) {
    *distance = 0;
    return;
  }
  *distance = 1e300;
  for (int k = 0; k < 3; ++k) {
    const double* a = q[k];
    const double* b = q[(k + 1) % 3];
    const double dx = b[0] - a[0], dy = b[1] - a[1];
    const double t =
        std::clamp(((u - a[0]) * dx + (v - a[1]) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
    *distance = std::min(*distance, std::hypot(a[0] + t * dx - u, a[1] + t * dy - v));
  }
}

TEST(ParamUvLocator, AgreesWithBruteForceOnRandomPoints) {
  const Mapped m = hemisphere_on_polygon();
  UvLocator locator;
  Diagnostics diag;
  ASSERT_EQ(locator.build(m.uv, m.patch.triangles, diag), Status::kOk) << diag.message();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> box(-1.1, 1.1);
  const size_t faces = m.patch.triangles.size() / 3;
  size_t inside = 0, outside = 0;
  for (int q = 0; q < 600; ++q) {
    const double u = box(rng), v = box(rng);
    double nearest = 1e300;
    std::vector<size_t> containing;
    for (size_t f = 0; f < faces; ++f) {
      double w[3], distance;
      brute_force(m.uv, m.patch.triangles, f, u, v, w, &distance);
      nearest = std::min(nearest, distance);
      if (distance == 0) containing.push_back(f);
    }
    uint32_t face = 0;
    double bary[3];
    const bool found = locator.locate(u, v, &face, bary);
    if (nearest > 1e-8) {
      EXPECT_FALSE(found) << u << " " << v;
      ++outside;
      continue;
    }
    ASSERT_TRUE(found) << u << " " << v;
    ++inside;
    EXPECT_NE(std::find(containing.begin(), containing.end(), face), containing.end());
    double ru = 0, rv = 0;
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(bary[k], 0.0);
      ru += bary[k] * m.uv[2 * size_t{m.patch.triangles[3 * face + k]}];
      rv += bary[k] * m.uv[2 * size_t{m.patch.triangles[3 * face + k]} + 1];
    }
    EXPECT_NEAR(ru, u, 1e-12);
    EXPECT_NEAR(rv, v, 1e-12);
  }
  EXPECT_GT(inside, 100u);  // both branches are exercised (the domain is a triangle)
  EXPECT_GT(outside, 100u);
}

TEST(ParamUvLocator, VerticesRoundTripAndBoundarySnaps) {
  const Mapped m = hemisphere_on_polygon();
  UvLocator locator;
  Diagnostics diag;
  ASSERT_EQ(locator.build(m.uv, m.patch.triangles, diag), Status::kOk);
  for (uint32_t v = 0; v < m.patch.vertex_count(); ++v) {
    uint32_t face = 0;
    double bary[3];
    ASSERT_TRUE(locator.locate(m.uv[2 * v], m.uv[2 * v + 1], &face, bary)) << v;
    int corner = -1;
    for (int k = 0; k < 3; ++k) corner = m.patch.triangles[3 * face + k] == v ? k : corner;
    ASSERT_GE(corner, 0) << "vertex " << v << " located in face " << face
                         << " which does not use it";
    EXPECT_NEAR(bary[corner], 1.0, 1e-9);
  }
  // Boundary edge midpoints pushed out by 5e-10 snap back onto that edge; 1e-6 out is not found.
  std::vector<uint32_t> loop;
  ASSERT_EQ(boundary_loop(m.patch.view(), &loop, diag), Status::kOk);
  for (size_t i = 0; i < loop.size(); ++i) {
    const double* a = &m.uv[2 * size_t{loop[i]}];
    const double* b = &m.uv[2 * size_t{loop[(i + 1) % loop.size()]}];
    const double mx = 0.5 * (a[0] + b[0]), my = 0.5 * (a[1] + b[1]);
    // Outward normal of a ccw loop: (dy, -dx).
    const double dx = b[0] - a[0], dy = b[1] - a[1], len = std::hypot(dx, dy);
    uint32_t face = 0;
    double bary[3];
    ASSERT_TRUE(locator.locate(mx + 5e-10 * dy / len, my - 5e-10 * dx / len, &face, bary)) << i;
    double su = 0;
    for (int k = 0; k < 3; ++k) su += bary[k] * m.uv[2 * size_t{m.patch.triangles[3 * face + k]}];
    EXPECT_NEAR(su, mx, 1e-9);
    EXPECT_FALSE(locator.locate(mx + 1e-6 * dy / len, my - 1e-6 * dx / len, &face, bary)) << i;
  }
  uint32_t face = 0;
  double bary[3];
  EXPECT_FALSE(locator.locate(std::nan(""), 0.0, &face, bary));
}

TEST(ParamUvLocator, RejectsBadInput) {
  UvLocator locator;
  Diagnostics diag;
  const std::vector<double> uv = {0, 0, 1, 0, 0, 1};
  EXPECT_EQ(locator.build(std::vector<double>{0, 0, 1}, std::vector<uint32_t>{0, 1, 2}, diag),
            Status::kInvalidArgument);
  EXPECT_EQ(locator.build(uv, std::vector<uint32_t>{0, 1, 3}, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("face 0 uses vertex 3"), std::string::npos)
      << diag.message();
  EXPECT_EQ(locator.build(std::vector<double>{0, 0, 1, 0, 0, std::nan("")},
                          std::vector<uint32_t>{0, 1, 2}, diag),
            Status::kNonFinite);
  ASSERT_EQ(locator.build(uv, std::vector<uint32_t>{0, 1, 2}, diag), Status::kOk);
  uint32_t face = 7;
  double bary[3];
  ASSERT_TRUE(locator.locate(0.25, 0.25, &face, bary));
  EXPECT_EQ(face, 0u);
  EXPECT_NEAR(bary[0], 0.5, 1e-15);
  EXPECT_NEAR(bary[1], 0.25, 1e-15);
  EXPECT_NEAR(bary[2], 0.25, 1e-15);
}

TEST(ParamDistortion, IsometryAndKnownStretch) {
  // Two triangles of the unit square mapped to themselves: no distortion.
  test::Patch square;
  square.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  square.triangles = {0, 1, 2, 0, 2, 3};
  const std::vector<double> same = {0, 0, 1, 0, 1, 1, 0, 1};
  Distortion d = measure_distortion(square.view(), same);
  EXPECT_EQ(d.faces, 2u);
  EXPECT_NEAR(d.area_log_max_abs, 0.0, 1e-15);
  EXPECT_NEAR(d.conformal_max, 1.0, 1e-12);
  // uv stretched by 2 in u: area shares unchanged, conformal ratio 2.
  const std::vector<double> stretched = {0, 0, 2, 0, 2, 1, 0, 1};
  d = measure_distortion(square.view(), stretched);
  EXPECT_NEAR(d.area_log_max_abs, 0.0, 1e-15);
  EXPECT_NEAR(d.conformal_mean, 2.0, 1e-12);
  // Vertex 1 moved to u = 3: face 0 gets 3/4 of the uv area and face 1 1/4, both 1/2 in 3D, so
  // |d| = log 1.5 and log 2.
  const std::vector<double> uneven = {0, 0, 3, 0, 1, 1, 0, 1};
  d = measure_distortion(square.view(), uneven);
  EXPECT_NEAR(d.area_log_max_abs, std::log(2.0), 1e-12);
  EXPECT_NEAR(d.area_log_mean_abs, 0.5 * (std::log(1.5) + std::log(2.0)), 1e-12);
  // A flipped uv face is counted as degenerate, not measured.
  const std::vector<double> flipped = {0, 0, 1, 0, 1, 1, 2, -1};
  d = measure_distortion(square.view(), flipped);
  EXPECT_EQ(d.degenerate, 1u);
  EXPECT_EQ(check_orientation(square.view(), flipped).flipped, 1u);
  EXPECT_EQ(check_orientation(square.view(), same).flipped, 0u);
  EXPECT_NEAR(check_orientation(square.view(), same).min_signed_area, 0.5, 1e-15);
}

}  // namespace
}  // namespace ssm::param
