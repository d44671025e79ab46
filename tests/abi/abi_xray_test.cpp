// X-ray projections through the C ABI: projection against the camera's geometry, calibration
// recovering a known camera, thickness and silhouette images against the sphere's chords and
// against the per-ray scene queries, versioned structs, bad input by name, no allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "ssm/ssm.h"
#include "ssm/ssm.hpp"
#include "support/alloc_counter.h"
#include "support/analytic_meshes.h"

namespace {

constexpr uint32_t kSide = 64;
constexpr double kPixel = 0.05;

// Source 5 units in front of the unit sphere at the origin, the detector plane z = 5, the
// central ray (through the sphere's centre) landing on pixel coordinates (31.5, 31.5).
ssm_camera test_camera() {
  ssm_camera camera;
  EXPECT_EQ(ssm_camera_default(&camera), SSM_OK);
  camera.source[2] = -5;
  camera.detector_origin[0] = -31.5 * kPixel;
  camera.detector_origin[1] = -31.5 * kPixel;
  camera.detector_origin[2] = 5;
  camera.pixel_size[0] = camera.pixel_size[1] = kPixel;
  camera.width = camera.height = kSide;
  return camera;
}

void detector_point(const ssm_camera& camera, double u, double v, double out[3]) {
  for (int k = 0; k < 3; ++k) {
    out[k] = camera.detector_origin[k] + u * camera.pixel_size[0] * camera.axis_u[k] +
             v * camera.pixel_size[1] * camera.axis_v[k];
  }
}

// The rays of every pixel, as ssm_scene_thickness / first_hits take them.
void pixel_rays(const ssm_camera& camera, std::vector<float>* origins,
                std::vector<float>* directions) {
  const size_t n = size_t{camera.width} * camera.height;
  origins->resize(3 * n);
  directions->resize(3 * n);
  for (uint32_t j = 0; j < camera.height; ++j) {
    for (uint32_t i = 0; i < camera.width; ++i) {
      double p[3];
      detector_point(camera, i, j, p);
      const size_t index = size_t{j} * camera.width + i;
      for (int k = 0; k < 3; ++k) {
        (*origins)[3 * index + k] = static_cast<float>(camera.source[k]);
        (*directions)[3 * index + k] = static_cast<float>(p[k] - camera.source[k]);
      }
    }
  }
}

// Distance of the source->pixel ray from the origin (the sphere's centre).
double ray_distance_from_centre(const ssm_camera& camera, uint32_t i, uint32_t j) {
  double p[3];
  detector_point(camera, i, j, p);
  double d[3];
  double length = 0;
  for (int k = 0; k < 3; ++k) {
    d[k] = p[k] - camera.source[k];
    length += d[k] * d[k];
  }
  length = std::sqrt(length);
  double along = 0;
  for (int k = 0; k < 3; ++k) along += -camera.source[k] * d[k] / length;
  double squared = 0;
  for (int k = 0; k < 3; ++k) squared += camera.source[k] * camera.source[k];
  return std::sqrt(std::max(0.0, squared - along * along));
}

struct XrayFixture {
  explicit XrayFixture(const ssm::test::SimpleMesh& mesh) {
    ssm_context_options options = ssm::api::context_options();
    options.arena_bytes = size_t{64} << 20;
    options.thread_count = 2;
    context = ssm::api::Context::create(&options);
    EXPECT_TRUE(context.ok()) << context.error();
    EXPECT_EQ(ssm_scene_create(context.get(), mesh.positions.data(), mesh.vertex_count(),
                               mesh.triangles.data(), mesh.triangle_count(), nullptr, &scene),
              SSM_OK)
        << context.error();
  }
  ssm::api::Context context;
  ssm_scene* scene = nullptr;
};

// The sphere without its triangles of z < -0.5 (the side facing the source): open.
ssm::test::SimpleMesh open_cap() {
  ssm::test::SimpleMesh mesh = ssm::test::icosphere(4);
  std::vector<uint32_t> kept;
  for (size_t t = 0; t < mesh.triangles.size(); t += 3) {
    bool front = true;
    for (int c = 0; c < 3; ++c)
      front = front && mesh.positions[3 * mesh.triangles[t + c] + 2] < -0.5f;
    if (!front) kept.insert(kept.end(), mesh.triangles.begin() + t, mesh.triangles.begin() + t + 3);
  }
  mesh.triangles = kept;
  return mesh;
}

TEST(AbiXray, ProjectionLandsOnThePixelOfTheRay) {
  ssm::api::Context context = ssm::api::Context::create(nullptr);
  ASSERT_TRUE(context.ok());
  const ssm_camera camera = test_camera();
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> pixel(-10, 80);
  std::uniform_real_distribution<double> fraction(0.05, 3);
  const size_t n = 200;
  std::vector<double> points(3 * (n + 1)), expected(2 * n), found(2 * (n + 1));
  for (size_t i = 0; i < n; ++i) {
    expected[2 * i] = pixel(rng);
    expected[2 * i + 1] = pixel(rng);
    double p[3];
    detector_point(camera, expected[2 * i], expected[2 * i + 1], p);
    const double s = fraction(rng);  // anywhere on the ray, also beyond the detector
    for (int k = 0; k < 3; ++k)
      points[3 * i + k] = camera.source[k] + s * (p[k] - camera.source[k]);
  }
  points[3 * n + 2] = -6;  // behind the source
  size_t behind = 0;
  ASSERT_EQ(ssm_camera_project(context.get(), &camera, points.data(), n + 1, found.data(), &behind),
            SSM_OK)
      << context.error();
  for (size_t i = 0; i < n; ++i) {
    EXPECT_NEAR(found[2 * i], expected[2 * i], 1e-9);
    EXPECT_NEAR(found[2 * i + 1], expected[2 * i + 1], 1e-9);
  }
  EXPECT_EQ(behind, 1u);
  EXPECT_TRUE(std::isnan(found[2 * n]) && std::isnan(found[2 * n + 1]));
}

TEST(AbiXray, CalibrationRecoversTheCameraFromProjectedMarkers) {
  ssm::api::Context context = ssm::api::Context::create(nullptr);
  ASSERT_TRUE(context.ok());
  // A rotated, shifted camera at clinical scale (1000 mm source-detector, 0.4 mm pixels).
  ssm_camera truth;
  ASSERT_EQ(ssm_camera_default(&truth), SSM_OK);
  const double c = std::cos(0.3);
  const double s = std::sin(0.3);
  const double u[3] = {c, 0, -s};
  const double v[3] = {0, 1, 0};
  const double normal[3] = {s, 0, c};  // u x v
  const double source[3] = {12, -7, -600};
  for (int k = 0; k < 3; ++k) {
    truth.source[k] = source[k];
    truth.axis_u[k] = u[k];
    truth.axis_v[k] = v[k];
    truth.detector_origin[k] = source[k] + 1000 * normal[k] - 250 * 0.4 * u[k] - 190 * 0.45 * v[k];
  }
  truth.pixel_size[0] = 0.4;
  truth.pixel_size[1] = 0.45;
  truth.width = 512;
  truth.height = 400;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> box(-75, 75);
  const size_t count = 16;
  std::vector<double> points(3 * count), pixels(2 * count);
  for (size_t i = 0; i < count; ++i) {
    for (int k = 0; k < 3; ++k) points[3 * i + k] = source[k] + 600 * normal[k] + box(rng);
  }
  ASSERT_EQ(ssm_camera_project(context.get(), &truth, points.data(), count, pixels.data(), nullptr),
            SSM_OK);
  ssm_camera detector;
  ASSERT_EQ(ssm_camera_default(&detector), SSM_OK);
  detector.pixel_size[0] = truth.pixel_size[0];
  detector.pixel_size[1] = truth.pixel_size[1];
  detector.width = truth.width;
  detector.height = truth.height;
  ssm_camera found;
  std::memset(&found, 0xab, sizeof found);
  found.struct_size = sizeof found;
  ssm_calibration_report report;
  report.struct_size = sizeof report;
  ASSERT_EQ(ssm_camera_calibrate(context.get(), points.data(), pixels.data(), count, &detector,
                                 nullptr, &found, &report),
            SSM_OK)
      << context.error();
  EXPECT_EQ(found.struct_size, sizeof found);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(found.source[k], truth.source[k], 1e-6);
    EXPECT_NEAR(found.detector_origin[k], truth.detector_origin[k], 1e-6);
    EXPECT_NEAR(found.axis_u[k], truth.axis_u[k], 1e-9);
    EXPECT_NEAR(found.axis_v[k], truth.axis_v[k], 1e-9);
  }
  EXPECT_EQ(found.width, truth.width);
  EXPECT_EQ(found.height, truth.height);
  EXPECT_LT(report.rms_pixels, 1e-8);
  EXPECT_LE(report.max_error_pixels, 1e-7);

  // Bad input, by name; nothing written on failure.
  ssm_camera untouched = found;
  EXPECT_EQ(ssm_camera_calibrate(context.get(), points.data(), pixels.data(), 5, &detector, nullptr,
                                 &found, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(context.error()).find("at least 6 markers"), std::string::npos)
      << context.error();
  EXPECT_NE(std::string(context.error()).find("ssm_camera_calibrate"), std::string::npos);
  EXPECT_EQ(std::memcmp(&untouched, &found, sizeof found), 0);
  ssm_camera no_pixels = detector;
  no_pixels.pixel_size[1] = 0;
  EXPECT_EQ(ssm_camera_calibrate(context.get(), points.data(), pixels.data(), count, &no_pixels,
                                 nullptr, &found, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(context.error()).find("detector pixel_size[1]"), std::string::npos)
      << context.error();
  ssm_calibration_options options;
  ASSERT_EQ(ssm_calibration_options_default(&options), SSM_OK);
  EXPECT_EQ(options.max_iterations, 50u);
  options.tolerance = -1;
  EXPECT_EQ(ssm_camera_calibrate(context.get(), points.data(), pixels.data(), count, &detector,
                                 &options, &found, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(context.error()).find("tolerance"), std::string::npos);
  // Noisy markers against a tight bound: NOT_CONVERGED, the report written, the camera not.
  std::normal_distribution<double> noise(0, 0.5);
  std::vector<double> noisy = pixels;
  for (double& x : noisy) x += noise(rng);
  ASSERT_EQ(ssm_calibration_options_default(&options), SSM_OK);
  options.max_rms_pixels = 0.01;
  report.struct_size = sizeof report;
  report.rms_pixels = -1;
  EXPECT_EQ(ssm_camera_calibrate(context.get(), points.data(), noisy.data(), count, &detector,
                                 &options, &found, &report),
            SSM_ERROR_NOT_CONVERGED);
  EXPECT_GT(report.rms_pixels, 0.01);
  EXPECT_EQ(std::memcmp(&untouched, &found, sizeof found), 0);
  found.struct_size = sizeof found - 8;
  EXPECT_EQ(ssm_camera_calibrate(context.get(), points.data(), pixels.data(), count, &detector,
                                 nullptr, &found, nullptr),
            SSM_ERROR_VERSION_MISMATCH);
  EXPECT_NE(std::string(context.error()).find("out_camera->struct_size"), std::string::npos)
      << context.error();
}

TEST(AbiXray, ThicknessImageOfASphereMatchesItsChordsAndTheRayQuery) {
  const auto mesh = ssm::test::icosphere(4);
  XrayFixture f(mesh);
  const ssm_camera camera = test_camera();
  const size_t n = size_t{kSide} * kSide;
  std::vector<float> image(n, -1), oracle(n), origins, directions;
  ssm_xray_image_report report;
  report.struct_size = sizeof report;
  ASSERT_EQ(ssm_scene_thickness_image(f.scene, &camera, image.data(), n, &report), SSM_OK)
      << f.context.error();
  pixel_rays(camera, &origins, &directions);
  size_t unresolved = 0;
  ASSERT_EQ(ssm_scene_thickness(f.scene, origins.data(), directions.data(), n, oracle.data(),
                                nullptr, &unresolved),
            SSM_OK);
  EXPECT_EQ(report.unresolved, 0u);
  EXPECT_EQ(report.overflowed, 0u);
  size_t covered = 0;
  size_t deep = 0;
  for (uint32_t j = 0; j < kSide; ++j) {
    for (uint32_t i = 0; i < kSide; ++i) {
      const size_t index = size_t{j} * kSide + i;
      // The same rays up to float rounding of their direction.
      EXPECT_NEAR(image[index], oracle[index], 1e-5) << i << " " << j;
      const double d = ray_distance_from_centre(camera, i, j);
      if (d > 1.0) {
        EXPECT_EQ(image[index], 0.0f) << i << " " << j;
      } else if (d < 0.9) {
        // The icosphere's flat faces lie within 1e-3 inside the unit sphere.
        EXPECT_NEAR(image[index], 2 * std::sqrt(1 - d * d), 1e-2) << i << " " << j;
        ++deep;
      }
      if (image[index] > 0) ++covered;
    }
  }
  EXPECT_GT(deep, 500u);
  EXPECT_EQ(report.covered, covered);

  // A struct of the first layout is accepted; smaller ones refused before writing.
  report.struct_size = sizeof report - 1;
  EXPECT_EQ(ssm_scene_thickness_image(f.scene, &camera, image.data(), n, &report),
            SSM_ERROR_VERSION_MISMATCH);
  // Bad cameras and buffers by name.
  ssm_camera bad = camera;
  bad.axis_u[0] = 2;
  EXPECT_EQ(ssm_scene_thickness_image(f.scene, &bad, image.data(), n, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(f.context.error()).find("axis_u"), std::string::npos) << f.context.error();
  bad = camera;
  bad.source[1] = NAN;
  EXPECT_NE(ssm_scene_thickness_image(f.scene, &bad, image.data(), n, nullptr), SSM_OK);
  EXPECT_NE(std::string(f.context.error()).find("source"), std::string::npos) << f.context.error();
  bad = camera;
  bad.struct_size = 8;
  EXPECT_EQ(ssm_scene_thickness_image(f.scene, &bad, image.data(), n, nullptr),
            SSM_ERROR_VERSION_MISMATCH);
  EXPECT_EQ(ssm_scene_thickness_image(f.scene, nullptr, image.data(), n, nullptr),
            SSM_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(ssm_scene_thickness_image(f.scene, &camera, image.data(), n - 1, nullptr),
            SSM_ERROR_BUFFER_TOO_SMALL);
  EXPECT_NE(std::string(f.context.error()).find("64 x 64"), std::string::npos) << f.context.error();
  EXPECT_EQ(ssm_scene_thickness_image(f.scene, &camera, nullptr, n, nullptr),
            SSM_ERROR_NULL_ARGUMENT);
}

TEST(AbiXray, SilhouetteImageEqualsTheFirstHitOfEachRayAlsoForAnOpenMesh) {
  const auto cap = open_cap();
  XrayFixture f(cap);
  const ssm_camera camera = test_camera();
  const size_t n = size_t{kSide} * kSide;
  std::vector<uint8_t> mask(n, 7);
  std::vector<float> origins, directions, t(n);
  ssm_xray_image_report report;
  report.struct_size = sizeof report;
  ASSERT_EQ(ssm_scene_silhouette_image(f.scene, &camera, mask.data(), n, &report), SSM_OK)
      << f.context.error();
  pixel_rays(camera, &origins, &directions);
  ASSERT_EQ(ssm_scene_first_hits(f.scene, origins.data(), directions.data(), n, INFINITY, t.data(),
                                 nullptr, nullptr, nullptr),
            SSM_OK);
  size_t covered = 0;
  size_t disagree = 0;
  for (size_t i = 0; i < n; ++i) {
    ASSERT_TRUE(mask[i] == 0 || mask[i] == 1);
    if ((mask[i] == 1) != std::isfinite(t[i])) ++disagree;
    covered += mask[i];
  }
  EXPECT_EQ(disagree, 0u);
  EXPECT_EQ(report.covered, covered);
  EXPECT_GT(covered, n / 4);  // the cap's rim still spans most of the sphere's disc
  // The open cap has no thickness.
  std::vector<float> image(n);
  EXPECT_EQ(ssm_scene_thickness_image(f.scene, &camera, image.data(), n, nullptr),
            SSM_ERROR_UNSUPPORTED);
  EXPECT_NE(std::string(f.context.error()).find("closed"), std::string::npos) << f.context.error();
}

TEST(AbiXray, ProjectionCalibrationAndImagesAllocateNothing) {
  const auto mesh = ssm::test::icosphere(3);
  XrayFixture f(mesh);
  const ssm_camera camera = test_camera();
  const size_t n = size_t{kSide} * kSide;
  std::vector<float> image(n);
  std::vector<uint8_t> mask(n);
  ssm_xray_image_report report;
  report.struct_size = sizeof report;
  // Markers in a box about the sphere, their images, and outputs: all made before counting.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> box(-1, 1);
  const size_t count = 12;
  std::vector<double> points(3 * count), pixels(2 * count);
  for (double& x : points) x = box(rng);
  ssm_camera found;
  found.struct_size = sizeof found;
  ssm_calibration_report calibration;
  calibration.struct_size = sizeof calibration;
  ssm_camera detector = camera;
  // Warm-up images of both kinds, several times: a worker thread's first ray query touches
  // lazily allocated thread-local state (under ASan, the runtime's TLS blocks), and on a loaded
  // machine one image may run entirely on the calling thread before the worker wakes.
  for (int i = 0; i < 8; ++i) {
    ASSERT_EQ(ssm_scene_thickness_image(f.scene, &camera, image.data(), n, &report), SSM_OK);
    ASSERT_EQ(ssm_scene_silhouette_image(f.scene, &camera, mask.data(), n, &report), SSM_OK);
  }

  ssm::test::AllocationCounter counter;
  ASSERT_EQ(
      ssm_camera_project(f.context.get(), &camera, points.data(), count, pixels.data(), nullptr),
      SSM_OK);
  ASSERT_EQ(ssm_camera_calibrate(f.context.get(), points.data(), pixels.data(), count, &detector,
                                 nullptr, &found, &calibration),
            SSM_OK);
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(ssm_scene_thickness_image(f.scene, &camera, image.data(), n, &report), SSM_OK);
    ASSERT_EQ(ssm_scene_silhouette_image(f.scene, &camera, mask.data(), n, &report), SSM_OK);
  }
  // Failing calls record their message in a fixed buffer.
  EXPECT_EQ(ssm_scene_thickness_image(f.scene, &camera, image.data(), n - 1, nullptr),
            SSM_ERROR_BUFFER_TOO_SMALL);
  EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  EXPECT_GT(report.covered, 0u);
  EXPECT_LT(calibration.rms_pixels, 1e-6);
}

}  // namespace
