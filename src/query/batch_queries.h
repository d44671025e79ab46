// Batch queries over caller arrays, run on the device's worker pool. Output arrays may be NULL
// when not wanted. No allocation: the pool hands out index ranges, each worker uses its own
// hit buffer of the scene.
#pragma once

#include <cstddef>
#include <cstdint>

#include "query/triangle_scene.h"

namespace ssm::query {

struct ClosestPointOutputs {
  float* points = nullptr;        // 3 per query
  uint32_t* triangles = nullptr;  // kInvalidId when nothing within max_distance
  float* barycentrics = nullptr;  // 3 per query: weights of the triangle's corners 0, 1, 2
  float* distances = nullptr;     // +inf when nothing within max_distance
};

// points: 3 floats per query. signed_distances: sign by pseudonormal (negative inside).
// Batches of at least 1024 queries are visited in Morton order (blocks of the scene's
// sort_block) for cache locality; each result is the same as the single call's.
void closest_points(const TriangleScene& scene, const float* points, size_t count,
                    float max_distance, bool signed_distances, const ClosestPointOutputs& out);

// Validates rays for first_hits / thickness / TriangleScene::all_hits: every origin and
// direction component finite (else kNonFinite) and within +-kMaxRayCoordinate, and no zero
// direction (else kInvalidArgument). The message names the ray's index and component, e.g.
// "ray 3 origin z is 2e+18, outside +-1e+18 (the largest Embree traces)".
[[nodiscard]] Status check_rays(const float* origins, const float* directions, size_t count,
                                Diagnostics& diag);

struct FirstHitOutputs {
  float* t = nullptr;             // +inf on a miss
  uint32_t* triangles = nullptr;  // kInvalidId on a miss
  float* barycentrics = nullptr;  // 3 per ray
  float* points = nullptr;        // 3 per ray, NaN on a miss
};

// origins, directions: 3 floats per ray (directions need not be unit; t is in their units).
void first_hits(const TriangleScene& scene, const float* origins, const float* directions,
                size_t count, float t_far, const FirstHitOutputs& out);

// Thickness along each ray (to infinity). Rays whose crossings stay inconsistent after the
// retries get NaN and are counted in *unresolved; rays with more crossings than the scene's
// max_hits_per_ray get NaN and are counted in *overflowed.
void thickness(const TriangleScene& scene, const float* origins, const float* directions,
               size_t count, float* thickness_out, uint32_t* crossings_out, size_t* unresolved,
               size_t* overflowed);

}  // namespace ssm::query
