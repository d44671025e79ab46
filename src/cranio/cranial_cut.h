// The thesis's cut of a skull or head surface to the modelled neurocranium (Sec. 6.4,
// Fig. 6.7 c): the surface above two half-planes hinged on the line through the porions, one
// through the nasion and one through the occiput, as the generator cuts its skulls. Applied to
// any real mesh whose four landmarks are known (a CT bone surface with its face, skull base and
// vertebrae; a head scan with face, ears and neck), it leaves what the model covers.
//
// Triangles are clipped exactly: a crossing edge gets a new vertex where the edge meets the
// half-plane (found by bisection on the wedge's signed distance, to 1e-9 of the edge), shared by
// the two triangles of that edge, so the cut keeps the mesh's connectivity. Vertices on a
// half-plane (within 1e-9 mm) are kept. Modelling code (heap).
#pragma once

#include <cstddef>

#include "core/diagnostics.h"
#include "core/status.h"
#include "cranio/measurements.h"
#include "mesh/triangle_mesh.h"

namespace ssm::cranio {

struct CranialCutReport {
  size_t input_faces = 0;
  size_t kept_faces = 0;     // wholly above the base
  size_t clipped_faces = 0;  // crossing it (their upper part kept)
  size_t removed_faces = 0;  // wholly below it: face, skull base, neck, ...
  size_t output_vertices = 0, output_faces = 0;
  size_t new_vertices = 0;                 // on the cut
  double input_area = 0, output_area = 0;  // mm^2
  double wedge_angle_deg = 0;  // between the nasion and occiput half-planes, over the vault
};

// Cuts `mesh` (positions in mm) at the half-planes of `landmarks`. kInvalidArgument for
// degenerate landmarks (head_frame's errors) or an occiput on the nasion's half-plane;
// kNotFound when nothing of the mesh lies above the base (the landmarks are not this mesh's, or
// in other units). Colours and scalar properties are not carried over.
[[nodiscard]] Status cut_to_neurocranium(MeshView mesh, const BaseLandmarks& landmarks,
                                         TriangleMesh* out, CranialCutReport* report,
                                         Diagnostics& diag);

}  // namespace ssm::cranio
