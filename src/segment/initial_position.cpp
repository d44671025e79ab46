#include "segment/initial_position.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/result.h"
#include "segment/profiles.h"

namespace ssm {

using geometry::Vec3d;

namespace {

struct Component {
  size_t voxels = 0;
  bool head_face = false, side_face = false;
  double sum_x = 0;  // world x, for the side of the patient
};

}  // namespace

Status find_right_lung(const Image& ct, const LungOptions& options, RightLung* out,
                       Diagnostics& diag) {
  if (ct.dimension != 3 || ct.channels != 1 || ct.pixel_count() == 0) {
    return diag.fail(Status::kInvalidArgument, "lung search: the CT is not a 3-D volume");
  }
  VoxelFrame frame;
  SSM_TRY(frame.init(ct, diag));
  // the index axis along the patient axis and the index of its head-end face
  int axial = 0;
  for (int a = 1; a < 3; ++a) {
    if (std::fabs(ct.axis[a][2]) > std::fabs(ct.axis[axial][2])) axial = a;
  }
  if (std::fabs(ct.axis[axial][2]) < 0.5) {
    return diag.fail(Status::kInvalidArgument,
                     "lung search: no image axis runs from feet to head (axis z components %g, "
                     "%g, %g)",
                     ct.axis[0][2], ct.axis[1][2], ct.axis[2][2]);
  }
  const size_t n[3] = {ct.size[0], ct.size[1], ct.size[2]};
  const size_t head = ct.axis[axial][2] > 0 ? n[axial] - 1 : 0;
  const size_t count = ct.pixel_count();
  std::vector<int32_t> label(count, -1);
  std::vector<Component> components;
  std::vector<size_t> stack;
  auto index = [&](size_t x, size_t y, size_t z) { return (z * n[1] + y) * n[0] + x; };
  for (size_t start = 0; start < count; ++start) {
    if (label[start] >= 0 || !(ct.values[start] < options.air_threshold)) continue;
    const int32_t id = static_cast<int32_t>(components.size());
    components.emplace_back();
    Component& c = components.back();
    label[start] = id;
    stack.assign(1, start);
    while (!stack.empty()) {
      const size_t v = stack.back();
      stack.pop_back();
      const size_t p[3] = {v % n[0], (v / n[0]) % n[1], v / (n[0] * n[1])};
      ++c.voxels;
      c.sum_x += frame.to_world({double(p[0]), double(p[1]), double(p[2])}).x;
      for (int a = 0; a < 3; ++a) {
        if (p[a] == 0 || p[a] + 1 == n[a]) {
          if (a == axial) {
            c.head_face = c.head_face || p[a] == head;
          } else {
            c.side_face = true;
          }
        }
      }
      for (int a = 0; a < 3; ++a) {
        for (int step : {-1, 1}) {
          if ((step < 0 && p[a] == 0) || (step > 0 && p[a] + 1 == n[a])) continue;
          size_t q[3] = {p[0], p[1], p[2]};
          q[a] = step < 0 ? q[a] - 1 : q[a] + 1;
          const size_t w = index(q[0], q[1], q[2]);
          if (label[w] >= 0 || !(ct.values[w] < options.air_threshold)) continue;
          label[w] = id;
          stack.push_back(w);
        }
      }
    }
  }
  int32_t first = -1, second = -1;
  for (size_t i = 0; i < components.size(); ++i) {
    const Component& c = components[i];
    if (!c.head_face || c.side_face) continue;
    const int32_t id = static_cast<int32_t>(i);
    if (first < 0 || c.voxels > components[static_cast<size_t>(first)].voxels) {
      second = first;
      first = id;
    } else if (second < 0 || c.voxels > components[static_cast<size_t>(second)].voxels) {
      second = id;
    }
  }
  if (second < 0) {
    return diag.fail(Status::kNotFound,
                     "lung search: %s component below %g HU touches the head-end face of the "
                     "volume and none of its side faces (two lobes are needed)",
                     first < 0 ? "no" : "only one", options.air_threshold);
  }
  const auto mean_x = [&](int32_t id) {
    const Component& c = components[static_cast<size_t>(id)];
    return c.sum_x / static_cast<double>(c.voxels);
  };
  const int32_t right = mean_x(first) < mean_x(second) ? first : second;  // right = -x (LPS)
  out->voxels = components[static_cast<size_t>(right)].voxels;
  out->other_voxels = components[static_cast<size_t>(right == first ? second : first)].voxels;
  // the projection along the patient axis: columns of the other two index axes
  const int u = axial == 0 ? 1 : 0, w = axial == 2 ? 1 : 2;
  const size_t nu = n[u], nw = n[w];
  std::vector<long> lowest(nu * nw, -1);  // per column: the most inferior lobe voxel's index
  for (size_t v = 0; v < count; ++v) {
    if (label[v] != right) continue;
    const size_t p[3] = {v % n[0], (v / n[0]) % n[1], v / (n[0] * n[1])};
    long& low = lowest[p[w] * nu + p[u]];
    const long k = static_cast<long>(p[axial]);
    // inferior: away from the head-end face
    if (low < 0 || (head == 0 ? k > low : k < low)) low = k;
  }
  // centre and principal axis of the projected area in world x, y (at the head-end slice)
  double sx = 0, sy = 0, columns = 0;
  std::vector<Vec3d> points;
  for (size_t j = 0; j < nw; ++j) {
    for (size_t i = 0; i < nu; ++i) {
      if (lowest[j * nu + i] < 0) continue;
      double p[3] = {0, 0, 0};
      p[u] = double(i);
      p[w] = double(j);
      p[axial] = double(head);
      const Vec3d x = frame.to_world({p[0], p[1], p[2]});
      points.push_back(x);
      sx += x.x;
      sy += x.y;
      columns += 1;
    }
  }
  const double cx = sx / columns, cy = sy / columns;
  double cxx = 0, cxy = 0, cyy = 0;
  for (const Vec3d& x : points) {
    cxx += (x.x - cx) * (x.x - cx);
    cxy += (x.x - cx) * (x.y - cy);
    cyy += (x.y - cy) * (x.y - cy);
  }
  double angle = 0.5 * std::atan2(2 * cxy, cxx - cyy);  // the major axis, in (-90, 90]
  if (angle <= -M_PI / 2) angle += M_PI;
  out->angle_deg = angle * 180 / M_PI;
  // the column nearest the centre, and its most inferior voxel
  double best = 1e300;
  Vec3d rim{};
  for (size_t j = 0; j < nw; ++j) {
    for (size_t i = 0; i < nu; ++i) {
      if (lowest[j * nu + i] < 0) continue;
      double p[3] = {0, 0, 0};
      p[u] = double(i);
      p[w] = double(j);
      p[axial] = double(lowest[j * nu + i]);
      const Vec3d x = frame.to_world({p[0], p[1], p[2]});
      const double d = (x.x - cx) * (x.x - cx) + (x.y - cy) * (x.y - cy);
      if (d < best) {
        best = d;
        rim = x;
      }
    }
  }
  out->centre = {cx, cy, rim.z};
  const double cell = ct.spacing[u] * ct.spacing[w] *
                      std::fabs(ct.axis[u][0] * ct.axis[w][1] - ct.axis[u][1] * ct.axis[w][0]);
  out->area_mm2 = columns * cell;
  return Status::kOk;
}

Status liver_pose_below_lung(const model::ModelView& model, const RightLung& lung,
                             const LungPlacementOptions& options, model::Similarity* pose,
                             Diagnostics& diag) {
  if (model.point_count == 0 || model.mean.size() < 3 * static_cast<size_t>(model.point_count)) {
    return diag.fail(Status::kInvalidArgument, "lung placement: the model has no mean shape");
  }
  double turn = (lung.angle_deg - options.reference_angle_deg) * M_PI / 180;
  turn = std::remainder(turn, M_PI);  // an axis has no sign: the smaller turn
  model::Similarity t;
  t.rotation = Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Vector3d top = Eigen::Vector3d::Zero();
  bool any = false;
  for (uint32_t v = 0; v < model.point_count; ++v) {
    const Eigen::Vector3d p(model.mean[3 * v], model.mean[3 * v + 1], model.mean[3 * v + 2]);
    const Eigen::Vector3d q = t.rotation * p;
    if (!any || q.z() > top.z()) top = q;
    any = true;
  }
  const Eigen::Vector3d rim(lung.centre.x, lung.centre.y, lung.centre.z - options.gap_mm);
  t.translation = rim - top;
  *pose = t;
  return Status::kOk;
}

}  // namespace ssm
