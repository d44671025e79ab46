#include "query/triangle_scene.h"

#include "core/raw_enum.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ssm::query {
namespace {

constexpr size_t kPositionPadding = 4;  // floats after the last vertex: Embree's 16-byte loads
// Measured with Embree 3.13.5 on a 2-core Debian 12 machine: ~67 bytes
// per triangle steady, build peaks up to 2.5x that. HIGH quality (spatial splits) takes more.
constexpr size_t kEmbreeSteadyBytesPerTriangle = 80;
constexpr double kEmbreePeakFactor = 2.5;

struct EdgeRecord {
  uint32_t low;
  uint32_t high;
  uint32_t corner;  // 3 * triangle + local edge index (edge e runs from corner e to e+1)
  bool operator<(const EdgeRecord& other) const {
    return low != other.low ? low < other.low : high < other.high;
  }
};

struct MortonKey {
  uint64_t code;
  uint32_t triangle;
  bool operator<(const MortonKey& other) const {
    return code != other.code ? code < other.code : triangle < other.triangle;
  }
};

// Interleaves the low 21 bits of x with two zero bits after each.
uint64_t spread_bits(uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffull;
  x = (x | x << 16) & 0x1f0000ff0000ffull;
  x = (x | x << 8) & 0x100f00f00f00f00full;
  x = (x | x << 4) & 0x10c30c30c30c30c3ull;
  x = (x | x << 2) & 0x1249249249249249ull;
  return x;
}

Vec3d vertex(const float* positions, uint32_t index) {
  const float* p = positions + 3 * size_t{index};
  return {p[0], p[1], p[2]};
}

void store(float* out, const Vec3d& value) {
  out[0] = static_cast<float>(value.x);
  out[1] = static_cast<float>(value.y);
  out[2] = static_cast<float>(value.z);
}

Vec3d normalized(const Vec3d& value) {
  const double length = std::sqrt(squared_norm(value));
  return length > 0 ? (1 / length) * value : Vec3d{};
}

double angle_between(const Vec3d& a, const Vec3d& b) {
  return std::atan2(std::sqrt(squared_norm(cross(a, b))), dot(a, b));
}

// State of one closest-point query, shared with Embree's callback.
struct PointQueryState {
  const TriangleRecord* records;
  float slack;
  float bound_radius;  // a conservative upper bound of the best distance (inf at first)
  float query[3];
  Vec3d point;
  double best_squared_distance;
  uint32_t best_triangle;
  uint32_t best_record;
  TrianglePoint best;
};

bool better(double squared_distance, uint32_t triangle, const PointQueryState& state) {
  return squared_distance < state.best_squared_distance ||
         (squared_distance == state.best_squared_distance && triangle < state.best_triangle);
}

// A query state that has seen nothing yet.
PointQueryState start_query(const TriangleRecord* records, float slack, const float point[3],
                            float max_distance) {
  const double max_d = static_cast<double>(max_distance);
  const float bound_radius = std::isinf(max_distance) ? std::numeric_limits<float>::infinity()
                                                      : max_distance * (1 + 1e-5f) + slack;
  return PointQueryState{
      records,
      slack,
      bound_radius,
      {point[0], point[1], point[2]},
      {point[0], point[1], point[2]},
      std::isinf(max_d) ? std::numeric_limits<double>::infinity() : max_d * max_d,
      kInvalidId,
      kInvalidId,
      {}};
}

bool take_result(const PointQueryState& state, ClosestPoint* out) {
  if (state.best_triangle == kInvalidId) {
    return false;
  }
  store(out->point, state.best.point);
  out->triangle = state.best_triangle;
  out->u = static_cast<float>(state.best.u);
  out->v = static_cast<float>(state.best.v);
  out->distance = static_cast<float>(std::sqrt(state.best_squared_distance));
  out->feature = state.best.feature;
  return true;
}

// Makes `candidate` (record `record`, caller's triangle id `triangle`) the best so far and
// shrinks the search radius to it. Returns true when the radius shrank.
bool accept(const TrianglePoint& candidate, uint32_t triangle, uint32_t record,
            PointQueryState* state, float* query_radius) {
  state->best = candidate;
  state->best_triangle = triangle;
  state->best_record = record;
  state->best_squared_distance = candidate.squared_distance;
  state->bound_radius =
      static_cast<float>(std::sqrt(candidate.squared_distance) * (1 + 1e-5)) + state->slack;
  // A little slack keeps nodes at exactly the best distance in the search, so exact ties
  // (a point on a shared vertex) are all seen and the lowest triangle id wins, as brute force.
  const double slack_radius = std::sqrt(candidate.squared_distance) * (1 + 1e-6) + 1e-12;
  const float radius = static_cast<float>(slack_radius);
  if (radius < *query_radius) {
    *query_radius = radius;
    return true;
  }
  return false;
}

// Embree's query for the ball about p (the 3.13.5 header orders the fields x, y, z, time,
// radius: set by name).
RTCPointQuery point_query(const float p[3], float radius) {
  RTCPointQuery query;
  query.x = p[0];
  query.y = p[1];
  query.z = p[2];
  query.time = 0;
  query.radius = radius;
  return query;
}

// Signed distance of q from the record's plane, in float.
inline float plane_distance(const TriangleRecord& r, const float q[3]) {
  return q[0] * r.normal[0] + q[1] * r.normal[1] + q[2] * r.normal[2] - r.offset;
}

// Every point of the triangle lies in its plane within r.radius of the centroid, so the
// distance is at least sqrt(plane^2 + lateral^2) with lateral = (in-plane distance to the
// centroid - radius)+. Much tighter than the bounding sphere alone for queries above the
// surface, where many neighbouring triangles lie almost as far along the normal as the closest
// one. In float: true distances are at least this minus the scene's slack.
inline float lateral_bound(const TriangleRecord& r, const float q[3], float plane) {
  const float* c = r.corners;
  const float third = 1.0f / 3;
  const float dx = q[0] - (c[0] + c[3] + c[6]) * third;
  const float dy = q[1] - (c[1] + c[4] + c[7]) * third;
  const float dz = q[2] - (c[2] + c[5] + c[8]) * third;
  const float in_plane2 = std::max(0.0f, dx * dx + dy * dy + dz * dz - plane * plane);
  return std::max(0.0f, std::sqrt(in_plane2) - r.radius);
}

// Tests record `record` against the query: cheap float bounds first, then the exact distance.
// Returns true when it became the best and shrank *query_radius.
bool consider(uint32_t record, PointQueryState* state, float* query_radius) {
  const TriangleRecord& r = state->records[record];
  // Lower bounds in float: skip triangles provably farther than the best so far. The slack
  // keeps every triangle that could tie, so results stay identical to brute force.
  const float limit = state->bound_radius;
  const float* q = state->query;
  const float plane = plane_distance(r, q);
  if (std::fabs(plane) > limit) {
    return false;
  }
  const float lateral = lateral_bound(r, q, plane);
  if (plane * plane + lateral * lateral > limit * limit) {
    return false;
  }
  const float* c = r.corners;
  const uint32_t triangle = r.id;
  const TrianglePoint candidate =
      closest_point_on_triangle(state->point, vertex(c, 0), vertex(c, 1), vertex(c, 2));
  if (!better(candidate.squared_distance, triangle, *state)) {
    return false;
  }
  return accept(candidate, triangle, record, state, query_radius);
}

// Called for each triangle of each visited leaf (also outside the radius); only ever shrinks it.
bool point_query_callback(RTCPointQueryFunctionArguments* args) {
  return consider(args->primID, static_cast<PointQueryState*>(args->userPtr), &args->query->radius);
}

// The ring-clearance search: a lower bound of the distance to the nearest triangle sharing no
// vertex with `own`, from the cheap float bounds alone (no exact tests: the clearance only has
// to be a lower bound, and the bounds are nearly tight where it matters, beside the ring).
struct ClearanceState {
  const TriangleRecord* records;
  const uint32_t* indices;  // the scene's index buffer, record order
  uint32_t own[3];          // vertices of the triangle whose 1-ring is excluded
  float point[3];
  float slack;
  float clearance;  // the least bound so far (the search radius at first)
};

bool clearance_callback(RTCPointQueryFunctionArguments* args) {
  auto* state = static_cast<ClearanceState*>(args->userPtr);
  const uint32_t* c = state->indices + 3 * size_t{args->primID};
  for (int j = 0; j < 3; ++j) {
    if (c[j] == state->own[0] || c[j] == state->own[1] || c[j] == state->own[2]) return false;
  }
  const TriangleRecord& r = state->records[args->primID];
  const float plane = plane_distance(r, state->point);
  const float lateral = lateral_bound(r, state->point, plane);
  const float bound = std::sqrt(plane * plane + lateral * lateral) - state->slack;
  if (!(bound < state->clearance)) {
    return false;
  }
  state->clearance = std::max(0.0f, bound);
  args->query->radius = state->clearance;
  return true;
}

struct ClearanceJob {
  RTCScene embree;
  const TriangleRecord* records;
  const WalkNode* nodes;
  const uint32_t* indices;
  float slack;
  RingRecord* rings;
};

// The lift of the ring balls, in units of the ring's reach (the farthest ring corner from the
// centroid). Higher lifts make balls that reach farther from a smooth surface. On the 82k
// sphere's benchmark batch (single runs of an earlier variant of the gate) lifts 1, 2, 4 and 6
// gave 1.37M, 1.67M, 2.00M and 2.00M queries/s; higher lifts also make longer builds.
constexpr float kRingLift = 4.0f;

// The centre of a ring's ball above (side +1) or below (side -1) the triangle. Not inlined, so
// build and query time run the very same float arithmetic and get the very same centre.
[[gnu::noinline]] void lifted_centre(const float centroid[3], const float normal[3], float lift,
                                     float side, float out[3]) {
  for (int k = 0; k < 3; ++k) out[k] = centroid[k] + side * lift * normal[k];
}

// Radius of the empty ball about `centre`: the distance to the nearest triangle outside ring
// `own`, searched within `radius` (that radius itself if none is closer; both are lower
// bounds), rounded down so the certificate in closest_point stays conservative.
float clearance(const ClearanceJob& job, const float centre[3], const uint32_t own[3],
                float radius) {
  ClearanceState state{
      job.records, job.indices, {own[0], own[1], own[2]}, {centre[0], centre[1], centre[2]},
      job.slack,   radius};
  RTCPointQuery query = point_query(centre, radius);
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(job.embree, &query, &context, clearance_callback, &state);
  return state.clearance;
}

// The empty balls of each ring. The searches are bounded by the ring's reach (the farthest
// ring corner from the centroid), so they stay local.
void clearance_range(void* user, size_t begin, size_t end, unsigned /*worker*/) {
  const auto* job = static_cast<const ClearanceJob*>(user);
  for (size_t i = begin; i < end; ++i) {
    RingRecord& ring = job->rings[i];
    ring.lift = ring.clearance[0] = ring.clearance[1] = 0;
    if (ring.count == 0) {
      continue;
    }
    const float* centre = job->nodes[i].centroid;
    const Vec3d g{centre[0], centre[1], centre[2]};
    double reach2 = 0;
    for (uint32_t m = 0; m < ring.count; ++m) {
      for (int j = 0; j < 3; ++j) {
        reach2 =
            std::max(reach2, squared_norm(vertex(job->records[ring.members[m]].corners, j) - g));
      }
    }
    const float reach = static_cast<float>(std::sqrt(reach2));
    const uint32_t* own = job->indices + 3 * i;
    const float* normal = job->records[i].normal;
    if (normal[0] == 0 && normal[1] == 0 && normal[2] == 0) {
      continue;  // degenerate: no plane to lift along
    }
    // Searched only as far as the flat case needs: over a plane, the nearest point outside the
    // ring is about `reach` from the centroid, so sqrt(lift^2 + reach^2) from the ball's
    // centre. An emptier ball is cut to that radius, which is still a lower bound.
    ring.lift = kRingLift * reach;
    const float search = std::sqrt(ring.lift * ring.lift + reach * reach);
    for (int side = 0; side < 2; ++side) {
      float ball[3];
      lifted_centre(centre, normal, ring.lift, side == 0 ? 1.0f : -1.0f, ball);
      ring.clearance[side] = clearance(*job, ball, own, search);
    }
  }
}

// Embree's context filter for all-hits: records the hit and rejects it so traversal goes on.
struct HitCollector {
  RTCIntersectContext context;  // first member: Embree hands us a pointer to it
  const RayRecord* records;
  float direction[3];
  RayHit* hits;
  size_t capacity;
  size_t count;
  bool overflow;
};

void collect_hit(const RTCFilterFunctionNArguments* args) {
  auto* collector = reinterpret_cast<HitCollector*>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] == 0) {
      continue;
    }
    args->valid[i] = 0;
    RayHit hit;
    hit.t = RTCRayN_tfar(args->ray, args->N, i);
    const RayRecord& record = collector->records[RTCHitN_primID(args->hit, args->N, i)];
    hit.triangle = record.id;
    hit.u = RTCHitN_u(args->hit, args->N, i);
    hit.v = RTCHitN_v(args->hit, args->N, i);
    const float* normal = record.normal;
    hit.facing = collector->direction[0] * normal[0] + collector->direction[1] * normal[1] +
                 collector->direction[2] * normal[2];
    if (collector->count < collector->capacity) {
      collector->hits[collector->count++] = hit;
    } else {
      collector->overflow = true;
    }
  }
}

void init_ray(const Ray& ray, RTCRayHit* ray_hit) {
  ray_hit->ray.org_x = ray.origin[0];
  ray_hit->ray.org_y = ray.origin[1];
  ray_hit->ray.org_z = ray.origin[2];
  ray_hit->ray.dir_x = ray.direction[0];
  ray_hit->ray.dir_y = ray.direction[1];
  ray_hit->ray.dir_z = ray.direction[2];
  ray_hit->ray.tnear = ray.t_near;
  ray_hit->ray.tfar = ray.t_far;
  ray_hit->ray.time = 0;
  ray_hit->ray.mask = 0xFFFFFFFFu;
  ray_hit->ray.id = 0;
  ray_hit->ray.flags = 0;
  ray_hit->hit.geomID = RTC_INVALID_GEOMETRY_ID;
  ray_hit->hit.primID = RTC_INVALID_GEOMETRY_ID;
  ray_hit->hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

bool same_crossing(const RayHit& a, const RayHit& b) {
  if (a.triangle == b.triangle) {
    return true;  // one triangle referenced twice by the BVH
  }
  // A ray through a shared edge or vertex hits every triangle there at (nearly) the same t;
  // with the same orientation it is one crossing (the double-count the notes describe).
  const float tolerance = 1e-6f * std::max(1.0f, std::fabs(a.t));
  return std::fabs(a.t - b.t) <= tolerance && (a.facing < 0) == (b.facing < 0);
}

}  // namespace

size_t TriangleScene::arena_bytes_required(uint32_t vertex_count, uint32_t triangle_count,
                                           unsigned thread_count, const SceneOptions& options) {
  const size_t v = vertex_count;
  const size_t t = triangle_count;
  const size_t alignment_slack = 16 * 64;
  const size_t persistent = sizeof(float) * (3 * v + kPositionPadding) +  // positions
                            sizeof(uint32_t) * 3 * t +                    // triangles
                            sizeof(float) * 3 * t +                       // face normals
                            sizeof(float) * 3 * v +                       // vertex normals
                            sizeof(float) * 9 * t +                       // edge normals
                            sizeof(float) * v +                           // vertex areas
                            sizeof(TriangleRecord) * t + 64 +             // records
                            sizeof(RayRecord) * t +                       // ray records
                            sizeof(uint32_t) * t +                        // caller ids
                            sizeof(WalkNode) * t +                        // walk nodes
                            sizeof(uint32_t) * 3 * t +                    // Embree's index buffer
                            sizeof(RayHit) * size_t{thread_count} * options.max_hits_per_ray +
                            sizeof(uint64_t) * 2 * options.sort_block;  // order + radix buffer
  // build_records: the Morton keys, the inverse order, the walk graph by triangle and the
  // vertex fans (CSR) that the rings are gathered from.
  const size_t records_scratch =
      (sizeof(MortonKey) + sizeof(uint32_t) + sizeof(WalkNode) + 3 * sizeof(uint32_t)) * t +
      sizeof(uint32_t) * (2 * v + 1) + 5 * 64;
  const size_t scratch = std::max(sizeof(EdgeRecord) * 3 * t, records_scratch);
  const size_t rings = options.ring_certificates ? sizeof(RingRecord) * t + 64 : 0;
  return persistent + rings + scratch + alignment_slack;
}

void TriangleScene::embree_bytes_estimate(uint32_t triangle_count, const SceneOptions& options,
                                          size_t* steady, size_t* peak) {
  const size_t quality_factor = options.quality == RTC_BUILD_QUALITY_HIGH ? 2 : 1;
  const size_t bytes = size_t{triangle_count} * kEmbreeSteadyBytesPerTriangle * quality_factor;
  if (steady != nullptr) {
    *steady = bytes;
  }
  if (peak != nullptr) {
    *peak = static_cast<size_t>(static_cast<double>(bytes) * kEmbreePeakFactor);
  }
}

Status TriangleScene::build(QueryDevice& device, const float* positions, uint32_t vertex_count,
                            const uint32_t* triangles, uint32_t triangle_count,
                            const SceneOptions& options, Arena& arena, Diagnostics& diag) {
  release();
  if (!device.created()) {
    return diag.fail(Status::kInvalidArgument, "scene: the query device is not created");
  }
  if (positions == nullptr || triangles == nullptr) {
    return diag.fail(Status::kNullArgument, "scene: %s array is NULL",
                     positions == nullptr ? "vertex" : "triangle");
  }
  if (vertex_count < 3 || triangle_count == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "scene: a mesh needs at least 3 vertices and 1 triangle (got %u and %u)",
                     vertex_count, triangle_count);
  }
  if (vertex_count > (1u << 30) || triangle_count > (1u << 30)) {
    return diag.fail(Status::kInvalidArgument,
                     "scene: %u vertices / %u triangles exceed the limit of 2^30", vertex_count,
                     triangle_count);
  }
  const long long quality = raw_enum_value(options.quality);
  if (quality != RTC_BUILD_QUALITY_LOW && quality != RTC_BUILD_QUALITY_MEDIUM &&
      quality != RTC_BUILD_QUALITY_HIGH) {
    return diag.fail(Status::kInvalidArgument,
                     "scene: build quality %lld is not LOW, MEDIUM or HIGH", quality);
  }
  for (size_t i = 0; i < 3 * size_t{vertex_count}; ++i) {
    if (!std::isfinite(positions[i])) {
      return diag.fail(Status::kNonFinite, "scene: vertex %zu has a non-finite coordinate (%g)",
                       i / 3, static_cast<double>(positions[i]));
    }
    if (std::fabs(positions[i]) > kMaxRayCoordinate) {
      // Embree would silently drop the triangles of such a vertex from the scene.
      return diag.fail(Status::kInvalidArgument,
                       "scene: vertex %zu coordinate %c is %g, outside +-%g (the largest Embree "
                       "traces)",
                       i / 3, "xyz"[i % 3], static_cast<double>(positions[i]),
                       static_cast<double>(kMaxRayCoordinate));
    }
  }
  for (size_t i = 0; i < 3 * size_t{triangle_count}; ++i) {
    if (triangles[i] >= vertex_count) {
      return diag.fail(Status::kInvalidArgument,
                       "scene: triangle %zu refers to vertex %u, but there are only %u vertices",
                       i / 3, triangles[i], vertex_count);
    }
  }

  const Arena::Mark start = arena.mark();
  rings_ = {};
  const unsigned threads = device.thread_count();
  const size_t required = arena_bytes_required(vertex_count, triangle_count, threads, options);
  if (arena.available() < required) {
    return diag.fail(Status::kOutOfMemory,
                     "scene: the context arena has %zu bytes free, a scene of %u vertices and %u "
                     "triangles needs %zu (raise arena_bytes)",
                     arena.available(), vertex_count, triangle_count, required);
  }
  const size_t v = vertex_count;
  const size_t t = triangle_count;
  if (arena.allocate_array<float>(3 * v + kPositionPadding, &positions_) != Status::kOk ||
      arena.allocate_array<uint32_t>(3 * t, &triangles_) != Status::kOk ||
      arena.allocate_array<float>(3 * t, &face_normals_) != Status::kOk ||
      arena.allocate_array<float>(3 * v, &vertex_normals_) != Status::kOk ||
      arena.allocate_array<float>(9 * t, &edge_normals_) != Status::kOk ||
      arena.allocate_array<float>(v, &vertex_areas_) != Status::kOk ||
      arena.allocate_array<TriangleRecord>(t, &records_) != Status::kOk ||
      arena.allocate_array<RayRecord>(t, &ray_records_) != Status::kOk ||
      arena.allocate_array<uint32_t>(t, &caller_ids_) != Status::kOk ||
      arena.allocate_array<WalkNode>(t, &walk_nodes_) != Status::kOk ||
      (options.ring_certificates && arena.allocate_array<RingRecord>(t, &rings_) != Status::kOk) ||
      arena.allocate_array<uint32_t>(3 * t, &embree_triangles_) != Status::kOk ||
      arena.allocate_array<RayHit>(size_t{threads} * options.max_hits_per_ray, &hit_buffers_) !=
          Status::kOk ||
      arena.allocate_array<uint64_t>(2 * size_t{options.sort_block}, &batch_order_) !=
          Status::kOk) {
    arena.reset(start);
    // The estimate above said it fits; an allocation failing anyway is still a lack of memory
    // (the caller's to handle as such), reported with the figures.
    return diag.fail(Status::kOutOfMemory,
                     "scene: an arena allocation failed although the estimate of %zu bytes "
                     "fitted in the %zu free",
                     required, arena.available());
  }
  std::copy(positions, positions + 3 * v, positions_.begin());
  std::copy(triangles, triangles + 3 * t, triangles_.begin());
  vertex_count_ = vertex_count;
  triangle_count_ = triangle_count;
  max_hits_per_ray_ = options.max_hits_per_ray;
  device_ = &device;
  // Bounding box: Morton keys, the prefilter's float slack and the ray perturbation scale.
  float* low = low_;
  float* high = high_;
  for (int k = 0; k < 3; ++k) {
    low[k] = high[k] = positions_[k];
  }
  for (size_t i = 0; i < v; ++i) {
    for (int k = 0; k < 3; ++k) {
      low[k] = std::min(low[k], positions_[3 * i + k]);
      high[k] = std::max(high[k], positions_[3 * i + k]);
    }
  }
  const double diagonal =
      std::sqrt(squared_norm(Vec3d{high[0] - low[0], high[1] - low[1], high[2] - low[2]}));
  ray_perturbation_ = static_cast<float>(1e-6 * diagonal);
  // Float error of the bounds grows with the coordinates' magnitude, not just the mesh size.
  double magnitude = diagonal;
  for (int k = 0; k < 3; ++k) {
    magnitude = std::max({magnitude, std::fabs(double{low[k]}), std::fabs(double{high[k]})});
  }
  prefilter_slack_ = static_cast<float>(1e-5 * magnitude);
  for (int k = 0; k < 3; ++k) {
    const float extent = high[k] - low[k];
    morton_scale_[k] = extent > 0 ? 1023.0f / extent : 0.0f;
  }

  Status status = compute_normals_and_topology(arena, diag);
  if (status == Status::kOk) {
    status = build_records(arena, diag);
  }
  if (status != Status::kOk) {
    arena.reset(start);
    return status;
  }

  // The BVH. Everything Embree allocates from here on counts against the budget.
  device.clear_embree_error();
  (void)rtcGetDeviceError(device.embree());
  const int64_t bytes_before = device.bytes_in_use();
  device.begin_budget(static_cast<int64_t>(options.memory_budget_bytes));
  scene_ = rtcNewScene(device.embree());
  RTCGeometry geometry = nullptr;
  if (scene_ != nullptr) {
    rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
    rtcSetSceneBuildQuality(scene_, options.quality);
    geometry = rtcNewGeometry(device.embree(), RTC_GEOMETRY_TYPE_TRIANGLE);
  }
  if (geometry != nullptr) {
    rtcSetGeometryBuildQuality(geometry, options.quality);
    rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                               positions_.data(), 0, 3 * sizeof(float), v);
    rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                               embree_triangles_.data(), 0, 3 * sizeof(uint32_t), t);
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(scene_, geometry);
    rtcReleaseGeometry(geometry);
    rtcCommitScene(scene_);
  }
  bool refused = false;
  embree_peak_bytes_ = device.end_budget(&refused);
  const RTCError error = rtcGetDeviceError(device.embree());
  if (scene_ == nullptr || geometry == nullptr || error != RTC_ERROR_NONE || refused) {
    if (scene_ != nullptr) {
      rtcReleaseScene(scene_);
      scene_ = nullptr;
    }
    arena.reset(start);
    device_ = nullptr;
    if (refused || error == RTC_ERROR_OUT_OF_MEMORY) {
      return diag.fail(Status::kOutOfMemory,
                       "scene: building the BVH for %u triangles needs more than the memory "
                       "budget of %zu bytes (refused after %lld bytes)",
                       triangle_count, options.memory_budget_bytes,
                       static_cast<long long>(embree_peak_bytes_));
    }
    return diag.fail(Status::kInternal, "scene: Embree failed to build the BVH (error %d) %s",
                     static_cast<int>(error), device.last_embree_error());
  }
  embree_steady_bytes_ = device.bytes_in_use() - bytes_before;
  arena_bytes_ = arena.mark() - start;
  if (!rings_.empty()) {
    compute_ring_clearance();
  }
  return Status::kOk;
}

void TriangleScene::compute_ring_clearance() {
  ClearanceJob job{scene_,           records_.data(), walk_nodes_.data(), embree_triangles_.data(),
                   prefilter_slack_, rings_.data()};
  device_->pool().parallel_for(triangle_count_, 256, clearance_range, &job);
}
Status TriangleScene::compute_normals_and_topology(Arena& arena, Diagnostics& diag) {
  const float* p = positions_.data();
  std::fill(vertex_normals_.begin(), vertex_normals_.end(), 0.0f);
  std::fill(vertex_areas_.begin(), vertex_areas_.end(), 0.0f);
  surface_area_ = 0;
  for (uint32_t f = 0; f < triangle_count_; ++f) {
    const uint32_t* c = &triangles_[3 * size_t{f}];
    const Vec3d corners[3] = {vertex(p, c[0]), vertex(p, c[1]), vertex(p, c[2])};
    const Vec3d scaled_normal = cross(corners[1] - corners[0], corners[2] - corners[0]);
    const double area = 0.5 * std::sqrt(squared_norm(scaled_normal));
    const Vec3d normal = normalized(scaled_normal);
    store(&face_normals_[3 * size_t{f}], normal);
    surface_area_ += area;
    for (int k = 0; k < 3; ++k) {
      vertex_areas_[c[k]] += static_cast<float>(area / 3);
      const double angle =
          angle_between(corners[(k + 1) % 3] - corners[k], corners[(k + 2) % 3] - corners[k]);
      float* vn = &vertex_normals_[3 * size_t{c[k]}];
      vn[0] += static_cast<float>(angle * normal.x);
      vn[1] += static_cast<float>(angle * normal.y);
      vn[2] += static_cast<float>(angle * normal.z);
    }
  }
  for (uint32_t i = 0; i < vertex_count_; ++i) {
    float* vn = &vertex_normals_[3 * size_t{i}];
    store(vn, normalized({vn[0], vn[1], vn[2]}));
  }

  // Edges: sort the 3T directed edges by their undirected key; each run is one edge.
  const Arena::Mark scratch_start = arena.mark();
  std::span<EdgeRecord> edges;
  if (arena.allocate_array<EdgeRecord>(3 * size_t{triangle_count_}, &edges) != Status::kOk) {
    return diag.fail(Status::kOutOfMemory, "scene: no arena space for the edge table");
  }
  for (uint32_t f = 0; f < triangle_count_; ++f) {
    for (uint32_t e = 0; e < 3; ++e) {
      const uint32_t from = triangles_[3 * size_t{f} + e];
      const uint32_t to = triangles_[3 * size_t{f} + (e + 1) % 3];
      edges[3 * size_t{f} + e] = {std::min(from, to), std::max(from, to), 3 * f + e};
    }
  }
  std::sort(edges.begin(), edges.end());
  for (WalkNode& node : walk_nodes_) {
    node.neighbours[0] = node.neighbours[1] = node.neighbours[2] = kInvalidId;
  }
  closed_ = true;
  boundary_edges_ = 0;
  for (size_t first = 0; first < edges.size();) {
    size_t last = first + 1;
    while (last < edges.size() && edges[last].low == edges[first].low &&
           edges[last].high == edges[first].high) {
      ++last;
    }
    Vec3d sum;
    for (size_t k = first; k < last; ++k) {
      const float* n = &face_normals_[3 * size_t{edges[k].corner / 3}];
      sum = sum + Vec3d{n[0], n[1], n[2]};
    }
    const Vec3d edge_normal = normalized(sum);
    for (size_t k = first; k < last; ++k) {
      store(&edge_normals_[3 * size_t{edges[k].corner}], edge_normal);
    }
    const size_t count = last - first;
    if (count == 2) {
      // Walk neighbours, by caller's triangle index here; build_records maps them to records.
      const uint32_t a = edges[first].corner;
      const uint32_t b = edges[first + 1].corner;
      walk_nodes_[a / 3].neighbours[a % 3] = b / 3;
      walk_nodes_[b / 3].neighbours[b % 3] = a / 3;
    }
    if (count == 1) {
      ++boundary_edges_;
      closed_ = false;
    } else if (count == 2) {
      // Consistent orientation: the two triangles traverse the edge in opposite directions.
      const auto direction = [&](const EdgeRecord& r) { return triangles_[r.corner] == r.low; };
      if (direction(edges[first]) == direction(edges[first + 1])) {
        closed_ = false;
      }
    } else {
      closed_ = false;  // non-manifold edge
    }
    first = last;
  }
  arena.reset(scratch_start);
  return Status::kOk;
}

Status TriangleScene::build_records(Arena& arena, Diagnostics& diag) {
  const Arena::Mark scratch_start = arena.mark();
  std::span<MortonKey> keys;
  if (arena.allocate_array<MortonKey>(triangle_count_, &keys) != Status::kOk) {
    return diag.fail(Status::kOutOfMemory, "scene: no arena space for the triangle order");
  }
  // 21 bits per axis over the bounding box; a flat box (a planar mesh) keeps that axis at 0.
  const float* p = positions_.data();
  double scale[3];
  for (int k = 0; k < 3; ++k) {
    const double extent = double{high_[k]} - low_[k];
    scale[k] = extent > 0 ? 2097151.0 / extent : 0.0;
  }
  for (uint32_t f = 0; f < triangle_count_; ++f) {
    const uint32_t* c = &triangles_[3 * size_t{f}];
    uint64_t code = 0;
    for (int k = 0; k < 3; ++k) {
      const double centre =
          (double{p[3 * size_t{c[0]} + k]} + p[3 * size_t{c[1]} + k] + p[3 * size_t{c[2]} + k]) / 3;
      const double cell = std::clamp((centre - low_[k]) * scale[k], 0.0, 2097151.0);
      code |= spread_bits(static_cast<uint64_t>(cell)) << k;
    }
    keys[f] = {code, f};
  }
  std::sort(keys.begin(), keys.end());
  // Walk nodes into record order: neighbours through the inverse of the sort.
  std::span<uint32_t> record_of;
  std::span<WalkNode> by_triangle;
  std::span<uint32_t> fan_offsets;
  std::span<uint32_t> fan_cursor;
  std::span<uint32_t> fans;
  if (arena.allocate_array<uint32_t>(triangle_count_, &record_of) != Status::kOk ||
      arena.allocate_array<WalkNode>(triangle_count_, &by_triangle) != Status::kOk ||
      arena.allocate_array<uint32_t>(vertex_count_ + 1, &fan_offsets) != Status::kOk ||
      arena.allocate_array<uint32_t>(vertex_count_, &fan_cursor) != Status::kOk ||
      arena.allocate_array<uint32_t>(3 * size_t{triangle_count_}, &fans) != Status::kOk) {
    arena.reset(scratch_start);
    return diag.fail(Status::kOutOfMemory, "scene: no arena space for the walk graph");
  }
  std::copy(walk_nodes_.begin(), walk_nodes_.end(), by_triangle.begin());
  for (uint32_t i = 0; i < triangle_count_; ++i) record_of[keys[i].triangle] = i;
  for (uint32_t i = 0; i < triangle_count_; ++i) {
    const WalkNode& from = by_triangle[keys[i].triangle];
    for (int e = 0; e < 3; ++e) {
      const uint32_t n = from.neighbours[e];
      walk_nodes_[i].neighbours[e] = n == kInvalidId ? kInvalidId : record_of[n];
    }
  }
  for (uint32_t i = 0; i < triangle_count_; ++i) {
    const uint32_t f = keys[i].triangle;
    const uint32_t* c = &triangles_[3 * size_t{f}];
    TriangleRecord& r = records_[i];
    for (int j = 0; j < 3; ++j) {
      embree_triangles_[3 * size_t{i} + j] = c[j];
      for (int k = 0; k < 3; ++k) r.corners[3 * j + k] = p[3 * size_t{c[j]} + k];
    }
    // The same float centroid the callback computes; the radius is rounded up.
    const float third = 1.0f / 3;
    const Vec3d centre{(r.corners[0] + r.corners[3] + r.corners[6]) * third,
                       (r.corners[1] + r.corners[4] + r.corners[7]) * third,
                       (r.corners[2] + r.corners[5] + r.corners[8]) * third};
    double radius2 = 0;
    for (int j = 0; j < 3; ++j) {
      radius2 = std::max(radius2, squared_norm(vertex(r.corners, j) - centre));
    }
    r.radius = static_cast<float>(std::sqrt(radius2) * (1 + 1e-6));
    // A degenerate triangle has a zero normal: its plane bound is 0 and never rejects.
    for (int k = 0; k < 3; ++k) r.normal[k] = face_normals_[3 * size_t{f} + k];
    const Vec3d normal{r.normal[0], r.normal[1], r.normal[2]};
    r.offset = static_cast<float>(dot(normal, vertex(r.corners, 0)));
    r.id = f;
    r.unused = 0;
    for (int k = 0; k < 3; ++k) {
      walk_nodes_[i].centroid[k] = (r.corners[k] + r.corners[3 + k] + r.corners[6 + k]) * third;
    }
    ray_records_[i] = {{r.normal[0], r.normal[1], r.normal[2]}, f};
    caller_ids_[i] = f;
  }
  if (rings_.empty()) {
    arena.reset(scratch_start);
    return Status::kOk;
  }
  // Vertex fans (CSR) over record indices, then each triangle's ring: itself first, then the
  // other triangles of its corners' fans, each once.
  std::fill(fan_offsets.begin(), fan_offsets.end(), 0u);
  for (const uint32_t corner : embree_triangles_) ++fan_offsets[corner + 1];
  for (uint32_t i = 0; i < vertex_count_; ++i) fan_offsets[i + 1] += fan_offsets[i];
  std::copy(fan_offsets.begin(), fan_offsets.end() - 1, fan_cursor.begin());
  for (uint32_t i = 0; i < triangle_count_; ++i) {
    for (int j = 0; j < 3; ++j) fans[fan_cursor[embree_triangles_[3 * size_t{i} + j]]++] = i;
  }
  for (uint32_t i = 0; i < rings_.size(); ++i) {
    RingRecord& ring = rings_[i];
    ring.members[0] = i;
    uint32_t count = 1;
    for (int j = 0; j < 3 && count != 0; ++j) {
      const uint32_t corner = embree_triangles_[3 * size_t{i} + j];
      for (uint32_t k = fan_offsets[corner]; k < fan_offsets[corner + 1]; ++k) {
        const uint32_t member = fans[k];
        if (std::find(ring.members, ring.members + count, member) != ring.members + count) continue;
        if (count == RingRecord::kCapacity) {
          count = 0;  // too many to scan quickly: this triangle certifies nothing
          break;
        }
        ring.members[count++] = member;
      }
    }
    ring.count = count;
  }
  arena.reset(scratch_start);
  return Status::kOk;
}

uint32_t TriangleScene::morton_code(const float point[3]) const {
  uint64_t code = 0;
  for (int k = 0; k < 3; ++k) {
    // NaN compares false both ways and lands in cell 0: only the order suffers.
    float cell = (point[k] - low_[k]) * morton_scale_[k];
    cell = cell > 0 ? (cell < 1023 ? cell : 1023) : 0;
    code |= spread_bits(static_cast<uint64_t>(cell)) << k;
  }
  return static_cast<uint32_t>(code);
}

void TriangleScene::release() {
  if (scene_ != nullptr) {
    rtcReleaseScene(scene_);
    scene_ = nullptr;
  }
  device_ = nullptr;
}

bool TriangleScene::closest_point(const float point[3], float max_distance, ClosestPoint* out,
                                  uint32_t* hint) const {
  RTCPointQuery query = point_query(point, max_distance);
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  // Far queries carry larger float error in the bounds: scale the slack with them too.
  const float magnitude = std::max({std::fabs(point[0]), std::fabs(point[1]), std::fabs(point[2])});
  const float slack = std::max(prefilter_slack_, 1e-5f * magnitude);
  PointQueryState state = start_query(records_.data(), slack, point, max_distance);
  if (hint != nullptr && *hint < records_.size()) {
    // The walk mostly ends on or next to the hint: start fetching its ring now.
    if (!rings_.empty()) {
      __builtin_prefetch(&rings_[*hint]);
      __builtin_prefetch(reinterpret_cast<const char*>(&rings_[*hint]) + 64);
    }
    // Walk from the hint to the triangle whose centroid is nearest: it seeds the search, or
    // with ring certificates, its 1-ring may settle the query.
    const uint32_t centre = walk_towards(point, *hint);
    consider(centre, &state, &query.radius);
    // Certificate: every triangle outside the ring is farther than the room from the point.
    // If the walk's triangle alone (with the slack that keeps ties) is nearer, the answer is
    // in the ring: the best over it. Otherwise the traversal goes on from the walk's triangle.
    if (!rings_.empty() && state.best_triangle != kInvalidId &&
        state.bound_radius < ring_room(point, centre)) {
      const RingRecord& ring = rings_[centre];
      for (uint32_t m = 1; m < ring.count; ++m) consider(ring.members[m], &state, &query.radius);
      *hint = state.best_record;
      out->from_ring = true;
      return take_result(state, out);
    }
  }
  out->from_ring = false;
  rtcPointQuery(scene_, &query, &context, point_query_callback, &state);
  if (hint != nullptr && state.best_record != kInvalidId) *hint = state.best_record;
  return take_result(state, out);
}

// The room the roomier ring ball of `centre` leaves around the point: clearance - |point - ball
// centre|. Every triangle outside the ring is at least this far from the point (triangle
// inequality); 0 or less: no room.
double TriangleScene::ring_room(const float point[3], uint32_t centre) const {
  const RingRecord& ring = rings_[centre];
  if (ring.count == 0) return 0;
  const float* g = walk_nodes_[centre].centroid;
  const float* n = records_[centre].normal;
  double room = 0;
  for (int side = 0; side < 2; ++side) {
    float ball[3];
    lifted_centre(g, n, ring.lift, side == 0 ? 1.0f : -1.0f, ball);
    const double offset = std::sqrt(squared_norm(
        Vec3d{double{point[0]} - ball[0], double{point[1]} - ball[1], double{point[2]} - ball[2]}));
    room = std::max(room, ring.clearance[side] - offset);
  }
  return room;
}

// Greedy descent over edge neighbours by centroid distance: a few float distances per step,
// far cheaper than exact tests, and it lands on or next to the closest triangle when the hint
// is a few triangles away (a sorted batch's previous query). Only the start of the exact
// search depends on it, never the result.
uint32_t TriangleScene::walk_towards(const float point[3], uint32_t record) const {
  const auto distance2 = [point](const WalkNode& node) {
    const float dx = point[0] - node.centroid[0];
    const float dy = point[1] - node.centroid[1];
    const float dz = point[2] - node.centroid[2];
    return dx * dx + dy * dy + dz * dz;
  };
  float best = distance2(walk_nodes_[record]);
  constexpr int kMaxSteps = 16;
  for (int step = 0; step < kMaxSteps; ++step) {
    const WalkNode& node = walk_nodes_[record];
    uint32_t next = kInvalidId;
    for (const uint32_t n : node.neighbours) {
      if (n == kInvalidId) continue;
      const float d = distance2(walk_nodes_[n]);
      if (d < best) {
        best = d;
        next = n;
      }
    }
    if (next == kInvalidId) break;
    record = next;
  }
  return record;
}

bool TriangleScene::brute_force_closest_point(const float point[3], float max_distance,
                                              ClosestPoint* out) const {
  PointQueryState state = start_query(nullptr, 0, point, max_distance);
  const float* p = positions_.data();
  for (uint32_t f = 0; f < triangle_count_; ++f) {
    const uint32_t* c = &triangles_[3 * size_t{f}];
    const TrianglePoint candidate =
        closest_point_on_triangle(state.point, vertex(p, c[0]), vertex(p, c[1]), vertex(p, c[2]));
    if (better(candidate.squared_distance, f, state)) {
      state.best = candidate;
      state.best_triangle = f;
      state.best_squared_distance = candidate.squared_distance;
    }
  }
  return take_result(state, out);
}

bool TriangleScene::signed_closest_point(const float point[3], float max_distance,
                                         ClosestPoint* out, uint32_t* hint) const {
  if (!closest_point(point, max_distance, out, hint)) {
    return false;
  }
  const uint32_t* c = &triangles_[3 * size_t{out->triangle}];
  const float* normal = nullptr;
  switch (out->feature) {
    case TriangleFeature::kFace: normal = &face_normals_[3 * size_t{out->triangle}]; break;
    case TriangleFeature::kVertex0: normal = &vertex_normals_[3 * size_t{c[0]}]; break;
    case TriangleFeature::kVertex1: normal = &vertex_normals_[3 * size_t{c[1]}]; break;
    case TriangleFeature::kVertex2: normal = &vertex_normals_[3 * size_t{c[2]}]; break;
    case TriangleFeature::kEdge01: normal = &edge_normals_[9 * size_t{out->triangle} + 0]; break;
    case TriangleFeature::kEdge12: normal = &edge_normals_[9 * size_t{out->triangle} + 3]; break;
    case TriangleFeature::kEdge20: normal = &edge_normals_[9 * size_t{out->triangle} + 6]; break;
  }
  const double side = (static_cast<double>(point[0]) - out->point[0]) * normal[0] +
                      (static_cast<double>(point[1]) - out->point[1]) * normal[1] +
                      (static_cast<double>(point[2]) - out->point[2]) * normal[2];
  if (side < 0) {
    out->distance = -out->distance;
  }
  return true;
}

bool TriangleScene::first_hit(const Ray& ray, RayHit* out) const {
  if (!ray_in_range(ray)) {
    return false;  // never reaches Embree (kMaxRayCoordinate); check_rays() names it first
  }
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit ray_hit;
  init_ray(ray, &ray_hit);
  rtcIntersect1(scene_, &context, &ray_hit);
  if (ray_hit.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
    return false;
  }
  // The caller's id from a 4-byte table (it stays in cache where the 16-byte ray records of
  // random hits do not), the facing from Embree's geometry normal: cross(p1 - p0, p2 - p0), the
  // same orientation as the face normal.
  out->t = ray_hit.ray.tfar;
  out->triangle = caller_ids_[ray_hit.hit.primID];
  out->u = ray_hit.hit.u;
  out->v = ray_hit.hit.v;
  const float nx = ray_hit.hit.Ng_x, ny = ray_hit.hit.Ng_y, nz = ray_hit.hit.Ng_z;
  const float length = std::sqrt(nx * nx + ny * ny + nz * nz);
  out->facing =
      length > 0 ? (ray.direction[0] * nx + ray.direction[1] * ny + ray.direction[2] * nz) / length
                 : 0.0f;
  return true;
}

Status TriangleScene::sorted_hits(const Ray& ray, RayHit* buffer, size_t capacity,
                                  size_t* count) const {
  if (!ray_in_range(ray)) {
    *count = 0;
    return Status::kInvalidArgument;  // never reaches Embree (kMaxRayCoordinate)
  }
  HitCollector collector;
  rtcInitIntersectContext(&collector.context);
  collector.context.filter = collect_hit;
  collector.records = ray_records_.data();
  collector.direction[0] = ray.direction[0];
  collector.direction[1] = ray.direction[1];
  collector.direction[2] = ray.direction[2];
  collector.hits = buffer;
  collector.capacity = capacity;
  collector.count = 0;
  collector.overflow = false;
  RTCRayHit ray_hit;
  init_ray(ray, &ray_hit);
  rtcIntersect1(scene_, &collector.context, &ray_hit);

  // Sort by t; at equal t entries before exits, so a grazing touch counts as zero length.
  std::sort(buffer, buffer + collector.count, [](const RayHit& a, const RayHit& b) {
    return a.t != b.t ? a.t < b.t : a.facing < b.facing;
  });
  size_t kept = 0;
  for (size_t i = 0; i < collector.count; ++i) {
    bool duplicate = false;
    // Compare with the kept crossings at (nearly) the same t.
    for (size_t j = kept; j > 0; --j) {
      const RayHit& previous = buffer[j - 1];
      if (buffer[i].t - previous.t > 1e-6f * std::max(1.0f, std::fabs(previous.t))) {
        break;
      }
      if (same_crossing(previous, buffer[i])) {
        duplicate = true;
        break;
      }
    }
    if (!duplicate) {
      buffer[kept++] = buffer[i];
    }
  }
  *count = kept;
  return collector.overflow ? Status::kBufferTooSmall : Status::kOk;
}

Status TriangleScene::all_hits(const Ray& ray, RayHit* out, size_t capacity, size_t* count) const {
  return sorted_hits(ray, out, capacity, count);
}

Status TriangleScene::all_hits(const Ray& ray, unsigned worker,
                               std::span<const RayHit>* hits) const {
  RayHit* buffer = hit_buffers_.data() + size_t{worker} * max_hits_per_ray_;
  size_t count = 0;
  const Status status = sorted_hits(ray, buffer, max_hits_per_ray_, &count);
  *hits = std::span<const RayHit>(buffer, count);
  return status;
}

bool TriangleScene::origin_inside(const Ray& ray, const RayHit* hits, size_t count) const {
  // Only when the hits suggest it (an exit first, or an odd count to infinity) is the origin
  // tested, by the pseudonormal sign of its closest point: cheap for the common outside case.
  const bool exit_first = count > 0 && hits[0].facing > 0;
  const bool odd = count % 2 == 1;
  if (!exit_first && !odd) {
    return false;
  }
  if (!closed_) {
    return exit_first;
  }
  ClosestPoint closest;
  return signed_closest_point(ray.origin, std::numeric_limits<float>::infinity(), &closest) &&
         closest.distance < 0;
}

Status TriangleScene::thickness(const Ray& ray, unsigned worker, ThicknessResult* out) const {
  RayHit* buffer = hit_buffers_.data() + size_t{worker} * max_hits_per_ray_;
  out->thickness = std::numeric_limits<float>::quiet_NaN();
  out->crossings = 0;
  const bool to_infinity = std::isinf(ray.t_far);
  // A unit vector perpendicular to the direction, for the sideways retries.
  const Vec3d direction{ray.direction[0], ray.direction[1], ray.direction[2]};
  const Vec3d helper = std::fabs(direction.x) < 0.6 ? Vec3d{1, 0, 0} : Vec3d{0, 1, 0};
  const Vec3d side_a = normalized(cross(direction, helper));
  const Vec3d side_b = normalized(cross(direction, side_a));
  for (int attempt = 0; attempt < 5; ++attempt) {
    Ray cast = ray;
    if (attempt > 0) {
      const double angle = 2.39996 * attempt;  // golden angle: a new side each time
      const double shift = ray_perturbation_ * attempt;
      for (int k = 0; k < 3; ++k) {
        const double a = k == 0 ? side_a.x : (k == 1 ? side_a.y : side_a.z);
        const double b = k == 0 ? side_b.x : (k == 1 ? side_b.y : side_b.z);
        cast.origin[k] =
            static_cast<float>(ray.origin[k] + shift * (std::cos(angle) * a + std::sin(angle) * b));
      }
    }
    size_t count = 0;
    const Status status = sorted_hits(cast, buffer, max_hits_per_ray_, &count);
    if (status != Status::kOk) {
      return status;
    }
    const bool inside = origin_inside(cast, buffer, count);
    bool consistent = true;
    bool state = inside;
    for (size_t i = 0; i < count && consistent; ++i) {
      const bool entering = buffer[i].facing < 0;
      consistent = entering != state;
      state = entering;
    }
    if (to_infinity && state) {
      consistent = false;  // a closed surface is left before infinity
    }
    if (!consistent) {
      continue;
    }
    double length = 0;
    float previous_t = cast.t_near;
    state = inside;
    for (size_t i = 0; i < count; ++i) {
      if (state) {
        length += static_cast<double>(buffer[i].t - previous_t);
      }
      state = !state;
      previous_t = buffer[i].t;
    }
    out->thickness = static_cast<float>(length);
    out->crossings = static_cast<uint32_t>(count);
    return Status::kOk;
  }
  return Status::kNotConverged;
}

}  // namespace ssm::query
