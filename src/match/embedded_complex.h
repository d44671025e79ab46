// A cell complex embedded in a surface (thesis Sec. 3.4, Def. 3.1): the abstract complex K of
// correspond/cell_complex.h realised on one triangle mesh. Vertex i of K is a surface point p_i,
// a non-boundary edge (i, j) the shortest geodesic gamma_ij from p_i to p_j (through its via
// points in order), a boundary edge the arc of the mesh boundary between its ends. The cells are
// the geodesic cells the curves bound; their areas and the validity of the embedding (no two
// curves cross or touch, every cell one region that is a topological disc) are computed by
// match/cell_areas.h. The same K embedded in two surfaces M and M~ is the discrete map phi_h the
// matching functional (match/stretching.h) measures.
// Modelling code: heap allowed, no exceptions.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "correspond/cell_complex.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/shortest_path.h"
#include "geodesic/surface_point.h"

namespace ssm::match {

struct EmbeddedEdge {
  geodesic::SurfaceCurve curve;  // from p_a to p_b (the complex edge's direction)
  // Point indices of the curve where a complex vertex sits: 0, each via point, the last point.
  std::vector<uint32_t> stops;
  double length = 0.0;  // intrinsic length L_e
};

struct EmbeddedComplex {
  const geodesic::GeodesicMesh* mesh = nullptr;
  const correspond::CellComplex* complex = nullptr;
  std::vector<geodesic::SurfacePoint> points;  // p_i per complex vertex (canonical form)
  std::vector<EmbeddedEdge> edges;             // per complex edge
};

// Realises every edge of `complex` on `mesh` at the vertex points `points` (one per complex
// vertex, in the complex's order). Geodesic edges: ShortestPath `paths` (created on `mesh`) from
// stop to stop. Boundary edges: both ends (and via points) must be mesh vertices on one boundary
// loop; the edge follows the loop in its own direction (interior on the left) from a to b unless
// that arc passes a complex vertex that is not one of its via points, then the other way round.
// Errors name the edge or vertex. The result keeps pointers to `mesh` and `complex`.
Status embed_complex(const geodesic::GeodesicMesh& mesh, const correspond::CellComplex& complex,
                     std::span<const geodesic::SurfacePoint> points, geodesic::ShortestPath& paths,
                     EmbeddedComplex* out, Diagnostics& diag);

// Recomputes the edges incident to complex vertex `vertex` after points[vertex] moved: its
// geodesics, and its boundary edges when it slid along the boundary (its point then a boundary
// mesh vertex, else kInvalidArgument naming the edge).
Status update_vertex_edges(EmbeddedComplex& embedded, uint32_t vertex,
                           geodesic::ShortestPath& paths, Diagnostics& diag);

// Shortest-path trees rooted at the fixed ends of a moving vertex's geodesics: while one vertex
// moves through a line search, each geodesic piece from it to a fixed stop comes from the tree
// grown at that stop (geodesic::ShortestPath::set_root / run_from_root) instead of a new Dijkstra
// per trial position; the unfolding and redirection steps run as before. The result is the
// curve ShortestPath::run() gives, up to ties between equally long graph paths
// (MatchIncremental.TreeGeodesicsEqualAFullRecomputationAfterRandomMoves).
class GeodesicTrees {
 public:
  // `slots` trees are kept (the least recently used one is re-rooted when none fits); each is
  // created on first use. At least the number of pieces at one vertex keeps a visit's trees.
  Status create(const geodesic::GeodesicMesh& mesh, size_t slots, Diagnostics& diag);
  // The shortest geodesic between `moving` and the fixed `root` (from moving to root when
  // moving_is_source, else from root to moving).
  Status run(const geodesic::SurfacePoint& moving, const geodesic::SurfacePoint& root,
             bool moving_is_source, geodesic::SurfaceCurve* curve, Diagnostics& diag);
  // A plain ShortestPath on the same mesh (pieces with no fixed end).
  geodesic::ShortestPath& plain() { return *plain_; }
  size_t roots_set() const { return roots_set_; }  // trees (re)started so far
  size_t queries() const { return queries_; }

 private:
  const geodesic::GeodesicMesh* mesh_ = nullptr;
  std::vector<std::unique_ptr<geodesic::ShortestPath>> slots_;
  std::vector<uint64_t> last_use_;
  std::unique_ptr<geodesic::ShortestPath> plain_;
  uint64_t clock_ = 0;
  size_t roots_set_ = 0, queries_ = 0;
};

// update_vertex_edges with the pieces that have one fixed end taken from `trees` (created on
// embedded.mesh).
Status update_vertex_edges(EmbeddedComplex& embedded, uint32_t vertex, GeodesicTrees& trees,
                           Diagnostics& diag);

// Where a complex vertex at a boundary mesh vertex can slide: the boundary mesh vertices of its
// loop strictly between the complex vertices before and after it (in the loop's direction,
// interior on the left), vertices[at] being its own. Empty when its point is not a boundary
// mesh vertex; only its own when no other complex vertex is on the loop.
struct BoundarySlide {
  std::vector<uint32_t> vertices;
  size_t at = 0;
};
BoundarySlide boundary_slide_range(const EmbeddedComplex& embedded, uint32_t vertex);

// The most geodesic pieces (stop to stop) any one vertex of `complex` is an end of.
size_t max_pieces_at_a_vertex(const correspond::CellComplex& complex);

// Sum of the edge lengths L = sum_e L_e.
double total_length(const EmbeddedComplex& embedded);

// Name of complex edge e for messages ("#3" when it has none).
const char* edge_label(const correspond::CellComplex& complex, size_t e, char (&buffer)[32]);

}  // namespace ssm::match
