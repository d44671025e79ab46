#include "geodesic/dijkstra.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ssm::geodesic {

namespace detail {

bool FixedHeap::push(double key, uint32_t node) {
  if (entries_.size() == entries_.capacity()) return false;
  entries_.push_back({key, node});
  size_t i = entries_.size() - 1;
  while (i > 0) {
    const size_t parent = (i - 1) / 2;
    if (entries_[parent].key <= entries_[i].key) break;
    std::swap(entries_[parent], entries_[i]);
    i = parent;
  }
  return true;
}

HeapEntry FixedHeap::pop() {
  const HeapEntry top = entries_.front();
  entries_.front() = entries_.back();
  entries_.pop_back();
  size_t i = 0;
  const size_t n = entries_.size();
  for (;;) {
    const size_t l = 2 * i + 1, r = l + 1;
    size_t smallest = i;
    if (l < n && entries_[l].key < entries_[smallest].key) smallest = l;
    if (r < n && entries_[r].key < entries_[smallest].key) smallest = r;
    if (smallest == i) break;
    std::swap(entries_[smallest], entries_[i]);
    i = smallest;
  }
  return top;
}

}  // namespace detail

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// The vertices of the faces containing `point` with the straight in-face distance to each (the
// smallest over those faces). At most 4 distinct vertices (two faces of an edge); a vertex point
// gives itself at 0.
size_t point_vertex_offsets(const GeodesicMesh& mesh, const SurfacePoint& point,
                            uint32_t vertices[6], double offsets[6]) {
  if (point.kind == PointKind::kVertex) {
    vertices[0] = point.index;
    offsets[0] = 0.0;
    return 1;
  }
  uint32_t faces[2];
  const size_t face_count = std::min<size_t>(faces_of(mesh, point, faces), 2);
  size_t count = 0;
  for (size_t i = 0; i < face_count; ++i) {
    Eigen::Vector2d corners[3];
    mesh.layout_face(faces[i], corners);
    double bary[3];
    barycentric_in_face(mesh, point, faces[i], bary);
    const Eigen::Vector2d p = bary[0] * corners[0] + bary[1] * corners[1] + bary[2] * corners[2];
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = mesh.corner_vertex(faces[i], k);
      const double d = (corners[k] - p).norm();
      size_t j = 0;
      while (j < count && vertices[j] != v) ++j;
      if (j == count) {
        vertices[count] = v;
        offsets[count] = d;
        ++count;
      } else if (d < offsets[j]) {
        offsets[j] = d;
      }
    }
  }
  return count;
}

// Distance from the centroid of face f to the midpoint of the side of half-edge h (a third of
// that side's median), from intrinsic lengths only.
double centroid_to_side(const GeodesicMesh& mesh, uint32_t h) {
  const double a = mesh.length(h), b = mesh.length(GeodesicMesh::next(h)),
               c = mesh.length(GeodesicMesh::prev(h));
  const double m2 = 0.25 * (2.0 * b * b + 2.0 * c * c - a * a);
  return m2 > 0.0 ? std::sqrt(m2) / 3.0 : 0.0;
}

}  // namespace

Status EdgeGraphDijkstra::create(const GeodesicMesh& mesh, Diagnostics& diag) {
  if (mesh.vertex_count() == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "edge-graph Dijkstra: the mesh is empty (not built?)");
  }
  mesh_ = &mesh;
  distance_.assign(mesh.vertex_count(), kInfinity);
  parent_.assign(mesh.vertex_count(), kNone);
  settled_.assign(mesh.vertex_count(), 0);
  touched_.clear();
  touched_.reserve(mesh.vertex_count());
  // Every relaxation pushes at most once per directed edge, plus the seeds.
  heap_.reserve(2 * mesh.edge_count() + 16);
  return Status::kOk;
}

void EdgeGraphDijkstra::reset() {
  for (uint32_t v : touched_) {
    distance_[v] = kInfinity;
    parent_[v] = kNone;
    settled_[v] = 0;
  }
  touched_.clear();
  heap_.clear();
}

double EdgeGraphDijkstra::distance(uint32_t v) const { return distance_[v]; }
uint32_t EdgeGraphDijkstra::parent(uint32_t v) const { return parent_[v]; }

Status EdgeGraphDijkstra::run(const SurfacePoint& source, const SurfacePoint* target,
                              double max_distance, Diagnostics& diag) {
  if (mesh_ == nullptr) {
    return diag.fail(Status::kInvalidArgument, "edge-graph Dijkstra: run() before create()");
  }
  SSM_TRY(validate_point(*mesh_, source, diag));
  if (target != nullptr) SSM_TRY(validate_point(*mesh_, *target, diag));
  if (!(max_distance > 0.0)) max_distance = kInfinity;
  reset();
  target_distance_ = kInfinity;
  target_vertex_ = kNone;

  uint32_t seeds[6];
  double seed_offsets[6];
  const size_t seed_count = point_vertex_offsets(*mesh_, source, seeds, seed_offsets);
  for (size_t i = 0; i < seed_count; ++i) {
    const uint32_t v = seeds[i];
    if (seed_offsets[i] < distance_[v]) {
      if (distance_[v] == kInfinity) touched_.push_back(v);
      distance_[v] = seed_offsets[i];
      (void)heap_.push(seed_offsets[i], v);
    }
  }
  uint32_t goals[6];
  double goal_offsets[6];
  size_t goal_count = 0;
  if (target != nullptr) {
    goal_count = point_vertex_offsets(*mesh_, *target, goals, goal_offsets);
    // Source and target in one face: the straight segment is a candidate too.
    double a[3], b[3];
    uint32_t faces[2];
    const size_t n = std::min<size_t>(faces_of(*mesh_, source, faces), 2);
    for (size_t i = 0; i < n && source.kind != PointKind::kVertex; ++i) {
      if (barycentric_in_face(*mesh_, *target, faces[i], b)) {
        barycentric_in_face(*mesh_, source, faces[i], a);
        Eigen::Vector2d c[3];
        mesh_->layout_face(faces[i], c);
        const Eigen::Vector2d d =
            (a[0] - b[0]) * c[0] + (a[1] - b[1]) * c[1] + (a[2] - b[2]) * c[2];
        target_distance_ = std::min(target_distance_, d.norm());
      }
    }
  }
  while (!heap_.empty()) {
    const detail::HeapEntry entry = heap_.pop();
    const uint32_t v = entry.node;
    if (settled_[v] || entry.key > distance_[v]) continue;
    if (entry.key >= target_distance_ || entry.key > max_distance) break;
    settled_[v] = 1;
    for (size_t g = 0; g < goal_count; ++g) {
      if (goals[g] == v && entry.key + goal_offsets[g] < target_distance_) {
        target_distance_ = entry.key + goal_offsets[g];
        target_vertex_ = v;
      }
    }
    const auto neighbours = mesh_->neighbours(v);
    const auto lengths = mesh_->neighbour_lengths(v);
    for (size_t i = 0; i < neighbours.size(); ++i) {
      const uint32_t w = neighbours[i];
      const double d = entry.key + lengths[i];
      if (d < distance_[w]) {
        if (distance_[w] == kInfinity) touched_.push_back(w);
        distance_[w] = d;
        parent_[w] = v;
        if (!heap_.push(d, w)) {
          return diag.fail(Status::kInternal, "edge-graph Dijkstra: heap capacity exceeded");
        }
      }
    }
  }
  return Status::kOk;
}

size_t EdgeGraphDijkstra::vertex_path(uint32_t v, std::span<uint32_t> out) const {
  if (v >= distance_.size() || distance_[v] == kInfinity) return 0;
  size_t count = 0;
  for (uint32_t u = v; u != kNone; u = parent_[u]) ++count;
  size_t i = count;
  for (uint32_t u = v; u != kNone; u = parent_[u]) {
    --i;
    if (i < out.size()) out[i] = u;
  }
  return count;
}

Status DualGraphDijkstra::create(const GeodesicMesh& mesh, Diagnostics& diag) {
  if (mesh.face_count() == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "dual-graph Dijkstra: the mesh is empty (not built?)");
  }
  mesh_ = &mesh;
  distance_.assign(mesh.face_count(), kInfinity);
  parent_.assign(mesh.face_count(), kNone);
  settled_.assign(mesh.face_count(), 0);
  is_target_.assign(mesh.face_count(), 0);
  touched_.clear();
  touched_.reserve(mesh.face_count());
  size_t max_valence = 2;
  for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
    max_valence = std::max(max_valence, mesh.vertex_faces(v).size());
  }
  target_faces_.reserve(max_valence);
  heap_.reserve(mesh.halfedge_count() + max_valence + 16);
  return Status::kOk;
}

void DualGraphDijkstra::reset() {
  for (uint32_t f : touched_) {
    distance_[f] = kInfinity;
    parent_[f] = kNone;
    settled_[f] = 0;
  }
  touched_.clear();
  for (uint32_t f : target_faces_) is_target_[f] = 0;
  target_faces_.clear();
  heap_.clear();
}

double DualGraphDijkstra::distance(uint32_t f) const { return distance_[f]; }
uint32_t DualGraphDijkstra::parent_halfedge(uint32_t f) const { return parent_[f]; }

Status DualGraphDijkstra::run(const SurfacePoint& source, const SurfacePoint* target,
                              Diagnostics& diag) {
  if (mesh_ == nullptr) {
    return diag.fail(Status::kInvalidArgument, "dual-graph Dijkstra: run() before create()");
  }
  SSM_TRY(validate_point(*mesh_, source, diag));
  if (target != nullptr) SSM_TRY(validate_point(*mesh_, *target, diag));
  reset();
  target_face_ = kNone;
  if (target != nullptr) {
    const auto add_target = [&](uint32_t f) {
      if (!is_target_[f] && target_faces_.size() < target_faces_.capacity()) {
        is_target_[f] = 1;
        target_faces_.push_back(f);
      }
    };
    if (target->kind == PointKind::kVertex) {
      for (uint32_t f : mesh_->vertex_faces(target->index)) add_target(f);
    } else {
      uint32_t faces[2];
      const size_t n = std::min<size_t>(faces_of(*mesh_, *target, faces), 2);
      for (size_t i = 0; i < n; ++i) add_target(faces[i]);
    }
  }
  const auto seed = [&](uint32_t f) {
    if (distance_[f] == kInfinity) {
      touched_.push_back(f);
      distance_[f] = 0.0;
      (void)heap_.push(0.0, f);
    }
  };
  if (source.kind == PointKind::kVertex) {
    for (uint32_t f : mesh_->vertex_faces(source.index)) seed(f);
  } else {
    uint32_t faces[2];
    const size_t n = std::min<size_t>(faces_of(*mesh_, source, faces), 2);
    for (size_t i = 0; i < n; ++i) seed(faces[i]);
  }
  while (!heap_.empty()) {
    const detail::HeapEntry entry = heap_.pop();
    const uint32_t f = entry.node;
    if (settled_[f] || entry.key > distance_[f]) continue;
    settled_[f] = 1;
    if (is_target_[f]) {
      target_face_ = f;
      break;
    }
    for (uint32_t k = 0; k < 3; ++k) {
      const uint32_t h = 3 * f + k;
      const uint32_t t = mesh_->twin(h);
      if (t == kNone) continue;
      const uint32_t g = GeodesicMesh::face_of(t);
      if (settled_[g]) continue;
      const double d = entry.key + centroid_to_side(*mesh_, h) + centroid_to_side(*mesh_, t);
      if (d < distance_[g]) {
        if (distance_[g] == kInfinity) touched_.push_back(g);
        distance_[g] = d;
        parent_[g] = h;
        if (!heap_.push(d, g)) {
          return diag.fail(Status::kInternal, "dual-graph Dijkstra: heap capacity exceeded");
        }
      }
    }
  }
  return Status::kOk;
}

long DualGraphDijkstra::face_path(uint32_t face, uint32_t* seed_face,
                                  std::span<uint32_t> out) const {
  if (face >= distance_.size() || distance_[face] == kInfinity) return -1;
  size_t count = 0;
  uint32_t f = face;
  while (parent_[f] != kNone) {
    ++count;
    f = GeodesicMesh::face_of(parent_[f]);
  }
  if (count > out.size()) return -1;
  *seed_face = f;
  size_t i = count;
  f = face;
  while (parent_[f] != kNone) {
    out[--i] = parent_[f];
    f = GeodesicMesh::face_of(parent_[f]);
  }
  return static_cast<long>(count);
}

}  // namespace ssm::geodesic
