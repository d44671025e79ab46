// The Table 7.1 protocol (Lamecker 2008, Sec. 7.4) on the 11 Scalismo faces
// (tests/data/scalismo-faces: corresponded, not aligned) and on generated skulls: leave all in,
// leave one out and the surface optimisation with one (coronal) and two (coronal + sagittal)
// silhouettes. The thesis states the orderings checked here: LI below LO (the model that holds the
// shape can reach it) and SO below LO (SO is the best the leave-one-out model can do), for both
// view counts.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cstdio>
#include <string>
#include <vector>

#include "correspond/cell_complex.h"
#include "cranio_model/default_model.h"
#include "mesh/mesh_io.h"
#include "support/sanitized.h"
#include "xray_study/projection_study.h"

namespace {

using ssm::Diagnostics;
using ssm::Status;
using ssm::xray::ProjectionExperiment;

struct Population {
  std::vector<Eigen::Matrix3Xd> shapes;
  std::vector<uint32_t> triangles;
};

Population read_faces() {
  Population faces;
  const std::string directory = std::string(SSM_SOURCE_DIR) + "/tests/data/scalismo-faces";
  for (const char* name : {"01", "02", "06", "14", "17", "21", "22", "293", "323", "52", "53"}) {
    ssm::TriangleMesh mesh;
    Diagnostics diag;
    const std::string path = directory + "/" + name + ".stl";
    EXPECT_EQ(ssm::read_mesh(path.c_str(), &mesh, diag), Status::kOk) << diag.message();
    if (faces.triangles.empty()) faces.triangles = mesh.triangles;
    faces.shapes.push_back(
        Eigen::Map<const Eigen::Matrix3Xf>(mesh.positions.data(), 3,
                                           static_cast<Eigen::Index>(mesh.vertex_count()))
            .cast<double>());
  }
  return faces;
}

double row_mean(const ssm::xray::ProjectionStudyResult& r, ProjectionExperiment e) {
  return r.rows[static_cast<int>(e)].mean;
}

TEST(XrayProjectionStudy, TheOrderingsOfTable71HoldOnTheScalismoFaces) {
  const Population faces = read_faces();
  ASSERT_EQ(faces.shapes.size(), 11u);
  ssm::xray::ProjectionStudyOptions options;
  options.pixels = 48;
  options.fit.levels = 2;
  options.fit.modes = 8;
  if (ssm::test::kSanitized) options.cases = {0, 3, 6, 9};
  ssm::xray::ProjectionStudyResult result;
  Diagnostics diag;
  ASSERT_EQ(ssm::xray::run_projection_study(faces.shapes, faces.triangles, options, &result, diag),
            Status::kOk)
      << diag.message();
  ASSERT_EQ(result.cases.size(), options.cases.empty() ? 11u : options.cases.size());
  for (int e = 0; e < ssm::xray::kProjectionExperimentCount; ++e) {
    const auto& row = result.rows[e];
    std::printf("%-11s mean %.2f +- %.2f  median %.2f +- %.2f  max %.2f +- %.2f mm\n",
                ssm::xray::projection_experiment_name(static_cast<ProjectionExperiment>(e)),
                row.mean, row.mean_sd, row.median, row.median_sd, row.max, row.max_sd);
    EXPECT_GT(row.mean, 0) << e;
    EXPECT_LE(row.median, row.max) << e;
  }
  EXPECT_LT(row_mean(result, ProjectionExperiment::kLeaveAllInCoronal),
            row_mean(result, ProjectionExperiment::kLeaveOneOutCoronal));
  EXPECT_LT(row_mean(result, ProjectionExperiment::kLeaveAllInTwoViews),
            row_mean(result, ProjectionExperiment::kLeaveOneOutTwoViews));
  EXPECT_LT(row_mean(result, ProjectionExperiment::kSurfaceOptimisation),
            row_mean(result, ProjectionExperiment::kLeaveOneOutCoronal));
  EXPECT_LT(row_mean(result, ProjectionExperiment::kSurfaceOptimisation),
            row_mean(result, ProjectionExperiment::kLeaveOneOutTwoViews));
}

// The generated skulls, corresponded by the default model's pipeline (a small recipe: 10
// coarse instances): the coronal (AP) view looks along the caps' length (principal axis 0),
// the sagittal one along their width (axis 1).
TEST(XrayProjectionStudy, TheOrderingsHoldOnGeneratedSkulls) {
  ssm::correspond::CellComplex complex;
  Diagnostics diag;
  const std::string path = std::string(SSM_SOURCE_DIR) + "/data/complexes/infant-neurocranium.json";
  ASSERT_EQ(ssm::correspond::read_complex_json(path.c_str(), &complex, diag), Status::kOk)
      << diag.message();
  ssm::cranio_model::DefaultModelRecipe recipe;
  recipe.count = 10;
  recipe.seed = 7;
  recipe.min_frequency = 22;
  recipe.max_frequency = 24;
  ssm::cranio_model::DefaultModel skulls;
  ASSERT_EQ(ssm::cranio_model::build_default_model(complex, recipe, 2, &skulls, diag), Status::kOk)
      << diag.message();
  ssm::xray::ProjectionStudyOptions options;
  options.coronal_axis = 0;
  options.sagittal_axis = 1;
  options.pixels = 48;
  options.fit.levels = 2;
  options.fit.modes = 8;
  options.cases =
      ssm::test::kSanitized ? std::vector<uint32_t>{0, 5} : std::vector<uint32_t>{0, 2, 4, 6, 8};
  ssm::xray::ProjectionStudyResult result;
  ASSERT_EQ(
      ssm::xray::run_projection_study(skulls.shapes, skulls.triangles, options, &result, diag),
      Status::kOk)
      << diag.message();
  for (int e = 0; e < ssm::xray::kProjectionExperimentCount; ++e) {
    const auto& row = result.rows[e];
    std::printf("skulls %-11s mean %.2f +- %.2f  median %.2f  max %.2f mm\n",
                ssm::xray::projection_experiment_name(static_cast<ProjectionExperiment>(e)),
                row.mean, row.mean_sd, row.median, row.max);
  }
  EXPECT_LT(row_mean(result, ProjectionExperiment::kLeaveAllInCoronal),
            row_mean(result, ProjectionExperiment::kLeaveOneOutCoronal));
  EXPECT_LT(row_mean(result, ProjectionExperiment::kLeaveAllInTwoViews),
            row_mean(result, ProjectionExperiment::kLeaveOneOutTwoViews));
  EXPECT_LT(row_mean(result, ProjectionExperiment::kSurfaceOptimisation),
            row_mean(result, ProjectionExperiment::kLeaveOneOutCoronal));
  EXPECT_LT(row_mean(result, ProjectionExperiment::kSurfaceOptimisation),
            row_mean(result, ProjectionExperiment::kLeaveOneOutTwoViews));
}

TEST(XrayProjectionStudy, BadInputIsRefusedByName) {
  const Population faces = read_faces();
  ssm::xray::ProjectionStudyResult result;
  Diagnostics diag;
  ssm::xray::ProjectionStudyOptions options;
  const std::vector<Eigen::Matrix3Xd> three(faces.shapes.begin(), faces.shapes.begin() + 3);
  EXPECT_EQ(ssm::xray::run_projection_study(three, faces.triangles, options, &result, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("at least 4"), std::string::npos) << diag.message();
  options.sagittal_axis = options.coronal_axis;
  EXPECT_EQ(ssm::xray::run_projection_study(faces.shapes, faces.triangles, options, &result, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("axis"), std::string::npos) << diag.message();
  options = {};
  options.cases = {11};
  EXPECT_EQ(ssm::xray::run_projection_study(faces.shapes, faces.triangles, options, &result, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("case 11"), std::string::npos) << diag.message();
  options = {};
  std::vector<Eigen::Matrix3Xd> uneven = faces.shapes;
  uneven[2] = Eigen::Matrix3Xd(uneven[2].leftCols(100));  // a copy: no self-aliasing resize
  EXPECT_EQ(ssm::xray::run_projection_study(uneven, faces.triangles, options, &result, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("shape 2"), std::string::npos) << diag.message();
  EXPECT_EQ(ssm::xray::run_projection_study(faces.shapes, {}, options, &result, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("triangle"), std::string::npos) << diag.message();
}

}  // namespace
