// A static Embree scene over one triangle mesh, with the data exact queries need: a padded
// copy of the vertices, the triangles, unit face normals and angle-weighted pseudonormals (for
// the sign of distances, Baerentzen & Aanaes 2005), per-vertex areas (for surface distances) and
// per-thread hit buffers (for all-hits and thickness). All of it lives in the caller's arena;
// only Embree's BVH is on the heap, bounded by the device's memory monitor.
// After build(), no query allocates.
#pragma once

#include <embree3/rtcore.h>

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/arena.h"
#include "core/diagnostics.h"
#include "geometry/point_triangle.h"
#include "query/query_device.h"

namespace ssm::query {

// The exact point-triangle routine and its vector type live in src/geometry, shared with src/bvh.
using geometry::closest_point_on_triangle;
using geometry::TriangleFeature;
using geometry::TrianglePoint;
using geometry::Vec3d;

inline constexpr uint32_t kInvalidId = 0xFFFFFFFFu;

struct SceneOptions {
  RTCBuildQuality quality = RTC_BUILD_QUALITY_MEDIUM;
  size_t memory_budget_bytes = 0;   // Embree bytes this build may take; 0 = unlimited
  uint32_t max_hits_per_ray = 256;  // capacity of each thread's all-hits buffer
  // Batch closest-point calls visit their queries in Morton order, sorted in blocks of this
  // many queries (8 bytes of arena each; 0 = input order). Whole-batch order pays most: on
  // the 82k sphere, blocks of 64k ran ~1.5x faster than blocks of 4k.
  uint32_t sort_block = 1u << 16;
  // Ring certificates (RingRecord): hinted queries near the surface, as in a sorted batch, are
  // then mostly answered from one triangle's 1-ring with no BVH traversal, the result still
  // exactly brute force's. Costs 128 arena bytes per triangle and a longer build (two bounded
  // searches per triangle, on the device's threads). Measured (README, "The query engine"):
  // 1.7x faster batches on the 82k sphere, no gain on the femur.
  bool ring_certificates = false;
};

struct ClosestPoint {
  float point[3] = {0, 0, 0};
  uint32_t triangle = kInvalidId;  // kInvalidId when nothing is within the search radius
  float u = 0;                     // barycentric weight of the triangle's 2nd vertex
  float v = 0;                     // ... and 3rd (1st: 1 - u - v)
  float distance = 0;              // unsigned, or signed (negative inside) from the signed call
  TriangleFeature feature = TriangleFeature::kFace;
  bool from_ring = false;  // answered by a ring certificate, without a traversal
};

struct RayHit {
  float t = 0;
  uint32_t triangle = kInvalidId;
  float u = 0;
  float v = 0;
  float facing = 0;  // dot(direction, face normal): < 0 entering a closed mesh, > 0 leaving
};

struct Ray {
  float origin[3];
  float direction[3];
  float t_near = 0;
  float t_far = __builtin_inff();  // infinite: thickness then expects to end outside
};

// The largest |component| of a ray origin or direction (and of a scene vertex) that is accepted.
// Embree's traversal requires every origin and direction component within +-1.844e18 (its
// FLT_LARGE; RayK::valid() asserts it, and Debian builds Embree with assertions, so a larger one
// aborts the process); the bound here is that limit rounded down. Callers validate with
// check_rays() (batch_queries.h); the scene's own ray entry points also refuse (first_hit()
// reports no hit, all_hits() and thickness() kInvalidArgument) so no C++ path can reach Embree
// with such a ray.
inline constexpr float kMaxRayCoordinate = 1e18f;

// True when every component of the ray's origin and direction is finite and within
// +-kMaxRayCoordinate.
inline bool ray_in_range(const Ray& ray) {
  for (int k = 0; k < 3; ++k) {
    // Written so that NaN fails too.
    if (!(ray.origin[k] >= -kMaxRayCoordinate && ray.origin[k] <= kMaxRayCoordinate) ||
        !(ray.direction[k] >= -kMaxRayCoordinate && ray.direction[k] <= kMaxRayCoordinate)) {
      return false;
    }
  }
  return true;
}

// What the closest-point callback reads per triangle, in one cache line: the corners (the same
// floats as the mesh, so the exact test matches brute force bit for bit), a plane and a
// bounding-sphere radius for cheap rejection, and the caller's triangle id. Records are stored
// in Morton order of the centroids and Embree's primitive ids are record indices, so the
// triangles of a BVH leaf and of neighbouring leaves share cache lines and pages.
struct alignas(64) TriangleRecord {
  float corners[9];
  float normal[3];  // unit; zero for a degenerate triangle (the plane bound then never rejects)
  float offset;     // dot(normal, corner 0)
  float radius;     // bounding sphere about the float centroid (c0 + c1 + c2) * (1/3)
  uint32_t id;      // triangle index in the caller's mesh
  float unused;
};
static_assert(sizeof(TriangleRecord) == 64);

// What an all-hits filter reads per hit (the face normal for the facing sign, the caller's id),
// in record order: a quarter of a TriangleRecord. First hits need less: the caller's id from a
// 4-byte table and the facing from Embree's geometry normal.
struct alignas(16) RayRecord {
  float normal[3];
  uint32_t id;
};

// A triangle's centroid and its edge neighbours (record indices; kInvalidId across a boundary
// or non-manifold edge), in record order: what a hinted closest-point call walks over to get
// from the hint to the triangle nearest the query.
struct WalkNode {
  float centroid[3];
  uint32_t neighbours[3];
};

// A triangle's 1-ring (every triangle sharing a vertex with it, itself first, record indices)
// and two empty balls, about the points `lift` above and below its centroid along its normal:
// no triangle outside the ring reaches into them (each radius is a lower bound of the distance
// from the ball's centre to the nearest non-ring triangle). When the ball about the query point
// with its distance to this triangle lies inside one of them, the answer is in the ring, and no
// traversal is needed. count 0: the ring did not fit; the triangle then certifies nothing.
struct alignas(64) RingRecord {
  static constexpr uint32_t kCapacity = 28;
  float lift;
  float clearance[2];  // above, below
  uint32_t count;
  uint32_t members[kCapacity];
};
static_assert(sizeof(RingRecord) == 128);

struct ThicknessResult {
  float thickness = 0;     // total length inside the mesh along the ray
  uint32_t crossings = 0;  // surface crossings after removing edge/vertex duplicates
};

class TriangleScene {
 public:
  // Arena bytes build() takes for this mesh (persistent part + scratch during the build).
  static size_t arena_bytes_required(uint32_t vertex_count, uint32_t triangle_count,
                                     unsigned thread_count, const SceneOptions& options);
  // Embree heap estimate (steady, peak during build), from measured bytes per triangle.
  static void embree_bytes_estimate(uint32_t triangle_count, const SceneOptions& options,
                                    size_t* steady, size_t* peak);

  TriangleScene() = default;
  TriangleScene(const TriangleScene&) = delete;
  TriangleScene& operator=(const TriangleScene&) = delete;
  ~TriangleScene() { release(); }

  // Validates the mesh (finite coordinates, indices in range, at least one triangle), copies
  // it into the arena and builds the BVH. The caller's arrays are not referenced afterwards.
  [[nodiscard]] Status build(QueryDevice& device, const float* positions, uint32_t vertex_count,
                             const uint32_t* triangles, uint32_t triangle_count,
                             const SceneOptions& options, Arena& arena, Diagnostics& diag);
  void release();

  // Closest surface point within max_distance (infinity: anywhere). Ties go to the lowest
  // triangle id, so results equal brute_force_closest_point exactly. Returns false if none.
  // `hint` (optional, in/out): a record index from an earlier call, e.g. the previous point of
  // a spatially sorted batch. Its triangle seeds the search, so the traversal starts with a
  // small radius instead of infinity; the result is the same with or without it. On return it
  // holds the record of the result (unchanged when nothing was found).
  bool closest_point(const float point[3], float max_distance, ClosestPoint* out,
                     uint32_t* hint = nullptr) const;
  // Same, with distance signed by the angle-weighted pseudonormal (negative inside). Only
  // meaningful for closed meshes (see closed()).
  bool signed_closest_point(const float point[3], float max_distance, ClosestPoint* out,
                            uint32_t* hint = nullptr) const;
  // The oracle: every triangle, same distance function, same tie rule.
  bool brute_force_closest_point(const float point[3], float max_distance, ClosestPoint* out) const;

  bool first_hit(const Ray& ray, RayHit* out) const;
  // Every crossing along the ray, sorted by t, duplicates from shared edges/vertices removed.
  // kBufferTooSmall if more than `capacity` crossings (out then holds the first ones found).
  [[nodiscard]] Status all_hits(const Ray& ray, RayHit* out, size_t capacity, size_t* count) const;
  // The same into worker `worker`'s buffer (capacity max_hits_per_ray()); *hits points into it.
  [[nodiscard]] Status all_hits(const Ray& ray, unsigned worker,
                                std::span<const RayHit>* hits) const;
  uint32_t max_hits_per_ray() const { return max_hits_per_ray_; }
  // A 30-bit Morton code of the point in the scene's bounding box (clamped outside it).
  uint32_t morton_code(const float point[3]) const;
  // Scratch for the batch call's sort: 2 x sort_block entries (the order and a radix buffer).
  // Like the worker hit buffers, one batch call at a time per scene (the device's pool runs one
  // parallel_for at a time).
  std::span<uint64_t> batch_order_scratch() const { return batch_order_; }
  // Length inside the closed mesh along the ray, using worker `worker`'s hit buffer.
  // Embree can miss a crossing or report half of a tangent touch when a ray passes within a few
  // ulps of a vertex. The crossing sequence is therefore checked (entries and exits alternate,
  // starting from the origin's side, ending outside for an infinite ray); if it is not
  // consistent the ray is shifted sideways by ray_perturbation() and cast again (up to 4
  // times). kNotConverged (thickness NaN) if no consistent sequence is found.
  [[nodiscard]] Status thickness(const Ray& ray, unsigned worker, ThicknessResult* out) const;
  // The sideways shift used by thickness() retries: 1e-6 of the bounding-box diagonal.
  float ray_perturbation() const { return ray_perturbation_; }

  uint32_t vertex_count() const { return vertex_count_; }
  uint32_t triangle_count() const { return triangle_count_; }
  // Every edge has exactly two triangles, traversed in opposite directions.
  bool closed() const { return closed_; }
  uint32_t boundary_edge_count() const { return boundary_edges_; }
  bool ring_certificates() const { return !rings_.empty(); }
  std::span<const float> positions() const {
    return {positions_.data(), 3 * size_t{vertex_count_}};
  }
  std::span<const uint32_t> triangles() const { return triangles_; }
  // One third of the area of the triangles around each vertex.
  std::span<const float> vertex_areas() const { return vertex_areas_; }
  double surface_area() const { return surface_area_; }
  QueryDevice& device() const { return *device_; }

  int64_t embree_peak_bytes() const { return embree_peak_bytes_; }
  int64_t embree_steady_bytes() const { return embree_steady_bytes_; }
  size_t arena_bytes() const { return arena_bytes_; }

 private:
  Status compute_normals_and_topology(Arena& arena, Diagnostics& diag);
  Status build_records(Arena& arena, Diagnostics& diag);
  void compute_ring_clearance();
  uint32_t walk_towards(const float point[3], uint32_t record) const;
  double ring_room(const float point[3], uint32_t centre) const;
  Status sorted_hits(const Ray& ray, RayHit* buffer, size_t capacity, size_t* count) const;
  bool origin_inside(const Ray& ray, const RayHit* hits, size_t count) const;

  QueryDevice* device_ = nullptr;
  RTCScene scene_ = nullptr;
  uint32_t vertex_count_ = 0;
  uint32_t triangle_count_ = 0;
  std::span<float> positions_;       // 3 per vertex + 1 float of padding (Embree reads 16 B)
  std::span<uint32_t> triangles_;    // 3 per triangle
  std::span<float> face_normals_;    // unit, 3 per triangle
  std::span<float> vertex_normals_;  // angle-weighted pseudonormals, 3 per vertex
  std::span<float> edge_normals_;    // 9 per triangle: edges 01, 12, 20
  std::span<float> vertex_areas_;
  std::span<TriangleRecord> records_;     // Morton order; index = Embree primID
  std::span<RayRecord> ray_records_;      // record order (all-hits)
  std::span<uint32_t> caller_ids_;        // record order: the caller's triangle id (first hits)
  std::span<WalkNode> walk_nodes_;        // record order
  std::span<RingRecord> rings_;           // record order
  std::span<uint32_t> embree_triangles_;  // the index buffer Embree sees, in record order
  float low_[3] = {0, 0, 0};              // bounding box of the vertices
  float high_[3] = {0, 0, 0};
  float morton_scale_[3] = {0, 0, 0};  // 1023 / extent per axis (0 for a flat axis)
  float prefilter_slack_ = 0;          // absolute margin covering float error in the bounds
  std::span<RayHit> hit_buffers_;      // thread_count * max_hits_per_ray
  std::span<uint64_t> batch_order_;    // 2 x sort_block entries: (Morton code << 32) | index
  uint32_t max_hits_per_ray_ = 0;
  double surface_area_ = 0;
  bool closed_ = false;
  uint32_t boundary_edges_ = 0;
  float ray_perturbation_ = 0;
  int64_t embree_peak_bytes_ = 0;
  int64_t embree_steady_bytes_ = 0;
  size_t arena_bytes_ = 0;
};

}  // namespace ssm::query
