// Dijkstra on the edge graph (vertices joined by mesh edges) and on the dual graph (faces joined
// across shared edges), from any surface point, with an optional target for early exit.
//
// Each search object owns its workspace: create() sizes it from the mesh once; run() allocates
// nothing, and touches (and later resets) only the nodes it reached, so short queries on big
// meshes stay cheap. Lengths are the mesh's intrinsic (possibly weighted) edge lengths. The mesh
// must outlive the search object and keep its weights while it is used.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/result.h"
#include "core/status.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/surface_point.h"

namespace ssm::geodesic {

namespace detail {
// Binary min-heap with lazy deletion; capacity fixed at set-up.
struct HeapEntry {
  double key;
  uint32_t node;
};
class FixedHeap {
 public:
  void reserve(size_t capacity) { entries_.reserve(capacity); }
  void clear() { entries_.clear(); }
  bool empty() const { return entries_.empty(); }
  // False when full (the caller reports it; cannot happen with the capacity create() computes).
  bool push(double key, uint32_t node);
  HeapEntry pop();
  const HeapEntry& top() const { return entries_.front(); }

 private:
  std::vector<HeapEntry> entries_;
};
}  // namespace detail

class EdgeGraphDijkstra {
 public:
  Status create(const GeodesicMesh& mesh, Diagnostics& diag);

  // Distances from `source` to vertices. The source seeds the vertices of the faces containing it
  // at their straight in-face distance. With a target, the search stops once no shorter path to
  // the target can be found; distance_to_target() is then the shortest edge-graph distance
  // (through vertices, entering the target's faces straight). max_distance (> 0) bounds the search.
  Status run(const SurfacePoint& source, const SurfacePoint* target, double max_distance,
             Diagnostics& diag);

  // Infinity for vertices not reached.
  double distance(uint32_t v) const;
  // Previous vertex on the shortest path, kNone at a seed or when not reached.
  uint32_t parent(uint32_t v) const;
  double distance_to_target() const { return target_distance_; }
  // The vertex through which the target was reached (kNone if unreached or straight in one face).
  uint32_t target_vertex() const { return target_vertex_; }
  // Writes the vertex path from a seed to v into out (seed first); returns its length or 0 if v
  // was not reached. At most out.size() written.
  size_t vertex_path(uint32_t v, std::span<uint32_t> out) const;
  size_t reached_count() const { return touched_.size(); }

 private:
  void reset();
  const GeodesicMesh* mesh_ = nullptr;
  std::vector<double> distance_;
  std::vector<uint32_t> parent_;
  std::vector<uint8_t> settled_;
  std::vector<uint32_t> touched_;
  detail::FixedHeap heap_;
  double target_distance_ = 0.0;
  uint32_t target_vertex_ = kNone;
};

class DualGraphDijkstra {
 public:
  Status create(const GeodesicMesh& mesh, Diagnostics& diag);

  // Face-to-face search: seeds are the faces containing `source` (at distance 0), steps cross
  // shared edges (walls excluded) with cost centroid -> edge midpoint -> centroid. With a target it
  // stops when the first face containing the target is settled.
  Status run(const SurfacePoint& source, const SurfacePoint* target, Diagnostics& diag);

  double distance(uint32_t f) const;
  // Half-edge (in the parent face) crossed to reach f, kNone at seeds / unreached.
  uint32_t parent_halfedge(uint32_t f) const;
  uint32_t target_face() const { return target_face_; }
  // Face path from a seed to `face`, as the seed face and the half-edges crossed (each in the
  // face before it). Returns the number of half-edges, or -1 if unreached / too long for out.
  long face_path(uint32_t face, uint32_t* seed_face, std::span<uint32_t> out) const;
  size_t reached_count() const { return touched_.size(); }

 private:
  void reset();
  const GeodesicMesh* mesh_ = nullptr;
  std::vector<double> distance_;
  std::vector<uint32_t> parent_;
  std::vector<uint8_t> settled_;
  std::vector<uint32_t> touched_;
  std::vector<uint8_t> is_target_;
  std::vector<uint32_t> target_faces_;
  detail::FixedHeap heap_;
  uint32_t target_face_ = kNone;
};

}  // namespace ssm::geodesic
