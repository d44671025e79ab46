// The clinical read-outs of a fitted cranial template (thesis Sec. 6.4), computed on the exact
// landmark surface points of the model: the head frame and every registry measurement
// (cranio/measurement_registry.h), and the head indices of src/cranio/measurements.h (head
// circumference at bone and skin level, cephalic index, CVAI, maximum width and length).
// Modelling code (heap allowed); the kernel does not call it.
#pragma once

#include <span>
#include <string>

#include "core/diagnostics.h"
#include "core/status.h"
#include "cranio/measurement_registry.h"
#include "mesh/triangle_mesh.h"
#include "model/model_file.h"

namespace ssm::fit {

// The base landmarks the read-outs need, in this order.
inline constexpr const char* kBaseLandmarkNames[4] = {"porion_left", "porion_right", "nasion",
                                                      "occiput"};

struct TemplateReadouts {
  double landmarks[4][3] = {};  // kBaseLandmarkNames on the template, model frame (mm)
  double head_frame[12] = {};   // origin, lateral, forward, up (measure_definitions)
  double registry_mm[cranio::kRegistryMeasurementCount] = {};  // bone level
  // The head indices; `measured` false (and `indices_error` why) when the template's sections
  // do not give them - the rest above is still valid.
  bool measured = false;
  std::string indices_error;
  double head_circumference_bone_mm = 0;
  double head_circumference_skin_mm = 0;  // bone + 2 pi x soft tissue (the WHO tape measure)
  double cephalic_index = 0;
  double cvai = 0;
  double max_width_mm = 0;
  double max_length_mm = 0;
};

// The read-outs of `mesh` (an instance of `view`: its vertices, model frame) with a soft tissue
// of `soft_tissue_mm` all round. kNotFound: the model lacks a base landmark (named);
// measure_definitions' errors (a degenerate frame, non-finite coordinates).
[[nodiscard]] Status template_readouts(const model::ModelView& view, const TriangleMesh& mesh,
                                       double soft_tissue_mm, TemplateReadouts* out,
                                       Diagnostics& diag);

}  // namespace ssm::fit
