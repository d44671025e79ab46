// Model-based segmentation (Alg. 5.1) and constrained free-form deformation (Alg. 5.2) on
// synthetic volumes whose truth is known: a shape model of ellipsoids (three modes: the axes)
// recovers a known instance's surface from a volume made from that instance (the distance to
// it falls with every stage: pose first, then shape, then finer profiles); the free-form step
// then follows a bump the model cannot represent, stays in its narrow band and never makes the
// surface intersect itself. Triangle-triangle intersection against hand-made cases.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "image/diffusion.h"
#include "model/model_builder.h"
#include "geometry/point_triangle.h"
#include "model/model_file.h"
#include "segment/label_metrics.h"
#include "segment/model_segmentation.h"
#include "segment/scan_convert.h"
#include "support/analytic_meshes.h"
#include "support/volumes.h"

namespace ssm {
namespace {

using geometry::Vec3d;

struct EllipsoidModel {
  test::SimpleMesh unit = test::icosphere(3, 1.0);
  std::vector<std::byte> bytes;
  model::ModelView view;

  EllipsoidModel() {
    std::mt19937_64 rng(5);
    std::normal_distribution<double> n(0, 1);
    std::vector<Eigen::Matrix3Xd> shapes;
    for (int s = 0; s < 12; ++s) {
      const double axes[3] = {20 + 3 * n(rng), 15 + 2 * n(rng), 12 + 2 * n(rng)};
      Eigen::Matrix3Xd shape(3, unit.vertex_count());
      for (uint32_t v = 0; v < unit.vertex_count(); ++v) {
        for (int a = 0; a < 3; ++a) shape(a, v) = axes[a] * unit.positions[3 * v + a];
      }
      shapes.push_back(shape);
    }
    model::BuildOptions options;
    options.align = false;
    options.date = "2000-01-01T00:00:00Z";
    model::ModelContents contents;
    Diagnostics diag;
    EXPECT_EQ(model::build_model(shapes, unit.triangles, options, &contents, nullptr, diag),
              Status::kOk)
        << diag.message();
    EXPECT_EQ(model::serialize_model(contents, &bytes, diag), Status::kOk) << diag.message();
    EXPECT_EQ(model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
  }
};

// A CT-like volume of a closed mesh: liver 110 HU inside, fat -100 outside, blurred (sigma
// 1 mm) with noise (SD 5 HU), then diffused as Table 5.1 step 1; `truth` gets the
// scan-converted mesh.
Image liver_like_volume(std::span<const float> positions, std::span<const uint32_t> triangles,
                        Image* truth) {
  Image image = test::zero_volume(52, 44, 40, 1.2, 1.2, 1.5);
  image.origin[0] = -30.6;
  image.origin[1] = -25.8;
  image.origin[2] = -29.25;
  std::vector<unsigned char> mask;
  Diagnostics diag;
  EXPECT_EQ(scan_convert(positions, triangles, image, &mask, diag), Status::kOk);
  *truth = mask_to_label_map(mask, image);
  for (size_t i = 0; i < mask.size(); ++i) image.values[i] = mask[i] ? 110.0f : -100.0f;
  EXPECT_EQ(gaussian_smooth(&image, 1.0, diag), Status::kOk);
  std::mt19937 rng(11);
  std::normal_distribution<float> noise(0.0f, 5.0f);
  for (float& v : image.values) v += noise(rng);
  // Table 5.1 step 1: the displacements are computed on the diffused image
  EXPECT_EQ(diffuse(&image, table51_pass(1), diag), Status::kOk);
  EXPECT_EQ(diffuse(&image, table51_pass(2), diag), Status::kOk);
  return image;
}

// Mean and maximum distance of the vertices of `points` to the surface of `truth` (brute
// force over the triangles): the image fixes the surface, not where on it a vertex sits.
struct SurfaceError {
  double mean = 0, maximum = 0;
};
SurfaceError surface_error(std::span<const float> points, std::span<const float> truth,
                           std::span<const uint32_t> triangles) {
  auto at = [](std::span<const float> p, uint32_t v) {
    return Vec3d{p[3 * v], p[3 * v + 1], p[3 * v + 2]};
  };
  SurfaceError e;
  const size_t m = points.size() / 3;
  for (uint32_t v = 0; v < m; ++v) {
    double best = 1e300;
    for (size_t t = 0; t < triangles.size(); t += 3) {
      best = std::min(best, geometry::closest_point_on_triangle(
                                at(points, v), at(truth, triangles[t]), at(truth, triangles[t + 1]),
                                at(truth, triangles[t + 2]))
                                .squared_distance);
    }
    e.mean += std::sqrt(best) / static_cast<double>(m);
    e.maximum = std::max(e.maximum, std::sqrt(best));
  }
  return e;
}

LiverIntensityModel intensities() {
  LiverIntensityModel m;
  m.liver_mean = 110;
  m.liver_tolerance = 25;
  m.min_gradient = 12.5;
  m.minimum = 0;
  return m;
}

LabelMetrics metrics_of(std::span<const float> positions, std::span<const uint32_t> triangles,
                        const Image& truth) {
  std::vector<unsigned char> mask;
  Diagnostics diag;
  EXPECT_EQ(scan_convert(positions, triangles, truth, &mask, diag), Status::kOk);
  fill_holes(&mask, truth.size);
  LabelMetrics m;
  EXPECT_EQ(compare_label_maps(mask_to_label_map(mask, truth), truth, -1, &m, diag), Status::kOk)
      << diag.message();
  return m;
}

TEST(ModelSegmentation, PoseThenShapeRecoversAKnownInstance) {
  const EllipsoidModel model;
  ASSERT_EQ(model.view.mode_count, 3u);
  ModelState truth_state;
  truth_state.weights = {static_cast<float>(1.2 * std::sqrt(model.view.variances[0])),
                         static_cast<float>(-0.8 * std::sqrt(model.view.variances[1])),
                         static_cast<float>(0.5 * std::sqrt(model.view.variances[2]))};
  truth_state.pose.scale = 1.05;
  truth_state.pose.rotation =
      Eigen::AngleAxisd(8 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  truth_state.pose.translation = Eigen::Vector3d(3, -2, 1.5);
  std::vector<float> truth_points;
  Diagnostics diag;
  ASSERT_EQ(model_positions(model.view, truth_state, &truth_points, diag), Status::kOk);
  Image truth;
  const Image image = liver_like_volume(truth_points, model.view.triangles, &truth);

  ModelState state;
  state.weights.assign(3, 0.0f);
  std::vector<float> points;
  ASSERT_EQ(model_positions(model.view, state, &points, diag), Status::kOk);
  std::vector<SurfaceError> errors = {surface_error(points, truth_points, model.view.triangles)};

  // Table 5.1's order: the pose (L = 30 mm), then the shape, then the shape on finer profiles
  SsmStageOptions pose;
  pose.profile = {30, 30};
  SsmStageOptions shape;
  shape.shape = true;
  shape.modes = 3;
  shape.profile = {20, 40};
  shape.epsilon = 0.05;
  SsmStageOptions fine = shape;
  fine.profile = {10, 50};
  for (const SsmStageOptions& stage : {pose, shape, fine}) {
    StageReport report;
    ASSERT_EQ(fit_model_stage(model.view, image, intensities(), stage, &state, &report, diag),
              Status::kOk)
        << diag.message();
    EXPECT_TRUE(report.converged);
    EXPECT_GT(report.moved_fraction, 0.99);
    ASSERT_EQ(model_positions(model.view, state, &points, diag), Status::kOk);
    errors.push_back(surface_error(points, truth_points, model.view.triangles));
  }
  EXPECT_GT(errors[0].mean, 1.5);
  for (size_t k = 1; k < errors.size(); ++k) EXPECT_LT(errors[k].mean, errors[k - 1].mean) << k;
  // The image's edge: the blurred, voxelised surface - its gradient maximum lies about 0.3 mm
  // inside the mesh (a blurred convex surface's inflection moves inward by about sigma^2 / R;
  // at the true surface the rule moves vertices inward by 0.29 mm on average). So: within a
  // third of a voxel on average and about one voxel at worst (voxels 1.2 x 1.2 x 1.5 mm).
  EXPECT_LT(errors.back().mean, 0.4);
  EXPECT_LT(errors.back().maximum, 1.5);
  const LabelMetrics m = metrics_of(points, model.view.triangles, truth);
  EXPECT_GT(m.dice, 0.97);
  EXPECT_LT(m.average_distance, 0.3);
  EXPECT_LT(std::fabs(m.relative_volume_difference), 7);

  SsmStageOptions too_many = shape;
  too_many.modes = 4;
  EXPECT_EQ(fit_model_stage(model.view, image, intensities(), too_many, &state, nullptr, diag),
            Status::kInvalidArgument);
}

TEST(FreeForm, FollowsABumpWithinTheBandWithoutSelfIntersection) {
  const EllipsoidModel model;
  ModelState state;
  state.weights.assign(3, 0.0f);
  std::vector<float> mean;
  Diagnostics diag;
  ASSERT_EQ(model_positions(model.view, state, &mean, diag), Status::kOk);
  // the truth: the mean ellipsoid with a bump of up to 5 mm around the +x tip
  std::vector<float> bumped = mean;
  for (size_t v = 0; v < bumped.size() / 3; ++v) {
    const Vec3d u{model.unit.positions[3 * v], model.unit.positions[3 * v + 1],
                  model.unit.positions[3 * v + 2]};
    const double lift = 5 * std::exp(-(std::pow(u.y, 2) + std::pow(u.z, 2)) / 0.2) * (u.x > 0);
    bumped[3 * v] += static_cast<float>(lift * u.x);
    bumped[3 * v + 1] += static_cast<float>(lift * u.y);
    bumped[3 * v + 2] += static_cast<float>(lift * u.z);
  }
  Image truth;
  const Image image = liver_like_volume(bumped, model.view.triangles, &truth);
  const LabelMetrics before = metrics_of(mean, model.view.triangles, truth);

  // Table 5.1 steps 13 and 14 (band 6 mm here): L = 30 mm, N_p = 60, then L = 10 mm, N_p = 50
  FreeFormOptions options;
  options.profile = {30, 60};
  options.band_radius = 6;
  options.epsilon = 0.04;
  options.max_iterations = 30;
  std::vector<float> points = mean;
  StageReport report;
  ASSERT_EQ(free_form_stage(image, intensities(), mean, model.view.triangles, options, &points,
                            &report, diag),
            Status::kOk)
      << diag.message();
  options.profile = {10, 50};
  ASSERT_EQ(free_form_stage(image, intensities(), mean, model.view.triangles, options, &points,
                            &report, diag),
            Status::kOk)
      << diag.message();
  const LabelMetrics after = metrics_of(points, model.view.triangles, truth);
  const SurfaceError error_before = surface_error(mean, bumped, model.view.triangles);
  const SurfaceError error_after = surface_error(points, bumped, model.view.triangles);
  EXPECT_GT(error_before.maximum, 4.5);
  // the bump is followed to within about a voxel, the rest stays at the image's edge (see the
  // model test: 0.3 mm inside the sharp surface)
  EXPECT_LT(error_after.maximum, 2.0);
  EXPECT_LT(error_after.mean, 0.4);
  EXPECT_LT(after.maximum_distance, before.maximum_distance - 2);
  EXPECT_EQ(self_intersections(points, model.view.triangles), 0u);
  double farthest = 0;
  for (size_t v = 0; v < points.size() / 3; ++v) {
    const Vec3d d{points[3 * v] - mean[3 * v], points[3 * v + 1] - mean[3 * v + 1],
                  points[3 * v + 2] - mean[3 * v + 2]};
    farthest = std::max(farthest, geometry::norm(d));
  }
  EXPECT_LE(farthest, 6 + 1e-4);  // the narrow band
  EXPECT_GT(farthest, 3.0);       // it reached into the bump
}

TEST(FreeForm, TriangleIntersectionOracles) {
  const Vec3d a[3] = {{0, 0, 0}, {2, 0, 0}, {0, 2, 0}};
  const Vec3d crossing[3] = {{0.5, 0.5, -1}, {0.5, 0.5, 1}, {3, 3, 0.2}};
  const Vec3d above[3] = {{0.5, 0.5, 0.1}, {1, 0.5, 1}, {0.5, 1, 1}};
  const Vec3d beside[3] = {{3, 3, -1}, {3, 3, 1}, {5, 5, 0}};
  EXPECT_TRUE(triangles_intersect(a, crossing));
  EXPECT_TRUE(triangles_intersect(crossing, a));
  EXPECT_FALSE(triangles_intersect(a, above));
  EXPECT_FALSE(triangles_intersect(a, beside));
  test::SimpleMesh sphere = test::icosphere(2, 10.0);
  EXPECT_EQ(self_intersections(sphere.positions, sphere.triangles), 0u);
  for (int k = 0; k < 3; ++k) sphere.positions[k] *= -1.3f;  // vertex 0 pushed through
  EXPECT_GT(self_intersections(sphere.positions, sphere.triangles), 0u);
}

// Random triangle pairs (many crossing, many near misses, some sharing a plane's side) against
// an independent oracle: non-coplanar triangles intersect exactly when an edge of one meets the
// other; the meeting point is the edge's crossing of the plane, and it lies on the triangle
// when the closest point of the triangle to it is itself (geometry/point_triangle.h).
TEST(FreeForm, TriangleIntersectionAgainstAnEdgeCrossingOracle) {
  auto edge_meets = [](const Vec3d& p, const Vec3d& q, const Vec3d t[3]) {
    const Vec3d n = geometry::cross(t[1] - t[0], t[2] - t[0]);
    const double dp = geometry::dot(n, p - t[0]), dq = geometry::dot(n, q - t[0]);
    if (dp * dq > 0 || dp == dq) return false;
    const Vec3d x = p + (q - p) * (dp / (dp - dq));
    return geometry::closest_point_on_triangle(x, t[0], t[1], t[2]).squared_distance < 1e-20;
  };
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  int crossing = 0;
  for (int pair = 0; pair < 20000; ++pair) {
    Vec3d a[3], b[3];
    for (int i = 0; i < 3; ++i) {
      a[i] = {u(rng), u(rng), u(rng)};
      b[i] = Vec3d{u(rng), u(rng), u(rng)} * 0.8 + Vec3d{0.3, 0.2, 0.1};
    }
    bool oracle = false;
    for (int i = 0; i < 3; ++i) {
      oracle = oracle || edge_meets(a[i], a[(i + 1) % 3], b) || edge_meets(b[i], b[(i + 1) % 3], a);
    }
    crossing += oracle ? 1 : 0;
    ASSERT_EQ(triangles_intersect(a, b), oracle) << pair;
    ASSERT_EQ(triangles_intersect(b, a), oracle) << pair;
  }
  EXPECT_GT(crossing, 2000);  // both outcomes are exercised
  EXPECT_LT(crossing, 18000);
}

}  // namespace
}  // namespace ssm
