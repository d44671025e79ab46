// Scoring a correspondence against a known one. Each input mesh comes with a "truth" mesh: the
// same triangles with every vertex at its ground-truth coordinate in a common domain (for the
// generated skulls, the canonical direction on the unit sphere; for a deformed copy of a real
// mesh, the point of the undeformed original). Two points with the same truth coordinate are the
// same anatomical point. For every reference vertex (of the reference's cut mesh) the true
// partner on the target is the target point with the reference vertex's truth coordinate; the
// error is its distance to where the correspondence put the vertex.
// Modelling / evaluation code.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace ssm::correspond {

struct TruthMesh {
  const TriangleMesh* mesh = nullptr;   // the input mesh as given (before cutting)
  const TriangleMesh* truth = nullptr;  // same triangles, truth coordinates as positions
};

struct CorrespondenceError {
  double mean = 0, rms = 0, max = 0, median = 0;  // mm (mesh units)
  double size = 0;                                // target bounding-box diagonal
  size_t points = 0;
  std::vector<double> cell_mean, cell_max;  // per cell of the reference vertex
  std::vector<double> per_vertex;           // the error of each reference vertex
  size_t worst_vertex = 0;
};

// reference_cut_positions: the reference's cut mesh (3 floats per vertex; its vertices lie on
// the reference surface); mapped_positions: where each of them landed on the target (3 floats
// per vertex); vertex_cell: a cell per reference vertex (for the per-cell figures).
[[nodiscard]] Status correspondence_error(const TruthMesh& reference, const TruthMesh& target,
                                          std::span<const float> reference_cut_positions,
                                          std::span<const float> mapped_positions,
                                          std::span<const uint32_t> vertex_cell, size_t cell_count,
                                          CorrespondenceError* out, Diagnostics& diag);

}  // namespace ssm::correspond
