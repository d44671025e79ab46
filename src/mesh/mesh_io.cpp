#include "mesh/mesh_io.h"

#include <cctype>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "core/result.h"
#include "core/file_io.h"
#include "mesh/mesh_preflight.h"
#include "mesh/openmesh_io.h"
#include "mesh/stl_reader.h"
#include "mesh/vtk_polydata.h"

namespace ssm {
namespace {

using u64 = unsigned long long;

bool ends_with_ignoring_case(const char* text, const char* suffix) {
  const size_t n = std::strlen(text);
  const size_t m = std::strlen(suffix);
  if (m > n) {
    return false;
  }
  for (size_t i = 0; i < m; ++i) {
    if (std::tolower(static_cast<unsigned char>(text[n - m + i])) != suffix[i]) {
      return false;
    }
  }
  return true;
}

// Declared (or scanned) counts against what OpenMesh delivered.
Status check_counts(const char* path, const PreflightResult& plan, const PolygonSoup& soup,
                    ReadReport& report, Diagnostics& diag) {
  const uint64_t vertices = soup.vertex_count();
  const uint64_t faces = soup.face_count();
  if (plan.format == MeshFormat::kStl) {
    if (faces > plan.faces) {
      return diag.fail(Status::kInternal, "%s: read %llu facets, more than the %llu in the file",
                       path, static_cast<u64>(faces), static_cast<u64>(plan.faces));
    }
    report.dropped_stl_facets = static_cast<size_t>(plan.faces - faces);
    report.file_faces = static_cast<size_t>(plan.faces);
    return Status::kOk;
  }
  const char* declared = plan.format == MeshFormat::kObj ? "has" : "declares";
  if (vertices != plan.vertices) {
    return diag.fail(Status::kMalformed, "%s: the file %s %llu vertices but %llu were read%s", path,
                     declared, static_cast<u64>(plan.vertices), static_cast<u64>(vertices),
                     vertices < plan.vertices ? " (truncated?)" : "");
  }
  if (faces != plan.faces) {
    return diag.fail(Status::kMalformed, "%s: the file %s %llu faces but %llu were read%s", path,
                     declared, static_cast<u64>(plan.faces), static_cast<u64>(faces),
                     faces < plan.faces ? " (truncated?)" : "");
  }
  report.file_faces = static_cast<size_t>(faces);
  return Status::kOk;
}

// Raw polygons to triangles: every polygon needs three corners with indices in range (named by
// the file's own face numbering), then a fan v0 v1 v2, v0 v2 v3, ...
Status triangulate(const char* path, MeshFormat format, const PolygonSoup& soup, TriangleMesh* mesh,
                   ReadReport& report, Diagnostics& diag) {
  const size_t vertices = soup.vertex_count();
  mesh->triangles.reserve(3 * soup.face_count());
  for (size_t f = 0; f < soup.face_count(); ++f) {
    const size_t begin = soup.face_offsets[f];
    const size_t corners = soup.face_offsets[f + 1] - begin;
    if (corners < 3) {
      return diag.fail(Status::kMalformed, "%s: face %zu has %zu vertex(es); a face needs 3", path,
                       f, corners);
    }
    for (size_t c = 0; c < corners; ++c) {
      const int64_t index = soup.face_indices[begin + c];
      if (index < 0 || static_cast<uint64_t>(index) >= vertices) {
        // OBJ counts from 1 in the file; say both so the number can be found in it.
        char obj_index[48] = "";
        if (format == MeshFormat::kObj && index >= 0) {
          std::snprintf(obj_index, sizeof obj_index, " (OBJ index %lld)",
                        static_cast<long long>(index) + 1);
        }
        return diag.fail(Status::kMalformed,
                         "%s: face %zu refers to vertex %lld%s, out of range (the file has %zu "
                         "vertices)",
                         path, f, static_cast<long long>(index), obj_index, vertices);
      }
    }
    if (corners > 3) {
      ++report.triangulated_polygons;
    }
    for (size_t c = 1; c + 1 < corners; ++c) {
      mesh->triangles.push_back(static_cast<uint32_t>(soup.face_indices[begin]));
      mesh->triangles.push_back(static_cast<uint32_t>(soup.face_indices[begin + c]));
      mesh->triangles.push_back(static_cast<uint32_t>(soup.face_indices[begin + c + 1]));
    }
  }
  return Status::kOk;
}

Status finish_read(const char* path, TriangleMesh* out, const ReadOptions& options,
                   ReadReport& report, Diagnostics& diag);

constexpr const char* kExtensions = "expected .ply, .obj, .stl, .off, .vtk or .vtp";

// Every id of every cell in range; names the cell kind and its number in the file.
Status check_cell_ids(const char* path, const char* kind, const VtkCells& cells, size_t points,
                      Diagnostics& diag) {
  for (size_t c = 0; c < cells.cell_count(); ++c) {
    for (uint64_t k = cells.offsets[c]; k < cells.offsets[c + 1]; ++k) {
      const int64_t id = cells.connectivity[k];
      if (id < 0 || static_cast<uint64_t>(id) >= points) {
        return diag.fail(Status::kMalformed,
                         "%s: %s cell %zu refers to point %" PRId64
                         ", out of range (the file has "
                         "%zu points)",
                         path, kind, c, id, points);
      }
    }
  }
  return Status::kOk;
}

// VTK cells to triangles: polygons fan-triangulated like the other formats, triangle strips
// unrolled with alternating orientation (VTK's convention); lines and vertices are not surfaces
// and keep only their points.
Status read_vtk_family(const char* path, std::string_view bytes, MeshFormat format,
                       TriangleMesh* out, const ReadOptions& options, ReadReport& report,
                       Diagnostics& diag) {
  if (bytes.empty()) {
    return diag.fail(Status::kMalformed, "%s: the file is empty", path);
  }
  VtkPolyData data;
  SSM_TRY(format == MeshFormat::kVtk ? read_vtk_legacy(path, bytes, &data, diag)
                                     : read_vtp(path, bytes, &data, diag));
  report.binary = data.binary;
  report.compressed = data.compressed;
  report.vtk_skipped_arrays = data.skipped_arrays;
  report.vtk_line_cells = data.lines.cell_count();
  report.vtk_vertex_cells = data.verts.cell_count();
  report.vtk_strip_cells = data.strips.cell_count();
  report.file_faces = data.polys.cell_count() + data.strips.cell_count();
  const size_t points = data.positions.size() / 3;
  if (points > UINT32_MAX) {
    return diag.fail(Status::kUnsupported, "%s: %zu points; at most 2^32 - 1 are read", path,
                     points);
  }
  SSM_TRY(check_cell_ids(path, "VERTICES", data.verts, points, diag));
  SSM_TRY(check_cell_ids(path, "LINES", data.lines, points, diag));
  SSM_TRY(check_cell_ids(path, "TRIANGLE_STRIPS", data.strips, points, diag));
  SSM_TRY(check_cell_ids(path, "POLYGONS", data.polys, points, diag));
  size_t triangles = 0;
  for (size_t c = 0; c < data.polys.cell_count(); ++c) {
    const size_t corners = data.polys.offsets[c + 1] - data.polys.offsets[c];
    if (corners < 3) {
      return diag.fail(Status::kMalformed, "%s: polygon %zu has %zu point(s); a polygon needs 3",
                       path, c, corners);
    }
    triangles += corners - 2;
  }
  for (size_t c = 0; c < data.strips.cell_count(); ++c) {
    const size_t corners = data.strips.offsets[c + 1] - data.strips.offsets[c];
    if (corners < 3) {
      return diag.fail(Status::kMalformed,
                       "%s: triangle strip %zu has %zu point(s); a strip needs 3", path, c,
                       corners);
    }
    triangles += corners - 2;
  }
  out->triangles.reserve(3 * triangles);
  const auto id = [](const VtkCells& cells, uint64_t k) {
    return static_cast<uint32_t>(cells.connectivity[k]);
  };
  for (size_t c = 0; c < data.polys.cell_count(); ++c) {
    const uint64_t begin = data.polys.offsets[c];
    const uint64_t corners = data.polys.offsets[c + 1] - begin;
    if (corners > 3) ++report.triangulated_polygons;
    for (uint64_t k = 1; k + 1 < corners; ++k) {
      out->triangles.push_back(id(data.polys, begin));
      out->triangles.push_back(id(data.polys, begin + k));
      out->triangles.push_back(id(data.polys, begin + k + 1));
    }
  }
  for (size_t c = 0; c < data.strips.cell_count(); ++c) {
    const uint64_t begin = data.strips.offsets[c];
    const uint64_t corners = data.strips.offsets[c + 1] - begin;
    for (uint64_t k = 0; k + 2 < corners; ++k) {
      const bool odd = (k & 1) != 0;
      out->triangles.push_back(id(data.strips, begin + k + (odd ? 1 : 0)));
      out->triangles.push_back(id(data.strips, begin + k + (odd ? 0 : 1)));
      out->triangles.push_back(id(data.strips, begin + k + 2));
    }
  }
  out->positions = std::move(data.positions);
  out->scalars = std::move(data.scalars);
  out->colors = std::move(data.colors);
  out->color_channels = data.color_channels;
  if (out->face_count() == 0 && !options.allow_point_cloud &&
      report.vtk_line_cells + report.vtk_vertex_cells > 0) {
    return diag.fail(Status::kMalformed,
                     "%s: no polygons, only %zu LINES and %zu VERTICES cells over %zu points: a "
                     "curve or point set, not a surface (read it as a point set)",
                     path, report.vtk_line_cells, report.vtk_vertex_cells, points);
  }
  return Status::kOk;
}

Status read_into(const char* path, TriangleMesh* out, Diagnostics& diag, const ReadOptions& options,
                 ReadReport& report) {
  const MeshFormat format = mesh_format_from_path(path);
  if (format == MeshFormat::kUnknown) {
    return diag.fail(Status::kUnsupported, "%s: unknown mesh file extension (%s)", path,
                     kExtensions);
  }
  report.format = format;
  std::string bytes;
  SSM_TRY(read_whole_file(path, &bytes, diag));
  if (format == MeshFormat::kVtk || format == MeshFormat::kVtp) {
    SSM_TRY(read_vtk_family(path, bytes, format, out, options, report, diag));
    return finish_read(path, out, options, report, diag);
  }

  PreflightResult plan;
  SSM_TRY(preflight_mesh_file(path, bytes, format, &plan, diag));
  report.binary = plan.binary;
  report.skipped_scalar_properties = plan.skipped_scalar_properties;

  OpenMeshReadRequest request;
  request.format = format;
  request.binary = plan.binary;
  request.read_custom_properties = plan.read_custom_properties;
  request.max_reserve_vertices = plan.max_reserve_vertices;
  request.max_reserve_faces = plan.max_reserve_faces;
  request.data_offset = plan.binary ? 0 : plan.data_offset;
  request.declared_vertices = plan.vertices;
  PolygonSoup soup;
  if (format == MeshFormat::kStl) {
    SSM_TRY(read_stl_soup(path, bytes, plan.binary, &soup, diag));
  } else {
    SSM_TRY(openmesh_read(path, bytes, request, &soup, diag));
  }
  bytes = std::string();  // the raw file is no longer needed; keep peak memory down
  SSM_TRY(check_counts(path, plan, soup, report, diag));

  SSM_TRY(triangulate(path, format, soup, out, report, diag));
  out->positions = std::move(soup.positions);
  if (soup.has_colors) {
    const bool alpha = format == MeshFormat::kPly ? plan.ply_alpha : soup.colors_have_alpha;
    out->color_channels = alpha ? 4 : 3;
    if (alpha) {
      out->colors = std::move(soup.colors);
    } else {
      out->colors.resize(3 * out->vertex_count());
      for (size_t v = 0; v < out->vertex_count(); ++v) {
        std::memcpy(&out->colors[3 * v], &soup.colors[4 * v], 3);
      }
    }
  }
  out->scalars = std::move(soup.scalars);
  return finish_read(path, out, options, report, diag);
}

// Point clouds need only finite coordinates; meshes go through validate_mesh.
Status finish_read(const char* path, TriangleMesh* out, const ReadOptions& options,
                   ReadReport& report, Diagnostics& diag) {
  if (options.allow_point_cloud && out->face_count() == 0 && out->vertex_count() > 0) {
    for (size_t i = 0; i < out->positions.size(); ++i) {
      if (!std::isfinite(out->positions[i])) {
        return diag.fail(Status::kNonFinite, "%s: point %zu has a non-finite coordinate (%g)", path,
                         i / 3, static_cast<double>(out->positions[i]));
      }
    }
    return Status::kOk;
  }
  const Status status = validate_mesh(*out, options.validation, &report.validation, diag);
  if (status != Status::kOk) {
    return diag.add_context("%s: ", path);
  }
  return Status::kOk;
}

}  // namespace

const char* mesh_format_name(MeshFormat format) {
  switch (format) {
    case MeshFormat::kPly: return "ply";
    case MeshFormat::kObj: return "obj";
    case MeshFormat::kStl: return "stl";
    case MeshFormat::kOff: return "off";
    case MeshFormat::kVtk: return "vtk";
    case MeshFormat::kVtp: return "vtp";
    case MeshFormat::kUnknown: break;
  }
  return "unknown";
}

MeshFormat mesh_format_from_path(const char* path) {
  if (path == nullptr) {
    return MeshFormat::kUnknown;
  }
  for (MeshFormat format : {MeshFormat::kPly, MeshFormat::kObj, MeshFormat::kStl, MeshFormat::kOff,
                            MeshFormat::kVtk, MeshFormat::kVtp}) {
    const std::string suffix = std::string(".") + mesh_format_name(format);
    if (ends_with_ignoring_case(path, suffix.c_str())) {
      return format;
    }
  }
  return MeshFormat::kUnknown;
}

Status read_mesh(const char* path, TriangleMesh* out, Diagnostics& diag, const ReadOptions& options,
                 ReadReport* report_out) {
  if (path == nullptr || out == nullptr) {
    return diag.fail(Status::kNullArgument, "read_mesh: %s is null",
                     path == nullptr ? "path" : "out");
  }
  out->clear();
  ReadReport report;
  const Status status = read_into(path, out, diag, options, report);
  if (status != Status::kOk) {
    out->clear();
    return status;
  }
  if (report_out != nullptr) {
    *report_out = report;
  }
  return Status::kOk;
}

Status write_mesh(const char* path, const TriangleMesh& mesh, Diagnostics& diag,
                  const WriteOptions& options) {
  if (path == nullptr) {
    return diag.fail(Status::kNullArgument, "write_mesh: path is null");
  }
  std::string bytes;
  SSM_TRY(encode_mesh(path, mesh, &bytes, diag, options));
  return write_file_atomically(path, bytes, diag);
}

Status encode_mesh(const char* path, const TriangleMesh& mesh, std::string* bytes,
                   Diagnostics& diag, const WriteOptions& options) {
  if (path == nullptr || bytes == nullptr) {
    return diag.fail(Status::kNullArgument, "encode_mesh: path or bytes is null");
  }
  bytes->clear();
  const MeshFormat format = mesh_format_from_path(path);
  if (format == MeshFormat::kUnknown) {
    return diag.fail(Status::kUnsupported, "%s: unknown mesh file extension (%s)", path,
                     kExtensions);
  }
  // Refuse what could not be read back: wrong sizes, NaN/inf, bad indices, an empty mesh.
  ValidationOptions lenient;
  lenient.allow_duplicate_faces = true;
  lenient.allow_non_manifold_edges = true;
  if (validate_mesh(mesh, lenient, nullptr, diag) != Status::kOk) {
    return diag.add_context("%s: refusing to write: ", path);
  }
  if (format == MeshFormat::kVtk) {
    encode_vtk_legacy(mesh, options.ascii, bytes);
    return Status::kOk;
  }
  if (format == MeshFormat::kVtp) {
    encode_vtp(mesh, options.ascii, bytes);
    return Status::kOk;
  }
  OpenMeshWriteRequest request;
  request.format = format;
  request.binary = !options.ascii && (format == MeshFormat::kPly || format == MeshFormat::kStl);
  request.big_endian = options.big_endian;
  request.colors = format == MeshFormat::kPly && mesh.has_colors();
  request.scalars = format == MeshFormat::kPly && !mesh.scalars.empty();
  return openmesh_write(path, mesh, request, bytes, diag);
}

}  // namespace ssm
