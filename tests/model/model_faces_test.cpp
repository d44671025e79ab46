// Alignment and PCA on a real population no one here made: the 11 Scalismo test faces
// (tests/data/scalismo-faces, binary STL; corresponded, not aligned; see SOURCE.md there). Read
// with the mesh unit's reader, which merges the STL's repeated corner positions into shared
// vertices.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "mesh/mesh_io.h"
#include "model/model_builder.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "model_test_support.h"
#include "ssm/ssm.h"

namespace {

using ssm::Diagnostics;
using ssm::Status;

const char* const kFaces[] = {"01", "02", "06", "14", "17", "21", "22", "293", "323", "52", "53"};

struct Faces {
  std::vector<Eigen::Matrix3Xd> shapes;
  std::vector<uint32_t> triangles;
  std::vector<std::string> names;
};

// The data is part of the repository: a missing face fails the read's expectations.
Faces read_faces() {
  Faces faces;
  const std::string directory = std::string(SSM_SOURCE_DIR) + "/tests/data/scalismo-faces";
  for (const char* name : kFaces) {
    const std::string path = directory + "/" + name + ".stl";
    ssm::TriangleMesh mesh;
    Diagnostics diag;
    EXPECT_EQ(ssm::read_mesh(path.c_str(), &mesh, diag), Status::kOk) << diag.message();
    EXPECT_EQ(mesh.vertex_count(), 1545u) << path;
    if (faces.triangles.empty()) {
      faces.triangles = mesh.triangles;
    } else {
      EXPECT_EQ(mesh.triangles, faces.triangles) << path << ": connectivity differs from 01.stl";
    }
    faces.shapes.push_back(
        Eigen::Map<const Eigen::Matrix3Xf>(mesh.positions.data(), 3,
                                           static_cast<Eigen::Index>(mesh.vertex_count()))
            .cast<double>());
    faces.names.push_back(path);
  }
  return faces;
}

TEST(ModelFaces, AlignmentOfTheScalismoFacesIsPoseInvariant) {
  const Faces faces = read_faces();
  ASSERT_EQ(faces.shapes.size(), 11u);
  ssm::model::ProcrustesOptions options;
  ssm::model::ProcrustesResult first;
  Diagnostics diag;
  ASSERT_EQ(ssm::model::generalized_procrustes(faces.shapes, options, &first, diag), Status::kOk)
      << diag.message();
  EXPECT_TRUE(first.converged);
  // Real faces differ by millimetres after alignment: RMS point distance to the mean.
  double squared = 0;
  for (const auto& aligned : first.aligned) {
    squared += (aligned - first.mean).colwise().squaredNorm().mean();
  }
  const double rms = std::sqrt(squared / 11);
  EXPECT_GT(rms, 0.5);
  EXPECT_LT(rms, 20.0);
  std::printf("[ faces ] GPA (similarity): %d iterations, RMS distance to the mean %.3f mm\n",
              first.iterations, rms);

  std::mt19937_64 rng(1);
  std::vector<Eigen::Matrix3Xd> moved;
  for (const auto& face : faces.shapes) {
    moved.push_back((0.8 * ssm::model::testing::random_rotation(rng) * face).colwise() +
                    Eigen::Vector3d(100, -50, 20));
  }
  ssm::model::ProcrustesResult second;
  ASSERT_EQ(ssm::model::generalized_procrustes(moved, options, &second, diag), Status::kOk);
  ssm::model::AffineTransform gauge;
  ASSERT_EQ(ssm::model::align_pair(second.mean, first.mean, {},
                                   ssm::model::TransformKind::kSimilarity, &gauge, diag),
            Status::kOk);
  for (size_t i = 0; i < 11; ++i) {
    EXPECT_LT((gauge.apply(second.aligned[i]) - first.aligned[i]).cwiseAbs().maxCoeff(), 1e-5)
        << faces.names[i];
  }
}

TEST(ModelFaces, ModelOfTheScalismoFacesReproducesEveryFace) {
  const Faces faces = read_faces();
  ASSERT_EQ(faces.shapes.size(), 11u);
  ssm::model::BuildOptions options;
  options.inputs = faces.names;
  options.builder = "ModelFaces test";
  ssm::model::ModelContents contents;
  ssm::model::BuildReport report;
  Diagnostics diag;
  ASSERT_EQ(
      ssm::model::build_model(faces.shapes, faces.triangles, options, &contents, &report, diag),
      Status::kOk)
      << diag.message();
  EXPECT_EQ(report.pca_route, ssm::model::PcaRoute::kGram);  // 3m = 4635 > n = 11
  EXPECT_EQ(report.rank, 10u);
  EXPECT_EQ(report.modes, 10u);
  EXPECT_NEAR(report.variance_kept, 1.0, 1e-9);
  std::printf("[ faces ] variances (mm^2):");
  for (float v : contents.variances) {
    std::printf(" %.1f", static_cast<double>(v));
  }
  std::printf("\n");

  std::vector<std::byte> bytes;
  ASSERT_EQ(ssm::model::serialize_model(contents, &bytes, diag), Status::kOk) << diag.message();
  size_t arena = 0;
  ASSERT_EQ(ssm_model_memory_required(bytes.data(), bytes.size(), &arena), SSM_OK);
  ssm_context_options context_options;
  ASSERT_EQ(ssm_context_options_default(&context_options), SSM_OK);
  context_options.arena_bytes = arena;
  size_t block_bytes = 0;
  ASSERT_EQ(ssm_context_memory_required(&context_options, &block_bytes), SSM_OK);
  std::vector<unsigned char> block(block_bytes);
  ssm_context* context = nullptr;
  ASSERT_EQ(ssm_context_create(block.data(), block_bytes, &context_options, &context), SSM_OK);
  ssm_model* model = nullptr;
  ASSERT_EQ(ssm_model_open(context, bytes.data(), bytes.size(), &model), SSM_OK)
      << ssm_last_error(context);
  const char* key = nullptr;
  const char* value = nullptr;
  ASSERT_EQ(ssm_model_metadata(model, 1, &key, &value), SSM_OK);
  EXPECT_STREQ(key, "inputs");
  EXPECT_NE(std::string(value).find("293.stl"), std::string::npos);

  // Each face in its original, unaligned pose: with all 10 modes it lies in the model, so the
  // projection with a similarity pose reproduces it to float precision.
  ssm_project_options project;
  ASSERT_EQ(ssm_model_project_options_default(&project), SSM_OK);
  project.pose = SSM_POSE_SIMILARITY;
  for (size_t i = 0; i < faces.shapes.size(); ++i) {
    const Eigen::Matrix3Xf points = faces.shapes[i].cast<float>();
    float weights[10];
    ssm_projection result{};
    result.struct_size = sizeof result;
    ASSERT_EQ(
        ssm_model_project(model, points.data(), nullptr, 1545, &project, weights, 10, &result),
        SSM_OK)
        << ssm_last_error(context);
    EXPECT_LT(result.rms_residual, 1e-2) << faces.names[i];
    EXPECT_EQ(result.converged, 1u) << faces.names[i];
    // With all d = n - 1 modes every training shape has b^T L^-1 b = (n - 1)^2 / n: the
    // centred data's hat matrix is I - 11^T / n.
    EXPECT_NEAR(result.mahalanobis, std::sqrt(100.0 / 11.0), 1e-3) << faces.names[i];
  }
  ASSERT_EQ(ssm_model_close(model), SSM_OK);
  ASSERT_EQ(ssm_context_destroy(context), SSM_OK);
}

}  // namespace
