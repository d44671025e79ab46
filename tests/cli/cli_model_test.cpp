// ssmkit build and ssmkit quality, run as a user would: a synthetic population with a known
// number of modes (ellipsoids in random poses), reproducible model files, the quality report
// and plot, Scalismo's real face population when it is present, and errors that name the problem.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "mesh/mesh_io.h"
#include "cli_test_support.h"
#include "mesh/mesh_test_support.h"
#include "model/model_file.h"
#include "support/analytic_meshes.h"

namespace ssm {
namespace {

using test::CliResult;
using test::exists;
using test::json_value;
using test::ssmkit;

std::string scratch() { return test::cli_scratch("CliModel"); }

// Synthetic: ellipsoids (axes 60, 45, 38 mm) with two random axis stretches, in random
// similarity poses, written as meshes/NN.ply, and a list naming them relative to the list.
std::string write_population(const std::string& dir, int count) {
  const test::SimpleMesh sphere = test::icosphere(2, 1.0);
  std::mt19937_64 rng(17);
  std::normal_distribution<double> normal;
  mkdir((dir + "/meshes").c_str(), 0755);
  std::string list = "# synthetic ellipsoids\n";
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d axes(60 + 6 * normal(rng), 45 + 4 * normal(rng), 38);
    const Eigen::Matrix3d rotation =
        Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng))
            .normalized()
            .toRotationMatrix();
    const double scale = 0.9 + 0.2 * (i % 3);
    TriangleMesh mesh;
    mesh.triangles = sphere.triangles;
    for (uint32_t v = 0; v < sphere.vertex_count(); ++v) {
      const Eigen::Vector3d p(sphere.positions[3 * v], sphere.positions[3 * v + 1],
                              sphere.positions[3 * v + 2]);
      const Eigen::Vector3d q =
          scale * (rotation * axes.cwiseProduct(p)) + Eigen::Vector3d(10.0 * i, -5, 3);
      for (int c = 0; c < 3; ++c) mesh.positions.push_back(static_cast<float>(q[c]));
    }
    char name[32];
    std::snprintf(name, sizeof name, "meshes/%02d.ply", i);
    Diagnostics diag;
    EXPECT_EQ(write_mesh((dir + "/" + name).c_str(), mesh, diag), Status::kOk) << diag.message();
    list += std::string(name) + "\n\n";
  }
  std::ofstream(dir + "/shapes.txt") << list;
  return dir + "/shapes.txt";
}

TEST(CliModel, BuildIsReproducibleAndQualityReportsThreeCurvesAndAPlot) {
  const std::string dir = scratch();
  const std::string list = write_population(dir, 8);
  const std::string model = dir + "/model.ssm";
  CliResult run = ssmkit(dir, "build --shapes '" + list + "' --out '" + model +
                                  "' --date 2026-01-01T00:00:00Z --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(json_value(run.out, "shapes"), 8);
  EXPECT_EQ(json_value(run.out, "points"), 162);
  // Two stretches; similarity alignment leaves them (slightly non-linearly, through size
  // normalisation): two modes dominate.
  const std::string first = test::read_bytes(model);
  run = ssmkit(dir, "build --shapes '" + list + "' --out '" + dir +
                        "/again.ssm' --date 2026-01-01T00:00:00Z");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(first, test::read_bytes(dir + "/again.ssm")) << "same inputs, same date, same bytes";

  std::vector<std::byte> bytes(first.size());
  std::memcpy(bytes.data(), first.data(), first.size());
  model::ModelView view;
  Diagnostics diag;
  ASSERT_EQ(model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
  EXPECT_EQ(view.point_count, 162u);
  EXPECT_EQ(view.triangle_count(), 320u);
  EXPECT_EQ(view.metadata_value("date"), "2026-01-01T00:00:00Z");
  EXPECT_EQ(view.metadata_value("alignment"), "similarity");
  EXPECT_NE(view.metadata_value("inputs").find("meshes/07.ply"), std::string::npos);
  EXPECT_GT((view.variances[0] + view.variances[1]) / view.total_variance, 0.99);

  const std::string plot = dir + "/quality.png";
  run = ssmkit(dir, "quality '" + model + "' --shapes '" + list +
                        "' --json --samples 10 --modes 1-3 --plot '" + plot + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("\"version\": "), std::string::npos);
  const size_t generalization = run.out.find("\"generalization\"");
  const size_t specificity = run.out.find("\"specificity\"");
  ASSERT_NE(generalization, std::string::npos);
  ASSERT_NE(specificity, std::string::npos);
  EXPECT_NEAR(json_value(run.out, "cumulative_fraction"), view.variances[0] / view.total_variance,
              1e-6);
  // Two modes hold the population: the leave-one-out error drops by far from 1 to 2 modes.
  const size_t two = run.out.find("\"modes\": 2", generalization);
  const double one_mode = json_value(run.out, "surface_mean_mm", generalization);
  const double two_modes = json_value(run.out, "surface_mean_mm", two);
  EXPECT_GT(one_mode, 0.2);
  EXPECT_LT(two_modes, 0.2 * one_mode);
  const std::string png = test::read_bytes(plot);
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
}

TEST(CliModel, BadInputNamesTheProblemAndWritesNothing) {
  const std::string dir = scratch();
  const std::string list = write_population(dir, 4);
  const std::string model = dir + "/model.ssm";

  // A mesh with other vertices than the first.
  const test::SimpleMesh other = test::icosphere(1, 50.0);
  TriangleMesh mesh;
  mesh.positions = other.positions;
  mesh.triangles = other.triangles;
  Diagnostics diag;
  ASSERT_EQ(write_mesh((dir + "/meshes/odd.ply").c_str(), mesh, diag), Status::kOk);
  std::ofstream(dir + "/mixed.txt") << "meshes/00.ply\nmeshes/01.ply\nmeshes/odd.ply\n";
  CliResult run = ssmkit(dir, "build --shapes '" + dir + "/mixed.txt' --out '" + model + "'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("mixed.txt:3"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("corresponded"), std::string::npos) << run.err;
  EXPECT_FALSE(exists(model));

  std::ofstream(dir + "/missing.txt") << "meshes/00.ply\nmeshes/nothere.ply\n";
  run = ssmkit(dir, "build --shapes '" + dir + "/missing.txt' --out '" + model + "'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("nothere.ply"), std::string::npos) << run.err;
  EXPECT_FALSE(exists(model));

  run = ssmkit(dir, "build --shapes '" + list + "' --out '" + model + "' --modes 2 --variance 0.9");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("not both"), std::string::npos) << run.err;
  run = ssmkit(dir, "build --shapes '" + list + "' --out '" + model + "' --variance 1.5");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--variance"), std::string::npos) << run.err;
  run = ssmkit(dir, "build --shapes '" + list + "' --out '" + model + "' --align shear");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_FALSE(exists(model));

  ASSERT_EQ(ssmkit(dir, "build --shapes '" + list + "' --out '" + model + "'").exit_code, 0);
  run = ssmkit(dir, "quality '" + model + "' --shapes '" + list + "' --modes 3-1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--modes"), std::string::npos) << run.err;
  std::ofstream(dir + "/short.txt") << "meshes/00.ply\nmeshes/01.ply\n";
  run = ssmkit(
      dir, "quality '" + model + "' --shapes '" + dir + "/short.txt' --plot '" + dir + "/q.png'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("at least 3"), std::string::npos) << run.err;
  EXPECT_FALSE(exists(dir + "/q.png"));
  std::ofstream(dir + "/broken.ssm") << "SSM but not a model";
  run = ssmkit(dir, "quality '" + dir + "/broken.ssm' --shapes '" + list + "'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("broken.ssm"), std::string::npos) << run.err;
}

// Real data: Scalismo's 11 corresponded, unaligned faces (tests/data/scalismo-faces, see
// SOURCE.md there).
TEST(CliModel, RealFacePopulation) {
  const std::string faces = std::string(SSM_SOURCE_DIR) + "/tests/data/scalismo-faces";
  ASSERT_TRUE(exists(faces + "/01.stl")) << "Scalismo faces missing at " << faces;
  const std::string dir = scratch();
  std::string list;
  for (const char* name : {"01", "02", "06", "14", "17", "21", "22", "293", "323", "52"}) {
    list += faces + "/" + name + ".stl\n";
  }
  std::ofstream(dir + "/faces.txt") << list;
  const std::string model = dir + "/faces.ssm";
  CliResult run =
      ssmkit(dir, "build --shapes '" + dir + "/faces.txt' --out '" + model + "' --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(json_value(run.out, "points"), 1545);
  EXPECT_EQ(json_value(run.out, "rank"), 9);  // 10 shapes
  run = ssmkit(dir, "quality '" + model + "' --shapes '" + dir +
                        "/faces.txt' --json --samples 10 --modes 1,8");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const size_t generalization = run.out.find("\"generalization\"");
  const double point_1 = json_value(run.out, "point_mean_mm", generalization);
  const double surface_1 = json_value(run.out, "surface_mean_mm", generalization);
  const size_t eight = run.out.find("\"modes\": 8", generalization);
  const double point_8 = json_value(run.out, "point_mean_mm", eight);
  // Faces are a few mm apart; more modes generalize better; the surface distance is below the
  // point-to-point one (part of the point error is sliding along the surface).
  EXPECT_GT(point_1, 1.0);
  EXPECT_LT(point_1, 10.0);
  EXPECT_LT(point_8, point_1);
  EXPECT_LT(surface_1, point_1);
}

}  // namespace
}  // namespace ssm
