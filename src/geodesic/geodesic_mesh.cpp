#include "geodesic/geodesic_mesh.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ssm::geodesic {

Eigen::Vector2d place_apex(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double ac, double bc,
                           bool left) {
  const Eigen::Vector2d ab = b - a;
  const double base = ab.norm();
  if (base <= 0.0) {
    // Collapsed base: put the apex anywhere at distance ac (along +x) so lengths stay right.
    return a + Eigen::Vector2d(ac, 0.0);
  }
  const Eigen::Vector2d along = ab / base;
  const Eigen::Vector2d normal(-along.y(), along.x());
  double x = (base * base + ac * ac - bc * bc) / (2.0 * base);
  double y2 = ac * ac - x * x;
  if (!(y2 > 0.0)) y2 = 0.0;
  const double y = std::sqrt(y2) * (left ? 1.0 : -1.0);
  return a + x * along + y * normal;
}

double angle_from_lengths(double a, double b, double c) {
  if (b <= 0.0 || c <= 0.0) return 0.0;
  double cosine = (b * b + c * c - a * a) / (2.0 * b * c);
  cosine = std::clamp(cosine, -1.0, 1.0);
  return std::acos(cosine);
}

Status GeodesicMesh::build(MeshView mesh, Diagnostics& diag) {
  const size_t vertex_count = mesh.vertex_count();
  const size_t face_count = mesh.face_count();
  if (mesh.positions.size() % 3 != 0 || mesh.triangles.size() % 3 != 0) {
    return diag.fail(Status::kInvalidArgument,
                     "geodesic mesh: %zu position floats and %zu triangle indices are not "
                     "multiples of 3",
                     mesh.positions.size(), mesh.triangles.size());
  }
  if (face_count == 0) {
    return diag.fail(Status::kInvalidArgument, "geodesic mesh: the mesh has no triangles");
  }
  if (vertex_count >= kNone || mesh.triangles.size() >= kNone) {
    return diag.fail(Status::kInvalidArgument, "geodesic mesh: too large (%zu vertices)",
                     vertex_count);
  }
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    if (!std::isfinite(mesh.positions[i])) {
      return diag.fail(Status::kNonFinite, "geodesic mesh: vertex %zu has a non-finite coordinate",
                       i / 3);
    }
  }
  for (size_t f = 0; f < face_count; ++f) {
    const uint32_t a = mesh.triangles[3 * f], b = mesh.triangles[3 * f + 1],
                   c = mesh.triangles[3 * f + 2];
    if (a >= vertex_count || b >= vertex_count || c >= vertex_count) {
      return diag.fail(Status::kInvalidArgument,
                       "geodesic mesh: face %zu refers to a vertex beyond the %zu vertices", f,
                       vertex_count);
    }
    if (a == b || b == c || a == c) {
      return diag.fail(Status::kInvalidArgument,
                       "geodesic mesh: face %zu repeats a vertex (%u %u %u)", f, a, b, c);
    }
  }
  positions_.resize(vertex_count);
  for (size_t v = 0; v < vertex_count; ++v) {
    positions_[v] = Eigen::Vector3d(mesh.positions[3 * v], mesh.positions[3 * v + 1],
                                    mesh.positions[3 * v + 2]);
  }
  triangles_.assign(mesh.triangles.begin(), mesh.triangles.end());
  const size_t hcount = triangles_.size();

  // Pair half-edges by sorting on their undirected key.
  auto key = [&](uint32_t h) {
    const uint64_t a = origin(h), b = target(h);
    return std::min(a, b) << 32 | std::max(a, b);
  };
  std::vector<uint32_t> order(hcount);
  for (uint32_t h = 0; h < hcount; ++h) order[h] = h;
  std::sort(order.begin(), order.end(), [&](uint32_t x, uint32_t y) {
    const uint64_t kx = key(x), ky = key(y);
    return kx != ky ? kx < ky : x < y;
  });
  twin_.assign(hcount, kNone);
  edge_of_.assign(hcount, kNone);
  edge_halfedge_.clear();
  for (size_t i = 0; i < hcount;) {
    size_t j = i + 1;
    while (j < hcount && key(order[j]) == key(order[i])) ++j;
    const uint32_t edge = static_cast<uint32_t>(edge_halfedge_.size());
    edge_halfedge_.push_back(order[i]);
    for (size_t k = i; k < j; ++k) edge_of_[order[k]] = edge;
    if (j - i == 2 && origin(order[i]) == target(order[i + 1])) {
      twin_[order[i]] = order[i + 1];
      twin_[order[i + 1]] = order[i];
    }
    i = j;
  }
  euclidean_length_.resize(edge_halfedge_.size());
  for (size_t e = 0; e < edge_halfedge_.size(); ++e) {
    const uint32_t h = edge_halfedge_[e];
    euclidean_length_[e] = (positions_[origin(h)] - positions_[target(h)]).norm();
  }
  edge_length_ = euclidean_length_;
  weighted_ = false;

  // Vertex -> faces and vertex -> neighbours (CSR).
  vertex_face_begin_.assign(vertex_count + 1, 0);
  for (uint32_t h = 0; h < hcount; ++h) ++vertex_face_begin_[triangles_[h] + 1];
  for (size_t v = 0; v < vertex_count; ++v) vertex_face_begin_[v + 1] += vertex_face_begin_[v];
  vertex_face_.resize(hcount);
  {
    std::vector<uint32_t> fill(vertex_face_begin_.begin(), vertex_face_begin_.end() - 1);
    for (uint32_t h = 0; h < hcount; ++h) vertex_face_[fill[triangles_[h]]++] = face_of(h);
  }
  vertex_halfedge_.assign(vertex_count, kNone);
  for (uint32_t h = 0; h < hcount; ++h) {
    // Prefer a half-edge whose previous edge is a wall, so fans of boundary vertices start at it.
    const uint32_t v = origin(h);
    if (vertex_halfedge_[v] == kNone || twin_[prev(h)] == kNone) vertex_halfedge_[v] = h;
  }
  neighbour_begin_.assign(vertex_count + 1, 0);
  for (size_t e = 0; e < edge_halfedge_.size(); ++e) {
    const uint32_t h = edge_halfedge_[e];
    ++neighbour_begin_[origin(h) + 1];
    ++neighbour_begin_[target(h) + 1];
  }
  for (size_t v = 0; v < vertex_count; ++v) neighbour_begin_[v + 1] += neighbour_begin_[v];
  neighbour_.resize(neighbour_begin_[vertex_count]);
  neighbour_length_.resize(neighbour_.size());
  {
    std::vector<uint32_t> fill(neighbour_begin_.begin(), neighbour_begin_.end() - 1);
    for (size_t e = 0; e < edge_halfedge_.size(); ++e) {
      const uint32_t h = edge_halfedge_[e];
      neighbour_[fill[origin(h)]++] = target(h);
      neighbour_[fill[target(h)]++] = origin(h);
    }
  }
  // A vertex has a closed fan when walking twin(prev(h)) from one outgoing half-edge comes back
  // after visiting every incident face.
  closed_fan_.assign(vertex_count, 0);
  for (size_t v = 0; v < vertex_count; ++v) {
    const uint32_t start = vertex_halfedge_[v];
    if (start == kNone) continue;
    const uint32_t valence = vertex_face_begin_[v + 1] - vertex_face_begin_[v];
    uint32_t h = start;
    uint32_t steps = 0;
    bool closed = false;
    while (steps <= valence) {
      const uint32_t t = twin_[prev(h)];
      ++steps;
      if (t == kNone) break;
      h = t;
      if (h == start) {
        closed = steps == valence;
        break;
      }
    }
    closed_fan_[v] = closed ? 1 : 0;
  }
  compute_angles();
  return Status::kOk;
}

void GeodesicMesh::compute_angles() {
  corner_angle_.resize(triangles_.size());
  angle_sum_.assign(positions_.size(), 0.0);
  for (uint32_t f = 0; f < face_count(); ++f) {
    for (uint32_t k = 0; k < 3; ++k) {
      const uint32_t h = 3 * f + k;
      // Opposite side of corner h is next(h); adjacent sides are h and prev(h).
      const double angle = angle_from_lengths(length(next(h)), length(h), length(prev(h)));
      corner_angle_[h] = angle;
      angle_sum_[origin(h)] += angle;
    }
  }
  // Neighbour lengths follow the edge lengths (same fill order as in build()).
  std::vector<uint32_t> fill(neighbour_begin_.begin(), neighbour_begin_.end() - 1);
  for (size_t e = 0; e < edge_halfedge_.size(); ++e) {
    const uint32_t h = edge_halfedge_[e];
    neighbour_length_[fill[origin(h)]++] = edge_length_[e];
    neighbour_length_[fill[target(h)]++] = edge_length_[e];
  }
}

Status GeodesicMesh::set_edge_weights(std::span<const double> weights, Diagnostics& diag) {
  if (weights.size() != edge_count()) {
    return diag.fail(Status::kInvalidArgument, "geodesic mesh: %zu edge weights for %zu edges",
                     weights.size(), edge_count());
  }
  for (size_t e = 0; e < weights.size(); ++e) {
    if (!std::isfinite(weights[e]) || !(weights[e] > 0.0)) {
      return diag.fail(Status::kInvalidArgument,
                       "geodesic mesh: edge weight %zu is %g; weights must be finite and > 0", e,
                       weights[e]);
    }
  }
  for (size_t e = 0; e < weights.size(); ++e) edge_length_[e] = euclidean_length_[e] * weights[e];
  weighted_ = true;
  compute_angles();
  return Status::kOk;
}

Status GeodesicMesh::set_vertex_weights(std::span<const double> weights, Diagnostics& diag) {
  if (weights.size() != vertex_count()) {
    return diag.fail(Status::kInvalidArgument, "geodesic mesh: %zu vertex weights for %zu vertices",
                     weights.size(), vertex_count());
  }
  for (size_t v = 0; v < weights.size(); ++v) {
    if (!std::isfinite(weights[v]) || !(weights[v] > 0.0)) {
      return diag.fail(Status::kInvalidArgument,
                       "geodesic mesh: vertex weight %zu is %g; weights must be finite and > 0", v,
                       weights[v]);
    }
  }
  for (size_t e = 0; e < edge_count(); ++e) {
    const uint32_t h = edge_halfedge_[e];
    edge_length_[e] = euclidean_length_[e] * 0.5 * (weights[origin(h)] + weights[target(h)]);
  }
  weighted_ = true;
  compute_angles();
  return Status::kOk;
}

void GeodesicMesh::clear_weights() {
  edge_length_ = euclidean_length_;
  weighted_ = false;
  compute_angles();
}

void GeodesicMesh::layout_face(uint32_t f, Eigen::Vector2d out[3]) const {
  const uint32_t h0 = 3 * f;
  out[0] = Eigen::Vector2d(0.0, 0.0);
  out[1] = Eigen::Vector2d(length(h0), 0.0);
  out[2] = place_apex(out[0], out[1], length(h0 + 2), length(h0 + 1), true);
}

}  // namespace ssm::geodesic
