#include "cranio/cranial_cut.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <unordered_map>
#include <vector>

#include "core/result.h"

namespace ssm::cranio {
namespace {

using Eigen::Vector3d;

Vector3d as_eigen(const Vec3& v) { return {v.x, v.y, v.z}; }

// The wedge over the vault, as a continuous signed function: positive above both half-planes,
// zero on them, negative below (the distance to the hinge times the angle to the nearer
// half-plane, the generator's definition).
struct Wedge {
  Vector3d origin, e1, e2;  // e1: towards the nasion; e2: up, towards the vault
  double span = 0;          // angle from the nasion's half-plane to the occiput's
  double cut_middle = 0;    // the middle of the part below, where the angle wraps

  double operator()(const Vector3d& p) const {
    const Vector3d d = p - origin;
    const double a = d.dot(e1), b = d.dot(e2);
    double psi = std::atan2(b, a);
    if (psi < 0) psi += 2 * M_PI;
    if (psi >= cut_middle) psi -= 2 * M_PI;
    return std::hypot(a, b) * std::min(psi, span - psi);
  }
};

Vector3d position(MeshView mesh, uint32_t v) {
  return {mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]};
}

double triangle_area(const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  return 0.5 * (b - a).cross(c - a).norm();
}

}  // namespace

Status cut_to_neurocranium(MeshView mesh, const BaseLandmarks& landmarks, TriangleMesh* out,
                           CranialCutReport* report, Diagnostics& diag) {
  *out = TriangleMesh();
  *report = CranialCutReport();
  HeadFrame frame;
  SSM_TRY(head_frame(landmarks, &frame, diag));
  Wedge wedge;
  wedge.origin = as_eigen(frame.origin);
  const Vector3d axis = as_eigen(frame.lateral);
  Vector3d e1 = as_eigen(landmarks.nasion) - wedge.origin;
  e1 = (e1 - axis * e1.dot(axis)).normalized();
  wedge.e1 = e1;
  wedge.e2 = axis.cross(e1);
  const Vector3d o = as_eigen(landmarks.occiput) - wedge.origin;
  const Vector3d o_plane = o - axis * o.dot(axis);
  if (!(o_plane.norm() > 1e-6)) {
    return diag.fail(Status::kInvalidArgument,
                     "cranial cut: the occiput lies on the line through the porions");
  }
  wedge.span = std::atan2(o.dot(wedge.e2), o.dot(wedge.e1));
  if (wedge.span < 0) wedge.span += 2 * M_PI;
  if (!(wedge.span > 1e-6)) {
    return diag.fail(Status::kInvalidArgument,
                     "cranial cut: the occiput lies on the nasion's half-plane (no vault between "
                     "them)");
  }
  wedge.cut_middle = wedge.span + (2 * M_PI - wedge.span) / 2;
  report->wedge_angle_deg = wedge.span * 180 / M_PI;

  const size_t vertex_count = mesh.vertex_count();
  std::vector<double> value(vertex_count);
  for (uint32_t v = 0; v < vertex_count; ++v) value[v] = wedge(position(mesh, v));
  constexpr double kOnPlane = 1e-9;
  auto above = [&](uint32_t v) { return value[v] >= -kOnPlane; };

  std::vector<int64_t> new_index(vertex_count, -1);
  auto keep_vertex = [&](uint32_t v) {
    if (new_index[v] < 0) {
      new_index[v] = static_cast<int64_t>(out->positions.size() / 3);
      for (int c = 0; c < 3; ++c) out->positions.push_back(mesh.positions[3 * v + c]);
    }
    return static_cast<uint32_t>(new_index[v]);
  };
  // The crossing point of edge (a above, b below), once per edge.
  std::unordered_map<uint64_t, uint32_t> crossing;
  auto cut_vertex = [&](uint32_t a, uint32_t b) {
    const uint64_t key = (static_cast<uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
    const auto found = crossing.find(key);
    if (found != crossing.end()) return found->second;
    const Vector3d pa = position(mesh, a), pb = position(mesh, b);
    double t_above = 0, t_below = 1;  // bisection on the wedge's sign along a -> b
    for (int i = 0; i < 60 && t_below - t_above > 1e-9; ++i) {
      const double t = 0.5 * (t_above + t_below);
      (wedge(pa + t * (pb - pa)) >= 0 ? t_above : t_below) = t;
    }
    const Vector3d p = pa + t_above * (pb - pa);
    const uint32_t index = static_cast<uint32_t>(out->positions.size() / 3);
    for (int c = 0; c < 3; ++c) out->positions.push_back(static_cast<float>(p[c]));
    crossing.emplace(key, index);
    ++report->new_vertices;
    return index;
  };

  report->input_faces = mesh.face_count();
  for (size_t f = 0; f < mesh.face_count(); ++f) {
    const uint32_t v[3] = {mesh.triangles[3 * f], mesh.triangles[3 * f + 1],
                           mesh.triangles[3 * f + 2]};
    report->input_area +=
        triangle_area(position(mesh, v[0]), position(mesh, v[1]), position(mesh, v[2]));
    const int up = above(v[0]) + above(v[1]) + above(v[2]);
    if (up == 0) {
      ++report->removed_faces;
      continue;
    }
    if (up == 3) {
      ++report->kept_faces;
      for (uint32_t w : v) out->triangles.push_back(keep_vertex(w));
      continue;
    }
    ++report->clipped_faces;
    // Rotate so the lone vertex (the one above when up == 1, below when up == 2) comes first;
    // the triangle's orientation is kept.
    int lone = 0;
    for (int k = 0; k < 3; ++k) {
      if (above(v[k]) == (up == 1)) lone = k;
    }
    const uint32_t a = v[lone], b = v[(lone + 1) % 3], c = v[(lone + 2) % 3];
    if (up == 1) {
      const uint32_t ab = cut_vertex(a, b), ac = cut_vertex(a, c);
      const uint32_t ka = keep_vertex(a);
      for (uint32_t w : {ka, ab, ac}) out->triangles.push_back(w);
    } else {
      const uint32_t ba = cut_vertex(b, a), ca = cut_vertex(c, a);
      const uint32_t kb = keep_vertex(b), kc = keep_vertex(c);
      for (uint32_t w : {ba, kb, kc, ba, kc, ca}) out->triangles.push_back(w);
    }
  }
  if (out->triangles.empty()) {
    *out = TriangleMesh();
    return diag.fail(Status::kNotFound,
                     "cranial cut: no part of the mesh lies above the base through the landmarks "
                     "(are they this mesh's, in the same units?)");
  }
  const MeshView result = out->view();
  for (size_t f = 0; f < result.face_count(); ++f) {
    report->output_area += triangle_area(position(result, result.triangles[3 * f]),
                                         position(result, result.triangles[3 * f + 1]),
                                         position(result, result.triangles[3 * f + 2]));
  }
  report->output_vertices = out->vertex_count();
  report->output_faces = out->face_count();
  return Status::kOk;
}

}  // namespace ssm::cranio
