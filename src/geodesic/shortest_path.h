// Shortest geodesics between two surface points by iterative strip unfolding (thesis Sec. 3.7,
// Alg. 3.3):
//  1. a strip of faces from a graph path: by default Dijkstra on the Steiner-refined dual graph
//     (geodesic/steiner_graph.h), or on the plain dual graph of the thesis;
//  2. unfold the strip into the plane (from intrinsic edge lengths, so the strip may overlap
//     itself in the plane without harm: only consecutive portals are compared);
//  3. the shortest path inside the strip with the funnel algorithm; it bends only at strip
//     vertices;
//  4. at each bend vertex v the path splits the total angle Theta(v) into the angle beta on the
//     strip side (>= pi by construction) and Theta - beta on the other. When Theta - beta < pi
//     (always at spherical vertices, sometimes at hyperbolic ones) the path can be shortened by
//     going round v on the other side: the fan of strip faces around v is replaced by the fan on
//     the other side. Repeat 2-4 until no bend violates the criterion.
// Every redirection strictly shortens the path, so the loop ends; the result is a locally
// shortest geodesic (a "shortest" geodesic in the thesis' sense; on surfaces with several
// homotopy classes it is the one the Dijkstra strip started in, which is the global one whenever
// the dual-graph distance picks the right class). Boundary and non-manifold vertices are walls:
// paths may bend at them but are never redirected round them.
//
// Kernel-style: create() sizes every buffer; run() allocates nothing (as long as the output
// curve has the capacity reserve_curve() gives it).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/diagnostics.h"
#include "core/result.h"
#include "core/status.h"
#include "geodesic/dijkstra.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/steiner_graph.h"
#include "geodesic/surface_point.h"

namespace ssm::geodesic {

enum class InitialStrip : uint8_t {
  kSteinerGraph = 0,  // refined dual graph: starts in the right homotopy class far more often
  kDualGraph = 1,     // faces joined through edge midpoints (thesis Alg. 3.3)
};

struct ShortestPathOptions {
  InitialStrip initial_strip = InitialStrip::kSteinerGraph;
  // Rounds of unfold / funnel / redirect before giving up with kNotConverged.
  int max_iterations = 20000;
  // A bend is redirected when its other-side angle is below pi - angle_tolerance (radians).
  double angle_tolerance = 1e-9;
};

struct ShortestPathReport {
  double length = 0.0;          // intrinsic length of the returned curve
  double initial_length = 0.0;  // length of the funnel path in the first (Dijkstra) strip
  int iterations = 0;           // unfold / funnel rounds
  int redirections = 0;         // fans replaced in total
  size_t strip_faces = 0;       // faces of the final strip
  size_t bend_vertices = 0;     // vertices the final path runs through
  // Over the final bends at vertices that may be redirected (closed fans): the smallest angle on
  // either side (>= pi - angle_tolerance for a locally shortest path; pi when there is none).
  double min_bend_angle = 0.0;
};

class ShortestPath {
 public:
  // steiner_points: points per edge of the refined graph (0..16; 0 disables it, then only the
  // dual-graph strip is available; negative: the default, kDefaultSteinerPoints).
  static const int kDefaultSteinerPoints;
  Status create(const GeodesicMesh& mesh, Diagnostics& diag, int steiner_points = -1);

  // Reserves the curve so that run() never has to grow it.
  void reserve_curve(SurfaceCurve* curve) const;

  // The shortest geodesic from source to target as a curve with a point at every edge crossing
  // and every vertex it runs through. kNotFound when the target cannot be reached (other
  // component, walls); kNotConverged (curve still written, the best found) when max_iterations
  // ran out; kOutOfMemory if a strip outgrew its fixed capacity.
  Status run(const SurfacePoint& source, const SurfacePoint& target, SurfaceCurve* curve,
             ShortestPathReport* report, Diagnostics& diag,
             const ShortestPathOptions& options = {});

  // One end fixed, the other moving (a line search): set_root() keeps a shortest-path tree of
  // the Steiner graph from `root` (geodesic/steiner_graph.h, grown only as far as the queries
  // need), and run_from_root() gives the curve run() gives between `other` and the root (from
  // other to root when other_is_source, else from root to other; the graph path is the same up
  // to ties between equally long paths), without a new Dijkstra. run() with the Steiner strip
  // drops the tree.
  // kInvalidArgument without the Steiner graph (steiner_points 0).
  Status set_root(const SurfacePoint& root, Diagnostics& diag);
  // Is the tree rooted at exactly this point (same kind, index and coordinates)?
  bool rooted_at(const SurfacePoint& point) const;
  Status run_from_root(const SurfacePoint& other, bool other_is_source, SurfaceCurve* curve,
                       ShortestPathReport* report, Diagnostics& diag,
                       const ShortestPathOptions& options = {});

 private:
  // Steps 2-4 from the initial strip in strip_ / first_face_, then the curve.
  Status refine(const SurfacePoint& source, const SurfacePoint& target, SurfaceCurve* curve,
                ShortestPathReport* report, Diagnostics& diag, const ShortestPathOptions& options);
  // The strip from the Steiner graph's path (after run() or path_to_root()).
  Status strip_from_graph_path(Diagnostics& diag);
  struct Corner {
    uint32_t portal;  // portal index (1..n) where the funnel put the bend
    uint8_t side;     // 0 left, 1 right
  };
  uint32_t strip_face(size_t k) const;  // face k of the strip (0..n)
  void trim(const SurfacePoint& source, const SurfacePoint& target);
  void unfold(const SurfacePoint& source, const SurfacePoint& target);
  void funnel();
  double polyline_length() const;
  // Run of portals around `portal` sharing its vertex on `side`: [*first, *last].
  void corner_run(const Corner& corner, uint32_t* first, uint32_t* last) const;
  double strip_side_angle(size_t corner_index, uint32_t first, uint32_t last) const;
  Eigen::Vector2d node_position(size_t node) const;  // 0 source, 1..c corners, c+1 target
  // Replaces fans as chosen; false if a fan could not be built (then nothing changed).
  Status redirect(size_t* redirected, const ShortestPathOptions& options, Diagnostics& diag);
  bool push_portal(std::vector<uint32_t>* strip, uint32_t h) const;
  void emit_curve(const SurfacePoint& source, const SurfacePoint& target,
                  SurfaceCurve* curve) const;

  const GeodesicMesh* mesh_ = nullptr;
  DualGraphDijkstra dual_;
  SteinerGraphDijkstra steiner_;
  bool have_steiner_ = false;
  Status steiner_strip(const SurfacePoint& source, const SurfacePoint& target, Diagnostics& diag);
  size_t capacity_ = 0;
  uint32_t first_face_ = kNone;
  std::vector<uint32_t> strip_;  // portal half-edges, each in the face before it
  std::vector<uint32_t> scratch_;
  // Unfolded portals 0..n+1 (0: the source, n+1: the target, both as points).
  std::vector<Eigen::Vector2d> left_, right_;
  std::vector<uint32_t> left_vertex_, right_vertex_;
  std::vector<uint32_t> left_run_, right_run_;
  std::vector<Corner> corners_;
  std::vector<uint8_t> flip_;  // per corner: redirect it this round
};

}  // namespace ssm::geodesic
