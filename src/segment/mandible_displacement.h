// The mandible's displacement rule for low-dose CT (Lamecker 2008, Sec. 5.4, Fig. 5.7): the
// profile across the mandible's surface shows two peaks where the ray crosses the cortical
// bone on both sides of the marrow (twin peak) in the lower jaw, one peak in the thin upper
// part. At a vertex:
//   1. sample a profile along the outward normal, half inside and half outside (profiles.h);
//   2. smooth it (Gaussian, SD `smoothing_samples` samples, the border value beyond the ends);
//   3. detect the two major peaks (the two largest local maxima of the smoothed profile);
//   4. if their magnitudes differ significantly - the smaller below `significant_ratio` times
//      the larger - discard the smaller;
//   5. move outwards from the right (outer) peak to the point of inflection: the first sample
//      past the peak at which the profile stops falling faster (the steepest descent of the
//      outer flank; for a blurred edge the edge itself).
// Readings where the text leaves a choice: "significantly" is `significant_ratio` (0.5); a
// peak must rise above `minimum_peak` (the bone threshold) to count; a profile without a peak,
// or whose outer peak has no falling flank inside the profile, gives no displacement (w = 0).
// The teeth region, which the thesis leaves out, is the caller's to leave out (a weight of 0).
//
// Modelling code: uses the heap.
#pragma once

#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "geometry/vec3.h"
#include "image/image.h"
#include "segment/profiles.h"

namespace ssm {

struct MandibleRuleOptions {
  double smoothing_samples = 1;    // Gaussian SD of step 2, in samples (0: none)
  double significant_ratio = 0.5;  // step 4
  double minimum_peak = -1e30;     // a local maximum at or below this is no peak
};

struct MandibleDecision {
  int index = 0;      // 0-based sample of the suggested position
  double weight = 0;  // 1 when a position was found, else 0
  int peaks = 0;      // the peaks kept after step 4 (0, 1 or 2)
};

MandibleDecision mandible_profile_decision(std::span<const double> profile,
                                           const MandibleRuleOptions& options);

// The rule at every vertex: displacements[v] = w (x_n - x). kInvalidArgument: N_p < 3, L <= 0,
// a negative smoothing or a ratio outside [0, 1].
Status mandible_displacements(const Image& image, std::span<const float> positions,
                              std::span<const uint32_t> triangles, const ProfileGeometry& geometry,
                              const MandibleRuleOptions& options, std::vector<geometry::Vec3d>* out,
                              std::vector<double>* weights, Diagnostics& diag);

}  // namespace ssm
