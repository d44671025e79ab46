#include "cranio/measurements.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>

namespace ssm::cranio {
namespace {

ContourView view_of(const SectionPolyline& contour) { return {contour.points, contour.closed}; }

// A section workspace for `mesh` on the heap: the arena's memory and the workspace in it.
struct HeapSections {
  explicit HeapSections(MeshView mesh)
      : bytes(SectionWorkspace::bytes_required(mesh.vertex_count(), mesh.face_count())),
        memory(new std::byte[bytes]),
        arena(memory.get(), bytes) {}
  Status init(MeshView mesh, Diagnostics& diag) {
    return workspace.init(mesh.vertex_count(), mesh.face_count(), arena, diag);
  }
  size_t bytes;
  std::unique_ptr<std::byte[]> memory;
  Arena arena;
  SectionWorkspace workspace;
};

}  // namespace

Status plane_section(MeshView mesh, const Vec3& point, const Vec3& normal,
                     std::vector<SectionPolyline>* out, Diagnostics& diag) {
  out->clear();
  HeapSections sections(mesh);
  if (const Status status = sections.init(mesh, diag); status != Status::kOk) {
    return status;
  }
  if (const Status status = sections.workspace.section(mesh, point, normal, diag);
      status != Status::kOk) {
    return status;
  }
  for (size_t l = 0; l < sections.workspace.loop_count(); ++l) {
    const ContourView loop = sections.workspace.loop(l);
    out->push_back({std::vector<Vec3>(loop.points.begin(), loop.points.end()), loop.closed});
  }
  return Status::kOk;
}

Status contour_chord(const SectionPolyline& contour, const Vec3& centre, const Vec3& direction,
                     double* length, Diagnostics& diag) {
  return contour_chord(view_of(contour), centre, direction, length, diag);
}

Status contour_diagonals(const SectionPolyline& contour, const Vec3& centre, const Vec3& axis,
                         const Vec3& normal, double angle_degrees, ContourDiagonals* out,
                         Diagnostics& diag) {
  return contour_diagonals(view_of(contour), centre, axis, normal, angle_degrees, out, diag);
}

Status measure_head(MeshView mesh, const BaseLandmarks& landmarks, Measurements* out,
                    Diagnostics& diag) {
  HeapSections sections(mesh);
  if (const Status status = sections.init(mesh, diag); status != Status::kOk) {
    return status;
  }
  return measure_head(mesh, landmarks, sections.workspace, out, diag);
}

Status interfrontal_angle(const Measurements& measured, const Vec3& notch_left,
                          const Vec3& notch_right, double* degrees, Diagnostics& diag) {
  for (const Vec3* p : {&notch_left, &notch_right, &measured.glabella.position}) {
    if (!std::isfinite(p->x) || !std::isfinite(p->y) || !std::isfinite(p->z)) {
      return diag.fail(Status::kNonFinite, "interfrontal angle: %s has a non-finite coordinate",
                       p == &notch_left    ? "the left supraorbital notch"
                       : p == &notch_right ? "the right supraorbital notch"
                                           : "the glabella");
    }
  }
  const Vec3& up = measured.frame.up;
  auto axial = [&](const Vec3& notch) {
    const Vec3 d = notch - measured.glabella.position;
    return d - up * dot(d, up);
  };
  const Vec3 left = axial(notch_left), right = axial(notch_right);
  const double scale = norm(left) * norm(right);
  if (!(scale > 1e-12)) {
    return diag.fail(Status::kInvalidArgument,
                     "interfrontal angle: a supraorbital notch lies "
                     "straight below or above the glabella (no axial direction)");
  }
  *degrees = std::acos(std::clamp(dot(left, right) / scale, -1.0, 1.0)) * 180.0 / M_PI;
  return Status::kOk;
}

}  // namespace ssm::cranio
