#include "xray/thickness_image.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

namespace ssm::xray {

namespace {

struct RowJob {
  const query::TriangleScene* scene;
  const Camera* camera;
  float* out;
  std::atomic<size_t> unresolved{0};
  std::atomic<size_t> overflowed{0};
  std::atomic<size_t> covered{0};
};

void thickness_rows(void* user, size_t begin, size_t end, unsigned worker) {
  auto* job = static_cast<RowJob*>(user);
  const Camera& c = *job->camera;
  size_t unresolved = 0;
  size_t overflowed = 0;
  size_t covered = 0;
  query::Ray ray;
  for (int k = 0; k < 3; ++k) ray.origin[k] = static_cast<float>(c.source[k]);
  for (size_t row = begin; row < end; ++row) {
    float* line = job->out + row * c.width;
    for (uint32_t column = 0; column < c.width; ++column) {
      double origin[3];
      double direction[3];
      back_project(c, column, static_cast<double>(row), origin, direction);
      for (int k = 0; k < 3; ++k) ray.direction[k] = static_cast<float>(direction[k]);
      query::ThicknessResult result;
      const Status status = job->scene->thickness(ray, worker, &result);
      if (status == Status::kNotConverged) ++unresolved;
      if (status == Status::kBufferTooSmall) ++overflowed;
      if (status != Status::kOk) result.thickness = std::numeric_limits<float>::quiet_NaN();
      if (result.thickness > 0) ++covered;
      line[column] = result.thickness;
    }
  }
  job->unresolved.fetch_add(unresolved, std::memory_order_relaxed);
  job->overflowed.fetch_add(overflowed, std::memory_order_relaxed);
  job->covered.fetch_add(covered, std::memory_order_relaxed);
}

struct MaskJob {
  const query::TriangleScene* scene;
  const Camera* camera;
  uint8_t* out;
  std::atomic<size_t> covered{0};
};

void silhouette_rows(void* user, size_t begin, size_t end, unsigned) {
  auto* job = static_cast<MaskJob*>(user);
  const Camera& c = *job->camera;
  size_t covered = 0;
  query::Ray ray;
  for (int k = 0; k < 3; ++k) ray.origin[k] = static_cast<float>(c.source[k]);
  for (size_t row = begin; row < end; ++row) {
    uint8_t* line = job->out + row * c.width;
    for (uint32_t column = 0; column < c.width; ++column) {
      double origin[3];
      double direction[3];
      back_project(c, column, static_cast<double>(row), origin, direction);
      for (int k = 0; k < 3; ++k) ray.direction[k] = static_cast<float>(direction[k]);
      query::RayHit hit;
      line[column] = job->scene->first_hit(ray, &hit) ? 1 : 0;
      covered += line[column];
    }
  }
  job->covered.fetch_add(covered, std::memory_order_relaxed);
}

// The checks both projections share.
Status check_projection(const Camera& camera, const void* out, size_t count, const char* what,
                        Diagnostics& diag) {
  if (out == nullptr) {
    return diag.fail(Status::kNullArgument, "%s: output is NULL", what);
  }
  const Status status = validate_camera(camera, diag);
  if (status != Status::kOk) return status;
  const size_t pixels = size_t{camera.width} * camera.height;
  if (count < pixels) {
    return diag.fail(Status::kBufferTooSmall,
                     "%s: output holds %zu pixels, the %u x %u camera needs %zu", what, count,
                     camera.width, camera.height, pixels);
  }
  for (int k = 0; k < 3; ++k) {
    if (!(std::fabs(camera.source[k]) <= query::kMaxRayCoordinate)) {
      return diag.fail(Status::kInvalidArgument, "%s: camera source[%d] = %g is beyond +-%g", what,
                       k, camera.source[k], static_cast<double>(query::kMaxRayCoordinate));
    }
  }
  return Status::kOk;
}

}  // namespace

Status silhouette_image(const query::TriangleScene& scene, const Camera& camera, uint8_t* mask,
                        size_t count, size_t* covered, Diagnostics& diag) {
  const Status status = check_projection(camera, mask, count, "silhouette_image", diag);
  if (status != Status::kOk) return status;
  MaskJob job;
  job.scene = &scene;
  job.camera = &camera;
  job.out = mask;
  scene.device().pool().parallel_for(camera.height, 1, silhouette_rows, &job);
  if (covered != nullptr) *covered = job.covered.load();
  return Status::kOk;
}

Status rasterize_silhouette(const Camera& camera, const float* positions, uint32_t vertex_count,
                            const uint32_t* triangles, uint32_t triangle_count, uint8_t* mask,
                            size_t count, size_t* covered, size_t* skipped, Diagnostics& diag) {
  const Status status = check_projection(camera, mask, count, "rasterize_silhouette", diag);
  if (status != Status::kOk) return status;
  if (positions == nullptr || triangles == nullptr) {
    return diag.fail(Status::kNullArgument, "rasterize_silhouette: positions or triangles NULL");
  }
  const size_t pixels = size_t{camera.width} * camera.height;
  std::fill(mask, mask + pixels, uint8_t{0});
  size_t behind = 0;
  const double width = camera.width;
  const double height = camera.height;
  for (uint32_t t = 0; t < triangle_count; ++t) {
    double p[3][2];
    bool front = true;
    for (int c = 0; c < 3; ++c) {
      const uint32_t v = triangles[3 * size_t{t} + c];
      if (v >= vertex_count) {
        return diag.fail(Status::kInvalidArgument,
                         "rasterize_silhouette: triangle %u names vertex %u of %u", t, v,
                         vertex_count);
      }
      const double point[3] = {positions[3 * size_t{v}], positions[3 * size_t{v} + 1],
                               positions[3 * size_t{v} + 2]};
      front = front && project(camera, point, p[c]);
    }
    if (!front) {
      ++behind;
      continue;
    }
    // Pixel centres are the integer coordinates inside the triangle's bounding box.
    const double low_u = std::max(0.0, std::ceil(std::min({p[0][0], p[1][0], p[2][0]})));
    const double high_u = std::min(width - 1, std::floor(std::max({p[0][0], p[1][0], p[2][0]})));
    const double low_v = std::max(0.0, std::ceil(std::min({p[0][1], p[1][1], p[2][1]})));
    const double high_v = std::min(height - 1, std::floor(std::max({p[0][1], p[1][1], p[2][1]})));
    if (!(low_u <= high_u) || !(low_v <= high_v)) continue;
    const double area =
        (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
    if (area == 0) continue;  // seen edge-on: covers no area
    const double sign = area > 0 ? 1 : -1;
    for (double v = low_v; v <= high_v; ++v) {
      uint8_t* line = mask + static_cast<size_t>(v) * camera.width;
      for (double u = low_u; u <= high_u; ++u) {
        bool inside = true;
        for (int e = 0; e < 3 && inside; ++e) {
          const double* a = p[e];
          const double* b = p[(e + 1) % 3];
          const double edge = (b[0] - a[0]) * (v - a[1]) - (b[1] - a[1]) * (u - a[0]);
          inside = sign * edge >= 0;
        }
        if (inside) line[static_cast<size_t>(u)] = 1;
      }
    }
  }
  if (covered != nullptr) {
    size_t ones = 0;
    for (size_t i = 0; i < pixels; ++i) ones += mask[i];
    *covered = ones;
  }
  if (skipped != nullptr) *skipped = behind;
  return Status::kOk;
}

Status thickness_image(const query::TriangleScene& scene, const Camera& camera, float* out,
                       size_t count, ThicknessImageReport* report, Diagnostics& diag) {
  const Status status = check_projection(camera, out, count, "thickness_image", diag);
  if (status != Status::kOk) return status;
  if (!scene.closed()) {
    return diag.fail(Status::kInvalidArgument,
                     "thickness_image: the mesh is not closed (%u boundary edges), so it has "
                     "no inside",
                     scene.boundary_edge_count());
  }
  RowJob job;
  job.scene = &scene;
  job.camera = &camera;
  job.out = out;
  scene.device().pool().parallel_for(camera.height, 1, thickness_rows, &job);
  if (report != nullptr) {
    report->unresolved = job.unresolved.load();
    report->overflowed = job.overflowed.load();
    report->covered = job.covered.load();
  }
  return Status::kOk;
}

}  // namespace ssm::xray
