// Shared helpers of the geodesic tests: meshes as TriangleMesh, random surface points, a noisy
// sphere.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "geodesic/geodesic_mesh.h"
#include "geodesic/surface_point.h"
#include "mesh/triangle_mesh.h"
#include "support/analytic_meshes.h"

namespace ssm::test {

inline TriangleMesh to_triangle_mesh(const SimpleMesh& simple) {
  TriangleMesh mesh;
  mesh.positions = simple.positions;
  mesh.triangles = simple.triangles;
  return mesh;
}

// Icosphere with every vertex moved radially by a uniform factor in [1 - amplitude, 1 + amplitude].
inline TriangleMesh noisy_sphere(int level, double amplitude, uint32_t seed) {
  TriangleMesh mesh = to_triangle_mesh(icosphere(level));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(1.0 - amplitude, 1.0 + amplitude);
  for (size_t v = 0; v < mesh.vertex_count(); ++v) {
    const double s = u(rng);
    for (int k = 0; k < 3; ++k) {
      mesh.positions[3 * v + k] = static_cast<float>(mesh.positions[3 * v + k] * s);
    }
  }
  return mesh;
}

// A random point: a vertex one time in four, otherwise uniform in a random face.
inline geodesic::SurfacePoint random_point(const geodesic::GeodesicMesh& mesh, std::mt19937& rng,
                                           bool allow_vertex = true) {
  std::uniform_int_distribution<uint32_t> pick_face(0,
                                                    static_cast<uint32_t>(mesh.face_count() - 1));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const uint32_t f = pick_face(rng);
  if (allow_vertex && u(rng) < 0.25) {
    return geodesic::SurfacePoint::vertex(mesh.corner_vertex(f, static_cast<int>(u(rng) * 2.999)));
  }
  double a = u(rng), b = u(rng);
  if (a + b > 1.0) {
    a = 1.0 - a;
    b = 1.0 - b;
  }
  return geodesic::SurfacePoint::in_face(f, 1.0 - a - b, a, b);
}

}  // namespace ssm::test
