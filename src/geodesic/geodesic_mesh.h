// GeodesicMesh: the connectivity and intrinsic geometry the geodesic algorithms walk on, built
// once from a MeshView into flat arrays (set-up allocates; queries only read).
//
// Half-edges are implicit: corner k of face f is half-edge h = 3 f + k, running from vertex
// triangles[h] to triangles[next(h)], with the face on its left. twin(h) is the half-edge of the
// neighbouring face running the other way, or kNone where the edge is a boundary, is shared by
// more than two faces, or joins two faces of opposite orientation (all three are treated as
// walls). Geometry is intrinsic: every algorithm here uses only edge lengths (and positions only
// to report 3D points), so a metric weight simply rescales edge lengths.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "core/diagnostics.h"
#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace ssm::geodesic {

inline constexpr uint32_t kNone = 0xffffffffu;

class GeodesicMesh {
 public:
  // Fails (kInvalidArgument / kNonFinite) on out-of-range indices, repeated indices in a face,
  // non-finite coordinates, or an empty mesh.
  Status build(MeshView mesh, Diagnostics& diag);

  // Multiplies every edge length by a positive weight: per edge (indexed by edge_of) or per vertex
  // (an edge gets the mean of its two vertices' weights). Angles are recomputed; triangles whose
  // weighted lengths break the triangle inequality become degenerate (flat), not invalid.
  Status set_edge_weights(std::span<const double> weights, Diagnostics& diag);
  Status set_vertex_weights(std::span<const double> weights, Diagnostics& diag);
  // Back to the Euclidean lengths of the positions.
  void clear_weights();

  // True while edge lengths differ from the Euclidean ones (weights set).
  bool weighted() const { return weighted_; }

  size_t vertex_count() const { return positions_.size(); }
  size_t face_count() const { return triangles_.size() / 3; }
  size_t halfedge_count() const { return triangles_.size(); }
  size_t edge_count() const { return edge_halfedge_.size(); }

  static uint32_t face_of(uint32_t h) { return h / 3; }
  static uint32_t next(uint32_t h) { return h % 3 == 2 ? h - 2 : h + 1; }
  static uint32_t prev(uint32_t h) { return h % 3 == 0 ? h + 2 : h - 1; }
  uint32_t origin(uint32_t h) const { return triangles_[h]; }
  uint32_t target(uint32_t h) const { return triangles_[next(h)]; }
  uint32_t corner_vertex(uint32_t f, int k) const {
    return triangles_[3 * f + static_cast<uint32_t>(k)];
  }
  uint32_t twin(uint32_t h) const { return twin_[h]; }
  uint32_t edge_of(uint32_t h) const { return edge_of_[h]; }
  uint32_t edge_halfedge(uint32_t e) const { return edge_halfedge_[e]; }
  // Intrinsic (possibly weighted) length of the edge of h.
  double length(uint32_t h) const { return edge_length_[edge_of_[h]]; }
  double edge_length(uint32_t e) const { return edge_length_[e]; }
  // Interior angle of face_of(h) at vertex origin(h).
  double corner_angle(uint32_t h) const { return corner_angle_[h]; }
  // Sum of the corner angles at v (Theta in the thesis).
  double angle_sum(uint32_t v) const { return angle_sum_[v]; }
  // True when the faces around v do not form one closed fan (boundary, non-manifold, or an
  // isolated vertex): no path may be redirected around such a vertex.
  bool is_boundary_vertex(uint32_t v) const { return !closed_fan_[v]; }
  // Some half-edge leaving v (kNone for a vertex in no face).
  uint32_t vertex_halfedge(uint32_t v) const { return vertex_halfedge_[v]; }
  // Faces incident to v (CSR over all faces, in no particular order).
  std::span<const uint32_t> vertex_faces(uint32_t v) const {
    return {vertex_face_.data() + vertex_face_begin_[v],
            vertex_face_.data() + vertex_face_begin_[v + 1]};
  }
  // Neighbours of v over edges and the intrinsic length of each such edge (CSR).
  std::span<const uint32_t> neighbours(uint32_t v) const {
    return {neighbour_.data() + neighbour_begin_[v], neighbour_.data() + neighbour_begin_[v + 1]};
  }
  std::span<const double> neighbour_lengths(uint32_t v) const {
    return {neighbour_length_.data() + neighbour_begin_[v],
            neighbour_length_.data() + neighbour_begin_[v + 1]};
  }
  const Eigen::Vector3d& position(uint32_t v) const { return positions_[v]; }
  // Local corner index (0..2) of vertex v in face f, or -1.
  int corner_of(uint32_t f, uint32_t v) const {
    for (int k = 0; k < 3; ++k) {
      if (triangles_[3 * f + static_cast<uint32_t>(k)] == v) return k;
    }
    return -1;
  }
  // Planar layout of face f from its intrinsic lengths: corner 0 at the origin, corner 1 on +x,
  // corner 2 above (counter-clockwise).
  void layout_face(uint32_t f, Eigen::Vector2d out[3]) const;

 private:
  void compute_angles();

  bool weighted_ = false;
  std::vector<Eigen::Vector3d> positions_;
  std::vector<uint32_t> triangles_;
  std::vector<uint32_t> twin_;
  std::vector<uint32_t> edge_of_;
  std::vector<uint32_t> edge_halfedge_;
  std::vector<double> euclidean_length_;
  std::vector<double> edge_length_;
  std::vector<double> corner_angle_;
  std::vector<double> angle_sum_;
  std::vector<uint8_t> closed_fan_;
  std::vector<uint32_t> vertex_halfedge_;
  std::vector<uint32_t> vertex_face_begin_, vertex_face_;
  std::vector<uint32_t> neighbour_begin_, neighbour_;
  std::vector<double> neighbour_length_;
};

// Third point of a triangle with base a -> b and side lengths |ac|, |bc|, placed on the left of
// a -> b (right when `left` is false). Lengths that break the triangle inequality give a flat
// triangle.
Eigen::Vector2d place_apex(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double ac, double bc,
                           bool left);

// Angle at the corner opposite side `a` of a triangle with sides a, b, c (law of cosines,
// clamped so degenerate triangles give 0 or pi).
double angle_from_lengths(double a, double b, double c);

}  // namespace ssm::geodesic
