// Legacy VTK (.vtk) and VTK XML PolyData (.vtp) through read_mesh / write_mesh. Oracles: the
// constants of tests/data/vtk/make_fixtures.py (which writes every encoding with Python's
// struct, base64 and zlib only), values read from the Statismo and cuMIP files by an independent
// Python decoder (quoted below), and write -> read round trips compared bit for bit.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "mesh/mesh_io.h"
#include "mesh/mesh_test_support.h"
#include "model/model_builder.h"

namespace ssm {
namespace {

std::string data(const std::string& relative) {
  return test::source_path("tests/data/" + relative);
}

// The pyramid of make_fixtures.py: a quad base (fan-triangulated) and four triangles.
const float kPyramidPoints[] = {0, 0, 0, 2, 0, 0, 2, 2, 0, 0, 2, 0, 1, 1, 1.5f};
const uint32_t kPyramidTriangles[] = {0, 3, 2, 0, 2, 1, 0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4};
const float kPyramidHeight[] = {0, 0.25f, 0.5f, 0.75f, 1.5f};
const uint8_t kPyramidColors[] = {255, 0, 0, 0, 255, 0, 0, 0, 255, 10, 20, 30, 200, 100, 50};

void expect_pyramid(const TriangleMesh& mesh, const ReadReport& report) {
  ASSERT_EQ(mesh.vertex_count(), 5u);
  ASSERT_EQ(mesh.face_count(), 6u);
  for (size_t i = 0; i < 15; ++i) EXPECT_EQ(mesh.positions[i], kPyramidPoints[i]) << i;
  for (size_t i = 0; i < 18; ++i) EXPECT_EQ(mesh.triangles[i], kPyramidTriangles[i]) << i;
  EXPECT_EQ(report.file_faces, 5u);
  EXPECT_EQ(report.triangulated_polygons, 1u);
  const VertexScalarProperty* height = mesh.find_scalar("height");
  ASSERT_NE(height, nullptr);
  for (size_t i = 0; i < 5; ++i) EXPECT_EQ(height->values[i], kPyramidHeight[i]) << i;
  ASSERT_EQ(mesh.color_channels, 3);
  ASSERT_EQ(mesh.colors.size(), 15u);
  EXPECT_EQ(std::memcmp(mesh.colors.data(), kPyramidColors, 15), 0);
}

TEST(MeshVtk, EveryLegacyEncodingOfThePyramidReadsTheSame) {
  for (const char* name : {"pyramid_ascii.vtk", "pyramid_binary.vtk", "pyramid_double_binary.vtk",
                           "pyramid_v51_ascii.vtk", "pyramid_v51_binary.vtk"}) {
    SCOPED_TRACE(name);
    TriangleMesh mesh;
    Diagnostics diag;
    ReadReport report;
    ASSERT_EQ(read_mesh(data(std::string("vtk/") + name).c_str(), &mesh, diag, {}, &report),
              Status::kOk)
        << diag.message();
    expect_pyramid(mesh, report);
    EXPECT_EQ(report.format, MeshFormat::kVtk);
    EXPECT_EQ(report.binary, std::strstr(name, "binary") != nullptr);
    // The FIELD array "weight" (double, one component) is kept too; cell scalars and normals
    // are read over.
    const VertexScalarProperty* weight = mesh.find_scalar("weight");
    ASSERT_NE(weight, nullptr);
    for (size_t i = 0; i < 5; ++i) EXPECT_EQ(weight->values[i], static_cast<float>(i + 1));
    EXPECT_EQ(mesh.scalars.size(), 2u);
    EXPECT_EQ(report.vtk_skipped_arrays, 2u);
  }
}

TEST(MeshVtk, EveryXmlEncodingOfThePyramidReadsTheSame) {
  const struct {
    const char* name;
    bool binary;
    bool compressed;
  } kFiles[] = {{"pyramid_ascii.vtp", false, false},
                {"pyramid_binary.vtp", true, false},
                {"pyramid_binary_uint64_bigendian.vtp", true, false},
                {"pyramid_appended_raw.vtp", true, false},
                {"pyramid_appended_base64.vtp", true, false},
                {"pyramid_zlib_binary.vtp", true, true},
                {"pyramid_zlib_appended_raw.vtp", true, true},
                {"pyramid_zlib_appended_base64.vtp", true, true}};
  for (const auto& file : kFiles) {
    SCOPED_TRACE(file.name);
    TriangleMesh mesh;
    Diagnostics diag;
    ReadReport report;
    ASSERT_EQ(read_mesh(data(std::string("vtk/") + file.name).c_str(), &mesh, diag, {}, &report),
              Status::kOk)
        << diag.message();
    expect_pyramid(mesh, report);
    EXPECT_EQ(report.format, MeshFormat::kVtp);
    EXPECT_EQ(report.binary, file.binary);
    EXPECT_EQ(report.compressed, file.compressed);
    EXPECT_EQ(mesh.scalars.size(), 1u);  // the Int32 "labels" array is read over
    EXPECT_EQ(report.vtk_skipped_arrays, 1u);
  }
}

TEST(MeshVtk, TriangleStripsAlternateOrientationAndLinesAreCounted) {
  TriangleMesh mesh;
  Diagnostics diag;
  ReadReport report;
  ASSERT_EQ(read_mesh(data("vtk/strip.vtk").c_str(), &mesh, diag, {}, &report), Status::kOk)
      << diag.message();
  const std::vector<uint32_t> expected = {0, 1, 2, 2, 1, 3, 2, 3, 4};
  EXPECT_EQ(mesh.triangles, expected);
  EXPECT_EQ(report.vtk_strip_cells, 1u);
  EXPECT_EQ(report.vtk_line_cells, 2u);
  EXPECT_EQ(report.file_faces, 1u);
}

// Python (struct, big-endian) on VSD001_femur.vtk: POINTS 18934 float, POLYGONS 37864 151456,
// every cell a triangle; points 0, 9999, 18933 and triangles 0, 1, 37863 as printed by
//   struct.unpack('>%df' % (3 * 18934), ...) / struct.unpack('>%di' % 151456, ...)
TEST(MeshVtk, StatismoFemurHasItsCountsAndCoordinates) {
  TriangleMesh mesh;
  Diagnostics diag;
  ReadReport report;
  ASSERT_EQ(read_mesh(data("statismo-femurs/VSD001_femur.vtk").c_str(), &mesh, diag, {}, &report),
            Status::kOk)
      << diag.message();
  EXPECT_EQ(mesh.vertex_count(), 18934u);
  EXPECT_EQ(mesh.face_count(), 37864u);
  EXPECT_TRUE(report.binary);
  EXPECT_EQ(report.triangulated_polygons, 0u);
  const struct {
    size_t vertex;
    float x, y, z;
  } kPoints[] = {{0, 0x1.07f884p+9f, 0x1.d6542cp+8f, -0x1.1742b8p+8f},
                 {9999, 0x1.28735p+9f, 0x1.b8758ep+8f, -0x1.426e5p+5f},
                 {18933, 0x1.3bc8b8p+9f, 0x1.daec94p+8f, 0x1.5b514cp+7f}};
  for (const auto& p : kPoints) {
    EXPECT_EQ(mesh.positions[3 * p.vertex], p.x) << p.vertex;
    EXPECT_EQ(mesh.positions[3 * p.vertex + 1], p.y) << p.vertex;
    EXPECT_EQ(mesh.positions[3 * p.vertex + 2], p.z) << p.vertex;
  }
  const uint32_t first[] = {0, 2, 1, 0, 3, 4};
  for (size_t i = 0; i < 6; ++i) EXPECT_EQ(mesh.triangles[i], first[i]);
  const uint32_t last[] = {18927, 17572, 17602};
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(mesh.triangles[3 * 37863 + i], last[i]);

  ASSERT_EQ(read_mesh(data("statismo-femurs/VSD002_femur.vtk").c_str(), &mesh, diag), Status::kOk)
      << diag.message();
  EXPECT_EQ(mesh.vertex_count(), 18008u);
  EXPECT_EQ(mesh.face_count(), 36012u);
}

TEST(MeshVtk, FemurWrittenAsVtkAndVtpReadsBackBitExactly) {
  TriangleMesh femur;
  Diagnostics diag;
  ASSERT_EQ(read_mesh(data("statismo-femurs/VSD001_femur.vtk").c_str(), &femur, diag), Status::kOk);
  // Add a scalar and colours so that every part of the writers is exercised.
  VertexScalarProperty& distance = femur.scalar("distance to origin");
  femur.colors.resize(3 * femur.vertex_count());
  femur.color_channels = 3;
  for (size_t v = 0; v < femur.vertex_count(); ++v) {
    distance.values[v] = std::sqrt(femur.positions[3 * v] * femur.positions[3 * v] +
                                   femur.positions[3 * v + 1] * femur.positions[3 * v + 1]);
    for (int c = 0; c < 3; ++c) femur.colors[3 * v + c] = static_cast<uint8_t>((v * 7 + c) & 0xff);
  }
  const std::string dir = test::scratch_dir("MeshVtk.FemurRoundTrip");
  for (const char* name : {"femur.vtk", "femur.vtp"}) {
    for (bool ascii : {false, true}) {
      SCOPED_TRACE(std::string(name) + (ascii ? " ascii" : " binary"));
      const std::string path = dir + "/" + name;
      WriteOptions options;
      options.ascii = ascii;
      ASSERT_EQ(write_mesh(path.c_str(), femur, diag, options), Status::kOk) << diag.message();
      TriangleMesh again;
      ReadReport report;
      ASSERT_EQ(read_mesh(path.c_str(), &again, diag, {}, &report), Status::kOk) << diag.message();
      EXPECT_EQ(report.binary, !ascii);
      ASSERT_EQ(again.positions.size(), femur.positions.size());
      EXPECT_EQ(std::memcmp(again.positions.data(), femur.positions.data(),
                            femur.positions.size() * sizeof(float)),
                0);
      EXPECT_EQ(again.triangles, femur.triangles);
      EXPECT_EQ(again.colors, femur.colors);
      ASSERT_EQ(again.scalars.size(), 1u);
      EXPECT_EQ(again.scalars[0].name, "distance to origin");
      EXPECT_EQ(std::memcmp(again.scalars[0].values.data(), distance.values.data(),
                            distance.values.size() * sizeof(float)),
                0);
      // Written again, the bytes are the same: nothing was lost on the way.
      std::string first, second;
      ASSERT_EQ(encode_mesh(path.c_str(), femur, &first, diag, options), Status::kOk);
      ASSERT_EQ(encode_mesh(path.c_str(), again, &second, diag, options), Status::kOk);
      EXPECT_EQ(first, second);
    }
  }
}

TEST(MeshVtk, BinaryLegacyWriterMatchesStatismosOwnBytes) {
  // VTK wrote VSD001 as BINARY 3.0 with POINTS and POLYGONS only; our writer's layout is the
  // same, so re-encoding it gives the file back except for the title line.
  TriangleMesh femur;
  Diagnostics diag;
  const std::string path = data("statismo-femurs/VSD001_femur.vtk");
  ASSERT_EQ(read_mesh(path.c_str(), &femur, diag), Status::kOk);
  std::string ours;
  ASSERT_EQ(encode_mesh("x.vtk", femur, &ours, diag), Status::kOk);
  std::string theirs = test::read_bytes(path);
  const std::string their_title = "\nvtk output\n";
  const std::string our_title = "\nssmkit\n";
  ASSERT_NE(theirs.find(their_title), std::string::npos);
  theirs.replace(theirs.find(their_title), their_title.size(), our_title);
  EXPECT_EQ(ours.size(), theirs.size());
  EXPECT_TRUE(ours == theirs);
}

// Statismo's hands are LINES polydata (outlines): point sets of 1,590 corresponded points.
TEST(MeshVtk, StatismoHandsLoadAsPointSetsAndBuildAPointDistributionModel) {
  std::vector<Eigen::Matrix3Xd> shapes;
  for (int i = 0; i <= 16; ++i) {
    const std::string path = data("statismo-hands/hand-" + std::to_string(i) + ".vtk");
    SCOPED_TRACE(path);
    TriangleMesh hand;
    Diagnostics diag;
    ReadReport report;
    ASSERT_EQ(read_mesh(path.c_str(), &hand, diag), Status::kMalformed);
    EXPECT_NE(std::string(diag.message()).find("1590 LINES"), std::string::npos) << diag.message();
    ReadOptions options;
    options.allow_point_cloud = true;
    ASSERT_EQ(read_mesh(path.c_str(), &hand, diag, options, &report), Status::kOk)
        << diag.message();
    EXPECT_EQ(hand.vertex_count(), 1590u);
    EXPECT_EQ(hand.face_count(), 0u);
    EXPECT_EQ(report.vtk_line_cells, 1590u);
    EXPECT_EQ(report.vtk_skipped_arrays, 1u);  // COLOR_SCALARS with one component
    Eigen::Matrix3Xd shape(3, 1590);
    for (size_t v = 0; v < 1590; ++v) {
      for (int a = 0; a < 3; ++a)
        shape(a, static_cast<Eigen::Index>(v)) = hand.positions[3 * v + a];
    }
    EXPECT_EQ(shape.row(2).cwiseAbs().maxCoeff(), 0.0);  // 2-D outlines
    shapes.push_back(shape);
    if (i == 7) {
      // Python: struct.unpack('>4770f', ...) of hand-7.vtk, points 0 and 1589.
      EXPECT_EQ(hand.positions[0], 266.259521484375f);
      EXPECT_EQ(hand.positions[1], 37.94678497314453f);
      EXPECT_EQ(hand.positions[3 * 1589], 247.95851135253906f);
      EXPECT_EQ(hand.positions[3 * 1589 + 1], 283.8934326171875f);
    }
  }
  TriangleMesh part;
  Diagnostics diag;
  ReadOptions options;
  options.allow_point_cloud = true;
  ReadReport report;
  ASSERT_EQ(
      read_mesh(data("statismo-hands/hand-0-part.vtk").c_str(), &part, diag, options, &report),
      Status::kOk)
      << diag.message();
  EXPECT_EQ(part.vertex_count(), 1384u);
  EXPECT_EQ(report.vtk_line_cells, 1383u);

  // 17 corresponded outlines: similarity GPA + PCA give 16 modes of non-zero variance.
  model::BuildOptions build;
  model::ModelContents contents;
  model::BuildReport build_report;
  ASSERT_EQ(model::build_model(shapes, {}, build, &contents, &build_report, diag), Status::kOk)
      << diag.message();
  EXPECT_EQ(build_report.rank, 16u);
  EXPECT_EQ(build_report.modes, 16u);
}

// Python: base64 + zlib on the appended data of InitialLandmarks.vtp (header [1, 32768, 48, 59],
// twelve little-endian float32).
TEST(MeshVtk, NewbornVaultLandmarksMatchAnIndependentDecode) {
  TriangleMesh landmarks;
  Diagnostics diag;
  ReadOptions options;
  options.allow_point_cloud = true;
  ReadReport report;
  ASSERT_EQ(read_mesh(data("infant-newborn-vault/InitialLandmarks.vtp").c_str(), &landmarks, diag,
                      options, &report),
            Status::kOk)
      << diag.message();
  EXPECT_TRUE(report.compressed);
  const float expected[12] = {-0x1.39094cp-1f, 0x1.5d5d9p+5f,   -0x1.505a6cp+4f, 0x1.753582p+1f,
                              0x1.8958c2p+0f,  -0x1.ed5866p+4f, -0x1.78d3fap+1f, 0x1.221bdcp+0f,
                              -0x1.ed76bcp+4f, 0x1.7f0852p-1f,  -0x1.e8d62cp+4f, -0x1.9507aep+5f};
  ASSERT_EQ(landmarks.positions.size(), 12u);
  for (size_t i = 0; i < 12; ++i) EXPECT_EQ(landmarks.positions[i], expected[i]) << i;
  // Without allow_point_cloud a file of points and no cells is an empty mesh.
  EXPECT_EQ(read_mesh(data("infant-newborn-vault/InitialLandmarks.vtp").c_str(), &landmarks, diag),
            Status::kMalformed);
}

TEST(MeshVtk, FormatNamesAndExtensions) {
  EXPECT_EQ(mesh_format_from_path("a/b.VTK"), MeshFormat::kVtk);
  EXPECT_EQ(mesh_format_from_path("b.vtp"), MeshFormat::kVtp);
  EXPECT_STREQ(mesh_format_name(MeshFormat::kVtk), "vtk");
  EXPECT_STREQ(mesh_format_name(MeshFormat::kVtp), "vtp");
  Diagnostics diag;
  TriangleMesh mesh;
  EXPECT_EQ(read_mesh("x.vtu", &mesh, diag), Status::kUnsupported);
  EXPECT_NE(std::string(diag.message()).find(".vtk or .vtp"), std::string::npos);
}

}  // namespace
}  // namespace ssm
