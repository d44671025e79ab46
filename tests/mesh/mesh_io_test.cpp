// read_mesh / write_mesh: round trips through every format, colours and scalars through PLY,
// atomic writes, polygon triangulation, read errors, and silence of OpenMesh's diagnostics.
#include "mesh/mesh_io.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "mesh/mesh_test_support.h"
#include "mesh/topology.h"

namespace ssm {
namespace {

using test::list_dir;
using test::make_tetrahedron;
using test::make_torus;
using test::read_bytes;
using test::scratch_dir;
using test::write_bytes;

struct Case {
  const char* file;
  WriteOptions options;
  bool binary;
};

std::vector<Case> format_cases() {
  WriteOptions binary;
  WriteOptions ascii;
  ascii.ascii = true;
  WriteOptions big;
  big.big_endian = true;
  return {{"mesh_le.ply", binary, true}, {"mesh_be.ply", big, true},   {"mesh_a.ply", ascii, false},
          {"mesh.obj", binary, false},   {"mesh_b.stl", binary, true}, {"mesh_a.stl", ascii, false},
          {"mesh.off", binary, false}};
}

// A triangle as its three corner coordinates: STL stores no shared vertices, so it is compared
// by geometry, not by index.
using Corners = std::array<float, 9>;
std::vector<Corners> corner_list(const TriangleMesh& mesh) {
  std::vector<Corners> out;
  for (size_t f = 0; f < mesh.face_count(); ++f) {
    Corners c;
    for (int k = 0; k < 3; ++k) {
      std::memcpy(&c[3 * k], &mesh.positions[3 * size_t{mesh.triangles[3 * f + k]}],
                  3 * sizeof(float));
    }
    out.push_back(c);
  }
  return out;
}

TEST(MeshIo, RoundTripEveryFormatExactly) {
  const std::string dir = scratch_dir("MeshIo.RoundTrip");
  const TriangleMesh original = make_torus(16, 9, 2.0f, 0.7f);  // irrational float coordinates
  for (const Case& c : format_cases()) {
    SCOPED_TRACE(c.file);
    const std::string path = dir + "/" + c.file;
    Diagnostics diag;
    ASSERT_EQ(write_mesh(path.c_str(), original, diag, c.options), Status::kOk) << diag.message();
    TriangleMesh back;
    ReadReport report;
    ASSERT_EQ(read_mesh(path.c_str(), &back, diag, {}, &report), Status::kOk) << diag.message();
    EXPECT_EQ(report.binary, c.binary);
    EXPECT_EQ(report.format, mesh_format_from_path(c.file));
    ASSERT_EQ(back.vertex_count(), original.vertex_count());
    ASSERT_EQ(back.face_count(), original.face_count());
    if (report.format == MeshFormat::kStl) {
      EXPECT_EQ(corner_list(back), corner_list(original));  // bit-exact floats, same order
    } else {
      EXPECT_EQ(back.positions, original.positions);  // bit-exact floats
      EXPECT_EQ(back.triangles, original.triangles);
    }
    EXPECT_FALSE(back.has_colors());
    EXPECT_TRUE(back.scalars.empty());
  }
  EXPECT_EQ(list_dir(dir).size(), format_cases().size());  // no temporary files left behind
}

TEST(MeshIo, BinaryPlyEndiannessIsWhatWasAskedFor) {
  const std::string dir = scratch_dir("MeshIo.Endianness");
  Diagnostics diag;
  WriteOptions big;
  big.big_endian = true;
  ASSERT_EQ(write_mesh((dir + "/be.ply").c_str(), make_tetrahedron(), diag, big), Status::kOk);
  ASSERT_EQ(write_mesh((dir + "/le.ply").c_str(), make_tetrahedron(), diag), Status::kOk);
  EXPECT_NE(read_bytes(dir + "/be.ply").find("format binary_big_endian 1.0"), std::string::npos);
  EXPECT_NE(read_bytes(dir + "/le.ply").find("format binary_little_endian 1.0"), std::string::npos);
}

TriangleMesh colored_mesh(int channels) {
  TriangleMesh mesh = make_torus(6, 5);
  mesh.color_channels = channels;
  for (size_t v = 0; v < mesh.vertex_count(); ++v) {
    for (int c = 0; c < channels; ++c) {
      mesh.colors.push_back(static_cast<uint8_t>((37 * v + 91 * c) % 256));
    }
  }
  mesh.scalar("distance");
  mesh.scalar("curvature");  // invalidates references to "distance": look both up again
  VertexScalarProperty& distance = mesh.scalar("distance");
  VertexScalarProperty& other = mesh.scalar("curvature");
  for (size_t v = 0; v < mesh.vertex_count(); ++v) {
    distance.values[v] = -1.5f + 0.123456789f * static_cast<float>(v);
    other.values[v] = v % 2 == 0 ? 1e-30f : -3.4e37f;
  }
  return mesh;
}

TEST(MeshIo, ColorsAndScalarsRoundTripThroughPly) {
  const std::string dir = scratch_dir("MeshIo.ColorsScalars");
  for (int channels : {3, 4}) {
    for (bool ascii : {false, true}) {
      SCOPED_TRACE(std::to_string(channels) + (ascii ? " ascii" : " binary"));
      const TriangleMesh original = colored_mesh(channels);
      const std::string path = dir + "/colored.ply";
      WriteOptions options;
      options.ascii = ascii;
      Diagnostics diag;
      ASSERT_EQ(write_mesh(path.c_str(), original, diag, options), Status::kOk) << diag.message();
      TriangleMesh back;
      ASSERT_EQ(read_mesh(path.c_str(), &back, diag), Status::kOk) << diag.message();
      EXPECT_EQ(back.positions, original.positions);
      EXPECT_EQ(back.color_channels, channels);
      EXPECT_EQ(back.colors, original.colors);
      ASSERT_EQ(back.scalars.size(), 2u);
      for (const VertexScalarProperty& scalar : original.scalars) {
        const VertexScalarProperty* read = back.find_scalar(scalar.name);
        ASSERT_NE(read, nullptr) << scalar.name;
        EXPECT_EQ(read->values, scalar.values) << scalar.name;  // bit-exact
      }
    }
  }
}

TEST(MeshIo, ColorsAndScalarsAreOnlyWrittenToPly) {
  const std::string dir = scratch_dir("MeshIo.PlyOnly");
  Diagnostics diag;
  const std::string path = dir + "/colored.off";
  ASSERT_EQ(write_mesh(path.c_str(), colored_mesh(3), diag), Status::kOk) << diag.message();
  TriangleMesh back;
  ASSERT_EQ(read_mesh(path.c_str(), &back, diag), Status::kOk) << diag.message();
  EXPECT_FALSE(back.has_colors());
  EXPECT_TRUE(back.scalars.empty());
}

TEST(MeshIo, PolygonsAreFanTriangulated) {
  Diagnostics diag;
  TriangleMesh cube;
  ReadReport report;
  const std::string path = test::source_path("tests/data/meshes/cube_quads.obj");
  ASSERT_EQ(read_mesh(path.c_str(), &cube, diag, {}, &report), Status::kOk) << diag.message();
  EXPECT_EQ(report.file_faces, 6u);
  EXPECT_EQ(report.triangulated_polygons, 6u);
  EXPECT_EQ(cube.face_count(), 12u);
  EXPECT_DOUBLE_EQ(surface_area(cube.view()), 6.0);
  TopologyReport topo;
  ASSERT_EQ(compute_topology(cube.view(), &topo, diag), Status::kOk);
  EXPECT_EQ(topo.euler_characteristic, 2);
  EXPECT_TRUE(topo.closed());
  // Fan of the first quad "f 1 2 3 4": (0 1 2), (0 2 3).
  EXPECT_EQ(std::vector<uint32_t>(cube.triangles.begin(), cube.triangles.begin() + 6),
            (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
}

TEST(MeshIo, ReadsShippedMeshesWithColoursAndScalars) {
  Diagnostics diag;
  TriangleMesh mesh;
  const std::string path = test::source_path("tests/data/meshes/square_distance.ply");
  ASSERT_EQ(read_mesh(path.c_str(), &mesh, diag), Status::kOk) << diag.message();
  EXPECT_EQ(mesh.vertex_count(), 4u);
  EXPECT_EQ(mesh.face_count(), 2u);
  EXPECT_EQ(mesh.color_channels, 3);
  EXPECT_EQ(std::vector<uint8_t>(mesh.colors.begin(), mesh.colors.begin() + 3),
            (std::vector<uint8_t>{255, 0, 0}));
  const VertexScalarProperty* distance = mesh.find_scalar("distance");
  ASSERT_NE(distance, nullptr);
  EXPECT_EQ(distance->values, (std::vector<float>{0.0f, 0.5f, -1.25f, 2.0f}));

  ASSERT_EQ(read_mesh(test::source_path("tests/data/meshes/tetrahedron.off").c_str(), &mesh, diag),
            Status::kOk)
      << diag.message();
  EXPECT_EQ(mesh.vertex_count(), 4u);
  EXPECT_EQ(mesh.face_count(), 4u);
}

TEST(MeshIo, ExtensionChoosesTheFormatCaseInsensitively) {
  EXPECT_EQ(mesh_format_from_path("a/b/Femur.PLY"), MeshFormat::kPly);
  EXPECT_EQ(mesh_format_from_path("x.Obj"), MeshFormat::kObj);
  EXPECT_EQ(mesh_format_from_path("x.stl"), MeshFormat::kStl);
  EXPECT_EQ(mesh_format_from_path("x.off"), MeshFormat::kOff);
  EXPECT_EQ(mesh_format_from_path("x.Vtk"), MeshFormat::kVtk);
  EXPECT_EQ(mesh_format_from_path("x.vtp"), MeshFormat::kVtp);
  EXPECT_EQ(mesh_format_from_path("x.vtu"), MeshFormat::kUnknown);
  EXPECT_EQ(mesh_format_from_path("ply"), MeshFormat::kUnknown);

  const std::string dir = scratch_dir("MeshIo.Extension");
  Diagnostics diag;
  EXPECT_EQ(write_mesh((dir + "/mesh.vtu").c_str(), make_tetrahedron(), diag),
            Status::kUnsupported);
  EXPECT_NE(std::string(diag.message()).find("mesh.vtu"), std::string::npos);
  ASSERT_EQ(write_mesh((dir + "/UPPER.OFF").c_str(), make_tetrahedron(), diag), Status::kOk);
  TriangleMesh back;
  EXPECT_EQ(read_mesh((dir + "/UPPER.OFF").c_str(), &back, diag), Status::kOk) << diag.message();
  EXPECT_EQ(list_dir(dir), (std::vector<std::string>{"UPPER.OFF"}));
}

TEST(MeshIo, ReadErrorsNameTheFile) {
  const std::string dir = scratch_dir("MeshIo.ReadErrors");
  Diagnostics diag;
  TriangleMesh mesh = make_tetrahedron();
  EXPECT_EQ(read_mesh((dir + "/missing.ply").c_str(), &mesh, diag), Status::kIo);
  EXPECT_NE(std::string(diag.message()).find("missing.ply"), std::string::npos);
  EXPECT_EQ(mesh.vertex_count(), 0u);  // cleared on failure

  std::filesystem::create_directory(dir + "/folder.off");
  EXPECT_EQ(read_mesh((dir + "/folder.off").c_str(), &mesh, diag), Status::kIo);
  EXPECT_NE(std::string(diag.message()).find("directory"), std::string::npos) << diag.message();

  write_bytes(dir + "/mesh.xyz", "1 2 3\n");
  EXPECT_EQ(read_mesh((dir + "/mesh.xyz").c_str(), &mesh, diag), Status::kUnsupported);
  EXPECT_EQ(read_mesh(nullptr, &mesh, diag), Status::kNullArgument);
  EXPECT_EQ(read_mesh("x.ply", nullptr, diag), Status::kNullArgument);
}

std::string pack_vertex(float x, float y, float z, uint8_t quality, double distance) {
  std::string out(4 * 3 + 1 + 8, '\0');
  const float xyz[3] = {x, y, z};
  std::memcpy(&out[0], xyz, sizeof xyz);  // the test machine is little endian, like the file
  out[12] = static_cast<char>(quality);
  std::memcpy(&out[13], &distance, sizeof distance);
  return out;
}

std::string ply_with_custom(const std::string& newline, const std::string& before_end) {
  std::string header = "ply" + newline + "format binary_little_endian 1.0" + newline +
                       "element vertex 3" + newline + "property float x" + newline +
                       "property float y" + newline + "property float z" + newline +
                       "property uchar quality" + newline + "property double distance" + newline +
                       "element face 1" + newline + "property list uchar int vertex_index" +
                       newline + before_end + "end_header" + newline;
  std::string body = pack_vertex(0, 0, 0, 200, 0.5) + pack_vertex(1, 0, 0, 100, 1.5) +
                     pack_vertex(0, 1, 0, 50, 2.5);
  const int32_t face[3] = {0, 1, 2};
  body += '\3';
  body.append(reinterpret_cast<const char*>(face), sizeof face);
  return header + body;
}

TEST(MeshIo, PlyVariantsThatOpenMeshReadsCorrectly) {
  const std::string dir = scratch_dir("MeshIo.PlyVariants");
  // CRLF header with a comment right before end_header, "vertex_index", a double custom
  // property (kept as float) and a uchar one (not a scalar we keep).
  const std::string path = dir + "/crlf.ply";
  write_bytes(path, ply_with_custom("\r\n", "comment made by a test\r\n"));
  Diagnostics diag;
  TriangleMesh mesh;
  ASSERT_EQ(read_mesh(path.c_str(), &mesh, diag), Status::kOk) << diag.message();
  EXPECT_EQ(mesh.positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0}));
  ASSERT_EQ(mesh.scalars.size(), 1u);
  EXPECT_EQ(mesh.scalars[0].name, "distance");
  EXPECT_EQ(mesh.scalars[0].values, (std::vector<float>{0.5f, 1.5f, 2.5f}));
}

TEST(MeshIo, PlyVariantsThatOpenMeshWouldMisreadAreRefusedOrSkipped) {
  const std::string dir = scratch_dir("MeshIo.PlyMisread");
  Diagnostics diag;
  TriangleMesh mesh;
  // LF header with a comment right before end_header: OpenMesh starts the binary data one byte
  // late (tested), so this is refused rather than read as garbage.
  const std::string shifted = dir + "/comment_lf.ply";
  write_bytes(shifted, ply_with_custom("\n", "comment made by a test\n"));
  EXPECT_EQ(read_mesh(shifted.c_str(), &mesh, diag), Status::kUnsupported);
  EXPECT_NE(std::string(diag.message()).find("end_header"), std::string::npos) << diag.message();

  // Ascii with a uchar custom property: OpenMesh would read it as one character, so custom
  // properties are skipped (and reported), the geometry is still right.
  const std::string ascii = dir + "/ascii_uchar.ply";
  write_bytes(ascii,
              "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\nproperty uchar quality\nproperty float distance\n"
              "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
              "0 0 0 200 0.5\n1 0 0 100 1.5\n0 1 0 50 2.5\n3 0 1 2\n");
  ReadReport report;
  ASSERT_EQ(read_mesh(ascii.c_str(), &mesh, diag, {}, &report), Status::kOk) << diag.message();
  EXPECT_EQ(mesh.positions, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0}));
  EXPECT_TRUE(mesh.scalars.empty());
  EXPECT_EQ(report.skipped_scalar_properties, 1u);
}

TEST(MeshIo, ObjRelativeAndSlashedIndices) {
  const std::string dir = scratch_dir("MeshIo.ObjIndices");
  const std::string path = dir + "/rel.obj";
  write_bytes(path,
              "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvn 0 0 1\n"
              "f -4 -2 -3\nf 1/1/1 2/1/1 4/1/1\nf 1//1 4//1 3//1\nf 2 3 4\n");
  Diagnostics diag;
  TriangleMesh mesh;
  ASSERT_EQ(read_mesh(path.c_str(), &mesh, diag), Status::kOk) << diag.message();
  EXPECT_EQ(mesh.triangles, (std::vector<uint32_t>{0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}));
}

// ---------------------------------------------------------------------------- atomic writes

TEST(MeshIoAtomicWrite, TargetThatIsADirectoryIsLeftAlone) {
  const std::string dir = scratch_dir("MeshIoAtomicWrite.Directory");
  std::filesystem::create_directory(dir + "/target.ply");
  write_bytes(dir + "/target.ply/inside", "keep");
  Diagnostics diag;
  EXPECT_EQ(write_mesh((dir + "/target.ply").c_str(), make_tetrahedron(), diag), Status::kIo);
  EXPECT_NE(std::string(diag.message()).find("target.ply"), std::string::npos);
  EXPECT_TRUE(std::filesystem::is_directory(dir + "/target.ply"));
  EXPECT_EQ(read_bytes(dir + "/target.ply/inside"), "keep");
  EXPECT_EQ(list_dir(dir), (std::vector<std::string>{"target.ply"}));  // no temporary file
}

TEST(MeshIoAtomicWrite, UnwritableLocationsFailCleanly) {
  Diagnostics diag;
  const std::string dir = scratch_dir("MeshIoAtomicWrite.Unwritable");
  EXPECT_EQ(write_mesh((dir + "/no/such/dir/mesh.ply").c_str(), make_tetrahedron(), diag),
            Status::kIo);
  EXPECT_NE(std::string(diag.message()).find("mesh.ply"), std::string::npos);
  // /proc refuses new files even for root, unlike a chmod-ed folder.
  EXPECT_EQ(write_mesh("/proc/ssmkit_mesh_io_test.ply", make_tetrahedron(), diag), Status::kIo);
  EXPECT_NE(std::string(diag.message()).find("temporary"), std::string::npos) << diag.message();
  EXPECT_TRUE(list_dir(dir).empty());
}

TEST(MeshIoAtomicWrite, FailureWhileWritingKeepsTheOldFile) {
  // A child process limits its file size (RLIMIT_FSIZE) so that write() fails halfway through
  // the temporary file; the old target must survive byte for byte and no temporary may remain.
  const std::string dir = scratch_dir("MeshIoAtomicWrite.Midway");
  const std::string target = dir + "/mesh.ply";
  const std::string old_bytes(100000, 'x');
  write_bytes(target, old_bytes);
  const TriangleMesh big = make_torus(200, 100);  // ~240 KB as binary PLY

  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    signal(SIGXFSZ, SIG_IGN);  // get EFBIG from write() instead of being killed
    struct rlimit limit = {50000, 50000};
    setrlimit(RLIMIT_FSIZE, &limit);
    Diagnostics diag;
    const Status status = write_mesh(target.c_str(), big, diag);
    const bool names_problem = std::strstr(diag.message(), "write failed") != nullptr;
    _exit(status == Status::kIo && names_problem ? 0 : 1);
  }
  int wait_status = 0;
  ASSERT_EQ(waitpid(child, &wait_status, 0), child);
  ASSERT_TRUE(WIFEXITED(wait_status));
  EXPECT_EQ(WEXITSTATUS(wait_status), 0) << "write_mesh did not report the failed write";
  EXPECT_EQ(read_bytes(target), old_bytes);
  EXPECT_EQ(list_dir(dir), (std::vector<std::string>{"mesh.ply"}));

  // Without the limit the same write replaces the file.
  Diagnostics diag;
  ASSERT_EQ(write_mesh(target.c_str(), big, diag), Status::kOk) << diag.message();
  TriangleMesh back;
  ASSERT_EQ(read_mesh(target.c_str(), &back, diag), Status::kOk) << diag.message();
  EXPECT_EQ(back.positions, big.positions);
  EXPECT_EQ(list_dir(dir), (std::vector<std::string>{"mesh.ply"}));
}

TEST(MeshIoAtomicWrite, InvalidMeshIsRefusedBeforeTouchingTheTarget) {
  const std::string dir = scratch_dir("MeshIoAtomicWrite.Invalid");
  const std::string target = dir + "/mesh.stl";
  write_bytes(target, "old");
  TriangleMesh bad = make_tetrahedron();
  bad.positions[4] = std::numeric_limits<float>::quiet_NaN();
  Diagnostics diag;
  EXPECT_EQ(write_mesh(target.c_str(), bad, diag), Status::kNonFinite);
  EXPECT_NE(std::string(diag.message()).find("mesh.stl"), std::string::npos);
  EXPECT_NE(std::string(diag.message()).find("vertex 1"), std::string::npos) << diag.message();
  EXPECT_EQ(write_mesh(target.c_str(), TriangleMesh{}, diag), Status::kMalformed);
  EXPECT_EQ(read_bytes(target), "old");
  EXPECT_EQ(list_dir(dir), (std::vector<std::string>{"mesh.stl"}));
}

TEST(MeshIoAtomicWrite, ReplacedFileKeepsItsMode) {
  const std::string dir = scratch_dir("MeshIoAtomicWrite.Mode");
  const std::string target = dir + "/mesh.off";
  write_bytes(target, "old");
  std::filesystem::permissions(target, std::filesystem::perms(0640));
  Diagnostics diag;
  ASSERT_EQ(write_mesh(target.c_str(), make_tetrahedron(), diag), Status::kOk);
  EXPECT_EQ(std::filesystem::status(target).permissions(), std::filesystem::perms(0640));
  ASSERT_EQ(write_mesh((dir + "/new.off").c_str(), make_tetrahedron(), diag), Status::kOk);
  EXPECT_EQ(std::filesystem::status(dir + "/new.off").permissions(), std::filesystem::perms(0644));
}

// ------------------------------------------------------------------------------- quietness

TEST(MeshIo, OpenMeshPrintsNothingOnBadInput) {
  // These made OpenMesh print to std::cerr (or loop) before its output was captured.
  const char* files[] = {"no_end_header.ply", "garbage.ply",   "truncated_binary.ply",
                         "wrong_count.ply",   "bad_token.off", "nan_ascii.off"};
  for (const char* name : files) {
    const std::string path = test::source_path(std::string("tests/data/malformed/") + name);
    testing::internal::CaptureStdout();
    testing::internal::CaptureStderr();
    Diagnostics diag;
    TriangleMesh mesh;
    const Status status = read_mesh(path.c_str(), &mesh, diag);
    const std::string out = testing::internal::GetCapturedStdout();
    const std::string err = testing::internal::GetCapturedStderr();
    EXPECT_NE(status, Status::kOk) << name;
    EXPECT_EQ(out, "") << name;
    EXPECT_EQ(err, "") << name;
  }
  // Writers log too ("[OBJWriter] : write file").
  const std::string dir = scratch_dir("MeshIo.Quiet");
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  Diagnostics diag;
  for (const char* name : {"/m.obj", "/m.stl", "/m.ply", "/m.off"}) {
    EXPECT_EQ(write_mesh((dir + name).c_str(), make_tetrahedron(), diag), Status::kOk);
  }
  EXPECT_EQ(testing::internal::GetCapturedStdout(), "");
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

}  // namespace
}  // namespace ssm
