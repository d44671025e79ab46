// Scan conversion of a closed triangle mesh to a label volume, and hole filling (Lamecker 2008,
// Table 5.1 steps 12 and 15).
//
// A voxel is inside when its centre is inside the mesh: along every grid line of the first
// axis (in voxel-index space, so any spacing, origin and axis directions are handled) the
// crossings of the line with the triangles are collected and the centres after an odd number
// of crossings are inside (parity). The line is moved by a tiny fixed offset (1e-6 voxel) so
// that it never passes exactly through a mesh vertex or edge. A closed mesh gives its interior
// regardless of orientation; an open one may give streaks.
// fill_holes: background voxels not 6-connected to the grid's border become object (interior
// holes, Table 5.1 step 12); fill_slice_holes: the same in every slice of constant third index
// (4-connected, "FillAllSlices", step 15).
//
// Modelling code: uses the heap.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "image/image.h"

namespace ssm {

// mask: one value per voxel of `grid` (1 inside, 0 outside). kInvalidArgument when the grid is
// not 3-D or a triangle names a missing vertex.
Status scan_convert(std::span<const float> positions, std::span<const uint32_t> triangles,
                    const Image& grid, std::vector<unsigned char>* mask, Diagnostics& diag);

// Returns the number of voxels filled.
size_t fill_holes(std::vector<unsigned char>* mask, const size_t size[3]);
size_t fill_slice_holes(std::vector<unsigned char>* mask, const size_t size[3]);

// A label map on `grid`'s geometry (stored uint8) from a mask: `label` where mask != 0.
Image mask_to_label_map(const std::vector<unsigned char>& mask, const Image& grid, float label = 1);

}  // namespace ssm
