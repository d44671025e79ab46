#include "fit/template_readouts.h"

#include <cmath>
#include <cstdio>
#include <memory>

#include "core/result.h"

namespace ssm::fit {

size_t TemplateReadouter::workspace_bytes(const model::ModelView& view) {
  for (const char* name : kBaseLandmarkNames) {
    if (view.find_landmark(name) == model::ModelView::kNotFound) return 0;
  }
  const size_t faces = view.triangles.size() / 3;
  if (faces == 0 || view.point_count == 0) return 0;
  return 3 * size_t{view.point_count} * sizeof(float) + alignof(float) +
         cranio::SectionWorkspace::bytes_required(view.point_count, faces);
}

Status TemplateReadouter::init(const model::ModelView& view, Arena& arena, Diagnostics& diag) {
  ready_ = false;
  view_ = view;
  for (int l = 0; l < 4; ++l) {
    landmark_index_[l] = view.find_landmark(kBaseLandmarkNames[l]);
    if (landmark_index_[l] == model::ModelView::kNotFound) {
      return diag.fail(Status::kNotFound, "the model has no landmark %s", kBaseLandmarkNames[l]);
    }
  }
  const size_t faces = view.triangles.size() / 3;
  if (faces == 0 || view.point_count == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "template read-outs: the model has no triangles (the head indices are "
                     "plane sections of its surface)");
  }
  const Arena::Mark begin = arena.mark();
  if (arena.allocate_array(3 * size_t{view.point_count}, &instance_) != Status::kOk) {
    return diag.fail(Status::kOutOfMemory,
                     "template read-outs: the arena has %zu bytes free, %zu needed",
                     arena.available(), workspace_bytes(view));
  }
  if (const Status status = sections_.init(view.point_count, faces, arena, diag);
      status != Status::kOk) {
    arena.reset(begin);
    return status;
  }
  ready_ = true;
  return Status::kOk;
}

Status TemplateReadouter::compute(std::span<const float> positions, const ReadoutOptions& options,
                                  TemplateReadouts* out, Diagnostics& diag) {
  if (!ready_) {
    return diag.fail(Status::kInvalidArgument, "template read-outs: not initialised");
  }
  const size_t m3 = 3 * size_t{view_.point_count};
  if (positions.size() < m3) {
    return diag.fail(Status::kInvalidArgument,
                     "template read-outs: %zu coordinates, the model's instance has %zu",
                     positions.size(), m3);
  }
  positions = positions.first(m3);
  if (!std::isfinite(options.soft_tissue_mm) || options.soft_tissue_mm < 0) {
    return diag.fail(Status::kInvalidArgument,
                     "template read-outs: soft tissue %g mm (must be finite and >= 0)",
                     options.soft_tissue_mm);
  }
  TemplateReadouts r;
  // The landmarks as exact surface points: barycentric on their triangle, or a vertex.
  for (int l = 0; l < 4; ++l)
    view_.landmark_position(landmark_index_[l], positions, r.landmarks[l]);
  cranio::RegistryLandmarks registry_landmarks;
  for (int c = 0; c < 3; ++c) {
    registry_landmarks.porion_left[c] = r.landmarks[0][c];
    registry_landmarks.porion_right[c] = r.landmarks[1][c];
    registry_landmarks.nasion[c] = r.landmarks[2][c];
    registry_landmarks.occiput[c] = r.landmarks[3][c];
  }
  SSM_TRY(cranio::measure_definitions(positions, registry_landmarks, r.registry_mm, r.head_frame,
                                      diag));
  // The head indices describe the bone; the circumference at the skin adds the soft tissue
  // all round (2 pi t) to compare with the WHO tape measure.
  auto point_of = [&](int l) {
    return cranio::Vec3{r.landmarks[l][0], r.landmarks[l][1], r.landmarks[l][2]};
  };
  cranio::BaseLandmarks base;
  base.porion_left = point_of(0);
  base.porion_right = point_of(1);
  base.nasion = point_of(2);
  base.occiput = point_of(3);
  const MeshView mesh{positions, view_.triangles};
  cranio::Measurements head;
  Diagnostics indices_diag;
  if (cranio::measure_head(mesh, base, sections_, &head, indices_diag) == Status::kOk) {
    r.measured = true;
    r.head_circumference_bone_mm = head.head_circumference;
    r.head_circumference_skin_mm = head.head_circumference + 2 * M_PI * options.soft_tissue_mm;
    r.cephalic_index = head.cephalic_index;
    r.cvai = head.cvai;
    r.max_width_mm = head.max_width;
    r.max_length_mm = head.max_length;
    r.who =
        cranio::who_band_for(r.head_circumference_skin_mm / 10, options.age_months, options.sex);
  } else {
    std::snprintf(r.indices_error, sizeof r.indices_error, "%s", indices_diag.message());
    r.who = cranio::who_band_for(NAN, -1, cranio::WhoSex::kUnknown);
  }
  *out = r;
  return Status::kOk;
}

Status template_readouts(const model::ModelView& view, const TriangleMesh& mesh,
                         const ReadoutOptions& options, TemplateReadouts* out, Diagnostics& diag) {
  for (const char* name : kBaseLandmarkNames) {
    if (view.find_landmark(name) == model::ModelView::kNotFound) {
      return diag.fail(Status::kNotFound, "the model has no landmark %s", name);
    }
  }
  const size_t bytes = TemplateReadouter::workspace_bytes(view);
  std::unique_ptr<std::byte[]> memory(new std::byte[bytes == 0 ? 1 : bytes]);
  Arena arena(memory.get(), bytes);
  TemplateReadouter readouter;
  SSM_TRY(readouter.init(view, arena, diag));
  return readouter.compute(mesh.positions, options, out, diag);
}

}  // namespace ssm::fit
