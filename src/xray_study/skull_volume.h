// A simulated CT volume of a skull surface, the input of the cranial DRRs: Hounsfield units on
// a regular grid around the surface, bone in the shell of the given thickness on the inner
// side of the surface (the surface is the outer table; inner = the side of the vertices'
// centroid, by the signed distance), air elsewhere; each voxel holds the fraction of its
// extent along the distance that lies in the shell (partial volume), so the trilinear DRR sees
// a smooth shell. Synthetic by design: no scalp, brain or skull base, so the DRR's outer edge
// is the modelled surface's silhouette. Modelling code (heap).
#pragma once

#include <cstdint>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "xray/drr.h"

namespace ssm::xray {

struct SkullVolumeOptions {
  double spacing = 1.5;         // mm, isotropic
  double bone_thickness = 3.0;  // mm (infant calvaria: about 2-4 mm)
  double bone_hu = 1000;        // cortical-cancellous mix of a thin infant vault
  double air_hu = -1000;
  double margin = 6;     // mm of air around the surface's bounding box
  unsigned threads = 2;  // closest-point queries
};

struct SkullVolume {
  std::vector<float> values;  // HU, x fastest (the VolumeView layout)
  VolumeView view;            // over `values`; axes the coordinate axes
  size_t bone_voxels = 0;     // voxels more than half bone
};

// kInvalidArgument for an empty mesh, bad indices or options out of range; kOutOfMemory for a
// grid beyond 2^28 voxels.
[[nodiscard]] Status skull_volume(const float* positions, uint32_t vertex_count,
                                  const uint32_t* triangles, uint32_t triangle_count,
                                  const SkullVolumeOptions& options, SkullVolume* out,
                                  Diagnostics& diag);

}  // namespace ssm::xray
