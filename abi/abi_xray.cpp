// X-ray projections behind the C ABI (src/xray): the camera is converted and validated, then
// the kernel functions run on caller buffers; nothing is allocated.
#include <cmath>
#include <cstddef>
#include <limits>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <span>

#include "abi/abi_handles.h"
#include "abi/abi_internal.h"
#include "query/triangle_scene.h"
#include "xray/camera.h"
#include "xray/canny.h"
#include "xray/drr.h"
#include "xray/image_features.h"
#include "xray/thickness_image.h"
#include "xray_fit/projection_fit.h"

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

ssm_status resolve_drr_options(const ssm_context* context, const ssm_drr_options* given,
                               const char* function, ssm_drr_options* out) {
  (void)ssm_drr_options_default(out);
  if (given == nullptr) return SSM_OK;
  const ssm_status status =
      ssm::abi::read_options(context, given, sizeof(ssm_drr_options), function, out);
  if (status != SSM_OK) return status;
  if (out->values > SSM_VOLUME_HOUNSFIELD) {
    return fail(context, Status::kInvalidArgument,
                "%s: values %u is neither SSM_VOLUME_ATTENUATION nor SSM_VOLUME_HOUNSFIELD",
                function, out->values);
  }
  if (!std::isfinite(out->i0) || out->i0 < 0) {
    return fail(context, Status::kInvalidArgument, "%s: i0 %g must be finite and >= 0", function,
                out->i0);
  }
  return SSM_OK;
}

ssm_status resolve_canny_options(const ssm_context* context, const ssm_canny_options* given,
                                 const char* function, ssm_canny_options* out) {
  (void)ssm_canny_options_default(out);
  if (given == nullptr) return SSM_OK;
  const ssm_status status =
      ssm::abi::read_options(context, given, sizeof(ssm_canny_options), function, out);
  if (status != SSM_OK) return status;
  if (out->relative > 1) {
    return fail(context, Status::kInvalidArgument, "%s: option relative is %u (must be 0 or 1)",
                function, out->relative);
  }
  if (out->gap > 64) {
    return fail(context, Status::kInvalidArgument, "%s: gap %u is above 64 pixels", function,
                out->gap);
  }
  return SSM_OK;
}

ssm_status resolve_fit_options(const ssm_context* context, const ssm_xray_fit_options* given,
                               const char* function, ssm::xray::ProjectionFitOptions* out) {
  ssm_xray_fit_options options;
  (void)ssm_xray_fit_options_default(&options);
  if (given != nullptr) {
    const ssm_status status =
        ssm::abi::read_options(context, given, sizeof(ssm_xray_fit_options), function, &options);
    if (status != SSM_OK) return status;
  }
  if (options.fit_pose > 1 || options.fit_intrinsics > 1) {
    return fail(context, Status::kInvalidArgument, "%s: option %s is %u (must be 0 or 1)", function,
                options.fit_pose > 1 ? "fit_pose" : "fit_intrinsics",
                options.fit_pose > 1 ? options.fit_pose : options.fit_intrinsics);
  }
  if (options.max_iterations_per_level > 10000) {
    return fail(context, Status::kInvalidArgument, "%s: max_iterations_per_level %u is above 10000",
                function, options.max_iterations_per_level);
  }
  out->modes = options.modes;
  out->levels = options.levels;
  out->max_iterations_per_level = options.max_iterations_per_level;
  out->start_interval = options.start_interval;
  out->min_interval = options.min_interval;
  out->max_mahalanobis = options.max_mahalanobis;
  out->fit_pose = options.fit_pose != 0;
  out->pose_translation_mm = options.pose_translation_mm;
  out->pose_rotation_rad = options.pose_rotation_rad;
  out->fit_intrinsics = options.fit_intrinsics != 0;
  out->intrinsic_distance_mm = options.intrinsic_distance_mm;
  out->intrinsic_principal_px = options.intrinsic_principal_px;
  return SSM_OK;
}

// The fit's common start: the model leased shared, the cameras read, the options resolved and
// the kernel's checks run (workspace_bytes).
ssm_status begin_fit(Lease* lease, const ssm_model* handle, const ssm_camera* cameras,
                     size_t view_count, const ssm_xray_fit_options* options, const char* function,
                     ssm::xray::Camera* kernel_cameras, ssm::xray::ProjectionFitOptions* resolved,
                     size_t* bytes, const ssm_context** context_out) {
  ssm_status status = lease->take(handle, Kind::kModel, Use::kShared, Use::kShared,
                                  ssm::abi::kNoPool, function, "model");
  if (status != SSM_OK) return status;
  const ssm_model* model = lease->object<ssm_model>();
  const ssm_context* context = ssm::abi::model_context(model);
  *context_out = context;
  if (view_count == 0 || view_count > SSM_XRAY_MAX_VIEWS) {
    return fail(context, Status::kInvalidArgument, "%s: view_count %zu (give 1 to %u)", function,
                view_count, SSM_XRAY_MAX_VIEWS);
  }
  if (cameras == nullptr) {
    return fail(context, Status::kNullArgument, "%s: cameras is NULL", function);
  }
  for (size_t v = 0; v < view_count; ++v) {
    char name[32];
    std::snprintf(name, sizeof name, "cameras[%zu]", v);
    status = read_camera(context, &cameras[v], function, name, true, &kernel_cameras[v]);
    if (status != SSM_OK) return status;
  }
  status = resolve_fit_options(context, options, function, resolved);
  if (status != SSM_OK) return status;
  ssm::Diagnostics& sink = ssm::abi::error_sink(context);
  const Status result = ssm::xray::ProjectionFitter::workspace_bytes(
      ssm::abi::model_view(model), kernel_cameras, static_cast<uint32_t>(view_count), *resolved,
      bytes, sink);
  if (result != Status::kOk) {
    (void)sink.add_context("%s: ", function);
    return ssm::abi::to_c(result);
  }
  return SSM_OK;
}

// Fills the fitter's full-resolution target of view v from the caller's image.
ssm_status read_target(const ssm_context* context, const ssm_xray_target& target, size_t v,
                       const ssm::xray::Camera& camera, const char* function,
                       ssm::xray::ProjectionFitter* fitter) {
  const size_t n = size_t{camera.width} * camera.height;
  if (target.pixels == nullptr) {
    return fail(context, Status::kNullArgument, "%s: targets[%zu].pixels is NULL", function, v);
  }
  if (target.pixel_count < n) {
    return fail(context, Status::kBufferTooSmall,
                "%s: targets[%zu] holds %zu pixels, its %u x %u camera needs %zu", function, v,
                target.pixel_count, camera.width, camera.height, n);
  }
  uint8_t* mask = fitter->target(static_cast<uint32_t>(v));
  if (target.kind == SSM_XRAY_SILHOUETTE) {
    const uint8_t* pixels = static_cast<const uint8_t*>(target.pixels);
    for (size_t i = 0; i < n; ++i) mask[i] = pixels[i] != 0 ? 1 : 0;
  } else if (target.kind == SSM_XRAY_THICKNESS) {
    const float* pixels = static_cast<const float*>(target.pixels);
    for (size_t i = 0; i < n; ++i) {
      if (std::isnan(pixels[i])) {
        return fail(context, Status::kNonFinite,
                    "%s: targets[%zu] thickness pixel (%zu, %zu) is NaN", function, v,
                    i % camera.width, i / camera.width);
      }
      mask[i] = pixels[i] > 0 ? 1 : 0;
    }
  } else if (target.kind == SSM_XRAY_EDGES) {
    if (target.edge_gap > 64) {
      return fail(context, Status::kInvalidArgument, "%s: targets[%zu].edge_gap %u is above 64",
                  function, v, target.edge_gap);
    }
    const uint8_t* pixels = static_cast<const uint8_t*>(target.pixels);
    uint8_t* edges = fitter->scratch_mask();  // enclosed_region wants 0 / 1 edges
    for (size_t i = 0; i < n; ++i) edges[i] = pixels[i] != 0 ? 1 : 0;
    (void)ssm::xray::enclosed_region(edges, camera.width, camera.height, target.edge_gap,
                                     fitter->scratch_stack(), mask);
  } else {
    return fail(context, Status::kInvalidArgument,
                "%s: targets[%zu].kind %u is not SSM_XRAY_SILHOUETTE, _THICKNESS or _EDGES",
                function, v, target.kind);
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

SSM_API ssm_status ssm_drr_options_default(ssm_drr_options* options) {
  if (options == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_drr_options_default: options is NULL");
  }
  ssm::abi::clear_output(options);
  const ssm::xray::DrrOptions defaults;
  options->struct_size = sizeof(ssm_drr_options);
  options->values = static_cast<uint32_t>(defaults.values);
  options->scale = defaults.scale;
  options->mu_water = defaults.mu_water;
  options->step = defaults.step;
  options->i0 = 0;
  return SSM_OK;
}

SSM_API ssm_status ssm_volume_drr(const ssm_context* handle, const ssm_volume* volume,
                                  const ssm_camera* camera, const ssm_drr_options* options,
                                  float* out_image, size_t count, ssm_drr_report* out_report) {
  const char* function = "ssm_volume_drr";
  Lease lease;
  ssm_status status = lease.take(handle, Kind::kContext, Use::kShared, Use::kNone,
                                 ssm::abi::kNoPool, function, "context");
  if (status != SSM_OK) return status;
  const ssm_context* context = lease.context();
  if (volume == nullptr || out_image == nullptr) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", function,
                volume == nullptr ? "volume" : "out_image");
  }
  if (volume->struct_size != sizeof(ssm_volume)) {
    return fail(context, Status::kVersionMismatch,
                "%s: volume->struct_size is %zu, this ssmkit's ssm_volume has %zu bytes", function,
                volume->struct_size, sizeof(ssm_volume));
  }
  if (out_report != nullptr) {
    status = ssm::abi::check_output_size(context, out_report, function, "out_report");
    if (status != SSM_OK) return status;
  }
  ssm::xray::Camera kernel_camera;
  status = read_camera(context, camera, function, "camera", true, &kernel_camera);
  if (status != SSM_OK) return status;
  ssm_drr_options resolved;
  status = resolve_drr_options(context, options, function, &resolved);
  if (status != SSM_OK) return status;
  ssm::xray::VolumeView view;
  view.values = volume->values;
  for (int a = 0; a < 3; ++a) {
    view.size[a] = volume->size[a];
    view.spacing[a] = volume->spacing[a];
    view.origin[a] = volume->origin[a];
    for (int k = 0; k < 3; ++k) view.axis[a][k] = volume->axes[3 * a + k];
  }
  ssm::xray::DrrOptions kernel_options;
  kernel_options.values = static_cast<ssm::xray::VolumeValues>(resolved.values);
  kernel_options.scale = resolved.scale;
  kernel_options.mu_water = resolved.mu_water;
  kernel_options.step = resolved.step;
  ssm::Diagnostics& sink = ssm::abi::error_sink(context);
  ssm::xray::DrrReport report;
  const Status result = ssm::xray::drr_line_integrals(view, kernel_camera, kernel_options,
                                                      out_image, count, nullptr, &report, sink);
  if (result != Status::kOk) {
    (void)sink.add_context("%s: ", function);
    return ssm::abi::to_c(result);
  }
  if (resolved.i0 > 0) {
    ssm::xray::drr_intensity(out_image, size_t{kernel_camera.width} * kernel_camera.height,
                             resolved.i0, out_image);
  }
  if (out_report != nullptr) {
    ssm_drr_report value;
    ssm::abi::clear_output(&value);
    value.struct_size = sizeof(value);
    value.covered = report.covered;
    value.max_line_integral = report.max_line_integral;
    ssm::abi::write_output(out_report, value);
  }
  return SSM_OK;
}

SSM_API ssm_status ssm_canny_options_default(ssm_canny_options* options) {
  if (options == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_canny_options_default: options is NULL");
  }
  ssm::abi::clear_output(options);
  const ssm::xray::CannyOptions defaults;
  options->struct_size = sizeof(ssm_canny_options);
  options->sigma = defaults.sigma;
  options->low = defaults.low;
  options->high = defaults.high;
  options->relative = defaults.relative ? 1 : 0;
  options->gap = 0;
  return SSM_OK;
}

SSM_API ssm_status ssm_canny_workspace_bytes(uint32_t width, uint32_t height, size_t* out_bytes) {
  if (out_bytes == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_canny_workspace_bytes: out_bytes is NULL");
  }
  if (width == 0 || height == 0) {
    return fail(nullptr, Status::kInvalidArgument,
                "ssm_canny_workspace_bytes: the image is %u x %u", width, height);
  }
  const size_t n = size_t{width} * height;
  *out_bytes = ssm::xray::canny_scratch_floats(width, height) * sizeof(float) +
               n * sizeof(uint32_t) + 2 * alignof(std::max_align_t);
  return SSM_OK;
}

SSM_API ssm_status ssm_canny_edges(const ssm_context* handle, const float* image, uint32_t width,
                                   uint32_t height, const ssm_canny_options* options,
                                   void* workspace, size_t workspace_bytes, uint8_t* out_edges,
                                   size_t edge_count, uint8_t* out_region, size_t region_count,
                                   size_t* out_edge_count, size_t* out_region_count) {
  const char* function = "ssm_canny_edges";
  Lease lease;
  ssm_status status = lease.take(handle, Kind::kContext, Use::kShared, Use::kNone,
                                 ssm::abi::kNoPool, function, "context");
  if (status != SSM_OK) return status;
  const ssm_context* context = lease.context();
  if (image == nullptr || workspace == nullptr || out_edges == nullptr) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", function,
                image == nullptr       ? "image"
                : workspace == nullptr ? "workspace"
                                       : "out_edges");
  }
  size_t needed = 0;
  if (ssm_canny_workspace_bytes(width, height, &needed) != SSM_OK) {
    return fail(context, Status::kInvalidArgument, "%s: the image is %u x %u", function, width,
                height);
  }
  const size_t n = size_t{width} * height;
  if (workspace_bytes < needed) {
    return fail(context, Status::kBufferTooSmall,
                "%s: the workspace holds %zu bytes, a %u x %u image needs %zu", function,
                workspace_bytes, width, height, needed);
  }
  if (edge_count < n || (out_region != nullptr && region_count < n)) {
    return fail(context, Status::kBufferTooSmall, "%s: %s holds %zu pixels, the image has %zu",
                function, edge_count < n ? "out_edges" : "out_region",
                edge_count < n ? edge_count : region_count, n);
  }
  ssm_canny_options resolved;
  status = resolve_canny_options(context, options, function, &resolved);
  if (status != SSM_OK) return status;
  ssm::Arena arena(workspace, workspace_bytes);
  const size_t floats = ssm::xray::canny_scratch_floats(width, height);
  std::span<float> scratch;
  std::span<uint32_t> stack;
  if (arena.allocate_array(floats, &scratch) != Status::kOk ||
      arena.allocate_array(n, &stack) != Status::kOk) {
    return fail(context, Status::kInternal, "%s: the workspace layout did not fit", function);
  }
  ssm::xray::CannyOptions kernel_options;
  kernel_options.sigma = resolved.sigma;
  kernel_options.low = resolved.low;
  kernel_options.high = resolved.high;
  kernel_options.relative = resolved.relative != 0;
  ssm::Diagnostics& sink = ssm::abi::error_sink(context);
  size_t edges = 0;
  const Status result =
      ssm::xray::canny_edges(image, width, height, kernel_options, scratch.data(), scratch.size(),
                             stack.data(), stack.size(), out_edges, &edges, sink);
  if (result != Status::kOk) {
    (void)sink.add_context("%s: ", function);
    return ssm::abi::to_c(result);
  }
  size_t region = 0;
  if (out_region != nullptr) {
    region = ssm::xray::enclosed_region(out_edges, width, height, resolved.gap, stack.data(),
                                        out_region);
  }
  if (out_edge_count != nullptr) *out_edge_count = edges;
  if (out_region_count != nullptr) *out_region_count = region;
  return SSM_OK;
}

namespace {

// Squared distances up to (2896 - 1)^2 + (2896 - 1)^2 < 2^24 are exact in float.
constexpr uint32_t kMaxDistanceImageSide = 2896;

// The workspace of the distance functions: the transform's scratch doubles, then two contour
// masks and two distance images (ssm_contour_distance; ssm_distance_transform uses the first).
struct DistanceWorkspace {
  std::span<double> scratch;
  std::span<uint8_t> contours;
  std::span<float> distances;
};

ssm_status distance_image_size(const ssm_context* context, uint32_t width, uint32_t height,
                               const char* function) {
  if (width == 0 || height == 0 || width > kMaxDistanceImageSide ||
      height > kMaxDistanceImageSide) {
    return fail(context, Status::kInvalidArgument,
                "%s: the image is %u x %u pixels (1 to %u a side: squared distances stay exact "
                "in float)",
                function, width, height, kMaxDistanceImageSide);
  }
  return SSM_OK;
}

size_t distance_workspace_bytes(uint32_t width, uint32_t height) {
  const size_t n = size_t{width} * height;
  return ssm::xray::distance_transform_scratch(width, height) * sizeof(double) +
         2 * n * sizeof(uint8_t) + 2 * n * sizeof(float) + 3 * alignof(std::max_align_t);
}

ssm_status lay_out_distance_workspace(const ssm_context* context, uint32_t width, uint32_t height,
                                      void* workspace, size_t workspace_bytes, const char* function,
                                      DistanceWorkspace* out) {
  const size_t needed = distance_workspace_bytes(width, height);
  if (workspace_bytes < needed) {
    return fail(context, Status::kBufferTooSmall,
                "%s: the workspace holds %zu bytes, a %u x %u image needs %zu", function,
                workspace_bytes, width, height, needed);
  }
  const size_t n = size_t{width} * height;
  ssm::Arena arena(workspace, workspace_bytes);
  if (arena.allocate_array(ssm::xray::distance_transform_scratch(width, height), &out->scratch) !=
          Status::kOk ||
      arena.allocate_array(2 * n, &out->contours) != Status::kOk ||
      arena.allocate_array(2 * n, &out->distances) != Status::kOk) {
    return fail(context, Status::kInternal, "%s: the workspace layout did not fit", function);
  }
  return SSM_OK;
}

}  // namespace

SSM_API ssm_status ssm_distance_transform_workspace_bytes(uint32_t width, uint32_t height,
                                                          size_t* out_bytes) {
  const char* function = "ssm_distance_transform_workspace_bytes";
  if (out_bytes == nullptr) {
    return fail(nullptr, Status::kNullArgument, "%s: out_bytes is NULL", function);
  }
  const ssm_status status = distance_image_size(nullptr, width, height, function);
  if (status != SSM_OK) return status;
  *out_bytes = distance_workspace_bytes(width, height);
  return SSM_OK;
}

SSM_API ssm_status ssm_distance_transform(const ssm_context* handle, const uint8_t* features,
                                          uint32_t width, uint32_t height, void* workspace,
                                          size_t workspace_bytes, float* out_squared_distance,
                                          size_t count, size_t* out_feature_count) {
  const char* function = "ssm_distance_transform";
  Lease lease;
  ssm_status status = lease.take(handle, Kind::kContext, Use::kShared, Use::kNone,
                                 ssm::abi::kNoPool, function, "context");
  if (status != SSM_OK) return status;
  const ssm_context* context = lease.context();
  if (features == nullptr || workspace == nullptr || out_squared_distance == nullptr) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", function,
                features == nullptr    ? "features"
                : workspace == nullptr ? "workspace"
                                       : "out_squared_distance");
  }
  status = distance_image_size(context, width, height, function);
  if (status != SSM_OK) return status;
  const size_t n = size_t{width} * height;
  if (count < n) {
    return fail(context, Status::kBufferTooSmall,
                "%s: out_squared_distance holds %zu floats, the image has %zu pixels", function,
                count, n);
  }
  DistanceWorkspace space;
  status = lay_out_distance_workspace(context, width, height, workspace, workspace_bytes, function,
                                      &space);
  if (status != SSM_OK) return status;
  ssm::Diagnostics& sink = ssm::abi::error_sink(context);
  const Status result =
      ssm::xray::squared_distance_transform(features, width, height, out_squared_distance,
                                            space.scratch.data(), space.scratch.size(), sink);
  if (result != Status::kOk) {
    (void)sink.add_context("%s: ", function);
    return ssm::abi::to_c(result);
  }
  if (out_feature_count != nullptr) {
    size_t features_found = 0;
    for (size_t i = 0; i < n; ++i) features_found += features[i] != 0 ? 1 : 0;
    *out_feature_count = features_found;
  }
  return SSM_OK;
}

SSM_API ssm_status ssm_contour_distance(const ssm_context* handle, const uint8_t* mask_a,
                                        const uint8_t* mask_b, uint32_t width, uint32_t height,
                                        void* workspace, size_t workspace_bytes,
                                        float* out_distance_a, float* out_distance_b, size_t count,
                                        ssm_contour_distance_report* out_report) {
  const char* function = "ssm_contour_distance";
  Lease lease;
  ssm_status status = lease.take(handle, Kind::kContext, Use::kShared, Use::kNone,
                                 ssm::abi::kNoPool, function, "context");
  if (status != SSM_OK) return status;
  const ssm_context* context = lease.context();
  if (mask_a == nullptr || mask_b == nullptr || workspace == nullptr || out_report == nullptr) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", function,
                mask_a == nullptr      ? "mask_a"
                : mask_b == nullptr    ? "mask_b"
                : workspace == nullptr ? "workspace"
                                       : "out_report");
  }
  status = ssm::abi::check_output_size(context, out_report, function, "out_report");
  if (status != SSM_OK) return status;
  status = distance_image_size(context, width, height, function);
  if (status != SSM_OK) return status;
  const size_t n = size_t{width} * height;
  if ((out_distance_a != nullptr || out_distance_b != nullptr) && count < n) {
    return fail(context, Status::kBufferTooSmall,
                "%s: the distance images hold %zu floats, the image has %zu pixels", function,
                count, n);
  }
  DistanceWorkspace space;
  status = lay_out_distance_workspace(context, width, height, workspace, workspace_bytes, function,
                                      &space);
  if (status != SSM_OK) return status;
  ssm::xray::ContourBuffers buffers;
  buffers.contour_a = space.contours.data();
  buffers.contour_b = space.contours.data() + n;
  buffers.distance_a = space.distances.data();
  buffers.distance_b = space.distances.data() + n;
  buffers.scratch = space.scratch.data();
  buffers.scratch_count = space.scratch.size();
  ssm::Diagnostics& sink = ssm::abi::error_sink(context);
  ssm::xray::ContourDistance distance;
  const Status result =
      ssm::xray::contour_distance(mask_a, mask_b, width, height, buffers, &distance, sink);
  if (result != Status::kOk) {
    (void)sink.add_context("%s: ", function);
    return ssm::abi::to_c(result);
  }
  // With an empty contour the kernel computes no distance image: that image is +inf.
  const float inf = std::numeric_limits<float>::infinity();
  if (distance.pixels_a == 0) std::fill_n(buffers.distance_a, n, inf);
  if (distance.pixels_b == 0) std::fill_n(buffers.distance_b, n, inf);
  if (distance.pixels_a == 0 || distance.pixels_b == 0) {
    // The kernel skipped both transforms; the non-empty contour's image is still wanted.
    if (distance.pixels_a != 0) {
      const Status again = ssm::xray::squared_distance_transform(
          buffers.contour_a, width, height, buffers.distance_a, buffers.scratch,
          buffers.scratch_count, sink);
      if (again != Status::kOk) return ssm::abi::to_c(again);
    }
    if (distance.pixels_b != 0) {
      const Status again = ssm::xray::squared_distance_transform(
          buffers.contour_b, width, height, buffers.distance_b, buffers.scratch,
          buffers.scratch_count, sink);
      if (again != Status::kOk) return ssm::abi::to_c(again);
    }
  }
  if (out_distance_a != nullptr) std::copy_n(buffers.distance_a, n, out_distance_a);
  if (out_distance_b != nullptr) std::copy_n(buffers.distance_b, n, out_distance_b);
  ssm_contour_distance_report value;
  ssm::abi::clear_output(&value);
  value.struct_size = sizeof value;
  value.d = distance.d;
  value.rms_px = distance.rms;
  value.hausdorff_px = distance.max;
  value.contour_pixels_a = distance.pixels_a;
  value.contour_pixels_b = distance.pixels_b;
  ssm::abi::write_output(out_report, value);
  return SSM_OK;
}

SSM_API ssm_status ssm_xray_fit_options_default(ssm_xray_fit_options* options) {
  if (options == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_xray_fit_options_default: options is NULL");
  }
  ssm::abi::clear_output(options);
  const ssm::xray::ProjectionFitOptions defaults;
  options->struct_size = sizeof(ssm_xray_fit_options);
  options->modes = defaults.modes;
  options->levels = defaults.levels;
  options->max_iterations_per_level = defaults.max_iterations_per_level;
  options->start_interval = defaults.start_interval;
  options->min_interval = defaults.min_interval;
  options->max_mahalanobis = defaults.max_mahalanobis;
  options->fit_pose = defaults.fit_pose ? 1 : 0;
  options->pose_translation_mm = defaults.pose_translation_mm;
  options->pose_rotation_rad = defaults.pose_rotation_rad;
  options->fit_intrinsics = defaults.fit_intrinsics ? 1 : 0;
  options->intrinsic_distance_mm = defaults.intrinsic_distance_mm;
  options->intrinsic_principal_px = defaults.intrinsic_principal_px;
  return SSM_OK;
}

SSM_API ssm_status ssm_xray_fit_workspace_bytes(const ssm_model* handle, const ssm_camera* cameras,
                                                size_t view_count,
                                                const ssm_xray_fit_options* options,
                                                size_t* out_bytes) {
  const char* function = "ssm_xray_fit_workspace_bytes";
  Lease lease;
  ssm::xray::Camera kernel_cameras[SSM_XRAY_MAX_VIEWS];
  ssm::xray::ProjectionFitOptions resolved;
  size_t bytes = 0;
  const ssm_context* context = nullptr;
  const ssm_status status = begin_fit(&lease, handle, cameras, view_count, options, function,
                                      kernel_cameras, &resolved, &bytes, &context);
  if (status != SSM_OK) return status;
  if (out_bytes == nullptr) {
    return fail(context, Status::kNullArgument, "%s: out_bytes is NULL", function);
  }
  *out_bytes = bytes;
  return SSM_OK;
}

SSM_API ssm_status ssm_xray_fit(const ssm_model* handle, const ssm_camera* cameras,
                                const ssm_xray_target* targets, size_t view_count,
                                const ssm_similarity* transform, const float* start,
                                size_t start_count, const ssm_xray_fit_options* options,
                                void* workspace, size_t workspace_bytes, float* out_weights,
                                size_t weight_count, float* out_vertices, size_t vertex_float_count,
                                ssm_xray_fit_result* out_result) {
  const char* function = "ssm_xray_fit";
  Lease lease;
  ssm::xray::Camera kernel_cameras[SSM_XRAY_MAX_VIEWS];
  ssm::xray::ProjectionFitOptions resolved;
  size_t bytes = 0;
  const ssm_context* context = nullptr;
  ssm_status status = begin_fit(&lease, handle, cameras, view_count, options, function,
                                kernel_cameras, &resolved, &bytes, &context);
  if (status != SSM_OK) return status;
  const ssm::model::ModelView& view = ssm::abi::model_view(lease.object<ssm_model>());
  if (targets == nullptr || workspace == nullptr) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", function,
                targets == nullptr ? "targets" : "workspace");
  }
  if (start == nullptr && start_count > 0) {
    return fail(context, Status::kNullArgument, "%s: start is NULL but start_count is %zu",
                function, start_count);
  }
  if (resolved.modes > 0 && (out_weights == nullptr || weight_count < resolved.modes)) {
    return fail(context, out_weights == nullptr ? Status::kNullArgument : Status::kBufferTooSmall,
                "%s: out_weights %s, %u modes are fitted", function,
                out_weights == nullptr ? "is NULL" : "is too small", resolved.modes);
  }
  const size_t vertex_floats = 3 * size_t{view.point_count};
  if (out_vertices != nullptr && vertex_float_count < vertex_floats) {
    return fail(context, Status::kBufferTooSmall,
                "%s: out_vertices holds %zu floats, the model's instance has %zu", function,
                vertex_float_count, vertex_floats);
  }
  if (out_result != nullptr) {
    status = ssm::abi::check_output_size(context, out_result, function, "out_result");
    if (status != SSM_OK) return status;
  }
  ssm::model::Similarity similarity;
  status = ssm::abi::to_similarity(context, transform, function, &similarity);
  if (status != SSM_OK) return status;
  ssm::Diagnostics& sink = ssm::abi::error_sink(context);
  ssm::xray::ProjectionFitter fitter;
  const uint32_t count = static_cast<uint32_t>(view_count);
  Status result =
      fitter.init(view, kernel_cameras, count, resolved, workspace, workspace_bytes, sink);
  if (result != Status::kOk) {
    (void)sink.add_context("%s: ", function);
    return ssm::abi::to_c(result);
  }
  for (size_t v = 0; v < view_count; ++v) {
    status = read_target(context, targets[v], v, kernel_cameras[v], function, &fitter);
    if (status != SSM_OK) return status;
  }
  ssm::xray::ProjectionFitResult fitted;
  // fit() writes the weights only when it succeeds.
  result = fitter.fit(similarity, std::span<const float>(start, start_count), out_weights, &fitted,
                      sink);
  if (result != Status::kOk) {
    (void)sink.add_context("%s: ", function);
    return ssm::abi::to_c(result);
  }
  if (out_vertices != nullptr) {
    result = ssm::model::model_instance(view, std::span<const float>(out_weights, resolved.modes),
                                        fitted.transform,
                                        std::span<float>(out_vertices, vertex_floats), sink);
    if (result != Status::kOk) {
      (void)sink.add_context("%s: the fitted instance: ", function);
      return ssm::abi::to_c(result);
    }
  }
  if (out_result != nullptr) {
    ssm_xray_fit_result value;
    ssm::abi::clear_output(&value);
    value.struct_size = sizeof(value);
    ssm::abi::from_similarity(fitted.transform, &value.transform);
    for (int k = 0; k < 6; ++k) value.pose[k] = fitted.pose[k];
    for (size_t v = 0; v < view_count; ++v) {
      for (int k = 0; k < 3; ++k) value.intrinsics[v][k] = fitted.intrinsics[v][k];
      value.cameras[v].struct_size = sizeof(ssm_camera);
      to_c(fitted.cameras[v], &value.cameras[v]);
    }
    value.start_rms_px = fitted.start_rms;
    value.end_rms_px = fitted.end_rms;
    value.contour_distance_px2 = fitted.contour_distance;
    value.mahalanobis = fitted.mahalanobis;
    value.view_count = count;
    value.evaluations = fitted.evaluations;
    value.iterations = fitted.iterations;
    value.converged = fitted.converged ? 1 : 0;
    ssm::abi::write_output(out_result, value);
  }
  return SSM_OK;
}

}  // extern "C"
