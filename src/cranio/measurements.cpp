#include "cranio/measurements.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_map>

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
bool line_crossings(const SectionPolyline& contour, const Vec3& centre, const Vec3& direction,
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

Status plane_section(MeshView mesh, const Vec3& point, const Vec3& normal,
                     std::vector<SectionPolyline>* out, Diagnostics& diag) {
  out->clear();
  const size_t nv = mesh.vertex_count();
  std::vector<double> side(nv);
  for (size_t v = 0; v < nv; ++v) side[v] = dot(vertex_at(mesh, v) - point, normal);
  // Crossing points keyed by edge; each crossing has at most two segments on a manifold mesh.
  std::unordered_map<uint64_t, uint32_t> crossing_of_edge;
  std::vector<Vec3> crossings;
  std::vector<int64_t> link[2];
  auto crossing = [&](uint32_t a, uint32_t b) {
    if (a > b) std::swap(a, b);
    const uint64_t key = (static_cast<uint64_t>(a) << 32) | b;
    auto found = crossing_of_edge.find(key);
    if (found != crossing_of_edge.end()) return found->second;
    const double t = side[a] / (side[a] - side[b]);
    const Vec3 pa = vertex_at(mesh, a), pb = vertex_at(mesh, b);
    crossings.push_back(pa + (pb - pa) * t);
    link[0].push_back(-1);
    link[1].push_back(-1);
    const uint32_t id = static_cast<uint32_t>(crossings.size() - 1);
    crossing_of_edge.emplace(key, id);
    return id;
  };
  auto connect = [&](uint32_t a, uint32_t b) {
    for (uint32_t p : {a, b}) {
      const uint32_t other = p == a ? b : a;
      if (link[0][p] < 0) {
        link[0][p] = other;
      } else if (link[1][p] < 0) {
        link[1][p] = other;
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
      if ((side[a] >= 0) != (side[b] >= 0)) ends[found++] = crossing(a, b);
    }
    if (found == 2 && !connect(ends[0], ends[1])) {
      return diag.fail(Status::kInvalidArgument,
                       "plane section: the mesh is not edge-manifold near face %zu", f);
    }
  }
  std::vector<uint8_t> used(crossings.size(), 0);
  auto walk = [&](uint32_t start, SectionPolyline* line) {
    int64_t previous = -1, current = start;
    while (current >= 0 && !used[current]) {
      used[current] = 1;
      line->points.push_back(crossings[current]);
      const int64_t next = link[0][current] != previous ? link[0][current] : link[1][current];
      previous = current;
      current = next;
      if (current == start) {
        line->closed = true;
        break;
      }
    }
  };
  // Open chains first (from their ends), then the remaining closed loops.
  for (uint32_t c = 0; c < crossings.size(); ++c) {
    if (used[c] || (link[0][c] >= 0 && link[1][c] >= 0)) continue;
    SectionPolyline line;
    walk(c, &line);
    out->push_back(std::move(line));
  }
  for (uint32_t c = 0; c < crossings.size(); ++c) {
    if (used[c]) continue;
    SectionPolyline line;
    walk(c, &line);
    out->push_back(std::move(line));
  }
  return Status::kOk;
}

Status contour_chord(const SectionPolyline& contour, const Vec3& centre, const Vec3& direction,
                     double* length, Diagnostics& diag) {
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

Status contour_diagonals(const SectionPolyline& contour, const Vec3& centre, const Vec3& axis,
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

Status measure_head(MeshView mesh, const BaseLandmarks& landmarks, Measurements* out,
                    Diagnostics& diag) {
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
  std::vector<SectionPolyline> sagittal;
  SSM_TRY(plane_section(mesh, f.origin, f.lateral, &sagittal, diag));
  double best_forward = -std::numeric_limits<double>::infinity();
  for (const SectionPolyline& line : sagittal) {
    for (const Vec3& p : line.points) {
      const double forward = dot(p - f.origin, f.forward);
      if (forward > best_forward) {
        best_forward = forward;
        m.glabella.position = p;
      }
    }
  }
  if (sagittal.empty()) {
    return diag.fail(Status::kNotFound,
                     "measure head: the mesh does not cross the mid-sagittal "
                     "plane of its landmarks");
  }
  double best_distance = -1;
  for (const SectionPolyline& line : sagittal) {
    for (const Vec3& p : line.points) {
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
  std::vector<SectionPolyline> loops;
  SSM_TRY(plane_section(mesh, m.glabella.position, hc_normal, &loops, diag));
  // The loop through the glabella: the one with the point nearest to it.
  const SectionPolyline* contour = nullptr;
  double nearest = std::numeric_limits<double>::infinity();
  for (const SectionPolyline& line : loops) {
    for (const Vec3& p : line.points) {
      const double d = norm(p - m.glabella.position);
      if (d < nearest) {
        nearest = d;
        contour = &line;
      }
    }
  }
  if (contour == nullptr || !contour->closed) {
    return diag.fail(Status::kNotFound,
                     "measure head: the circumference section through glabella "
                     "and opisthocranion is not a closed curve on this mesh (is it cut too high?)");
  }
  double perimeter = 0;
  const size_t n = contour->points.size();
  for (size_t i = 0; i < n; ++i) {
    perimeter += norm(contour->points[(i + 1) % n] - contour->points[i]);
  }
  m.head_circumference = perimeter;
  const Vec3 centre = m.glabella.position + g_to_op * 0.5;
  const Vec3 forward_axis = g_to_op * (-1.0 / m.max_length);
  // hc_normal = (op - g) x lateral points up, so +30 deg about it turns forward away from
  // lateral (towards the patient's right): d_plus runs from right-front to left-back.
  ContourDiagonals diagonals;
  SSM_TRY(contour_diagonals(*contour, centre, forward_axis, hc_normal, 30.0, &diagonals, diag));
  m.diagonal_right_front = diagonals.d_plus;
  m.diagonal_left_front = diagonals.d_minus;
  m.cvai = diagonals.cvai;
  const Vec3 frontal_centre = m.glabella.position + g_to_op * 0.25;
  const Vec3 in_plane_lateral = cross(hc_normal, forward_axis);
  SSM_TRY(contour_chord(*contour, frontal_centre, in_plane_lateral, &m.frontal_width, diag));
  *out = m;
  return Status::kOk;
}

Status interfrontal_angle(const Measurements& measured, const Vec3& notch_left,
                          const Vec3& notch_right, double* degrees, Diagnostics& diag) {
  for (const Vec3* p : {&notch_left, &notch_right, &measured.glabella.position}) {
    if (!std::isfinite(p->x) || !std::isfinite(p->y) || !std::isfinite(p->z)) {
      return diag.fail(Status::kNonFinite, "interfrontal angle: %s has a non-finite coordinate",
                       p == &notch_left    ? "the left supraorbital notch"
                       : p == &notch_right ? "the right supraorbital notch"
                                           : "the glabella");
    }
  }
  const Vec3& up = measured.frame.up;
  auto axial = [&](const Vec3& notch) {
    const Vec3 d = notch - measured.glabella.position;
    return d - up * dot(d, up);
  };
  const Vec3 left = axial(notch_left), right = axial(notch_right);
  const double scale = norm(left) * norm(right);
  if (!(scale > 1e-12)) {
    return diag.fail(Status::kInvalidArgument,
                     "interfrontal angle: a supraorbital notch lies "
                     "straight below or above the glabella (no axial direction)");
  }
  *degrees = std::acos(std::clamp(dot(left, right) / scale, -1.0, 1.0)) * 180.0 / M_PI;
  return Status::kOk;
}

}  // namespace ssm::cranio
