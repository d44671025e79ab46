// The isosurface of a 3-D image: a closed (where the solid does not reach the image's border),
// consistently oriented triangle mesh of {value = level} by marching tetrahedra - every voxel
// cube cut into the six tetrahedra around its main diagonal (the same split in every cube, so
// neighbouring cubes' triangles meet edge to edge) and each tetrahedron's level set, linear
// along its edges, one or two triangles. Normals point out of the solid {value >= level}
// (towards lower values). Vertices on the same grid edge are shared. Positions are physical
// (image.h: origin + index x spacing along the axes), of channel `channel`.
//
// Modelling code: uses the heap.
#pragma once

#include <cstdint>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "image/image.h"

namespace ssm {

struct Isosurface {
  std::vector<float> positions;     // 3 per vertex
  std::vector<uint32_t> triangles;  // 3 per triangle
};

// kInvalidArgument: not a 3-D image, channel out of range, a level not finite; kOutOfMemory:
// more than 2^32 - 1 vertices. An image without the level inside its range gives an empty
// surface (kOk).
Status extract_isosurface(const Image& image, double level, int channel, Isosurface* out,
                          Diagnostics& diag);

}  // namespace ssm
