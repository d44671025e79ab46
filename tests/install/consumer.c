/* A program built against an installed ssmkit only (pkg-config or find_package): it opens the
 * installed default model and computes a cranial template from three caliper measurements, as
 * device software would. Usage: consumer MODEL.ssm. Prints "vertices N mahalanobis M". */
#define _POSIX_C_SOURCE 200112L /* posix_memalign */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ssm/ssm.h"

static int fail(const char* what, ssm_status status, ssm_context* context) {
  fprintf(stderr, "consumer: %s: %s: %s\n", what, ssm_status_name(status), ssm_last_error(context));
  return 1;
}

int main(int argc, char** argv) {
  FILE* file;
  long size;
  void* data;
  size_t model_bytes = 0, context_bytes = 0;
  ssm_context_options options;
  ssm_context* context = NULL;
  ssm_model* model = NULL;
  ssm_model_properties properties;
  ssm_template_result result;
  const double measurements[SSM_MEASUREMENT_COUNT] = {95.0, 114.0, 111.0};
  float* vertices;
  float* weights;
  void* block;
  ssm_status s;

  if (argc != 2) {
    fprintf(stderr, "usage: consumer MODEL.ssm\n");
    return 2;
  }
  file = fopen(argv[1], "rb");
  if (file == NULL || fseek(file, 0, SEEK_END) != 0 || (size = ftell(file)) <= 0) {
    fprintf(stderr, "consumer: cannot read %s\n", argv[1]);
    return 1;
  }
  rewind(file);
  /* The kernel reads a model in place: 64-byte aligned storage. */
  if (posix_memalign(&data, 64, (size_t)size) != 0) return 1;
  if (fread(data, 1, (size_t)size, file) != (size_t)size) return 1;
  fclose(file);

  if ((s = ssm_model_memory_required(data, (size_t)size, &model_bytes)) != SSM_OK)
    return fail("ssm_model_memory_required", s, NULL);
  ssm_context_options_default(&options);
  options.arena_bytes = model_bytes;
  if ((s = ssm_context_memory_required(&options, &context_bytes)) != SSM_OK)
    return fail("ssm_context_memory_required", s, NULL);
  block = malloc(context_bytes);
  if (block == NULL) return 1;
  if ((s = ssm_context_create(block, context_bytes, &options, &context)) != SSM_OK)
    return fail("ssm_context_create", s, NULL);
  if ((s = ssm_model_open(context, data, (size_t)size, &model)) != SSM_OK)
    return fail("ssm_model_open", s, context);
  memset(&properties, 0, sizeof properties);
  properties.struct_size = sizeof properties;
  if ((s = ssm_model_info(model, &properties)) != SSM_OK) return fail("ssm_model_info", s, context);
  vertices = malloc(3 * sizeof(float) * properties.point_count);
  weights = malloc(sizeof(float) * properties.mode_count);
  if (vertices == NULL || weights == NULL) return 1;
  memset(&result, 0, sizeof result);
  result.struct_size = sizeof result;
  s = ssm_template_from_measurements(model, measurements, NULL, weights, properties.mode_count,
                                     vertices, 3 * (size_t)properties.point_count, NULL, 0,
                                     &result);
  if (s != SSM_OK) return fail("ssm_template_from_measurements", s, context);
  printf("vertices %u mahalanobis %.3f\n", properties.point_count, result.mahalanobis);
  free(vertices);
  free(weights);
  ssm_model_close(model);
  ssm_context_destroy(context);
  free(block);
  free(data);
  return 0;
}
