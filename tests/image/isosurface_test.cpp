// The isosurface extraction against analytic volumes: a ball's distance field on a grid gives a
// closed, consistently outward-oriented surface of genus 0 whose vertices lie on the sphere
// within a small fraction of a voxel and which encloses the ball's volume; spacing, origin and
// axes place it physically; levels outside the range give nothing; bad arguments are named.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <utility>

#include "image/isosurface.h"

namespace ssm {
namespace {

// value = radius - |x - centre| on an n^3 grid (physical coordinates).
Image ball(size_t n, double spacing[3], double origin[3], double centre[3], double radius) {
  Image image;
  image.dimension = 3;
  for (int a = 0; a < 3; ++a) {
    image.size[a] = n;
    image.spacing[a] = spacing[a];
    image.origin[a] = origin[a];
  }
  image.values.resize(n * n * n);
  for (size_t z = 0; z < n; ++z) {
    for (size_t y = 0; y < n; ++y) {
      for (size_t x = 0; x < n; ++x) {
        const double p[3] = {origin[0] + x * spacing[0], origin[1] + y * spacing[1],
                             origin[2] + z * spacing[2]};
        const double r = std::sqrt(std::pow(p[0] - centre[0], 2) + std::pow(p[1] - centre[1], 2) +
                                   std::pow(p[2] - centre[2], 2));
        image.values[(z * n + y) * n + x] = static_cast<float>(radius - r);
      }
    }
  }
  return image;
}

void expect_sphere(const Isosurface& s, const double centre[3], double radius, double tolerance) {
  ASSERT_GT(s.triangles.size(), 300u);
  double worst = 0;
  for (size_t i = 0; i < s.positions.size(); i += 3) {
    const double r = std::sqrt(std::pow(s.positions[i] - centre[0], 2) +
                               std::pow(s.positions[i + 1] - centre[1], 2) +
                               std::pow(s.positions[i + 2] - centre[2], 2));
    worst = std::max(worst, std::fabs(r - radius));
  }
  EXPECT_LT(worst, tolerance);
  // Closed and consistently oriented: every directed edge once, its reverse once.
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  double volume = 0;
  for (size_t t = 0; t < s.triangles.size(); t += 3) {
    for (int k = 0; k < 3; ++k) ++directed[{s.triangles[t + k], s.triangles[t + (k + 1) % 3]}];
    const float* a = &s.positions[3 * size_t{s.triangles[t]}];
    const float* b = &s.positions[3 * size_t{s.triangles[t + 1]}];
    const float* c = &s.positions[3 * size_t{s.triangles[t + 2]}];
    volume += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
               a[2] * (b[0] * c[1] - b[1] * c[0])) /
              6.0;
  }
  size_t bad = 0;
  for (const auto& [edge, count] : directed) {
    const auto reverse = directed.find({edge.second, edge.first});
    bad += count == 1 && reverse != directed.end() && reverse->second == 1 ? 0 : 1;
  }
  EXPECT_EQ(bad, 0u) << "edges not shared by exactly two triangles in opposite directions";
  const auto vertices = static_cast<int64_t>(s.positions.size() / 3);
  const auto faces = static_cast<int64_t>(s.triangles.size() / 3);
  EXPECT_EQ(vertices - static_cast<int64_t>(directed.size() / 2) + faces, 2) << "genus 0";
  const double ball_volume = 4.0 / 3.0 * M_PI * radius * radius * radius;
  EXPECT_NEAR(volume, ball_volume, 0.02 * ball_volume) << "outward orientation, enclosed volume";
}

TEST(Isosurface, BallGivesAClosedOutwardSphereWithinAVoxelFraction) {
  double spacing[3] = {1, 1, 1}, origin[3] = {0, 0, 0}, centre[3] = {15.3, 14.6, 15.1};
  const Image image = ball(32, spacing, origin, centre, 11.0);
  Isosurface surface;
  Diagnostics diag;
  ASSERT_EQ(extract_isosurface(image, 0.0, 0, &surface, diag), Status::kOk) << diag.message();
  expect_sphere(surface, centre, 11.0, 0.05);
}

TEST(Isosurface, SpacingAndOriginPlaceTheSurface) {
  double spacing[3] = {2.0, 1.5, 3.0}, origin[3] = {-30, 10, 5}, centre[3] = {2, 35, 40};
  const Image image = ball(40, spacing, origin, centre, 20.0);
  Isosurface surface;
  Diagnostics diag;
  ASSERT_EQ(extract_isosurface(image, 0.0, 0, &surface, diag), Status::kOk) << diag.message();
  // The distance field is exact at grid points; linear along edges up to 3 mm long the error
  // is a small fraction of the largest spacing.
  expect_sphere(surface, centre, 20.0, 0.1 * 3.0);
}

TEST(Isosurface, LevelsOutsideTheRangeAndBadArgumentsGiveNothing) {
  double spacing[3] = {1, 1, 1}, origin[3] = {0, 0, 0}, centre[3] = {8, 8, 8};
  const Image image = ball(16, spacing, origin, centre, 5.0);
  Isosurface surface;
  Diagnostics diag;
  ASSERT_EQ(extract_isosurface(image, 100.0, 0, &surface, diag), Status::kOk);
  EXPECT_TRUE(surface.triangles.empty());
  EXPECT_EQ(extract_isosurface(image, NAN, 0, &surface, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("level"), std::string::npos);
  EXPECT_EQ(extract_isosurface(image, 0.0, 1, &surface, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("channel 1"), std::string::npos);
  Image flat = image;
  flat.dimension = 2;
  EXPECT_EQ(extract_isosurface(flat, 0.0, 0, &surface, diag), Status::kInvalidArgument);
}

}  // namespace
}  // namespace ssm
