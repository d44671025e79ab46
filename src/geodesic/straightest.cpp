#include "geodesic/straightest.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Geometry>

namespace ssm::geodesic {

namespace {

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

Eigen::Vector2d rotate(const Eigen::Vector2d& v, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}

// The planar layout of face f and its 3D frame (x along corner 0 -> 1, y completing it in the
// face plane, counter-clockwise), so layout vectors and 3D tangent vectors convert both ways.
struct FaceFrame {
  Eigen::Vector2d corner[3];
  Eigen::Vector3d origin, x, y;
  void build(const GeodesicMesh& mesh, uint32_t f) {
    mesh.layout_face(f, corner);
    const Eigen::Vector3d p0 = mesh.position(mesh.corner_vertex(f, 0));
    const Eigen::Vector3d p1 = mesh.position(mesh.corner_vertex(f, 1));
    const Eigen::Vector3d p2 = mesh.position(mesh.corner_vertex(f, 2));
    origin = p0;
    x = (p1 - p0).normalized();
    const Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
    y = n.cross(p1 - p0).normalized();
  }
  Eigen::Vector2d to_layout(const Eigen::Vector3d& v) const { return {v.dot(x), v.dot(y)}; }
  Eigen::Vector3d to_3d(const Eigen::Vector2d& v) const { return v.x() * x + v.y() * y; }
};

// Position of a point of face f in f's layout.
Eigen::Vector2d in_layout(const GeodesicMesh& mesh, const FaceFrame& frame, const SurfacePoint& p,
                          uint32_t f) {
  double b[3];
  barycentric_in_face(mesh, p, f, b);
  return b[0] * frame.corner[0] + b[1] * frame.corner[1] + b[2] * frame.corner[2];
}

}  // namespace

Status straightest_geodesic(const GeodesicMesh& mesh, const SurfacePoint& start_in,
                            const Eigen::Vector3d& direction, double length,
                            const Eigen::Vector3d& transport, StraightestResult* result,
                            SurfaceCurve* curve, Diagnostics& diag, size_t max_steps) {
  if (result == nullptr)
    return diag.fail(Status::kNullArgument, "straightest geodesic: result is null");
  if (mesh.weighted()) {
    return diag.fail(
        Status::kUnsupported,
        "straightest geodesic: 3D directions need the Euclidean metric (clear the weights)");
  }
  SSM_TRY(validate_point(mesh, start_in, diag));
  if (!direction.allFinite() || !transport.allFinite() || !std::isfinite(length)) {
    return diag.fail(Status::kNonFinite,
                     "straightest geodesic: direction, transport or length is not finite");
  }
  if (length < 0.0)
    return diag.fail(Status::kInvalidArgument, "straightest geodesic: length %g < 0", length);
  const SurfacePoint start = canonical_point(mesh, start_in);
  *result = StraightestResult{};
  if (curve != nullptr) curve->clear();

  // Pick the start face and the direction in its layout.
  FaceFrame frame;
  uint32_t face = kNone;
  Eigen::Vector2d d;
  if (start.kind == PointKind::kVertex) {
    // First a corner whose face's plane holds the direction (on a curved mesh a direction given
    // in one face's plane may also project into a neighbouring corner), then any.
    for (int pass = 0; pass < 2 && face == kNone; ++pass) {
      for (uint32_t f : mesh.vertex_faces(start.index)) {
        frame.build(mesh, f);
        const int c = mesh.corner_of(f, start.index);
        const Eigen::Vector2d v = frame.corner[c];
        const Eigen::Vector2d e1 = frame.corner[(c + 1) % 3] - v;
        const Eigen::Vector2d e2 = frame.corner[(c + 2) % 3] - v;
        const Eigen::Vector2d q = frame.to_layout(direction);
        if (pass == 0 && q.squaredNorm() < (1.0 - 1e-10) * direction.squaredNorm()) continue;
        if (q.squaredNorm() > 0.0 && cross2(e1, q) >= 0.0 && cross2(q, e2) >= 0.0) {
          face = f;
          d = q;
          break;
        }
      }
    }
  } else {
    face = some_face_of(mesh, start);
    frame.build(mesh, face);
    d = frame.to_layout(direction);
  }
  if (face == kNone && start.kind == PointKind::kVertex && mesh.is_boundary_vertex(start.index) &&
      direction.squaredNorm() > 0.0) {
    // Pointing off the surface at a boundary vertex: stopped before the first step.
    result->end = start;
    result->end_position = point_position(mesh, start);
    result->end_direction = direction.normalized();
    result->transported = transport;
    result->hit_boundary = true;
    if (curve != nullptr) curve->points.push_back(start);
    return Status::kOk;
  }
  if (face == kNone || !(d.squaredNorm() > 0.0)) {
    return diag.fail(
        Status::kInvalidArgument,
        "straightest geodesic: the direction has no component in the start face's plane");
  }
  d.normalize();
  frame.build(mesh, face);
  Eigen::Vector2d p = in_layout(mesh, frame, start, face);
  // The transported vector as (angle to d, length): constant along a straightest geodesic.
  const Eigen::Vector2d t2 = frame.to_layout(transport);
  const double transport_angle = std::atan2(cross2(d, t2), d.dot(t2));
  const double transport_length = t2.norm();
  if (curve != nullptr) curve->points.push_back(start);

  double remaining = length;
  SurfacePoint here = start;
  uint32_t arrived_over = kNone;  // half-edge of `face` we entered through (not to exit through)
  size_t steps = 0;
  while (remaining > 0.0) {
    if (++steps > max_steps) {
      return diag.fail(Status::kNotConverged, "straightest geodesic: more than %zu faces visited",
                       max_steps);
    }
    // Exit edge of the ray p + s d in the current face.
    double best_s = std::numeric_limits<double>::infinity();
    uint32_t exit_local = 3;
    for (uint32_t k = 0; k < 3; ++k) {
      if (3 * face + k == arrived_over) continue;
      const Eigen::Vector2d a = frame.corner[k], b = frame.corner[(k + 1) % 3];
      const Eigen::Vector2d e = b - a;
      const double denominator = cross2(e, d);
      if (!(denominator < 0.0)) continue;  // not moving out across this side
      const double s = cross2(a - p, e) / denominator * -1.0;
      const double s_clamped = s < 0.0 ? 0.0 : s;
      if (s_clamped < best_s) {
        best_s = s_clamped;
        exit_local = k;
      }
    }
    if (exit_local == 3) {
      return diag.fail(Status::kInternal, "straightest geodesic: no exit side in face %u", face);
    }
    if (remaining <= best_s) {
      p += remaining * d;
      result->travelled += remaining;
      remaining = 0.0;
      // End point: barycentric in this face.
      const Eigen::Vector2d* c = frame.corner;
      const double area = cross2(c[1] - c[0], c[2] - c[0]);
      double b1 = cross2(p - c[0], c[2] - c[0]) / area;
      double b2 = cross2(c[1] - c[0], p - c[0]) / area;
      b1 = std::max(0.0, b1);
      b2 = std::max(0.0, b2);
      double b0 = std::max(0.0, 1.0 - b1 - b2);
      const double sum = b0 + b1 + b2;
      here = SurfacePoint::in_face(face, b0 / sum, b1 / sum, b2 / sum);
      break;
    }
    p += best_s * d;
    result->travelled += best_s;
    remaining -= best_s;
    const uint32_t h = 3 * face + exit_local;
    const Eigen::Vector2d a = frame.corner[exit_local], b = frame.corner[(exit_local + 1) % 3];
    const double edge_length = (b - a).norm();
    double u = edge_length > 0.0 ? (p - a).dot(b - a) / (edge_length * edge_length) : 0.0;
    const double snap = 1e-9;
    if (u > snap && u < 1.0 - snap) {
      // Through the side: unfold the next face.
      here = SurfacePoint::on_edge(h, u);
      if (curve != nullptr) {
        curve->segment_faces.push_back(face);
        curve->points.push_back(here);
      }
      const uint32_t t = mesh.twin(h);
      if (t == kNone) {
        result->hit_boundary = true;
        break;
      }
      const uint32_t next_face = GeodesicMesh::face_of(t);
      FaceFrame next;
      next.build(mesh, next_face);
      // Rigid map: a -> next layout of origin(h) (= target(t)), b -> origin(t).
      const Eigen::Vector2d a2 = next.corner[GeodesicMesh::next(t) % 3], b2 = next.corner[t % 3];
      const Eigen::Vector2d from = (b - a).normalized(), to = (b2 - a2).normalized();
      const double angle = std::atan2(cross2(from, to), from.dot(to));
      p = a2 + rotate(p - a, angle);
      d = rotate(d, angle).normalized();
      face = next_face;
      frame = next;
      arrived_over = t;
      ++result->faces_crossed;
      continue;
    }
    // Through a vertex: leave with equal angles on both sides.
    const uint32_t v = u <= snap ? mesh.origin(h) : mesh.target(h);
    here = SurfacePoint::vertex(v);
    if (curve != nullptr) {
      curve->segment_faces.push_back(face);
      curve->points.push_back(here);
    }
    ++result->vertices_crossed;
    if (mesh.is_boundary_vertex(v)) {
      result->hit_boundary = true;
      break;
    }
    const double half = 0.5 * mesh.angle_sum(v);
    uint32_t o = 3 * face + static_cast<uint32_t>(mesh.corner_of(face, v));
    Eigen::Vector2d vpos = frame.corner[o % 3];
    // Angle from the side along o (counter-clockwise) to the way back.
    const Eigen::Vector2d e1 = frame.corner[GeodesicMesh::next(o) % 3] - vpos;
    const Eigen::Vector2d back = -d;
    double phi = std::atan2(std::abs(cross2(e1, back)), e1.dot(back));
    double accumulated = mesh.corner_angle(o) - phi;  // counter-clockwise from the way back
    size_t guard = 0;
    while (accumulated < half) {
      o = mesh.twin(GeodesicMesh::prev(o));
      if (o == kNone || ++guard > mesh.vertex_faces(v).size() + 1) {
        return diag.fail(Status::kInternal, "straightest geodesic: fan of vertex %u is not closed",
                         v);
      }
      accumulated += mesh.corner_angle(o);
    }
    // The exit direction is in face(o), at (corner angle - (accumulated - half)) from side o.
    face = GeodesicMesh::face_of(o);
    frame.build(mesh, face);
    vpos = frame.corner[o % 3];
    const Eigen::Vector2d side = (frame.corner[GeodesicMesh::next(o) % 3] - vpos).normalized();
    const double into = mesh.corner_angle(o) - (accumulated - half);
    d = rotate(side, into).normalized();
    p = vpos;
    arrived_over = kNone;
    result->last_vertex_left_angle = half;
    result->last_vertex_right_angle = mesh.angle_sum(v) - half;
  }
  result->end = here;
  result->end_position = point_position(mesh, here);
  result->end_direction = frame.to_3d(d).normalized();
  result->transported = frame.to_3d(rotate(d, transport_angle) * transport_length);
  if (curve != nullptr && (curve->points.size() == 1 || here.kind == PointKind::kFace)) {
    curve->segment_faces.push_back(face);
    curve->points.push_back(here);
  }
  return Status::kOk;
}

}  // namespace ssm::geodesic
