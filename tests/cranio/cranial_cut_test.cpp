// The cut to the neurocranium against analytic oracles: a sphere cut by one plane (the two
// half-planes in line) keeps the spherical cap's share of the area, 2 pi R (R - d) of 4 pi R^2,
// with every new vertex on the plane; a wedge keeps exactly the vertices above both
// half-planes; a generated skull, already cut by the generator at these half-planes, keeps all
// of itself; and bad landmarks are refused by name.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include "cranio/cranial_cut.h"
#include "population/population.h"
#include "support/analytic_meshes.h"

namespace {

using ssm::Status;
using ssm::cranio::BaseLandmarks;
using ssm::cranio::CranialCutReport;

ssm::MeshView view_of(const ssm::test::SimpleMesh& mesh) {
  return ssm::MeshView{mesh.positions, mesh.triangles};
}

TEST(CranialCut, ASphereCutByOnePlaneKeepsTheCapsShareOfTheArea) {
  const double radius = 80, d = -20;
  const ssm::test::SimpleMesh sphere = ssm::test::icosphere(6, radius);
  // Porions, nasion and occiput all in the plane z = d: the two half-planes make one plane.
  const BaseLandmarks landmarks{{50, 0, d}, {-50, 0, d}, {0, 60, d}, {0, -60, d}};
  ssm::TriangleMesh cap;
  CranialCutReport report;
  ssm::Diagnostics diag;
  ASSERT_EQ(ssm::cranio::cut_to_neurocranium(view_of(sphere), landmarks, &cap, &report, diag),
            Status::kOk)
      << diag.message();
  EXPECT_NEAR(report.wedge_angle_deg, 180, 1e-9);
  const double expected_share = (radius - d) / (2 * radius);  // 0.625
  EXPECT_NEAR(report.output_area / report.input_area, expected_share, 1e-3);
  EXPECT_GT(report.clipped_faces, 0u);
  EXPECT_EQ(report.kept_faces + report.clipped_faces + report.removed_faces, report.input_faces);
  EXPECT_EQ(report.output_faces, cap.face_count());
  // Every vertex is on or above the plane, every new one on it.
  for (size_t v = 0; v < cap.vertex_count(); ++v) EXPECT_GE(cap.positions[3 * v + 2], d - 1e-5);
  size_t on_plane = 0;
  for (size_t v = 0; v < cap.vertex_count(); ++v) {
    on_plane += std::fabs(cap.positions[3 * v + 2] - d) < 1e-4;
  }
  EXPECT_GE(on_plane, report.new_vertices);
  // The cut is one closed loop: every boundary edge of the result lies on the plane.
  std::map<std::pair<uint32_t, uint32_t>, int> edges;
  for (size_t f = 0; f < cap.face_count(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = cap.triangles[3 * f + k], b = cap.triangles[3 * f + (k + 1) % 3];
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  }
  size_t boundary = 0;
  for (const auto& [edge, count] : edges) {
    if (count != 1) continue;
    ++boundary;
    EXPECT_NEAR(cap.positions[3 * edge.first + 2], d, 1e-4);
    EXPECT_NEAR(cap.positions[3 * edge.second + 2], d, 1e-4);
  }
  EXPECT_GT(boundary, 100u);
}

TEST(CranialCut, AWedgeKeepsExactlyTheVerticesAboveBothHalfPlanes) {
  const ssm::test::SimpleMesh sphere = ssm::test::icosphere(5, 70);
  // Nasion ahead at the porions' level, occiput behind and 40 mm below: the back half-plane
  // falls away, so the wedge is wider than 180 degrees.
  const BaseLandmarks landmarks{{45, 0, 0}, {-45, 0, 0}, {0, 65, 0}, {0, -60, -40}};
  ssm::TriangleMesh cap;
  CranialCutReport report;
  ssm::Diagnostics diag;
  ASSERT_EQ(ssm::cranio::cut_to_neurocranium(view_of(sphere), landmarks, &cap, &report, diag),
            Status::kOk);
  EXPECT_NEAR(report.wedge_angle_deg, 180 + std::atan2(40, 60) * 180 / M_PI, 1e-6);
  // Brute force on the input: a vertex is above both half-planes when it is above the front
  // plane (z >= 0) in front of the porion line, or above the back plane behind it.
  auto above = [](double y, double z) {
    return y >= 0 ? z >= -1e-9 : z * 60 - y * 40 >= -1e-6;  // back plane through (0,-60,-40)
  };
  size_t expected = 0;
  for (uint32_t v = 0; v < sphere.vertex_count(); ++v) {
    expected += above(sphere.positions[3 * v + 1], sphere.positions[3 * v + 2]);
  }
  EXPECT_EQ(cap.vertex_count() - report.new_vertices, expected);
  for (size_t v = 0; v < cap.vertex_count(); ++v) {
    EXPECT_TRUE(above(cap.positions[3 * v + 1], cap.positions[3 * v + 2] + 1e-4f)) << v;
  }
}

TEST(CranialCut, AGeneratedSkullAlreadyCutThereKeepsAllOfItself) {
  ssm::cranio::PopulationOptions options;
  options.min_frequency = options.max_frequency = 24;
  ssm::cranio::InstanceParameters parameters;
  ssm::cranio::Instance skull;
  ssm::Diagnostics diag;
  ASSERT_EQ(ssm::cranio::sample_instance_parameters(options, 3, &parameters, diag), Status::kOk);
  ASSERT_EQ(ssm::cranio::generate_instance(options, parameters, &skull, diag), Status::kOk)
      << diag.message();
  BaseLandmarks landmarks;
  for (const auto& landmark : skull.landmarks) {
    if (landmark.name == "porion_left") landmarks.porion_left = landmark.position;
    if (landmark.name == "porion_right") landmarks.porion_right = landmark.position;
    if (landmark.name == "nasion") landmarks.nasion = landmark.position;
    if (landmark.name == "occiput") landmarks.occiput = landmark.position;
  }
  ssm::TriangleMesh cap;
  CranialCutReport report;
  ASSERT_EQ(ssm::cranio::cut_to_neurocranium(skull.mesh.view(), landmarks, &cap, &report, diag),
            Status::kOk)
      << diag.message();
  // The generator's boundary lies on these half-planes to about 0.01 mm: nothing but slivers
  // along it may go.
  EXPECT_GT(report.output_area / report.input_area, 0.9995);
  EXPECT_EQ(report.removed_faces, 0u);
}

TEST(CranialCut, BadLandmarksAreRefusedByName) {
  const ssm::test::SimpleMesh sphere = ssm::test::icosphere(3, 70);
  ssm::TriangleMesh cap;
  CranialCutReport report;
  ssm::Diagnostics diag;
  const BaseLandmarks same_porions{{45, 0, 0}, {45, 0, 0}, {0, 65, 0}, {0, -60, 0}};
  EXPECT_EQ(ssm::cranio::cut_to_neurocranium(view_of(sphere), same_porions, &cap, &report, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("porion_left and porion_right coincide"),
            std::string::npos);
  const BaseLandmarks occiput_ahead{{45, 0, 0}, {-45, 0, 0}, {0, 65, 0}, {0, 80, 0}};
  EXPECT_EQ(ssm::cranio::cut_to_neurocranium(view_of(sphere), occiput_ahead, &cap, &report, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("occiput"), std::string::npos);
  // Landmarks of a head 1000 times larger (metres read as millimetres the other way round):
  // the whole sphere lies below their base.
  const BaseLandmarks far_away{{45, 0, 500}, {-45, 0, 500}, {0, 65, 500}, {0, -60, 500}};
  EXPECT_EQ(ssm::cranio::cut_to_neurocranium(view_of(sphere), far_away, &cap, &report, diag),
            Status::kNotFound);
  EXPECT_NE(std::string(diag.message()).find("same units"), std::string::npos);
  EXPECT_TRUE(cap.positions.empty());
}

}  // namespace
