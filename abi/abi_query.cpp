// The query engine behind the C ABI: scenes live in the context's arena; queries validate their
// inputs (NULL, NaN, sizes) and then run without allocating.
#include <cmath>
#include <cstddef>
#include <limits>
#include <new>

#include "abi/abi_handles.h"
#include "abi/abi_internal.h"
#include "core/raw_enum.h"
#include "query/batch_queries.h"
#include "query/surface_distance.h"
#include "query/triangle_scene.h"

struct ssm_scene {
  static constexpr uint64_t kAliveMagic = 0x73736d2d73636e31ull;  // "ssm-scn1"
  static constexpr uint64_t kDeadMagic = 0x73736d2d73636e30ull;

  uint64_t magic;
  ssm_context* context;
  ssm_scene* next;
  ssm::Arena::Mark arena_start;  // where this scene's arena space began
  ssm::Arena::Mark arena_end;
  ssm::query::TriangleScene scene;
};

static_assert(SSM_MAX_RAY_COORDINATE == ssm::query::kMaxRayCoordinate);

namespace {

using ssm::Status;
using ssm::abi::fail;
using ssm::abi::Kind;
using ssm::abi::Lease;
using ssm::abi::Use;

ssm_status resolve_scene_options(const ssm_context* context, const ssm_scene_options* given,
                                 const char* function, ssm_scene_options* out) {
  (void)ssm_scene_options_default(out);
  if (given == nullptr) {
    return SSM_OK;
  }
  const ssm_status status = ssm::abi::read_options(
      context, given, offsetof(ssm_scene_options, ring_certificates), function, out);
  if (status != SSM_OK) {
    return status;
  }
  const long long quality = ssm::raw_enum_value(out->build_quality);
  if (quality < SSM_BUILD_QUALITY_LOW || quality > SSM_BUILD_QUALITY_HIGH) {
    return fail(context, Status::kInvalidArgument,
                "%s: build_quality %lld is not LOW, MEDIUM or HIGH", function, quality);
  }
  if (out->max_hits_per_ray == 0 || out->max_hits_per_ray > (1u << 20)) {
    return fail(context, Status::kInvalidArgument, "%s: max_hits_per_ray %u is outside [1, 2^20]",
                function, out->max_hits_per_ray);
  }
  if (out->ring_certificates > 1) {
    return fail(context, Status::kInvalidArgument, "%s: ring_certificates %u is not 0 or 1",
                function, out->ring_certificates);
  }
  return SSM_OK;
}

ssm::query::SceneOptions to_scene_options(const ssm_scene_options& options) {
  ssm::query::SceneOptions result;
  result.quality = static_cast<RTCBuildQuality>(options.build_quality);
  result.memory_budget_bytes = options.memory_budget_bytes;
  result.max_hits_per_ray = options.max_hits_per_ray;
  result.ring_certificates = options.ring_certificates == 1;
  return result;
}

// Every coordinate finite: NaN or infinity in a query is the caller's error, named by index.
ssm_status check_finite(const ssm_context* context, const float* values, size_t triples,
                        const char* what, const char* function) {
  for (size_t i = 0; i < 3 * triples; ++i) {
    if (!std::isfinite(values[i])) {
      return fail(context, Status::kNonFinite, "%s: %s %zu has a non-finite coordinate (%g)",
                  function, what, i / 3, static_cast<double>(values[i]));
    }
  }
  return SSM_OK;
}

ssm_status check_rays(ssm_context* context, const float* origins, const float* directions,
                      size_t count, const char* function) {
  if (count > 0 && (origins == nullptr || directions == nullptr)) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", function,
                origins == nullptr ? "origins" : "directions");
  }
  const Status status = ssm::query::check_rays(origins, directions, count, context->error);
  if (status != Status::kOk) {
    (void)context->error.add_context("%s: ", function);
    return ssm::abi::to_c(status);
  }
  return SSM_OK;
}

}  // namespace

namespace ssm::abi {

void destroy_all_scenes(ssm_context* context) {
  for (ssm_scene* scene = context->scenes; scene != nullptr;) {
    ssm_scene* next = scene->next;
    scene->scene.~TriangleScene();
    scene->magic = ssm_scene::kDeadMagic;
    scene = next;
  }
  context->scenes = nullptr;
  context->query_device.destroy();
}

}  // namespace ssm::abi

extern "C" {

SSM_API ssm_status ssm_scene_options_default(ssm_scene_options* options) {
  if (options == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_scene_options_default: options is NULL");
  }
  options->struct_size = sizeof(ssm_scene_options);
  options->build_quality = SSM_BUILD_QUALITY_MEDIUM;
  options->memory_budget_bytes = 0;
  options->max_hits_per_ray = 256;
  options->reserved = 0;
  options->ring_certificates = 0;
  return SSM_OK;
}

SSM_API ssm_status ssm_scene_memory_required(const ssm_context* handle, uint32_t vertex_count,
                                             uint32_t triangle_count,
                                             const ssm_scene_options* options,
                                             ssm_scene_memory* out_memory) {
  const char* function = "ssm_scene_memory_required";
  Lease lease;
  ssm_status status = lease.take(handle, Kind::kContext, Use::kShared, Use::kNone,
                                 ssm::abi::kNoPool, function, "context");
  if (status != SSM_OK) return status;
  const ssm_context* context = lease.context();
  if (out_memory == nullptr) {
    return fail(context, Status::kNullArgument, "%s: out_memory is NULL", function);
  }
  const ssm_status size = ssm::abi::check_output_size(context, out_memory, function, "out_memory");
  if (size != SSM_OK) return size;
  ssm_scene_options resolved;
  status = resolve_scene_options(context, options, function, &resolved);
  if (status != SSM_OK) return status;
  unsigned threads = context->thread_count;
  if (context->query_device.created()) {
    threads = context->query_device.thread_count();
  } else if (threads == 0) {
    threads = ssm::ThreadPool::kMaxThreads;  // not started yet: assume the most
  }
  const ssm::query::SceneOptions scene_options = to_scene_options(resolved);
  ssm_scene_memory filled;
  ssm::abi::clear_output(&filled);  // padding too: no stack bytes reach the caller
  filled.arena_bytes = sizeof(ssm_scene) + alignof(ssm_scene) +
                       ssm::query::TriangleScene::arena_bytes_required(vertex_count, triangle_count,
                                                                       threads, scene_options);
  ssm::query::TriangleScene::embree_bytes_estimate(
      triangle_count, scene_options, &filled.embree_steady_bytes, &filled.embree_peak_bytes);
  ssm::abi::write_output(out_memory, filled);
  return SSM_OK;
}

SSM_API ssm_status ssm_scene_create(ssm_context* handle, const float* vertices,
                                    uint32_t vertex_count, const uint32_t* triangles,
                                    uint32_t triangle_count, const ssm_scene_options* options,
                                    ssm_scene** out_scene) {
  const char* function = "ssm_scene_create";
  Lease lease;  // the arena grows and the device may start: no other call on the context
  ssm_status status = lease.take(handle, Kind::kContext, Use::kExclusive, Use::kNone,
                                 ssm::abi::kNoPool, function, "context");
  if (status != SSM_OK) return status;
  ssm_context* context = lease.context();
  if (out_scene == nullptr) {
    return fail(context, Status::kNullArgument, "%s: out_scene is NULL", function);
  }
  *out_scene = nullptr;
  ssm_scene_options resolved;
  status = resolve_scene_options(context, options, function, &resolved);
  if (status != SSM_OK) return status;
  if (!context->query_device.created()) {
    const Status device_status =
        context->query_device.create(context->thread_count, context->error);
    if (device_status != Status::kOk) {
      (void)context->error.add_context("%s: ", function);
      return ssm::abi::to_c(device_status);
    }
  }
  const ssm::Arena::Mark start = context->arena.mark();
  void* memory = context->arena.allocate(sizeof(ssm_scene), alignof(ssm_scene));
  if (memory == nullptr) {
    return fail(context, Status::kOutOfMemory,
                "%s: the context arena has %zu bytes free, not enough for a scene handle", function,
                context->arena.available());
  }
  auto* scene = new (memory) ssm_scene;
  const Status build_status =
      scene->scene.build(context->query_device, vertices, vertex_count, triangles, triangle_count,
                         to_scene_options(resolved), context->arena, context->error);
  if (build_status != Status::kOk) {
    scene->~ssm_scene();
    context->arena.reset(start);
    (void)context->error.add_context("%s: ", function);
    return ssm::abi::to_c(build_status);
  }
  void* scene_handle = ssm::abi::register_handle(Kind::kScene, scene, handle);
  if (scene_handle == nullptr) {
    scene->~ssm_scene();
    context->arena.reset(start);
    return fail(context, Status::kOutOfMemory,
                "%s: the handle table is full (%zu contexts, models and scenes are open; "
                "destroy some)",
                function, ssm::abi::kHandleSlots);
  }
  scene->magic = ssm_scene::kAliveMagic;
  scene->context = context;
  scene->arena_start = start;
  scene->arena_end = context->arena.mark();
  scene->next = context->scenes;
  context->scenes = scene;
  context->log.log(ssm::LogLevel::kDebug,
                   "%s: %u vertices, %u triangles, %zu arena bytes, %lld Embree bytes (peak %lld)",
                   function, vertex_count, triangle_count, scene->arena_end - start,
                   static_cast<long long>(scene->scene.embree_steady_bytes()),
                   static_cast<long long>(scene->scene.embree_peak_bytes()));
  *out_scene = static_cast<ssm_scene*>(scene_handle);
  return SSM_OK;
}

SSM_API ssm_status ssm_scene_destroy(ssm_scene* handle) {
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kScene, Use::kExclusive, Use::kExclusive,
                                       ssm::abi::kNoPool, "ssm_scene_destroy", "scene");
  if (status != SSM_OK) return status;
  ssm_scene* scene = lease.object<ssm_scene>();
  ssm_context* context = scene->context;
  for (ssm_scene** link = &context->scenes; *link != nullptr; link = &(*link)->next) {
    if (*link == scene) {
      *link = scene->next;
      break;
    }
  }
  const bool newest = context->arena.mark() == scene->arena_end;
  const ssm::Arena::Mark start = scene->arena_start;
  scene->scene.~TriangleScene();
  scene->magic = ssm_scene::kDeadMagic;
  if (newest) {
    context->arena.reset(start);  // LIFO: the space is free again
  }
  lease.retire();
  return SSM_OK;
}

SSM_API ssm_status ssm_scene_get_info(const ssm_scene* handle, ssm_scene_info* out_info) {
  const char* function = "ssm_scene_get_info";
  Lease lease;
  ssm_status status = lease.take(handle, Kind::kScene, Use::kShared, Use::kShared,
                                 ssm::abi::kNoPool, function, "scene");
  if (status != SSM_OK) return status;
  const ssm_scene* scene = lease.object<ssm_scene>();
  if (out_info == nullptr) {
    return fail(scene->context, Status::kNullArgument, "%s: out_info is NULL", function);
  }
  const ssm_status size =
      ssm::abi::check_output_size(scene->context, out_info, function, "out_info");
  if (size != SSM_OK) {
    return size;
  }
  const ssm::query::TriangleScene& s = scene->scene;
  ssm_scene_info filled;
  ssm::abi::clear_output(&filled);  // padding too: no stack bytes reach the caller
  filled.vertex_count = s.vertex_count();
  filled.triangle_count = s.triangle_count();
  filled.closed = s.closed() ? 1 : 0;
  filled.boundary_edge_count = s.boundary_edge_count();
  filled.surface_area = s.surface_area();
  filled.arena_bytes = scene->arena_end - scene->arena_start;
  filled.embree_bytes = static_cast<size_t>(s.embree_steady_bytes());
  filled.embree_peak_bytes = static_cast<size_t>(s.embree_peak_bytes());
  ssm::abi::write_output(out_info, filled);
  return SSM_OK;
}

SSM_API ssm_status ssm_scene_closest_points(ssm_scene* handle, const float* points, size_t count,
                                            float max_distance, int signed_distances,
                                            float* out_points, uint32_t* out_triangles,
                                            float* out_barycentrics, float* out_distances) {
  const char* function = "ssm_scene_closest_points";
  Lease lease;
  ssm_status status = lease.take(handle, Kind::kScene, Use::kExclusive, Use::kShared,
                                 ssm::abi::kQueryPool, function, "scene");
  if (status != SSM_OK) return status;
  ssm_scene* scene = lease.object<ssm_scene>();
  const ssm_context* context = scene->context;
  if (count > 0 && points == nullptr) {
    return fail(context, Status::kNullArgument, "%s: points is NULL", function);
  }
  if (std::isnan(max_distance) || max_distance < 0) {
    return fail(context, Status::kInvalidArgument,
                "%s: max_distance %g must be >= 0 (INFINITY for no limit)", function,
                static_cast<double>(max_distance));
  }
  if (signed_distances != 0 && !scene->scene.closed()) {
    return fail(context, Status::kUnsupported,
                "%s: signed distances need a closed mesh; this one has %u boundary edges or is "
                "non-manifold / inconsistently oriented",
                function, scene->scene.boundary_edge_count());
  }
  status = check_finite(context, points, count, "point", function);
  if (status != SSM_OK) return status;
  ssm::query::closest_points(scene->scene, points, count, max_distance, signed_distances != 0,
                             {out_points, out_triangles, out_barycentrics, out_distances});
  return SSM_OK;
}

SSM_API ssm_status ssm_scene_first_hits(ssm_scene* handle, const float* origins,
                                        const float* directions, size_t count, float t_far,
                                        float* out_t, uint32_t* out_triangles,
                                        float* out_barycentrics, float* out_points) {
  const char* function = "ssm_scene_first_hits";
  Lease lease;
  ssm_status status = lease.take(handle, Kind::kScene, Use::kExclusive, Use::kShared,
                                 ssm::abi::kQueryPool, function, "scene");
  if (status != SSM_OK) return status;
  ssm_scene* scene = lease.object<ssm_scene>();
  ssm_context* context = scene->context;
  if (std::isnan(t_far) || t_far <= 0) {
    return fail(context, Status::kInvalidArgument,
                "%s: t_far %g must be > 0 (INFINITY for no limit)", function,
                static_cast<double>(t_far));
  }
  status = check_rays(context, origins, directions, count, function);
  if (status != SSM_OK) return status;
  ssm::query::first_hits(scene->scene, origins, directions, count, t_far,
                         {out_t, out_triangles, out_barycentrics, out_points});
  return SSM_OK;
}

SSM_API ssm_status ssm_scene_thickness(ssm_scene* handle, const float* origins,
                                       const float* directions, size_t count, float* out_thickness,
                                       uint32_t* out_crossings, size_t* out_unresolved) {
  const char* function = "ssm_scene_thickness";
  Lease lease;
  ssm_status status = lease.take(handle, Kind::kScene, Use::kExclusive, Use::kShared,
                                 ssm::abi::kQueryPool, function, "scene");
  if (status != SSM_OK) return status;
  ssm_scene* scene = lease.object<ssm_scene>();
  ssm_context* context = scene->context;
  if (!scene->scene.closed()) {
    return fail(context, Status::kUnsupported,
                "%s: thickness needs a closed mesh; this one has %u boundary edges or is "
                "non-manifold / inconsistently oriented",
                function, scene->scene.boundary_edge_count());
  }
  if (count > 0 && out_thickness == nullptr) {
    return fail(context, Status::kNullArgument, "%s: out_thickness is NULL", function);
  }
  status = check_rays(context, origins, directions, count, function);
  if (status != SSM_OK) return status;
  size_t unresolved = 0;
  size_t overflowed = 0;
  ssm::query::thickness(scene->scene, origins, directions, count, out_thickness, out_crossings,
                        &unresolved, &overflowed);
  if (out_unresolved != nullptr) *out_unresolved = unresolved;
  if (overflowed > 0) {
    return fail(context, Status::kBufferTooSmall,
                "%s: %zu rays crossed the surface more than max_hits_per_ray = %u times (their "
                "thickness is NaN); create the scene with a larger max_hits_per_ray",
                function, overflowed, scene->scene.max_hits_per_ray());
  }
  return SSM_OK;
}

SSM_API ssm_status ssm_scene_all_hits(ssm_scene* handle, const float origin[3],
                                      const float direction[3], float* out_t,
                                      uint32_t* out_triangles, size_t capacity, size_t* out_count) {
  const char* function = "ssm_scene_all_hits";
  Lease lease;
  ssm_status status = lease.take(handle, Kind::kScene, Use::kExclusive, Use::kShared,
                                 ssm::abi::kNoPool, function, "scene");
  if (status != SSM_OK) return status;
  ssm_scene* scene = lease.object<ssm_scene>();
  ssm_context* context = scene->context;
  if (out_count == nullptr || (capacity > 0 && out_t == nullptr)) {
    return fail(context, Status::kNullArgument, "%s: %s is NULL", function,
                out_count == nullptr ? "out_count" : "out_t");
  }
  *out_count = 0;
  status = check_rays(context, origin, direction, 1, function);
  if (status != SSM_OK) return status;
  // Gathered in the scene's worker-0 hit buffer (free outside batch calls), then copied out.
  ssm::query::Ray ray;
  for (int k = 0; k < 3; ++k) {
    ray.origin[k] = origin[k];
    ray.direction[k] = direction[k];
  }
  std::span<const ssm::query::RayHit> hits;
  const Status hit_status = scene->scene.all_hits(ray, 0, &hits);
  const size_t stored = hits.size() < capacity ? hits.size() : capacity;
  for (size_t i = 0; i < stored; ++i) {
    out_t[i] = hits[i].t;
    if (out_triangles != nullptr) out_triangles[i] = hits[i].triangle;
  }
  *out_count = stored;
  if (hit_status != Status::kOk) {
    return fail(context, Status::kBufferTooSmall,
                "%s: the ray crosses the surface more than max_hits_per_ray = %u times", function,
                scene->scene.max_hits_per_ray());
  }
  if (hits.size() > capacity) {
    return fail(context, Status::kBufferTooSmall,
                "%s: the ray crosses the surface %zu times, but capacity is %zu", function,
                hits.size(), capacity);
  }
  return SSM_OK;
}

SSM_API ssm_status ssm_surface_distance(const ssm_scene* a_handle, const ssm_scene* b_handle,
                                        const uint8_t* roi_a, const uint8_t* roi_b,
                                        float* out_per_vertex_a, float* out_per_vertex_b,
                                        ssm_surface_distance_report* out_report) {
  const char* function = "ssm_surface_distance";
  // Exclusive on the context: the measurement's scratch comes from the context's arena.
  Lease lease;
  ssm_status status = lease.take(a_handle, Kind::kScene, Use::kExclusive, Use::kExclusive,
                                 ssm::abi::kQueryPool, function, "a");
  if (status == SSM_OK) status = lease.take_second(b_handle, Use::kExclusive, function, "b");
  if (status != SSM_OK) return status;
  const ssm_scene* a = lease.object<ssm_scene>();
  const ssm_scene* b = lease.second<ssm_scene>();
  ssm_context* context = a->context;
  if (out_report == nullptr) {
    return fail(context, Status::kNullArgument, "%s: out_report is NULL", function);
  }
  const ssm_status size = ssm::abi::check_output_size(context, out_report, function, "out_report");
  if (size != SSM_OK) return size;
  ssm::query::SurfaceDistanceOptions options;
  options.roi_a = roi_a;
  options.roi_b = roi_b;
  options.per_vertex_a = out_per_vertex_a;
  options.per_vertex_b = out_per_vertex_b;
  ssm::query::SurfaceDistanceReport report;
  const Status distance_status = ssm::query::surface_distance(
      a->scene, b->scene, options, context->arena, &report, context->error);
  if (distance_status != Status::kOk) {
    (void)context->error.add_context("%s: ", function);
    return ssm::abi::to_c(distance_status);
  }

  ssm_surface_distance_report filled;
  ssm::abi::clear_output(&filled);  // padding too: no stack bytes reach the caller
  ssm::abi::to_c(report.a_to_b, &filled.a_to_b);
  ssm::abi::to_c(report.b_to_a, &filled.b_to_a);
  filled.average_symmetric = report.average_symmetric;
  filled.rms_symmetric = report.rms_symmetric;
  filled.max_symmetric = report.max_symmetric;
  filled.squared_symmetric = report.squared_symmetric;
  ssm::abi::write_output(out_report, filled);
  return SSM_OK;
}

}  // extern "C"

namespace ssm::abi {

// For the X-ray images (abi_xray.cpp), which need the query scene but not the struct.
const query::TriangleScene& triangle_scene(const ssm_scene* scene) { return scene->scene; }
ssm_context* scene_context(const ssm_scene* scene) { return scene->context; }

}  // namespace ssm::abi
