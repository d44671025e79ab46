/* A C99 program against the public header: it proves the header is clean C99 (compiled with
 * -std=c99 -pedantic -Werror) and exercises the ABI from C, as device software would. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ssm/ssm.h"

static int failures = 0;

#define CHECK(cond)                                                            \
  do {                                                                         \
    if (!(cond)) {                                                             \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                              \
    }                                                                          \
  } while (0)

static int log_calls = 0;
static void on_log(void* user, ssm_log_level level, const char* message) {
  (void)level;
  (void)message;
  ++*(int*)user;
}

int main(void) {
  ssm_context_options options;
  size_t required = 0;
  void* block;
  ssm_context* context = NULL;
  ssm_memory_usage usage;
  uint32_t crc = 0;
  int status;
  ssm_camera camera;
  ssm_volume volume;
  ssm_drr_options drr_options;
  ssm_drr_report drr_report;
  ssm_xray_fit_options fit_options;
  float voxels[27];
  float drr[121];
  uint8_t edges[121];
  double canny_workspace[600];
  double distance_workspace[400];
  size_t distance_bytes = 0;
  float squared[121];
  ssm_contour_distance_report contour_report;
  size_t canny_bytes = 0;
  size_t edge_count = 0;
  int i;
  double point[3];
  double pixel[2];
  size_t behind = 1;

  CHECK(ssm_version() == SSM_VERSION_NUMBER);
  CHECK(strlen(ssm_version_string()) >= 5);
  for (status = 0; status < SSM_STATUS_COUNT; ++status) {
    CHECK(strncmp(ssm_status_name((ssm_status)status), "SSM_", 4) == 0);
    CHECK(strlen(ssm_status_str((ssm_status)status)) > 0);
  }
  CHECK(strcmp(ssm_status_name(SSM_STATUS_COUNT), "SSM_STATUS_UNKNOWN") == 0);

  CHECK(ssm_context_options_default(&options) == SSM_OK);
  options.arena_bytes = 1 << 20;
  options.log_callback = on_log;
  options.log_user = &log_calls;
  options.log_level = SSM_LOG_DEBUG;
  CHECK(ssm_context_memory_required(&options, &required) == SSM_OK);
  CHECK(required > options.arena_bytes);

  block = malloc(required);
  CHECK(block != NULL);
  CHECK(ssm_context_create(block, required - 1, &options, &context) == SSM_ERROR_BUFFER_TOO_SMALL);
  CHECK(context == NULL);
  CHECK(strstr(ssm_last_error(NULL), "smaller than") != NULL);
  CHECK(ssm_context_create(block, required, &options, &context) == SSM_OK);
  CHECK(context != NULL);
  CHECK(log_calls >= 1);
  CHECK(strcmp(ssm_last_error(context), "") == 0);

  usage.struct_size = sizeof usage;
  CHECK(ssm_context_memory_usage(context, &usage) == SSM_OK);
  CHECK(usage.arena_capacity == options.arena_bytes);
  CHECK(usage.block_bytes == required);

  CHECK(ssm_crc32c("123456789", 9, 0, &crc) == SSM_OK);
  CHECK(crc == 0xE3069283u);

  /* X-ray camera from C: a point on the central ray lands on the principal pixel. */
  CHECK(ssm_camera_default(&camera) == SSM_OK);
  CHECK(camera.struct_size == sizeof camera);
  camera.source[2] = -10;
  camera.detector_origin[0] = camera.detector_origin[1] = -5;
  camera.detector_origin[2] = 10;
  camera.width = camera.height = 11;
  point[0] = point[1] = 0;
  point[2] = 3;
  CHECK(ssm_camera_project(context, &camera, point, 1, pixel, &behind) == SSM_OK);
  CHECK(behind == 0 && pixel[0] > 4.999999 && pixel[0] < 5.000001 && pixel[1] > 4.999999 &&
        pixel[1] < 5.000001);
  camera.width = 0;
  CHECK(ssm_camera_project(context, &camera, point, 1, pixel, &behind) ==
        SSM_ERROR_INVALID_ARGUMENT);
  CHECK(strstr(ssm_last_error(context), "ssm_camera_project") != NULL);

  /* A DRR from C: a 3 x 3 x 3 volume of mu 0.1, the ray along z through its centre line. */
  for (i = 0; i < 27; ++i) voxels[i] = 0.1f;
  volume.struct_size = sizeof volume;
  volume.values = voxels;
  for (i = 0; i < 3; ++i) {
    volume.size[i] = 3;
    volume.spacing[i] = 1;
    volume.origin[i] = 0;
  }
  for (i = 0; i < 9; ++i) volume.axes[i] = (i % 4 == 0) ? 1 : 0;
  CHECK(ssm_camera_default(&camera) == SSM_OK);
  camera.source[0] = camera.source[1] = 1;
  camera.source[2] = -10;
  camera.detector_origin[0] = camera.detector_origin[1] = 0.5;
  camera.detector_origin[2] = 10;
  camera.pixel_size[0] = camera.pixel_size[1] = 0.1;
  camera.width = camera.height = 11;
  CHECK(ssm_drr_options_default(&drr_options) == SSM_OK);
  drr_report.struct_size = sizeof drr_report;
  CHECK(ssm_volume_drr(context, &volume, &camera, &drr_options, drr, 121, &drr_report) == SSM_OK);
  CHECK(drr[5 * 11 + 5] > 0.1999f && drr[5 * 11 + 5] < 0.2001f);
  CHECK(drr_report.covered > 0);
  /* Its Canny edges, and the fit options (a fit needs a model: abi_xray_fit_test.cpp). */
  CHECK(ssm_canny_workspace_bytes(11, 11, &canny_bytes) == SSM_OK);
  CHECK(canny_bytes <= sizeof canny_workspace);
  CHECK(ssm_canny_edges(context, drr, 11, 11, NULL, canny_workspace, sizeof canny_workspace, edges,
                        121, NULL, 0, &edge_count, NULL) == SSM_OK);
  /* The distance transform of the edge map and the contour distance of a mask to itself. */
  CHECK(ssm_distance_transform_workspace_bytes(11, 11, &distance_bytes) == SSM_OK);
  CHECK(distance_bytes <= sizeof distance_workspace);
  CHECK(ssm_distance_transform(context, edges, 11, 11, distance_workspace,
                               sizeof distance_workspace, squared, 121, NULL) == SSM_OK);
  for (i = 0; i < 121; ++i) CHECK(edges[i] == 0 || squared[i] == 0.0f);
  contour_report.struct_size = sizeof contour_report;
  CHECK(ssm_contour_distance(context, edges, edges, 11, 11, distance_workspace,
                             sizeof distance_workspace, NULL, NULL, 0, &contour_report) == SSM_OK);
  CHECK(contour_report.d == 0.0);
  CHECK(ssm_xray_fit_options_default(&fit_options) == SSM_OK);
  CHECK(fit_options.modes == 8 && fit_options.fit_intrinsics == 0);
  CHECK(ssm_xray_fit_workspace_bytes(NULL, &camera, 1, &fit_options, &canny_bytes) ==
        SSM_ERROR_NULL_ARGUMENT);

  CHECK(ssm_context_destroy(context) == SSM_OK);
  CHECK(ssm_context_destroy(context) == SSM_ERROR_INVALID_HANDLE);
  CHECK(strstr(ssm_last_error(NULL), "destroyed") != NULL);
  free(block);

  if (failures != 0) {
    fprintf(stderr, "abi_c_test: %d check(s) failed\n", failures);
    return 1;
  }
  printf("abi_c_test: all checks passed\n");
  return 0;
}
