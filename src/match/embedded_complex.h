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

// Recomputes the geodesic edges incident to complex vertex `vertex` after points[vertex] moved
// (boundary edges are not recomputed: a boundary vertex may not move).
Status update_vertex_edges(EmbeddedComplex& embedded, uint32_t vertex,
                           geodesic::ShortestPath& paths, Diagnostics& diag);

// Sum of the edge lengths L = sum_e L_e.
double total_length(const EmbeddedComplex& embedded);

// Name of complex edge e for messages ("#3" when it has none).
const char* edge_label(const correspond::CellComplex& complex, size_t e, char (&buffer)[32]);

}  // namespace ssm::match
