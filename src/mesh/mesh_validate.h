// Validation of a triangle mesh before anything computes on it. No OpenMesh.
//
// Findings and what they are by default (ValidationOptions changes the marked ones):
//
//   error   kInvalidArgument  array sizes inconsistent (positions not 3 per vertex, colours or a
//                             scalar property not one entry per vertex)
//   error   kMalformed        empty mesh: 0 vertices or 0 faces
//   error   kNonFinite        NaN or infinite coordinate (names the first vertex and axis)
//   error   kMalformed        vertex index out of range (names the face and the index)
//   error   kMalformed        duplicate faces: two faces with the same vertex set, in any order
//                             [allow_duplicate_faces makes it a counted warning]
//   error   kMalformed        non-manifold edge: an edge shared by more than two faces
//                             [allow_non_manifold_edges makes it a counted warning]
//   warning (counted)         zero-area (degenerate) faces: a repeated vertex index, or twice the
//                             area <= 1e-12 x (longest edge)^2, i.e. collinear up to double
//                             rounding  [degenerate_faces_are_errors makes it kMalformed]
//   warning (counted)         unreferenced vertices (used by no face)
//                             [unreferenced_vertices_are_errors makes it kMalformed]
//
// Why this split: NaN/inf and bad indices make every later computation meaningless; empty meshes,
// duplicate faces and non-manifold edges break correspondence, the Embree scene and the
// topology numbers silently. Slivers and stray vertices are common in scanned and exported
// anatomy and are harmless to closest-point queries, so they are reported, not refused.
// Checks run in the order of the table; the first error found is the one reported.
#pragma once

#include <cstddef>

#include "core/diagnostics.h"
#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace ssm {

struct ValidationOptions {
  bool allow_non_manifold_edges = false;
  bool allow_duplicate_faces = false;
  bool degenerate_faces_are_errors = false;
  bool unreferenced_vertices_are_errors = false;
};

// Counts of the findings that did not stop validation (warnings, or errors that were allowed).
// first_* hold an example index, meaningful when the matching count is non-zero.
struct ValidationReport {
  size_t degenerate_faces = 0;
  size_t first_degenerate_face = 0;
  size_t unreferenced_vertices = 0;
  size_t first_unreferenced_vertex = 0;
  size_t duplicate_faces = 0;     // only non-zero with allow_duplicate_faces
  size_t non_manifold_edges = 0;  // only non-zero with allow_non_manifold_edges

  bool has_warnings() const {
    return degenerate_faces + unreferenced_vertices + duplicate_faces + non_manifold_edges > 0;
  }
};

// Relative tolerance of the zero-area test (see the table above).
inline constexpr double kDegenerateAreaTolerance = 1e-12;

// True if face `face` of a mesh with valid indices has zero area in the sense above.
bool is_degenerate_face(MeshView mesh, size_t face);

// Checks `mesh`; on success fills `report` (may be nullptr). On failure returns the status of the
// first error and writes a message naming the element (vertex/face/edge index) into `diag`.
Status validate_mesh(const TriangleMesh& mesh, const ValidationOptions& options,
                     ValidationReport* report, Diagnostics& diag);

}  // namespace ssm
