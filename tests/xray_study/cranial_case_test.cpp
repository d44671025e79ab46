// The cranial case of shape from X-ray projections: an infant vault (an instance of the shipped
// neurocranium model, modes 1-3 at +1.2, -1.0, +0.8 SD) as a simulated CT volume (a 3 mm bone
// shell in air), its AP and lateral DRRs (ray marching, Beer-Lambert), their Canny edges and
// the region the edges enclose as the silhouettes, and the model fitted to them from the mean
// (camera and pose known). The edge-derived silhouettes must match the surface's own
// silhouettes and the fit must recover the vault; pictures of the DRRs with the edges (green)
// and the fitted contour (red) go to build/xray-pictures/.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "image/png_io.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "support/sanitized.h"
#include "xray/canny.h"
#include "xray/drr.h"
#include "xray/image_features.h"
#include "xray/thickness_image.h"
#include "xray_fit/silhouette_fit.h"
#include "xray_study/skull_volume.h"

namespace ssm::xray {
namespace {

// A view along model axis `axis` through the mean's bounding-box centre: source 600 mm before
// it, detector 400 mm behind it, covering 1.5 x the largest extent.
Camera view_along(const model::ModelView& view, int axis, uint32_t pixels) {
  double low[3] = {1e30, 1e30, 1e30}, high[3] = {-1e30, -1e30, -1e30};
  for (uint32_t i = 0; i < view.point_count; ++i) {
    for (int k = 0; k < 3; ++k) {
      low[k] = std::min(low[k], double(view.mean[3 * i + k]));
      high[k] = std::max(high[k], double(view.mean[3 * i + k]));
    }
  }
  double direction[3] = {0, 0, 0}, up[3] = {0, 0, 0}, source[3], extent = 0;
  direction[axis] = 1;
  up[2] = 1;
  for (int k = 0; k < 3; ++k) {
    source[k] = 0.5 * (low[k] + high[k]) - 600 * direction[k];
    extent = std::max(extent, high[k] - low[k]);
  }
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

TEST(XrayCranialCase, VaultFromTheCannyEdgesOfTwoDrrs) {
  std::vector<std::byte> bytes;
  model::ModelView m;
  Diagnostics diag;
  const std::string path = std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";
  ASSERT_EQ(model::read_file_bytes(path, &bytes, diag), Status::kOk) << diag.message();
  ASSERT_EQ(model::open_model_view(bytes, &m, diag), Status::kOk) << diag.message();
  const uint32_t modes = 3, pixels = 96;
  std::vector<float> truth = {1.2f, -1.0f, 0.8f};
  for (uint32_t k = 0; k < modes; ++k) truth[k] *= std::sqrt(m.variances[k]);
  std::vector<float> points(3 * size_t{m.point_count}), mean_points(points.size());
  ASSERT_EQ(model::model_instance(m, truth, {}, points, diag), Status::kOk);
  ASSERT_EQ(model::model_instance(m, {}, {}, mean_points, diag), Status::kOk);
  const auto triangle_count = static_cast<uint32_t>(m.triangle_count());

  SkullVolumeOptions volume_options;
  volume_options.spacing = test::kSanitized ? 2.0 : 1.5;
  SkullVolume volume;
  ASSERT_EQ(skull_volume(points.data(), m.point_count, m.triangles.data(), triangle_count,
                         volume_options, &volume, diag),
            Status::kOk)
      << diag.message();
  EXPECT_GT(volume.bone_voxels, 1000u);

  std::vector<SilhouetteView> targets(2);
  std::vector<std::vector<float>> drrs(2);
  std::vector<std::vector<uint8_t>> edges(2);
  const size_t n = size_t{pixels} * pixels;
  std::vector<float> scratch(canny_scratch_floats(pixels, pixels));
  std::vector<uint32_t> stack(n);
  std::vector<uint8_t> truth_mask(n);
  ThreadPool pool;
  ASSERT_EQ(pool.start(2, diag), Status::kOk);
  for (int v = 0; v < 2; ++v) {
    targets[v].camera = view_along(m, v == 0 ? 1 : 0, pixels);  // AP (along y), lateral (x)
    drrs[v].resize(n);
    DrrOptions drr;
    drr.values = VolumeValues::kHounsfield;
    ASSERT_EQ(drr_line_integrals(volume.view, targets[v].camera, drr, drrs[v].data(), n, &pool,
                                 nullptr, diag),
              Status::kOk)
        << diag.message();
    edges[v].resize(n);
    targets[v].mask.resize(n);
    ASSERT_EQ(canny_edges(drrs[v].data(), pixels, pixels, {}, scratch.data(), scratch.size(),
                          stack.data(), stack.size(), edges[v].data(), nullptr, diag),
              Status::kOk)
        << diag.message();
    enclosed_region(edges[v].data(), pixels, pixels, 1, stack.data(), targets[v].mask.data());
    // The radiograph's silhouette against the surface's own.
    ASSERT_EQ(
        rasterize_silhouette(targets[v].camera, points.data(), m.point_count, m.triangles.data(),
                             triangle_count, truth_mask.data(), n, nullptr, nullptr, diag),
        Status::kOk);
    // They agree but within 2 pixels of the surface silhouette's contour (the edge's
    // localisation on the pixel grid, the gap closing).
    std::vector<uint8_t> truth_contour(n);
    contour(truth_mask.data(), pixels, pixels, truth_contour.data());
    std::vector<float> distance(n);
    std::vector<double> dt_scratch(distance_transform_scratch(pixels, pixels));
    ASSERT_EQ(squared_distance_transform(truth_contour.data(), pixels, pixels, distance.data(),
                                         dt_scratch.data(), dt_scratch.size(), diag),
              Status::kOk);
    size_t outward = 0, inward = 0, area = 0;
    for (size_t i = 0; i < n; ++i) {
      area += truth_mask[i];
      if (targets[v].mask[i] == truth_mask[i]) continue;
      (targets[v].mask[i] ? outward : inward) += 1;
      EXPECT_LE(distance[i], 4.0f)
          << "view " << v << ", pixel " << i % pixels << ", " << i / pixels;
    }
    std::printf(
        "view %d: edge silhouette vs the surface's (%zu pixels): %zu pixels more, %zu "
        "fewer\n",
        v, area, outward, inward);
  }
  SilhouetteFitOptions options;
  options.modes = modes;
  options.levels = 3;
  SilhouetteFitReport report;
  ASSERT_EQ(fit_silhouettes(m, {}, targets, {}, options, &report, diag), Status::kOk)
      << diag.message();
  std::vector<float> fitted(points.size());
  ASSERT_EQ(model::model_instance(m, report.weights, {}, fitted, diag), Status::kOk);
  auto rms = [&](const std::vector<float>& a) {
    double sum = 0;
    for (size_t i = 0; i < a.size(); ++i) sum += (a[i] - points[i]) * (a[i] - points[i]);
    return std::sqrt(sum / m.point_count);
  };
  const double before = rms(mean_points), after = rms(fitted);
  std::printf(
      "cranial: RMS vertex error mean %.2f mm -> fitted %.2f mm; contour RMS %.2f -> %.2f "
      "px; %u evaluations; b = %.2f %.2f %.2f SD (truth 1.2 -1.0 0.8)\n",
      before, after, report.start_rms, report.end_rms, report.evaluations,
      report.weights[0] / std::sqrt(m.variances[0]), report.weights[1] / std::sqrt(m.variances[1]),
      report.weights[2] / std::sqrt(m.variances[2]));
  EXPECT_LT(report.end_rms, 1.0);
  EXPECT_LT(after, 0.5 * before);
  // Pictures: the DRR as a radiograph (attenuation bright), Canny edges green, the fitted
  // silhouette's contour red, yellow where they coincide.
  std::vector<SilhouetteView> fitted_views = targets;
  ASSERT_EQ(project_silhouettes(m, {}, report.weights, fitted_views, diag), Status::kOk);
  const std::string folder = std::string(SSM_BINARY_DIR) + "/xray-pictures";
  ASSERT_EQ(std::system(("mkdir -p '" + folder + "'").c_str()), 0);
  for (int v = 0; v < 2; ++v) {
    std::vector<uint8_t> fitted_edge(n), rgb(3 * n);
    contour(fitted_views[v].mask.data(), pixels, pixels, fitted_edge.data());
    float largest = 0;
    for (const float x : drrs[v]) largest = std::max(largest, x);
    overlay_picture(drrs[v].data(), pixels, pixels, largest, fitted_edge.data(), edges[v].data(),
                    rgb.data());
    const std::string picture = folder + "/cranial_drr_view" + std::to_string(v) + ".png";
    EXPECT_EQ(write_png_rgb8(picture.c_str(), rgb.data(), pixels, pixels, diag), Status::kOk)
        << diag.message();
  }
}

}  // namespace
}  // namespace ssm::xray
