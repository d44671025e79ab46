// Exact closest point on a triangle, in double precision. Shared by both closest-point searches
// (the Embree callback in src/query and the fixed-memory tree in src/bvh) and by the brute-force
// oracle, so all return bit-identical answers for the same triangle. A unit of its own so that
// neither search depends on the other.
#pragma once

#include "geometry/vec3.h"

namespace ssm::geometry {

// Where on the triangle the closest point lies; decides which pseudonormal signs the distance.
enum class TriangleFeature : unsigned char {
  kFace = 0,
  kVertex0,
  kVertex1,
  kVertex2,
  kEdge01,
  kEdge12,
  kEdge20,
};

struct TrianglePoint {
  Vec3d point;
  double squared_distance = 0;
  double u = 0;  // barycentric weight of vertex 1
  double v = 0;  // barycentric weight of vertex 2 (vertex 0 has 1 - u - v)
  TriangleFeature feature = TriangleFeature::kFace;
};

// Closest point of triangle (a, b, c) to p, by Voronoi regions (Ericson, Real-Time Collision
// Detection, 5.1.5). Degenerate triangles (zero area: collinear or coincident corners) fall back
// to the closest of the three edges, so they never divide by zero.
TrianglePoint closest_point_on_triangle(const Vec3d& p, const Vec3d& a, const Vec3d& b,
                                        const Vec3d& c);

}  // namespace ssm::geometry
