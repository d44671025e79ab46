// The abstract cell complex K = (V, E, C) shared by every mesh of a population (thesis Sec. 2.6,
// Def. 2.15): vertices are named landmarks, edges say which landmarks a cut joins, cells are
// closed cycles of edges. The JSON format is documented in docs/cell-complex.md.
//
// Edge ids inside cells are signed and 1-based: +e runs edges[e-1] from a to b, -e from b to a.
// A cell lists its boundary counter-clockwise seen from the surface's front (the side the
// mesh's face normals point to), so the cell lies on the left of every edge as traversed. An
// edge may appear twice in one cell (once each way: the cell touches itself along it, e.g. the
// seam of a cylinder cut open) or once in each of two cells; a boundary edge (along the mesh
// boundary) appears exactly once.
// Modelling code: heap allowed, no exceptions.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm::correspond {

struct ComplexEdge {
  uint32_t a = 0, b = 0;      // complex-vertex indices (0-based into CellComplex::vertices)
  bool boundary = false;      // realised along the mesh boundary instead of as a geodesic
  std::vector<uint32_t> via;  // complex-vertex indices the curve passes through, in order
  std::string name;           // optional label (e.g. "midline_front"), for messages
};

struct ComplexCell {
  std::string name;
  std::vector<int32_t> edges;  // signed 1-based edge ids forming one closed cycle
};

struct CellComplex {
  std::vector<std::string> vertices;  // landmark names
  std::vector<ComplexEdge> edges;
  std::vector<ComplexCell> cells;

  // Index of the named vertex, or -1.
  int32_t vertex_index(std::string_view name) const;
};

// Parses the "ssmkit-cell-complex" JSON text (docs/cell-complex.md) and validates it.
// kMalformed names the byte offset and the field that is wrong; validation errors as below.
Status parse_complex_json(std::string_view text, CellComplex* out, Diagnostics& diag);
Status read_complex_json(const char* path, CellComplex* out, Diagnostics& diag);
// The complex as JSON in the same format (round-trips through parse_complex_json).
std::string complex_json(const CellComplex& complex);

// Checks: at least one vertex, edge and cell; names unique and non-empty; edge ends and via
// points in range, a != b unless the edge has via points (a closed loop), via points not the
// ends; every cell a non-empty cycle whose consecutive edges meet (end of one = start of the
// next, last back to first); edge ids non-zero and in range; each edge used at most twice in
// total (boundary edges at most once, and not twice the same way round); every edge used by some
// cell. kInvalidArgument naming the cell / edge.
Status validate_complex(const CellComplex& complex, Diagnostics& diag);

// Start / end complex vertex of a signed edge id as traversed.
inline uint32_t signed_edge_start(const CellComplex& k, int32_t id) {
  const ComplexEdge& e = k.edges[static_cast<size_t>(id > 0 ? id : -id) - 1];
  return id > 0 ? e.a : e.b;
}
inline uint32_t signed_edge_end(const CellComplex& k, int32_t id) {
  const ComplexEdge& e = k.edges[static_cast<size_t>(id > 0 ? id : -id) - 1];
  return id > 0 ? e.b : e.a;
}

}  // namespace ssm::correspond
