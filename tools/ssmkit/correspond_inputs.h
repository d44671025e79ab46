// Paths of the inputs of `ssmkit correspond`: a mesh and its siblings (landmarks, truth).
#pragma once

#include <string>

namespace ssmkit {

// "dir/x.ply" -> "dir/x" + suffix (e.g. ".landmarks.json", ".truth.ply").
std::string sibling_path(const std::string& mesh_path, const char* suffix);

}  // namespace ssmkit
