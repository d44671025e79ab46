// The statistics of thesis Table 6.1 for one direction of a surface distance (vertex or point
// samples, each with a weight: one third of its triangles' area, or 1 for a point of a cloud),
// and the one table of thresholds they count against. Used by the query (mesh against mesh)
// and by the scan fit (fitted instance against the target), so both report the same numbers.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace ssm::query {

// Table 6.1's thresholds (mm): DistanceSummary::fraction_above[k] counts beyond the k-th.
inline constexpr double kDistanceThresholds[3] = {2.0, 3.0, 4.0};
inline constexpr int kDistanceThresholdCount = 3;

struct DistanceSummary {
  double mean = 0;    // weighted
  double median = 0;  // weighted: the distance below which half the weight lies
  double rms = 0;     // weighted
  double max = 0;
  double weight = 0;  // total weight of the samples (mm^2 of area, or points for a cloud)
  double fraction_above[kDistanceThresholdCount] = {0, 0, 0};  // beyond kDistanceThresholds
  uint32_t sample_count = 0;  // samples summarised (in the ROI, with weight > 0)
};

// The sums over one side's samples that the symmetric measures of both sides are made of.
struct DistanceSums {
  double weighted = 0;          // sum of weight x distance
  double weighted_squares = 0;  // sum of weight x distance^2
};

// The summary of `count` samples already sorted by ascending distance: distance(i) and
// weight(i) return sample i's values (finite, weight > 0). Adds the side's sums to `sums`.
template <typename Distance, typename Weight>
DistanceSummary summarise_sorted(size_t count, Distance distance, Weight weight,
                                 DistanceSums* sums) {
  DistanceSummary out;
  double above[kDistanceThresholdCount] = {0, 0, 0};
  for (size_t i = 0; i < count; ++i) {
    const double d = distance(i);
    const double w = weight(i);
    out.weight += w;
    sums->weighted += w * d;
    sums->weighted_squares += w * d * d;
    for (int k = 0; k < kDistanceThresholdCount; ++k) {
      above[k] += d > kDistanceThresholds[k] ? w : 0.0;
    }
  }
  out.sample_count = static_cast<uint32_t>(count);
  if (count == 0 || !(out.weight > 0)) return out;
  out.mean = sums->weighted / out.weight;
  out.rms = std::sqrt(sums->weighted_squares / out.weight);
  out.max = distance(count - 1);
  for (int k = 0; k < kDistanceThresholdCount; ++k) out.fraction_above[k] = above[k] / out.weight;
  double cumulative = 0;
  for (size_t i = 0; i < count; ++i) {
    cumulative += weight(i);
    if (cumulative >= 0.5 * out.weight) {
      out.median = distance(i);
      break;
    }
  }
  return out;
}

// The symmetric measures over both sides' samples (0 without weight).
struct SymmetricDistances {
  double average = 0;  // ASD: weighted mean over both sides
  double rms = 0;      // RMSD
  double max = 0;      // MSD: the larger maximum (Hausdorff distance of the samples)
};

inline SymmetricDistances symmetric_distances(const DistanceSummary& a, const DistanceSums& sums_a,
                                              const DistanceSummary& b,
                                              const DistanceSums& sums_b) {
  SymmetricDistances out;
  const double weight = a.weight + b.weight;
  if (weight > 0) {
    out.average = (sums_a.weighted + sums_b.weighted) / weight;
    out.rms = std::sqrt((sums_a.weighted_squares + sums_b.weighted_squares) / weight);
  }
  out.max = std::max(a.max, b.max);
  return out;
}

}  // namespace ssm::query
