// ssmkit geodesic, run as a user would: a flat grid (straight-line answer), the polyline outputs,
// and errors that name the problem.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <string>

#include "mesh/mesh_io.h"
#include "cli_test_support.h"
#include "mesh/mesh_test_support.h"

namespace ssm {
namespace {

using test::CliResult;
using test::exists;
using test::json_value;
using test::ssmkit;

TEST(CliGeodesic, FlatGridJsonAndPolylines) {
  const std::string dir = test::scratch_dir("CliGeodesic.FlatGridJsonAndPolylines");
  const std::string mesh_path = dir + "/grid.ply";
  Diagnostics diag;
  ASSERT_EQ(write_mesh(mesh_path.c_str(), test::make_grid(10), diag), Status::kOk)
      << diag.message();
  // Vertex 0 is (0,0); vertex 10 * 11 + 7 is (0.7, 1.0).
  CliResult run = ssmkit(
      dir, "geodesic " + mesh_path + " --from v:0 --to v:117 --json --out " + dir + "/path.obj");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NEAR(json_value(run.out, "length"), std::sqrt(0.49 + 1.0), 1e-6);
  EXPECT_NE(run.out.find("\"version\": "), std::string::npos);
  const std::string obj = test::read_bytes(dir + "/path.obj");
  EXPECT_EQ(obj.find("v 0 0 0\n"), obj.find("v "));
  EXPECT_NE(obj.find("\nl 1 2"), std::string::npos);
  run = ssmkit(dir, "geodesic " + mesh_path + " --from f:0:0.2,0.3,0.5 --to p:1,1,0 --out " + dir +
                        "/path.ply");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("length"), std::string::npos);
  EXPECT_NE(test::read_bytes(dir + "/path.ply").find("element edge"), std::string::npos);
}

TEST(CliGeodesic, ErrorsNameTheProblem) {
  const std::string dir = test::scratch_dir("CliGeodesic.ErrorsNameTheProblem");
  const std::string mesh_path = dir + "/grid.ply";
  Diagnostics diag;
  ASSERT_EQ(write_mesh(mesh_path.c_str(), test::make_grid(3), diag), Status::kOk);
  CliResult run = ssmkit(dir, "geodesic " + mesh_path + " --from v:0 --to q:1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("'q:1' is not a point"), std::string::npos) << run.err;
  run = ssmkit(dir, "geodesic " + mesh_path + " --from v:0 --to v:500");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("vertex 500 is out of range"), std::string::npos) << run.err;
  run = ssmkit(dir, "geodesic " + mesh_path + " --from v:0 --to v:5 --out x.stl");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find(".ply or .obj"), std::string::npos) << run.err;
  run = ssmkit(dir, "geodesic " + dir + "/missing.ply --from v:0 --to v:1");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("missing.ply"), std::string::npos) << run.err;
}

}  // namespace
}  // namespace ssm
