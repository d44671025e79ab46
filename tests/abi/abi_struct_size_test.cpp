// Output structs grow like options (ssm.h, "Output structs"): every function that fills a
// caller's struct accepts any struct_size from the struct's first layout up, writes only the
// prefix both sides know, sets struct_size to the bytes written and leaves the caller's bytes
// beyond alone; below the first layout it refuses with VERSION_MISMATCH and writes nothing.
// Checked for every output struct of the ABI, with a caller compiled against a newer, larger
// header (struct_size = sizeof + 64), one compiled against the first layout (for the structs
// that have grown since: ssm_fit_result and both template results) and one that gives a size
// cutting the first layout.
#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "fit/head_model.h"
#include "ssm/ssm.h"
#include "support/analytic_meshes.h"

namespace {

constexpr unsigned char kFill = 0xAB;
constexpr size_t kNewerTail = 64;  // what a newer header appended, as far as this library knows

// A caller's struct in a byte buffer, so the bytes beyond sizeof(T) can be watched.
template <typename T>
struct CallerStruct {
  std::vector<unsigned char> bytes;
  explicit CallerStruct(size_t struct_size) : bytes(sizeof(T) + kNewerTail, kFill) {
    std::memcpy(bytes.data(), &struct_size, sizeof struct_size);
  }
  T* get() { return reinterpret_cast<T*>(bytes.data()); }
  size_t struct_size() const {
    size_t size = 0;
    std::memcpy(&size, bytes.data(), sizeof size);
    return size;
  }
};

// Calls `fill` with a newer caller's struct and with one whose size cuts the first layout, and
// compares the newer caller's bytes with those of a caller of today's header.
// first_size: the struct's first published layout (sizeof until fields were appended).
template <typename T>
void expect_output_struct_grows(const std::string& name, const std::function<ssm_status(T*)>& fill,
                                const ssm_context* context, size_t first_size = sizeof(T)) {
  SCOPED_TRACE(name);
  CallerStruct<T> today(sizeof(T));
  ASSERT_EQ(fill(today.get()), SSM_OK) << ssm_last_error(context);
  EXPECT_EQ(today.struct_size(), sizeof(T));

  CallerStruct<T> newer(sizeof(T) + kNewerTail);
  ASSERT_EQ(fill(newer.get()), SSM_OK) << ssm_last_error(context);
  EXPECT_EQ(newer.struct_size(), sizeof(T)) << "struct_size must say how many bytes were written";
  EXPECT_EQ(std::memcmp(newer.bytes.data(), today.bytes.data(), sizeof(T)), 0)
      << "a newer caller gets the same fields";
  for (size_t i = sizeof(T); i < newer.bytes.size(); ++i) {
    ASSERT_EQ(newer.bytes[i], kFill) << "byte " << i << " beyond the library's struct was written";
  }

  // A caller of the first layout gets its fields, the same values, and nothing beyond.
  if (first_size < sizeof(T)) {
    CallerStruct<T> older(first_size);
    ASSERT_EQ(fill(older.get()), SSM_OK) << ssm_last_error(context);
    EXPECT_EQ(older.struct_size(), first_size);
    EXPECT_EQ(std::memcmp(older.bytes.data() + sizeof(size_t), today.bytes.data() + sizeof(size_t),
                          first_size - sizeof(size_t)),
              0)
        << "the first layout's fields differ from a newer caller's";
    for (size_t i = first_size; i < older.bytes.size(); ++i) {
      ASSERT_EQ(older.bytes[i], kFill) << "byte " << i << " beyond the caller's struct was written";
    }
  }

  // One byte less than the first layout cuts its last field.
  for (const size_t cut : {size_t{0}, sizeof(size_t), first_size - 1}) {
    CallerStruct<T> older(cut);
    const std::vector<unsigned char> before = older.bytes;
    EXPECT_EQ(fill(older.get()), SSM_ERROR_VERSION_MISMATCH) << "struct_size " << cut;
    EXPECT_NE(std::strstr(ssm_last_error(context), "struct_size"), nullptr)
        << ssm_last_error(context);
    EXPECT_EQ(older.bytes, before) << "a refused call wrote into the struct";
  }
}

TEST(AbiStructSize, EveryOutputStructTakesANewerCallersSizeAndRefusesACutOne) {
  const ssm::fit::testing::HeadModel head = ssm::fit::testing::head_model(true);
  const ssm::test::SimpleMesh sphere = ssm::test::icosphere(2, 80.0);

  ssm_model_open_options open_options;
  ASSERT_EQ(ssm_model_open_options_default(&open_options), SSM_OK);
  open_options.max_fit_points = 4096;
  open_options.max_fit_triangles = 8192;
  ssm_context_options options;
  ASSERT_EQ(ssm_context_options_default(&options), SSM_OK);
  options.thread_count = 1;
  size_t model_bytes = 0;
  ASSERT_EQ(ssm_model_memory_required_with_options(head.bytes.data(), head.bytes.size(),
                                                   &open_options, &model_bytes),
            SSM_OK);
  options.arena_bytes = model_bytes + (size_t{8} << 20);
  size_t bytes = 0;
  ASSERT_EQ(ssm_context_memory_required(&options, &bytes), SSM_OK);
  std::vector<unsigned char> block(bytes);
  ssm_context* context = nullptr;
  ASSERT_EQ(ssm_context_create(block.data(), bytes, &options, &context), SSM_OK);
  ssm_model* model = nullptr;
  ASSERT_EQ(ssm_model_open_with_options(context, head.bytes.data(), head.bytes.size(),
                                        &open_options, &model),
            SSM_OK)
      << ssm_last_error(context);
  ssm_scene* scene = nullptr;
  ASSERT_EQ(ssm_scene_create(context, sphere.positions.data(), sphere.vertex_count(),
                             sphere.triangles.data(), sphere.triangle_count(), nullptr, &scene),
            SSM_OK)
      << ssm_last_error(context);

  const uint32_t m = head.view.point_count;
  const uint32_t d = head.view.mode_count;
  std::vector<float> weights(d);
  const std::vector<float> mean(head.contents.mean.begin(), head.contents.mean.end());

  expect_output_struct_grows<ssm_memory_usage>(
      "ssm_context_memory_usage",
      [&](ssm_memory_usage* out) { return ssm_context_memory_usage(context, out); }, context);
  expect_output_struct_grows<ssm_scene_memory>(
      "ssm_scene_memory_required",
      [&](ssm_scene_memory* out) {
        return ssm_scene_memory_required(context, sphere.vertex_count(), sphere.triangle_count(),
                                         nullptr, out);
      },
      context);
  expect_output_struct_grows<ssm_scene_info>(
      "ssm_scene_get_info", [&](ssm_scene_info* out) { return ssm_scene_get_info(scene, out); },
      context);
  expect_output_struct_grows<ssm_surface_distance_report>(
      "ssm_surface_distance",
      [&](ssm_surface_distance_report* out) {
        return ssm_surface_distance(scene, scene, nullptr, nullptr, nullptr, nullptr, out);
      },
      context);
  // X-ray: a camera 300 mm before the sphere, the detector 300 mm behind it.
  ssm_camera camera;
  ASSERT_EQ(ssm_camera_default(&camera), SSM_OK);
  camera.source[2] = -300;
  camera.detector_origin[0] = camera.detector_origin[1] = -155;
  camera.detector_origin[2] = 300;
  camera.pixel_size[0] = camera.pixel_size[1] = 10;
  camera.width = camera.height = 32;
  std::vector<float> image(32 * 32);
  std::vector<uint8_t> mask(32 * 32);
  expect_output_struct_grows<ssm_xray_image_report>(
      "ssm_scene_thickness_image",
      [&](ssm_xray_image_report* out) {
        return ssm_scene_thickness_image(scene, &camera, image.data(), image.size(), out);
      },
      context);
  expect_output_struct_grows<ssm_xray_image_report>(
      "ssm_scene_silhouette_image",
      [&](ssm_xray_image_report* out) {
        return ssm_scene_silhouette_image(scene, &camera, mask.data(), mask.size(), out);
      },
      context);
  const double markers[8 * 3] = {0,   0,  0,  50, 0,   10, 0,   50,  -20, 50, 50,  30,
                                 -40, 10, 40, 20, -30, 60, -10, -50, -30, 30, -20, -40};
  double marker_pixels[8 * 2];
  ASSERT_EQ(ssm_camera_project(context, &camera, markers, 8, marker_pixels, nullptr), SSM_OK);
  expect_output_struct_grows<ssm_camera>(
      "ssm_camera_calibrate",
      [&](ssm_camera* out) {
        return ssm_camera_calibrate(context, markers, marker_pixels, 8, &camera, nullptr, out,
                                    nullptr);
      },
      context);
  expect_output_struct_grows<ssm_calibration_report>(
      "ssm_camera_calibrate report",
      [&](ssm_calibration_report* out) {
        ssm_camera found;
        found.struct_size = sizeof found;
        return ssm_camera_calibrate(context, markers, marker_pixels, 8, &camera, nullptr, &found,
                                    out);
      },
      context);
  // The DRR of a 2 x 2 x 2 volume and an X-ray fit of the model to a silhouette.
  const float voxels[8] = {1, 1, 1, 1, 1, 1, 1, 1};
  ssm_volume volume;
  volume.struct_size = sizeof volume;
  volume.values = voxels;
  for (int a = 0; a < 3; ++a) {
    volume.size[a] = 2;
    volume.spacing[a] = 1;
    volume.origin[a] = 0;
  }
  for (int k = 0; k < 9; ++k) volume.axes[k] = (k % 4 == 0) ? 1 : 0;
  expect_output_struct_grows<ssm_drr_report>(
      "ssm_volume_drr",
      [&](ssm_drr_report* out) {
        return ssm_volume_drr(context, &volume, &camera, nullptr, image.data(), image.size(), out);
      },
      context);
  std::vector<uint8_t> target_mask(32 * 32, 0);
  for (size_t i = 0; i < target_mask.size(); ++i) target_mask[i] = (i / 32 > 8 && i / 32 < 24);
  // The contour distance of a band against itself shifted by a row.
  std::vector<uint8_t> shifted(32 * 32, 0);
  for (size_t i = 0; i < shifted.size(); ++i) shifted[i] = (i / 32 > 9 && i / 32 < 25);
  size_t distance_bytes = 0;
  ASSERT_EQ(ssm_distance_transform_workspace_bytes(32, 32, &distance_bytes), SSM_OK);
  std::vector<std::byte> distance_workspace(distance_bytes);
  expect_output_struct_grows<ssm_contour_distance_report>(
      "ssm_contour_distance",
      [&](ssm_contour_distance_report* out) {
        return ssm_contour_distance(context, target_mask.data(), shifted.data(), 32, 32,
                                    distance_workspace.data(), distance_workspace.size(), nullptr,
                                    nullptr, 0, out);
      },
      context);
  const ssm_xray_target target = {target_mask.data(), target_mask.size(), SSM_XRAY_SILHOUETTE, 0};
  ssm_xray_fit_options xray_options;
  ASSERT_EQ(ssm_xray_fit_options_default(&xray_options), SSM_OK);
  xray_options.modes = 1;
  xray_options.levels = 1;
  xray_options.max_iterations_per_level = 1;
  size_t xray_bytes = 0;
  ASSERT_EQ(ssm_xray_fit_workspace_bytes(model, &camera, 1, &xray_options, &xray_bytes), SSM_OK)
      << ssm_last_error(context);
  std::vector<std::byte> xray_workspace(xray_bytes);
  float xray_weight = 0;
  expect_output_struct_grows<ssm_xray_fit_result>(
      "ssm_xray_fit",
      [&](ssm_xray_fit_result* out) {
        return ssm_xray_fit(model, &camera, &target, 1, nullptr, nullptr, 0, &xray_options,
                            xray_workspace.data(), xray_workspace.size(), &xray_weight, 1, nullptr,
                            0, out);
      },
      context);
  expect_output_struct_grows<ssm_model_properties>(
      "ssm_model_info", [&](ssm_model_properties* out) { return ssm_model_info(model, out); },
      context);
  expect_output_struct_grows<ssm_landmark>(
      "ssm_model_landmark", [&](ssm_landmark* out) { return ssm_model_landmark(model, 0, out); },
      context);
  expect_output_struct_grows<ssm_projection>(
      "ssm_model_project",
      [&](ssm_projection* out) {
        return ssm_model_project(model, mean.data(), nullptr, m, nullptr, weights.data(), d, out);
      },
      context);
  const double skin[3] = {127, 152, 84};
  expect_output_struct_grows<ssm_template_result>(
      "ssm_template_from_measurements",
      [&](ssm_template_result* out) {
        return ssm_template_from_measurements(model, skin, nullptr, weights.data(), d, nullptr, 0,
                                              nullptr, 0, out);
      },
      context, offsetof(ssm_template_result, head_circumference_bone_mm));
  const ssm_measurement_value readings[2] = {{SSM_MEASUREMENT_HEAD_LENGTH, 150, 0},
                                             {SSM_MEASUREMENT_HEAD_BREADTH, 125, 0}};
  expect_output_struct_grows<ssm_template_set_result>(
      "ssm_template_from_measurement_set",
      [&](ssm_template_set_result* out) {
        return ssm_template_from_measurement_set(model, readings, 2, nullptr, weights.data(), d,
                                                 nullptr, 0, nullptr, 0, out);
      },
      context, offsetof(ssm_template_set_result, head_circumference_bone_mm));
  expect_output_struct_grows<ssm_measurement_info>(
      "ssm_measurement_describe",
      [&](ssm_measurement_info* out) {
        return ssm_measurement_describe(SSM_MEASUREMENT_HEAD_CIRCUMFERENCE, out);
      },
      nullptr);
  expect_output_struct_grows<ssm_fit_result>(
      "ssm_fit_surface",
      [&](ssm_fit_result* out) {
        return ssm_fit_surface(model, mean.data(), m, head.contents.triangles.data(),
                               head.contents.triangles.size() / 3, nullptr, 0, nullptr,
                               weights.data(), d, nullptr, 0, out);
      },
      context, offsetof(ssm_fit_result, noise_sd_mm));

  EXPECT_EQ(ssm_scene_destroy(scene), SSM_OK);
  EXPECT_EQ(ssm_model_close(model), SSM_OK);
  EXPECT_EQ(ssm_context_destroy(context), SSM_OK);
}

}  // namespace
