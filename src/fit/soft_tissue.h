// Skin-to-bone soft-tissue thickness: the one table behind both the measurement template (the
// caliper readings brought to the bone) and the skin-scan fit (the bone surface placed this far
// inside the scanned skin, along the normals).
//
// An ASSUMPTION: none of the norms this project has measures infant scalp thickness
// (docs/cranial-template.md), so every region of the cranial model gets the same 3 mm; the
// table is per region so that a measured thickness can go in where it is known. A model vertex
// in no listed region gets kDefaultSoftTissueMm. Callers may give their own thickness per
// contact point (template) or per model vertex (skin fit).
#pragma once

#include <span>
#include <string_view>

#include "model/model_file.h"

namespace ssm::fit {

inline constexpr double kDefaultSoftTissueMm = 3.0;
// Soft tissue is accepted in [0, kMaxSoftTissueMm) mm (per contact or per vertex).
inline constexpr double kMaxSoftTissueMm = 30.0;

struct SoftTissueRegion {
  const char* region;  // a region name of the model (the cranial model's four)
  double thickness_mm;
};
inline constexpr SoftTissueRegion kSoftTissueTable[] = {
    {"left_upper", kDefaultSoftTissueMm},
    {"right_upper", kDefaultSoftTissueMm},
    {"left_orbital", kDefaultSoftTissueMm},
    {"right_orbital", kDefaultSoftTissueMm},
};

// The table's thickness for a region name; kDefaultSoftTissueMm for a name it does not list.
double soft_tissue_mm(std::string_view region);

// Per model vertex (out: view.point_count values): the table's thickness of the vertex's region
// (a vertex in two regions gets the larger), kDefaultSoftTissueMm outside all regions.
// Allocates nothing.
void soft_tissue_per_vertex(const model::ModelView& view, std::span<double> out);

}  // namespace ssm::fit
