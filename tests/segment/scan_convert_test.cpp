// Scan conversion and hole filling (Table 5.1 steps 12 and 15): an icosphere on a rotated,
// anisotropic grid gives exactly the voxels whose centres lie inside the polyhedron (every
// centre nearer than the polyhedron's inradius is inside, every centre beyond the sphere
// outside), its volume matches the analytic ball within partial-volume tolerance, and
// interior holes (3-D) and holes in slices (2-D) are filled while the outside stays.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "segment/label_metrics.h"
#include "segment/profiles.h"
#include "segment/scan_convert.h"
#include "support/analytic_meshes.h"
#include "support/volumes.h"

namespace ssm {
namespace {

TEST(ScanConvert, SphereMatchesTheAnalyticBall) {
  constexpr double kRadius = 9.0;
  test::SimpleMesh sphere = test::icosphere(4, kRadius);
  const geometry::Vec3d centre{1.3, -2.2, 0.7};
  for (size_t v = 0; v < sphere.vertex_count(); ++v) {
    sphere.positions[3 * v] += static_cast<float>(centre.x);
    sphere.positions[3 * v + 1] += static_cast<float>(centre.y);
    sphere.positions[3 * v + 2] += static_cast<float>(centre.z);
  }
  Image grid = test::zero_volume(44, 40, 26, 0.5, 0.6, 0.9);
  const double c = std::cos(0.4), s = std::sin(0.4);
  const double axes[3][3] = {{c, 0, -s}, {0, 1, 0}, {s, 0, c}};
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) grid.axis[a][b] = axes[a][b];
  }
  // the ball's centre 11 / 12 / 11.25 mm along the axes: 2 mm or more of margin on every side
  const double along[3] = {11, 12, 11.25};
  const double centre_xyz[3] = {centre.x, centre.y, centre.z};
  for (int b = 0; b < 3; ++b) {
    grid.origin[b] = centre_xyz[b];
    for (int a = 0; a < 3; ++a) grid.origin[b] -= along[a] * axes[a][b];
  }
  std::vector<unsigned char> mask;
  Diagnostics diag;
  ASSERT_EQ(scan_convert(sphere.positions, sphere.triangles, grid, &mask, diag), Status::kOk)
      << diag.message();
  VoxelFrame frame;
  ASSERT_EQ(frame.init(grid, diag), Status::kOk);
  // inradius of the level-4 icosphere: the smallest distance of a face plane from the centre
  double inradius = kRadius;
  for (size_t t = 0; t < sphere.triangle_count(); ++t) {
    geometry::Vec3d p[3];
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = sphere.triangles[3 * t + k];
      p[k] = geometry::Vec3d{sphere.positions[3 * v], sphere.positions[3 * v + 1],
                             sphere.positions[3 * v + 2]} -
             centre;
    }
    const geometry::Vec3d n = geometry::unit(geometry::cross(p[1] - p[0], p[2] - p[0]));
    inradius = std::min(inradius, std::fabs(geometry::dot(n, p[0])));
  }
  EXPECT_GT(inradius, kRadius - 0.05);
  size_t count = 0, analytic = 0, wrong = 0;
  for (size_t z = 0; z < grid.size[2]; ++z) {
    for (size_t y = 0; y < grid.size[1]; ++y) {
      for (size_t x = 0; x < grid.size[0]; ++x) {
        const geometry::Vec3d w = frame.to_world({double(x), double(y), double(z)});
        const double d = geometry::norm(w - centre);
        const bool in = mask[(z * grid.size[1] + y) * grid.size[0] + x] != 0;
        count += in;
        analytic += d < kRadius;
        if ((d < inradius - 1e-4 && !in) || (d > kRadius + 1e-4 && in)) ++wrong;
      }
    }
  }
  EXPECT_EQ(wrong, 0u);
  const double voxel = 0.5 * 0.6 * 0.9;
  const double volume = 4.0 / 3.0 * M_PI * kRadius * kRadius * kRadius;
  // partial volume: within half a voxel thickness of shell (area x 0.5 mm) of the ball
  const double tolerance = 4 * M_PI * kRadius * kRadius * 0.5 * 0.9 / voxel / 2;
  EXPECT_NEAR(static_cast<double>(count), volume / voxel, tolerance);
  EXPECT_NEAR(static_cast<double>(count), static_cast<double>(analytic), 0.01 * analytic);

  // an inverted (clockwise) mesh gives the same voxels: parity ignores orientation
  test::SimpleMesh flipped = sphere;
  for (size_t t = 0; t < flipped.triangle_count(); ++t) {
    std::swap(flipped.triangles[3 * t + 1], flipped.triangles[3 * t + 2]);
  }
  std::vector<unsigned char> again;
  ASSERT_EQ(scan_convert(flipped.positions, flipped.triangles, grid, &again, diag), Status::kOk);
  EXPECT_EQ(again, mask);
  const std::vector<uint32_t> bad = {0, 1, 99999};
  EXPECT_EQ(scan_convert(sphere.positions, bad, grid, &again, diag), Status::kInvalidArgument);
}

TEST(ScanConvert, FillsInteriorHolesAndSliceHoles) {
  // a hollow ball (shell between 4 and 7 voxels): the cavity is an interior hole
  const size_t n[3] = {20, 20, 20};
  std::vector<unsigned char> mask(8000, 0);
  size_t cavity = 0;
  for (size_t z = 0; z < 20; ++z) {
    for (size_t y = 0; y < 20; ++y) {
      for (size_t x = 0; x < 20; ++x) {
        const double r = std::hypot(x - 9.5, y - 9.5, z - 9.5);
        mask[(z * 20 + y) * 20 + x] = (r >= 4 && r < 7) ? 1 : 0;
        cavity += r < 4;
      }
    }
  }
  std::vector<unsigned char> filled = mask;
  EXPECT_EQ(fill_holes(&filled, n), cavity);
  for (size_t i = 0; i < 8000; ++i) {
    const size_t x = i % 20, y = (i / 20) % 20, z = i / 400;
    EXPECT_EQ(filled[i] != 0, std::hypot(x - 9.5, y - 9.5, z - 9.5) < 7) << i;
  }
  // a tube along z: open at both ends, so no 3-D hole, but every slice has a 2-D hole
  std::vector<unsigned char> tube(8000, 0);
  size_t inner = 0;
  for (size_t z = 0; z < 20; ++z) {
    for (size_t y = 0; y < 20; ++y) {
      for (size_t x = 0; x < 20; ++x) {
        const double r = std::hypot(x - 9.5, y - 9.5);
        tube[(z * 20 + y) * 20 + x] = (r >= 3 && r < 6) ? 1 : 0;
        inner += r < 3;
      }
    }
  }
  std::vector<unsigned char> copy = tube;
  EXPECT_EQ(fill_holes(&copy, n), 0u);
  EXPECT_EQ(copy, tube);
  EXPECT_EQ(fill_slice_holes(&copy, n), inner);
}

}  // namespace
}  // namespace ssm
