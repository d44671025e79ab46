// The common cell complex embedded in a surface (Def. 3.1) and the geodesic cell areas by
// virtual cuts (Sec. 3.7.3): analytic areas in the plane, cell areas summing to the mesh area,
// and the validity checks (crossing curves, wrong orientation).
#include <array>
#include <cmath>
#include <cstring>
#include <vector>

#include <gtest/gtest.h>

#include "geodesic/geodesic_mesh.h"
#include "geodesic/shortest_path.h"
#include "match/cell_areas.h"
#include "match/embedded_complex.h"
#include "correspond/correspond_test_support.h"
#include "match/match_test_support.h"
#include "support/analytic_meshes.h"

namespace ssm::match {
namespace {

using geodesic::SurfacePoint;

struct Surface {
  TriangleMesh mesh;
  geodesic::GeodesicMesh geo;
  geodesic::ShortestPath paths;
  explicit Surface(TriangleMesh m) : mesh(std::move(m)) {
    Diagnostics diag;
    EXPECT_EQ(geo.build(mesh.view(), diag), Status::kOk) << diag.message();
    EXPECT_EQ(paths.create(geo, diag), Status::kOk) << diag.message();
  }
};

// Corner vertex ids of a plane_grid.
std::vector<SurfacePoint> rectangle_corners(uint32_t nx, uint32_t ny) {
  return {SurfacePoint::vertex(0), SurfacePoint::vertex(nx),
          SurfacePoint::vertex(ny * (nx + 1) + nx), SurfacePoint::vertex(ny * (nx + 1))};
}

TEST(MatchEmbedding, PlaneFanCellsHaveTheTriangleAreas) {
  for (bool rim_boundary : {true, false}) {
    Surface s(test::plane_grid(1.0, 1.0, 9, 9));
    const correspond::CellComplex k = test::fan_complex(rim_boundary);
    const double px = 0.3141, py = 0.5772;
    std::vector<SurfacePoint> pts = rectangle_corners(9, 9);
    pts.push_back(test::plane_point(s.mesh, px, py));
    EmbeddedComplex emb;
    Diagnostics diag;
    ASSERT_EQ(embed_complex(s.geo, k, pts, s.paths, &emb, diag), Status::kOk) << diag.message();
    // Straight lines: the lengths are the Euclidean distances.
    EXPECT_NEAR(emb.edges[4].length, std::hypot(px, py), 1e-6);
    EXPECT_NEAR(emb.edges[6].length, std::hypot(1 - px, 1 - py), 1e-6);
    EXPECT_NEAR(emb.edges[0].length, 1.0, 1e-6);
    CellAreas areas;
    ASSERT_EQ(compute_cell_areas(emb, &areas, diag), Status::kOk) << diag.message();
    // Exact cell areas up to the float positions of the grid (~1e-7).
    EXPECT_NEAR(areas.cell_area[0], py / 2, 1e-6);
    EXPECT_NEAR(areas.cell_area[1], (1 - px) / 2, 1e-6);
    EXPECT_NEAR(areas.cell_area[2], (1 - py) / 2, 1e-6);
    EXPECT_NEAR(areas.cell_area[3], px / 2, 1e-6);
    double sum = 0.0;
    for (double a : areas.cell_area) sum += a;
    EXPECT_NEAR(sum, areas.mesh_area, 1e-14 * areas.mesh_area);
    EXPECT_GT(areas.split_faces, 20u);
    for (int32_t chi : areas.euler) EXPECT_EQ(chi, 1);
  }
}

TEST(MatchEmbedding, ALandmarkOnAMeshVertexAndOnAnEdgeGiveTheSameAreas) {
  Surface s(test::plane_grid(1.0, 1.0, 8, 8));
  const correspond::CellComplex k = test::fan_complex(true);
  for (int where = 0; where < 2; ++where) {
    std::vector<SurfacePoint> pts = rectangle_corners(8, 8);
    double px, py;
    if (where == 0) {  // grid vertex (3, 5)
      pts.push_back(SurfacePoint::vertex(5 * 9 + 3));
      px = 3.0 / 8;
      py = 5.0 / 8;
    } else {  // on the horizontal mesh edge from (2, 4) to (3, 4), a quarter along
      const uint32_t a = 4 * 9 + 2, b = a + 1;
      uint32_t h = geodesic::kNone;
      for (uint32_t g = 0; g < s.geo.halfedge_count(); ++g) {
        if (s.geo.origin(g) == a && s.geo.target(g) == b) h = g;
      }
      ASSERT_NE(h, geodesic::kNone);
      pts.push_back(SurfacePoint::on_edge(h, 0.25));
      px = 2.25 / 8;
      py = 4.0 / 8;
    }
    EmbeddedComplex emb;
    Diagnostics diag;
    ASSERT_EQ(embed_complex(s.geo, k, pts, s.paths, &emb, diag), Status::kOk) << diag.message();
    CellAreas areas;
    ASSERT_EQ(compute_cell_areas(emb, &areas, diag), Status::kOk) << diag.message();
    EXPECT_NEAR(areas.cell_area[0], py / 2, 1e-6) << where;
    EXPECT_NEAR(areas.cell_area[1], (1 - px) / 2, 1e-6) << where;
    EXPECT_NEAR(areas.cell_area[2], (1 - py) / 2, 1e-6) << where;
    EXPECT_NEAR(areas.cell_area[3], px / 2, 1e-6) << where;
  }
}

TEST(MatchEmbedding, LadderCellsHaveTheirPolygonAreas) {
  Surface s(test::plane_grid(2.0, 1.0, 14, 7));
  const correspond::CellComplex k = test::ladder_complex();
  std::vector<SurfacePoint> pts = rectangle_corners(14, 7);
  const double p[2] = {0.61, 0.43}, q[2] = {1.37, 0.58};
  pts.push_back(test::plane_point(s.mesh, p[0], p[1]));
  pts.push_back(test::plane_point(s.mesh, q[0], q[1]));
  EmbeddedComplex emb;
  Diagnostics diag;
  ASSERT_EQ(embed_complex(s.geo, k, pts, s.paths, &emb, diag), Status::kOk) << diag.message();
  CellAreas areas;
  ASSERT_EQ(compute_cell_areas(emb, &areas, diag), Status::kOk) << diag.message();
  // Shoelace areas of the cells' corner polygons.
  auto shoelace = [](std::vector<std::array<double, 2>> v) {
    double a = 0.0;
    for (size_t i = 0; i < v.size(); ++i) {
      const auto& u = v[i];
      const auto& w = v[(i + 1) % v.size()];
      a += u[0] * w[1] - u[1] * w[0];
    }
    return a / 2;
  };
  const std::array<double, 2> A{0, 0}, B{2, 0}, C{2, 1}, D{0, 1}, P{p[0], p[1]}, Q{q[0], q[1]};
  EXPECT_NEAR(areas.cell_area[0], shoelace({A, P, D}), 1e-6);
  EXPECT_NEAR(areas.cell_area[1], shoelace({A, B, Q, P}), 1e-6);
  EXPECT_NEAR(areas.cell_area[2], shoelace({B, C, Q}), 1e-6);
  EXPECT_NEAR(areas.cell_area[3], shoelace({D, P, Q, C}), 1e-6);
  EXPECT_NEAR(areas.cell_area[0] + areas.cell_area[1] + areas.cell_area[2] + areas.cell_area[3],
              areas.mesh_area, 1e-14 * areas.mesh_area);
}

TEST(MatchEmbedding, CrossingCurvesAreRejectedNamingThem) {
  Surface s(test::plane_grid(2.0, 1.0, 14, 7));
  const correspond::CellComplex k = test::ladder_complex();
  std::vector<SurfacePoint> pts = rectangle_corners(14, 7);
  // P and Q swapped: A -> P and B -> Q cross.
  pts.push_back(test::plane_point(s.mesh, 1.37, 0.43));
  pts.push_back(test::plane_point(s.mesh, 0.61, 0.58));
  EmbeddedComplex emb;
  Diagnostics diag;
  ASSERT_EQ(embed_complex(s.geo, k, pts, s.paths, &emb, diag), Status::kOk) << diag.message();
  CellAreas areas;
  EXPECT_EQ(compute_cell_areas(emb, &areas, diag), Status::kInvalidArgument);
  EXPECT_NE(std::strstr(diag.message(), "cross"), nullptr) << diag.message();
}

TEST(MatchEmbedding, ClockwiseCellsAreRejected) {
  Surface s(test::plane_grid(1.0, 1.0, 6, 6));
  correspond::CellComplex k = test::fan_complex(false);
  // Every cell listed the other way round: the cells lie on the right of their edges.
  for (auto& cell : k.cells) {
    std::vector<int32_t> reversed;
    for (auto it = cell.edges.rbegin(); it != cell.edges.rend(); ++it) reversed.push_back(-*it);
    cell.edges = reversed;
  }
  std::vector<SurfacePoint> pts = rectangle_corners(6, 6);
  pts.push_back(test::plane_point(s.mesh, 0.4, 0.55));
  EmbeddedComplex emb;
  Diagnostics diag;
  ASSERT_EQ(embed_complex(s.geo, k, pts, s.paths, &emb, diag), Status::kOk) << diag.message();
  CellAreas areas;
  EXPECT_EQ(compute_cell_areas(emb, &areas, diag), Status::kInvalidArgument);
  EXPECT_NE(std::strstr(diag.message(), "embedding:"), nullptr) << diag.message();
}

// P on the bottom rim: the geodesics A -> B, P -> A and P -> B all run along it and touch.
TEST(MatchEmbedding, ACurveThroughAnotherComplexVertexIsRejected) {
  Surface s(test::plane_grid(1.0, 1.0, 8, 8));
  const correspond::CellComplex k = test::fan_complex(false);
  std::vector<SurfacePoint> pts = rectangle_corners(8, 8);
  pts.push_back(SurfacePoint::vertex(4));  // (0.5, 0)
  EmbeddedComplex emb;
  Diagnostics diag;
  ASSERT_EQ(embed_complex(s.geo, k, pts, s.paths, &emb, diag), Status::kOk) << diag.message();
  CellAreas areas;
  EXPECT_EQ(compute_cell_areas(emb, &areas, diag), Status::kInvalidArgument);
  EXPECT_NE(std::strstr(diag.message(), "touch at mesh vertex"), nullptr) << diag.message();
  EXPECT_NE(std::strstr(diag.message(), "'AB'"), nullptr) << diag.message();
}

// A torus cut along one meridian loop is an annulus, not a disc: one cell bordered on both sides
// by the same loop is rejected by its Euler characteristic (0).
TEST(MatchEmbedding, ACellThatIsNoDiscIsRejected) {
  const uint32_t nu = 24, nv = 12;
  Surface s(test::to_mesh(test::torus(3.0, 1.0, nu, nv)));
  correspond::CellComplex k;
  k.vertices = {"a", "b", "c"};
  // The meridian u = 0 (vertices 0 .. nv - 1) through a, b, c a third of the tube apart.
  correspond::ComplexEdge loop;
  loop.a = 0;
  loop.b = 0;
  loop.via = {1, 2};
  loop.name = "meridian";
  k.edges.push_back(loop);
  k.cells = {{"annulus", {1, -1}}};
  const std::vector<SurfacePoint> pts = {SurfacePoint::vertex(0), SurfacePoint::vertex(nv / 3),
                                         SurfacePoint::vertex(2 * nv / 3)};
  EmbeddedComplex emb;
  Diagnostics diag;
  ASSERT_EQ(embed_complex(s.geo, k, pts, s.paths, &emb, diag), Status::kOk) << diag.message();
  CellAreas areas;
  EXPECT_EQ(compute_cell_areas(emb, &areas, diag), Status::kInvalidArgument);
  EXPECT_NE(std::strstr(diag.message(), "not a topological disc (Euler characteristic 0"), nullptr)
      << diag.message();
  // Positive control: cut along a meridian and a longitude loop through a, the torus is one disc
  // (the fundamental square m l m^-1 l^-1).
  k.vertices = {"a", "b", "c", "d", "e"};
  correspond::ComplexEdge around = loop;
  around.via = {3, 4};
  around.name = "longitude";
  k.edges.push_back(around);
  k.cells = {{"square", {1, 2, -1, -2}}};
  std::vector<SurfacePoint> both = pts;
  both.push_back(SurfacePoint::vertex(nu / 3 * nv));
  both.push_back(SurfacePoint::vertex(2 * nu / 3 * nv));
  ASSERT_EQ(embed_complex(s.geo, k, both, s.paths, &emb, diag), Status::kOk) << diag.message();
  ASSERT_EQ(compute_cell_areas(emb, &areas, diag), Status::kOk) << diag.message();
  EXPECT_EQ(areas.euler[0], 1);
  EXPECT_NEAR(areas.cell_area[0], areas.mesh_area, 1e-13 * areas.mesh_area);
}

// An octahedral complex on a sphere: 6 points, 12 geodesics, 8 triangles.
correspond::CellComplex octahedron_complex() {
  correspond::CellComplex k;
  k.vertices = {"+x", "-x", "+y", "-y", "+z", "-z"};
  // Edges: equator ring +x +y -x -y, then +z and -z to each ring point.
  const uint32_t ring[4] = {0, 2, 1, 3};
  for (int i = 0; i < 4; ++i)
    test::add_edge(&k, "ring" + std::to_string(i), ring[i], ring[(i + 1) % 4]);
  for (int i = 0; i < 4; ++i) test::add_edge(&k, "up" + std::to_string(i), ring[i], 4);
  for (int i = 0; i < 4; ++i) test::add_edge(&k, "down" + std::to_string(i), ring[i], 5);
  for (int i = 0; i < 4; ++i) {
    const int32_t r = i + 1, u0 = 5 + i, u1 = 5 + (i + 1) % 4, d0 = 9 + i, d1 = 9 + (i + 1) % 4;
    // Seen from outside, ring i -> ring i+1 runs counter-clockwise round +z.
    k.cells.push_back({"top" + std::to_string(i), {r, u1, -u0}});
    k.cells.push_back({"bottom" + std::to_string(i), {-r, d0, -d1}});
  }
  return k;
}

TEST(MatchEmbedding, SphereCellAreasSumToTheMeshArea) {
  Surface s(test::to_mesh(test::icosphere(4)));
  const correspond::CellComplex k = octahedron_complex();
  std::vector<SurfacePoint> pts;
  const double dirs[6][3] = {{1, 0.02, 0.03},   {-1, 0.01, -0.02}, {0.03, 1, 0.01},
                             {-0.02, -1, 0.02}, {0.01, 0.02, 1},   {0.02, -0.03, -1}};
  for (const auto& d : dirs)
    pts.push_back(test::radial_point(s.mesh, Eigen::Vector3d(d[0], d[1], d[2])));
  EmbeddedComplex emb;
  Diagnostics diag;
  ASSERT_EQ(embed_complex(s.geo, k, pts, s.paths, &emb, diag), Status::kOk) << diag.message();
  CellAreas areas;
  ASSERT_EQ(compute_cell_areas(emb, &areas, diag), Status::kOk) << diag.message();
  double sum = 0.0;
  for (double a : areas.cell_area) {
    sum += a;
    // Close to an eighth of the sphere (the points are slightly off the axes).
    EXPECT_NEAR(a, areas.mesh_area / 8, 0.08 * areas.mesh_area / 8);
  }
  EXPECT_NEAR(sum, areas.mesh_area, 1e-13 * areas.mesh_area);
  EXPECT_NEAR(areas.mesh_area, 4 * M_PI, 0.02 * 4 * M_PI);
}

}  // namespace
}  // namespace ssm::match
