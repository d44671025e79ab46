// Real anatomy meshes from Debian's libcgal-demo (data/meshes/femur.off, bones.off, head.off).
// The expected numbers were taken from the files' headers and counted independently of this
// code (a separate script over the raw OFF data: unique undirected edges, edges with one face,
// union-find over face vertices).
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "mesh/mesh_io.h"
#include "mesh/mesh_test_support.h"
#include "mesh/topology.h"

namespace ssm {
namespace {

struct RealMesh {
  const char* name;
  size_t vertices;
  size_t faces;
  size_t edges;
  std::vector<size_t> loop_lengths;  // sorted
  size_t components;
  int64_t euler;
  int64_t genus;
  double bbox_min[3];
  double bbox_max[3];
};

const RealMesh kRealMeshes[] = {
    {"femur.off",
     3897,
     7798,
     11697,
     {},
     1,
     -2,
     2,
     {-0.199344, -0.168866, -0.5},
     {0.199344, 0.168866, 0.5}},
    {"bones.off",
     2154,
     4204,
     6306,
     {},
     26,
     52,
     0,
     {-5.63324, -1.86044, -2.12503},
     {5.63321, 1.86044, 2.12566}},
    {"head.off",
     1487,
     2918,
     4406,
     {10, 10, 38},
     1,
     -1,
     0,
     {-7.2868, -0.054, -4.558721},
     {6.70848, 17.360001, 4.570251}},
};

TEST(MeshRealData, CgalDemoMeshesHaveTheirCountsAndTopology) {
  for (const RealMesh& expected : kRealMeshes) {
    SCOPED_TRACE(expected.name);
    const std::string path = test::cgal_mesh(expected.name);
    Diagnostics diag;
    TriangleMesh mesh;
    ReadReport report;
    ASSERT_EQ(read_mesh(path.c_str(), &mesh, diag, {}, &report), Status::kOk) << diag.message();
    EXPECT_EQ(mesh.vertex_count(), expected.vertices);
    EXPECT_EQ(mesh.face_count(), expected.faces);
    EXPECT_EQ(report.triangulated_polygons, 0u);
    EXPECT_FALSE(report.validation.has_warnings());

    TopologyReport topo;
    ASSERT_EQ(compute_topology(mesh.view(), &topo, diag), Status::kOk) << diag.message();
    EXPECT_EQ(topo.edges, expected.edges);
    std::vector<size_t> lengths;
    for (const auto& loop : topo.boundary_loops) {
      lengths.push_back(loop.size());
    }
    std::sort(lengths.begin(), lengths.end());
    EXPECT_EQ(lengths, expected.loop_lengths);
    EXPECT_EQ(topo.components.size(), expected.components);
    EXPECT_EQ(topo.euler_characteristic, expected.euler);
    EXPECT_TRUE(topo.genus_defined);
    EXPECT_EQ(topo.genus, expected.genus);

    const BoundingBox box = bounding_box(mesh.view());
    for (int axis = 0; axis < 3; ++axis) {
      EXPECT_NEAR(box.min[axis], expected.bbox_min[axis], 1e-6);
      EXPECT_NEAR(box.max[axis], expected.bbox_max[axis], 1e-6);
    }
  }
}

TEST(MeshRealData, FemurSurvivesEveryWriter) {
  const std::string path = test::cgal_mesh("femur.off");
  Diagnostics diag;
  TriangleMesh femur;
  ASSERT_EQ(read_mesh(path.c_str(), &femur, diag), Status::kOk) << diag.message();
  const std::string dir = test::scratch_dir("MeshRealData.Femur");
  for (const char* name : {"femur.ply", "femur.obj", "femur.stl", "femur.off"}) {
    SCOPED_TRACE(name);
    const std::string out = dir + "/" + name;
    ASSERT_EQ(write_mesh(out.c_str(), femur, diag), Status::kOk) << diag.message();
    TriangleMesh back;
    ASSERT_EQ(read_mesh(out.c_str(), &back, diag), Status::kOk) << diag.message();
    EXPECT_EQ(back.vertex_count(), femur.vertex_count());
    EXPECT_EQ(back.face_count(), femur.face_count());
    EXPECT_DOUBLE_EQ(surface_area(back.view()), surface_area(femur.view()));
  }
}

}  // namespace
}  // namespace ssm
