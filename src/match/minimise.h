// Minimisation of the discrete stretching functional (thesis Sec. 3.6, Alg. 3.1) as a
// Gauss-Seidel smoother: F_h is minimised with respect to one vertex p_i (or p~_i) at a time,
// the others fixed, by nonlinear conjugate gradients on the surface (Polak-Ribiere, the previous
// direction carried along the straightest geodesic as its vector transport). The line search
// walks the straightest geodesic from p_i along the search direction until it would touch an
// embedded curve not incident to the vertex (so the map stays bijective), evaluates F_h at
// line_samples evenly spaced points and refines round the best one recursively down to h_min.
// A sample whose embedding is not valid (Def. 3.1) counts as +infinity.
//
// Vertices on boundary edges or mesh boundary vertices stay fixed unless slide_boundary lets
// the ones on two boundary edges slide along the boundary; the levels of the hierarchy are
// match/multilevel.h.
// Modelling code: heap allowed, no exceptions.
#pragma once

#include <cstdint>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "geodesic/shortest_path.h"
#include "match/cell_areas.h"
#include "match/embedded_complex.h"
#include "match/stretching.h"

namespace ssm::match {

struct MatchSurface {
  EmbeddedComplex* embedded = nullptr;
  CellAreas* areas = nullptr;
  geodesic::ShortestPath* paths = nullptr;  // created on embedded->mesh
  // Trees for MinimiseOptions::incremental_geodesics (created on embedded->mesh); null: the
  // minimiser makes its own for the call.
  GeodesicTrees* trees = nullptr;
  std::vector<uint8_t> fixed;  // per complex vertex: never moved (empty: none)
  std::vector<double> kappa;   // per mesh vertex, for the Jacobi sigma
};

struct MinimiseOptions {
  StretchingWeights weights;
  AreaSigma sigma = AreaSigma::kFlat;
  int line_samples = 8;            // n_LS
  double h_min = 1e-10;            // line-search resolution, relative to sqrt(mesh area)
  int cg_iterations = 4;           // Alg. 3.1 iterations per vertex visit
  int max_sweeps = 200;            // Gauss-Seidel sweeps over all free vertices
  double relative_change = 1e-12;  // stop when a sweep lowers F_h by less than this (relative)
  // Re-cut only the moved vertex's star per F_h evaluation (update_cell_areas); false cuts the
  // whole mesh every time (the reference the benchmark compares with; same results).
  bool incremental_areas = true;
  // Take the moving vertex's geodesics from shortest-path trees rooted at their fixed ends
  // (GeodesicTrees) instead of a new Dijkstra per trial position; false: ShortestPath::run()
  // every time (the reference the benchmark compares with; the same curves up to ties).
  bool incremental_geodesics = true;
  // Let a vertex on two boundary edges (at a boundary mesh vertex, not fixed) slide along its
  // boundary loop between its neighbours there: a line search over the boundary mesh vertices
  // in between (n_LS samples, refined round the best down to one vertex), so the boundary curves
  // are matched instead of fixed. false: such vertices stay where they are.
  bool slide_boundary = false;
};

struct MinimiseReport {
  double initial = 0.0, final = 0.0;  // F_h
  int sweeps = 0;
  size_t moves = 0;  // accepted line-search steps
  bool converged = false;
};

Status minimise_stretching(MatchSurface& m, MatchSurface& m_tilde, const MinimiseOptions& options,
                           MinimiseReport* report, Diagnostics& diag);

}  // namespace ssm::match
