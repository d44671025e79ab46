// Shape from X-ray projections, DRRs and Canny edges through the C ABI: ssm_xray_fit against
// the C++ fit it wraps (the same search bit for bit), the three target kinds against each
// other, the fit of the camera intrinsics K against a perturbed known camera, ssm_volume_drr
// and ssm_canny_edges against the kernel functions and an analytic box, versioned structs,
// bad input by name, no allocation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "model/model_file.h"
#include "ssm/ssm.h"
#include "support/alloc_counter.h"
#include "support/sanitized.h"
#include "xray/canny.h"
#include "xray/drr.h"
#include "xray/image_features.h"
#include "xray_fit/projection_fit.h"
#include "xray_fit/silhouette_fit.h"

namespace {

using ssm::Diagnostics;
using ssm::Status;

std::string read_bytes(const std::string& path) {
  std::string out;
  if (FILE* f = std::fopen(path.c_str(), "rb")) {
    char buffer[1 << 16];
    size_t n = 0;
    while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) out.append(buffer, n);
    std::fclose(f);
  }
  return out;
}

ssm_camera to_c(const ssm::xray::Camera& camera) {
  ssm_camera out;
  EXPECT_EQ(ssm_camera_default(&out), SSM_OK);
  for (int k = 0; k < 3; ++k) {
    out.source[k] = camera.source[k];
    out.detector_origin[k] = camera.detector_origin[k];
    out.axis_u[k] = camera.axis_u[k];
    out.axis_v[k] = camera.axis_v[k];
  }
  out.pixel_size[0] = camera.pixel_size[0];
  out.pixel_size[1] = camera.pixel_size[1];
  out.width = camera.width;
  out.height = camera.height;
  return out;
}

// The shipped model opened through the C ABI (and as a C++ view of the same bytes).
class XrayFitAbi : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string bytes =
        read_bytes(std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm");
    ASSERT_FALSE(bytes.empty());
    image_.resize((bytes.size() + 3) / 4);
    std::memcpy(image_.data(), bytes.data(), bytes.size());
    Diagnostics diag;
    ASSERT_EQ(ssm::model::open_model_view(
                  std::span<const std::byte>(reinterpret_cast<const std::byte*>(image_.data()),
                                             bytes.size()),
                  &view_, diag),
              Status::kOk);
    ssm_context_options options;
    ASSERT_EQ(ssm_context_options_default(&options), SSM_OK);
    options.thread_count = 1;
    size_t model_bytes = 0;
    ASSERT_EQ(ssm_model_memory_required(image_.data(), bytes.size(), &model_bytes), SSM_OK);
    options.arena_bytes = model_bytes;
    size_t context_bytes = 0;
    ASSERT_EQ(ssm_context_memory_required(&options, &context_bytes), SSM_OK);
    memory_.resize(context_bytes);
    ASSERT_EQ(ssm_context_create(memory_.data(), memory_.size(), &options, &context_), SSM_OK);
    ASSERT_EQ(ssm_model_open(context_, image_.data(), bytes.size(), &model_), SSM_OK)
        << ssm_last_error(context_);
  }
  void TearDown() override {
    if (model_ != nullptr) ssm_model_close(model_);
    if (context_ != nullptr) ssm_context_destroy(context_);
  }

  // A view along model axis `axis` through the mean's bounding-box centre: source 600 mm
  // before it, detector 400 mm behind it covering 1.5 times the largest extent.
  ssm::xray::Camera view_along(int axis, uint32_t pixels) const {
    double low[3] = {1e30, 1e30, 1e30}, high[3] = {-1e30, -1e30, -1e30};
    for (uint32_t i = 0; i < view_.point_count; ++i) {
      for (int k = 0; k < 3; ++k) {
        low[k] = std::min(low[k], double(view_.mean[3 * i + k]));
        high[k] = std::max(high[k], double(view_.mean[3 * i + k]));
      }
    }
    double centre[3], direction[3] = {0, 0, 0}, up[3] = {0, 0, 0}, source[3];
    for (int k = 0; k < 3; ++k) centre[k] = 0.5 * (low[k] + high[k]);
    direction[axis] = 1;
    up[axis == 2 ? 1 : 2] = 1;
    for (int k = 0; k < 3; ++k) source[k] = centre[k] - 600 * direction[k];
    double extent = 0;
    for (int k = 0; k < 3; ++k) extent = std::max(extent, high[k] - low[k]);
    const double pixel = 1.5 * extent * 1000 / 600 / pixels;
    const double size[2] = {pixel, pixel};
    const double principal[2] = {0.5 * (pixels - 1), 0.5 * (pixels - 1)};
    ssm::xray::Camera camera;
    Diagnostics diag;
    EXPECT_EQ(ssm::xray::make_camera(source, direction, 1000, up, size, pixels, pixels, principal,
                                     &camera, diag),
              Status::kOk)
        << diag.message();
    return camera;
  }

  // The silhouettes of the instance `weights` in `cameras` (the C++ truth side).
  std::vector<ssm::xray::SilhouetteView> silhouettes(const std::vector<ssm::xray::Camera>& cameras,
                                                     const std::vector<float>& weights) const {
    std::vector<ssm::xray::SilhouetteView> views(cameras.size());
    for (size_t v = 0; v < cameras.size(); ++v) views[v].camera = cameras[v];
    Diagnostics diag;
    EXPECT_EQ(ssm::xray::project_silhouettes(view_, {}, weights, views, diag), Status::kOk)
        << diag.message();
    return views;
  }

  std::vector<float> truth(uint32_t modes, const double* sds) const {
    std::vector<float> b(modes);
    for (uint32_t k = 0; k < modes; ++k) {
      b[k] = static_cast<float>(sds[k] * std::sqrt(double(view_.variances[k])));
    }
    return b;
  }

  double rms_vertex_distance(const std::vector<float>& a, const std::vector<float>& b) const {
    std::vector<float> pa(3 * size_t{view_.point_count}), pb(pa.size());
    Diagnostics diag;
    EXPECT_EQ(ssm::model::model_instance(view_, a, {}, pa, diag), Status::kOk);
    EXPECT_EQ(ssm::model::model_instance(view_, b, {}, pb, diag), Status::kOk);
    double sum = 0;
    for (size_t i = 0; i < pa.size(); ++i) sum += double(pa[i] - pb[i]) * (pa[i] - pb[i]);
    return std::sqrt(sum / view_.point_count);
  }

  // ssm_xray_fit on `targets` with a workspace of the size it asks for.
  ssm_status fit(const std::vector<ssm_camera>& cameras,
                 const std::vector<ssm_xray_target>& targets, const ssm_xray_fit_options& options,
                 std::vector<float>* weights, ssm_xray_fit_result* result) {
    size_t bytes = 0;
    const ssm_status sized =
        ssm_xray_fit_workspace_bytes(model_, cameras.data(), cameras.size(), &options, &bytes);
    if (sized != SSM_OK) return sized;
    workspace_.resize(bytes);
    weights->assign(std::max<uint32_t>(1, options.modes), 0.0f);
    result->struct_size = sizeof *result;
    return ssm_xray_fit(model_, cameras.data(), targets.data(), targets.size(), nullptr, nullptr, 0,
                        &options, workspace_.data(), workspace_.size(), weights->data(),
                        weights->size(), nullptr, 0, result);
  }

  ssm::model::ModelView view_;
  ssm_context* context_ = nullptr;
  ssm_model* model_ = nullptr;
  std::vector<std::byte> workspace_;

 private:
  std::vector<float> image_;
  std::vector<std::byte> memory_;
};

TEST_F(XrayFitAbi, FitEqualsTheCppFitAndRecoversTheShape) {
  const uint32_t pixels = ssm::test::kSanitized ? 48 : 96;
  const double sds[3] = {1.2, -1.0, 0.8};
  const std::vector<float> b = truth(3, sds);
  const std::vector<ssm::xray::Camera> cameras = {view_along(1, pixels), view_along(0, pixels)};
  const auto targets = silhouettes(cameras, b);

  ssm::xray::SilhouetteFitOptions cpp_options;
  cpp_options.modes = 3;
  cpp_options.levels = 3;
  ssm::xray::SilhouetteFitReport report;
  Diagnostics diag;
  ASSERT_EQ(ssm::xray::fit_silhouettes(view_, {}, targets, {}, cpp_options, &report, diag),
            Status::kOk)
      << diag.message();

  std::vector<ssm_camera> c_cameras;
  std::vector<ssm_xray_target> c_targets;
  for (size_t v = 0; v < cameras.size(); ++v) {
    c_cameras.push_back(to_c(cameras[v]));
    c_targets.push_back({targets[v].mask.data(), targets[v].mask.size(), SSM_XRAY_SILHOUETTE, 0});
  }
  ssm_xray_fit_options options;
  ASSERT_EQ(ssm_xray_fit_options_default(&options), SSM_OK);
  options.modes = 3;
  options.levels = 3;
  std::vector<float> weights;
  ssm_xray_fit_result result;
  ASSERT_EQ(fit(c_cameras, c_targets, options, &weights, &result), SSM_OK)
      << ssm_last_error(context_);
  // The same search: the same weights, evaluations and contour distances, bit for bit.
  ASSERT_EQ(weights.size(), report.weights.size());
  for (size_t k = 0; k < weights.size(); ++k) EXPECT_EQ(weights[k], report.weights[k]) << k;
  EXPECT_EQ(result.evaluations, report.evaluations);
  EXPECT_EQ(result.start_rms_px, report.start_rms);
  EXPECT_EQ(result.end_rms_px, report.end_rms);
  EXPECT_EQ(result.view_count, 2u);
  EXPECT_EQ(result.struct_size, sizeof result);
  // The given camera and T come back unchanged.
  EXPECT_EQ(std::memcmp(&result.cameras[0], &c_cameras[0], sizeof(ssm_camera)), 0);
  EXPECT_EQ(result.transform.scale, 1.0);
  EXPECT_EQ(result.intrinsics[0][0], 0.0);
  // D of eq. 7.3 at the fitted b, against the kernel's contour distance.
  double d = 0;
  {
    const auto fitted = silhouettes(cameras, weights);
    for (size_t v = 0; v < cameras.size(); ++v) {
      const size_t n = fitted[v].mask.size();
      std::vector<uint8_t> ca(n), cb(n);
      std::vector<float> da(n), db(n);
      std::vector<double> scratch(ssm::xray::distance_transform_scratch(pixels, pixels));
      const ssm::xray::ContourBuffers buffers{ca.data(), cb.data(),      da.data(),
                                              db.data(), scratch.data(), scratch.size()};
      ssm::xray::ContourDistance one;
      ASSERT_EQ(ssm::xray::contour_distance(fitted[v].mask.data(), targets[v].mask.data(), pixels,
                                            pixels, buffers, &one, diag),
                Status::kOk);
      d += one.d;
    }
  }
  EXPECT_EQ(result.contour_distance_px2, d);
  const std::vector<float> mean(3, 0.0f);
  const double before = rms_vertex_distance(mean, b);
  const double after = rms_vertex_distance(weights, b);
  std::printf("C fit: RMS vertex error %.3f mm -> %.3f mm, contour RMS %.3f -> %.3f px, %u evals\n",
              before, after, result.start_rms_px, result.end_rms_px, result.evaluations);
  EXPECT_LT(after, 0.5 * before);
  EXPECT_LT(result.end_rms_px, 0.5);
  EXPECT_LE(result.mahalanobis, options.max_mahalanobis + 1e-9);
}

TEST_F(XrayFitAbi, ThicknessAndEdgeTargetsGiveTheSilhouettesTheyDefine) {
  const uint32_t pixels = ssm::test::kSanitized ? 40 : 64;
  const double sds[2] = {1.0, -0.8};
  const std::vector<float> b = truth(2, sds);
  const std::vector<ssm::xray::Camera> cameras = {view_along(1, pixels)};
  const auto targets = silhouettes(cameras, b);
  const size_t n = targets[0].mask.size();
  // A thickness image: positive inside (any value), 0 or negative outside.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> value(0.01f, 40.0f);
  std::vector<float> thickness(n);
  for (size_t i = 0; i < n; ++i) {
    thickness[i] = targets[0].mask[i] ? value(rng) : (i % 3 == 0 ? -1.0f : 0.0f);
  }
  // A radiograph-like image (the blurred silhouette), its Canny edges and their region.
  std::vector<float> picture(n);
  for (size_t i = 0; i < n; ++i) picture[i] = 100.0f * targets[0].mask[i];
  size_t canny_bytes = 0;
  ASSERT_EQ(ssm_canny_workspace_bytes(pixels, pixels, &canny_bytes), SSM_OK);
  std::vector<std::byte> canny_workspace(canny_bytes);
  std::vector<uint8_t> edges(n), region(n);
  ssm_canny_options canny;
  ASSERT_EQ(ssm_canny_options_default(&canny), SSM_OK);
  canny.gap = 1;
  size_t edge_count = 0, region_count = 0;
  ASSERT_EQ(ssm_canny_edges(context_, picture.data(), pixels, pixels, &canny,
                            canny_workspace.data(), canny_workspace.size(), edges.data(), n,
                            region.data(), n, &edge_count, &region_count),
            SSM_OK)
      << ssm_last_error(context_);
  ASSERT_GT(edge_count, 0u);
  ASSERT_GT(region_count, 0u);

  const std::vector<ssm_camera> c_cameras = {to_c(cameras[0])};
  ssm_xray_fit_options options;
  ASSERT_EQ(ssm_xray_fit_options_default(&options), SSM_OK);
  options.modes = 2;
  options.levels = 2;
  std::vector<float> from_mask, from_thickness, from_edges, from_region;
  ssm_xray_fit_result result;
  ASSERT_EQ(fit(c_cameras, {{targets[0].mask.data(), n, SSM_XRAY_SILHOUETTE, 0}}, options,
                &from_mask, &result),
            SSM_OK)
      << ssm_last_error(context_);
  ASSERT_EQ(fit(c_cameras, {{thickness.data(), n, SSM_XRAY_THICKNESS, 0}}, options, &from_thickness,
                &result),
            SSM_OK)
      << ssm_last_error(context_);
  ASSERT_EQ(fit(c_cameras, {{edges.data(), n, SSM_XRAY_EDGES, 1}}, options, &from_edges, &result),
            SSM_OK)
      << ssm_last_error(context_);
  ASSERT_EQ(
      fit(c_cameras, {{region.data(), n, SSM_XRAY_SILHOUETTE, 0}}, options, &from_region, &result),
      SSM_OK)
      << ssm_last_error(context_);
  EXPECT_EQ(from_thickness, from_mask);
  EXPECT_EQ(from_edges, from_region);
}

TEST_F(XrayFitAbi, IntrinsicsOfPerturbedCamerasAreRecovered) {
  // The truth: the mean shape seen by two cameras whose K differs from the nominal one by a
  // known change (source-detector distance mm, principal point u, v px); the nominal cameras
  // are given and K fitted with the shape known (modes 0), then with 3 modes.
  const uint32_t pixels = ssm::test::kSanitized ? 96 : 192;
  const double change[2][3] = {{25.0, 3.0, -2.0}, {-20.0, -2.5, 1.5}};
  const std::vector<ssm::xray::Camera> nominal = {view_along(1, pixels), view_along(0, pixels)};
  std::vector<ssm::xray::Camera> perturbed;
  for (int v = 0; v < 2; ++v)
    perturbed.push_back(ssm::xray::with_intrinsics(nominal[v], change[v]));
  // with_intrinsics against the camera's own principal point and distance.
  for (int v = 0; v < 2; ++v) {
    double p0[2], p1[2], n0[3], n1[3], d0 = 0, d1 = 0;
    ssm::xray::principal_point(nominal[v], p0);
    ssm::xray::principal_point(perturbed[v], p1);
    ssm::xray::detector_normal(nominal[v], n0, &d0);
    ssm::xray::detector_normal(perturbed[v], n1, &d1);
    EXPECT_NEAR(p1[0] - p0[0], change[v][1], 1e-9);
    EXPECT_NEAR(p1[1] - p0[1], change[v][2], 1e-9);
    EXPECT_NEAR(d1 - d0, change[v][0], 1e-9);
  }
  const std::vector<float> mean_shape;
  const auto targets = silhouettes(perturbed, mean_shape);
  std::vector<ssm_camera> c_cameras;
  std::vector<ssm_xray_target> c_targets;
  for (int v = 0; v < 2; ++v) {
    c_cameras.push_back(to_c(nominal[v]));
    c_targets.push_back({targets[v].mask.data(), targets[v].mask.size(), SSM_XRAY_SILHOUETTE, 0});
  }
  ssm_xray_fit_options options;
  ASSERT_EQ(ssm_xray_fit_options_default(&options), SSM_OK);
  options.levels = 3;
  options.modes = 0;  // refused unless something else is fitted
  options.fit_intrinsics = 0;
  std::vector<float> weights;
  ssm_xray_fit_result result;
  EXPECT_EQ(fit(c_cameras, c_targets, options, &weights, &result), SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(ssm_last_error(context_)).find("0 only with the pose or the intrinsics"),
            std::string::npos)
      << ssm_last_error(context_);
  options.fit_intrinsics = 1;
  ASSERT_EQ(fit(c_cameras, c_targets, options, &weights, &result), SSM_OK)
      << ssm_last_error(context_);
  std::printf("K fit (shape known): contour RMS %.3f -> %.3f px, %u evaluations\n",
              result.start_rms_px, result.end_rms_px, result.evaluations);
  for (int v = 0; v < 2; ++v) {
    std::printf(
        "  view %d: distance %+.2f mm (truth %+.1f), principal point %+.2f %+.2f px "
        "(truth %+.1f %+.1f)\n",
        v, result.intrinsics[v][0], change[v][0], result.intrinsics[v][1], result.intrinsics[v][2],
        change[v][1], change[v][2]);
    // Criteria: the principal point within 0.5 px, the distance within 8 mm (0.8 % of the
    // source-detector distance: the silhouette's size changes by 0.5 px per 1 % there).
    EXPECT_NEAR(result.intrinsics[v][1], change[v][1], 0.5);
    EXPECT_NEAR(result.intrinsics[v][2], change[v][2], 0.5);
    EXPECT_NEAR(result.intrinsics[v][0], change[v][0], 8.0);
    // The camera returned is the nominal one with the fitted change.
    const ssm::xray::Camera expected = ssm::xray::with_intrinsics(nominal[v], result.intrinsics[v]);
    for (int k = 0; k < 3; ++k) {
      EXPECT_DOUBLE_EQ(result.cameras[v].detector_origin[k], expected.detector_origin[k]);
    }
  }
  EXPECT_LT(result.end_rms_px, 0.5 * result.start_rms_px);
}

TEST_F(XrayFitAbi, BadInputIsRefusedByName) {
  const uint32_t pixels = 32;
  const std::vector<ssm::xray::Camera> cameras = {view_along(1, pixels)};
  const auto targets = silhouettes(cameras, {});
  const size_t n = targets[0].mask.size();
  std::vector<ssm_camera> c_cameras = {to_c(cameras[0])};
  ssm_xray_fit_options options;
  ASSERT_EQ(ssm_xray_fit_options_default(&options), SSM_OK);
  options.modes = 2;
  options.levels = 2;
  size_t bytes = 0;
  ASSERT_EQ(ssm_xray_fit_workspace_bytes(model_, c_cameras.data(), 1, &options, &bytes), SSM_OK);
  std::vector<std::byte> workspace(bytes);
  std::vector<float> weights(2, 7.0f);
  ssm_xray_fit_result result;
  result.struct_size = sizeof result;
  const auto call = [&](const ssm_xray_target& target, size_t workspace_size) {
    return ssm_xray_fit(model_, c_cameras.data(), &target, 1, nullptr, nullptr, 0, &options,
                        workspace.data(), workspace_size, weights.data(), weights.size(), nullptr,
                        0, &result);
  };
  const auto message = [&] { return std::string(ssm_last_error(context_)); };
  EXPECT_EQ(call({targets[0].mask.data(), n, 7, 0}, bytes), SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(message().find("targets[0].kind 7"), std::string::npos) << message();
  EXPECT_EQ(call({targets[0].mask.data(), n - 1, SSM_XRAY_SILHOUETTE, 0}, bytes),
            SSM_ERROR_BUFFER_TOO_SMALL);
  EXPECT_NE(message().find("targets[0] holds"), std::string::npos) << message();
  EXPECT_EQ(call({targets[0].mask.data(), n, SSM_XRAY_SILHOUETTE, 0}, bytes - 1),
            SSM_ERROR_BUFFER_TOO_SMALL);
  EXPECT_NE(message().find("workspace holds"), std::string::npos) << message();
  const std::vector<uint8_t> empty(n, 0);
  EXPECT_EQ(call({empty.data(), n, SSM_XRAY_SILHOUETTE, 0}, bytes), SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(message().find("view 0 is empty"), std::string::npos) << message();
  std::vector<float> nan_image(n, 1.0f);
  nan_image[5] = std::nanf("");
  EXPECT_EQ(call({nan_image.data(), n, SSM_XRAY_THICKNESS, 0}, bytes), SSM_ERROR_NON_FINITE);
  EXPECT_NE(message().find("pixel (5, 0) is NaN"), std::string::npos) << message();
  // Nothing was written by the failed calls.
  EXPECT_EQ(weights, std::vector<float>(2, 7.0f));
  ssm_xray_target target = {targets[0].mask.data(), n, SSM_XRAY_SILHOUETTE, 0};
  EXPECT_EQ(
      ssm_xray_fit(model_, c_cameras.data(), &target, 3, nullptr, nullptr, 0, &options,
                   workspace.data(), bytes, weights.data(), weights.size(), nullptr, 0, &result),
      SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(message().find("view_count 3"), std::string::npos) << message();
  options.modes = 100;
  EXPECT_EQ(ssm_xray_fit_workspace_bytes(model_, c_cameras.data(), 1, &options, &bytes),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(message().find("100 modes requested"), std::string::npos) << message();
  options.modes = 2;
  options.fit_intrinsics = 2;
  EXPECT_EQ(ssm_xray_fit_workspace_bytes(model_, c_cameras.data(), 1, &options, &bytes),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(message().find("fit_intrinsics is 2"), std::string::npos) << message();
  options.fit_intrinsics = 1;
  options.intrinsic_distance_mm = 0;
  EXPECT_EQ(ssm_xray_fit_workspace_bytes(model_, c_cameras.data(), 1, &options, &bytes),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(message().find("intrinsic steps"), std::string::npos) << message();
  options.intrinsic_distance_mm = 20;
  options.levels = 9;
  EXPECT_EQ(ssm_xray_fit_workspace_bytes(model_, c_cameras.data(), 1, &options, &bytes),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(message().find("9 levels"), std::string::npos) << message();
  options.levels = 2;
  options.struct_size = sizeof options + 8;
  EXPECT_EQ(ssm_xray_fit_workspace_bytes(model_, c_cameras.data(), 1, &options, &bytes),
            SSM_ERROR_VERSION_MISMATCH);
  options.struct_size = sizeof options;
  ssm_xray_fit_result small;
  small.struct_size = sizeof small - 1;
  EXPECT_EQ(
      ssm_xray_fit(model_, c_cameras.data(), &target, 1, nullptr, nullptr, 0, &options,
                   workspace.data(), bytes, weights.data(), weights.size(), nullptr, 0, &small),
      SSM_ERROR_VERSION_MISMATCH);
}

// A homogeneous box volume and a camera looking through it along z.
struct BoxVolume {
  std::vector<float> values;
  ssm_volume volume;
  ssm_camera camera;
  BoxVolume() {
    const uint32_t size[3] = {20, 16, 12};
    values.assign(size_t{size[0]} * size[1] * size[2], 0.0f);
    for (uint32_t z = 2; z < 10; ++z)
      for (uint32_t y = 3; y < 13; ++y)
        for (uint32_t x = 4; x < 16; ++x) values[x + size[0] * (y + size_t{size[1]} * z)] = 0.05f;
    volume.struct_size = sizeof volume;
    volume.values = values.data();
    for (int a = 0; a < 3; ++a) {
      volume.size[a] = size[a];
      volume.spacing[a] = 1.0;
      volume.origin[a] = 0.0;
    }
    const double axes[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    std::memcpy(volume.axes, axes, sizeof axes);
    EXPECT_EQ(ssm_camera_default(&camera), SSM_OK);
    camera.source[0] = 9.5;
    camera.source[1] = 7.5;
    camera.source[2] = -500;
    // 1 mm pixels at z = 500, 0.5 mm at the box: the image spans 16 mm about its centre.
    camera.detector_origin[0] = 9.5 - 15.5;
    camera.detector_origin[1] = 7.5 - 15.5;
    camera.detector_origin[2] = 500;
    camera.pixel_size[0] = camera.pixel_size[1] = 1.0;
    camera.width = camera.height = 32;
  }
};

TEST(AbiXrayDrr, DrrEqualsTheKernelAndTheBoxChord) {
  ssm_context_options options;
  ASSERT_EQ(ssm_context_options_default(&options), SSM_OK);
  options.arena_bytes = 1 << 20;
  options.thread_count = 1;
  size_t bytes = 0;
  ASSERT_EQ(ssm_context_memory_required(&options, &bytes), SSM_OK);
  std::vector<std::byte> memory(bytes);
  ssm_context* context = nullptr;
  ASSERT_EQ(ssm_context_create(memory.data(), memory.size(), &options, &context), SSM_OK);
  const BoxVolume box;
  const size_t n = 32 * 32;
  std::vector<float> line(n), intensity(n), kernel(n);
  ssm_drr_report report;
  report.struct_size = sizeof report;
  ASSERT_EQ(ssm_volume_drr(context, &box.volume, &box.camera, nullptr, line.data(), n, &report),
            SSM_OK)
      << ssm_last_error(context);
  ssm_drr_options drr;
  ASSERT_EQ(ssm_drr_options_default(&drr), SSM_OK);
  drr.i0 = 1000;
  ASSERT_EQ(ssm_volume_drr(context, &box.volume, &box.camera, &drr, intensity.data(), n, nullptr),
            SSM_OK);
  // The kernel on the same volume and camera.
  ssm::xray::VolumeView view;
  view.values = box.values.data();
  for (int a = 0; a < 3; ++a) view.size[a] = box.volume.size[a];
  ssm::xray::Camera camera;
  for (int k = 0; k < 3; ++k) {
    camera.source[k] = box.camera.source[k];
    camera.detector_origin[k] = box.camera.detector_origin[k];
    camera.axis_u[k] = box.camera.axis_u[k];
    camera.axis_v[k] = box.camera.axis_v[k];
  }
  camera.pixel_size[0] = camera.pixel_size[1] = 1.0;
  camera.width = camera.height = 32;
  Diagnostics diag;
  ssm::xray::DrrReport kernel_report;
  ASSERT_EQ(ssm::xray::drr_line_integrals(view, camera, {}, kernel.data(), n, nullptr,
                                          &kernel_report, diag),
            Status::kOk);
  EXPECT_EQ(line, kernel);
  EXPECT_EQ(report.covered, kernel_report.covered);
  EXPECT_EQ(report.max_line_integral, kernel_report.max_line_integral);
  // The central ray (pixel 15.5, 15.5 is between pixels; take pixel (16, 16), 0.25 voxel off the
  // axis): through the box grown by half a voxel of trilinear ramp, mu times 8 voxels of z.
  const size_t centre = 16 * 32 + 16;
  EXPECT_NEAR(line[centre], 0.05 * 8, 2e-3);
  for (size_t i = 0; i < n; ++i) {
    EXPECT_NEAR(intensity[i], 1000 * std::exp(-double(line[i])), 1e-3 * 1000) << i;
  }
  // Bad input by name.
  drr.values = 5;
  EXPECT_EQ(ssm_volume_drr(context, &box.volume, &box.camera, &drr, line.data(), n, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(ssm_last_error(context)).find("values 5"), std::string::npos);
  EXPECT_EQ(ssm_volume_drr(context, &box.volume, &box.camera, nullptr, line.data(), n - 1, nullptr),
            SSM_ERROR_BUFFER_TOO_SMALL);
  ssm_volume bad = box.volume;
  bad.spacing[1] = 0;
  EXPECT_EQ(ssm_volume_drr(context, &bad, &box.camera, nullptr, line.data(), n, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(ssm_last_error(context)).find("spacing[1]"), std::string::npos);
  bad = box.volume;
  bad.struct_size = 8;
  EXPECT_EQ(ssm_volume_drr(context, &bad, &box.camera, nullptr, line.data(), n, nullptr),
            SSM_ERROR_VERSION_MISMATCH);
  ASSERT_EQ(ssm_context_destroy(context), SSM_OK);
}

TEST(AbiXrayDrr, CannyEqualsTheKernel) {
  ssm_context_options options;
  ASSERT_EQ(ssm_context_options_default(&options), SSM_OK);
  options.arena_bytes = 1 << 20;
  options.thread_count = 1;
  size_t bytes = 0;
  ASSERT_EQ(ssm_context_memory_required(&options, &bytes), SSM_OK);
  std::vector<std::byte> memory(bytes);
  ssm_context* context = nullptr;
  ASSERT_EQ(ssm_context_create(memory.data(), memory.size(), &options, &context), SSM_OK);
  // An anti-aliased disc with noise.
  const uint32_t w = 60, h = 50;
  std::vector<float> image(size_t{w} * h);
  std::mt19937 rng(9);
  std::normal_distribution<float> noise(0.0f, 0.02f);
  for (uint32_t j = 0; j < h; ++j)
    for (uint32_t i = 0; i < w; ++i) {
      const double r = std::hypot(i - 29.3, j - 24.6);
      image[size_t{j} * w + i] = static_cast<float>(std::clamp(18.5 - r, 0.0, 1.0)) + noise(rng);
    }
  size_t workspace_bytes = 0;
  ASSERT_EQ(ssm_canny_workspace_bytes(w, h, &workspace_bytes), SSM_OK);
  std::vector<std::byte> workspace(workspace_bytes);
  const size_t n = image.size();
  std::vector<uint8_t> edges(n), region(n);
  size_t edge_count = 0, region_count = 0;
  ASSERT_EQ(
      ssm_canny_edges(context, image.data(), w, h, nullptr, workspace.data(), workspace.size(),
                      edges.data(), n, region.data(), n, &edge_count, &region_count),
      SSM_OK)
      << ssm_last_error(context);
  std::vector<float> scratch(ssm::xray::canny_scratch_floats(w, h));
  std::vector<uint32_t> stack(n);
  std::vector<uint8_t> kernel_edges(n), kernel_region(n);
  size_t kernel_count = 0;
  Diagnostics diag;
  ASSERT_EQ(
      ssm::xray::canny_edges(image.data(), w, h, {}, scratch.data(), scratch.size(), stack.data(),
                             stack.size(), kernel_edges.data(), &kernel_count, diag),
      Status::kOk);
  const size_t kernel_region_count =
      ssm::xray::enclosed_region(kernel_edges.data(), w, h, 0, stack.data(), kernel_region.data());
  EXPECT_EQ(edges, kernel_edges);
  EXPECT_EQ(region, kernel_region);
  EXPECT_EQ(edge_count, kernel_count);
  EXPECT_EQ(region_count, kernel_region_count);
  // The disc of radius 18.5 has about pi 17.5^2 = 962 inner pixels.
  EXPECT_GT(region_count, 850u);
  EXPECT_LT(region_count, 1080u);
  // Bad input by name.
  EXPECT_EQ(ssm_canny_edges(context, image.data(), w, h, nullptr, workspace.data(),
                            workspace.size() - 1, edges.data(), n, nullptr, 0, nullptr, nullptr),
            SSM_ERROR_BUFFER_TOO_SMALL);
  EXPECT_NE(std::string(ssm_last_error(context)).find("workspace holds"), std::string::npos);
  ssm_canny_options canny;
  ASSERT_EQ(ssm_canny_options_default(&canny), SSM_OK);
  canny.low = 0.5;
  canny.high = 0.2;
  EXPECT_EQ(ssm_canny_edges(context, image.data(), w, h, &canny, workspace.data(), workspace.size(),
                            edges.data(), n, nullptr, 0, nullptr, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  image[7] = std::nanf("");
  EXPECT_EQ(ssm_canny_edges(context, image.data(), w, h, nullptr, workspace.data(),
                            workspace.size(), edges.data(), n, nullptr, 0, nullptr, nullptr),
            SSM_ERROR_NON_FINITE);
  EXPECT_NE(std::string(ssm_last_error(context)).find("pixel (7, 0)"), std::string::npos)
      << ssm_last_error(context);
  ASSERT_EQ(ssm_context_destroy(context), SSM_OK);
}

TEST_F(XrayFitAbi, FitDrrAndCannyAllocateNothing) {
  const uint32_t pixels = 32;
  const double sds[2] = {1.0, 0.5};
  const std::vector<ssm::xray::Camera> cameras = {view_along(1, pixels), view_along(0, pixels)};
  const auto targets = silhouettes(cameras, truth(2, sds));
  const std::vector<ssm_camera> c_cameras = {to_c(cameras[0]), to_c(cameras[1])};
  const size_t n = targets[0].mask.size();
  std::vector<float> thickness(n);
  for (size_t i = 0; i < n; ++i) thickness[i] = targets[1].mask[i] ? 3.0f : 0.0f;
  const std::vector<ssm_xray_target> c_targets = {
      {targets[0].mask.data(), n, SSM_XRAY_SILHOUETTE, 0},
      {thickness.data(), n, SSM_XRAY_THICKNESS, 0}};
  ssm_xray_fit_options options;
  ASSERT_EQ(ssm_xray_fit_options_default(&options), SSM_OK);
  options.modes = 2;
  options.levels = 2;
  options.fit_pose = 1;
  options.fit_intrinsics = 1;
  options.max_iterations_per_level = 3;
  size_t bytes = 0;
  ASSERT_EQ(ssm_xray_fit_workspace_bytes(model_, c_cameras.data(), 2, &options, &bytes), SSM_OK);
  std::vector<std::byte> workspace(bytes);
  std::vector<float> weights(2), vertices(3 * size_t{view_.point_count});
  ssm_xray_fit_result result;
  result.struct_size = sizeof result;
  const BoxVolume box;
  std::vector<float> drr(32 * 32);
  std::vector<uint8_t> edges(drr.size()), region(drr.size());
  size_t canny_bytes = 0;
  ASSERT_EQ(ssm_canny_workspace_bytes(32, 32, &canny_bytes), SSM_OK);
  std::vector<std::byte> canny_workspace(canny_bytes);

  ssm::test::AllocationCounter counter;
  ASSERT_EQ(ssm_xray_fit_workspace_bytes(model_, c_cameras.data(), 2, &options, &bytes), SSM_OK);
  ASSERT_EQ(ssm_xray_fit(model_, c_cameras.data(), c_targets.data(), 2, nullptr, nullptr, 0,
                         &options, workspace.data(), workspace.size(), weights.data(),
                         weights.size(), vertices.data(), vertices.size(), &result),
            SSM_OK)
      << ssm_last_error(context_);
  ASSERT_EQ(
      ssm_volume_drr(context_, &box.volume, &box.camera, nullptr, drr.data(), drr.size(), nullptr),
      SSM_OK);
  ASSERT_EQ(ssm_canny_edges(context_, drr.data(), 32, 32, nullptr, canny_workspace.data(),
                            canny_workspace.size(), edges.data(), edges.size(), region.data(),
                            region.size(), nullptr, nullptr),
            SSM_OK);
  // Failing calls record their message in a fixed buffer.
  EXPECT_EQ(ssm_xray_fit(model_, c_cameras.data(), c_targets.data(), 2, nullptr, nullptr, 0,
                         &options, workspace.data(), workspace.size() - 1, weights.data(),
                         weights.size(), nullptr, 0, &result),
            SSM_ERROR_BUFFER_TOO_SMALL);
  EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  EXPECT_GT(result.evaluations, 0u);
}

}  // namespace
