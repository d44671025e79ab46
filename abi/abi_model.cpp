// ssm_model: an .ssm model opened in place from caller memory, with its projection workspace in
// the context's arena. Nothing here touches the heap.
#include <cmath>
#include <cstdio>
#include <cstddef>
#include <cstring>
#include <limits>
#include <new>
#include <utility>

#include "abi/abi_handles.h"
#include "abi/abi_internal.h"
#include "cranio/measurement_registry.h"
#include "cranio/who_head_circumference.h"
#include "fit/measurement_fit.h"
#include "fit/surface_fitter.h"
#include "fit/template_readouts.h"
#include "model/model_file.h"
#include "model/shape_model.h"

struct ssm_model {
  static constexpr uint64_t kAliveMagic = 0x73736d2d6d646c31ull;  // "ssm-mdl1"
  static constexpr uint64_t kDeadMagic = 0x73736d2d6d646c78ull;   // "ssm-mdlx"

  uint64_t magic;
  ssm_context* context;
  size_t arena_begin;  // arena marks around this model's memory (see ssm_model_close)
  size_t arena_end;
  ssm::model::Projector projector;  // holds the view of the caller's bytes
  // Measurements -> template; ready only for models with the cranial landmarks. When not,
  // fitter_error says why (reported by ssm_template_from_measurements).
  ssm::fit::MeasurementFitter fitter;
  ssm::Diagnostics fitter_error;
  // The template's clinical read-outs (head indices, WHO band): its vertices and the plane
  // sections' scratch, reserved with the fitter for models it accepts that have triangles.
  ssm::fit::TemplateReadouter readouter;
  // Scan -> template; ready for models with triangles opened with a fit capacity. When not,
  // surface_fitter_error says why (reported by ssm_fit_surface).
  ssm::fit::SurfaceFitter surface_fitter;
  ssm::Diagnostics surface_fitter_error;
};

namespace {

using ssm::Status;
using ssm::abi::fail;
using ssm::abi::Kind;
using ssm::abi::Lease;
using ssm::abi::Use;
using ssm::model::ModelView;

// Opens the view for ssm_model_open / ssm_model_memory_required.
ssm_status open_view(const ssm_context* context, const void* data, size_t size,
                     const char* function, ModelView* view) {
  if (data == nullptr) {
    return fail(context, Status::kNullArgument, "%s: data is NULL", function);
  }
  ssm::Diagnostics diag;
  const Status status = ssm::model::open_model_view(
      std::span<const std::byte>(static_cast<const std::byte*>(data), size), view, diag);
  if (status != Status::kOk) {
    return fail(context, status, "%s: %s", function, diag.message());
  }
  return SSM_OK;
}

size_t arena_bytes_for(const ModelView& view, const ssm_model_open_options& options) {
  return sizeof(ssm_model) + alignof(ssm_model) + ssm::model::Projector::workspace_bytes(view) +
         ssm::fit::MeasurementFitter::workspace_bytes(view) +
         (ssm::fit::MeasurementFitter::workspace_bytes(view) == 0
              ? 0
              : ssm::fit::TemplateReadouter::workspace_bytes(view)) +
         ssm::fit::SurfaceFitter::workspace_bytes(view, options.max_fit_points,
                                                  options.max_fit_triangles);
}

ssm_status resolve_open_options(const ssm_context* context, const ssm_model_open_options* given,
                                const char* function, ssm_model_open_options* out) {
  (void)ssm_model_open_options_default(out);
  if (given == nullptr) {
    return SSM_OK;
  }
  return ssm::abi::read_options(context, given, sizeof(ssm_model_open_options), function, out);
}

ssm_status to_similarity_impl(const ssm_context* context, const ssm_similarity* given,
                              const char* function, ssm::model::Similarity* out) {
  if (given == nullptr) {
    *out = ssm::model::Similarity{};
    return SSM_OK;
  }
  out->scale = given->scale;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      out->rotation(r, c) = given->rotation[3 * r + c];
    }
    out->translation(r) = given->translation[r];
  }
  ssm::Diagnostics diag;
  char what[96];
  std::snprintf(what, sizeof what, "%s: transform", function);
  const Status status = ssm::model::check_similarity(*out, what, diag);
  if (status != Status::kOk) {
    return fail(context, status, "%s", diag.message());
  }
  return SSM_OK;
}

// An option that is a flag: 0 or 1 (any other value is a caller's bug, not "yes").
ssm_status check_flag_option(const ssm_context* context, const char* function, const char* field,
                             uint32_t value) {
  if (value > 1) {
    return fail(context, Status::kInvalidArgument, "%s: option %s is %u (must be 0 or 1)", function,
                field, value);
  }
  return SSM_OK;
}

void from_similarity_impl(const ssm::model::Similarity& given, ssm_similarity* out) {
  out->scale = given.scale;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      out->rotation[3 * r + c] = given.rotation(r, c);
    }
    out->translation[r] = given.translation(r);
  }
}

}  // namespace

namespace ssm::abi {

const model::ModelView& model_view(const ssm_model* model) { return model->projector.view(); }
ssm_context* model_context(const ssm_model* model) { return model->context; }
ssm_status to_similarity(const ssm_context* context, const ssm_similarity* given,
                         const char* function, model::Similarity* out) {
  return to_similarity_impl(context, given, function, out);
}
void from_similarity(const model::Similarity& given, ssm_similarity* out) {
  from_similarity_impl(given, out);
}

}  // namespace ssm::abi

using ssm::abi::from_similarity;
using ssm::abi::to_similarity;

extern "C" {

SSM_API ssm_status ssm_model_open_options_default(ssm_model_open_options* options) {
  if (options == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_model_open_options_default: options is NULL");
  }
  options->struct_size = sizeof(ssm_model_open_options);
  options->max_fit_points = SSM_FIT_DEFAULT_MAX_POINTS;
  options->max_fit_triangles = SSM_FIT_DEFAULT_MAX_TRIANGLES;
  return SSM_OK;
}

SSM_API ssm_status ssm_model_memory_required_with_options(const void* data, size_t size,
                                                          const ssm_model_open_options* options,
                                                          size_t* out_bytes) {
  constexpr const char* kFunction = "ssm_model_memory_required";
  if (out_bytes == nullptr) {
    return fail(nullptr, Status::kNullArgument, "%s: out_bytes is NULL", kFunction);
  }
  *out_bytes = 0;
  ssm_model_open_options resolved;
  const ssm_status read = resolve_open_options(nullptr, options, kFunction, &resolved);
  if (read != SSM_OK) {
    return read;
  }
  ModelView view;
  const ssm_status status = open_view(nullptr, data, size, kFunction, &view);
  if (status != SSM_OK) {
    return status;
  }
  *out_bytes = arena_bytes_for(view, resolved);
  return SSM_OK;
}

// The plain entry points keep the memory they always took: no surface-fit capacity.
constexpr ssm_model_open_options kWithoutFitCapacity = {sizeof(ssm_model_open_options), 0, 0};

SSM_API ssm_status ssm_model_memory_required(const void* data, size_t size, size_t* out_bytes) {
  return ssm_model_memory_required_with_options(data, size, &kWithoutFitCapacity, out_bytes);
}

SSM_API ssm_status ssm_model_open(ssm_context* context, const void* data, size_t size,
                                  ssm_model** out_model) {
  return ssm_model_open_with_options(context, data, size, &kWithoutFitCapacity, out_model);
}

SSM_API ssm_status ssm_model_open_with_options(ssm_context* context_handle, const void* data,
                                               size_t size, const ssm_model_open_options* options,
                                               ssm_model** out_model) {
  constexpr const char* kFunction = "ssm_model_open";
  Lease lease;  // the arena grows: no other call on this context meanwhile
  const ssm_status context_status = lease.take(context_handle, Kind::kContext, Use::kExclusive,
                                               Use::kNone, ssm::abi::kNoPool, kFunction, "context");
  if (context_status != SSM_OK) {
    return context_status;
  }
  ssm_context* context = lease.context();
  if (out_model == nullptr) {
    return fail(context, Status::kNullArgument, "%s: out_model is NULL", kFunction);
  }
  *out_model = nullptr;
  ssm_model_open_options resolved;
  const ssm_status read = resolve_open_options(context, options, kFunction, &resolved);
  if (read != SSM_OK) {
    return read;
  }
  ModelView view;
  const ssm_status status = open_view(context, data, size, kFunction, &view);
  if (status != SSM_OK) {
    return status;
  }
  ssm::Arena& arena = context->arena;
  const size_t begin = arena.mark();
  const size_t available = arena.available();
  void* memory = arena.allocate(sizeof(ssm_model), alignof(ssm_model));
  if (memory == nullptr) {
    return fail(context, Status::kOutOfMemory,
                "%s: the context arena has %zu bytes free; this model needs %zu (see "
                "ssm_model_memory_required)",
                kFunction, available, arena_bytes_for(view, resolved));
  }
  auto* model = new (memory) ssm_model{};
  ssm::Diagnostics diag;
  const Status init = model->projector.init(view, arena, diag);
  if (init != Status::kOk) {
    arena.reset(begin);
    if (init == Status::kOutOfMemory) {
      return fail(context, init,
                  "%s: the context arena has %zu bytes free; this model needs %zu (see "
                  "ssm_model_memory_required)",
                  kFunction, available, arena_bytes_for(view, resolved));
    }
    return fail(context, init, "%s: %s", kFunction, diag.message());
  }
  // Models without the cranial landmarks are fine; only the template call needs them.
  const Status fitter = model->fitter.init(view, arena, model->fitter_error);
  if (fitter == Status::kOutOfMemory) {
    arena.reset(begin);
    return fail(context, fitter,
                "%s: the context arena has %zu bytes free; this model needs %zu (see "
                "ssm_model_memory_required)",
                kFunction, available, arena_bytes_for(view, resolved));
  }
  // The read-outs: for a model the fitter accepts; one without triangles gets none (its
  // results say indices_measured 0).
  if (fitter == Status::kOk) {
    ssm::Diagnostics readouts_error;
    const Status readouter = model->readouter.init(view, arena, readouts_error);
    if (readouter == Status::kOutOfMemory) {
      arena.reset(begin);
      return fail(context, readouter,
                  "%s: the context arena has %zu bytes free; this model needs %zu (see "
                  "ssm_model_memory_required)",
                  kFunction, available, arena_bytes_for(view, resolved));
    }
  }
  // Likewise models without triangles, or opened without fit capacity: only ssm_fit_surface
  // needs the surface fitter.
  if (resolved.max_fit_points == 0) {
    (void)model->surface_fitter_error.fail(
        Status::kUnsupported,
        "the model was opened without surface-fit capacity (open it "
        "with ssm_model_open_with_options; ssm_model_open_options.max_fit_points = 0)");
  } else {
    const Status surface =
        model->surface_fitter.init(view, resolved.max_fit_points, resolved.max_fit_triangles, arena,
                                   model->surface_fitter_error);
    if (surface == Status::kOutOfMemory) {
      arena.reset(begin);
      return fail(context, surface,
                  "%s: the context arena has %zu bytes free; this model needs %zu (see "
                  "ssm_model_memory_required)",
                  kFunction, available, arena_bytes_for(view, resolved));
    }
    if (surface == Status::kOk) {
      if (context->thread_count != 1 && context->fit_pool.size() == 1) {
        ssm::Diagnostics pool_error;
        if (context->fit_pool.start(context->thread_count, pool_error) != Status::kOk) {
          arena.reset(begin);
          return fail(context, Status::kInternal,
                      "%s: starting the surface fit's worker "
                      "threads (context thread_count %u): %s",
                      kFunction, context->thread_count, pool_error.message());
        }
      }
      model->surface_fitter.use_pool(&context->fit_pool);
    }
  }
  model->context = context;
  model->arena_begin = begin;
  model->arena_end = arena.mark();
  void* handle = ssm::abi::register_handle(Kind::kModel, model, context_handle);
  if (handle == nullptr) {
    arena.reset(begin);
    return fail(context, Status::kOutOfMemory,
                "%s: the handle table is full (%zu contexts, models and scenes are open; close "
                "some)",
                kFunction, ssm::abi::kHandleSlots);
  }
  model->magic = ssm_model::kAliveMagic;
  context->log.log(ssm::LogLevel::kDebug, "%s: %u points, %u modes, %zu triangles; %zu arena bytes",
                   kFunction, view.point_count, view.mode_count, view.triangle_count(),
                   model->arena_end - begin);
  *out_model = static_cast<ssm_model*>(handle);
  return SSM_OK;
}

SSM_API ssm_status ssm_model_close(ssm_model* handle) {
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kModel, Use::kExclusive, Use::kExclusive,
                                       ssm::abi::kNoPool, "ssm_model_close", "model");
  if (status != SSM_OK) {
    return status;
  }
  ssm_model* model = lease.object<ssm_model>();
  ssm::Arena& arena = model->context->arena;
  model->magic = ssm_model::kDeadMagic;
  // A bump allocator can only give back its top.
  if (arena.mark() == model->arena_end) {
    arena.reset(model->arena_begin);
  }
  lease.retire();
  return SSM_OK;
}

SSM_API ssm_status ssm_model_info(const ssm_model* handle, ssm_model_properties* out_info) {
  constexpr const char* kFunction = "ssm_model_info";
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kModel, Use::kShared, Use::kShared,
                                       ssm::abi::kNoPool, kFunction, "model");
  if (status != SSM_OK) {
    return status;
  }
  const ssm_model* model = lease.object<ssm_model>();
  if (out_info == nullptr) {
    return fail(model->context, Status::kNullArgument, "%s: out_info is NULL", kFunction);
  }
  const ssm_status size =
      ssm::abi::check_output_size(model->context, out_info, kFunction, "out_info");
  if (size != SSM_OK) {
    return size;
  }
  const ModelView& view = model->projector.view();
  ssm_model_properties filled;
  ssm::abi::clear_output(&filled);  // padding too: no stack bytes reach the caller
  filled.format_version = view.format_version;
  filled.point_count = view.point_count;
  filled.mode_count = view.mode_count;
  filled.triangle_count = static_cast<uint32_t>(view.triangle_count());
  filled.landmark_count = static_cast<uint32_t>(view.landmarks.size());
  filled.region_count = static_cast<uint32_t>(view.regions.size());
  filled.metadata_count = static_cast<uint32_t>(view.metadata.size());
  filled.training_shape_count = view.training_shape_count;
  filled.total_variance = view.total_variance;
  filled.mean = view.mean.data();
  filled.modes = view.modes.data();
  filled.variances = view.variances.data();
  filled.triangles = view.triangles.data();
  ssm::abi::write_output(out_info, filled);
  return SSM_OK;
}

SSM_API ssm_status ssm_model_metadata(const ssm_model* handle, uint32_t index, const char** out_key,
                                      const char** out_value) {
  constexpr const char* kFunction = "ssm_model_metadata";
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kModel, Use::kShared, Use::kShared,
                                       ssm::abi::kNoPool, kFunction, "model");
  if (status != SSM_OK) {
    return status;
  }
  const ssm_model* model = lease.object<ssm_model>();
  if (out_key == nullptr || out_value == nullptr) {
    return fail(model->context, Status::kNullArgument, "%s: %s is NULL", kFunction,
                out_key == nullptr ? "out_key" : "out_value");
  }
  const ModelView& view = model->projector.view();
  if (index >= view.metadata.size()) {
    return fail(model->context, Status::kNotFound, "%s: index %u, but the model has %zu entries",
                kFunction, index, view.metadata.size());
  }
  *out_key = view.c_string(view.metadata[index].key_offset);
  *out_value = view.c_string(view.metadata[index].value_offset);
  return SSM_OK;
}

SSM_API ssm_status ssm_model_landmark(const ssm_model* handle, uint32_t index,
                                      ssm_landmark* out_landmark) {
  constexpr const char* kFunction = "ssm_model_landmark";
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kModel, Use::kShared, Use::kShared,
                                       ssm::abi::kNoPool, kFunction, "model");
  if (status != SSM_OK) {
    return status;
  }
  const ssm_model* model = lease.object<ssm_model>();
  if (out_landmark == nullptr) {
    return fail(model->context, Status::kNullArgument, "%s: out_landmark is NULL", kFunction);
  }
  const ssm_status size =
      ssm::abi::check_output_size(model->context, out_landmark, kFunction, "out_landmark");
  if (size != SSM_OK) {
    return size;
  }
  const ModelView& view = model->projector.view();
  if (index >= view.landmarks.size()) {
    return fail(model->context, Status::kNotFound, "%s: index %u, but the model has %zu landmarks",
                kFunction, index, view.landmarks.size());
  }
  const ssm::model::LandmarkRecord& record = view.landmarks[index];
  ssm_landmark filled;
  ssm::abi::clear_output(&filled);  // padding too: no stack bytes reach the caller
  filled.name = view.c_string(record.name_offset);
  filled.kind = static_cast<ssm_landmark_kind>(record.kind);
  filled.element = record.element;
  for (int c = 0; c < 3; ++c) {
    filled.barycentric[c] = record.barycentric[c];
  }
  ssm::abi::write_output(out_landmark, filled);
  return SSM_OK;
}

SSM_API ssm_status ssm_model_region(const ssm_model* handle, uint32_t index, const char** out_name,
                                    const uint32_t** out_vertices, size_t* out_count) {
  constexpr const char* kFunction = "ssm_model_region";
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kModel, Use::kShared, Use::kShared,
                                       ssm::abi::kNoPool, kFunction, "model");
  if (status != SSM_OK) {
    return status;
  }
  const ssm_model* model = lease.object<ssm_model>();
  if (out_name == nullptr || out_vertices == nullptr || out_count == nullptr) {
    return fail(model->context, Status::kNullArgument, "%s: %s is NULL", kFunction,
                out_name == nullptr       ? "out_name"
                : out_vertices == nullptr ? "out_vertices"
                                          : "out_count");
  }
  const ModelView& view = model->projector.view();
  if (index >= view.regions.size()) {
    return fail(model->context, Status::kNotFound, "%s: index %u, but the model has %zu regions",
                kFunction, index, view.regions.size());
  }
  const auto vertices = view.region(index);
  *out_name = view.c_string(view.regions[index].name_offset);
  *out_vertices = vertices.data();
  *out_count = vertices.size();
  return SSM_OK;
}

namespace {

// ssm_model_find_landmark / _region: `find` is the view's look-up, `what` names the kind.
ssm_status find_by_name(const ssm_model* handle, const char* name, uint32_t* out_index,
                        const char* function, const char* what,
                        uint32_t (ModelView::*find)(std::string_view) const) {
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kModel, Use::kShared, Use::kShared,
                                       ssm::abi::kNoPool, function, "model");
  if (status != SSM_OK) {
    return status;
  }
  const ssm_model* model = lease.object<ssm_model>();
  if (name == nullptr || out_index == nullptr) {
    return fail(model->context, Status::kNullArgument, "%s: %s is NULL", function,
                name == nullptr ? "name" : "out_index");
  }
  const uint32_t index = (model->projector.view().*find)(name);
  if (index == ModelView::kNotFound) {
    // A caller's string of any length: the message shows its start.
    return fail(model->context, Status::kNotFound, "%s: the model has no %s named \"%.64s\"",
                function, what, name);
  }
  *out_index = index;
  return SSM_OK;
}

}  // namespace

SSM_API ssm_status ssm_model_find_landmark(const ssm_model* model, const char* name,
                                           uint32_t* out_index) {
  return find_by_name(model, name, out_index, "ssm_model_find_landmark", "landmark",
                      &ModelView::find_landmark);
}

SSM_API ssm_status ssm_model_find_region(const ssm_model* model, const char* name,
                                         uint32_t* out_index) {
  return find_by_name(model, name, out_index, "ssm_model_find_region", "region",
                      &ModelView::find_region);
}

SSM_API ssm_status ssm_model_landmark_position(const ssm_model* handle, uint32_t index,
                                               const float* vertices, size_t vertex_float_count,
                                               double out_position[3]) {
  constexpr const char* kFunction = "ssm_model_landmark_position";
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kModel, Use::kShared, Use::kShared,
                                       ssm::abi::kNoPool, kFunction, "model");
  if (status != SSM_OK) {
    return status;
  }
  const ssm_model* model = lease.object<ssm_model>();
  if (vertices == nullptr || out_position == nullptr) {
    return fail(model->context, Status::kNullArgument, "%s: %s is NULL", kFunction,
                vertices == nullptr ? "vertices" : "out_position");
  }
  const ModelView& view = model->projector.view();
  if (index >= view.landmarks.size()) {
    return fail(model->context, Status::kNotFound, "%s: index %u, but the model has %zu landmarks",
                kFunction, index, view.landmarks.size());
  }
  if (vertex_float_count < 3 * size_t{view.point_count}) {
    return fail(model->context, Status::kBufferTooSmall,
                "%s: vertex_float_count %zu is smaller than 3 x %u points", kFunction,
                vertex_float_count, view.point_count);
  }
  const ModelView::LandmarkWeights weights = view.landmark_weights(index);
  for (int c = 0; c < 3; ++c) {
    for (int axis = 0; axis < 3; ++axis) {
      if (!std::isfinite(vertices[3 * size_t{weights.vertex[c]} + axis])) {
        return fail(model->context, Status::kNonFinite,
                    "%s: vertex %u of landmark %u is not finite", kFunction, weights.vertex[c],
                    index);
      }
    }
  }
  view.landmark_position(index, std::span<const float>(vertices, 3 * size_t{view.point_count}),
                         out_position);
  return SSM_OK;
}

SSM_API ssm_status ssm_model_instance(const ssm_model* handle, const float* weights,
                                      size_t weight_count, const ssm_similarity* transform,
                                      float* out_points, size_t out_float_count) {
  constexpr const char* kFunction = "ssm_model_instance";
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kModel, Use::kShared, Use::kShared,
                                       ssm::abi::kNoPool, kFunction, "model");
  if (status != SSM_OK) {
    return status;
  }
  const ssm_model* model = lease.object<ssm_model>();
  const ModelView& view = model->projector.view();
  if (weights == nullptr && weight_count > 0) {
    return fail(model->context, Status::kNullArgument,
                "%s: weights is NULL but weight_count is %zu", kFunction, weight_count);
  }
  if (out_points == nullptr) {
    return fail(model->context, Status::kNullArgument, "%s: out_points is NULL", kFunction);
  }
  ssm::model::Similarity similarity;
  const ssm_status transform_status =
      to_similarity(model->context, transform, kFunction, &similarity);
  if (transform_status != SSM_OK) {
    return transform_status;
  }
  ssm::Diagnostics diag;
  const Status result =
      ssm::model::model_instance(view, std::span<const float>(weights, weight_count), similarity,
                                 std::span<float>(out_points, out_float_count), diag);
  if (result != Status::kOk) {
    return fail(model->context, result, "%s: %s", kFunction, diag.message());
  }
  return SSM_OK;
}

SSM_API ssm_status ssm_model_project_options_default(ssm_project_options* options) {
  if (options == nullptr) {
    return fail(nullptr, Status::kNullArgument,
                "ssm_model_project_options_default: options is NULL");
  }
  const ssm::model::ProjectOptions defaults;
  options->struct_size = sizeof(ssm_project_options);
  options->noise_variance = defaults.noise_variance;
  options->pose = static_cast<ssm_pose>(defaults.pose);
  options->max_iterations = defaults.max_iterations;
  options->tolerance = defaults.tolerance;
  return SSM_OK;
}

SSM_API ssm_status ssm_model_project(ssm_model* handle, const float* points,
                                     const uint32_t* point_ids, size_t point_count,
                                     const ssm_project_options* options, float* out_weights,
                                     size_t weight_count, ssm_projection* out_projection) {
  constexpr const char* kFunction = "ssm_model_project";
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kModel, Use::kExclusive, Use::kShared,
                                       ssm::abi::kNoPool, kFunction, "model");
  if (status != SSM_OK) {
    return status;
  }
  ssm_model* model = lease.object<ssm_model>();
  const ssm_context* context = model->context;
  if (points == nullptr) {
    return fail(context, Status::kNullArgument, "%s: points is NULL", kFunction);
  }
  if (out_weights == nullptr) {
    return fail(context, Status::kNullArgument, "%s: out_weights is NULL", kFunction);
  }
  if (point_count == 0) {
    return fail(context, Status::kInvalidArgument, "%s: point_count is 0", kFunction);
  }
  const ModelView& view = model->projector.view();
  if (point_ids == nullptr && point_count != view.point_count) {
    return fail(context, Status::kInvalidArgument,
                "%s: point_ids is NULL (a complete shape) but point_count is %zu, not the "
                "model's %u points",
                kFunction, point_count, view.point_count);
  }
  if (point_count > view.point_count) {
    return fail(context, Status::kInvalidArgument,
                "%s: point_count %zu is more than the model's %u points", kFunction, point_count,
                view.point_count);
  }
  if (weight_count < view.mode_count) {
    return fail(context, Status::kBufferTooSmall,
                "%s: weight_count %zu is smaller than the model's %u modes", kFunction,
                weight_count, view.mode_count);
  }
  ssm_project_options resolved;
  (void)ssm_model_project_options_default(&resolved);
  if (options != nullptr) {
    const ssm_status read =
        ssm::abi::read_options(context, options, sizeof(ssm_project_options), kFunction, &resolved);
    if (read != SSM_OK) {
      return read;
    }
  }
  if (out_projection != nullptr) {
    const ssm_status size =
        ssm::abi::check_output_size(context, out_projection, kFunction, "out_projection");
    if (size != SSM_OK) {
      return size;
    }
  }
  // A C enum holds any int the caller stored; reading it as ssm_pose would be undefined
  // behaviour for values outside the enumerators, so read the integer.
  int pose = 0;
  static_assert(sizeof pose == sizeof resolved.pose);
  std::memcpy(&pose, &resolved.pose, sizeof pose);
  if (pose < SSM_POSE_NONE || pose > SSM_POSE_SIMILARITY) {
    return fail(context, Status::kInvalidArgument,
                "%s: options->pose %d is not an ssm_pose (0 = NONE, 1 = RIGID, 2 = SIMILARITY)",
                kFunction, pose);
  }
  ssm::model::ProjectOptions project_options;
  project_options.noise_variance = resolved.noise_variance;
  project_options.pose = static_cast<ssm::model::Pose>(pose);
  project_options.max_iterations = resolved.max_iterations;
  project_options.tolerance = resolved.tolerance;

  ssm::model::Projection projection;
  ssm::Diagnostics diag;
  const Status result = model->projector.project(
      std::span<const float>(points, 3 * point_count),
      point_ids == nullptr ? std::span<const uint32_t>()
                           : std::span<const uint32_t>(point_ids, point_count),
      project_options, std::span<float>(out_weights, weight_count), &projection, diag);
  if (result != Status::kOk) {
    return fail(context, result, "%s: %s", kFunction, diag.message());
  }
  if (out_projection != nullptr) {
    ssm_projection filled;
    ssm::abi::clear_output(&filled);  // padding too: no stack bytes reach the caller
    from_similarity(projection.transform, &filled.transform);
    filled.rms_residual = projection.rms_residual;
    filled.mahalanobis = projection.mahalanobis;
    filled.log_density = projection.log_density;
    filled.iterations = projection.iterations;
    filled.converged = projection.converged ? 1u : 0u;
    ssm::abi::write_output(out_projection, filled);
  }
  return SSM_OK;
}

SSM_API ssm_status ssm_template_options_default(ssm_template_options* options) {
  if (options == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_template_options_default: options is NULL");
  }
  const ssm::fit::MeasurementOptions defaults;
  options->struct_size = sizeof(ssm_template_options);
  for (int c = 0; c < SSM_CONTACT_COUNT; ++c)
    options->soft_tissue_mm[c] = defaults.soft_tissue_mm[c];
  options->measurement_sd_mm = defaults.measurement_sd_mm;
  for (int i = 0; i < SSM_MEASUREMENT_COUNT; ++i) {
    options->min_mm[i] = defaults.min_mm[i];
    options->max_mm[i] = defaults.max_mm[i];
  }
  options->estimate_scale = defaults.estimate_scale ? 1u : 0u;
  options->log_scale_sd = defaults.log_scale_sd;
  options->max_iterations = defaults.max_iterations;
  options->tolerance = defaults.tolerance;
  options->max_residual_mm = defaults.max_residual_mm;
  options->max_mahalanobis = defaults.max_mahalanobis;
  options->age_months = -1;
  options->sex = SSM_SEX_UNKNOWN;
  return SSM_OK;
}

namespace {

static_assert(SSM_SEX_FEMALE == static_cast<uint32_t>(ssm::cranio::WhoSex::kFemale) &&
              SSM_SEX_MALE == static_cast<uint32_t>(ssm::cranio::WhoSex::kMale) &&
              SSM_SEX_UNKNOWN == static_cast<uint32_t>(ssm::cranio::WhoSex::kUnknown));
static_assert(SSM_WHO_BAND_UNKNOWN == static_cast<int>(ssm::cranio::WhoBand::kUnknown) &&
              SSM_WHO_BAND_BELOW_P3 == static_cast<int>(ssm::cranio::WhoBand::kBelowP3) &&
              SSM_WHO_BAND_P3_TO_P97 == static_cast<int>(ssm::cranio::WhoBand::kP3ToP97) &&
              SSM_WHO_BAND_ABOVE_P97 == static_cast<int>(ssm::cranio::WhoBand::kAboveP97));

// The WHO inputs of both template calls: an age the table has and a sex, or neither.
ssm_status check_who_options(const ssm_context* context, const char* function,
                             const char* options_name, int32_t age_months, uint32_t sex) {
  if (age_months != -1 && (age_months < 1 || age_months > ssm::cranio::kWhoMonths)) {
    return fail(context, Status::kInvalidArgument,
                "%s: %s.age_months is %d (the WHO table covers whole months 1..%d; -1: unknown)",
                function, options_name, age_months, ssm::cranio::kWhoMonths);
  }
  if (sex > SSM_SEX_MALE) {
    return fail(context, Status::kInvalidArgument,
                "%s: %s.sex is %u (SSM_SEX_UNKNOWN 0, SSM_SEX_FEMALE 1 or SSM_SEX_MALE 2)",
                function, options_name, sex);
  }
  if ((age_months == -1) != (sex == SSM_SEX_UNKNOWN)) {
    return fail(context, Status::kInvalidArgument,
                "%s: %s.age_months (%d) and .sex (%u) go together: give both or neither", function,
                options_name, age_months, sex);
  }
  return SSM_OK;
}

// The age- and sex-conditioned prior of a template result (both result structs; C++ linkage).
extern "C++" template <typename Result>
void fill_age_prior(const ssm::fit::AgePriorReport& prior, Result* out) {
  if (!prior.applied) return;
  out->age_prior_applied = 1;
  out->prior_head_circumference_mm = prior.norms.head_circumference_mm;
  out->prior_head_circumference_sd_mm = prior.norms.head_circumference_sd_mm;
  out->prior_cephalic_index = prior.norms.cephalic_index;
  out->prior_cephalic_index_sd = prior.norms.cephalic_index_sd;
  out->prior_head_breadth_mm = prior.breadth_mm;
  out->prior_head_breadth_sd_mm = prior.breadth_sd_mm;
  out->prior_head_length_mm = prior.length_mm;
  out->prior_head_length_sd_mm = prior.length_sd_mm;
  out->prior_template_cephalic_index = prior.template_cephalic_index;
}

// An older caller's options end before age_months and sex, which were appended together - but
// its struct's tail padding may cover age_months (ssm_template_set_options): unless the caller's
// struct reaches past sex, both keep their defaults. (C++ linkage, as below.)
extern "C++" template <typename Options>
void keep_who_defaults_for_older_callers(size_t given_size, Options* resolved) {
  if (given_size < offsetof(Options, sex) + sizeof resolved->sex) {
    resolved->age_months = -1;
    resolved->sex = SSM_SEX_UNKNOWN;
  }
}

// The head indices and WHO band of the solved template (fit/template_readouts.h) into either
// template result: its vertices into the read-outs' own memory, then their one computation.
// Leaves indices_measured 0 when the model has no read-outs or the template's sections do not
// give them. (C++ linkage: the entry points around it are extern "C".)
extern "C++" template <typename Result>
void fill_head_indices(ssm_model* model, double soft_tissue_mm, int32_t age_months, uint32_t sex,
                       Result* filled) {
  if (!model->readouter.ready()) {
    return;
  }
  ssm::Diagnostics diag;
  if (model->fitter.vertices(model->readouter.instance(), diag) != Status::kOk) {
    return;
  }
  ssm::fit::ReadoutOptions options;
  options.soft_tissue_mm = soft_tissue_mm;
  options.age_months = age_months;
  options.sex = static_cast<ssm::cranio::WhoSex>(sex);
  ssm::fit::TemplateReadouts readouts;
  if (model->readouter.compute(model->readouter.instance(), options, &readouts, diag) !=
          Status::kOk ||
      !readouts.measured) {
    return;
  }
  filled->head_circumference_bone_mm = readouts.head_circumference_bone_mm;
  filled->head_circumference_skin_mm = readouts.head_circumference_skin_mm;
  filled->cvai_percent = readouts.cvai;
  filled->max_width_mm = readouts.max_width_mm;
  filled->max_length_mm = readouts.max_length_mm;
  filled->indices_cephalic_index = readouts.cephalic_index;
  // The table's centiles have two decimals in cm: in mm the nearest double to that value
  // (10 x 48.48 would be 484.79999999999995).
  const auto to_mm = [](double cm) { return std::round(cm * 1000.0) / 100.0; };
  filled->who_p3_mm = to_mm(readouts.who.p3_cm);
  filled->who_p50_mm = to_mm(readouts.who.p50_cm);
  filled->who_p97_mm = to_mm(readouts.who.p97_cm);
  filled->who_band = static_cast<int32_t>(readouts.who.code);
  filled->indices_measured = 1;
}

// The caller's arrays of both template calls against the model's sizes.
ssm_status check_template_buffers(const ssm_context* context, const char* function,
                                  const ModelView& view, size_t weight_count,
                                  const float* out_vertices, size_t vertex_float_count,
                                  const float* out_sd, size_t sd_count) {
  if (weight_count < view.mode_count) {
    return fail(context, Status::kBufferTooSmall,
                "%s: weight_count %zu is smaller than the model's %u modes", function, weight_count,
                view.mode_count);
  }
  if (out_vertices != nullptr && vertex_float_count < 3 * size_t{view.point_count}) {
    return fail(context, Status::kBufferTooSmall,
                "%s: vertex_float_count %zu is smaller than 3 x %u points", function,
                vertex_float_count, view.point_count);
  }
  if (out_sd != nullptr && sd_count < view.point_count) {
    return fail(context, Status::kBufferTooSmall, "%s: sd_count %zu is smaller than %u points",
                function, sd_count, view.point_count);
  }
  return SSM_OK;
}

// The solved template's vertices and posterior SD into the caller's optional arrays.
ssm_status write_template_shape(ssm_model* model, const ssm_context* context, const char* function,
                                float* out_vertices, size_t vertex_float_count, float* out_sd,
                                size_t sd_count) {
  ssm::Diagnostics diag;
  if (out_vertices != nullptr &&
      model->fitter.vertices(std::span<float>(out_vertices, vertex_float_count), diag) !=
          Status::kOk) {
    return fail(context, diag.code(), "%s: %s", function, diag.message());
  }
  if (out_sd != nullptr &&
      model->fitter.posterior_sd(std::span<float>(out_sd, sd_count), diag) != Status::kOk) {
    return fail(context, diag.code(), "%s: %s", function, diag.message());
  }
  return SSM_OK;
}

}  // namespace

SSM_API ssm_status ssm_template_from_measurements(
    ssm_model* handle, const double measurements_mm[SSM_MEASUREMENT_COUNT],
    const ssm_template_options* options, float* out_weights, size_t weight_count,
    float* out_vertices, size_t vertex_float_count, float* out_sd, size_t sd_count,
    ssm_template_result* out_result) {
  static_assert(SSM_MEASUREMENT_COUNT == ssm::fit::kMeasurementCount);
  static_assert(SSM_CONTACT_COUNT == ssm::fit::kContactCount);
  constexpr const char* kFunction = "ssm_template_from_measurements";
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kModel, Use::kExclusive, Use::kShared,
                                       ssm::abi::kNoPool, kFunction, "model");
  if (status != SSM_OK) {
    return status;
  }
  ssm_model* model = lease.object<ssm_model>();
  const ssm_context* context = model->context;
  if (measurements_mm == nullptr || out_weights == nullptr) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", kFunction,
                measurements_mm == nullptr ? "measurements_mm" : "out_weights");
  }
  if (!model->fitter.ready()) {
    return fail(context, model->fitter_error.code(), "%s: %s", kFunction,
                model->fitter_error.message());
  }
  const ModelView& view = model->projector.view();
  const ssm_status buffers = check_template_buffers(
      context, kFunction, view, weight_count, out_vertices, vertex_float_count, out_sd, sd_count);
  if (buffers != SSM_OK) {
    return buffers;
  }
  if (out_result != nullptr) {
    const ssm_status size =
        ssm::abi::check_output_size(context, out_result, kFunction, "out_result");
    if (size != SSM_OK) {
      return size;
    }
  }
  ssm_template_options resolved;
  (void)ssm_template_options_default(&resolved);
  if (options != nullptr) {
    // The first layout ends before age_months.
    const ssm_status read = ssm::abi::read_options(
        context, options, offsetof(ssm_template_options, age_months), kFunction, &resolved);
    if (read != SSM_OK) {
      return read;
    }
    keep_who_defaults_for_older_callers(options->struct_size, &resolved);
  }
  const ssm_status flag = check_flag_option(
      context, kFunction, "ssm_template_options.estimate_scale", resolved.estimate_scale);
  if (flag != SSM_OK) {
    return flag;
  }
  const ssm_status who = check_who_options(context, kFunction, "ssm_template_options",
                                           resolved.age_months, resolved.sex);
  if (who != SSM_OK) {
    return who;
  }
  ssm::fit::MeasurementOptions fit_options;
  for (int c = 0; c < SSM_CONTACT_COUNT; ++c)
    fit_options.soft_tissue_mm[c] = resolved.soft_tissue_mm[c];
  fit_options.measurement_sd_mm = resolved.measurement_sd_mm;
  for (int i = 0; i < SSM_MEASUREMENT_COUNT; ++i) {
    fit_options.min_mm[i] = resolved.min_mm[i];
    fit_options.max_mm[i] = resolved.max_mm[i];
  }
  fit_options.estimate_scale = resolved.estimate_scale != 0;
  fit_options.log_scale_sd = resolved.log_scale_sd;
  fit_options.max_iterations = resolved.max_iterations;
  fit_options.tolerance = resolved.tolerance;
  fit_options.max_residual_mm = resolved.max_residual_mm;
  fit_options.max_mahalanobis = resolved.max_mahalanobis;
  fit_options.age_months = resolved.age_months;
  fit_options.sex = static_cast<ssm::cranio::WhoSex>(resolved.sex);

  ssm::Diagnostics diag;
  ssm::fit::MeasurementFitReport report;
  const Status result = model->fitter.solve(
      measurements_mm, fit_options, std::span<float>(out_weights, weight_count), &report, diag);
  if (out_result != nullptr) {
    ssm_template_result filled;
    ssm::abi::clear_output(&filled);  // padding too: no stack bytes reach the caller
    for (int i = 0; i < SSM_MEASUREMENT_COUNT; ++i) {
      filled.skin_mm[i] = report.skin_mm[i];
      filled.bone_mm[i] = report.bone_mm[i];
      filled.fitted_mm[i] = report.fitted_mm[i];
      filled.residual_mm[i] = report.residual_mm[i];
    }
    filled.scale = report.scale;
    filled.mahalanobis = report.mahalanobis;
    filled.vertex_id = report.vertex_id;
    filled.iterations = report.iterations;
    filled.converged = report.converged ? 1u : 0u;
    fill_age_prior(report.age_prior, &filled);
    if (result == Status::kOk) {
      // The skin-level circumference with the mean soft tissue of the five contacts, as the
      // ssmkit template command reports it.
      double tissue = 0;
      for (int c = 0; c < SSM_CONTACT_COUNT; ++c) {
        tissue += fit_options.soft_tissue_mm[c] / ssm::fit::kContactCount;
      }
      fill_head_indices(model, tissue, resolved.age_months, resolved.sex, &filled);
    }
    ssm::abi::write_output(out_result, filled);
  }
  if (result != Status::kOk) {
    return fail(context, result, "%s: %s", kFunction, diag.message());
  }
  const ssm_status shape = write_template_shape(model, context, kFunction, out_vertices,
                                                vertex_float_count, out_sd, sd_count);
  if (shape != SSM_OK) {
    return shape;
  }
  return SSM_OK;
}

SSM_API ssm_status ssm_measurement_count(size_t* out_count) {
  if (out_count == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_measurement_count: out_count is NULL");
  }
  *out_count = ssm::cranio::kRegistryMeasurementCount;
  return SSM_OK;
}

SSM_API ssm_status ssm_measurement_describe(int32_t id, ssm_measurement_info* out_info) {
  static_assert(SSM_MEASUREMENT_SET_MAX >= ssm::cranio::kRegistryMeasurementCount);
  static_assert(SSM_MEASUREMENT_HEAD_CIRCUMFERENCE == ssm::cranio::kHeadCircumference);
  constexpr const char* kFunction = "ssm_measurement_describe";
  if (out_info == nullptr) {
    return fail(nullptr, Status::kNullArgument, "%s: out_info is NULL", kFunction);
  }
  const ssm_status size = ssm::abi::check_output_size(nullptr, out_info, kFunction, "out_info");
  if (size != SSM_OK) {
    return size;
  }
  const ssm::cranio::MeasurementDefinition* def = ssm::cranio::measurement_definition(id);
  if (def == nullptr) {
    return fail(nullptr, Status::kNotFound, "%s: no measurement has id %d (ids 0..%d)", kFunction,
                id, ssm::cranio::kRegistryMeasurementCount - 1);
  }
  ssm_measurement_info filled;
  ssm::abi::clear_output(&filled);  // padding too: no stack bytes reach the caller
  filled.id = def->id;
  filled.name = def->name;
  filled.abbreviation = def->abbreviation;
  filled.anatomical = def->anatomical;
  filled.on_model = def->on_model;
  filled.instrument = static_cast<ssm_instrument>(def->instrument);
  filled.instrument_name = ssm::cranio::instrument_name(def->instrument);
  filled.skin_contacts = static_cast<uint32_t>(def->skin_contacts);
  filled.soft_tissue_factor = def->soft_tissue_factor;
  filled.reading_sd_mm = def->reading_sd_mm;
  filled.min_mm = def->min_mm;
  filled.max_mm = def->max_mm;
  filled.version = def->version;
  ssm::abi::write_output(out_info, filled);
  return SSM_OK;
}

SSM_API ssm_status ssm_measurement_find(const char* name, int32_t* out_id) {
  if (name == nullptr || out_id == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_measurement_find: %s is NULL",
                name == nullptr ? "name" : "out_id");
  }
  const int id = ssm::cranio::find_measurement(name);
  if (id < 0) {
    return fail(nullptr, Status::kNotFound,
                "ssm_measurement_find: no measurement is called "
                "'%.64s'",
                name);
  }
  *out_id = id;
  return SSM_OK;
}

SSM_API ssm_status ssm_template_set_options_default(ssm_template_set_options* options) {
  if (options == nullptr) {
    return fail(nullptr, Status::kNullArgument,
                "ssm_template_set_options_default: options is NULL");
  }
  const ssm::fit::MeasurementSetOptions defaults;
  options->struct_size = sizeof(ssm_template_set_options);
  options->soft_tissue_mm = defaults.soft_tissue_mm;
  options->estimate_scale = defaults.estimate_scale ? 1u : 0u;
  options->log_scale_sd = defaults.log_scale_sd;
  options->max_iterations = defaults.max_iterations;
  options->tolerance = defaults.tolerance;
  options->max_residual_mm = defaults.max_residual_mm;
  options->max_mahalanobis = defaults.max_mahalanobis;
  options->head_frame = 0;
  options->age_months = -1;
  options->sex = SSM_SEX_UNKNOWN;
  return SSM_OK;
}

SSM_API ssm_status ssm_template_from_measurement_set(
    ssm_model* handle, const ssm_measurement_value* values, size_t value_count,
    const ssm_template_set_options* options, float* out_weights, size_t weight_count,
    float* out_vertices, size_t vertex_float_count, float* out_sd, size_t sd_count,
    ssm_template_set_result* out_result) {
  constexpr const char* kFunction = "ssm_template_from_measurement_set";
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kModel, Use::kExclusive, Use::kShared,
                                       ssm::abi::kNoPool, kFunction, "model");
  if (status != SSM_OK) {
    return status;
  }
  ssm_model* model = lease.object<ssm_model>();
  const ssm_context* context = model->context;
  if ((values == nullptr && value_count > 0) || out_weights == nullptr) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", kFunction,
                out_weights != nullptr ? "values" : "out_weights");
  }
  if (!model->fitter.ready()) {
    return fail(context, model->fitter_error.code(), "%s: %s", kFunction,
                model->fitter_error.message());
  }
  const ModelView& view = model->projector.view();
  const ssm_status buffers = check_template_buffers(
      context, kFunction, view, weight_count, out_vertices, vertex_float_count, out_sd, sd_count);
  if (buffers != SSM_OK) {
    return buffers;
  }
  if (out_result != nullptr) {
    const ssm_status size =
        ssm::abi::check_output_size(context, out_result, kFunction, "out_result");
    if (size != SSM_OK) {
      return size;
    }
  }
  ssm_template_set_options resolved;
  (void)ssm_template_set_options_default(&resolved);
  if (options != nullptr) {
    const ssm_status read = ssm::abi::read_options(
        context, options, offsetof(ssm_template_set_options, age_months), kFunction, &resolved);
    if (read != SSM_OK) {
      return read;
    }
    keep_who_defaults_for_older_callers(options->struct_size, &resolved);
  }
  for (const auto& [field, value] :
       {std::pair{"ssm_template_set_options.estimate_scale", resolved.estimate_scale},
        std::pair{"ssm_template_set_options.head_frame", resolved.head_frame}}) {
    const ssm_status flag = check_flag_option(context, kFunction, field, value);
    if (flag != SSM_OK) {
      return flag;
    }
  }
  const ssm_status who = check_who_options(context, kFunction, "ssm_template_set_options",
                                           resolved.age_months, resolved.sex);
  if (who != SSM_OK) {
    return who;
  }
  const bool with_age = resolved.age_months != -1;
  if ((!with_age && value_count < 2) || value_count > size_t{ssm::fit::kMaxSetMeasurements}) {
    return fail(context, Status::kInvalidArgument,
                "%s: value_count is %zu (a template needs 2 to %d distinct measurements; with "
                "an age and sex 0 to %d)",
                kFunction, value_count, ssm::fit::kMaxSetMeasurements,
                ssm::fit::kMaxSetMeasurements);
  }
  ssm::fit::MeasurementSetOptions fit_options;
  fit_options.age_months = resolved.age_months;
  fit_options.sex = static_cast<ssm::cranio::WhoSex>(resolved.sex);
  fit_options.soft_tissue_mm = resolved.soft_tissue_mm;
  fit_options.estimate_scale = resolved.estimate_scale != 0;
  fit_options.log_scale_sd = resolved.log_scale_sd;
  fit_options.max_iterations = resolved.max_iterations;
  fit_options.tolerance = resolved.tolerance;
  fit_options.max_residual_mm = resolved.max_residual_mm;
  fit_options.max_mahalanobis = resolved.max_mahalanobis;
  ssm::fit::MeasurementInput inputs[ssm::fit::kMaxSetMeasurements];
  for (size_t i = 0; i < value_count; ++i) {
    inputs[i].id = values[i].id;
    inputs[i].skin_mm = values[i].value_mm;
    inputs[i].sd_mm = values[i].sd_mm;
  }

  ssm::Diagnostics diag;
  ssm::fit::MeasurementSetReport report;
  const Status result = model->fitter.solve_set(
      std::span<const ssm::fit::MeasurementInput>(inputs, value_count), fit_options,
      std::span<float>(out_weights, weight_count), &report, diag);
  if (out_result != nullptr) {
    ssm_template_set_result filled;
    ssm::abi::clear_output(&filled);  // padding too: no stack bytes reach the caller
    filled.count = static_cast<uint32_t>(report.count);
    for (int i = 0; i < report.count; ++i) {
      filled.id[i] = report.id[i];
      filled.skin_mm[i] = report.skin_mm[i];
      filled.bone_mm[i] = report.bone_mm[i];
      filled.sd_mm[i] = report.sd_mm[i];
      filled.fitted_mm[i] = report.fitted_mm[i];
      filled.residual_mm[i] = report.residual_mm[i];
    }
    for (int i = 0; i < ssm::cranio::kRegistryMeasurementCount; ++i) {
      filled.template_mm[i] = report.template_mm[i];
    }
    for (int i = 0; i < 12; ++i) {
      filled.landmarks_mm[i] = report.landmarks_mm[i];
      filled.head_frame[i] = report.head_frame[i];
    }
    const double length = report.template_mm[ssm::cranio::kHeadLength];
    filled.cephalic_index =
        length > 0 ? 100.0 * report.template_mm[ssm::cranio::kHeadBreadth] / length : 0.0;
    filled.scale = report.scale;
    filled.mahalanobis = report.mahalanobis;
    filled.iterations = report.iterations;
    filled.converged = report.converged ? 1u : 0u;
    fill_age_prior(report.age_prior, &filled);
    if (result == Status::kOk) {
      fill_head_indices(model, fit_options.soft_tissue_mm, resolved.age_months, resolved.sex,
                        &filled);
    }
    ssm::abi::write_output(out_result, filled);
  }
  if (result != Status::kOk) {
    return fail(context, result, "%s: %s", kFunction, diag.message());
  }
  const ssm_status shape = write_template_shape(model, context, kFunction, out_vertices,
                                                vertex_float_count, out_sd, sd_count);
  if (shape != SSM_OK) {
    return shape;
  }
  if (out_vertices != nullptr && resolved.head_frame != 0) {
    ssm::cranio::to_head_frame(report.head_frame,
                               std::span<float>(out_vertices, 3 * size_t{view.point_count}));
  }
  return SSM_OK;
}

SSM_API ssm_status ssm_fit_options_default(ssm_fit_options* options) {
  if (options == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_fit_options_default: options is NULL");
  }
  const ssm::fit::SurfaceFitterOptions defaults;
  options->struct_size = sizeof(ssm_fit_options);
  options->noise_sd_mm = defaults.noise_sd_mm;
  options->estimate_scale = defaults.estimate_scale ? 1u : 0u;
  options->max_iterations = defaults.max_iterations;
  options->tolerance = defaults.tolerance;
  options->coarse_points = defaults.coarse_points;
  options->max_mahalanobis = defaults.max_mahalanobis;
  options->mahalanobis_policy = static_cast<uint32_t>(defaults.mahalanobis_policy);
  options->skin = defaults.skin ? 1u : 0u;
  options->soft_tissue_mm = nullptr;
  options->soft_tissue_count = 0;
  options->align = defaults.align ? 1u : 0u;
  options->target_units_mm = defaults.target_units_mm;
  options->robust = defaults.robust ? 1u : 0u;
  options->landmark_count = 0;
  for (double& c : options->landmarks) c = 0;
  options->landmark_weight = defaults.landmark_weight;
  return SSM_OK;
}

SSM_API ssm_status ssm_fit_surface(ssm_model* handle, const float* target_positions,
                                   size_t point_count, const uint32_t* target_triangles,
                                   size_t triangle_count, const uint8_t* roi, size_t roi_count,
                                   const ssm_fit_options* options, float* out_weights,
                                   size_t weight_count, float* out_vertices,
                                   size_t vertex_float_count, ssm_fit_result* out_result) {
  constexpr const char* kFunction = "ssm_fit_surface";
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kModel, Use::kExclusive, Use::kShared,
                                       ssm::abi::kFitPool, kFunction, "model");
  if (status != SSM_OK) {
    return status;
  }
  ssm_model* model = lease.object<ssm_model>();
  const ssm_context* context = model->context;
  if (target_positions == nullptr || out_weights == nullptr) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", kFunction,
                target_positions == nullptr ? "target_positions" : "out_weights");
  }
  if (target_triangles == nullptr && triangle_count != 0) {
    return fail(context, Status::kNullArgument,
                "%s: target_triangles is NULL but triangle_count is %zu", kFunction,
                triangle_count);
  }
  if (roi == nullptr && roi_count != 0) {
    return fail(context, Status::kNullArgument, "%s: roi is NULL but roi_count is %zu", kFunction,
                roi_count);
  }
  if (!model->surface_fitter.ready()) {
    return fail(context, Status::kUnsupported, "%s: %s", kFunction,
                model->surface_fitter_error.message());
  }
  const ModelView& view = model->projector.view();
  if (point_count == 0) {
    return fail(context, Status::kInvalidArgument, "%s: the target is empty (point_count 0)",
                kFunction);
  }
  if (point_count > model->surface_fitter.max_points()) {
    return fail(context, Status::kBufferTooSmall,
                "%s: the target has %zu points, the model was opened for at most %u (see "
                "ssm_model_open_options.max_fit_points)",
                kFunction, point_count, model->surface_fitter.max_points());
  }
  if (triangle_count > model->surface_fitter.max_triangles()) {
    return fail(context, Status::kBufferTooSmall,
                "%s: the target has %zu triangles, the model was opened for at most %u (see "
                "ssm_model_open_options.max_fit_triangles)",
                kFunction, triangle_count, model->surface_fitter.max_triangles());
  }
  if (roi != nullptr && roi_count != view.point_count) {
    return fail(context, Status::kInvalidArgument,
                "%s: roi_count is %zu, the model has %u vertices", kFunction, roi_count,
                view.point_count);
  }
  if (weight_count < view.mode_count) {
    return fail(context, Status::kBufferTooSmall,
                "%s: weight_count %zu is smaller than the model's %u modes", kFunction,
                weight_count, view.mode_count);
  }
  if (out_vertices != nullptr && vertex_float_count < 3 * size_t{view.point_count}) {
    return fail(context, Status::kBufferTooSmall,
                "%s: vertex_float_count %zu is smaller than 3 x %u points", kFunction,
                vertex_float_count, view.point_count);
  }
  if (out_result != nullptr) {
    const ssm_status size =
        ssm::abi::check_output_size(context, out_result, kFunction, "out_result");
    if (size != SSM_OK) {
      return size;
    }
  }
  ssm_fit_options resolved;
  (void)ssm_fit_options_default(&resolved);
  if (options != nullptr) {
    const ssm_status read = ssm::abi::read_options(
        context, options, offsetof(ssm_fit_options, max_mahalanobis), kFunction, &resolved);
    if (read != SSM_OK) {
      return read;
    }
  }
  const ssm_status flag = check_flag_option(context, kFunction, "ssm_fit_options.estimate_scale",
                                            resolved.estimate_scale);
  if (flag != SSM_OK) {
    return flag;
  }
  const ssm_status skin_flag =
      check_flag_option(context, kFunction, "ssm_fit_options.skin", resolved.skin);
  if (skin_flag != SSM_OK) {
    return skin_flag;
  }
  if (resolved.mahalanobis_policy != SSM_FIT_REFUSE &&
      resolved.mahalanobis_policy != SSM_FIT_CONSTRAIN) {
    return fail(context, Status::kInvalidArgument,
                "%s: ssm_fit_options.mahalanobis_policy is %u (must be SSM_FIT_REFUSE 0 or "
                "SSM_FIT_CONSTRAIN 1)",
                kFunction, resolved.mahalanobis_policy);
  }
  if ((resolved.soft_tissue_mm == nullptr) != (resolved.soft_tissue_count == 0)) {
    return fail(context, Status::kNullArgument,
                "%s: ssm_fit_options.soft_tissue_mm is %s but soft_tissue_count is %zu", kFunction,
                resolved.soft_tissue_mm == nullptr ? "NULL" : "set", resolved.soft_tissue_count);
  }
  ssm::fit::SurfaceFitterOptions fit_options;
  fit_options.noise_sd_mm = resolved.noise_sd_mm;
  fit_options.estimate_scale = resolved.estimate_scale != 0;
  fit_options.max_iterations = resolved.max_iterations;
  fit_options.tolerance = resolved.tolerance;
  fit_options.coarse_points = resolved.coarse_points;
  fit_options.max_mahalanobis = resolved.max_mahalanobis;
  fit_options.mahalanobis_policy =
      static_cast<ssm::fit::MahalanobisPolicy>(resolved.mahalanobis_policy);
  fit_options.skin = resolved.skin != 0;
  fit_options.soft_tissue_mm =
      std::span<const float>(resolved.soft_tissue_mm, resolved.soft_tissue_count);
  for (const auto& [name, value] : {std::pair{"ssm_fit_options.align", resolved.align},
                                    std::pair{"ssm_fit_options.robust", resolved.robust}}) {
    const ssm_status checked = check_flag_option(context, kFunction, name, value);
    if (checked != SSM_OK) {
      return checked;
    }
  }
  if (resolved.landmark_count != 0 && resolved.landmark_count != 3) {
    return fail(context, Status::kInvalidArgument,
                "%s: ssm_fit_options.landmark_count is %u (must be 0 or 3: porion left, porion "
                "right, nasion)",
                kFunction, resolved.landmark_count);
  }
  fit_options.align = resolved.align != 0;
  fit_options.robust = resolved.robust != 0;
  fit_options.target_units_mm = resolved.target_units_mm;
  fit_options.landmark_weight = resolved.landmark_weight;
  fit_options.landmarks =
      std::span<const double>(resolved.landmarks, resolved.landmark_count == 3 ? 9 : 0);

  ssm::Diagnostics diag;
  ssm::fit::SurfaceFitResult result;
  const Status fitted = model->surface_fitter.fit(
      std::span<const float>(target_positions, 3 * point_count),
      std::span<const uint32_t>(target_triangles, 3 * triangle_count),
      std::span<const uint8_t>(roi, roi_count), fit_options,
      std::span<float>(out_weights, weight_count),
      out_vertices != nullptr ? std::span<float>(out_vertices, vertex_float_count)
                              : std::span<float>(),
      &result, diag);
  const bool refused_shape =
      fitted == Status::kImplausible && result.verdict == ssm::fit::FitVerdict::kImplausible;
  if (out_result != nullptr &&
      (fitted == Status::kOk || fitted == Status::kNotConverged || refused_shape)) {
    ssm_fit_result filled;
    ssm::abi::clear_output(&filled);  // padding too: no stack bytes reach the caller
    from_similarity(result.transform, &filled.transform);
    filled.energy = result.energy;
    filled.mahalanobis = result.mahalanobis;
    filled.iterations = result.iterations;
    filled.converged = result.converged ? 1u : 0u;
    ssm::abi::to_c(result.model_to_target, &filled.model_to_target);
    ssm::abi::to_c(result.target_to_model, &filled.target_to_model);
    filled.average_symmetric = result.average_symmetric;
    filled.rms_symmetric = result.rms_symmetric;
    filled.max_symmetric = result.max_symmetric;
    filled.noise_sd_mm = result.noise_sd_mm;
    filled.max_mahalanobis = result.max_mahalanobis;
    filled.verdict = static_cast<uint32_t>(result.verdict);
    filled.constrain_steps = result.constrain_steps;
    filled.target_units_mm = result.target_units_mm;
    filled.units_detected = result.units_detected ? 1u : 0u;
    filled.alignment_hypotheses = result.alignment_hypotheses;
    filled.alignment_chosen = result.alignment_chosen;
    filled.target_used = result.target_used;
    filled.target_outside_roi = result.target_outside_roi;
    filled.target_on_model_boundary = result.target_on_model_boundary;
    filled.target_beyond_bound = result.target_beyond_bound;
    filled.target_normal_mismatch = result.target_normal_mismatch;
    filled.target_used_fraction = result.target_used_fraction;
    filled.model_used_fraction = result.model_used_fraction;
    filled.robust_bound_mm = result.robust_bound_mm;
    filled.landmark_rms_mm = result.landmark_rms_mm;
    ssm::abi::write_output(out_result, filled);
  }
  if (fitted != Status::kOk) {
    return fail(context, fitted, "%s: %s", kFunction, diag.message());
  }
  return SSM_OK;
}

}  // extern "C"
