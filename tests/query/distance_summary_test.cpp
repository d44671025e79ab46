// The one Table 6.1 summary (query/distance_summary.h) against brute force over its
// definitions: weighted mean, RMS, median (the smallest distance with half the weight at or
// below it), maximum and the weight fractions beyond each threshold of the one table.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "query/distance_summary.h"

namespace ssm::query {
namespace {

struct Sample {
  double distance;
  double weight;
};

TEST(DistanceSummary, MatchesBruteForceOverItsDefinitions) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> distance(0.0, 6.0);
  std::uniform_real_distribution<double> weight(0.1, 3.0);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Sample> samples(1 + trial * 13);
    for (Sample& s : samples) s = {distance(rng), weight(rng)};
    std::sort(samples.begin(), samples.end(),
              [](const Sample& a, const Sample& b) { return a.distance < b.distance; });
    DistanceSums sums;
    const DistanceSummary got = summarise_sorted(
        samples.size(), [&](size_t i) { return samples[i].distance; },
        [&](size_t i) { return samples[i].weight; }, &sums);

    double total = 0, weighted = 0, squares = 0, largest = 0;
    for (const Sample& s : samples) {
      total += s.weight;
      weighted += s.weight * s.distance;
      squares += s.weight * s.distance * s.distance;
      largest = std::max(largest, s.distance);
    }
    double median = INFINITY;
    for (const Sample& candidate : samples) {
      double below = 0;
      for (const Sample& s : samples) below += s.distance <= candidate.distance ? s.weight : 0;
      if (below >= 0.5 * total) median = std::min(median, candidate.distance);
    }
    ASSERT_EQ(got.sample_count, samples.size());
    EXPECT_NEAR(got.weight, total, 1e-12 * total);
    EXPECT_NEAR(got.mean, weighted / total, 1e-12);
    EXPECT_NEAR(got.rms, std::sqrt(squares / total), 1e-12);
    EXPECT_EQ(got.max, largest);
    EXPECT_EQ(got.median, median);
    EXPECT_NEAR(sums.weighted, weighted, 1e-9);
    EXPECT_NEAR(sums.weighted_squares, squares, 1e-9);
    for (int k = 0; k < kDistanceThresholdCount; ++k) {
      double beyond = 0;
      for (const Sample& s : samples) beyond += s.distance > kDistanceThresholds[k] ? s.weight : 0;
      EXPECT_NEAR(got.fraction_above[k], beyond / total, 1e-12) << kDistanceThresholds[k];
    }
  }
}

TEST(DistanceSummary, ThresholdsAreTable61s) {
  EXPECT_EQ(kDistanceThresholdCount, 3);
  EXPECT_EQ(kDistanceThresholds[0], 2.0);
  EXPECT_EQ(kDistanceThresholds[1], 3.0);
  EXPECT_EQ(kDistanceThresholds[2], 4.0);
}

TEST(DistanceSummary, NoSamplesGiveZeros) {
  DistanceSums sums;
  const DistanceSummary got = summarise_sorted(
      0, [](size_t) { return 1.0; }, [](size_t) { return 1.0; }, &sums);
  EXPECT_EQ(got.sample_count, 0u);
  EXPECT_EQ(got.weight, 0.0);
  EXPECT_EQ(got.mean, 0.0);
  EXPECT_EQ(got.max, 0.0);
  const SymmetricDistances both = symmetric_distances(got, sums, got, sums);
  EXPECT_EQ(both.average, 0.0);
  EXPECT_EQ(both.rms, 0.0);
}

TEST(DistanceSummary, SymmetricMeasuresPoolBothSides) {
  // Side a: distances 1 (weight 1) and 3 (weight 1); side b: distance 2 (weight 2).
  const double da[] = {1, 3}, wa[] = {1, 1}, db[] = {2}, wb[] = {2};
  DistanceSums sa, sb;
  const DistanceSummary a = summarise_sorted(
      2, [&](size_t i) { return da[i]; }, [&](size_t i) { return wa[i]; }, &sa);
  const DistanceSummary b = summarise_sorted(
      1, [&](size_t i) { return db[i]; }, [&](size_t i) { return wb[i]; }, &sb);
  const SymmetricDistances both = symmetric_distances(a, sa, b, sb);
  EXPECT_DOUBLE_EQ(both.average, (1 + 3 + 4) / 4.0);
  EXPECT_DOUBLE_EQ(both.rms, std::sqrt((1 + 9 + 8) / 4.0));
  EXPECT_EQ(both.max, 3.0);
  EXPECT_EQ(a.median, 1.0);  // half the weight lies at or below 1
}

}  // namespace
}  // namespace ssm::query
