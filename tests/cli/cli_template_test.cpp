// ssmkit template, run as a user would, on a synthetic head model (tests/fit/head_model.h):
// the STL, report, uncertainty PLY and picture, and refusals that write nothing.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fit/head_model.h"
#include "mesh/mesh_io.h"
#include "cli_test_support.h"
#include "mesh/mesh_test_support.h"
#include "model/model_file.h"

namespace ssm {
namespace {

using test::CliResult;
using test::exists;
using test::json_value;
using test::ssmkit;

std::string scratch() { return test::cli_scratch("CliTemplate"); }

std::string write_model(const std::string& dir) {
  const fit::testing::HeadModel head = fit::testing::head_model();
  const std::string path = dir + "/head.ssm";
  Diagnostics diag;
  EXPECT_EQ(model::write_model_file(path, head.contents, diag), Status::kOk) << diag.message();
  return path;
}

TEST(CliTemplate, WritesTheTemplateReportUncertaintyAndPicture) {
  const std::string dir = scratch();
  const std::string model = write_model(dir);
  const CliResult run =
      ssmkit(dir, "template --width 127 --length 152 --height 84 --model '" + model + "' --out '" +
                      dir + "/t.stl' --report '" + dir + "/t.json' --uncertainty '" + dir +
                      "/u.ply' --picture '" + dir + "/t.png' --age-months 6 --sex F");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("porion_width"), std::string::npos) << run.out;
  TriangleMesh stl, ply;
  Diagnostics diag;
  ASSERT_EQ(read_mesh((dir + "/t.stl").c_str(), &stl, diag), Status::kOk) << diag.message();
  EXPECT_EQ(stl.vertex_count(), 2562u);
  ASSERT_EQ(read_mesh((dir + "/u.ply").c_str(), &ply, diag), Status::kOk) << diag.message();
  const VertexScalarProperty* sd = ply.find_scalar("posterior_sd");
  ASSERT_NE(sd, nullptr);
  for (float s : sd->values) ASSERT_GE(s, 0.0f);
  const std::string report = test::read_bytes(dir + "/t.json");
  EXPECT_NE(report.find("\"version\": "), std::string::npos);
  EXPECT_NE(report.find("\"crc32c\": "), std::string::npos);
  EXPECT_NE(report.find("\"soft_tissue_is_assumption\": true"), std::string::npos);
  for (const char* name : {"porion_width", "nasion_occiput", "vertex_height"}) {
    const size_t at = report.find(std::string("\"") + name + "\": {\"bone_mm\"");
    ASSERT_NE(at, std::string::npos) << name;
    EXPECT_LT(std::fabs(json_value(report, "residual_mm", at)), 0.05) << name;
  }
  EXPECT_DOUBLE_EQ(json_value(report, "bone_mm", report.find("\"porion_width\": {")), 121.0);
  // Head indices of the template, and the WHO comparison at the skin (bone + 2 pi x 3 mm).
  const double bone_hc = json_value(report, "head_circumference_bone_mm");
  EXPECT_GT(bone_hc, 300);
  EXPECT_NEAR(json_value(report, "head_circumference_skin_mm"), bone_hc + 6 * M_PI, 1e-3);
  EXPECT_NEAR(json_value(report, "p50_cm"), 42.2, 1e-9);  // WHO 2006, girls, 6 months
  EXPECT_NE(report.find("\"band\": "), std::string::npos);
  const std::string png = test::read_bytes(dir + "/t.png");
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_GT(png.size(), 5000u);
}

TEST(CliTemplate, RefusedInputNamesTheMeasurementAndWritesNothing) {
  const std::string dir = scratch();
  const std::string model = write_model(dir);
  const std::string outputs = " --out '" + dir + "/t.stl' --report '" + dir + "/t.json'";
  CliResult run =
      ssmkit(dir, "template --width -5 --length 152 --height 84 --model '" + model + "'" + outputs);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("porion_width"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("57.8..193.8"), std::string::npos) << run.err;
  run = ssmkit(dir,
               "template --width 190 --length 70 --height 160 --model '" + model + "'" + outputs);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("together"), std::string::npos) << run.err;
  run = ssmkit(dir,
               "template --width abc --length 152 --height 84 --model '" + model + "'" + outputs);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--width 'abc'"), std::string::npos) << run.err;
  run = ssmkit(dir,
               "template --width 127 --length 152 --height 84 --age-months 0 --sex F "
               "--model '" +
                   model + "'" + outputs);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("1..24"), std::string::npos) << run.err;
  run = ssmkit(dir, "template --width 127 --length 152 --model '" + model + "'" + outputs);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--height"), std::string::npos) << run.err;
  run = ssmkit(dir, "template --width 127 --length 152 --height 84 --model '" + dir + "/none.ssm'" +
                        outputs);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("none.ssm"), std::string::npos) << run.err;
  run = ssmkit(dir, "template --width 127 --length 152 --height 84 --model '" + model +
                        "' --out '" + dir + "/t.ply'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_FALSE(exists(dir + "/t.stl"));
  EXPECT_FALSE(exists(dir + "/t.json"));
  EXPECT_FALSE(exists(dir + "/t.ply"));
}

TEST(CliTemplate, MeasureTakesAnyRegistrySetAndWritesTheHeadFrame) {
  const std::string dir = scratch();
  const std::string model = write_model(dir);
  // The thesis template's own head circumference, length and breadth (bone level) as readings
  // at the skin: the set's template must reproduce them.
  CliResult run = ssmkit(dir, "template --width 127 --length 152 --height 84 --model '" + model +
                                  "' --out '" + dir + "/a.stl' --report '" + dir + "/a.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string thesis = test::read_bytes(dir + "/a.json");
  const size_t at = thesis.find("\"template_measurements_bone_mm\"");
  ASSERT_NE(at, std::string::npos) << thesis;
  const double hc = json_value(thesis, "head_circumference", at);
  const double length = json_value(thesis, "head_length", at);
  const double breadth = json_value(thesis, "head_breadth", at);
  char readings[256];
  std::snprintf(readings, sizeof readings,
                "--measure head_circumference=%.4f --measure head_length=%.4f "
                "--measure head_breadth=%.4f:0.3",
                hc + 6 * M_PI, length + 6, breadth + 6);
  run = ssmkit(dir, std::string("template ") + readings + " --model '" + model + "' --out '" + dir +
                        "/b.stl' --report '" + dir + "/b.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("head_circumference"), std::string::npos) << run.out;
  const std::string report = test::read_bytes(dir + "/b.json");
  EXPECT_NE(report.find("\"set\": \"registry\""), std::string::npos) << report;
  EXPECT_NE(report.find("\"reading_sd_is_assumption\": true"), std::string::npos);
  for (const char* name : {"head_circumference", "head_length", "head_breadth"}) {
    const size_t m = report.find(std::string("\"") + name + "\": {\"bone_mm\"");
    ASSERT_NE(m, std::string::npos) << name;
    EXPECT_LT(std::fabs(json_value(report, "residual_mm", m)), 0.5) << name;
  }
  EXPECT_NEAR(json_value(report, "bone_mm", report.find("\"head_length\": {")), length, 1e-3);
  EXPECT_NEAR(json_value(report, "sd_mm", report.find("\"head_breadth\": {")), 0.3, 1e-12);
  // The STL is in the head frame: the porion midpoint at the origin, both porions on the x axis.
  const size_t landmarks = report.find("\"landmarks_mm\"");
  ASSERT_NE(landmarks, std::string::npos);
  const size_t left = report.find("\"porion_left\": [", landmarks);
  ASSERT_NE(left, std::string::npos);
  double x = 0, y = 1, z = 1;
  ASSERT_EQ(std::sscanf(report.c_str() + report.find('[', left), "[%lf, %lf, %lf]", &x, &y, &z), 3);
  EXPECT_GT(std::fabs(x), 30);
  EXPECT_NEAR(y, 0, 1e-3);
  EXPECT_NEAR(z, 0, 1e-3);
  EXPECT_NE(report.find("\"frame\": {\"name\": \"head\""), std::string::npos);
  // --frame model keeps the model's frame: the same template, its porion off the axes.
  run = ssmkit(dir, std::string("template --frame model ") + readings + " --model '" + model +
                        "' --out '" + dir + "/m.stl' --report '" + dir + "/m.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string in_model = test::read_bytes(dir + "/m.json");
  EXPECT_NE(in_model.find("\"frame\": {\"name\": \"model\""), std::string::npos);
  TriangleMesh head_stl, model_stl;
  Diagnostics diag;
  ASSERT_EQ(read_mesh((dir + "/b.stl").c_str(), &head_stl, diag), Status::kOk) << diag.message();
  ASSERT_EQ(read_mesh((dir + "/m.stl").c_str(), &model_stl, diag), Status::kOk) << diag.message();
  ASSERT_EQ(head_stl.vertex_count(), model_stl.vertex_count());
  // A rigid motion: the distances between vertices are the same in both files.
  auto distance = [](const TriangleMesh& mesh, size_t a, size_t b) {
    double sum = 0;
    for (int c = 0; c < 3; ++c) {
      const double d = mesh.positions[3 * a + c] - mesh.positions[3 * b + c];
      sum += d * d;
    }
    return std::sqrt(sum);
  };
  for (size_t v = 1; v < head_stl.vertex_count(); v += 97) {
    EXPECT_NEAR(distance(head_stl, 0, v), distance(model_stl, 0, v), 1e-3);
  }
  run = ssmkit(dir, "template --frame skull --width 127 --length 152 --height 84 --model '" +
                        model + "' --out '" + dir + "/x.stl'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("expected head or model"), std::string::npos) << run.err;

  const std::string outputs = " --model '" + model + "' --out '" + dir + "/c.stl'";
  run = ssmkit(dir, "template --measure head_length=148" + outputs);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("two or more"), std::string::npos) << run.err;
  run = ssmkit(dir, "template --measure head_girth=148 --measure head_length=148" + outputs);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("unknown measurement 'head_girth'"), std::string::npos) << run.err;
  run = ssmkit(dir, "template --measure head_length=148 --measure head_length=150" + outputs);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("given twice"), std::string::npos) << run.err;
  run = ssmkit(dir, "template --measure head_length=148 --width 127" + outputs);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("do not go together"), std::string::npos) << run.err;
  run =
      ssmkit(dir, "template --measure head_length=148 --measure head_circumference=900" + outputs);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("head_circumference = 900"), std::string::npos) << run.err;
  run = ssmkit(dir, "template --measure head_length=148:-1 --measure head_breadth=120" + outputs);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_FALSE(exists(dir + "/c.stl"));
}

TEST(CliFit, FitsTheModelToASurfaceWithTable61Statistics) {
  const std::string dir = scratch();
  const std::string model = write_model(dir);
  // The target: an instance of the model moved by 12 mm (synthetic; the truth is the mean).
  const fit::testing::HeadModel head = fit::testing::head_model();
  TriangleMesh target;
  target.positions.assign(head.view.mean.begin(), head.view.mean.end());
  for (size_t i = 0; i < target.positions.size(); i += 3) target.positions[i] += 12.0f;
  target.triangles.assign(head.view.triangles.begin(), head.view.triangles.end());
  Diagnostics diag;
  ASSERT_EQ(write_mesh((dir + "/scan.ply").c_str(), target, diag), Status::kOk);
  CliResult run =
      ssmkit(dir, "fit --model '" + model + "' --target '" + dir + "/scan.ply' --out '" + dir +
                      "/fitted.stl' --report '" + dir + "/fit.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string report = test::read_bytes(dir + "/fit.json");
  EXPECT_LT(json_value(report, "average_symmetric_mm"), 0.05) << report;
  EXPECT_NE(report.find("fraction_above_2mm"), std::string::npos);
  TriangleMesh fitted;
  ASSERT_EQ(read_mesh((dir + "/fitted.stl").c_str(), &fitted, diag), Status::kOk);
  EXPECT_EQ(fitted.vertex_count(), head.view.point_count);
  run = ssmkit(dir, "fit --model '" + model + "' --target '" + dir + "/scan.ply' --out '" + dir +
                        "/x.stl' --roi forehead");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("no region 'forehead'"), std::string::npos) << run.err;
  EXPECT_FALSE(exists(dir + "/x.stl"));
}

}  // namespace
}  // namespace ssm
