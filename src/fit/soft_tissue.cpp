#include "fit/soft_tissue.h"

#include <algorithm>

namespace ssm::fit {

double soft_tissue_mm(std::string_view region) {
  for (const SoftTissueRegion& row : kSoftTissueTable) {
    if (region == row.region) return row.thickness_mm;
  }
  return kDefaultSoftTissueMm;
}

void soft_tissue_per_vertex(const model::ModelView& view, std::span<double> out) {
  const size_t m = std::min<size_t>(out.size(), view.point_count);
  std::fill(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(m), -1.0);
  for (size_t r = 0; r < view.regions.size(); ++r) {
    const double t =
        soft_tissue_mm(view.string(view.regions[r].name_offset, view.regions[r].name_length));
    for (uint32_t v : view.region(r)) {
      if (v < m) out[v] = std::max(out[v], t);
    }
  }
  for (size_t v = 0; v < m; ++v) {
    if (out[v] < 0) out[v] = kDefaultSoftTissueMm;
  }
}

}  // namespace ssm::fit
