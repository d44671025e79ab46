// The liver pipeline's recipe (liver_pipeline.h: the Table 5.1 steps and their parameters) as a
// JSON file, so that a run can be changed without recompiling:
//
//   {"format": "ssmkit-liver-recipe", "version": 1, "steps": [
//     {"kind": "preprocess", "name": "1 Preproc", "passes": [
//        {"time": 30, "time_step": 5, "lambda": 3.16..., "sigma_mm": 3}, ...]},
//     {"kind": "init", "name": "2 Init", "position": "box_centre"},   (or [x, y, z] mm, or
//        "lungs" with "reference_angle_deg" and "gap_mm", both optional: initial_position.h)
//     {"kind": "estimate", "name": "3 Estimate", "tumour": true},
//     {"kind": "ssm", "name": "4 Opt-SSM pose", "shape": false, "modes": 0,
//      "profile_length_mm": 50, "profile_samples": 50, "epsilon_mm": 0.1,
//      "max_iterations": 30, "min_scale": 0.5, "max_scale": 1.5, "weight_limit": 3,
//      "noise_variance_mm2": 1, "g_min": "zero"},                  (or "liver_or_tumour")
//     {"kind": "remesh", "name": "12 Remeshing"},
//     {"kind": "cffd", "name": "13 Opt-CFFD", "band_radius_mm": 10, "profile_length_mm": 30,
//      "profile_samples": 60, "epsilon_mm": 0.04, "max_iterations": 30,
//      "g_min": "liver_or_tumour"},
//     {"kind": "fill_slices", "name": "15 FillAllSlices"}]}
//
// Every step may carry "only_without_tumour" (default false). A field a step's kind does not
// have, a missing one, a wrong type or a value out of range is refused with a message naming
// the step (number and name) and the field; the writer puts every field, numbers with the
// fewest digits (15 to 17) that read back exactly, so a recipe reads back equal (tested).
//
// Modelling code: uses the heap.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "segment/liver_pipeline.h"

namespace ssm {

std::string recipe_json(const std::vector<PipelineStep>& steps);

// `source` names the text in messages (a file name). kMalformed with the step and field named.
Status parse_recipe_json(std::string_view text, const char* source, std::vector<PipelineStep>* out,
                         Diagnostics& diag);

Status read_recipe_json(const char* path, std::vector<PipelineStep>* out, Diagnostics& diag);
Status write_recipe_json(const char* path, const std::vector<PipelineStep>& steps,
                         Diagnostics& diag);  // atomically

}  // namespace ssm
