// Reading a population of corresponded meshes named in a list file, for `ssmkit build` and
// `ssmkit quality`.
//
// The list: one mesh path per line (.ply .obj .stl .off); blank lines and text after '#' are
// ignored; relative paths are relative to the list file's directory. Every mesh must have the
// same vertex count and the same triangles as the first (corresponded, same topology).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace ssmkit {

struct ShapeSet {
  std::vector<std::string> paths;        // as resolved
  std::vector<Eigen::Matrix3Xd> shapes;  // 3 x m each, in vertex order
  std::vector<uint32_t> triangles;       // the shared connectivity
};

// Prints an error naming the list line or the mesh and returns false on any problem.
bool load_shape_list(const char* command, const char* list_path, ShapeSet* out);

// Parses "1,2,5,10" or "1-10,15" into ascending unique positive counts; false (with a message)
// on anything else.
bool parse_count_list(const char* command, const char* option, const char* text,
                      std::vector<size_t>* out);

}  // namespace ssmkit
