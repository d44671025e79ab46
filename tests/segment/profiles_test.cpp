// Intensity profiles and statistical profile models (Sec. 5.3, 5.5.4): trilinear sampling
// reproduces a linear function of the world position exactly on a rotated, anisotropic grid
// with an origin (and clamps outside), a profile's samples lie at the points of Sec. 5.5.4, the
// normals of a sphere are radial, and a profile model trained on balls finds the ball's edge
// from a surface 2 mm inside it.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "image/diffusion.h"
#include "segment/profiles.h"
#include "support/analytic_meshes.h"
#include "support/volumes.h"

namespace ssm {
namespace {

using geometry::Vec3d;

// A grid rotated by 30 degrees about z, spacing 0.8 / 1.1 / 1.7 mm, origin (-12, 5, 3).
Image rotated_grid(size_t n) {
  Image image = test::zero_volume(n, n, n, 0.8, 1.1, 1.7);
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  const double axes[3][3] = {{c, s, 0}, {-s, c, 0}, {0, 0, 1}};
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) image.axis[a][b] = axes[a][b];
  }
  image.origin[0] = -12;
  image.origin[1] = 5;
  image.origin[2] = 3;
  return image;
}

double linear(const Vec3d& p) { return 3 + 0.7 * p.x - 1.3 * p.y + 2.1 * p.z; }

Image linear_volume(size_t n) {
  Image image = rotated_grid(n);
  VoxelFrame frame;
  Diagnostics diag;
  EXPECT_EQ(frame.init(image, diag), Status::kOk);
  for (size_t z = 0; z < n; ++z) {
    for (size_t y = 0; y < n; ++y) {
      for (size_t x = 0; x < n; ++x) {
        test::voxel(image, x, y, z) =
            static_cast<float>(linear(frame.to_world({double(x), double(y), double(z)})));
      }
    }
  }
  return image;
}

TEST(Profiles, TrilinearIsExactForALinearFunctionInWorldCoordinates) {
  const Image image = linear_volume(12);
  VoxelFrame frame;
  Diagnostics diag;
  ASSERT_EQ(frame.init(image, diag), Status::kOk);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 11.0);
  for (int i = 0; i < 200; ++i) {
    const Vec3d index{u(rng), u(rng), u(rng)};
    const Vec3d world = frame.to_world(index);
    const Vec3d back = frame.to_index(world);
    EXPECT_NEAR(back.x, index.x, 1e-9);
    EXPECT_NEAR(back.z, index.z, 1e-9);
    bool inside = false;
    EXPECT_NEAR(sample_trilinear(image, frame, world, &inside), linear(world), 2e-4);
    EXPECT_TRUE(inside);
  }
  // outside: the value of the nearest border position
  const Vec3d beyond = frame.to_world({-3.0, 5.0, 5.0});
  bool inside = true;
  EXPECT_NEAR(sample_trilinear(image, frame, beyond, &inside),
              linear(frame.to_world({0.0, 5.0, 5.0})), 2e-4);
  EXPECT_FALSE(inside);
}

TEST(Profiles, SamplesLieAtTheProfilePointsOfSection554) {
  const Image image = linear_volume(20);
  VoxelFrame frame;
  Diagnostics diag;
  ASSERT_EQ(frame.init(image, diag), Status::kOk);
  const Vec3d x = frame.to_world({10, 10, 10});
  const Vec3d n = geometry::unit(Vec3d{1, 2, -0.5});
  const ProfileGeometry g{8.0, 9};
  std::vector<double> p(9);
  EXPECT_EQ(sample_profile(image, frame, x, n, g, p), 0);
  for (int i = 1; i <= 9; ++i) {
    const Vec3d xi = x + n * (((i - 1.0) / 8.0 - 0.5) * 8.0);
    EXPECT_NEAR(p[static_cast<size_t>(i - 1)], linear(xi), 2e-4) << i;
  }
  EXPECT_NEAR(p[4], linear(x), 2e-4);  // the centre sample is the vertex
  const ProfileGeometry long_one{200.0, 5};
  std::vector<double> q(5);
  EXPECT_EQ(sample_profile(image, frame, x, n, long_one, q), 4);  // all but the centre outside
}

TEST(Profiles, NormalsOfASphereAreRadial) {
  const test::SimpleMesh sphere = test::icosphere(3, 7.0);
  const std::vector<Vec3d> normals = vertex_normals(sphere.positions, sphere.triangles);
  for (size_t v = 0; v < normals.size(); ++v) {
    const Vec3d radial = geometry::unit(
        Vec3d{sphere.positions[3 * v], sphere.positions[3 * v + 1], sphere.positions[3 * v + 2]});
    EXPECT_GT(geometry::dot(normals[v], radial), 0.999) << v;
  }
}

// A ball of radius `radius` mm (value `inside`, outside 0) at the grid's centre, blurred by
// sigma 1 mm, with Gaussian noise.
Image ball_volume(double radius, double inside, double noise, unsigned seed) {
  Image image = test::zero_volume(40, 40, 40, 1, 1, 1);
  image.origin[0] = image.origin[1] = image.origin[2] = -19.5;
  for (size_t z = 0; z < 40; ++z) {
    for (size_t y = 0; y < 40; ++y) {
      for (size_t x = 0; x < 40; ++x) {
        const double r = std::hypot(x - 19.5, y - 19.5, z - 19.5);
        test::voxel(image, x, y, z) = r < radius ? static_cast<float>(inside) : 0.0f;
      }
    }
  }
  Diagnostics diag;
  EXPECT_EQ(gaussian_smooth(&image, 1.0, diag), Status::kOk);
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.0f, static_cast<float>(noise));
  for (float& v : image.values) v += n(rng);
  return image;
}

TEST(ProfileModels, MahalanobisSearchFindsTheEdgeItWasTrainedOn) {
  const test::SimpleMesh at_edge = test::icosphere(3, 12.0);
  std::vector<Image> images;
  for (int c = 0; c < 6; ++c) images.push_back(ball_volume(12.0, 90 + 4 * c, 3, 10 + c));
  std::vector<ProfileTrainingCase> cases;
  for (const Image& image : images) cases.push_back({&image, at_edge.positions});
  ProfileModel model;
  Diagnostics diag;
  ProfileModelOptions options;
  options.samples = 9;
  ASSERT_EQ(train_profile_model(cases, at_edge.triangles, options, &model, diag), Status::kOk)
      << diag.message();
  EXPECT_EQ(model.landmarks, at_edge.vertex_count());
  EXPECT_EQ(model.training_count, 6u);
  // the mean profile of every landmark falls across the edge (inside high, outside low)
  EXPECT_GT(model.means[0], 80);
  EXPECT_LT(model.means[8], 12);

  const Image unseen = ball_volume(12.0, 100, 3, 99);
  const test::SimpleMesh inside = test::icosphere(3, 10.0);  // 2 mm inside the edge
  ProfileSearchResult found;
  ASSERT_EQ(search_profiles(model, unseen, inside.positions, inside.triangles, 5, &found, diag),
            Status::kOk)
      << diag.message();
  size_t right = 0;
  double mean_radius = 0;
  for (size_t v = 0; v < found.offsets.size(); ++v) {
    if (found.offsets[v] == 2) ++right;
    const Vec3d x{inside.positions[3 * v] + found.displacements[v].x,
                  inside.positions[3 * v + 1] + found.displacements[v].y,
                  inside.positions[3 * v + 2] + found.displacements[v].z};
    mean_radius += geometry::norm(x) / static_cast<double>(found.offsets.size());
  }
  EXPECT_GT(right, found.offsets.size() * 95 / 100);
  EXPECT_NEAR(mean_radius, 12.0, 0.2);

  // a wrong vertex count is refused by name
  const test::SimpleMesh coarse = test::icosphere(2, 10.0);
  EXPECT_EQ(search_profiles(model, unseen, coarse.positions, coarse.triangles, 5, &found, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("landmarks"), std::string::npos);
  options.samples = 4;
  EXPECT_EQ(train_profile_model(cases, at_edge.triangles, options, &model, diag),
            Status::kInvalidArgument);
}

}  // namespace
}  // namespace ssm
