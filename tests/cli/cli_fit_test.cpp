// ssmkit fit, run as a user would, on the shipped default model: a template instance fitted
// back from its own surface and from a bare point cloud of its vertices (what scanner tools
// export), and bad targets refused with the file and the problem named.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "cli_test_support.h"
#include "mesh/mesh_io.h"
#include "mesh/mesh_test_support.h"

namespace ssm {
namespace {

using test::CliResult;
using test::exists;
using test::json_value;
using test::ssmkit;

std::string scratch() { return test::cli_scratch("CliFit"); }

// A model instance (the template for typical 6-month values) as the "scan", moved by a small
// rigid offset so the fit has to find the pose too.
TriangleMesh make_scan(const std::string& dir) {
  const CliResult run = ssmkit(dir, "template --width 96 --length 116 --height 110 --out '" + dir +
                                        "/truth.stl' --report '" + dir + "/truth.json'");
  EXPECT_EQ(run.exit_code, 0) << run.err;
  TriangleMesh mesh;
  Diagnostics diag;
  EXPECT_EQ(read_mesh((dir + "/truth.stl").c_str(), &mesh, diag), Status::kOk) << diag.message();
  const double a = 2.0 * 3.14159265358979 / 180.0;  // 2 degrees about z, then (1.5, -1, 2) mm
  for (size_t v = 0; v < mesh.vertex_count(); ++v) {
    float* p = &mesh.positions[3 * v];
    const double x = p[0], y = p[1];
    p[0] = static_cast<float>(std::cos(a) * x - std::sin(a) * y + 1.5);
    p[1] = static_cast<float>(std::sin(a) * x + std::cos(a) * y - 1.0);
    p[2] = static_cast<float>(p[2] + 2.0);
  }
  return mesh;
}

void write_cloud(const std::string& path, const TriangleMesh& mesh, bool poison) {
  std::ofstream out(path);
  out << "ply\nformat ascii 1.0\nelement vertex " << mesh.vertex_count()
      << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (size_t v = 0; v < mesh.vertex_count(); ++v) {
    const float* p = &mesh.positions[3 * v];
    if (poison && v == 7) {
      out << "nan 0 0\n";
    } else {
      char line[96];
      std::snprintf(line, sizeof line, "%.9g %.9g %.9g\n", p[0], p[1], p[2]);
      out << line;
    }
  }
}

TEST(CliFit, FitsASurfaceAndABarePointCloudBack) {
  const std::string dir = scratch();
  const TriangleMesh scan = make_scan(dir);
  Diagnostics diag;
  ASSERT_EQ(write_mesh((dir + "/scan.ply").c_str(), scan, diag), Status::kOk) << diag.message();
  write_cloud(dir + "/cloud.ply", scan, false);
  for (const char* target : {"scan.ply", "cloud.ply"}) {
    SCOPED_TRACE(target);
    const std::string out = dir + "/fitted-" + target + ".stl";
    const CliResult run = ssmkit(dir, std::string("fit --target '") + dir + "/" + target +
                                          "' --out '" + out + "' --report '" + dir + "/r.json'");
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const std::string report = test::read_bytes(dir + "/r.json");
    // The scan is a model instance: the fit must find it again (surface distances well under
    // the 0.47 mm generalization error of the model) at the template's own scale.
    EXPECT_LT(json_value(report, "mean_mm", report.find("\"fitted_to_target\"")), 0.02) << report;
    EXPECT_LT(json_value(report, "mean_mm", report.find("\"target_to_fitted\"")), 0.02) << report;
    const double template_scale = json_value(test::read_bytes(dir + "/truth.json"), "scale");
    EXPECT_NEAR(json_value(report, "scale"), template_scale, 2e-3 * template_scale) << report;
    TriangleMesh fitted;
    ASSERT_EQ(read_mesh(out.c_str(), &fitted, diag), Status::kOk) << diag.message();
    EXPECT_EQ(fitted.face_count(), scan.face_count());
  }
}

// Query threads change the speed only: the STL is the same bytes for 1 and 2 threads. A bad
// count is refused before anything is read.
TEST(CliFit, ThreadsGiveTheSameFitToTheBit) {
  const std::string dir = scratch();
  const TriangleMesh scan = make_scan(dir);
  Diagnostics diag;
  ASSERT_EQ(write_mesh((dir + "/scan.ply").c_str(), scan, diag), Status::kOk) << diag.message();
  std::string stl[2];
  for (int threads = 1; threads <= 2; ++threads) {
    const std::string out = dir + "/fitted-" + std::to_string(threads) + ".stl";
    const CliResult run = ssmkit(dir, "fit --target '" + dir + "/scan.ply' --out '" + out +
                                          "' --threads " + std::to_string(threads));
    ASSERT_EQ(run.exit_code, 0) << run.err;
    stl[threads - 1] = test::read_bytes(out);
  }
  ASSERT_FALSE(stl[0].empty());
  EXPECT_TRUE(stl[0] == stl[1]) << "the 2-thread fit differs from the 1-thread fit";
  for (const char* bad : {"-1", "65", "two", ""}) {
    SCOPED_TRACE(bad);
    const std::string out = dir + "/never.stl";
    const CliResult run = ssmkit(
        dir, "fit --target '" + dir + "/scan.ply' --out '" + out + "' --threads '" + bad + "'");
    EXPECT_NE(run.exit_code, 0);
    EXPECT_NE(run.err.find("--threads"), std::string::npos) << run.err;
    EXPECT_FALSE(exists(out));
  }
}

TEST(CliFit, RefusesBadTargetsAndWritesNothing) {
  const std::string dir = scratch();
  const TriangleMesh scan = make_scan(dir);
  write_cloud(dir + "/nan.ply", scan, true);
  CliResult run = ssmkit(dir, "fit --target '" + dir + "/nan.ply' --out '" + dir + "/f.stl'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("nan.ply"), std::string::npos) << run.err;
  EXPECT_FALSE(exists(dir + "/f.stl"));
  {
    std::ofstream cut(dir + "/short.ply");
    cut << "ply\nformat ascii 1.0\nelement vertex 100\nproperty float x\nproperty float "
           "y\nproperty float z\n"
           "end_header\n1 2 3\n4 5 6\n";
  }
  run = ssmkit(dir, "fit --target '" + dir + "/short.ply' --out '" + dir + "/f.stl'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("short.ply"), std::string::npos) << run.err;
  EXPECT_FALSE(exists(dir + "/f.stl"));
  write_cloud(dir + "/cloud.ply", scan, false);
  run = ssmkit(dir, "fit --target '" + dir + "/cloud.ply' --roi nowhere --out '" + dir + "/f.stl'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("no region 'nowhere'"), std::string::npos) << run.err;
  EXPECT_FALSE(exists(dir + "/f.stl"));
}

}  // namespace
}  // namespace ssm
