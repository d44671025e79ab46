// The reconstruction protocol of Sec. 6.3 (src/reconstruction/defect_study.h) on synthetic
// faces whose answers are known: a mirror-symmetric height field with a nose below its middle
// (the regions by brute force over their definitions), and a population that varies along one
// smooth mode under random rigid motions, so that a left-out face lies in the span of the
// others' model: its removed regions must be reconstructed far closer than the mean shape.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "reconstruction/defect_study.h"

namespace ssm::reconstruction {
namespace {

constexpr int kColumns = 31, kRows = 41;   // grid over x in [-60, 60], y in [-80, 80]
constexpr double kNoseX = 0, kNoseY = -8;  // on the grid, below the middle

struct Face {
  Eigen::Matrix3Xd points;
  std::vector<uint32_t> triangles;
};

// z = a dome + a nose bump + `mode` x a broad bump (the population's one mode).
Face make_face(double mode) {
  Face face;
  face.points.resize(3, kColumns * kRows);
  for (int j = 0; j < kRows; ++j) {
    for (int i = 0; i < kColumns; ++i) {
      const double x = -60 + 120.0 * i / (kColumns - 1), y = -80 + 160.0 * j / (kRows - 1);
      const double nose_r2 = (x - kNoseX) * (x - kNoseX) + (y - kNoseY) * (y - kNoseY);
      const double z = 30 * (1 - (x / 70) * (x / 70) - (y / 90) * (y / 90)) +
                       20 * std::exp(-nose_r2 / (2 * 8.0 * 8.0)) +
                       mode * 8 * std::exp(-(x * x + (y + 20) * (y + 20)) / (2 * 35.0 * 35.0));
      face.points.col(j * kColumns + i) = Eigen::Vector3d(x, y, z);
    }
  }
  for (int j = 0; j + 1 < kRows; ++j) {
    for (int i = 0; i + 1 < kColumns; ++i) {
      const uint32_t a = j * kColumns + i, b = a + 1, c = a + kColumns, d = c + 1;
      face.triangles.insert(face.triangles.end(), {a, b, d, a, d, c});
    }
  }
  return face;
}

// The index of the grid vertex nearest to (x, y) on the grid.
Eigen::Index grid_vertex(const Face& face, double x, double y) {
  Eigen::Index best = 0;
  (face.points.topRows(2).colwise() - Eigen::Vector2d(x, y))
      .colwise()
      .squaredNorm()
      .minCoeff(&best);
  return best;
}

TEST(FaceRegions, MatchTheirDefinitionsOnASymmetricFace) {
  const Face face = make_face(0);
  FaceRegions regions;
  Diagnostics diag;
  ASSERT_EQ(find_face_regions(face.points, face.triangles, &regions, diag), Status::kOk)
      << diag.message();
  ASSERT_EQ(regions.masks.size(), static_cast<size_t>(kDefectRegionCount));
  // forward is +z (rim to centroid), lateral +x (the mirror axis), vertical +y (away from the
  // end nearer the nose, y = -80). The nose tip is the top of the bump; the chin lies on the
  // bottom row within the central strip; the cheek is the vertex nearest to tip + 45 mm x.
  const uint32_t chin = regions.anchors[0], tip = regions.anchors[1], cheek = regions.anchors[2];
  EXPECT_EQ(tip, grid_vertex(face, kNoseX, kNoseY));
  EXPECT_EQ(face.points(1, chin), -80.0);
  EXPECT_LT(std::fabs(face.points(0, chin)), kStripHalfWidthMm);
  const Eigen::Vector3d cheek_point = face.points.col(tip) + Eigen::Vector3d(kCheekOffsetMm, 0, 0);
  Eigen::Index nearest = 0;
  (face.points.colwise() - cheek_point).colwise().squaredNorm().minCoeff(&nearest);
  EXPECT_EQ(cheek, nearest);
  // Each mask is exactly the vertices within 25 mm of its anchor (brute force).
  for (int r = 0; r < kDefectRegionCount; ++r) {
    SCOPED_TRACE(kDefectRegionNames[r]);
    size_t inside = 0;
    for (Eigen::Index i = 0; i < face.points.cols(); ++i) {
      const bool near =
          (face.points.col(i) - face.points.col(regions.anchors[r])).norm() < kRegionRadiusMm;
      ASSERT_EQ(regions.masks[r][i] != 0, near) << i;
      inside += near;
    }
    EXPECT_GT(inside, 10u);
  }
  // The face is mirror-symmetric about x = 0 (the grid maps onto itself), not about y.
  EXPECT_LT(regions.lateral_mirror_error_mm, 1e-9);
  EXPECT_GT(regions.vertical_mirror_error_mm, 0.1);  // only the nose breaks it
  EXPECT_NEAR(regions.face_height_mm, 160.0, 1.0);
  EXPECT_NEAR(regions.chin_to_tip_mm, (face.points.col(chin) - face.points.col(tip)).norm(), 1e-9);
}

TEST(FaceRegions, AClosedSurfaceHasNoFaceRegions) {
  // A tetrahedron: every edge shared by two triangles, so no rim.
  Eigen::Matrix3Xd points(3, 4);
  points << 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1;
  const std::vector<uint32_t> triangles = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  FaceRegions regions;
  Diagnostics diag;
  EXPECT_EQ(find_face_regions(points, triangles, &regions, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("no boundary"), std::string::npos);
}

TEST(DefectStudy, ReconstructsFacesInTheSpanOfTheOthers) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> angle(-0.2, 0.2), shift(-20, 20);
  const double modes[] = {-1.5, -0.8, -0.2, 0.5, 1.1, 1.7};
  std::vector<Eigen::Matrix3Xd> shapes;
  std::vector<std::string> names;
  std::vector<uint32_t> triangles;
  for (double mode : modes) {
    Face face = make_face(mode);
    triangles = face.triangles;
    const Eigen::Matrix3d rotation = (Eigen::AngleAxisd(angle(rng), Eigen::Vector3d::UnitZ()) *
                                      Eigen::AngleAxisd(angle(rng), Eigen::Vector3d::UnitX()))
                                         .toRotationMatrix();
    const Eigen::Vector3d translation(shift(rng), shift(rng), shift(rng));
    shapes.push_back((rotation * face.points).colwise() + translation);
    names.push_back("face" + std::to_string(shapes.size()));
  }
  Diagnostics diag;
  FaceRegions regions;
  ASSERT_EQ(population_face_regions(shapes, triangles, &regions, diag), Status::kOk)
      << diag.message();
  DefectStudyOptions options;
  options.left_out = 3;
  DefectStudyResult result;
  ASSERT_EQ(defect_study(shapes, triangles, names, regions, options, &result, diag), Status::kOk)
      << diag.message();
  ASSERT_EQ(result.fit.size(), static_cast<size_t>(kDefectRegionCount));
  for (int r = 0; r < kDefectRegionCount; ++r) {
    SCOPED_TRACE(kDefectRegionNames[r]);
    ASSERT_EQ(result.fit[r].size(), 3u);
    double fit = 0, base = 0;
    for (size_t s = 0; s < 3; ++s) {
      const RegionReconstruction& f = result.fit[r][s];
      EXPECT_GT(f.distance.sample_count, 10u);
      EXPECT_GE(f.distance.max, f.distance.mean);
      fit += f.distance.mean;
      base += result.baseline[r][s].distance.mean;
    }
    std::printf("%s: reconstruction %.3f mm, mean shape %.3f mm (mean over 3 left out)\n",
                kDefectRegionNames[r], fit / 3, base / 3);
    EXPECT_GT(base / 3, 0.5);     // the faces differ where the regions are
    EXPECT_LT(fit, 0.25 * base);  // the left-out face lies in the span of the others' model
  }
}

TEST(DefectStudy, BadInputIsRefused) {
  const Face face = make_face(0);
  std::vector<Eigen::Matrix3Xd> shapes(3, face.points);
  std::vector<std::string> names = {"a", "b", "c"};
  FaceRegions regions;
  Diagnostics diag;
  ASSERT_EQ(find_face_regions(face.points, face.triangles, &regions, diag), Status::kOk);
  DefectStudyResult result;
  EXPECT_EQ(defect_study(shapes, face.triangles, names, regions, {}, &result, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("at least 4"), std::string::npos) << diag.message();
  shapes.push_back(face.points.leftCols(10));
  names.push_back("d");
  EXPECT_EQ(defect_study(shapes, face.triangles, names, regions, {}, &result, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("d has 10 vertices"), std::string::npos)
      << diag.message();
}

}  // namespace
}  // namespace ssm::reconstruction
