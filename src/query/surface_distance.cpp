#include "query/surface_distance.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ssm::query {
namespace {

struct WeightedDistance {
  float distance;
  float weight;
};

struct OneSidedJob {
  const TriangleScene* from;
  const TriangleScene* to;
  const uint8_t* roi;
  WeightedDistance* samples;  // one per vertex of `from`; weight 0 = not sampled
};

void measure_range(void* user, size_t begin, size_t end, unsigned /*worker*/) {
  auto* job = static_cast<OneSidedJob*>(user);
  const float* positions = job->from->positions().data();
  const float* areas = job->from->vertex_areas().data();
  const float infinity = std::numeric_limits<float>::infinity();
  // Consecutive vertices of a mesh are usually close: the previous answer seeds the next search.
  uint32_t hint = kInvalidId;
  for (size_t i = begin; i < end; ++i) {
    WeightedDistance& sample = job->samples[i];
    if ((job->roi != nullptr && job->roi[i] == 0) || !(areas[i] > 0)) {
      sample = {std::numeric_limits<float>::quiet_NaN(), 0};
      continue;
    }
    ClosestPoint closest;
    sample.distance = job->to->closest_point(positions + 3 * i, infinity, &closest, &hint)
                          ? closest.distance
                          : std::numeric_limits<float>::quiet_NaN();
    sample.weight = areas[i];
  }
}

// The summary of one side; reorders `samples` (sorted by distance) and drops the unsampled.
DistanceSummary summarise(WeightedDistance* samples, size_t count, DistanceSums* sums) {
  size_t kept = 0;
  for (size_t i = 0; i < count; ++i) {
    if (samples[i].weight > 0 && std::isfinite(samples[i].distance)) {
      samples[kept++] = samples[i];
    }
  }
  std::sort(samples, samples + kept, [](const WeightedDistance& x, const WeightedDistance& y) {
    return x.distance < y.distance;
  });
  return summarise_sorted(
      kept, [samples](size_t i) { return static_cast<double>(samples[i].distance); },
      [samples](size_t i) { return static_cast<double>(samples[i].weight); }, sums);
}

// Sampled vertices whose weight (area) or distance came out non-finite: float overflow from
// coordinates too large, which summarise() would otherwise drop without a word.
struct Overflow {
  size_t sampled = 0;
  size_t areas = 0;
  size_t distances = 0;
};

// The largest coordinate magnitude of a scene (to say which mesh is too large).
double largest_coordinate(const TriangleScene& scene) {
  double largest = 0;
  for (const float c : scene.positions()) {
    largest = std::max(largest, static_cast<double>(std::fabs(c)));
  }
  return largest;
}

Status measure_side(const TriangleScene& from, const TriangleScene& to, const uint8_t* roi,
                    float* per_vertex, WeightedDistance* samples, DistanceSummary* summary,
                    DistanceSums* sums, Overflow* overflow) {
  OneSidedJob job{&from, &to, roi, samples};
  from.device().pool().parallel_for(from.vertex_count(), 256, measure_range, &job);
  for (uint32_t i = 0; i < from.vertex_count(); ++i) {
    if (samples[i].weight > 0) {
      ++overflow->sampled;
      if (!std::isfinite(samples[i].weight)) {
        ++overflow->areas;
      } else if (!std::isfinite(samples[i].distance)) {
        ++overflow->distances;
      }
    }
  }
  if (per_vertex != nullptr) {
    for (uint32_t i = 0; i < from.vertex_count(); ++i) {
      per_vertex[i] =
          samples[i].weight > 0 ? samples[i].distance : std::numeric_limits<float>::quiet_NaN();
    }
  }
  *summary = summarise(samples, from.vertex_count(), sums);
  return Status::kOk;
}

}  // namespace

size_t surface_distance_scratch_bytes(uint32_t vertex_count_a, uint32_t vertex_count_b) {
  return sizeof(WeightedDistance) * std::max(vertex_count_a, vertex_count_b) + 64;
}

Status surface_distance(const TriangleScene& a, const TriangleScene& b,
                        const SurfaceDistanceOptions& options, Arena& scratch,
                        SurfaceDistanceReport* report, Diagnostics& diag) {
  if (report == nullptr) {
    return diag.fail(Status::kNullArgument, "surface distance: report is NULL");
  }
  if (&a.device() != &b.device()) {
    return diag.fail(Status::kInvalidArgument,
                     "surface distance: the two scenes belong to different contexts");
  }
  const Arena::Mark mark = scratch.mark();
  std::span<WeightedDistance> samples;
  if (scratch.allocate_array<WeightedDistance>(std::max(a.vertex_count(), b.vertex_count()),
                                               &samples) != Status::kOk) {
    return diag.fail(
        Status::kOutOfMemory, "surface distance: needs %zu bytes of arena scratch, %zu are free",
        surface_distance_scratch_bytes(a.vertex_count(), b.vertex_count()), scratch.available());
  }
  *report = SurfaceDistanceReport{};
  DistanceSums sums_a;
  DistanceSums sums_b;
  Overflow overflow_a;
  Overflow overflow_b;
  (void)measure_side(a, b, options.roi_a, options.per_vertex_a, samples.data(), &report->a_to_b,
                     &sums_a, &overflow_a);
  (void)measure_side(b, a, options.roi_b, options.per_vertex_b, samples.data(), &report->b_to_a,
                     &sums_b, &overflow_b);
  scratch.reset(mark);

  // Overflow first, naming the mesh that causes it: a vertex area overflows from its own mesh's
  // coordinates; a distance from either mesh's, so the larger one is named.
  const double largest_a = largest_coordinate(a);
  const double largest_b = largest_coordinate(b);
  for (int side = 0; side < 2; ++side) {
    const Overflow& o = side == 0 ? overflow_a : overflow_b;
    const char* self = side == 0 ? "A" : "B";
    const char* other = side == 0 ? "B" : "A";
    const double largest_self = side == 0 ? largest_a : largest_b;
    const double largest_other = side == 0 ? largest_b : largest_a;
    if (o.areas > 0) {
      *report = SurfaceDistanceReport{};
      return diag.fail(Status::kNonFinite,
                       "surface distance: mesh %s is too large: the areas of %zu of its vertices "
                       "overflow (coordinates up to %g)",
                       self, o.areas, largest_self);
    }
    if (o.distances > 0) {
      const bool self_larger = largest_self >= largest_other;
      *report = SurfaceDistanceReport{};
      return diag.fail(Status::kNonFinite,
                       "surface distance: mesh %s is too large: %zu distances from mesh %s to "
                       "mesh %s overflow (coordinates up to %g in mesh %s and %g in mesh %s)",
                       self_larger ? self : other, o.distances, self, other, largest_self, self,
                       largest_other, other);
    }
  }
  if (report->a_to_b.sample_count == 0 || report->b_to_a.sample_count == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "surface distance: no vertex with area to sample on side %s (empty ROI?)",
                     report->a_to_b.sample_count == 0 ? "A" : "B");
  }
  const SymmetricDistances symmetric =
      symmetric_distances(report->a_to_b, sums_a, report->b_to_a, sums_b);
  report->average_symmetric = symmetric.average;
  report->rms_symmetric = symmetric.rms;
  report->max_symmetric = symmetric.max;
  report->squared_symmetric = sums_a.weighted_squares / report->a_to_b.weight +
                              sums_b.weighted_squares / report->b_to_a.weight;
  return Status::kOk;
}

}  // namespace ssm::query
