// Model-to-surface fitting (Alg. 6.1) against ground truth: a posed instance of a synthetic
// head model, retessellated (so no vertex correspondence is given), with and without a
// "pathological" bump that the region of interest excludes.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "fit/head_model.h"
#include "fit/surface_fit.h"
#include "query/query_device.h"
#include "query/surface_distance.h"
#include "query/triangle_scene.h"

namespace ssm::fit {
namespace {

struct Truth {
  TriangleMesh mesh;          // the target: the posed instance, each triangle split in four
  Eigen::Matrix3Xd vertices;  // the posed instance on the model's vertices
};

Truth posed_instance(const testing::HeadModel& head, uint64_t seed) {
  const model::ModelView& view = head.view;
  const Eigen::Index m = view.point_count;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXf>(view.mean.data(), 3 * m).cast<double>();
  for (uint32_t k = 0; k < view.mode_count; ++k) {
    x += std::sqrt(view.variances[k]) * normal(rng) *
         Eigen::Map<const Eigen::VectorXf>(view.modes.data() + k * 3 * m, 3 * m).cast<double>();
  }
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.25, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
  Truth out;
  out.vertices = ((1.1 * rotation) * Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, m)).colwise() +
                 Eigen::Vector3d(20, -35, 8);
  // 1-to-4 split: the same surface, another tessellation.
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> midpoint;
  for (Eigen::Index v = 0; v < m; ++v) {
    for (int c = 0; c < 3; ++c)
      out.mesh.positions.push_back(static_cast<float>(out.vertices(c, v)));
  }
  auto middle = [&](uint32_t a, uint32_t b) {
    const auto key = std::minmax(a, b);
    auto [it, inserted] = midpoint.try_emplace(key, static_cast<uint32_t>(out.mesh.vertex_count()));
    if (inserted) {
      const Eigen::Vector3d p = (out.vertices.col(a) + out.vertices.col(b)) / 2;
      for (int c = 0; c < 3; ++c) out.mesh.positions.push_back(static_cast<float>(p[c]));
    }
    return it->second;
  };
  for (size_t t = 0; t < view.triangles.size(); t += 3) {
    const uint32_t a = view.triangles[t], b = view.triangles[t + 1], c = view.triangles[t + 2];
    const uint32_t ab = middle(a, b), bc = middle(b, c), ca = middle(c, a);
    out.mesh.triangles.insert(out.mesh.triangles.end(),
                              {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca});
  }
  return out;
}

double mean_vertex_error(const std::vector<float>& fitted, const Eigen::Matrix3Xd& truth) {
  const Eigen::Map<const Eigen::Matrix3Xf> x(fitted.data(), 3, truth.cols());
  return (x.cast<double>() - truth).colwise().norm().mean();
}

// Mean symmetric surface distance (ASD) between two meshes: the measure that ignores sliding.
double asd(std::span<const float> a_positions, std::span<const uint32_t> a_triangles,
           const TriangleMesh& b) {
  Diagnostics diag;
  query::QueryDevice device;
  EXPECT_EQ(device.create(0, diag), Status::kOk);
  const query::SceneOptions options;
  const auto va = static_cast<uint32_t>(a_positions.size() / 3);
  const auto vb = static_cast<uint32_t>(b.vertex_count());
  const auto ta = static_cast<uint32_t>(a_triangles.size() / 3);
  const auto tb = static_cast<uint32_t>(b.face_count());
  std::vector<std::byte> memory(
      query::TriangleScene::arena_bytes_required(va, ta, device.thread_count(), options) +
      query::TriangleScene::arena_bytes_required(vb, tb, device.thread_count(), options) +
      query::surface_distance_scratch_bytes(va, vb));
  Arena arena(memory.data(), memory.size());
  query::TriangleScene scene_a, scene_b;
  EXPECT_EQ(
      scene_a.build(device, a_positions.data(), va, a_triangles.data(), ta, options, arena, diag),
      Status::kOk);
  EXPECT_EQ(
      scene_b.build(device, b.positions.data(), vb, b.triangles.data(), tb, options, arena, diag),
      Status::kOk);
  query::SurfaceDistanceReport report;
  EXPECT_EQ(query::surface_distance(scene_a, scene_b, {}, arena, &report, diag), Status::kOk);
  return report.average_symmetric;
}

TEST(SurfaceFit, RecoversAPosedRetessellatedInstance) {
  const testing::HeadModel head = testing::head_model();
  const Truth truth = posed_instance(head, 3);
  ASSERT_GT(truth.mesh.vertex_count(), 3 * head.view.point_count);
  std::vector<float> weights, fitted;
  SurfaceFitReport report;
  Diagnostics diag;
  ASSERT_EQ(fit_surface(head.view, truth.mesh.view(), SurfaceFitOptions{}, &weights, &fitted,
                        &report, diag),
            Status::kOk)
      << diag.message();
  // (The scale is not checked: the model's stretch modes can trade against it.)
  EXPECT_LT(report.distance.average_symmetric, 0.1) << report.iterations << " iterations";
  EXPECT_LT(mean_vertex_error(fitted, truth.vertices), 0.5);
  EXPECT_TRUE(report.converged);
}

TEST(SurfaceFit, RegionOfInterestIgnoresThePathology) {
  const testing::HeadModel head = testing::head_model();
  const Truth healthy = posed_instance(head, 8);
  // A 9 mm bump over one side of the forehead: the "affected region" of the target.
  TriangleMesh pathological = healthy.mesh;
  const Eigen::Vector3d centre = healthy.vertices.col(0);  // any surface point; a fixed one
  Eigen::Vector3d middle = healthy.vertices.rowwise().mean();
  std::vector<uint8_t> roi(head.view.point_count, 1);
  for (size_t v = 0; v < pathological.vertex_count(); ++v) {
    Eigen::Vector3d p(pathological.positions[3 * v], pathological.positions[3 * v + 1],
                      pathological.positions[3 * v + 2]);
    const double w = std::exp(-(p - centre).squaredNorm() / (2 * 20.0 * 20.0));
    p += 9.0 * w * (p - middle).normalized();
    for (int c = 0; c < 3; ++c) pathological.positions[3 * v + c] = static_cast<float>(p[c]);
    if (v < roi.size() &&
        (healthy.vertices.col(static_cast<Eigen::Index>(v)) - centre).norm() < 55) {
      roi[v] = 0;
    }
  }
  std::vector<float> weights, with_roi, without_roi;
  SurfaceFitReport report;
  Diagnostics diag;
  SurfaceFitOptions options;
  options.roi = roi;
  ASSERT_EQ(
      fit_surface(head.view, pathological.view(), options, &weights, &with_roi, &report, diag),
      Status::kOk)
      << diag.message();
  ASSERT_EQ(fit_surface(head.view, pathological.view(), SurfaceFitOptions{}, &weights, &without_roi,
                        &report, diag),
            Status::kOk)
      << diag.message();
  const double input_error = asd(pathological.positions, pathological.triangles, healthy.mesh);
  const double roi_error = asd(with_roi, head.view.triangles, healthy.mesh);
  const double all_error = asd(without_roi, head.view.triangles, healthy.mesh);
  std::printf(
      "pathology fit, mean symmetric surface distance to the healthy shape: input %.3f mm, "
      "fit with ROI %.3f mm, fit without ROI %.3f mm\n",
      input_error, roi_error, all_error);
  EXPECT_LT(roi_error, 0.5 * input_error);
  EXPECT_LT(roi_error, all_error);
}

// The same posed instance as a bare point cloud (its vertices, no triangles).
TEST(SurfaceFit, FitsAPointCloud) {
  const testing::HeadModel head = testing::head_model();
  const Truth truth = posed_instance(head, 5);
  TriangleMesh cloud = truth.mesh;
  cloud.triangles.clear();
  std::vector<float> weights, fitted;
  SurfaceFitReport report;
  Diagnostics diag;
  ASSERT_EQ(
      fit_surface(head.view, cloud.view(), SurfaceFitOptions{}, &weights, &fitted, &report, diag),
      Status::kOk)
      << diag.message();
  EXPECT_LT(mean_vertex_error(fitted, truth.vertices), 0.5);
  EXPECT_LT(asd(fitted, head.view.triangles, truth.mesh), 0.1);
  EXPECT_EQ(report.distance.b_to_a.sample_count, cloud.vertex_count());
}

TEST(SurfaceFit, BadInputIsRefused) {
  const testing::HeadModel head = testing::head_model();
  const Truth truth = posed_instance(head, 1);
  std::vector<float> weights, fitted;
  Diagnostics diag;
  SurfaceFitOptions options;
  options.roi.assign(3, 1);
  EXPECT_EQ(fit_surface(head.view, truth.mesh.view(), options, &weights, &fitted, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("ROI"), std::string::npos);
  TriangleMesh empty;
  EXPECT_EQ(
      fit_surface(head.view, empty.view(), SurfaceFitOptions{}, &weights, &fitted, nullptr, diag),
      Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("empty"), std::string::npos);
  TriangleMesh broken = truth.mesh;
  broken.positions[4] = NAN;
  EXPECT_EQ(
      fit_surface(head.view, broken.view(), SurfaceFitOptions{}, &weights, &fitted, nullptr, diag),
      Status::kNonFinite);
}

}  // namespace
}  // namespace ssm::fit
