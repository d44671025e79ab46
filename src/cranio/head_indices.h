// The head indices of a mesh in fixed memory (kernel): the head frame, the plane sections, the
// closed circumference contour and its perimeter, the CVAI diagonals, the maximum width and
// length and the cephalic index, by the definitions in cranio/measurements.h. This is the one
// implementation: measure_head() (modelling) only gives it heap scratch, and the C ABI gives it
// scratch reserved when a model is opened. Allocates nothing after SectionWorkspace::init().
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/arena.h"
#include "core/diagnostics.h"
#include "core/status.h"
#include "geometry/vec3.h"
#include "mesh/triangle_mesh.h"

namespace ssm::cranio {

// The library's 3-vector (geometry/vec3.h: +, -, scalar *, dot, cross, norm, unit).
using Vec3 = geometry::Vec3d;

struct BaseLandmarks {
  Vec3 porion_left, porion_right, nasion, occiput;
};

struct HeadFrame {
  Vec3 origin, lateral, forward, up;
};

// kInvalidArgument when the porions coincide or the nasion lies on the porion line; kNonFinite
// for NaN/inf coordinates.
Status head_frame(const BaseLandmarks& landmarks, HeadFrame* frame, Diagnostics& diag);

struct SurfacePoint {
  Vec3 position;
  int64_t nearest_vertex = -1;  // the mesh vertex closest to `position`
};

struct Measurements {
  HeadFrame frame;
  double porion_width = 0;
  double nasion_occiput = 0;
  double vertex_height = 0;
  double max_width = 0;
  double max_length = 0;
  double cephalic_index = 0;
  double head_circumference = 0;
  double cvai = 0;
  double diagonal_left_front = 0;   // diagonal from left-front to right-back
  double diagonal_right_front = 0;  // diagonal from right-front to left-back
  double frontal_width = 0;
  SurfacePoint vertex, euryon_left, euryon_right, glabella, opisthocranion;
};

// One loop of a plane section: its points in order; `closed` when it returns to its start.
struct ContourView {
  std::span<const Vec3> points;
  bool closed = false;
};

// Scratch for the plane sections of meshes with up to the vertex and face counts given to
// init(): per vertex its side of the plane and its list of crossed edges, per crossing (at most
// two per face) its point, its two neighbours and its place in the walked loops.
class SectionWorkspace {
 public:
  static size_t bytes_required(size_t max_vertices, size_t max_faces);
  // kOutOfMemory when `arena` has less than bytes_required() left.
  [[nodiscard]] Status init(size_t max_vertices, size_t max_faces, Arena& arena, Diagnostics& diag);

  // The section of `mesh` by the plane through `point` with normal `normal` (a vertex exactly
  // on the plane counts as on the positive side): open chains first (walked from their ends),
  // then the closed loops. Replaces the previous section. kInvalidArgument: the mesh exceeds the
  // workspace, has a vertex index beyond its vertices, or is not edge-manifold along the plane.
  [[nodiscard]] Status section(MeshView mesh, const Vec3& point, const Vec3& normal,
                               Diagnostics& diag);
  size_t loop_count() const { return loop_count_; }
  ContourView loop(size_t index) const;

 private:
  size_t max_vertices_ = 0, max_faces_ = 0;
  std::span<double> side_;             // per vertex: (x_v - point) . normal
  std::span<int32_t> first_crossing_;  // per vertex: its first crossed edge to a higher vertex
  std::span<uint32_t> other_end_;      // per crossing: the edge's higher vertex
  std::span<int32_t> next_crossing_;   // per crossing: the next crossed edge of the lower vertex
  std::span<Vec3> crossing_point_;
  std::span<int32_t> link_[2];  // per crossing: its neighbours along the section (-1)
  std::span<uint8_t> used_;
  std::span<Vec3> loop_points_;  // the walked loops, one after another
  std::span<uint32_t> loop_begin_, loop_size_;
  std::span<uint8_t> loop_closed_;
  size_t loop_count_ = 0;
};

// The chords of a closed planar contour through `centre` along `axis` rotated by +-angle
// about `normal`, and CVAI = 100 |d_plus - d_minus| / max(d_plus, d_minus) (measurements.h).
struct ContourDiagonals {
  double d_plus = 0, d_minus = 0, cvai = 0;
};
[[nodiscard]] Status contour_diagonals(ContourView contour, const Vec3& centre, const Vec3& axis,
                                       const Vec3& normal, double angle_degrees,
                                       ContourDiagonals* out, Diagnostics& diag);
// Length of the chord of a closed planar contour through `centre` along `direction`.
[[nodiscard]] Status contour_chord(ContourView contour, const Vec3& centre, const Vec3& direction,
                                   double* length, Diagnostics& diag);

// Every measurement of cranio/measurements.h of `mesh` (an open neurocranium cap or a closed
// head), the sections in `workspace` (sized for the mesh). Errors as measure_head().
[[nodiscard]] Status measure_head(MeshView mesh, const BaseLandmarks& landmarks,
                                  SectionWorkspace& workspace, Measurements* out,
                                  Diagnostics& diag);

}  // namespace ssm::cranio
