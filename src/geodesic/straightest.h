// Straightest geodesics and the discrete exponential map (thesis Sec. 3.7, Alg. 3.2, after
// Polthier and Schmies): from a surface point walk straight in a tangent direction for a given
// length, unfolding each face onto the last across the crossed edge; through a vertex leave so
// that the angles on the left and on the right of the path are equal (Theta / 2 each). The walk
// stops early at a boundary edge or boundary vertex and says so. A tangent vector is parallel
// transported along: its angle to the path direction stays constant (the discrete parallel
// transport of Polthier-Schmies), and it is reported in 3D at the end.
//
// 3D directions are read and written in the faces' planes of the vertex positions, so weights
// must not be set on the mesh (kUnsupported). Kernel-style: create() once; run() allocates
// nothing if the optional curve has capacity (reserve it).
#pragma once

#include <cstdint>

#include <Eigen/Core>

#include "core/diagnostics.h"
#include "core/result.h"
#include "core/status.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/surface_point.h"

namespace ssm::geodesic {

struct StraightestResult {
  SurfacePoint end;
  Eigen::Vector3d end_position = Eigen::Vector3d::Zero();
  Eigen::Vector3d end_direction = Eigen::Vector3d::Zero();  // unit, in the end face's plane
  Eigen::Vector3d transported = Eigen::Vector3d::Zero();    // the transported vector at the end
  double travelled = 0.0;     // length walked (== requested unless stopped at a boundary)
  bool hit_boundary = false;  // stopped at a boundary edge or vertex before the full length
  size_t faces_crossed = 0;
  size_t vertices_crossed = 0;
  double last_vertex_left_angle = 0.0;  // angles either side at the last vertex passed through
  double last_vertex_right_angle = 0.0;
};

// Walks from `start` in `direction` (a 3D vector, projected onto the start face's plane; for a
// vertex start, the face whose corner contains it) for `length`. `transport` (may be zero) is the
// tangent vector to carry along. `curve`, if not null, receives the polyline (points at every
// edge crossing and vertex). max_steps bounds the faces visited (kNotConverged beyond).
Status straightest_geodesic(const GeodesicMesh& mesh, const SurfacePoint& start,
                            const Eigen::Vector3d& direction, double length,
                            const Eigen::Vector3d& transport, StraightestResult* result,
                            SurfaceCurve* curve, Diagnostics& diag, size_t max_steps = 10000000);

}  // namespace ssm::geodesic
