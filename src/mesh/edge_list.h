// Undirected edges of a triangle mesh as a sorted list of face sides: the shared building block
// of validation (non-manifold edges) and topology (edges, boundaries, orientation). Sorting keeps
// it to one flat allocation, no hash maps. Self-edges of collapsed faces (a == b) are left out.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "mesh/triangle_mesh.h"

namespace ssm {

struct FaceSide {
  uint64_t key;  // (min vertex << 32) | max vertex
  uint32_t face;
  bool forward;  // the face walks the edge from the smaller vertex to the larger one

  uint32_t low() const { return static_cast<uint32_t>(key >> 32); }
  uint32_t high() const { return static_cast<uint32_t>(key & 0xffffffffu); }
};

// All face sides, sorted by key (then face), so the sides of one edge are adjacent.
// Requires valid indices.
std::vector<FaceSide> sorted_face_sides(MeshView mesh);

// Calls visit(first, count) for each run of sides sharing one edge, in key order.
template <typename Visit>
void for_each_edge(const std::vector<FaceSide>& sides, Visit&& visit) {
  size_t begin = 0;
  while (begin < sides.size()) {
    size_t end = begin + 1;
    while (end < sides.size() && sides[end].key == sides[begin].key) {
      ++end;
    }
    visit(begin, end - begin);
    begin = end;
  }
}

}  // namespace ssm
