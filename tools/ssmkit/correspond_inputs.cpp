#include "correspond_inputs.h"

#include <cmath>

#include "query/heap_scene.h"
#include "query/query_device.h"

namespace ssmkit {

bool complex_landmark_points(const ssm::correspond::CellComplex& complex,
                             const std::vector<ssm::cranio::Landmark>& landmarks,
                             const ssm::TriangleMesh& mesh,
                             std::vector<ssm::geodesic::SurfacePoint>* points, std::string* error) {
  points->clear();
  ssm::Diagnostics diag;
  ssm::query::QueryDevice device;
  ssm::query::HeapScene scene;
  bool scene_built = false;
  for (const std::string& name : complex.vertices) {
    const ssm::cranio::Landmark* found = nullptr;
    for (const auto& landmark : landmarks) {
      if (landmark.name == name) found = &landmark;
    }
    if (found == nullptr) {
      *error = "no landmark '" + name + "' (the complex needs it)";
      return false;
    }
    if (!found->on_surface) {
      *error = "landmark '" + name + "' is not on the surface and cannot be a complex vertex";
      return false;
    }
    if (found->exact_vertex && found->vertex >= 0) {
      if (static_cast<size_t>(found->vertex) >= mesh.vertex_count()) {
        *error = "landmark '" + name + "' names vertex " + std::to_string(found->vertex) +
                 " but the mesh has " + std::to_string(mesh.vertex_count());
        return false;
      }
      points->push_back(ssm::geodesic::SurfacePoint::vertex(static_cast<uint32_t>(found->vertex)));
      continue;
    }
    if (!scene_built) {
      if (device.create(1, diag) != ssm::Status::kOk ||
          scene.build(device, mesh.positions.data(), static_cast<uint32_t>(mesh.vertex_count()),
                      mesh.triangles, diag) != ssm::Status::kOk) {
        *error = std::string("closest-point scene: ") + diag.message();
        return false;
      }
      scene_built = true;
    }
    const float p[3] = {static_cast<float>(found->position.x), static_cast<float>(found->position.y),
                        static_cast<float>(found->position.z)};
    ssm::query::ClosestPoint hit;
    if (!scene.scene().closest_point(p, INFINITY, &hit)) {
      *error = "landmark '" + name + "': no surface point found";
      return false;
    }
    points->push_back(ssm::geodesic::SurfacePoint::in_face(hit.triangle, 1.0 - hit.u - hit.v,
                                                           hit.u, hit.v));
  }
  return true;
}

std::string sibling_path(const std::string& mesh_path, const char* suffix) {
  const size_t slash = mesh_path.find_last_of('/');
  const size_t dot = mesh_path.find_last_of('.');
  const std::string stem =
      (dot != std::string::npos && (slash == std::string::npos || dot > slash)) ? mesh_path.substr(0, dot)
                                                                                 : mesh_path;
  return stem + suffix;
}

}  // namespace ssmkit
