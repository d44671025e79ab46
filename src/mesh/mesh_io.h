// Reading and writing triangle meshes: PLY (ascii, binary little and big endian), OBJ, STL (ascii
// and binary), OFF (ascii; binary OFF is refused, OpenMesh misreads it from a stream), and VTK
// PolyData: legacy .vtk (ascii and big-endian binary, classic and VTK 5.1 OFFSETS/CONNECTIVITY
// cells) and XML .vtp (ascii, base64 binary, appended raw or base64, zlib-compressed). The
// format is chosen by the file extension (case-insensitive).
//
// How a read works, and why:
//  1. The whole file is read into memory and a cheap per-format preflight checks it before any
//     parser sees it: magic/header, declared counts against the file size (binary STL must be
//     exactly 84 + 50 n bytes), the PLY header's element/property layout, and for OBJ and ascii
//     STL a line scan (OpenMesh silently drops lines it cannot parse). This is what turns a
//     truncated file or a "4000000000 vertices" header into a precise message instead of a hang,
//     a giant allocation or a silently shorter mesh.
//  2. OpenMesh's IO (mesh/openmesh_io.cpp) parses the data into a raw polygon list, without
//     building a halfedge mesh, so bad indices, non-manifold edges and duplicate faces reach our
//     own checks instead of being "repaired" by OpenMesh.
//  3. Declared counts are compared with what was read; polygons with more than three vertices are
//     fan-triangulated (v0 v1 v2, v0 v2 v3, ...), so face numbers in later messages count
//     triangles; then validate_mesh() (mesh/mesh_validate.h) decides what is an error.
//  VTK files do not go through OpenMesh: their own readers (mesh/vtk_polydata.h) check every
//  declared count against the bytes that can hold it, then the cells become triangles here
//  (polygons fanned like above, triangle strips unrolled) and go through validate_mesh().
//  LINES and VERTICES cells are not surfaces and TriangleMesh has no place for them: a file
//  with no polygons but lines or vertices (Statismo's hand outlines) is refused as a surface
//  and read as a point set with allow_point_cloud; the cell counts are in the report.
//  Colours (PLY vertex red/green/blue[/alpha], COFF, VTK 3- or 4-component COLOR_SCALARS or
//  UInt8 point arrays) and per-vertex scalar properties of PLY and VTK (float or double, one
//  component, stored as float; VTK FIELD arrays too) are kept; normals, texture coordinates
//  and face/cell properties are dropped. STL has no shared vertices: OpenMesh's STL reader
//  merges equal points and drops facets that collapse (two equal corners); those are counted in
//  the report.
//
// Writes are atomic: the bytes go to a temporary file in the target's directory, are flushed and
// fsync'ed, then renamed over the target. On any failure the temporary file is removed and an
// existing target is left untouched.
//
// OpenMesh's readers and writers are process-wide singletons with per-file state, so read_mesh
// and write_mesh serialise their OpenMesh calls with a mutex; they are safe to call from several
// threads but do not run in parallel. While OpenMesh runs, std::cout, std::cerr and std::clog
// are redirected into a buffer (OpenMesh prints to them), so output of other threads during
// that time is swallowed too.
#pragma once

#include <cstddef>
#include <string>

#include "core/diagnostics.h"
#include "core/status.h"
#include "mesh/mesh_validate.h"
#include "mesh/triangle_mesh.h"

namespace ssm {

enum class MeshFormat { kUnknown, kPly, kObj, kStl, kOff, kVtk, kVtp };

// "ply", "obj", "stl", "off", "vtk", "vtp" or "unknown".
const char* mesh_format_name(MeshFormat format);
// From the extension of `path` (case-insensitive); kUnknown if none matches.
MeshFormat mesh_format_from_path(const char* path);

struct ReadOptions {
  ValidationOptions validation;
  // A file with vertices and no faces (a scanner's point cloud) is read with empty triangles
  // instead of refused as an empty mesh; its coordinates must still be finite.
  bool allow_point_cloud = false;
};

// What read_mesh found besides the mesh itself.
struct ReadReport {
  MeshFormat format = MeshFormat::kUnknown;
  bool binary = false;
  size_t file_faces = 0;             // faces (polygons, facets) as stored in the file
  size_t triangulated_polygons = 0;  // file faces with more than three vertices
  size_t dropped_stl_facets = 0;     // collapsed STL facets dropped by the reader
  // Float vertex properties of an ascii PLY that also has 1-byte custom properties: OpenMesh
  // reads those as characters and shifts every later value, so custom properties are skipped.
  size_t skipped_scalar_properties = 0;
  // VTK (.vtk, .vtp): cells that are not surfaces (kept only as their points), and arrays read
  // over but not kept (cell data, vectors, normals, integer point data, ...).
  size_t vtk_line_cells = 0;
  size_t vtk_vertex_cells = 0;
  size_t vtk_strip_cells = 0;  // triangle strips (triangulated, counted in file_faces too)
  size_t vtk_skipped_arrays = 0;
  bool compressed = false;  // .vtp with zlib-compressed arrays
  ValidationReport validation;
};

// Reads `path` into `out` (replacing its contents). On failure `out` is cleared and `diag` holds
// a message that starts with the path and names the problem.
Status read_mesh(const char* path, TriangleMesh* out, Diagnostics& diag,
                 const ReadOptions& options = {}, ReadReport* report = nullptr);

struct WriteOptions {
  // PLY, STL, VTK: ascii instead of binary (VTK: big-endian BINARY legacy; .vtp: one raw
  // <AppendedData> block instead of ascii DataArrays). OBJ and OFF are always ascii. Ascii
  // output uses nine significant digits, so every float32 coordinate reads back exactly.
  bool ascii = false;
  // Binary PLY only: big instead of little endian.
  bool big_endian = false;
};

// Writes `mesh` to `path` in the format of its extension, atomically (see above). Colours and
// scalar properties are written to PLY, VTK and VTP only. The mesh must pass validate_mesh with
// non-manifold edges and duplicate faces allowed (sizes, finiteness, index ranges).
Status write_mesh(const char* path, const TriangleMesh& mesh, Diagnostics& diag,
                  const WriteOptions& options = {});

// The bytes write_mesh would write to `path` (format from its extension), without writing: for
// callers that write several files as one set.
Status encode_mesh(const char* path, const TriangleMesh& mesh, std::string* bytes,
                   Diagnostics& diag, const WriteOptions& options = {});

}  // namespace ssm
