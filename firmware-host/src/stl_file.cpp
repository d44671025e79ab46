#include "stl_file.h"

#include <cmath>
#include <cstring>

namespace ssmhost {
namespace {

void put_u32(std::string* s, uint32_t v) {
  for (int i = 0; i < 4; ++i) s->push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void put_f32(std::string* s, float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  put_u32(s, u);
}

}  // namespace

// Facet normals from the vertex order (right hand), zero for a degenerate facet.
std::string binary_stl(const float* v, const uint32_t* triangles, uint32_t count) {
  // The 80-byte header as the mesh writer behind `ssmkit template` writes it.
  std::string s(79, ' ');
  std::memcpy(&s[0], "binary stl file", 15);
  s.push_back('\0');
  s.reserve(84 + 50 * static_cast<size_t>(count));
  put_u32(&s, count);
  for (uint32_t t = 0; t < count; ++t) {
    const float* p[3];
    for (int k = 0; k < 3; ++k) p[k] = &v[3 * static_cast<size_t>(triangles[3 * t + k])];
    // (c - b) x (a - b): the same float operations, in the same order, as the mesh writer
    // behind `ssmkit template`, so that both write byte-identical files.
    const float e1[3] = {p[2][0] - p[1][0], p[2][1] - p[1][1], p[2][2] - p[1][2]};
    const float e2[3] = {p[0][0] - p[1][0], p[0][1] - p[1][1], p[0][2] - p[1][2]};
    float n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                  e1[0] * e2[1] - e1[1] * e2[0]};
    const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (float& c : n) c = len > 0 ? c / len : 0.0f;
    for (float c : n) put_f32(&s, c);
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c) put_f32(&s, p[k][c]);
    s.push_back(0);
    s.push_back(0);
  }
  return s;
}

}  // namespace ssmhost
