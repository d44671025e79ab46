// Points on a triangle mesh surface and curves made of them.
//
// A point is a vertex, a point on an edge (half-edge h and t in [0, 1] from origin(h) to
// target(h)), or a point inside a face (barycentric weights of the face's corners 0, 1, 2).
// A curve is a sequence of points in which consecutive points share a face; segment i (from
// point i to point i + 1) runs straight inside face segment_faces[i] (straight in that face's
// intrinsic plane). This is what cuts and the matching functional consume.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "core/diagnostics.h"
#include "core/status.h"
#include "geodesic/geodesic_mesh.h"

namespace ssm::geodesic {

enum class PointKind : uint8_t { kVertex = 0, kEdge = 1, kFace = 2 };

struct SurfacePoint {
  PointKind kind = PointKind::kVertex;
  uint32_t index = kNone;            // vertex, half-edge or face
  double t = 0.0;                    // kEdge: position along the half-edge
  double bary[3] = {0.0, 0.0, 0.0};  // kFace

  static SurfacePoint vertex(uint32_t v) {
    SurfacePoint p;
    p.kind = PointKind::kVertex;
    p.index = v;
    return p;
  }
  static SurfacePoint on_edge(uint32_t halfedge, double t) {
    SurfacePoint p;
    p.kind = PointKind::kEdge;
    p.index = halfedge;
    p.t = t;
    return p;
  }
  static SurfacePoint in_face(uint32_t face, double b0, double b1, double b2) {
    SurfacePoint p;
    p.kind = PointKind::kFace;
    p.index = face;
    p.bary[0] = b0;
    p.bary[1] = b1;
    p.bary[2] = b2;
    return p;
  }
};

// Index in range, t in [0, 1], barycentrics finite, >= 0 (to -1e-9) and summing to 1 (to 1e-6).
Status validate_point(const GeodesicMesh& mesh, const SurfacePoint& point, Diagnostics& diag);

Eigen::Vector3d point_position(const GeodesicMesh& mesh, const SurfacePoint& point);

// Barycentric weights of `point` with respect to the corners of face f, or false when the point
// does not lie on f (a vertex not of f, an edge not a side of f, another face).
bool barycentric_in_face(const GeodesicMesh& mesh, const SurfacePoint& point, uint32_t face,
                         double out[3]);

inline bool point_on_face(const GeodesicMesh& mesh, const SurfacePoint& point, uint32_t face) {
  double unused[3];
  return barycentric_in_face(mesh, point, face, unused);
}

// Some face containing the point (for a vertex, its first incident face); kNone if none.
uint32_t some_face_of(const GeodesicMesh& mesh, const SurfacePoint& point);

// Writes the faces that contain the point (all faces around a vertex, one or two for an edge,
// one for a face point) into `out`, returning how many there were; at most out.size() are
// written.
size_t faces_of(const GeodesicMesh& mesh, const SurfacePoint& point, std::span<uint32_t> out);

struct SurfaceCurve {
  std::vector<SurfacePoint> points;
  std::vector<uint32_t> segment_faces;  // points.size() - 1 entries

  void clear() {
    points.clear();
    segment_faces.clear();
  }
  size_t size() const { return points.size(); }
};

// Length of the curve in the mesh's intrinsic (possibly weighted) metric: each segment measured in
// the planar layout of its face.
double curve_length(const GeodesicMesh& mesh, const SurfaceCurve& curve);
// Length of the 3D polyline through the points' positions.
double curve_length_3d(const GeodesicMesh& mesh, const SurfaceCurve& curve);

// The faces the curve runs through, in order, each listed once per visit (consecutive repeats
// merged). Appends to `out` after clearing it.
void curve_faces(const SurfaceCurve& curve, std::vector<uint32_t>* out);

// Checks a curve: every point valid, segment_faces sized and each segment's two end points lying
// on its face.
Status validate_curve(const GeodesicMesh& mesh, const SurfaceCurve& curve, Diagnostics& diag);

}  // namespace ssm::geodesic

namespace ssm::geodesic {
// The same point in its simplest form: an edge point at t = 0 or 1 becomes a vertex, a face point
// with zero weights becomes an edge point or a vertex.
SurfacePoint canonical_point(const GeodesicMesh& mesh, const SurfacePoint& point);
}  // namespace ssm::geodesic
