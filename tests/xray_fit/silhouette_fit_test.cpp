// Shape from silhouettes on the shipped infant neurocranium model, leave all in (the thesis's
// LI experiment, Sec. 7.4): the truth is a model instance, its silhouettes in a coronal
// (anterior-posterior) and a lateral view are the targets, the fit starts from the mean with K
// and T known; the fitted shape must be much closer to the truth than the mean is. Pictures of
// the fits go to build/xray-pictures/.
#include "xray_fit/silhouette_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "image/png_io.h"
#include "model/model_file.h"
#include "support/sanitized.h"
#include "xray/image_features.h"

namespace ssm::xray {
namespace {

struct OpenedModel {
  std::vector<std::byte> bytes;
  model::ModelView view;
  OpenedModel() {
    Diagnostics diag;
    const std::string path = std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";
    EXPECT_EQ(model::read_file_bytes(path, &bytes, diag), Status::kOk) << diag.message();
    EXPECT_EQ(model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
  }
};

// A view along model axis `axis` (0 x, 1 y, 2 z) through the mean's bounding-box centre:
// source 600 mm before the centre, detector 400 mm behind it.
Camera view_along(const model::ModelView& view, int axis, uint32_t pixels) {
  double low[3] = {1e30, 1e30, 1e30}, high[3] = {-1e30, -1e30, -1e30};
  for (uint32_t i = 0; i < view.point_count; ++i) {
    for (int k = 0; k < 3; ++k) {
      low[k] = std::min(low[k], double(view.mean[3 * i + k]));
      high[k] = std::max(high[k], double(view.mean[3 * i + k]));
    }
  }
  double centre[3], direction[3] = {0, 0, 0}, up[3] = {0, 0, 0}, source[3];
  for (int k = 0; k < 3; ++k) centre[k] = 0.5 * (low[k] + high[k]);
  direction[axis] = 1;
  up[axis == 2 ? 1 : 2] = 1;
  for (int k = 0; k < 3; ++k) source[k] = centre[k] - 600 * direction[k];
  // The detector covers 1.5 x the largest extent, magnified 1000 / 600.
  double extent = 0;
  for (int k = 0; k < 3; ++k) extent = std::max(extent, high[k] - low[k]);
  const double pixel = 1.5 * extent * 1000 / 600 / pixels;
  const double size[2] = {pixel, pixel};
  const double principal[2] = {0.5 * (pixels - 1), 0.5 * (pixels - 1)};
  Camera camera;
  Diagnostics diag;
  EXPECT_EQ(
      make_camera(source, direction, 1000, up, size, pixels, pixels, principal, &camera, diag),
      Status::kOk)
      << diag.message();
  return camera;
}

double rms_vertex_distance(const model::ModelView& view, std::span<const float> a,
                           std::span<const float> b) {
  std::vector<float> pa(3 * size_t{view.point_count}), pb(pa.size());
  Diagnostics diag;
  EXPECT_EQ(model::model_instance(view, a, {}, pa, diag), Status::kOk);
  EXPECT_EQ(model::model_instance(view, b, {}, pb, diag), Status::kOk);
  double sum = 0;
  for (size_t i = 0; i < pa.size(); i += 3) {
    const double dx = pa[i] - pb[i], dy = pa[i + 1] - pb[i + 1], dz = pa[i + 2] - pb[i + 2];
    sum += dx * dx + dy * dy + dz * dz;
  }
  return std::sqrt(sum / view.point_count);
}

TEST(XraySilhouetteFit, LeaveAllInFitRecoversTheShapeFromTwoViews) {
  const OpenedModel m;
  const uint32_t modes = test::kSanitized ? 3 : 6;
  const uint32_t pixels = test::kSanitized ? 64 : 128;

  std::mt19937 rng(31);
  std::uniform_real_distribution<double> z(-1.5, 1.5);
  double sum_before = 0, sum_after = 0;
  for (int trial = 0; trial < (test::kSanitized ? 1 : 2); ++trial) {
    SCOPED_TRACE(trial);
    std::vector<float> truth(modes);
    for (uint32_t k = 0; k < modes; ++k) {
      truth[k] = static_cast<float>(z(rng) * std::sqrt(double(m.view.variances[k])));
    }
    std::vector<SilhouetteView> targets(2);
    targets[0].camera = view_along(m.view, 1, pixels);  // along y
    targets[1].camera = view_along(m.view, 0, pixels);  // along x
    Diagnostics diag;
    ASSERT_EQ(project_silhouettes(m.view, {}, truth, targets, diag), Status::kOk) << diag.message();
    SilhouetteFitOptions options;
    options.modes = modes;
    options.levels = 3;
    SilhouetteFitReport report;
    ASSERT_EQ(fit_silhouettes(m.view, {}, targets, {}, options, &report, diag), Status::kOk)
        << diag.message();
    const std::vector<float> mean(modes, 0.0f);
    const double before = rms_vertex_distance(m.view, mean, truth);
    const double after = rms_vertex_distance(m.view, report.weights, truth);
    std::printf(
        "trial %d: RMS vertex error mean %.3f mm -> fitted %.3f mm; contour RMS %.3f -> "
        "%.3f px; %u evaluations\n",
        trial, before, after, report.start_rms, report.end_rms, report.evaluations);
    // The picture of the fit: the target silhouette in gray, its contour green, the fitted
    // silhouette's contour red (yellow where they agree), in build/xray-pictures/.
    std::vector<SilhouetteView> fitted = targets;
    ASSERT_EQ(project_silhouettes(m.view, {}, report.weights, fitted, diag), Status::kOk);
    const std::string folder = std::string(SSM_BINARY_DIR) + "/xray-pictures";
    ASSERT_EQ(std::system(("mkdir -p '" + folder + "'").c_str()), 0);
    for (size_t v = 0; v < targets.size(); ++v) {
      const size_t n = targets[v].mask.size();
      std::vector<uint8_t> target_edge(n), fitted_edge(n), rgb(3 * n);
      std::vector<float> gray(n);
      for (size_t i = 0; i < n; ++i) gray[i] = 0.5f * targets[v].mask[i];
      contour(targets[v].mask.data(), pixels, pixels, target_edge.data());
      contour(fitted[v].mask.data(), pixels, pixels, fitted_edge.data());
      overlay_picture(gray.data(), pixels, pixels, 1.0f, fitted_edge.data(), target_edge.data(),
                      rgb.data());
      const std::string path =
          folder + "/li_trial" + std::to_string(trial) + "_view" + std::to_string(v) + ".png";
      EXPECT_EQ(write_png_rgb8(path.c_str(), rgb.data(), pixels, pixels, diag), Status::kOk)
          << diag.message();
    }
    // The silhouettes are matched (from ~2 px RMS at the mean) and the shape moves towards
    // the truth. Two silhouettes do not pin every mode of the cap: trial 1 ends in a near-
    // ambiguity (modes 1 and 3 trade off at 0.26 px contour RMS, 3.0 mm from the truth).
    EXPECT_LT(report.end_rms, 0.5);
    EXPECT_LT(after, before);
    sum_before += before;
    sum_after += after;
  }
  // Over the trials, the fit removes more than half of the mean shape's error.
  EXPECT_LT(sum_after, 0.5 * sum_before);
}

// The pose too: the truth is moved off the model's frame (4, -3, 2 mm and 0.04 rad about a
// skew axis through the mean's centroid); fitted from the mean at the model's frame with
// fit_pose, the instance in its fitted pose must land much nearer the truth than the same fit
// with the pose held (which cannot undo the shift).
TEST(XraySilhouetteFit, PoseAndShapeFromTwoViews) {
  const OpenedModel m;
  const uint32_t modes = 3, pixels = 96;
  const double sd[3] = {1.0, -0.8, 0.6};
  std::vector<float> truth(modes);
  for (uint32_t k = 0; k < modes; ++k) {
    truth[k] = static_cast<float>(sd[k] * std::sqrt(double(m.view.variances[k])));
  }
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (uint32_t i = 0; i < m.view.point_count; ++i) {
    centre += Eigen::Vector3d(m.view.mean[3 * i], m.view.mean[3 * i + 1], m.view.mean[3 * i + 2]);
  }
  centre /= m.view.point_count;
  model::Similarity moved;
  moved.rotation =
      Eigen::AngleAxisd(0.04, Eigen::Vector3d(1, 2, -1).normalized()).toRotationMatrix();
  moved.translation = centre - moved.rotation * centre + Eigen::Vector3d(4, -3, 2);
  std::vector<SilhouetteView> targets(2);
  targets[0].camera = view_along(m.view, 1, pixels);
  targets[1].camera = view_along(m.view, 0, pixels);
  Diagnostics diag;
  ASSERT_EQ(project_silhouettes(m.view, moved, truth, targets, diag), Status::kOk);
  std::vector<float> truth_points(3 * size_t{m.view.point_count}), fitted(truth_points.size());
  ASSERT_EQ(model::model_instance(m.view, truth, moved, truth_points, diag), Status::kOk);
  auto rms = [&](const SilhouetteFitReport& r) {
    EXPECT_EQ(model::model_instance(m.view, r.weights, r.transform, fitted, diag), Status::kOk);
    double sum = 0;
    for (size_t i = 0; i < fitted.size(); ++i) {
      sum += (fitted[i] - truth_points[i]) * (fitted[i] - truth_points[i]);
    }
    return std::sqrt(sum / m.view.point_count);
  };
  SilhouetteFitOptions options;
  options.modes = modes;
  options.levels = 3;
  SilhouetteFitReport held, posed;
  ASSERT_EQ(fit_silhouettes(m.view, {}, targets, {}, options, &held, diag), Status::kOk);
  options.fit_pose = true;
  ASSERT_EQ(fit_silhouettes(m.view, {}, targets, {}, options, &posed, diag), Status::kOk)
      << diag.message();
  SilhouetteFitReport mean;
  mean.weights.assign(modes, 0.0f);
  const double before = rms(mean), with_held = rms(held), with_pose = rms(posed);
  std::printf(
      "pose fit: RMS vertex error mean %.2f mm, pose held %.2f mm, pose fitted %.2f mm "
      "(translation %.2f %.2f %.2f mm, rotation %.3f %.3f %.3f); contour RMS %.2f px; "
      "%u evaluations\n",
      before, with_held, with_pose, posed.pose[0], posed.pose[1], posed.pose[2], posed.pose[3],
      posed.pose[4], posed.pose[5], posed.end_rms, posed.evaluations);
  EXPECT_LT(with_pose, 0.5 * with_held);
  EXPECT_LT(with_pose, 0.25 * before);
  EXPECT_LT(posed.end_rms, 0.5);
  // Bad pose steps by name.
  options.pose_rotation_rad = 0;
  EXPECT_EQ(fit_silhouettes(m.view, {}, targets, {}, options, &posed, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("pose steps"), std::string::npos) << diag.message();
}

TEST(XraySilhouetteFit, BadTargetsAreRefusedByName) {
  const OpenedModel m;
  std::vector<SilhouetteView> targets(1);
  targets[0].camera = view_along(m.view, 1, 32);
  targets[0].mask.assign(32 * 32, 0);
  SilhouetteFitReport report;
  Diagnostics diag;
  EXPECT_EQ(fit_silhouettes(m.view, {}, targets, {}, {}, &report, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("view 0 is empty"), std::string::npos);
  targets[0].mask.resize(10);
  EXPECT_EQ(fit_silhouettes(m.view, {}, targets, {}, {}, &report, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("mask of 10 pixels"), std::string::npos);
  SilhouetteFitOptions options;
  options.modes = m.view.mode_count + 1;
  EXPECT_EQ(fit_silhouettes(m.view, {}, targets, {}, options, &report, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("modes requested"), std::string::npos);
  EXPECT_EQ(fit_silhouettes(m.view, {}, {}, {}, {}, &report, diag), Status::kInvalidArgument);
}

}  // namespace
}  // namespace ssm::xray
