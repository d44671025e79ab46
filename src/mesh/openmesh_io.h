// The OpenMesh boundary of mesh IO (internal to src/mesh; use mesh/mesh_io.h). The functions are
// implemented in openmesh_io.cpp, the only IO file that includes OpenMesh and is compiled with
// exceptions; they catch everything there and return statuses. No OpenMesh type appears here.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "mesh/mesh_io.h"
#include "mesh/triangle_mesh.h"

namespace ssm {

// What a reader produced, before any validation: raw polygons with the indices exactly as the
// file had them (OpenMesh's vertex handles are ints, so an index may be negative or too large).
struct PolygonSoup {
  std::vector<float> positions;
  std::vector<uint32_t> face_offsets = {0};  // polygon f is face_indices[offsets[f], offsets[f+1])
  std::vector<int64_t> face_indices;
  std::vector<uint8_t> colors;  // 4 per vertex (RGBA) when has_colors
  bool has_colors = false;
  bool colors_have_alpha = false;
  std::vector<VertexScalarProperty> scalars;

  size_t vertex_count() const { return positions.size() / 3; }
  size_t face_count() const { return face_offsets.size() - 1; }
};

struct OpenMeshReadRequest {
  MeshFormat format = MeshFormat::kUnknown;
  bool binary = false;                  // STL only: OpenMesh's stream reader must be told
  bool read_custom_properties = false;  // PLY: ask OpenMesh for custom (scalar) properties
  // Calls to reserve() above these are ignored, so a lying header cannot force a giant
  // allocation; the preflight sets them from the file size.
  size_t max_reserve_vertices = 0;
  size_t max_reserve_faces = 0;
  // Ascii PLY/OFF: where the vertex lines start and how many there are, so a parse error can
  // name the vertex or face (counting non-blank lines, one element per line). 0 = unknown.
  size_t data_offset = 0;
  uint64_t declared_vertices = 0;
};

// Parses `bytes` (the whole file `path`) with OpenMesh. Errors: kMalformed for data OpenMesh
// could not parse (naming the line for ascii data), kNonFinite for an ascii "nan"/"inf",
// kOutOfMemory, kInternal for anything unexpected thrown by OpenMesh.
Status openmesh_read(const char* path, std::string_view bytes, const OpenMeshReadRequest& request,
                     PolygonSoup* out, Diagnostics& diag);

struct OpenMeshWriteRequest {
  MeshFormat format = MeshFormat::kUnknown;
  bool binary = false;
  bool big_endian = false;
  bool colors = false;   // PLY: write vertex colours
  bool scalars = false;  // PLY: write the scalar properties
};

// Serialises `mesh` with OpenMesh's writer for the format into `bytes`.
Status openmesh_write(const char* path, const TriangleMesh& mesh,
                      const OpenMeshWriteRequest& request, std::string* bytes, Diagnostics& diag);

}  // namespace ssm
