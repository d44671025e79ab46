// VTK PolyData files: the legacy `.vtk` format (DATASET POLYDATA, ascii and big-endian binary,
// the classic and the VTK 5.1 OFFSETS/CONNECTIVITY cell layout) and the XML `.vtp` format
// (ascii, base64 binary, appended raw or base64, zlib-compressed). Internal to src/mesh; callers
// use read_mesh / write_mesh (mesh/mesh_io.h), which turn the cells into triangles.
//
// Every declared count is checked against the bytes that can hold it before anything is
// allocated from it, and every message starts with the path.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace ssm {

// One VTK cell array: cell c has the point ids connectivity[offsets[c] .. offsets[c + 1]).
// offsets has cell_count() + 1 entries starting at 0 (also when empty).
struct VtkCells {
  std::vector<uint64_t> offsets{0};
  std::vector<int64_t> connectivity;

  size_t cell_count() const { return offsets.size() - 1; }
};

struct VtkPolyData {
  std::vector<float> positions;  // 3 per point (double coordinates are rounded to float)
  VtkCells verts, lines, strips, polys;
  std::vector<VertexScalarProperty> scalars;  // 1-component float/double point arrays
  std::vector<uint8_t> colors;                // unsigned char RGB(A) point colours, or empty
  int color_channels = 0;
  bool binary = false;  // legacy BINARY; XML: any array not ascii
  bool compressed = false;
  size_t skipped_arrays = 0;  // point/cell/field arrays that were read over but not kept

  int find_scalar_index(std::string_view name) const;  // -1 if none has that name
};

// Legacy `.vtk`: `bytes` is the whole file.
Status read_vtk_legacy(const char* path, std::string_view bytes, VtkPolyData* out,
                       Diagnostics& diag);
// XML `.vtp`.
Status read_vtp(const char* path, std::string_view bytes, VtkPolyData* out, Diagnostics& diag);

// Writers take a validated mesh. Legacy: version 3.0 with the classic cell layout (readable by
// every VTK since 3.0, also VTK 9), BINARY (big-endian) or ASCII; triangles as POLYGONS, float
// point scalars as SCALARS, colours as COLOR_SCALARS.
void encode_vtk_legacy(const TriangleMesh& mesh, bool ascii, std::string* bytes);
// XML: version 1.0, UInt64 headers, little-endian; ascii DataArrays, or one raw
// <AppendedData> block (uncompressed) for binary.
void encode_vtp(const TriangleMesh& mesh, bool ascii, std::string* bytes);

}  // namespace ssm
