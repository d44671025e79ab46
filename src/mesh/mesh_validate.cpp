#include "mesh/mesh_validate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/result.h"
#include "mesh/edge_list.h"

namespace ssm {
namespace {

Status check_sizes(const TriangleMesh& mesh, Diagnostics& diag) {
  if (mesh.positions.size() % 3 != 0) {
    return diag.fail(Status::kInvalidArgument, "positions hold %zu floats, not 3 per vertex",
                     mesh.positions.size());
  }
  if (mesh.triangles.size() % 3 != 0) {
    return diag.fail(Status::kInvalidArgument, "triangles hold %zu indices, not 3 per face",
                     mesh.triangles.size());
  }
  const size_t n = mesh.vertex_count();
  if (mesh.color_channels != 0 && mesh.color_channels != 3 && mesh.color_channels != 4) {
    return diag.fail(Status::kInvalidArgument, "color_channels is %d (must be 0, 3 or 4)",
                     mesh.color_channels);
  }
  if (mesh.colors.size() != n * static_cast<size_t>(mesh.color_channels)) {
    return diag.fail(Status::kInvalidArgument, "%zu colour bytes for %zu vertices with %d channels",
                     mesh.colors.size(), n, mesh.color_channels);
  }
  for (const VertexScalarProperty& property : mesh.scalars) {
    if (property.values.size() != n) {
      return diag.fail(Status::kInvalidArgument,
                       "scalar property '%s' has %zu values for %zu vertices",
                       property.name.c_str(), property.values.size(), n);
    }
  }
  return Status::kOk;
}

Status check_finite(MeshView mesh, Diagnostics& diag) {
  static const char kAxis[3] = {'x', 'y', 'z'};
  size_t bad = 0;
  size_t first = 0;
  int first_axis = 0;
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    if (!std::isfinite(mesh.positions[i])) {
      if (bad == 0) {
        first = i / 3;
        first_axis = static_cast<int>(i % 3);
      }
      ++bad;
    }
  }
  if (bad == 0) {
    return Status::kOk;
  }
  return diag.fail(Status::kNonFinite,
                   "vertex %zu has a non-finite coordinate (%c = %g); %zu non-finite "
                   "coordinate(s) in all",
                   first, kAxis[first_axis], double{mesh.positions[3 * first + first_axis]}, bad);
}

Status check_indices(MeshView mesh, Diagnostics& diag) {
  const size_t n = mesh.vertex_count();
  size_t bad = 0;
  size_t first = 0;
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    if (mesh.triangles[i] >= n) {
      if (bad == 0) {
        first = i;
      }
      ++bad;
    }
  }
  if (bad == 0) {
    return Status::kOk;
  }
  return diag.fail(Status::kMalformed,
                   "face %zu refers to vertex %u, out of range (the mesh has %zu vertices); "
                   "%zu out-of-range index(es) in all",
                   first / 3, mesh.triangles[first], n, bad);
}

Status check_duplicates(MeshView mesh, const ValidationOptions& options, ValidationReport& report,
                        Diagnostics& diag) {
  struct Entry {
    std::array<uint32_t, 3> sorted;
    uint32_t face;
  };
  std::vector<Entry> entries(mesh.face_count());
  for (size_t f = 0; f < entries.size(); ++f) {
    std::array<uint32_t, 3> v = {mesh.triangles[3 * f], mesh.triangles[3 * f + 1],
                                 mesh.triangles[3 * f + 2]};
    std::sort(v.begin(), v.end());
    entries[f] = Entry{v, static_cast<uint32_t>(f)};
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.sorted != b.sorted ? a.sorted < b.sorted : a.face < b.face;
  });
  size_t duplicates = 0;
  const Entry* first = nullptr;
  for (size_t i = 1; i < entries.size(); ++i) {
    if (entries[i].sorted == entries[i - 1].sorted) {
      if (duplicates == 0) {
        first = &entries[i - 1];
      }
      ++duplicates;
    }
  }
  if (duplicates == 0) {
    return Status::kOk;
  }
  if (options.allow_duplicate_faces) {
    report.duplicate_faces = duplicates;
    return Status::kOk;
  }
  return diag.fail(Status::kMalformed,
                   "duplicate faces: face %u and face %u use the same vertices (%u, %u, %u); "
                   "%zu duplicate(s) in all",
                   first[0].face, first[1].face, first->sorted[0], first->sorted[1],
                   first->sorted[2], duplicates);
}

Status check_manifold_edges(MeshView mesh, const ValidationOptions& options,
                            ValidationReport& report, Diagnostics& diag) {
  const std::vector<FaceSide> sides = sorted_face_sides(mesh);
  size_t non_manifold = 0;
  size_t first = 0;
  size_t first_count = 0;
  for_each_edge(sides, [&](size_t begin, size_t count) {
    if (count > 2) {
      if (non_manifold == 0) {
        first = begin;
        first_count = count;
      }
      ++non_manifold;
    }
  });
  if (non_manifold == 0) {
    return Status::kOk;
  }
  if (options.allow_non_manifold_edges) {
    report.non_manifold_edges = non_manifold;
    return Status::kOk;
  }
  return diag.fail(Status::kMalformed,
                   "non-manifold edge: edge (%u, %u) is shared by %zu faces (faces %u, %u, %u, "
                   "...); %zu non-manifold edge(s) in all",
                   sides[first].low(), sides[first].high(), first_count, sides[first].face,
                   sides[first + 1].face, sides[first + 2].face, non_manifold);
}

}  // namespace

bool is_degenerate_face(MeshView mesh, size_t face) {
  const uint32_t* t = &mesh.triangles[3 * face];
  if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
    return true;
  }
  double longest_squared = 0.0;
  for (int corner = 0; corner < 3; ++corner) {
    const float* a = &mesh.positions[3 * size_t{t[corner]}];
    const float* b = &mesh.positions[3 * size_t{t[(corner + 1) % 3]}];
    double squared = 0.0;
    for (int axis = 0; axis < 3; ++axis) {
      const double d = double{a[axis]} - double{b[axis]};
      squared += d * d;
    }
    longest_squared = std::max(longest_squared, squared);
  }
  return 2.0 * triangle_area(mesh, face) <= kDegenerateAreaTolerance * longest_squared;
}

Status validate_mesh(const TriangleMesh& mesh, const ValidationOptions& options,
                     ValidationReport* report_out, Diagnostics& diag) {
  SSM_TRY(check_sizes(mesh, diag));
  if (mesh.vertex_count() == 0 || mesh.face_count() == 0) {
    return diag.fail(Status::kMalformed, "empty mesh: %zu vertices, %zu faces", mesh.vertex_count(),
                     mesh.face_count());
  }
  const MeshView view = mesh.view();
  SSM_TRY(check_finite(view, diag));
  SSM_TRY(check_indices(view, diag));

  ValidationReport report;
  for (size_t f = 0; f < view.face_count(); ++f) {
    if (is_degenerate_face(view, f)) {
      if (report.degenerate_faces == 0) {
        report.first_degenerate_face = f;
      }
      ++report.degenerate_faces;
    }
  }
  if (report.degenerate_faces > 0 && options.degenerate_faces_are_errors) {
    return diag.fail(Status::kMalformed, "face %zu has zero area; %zu zero-area face(s) in all",
                     report.first_degenerate_face, report.degenerate_faces);
  }
  SSM_TRY(check_duplicates(view, options, report, diag));
  SSM_TRY(check_manifold_edges(view, options, report, diag));

  std::vector<bool> used(view.vertex_count(), false);
  for (uint32_t v : view.triangles) {
    used[v] = true;
  }
  for (size_t v = 0; v < used.size(); ++v) {
    if (!used[v]) {
      if (report.unreferenced_vertices == 0) {
        report.first_unreferenced_vertex = v;
      }
      ++report.unreferenced_vertices;
    }
  }
  if (report.unreferenced_vertices > 0 && options.unreferenced_vertices_are_errors) {
    return diag.fail(Status::kMalformed,
                     "vertex %zu is used by no face; %zu unreferenced vertex(es) in all",
                     report.first_unreferenced_vertex, report.unreferenced_vertices);
  }
  if (report_out != nullptr) {
    *report_out = report;
  }
  return Status::kOk;
}

}  // namespace ssm
