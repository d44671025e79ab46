// compute_topology on meshes whose numbers are known in closed form.
#include <gtest/gtest.h>

#include <algorithm>

#include "mesh/mesh_test_support.h"
#include "mesh/topology.h"

namespace ssm {
namespace {

using test::make_cube;
using test::make_grid;
using test::make_mesh;
using test::make_tetrahedron;
using test::make_torus;

TopologyReport topology(const TriangleMesh& mesh) {
  Diagnostics diag;
  TopologyReport report;
  EXPECT_EQ(compute_topology(mesh.view(), &report, diag), Status::kOk) << diag.message();
  return report;
}

TriangleMesh merge(const TriangleMesh& a, const TriangleMesh& b) {
  TriangleMesh out = a;
  const uint32_t offset = static_cast<uint32_t>(a.vertex_count());
  out.positions.insert(out.positions.end(), b.positions.begin(), b.positions.end());
  for (uint32_t v : b.triangles) {
    out.triangles.push_back(v + offset);
  }
  return out;
}

TEST(MeshTopology, Tetrahedron) {
  const TopologyReport t = topology(make_tetrahedron());
  EXPECT_EQ(t.vertices, 4u);
  EXPECT_EQ(t.edges, 6u);
  EXPECT_EQ(t.faces, 4u);
  EXPECT_EQ(t.euler_characteristic, 2);
  EXPECT_TRUE(t.genus_defined);
  EXPECT_EQ(t.genus, 0);
  EXPECT_TRUE(t.closed());
  EXPECT_TRUE(t.boundary_loops.empty());
  ASSERT_EQ(t.components.size(), 1u);
  EXPECT_TRUE(t.components[0].orientable);
}

TEST(MeshTopology, Cube) {
  const TopologyReport t = topology(make_cube());
  EXPECT_EQ(t.vertices, 8u);
  EXPECT_EQ(t.edges, 18u);
  EXPECT_EQ(t.faces, 12u);
  EXPECT_EQ(t.euler_characteristic, 2);
  EXPECT_EQ(t.genus, 0);
  EXPECT_TRUE(t.closed());
  EXPECT_EQ(t.components.size(), 1u);
}

TEST(MeshTopology, TorusGridHasGenusOne) {
  const int u = 12;
  const int v = 7;
  const TopologyReport t = topology(make_torus(u, v));
  EXPECT_EQ(t.vertices, size_t(u * v));
  EXPECT_EQ(t.edges, size_t(3 * u * v));
  EXPECT_EQ(t.faces, size_t(2 * u * v));
  EXPECT_EQ(t.euler_characteristic, 0);
  EXPECT_TRUE(t.genus_defined);
  EXPECT_EQ(t.genus, 1);
  EXPECT_TRUE(t.closed());
}

TEST(MeshTopology, OpenSquareIsADiscWithOneBoundaryLoop) {
  const int n = 5;
  const TopologyReport t = topology(make_grid(n));
  EXPECT_EQ(t.euler_characteristic, 1);
  EXPECT_EQ(t.boundary_edges, size_t(4 * n));
  ASSERT_EQ(t.boundary_loops.size(), 1u);
  EXPECT_EQ(t.boundary_loops[0].size(), size_t(4 * n));
  EXPECT_EQ(t.genus, 0);
  EXPECT_FALSE(t.closed());
  // The loop is a cycle: consecutive vertices (and last -> first) are boundary edges, i.e. on
  // the border of the unit square.
  const TriangleMesh grid = make_grid(n);
  for (uint32_t vertex : t.boundary_loops[0]) {
    const float x = grid.positions[3 * vertex];
    const float y = grid.positions[3 * vertex + 1];
    EXPECT_TRUE(x == 0.0f || x == 1.0f || y == 0.0f || y == 1.0f) << vertex;
  }
}

TEST(MeshTopology, AnnulusHasTwoBoundaryLoops) {
  // A 4 x 4 grid without its 2 x 2 centre cells (cells are 2 triangles, 8 triangles removed).
  TriangleMesh grid = make_grid(4);
  std::vector<uint32_t> kept;
  for (size_t f = 0; f < grid.face_count(); ++f) {
    const size_t cell = f / 2;
    const size_t i = cell % 4;
    const size_t j = cell / 4;
    if ((i == 1 || i == 2) && (j == 1 || j == 2)) {
      continue;
    }
    kept.insert(kept.end(), &grid.triangles[3 * f], &grid.triangles[3 * f] + 3);
  }
  grid.triangles = kept;
  const TopologyReport t = topology(grid);
  ASSERT_EQ(t.boundary_loops.size(), 2u);
  std::vector<size_t> lengths = {t.boundary_loops[0].size(), t.boundary_loops[1].size()};
  std::sort(lengths.begin(), lengths.end());
  EXPECT_EQ(lengths, (std::vector<size_t>{8, 16}));
  EXPECT_EQ(t.euler_characteristic, 0);
  EXPECT_EQ(t.genus, 0);
  EXPECT_EQ(t.unreferenced_vertices, 1u);  // the centre vertex
}

TEST(MeshTopology, TwoComponentsAddUp) {
  const TopologyReport t = topology(merge(make_tetrahedron(), make_torus(8, 6)));
  ASSERT_EQ(t.components.size(), 2u);
  EXPECT_EQ(t.components[0].euler_characteristic, 2);
  EXPECT_EQ(t.components[0].genus, 0);
  EXPECT_EQ(t.components[1].euler_characteristic, 0);
  EXPECT_EQ(t.components[1].genus, 1);
  EXPECT_EQ(t.euler_characteristic, 2);
  EXPECT_EQ(t.genus, 1);
  // chi = sum over components of 2 - 2 g - b
  int64_t sum = 0;
  for (const ComponentTopology& c : t.components) {
    sum += 2 - 2 * c.genus - static_cast<int64_t>(c.boundary_loops);
  }
  EXPECT_EQ(sum, t.euler_characteristic);
}

TEST(MeshTopology, ComponentsConnectThroughASharedVertex) {
  // Two triangles touching only in vertex 0 form one component (documented rule).
  const TriangleMesh bowtie =
      make_mesh({0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0}, {0, 1, 2, 0, 3, 4});
  const TopologyReport t = topology(bowtie);
  EXPECT_EQ(t.components.size(), 1u);
  EXPECT_EQ(t.boundary_edges, 6u);
}

TEST(MeshTopology, MoebiusStripIsNotOrientable) {
  // A strip of 6 quads whose ends are glued with a half twist.
  const int n = 6;
  TriangleMesh strip;
  for (int i = 0; i < n; ++i) {
    const double a = 6.283185307179586 * i / n;
    const double h = a / 2;
    for (int side : {-1, 1}) {
      const double r = 2.0 + 0.5 * side * std::cos(h);
      strip.positions.insert(strip.positions.end(), {static_cast<float>(r * std::cos(a)),
                                                     static_cast<float>(r * std::sin(a)),
                                                     static_cast<float>(0.5 * side * std::sin(h))});
    }
  }
  for (int i = 0; i < n; ++i) {
    const uint32_t a0 = 2 * i;
    const uint32_t a1 = 2 * i + 1;
    // The last quad joins vertex pair n-1 to pair 0 swapped: the half twist.
    const uint32_t b0 = i + 1 < n ? 2 * (i + 1) : 1;
    const uint32_t b1 = i + 1 < n ? 2 * (i + 1) + 1 : 0;
    strip.triangles.insert(strip.triangles.end(), {a0, b0, b1, a0, b1, a1});
  }
  const TopologyReport t = topology(strip);
  ASSERT_EQ(t.components.size(), 1u);
  EXPECT_FALSE(t.components[0].orientable);
  EXPECT_EQ(t.boundary_loops.size(), 1u);  // a Moebius strip has one boundary circle
  EXPECT_EQ(t.euler_characteristic, 0);
  EXPECT_FALSE(t.genus_defined);
}

TEST(MeshTopology, FlippedFaceKeepsASurfaceOrientable) {
  TriangleMesh cube = make_cube();
  std::swap(cube.triangles[1], cube.triangles[2]);  // one face wound the wrong way
  const TopologyReport t = topology(cube);
  EXPECT_TRUE(t.components[0].orientable);
  EXPECT_EQ(t.genus, 0);
}

TEST(MeshTopology, NonManifoldEdgeLeavesGenusUndefined) {
  const TriangleMesh fin =
      make_mesh({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1}, {0, 1, 2, 1, 0, 3, 0, 1, 4});
  const TopologyReport t = topology(fin);
  EXPECT_EQ(t.non_manifold_edges, 1u);
  EXPECT_FALSE(t.components[0].edge_manifold);
  EXPECT_FALSE(t.genus_defined);
}

TEST(MeshTopology, RejectsOutOfRangeIndices) {
  TriangleMesh mesh = make_tetrahedron();
  mesh.triangles[5] = 4;
  Diagnostics diag;
  TopologyReport report;
  EXPECT_EQ(compute_topology(mesh.view(), &report, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("face 1"), std::string::npos);
  EXPECT_EQ(compute_topology(mesh.view(), nullptr, diag), Status::kNullArgument);
}

}  // namespace
}  // namespace ssm
