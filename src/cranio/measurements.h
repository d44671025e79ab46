// Anthropometric measurements of an infant neurocranium mesh, defined from its landmarks
// (thesis Sec. 6.4; definitions in docs/cranio-population.md):
//
//  head frame   origin = midpoint of the porions; lateral = unit(porion_left - porion_right);
//               up = unit normal of the plane through both porions and the nasion, on the side
//               of the vertex (a stand-in for the Frankfurt plane, whose orbitale is not part of
//               the neurocranium); forward = up x lateral.
//  (1) porion_width     |porion_left - porion_right| (entries of the auditory canals)
//  (2) nasion_occiput   |nasion - occiput|
//  (3) vertex_height    (vertex - origin) . up, where the vertex is the mesh vertex highest
//                       along up (max projection)
//  max_width            |euryon_left - euryon_right|, the mesh vertices extreme along lateral
//  glabella             the most anterior point (max along forward) of the mid-sagittal section
//                       (the plane through the origin spanned by forward and up)
//  opisthocranion       the point of the mid-sagittal section farthest from the glabella
//  max_length           |glabella - opisthocranion|
//  cephalic_index       100 * max_width / max_length
//  head_circumference   perimeter of the closed section of the mesh by the plane through the
//                       glabella and the opisthocranion that contains the lateral direction
//  cvai                 on that section: the two diagonals through the midpoint of glabella-
//                       opisthocranion at +-30 deg from that line (in the section plane);
//                       CVAI = 100 * |d1 - d2| / max(d1, d2)  (longer diagonal as denominator)
//  frontal_width        on that section: the chord along lateral, a quarter of max_length
//                       behind the glabella
//  interfrontal_angle   (interfrontal_angle() below) the angle at the glabella between the
//                       directions to the two supraorbital notches, projected onto the axial
//                       plane (normal up): Anolik et al., J Craniofac Surg 2012;23:799, the
//                       trigonocephaly index (normal 144.8 +- 8.5 deg, metopic 117.7 +- 9.0)
// The computation is the kernel's (cranio/head_indices.h, fixed memory); the functions here
// give it heap scratch and return vectors: modelling code (heap allowed).
#pragma once

#include <cstdint>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "cranio/head_indices.h"
#include "geometry/vec3.h"
#include "mesh/triangle_mesh.h"

namespace ssm::cranio {

// Measures `mesh` (an open neurocranium cap or a closed head) with the kernel's measure_head()
// on heap scratch. Errors: kInvalidArgument for an empty mesh, bad indices or degenerate
// landmarks; kNotFound when the mid-sagittal section or the closed circumference section does
// not exist (the message says which).
Status measure_head(MeshView mesh, const BaseLandmarks& landmarks, Measurements* out,
                    Diagnostics& diag);

// A plane section of a mesh: the polylines where the mesh crosses the plane (a vertex exactly on
// the plane counts as on the positive side). Each loop's points are in order; `closed` says
// whether it returns to its start.
struct SectionPolyline {
  std::vector<Vec3> points;
  bool closed = false;
};
Status plane_section(MeshView mesh, const Vec3& point, const Vec3& normal,
                     std::vector<SectionPolyline>* out, Diagnostics& diag);

// Diagonals and CVAI of a closed planar contour (the CVAI definition above): the chords through
// `centre` along `axis` rotated by +-30 deg about `normal`. d_plus is the chord rotated by +30 deg
// (right-handed about `normal`). kNotFound when a chord does not meet the contour on both sides.
Status contour_diagonals(const SectionPolyline& contour, const Vec3& centre, const Vec3& axis,
                         const Vec3& normal, double angle_degrees, ContourDiagonals* out,
                         Diagnostics& diag);
// The interfrontal angle in degrees (definition above) from the measured glabella and frame and
// the two supraorbital notches, which are not part of measure_head() because a bare mesh does
// not mark them. kInvalidArgument when a notch projects onto the glabella; kNonFinite for NaN
// or infinite coordinates.
Status interfrontal_angle(const Measurements& measured, const Vec3& notch_left,
                          const Vec3& notch_right, double* degrees, Diagnostics& diag);

// Length of the chord of a closed planar contour through `centre` along `direction`.
Status contour_chord(const SectionPolyline& contour, const Vec3& centre, const Vec3& direction,
                     double* length, Diagnostics& diag);

}  // namespace ssm::cranio
