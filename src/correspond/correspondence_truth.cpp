#include "correspond/correspondence_truth.h"

#include <algorithm>
#include <cmath>

#include "query/heap_scene.h"
#include "query/query_device.h"

namespace ssm::correspond {
namespace {

// The point with barycentric (1 - u - v, u, v) in `triangle` of `positions`.
void interpolate(const TriangleMesh& mesh, uint32_t triangle, float u, float v, double out[3]) {
  const uint32_t* t = &mesh.triangles[3 * size_t{triangle}];
  const double w[3] = {1.0 - u - v, u, v};
  for (int axis = 0; axis < 3; ++axis) {
    out[axis] = 0;
    for (int k = 0; k < 3; ++k) out[axis] += w[k] * mesh.positions[3 * size_t{t[k]} + axis];
  }
}

Status check_pair(const TruthMesh& m, const char* which, Diagnostics& diag) {
  if (m.mesh == nullptr || m.truth == nullptr) {
    return diag.fail(Status::kNullArgument, "correspondence error: the %s has no truth mesh",
                     which);
  }
  if (m.mesh->triangles != m.truth->triangles ||
      m.mesh->vertex_count() != m.truth->vertex_count()) {
    return diag.fail(Status::kInvalidArgument,
                     "correspondence error: the %s's truth mesh has other triangles or vertex "
                     "count (%zu vs %zu vertices)",
                     which, m.truth->vertex_count(), m.mesh->vertex_count());
  }
  return Status::kOk;
}

}  // namespace

Status correspondence_error(const TruthMesh& reference, const TruthMesh& target,
                            std::span<const float> reference_cut_positions,
                            std::span<const float> mapped_positions,
                            std::span<const uint32_t> vertex_cell, size_t cell_count,
                            CorrespondenceError* out, Diagnostics& diag) {
  if (check_pair(reference, "reference", diag) != Status::kOk) return diag.code();
  if (check_pair(target, "target", diag) != Status::kOk) return diag.code();
  const size_t n = reference_cut_positions.size() / 3;
  if (mapped_positions.size() != 3 * n || vertex_cell.size() != n) {
    return diag.fail(Status::kInvalidArgument,
                     "correspondence error: %zu reference vertices, %zu mapped points, %zu cells",
                     n, mapped_positions.size() / 3, vertex_cell.size());
  }
  query::QueryDevice device;
  if (device.create(1, diag) != Status::kOk) return diag.add_context("correspondence error: ");
  query::HeapScene reference_scene, target_truth_scene;
  if (reference_scene.build(device, reference.mesh->positions.data(),
                            static_cast<uint32_t>(reference.mesh->vertex_count()),
                            reference.mesh->triangles, diag) != Status::kOk ||
      target_truth_scene.build(device, target.truth->positions.data(),
                               static_cast<uint32_t>(target.truth->vertex_count()),
                               target.truth->triangles, diag) != Status::kOk) {
    return diag.add_context("correspondence error: ");
  }
  const BoundingBox box = bounding_box(target.mesh->view());
  out->size =
      std::sqrt(box.size(0) * box.size(0) + box.size(1) * box.size(1) + box.size(2) * box.size(2));
  out->cell_mean.assign(cell_count, 0.0);
  out->cell_max.assign(cell_count, 0.0);
  std::vector<size_t> cell_points(cell_count, 0);
  std::vector<double> errors(n);
  double sum = 0, squares = 0;
  for (size_t v = 0; v < n; ++v) {
    // The reference vertex's truth coordinate, from the input surface it lies on.
    query::ClosestPoint on_reference;
    if (!reference_scene.scene().closest_point(&reference_cut_positions[3 * v], INFINITY,
                                               &on_reference)) {
      return diag.fail(Status::kInternal, "correspondence error: no closest point");
    }
    double coordinate[3];
    interpolate(*reference.truth, on_reference.triangle, on_reference.u, on_reference.v,
                coordinate);
    // The target point with that coordinate.
    const float query[3] = {static_cast<float>(coordinate[0]), static_cast<float>(coordinate[1]),
                            static_cast<float>(coordinate[2])};
    query::ClosestPoint on_truth;
    if (!target_truth_scene.scene().closest_point(query, INFINITY, &on_truth)) {
      return diag.fail(Status::kInternal, "correspondence error: no closest point");
    }
    double truth_point[3];
    interpolate(*target.mesh, on_truth.triangle, on_truth.u, on_truth.v, truth_point);
    double e2 = 0;
    for (int axis = 0; axis < 3; ++axis) {
      const double d = mapped_positions[3 * v + axis] - truth_point[axis];
      e2 += d * d;
    }
    const double e = std::sqrt(e2);
    errors[v] = e;
    sum += e;
    squares += e2;
    if (e > out->max) out->worst_vertex = v;
    out->max = std::max(out->max, e);
    const uint32_t cell = vertex_cell[v];
    if (cell < cell_count) {
      out->cell_mean[cell] += e;
      out->cell_max[cell] = std::max(out->cell_max[cell], e);
      ++cell_points[cell];
    }
  }
  for (size_t c = 0; c < cell_count; ++c) {
    if (cell_points[c] > 0) out->cell_mean[c] /= static_cast<double>(cell_points[c]);
  }
  out->points = n;
  out->per_vertex = errors;
  if (n > 0) {
    out->mean = sum / static_cast<double>(n);
    out->rms = std::sqrt(squares / static_cast<double>(n));
    std::nth_element(errors.begin(), errors.begin() + static_cast<std::ptrdiff_t>(n / 2),
                     errors.end());
    out->median = errors[n / 2];
  }
  return Status::kOk;
}

}  // namespace ssm::correspond
