#include "xray_study/skull_volume.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/result.h"
#include "query/heap_scene.h"
#include "query/query_device.h"

namespace ssm::xray {

namespace {

struct SliceJob {
  const query::TriangleScene* scene;
  SkullVolume* out;
  const SkullVolumeOptions* options;
  double sign;  // +1 when the centroid's side is negative (inside)
};

void fill_slices(void* user, size_t begin, size_t end, unsigned) {
  const auto* job = static_cast<const SliceJob*>(user);
  SkullVolume& v = *job->out;
  const SkullVolumeOptions& o = *job->options;
  const double h = o.spacing, t = o.bone_thickness;
  const auto reach = static_cast<float>(t + h);
  for (size_t z = begin; z < end; ++z) {
    uint32_t hint = std::numeric_limits<uint32_t>::max();  // none yet (out of range)
    for (uint32_t y = 0; y < v.view.size[1]; ++y) {
      for (uint32_t x = 0; x < v.view.size[0]; ++x) {
        const float p[3] = {static_cast<float>(v.view.origin[0] + x * h),
                            static_cast<float>(v.view.origin[1] + y * h),
                            static_cast<float>(v.view.origin[2] + double(z) * h)};
        query::ClosestPoint c;
        double fraction = 0;  // of [s - h/2, s + h/2] inside the shell [-t, 0]
        if (job->scene->signed_closest_point(p, reach, &c, &hint)) {
          const double s = job->sign * c.distance;
          fraction =
              std::clamp((std::min(s + 0.5 * h, 0.0) - std::max(s - 0.5 * h, -t)) / h, 0.0, 1.0);
        }
        v.values[(z * v.view.size[1] + y) * v.view.size[0] + x] =
            static_cast<float>(o.air_hu + fraction * (o.bone_hu - o.air_hu));
      }
    }
  }
}

}  // namespace

Status skull_volume(const float* positions, uint32_t vertex_count, const uint32_t* triangles,
                    uint32_t triangle_count, const SkullVolumeOptions& options, SkullVolume* out,
                    Diagnostics& diag) {
  if (out == nullptr || positions == nullptr || triangles == nullptr) {
    return diag.fail(Status::kNullArgument, "skull volume: NULL mesh or output");
  }
  if (vertex_count == 0 || triangle_count == 0) {
    return diag.fail(Status::kInvalidArgument, "skull volume: the mesh is empty");
  }
  if (!(options.spacing > 0) || !(options.bone_thickness > 0) || !(options.margin >= 0) ||
      !std::isfinite(options.spacing + options.bone_thickness + options.margin + options.bone_hu +
                     options.air_hu)) {
    return diag.fail(Status::kInvalidArgument,
                     "skull volume: spacing %g, bone thickness %g (both > 0), margin %g (>= 0)",
                     options.spacing, options.bone_thickness, options.margin);
  }
  double low[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, high[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
  for (size_t i = 0; i < 3 * size_t{vertex_count}; ++i) {
    low[i % 3] = std::min(low[i % 3], double{positions[i]});
    high[i % 3] = std::max(high[i % 3], double{positions[i]});
  }
  SkullVolume v;
  double voxels = 1;
  const double pad = options.margin + options.spacing;
  for (int a = 0; a < 3; ++a) {
    const double extent = high[a] - low[a] + 2 * pad;
    v.view.size[a] = static_cast<uint32_t>(std::ceil(extent / options.spacing)) + 1;
    v.view.spacing[a] = options.spacing;
    v.view.origin[a] = 0.5 * (low[a] + high[a]) - 0.5 * (v.view.size[a] - 1) * options.spacing;
    voxels *= v.view.size[a];
  }
  if (voxels > double(1 << 28)) {
    return diag.fail(Status::kOutOfMemory, "skull volume: %.0f voxels (spacing %g mm too fine)",
                     voxels, options.spacing);
  }
  v.values.assign(static_cast<size_t>(voxels), static_cast<float>(options.air_hu));
  query::QueryDevice device;
  SSM_TRY(device.create(std::max(1u, options.threads), diag));
  query::HeapScene scene;
  SSM_TRY(scene.build(device, positions, vertex_count,
                      std::span<const uint32_t>(triangles, 3 * size_t{triangle_count}), diag));
  // Which side is inside: the side of the vertices' centroid (under the dome of a cap).
  float centroid[3] = {0, 0, 0};
  for (size_t i = 0; i < 3 * size_t{vertex_count}; ++i) {
    centroid[i % 3] += positions[i] / static_cast<float>(vertex_count);
  }
  query::ClosestPoint at_centroid;
  if (!scene.scene().signed_closest_point(centroid, HUGE_VALF, &at_centroid)) {
    return diag.fail(Status::kInvalidArgument, "skull volume: no closest point to the centroid");
  }
  SliceJob job{&scene.scene(), &v, &options, at_centroid.distance <= 0 ? 1.0 : -1.0};
  device.pool().parallel_for(v.view.size[2], 1, fill_slices, &job);
  const double middle = 0.5 * (options.air_hu + options.bone_hu);
  for (const float x : v.values)
    v.bone_voxels += (options.bone_hu > options.air_hu) == (x > middle);
  v.view.values = v.values.data();
  *out = std::move(v);
  out->view.values = out->values.data();
  return Status::kOk;
}

}  // namespace ssm::xray
