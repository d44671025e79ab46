// TriangleMesh basics (bounding box, area, properties) and validate_mesh's findings.
#include "mesh/mesh_validate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "mesh/mesh_test_support.h"
#include "mesh/triangle_mesh.h"

namespace ssm {
namespace {

using test::make_cube;
using test::make_grid;
using test::make_mesh;
using test::make_tetrahedron;

TEST(MeshTriangleMesh, CubeBoundingBoxAndArea) {
  TriangleMesh cube = make_cube();
  for (float& x : cube.positions) {
    x = 2.0f * x - 0.5f;  // [-0.5, 1.5]^3, side 2
  }
  EXPECT_EQ(cube.vertex_count(), 8u);
  EXPECT_EQ(cube.face_count(), 12u);
  const BoundingBox box = bounding_box(cube.view());
  ASSERT_FALSE(box.empty);
  for (int axis = 0; axis < 3; ++axis) {
    EXPECT_EQ(box.min[axis], -0.5);
    EXPECT_EQ(box.max[axis], 1.5);
    EXPECT_EQ(box.size(axis), 2.0);
  }
  EXPECT_DOUBLE_EQ(surface_area(cube.view()), 24.0);
  EXPECT_TRUE(bounding_box(MeshView{}).empty);
}

TEST(MeshTriangleMesh, AreaAccumulatesInDouble) {
  // 2 x 600^2 = 720000 triangles of area 1/720000 each: a float sum drifts by ~1e-3 here.
  const TriangleMesh grid = make_grid(600);
  EXPECT_NEAR(surface_area(grid.view()), 1.0, 1e-9);
}

TEST(MeshTriangleMesh, ScalarPropertiesByName) {
  TriangleMesh mesh = make_tetrahedron();
  EXPECT_EQ(mesh.find_scalar("distance"), nullptr);
  VertexScalarProperty& distance = mesh.scalar("distance");
  ASSERT_EQ(distance.values.size(), 4u);
  EXPECT_EQ(distance.values[3], 0.0f);
  distance.values[3] = 7.5f;
  ASSERT_NE(mesh.find_scalar("distance"), nullptr);
  EXPECT_EQ(mesh.find_scalar("distance")->values[3], 7.5f);
  EXPECT_EQ(&mesh.scalar("distance"), &distance);  // no second property of the same name
  EXPECT_EQ(mesh.scalars.size(), 1u);

  const MeshView view = mesh.view();
  EXPECT_EQ(view.vertex_count(), 4u);
  EXPECT_EQ(view.face_count(), 4u);
  EXPECT_EQ(view.positions.data(), mesh.positions.data());  // a view, not a copy
}

Status validate(const TriangleMesh& mesh, Diagnostics& diag, ValidationReport* report = nullptr,
                const ValidationOptions& options = {}) {
  return validate_mesh(mesh, options, report, diag);
}

TEST(MeshValidate, CleanMeshHasNoWarnings) {
  Diagnostics diag;
  ValidationReport report;
  ASSERT_EQ(validate(make_cube(), diag, &report), Status::kOk) << diag.message();
  EXPECT_FALSE(report.has_warnings());
}

TEST(MeshValidate, NonFiniteCoordinateNamesTheVertex) {
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    TriangleMesh mesh = make_tetrahedron();
    mesh.positions[3 * 2 + 1] = bad;
    Diagnostics diag;
    EXPECT_EQ(validate(mesh, diag), Status::kNonFinite);
    EXPECT_NE(std::string(diag.message()).find("vertex 2"), std::string::npos) << diag.message();
    EXPECT_NE(std::string(diag.message()).find("y = "), std::string::npos) << diag.message();
  }
}

TEST(MeshValidate, OutOfRangeIndexNamesFaceAndIndex) {
  TriangleMesh mesh = make_tetrahedron();
  mesh.triangles[3 * 3 + 2] = 9;
  Diagnostics diag;
  EXPECT_EQ(validate(mesh, diag), Status::kMalformed);
  EXPECT_NE(std::string(diag.message()).find("face 3 refers to vertex 9"), std::string::npos)
      << diag.message();
}

TEST(MeshValidate, EmptyMeshIsAnError) {
  Diagnostics diag;
  EXPECT_EQ(validate(TriangleMesh{}, diag), Status::kMalformed);
  EXPECT_NE(std::string(diag.message()).find("empty"), std::string::npos);
  TriangleMesh points = make_tetrahedron();
  points.triangles.clear();
  EXPECT_EQ(validate(points, diag), Status::kMalformed);
}

TEST(MeshValidate, InconsistentSizesAreInvalidArguments) {
  Diagnostics diag;
  TriangleMesh mesh = make_tetrahedron();
  mesh.positions.push_back(1.0f);
  EXPECT_EQ(validate(mesh, diag), Status::kInvalidArgument);
  mesh = make_tetrahedron();
  mesh.color_channels = 3;
  mesh.colors.assign(3 * 3, 0);  // one vertex short
  EXPECT_EQ(validate(mesh, diag), Status::kInvalidArgument);
  mesh = make_tetrahedron();
  mesh.scalars.push_back(VertexScalarProperty{"distance", {1.0f}});
  EXPECT_EQ(validate(mesh, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("distance"), std::string::npos);
}

TEST(MeshValidate, DuplicateFacesInAnyOrderAreErrorsUnlessAllowed) {
  TriangleMesh mesh = make_tetrahedron();
  mesh.triangles.insert(mesh.triangles.end(), {3, 2, 1});  // face 3 reversed
  Diagnostics diag;
  EXPECT_EQ(validate(mesh, diag), Status::kMalformed);
  EXPECT_NE(std::string(diag.message()).find("face 3 and face 4"), std::string::npos)
      << diag.message();

  ValidationOptions allow;
  allow.allow_duplicate_faces = true;
  allow.allow_non_manifold_edges = true;  // the duplicate also triples three edges
  ValidationReport report;
  EXPECT_EQ(validate(mesh, diag, &report, allow), Status::kOk) << diag.message();
  EXPECT_EQ(report.duplicate_faces, 1u);
  EXPECT_EQ(report.non_manifold_edges, 3u);
}

TEST(MeshValidate, NonManifoldEdgeIsAnErrorUnlessAllowed) {
  // Three triangles on edge (0, 1).
  const TriangleMesh fin =
      make_mesh({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1}, {0, 1, 2, 1, 0, 3, 0, 1, 4});
  Diagnostics diag;
  EXPECT_EQ(validate(fin, diag), Status::kMalformed);
  EXPECT_NE(std::string(diag.message()).find("edge (0, 1) is shared by 3 faces"), std::string::npos)
      << diag.message();
  ValidationOptions allow;
  allow.allow_non_manifold_edges = true;
  ValidationReport report;
  EXPECT_EQ(validate(fin, diag, &report, allow), Status::kOk);
  EXPECT_EQ(report.non_manifold_edges, 1u);
}

TEST(MeshValidate, ZeroAreaFacesAreCountedWarnings) {
  // Tetrahedron plus a collinear sliver and a face with a repeated vertex, apart from it.
  TriangleMesh mesh = make_tetrahedron();
  mesh.positions.insert(mesh.positions.end(), {3, 0, 0, 4, 0, 0, 5, 0, 0, 3, 1, 0});
  mesh.triangles.insert(mesh.triangles.end(), {4, 5, 6, 4, 7, 7});
  Diagnostics diag;
  ValidationReport report;
  ASSERT_EQ(validate(mesh, diag, &report), Status::kOk) << diag.message();
  EXPECT_EQ(report.degenerate_faces, 2u);
  EXPECT_EQ(report.first_degenerate_face, 4u);
  EXPECT_TRUE(report.has_warnings());
  EXPECT_TRUE(is_degenerate_face(mesh.view(), 5));
  EXPECT_FALSE(is_degenerate_face(mesh.view(), 0));

  ValidationOptions strict;
  strict.degenerate_faces_are_errors = true;
  EXPECT_EQ(validate(mesh, diag, nullptr, strict), Status::kMalformed);
  EXPECT_NE(std::string(diag.message()).find("face 4 has zero area"), std::string::npos);
}

TEST(MeshValidate, ThinButNonZeroTriangleIsNotDegenerate) {
  // Height 1e-3 of base 1: far above the 1e-12 relative tolerance.
  const TriangleMesh thin = make_mesh({0, 0, 0, 1, 0, 0, 0.5f, 1e-3f, 0}, {0, 1, 2});
  EXPECT_FALSE(is_degenerate_face(thin.view(), 0));
}

TEST(MeshValidate, UnreferencedVerticesAreCountedWarnings) {
  TriangleMesh mesh = make_tetrahedron();
  mesh.positions.insert(mesh.positions.end(), {9, 9, 9});
  Diagnostics diag;
  ValidationReport report;
  ASSERT_EQ(validate(mesh, diag, &report), Status::kOk);
  EXPECT_EQ(report.unreferenced_vertices, 1u);
  EXPECT_EQ(report.first_unreferenced_vertex, 4u);
  ValidationOptions strict;
  strict.unreferenced_vertices_are_errors = true;
  EXPECT_EQ(validate(mesh, diag, nullptr, strict), Status::kMalformed);
  EXPECT_NE(std::string(diag.message()).find("vertex 4"), std::string::npos);
}

}  // namespace
}  // namespace ssm
