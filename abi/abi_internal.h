// Shared pieces of the C ABI implementation: the context object, error recording, and the
// checks every entry point starts with. Nothing here is exported (see libssm.map).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "core/arena.h"
#include "core/diagnostics.h"
#include "core/log.h"
#include "core/status.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "query/distance_summary.h"
#include "query/query_device.h"
#include "query/triangle_scene.h"
#include "ssm/ssm.h"

// The C status enum and the C++ one are the same numbering (append-only on both sides).
static_assert(static_cast<int>(SSM_STATUS_COUNT) == ssm::kStatusCount);
static_assert(static_cast<int>(SSM_ERROR_INTERNAL) == static_cast<int>(ssm::Status::kInternal));
static_assert(static_cast<int>(SSM_ERROR_MALFORMED) == static_cast<int>(ssm::Status::kMalformed));
static_assert(static_cast<int>(SSM_ERROR_OUT_OF_MEMORY) ==
              static_cast<int>(ssm::Status::kOutOfMemory));
static_assert(static_cast<int>(SSM_LOG_OFF) == static_cast<int>(ssm::LogLevel::kOff));

struct ssm_context {
  static constexpr uint64_t kAliveMagic = 0x73736d2d63747831ull;  // "ssm-ctx1"
  static constexpr uint64_t kDeadMagic = 0x73736d2d64656164ull;   // "ssm-dead"

  uint64_t magic;
  void* handle;  // what the caller holds (abi_handles.h); this struct is never handed out
  void* block;
  size_t block_bytes;
  ssm::Arena arena;
  ssm::Diagnostics error;
  ssm::LogSink log;  // forwards to log_callback (see forward_log in abi_context.cpp)
  ssm_log_fn log_callback;
  void* log_user;
  uint32_t thread_count;
  // The query engine: created with the first scene, released with the context.
  ssm::query::QueryDevice query_device;
  ssm_scene* scenes;  // live scenes, newest first (abi_query.cpp)
  // Worker threads of ssm_fit_surface for every model of this context (thread_count of them,
  // the caller's included): started by the first model opened with fit capacity, stopped by
  // ssm_context_destroy. Models only borrow it, so ssm_model_close has nothing to stop.
  ssm::ThreadPool fit_pool;
};

namespace ssm::abi {

inline ssm_status to_c(Status status) { return static_cast<ssm_status>(status); }

// Diagnostics for failures that have no usable context (per thread).
Diagnostics& thread_error();

// Where to record an error for `context`: the context itself if it is alive, else the thread.
inline Diagnostics& error_sink(const ssm_context* context) {
  if (context != nullptr && context->magic == ssm_context::kAliveMagic) {
    return const_cast<ssm_context*>(context)->error;
  }
  return thread_error();
}

// Records a failure and returns its C status. Messages start with the function's name.
ssm_status fail(const ssm_context* context, Status code, const char* format, ...)
    __attribute__((format(printf, 3, 4)));

// Releases every scene of the context (abi_query.cpp); used by ssm_context_destroy.
void destroy_all_scenes(ssm_context* context);

// A scene's query scene and context, for the X-ray images (abi_xray.cpp); the scene struct is
// private to abi_query.cpp.
const query::TriangleScene& triangle_scene(const ssm_scene* scene);
ssm_context* scene_context(const ssm_scene* scene);

// A model's view, context and transform conversions, for the X-ray fit (abi_xray.cpp); the
// model struct is private to abi_model.cpp. to_similarity: NULL = identity, checked.
const model::ModelView& model_view(const ssm_model* model);
ssm_context* model_context(const ssm_model* model);
ssm_status to_similarity(const ssm_context* context, const ssm_similarity* given,
                         const char* function, model::Similarity* out);
void from_similarity(const model::Similarity& given, ssm_similarity* out);

// Copies a versioned options struct given by the caller over `defaults`: struct_size may be any
// size between the first published layout (`first_size`) and today's sizeof(T).
template <typename T>
ssm_status read_options(const ssm_context* context, const T* given, size_t first_size,
                        const char* function, T* out) {
  const size_t given_size = given->struct_size;
  if (given_size < first_size || given_size > sizeof(T)) {
    return fail(context, Status::kVersionMismatch,
                "%s: options struct_size is %zu, but this ssmkit accepts %zu to %zu bytes "
                "(initialise the struct with its _default() function)",
                function, given_size, first_size, sizeof(T));
  }
  std::memcpy(static_cast<void*>(out), static_cast<const void*>(given), given_size);
  out->struct_size = sizeof(T);
  return SSM_OK;
}

// Output structs grow like options: a caller sets struct_size to the size of the struct it was
// compiled with, any size from the first published layout (kFirstOutputSize) up. The library
// fills its own whole struct, writes the prefix both know (the smaller of the two sizes) and
// sets struct_size to the bytes written, so an older caller keeps working when fields are
// appended, and a newer caller against an older library sees which fields were filled. Below
// the first layout a field would be cut in half: refused before anything is written.
//
// kFirstOutputSize<T> is that first layout's size: sizeof(T) until a field is appended, then
// offsetof(T, the first appended field), specialised here.
template <typename T>
inline constexpr size_t kFirstOutputSize = sizeof(T);
// The plausibility fields (noise_sd_mm on) were appended to the first layout.
template <>
inline constexpr size_t kFirstOutputSize<ssm_fit_result> = offsetof(ssm_fit_result, noise_sd_mm);
// The head indices (head_circumference_bone_mm on) were appended to both template results.
template <>
inline constexpr size_t kFirstOutputSize<ssm_template_result> =
    offsetof(ssm_template_result, head_circumference_bone_mm);
template <>
inline constexpr size_t kFirstOutputSize<ssm_template_set_result> =
    offsetof(ssm_template_set_result, head_circumference_bone_mm);

template <typename T>
ssm_status check_output_size(const ssm_context* context, const T* out, const char* function,
                             const char* name) {
  const size_t first_size = kFirstOutputSize<T>;
  if (out->struct_size < first_size) {
    return fail(context, Status::kVersionMismatch,
                "%s: %s->struct_size is %zu, but the first layout of this struct has %zu bytes "
                "(set it to sizeof the struct)",
                function, name, out->struct_size, first_size);
  }
  return SSM_OK;
}

// Output structs are built in a local cleared with this first, so that the bytes the caller
// receives - padding included - never hold stack contents.
template <typename T>
void clear_output(T* value) {
  std::memset(static_cast<void*>(value), 0, sizeof(T));
}

template <typename T>
void write_output(T* out, const T& value) {
  const size_t written = out->struct_size < sizeof(T) ? out->struct_size : sizeof(T);
  std::memcpy(static_cast<void*>(out), static_cast<const void*>(&value), written);
  out->struct_size = written;
}

// The one distance summary (thesis Table 6.1) in its two C layouts: the query's and the scan
// fit's. Both name the thresholds 2, 3 and 4 mm, so the table must say the same.
static_assert(query::kDistanceThresholdCount == 3 && query::kDistanceThresholds[0] == 2.0 &&
                  query::kDistanceThresholds[1] == 3.0 && query::kDistanceThresholds[2] == 4.0,
              "ssm.h names the distance thresholds 2, 3 and 4 mm");

inline void to_c(const query::DistanceSummary& from, ssm_distance_summary* to) {
  to->mean = from.mean;
  to->median = from.median;
  to->rms = from.rms;
  to->max = from.max;
  to->area = from.weight;
  to->fraction_above_2mm = from.fraction_above[0];
  to->fraction_above_3mm = from.fraction_above[1];
  to->fraction_above_4mm = from.fraction_above[2];
  to->vertex_count = from.sample_count;
}

inline void to_c(const query::DistanceSummary& from, ssm_fit_distances* to) {
  to->mean = from.mean;
  to->median = from.median;
  to->rms = from.rms;
  to->max = from.max;
  to->weight = from.weight;
  for (int k = 0; k < query::kDistanceThresholdCount; ++k) {
    to->fraction_above[k] = from.fraction_above[k];
  }
  to->sample_count = from.sample_count;
}

}  // namespace ssm::abi
