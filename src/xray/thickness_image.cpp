#include "xray/thickness_image.h"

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
