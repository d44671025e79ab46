// A small bounding-volume hierarchy for closest-point queries on triangles or bare points, in
// memory the caller sizes once.
//
// Why this exists next to Embree (src/query): Embree allocates its BVH inside rtcCommitScene,
// so a scene built per call - the target of a surface fit - or rebuilt per iteration - the
// model instance, whose vertices move at every Gauss-Newton step - cannot live inside a kernel
// call that must not touch the heap. This tree is built into arrays reserved at create time
// (capacity from the largest element count), and because the model instance keeps its
// topology it is built once and then *refitted* in O(n) after the vertices move. Queries take
// an optional start radius (an upper bound on the answer, e.g. the distance to the previous
// iteration's partner), which prunes most of the tree. Distances are exact in double precision
// (geometry/point_triangle.h, the same routine the Embree callback uses).
//
// Binary tree, median split of the centroids along the longest axis, built iteratively with an
// explicit stack; leaves hold up to kLeafSize elements. Children are stored after their
// parent, so a reverse sweep over the nodes refits bottom-up. Not thread-safe for build/refit;
// queries are const and may run concurrently.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/arena.h"
#include "core/status.h"

namespace ssm::bvh {

struct ClosestHit {
  uint32_t element = UINT32_MAX;  // triangle or point index; UINT32_MAX: nothing found
  double squared_distance = 0;
  double point[3] = {0, 0, 0};
  double u = 0;  // barycentric weight of the triangle's corner 1 (0 for points)
  double v = 0;  // ... of corner 2 (corner 0 has 1 - u - v)
};

// Real: the coordinate type of the positions the tree reads (float for caller data, double for
// the fitter's own instance). The positions and triangles are borrowed: they must stay alive
// (and, between refits, unchanged) while the tree is queried.
template <typename Real>
class ClosestPointTree {
 public:
  static constexpr uint32_t kLeafSize = 4;

  // Arena bytes init() takes for up to `max_elements` triangles or points.
  static size_t bytes_required(uint32_t max_elements);

  // Reserves the arrays for up to max_elements elements. kOutOfMemory if the arena is short.
  [[nodiscard]] Status init(uint32_t max_elements, Arena& arena);
  uint32_t capacity() const { return capacity_; }

  // Builds over `triangle_count` triangles (3 vertex ids each into `positions`, 3 Reals per
  // vertex), or over `point_count` points. Ids must be valid (the caller checks them).
  // kInvalidArgument when the count exceeds the capacity or is 0. Allocates nothing.
  [[nodiscard]] Status build_triangles(const Real* positions, const uint32_t* triangles,
                                       uint32_t triangle_count);
  [[nodiscard]] Status build_points(const Real* positions, uint32_t point_count);

  // Recomputes every bound after the positions changed in place (same topology). O(n).
  void refit();

  // The closest element to p. radius: only elements closer than this are looked for (pass an
  // upper bound on the answer to prune; INFINITY for none); returns false when nothing lies
  // within it. Allocates nothing.
  bool closest(const double p[3], double radius, ClosestHit* hit) const;

  uint32_t element_count() const { return element_count_; }
  // The i-th element in leaf order (i < element_count()): neighbours in this order are near in
  // space, so every k-th of them is an even subsample and a good warm start for the others.
  uint32_t element_in_leaf_order(uint32_t i) const { return order_[i]; }
  uint32_t node_count() const { return node_count_; }

  // Squared distance from p to element e (exact, double).
  double squared_distance_to(const double p[3], uint32_t element, ClosestHit* hit) const;

 private:
  struct Node {
    float lo[3];
    float hi[3];
    uint32_t first;  // interior: index of the left child (the right one follows); leaf: first
                     // slot in order_
    uint32_t count;  // 0 for interior nodes
  };
  void element_bounds(uint32_t element, double lo[3], double hi[3]) const;
  void leaf_bounds(Node& node) const;
  void build_topology();  // from centroids_ over element_count_ elements
  static uint32_t max_nodes(uint32_t elements);

  const Real* positions_ = nullptr;
  const uint32_t* triangles_ = nullptr;  // nullptr: a point tree
  uint32_t element_count_ = 0;
  uint32_t capacity_ = 0;
  uint32_t node_count_ = 0;
  Node* nodes_ = nullptr;
  uint32_t* order_ = nullptr;   // element ids, leaf by leaf
  float* centroids_ = nullptr;  // 3 per element, build only
};

extern template class ClosestPointTree<float>;
extern template class ClosestPointTree<double>;

}  // namespace ssm::bvh
