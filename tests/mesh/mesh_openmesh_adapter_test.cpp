// TriangleMesh <-> OpenMesh through the opaque adapter (no OpenMesh type in this test).
#include <gtest/gtest.h>

#include "mesh/mesh_test_support.h"
#include "mesh/openmesh_adapter.h"

namespace ssm {
namespace {

TEST(MeshOpenMeshAdapter, RoundTripKeepsCountsAndArrays) {
  TriangleMesh torus = test::make_torus(10, 6);
  torus.color_channels = 3;
  for (size_t v = 0; v < torus.vertex_count(); ++v) {
    torus.colors.insert(torus.colors.end(), {static_cast<uint8_t>(v), 7, 200});
  }
  VertexScalarProperty& distance = torus.scalar("distance");
  for (size_t v = 0; v < torus.vertex_count(); ++v) {
    distance.values[v] = 0.25f * static_cast<float>(v);
  }

  Diagnostics diag;
  OpenMeshMesh om;
  EXPECT_TRUE(om.empty());
  ASSERT_EQ(to_openmesh(torus, &om, diag), Status::kOk) << diag.message();
  EXPECT_EQ(om.vertex_count(), 60u);
  EXPECT_EQ(om.face_count(), 120u);
  EXPECT_EQ(om.edge_count(), 180u);  // 3 u v, counted by OpenMesh's halfedge structure

  TriangleMesh back;
  ASSERT_EQ(from_openmesh(om, &back, diag), Status::kOk) << diag.message();
  EXPECT_EQ(back.positions, torus.positions);
  EXPECT_EQ(back.triangles, torus.triangles);
  EXPECT_EQ(back.colors, torus.colors);
  ASSERT_NE(back.find_scalar("distance"), nullptr);
  EXPECT_EQ(back.find_scalar("distance")->values, distance.values);

  OpenMeshMesh moved = std::move(om);
  EXPECT_TRUE(om.empty());  // NOLINT(bugprone-use-after-move): moved-from state is documented
  EXPECT_EQ(moved.face_count(), 120u);
}

TEST(MeshOpenMeshAdapter, NonManifoldFaceIsReportedNotDropped) {
  const TriangleMesh fin =
      test::make_mesh({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1}, {0, 1, 2, 1, 0, 3, 0, 1, 4});
  Diagnostics diag;
  OpenMeshMesh om;
  EXPECT_EQ(to_openmesh(fin, &om, diag), Status::kMalformed);
  EXPECT_NE(std::string(diag.message()).find("face 2"), std::string::npos) << diag.message();
  EXPECT_TRUE(om.empty());
}

}  // namespace
}  // namespace ssm
