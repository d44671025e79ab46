// The cone-beam camera: projection against its matrix and back-projection, calibration from
// synthetic markers (recovered to round-off), degenerate marker sets refused by name.
#include "xray/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "support/alloc_counter.h"

namespace ssm::xray {
namespace {

double norm3(const double a[3]) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
double distance3(const double a[3], const double b[3]) {
  const double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
  return norm3(d);
}

// A clinical-like geometry: source 1000 mm from the detector, the object about 600 mm from
// the source, a 300 x 240 detector of 0.8 x 0.9 mm pixels, the central ray in a random
// direction, the principal point off centre. `mirrored` flips axis_u (a detector read out
// from its back side).
Camera random_camera(std::mt19937& rng, bool mirrored) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> offset(-30, 30);
  double direction[3] = {normal(rng), normal(rng), normal(rng)};
  const double n = norm3(direction);
  for (double& x : direction) x /= n;
  double source[3];
  for (int k = 0; k < 3; ++k) source[k] = 20 * normal(rng) - 600 * direction[k];
  const double up[3] = {normal(rng), normal(rng), normal(rng)};
  const double pixel_size[2] = {0.8, 0.9};
  const double principal[2] = {150 + offset(rng), 120 + offset(rng)};
  Camera camera;
  Diagnostics diag;
  EXPECT_EQ(
      make_camera(source, direction, 1000, up, pixel_size, 300, 240, principal, &camera, diag),
      Status::kOk)
      << diag.message();
  if (mirrored) {
    // Keep pixel (u, v) at the same place in space: flip the axis and move the origin.
    for (int k = 0; k < 3; ++k) {
      camera.detector_origin[k] += 299 * camera.pixel_size[0] * camera.axis_u[k];
      camera.axis_u[k] = -camera.axis_u[k];
    }
  }
  return camera;
}

// Markers in a 150 mm box about the object centre (600 mm from the source).
std::vector<double> random_markers(std::mt19937& rng, const Camera& camera, size_t count) {
  double normal[3];
  double distance = 0;
  detector_normal(camera, normal, &distance);
  std::uniform_real_distribution<double> box(-75, 75);
  std::vector<double> points(3 * count);
  for (size_t i = 0; i < count; ++i) {
    for (int k = 0; k < 3; ++k) points[3 * i + k] = camera.source[k] + 600 * normal[k] + box(rng);
  }
  return points;
}

std::vector<double> images_of(const Camera& camera, const std::vector<double>& points) {
  std::vector<double> pixels(points.size() / 3 * 2);
  for (size_t i = 0; i < points.size() / 3; ++i) {
    EXPECT_TRUE(project(camera, &points[3 * i], &pixels[2 * i]));
  }
  return pixels;
}

TEST(XrayCamera, ProjectionMatrixAndBackProjectionAgreeWithProject) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const Camera camera = random_camera(rng, trial % 2 == 1);
    Diagnostics diag;
    ASSERT_EQ(validate_camera(camera, diag), Status::kOk) << diag.message();
    double p[12];
    projection_matrix(camera, p);
    const std::vector<double> points = random_markers(rng, camera, 50);
    for (size_t i = 0; i < 50; ++i) {
      const double* x = &points[3 * i];
      double pixel[2];
      ASSERT_TRUE(project(camera, x, pixel));
      double h[3];
      for (int r = 0; r < 3; ++r)
        h[r] = p[4 * r] * x[0] + p[4 * r + 1] * x[1] + p[4 * r + 2] * x[2] + p[4 * r + 3];
      ASSERT_GT(h[2], 0);
      EXPECT_NEAR(h[0] / h[2], pixel[0], 1e-9);
      EXPECT_NEAR(h[1] / h[2], pixel[1], 1e-9);
      // The back-projected ray passes through the point.
      double origin[3], direction[3];
      back_project(camera, pixel[0], pixel[1], origin, direction);
      const double along = (x[0] - origin[0]) * direction[0] + (x[1] - origin[1]) * direction[1] +
                           (x[2] - origin[2]) * direction[2];
      double closest[3];
      for (int k = 0; k < 3; ++k) closest[k] = origin[k] + along * direction[k];
      EXPECT_LT(distance3(closest, x), 1e-9);
      EXPECT_NEAR(norm3(direction), 1, 1e-15);
    }
    // The principal point is where the central ray lands, at the distance.
    double normal[3], distance = 0, principal[2], foot[3], landed[2];
    detector_normal(camera, normal, &distance);
    EXPECT_NEAR(distance, 1000, 1e-9);
    principal_point(camera, principal);
    for (int k = 0; k < 3; ++k) foot[k] = camera.source[k] + 500 * normal[k];
    ASSERT_TRUE(project(camera, foot, landed));
    EXPECT_NEAR(landed[0], principal[0], 1e-9);
    EXPECT_NEAR(landed[1], principal[1], 1e-9);
    // Behind the source: nothing.
    for (int k = 0; k < 3; ++k) foot[k] = camera.source[k] - 10 * normal[k];
    EXPECT_FALSE(project(camera, foot, landed));
  }
}

TEST(XrayCamera, CalibrationFromExactMarkersRecoversTheCameraToRoundOff) {
  std::mt19937 rng(2);
  for (int trial = 0; trial < 12; ++trial) {
    SCOPED_TRACE(trial);
    const Camera truth = random_camera(rng, trial % 3 == 2);
    const size_t count = trial < 4 ? 6 : 24;  // the minimum, and a typical phantom
    const std::vector<double> points = random_markers(rng, truth, count);
    const std::vector<double> pixels = images_of(truth, points);
    Camera detector;
    detector.pixel_size[0] = truth.pixel_size[0];
    detector.pixel_size[1] = truth.pixel_size[1];
    detector.width = truth.width;
    detector.height = truth.height;
    Camera found;
    CalibrationReport report;
    Diagnostics diag;
    ASSERT_EQ(
        calibrate_camera(points.data(), pixels.data(), count, detector, {}, &found, &report, diag),
        Status::kOk)
        << diag.message();
    // Lengths are ~1000 mm: round-off of the DLT in double is ~1e-10 of that.
    EXPECT_LT(distance3(found.source, truth.source), 1e-6);
    EXPECT_LT(distance3(found.detector_origin, truth.detector_origin), 1e-6);
    EXPECT_LT(distance3(found.axis_u, truth.axis_u), 1e-9);
    EXPECT_LT(distance3(found.axis_v, truth.axis_v), 1e-9);
    EXPECT_LT(report.rms_pixels, 1e-8);
    EXPECT_LT(std::fabs(report.skew), 1e-9);
    EXPECT_EQ(found.width, truth.width);
    Diagnostics check;
    EXPECT_EQ(validate_camera(found, check), Status::kOk) << check.message();
  }
}

TEST(XrayCamera, CalibrationRefinementReducesTheErrorOfNoisyMarkers) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.2);  // pixels
  for (int trial = 0; trial < 8; ++trial) {
    SCOPED_TRACE(trial);
    const Camera truth = random_camera(rng, false);
    const std::vector<double> points = random_markers(rng, truth, 40);
    std::vector<double> pixels = images_of(truth, points);
    for (double& p : pixels) p += noise(rng);
    Camera detector = truth;
    Camera found;
    CalibrationReport report;
    Diagnostics diag;
    ASSERT_EQ(
        calibrate_camera(points.data(), pixels.data(), 40, detector, {}, &found, &report, diag),
        Status::kOk)
        << diag.message();
    // Gauss-Newton on the skew-free model ends below its DLT start, near the noise level.
    EXPECT_LE(report.rms_pixels, report.dlt_rms_pixels);
    EXPECT_LT(report.rms_pixels, 0.3);
    EXPECT_GT(report.iterations, 0u);
    // 0.2 px noise on 40 markers: the source is found within a few mm at 1 m.
    EXPECT_LT(distance3(found.source, truth.source), 10.0);
    // A bound the data cannot meet is reported, not ignored.
    CalibrationOptions strict;
    strict.max_rms_pixels = 1e-3;
    Diagnostics refused;
    EXPECT_EQ(calibrate_camera(points.data(), pixels.data(), 40, detector, strict, &found, nullptr,
                               refused),
              Status::kNotConverged);
    EXPECT_NE(std::string(refused.message()).find("RMS"), std::string::npos);
  }
}

void expect_refused(const std::vector<double>& points, const std::vector<double>& pixels,
                    const Camera& detector, Status code, const char* words) {
  Camera found;
  Diagnostics diag;
  EXPECT_EQ(calibrate_camera(points.data(), pixels.data(), points.size() / 3, detector, {}, &found,
                             nullptr, diag),
            code);
  EXPECT_NE(std::string(diag.message()).find(words), std::string::npos) << diag.message();
}

TEST(XrayCamera, DegenerateMarkerSetsAreRefusedByName) {
  std::mt19937 rng(4);
  const Camera truth = random_camera(rng, false);
  std::vector<double> points = random_markers(rng, truth, 12);
  std::vector<double> pixels = images_of(truth, points);
  // Too few.
  expect_refused({points.begin(), points.begin() + 15}, {pixels.begin(), pixels.begin() + 10},
                 truth, Status::kInvalidArgument, "at least 6 markers");
  // Coplanar: all on a plane through the object.
  std::vector<double> flat = points;
  double normal[3], distance = 0;
  detector_normal(truth, normal, &distance);
  for (size_t i = 0; i < 12; ++i) {
    double along = 0;
    for (int k = 0; k < 3; ++k) along += (flat[3 * i + k] - points[k]) * normal[k];
    for (int k = 0; k < 3; ++k) flat[3 * i + k] -= along * normal[k];
  }
  expect_refused(flat, images_of(truth, flat), truth, Status::kInvalidArgument, "coplanar");
  // Collinear.
  std::vector<double> line(36);
  for (size_t i = 0; i < 12; ++i) {
    for (int k = 0; k < 3; ++k) {
      line[3 * i + k] = points[k] + (static_cast<double>(i) - 6) * (points[3 + k] - points[k]) / 6;
    }
  }
  expect_refused(line, images_of(truth, line), truth, Status::kInvalidArgument, "collinear");
  // A duplicate marker.
  std::vector<double> twice = points;
  for (int k = 0; k < 3; ++k) twice[3 * 7 + k] = twice[3 * 2 + k];
  expect_refused(twice, images_of(truth, twice), truth, Status::kInvalidArgument,
                 "markers 2 and 7 are the same 3-D point");
  // Non-finite.
  std::vector<double> broken = pixels;
  broken[9] = std::nan("");
  expect_refused(points, broken, truth, Status::kNonFinite, "marker 4");
  // Markers behind the source as well as in front: images of points mirrored through the
  // source (they land on the same pixels, so the DLT fits them, but no camera sees both).
  std::vector<double> both = points;
  for (size_t i = 0; i < 6; ++i) {
    for (int k = 0; k < 3; ++k) both[3 * i + k] = 2 * truth.source[k] - both[3 * i + k];
  }
  expect_refused(both, pixels, truth, Status::kInvalidArgument, "both sides of the source");
  // A detector without a pixel size.
  Camera no_pixels = truth;
  no_pixels.pixel_size[1] = 0;
  expect_refused(points, pixels, no_pixels, Status::kInvalidArgument, "pixel_size[1]");
}

TEST(XrayCamera, InvalidCamerasAreRefusedByName) {
  std::mt19937 rng(5);
  const Camera good = random_camera(rng, false);
  struct Case {
    const char* words;
    Camera camera;
  };
  std::vector<Case> cases;
  Camera c = good;
  c.axis_u[0] += 1e-3;
  cases.push_back({"not unit", c});
  c = good;
  for (int k = 0; k < 3; ++k) c.axis_v[k] = good.axis_u[k] * 0.6 + good.axis_v[k] * 0.8;
  cases.push_back({"not orthogonal", c});
  c = good;
  c.pixel_size[0] = -1;
  cases.push_back({"pixel_size[0]", c});
  c = good;
  c.height = 0;
  cases.push_back({"300 x 0", c});
  c = good;
  for (int k = 0; k < 3; ++k) c.source[k] = good.detector_origin[k] + 5 * good.axis_u[k];
  cases.push_back({"on the detector plane", c});
  c = good;
  c.source[1] = INFINITY;
  cases.push_back({"source[1]", c});
  for (const Case& k : cases) {
    Diagnostics diag;
    EXPECT_NE(validate_camera(k.camera, diag), Status::kOk) << k.words;
    EXPECT_NE(std::string(diag.message()).find(k.words), std::string::npos) << diag.message();
  }
}

TEST(XrayCamera, CoarserCameraCentresEachPixelOnItsFineBlock) {
  std::mt19937 rng(6);
  const Camera fine = random_camera(rng, false);
  const Camera coarse = coarser_camera(fine);
  EXPECT_EQ(coarse.width, 150u);
  EXPECT_EQ(coarse.height, 120u);
  for (uint32_t j = 0; j < coarse.height; j += 17) {
    for (uint32_t i = 0; i < coarse.width; i += 13) {
      double centre[3] = {0, 0, 0};
      for (int dy = 0; dy < 2; ++dy) {
        for (int dx = 0; dx < 2; ++dx) {
          double p[3];
          detector_point(fine, 2 * i + dx, 2 * j + dy, p);
          for (int k = 0; k < 3; ++k) centre[k] += 0.25 * p[k];
        }
      }
      double q[3];
      detector_point(coarse, i, j, q);
      EXPECT_LT(distance3(centre, q), 1e-9);
    }
  }
}

TEST(XrayCamera, ProjectionAndCalibrationAllocateNothing) {
  std::mt19937 rng(7);
  const Camera truth = random_camera(rng, false);
  const std::vector<double> points = random_markers(rng, truth, 30);
  std::vector<double> pixels(60);
  Camera found;
  Diagnostics diag;
  test::AllocationCounter counter;
  for (size_t i = 0; i < 30; ++i) project(truth, &points[3 * i], &pixels[2 * i]);
  const Status status =
      calibrate_camera(points.data(), pixels.data(), 30, truth, {}, &found, nullptr, diag);
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_EQ(status, Status::kOk) << diag.message();
}

}  // namespace
}  // namespace ssm::xray
