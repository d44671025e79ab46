// The cone-beam camera of an X-ray projection (Lamecker 2008, Sec. 7.2: the calibration K):
// a point source and a flat detector of width x height pixels. Projection maps a 3-D point to
// the detector pixel where the ray from the source through it lands; back-projection gives the
// ray from the source to a pixel. Calibration recovers the camera from known 3-D markers and
// their 2-D images: a normalised DLT (Hartley & Zisserman, Alg. 7.1) for the start, decomposed
// into the physical parameters, then Gauss-Newton on the reprojection error.
//
// Pixel coordinates are continuous: pixel (i, j) (column i, row j) has its centre at (i, j),
// so the detector point of pixel coordinates (u, v) is
//   detector_origin + u * pixel_size[0] * axis_u + v * pixel_size[1] * axis_v.
// The principal point is the foot of the source on the detector plane, in pixel coordinates;
// the distance is the source's distance to the plane. The detector may face either way
// (axis_u x axis_v towards or away from the source): a mirrored image is a valid camera.
//
// Kernel code: no allocation (fixed-size Eigen on the stack).
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm::xray {

struct Camera {
  double source[3] = {0, 0, 0};
  double detector_origin[3] = {0, 0, 0};  // the centre of pixel (0, 0)
  double axis_u[3] = {1, 0, 0};           // unit: along a row (increasing column)
  double axis_v[3] = {0, 1, 0};           // unit, orthogonal to axis_u: down a column
  double pixel_size[2] = {1, 1};          // detector length per pixel along axis_u, axis_v
  uint32_t width = 0;                     // pixels along axis_u
  uint32_t height = 0;                    // pixels along axis_v
};

// A camera from its physical parameters: the source, the unit direction from the source to
// the detector (the central ray, normal to the detector), the source-detector distance, the
// detector's "up" hint (axis_v is -up projected onto the detector plane, so image rows run
// downwards), the pixel size and count and the principal point in pixel coordinates.
[[nodiscard]] Status make_camera(const double source[3], const double view_direction[3],
                                 double distance, const double up[3], const double pixel_size[2],
                                 uint32_t width, uint32_t height, const double principal_point[2],
                                 Camera* out, Diagnostics& diag);

// kInvalidArgument / kNonFinite naming the field: finite values, unit and orthogonal axes
// (within 1e-9), positive pixel sizes and pixel counts, a source off the detector plane.
[[nodiscard]] Status validate_camera(const Camera& camera, Diagnostics& diag);

// The unit normal of the detector pointing from the source towards it, and the distance.
void detector_normal(const Camera& camera, double normal[3], double* distance);
// The foot of the source on the detector plane, in pixel coordinates.
void principal_point(const Camera& camera, double pixel[2]);

// The pixel coordinates where the ray from the source through `point` meets the detector.
// False (pixel untouched) when the point is not in front of the source (on or behind the plane
// through the source parallel to the detector).
bool project(const Camera& camera, const double point[3], double pixel[2]);
// The detector point of pixel coordinates (u, v).
void detector_point(const Camera& camera, double u, double v, double point[3]);
// The ray from the source to the detector point of (u, v): origin = source, unit direction.
void back_project(const Camera& camera, double u, double v, double origin[3], double direction[3]);

// The 3 x 4 projection matrix (row major): [u w, v w, w] = P [x y z 1] with w > 0 in front of
// the source.
void projection_matrix(const Camera& camera, double matrix[12]);

// The camera of the next coarser pyramid level: pixels 2 x 2 times as large, (width + 1) / 2 x
// (height + 1) / 2 of them, coarse pixel (i, j) centred on the block of fine pixels 2i..2i+1,
// 2j..2j+1 (see downsample_mean in image_features.h).
Camera coarser_camera(const Camera& camera);

struct CalibrationOptions {
  uint32_t max_iterations = 50;  // Gauss-Newton steps after the DLT
  double tolerance = 1e-12;      // stop when a step changes the RMS error by less (relative)
  double max_rms_pixels = 0;     // > 0: kNotConverged when the final RMS error exceeds it
};

struct CalibrationReport {
  double dlt_rms_pixels = 0;    // reprojection RMS of the DLT start (skew-free camera)
  double rms_pixels = 0;        // after refinement
  double max_error_pixels = 0;  // largest single reprojection error after refinement
  uint32_t iterations = 0;
  double skew = 0;  // the DLT's skew relative to its focal length (0 ideally)
};

// Calibrates from `count` markers: points[3 * i ...] in 3-D and pixels[2 * i ...] their images.
// The pixel size and count of the detector are known (taken from `detector`, whose geometry
// fields are ignored); the source, detector position and orientation are recovered. Refused by
// name (kInvalidArgument): fewer than 6 markers, non-finite or duplicate markers, markers that
// are coplanar (or collinear), marker sets that leave the DLT without a unique solution, markers
// on both sides of the source.
[[nodiscard]] Status calibrate_camera(const double* points, const double* pixels, size_t count,
                                      const Camera& detector, const CalibrationOptions& options,
                                      Camera* out, CalibrationReport* report, Diagnostics& diag);

}  // namespace ssm::xray
