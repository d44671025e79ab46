// A displacement rule for the outer surface of bone in CT (Lamecker 2008, Sec. 5.3: the
// displacement strategy depends on the object and the modality; "the segmentation of bone is
// performed differently for CT or MRT data"). On the profile at a vertex (Sec. 5.5.4's
// sampling: N_p samples over L along the outward normal, the first inside), the candidates are
// the crossings of `level` HU from bone on the inner side (>= level) to less dense tissue or air
// on the outer side (< level); the vertex moves to the candidate nearest to it, at the crossing
// interpolated linearly between the two samples (so the result does not depend on the sampling
// more than the image does). A crossing the other way (air inside, bone outside: the inner
// table of a thin vault, seen from outside) is never a candidate. No candidate: w = 0 and no
// move.
//
// Modelling code: uses the heap.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "geometry/vec3.h"
#include "image/image.h"
#include "segment/profiles.h"

namespace ssm {

struct BoneSurfaceDecision {
  bool found = false;
  double offset = 0;  // mm along the normal from the vertex (negative: inward)
};

// The rule on one profile of N >= 2 samples `spacing` mm apart (sample i at (i / (N - 1) - 1/2)
// L from the vertex).
BoneSurfaceDecision bone_surface_decision(std::span<const double> profile, double spacing,
                                          double level);

// The rule at every vertex (normals from the mesh): displacements[v] = offset * normal, and
// `weights` (may be null) 1 where a crossing was found, else 0. kInvalidArgument: N_p < 2,
// L <= 0, a level that is not finite, a bad image.
Status bone_displacements(const Image& image, std::span<const float> positions,
                          std::span<const uint32_t> triangles, const ProfileGeometry& geometry,
                          double level, std::vector<geometry::Vec3d>* out,
                          std::vector<double>* weights, Diagnostics& diag);

}  // namespace ssm
