// Binary STL for the meshes the host writes (measurement template, fitted scan template): the
// same bytes as the mesh writer behind `ssmkit template` / `ssmkit fit` for the same vertices.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace ssmhost {

// `vertices`: 3 floats per vertex; `triangles`: 3 vertex ids per triangle (ids are trusted:
// they come from a model the kernel has validated).
std::string binary_stl(const float* vertices, const uint32_t* triangles, uint32_t triangle_count);

}  // namespace ssmhost
