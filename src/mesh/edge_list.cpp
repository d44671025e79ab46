#include "mesh/edge_list.h"

#include <algorithm>

namespace ssm {

std::vector<FaceSide> sorted_face_sides(MeshView mesh) {
  std::vector<FaceSide> sides;
  const size_t faces = mesh.face_count();
  sides.reserve(3 * faces);
  for (size_t f = 0; f < faces; ++f) {
    for (int corner = 0; corner < 3; ++corner) {
      const uint32_t a = mesh.triangles[3 * f + corner];
      const uint32_t b = mesh.triangles[3 * f + (corner + 1) % 3];
      if (a == b) {
        continue;
      }
      const uint64_t lo = std::min(a, b);
      const uint64_t hi = std::max(a, b);
      sides.push_back(FaceSide{(lo << 32) | hi, static_cast<uint32_t>(f), a < b});
    }
  }
  std::sort(sides.begin(), sides.end(), [](const FaceSide& x, const FaceSide& y) {
    return x.key != y.key ? x.key < y.key : x.face < y.face;
  });
  return sides;
}

}  // namespace ssm
