// Point clouds from the files scanner vendor tools export: PLY (ascii, binary little/big
// endian; x y z and optional nx ny nz of the vertex element), STL (ascii or binary; unique
// vertices of the facets) and OBJ (v and vn lines). The same Scan path as a streamed scan.
// The C ABI has no mesh reader and firmware-host may not link ssm_core, hence this small one.
#pragma once

#include "host_error.h"

#include <cstdint>
#include <string>
#include <vector>

namespace ssmhost {

struct PointCloud {
  std::vector<float> xyz;
  std::vector<float> normals;  // empty, or one per point
  const char* format = "";     // "ply", "stl", "obj"
};

// Errors: IO (cannot read), MALFORMED (names the line or byte offset), NON_FINITE, UNSUPPORTED.
ssm_status import_point_cloud(const char* path, PointCloud* out, Error* error);
ssm_status parse_point_cloud(const uint8_t* data, size_t size, PointCloud* out, Error* error);

}  // namespace ssmhost
