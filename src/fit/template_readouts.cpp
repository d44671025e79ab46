#include "fit/template_readouts.h"

#include <cmath>
#include <utility>

#include "core/result.h"
#include "cranio/measurements.h"

namespace ssm::fit {

Status template_readouts(const model::ModelView& view, const TriangleMesh& mesh,
                         double soft_tissue_mm, TemplateReadouts* out, Diagnostics& diag) {
  TemplateReadouts r;
  // The landmarks as exact surface points: barycentric on their triangle, or a vertex.
  for (int l = 0; l < 4; ++l) {
    bool found = false;
    for (const auto& record : view.landmarks) {
      if (view.string(record.name_offset, record.name_length) != kBaseLandmarkNames[l]) continue;
      uint32_t vertices[3] = {record.element, record.element, record.element};
      double weights[3] = {1, 0, 0};
      if (record.kind != static_cast<uint32_t>(model::LandmarkKind::kVertex)) {
        for (int j = 0; j < 3; ++j) {
          vertices[j] = view.triangles[3 * size_t{record.element} + j];
          weights[j] = record.barycentric[j];
        }
      }
      for (int c = 0; c < 3; ++c) {
        r.landmarks[l][c] = 0;
        for (int j = 0; j < 3; ++j) {
          r.landmarks[l][c] += weights[j] * mesh.positions[3 * size_t{vertices[j]} + c];
        }
      }
      found = true;
    }
    if (!found) {
      return diag.fail(Status::kNotFound, "the model has no landmark %s", kBaseLandmarkNames[l]);
    }
  }
  cranio::RegistryLandmarks registry_landmarks;
  for (int c = 0; c < 3; ++c) {
    registry_landmarks.porion_left[c] = r.landmarks[0][c];
    registry_landmarks.porion_right[c] = r.landmarks[1][c];
    registry_landmarks.nasion[c] = r.landmarks[2][c];
    registry_landmarks.occiput[c] = r.landmarks[3][c];
  }
  SSM_TRY(cranio::measure_definitions(mesh.positions, registry_landmarks, r.registry_mm,
                                      r.head_frame, diag));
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
  cranio::Measurements head;
  Diagnostics indices_diag;
  if (cranio::measure_head(mesh.view(), base, &head, indices_diag) == Status::kOk) {
    r.measured = true;
    r.head_circumference_bone_mm = head.head_circumference;
    r.head_circumference_skin_mm = head.head_circumference + 2 * M_PI * soft_tissue_mm;
    r.cephalic_index = head.cephalic_index;
    r.cvai = head.cvai;
    r.max_width_mm = head.max_width;
    r.max_length_mm = head.max_length;
  } else {
    r.indices_error = indices_diag.message();
  }
  *out = std::move(r);
  return Status::kOk;
}

}  // namespace ssm::fit
