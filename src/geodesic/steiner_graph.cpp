#include "geodesic/steiner_graph.h"

#include <algorithm>
#include <limits>

namespace ssm::geodesic {

namespace {
constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr uint32_t kSource = kNone - 1;
}  // namespace

Status SteinerGraphDijkstra::create(const GeodesicMesh& mesh, int points_per_edge,
                                    Diagnostics& diag) {
  if (points_per_edge < 0 || points_per_edge > 16) {
    return diag.fail(Status::kInvalidArgument, "Steiner graph: %d points per edge is outside 0..16",
                     points_per_edge);
  }
  if (mesh.face_count() == 0) {
    return diag.fail(Status::kInvalidArgument, "Steiner graph: the mesh is empty (not built?)");
  }
  const uint64_t nodes =
      mesh.vertex_count() + static_cast<uint64_t>(points_per_edge) * mesh.edge_count();
  if (nodes >= kSource) {
    return diag.fail(Status::kInvalidArgument, "Steiner graph: %llu nodes are too many",
                     static_cast<unsigned long long>(nodes));
  }
  mesh_ = &mesh;
  k_ = points_per_edge;
  vertex_count_ = static_cast<uint32_t>(mesh.vertex_count());
  layout_.resize(3 * mesh.face_count());
  for (uint32_t f = 0; f < mesh.face_count(); ++f) mesh.layout_face(f, &layout_[3 * f]);
  distance_.assign(nodes, kInfinity);
  key_.assign(nodes, kInfinity);
  parent_.assign(nodes, kNone);
  parent_face_.assign(nodes, kNone);
  settled_.assign(nodes, 0);
  heap_pos_.assign(nodes, kNone);
  touched_.clear();
  touched_.reserve(nodes);
  heap_.clear();
  heap_.reserve(nodes);
  path_faces_.reserve(nodes + 4);
  junction_vertex_.reserve(nodes + 4);
  junction_halfedge_.reserve(nodes + 4);
  scratch_nodes_.reserve(nodes + 4);
  scratch_faces_.reserve(nodes + 4);
  return Status::kOk;
}

Eigen::Vector2d SteinerGraphDijkstra::node_in_face(uint32_t n, uint32_t f) const {
  const Eigen::Vector2d* corner = &layout_[3 * f];
  if (is_vertex_node(n)) return corner[mesh_->corner_of(f, n)];
  const uint32_t e = (n - vertex_count_) / static_cast<uint32_t>(k_);
  const uint32_t j = (n - vertex_count_) % static_cast<uint32_t>(k_);
  uint32_t local = 0;
  while (local < 2 && mesh_->edge_of(3 * f + local) != e) ++local;
  const double s = static_cast<double>(j + 1) / static_cast<double>(k_ + 1);
  const double t = 3 * f + local == mesh_->edge_halfedge(e) ? s : 1.0 - s;
  return (1.0 - t) * corner[local] + t * corner[(local + 1) % 3];
}

Eigen::Vector3d SteinerGraphDijkstra::node_position(uint32_t n) const {
  if (is_vertex_node(n)) return mesh_->position(n);
  const uint32_t e = (n - vertex_count_) / static_cast<uint32_t>(k_);
  const uint32_t j = (n - vertex_count_) % static_cast<uint32_t>(k_);
  const uint32_t h = mesh_->edge_halfedge(e);
  const double s = static_cast<double>(j + 1) / static_cast<double>(k_ + 1);
  return (1.0 - s) * mesh_->position(mesh_->origin(h)) + s * mesh_->position(mesh_->target(h));
}

template <typename Fn>
void SteinerGraphDijkstra::for_face_nodes(uint32_t f, Fn&& fn) const {
  for (int c = 0; c < 3; ++c) fn(mesh_->corner_vertex(f, c));
  for (uint32_t local = 0; local < 3; ++local) {
    const uint32_t base = vertex_count_ + mesh_->edge_of(3 * f + local) * static_cast<uint32_t>(k_);
    for (int j = 0; j < k_; ++j) fn(base + static_cast<uint32_t>(j));
  }
}

void SteinerGraphDijkstra::relax_face_from(uint32_t u, double du, uint32_t f) {
  const Eigen::Vector2d* corner = &layout_[3 * f];
  const Eigen::Vector2d pu = node_in_face(u, f);
  for (int c = 0; c < 3; ++c) {
    const uint32_t n = mesh_->corner_vertex(f, c);
    if (n != u && !settled_[n]) relax(n, du + (corner[c] - pu).norm(), u, f);
  }
  for (uint32_t local = 0; local < 3; ++local) {
    const uint32_t e = mesh_->edge_of(3 * f + local);
    const uint32_t base = vertex_count_ + e * static_cast<uint32_t>(k_);
    const bool forward = 3 * f + local == mesh_->edge_halfedge(e);
    for (int j = 0; j < k_; ++j) {
      const uint32_t n = base + static_cast<uint32_t>(j);
      if (n == u || settled_[n]) continue;
      const double s = static_cast<double>(j + 1) / static_cast<double>(k_ + 1);
      const double t = forward ? s : 1.0 - s;
      const Eigen::Vector2d pn = (1.0 - t) * corner[local] + t * corner[(local + 1) % 3];
      relax(n, du + (pn - pu).norm(), u, f);
    }
  }
}

void SteinerGraphDijkstra::relax_neighbours(uint32_t u, double du) {
  if (is_vertex_node(u)) {
    for (uint32_t f : mesh_->vertex_faces(u)) relax_face_from(u, du, f);
  } else {
    const uint32_t e = (u - vertex_count_) / static_cast<uint32_t>(k_);
    const uint32_t h = mesh_->edge_halfedge(e);
    relax_face_from(u, du, GeodesicMesh::face_of(h));
    if (mesh_->twin(h) != kNone) relax_face_from(u, du, GeodesicMesh::face_of(mesh_->twin(h)));
  }
}

void SteinerGraphDijkstra::heap_push_or_decrease(uint32_t node) {
  size_t i = heap_pos_[node];
  if (i == kNone) {
    i = heap_.size();
    heap_.push_back(node);
  }
  while (i > 0) {
    const size_t parent = (i - 1) / 2;
    if (key_[heap_[parent]] <= key_[node]) break;
    heap_[i] = heap_[parent];
    heap_pos_[heap_[i]] = static_cast<uint32_t>(i);
    i = parent;
  }
  heap_[i] = node;
  heap_pos_[node] = static_cast<uint32_t>(i);
}

uint32_t SteinerGraphDijkstra::heap_pop() {
  const uint32_t top = heap_.front();
  heap_pos_[top] = kNone;
  const uint32_t last = heap_.back();
  heap_.pop_back();
  if (!heap_.empty()) {
    size_t i = 0;
    const size_t n = heap_.size();
    for (;;) {
      const size_t l = 2 * i + 1, r = l + 1;
      size_t best = i;
      double best_d = key_[last];
      if (l < n && key_[heap_[l]] < best_d) {
        best = l;
        best_d = key_[heap_[l]];
      }
      if (r < n && key_[heap_[r]] < best_d) best = r;
      if (best == i) break;
      heap_[i] = heap_[best];
      heap_pos_[heap_[i]] = static_cast<uint32_t>(i);
      i = best;
    }
    heap_[i] = last;
    heap_pos_[last] = static_cast<uint32_t>(i);
  }
  return top;
}

void SteinerGraphDijkstra::relax(uint32_t node, double d, uint32_t parent, uint32_t face) {
  if (settled_[node] || !(d < distance_[node])) return;
  double heuristic = 0.0;
  if (distance_[node] == kInfinity) {
    touched_.push_back(node);
  } else {
    heuristic = key_[node] - distance_[node];
  }
  if (guided_ && distance_[node] == kInfinity) heuristic = (node_position(node) - goal_).norm();
  distance_[node] = d;
  key_[node] = d + heuristic;
  parent_[node] = parent;
  parent_face_[node] = face;
  heap_push_or_decrease(node);
}

void SteinerGraphDijkstra::reset() {
  for (uint32_t n : touched_) {
    distance_[n] = kInfinity;
    key_[n] = kInfinity;
    parent_[n] = kNone;
    parent_face_[n] = kNone;
    settled_[n] = 0;
    heap_pos_[n] = kNone;
  }
  touched_.clear();
  heap_.clear();
  path_faces_.clear();
  junction_vertex_.clear();
  junction_halfedge_.clear();
}

bool SteinerGraphDijkstra::node_on_face(uint32_t n, uint32_t f) const {
  if (is_vertex_node(n)) return mesh_->corner_of(f, n) >= 0;
  const uint32_t e = (n - vertex_count_) / static_cast<uint32_t>(k_);
  return mesh_->edge_of(3 * f) == e || mesh_->edge_of(3 * f + 1) == e ||
         mesh_->edge_of(3 * f + 2) == e;
}

// Locates the source in its faces (none for a vertex) and relaxes the nodes it reaches directly.
void SteinerGraphDijkstra::seed(const SurfacePoint& source, uint32_t faces[2],
                                Eigen::Vector2d at[2], size_t* face_count) {
  *face_count = 0;
  if (source.kind != PointKind::kVertex) {
    *face_count = std::min<size_t>(faces_of(*mesh_, source, std::span<uint32_t>(faces, 2)), 2);
    for (size_t i = 0; i < *face_count; ++i) {
      double b[3];
      barycentric_in_face(*mesh_, source, faces[i], b);
      const Eigen::Vector2d* c = &layout_[3 * faces[i]];
      at[i] = b[0] * c[0] + b[1] * c[1] + b[2] * c[2];
    }
  }
  if (source.kind == PointKind::kVertex) {
    relax(source.index, 0.0, kSource, kNone);
  } else {
    for (size_t i = 0; i < *face_count; ++i) {
      const uint32_t f = faces[i];
      for_face_nodes(
          f, [&](uint32_t n) { relax(n, (node_in_face(n, f) - at[i]).norm(), kSource, f); });
    }
  }
}

void SteinerGraphDijkstra::emit_path(uint32_t best_node, uint32_t best_face, bool reversed,
                                     uint32_t end_vertex) {
  path_faces_.clear();
  junction_vertex_.clear();
  junction_halfedge_.clear();
  // Walk back: segment faces with the node each segment ends at (seen from the root).
  scratch_faces_.clear();
  scratch_nodes_.clear();
  if (best_face != kNone) {
    scratch_faces_.push_back(best_face);
    scratch_nodes_.push_back(kNone);  // ends at the query
  }
  for (uint32_t n = best_node; n != kSource && n != kNone; n = parent_[n]) {
    if (parent_face_[n] == kNone) break;  // the root vertex
    scratch_faces_.push_back(parent_face_[n]);
    scratch_nodes_.push_back(n);
  }
  // Into faces and junctions, merging repeats. Root -> query: backwards, each segment ending at
  // its own node; query -> root: forwards, each segment ending where the next one starts.
  const size_t count = scratch_faces_.size();
  for (size_t k = 0; k < count; ++k) {
    const size_t i = reversed ? k : count - 1 - k;
    const uint32_t f = scratch_faces_[i];
    if (!path_faces_.empty() && path_faces_.back() == f) {
      junction_vertex_.pop_back();
      junction_halfedge_.pop_back();
    }
    if (path_faces_.empty() || path_faces_.back() != f) path_faces_.push_back(f);
    const uint32_t end =
        reversed ? (i + 1 < count ? scratch_nodes_[i + 1] : kNone) : scratch_nodes_[i];
    if (end == kNone) break;
    if (is_vertex_node(end)) {
      junction_vertex_.push_back(end);
      junction_halfedge_.push_back(kNone);
    } else {
      const uint32_t e = (end - vertex_count_) / static_cast<uint32_t>(k_);
      uint32_t local = 0;
      while (local < 2 && mesh_->edge_of(3 * f + local) != e) ++local;
      junction_vertex_.push_back(kNone);
      junction_halfedge_.push_back(3 * f + local);
    }
  }
  // A trailing junction (the path ended at a vertex) has no face after it.
  if (junction_vertex_.size() == path_faces_.size()) {
    junction_vertex_.pop_back();
    junction_halfedge_.pop_back();
  }
  if (path_faces_.empty()) {
    // Vertex to vertex with nothing between (the two ends coincide).
    path_faces_.push_back(mesh_->vertex_faces(end_vertex)[0]);
  }
}

Status SteinerGraphDijkstra::run(const SurfacePoint& source, const SurfacePoint& target,
                                 Diagnostics& diag) {
  if (mesh_ == nullptr)
    return diag.fail(Status::kInvalidArgument, "Steiner graph: run() before create()");
  SSM_TRY(validate_point(*mesh_, source, diag));
  SSM_TRY(validate_point(*mesh_, target, diag));
  tree_ = false;
  reset();
  target_distance_ = kInfinity;

  uint32_t source_faces[2], target_faces[2];
  size_t source_face_count = 0, target_face_count = 0;
  Eigen::Vector2d source_at[2], target_at[2];
  guided_ = !mesh_->weighted();
  goal_ = point_position(*mesh_, target);
  seed(source, source_faces, source_at, &source_face_count);
  if (target.kind != PointKind::kVertex) {
    target_face_count =
        std::min<size_t>(faces_of(*mesh_, target, std::span<uint32_t>(target_faces, 2)), 2);
    for (size_t i = 0; i < target_face_count; ++i) {
      double b[3];
      barycentric_in_face(*mesh_, target, target_faces[i], b);
      const Eigen::Vector2d* c = &layout_[3 * target_faces[i]];
      target_at[i] = b[0] * c[0] + b[1] * c[1] + b[2] * c[2];
    }
  }
  // Best way into the target so far: through node best_node and face best_face (kNone: the
  // target vertex itself), or straight from the source (best_node == kSource).
  uint32_t best_node = kNone, best_face = kNone;
  for (size_t i = 0; i < source_face_count; ++i) {
    for (size_t j = 0; j < target_face_count; ++j) {
      if (source_faces[i] == target_faces[j]) {
        const double d = (target_at[j] - source_at[i]).norm();
        if (d < target_distance_) {
          target_distance_ = d;
          best_node = kSource;
          best_face = source_faces[i];
        }
      }
    }
  }
  while (!heap_.empty()) {
    const uint32_t u = heap_pop();
    const double du = distance_[u];
    if (key_[u] >= target_distance_) break;
    settled_[u] = 1;
    if (target.kind == PointKind::kVertex) {
      if (u == target.index) {
        target_distance_ = du;
        best_node = u;
        best_face = kNone;
        break;
      }
    } else {
      for (size_t j = 0; j < target_face_count; ++j) {
        const uint32_t f = target_faces[j];
        if (node_on_face(u, f)) {
          const double d = du + (node_in_face(u, f) - target_at[j]).norm();
          if (d < target_distance_) {
            target_distance_ = d;
            best_node = u;
            best_face = f;
          }
        }
      }
    }
    relax_neighbours(u, du);
  }
  if (best_node == kNone) {
    return diag.fail(Status::kNotFound,
                     "Steiner graph: the target cannot be reached from the source");
  }
  emit_path(best_node, best_face, false,
            target.kind == PointKind::kVertex ? target.index : source.index);
  return Status::kOk;
}

Status SteinerGraphDijkstra::set_root(const SurfacePoint& root, Diagnostics& diag) {
  if (mesh_ == nullptr)
    return diag.fail(Status::kInvalidArgument, "Steiner graph: set_root() before create()");
  SSM_TRY(validate_point(*mesh_, root, diag));
  reset();
  guided_ = false;  // the queries are not known: plain Dijkstra, grown as far as they need
  root_ = root;
  seed(root, root_faces_, root_at_, &root_face_count_);
  tree_ = true;
  return Status::kOk;
}

Status SteinerGraphDijkstra::path_to_root(const SurfacePoint& query, bool query_first,
                                          Diagnostics& diag) {
  if (!tree_) {
    return diag.fail(Status::kInvalidArgument, "Steiner graph: path_to_root() without a root");
  }
  SSM_TRY(validate_point(*mesh_, query, diag));
  uint32_t faces[2];
  Eigen::Vector2d at[2];
  size_t face_count = 0;
  if (query.kind != PointKind::kVertex) {
    face_count = std::min<size_t>(faces_of(*mesh_, query, std::span<uint32_t>(faces, 2)), 2);
    for (size_t i = 0; i < face_count; ++i) {
      double b[3];
      barycentric_in_face(*mesh_, query, faces[i], b);
      const Eigen::Vector2d* c = &layout_[3 * faces[i]];
      at[i] = b[0] * c[0] + b[1] * c[1] + b[2] * c[2];
    }
  }
  // Candidates in the order run(root, query) meets them: straight within a shared face, then
  // the settled nodes (earlier queries grew the tree), then the nodes settled from now on.
  double best = kInfinity;
  uint32_t best_node = kNone, best_face = kNone;
  for (size_t i = 0; i < root_face_count_; ++i) {
    for (size_t j = 0; j < face_count; ++j) {
      if (root_faces_[i] == faces[j]) {
        const double d = (at[j] - root_at_[i]).norm();
        if (d < best) {
          best = d;
          best_node = kSource;
          best_face = faces[j];
        }
      }
    }
  }
  auto offer = [&](uint32_t u) {
    if (query.kind == PointKind::kVertex) {
      if (u == query.index && distance_[u] < best) {
        best = distance_[u];
        best_node = u;
        best_face = kNone;
      }
      return;
    }
    for (size_t j = 0; j < face_count; ++j) {
      if (!node_on_face(u, faces[j])) continue;
      const double d = distance_[u] + (node_in_face(u, faces[j]) - at[j]).norm();
      if (d < best) {
        best = d;
        best_node = u;
        best_face = faces[j];
      }
    }
  };
  if (query.kind == PointKind::kVertex) {
    if (settled_[query.index]) offer(query.index);
  } else {
    for (size_t j = 0; j < face_count; ++j) {
      for_face_nodes(faces[j], [&](uint32_t n) {
        if (settled_[n]) offer(n);
      });
    }
  }
  // Every node still in the heap is at least as far as its top: settle until that passes best.
  while (!heap_.empty() && key_[heap_.front()] < best) {
    const uint32_t u = heap_pop();
    const double du = distance_[u];
    settled_[u] = 1;
    offer(u);
    relax_neighbours(u, du);
  }
  target_distance_ = best;
  if (best_node == kNone) {
    return diag.fail(Status::kNotFound, "Steiner graph: the query cannot be reached from the root");
  }
  emit_path(best_node, best_face, query_first,
            query.kind == PointKind::kVertex ? query.index : root_.index);
  return Status::kOk;
}

}  // namespace ssm::geodesic
