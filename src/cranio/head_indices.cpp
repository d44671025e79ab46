#include "cranio/head_indices.h"

#include <cmath>
#include <limits>
#include <utility>

#include "core/result.h"

namespace ssm::cranio {
namespace {

Vec3 vertex_at(MeshView mesh, size_t v) {
  return {mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]};
}

int64_t nearest_vertex(MeshView mesh, const Vec3& p) {
  int64_t best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t v = 0; v < mesh.vertex_count(); ++v) {
    const Vec3 d = vertex_at(mesh, v) - p;
    const double d2 = dot(d, d);
    if (d2 < best_d) {
      best_d = d2;
      best = static_cast<int64_t>(v);
    }
  }
  return best;
}

// Rotates v about the unit axis n by angle (Rodrigues).
Vec3 rotate(const Vec3& v, const Vec3& n, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return v * c + cross(n, v) * s + n * (dot(n, v) * (1 - c));
}

// Farthest crossings of the line centre + t * direction with a planar polyline, on both sides.
bool line_crossings(ContourView contour, const Vec3& centre, const Vec3& direction,
                    const Vec3& normal, double* t_min, double* t_max) {
  const Vec3 across = cross(normal, direction);
  const size_t n = contour.points.size();
  const size_t segments = contour.closed ? n : (n == 0 ? 0 : n - 1);
  *t_min = std::numeric_limits<double>::infinity();
  *t_max = -std::numeric_limits<double>::infinity();
  bool positive = false, negative = false;
  for (size_t i = 0; i < segments; ++i) {
    const Vec3 p = contour.points[i] - centre;
    const Vec3 q = contour.points[(i + 1) % n] - centre;
    const double bp = dot(p, across), bq = dot(q, across);
    if ((bp >= 0) == (bq >= 0)) continue;
    const double s = bp / (bp - bq);
    const double t = dot(p, direction) + s * (dot(q, direction) - dot(p, direction));
    if (t >= 0) {
      positive = true;
      *t_max = std::fmax(*t_max, t);
    } else {
      negative = true;
      *t_min = std::fmin(*t_min, t);
    }
  }
  return positive && negative;
}

// The arena's bytes for an array (its worst-case alignment padding included).
template <typename T>
size_t array_bytes(size_t count) {
  return count * sizeof(T) + alignof(T);
}

}  // namespace

Status head_frame(const BaseLandmarks& lm, HeadFrame* frame, Diagnostics& diag) {
  if (!finite(lm.porion_left) || !finite(lm.porion_right) || !finite(lm.nasion) ||
      !finite(lm.occiput)) {
    return diag.fail(Status::kNonFinite, "head frame: a landmark coordinate is NaN or infinite");
  }
  const Vec3 origin = (lm.porion_left + lm.porion_right) * 0.5;
  const Vec3 axis = lm.porion_left - lm.porion_right;
  const double width = norm(axis);
  if (!(width > 1e-6)) {
    return diag.fail(Status::kInvalidArgument, "head frame: porion_left and porion_right coincide");
  }
  const Vec3 lateral = axis * (1.0 / width);
  const Vec3 up_raw = cross(lateral, lm.nasion - origin);
  const double up_norm = norm(up_raw);
  if (!(up_norm > 1e-6 * width)) {
    return diag.fail(Status::kInvalidArgument,
                     "head frame: the nasion lies on the line through the porions");
  }
  frame->origin = origin;
  frame->lateral = lateral;
  frame->up = up_raw * (1.0 / up_norm);
  frame->forward = cross(frame->up, lateral);
  return Status::kOk;
}

size_t SectionWorkspace::bytes_required(size_t max_vertices, size_t max_faces) {
  const size_t v = max_vertices, c = 2 * max_faces;
  return array_bytes<double>(v) + array_bytes<int32_t>(v) + array_bytes<uint32_t>(c) +
         array_bytes<int32_t>(c) + array_bytes<Vec3>(c) + 2 * array_bytes<int32_t>(c) +
         array_bytes<uint8_t>(c) + array_bytes<Vec3>(c) + 2 * array_bytes<uint32_t>(c) +
         array_bytes<uint8_t>(c);
}

Status SectionWorkspace::init(size_t max_vertices, size_t max_faces, Arena& arena,
                              Diagnostics& diag) {
  const size_t c = 2 * max_faces;
  const Arena::Mark begin = arena.mark();
  if (arena.allocate_array(max_vertices, &side_) != Status::kOk ||
      arena.allocate_array(max_vertices, &first_crossing_) != Status::kOk ||
      arena.allocate_array(c, &other_end_) != Status::kOk ||
      arena.allocate_array(c, &next_crossing_) != Status::kOk ||
      arena.allocate_array(c, &crossing_point_) != Status::kOk ||
      arena.allocate_array(c, &link_[0]) != Status::kOk ||
      arena.allocate_array(c, &link_[1]) != Status::kOk ||
      arena.allocate_array(c, &used_) != Status::kOk ||
      arena.allocate_array(c, &loop_points_) != Status::kOk ||
      arena.allocate_array(c, &loop_begin_) != Status::kOk ||
      arena.allocate_array(c, &loop_size_) != Status::kOk ||
      arena.allocate_array(c, &loop_closed_) != Status::kOk) {
    arena.reset(begin);
    *this = SectionWorkspace{};
    return diag.fail(Status::kOutOfMemory,
                     "plane sections: the arena has %zu bytes free; sections of %zu vertices "
                     "and %zu faces need %zu",
                     arena.available(), max_vertices, max_faces,
                     bytes_required(max_vertices, max_faces));
  }
  max_vertices_ = max_vertices;
  max_faces_ = max_faces;
  loop_count_ = 0;
  return Status::kOk;
}

ContourView SectionWorkspace::loop(size_t index) const {
  if (index >= loop_count_) return {};
  return {loop_points_.subspan(loop_begin_[index], loop_size_[index]), loop_closed_[index] != 0};
}

Status SectionWorkspace::section(MeshView mesh, const Vec3& point, const Vec3& normal,
                                 Diagnostics& diag) {
  loop_count_ = 0;
  const size_t nv = mesh.vertex_count();
  if (nv > max_vertices_ || mesh.face_count() > max_faces_) {
    return diag.fail(Status::kInvalidArgument,
                     "plane section: the mesh has %zu vertices and %zu faces, the workspace "
                     "holds %zu and %zu",
                     nv, mesh.face_count(), max_vertices_, max_faces_);
  }
  for (size_t v = 0; v < nv; ++v) {
    side_[v] = dot(vertex_at(mesh, v) - point, normal);
    first_crossing_[v] = -1;
  }
  // Crossing points keyed by edge (per lower vertex, a short list of its crossed edges),
  // numbered in the order the faces first meet them; each has at most two segments on a
  // manifold mesh.
  uint32_t crossing_count = 0;
  auto crossing = [&](uint32_t a, uint32_t b) {
    if (a > b) std::swap(a, b);
    for (int32_t c = first_crossing_[a]; c >= 0; c = next_crossing_[c]) {
      if (other_end_[c] == b) return static_cast<uint32_t>(c);
    }
    const double t = side_[a] / (side_[a] - side_[b]);
    const Vec3 pa = vertex_at(mesh, a), pb = vertex_at(mesh, b);
    const uint32_t id = crossing_count++;
    crossing_point_[id] = pa + (pb - pa) * t;
    link_[0][id] = -1;
    link_[1][id] = -1;
    other_end_[id] = b;
    next_crossing_[id] = first_crossing_[a];
    first_crossing_[a] = static_cast<int32_t>(id);
    return id;
  };
  auto connect = [&](uint32_t a, uint32_t b) {
    for (uint32_t p : {a, b}) {
      const uint32_t other = p == a ? b : a;
      if (link_[0][p] < 0) {
        link_[0][p] = static_cast<int32_t>(other);
      } else if (link_[1][p] < 0) {
        link_[1][p] = static_cast<int32_t>(other);
      } else {
        return false;
      }
    }
    return true;
  };
  for (size_t f = 0; f < mesh.face_count(); ++f) {
    const uint32_t* t = &mesh.triangles[3 * f];
    if (t[0] >= nv || t[1] >= nv || t[2] >= nv) {
      return diag.fail(Status::kInvalidArgument,
                       "plane section: face %zu has a vertex index "
                       "beyond the %zu vertices",
                       f, nv);
    }
    uint32_t ends[2];
    int found = 0;
    for (int e = 0; e < 3; ++e) {
      const uint32_t a = t[e], b = t[(e + 1) % 3];
      if ((side_[a] >= 0) != (side_[b] >= 0)) ends[found++] = crossing(a, b);
    }
    if (found == 2 && !connect(ends[0], ends[1])) {
      return diag.fail(Status::kInvalidArgument,
                       "plane section: the mesh is not edge-manifold near face %zu", f);
    }
  }
  for (uint32_t c = 0; c < crossing_count; ++c) used_[c] = 0;
  uint32_t written = 0;
  auto walk = [&](uint32_t start) {
    const size_t loop = loop_count_++;
    loop_begin_[loop] = written;
    loop_closed_[loop] = 0;
    int64_t previous = -1, current = start;
    while (current >= 0 && !used_[current]) {
      used_[current] = 1;
      loop_points_[written++] = crossing_point_[current];
      const int64_t next = link_[0][current] != previous ? link_[0][current] : link_[1][current];
      previous = current;
      current = next;
      if (current == start) {
        loop_closed_[loop] = 1;
        break;
      }
    }
    loop_size_[loop] = written - loop_begin_[loop];
  };
  // Open chains first (from their ends), then the remaining closed loops.
  for (uint32_t c = 0; c < crossing_count; ++c) {
    if (used_[c] || (link_[0][c] >= 0 && link_[1][c] >= 0)) continue;
    walk(c);
  }
  for (uint32_t c = 0; c < crossing_count; ++c) {
    if (!used_[c]) walk(c);
  }
  return Status::kOk;
}

Status contour_chord(ContourView contour, const Vec3& centre, const Vec3& direction, double* length,
                     Diagnostics& diag) {
  // The contour's plane normal from its points (Newell), so callers pass only the direction.
  Vec3 normal;
  const size_t n = contour.points.size();
  for (size_t i = 0; i < n; ++i) {
    normal = normal + cross(contour.points[i], contour.points[(i + 1) % n]);
  }
  const double nn = norm(normal);
  const double dn = norm(direction);
  if (!contour.closed || n < 3 || !(nn > 0) || !(dn > 0)) {
    return diag.fail(Status::kInvalidArgument,
                     "contour chord: needs a closed planar contour "
                     "with at least 3 points and a non-zero direction");
  }
  double t_min = 0, t_max = 0;
  if (!line_crossings(contour, centre, direction * (1 / dn), normal * (1 / nn), &t_min, &t_max)) {
    return diag.fail(Status::kNotFound,
                     "contour chord: the line through the centre does not "
                     "meet the contour on both sides");
  }
  *length = t_max - t_min;
  return Status::kOk;
}

Status contour_diagonals(ContourView contour, const Vec3& centre, const Vec3& axis,
                         const Vec3& normal, double angle_degrees, ContourDiagonals* out,
                         Diagnostics& diag) {
  const double an = norm(axis), nn = norm(normal);
  if (!contour.closed || contour.points.size() < 3 || !(an > 0) || !(nn > 0)) {
    return diag.fail(Status::kInvalidArgument,
                     "contour diagonals: needs a closed contour, a "
                     "non-zero axis and normal");
  }
  const Vec3 n = normal * (1 / nn);
  const double angle = angle_degrees * M_PI / 180.0;
  double chords[2];
  for (int k = 0; k < 2; ++k) {
    const Vec3 d = rotate(axis * (1 / an), n, k == 0 ? angle : -angle);
    double t_min = 0, t_max = 0;
    if (!line_crossings(contour, centre, d, n, &t_min, &t_max)) {
      return diag.fail(Status::kNotFound,
                       "contour diagonals: the %+g deg diagonal does not meet "
                       "the contour on both sides",
                       k == 0 ? angle_degrees : -angle_degrees);
    }
    chords[k] = t_max - t_min;
  }
  out->d_plus = chords[0];
  out->d_minus = chords[1];
  out->cvai = 100.0 * std::fabs(chords[0] - chords[1]) / std::fmax(chords[0], chords[1]);
  return Status::kOk;
}

Status measure_head(MeshView mesh, const BaseLandmarks& landmarks, SectionWorkspace& workspace,
                    Measurements* out, Diagnostics& diag) {
  const size_t nv = mesh.vertex_count();
  if (nv == 0 || mesh.face_count() == 0 || mesh.positions.size() % 3 != 0) {
    return diag.fail(Status::kInvalidArgument, "measure head: the mesh is empty");
  }
  for (float c : mesh.positions) {
    if (!std::isfinite(c)) {
      return diag.fail(Status::kNonFinite, "measure head: a vertex coordinate is NaN or infinite");
    }
  }
  Measurements m;
  SSM_TRY(head_frame(landmarks, &m.frame, diag));
  const HeadFrame& f = m.frame;
  m.porion_width = norm(landmarks.porion_left - landmarks.porion_right);
  m.nasion_occiput = norm(landmarks.nasion - landmarks.occiput);

  // Extremes by max projection over the vertices.
  double best_up = -std::numeric_limits<double>::infinity();
  double best_left = best_up, best_right = best_up;
  for (size_t v = 0; v < nv; ++v) {
    const Vec3 d = vertex_at(mesh, v) - f.origin;
    const double up = dot(d, f.up), lateral = dot(d, f.lateral);
    if (up > best_up) {
      best_up = up;
      m.vertex.nearest_vertex = static_cast<int64_t>(v);
    }
    if (lateral > best_left) {
      best_left = lateral;
      m.euryon_left.nearest_vertex = static_cast<int64_t>(v);
    }
    if (-lateral > best_right) {
      best_right = -lateral;
      m.euryon_right.nearest_vertex = static_cast<int64_t>(v);
    }
  }
  m.vertex.position = vertex_at(mesh, static_cast<size_t>(m.vertex.nearest_vertex));
  m.euryon_left.position = vertex_at(mesh, static_cast<size_t>(m.euryon_left.nearest_vertex));
  m.euryon_right.position = vertex_at(mesh, static_cast<size_t>(m.euryon_right.nearest_vertex));
  m.vertex_height = best_up;
  m.max_width = norm(m.euryon_left.position - m.euryon_right.position);

  // Mid-sagittal section: glabella (most anterior) and opisthocranion (farthest from it).
  SSM_TRY(workspace.section(mesh, f.origin, f.lateral, diag));
  if (workspace.loop_count() == 0) {
    return diag.fail(Status::kNotFound,
                     "measure head: the mesh does not cross the mid-sagittal "
                     "plane of its landmarks");
  }
  double best_forward = -std::numeric_limits<double>::infinity();
  for (size_t l = 0; l < workspace.loop_count(); ++l) {
    for (const Vec3& p : workspace.loop(l).points) {
      const double forward = dot(p - f.origin, f.forward);
      if (forward > best_forward) {
        best_forward = forward;
        m.glabella.position = p;
      }
    }
  }
  double best_distance = -1;
  for (size_t l = 0; l < workspace.loop_count(); ++l) {
    for (const Vec3& p : workspace.loop(l).points) {
      const double d = norm(p - m.glabella.position);
      if (d > best_distance) {
        best_distance = d;
        m.opisthocranion.position = p;
      }
    }
  }
  m.max_length = best_distance;
  if (!(m.max_length > 0)) {
    return diag.fail(Status::kNotFound, "measure head: the mid-sagittal section is a single point");
  }
  m.cephalic_index = 100.0 * m.max_width / m.max_length;
  m.glabella.nearest_vertex = nearest_vertex(mesh, m.glabella.position);
  m.opisthocranion.nearest_vertex = nearest_vertex(mesh, m.opisthocranion.position);

  // Circumference plane: through glabella and opisthocranion, containing the lateral direction.
  const Vec3 g_to_op = m.opisthocranion.position - m.glabella.position;
  Vec3 hc_normal = cross(g_to_op, f.lateral);
  hc_normal = hc_normal * (1.0 / norm(hc_normal));
  SSM_TRY(workspace.section(mesh, m.glabella.position, hc_normal, diag));
  // The loop through the glabella: the one with the point nearest to it.
  ContourView contour;
  bool found = false;
  double nearest = std::numeric_limits<double>::infinity();
  for (size_t l = 0; l < workspace.loop_count(); ++l) {
    const ContourView line = workspace.loop(l);
    for (const Vec3& p : line.points) {
      const double d = norm(p - m.glabella.position);
      if (d < nearest) {
        nearest = d;
        contour = line;
        found = true;
      }
    }
  }
  if (!found || !contour.closed) {
    return diag.fail(Status::kNotFound,
                     "measure head: the circumference section through glabella "
                     "and opisthocranion is not a closed curve on this mesh (is it cut too high?)");
  }
  double perimeter = 0;
  const size_t n = contour.points.size();
  for (size_t i = 0; i < n; ++i) {
    perimeter += norm(contour.points[(i + 1) % n] - contour.points[i]);
  }
  m.head_circumference = perimeter;
  const Vec3 centre = m.glabella.position + g_to_op * 0.5;
  const Vec3 forward_axis = g_to_op * (-1.0 / m.max_length);
  // hc_normal = (op - g) x lateral points up, so +30 deg about it turns forward away from
  // lateral (towards the patient's right): d_plus runs from right-front to left-back.
  ContourDiagonals diagonals;
  SSM_TRY(contour_diagonals(contour, centre, forward_axis, hc_normal, 30.0, &diagonals, diag));
  m.diagonal_right_front = diagonals.d_plus;
  m.diagonal_left_front = diagonals.d_minus;
  m.cvai = diagonals.cvai;
  const Vec3 frontal_centre = m.glabella.position + g_to_op * 0.25;
  const Vec3 in_plane_lateral = cross(hc_normal, forward_axis);
  SSM_TRY(contour_chord(contour, frontal_centre, in_plane_lateral, &m.frontal_width, diag));
  *out = m;
  return Status::kOk;
}

}  // namespace ssm::cranio
