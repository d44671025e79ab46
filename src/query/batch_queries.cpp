#include "query/batch_queries.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

namespace ssm::query {
namespace {

constexpr size_t kGrain = 512;  // queries per work item: amortises the atomic, balances load

// Corner weights (1 - u - v, u, v) of query i, or NaN when nothing was found.
void write_barycentrics(float* out, size_t i, bool found, float u, float v) {
  if (out == nullptr) return;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  float* b = out + 3 * i;
  b[0] = found ? 1 - u - v : nan;
  b[1] = found ? u : nan;
  b[2] = found ? v : nan;
}

struct ClosestJob {
  const TriangleScene* scene;
  const float* points;
  float max_distance;
  bool signed_distances;
  ClosestPointOutputs out;
  const uint64_t* order;  // nullptr: input order; else (code << 32 | offset) from `first`
  size_t first;
};

// hint: the record of the previous query of this range (queries in Morton order are close, so
// its triangle is a tight first bound).
void closest_one(const ClosestJob* job, size_t i, uint32_t* hint) {
  const float infinity = std::numeric_limits<float>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  {
    ClosestPoint c;
    const bool found =
        job->signed_distances
            ? job->scene->signed_closest_point(job->points + 3 * i, job->max_distance, &c, hint)
            : job->scene->closest_point(job->points + 3 * i, job->max_distance, &c, hint);
    if (job->out.points != nullptr) {
      for (int k = 0; k < 3; ++k) job->out.points[3 * i + k] = found ? c.point[k] : nan;
    }
    if (job->out.triangles != nullptr) job->out.triangles[i] = found ? c.triangle : kInvalidId;
    write_barycentrics(job->out.barycentrics, i, found, c.u, c.v);
    if (job->out.distances != nullptr) job->out.distances[i] = found ? c.distance : infinity;
  }
}

void closest_range(void* user, size_t begin, size_t end, unsigned /*worker*/) {
  const auto* job = static_cast<const ClosestJob*>(user);
  if (job->order == nullptr) {
    for (size_t i = begin; i < end; ++i) closest_one(job, i, nullptr);
    return;
  }
  uint32_t hint = kInvalidId;
  // The input and output slots of queries in Morton order are scattered over the arrays:
  // fetch them a few queries ahead so the misses overlap the current query's work.
  constexpr size_t kAhead = 8;
  for (size_t k = begin; k < end; ++k) {
    if (k + kAhead < end) {
      const size_t ahead = job->first + static_cast<uint32_t>(job->order[k + kAhead]);
      __builtin_prefetch(job->points + 3 * ahead);
      if (job->out.points != nullptr) __builtin_prefetch(job->out.points + 3 * ahead, 1);
      if (job->out.triangles != nullptr) __builtin_prefetch(job->out.triangles + ahead, 1);
      if (job->out.distances != nullptr) __builtin_prefetch(job->out.distances + ahead, 1);
      if (job->out.barycentrics != nullptr)
        __builtin_prefetch(job->out.barycentrics + 3 * ahead, 1);
    }
    closest_one(job, job->first + static_cast<uint32_t>(job->order[k]), &hint);
  }
}

struct RayJob {
  const TriangleScene* scene;
  const float* origins;
  const float* directions;
  float t_far;
  FirstHitOutputs hits;
  float* thickness;
  uint32_t* crossings;
  std::atomic<size_t> unresolved{0};
  std::atomic<size_t> overflowed{0};
};

Ray make_ray(const RayJob& job, size_t i, float t_far) {
  Ray ray;
  for (int k = 0; k < 3; ++k) {
    ray.origin[k] = job.origins[3 * i + k];
    ray.direction[k] = job.directions[3 * i + k];
  }
  ray.t_far = t_far;
  return ray;
}

void first_hit_range(void* user, size_t begin, size_t end, unsigned /*worker*/) {
  auto* job = static_cast<RayJob*>(user);
  const float infinity = std::numeric_limits<float>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (size_t i = begin; i < end; ++i) {
    const Ray ray = make_ray(*job, i, job->t_far);
    RayHit hit;
    const bool found = job->scene->first_hit(ray, &hit);
    if (job->hits.t != nullptr) job->hits.t[i] = found ? hit.t : infinity;
    if (job->hits.triangles != nullptr) job->hits.triangles[i] = found ? hit.triangle : kInvalidId;
    write_barycentrics(job->hits.barycentrics, i, found, hit.u, hit.v);
    if (job->hits.points != nullptr) {
      for (int k = 0; k < 3; ++k) {
        job->hits.points[3 * i + k] = found ? ray.origin[k] + hit.t * ray.direction[k] : nan;
      }
    }
  }
}

void thickness_range(void* user, size_t begin, size_t end, unsigned worker) {
  auto* job = static_cast<RayJob*>(user);
  size_t unresolved = 0;
  size_t overflowed = 0;
  for (size_t i = begin; i < end; ++i) {
    Ray ray = make_ray(*job, i, std::numeric_limits<float>::infinity());
    // Thickness is a length: cast along the unit direction (callers need not normalise).
    // In double: the squares of a tiny (1e-30) or huge (1e18) float direction stay in range.
    const double length = std::sqrt(static_cast<double>(ray.direction[0]) * ray.direction[0] +
                                    static_cast<double>(ray.direction[1]) * ray.direction[1] +
                                    static_cast<double>(ray.direction[2]) * ray.direction[2]);
    for (int k = 0; k < 3; ++k) {
      ray.direction[k] = static_cast<float>(ray.direction[k] / length);
    }
    ThicknessResult result;
    const Status status = job->scene->thickness(ray, worker, &result);
    if (status == Status::kNotConverged) ++unresolved;
    if (status == Status::kBufferTooSmall) ++overflowed;
    if (status != Status::kOk) result.thickness = std::numeric_limits<float>::quiet_NaN();
    if (job->thickness != nullptr) job->thickness[i] = result.thickness;
    if (job->crossings != nullptr) job->crossings[i] = result.crossings;
  }
  job->unresolved.fetch_add(unresolved, std::memory_order_relaxed);
  job->overflowed.fetch_add(overflowed, std::memory_order_relaxed);
}

// Sorts (code << 32 | index) entries by their 30-bit code, ties in index order: the order
// std::sort gives, since indices increase in input order. Three stable 10-bit counting passes
// (LSD) through `buffer`, then one copy back: a few times faster than std::sort on 64k entries.
void radix_sort_by_code(std::span<uint64_t> entries, std::span<uint64_t> buffer) {
  constexpr int kBits = 10;
  constexpr size_t kBuckets = size_t{1} << kBits;
  std::span<uint64_t> from = entries;
  std::span<uint64_t> to = buffer;
  for (int pass = 0; pass < 3; ++pass) {
    const int shift = 32 + kBits * pass;
    size_t counts[kBuckets] = {};
    for (const uint64_t e : from) ++counts[(e >> shift) & (kBuckets - 1)];
    size_t offset = 0;
    for (size_t& c : counts) {
      const size_t n = c;
      c = offset;
      offset += n;
    }
    for (const uint64_t e : from) to[counts[(e >> shift) & (kBuckets - 1)]++] = e;
    std::swap(from, to);
  }
  std::copy(from.begin(), from.end(), entries.begin());  // three passes end in `buffer`
}

}  // namespace

void closest_points(const TriangleScene& scene, const float* points, size_t count,
                    float max_distance, bool signed_distances, const ClosestPointOutputs& out) {
  ClosestJob job{&scene, points, max_distance, signed_distances, out, nullptr, 0};
  const std::span<uint64_t> scratch = scene.batch_order_scratch();
  const std::span<uint64_t> order = scratch.first(scratch.size() / 2);
  const std::span<uint64_t> buffer = scratch.last(scratch.size() / 2);
  if (order.empty() || count < 2 * kGrain) {
    scene.device().pool().parallel_for(count, kGrain, closest_range, &job);
    return;
  }
  // Morton order: consecutive queries then reuse the BVH nodes and triangle records already in
  // cache. Results still go to each query's own slot.
  for (size_t first = 0; first < count; first += order.size()) {
    const size_t n = std::min(order.size(), count - first);
    for (size_t i = 0; i < n; ++i) {
      order[i] = uint64_t{scene.morton_code(points + 3 * (first + i))} << 32 | i;
    }
    radix_sort_by_code(order.first(n), buffer.first(n));
    job.order = order.data();
    job.first = first;
    scene.device().pool().parallel_for(n, kGrain, closest_range, &job);
  }
}

Status check_rays(const float* origins, const float* directions, size_t count, Diagnostics& diag) {
  for (size_t i = 0; i < count; ++i) {
    for (int part = 0; part < 2; ++part) {
      const float* v = (part == 0 ? origins : directions) + 3 * i;
      const char* what = part == 0 ? "origin" : "direction";
      for (int k = 0; k < 3; ++k) {
        if (!std::isfinite(v[k])) {
          return diag.fail(Status::kNonFinite, "ray %zu %s %c is not finite (%g)", i, what,
                           "xyz"[k], static_cast<double>(v[k]));
        }
        if (std::fabs(v[k]) > kMaxRayCoordinate) {
          return diag.fail(Status::kInvalidArgument,
                           "ray %zu %s %c is %g, outside +-%g (the largest Embree traces)", i, what,
                           "xyz"[k], static_cast<double>(v[k]),
                           static_cast<double>(kMaxRayCoordinate));
        }
      }
    }
    const float* d = directions + 3 * i;
    if (d[0] == 0 && d[1] == 0 && d[2] == 0) {
      return diag.fail(Status::kInvalidArgument, "ray direction %zu is zero", i);
    }
  }
  return Status::kOk;
}

void first_hits(const TriangleScene& scene, const float* origins, const float* directions,
                size_t count, float t_far, const FirstHitOutputs& out) {
  RayJob job;
  job.scene = &scene;
  job.origins = origins;
  job.directions = directions;
  job.t_far = t_far;
  job.hits = out;
  job.thickness = nullptr;
  job.crossings = nullptr;
  scene.device().pool().parallel_for(count, kGrain, first_hit_range, &job);
}

void thickness(const TriangleScene& scene, const float* origins, const float* directions,
               size_t count, float* thickness_out, uint32_t* crossings_out, size_t* unresolved,
               size_t* overflowed) {
  RayJob job;
  job.scene = &scene;
  job.origins = origins;
  job.directions = directions;
  job.t_far = std::numeric_limits<float>::infinity();
  job.thickness = thickness_out;
  job.crossings = crossings_out;
  scene.device().pool().parallel_for(count, kGrain / 4, thickness_range, &job);
  if (unresolved != nullptr) *unresolved = job.unresolved.load();
  if (overflowed != nullptr) *overflowed = job.overflowed.load();
}

}  // namespace ssm::query
