// Helpers for the decomposition tests: meshes with known geometry and landmark placement.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "correspond/cell_complex.h"
#include "geodesic/surface_point.h"
#include "mesh/triangle_mesh.h"
#include "support/analytic_meshes.h"

namespace ssm::test {

inline TriangleMesh to_mesh(const SimpleMesh& s) {
  TriangleMesh m;
  m.positions = s.positions;
  m.triangles = s.triangles;
  return m;
}

inline Eigen::Vector3d vertex_of(const TriangleMesh& m, uint32_t v) {
  return Eigen::Vector3d(m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]);
}

// The surface point where the ray from the origin along `dir` leaves a star-shaped closed mesh
// (brute force over faces), as a face point.
inline geodesic::SurfacePoint radial_point(const TriangleMesh& m, const Eigen::Vector3d& dir) {
  const Eigen::Vector3d d = dir.normalized();
  for (uint32_t f = 0; f < m.face_count(); ++f) {
    const Eigen::Vector3d a = vertex_of(m, m.triangles[3 * f]),
                          b = vertex_of(m, m.triangles[3 * f + 1]),
                          c = vertex_of(m, m.triangles[3 * f + 2]);
    // Solve t d = a + u (b - a) + v (c - a).
    Eigen::Matrix3d A;
    A.col(0) = d;
    A.col(1) = a - b;
    A.col(2) = a - c;
    if (std::fabs(A.determinant()) < 1e-15) continue;
    const Eigen::Vector3d x = A.inverse() * a;
    if (x[0] > 0 && x[1] >= 0 && x[2] >= 0 && x[1] + x[2] <= 1) {
      return geodesic::SurfacePoint::in_face(f, 1 - x[1] - x[2], x[1], x[2]);
    }
  }
  return geodesic::SurfacePoint::vertex(0);
}

// Open tube of radius r and height h around z: nu vertices round, nv + 1 rings; outward normals.
inline TriangleMesh tube(double r, double h, uint32_t nu, uint32_t nv) {
  TriangleMesh m;
  const double pi = 3.14159265358979323846;
  for (uint32_t j = 0; j <= nv; ++j) {
    for (uint32_t i = 0; i < nu; ++i) {
      const double t = 2 * pi * i / nu;
      m.positions.push_back(static_cast<float>(r * std::cos(t)));
      m.positions.push_back(static_cast<float>(r * std::sin(t)));
      m.positions.push_back(static_cast<float>(h * j / nv));
    }
  }
  auto id = [&](uint32_t i, uint32_t j) { return j * nu + i % nu; };
  for (uint32_t j = 0; j < nv; ++j) {
    for (uint32_t i = 0; i < nu; ++i) {
      m.triangles.insert(m.triangles.end(), {id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.insert(m.triangles.end(), {id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return m;
}

// Flat disc of radius r in z = 0: `rings` rings of 4 k vertices (k = 1..rings, so every ring has
// a vertex on each axis end), interior vertices jittered tangentially by `jitter` of the ring
// spacing. Triangulated ring to ring by advancing along the two polygons.
inline TriangleMesh flat_disc(double r, uint32_t rings, double jitter, uint32_t seed) {
  TriangleMesh m;
  const double pi = 3.14159265358979323846;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  m.positions = {0.f, 0.f, 0.f};
  std::vector<uint32_t> start(rings + 1, 0), count(rings + 1, 1);
  for (uint32_t k = 1; k <= rings; ++k) {
    start[k] = static_cast<uint32_t>(m.positions.size() / 3);
    count[k] = 4 * k;
    for (uint32_t i = 0; i < 4 * k; ++i) {
      const double t = 2 * pi * i / (4.0 * k);
      double x = r * k / rings * std::cos(t), y = r * k / rings * std::sin(t);
      if (k < rings) {
        x += jitter * r / rings * uni(rng);
        y += jitter * r / rings * uni(rng);
      }
      m.positions.push_back(static_cast<float>(x));
      m.positions.push_back(static_cast<float>(y));
      m.positions.push_back(0.f);
    }
  }
  // Ring 0 -> 1: a fan.
  for (uint32_t i = 0; i < 4; ++i)
    m.triangles.insert(m.triangles.end(), {0u, start[1] + i, start[1] + (i + 1) % 4});
  for (uint32_t k = 1; k < rings; ++k) {
    const uint32_t n0 = count[k], n1 = count[k + 1];
    uint32_t i = 0, j = 0;
    while (i < n0 || j < n1) {
      // Advance on the ring whose next vertex comes first in angle.
      const double ti = (i + 1.0) / n0, tj = (j + 1.0) / n1;
      const uint32_t a = start[k] + i % n0, b = start[k + 1] + j % n1;
      if (j < n1 && (i >= n0 || tj <= ti)) {
        m.triangles.insert(m.triangles.end(), {a, b, start[k + 1] + (j + 1) % n1});
        ++j;
      } else {
        m.triangles.insert(m.triangles.end(), {a, b, start[k] + (i + 1) % n0});
        ++i;
      }
    }
  }
  return m;
}

// Adds an edge to a complex, returning its 1-based id.
inline int32_t add_edge(correspond::CellComplex* k, const std::string& from, const std::string& to,
                        bool boundary = false, const std::string& name = "") {
  correspond::ComplexEdge e;
  e.a = static_cast<uint32_t>(k->vertex_index(from));
  e.b = static_cast<uint32_t>(k->vertex_index(to));
  e.boundary = boundary;
  e.name = name.empty() ? from + "-" + to : name;
  k->edges.push_back(e);
  return static_cast<int32_t>(k->edges.size());
}

}  // namespace ssm::test
