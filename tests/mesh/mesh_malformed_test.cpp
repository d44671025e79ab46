// The malformed corpus (tests/data/malformed, made by make_corpus.py there): each file must
// give its expected status and a message naming the file and the problem, without crashing,
// hanging or printing. Files that are only warnings by default read fine and count them.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "mesh/mesh_io.h"
#include "mesh/mesh_test_support.h"

namespace ssm {
namespace {

enum Strictness { kDefault, kStrict, kLenient };

struct Expectation {
  const char* file;
  Status status;
  const char* keyword;  // must appear in the message (empty for kOk)
  Strictness options = kDefault;
};

const Expectation kCorpus[] = {
    // truncated, each format and encoding
    {"truncated_ascii.ply", Status::kMalformed, "truncated"},
    {"truncated_binary.ply", Status::kMalformed, "truncated"},
    {"truncated.off", Status::kMalformed, "truncated"},
    {"truncated.obj", Status::kMalformed, "has 2 coordinate"},
    {"truncated_ascii.stl", Status::kMalformed, "truncated"},
    {"truncated_binary.stl", Status::kMalformed, "but the file has 259 bytes"},
    // counts that disagree with the data
    {"wrong_count.ply", Status::kMalformed, "unexpected end of file"},
    {"wrong_count.off", Status::kMalformed, "declares 4 vertices and 5 faces"},
    // non-finite coordinates
    {"nan_binary.ply", Status::kNonFinite, "vertex 2"},
    {"nan_ascii.off", Status::kNonFinite, "(vertex 2): non-finite number 'nan'"},
    {"inf.obj", Status::kNonFinite, "vertex 2 has a non-finite coordinate (y = inf)"},
    {"inf_binary.stl", Status::kNonFinite, "non-finite coordinate (z = inf)"},
    // indices
    {"out_of_range.off", Status::kMalformed, "face 3 refers to vertex 7, out of range"},
    {"out_of_range_binary.ply", Status::kMalformed, "face 3 refers to vertex 4, out of range"},
    {"out_of_range.obj", Status::kMalformed, "(OBJ index 9), out of range"},
    {"zero_index.obj", Status::kMalformed, "OBJ indices start at 1"},
    // faces
    {"zero_area.off", Status::kOk, ""},
    {"zero_area.off", Status::kMalformed, "face 4 has zero area", kStrict},
    {"duplicate_faces.off", Status::kMalformed, "duplicate faces: face 0 and face 4"},
    {"duplicate_faces.off", Status::kOk, "", kLenient},
    {"non_manifold_edge.off", Status::kMalformed, "non-manifold edge"},
    {"non_manifold_edge.off", Status::kOk, "", kLenient},
    {"two_vertex_face.off", Status::kMalformed, "face 3 has 2 vertex(es)"},
    {"unreferenced_vertex.off", Status::kOk, ""},
    {"unreferenced_vertex.off", Status::kMalformed, "vertex 4 is used by no face", kStrict},
    {"bad_token.off", Status::kMalformed, "line 4 (vertex 1): cannot parse 'abc'"},
    // junk glued to the last number of a data line (a stream reads "7abc" as 7, "0x14" as 0)
    {"junk_after_vertex.off", Status::kMalformed, "line 5 (vertex 2): cannot parse '7abc'"},
    {"hex_vertex.off", Status::kMalformed, "line 6 (vertex 3): cannot parse '0x14'"},
    {"junk_after_face.off", Status::kMalformed, "line 8 (face 1): cannot parse '3abc'"},
    {"hex_face_index.off", Status::kMalformed, "line 10 (face 3): cannot parse '0x3'"},
    // empty
    {"empty.ply", Status::kMalformed, "empty"},
    {"empty.off", Status::kMalformed, "empty"},
    {"empty.obj", Status::kMalformed, "empty"},
    {"empty.stl", Status::kMalformed, "empty"},
    {"no_faces.off", Status::kMalformed, "empty mesh: 4 vertices, 0 faces"},
    // binary garbage
    {"garbage.ply", Status::kMalformed, "not a PLY file"},
    {"garbage.stl", Status::kMalformed, "binary STL header declares"},
    // huge declared counts in small files
    {"huge_count.ply", Status::kMalformed, "declares 4000000000 vertices"},
    {"huge_count.off", Status::kMalformed, "declares 4000000000 vertices"},
    {"huge_count.stl", Status::kMalformed, "declares 4000000000 triangles"},
    {"overflow_count.ply", Status::kMalformed, "99999999999"},
    // headers OpenMesh would loop on or misread
    {"no_end_header.ply", Status::kMalformed, "no end_header"},
    {"binary.off", Status::kUnsupported, "binary OFF"},
    {"double_coords_binary.ply", Status::kUnsupported, "must be float32"},
    // legacy VTK
    {"truncated_binary.vtk", Status::kMalformed, "POLYGONS declares 16 values of 4 bytes but only"},
    {"truncated_points.vtk", Status::kMalformed,
     "POINTS declares 12 values of 4 bytes but only 20"},
    {"huge_count.vtk", Status::kMalformed, "POINTS declares 12000000000 values"},
    {"huge_cells.vtk", Status::kMalformed, "POLYGONS declares 4000000 values of 4 bytes"},
    {"cell_list_mismatch.vtk", Status::kMalformed, "list of 17 values but its 4 cells use 16"},
    {"out_of_range.vtk", Status::kMalformed, "POLYGONS cell 3 refers to point 7, out of range"},
    {"out_of_range_binary.vtk", Status::kMalformed, "cell 3 refers to point -1, out of range"},
    {"nan.vtk", Status::kNonFinite, "vertex 2 has a non-finite coordinate (x = nan)"},
    {"bad_token.vtk", Status::kMalformed, "line 7: POINTS value 4: cannot parse '1.5abc'"},
    {"unstructured_grid.vtk", Status::kUnsupported, "only DATASET POLYDATA is read"},
    {"not_vtk.vtk", Status::kMalformed, "not a legacy VTK file"},
    {"bad_offsets_v51.vtk", Status::kMalformed, "OFFSETS value 1 (9000000) is not between"},
    {"lines_only.vtk", Status::kMalformed, "only 2 LINES and 0 VERTICES cells"},
    {"binary_long.vtk", Status::kUnsupported, "'long' is not read in binary files"},
    {"point_data_count.vtk", Status::kMalformed, "POINT_DATA 5 but the file has 4 points"},
    // VTK XML
    {"out_of_range.vtp", Status::kMalformed, "POLYGONS cell 3 refers to point 9, out of range"},
    {"nan.vtp", Status::kNonFinite, "vertex 2 has a non-finite coordinate (x = nan)"},
    {"huge_count.vtp", Status::kMalformed, "NumberOfPoints=\"4000000000\" is more than"},
    {"too_few_values.vtp", Status::kMalformed, "needs 15 values but holds only 23 characters"},
    {"bad_base64.vtp", Status::kMalformed, "bad base64 data: a character that is not base64"},
    {"wrong_byte_count.vtp", Status::kMalformed, "holds 4800 bytes, but its counts need 48"},
    {"bad_zlib.vtp", Status::kMalformed, "block 0: corrupt zlib data"},
    {"short_zlib.vtp", Status::kMalformed, "zlib data inflates to 40 bytes, not the 48 declared"},
    {"zlib_bomb_header.vtp", Status::kMalformed, "3 compressed bytes cannot inflate to 98304"},
    {"lz4.vtp", Status::kUnsupported, "'vtkLZ4DataCompressor' is not read"},
    {"unstructured.vtp", Status::kUnsupported, "type 'UnstructuredGrid': only PolyData"},
    {"truncated.vtp", Status::kMalformed, "the file ends inside a start tag (truncated?)"},
    {"truncated_appended.vtp", Status::kMalformed, "'connectivity' declares 48 bytes but only 17"},
};

ReadOptions options_for(Strictness strictness) {
  ReadOptions options;
  if (strictness == kStrict) {
    options.validation.degenerate_faces_are_errors = true;
    options.validation.unreferenced_vertices_are_errors = true;
  } else if (strictness == kLenient) {
    options.validation.allow_duplicate_faces = true;
    options.validation.allow_non_manifold_edges = true;
  }
  return options;
}

TEST(MeshMalformed, EveryCorpusFileGivesItsStatusAndMessage) {
  for (const Expectation& e : kCorpus) {
    SCOPED_TRACE(e.file);
    const std::string path = test::source_path(std::string("tests/data/malformed/") + e.file);
    Diagnostics diag;
    TriangleMesh mesh;
    ReadReport report;
    const Status status = read_mesh(path.c_str(), &mesh, diag, options_for(e.options), &report);
    EXPECT_EQ(status, e.status) << status_name(status) << ": " << diag.message();
    if (e.status != Status::kOk) {
      const std::string message = diag.message();
      EXPECT_NE(message.find(e.file), std::string::npos) << message;
      EXPECT_NE(message.find(e.keyword), std::string::npos)
          << "expected '" << e.keyword << "' in: " << message;
      EXPECT_EQ(mesh.vertex_count() + mesh.face_count(), 0u) << "failed reads leave no mesh";
    }
  }
}

TEST(MeshMalformed, WarningsAreCountedInTheReport) {
  Diagnostics diag;
  TriangleMesh mesh;
  ReadReport report;
  const std::string dir = test::source_path("tests/data/malformed/");
  ASSERT_EQ(read_mesh((dir + "zero_area.off").c_str(), &mesh, diag, {}, &report), Status::kOk);
  EXPECT_EQ(report.validation.degenerate_faces, 1u);
  EXPECT_EQ(report.validation.first_degenerate_face, 4u);
  ASSERT_EQ(read_mesh((dir + "unreferenced_vertex.off").c_str(), &mesh, diag, {}, &report),
            Status::kOk);
  EXPECT_EQ(report.validation.unreferenced_vertices, 1u);
  ASSERT_EQ(read_mesh((dir + "non_manifold_edge.off").c_str(), &mesh, diag, options_for(kLenient),
                      &report),
            Status::kOk);
  EXPECT_EQ(report.validation.non_manifold_edges, 1u);
}

TEST(MeshMalformed, EveryFileInTheCorpusIsInTheTable) {
  std::set<std::string> listed;
  for (const Expectation& e : kCorpus) {
    listed.insert(e.file);
  }
  for (const std::string& name : test::list_dir(test::source_path("tests/data/malformed"))) {
    if (name != "make_corpus.py") {
      EXPECT_TRUE(listed.count(name) == 1) << name << " has no expectation in kCorpus";
    }
  }
}

}  // namespace
}  // namespace ssm
