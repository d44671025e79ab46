// Per-format checks of a mesh file's bytes before OpenMesh parses them (see mesh/mesh_io.h for
// why). Internal to src/mesh. Each check is cheap: headers, declared counts against the file
// size, and for the line-based formats (OBJ, ascii STL) one scan over the lines, because
// OpenMesh skips lines of those formats that it cannot parse without saying so.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "core/diagnostics.h"
#include "core/status.h"
#include "mesh/mesh_io.h"

namespace ssm {

struct PreflightResult {
  MeshFormat format = MeshFormat::kUnknown;
  bool binary = false;
  // Counts the file declares (PLY, OFF headers) or that the line scan found (OBJ v/f lines,
  // STL facets). After reading, vertices must match exactly (except STL, whose reader merges
  // equal points) and faces must match (STL: at most; collapsed facets are dropped).
  uint64_t vertices = 0;
  uint64_t faces = 0;
  bool ply_alpha = false;                // PLY vertex colours have an alpha channel
  bool read_custom_properties = false;   // PLY: safe and useful to ask OpenMesh for them
  size_t skipped_scalar_properties = 0;  // PLY float properties OpenMesh cannot read here
  size_t max_reserve_vertices = 0;
  size_t max_reserve_faces = 0;
  size_t data_offset = 0;  // PLY and OFF: first byte after the header
};

// Fails with kMalformed (wrong magic, truncated, counts the size cannot hold, bad lines),
// kNonFinite (an ascii "nan"/"inf" found by the line scan) or kUnsupported (valid variants that
// OpenMesh's readers misparse, e.g. a binary PLY with double coordinates). Messages start with
// `path`.
Status preflight_mesh_file(const char* path, std::string_view bytes, MeshFormat format,
                           PreflightResult* result, Diagnostics& diag);

}  // namespace ssm
