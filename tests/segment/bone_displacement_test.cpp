// The bone rule (segment/bone_displacement.h) on profiles whose crossings are known exactly.
#include "segment/bone_displacement.h"

#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

#include "support/volumes.h"

namespace ssm {
namespace {

// A profile of n samples `spacing` apart from the linear function a + b * s (s in mm from the
// vertex): its crossing of `level` is at s = (level - a) / b.
std::vector<double> linear(int n, double spacing, double a, double b) {
  std::vector<double> p(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) p[static_cast<size_t>(i)] = a + b * (i - 0.5 * (n - 1)) * spacing;
  return p;
}

TEST(BoneDisplacement, FindsTheOuterCrossingOfALinearEdgeExactly) {
  // bone falling outward: 500 HU at the vertex, -200 HU/mm; level 100 -> s = +2 mm
  const BoneSurfaceDecision d = bone_surface_decision(linear(41, 0.25, 500, -200), 0.25, 100);
  ASSERT_TRUE(d.found);
  EXPECT_NEAR(d.offset, 2.0, 1e-12);
  // the same edge sampled off the grid of the crossing: linear interpolation is still exact
  const BoneSurfaceDecision e = bone_surface_decision(linear(20, 0.37, 500, -200), 0.37, 100);
  ASSERT_TRUE(e.found);
  EXPECT_NEAR(e.offset, 2.0, 1e-12);
}

TEST(BoneDisplacement, TheInnerTableIsNeverACandidate) {
  // rising outward (air inside, bone outside): no crossing from bone to less dense tissue
  EXPECT_FALSE(bone_surface_decision(linear(41, 0.25, 0, 200), 0.25, 100).found);
  // all bone, all air: none either
  EXPECT_FALSE(bone_surface_decision(std::vector<double>(9, 1000), 1, 100).found);
  EXPECT_FALSE(bone_surface_decision(std::vector<double>(9, -1000), 1, 100).found);
}

TEST(BoneDisplacement, TheCrossingNearestToTheVertexWins) {
  // a shell 2 mm thick outside the vertex and another far inside: samples 1 mm apart, the
  // vertex at sample 5 (of 11); bone at samples 0-1 and 6-7
  const std::vector<double> p = {1000, 1000, 0, 0, 0, 0, 1000, 1000, 0, 0, 0};
  const BoneSurfaceDecision d = bone_surface_decision(p, 1.0, 500);
  ASSERT_TRUE(d.found);
  EXPECT_NEAR(d.offset, 2.5, 1e-12);  // between samples 7 and 8
}

TEST(BoneDisplacement, BadArgumentsAreRefusedByName) {
  Image image = test::zero_volume(4, 4, 4, 1, 1, 1);
  const std::vector<float> positions = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const std::vector<uint32_t> triangles = {0, 1, 2};
  std::vector<geometry::Vec3d> out;
  Diagnostics diag;
  ProfileGeometry one;
  one.samples = 1;
  EXPECT_EQ(bone_displacements(image, positions, triangles, one, 100, &out, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("N_p >= 2"), std::string::npos);
  ProfileGeometry fine;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(bone_displacements(image, positions, triangles, fine, nan, &out, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("finite level"), std::string::npos);
}

}  // namespace
}  // namespace ssm
