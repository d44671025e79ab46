// ssmkit distance, run as a user would: concentric spheres (known distances), a real mesh
// against itself, ROI files, the colour output, and errors that name the problem.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "mesh/mesh_io.h"
#include "cli_test_support.h"
#include "mesh/mesh_test_support.h"
#include "support/analytic_meshes.h"

namespace ssm {
namespace {

using test::CliResult;
using test::exists;
using test::json_value;
using test::ssmkit;

std::string scratch() { return test::cli_scratch("CliDistance"); }

std::string write_sphere(const std::string& dir, const std::string& name, int level,
                         double radius) {
  const test::SimpleMesh sphere = test::icosphere(level, radius);
  TriangleMesh mesh;
  mesh.positions = sphere.positions;
  mesh.triangles = sphere.triangles;
  const std::string path = dir + "/" + name;
  Diagnostics diag;
  EXPECT_EQ(write_mesh(path.c_str(), mesh, diag), Status::kOk) << diag.message();
  return path;
}

TEST(CliDistance, ConcentricSpheresJsonAndColour) {
  const std::string dir = scratch();                          // created empty once per test
  const std::string a = write_sphere(dir, "a.ply", 4, 50.0);  // synthetic: radius 50 and 53 mm
  const std::string b = write_sphere(dir, "b.ply", 4, 53.0);
  const std::string coloured = dir + "/coloured.ply";
  const CliResult run =
      ssmkit(dir, "distance --json '" + a + "' '" + b + "' --colour '" + coloured + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("\"version\": \"0.1.0\""), std::string::npos) << run.out;
  // B's vertices are 3 mm out; A's vertices are 3 mm minus B's tessellation sag from B.
  EXPECT_NEAR(json_value(run.out, "average_symmetric"), 3.0, 0.05);
  EXPECT_NEAR(json_value(run.out, "max_symmetric"), 3.0, 0.05);
  EXPECT_NEAR(json_value(run.out, "fraction_above_2mm"), 1.0, 1e-9);
  EXPECT_NEAR(json_value(run.out, "fraction_above_4mm"), 0.0, 1e-9);
  TriangleMesh out;
  Diagnostics diag;
  ASSERT_EQ(read_mesh(coloured.c_str(), &out, diag), Status::kOk) << diag.message();
  const VertexScalarProperty* distance = out.find_scalar("distance");
  ASSERT_NE(distance, nullptr);
  ASSERT_EQ(distance->values.size(), out.vertex_count());
  for (float d : distance->values) ASSERT_NEAR(d, 3.0f, 0.05f);
  EXPECT_EQ(out.color_channels, 3);
}

TEST(CliDistance, RealMeshAgainstItselfIsZeroAndRoiFilesAreChecked) {
  const std::string dir = scratch();
  const std::string femur = "'" + test::cgal_mesh("femur.off") + "'";
  CliResult run = ssmkit(dir, "distance " + femur + " " + femur);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("MSD (Hausdorff) 0.0000 mm"), std::string::npos) << run.out;

  const std::string roi = dir + "/roi.txt";
  std::ofstream(roi) << "# first vertices\n0 1 2\n3,4\n";
  run = ssmkit(dir, "distance --json --roi-a '" + roi + "' " + femur + " " + femur);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("\"vertex_count\": 5}"), std::string::npos) << run.out;

  std::ofstream(roi) << "0 1\n99999\n";
  run = ssmkit(dir, "distance --roi-a '" + roi + "' " + femur + " " + femur);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("roi.txt:2: vertex id 99999 is out of range"), std::string::npos)
      << run.err;
  std::ofstream(roi) << "0 x1\n";
  run = ssmkit(dir, "distance --roi-a '" + roi + "' " + femur + " " + femur);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("'x1' is not a vertex id"), std::string::npos) << run.err;
}

TEST(CliDistance, BadMeshNamesTheFile) {
  const std::string nan_mesh = "'" + test::source_path("tests/data/malformed/nan_ascii.off") + "'";
  const CliResult run = ssmkit(scratch(), "distance " + nan_mesh + " " + nan_mesh);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("nan_ascii.off"), std::string::npos) << run.err;
  EXPECT_EQ(run.out, "");
}

}  // namespace
}  // namespace ssm
