#include "geodesic/surface_point.h"

#include <cmath>

namespace ssm::geodesic {

Status validate_point(const GeodesicMesh& mesh, const SurfacePoint& point, Diagnostics& diag) {
  switch (point.kind) {
    case PointKind::kVertex:
      if (point.index >= mesh.vertex_count()) {
        return diag.fail(Status::kInvalidArgument,
                         "surface point: vertex %u is out of range (%zu vertices)", point.index,
                         mesh.vertex_count());
      }
      if (mesh.vertex_halfedge(point.index) == kNone) {
        return diag.fail(Status::kInvalidArgument, "surface point: vertex %u belongs to no face",
                         point.index);
      }
      return Status::kOk;
    case PointKind::kEdge:
      if (point.index >= mesh.halfedge_count()) {
        return diag.fail(Status::kInvalidArgument,
                         "surface point: half-edge %u is out of range (%zu half-edges)",
                         point.index, mesh.halfedge_count());
      }
      if (!std::isfinite(point.t)) {
        return diag.fail(Status::kNonFinite, "surface point: edge parameter t is not finite");
      }
      if (point.t < 0.0 || point.t > 1.0) {
        return diag.fail(Status::kInvalidArgument,
                         "surface point: edge parameter t = %g is outside [0, 1]", point.t);
      }
      return Status::kOk;
    case PointKind::kFace: {
      if (point.index >= mesh.face_count()) {
        return diag.fail(Status::kInvalidArgument,
                         "surface point: face %u is out of range (%zu faces)", point.index,
                         mesh.face_count());
      }
      double sum = 0.0;
      for (double b : point.bary) {
        if (!std::isfinite(b)) {
          return diag.fail(Status::kNonFinite, "surface point: a barycentric weight is not finite");
        }
        if (b < -1e-9) {
          return diag.fail(
              Status::kInvalidArgument,
              "surface point: barycentric weight %g is negative (point outside face %u)", b,
              point.index);
        }
        sum += b;
      }
      if (std::abs(sum - 1.0) > 1e-6) {
        return diag.fail(Status::kInvalidArgument,
                         "surface point: barycentric weights sum to %.9g, not 1", sum);
      }
      return Status::kOk;
    }
  }
  return diag.fail(Status::kInvalidArgument, "surface point: unknown kind %d",
                   static_cast<int>(point.kind));
}

Eigen::Vector3d point_position(const GeodesicMesh& mesh, const SurfacePoint& point) {
  switch (point.kind) {
    case PointKind::kVertex: return mesh.position(point.index);
    case PointKind::kEdge:
      return (1.0 - point.t) * mesh.position(mesh.origin(point.index)) +
             point.t * mesh.position(mesh.target(point.index));
    case PointKind::kFace:
      return point.bary[0] * mesh.position(mesh.corner_vertex(point.index, 0)) +
             point.bary[1] * mesh.position(mesh.corner_vertex(point.index, 1)) +
             point.bary[2] * mesh.position(mesh.corner_vertex(point.index, 2));
  }
  return Eigen::Vector3d::Zero();
}

bool barycentric_in_face(const GeodesicMesh& mesh, const SurfacePoint& point, uint32_t face,
                         double out[3]) {
  out[0] = out[1] = out[2] = 0.0;
  switch (point.kind) {
    case PointKind::kVertex: {
      const int k = mesh.corner_of(face, point.index);
      if (k < 0) return false;
      out[k] = 1.0;
      return true;
    }
    case PointKind::kEdge: {
      const uint32_t edge = mesh.edge_of(point.index);
      bool side = false;
      for (uint32_t k = 0; k < 3; ++k) side = side || mesh.edge_of(3 * face + k) == edge;
      if (!side) return false;
      const int ka = mesh.corner_of(face, mesh.origin(point.index));
      const int kb = mesh.corner_of(face, mesh.target(point.index));
      out[ka] = 1.0 - point.t;
      out[kb] = point.t;
      return true;
    }
    case PointKind::kFace:
      if (point.index != face) return false;
      out[0] = point.bary[0];
      out[1] = point.bary[1];
      out[2] = point.bary[2];
      return true;
  }
  return false;
}

uint32_t some_face_of(const GeodesicMesh& mesh, const SurfacePoint& point) {
  switch (point.kind) {
    case PointKind::kVertex: {
      const auto faces = mesh.vertex_faces(point.index);
      return faces.empty() ? kNone : faces[0];
    }
    case PointKind::kEdge: return GeodesicMesh::face_of(point.index);
    case PointKind::kFace: return point.index;
  }
  return kNone;
}

size_t faces_of(const GeodesicMesh& mesh, const SurfacePoint& point, std::span<uint32_t> out) {
  size_t count = 0;
  auto emit = [&](uint32_t f) {
    if (count < out.size()) out[count] = f;
    ++count;
  };
  switch (point.kind) {
    case PointKind::kVertex:
      for (uint32_t f : mesh.vertex_faces(point.index)) emit(f);
      break;
    case PointKind::kEdge: {
      emit(GeodesicMesh::face_of(point.index));
      const uint32_t t = mesh.twin(point.index);
      if (t != kNone) emit(GeodesicMesh::face_of(t));
      break;
    }
    case PointKind::kFace: emit(point.index); break;
  }
  return count;
}

double curve_length(const GeodesicMesh& mesh, const SurfaceCurve& curve) {
  double length = 0.0;
  for (size_t i = 0; i + 1 < curve.points.size() && i < curve.segment_faces.size(); ++i) {
    const uint32_t f = curve.segment_faces[i];
    Eigen::Vector2d corners[3];
    mesh.layout_face(f, corners);
    double a[3], b[3];
    if (!barycentric_in_face(mesh, curve.points[i], f, a) ||
        !barycentric_in_face(mesh, curve.points[i + 1], f, b)) {
      length += (point_position(mesh, curve.points[i + 1]) - point_position(mesh, curve.points[i]))
                    .norm();
      continue;
    }
    const Eigen::Vector2d pa = a[0] * corners[0] + a[1] * corners[1] + a[2] * corners[2];
    const Eigen::Vector2d pb = b[0] * corners[0] + b[1] * corners[1] + b[2] * corners[2];
    length += (pb - pa).norm();
  }
  return length;
}

double curve_length_3d(const GeodesicMesh& mesh, const SurfaceCurve& curve) {
  double length = 0.0;
  for (size_t i = 0; i + 1 < curve.points.size(); ++i) {
    length +=
        (point_position(mesh, curve.points[i + 1]) - point_position(mesh, curve.points[i])).norm();
  }
  return length;
}

void curve_faces(const SurfaceCurve& curve, std::vector<uint32_t>* out) {
  out->clear();
  for (uint32_t f : curve.segment_faces) {
    if (out->empty() || out->back() != f) out->push_back(f);
  }
}

Status validate_curve(const GeodesicMesh& mesh, const SurfaceCurve& curve, Diagnostics& diag) {
  for (size_t i = 0; i < curve.points.size(); ++i) {
    if (validate_point(mesh, curve.points[i], diag) != Status::kOk) {
      return diag.add_context("curve point %zu: ", i);
    }
  }
  const size_t segments = curve.points.empty() ? 0 : curve.points.size() - 1;
  if (curve.segment_faces.size() != segments) {
    return diag.fail(Status::kInvalidArgument, "curve: %zu segment faces for %zu segments",
                     curve.segment_faces.size(), segments);
  }
  for (size_t i = 0; i < segments; ++i) {
    const uint32_t f = curve.segment_faces[i];
    if (f >= mesh.face_count()) {
      return diag.fail(Status::kInvalidArgument, "curve: segment %zu has face %u out of range", i,
                       f);
    }
    if (!point_on_face(mesh, curve.points[i], f) || !point_on_face(mesh, curve.points[i + 1], f)) {
      return diag.fail(Status::kInvalidArgument,
                       "curve: segment %zu does not lie in its face %u (an end point is not on it)",
                       i, f);
    }
  }
  return Status::kOk;
}

}  // namespace ssm::geodesic

namespace ssm::geodesic {
SurfacePoint canonical_point(const GeodesicMesh& mesh, const SurfacePoint& point) {
  if (point.kind == PointKind::kEdge) {
    if (point.t <= 0.0) return SurfacePoint::vertex(mesh.origin(point.index));
    if (point.t >= 1.0) return SurfacePoint::vertex(mesh.target(point.index));
    return point;
  }
  if (point.kind == PointKind::kFace) {
    int zeros = 0, nonzero = 0;
    for (int k = 0; k < 3; ++k) {
      if (point.bary[k] <= 0.0) {
        ++zeros;
      } else {
        nonzero = k;
      }
    }
    if (zeros >= 2) return SurfacePoint::vertex(mesh.corner_vertex(point.index, nonzero));
    if (zeros == 1) {
      for (uint32_t k = 0; k < 3; ++k) {
        if (point.bary[k] <= 0.0) {
          const uint32_t a = (k + 1) % 3, b = (k + 2) % 3;
          const double sum = point.bary[a] + point.bary[b];
          return SurfacePoint::on_edge(3 * point.index + a, point.bary[b] / sum);
        }
      }
    }
  }
  return point;
}
}  // namespace ssm::geodesic
