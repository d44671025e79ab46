// CGAL's exact shortest paths on the same triangles (Surface_mesh_shortest_path, Chen-Han style
// exact algorithm, Epick kernel), as the oracle of the geodesic tests and checks.
#pragma once

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_shortest_path.h>

#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include "geodesic/geodesic_mesh.h"
#include "geodesic/surface_point.h"
#include "mesh/triangle_mesh.h"

namespace ssm::test {

class CgalGeodesicOracle {
 public:
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Mesh = CGAL::Surface_mesh<Kernel::Point_3>;
  using Traits = CGAL::Surface_mesh_shortest_path_traits<Kernel, Mesh>;
  using Paths = CGAL::Surface_mesh_shortest_path<Traits>;

  // Faces keep their indices (each add_face must succeed: checked by ok()).
  explicit CgalGeodesicOracle(const TriangleMesh& mesh) {
    for (size_t v = 0; v < mesh.vertex_count(); ++v) {
      mesh_.add_vertex(Kernel::Point_3(mesh.positions[3 * v], mesh.positions[3 * v + 1],
                                       mesh.positions[3 * v + 2]));
    }
    for (size_t f = 0; f < mesh.face_count(); ++f) {
      const auto face = mesh_.add_face(Mesh::Vertex_index(mesh.triangles[3 * f]),
                                       Mesh::Vertex_index(mesh.triangles[3 * f + 1]),
                                       Mesh::Vertex_index(mesh.triangles[3 * f + 2]));
      if (face == Mesh::null_face() || static_cast<size_t>(face.idx()) != f) ok_ = false;
    }
    paths_ = std::make_unique<Paths>(mesh_);
    corner_of_cgal_.resize(mesh.face_count());
    for (size_t f = 0; f < mesh.face_count(); ++f) {
      // CGAL orders a face's barycentric coordinates by its own halfedge cycle; map them.
      const Mesh::Face_index face(static_cast<Mesh::size_type>(f));
      auto h = mesh_.halfedge(face);
      for (int i = 0; i < 3; ++i) {
        const uint32_t v = static_cast<uint32_t>(mesh_.target(mesh_.prev(h)).idx());
        int k = 0;
        while (k < 3 && mesh.triangles[3 * f + static_cast<size_t>(k)] != v) ++k;
        corner_of_cgal_[f][static_cast<size_t>(i)] = k;
        h = mesh_.next(h);
      }
    }
  }
  bool ok() const { return ok_; }

  void set_source(const geodesic::GeodesicMesh& mesh, const geodesic::SurfacePoint& point) {
    paths_->remove_all_source_points();
    const auto location = cgal_location(mesh, point);
    paths_->add_source_point(location.first, location.second);
    paths_->build_sequence_tree();
  }
  double distance_to(const geodesic::GeodesicMesh& mesh, const geodesic::SurfacePoint& point) {
    const auto location = cgal_location(mesh, point);
    return paths_->shortest_distance_to_source_points(location.first, location.second).first;
  }
  // The vertex CGAL's barycentric cycle starts with must match: verified against point().
  Kernel::Point_3 cgal_point(const geodesic::GeodesicMesh& mesh, const geodesic::SurfacePoint& p) {
    const auto location = cgal_location(mesh, p);
    return paths_->point(location.first, location.second);
  }

 private:
  std::pair<Mesh::Face_index, Paths::Barycentric_coordinates> cgal_location(
      const geodesic::GeodesicMesh& mesh, const geodesic::SurfacePoint& point) const {
    const uint32_t f = geodesic::some_face_of(mesh, point);
    double bary[3];
    geodesic::barycentric_in_face(mesh, point, f, bary);
    const std::array<int, 3>& map = corner_of_cgal_[f];
    const Paths::Barycentric_coordinates b = {bary[map[0]], bary[map[1]], bary[map[2]]};
    return {Mesh::Face_index(static_cast<Mesh::size_type>(f)), b};
  }

  Mesh mesh_;
  std::unique_ptr<Paths> paths_;
  std::vector<std::array<int, 3>> corner_of_cgal_;
  bool ok_ = true;
};

}  // namespace ssm::test
