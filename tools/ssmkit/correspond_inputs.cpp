#include "correspond_inputs.h"

namespace ssmkit {

std::string sibling_path(const std::string& mesh_path, const char* suffix) {
  const size_t slash = mesh_path.find_last_of('/');
  const size_t dot = mesh_path.find_last_of('.');
  const std::string stem = (dot != std::string::npos && (slash == std::string::npos || dot > slash))
                               ? mesh_path.substr(0, dot)
                               : mesh_path;
  return stem + suffix;
}

}  // namespace ssmkit
