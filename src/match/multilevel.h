// The multi-level hierarchy of the variational matching (thesis Sec. 3.6.2, Fig. 3.5):
// K^1 < K^2 < ... < K^n. One refinement step is
//  - while some cell has more than three corners: a new vertex inside every such cell, joined
//    to all its corners by geodesics (a fan of triangles; triangular cells stay), and
//  - once every cell is a triangle: 1:4 refinement, a new vertex at the geodesic midpoint of
//    every edge (the arc-length middle of the curve; on a boundary edge the mesh boundary
//    vertex nearest to it) and the three midpoints of each cell joined by geodesics.
// Edges with via points are first split at them (the pieces are the same curves), so a cell's
// corners are all the complex vertices on its boundary. The prolongation puts the new vertices
// on both surfaces by the same rule, each from its own embedding (midpoints of its own curves;
// cell centres: the centre of the cell's mesh face farthest, in face steps, from the cell's
// boundary), and keeps the old vertices where they are. Each level is minimised
// (match/minimise.h) until a sweep lowers F_h by less than the relative change asked for.
// Modelling code: heap allowed, no exceptions.
#pragma once

#include <cstdint>
#include <functional>
#include <cstdio>
#include <memory>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "correspond/cell_complex.h"
#include "geodesic/shortest_path.h"
#include "geodesic/surface_point.h"
#include "match/cell_areas.h"
#include "match/embedded_complex.h"
#include "match/minimise.h"

namespace ssm::match {

struct RefinedComplex {
  correspond::CellComplex complex;
  std::vector<geodesic::SurfacePoint> points[2];  // per side (M, M~), per fine vertex
  // Per fine vertex: the coarse vertex it is (kNone for a new one).
  std::vector<uint32_t> coarse_vertex;
  bool fanned = false;  // this step added cell centres (else it was a 1:4 refinement)
};

// One refinement step of the complex both sides embed (same complex), with the prolongation of
// the vertex positions. Errors (kInvalidArgument) name the edge or cell: a boundary edge with
// no mesh vertex between its ends, a cell with no whole mesh face inside it on one side.
Status refine_complex(const EmbeddedComplex& m, const CellAreas& m_areas,
                      const EmbeddedComplex& m_tilde, const CellAreas& m_tilde_areas,
                      RefinedComplex* out, Diagnostics& diag);

// The point at arc length `s` along a curve (clamped to its ends), intrinsic lengths.
geodesic::SurfacePoint point_along(const geodesic::GeodesicMesh& mesh,
                                   const geodesic::SurfaceCurve& curve, double s);

struct MultilevelSide;

struct MultilevelOptions {
  MinimiseOptions minimise;  // per level; relative_change is the per-level convergence
  int levels = 2;            // K^1 .. K^levels
  // Keep every vertex of this side fixed on all levels, new ones too (-1: none; 0: M, 1: M~).
  int fixed_side = -1;
  FILE* progress = nullptr;  // one line per level (e.g. stderr), or nothing
  // Called after every level's minimisation with the level (1-based), its complex and both
  // sides (e.g. to score the level's map); a status other than kOk ends the run with it.
  std::function<Status(int level, const correspond::CellComplex& k,
                       const MultilevelSide (&sides)[2], Diagnostics& diag)>
      after_level;
};

struct LevelReport {
  size_t vertices = 0, edges = 0, cells = 0;
  double prolonged = 0.0;  // F_h right after the prolongation (level 1: the start)
  MinimiseReport minimise;
  double seconds = 0.0;  // wall time of the level: embedding, areas and minimisation
};

// One side's state at the finest level reached.
struct MultilevelSide {
  const geodesic::GeodesicMesh* mesh = nullptr;
  geodesic::ShortestPath* paths = nullptr;  // created on mesh
  std::vector<double> kappa;                // for the Jacobi sigma (may be empty for kFlat)
  EmbeddedComplex embedded;
  CellAreas areas;
  std::vector<uint8_t> fixed;  // per vertex of the current level
};

struct MultilevelResult {
  std::vector<std::unique_ptr<correspond::CellComplex>> complexes;  // K^1 .. K^n (owned)
  MultilevelSide sides[2];
  std::vector<LevelReport> levels;
};

// Minimises F_h on K^1 with the given start points and fixed flags (fixed may be empty), then
// refines and minimises again until `levels` levels are done. `result->sides[s].mesh`,
// `.paths` (and `.kappa` for the Jacobi sigma) must be set by the caller; the rest is filled.
Status minimise_multilevel(const correspond::CellComplex& k1,
                           const std::vector<geodesic::SurfacePoint> (&start)[2],
                           const std::vector<uint8_t> (&fixed)[2], const MultilevelOptions& options,
                           MultilevelResult* result, Diagnostics& diag);

}  // namespace ssm::match
