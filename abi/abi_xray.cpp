// X-ray projections behind the C ABI (src/xray): the camera is converted and validated, then
// the kernel functions run on caller buffers; nothing is allocated.
#include <cmath>
#include <cstddef>
#include <limits>

#include "abi/abi_handles.h"
#include "abi/abi_internal.h"
#include "query/triangle_scene.h"
#include "xray/camera.h"
#include "xray/thickness_image.h"

namespace {

using ssm::Status;
using ssm::abi::fail;
using ssm::abi::Kind;
using ssm::abi::Lease;
using ssm::abi::Use;

// The first published layout of ssm_camera is today's.
constexpr size_t kFirstCameraSize = sizeof(ssm_camera);

ssm::xray::Camera to_kernel(const ssm_camera& camera) {
  ssm::xray::Camera result;
  for (int k = 0; k < 3; ++k) {
    result.source[k] = camera.source[k];
    result.detector_origin[k] = camera.detector_origin[k];
    result.axis_u[k] = camera.axis_u[k];
    result.axis_v[k] = camera.axis_v[k];
  }
  result.pixel_size[0] = camera.pixel_size[0];
  result.pixel_size[1] = camera.pixel_size[1];
  result.width = camera.width;
  result.height = camera.height;
  return result;
}

void to_c(const ssm::xray::Camera& camera, ssm_camera* out) {
  for (int k = 0; k < 3; ++k) {
    out->source[k] = camera.source[k];
    out->detector_origin[k] = camera.detector_origin[k];
    out->axis_u[k] = camera.axis_u[k];
    out->axis_v[k] = camera.axis_v[k];
  }
  out->pixel_size[0] = camera.pixel_size[0];
  out->pixel_size[1] = camera.pixel_size[1];
  out->width = camera.width;
  out->height = camera.height;
}

// Reads a caller's camera (versioned like an options struct). `validate`: the whole geometry
// (projection); otherwise only the detector's pixel size and count (calibration).
ssm_status read_camera(const ssm_context* context, const ssm_camera* given, const char* function,
                       const char* name, bool validate, ssm::xray::Camera* out) {
  if (given == nullptr) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", function, name);
  }
  ssm_camera camera;
  (void)ssm_camera_default(&camera);
  ssm_status status = ssm::abi::read_options(context, given, kFirstCameraSize, function, &camera);
  if (status != SSM_OK) return status;
  *out = to_kernel(camera);
  if (validate) {
    ssm::Diagnostics& sink = ssm::abi::error_sink(context);
    const Status valid = ssm::xray::validate_camera(*out, sink);
    if (valid != Status::kOk) {
      (void)sink.add_context("%s: %s: ", function, name);
      return ssm::abi::to_c(valid);
    }
    for (int k = 0; k < 3; ++k) {
      if (!(std::fabs(out->source[k]) <= ssm::query::kMaxRayCoordinate)) {
        return fail(context, Status::kInvalidArgument, "%s: %s source[%d] = %g is beyond +-%g",
                    function, name, k, out->source[k],
                    static_cast<double>(ssm::query::kMaxRayCoordinate));
      }
    }
  } else {
    for (int k = 0; k < 2; ++k) {
      if (!std::isfinite(out->pixel_size[k]) || !(out->pixel_size[k] > 0)) {
        return fail(context, Status::kInvalidArgument, "%s: %s pixel_size[%d] is %g, not positive",
                    function, name, k, out->pixel_size[k]);
      }
    }
    if (out->width == 0 || out->height == 0) {
      return fail(context, Status::kInvalidArgument, "%s: %s is %u x %u pixels (set both > 0)",
                  function, name, out->width, out->height);
    }
  }
  return SSM_OK;
}

ssm_status resolve_calibration_options(const ssm_context* context,
                                       const ssm_calibration_options* given, const char* function,
                                       ssm_calibration_options* out) {
  (void)ssm_calibration_options_default(out);
  if (given == nullptr) return SSM_OK;
  const ssm_status status =
      ssm::abi::read_options(context, given, sizeof(ssm_calibration_options), function, out);
  if (status != SSM_OK) return status;
  if (out->max_iterations > 10000) {
    return fail(context, Status::kInvalidArgument, "%s: max_iterations %u is above 10000", function,
                out->max_iterations);
  }
  if (!std::isfinite(out->tolerance) || out->tolerance < 0) {
    return fail(context, Status::kInvalidArgument, "%s: tolerance %g must be finite and >= 0",
                function, out->tolerance);
  }
  if (!std::isfinite(out->max_rms_pixels) || out->max_rms_pixels < 0) {
    return fail(context, Status::kInvalidArgument,
                "%s: max_rms_pixels %g must be finite and >= 0 (0: no limit)", function,
                out->max_rms_pixels);
  }
  return SSM_OK;
}

// The common start of the two image calls: the scene leased for its workers, the camera read
// and validated, the output checked. `scene_out` / `context_out` are valid on SSM_OK.
ssm_status begin_image(Lease* lease, ssm_scene* handle, const ssm_camera* camera,
                       const void* out_image, size_t count, ssm_xray_image_report* out_report,
                       const char* function, ssm::xray::Camera* kernel_camera,
                       ssm_context** context_out) {
  ssm_status status = lease->take(handle, Kind::kScene, Use::kExclusive, Use::kShared,
                                  ssm::abi::kQueryPool, function, "scene");
  if (status != SSM_OK) return status;
  const ssm_scene* scene = lease->object<ssm_scene>();
  ssm_context* context = ssm::abi::scene_context(scene);
  *context_out = context;
  if (out_report != nullptr) {
    status = ssm::abi::check_output_size(context, out_report, function, "out_report");
    if (status != SSM_OK) return status;
  }
  status = read_camera(context, camera, function, "camera", true, kernel_camera);
  if (status != SSM_OK) return status;
  if (out_image == nullptr) {
    return fail(context, Status::kNullArgument, "%s: the output image is NULL", function);
  }
  const size_t pixels = size_t{kernel_camera->width} * kernel_camera->height;
  if (count < pixels) {
    return fail(context, Status::kBufferTooSmall,
                "%s: the output holds %zu pixels, the %u x %u camera needs %zu", function, count,
                kernel_camera->width, kernel_camera->height, pixels);
  }
  return SSM_OK;
}

}  // namespace

extern "C" {

SSM_API ssm_status ssm_camera_default(ssm_camera* camera) {
  if (camera == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_camera_default: camera is NULL");
  }
  ssm::abi::clear_output(camera);
  camera->struct_size = sizeof(ssm_camera);
  to_c(ssm::xray::Camera{}, camera);
  return SSM_OK;
}

SSM_API ssm_status ssm_calibration_options_default(ssm_calibration_options* options) {
  if (options == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_calibration_options_default: options is NULL");
  }
  ssm::abi::clear_output(options);
  const ssm::xray::CalibrationOptions defaults;
  options->struct_size = sizeof(ssm_calibration_options);
  options->max_iterations = defaults.max_iterations;
  options->tolerance = defaults.tolerance;
  options->max_rms_pixels = defaults.max_rms_pixels;
  return SSM_OK;
}

SSM_API ssm_status ssm_camera_project(const ssm_context* handle, const ssm_camera* camera,
                                      const double* points, size_t count, double* out_pixels,
                                      size_t* out_behind) {
  const char* function = "ssm_camera_project";
  Lease lease;
  ssm_status status = lease.take(handle, Kind::kContext, Use::kShared, Use::kNone,
                                 ssm::abi::kNoPool, function, "context");
  if (status != SSM_OK) return status;
  const ssm_context* context = lease.context();
  ssm::xray::Camera kernel_camera;
  status = read_camera(context, camera, function, "camera", true, &kernel_camera);
  if (status != SSM_OK) return status;
  if (count > 0 && (points == nullptr || out_pixels == nullptr)) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", function,
                points == nullptr ? "points" : "out_pixels");
  }
  for (size_t i = 0; i < 3 * count; ++i) {
    if (!std::isfinite(points[i])) {
      return fail(context, Status::kNonFinite, "%s: point %zu has a non-finite coordinate (%g)",
                  function, i / 3, points[i]);
    }
  }
  size_t behind = 0;
  for (size_t i = 0; i < count; ++i) {
    if (!ssm::xray::project(kernel_camera, points + 3 * i, out_pixels + 2 * i)) {
      out_pixels[2 * i] = out_pixels[2 * i + 1] = std::numeric_limits<double>::quiet_NaN();
      ++behind;
    }
  }
  if (out_behind != nullptr) *out_behind = behind;
  return SSM_OK;
}

SSM_API ssm_status ssm_camera_calibrate(const ssm_context* handle, const double* points,
                                        const double* pixels, size_t count,
                                        const ssm_camera* detector,
                                        const ssm_calibration_options* options,
                                        ssm_camera* out_camera,
                                        ssm_calibration_report* out_report) {
  const char* function = "ssm_camera_calibrate";
  Lease lease;
  ssm_status status = lease.take(handle, Kind::kContext, Use::kShared, Use::kNone,
                                 ssm::abi::kNoPool, function, "context");
  if (status != SSM_OK) return status;
  const ssm_context* context = lease.context();
  if (points == nullptr || pixels == nullptr || out_camera == nullptr) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", function,
                points == nullptr   ? "points"
                : pixels == nullptr ? "pixels"
                                    : "out_camera");
  }
  status = ssm::abi::check_output_size(context, out_camera, function, "out_camera");
  if (status != SSM_OK) return status;
  if (out_report != nullptr) {
    status = ssm::abi::check_output_size(context, out_report, function, "out_report");
    if (status != SSM_OK) return status;
  }
  ssm::xray::Camera kernel_detector;
  status = read_camera(context, detector, function, "detector", false, &kernel_detector);
  if (status != SSM_OK) return status;
  ssm_calibration_options resolved;
  status = resolve_calibration_options(context, options, function, &resolved);
  if (status != SSM_OK) return status;
  ssm::xray::CalibrationOptions kernel_options;
  kernel_options.max_iterations = resolved.max_iterations;
  kernel_options.tolerance = resolved.tolerance;
  kernel_options.max_rms_pixels = resolved.max_rms_pixels;
  ssm::Diagnostics& sink = ssm::abi::error_sink(context);
  ssm::xray::Camera calibrated;
  ssm::xray::CalibrationReport report;
  const Status result = ssm::xray::calibrate_camera(points, pixels, count, kernel_detector,
                                                    kernel_options, &calibrated, &report, sink);
  if (result == Status::kOk || result == Status::kNotConverged) {
    if (out_report != nullptr) {
      ssm_calibration_report value;
      ssm::abi::clear_output(&value);
      value.struct_size = sizeof(value);
      value.dlt_rms_pixels = report.dlt_rms_pixels;
      value.rms_pixels = report.rms_pixels;
      value.max_error_pixels = report.max_error_pixels;
      value.skew = report.skew;
      value.iterations = report.iterations;
      ssm::abi::write_output(out_report, value);
    }
  }
  if (result != Status::kOk) {
    (void)sink.add_context("%s: ", function);
    return ssm::abi::to_c(result);
  }
  ssm_camera value;
  ssm::abi::clear_output(&value);
  value.struct_size = sizeof(value);
  to_c(calibrated, &value);
  ssm::abi::write_output(out_camera, value);
  return SSM_OK;
}

SSM_API ssm_status ssm_scene_thickness_image(ssm_scene* handle, const ssm_camera* camera,
                                             float* out_image, size_t count,
                                             ssm_xray_image_report* out_report) {
  const char* function = "ssm_scene_thickness_image";
  Lease lease;
  ssm::xray::Camera kernel_camera;
  ssm_context* context = nullptr;
  ssm_status status = begin_image(&lease, handle, camera, out_image, count, out_report, function,
                                  &kernel_camera, &context);
  if (status != SSM_OK) return status;
  const ssm::query::TriangleScene& scene = ssm::abi::triangle_scene(lease.object<ssm_scene>());
  if (!scene.closed()) {
    return fail(context, Status::kUnsupported,
                "%s: thickness needs a closed mesh; this one has %u boundary edges or is "
                "non-manifold / inconsistently oriented (ssm_scene_silhouette_image works on any "
                "mesh)",
                function, scene.boundary_edge_count());
  }
  ssm::xray::ThicknessImageReport report;
  const Status result =
      ssm::xray::thickness_image(scene, kernel_camera, out_image, count, &report, context->error);
  if (result != Status::kOk) {
    (void)context->error.add_context("%s: ", function);
    return ssm::abi::to_c(result);
  }
  if (out_report != nullptr) {
    ssm_xray_image_report value;
    ssm::abi::clear_output(&value);
    value.struct_size = sizeof(value);
    value.covered = report.covered;
    value.unresolved = report.unresolved;
    value.overflowed = report.overflowed;
    ssm::abi::write_output(out_report, value);
  }
  if (report.overflowed > 0) {
    return fail(context, Status::kBufferTooSmall,
                "%s: %zu rays crossed the surface more than max_hits_per_ray = %u times (their "
                "pixels are NaN); create the scene with a larger max_hits_per_ray",
                function, report.overflowed, scene.max_hits_per_ray());
  }
  return SSM_OK;
}

SSM_API ssm_status ssm_scene_silhouette_image(ssm_scene* handle, const ssm_camera* camera,
                                              uint8_t* out_mask, size_t count,
                                              ssm_xray_image_report* out_report) {
  const char* function = "ssm_scene_silhouette_image";
  Lease lease;
  ssm::xray::Camera kernel_camera;
  ssm_context* context = nullptr;
  ssm_status status = begin_image(&lease, handle, camera, out_mask, count, out_report, function,
                                  &kernel_camera, &context);
  if (status != SSM_OK) return status;
  const ssm::query::TriangleScene& scene = ssm::abi::triangle_scene(lease.object<ssm_scene>());
  size_t covered = 0;
  const Status result =
      ssm::xray::silhouette_image(scene, kernel_camera, out_mask, count, &covered, context->error);
  if (result != Status::kOk) {
    (void)context->error.add_context("%s: ", function);
    return ssm::abi::to_c(result);
  }
  if (out_report != nullptr) {
    ssm_xray_image_report value;
    ssm::abi::clear_output(&value);
    value.struct_size = sizeof(value);
    value.covered = covered;
    ssm::abi::write_output(out_report, value);
  }
  return SSM_OK;
}

}  // extern "C"
