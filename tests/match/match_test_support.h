// Shared helpers of the matching tests: planar grids, complexes written in code, one side of a
// match (mesh, geodesics, embedding, cell areas).
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "correspond/cell_complex.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/shortest_path.h"
#include "geodesic/surface_point.h"
#include "match/cell_areas.h"
#include "match/embedded_complex.h"
#include "match/minimise.h"
#include "match/stretching.h"
#include "mesh/triangle_mesh.h"

namespace ssm::test {

// The rectangle [0, w] x [0, h] in the plane z = 0 as an nx x ny grid of squares, each split
// along alternating diagonals (so no direction is preferred), counter-clockwise from +z.
inline TriangleMesh plane_grid(double w, double h, uint32_t nx, uint32_t ny) {
  TriangleMesh mesh;
  for (uint32_t j = 0; j <= ny; ++j) {
    for (uint32_t i = 0; i <= nx; ++i) {
      mesh.positions.push_back(static_cast<float>(w * i / nx));
      mesh.positions.push_back(static_cast<float>(h * j / ny));
      mesh.positions.push_back(0.0f);
    }
  }
  auto id = [&](uint32_t i, uint32_t j) { return j * (nx + 1) + i; };
  for (uint32_t j = 0; j < ny; ++j) {
    for (uint32_t i = 0; i < nx; ++i) {
      const uint32_t a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if ((i + j) % 2 == 0) {
        mesh.triangles.insert(mesh.triangles.end(), {a, b, c, a, c, d});
      } else {
        mesh.triangles.insert(mesh.triangles.end(), {a, b, d, b, c, d});
      }
    }
  }
  return mesh;
}

// The surface point at (x, y) of a plane_grid (brute force over faces, barycentric in 2D).
inline geodesic::SurfacePoint plane_point(const TriangleMesh& mesh, double x, double y) {
  for (uint32_t f = 0; f < mesh.face_count(); ++f) {
    double px[3], py[3];
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = mesh.triangles[3 * f + static_cast<uint32_t>(k)];
      px[k] = mesh.positions[3 * v];
      py[k] = mesh.positions[3 * v + 1];
    }
    const double det = (px[1] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (py[1] - py[0]);
    const double b1 = ((x - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (y - py[0])) / det;
    const double b2 = ((px[1] - px[0]) * (y - py[0]) - (x - px[0]) * (py[1] - py[0])) / det;
    const double b0 = 1.0 - b1 - b2;
    if (b0 >= -1e-12 && b1 >= -1e-12 && b2 >= -1e-12) {
      auto clamp = [](double b) { return b < 0.0 ? 0.0 : b; };
      const double s = clamp(b0) + clamp(b1) + clamp(b2);
      return geodesic::SurfacePoint::in_face(f, clamp(b0) / s, clamp(b1) / s, clamp(b2) / s);
    }
  }
  ADD_FAILURE() << "no face contains (" << x << ", " << y << ")";
  return geodesic::SurfacePoint::vertex(0);
}

inline void add_edge(correspond::CellComplex* k, const std::string& name, uint32_t a, uint32_t b,
                     bool boundary = false) {
  correspond::ComplexEdge e;
  e.a = a;
  e.b = b;
  e.boundary = boundary;
  e.name = name;
  k->edges.push_back(e);
}

// Corners A(0) B(1) C(2) D(3) of a rectangle and P(4) inside: the four triangles A B P, B C P,
// C D P, D A P, counter-clockwise. Rim edges along the mesh boundary when `boundary_rim`.
inline correspond::CellComplex fan_complex(bool boundary_rim) {
  correspond::CellComplex k;
  k.vertices = {"A", "B", "C", "D", "P"};
  add_edge(&k, "AB", 0, 1, boundary_rim);  // 1
  add_edge(&k, "BC", 1, 2, boundary_rim);  // 2
  add_edge(&k, "CD", 2, 3, boundary_rim);  // 3
  add_edge(&k, "DA", 3, 0, boundary_rim);  // 4
  add_edge(&k, "PA", 4, 0);                // 5
  add_edge(&k, "PB", 4, 1);                // 6
  add_edge(&k, "PC", 4, 2);                // 7
  add_edge(&k, "PD", 4, 3);                // 8
  k.cells = {{"ABP", {1, -6, 5}}, {"BCP", {2, -7, 6}}, {"CDP", {3, -8, 7}}, {"DAP", {4, -5, 8}}};
  return k;
}

// Corners A(0) B(1) C(2) D(3) of a 2 x 1 rectangle, P(4) and Q(5) inside (P left of Q): cells
// A P D, A B Q P, B C Q, D P Q C.
inline correspond::CellComplex ladder_complex() {
  correspond::CellComplex k;
  k.vertices = {"A", "B", "C", "D", "P", "Q"};
  add_edge(&k, "AB", 0, 1, true);  // 1
  add_edge(&k, "BC", 1, 2, true);  // 2
  add_edge(&k, "CD", 2, 3, true);  // 3
  add_edge(&k, "DA", 3, 0, true);  // 4
  add_edge(&k, "PQ", 4, 5);        // 5
  add_edge(&k, "AP", 0, 4);        // 6
  add_edge(&k, "DP", 3, 4);        // 7
  add_edge(&k, "BQ", 1, 5);        // 8
  add_edge(&k, "CQ", 2, 5);        // 9
  k.cells = {
      {"APD", {6, -7, 4}}, {"ABQP", {1, 8, -5, -6}}, {"BCQ", {2, 9, -8}}, {"DPQC", {7, 5, -9, 3}}};
  return k;
}

// One side of a match: a mesh, its geodesics, the embedding, its cell areas and the minimiser's
// view of them.
struct MatchFixtureSide {
  TriangleMesh mesh;
  geodesic::GeodesicMesh geo;
  geodesic::ShortestPath paths;
  match::EmbeddedComplex emb;
  match::CellAreas areas;
  match::MatchSurface surface;

  MatchFixtureSide(TriangleMesh m, const correspond::CellComplex& k,
                   const std::vector<geodesic::SurfacePoint>& pts)
      : mesh(std::move(m)) {
    Diagnostics diag;
    EXPECT_EQ(geo.build(mesh.view(), diag), Status::kOk) << diag.message();
    EXPECT_EQ(paths.create(geo, diag), Status::kOk) << diag.message();
    EXPECT_EQ(match::embed_complex(geo, k, pts, paths, &emb, diag), Status::kOk) << diag.message();
    EXPECT_EQ(match::compute_cell_areas(emb, &areas, diag), Status::kOk) << diag.message();
    surface.embedded = &emb;
    surface.areas = &areas;
    surface.paths = &paths;
  }
  MatchFixtureSide(const MatchFixtureSide&) = delete;
  match::MatchSide side() const { return {&emb, &areas}; }
  Eigen::Vector3d position(uint32_t v) const {
    return geodesic::point_position(geo, emb.points[v]);
  }
  // Moves complex vertex v to p and recomputes its edges and the areas.
  void move(uint32_t v, const geodesic::SurfacePoint& p) {
    Diagnostics diag;
    emb.points[v] = p;
    ASSERT_EQ(match::update_vertex_edges(emb, v, paths, diag), Status::kOk) << diag.message();
    ASSERT_EQ(match::compute_cell_areas(emb, &areas, diag), Status::kOk) << diag.message();
  }
};

// The mesh with every position mapped by x -> linear x + t.
inline TriangleMesh transformed(TriangleMesh m, const Eigen::Matrix3d& linear,
                                const Eigen::Vector3d& t) {
  for (size_t v = 0; v < m.vertex_count(); ++v) {
    Eigen::Vector3d p(m.positions[3 * v], m.positions[3 * v + 1], m.positions[3 * v + 2]);
    p = linear * p + t;
    for (int k = 0; k < 3; ++k) m.positions[3 * v + k] = static_cast<float>(p[k]);
  }
  return m;
}

}  // namespace ssm::test
