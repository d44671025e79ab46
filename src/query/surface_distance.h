// Surface distances between two meshes (thesis Sec. 6.2, eq. 6.2, Table 6.1), from vertex
// samples weighted by one third of the adjacent triangle areas, plus the symmetric measures of
// the MICCAI 2007 liver benchmark (ASD, RMSD, MSD). Lengths are in the meshes' units (mm).
#pragma once

#include <cstdint>

#include "core/arena.h"
#include "core/diagnostics.h"
#include "query/distance_summary.h"
#include "query/triangle_scene.h"

namespace ssm::query {

struct SurfaceDistanceReport {
  DistanceSummary a_to_b;
  DistanceSummary b_to_a;
  double average_symmetric = 0;  // ASD: all samples of both sides, area-weighted
  double rms_symmetric = 0;      // RMSD
  double max_symmetric = 0;      // MSD (Hausdorff distance of the vertex samples)
  double squared_symmetric = 0;  // d2(A, B) of eq. 6.2: mean squared A->B + mean squared B->A
};

struct SurfaceDistanceOptions {
  // Optional masks (one byte per vertex, nonzero = sampled): restrict which vertices of each
  // side are measured. The other side's whole surface is always the target.
  const uint8_t* roi_a = nullptr;
  const uint8_t* roi_b = nullptr;
  // Optional outputs, one float per vertex: distance to the other surface, NaN outside the ROI.
  float* per_vertex_a = nullptr;
  float* per_vertex_b = nullptr;
};

// Both scenes must come from the same device (its worker pool runs the queries). Scratch for
// the weighted medians (8 bytes per vertex of the larger mesh... both) is taken from `scratch`
// and returned before the call ends. Allocates nothing.
[[nodiscard]] Status surface_distance(const TriangleScene& a, const TriangleScene& b,
                                      const SurfaceDistanceOptions& options, Arena& scratch,
                                      SurfaceDistanceReport* report, Diagnostics& diag);

// Scratch bytes surface_distance needs for meshes of these vertex counts.
size_t surface_distance_scratch_bytes(uint32_t vertex_count_a, uint32_t vertex_count_b);

}  // namespace ssm::query
