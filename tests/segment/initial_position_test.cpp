// Sec. 5.5.6 on a synthetic abdomen whose lungs are known: a body in air, two lung lobes of
// -850 HU at the head-end face (the right one, at -x in LPS, the smaller, turned by 20 degrees).
// The right lobe is found (not the larger), its projected area's centre, angle and area are
// the ellipse's, its lower rim is the ellipsoid's lowest point; the same with the slice order
// reversed; without lungs, or with one, a named error; the model's top lands under the rim.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "segment/initial_position.h"
#include "support/volumes.h"

namespace ssm {
namespace {

constexpr double kSpacing = 3;

// 100 x 80 x 60 voxels of 3 mm centred on the origin; `reversed`: the slice axis points to the
// feet (index 0 is the head end)
Image abdomen(bool lungs, bool second_lung, bool reversed) {
  Image ct = test::zero_volume(100, 80, 60, kSpacing, kSpacing, kSpacing);
  for (int a = 0; a < 3; ++a) ct.origin[a] = -0.5 * (ct.size[a] - 1) * kSpacing;
  if (reversed) {
    ct.axis[2][2] = -1;
    ct.origin[2] = -ct.origin[2];
  }
  const double top = 0.5 * (ct.size[2] - 1) * kSpacing;  // world z of the head-end slice
  const double turn = 20 * M_PI / 180;
  for (size_t k = 0; k < ct.size[2]; ++k) {
    for (size_t j = 0; j < ct.size[1]; ++j) {
      for (size_t i = 0; i < ct.size[0]; ++i) {
        const double x = ct.origin[0] + i * kSpacing, y = ct.origin[1] + j * kSpacing;
        const double z = ct.origin[2] + static_cast<double>(k) * kSpacing * ct.axis[2][2];
        float v = -1000;
        if (std::pow(x / 130, 2) + std::pow(y / 100, 2) < 1) v = 40;
        // right lobe: centre (-60, 0, top), semi-axes 40 / 28 / 50 mm, turned by 20 degrees
        const double u = std::cos(turn) * (x + 60) + std::sin(turn) * y;
        const double w = -std::sin(turn) * (x + 60) + std::cos(turn) * y;
        if (lungs && std::pow(u / 40, 2) + std::pow(w / 28, 2) + std::pow((z - top) / 50, 2) < 1) {
          v = -850;
        }
        if (second_lung &&
            std::pow((x - 60) / 45, 2) + std::pow(y / 30, 2) + std::pow((z - top) / 60, 2) < 1) {
          v = -850;
        }
        test::voxel(ct, i, j, k) = v;
      }
    }
  }
  return ct;
}

TEST(InitialPosition, FindsTheRightLungLobeAndItsLowerRim) {
  for (bool reversed : {false, true}) {
    SCOPED_TRACE(reversed);
    const Image ct = abdomen(true, true, reversed);
    RightLung lung;
    Diagnostics diag;
    ASSERT_EQ(find_right_lung(ct, {}, &lung, diag), Status::kOk) << diag.message();
    EXPECT_LT(lung.voxels, lung.other_voxels);  // the smaller lobe, chosen by its side
    EXPECT_NEAR(lung.centre.x, -60, 1.0);
    EXPECT_NEAR(lung.centre.y, 0, 1.0);
    EXPECT_NEAR(lung.angle_deg, 20, 2.0);
    EXPECT_NEAR(lung.area_mm2, M_PI * 40 * 28, 0.06 * M_PI * 40 * 28);
    const double top = 0.5 * (ct.size[2] - 1) * kSpacing;
    EXPECT_NEAR(lung.centre.z, top - 50, kSpacing);  // the ellipsoid's lowest point
    // the half ellipsoid below the head-end face plus the half slab of the face's voxels
    const double volume = 2.0 / 3 * M_PI * 40 * 28 * 50 + M_PI * 40 * 28 * 0.5 * kSpacing;
    EXPECT_NEAR(lung.voxels * 27.0, volume, 0.05 * volume);
  }
}

TEST(InitialPosition, NamesWhatIsMissing) {
  RightLung lung;
  Diagnostics diag;
  EXPECT_EQ(find_right_lung(abdomen(false, false, false), {}, &lung, diag), Status::kNotFound);
  EXPECT_NE(std::string(diag.message()).find("no component below -600 HU"), std::string::npos)
      << diag.message();
  EXPECT_EQ(find_right_lung(abdomen(true, false, false), {}, &lung, diag), Status::kNotFound);
  EXPECT_NE(std::string(diag.message()).find("only one component"), std::string::npos)
      << diag.message();
}

TEST(InitialPosition, TheModelsTopLiesUnderTheRim) {
  // a mean shape of four points; its top (0, 0, 10) goes to the rim point minus the gap
  const std::vector<float> mean = {0, 0, 10, 20, 0, 0, -20, 5, -3, 0, -8, -10};
  model::ModelView view;
  view.point_count = 4;
  view.mean = mean;
  RightLung lung;
  lung.centre = {-60, 4, 30};
  lung.angle_deg = 50;
  LungPlacementOptions options;
  options.reference_angle_deg = 20;
  options.gap_mm = 5;
  model::Similarity pose;
  Diagnostics diag;
  ASSERT_EQ(liver_pose_below_lung(view, lung, options, &pose, diag), Status::kOk);
  const Eigen::Vector3d top = pose.apply(Eigen::Vector3d(0, 0, 10));
  EXPECT_NEAR(top.x(), -60, 1e-9);
  EXPECT_NEAR(top.y(), 4, 1e-9);
  EXPECT_NEAR(top.z(), 25, 1e-9);
  // turned by 50 - 20 = 30 degrees about +z
  const Eigen::Vector3d e = pose.apply(Eigen::Vector3d(1, 0, 10)) - top;
  EXPECT_NEAR(std::atan2(e.y(), e.x()) * 180 / M_PI, 30, 1e-9);
  for (uint32_t v = 0; v < 4; ++v) {
    const Eigen::Vector3d p(mean[3 * v], mean[3 * v + 1], mean[3 * v + 2]);
    EXPECT_LE(pose.apply(p).z(), 25 + 1e-9);
  }
  // an axis has no sign: 50 against 200 degrees is a turn of 30, not 150
  options.reference_angle_deg = 200;
  ASSERT_EQ(liver_pose_below_lung(view, lung, options, &pose, diag), Status::kOk);
  const Eigen::Vector3d f =
      pose.apply(Eigen::Vector3d(1, 0, 0)) - pose.apply(Eigen::Vector3d(0, 0, 0));
  EXPECT_NEAR(std::atan2(f.y(), f.x()) * 180 / M_PI, 30, 1e-9);
}

}  // namespace
}  // namespace ssm
