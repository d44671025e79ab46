// Dijkstra on a refined dual graph: the mesh vertices plus k evenly spaced points inside every
// edge, joined by straight segments across each face. Its distances overestimate the geodesic
// distance by a small factor that shrinks with k (the segments can turn only at edge points),
// and a path in it runs through a sequence of faces, so it gives the shortest-path strip a start
// in the right homotopy class whenever the classes differ by more than that factor. (Plain dual
// graphs over face centroids overestimate by ~10 % on anisotropic meshes, enough to start a
// torus geodesic round the wrong side of the tube.)
//
// Without metric weights the search is A* with the straight 3D distance to the target (a
// consistent lower bound, since every graph segment is a straight segment in a planar face), so a
// query explores roughly an ellipse round source and target instead of a disc.
//
// create() sizes everything (including per-face layouts); run() allocates nothing.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "core/diagnostics.h"
#include "core/result.h"
#include "core/status.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/surface_point.h"

namespace ssm::geodesic {

class SteinerGraphDijkstra {
 public:
  // points_per_edge in 0..16 (0: only vertices, the edge graph with in-face diagonals absent).
  Status create(const GeodesicMesh& mesh, int points_per_edge, Diagnostics& diag);

  // Shortest graph path from source to target (entering and leaving through the points' faces).
  // kNotFound when the target is unreachable.
  Status run(const SurfacePoint& source, const SurfacePoint& target, Diagnostics& diag);

  // Tree mode, for one fixed end and many positions of the other (a line search): set_root()
  // starts a Dijkstra from `root` (unguided) that path_to_root() grows lazily, settling only the
  // nodes closer to the root than the query, and keeps for the next query. Each query gives a
  // shortest graph path between query and root, the one run(root, query) would give up to ties
  // between paths of equal length; path_faces() then runs from the query to the root when
  // query_first, else from the root to the query. run() ends the tree mode.
  Status set_root(const SurfacePoint& root, Diagnostics& diag);
  Status path_to_root(const SurfacePoint& query, bool query_first, Diagnostics& diag);
  bool has_root() const { return tree_; }
  const SurfacePoint& root() const { return root_; }

  double distance_to_target() const { return target_distance_; }
  // The faces the graph path runs through, in order (consecutive repeats merged), and, between
  // face i and face i + 1, the node where the path passes from one to the other
  // (junction_vertex[i] is the mesh vertex if that node is a vertex, else kNone, and
  // junction_halfedge[i] the half-edge of face i the node lies on otherwise). Valid after run().
  std::span<const uint32_t> path_faces() const { return path_faces_; }
  std::span<const uint32_t> junction_vertices() const { return junction_vertex_; }
  std::span<const uint32_t> junction_halfedges() const { return junction_halfedge_; }
  size_t reached_count() const { return touched_.size(); }

 private:
  uint32_t node_count() const { return static_cast<uint32_t>(distance_.size()); }
  bool is_vertex_node(uint32_t n) const { return n < vertex_count_; }
  // Position of node n in the layout of face f (n must lie on f).
  Eigen::Vector2d node_in_face(uint32_t n, uint32_t f) const;
  // Calls fn(node) for every node on face f.
  template <typename Fn>
  void for_face_nodes(uint32_t f, Fn&& fn) const;
  void relax(uint32_t node, double d, uint32_t parent, uint32_t face);
  // Relaxes every unsettled node of face f (but u) from the settled node u at distance du; the
  // node positions are computed in one pass over the face (node_in_face's arithmetic).
  void relax_face_from(uint32_t u, double du, uint32_t f);
  // relax_face_from over every face node u lies on.
  void relax_neighbours(uint32_t u, double du);
  void heap_push_or_decrease(uint32_t node);
  uint32_t heap_pop();
  void reset();
  bool node_on_face(uint32_t n, uint32_t f) const;
  void seed(const SurfacePoint& source, uint32_t faces[2], Eigen::Vector2d at[2],
            size_t* face_count);
  // Walks back from best_node (entering the query through best_face; kNone: the query vertex
  // itself) into path_faces_ and the junctions, root -> query, or query -> root if reversed.
  void emit_path(uint32_t best_node, uint32_t best_face, bool reversed, uint32_t end_vertex);

  const GeodesicMesh* mesh_ = nullptr;
  int k_ = 0;
  uint32_t vertex_count_ = 0;
  std::vector<Eigen::Vector2d> layout_;  // 3 per face
  Eigen::Vector3d node_position(uint32_t n) const;
  std::vector<double> distance_;
  std::vector<double> key_;  // distance + heuristic
  Eigen::Vector3d goal_{0, 0, 0};
  bool guided_ = false;
  std::vector<uint32_t> parent_;
  std::vector<uint32_t> parent_face_;
  std::vector<uint8_t> settled_;
  std::vector<uint32_t> touched_;
  std::vector<uint32_t> heap_;      // node ids
  std::vector<uint32_t> heap_pos_;  // position in heap_ or kNone
  std::vector<uint32_t> path_faces_, junction_vertex_, junction_halfedge_, scratch_nodes_,
      scratch_faces_;
  double target_distance_ = 0.0;
  bool tree_ = false;
  SurfacePoint root_;
  uint32_t root_faces_[2] = {kNone, kNone};
  Eigen::Vector2d root_at_[2];
  size_t root_face_count_ = 0;
};

}  // namespace ssm::geodesic
