// Correspondence between meshes decomposed by one cell complex (thesis Sec. 2.6.2, eq. 2.8):
// every cell of every mesh is mapped onto a common base domain - a convex polygon whose corners
// sit where the boundary curves' arc lengths, averaged over the meshes being matched, put them
// (or the unit disc for cells with fewer than three corners) - by a mean-value convex-combination
// map. Composing the reference's map with the inverse of a target's sends any reference point to
// the target point with the same parameter; boundary curves map to common intervals, so the
// correspondence is continuous across the cuts and exact at the landmarks.
//
// The main use: resample every target with the reference's (cut) topology, which makes a
// population ready for model building. Modelling code: heap allowed, no exceptions.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "correspond/decompose.h"
#include "param/parameterization.h"

namespace ssm::correspond {

// Per cell: the corners' positions on the base-domain boundary as fractions of its perimeter
// (corner 0 at 0, increasing), and the domain kind.
struct BaseDomains {
  std::vector<std::vector<double>> corner_fraction;
  std::vector<param::BaseDomain> kind;
};

// Averages each cell's relative boundary-curve lengths (curve length / cell perimeter) over
// `meshes`. Cells with three or more corners get a polygon, the others the disc.
[[nodiscard]] Status average_base_domains(std::span<const Decomposition* const> meshes,
                                          BaseDomains* out, Diagnostics& diag);

struct PatchParameterization {
  std::vector<double> uv;  // 2 per patch vertex
  param::UvLocator locator;
  param::Distortion distortion;
  param::OrientationCheck orientation;
  // Faces with all corners on one straight side of the polygon (zero parameter area, allowed).
  size_t boundary_ears = 0;
  double seconds = 0;
};

// A decomposed mesh with every cell mapped onto its base domain.
struct ParameterizedMesh {
  const Decomposition* decomposition = nullptr;
  std::vector<PatchParameterization> patches;
  // Per vertex of the cut mesh: one patch containing it and its index in that patch.
  std::vector<uint32_t> vertex_patch;
  std::vector<uint32_t> vertex_patch_vertex;
};

// Parameterizes every patch; kInvalidArgument naming the cell if a map is not bijective
// (a parameter triangle with non-positive area) or the domains do not fit the decomposition.
[[nodiscard]] Status parameterize_mesh(const Decomposition& decomposition,
                                       const BaseDomains& domains, ParameterizedMesh* out,
                                       Diagnostics& diag);

// Where a reference vertex lands on the target: a face of the target's cut mesh and the
// barycentric weights of its corners.
struct MappedPoint {
  uint32_t face = 0;
  double bary[3] = {1, 0, 0};
};

// eq. 2.8: each vertex of the reference's cut mesh mapped into the target (its parameter located
// in the target's patch of the same cell). `positions` (3 floats per reference vertex) receives
// the mapped 3D points: the target resampled with the reference's topology.
[[nodiscard]] Status map_into_target(const ParameterizedMesh& reference,
                                     const ParameterizedMesh& target,
                                     std::vector<MappedPoint>* mapped,
                                     std::vector<float>* positions, Diagnostics& diag);

}  // namespace ssm::correspond
