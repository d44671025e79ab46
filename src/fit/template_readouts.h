// The clinical read-outs of a fitted cranial template (thesis Sec. 6.4), computed on the exact
// landmark surface points of the model: the head frame and every registry measurement
// (cranio/measurement_registry.h), the head indices of cranio/measurements.h (head
// circumference at bone and skin level, cephalic index, CVAI, maximum width and length) and the
// WHO 2006 band of the skin-level circumference for an age and sex. One computation for every
// caller: TemplateReadouter is kernel code (its workspace from an arena at open, compute()
// allocates nothing; the C ABI's template calls use it), template_readouts() runs it on heap
// scratch for the tools.
#pragma once

#include <cstddef>
#include <span>

#include "core/arena.h"
#include "core/diagnostics.h"
#include "core/status.h"
#include "cranio/head_indices.h"
#include "cranio/measurement_registry.h"
#include "cranio/who_head_circumference.h"
#include "mesh/triangle_mesh.h"
#include "model/model_file.h"

namespace ssm::fit {

// The base landmarks the read-outs need, in this order.
inline constexpr const char* kBaseLandmarkNames[4] = {"porion_left", "porion_right", "nasion",
                                                      "occiput"};

struct ReadoutOptions {
  // Skin to bone all round (mm): the circumference at the skin is the bone's + 2 pi x this.
  double soft_tissue_mm = 0;
  // For the WHO band: age in whole months (-1 unknown; the table covers 1..24) and sex.
  int age_months = -1;
  cranio::WhoSex sex = cranio::WhoSex::kUnknown;
};

struct TemplateReadouts {
  double landmarks[4][3] = {};  // kBaseLandmarkNames on the template, model frame (mm)
  double head_frame[12] = {};   // origin, lateral, forward, up (measure_definitions)
  double registry_mm[cranio::kRegistryMeasurementCount] = {};  // bone level
  // The head indices; `measured` false (and `indices_error` why) when the template's sections
  // do not give them - the rest above is still valid.
  bool measured = false;
  char indices_error[Diagnostics::kCapacity] = {};
  double head_circumference_bone_mm = 0;
  double head_circumference_skin_mm = 0;  // bone + 2 pi x soft tissue (the WHO tape measure)
  double cephalic_index = 0;
  double cvai = 0;
  double max_width_mm = 0;
  double max_length_mm = 0;
  // The skin-level circumference against the WHO table: code kUnknown (centiles 0) without
  // the indices, an age in the table or a sex.
  cranio::WhoComparison who;
};

class TemplateReadouter {
 public:
  // The workspace for instances of `view`: a template's vertices (3m floats) and the plane
  // sections of its triangles. 0 for a model init() refuses.
  static size_t workspace_bytes(const model::ModelView& view);
  // kNotFound: the model lacks a base landmark (named); kInvalidArgument: no triangles;
  // kOutOfMemory: the arena is too small.
  [[nodiscard]] Status init(const model::ModelView& view, Arena& arena, Diagnostics& diag);
  bool ready() const { return ready_; }
  // Room for one instance of the model (3m floats), for callers that have none of their own.
  std::span<float> instance() { return instance_; }

  // The read-outs of the instance `positions` (3m floats, model frame). Errors: kInvalidArgument
  // (too few positions, bad options), measure_definitions' (a degenerate frame, non-finite
  // coordinates). Allocates nothing.
  [[nodiscard]] Status compute(std::span<const float> positions, const ReadoutOptions& options,
                               TemplateReadouts* out, Diagnostics& diag);

 private:
  model::ModelView view_;
  uint32_t landmark_index_[4] = {};
  std::span<float> instance_;
  cranio::SectionWorkspace sections_;
  bool ready_ = false;
};

// The read-outs of `mesh` (an instance of `view`: its vertices, model frame) by a
// TemplateReadouter on heap scratch. Errors as init() and compute(). Modelling code.
[[nodiscard]] Status template_readouts(const model::ModelView& view, const TriangleMesh& mesh,
                                       const ReadoutOptions& options, TemplateReadouts* out,
                                       Diagnostics& diag);

}  // namespace ssm::fit
