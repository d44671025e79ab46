#include "geodesic/shortest_path.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ssm::geodesic {

namespace {

constexpr uint8_t kLeft = 0;
constexpr uint8_t kRight = 1;
constexpr uint32_t kNoRun = kNone;

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Unsigned angle between two vectors (0 when either is zero).
double angle_between(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return std::atan2(std::abs(cross(a, b)), a.dot(b));
}

}  // namespace

const int ShortestPath::kDefaultSteinerPoints = 6;

Status ShortestPath::create(const GeodesicMesh& mesh, Diagnostics& diag, int steiner_points) {
  if (steiner_points < 0) steiner_points = kDefaultSteinerPoints;
  SSM_TRY(dual_.create(mesh, diag));
  have_steiner_ = steiner_points > 0;
  if (have_steiner_) SSM_TRY(steiner_.create(mesh, steiner_points, diag));
  mesh_ = &mesh;
  // A strip can revisit faces after redirections; four passes over the mesh is far beyond any
  // path seen in practice and keeps the memory linear.
  capacity_ = 4 * mesh.face_count() + 64;
  strip_.reserve(capacity_);
  scratch_.reserve(capacity_);
  left_.reserve(capacity_ + 2);
  right_.reserve(capacity_ + 2);
  left_vertex_.reserve(capacity_ + 2);
  right_vertex_.reserve(capacity_ + 2);
  left_run_.reserve(capacity_ + 2);
  right_run_.reserve(capacity_ + 2);
  corners_.reserve(capacity_ + 2);
  flip_.reserve(capacity_ + 2);
  return Status::kOk;
}

void ShortestPath::reserve_curve(SurfaceCurve* curve) const {
  curve->points.reserve(capacity_ + 2);
  curve->segment_faces.reserve(capacity_ + 2);
}

uint32_t ShortestPath::strip_face(size_t k) const {
  return k == 0 ? first_face_ : GeodesicMesh::face_of(mesh_->twin(strip_[k - 1]));
}

void ShortestPath::trim(const SurfacePoint& source, const SurfacePoint& target) {
  const size_t n = strip_.size();
  size_t first = 0;
  for (size_t k = 0; k <= n; ++k) {
    if (point_on_face(*mesh_, source, strip_face(k))) first = k;
  }
  size_t last = n;
  for (size_t k = first; k <= n; ++k) {
    if (point_on_face(*mesh_, target, strip_face(k))) {
      last = k;
      break;
    }
  }
  first_face_ = strip_face(first);
  if (first > 0 || last < n) {
    std::copy(strip_.begin() + static_cast<long>(first), strip_.begin() + static_cast<long>(last),
              strip_.begin());
    strip_.resize(last - first);
  }
}

void ShortestPath::unfold(const SurfacePoint& source, const SurfacePoint& target) {
  const size_t n = strip_.size();
  left_.resize(n + 2);
  right_.resize(n + 2);
  left_vertex_.resize(n + 2);
  right_vertex_.resize(n + 2);
  left_run_.resize(n + 2);
  right_run_.resize(n + 2);
  // Corner positions of the current face, by local corner index.
  Eigen::Vector2d corner[3];
  mesh_->layout_face(first_face_, corner);
  double bary[3];
  barycentric_in_face(*mesh_, source, first_face_, bary);
  left_[0] = right_[0] = bary[0] * corner[0] + bary[1] * corner[1] + bary[2] * corner[2];
  left_vertex_[0] = right_vertex_[0] = kNone;
  left_run_[0] = right_run_[0] = kNoRun;
  uint32_t run = 0;
  for (size_t k = 1; k <= n; ++k) {
    const uint32_t h = strip_[k - 1];
    const uint32_t a_corner = h % 3, b_corner = GeodesicMesh::next(h) % 3;
    const Eigen::Vector2d a = corner[a_corner], b = corner[b_corner];
    right_[k] = a;
    left_[k] = b;
    right_vertex_[k] = mesh_->origin(h);
    left_vertex_[k] = mesh_->target(h);
    left_run_[k] = (k > 1 && left_vertex_[k] == left_vertex_[k - 1]) ? left_run_[k - 1] : run++;
    right_run_[k] = (k > 1 && right_vertex_[k] == right_vertex_[k - 1]) ? right_run_[k - 1] : run++;
    // Next face: twin runs b -> a; its third corner goes on the right of a -> b.
    const uint32_t t = mesh_->twin(h);
    const double ac = mesh_->length(GeodesicMesh::next(t));
    const double bc = mesh_->length(GeodesicMesh::prev(t));
    const Eigen::Vector2d c = place_apex(a, b, ac, bc, false);
    corner[t % 3] = b;
    corner[GeodesicMesh::next(t) % 3] = a;
    corner[GeodesicMesh::prev(t) % 3] = c;
  }
  const uint32_t last_face = strip_face(n);
  barycentric_in_face(*mesh_, target, last_face, bary);
  left_[n + 1] = right_[n + 1] = bary[0] * corner[0] + bary[1] * corner[1] + bary[2] * corner[2];
  left_vertex_[n + 1] = right_vertex_[n + 1] = kNone;
  left_run_[n + 1] = right_run_[n + 1] = kNoRun;
}

// The funnel ("string pulling") over portals 0..n+1. The apex may sit at a strip vertex whose fan
// continues over the next portals; those portals touch the apex and leave that side of the funnel
// open, which the run ids detect (positions alone cannot: a vertex can appear several times in an
// overlapping strip).
void ShortestPath::funnel() {
  corners_.clear();
  const size_t end = strip_.size() + 1;
  Eigen::Vector2d apex = left_[0], pl = apex, pr = apex;
  size_t li = 0, ri = 0;
  bool left_open = true, right_open = true;
  uint8_t apex_side = 2;
  uint32_t apex_run = kNoRun;
  for (size_t i = 1; i <= end; ++i) {
    const Eigen::Vector2d& L = left_[i];
    const Eigen::Vector2d& R = right_[i];
    // Right side.
    if (apex_side == kRight && right_run_[i] == apex_run) {
      ri = i;
      pr = apex;
      right_open = true;
    } else if (right_open || cross(pr - apex, R - apex) >= 0.0) {
      if (left_open || cross(pl - apex, R - apex) < 0.0) {
        pr = R;
        ri = i;
        right_open = false;
      } else {
        corners_.push_back({static_cast<uint32_t>(li), kLeft});
        apex = pl;
        apex_side = kLeft;
        apex_run = left_run_[li];
        pr = apex;
        ri = li;
        left_open = right_open = true;
        i = li;
        continue;
      }
    }
    // Left side.
    if (apex_side == kLeft && left_run_[i] == apex_run) {
      li = i;
      pl = apex;
      left_open = true;
    } else if (left_open || cross(pl - apex, L - apex) <= 0.0) {
      if (right_open || cross(pr - apex, L - apex) > 0.0) {
        pl = L;
        li = i;
        left_open = false;
      } else {
        if (ri == end) break;  // the right boundary is the target itself: done
        corners_.push_back({static_cast<uint32_t>(ri), kRight});
        apex = pr;
        apex_side = kRight;
        apex_run = right_run_[ri];
        pl = apex;
        li = ri;
        left_open = right_open = true;
        i = ri;
        continue;
      }
    }
  }
}

Eigen::Vector2d ShortestPath::node_position(size_t node) const {
  if (node == 0) return left_[0];
  if (node > corners_.size()) return left_[strip_.size() + 1];
  const Corner& c = corners_[node - 1];
  return c.side == kLeft ? left_[c.portal] : right_[c.portal];
}

double ShortestPath::polyline_length() const {
  double length = 0.0;
  for (size_t i = 0; i <= corners_.size(); ++i)
    length += (node_position(i + 1) - node_position(i)).norm();
  return length;
}

void ShortestPath::corner_run(const Corner& corner, uint32_t* first, uint32_t* last) const {
  const std::vector<uint32_t>& runs = corner.side == kLeft ? left_run_ : right_run_;
  const uint32_t id = runs[corner.portal];
  uint32_t a = corner.portal, b = corner.portal;
  while (a > 1 && runs[a - 1] == id) --a;
  while (b < strip_.size() && runs[b + 1] == id) ++b;
  *first = a;
  *last = b;
}

double ShortestPath::strip_side_angle(size_t corner_index, uint32_t first, uint32_t last) const {
  const Corner& c = corners_[corner_index];
  const std::vector<Eigen::Vector2d>& other = c.side == kLeft ? right_ : left_;
  const Eigen::Vector2d v = node_position(corner_index + 1);
  const Eigen::Vector2d before = node_position(corner_index) - v;
  const Eigen::Vector2d after = node_position(corner_index + 2) - v;
  double beta = angle_between(before, other[first] - v);
  for (uint32_t k = first; k < last; ++k) beta += angle_between(other[k] - v, other[k + 1] - v);
  beta += angle_between(other[last] - v, after);
  return beta;
}

bool ShortestPath::push_portal(std::vector<uint32_t>* strip, uint32_t h) const {
  // Crossing an edge and straight back cancels out.
  if (!strip->empty() && mesh_->twin(strip->back()) == h) {
    strip->pop_back();
    return true;
  }
  if (strip->size() == capacity_) return false;
  strip->push_back(h);
  return true;
}

Status ShortestPath::redirect(size_t* redirected, const ShortestPathOptions& options,
                              Diagnostics& diag) {
  *redirected = 0;
  flip_.assign(corners_.size(), 0);
  // Choose the violating bends, in path order, whose fans do not overlap.
  uint32_t previous_last = 0;
  for (size_t i = 0; i < corners_.size(); ++i) {
    const Corner& c = corners_[i];
    const uint32_t v = c.side == kLeft ? left_vertex_[c.portal] : right_vertex_[c.portal];
    if (mesh_->is_boundary_vertex(v)) continue;
    uint32_t first = 0, last = 0;
    corner_run(c, &first, &last);
    if (*redirected > 0 && first <= previous_last) continue;
    const double beta = strip_side_angle(i, first, last);
    if (mesh_->angle_sum(v) - beta < std::numbers::pi - options.angle_tolerance) {
      flip_[i] = 1;
      previous_last = last;
      ++*redirected;
    }
  }
  if (*redirected == 0) return Status::kOk;
  scratch_.clear();
  size_t next_portal = 1;  // next original portal (1-based) still to copy
  for (size_t i = 0; i < corners_.size(); ++i) {
    if (!flip_[i]) continue;
    const Corner& c = corners_[i];
    uint32_t first = 0, last = 0;
    corner_run(c, &first, &last);
    for (; next_portal < first; ++next_portal) {
      if (!push_portal(&scratch_, strip_[next_portal - 1])) {
        return diag.fail(Status::kOutOfMemory, "shortest path: the strip outgrew its %zu faces",
                         capacity_);
      }
    }
    const uint32_t v = c.side == kLeft ? left_vertex_[c.portal] : right_vertex_[c.portal];
    const uint32_t from = strip_face(first - 1), to = strip_face(last);
    uint32_t o = 3 * from + static_cast<uint32_t>(mesh_->corner_of(from, v));
    const size_t valence = mesh_->vertex_faces(v).size();
    size_t steps = 0;
    while (GeodesicMesh::face_of(o) != to) {
      // The strip went round v one way; go the other way.
      const uint32_t crossing = c.side == kLeft ? o : GeodesicMesh::prev(o);
      const uint32_t t = mesh_->twin(crossing);
      if (t == kNone || ++steps > valence) {
        return diag.fail(Status::kInternal, "shortest path: no closed fan round vertex %u", v);
      }
      if (!push_portal(&scratch_, crossing)) {
        return diag.fail(Status::kOutOfMemory, "shortest path: the strip outgrew its %zu faces",
                         capacity_);
      }
      o = c.side == kLeft ? GeodesicMesh::next(t) : t;
    }
    next_portal = last + 1;
  }
  for (; next_portal <= strip_.size(); ++next_portal) {
    if (!push_portal(&scratch_, strip_[next_portal - 1])) {
      return diag.fail(Status::kOutOfMemory, "shortest path: the strip outgrew its %zu faces",
                       capacity_);
    }
  }
  strip_.swap(scratch_);
  return Status::kOk;
}

// Turns the Steiner-graph face sequence into portals: across the shared edge, or round the shared
// vertex by the shorter way that does not hit a wall.
Status ShortestPath::steiner_strip(const SurfacePoint& source, const SurfacePoint& target,
                                   Diagnostics& diag) {
  SSM_TRY(steiner_.run(source, target, diag));
  return strip_from_graph_path(diag);
}

Status ShortestPath::strip_from_graph_path(Diagnostics& diag) {
  const auto faces = steiner_.path_faces();
  const auto vertices = steiner_.junction_vertices();
  const auto halfedges = steiner_.junction_halfedges();
  strip_.clear();
  first_face_ = faces[0];
  for (size_t i = 0; i + 1 < faces.size(); ++i) {
    const uint32_t a = faces[i], b = faces[i + 1];
    const uint32_t h = halfedges[i];
    if (h != kNone && mesh_->twin(h) != kNone && GeodesicMesh::face_of(mesh_->twin(h)) == b) {
      if (!push_portal(&strip_, h)) {
        return diag.fail(Status::kOutOfMemory, "shortest path: the strip outgrew its %zu faces",
                         capacity_);
      }
      continue;
    }
    // Through a vertex (or an edge point seen from a non-manifold side): walk the fan.
    uint32_t v = vertices[i];
    if (v == kNone) {
      v = mesh_->origin(h);
    }
    const size_t valence = mesh_->vertex_faces(v).size();
    size_t best_steps = kNone;
    int best_way = -1;
    for (int way = 0; way < 2; ++way) {
      uint32_t o = 3 * a + static_cast<uint32_t>(mesh_->corner_of(a, v));
      size_t steps = 0;
      bool reached = true;
      while (GeodesicMesh::face_of(o) != b) {
        const uint32_t crossing = way == 0 ? o : GeodesicMesh::prev(o);
        const uint32_t t = mesh_->twin(crossing);
        if (t == kNone || ++steps > valence) {
          reached = false;
          break;
        }
        o = way == 0 ? GeodesicMesh::next(t) : t;
      }
      if (reached && steps < best_steps) {
        best_steps = steps;
        best_way = way;
      }
    }
    if (best_way < 0) {
      return diag.fail(
          Status::kNotFound,
          "shortest path: the graph path passes vertex %u between faces %u and %u that "
          "no fan joins (non-manifold vertex)",
          v, a, b);
    }
    uint32_t o = 3 * a + static_cast<uint32_t>(mesh_->corner_of(a, v));
    while (GeodesicMesh::face_of(o) != b) {
      const uint32_t crossing = best_way == 0 ? o : GeodesicMesh::prev(o);
      const uint32_t t = mesh_->twin(crossing);
      if (!push_portal(&strip_, crossing)) {
        return diag.fail(Status::kOutOfMemory, "shortest path: the strip outgrew its %zu faces",
                         capacity_);
      }
      o = best_way == 0 ? GeodesicMesh::next(t) : t;
    }
  }
  return Status::kOk;
}

void ShortestPath::emit_curve(const SurfacePoint& source, const SurfacePoint& target,
                              SurfaceCurve* curve) const {
  curve->clear();
  const size_t n = strip_.size();
  uint32_t face = first_face_;
  auto append = [&](const SurfacePoint& p, uint32_t segment_face) {
    if (!curve->points.empty()) {
      const SurfacePoint& q = curve->points.back();
      if (q.kind == PointKind::kVertex && p.kind == PointKind::kVertex && q.index == p.index)
        return;
      curve->segment_faces.push_back(segment_face);
    }
    curve->points.push_back(p);
  };
  append(source, face);
  size_t portal = 1;
  for (size_t node = 0; node <= corners_.size(); ++node) {
    const Eigen::Vector2d a = node_position(node), b = node_position(node + 1);
    uint32_t stop = static_cast<uint32_t>(n + 1);
    uint32_t run_first = 0, run_last = 0;
    if (node < corners_.size()) {
      corner_run(corners_[node], &run_first, &run_last);
      stop = run_first;
    }
    for (; portal < stop; ++portal) {
      const Eigen::Vector2d& r = right_[portal];
      const Eigen::Vector2d& l = left_[portal];
      const double denominator = cross(l - r, b - a);
      double u = denominator != 0.0 ? cross(a - r, b - a) / denominator : 0.5;
      // Crossings within round-off of a portal end are that vertex (paths through vertices).
      constexpr double kSnap = 1e-12;
      u = u < kSnap ? 0.0 : (u > 1.0 - kSnap ? 1.0 : u);
      const uint32_t h = strip_[portal - 1];
      SurfacePoint p = u <= 0.0   ? SurfacePoint::vertex(mesh_->origin(h))
                       : u >= 1.0 ? SurfacePoint::vertex(mesh_->target(h))
                                  : SurfacePoint::on_edge(h, u);
      append(p, face);
      face = strip_face(portal);
    }
    if (node < corners_.size()) {
      const Corner& c = corners_[node];
      const uint32_t v = c.side == kLeft ? left_vertex_[c.portal] : right_vertex_[c.portal];
      append(SurfacePoint::vertex(v), face);
      face = strip_face(run_last);
      portal = run_last + 1;
    }
  }
  append(target, face);
  if (curve->points.size() == 1) {
    // Source and target coincide: a one-point curve.
    curve->segment_faces.clear();
  }
}

Status ShortestPath::run(const SurfacePoint& source_in, const SurfacePoint& target_in,
                         SurfaceCurve* curve, ShortestPathReport* report, Diagnostics& diag,
                         const ShortestPathOptions& options) {
  if (mesh_ == nullptr)
    return diag.fail(Status::kInvalidArgument, "shortest path: run() before create()");
  if (curve == nullptr) return diag.fail(Status::kNullArgument, "shortest path: curve is null");
  SSM_TRY(validate_point(*mesh_, source_in, diag));
  SSM_TRY(validate_point(*mesh_, target_in, diag));
  const SurfacePoint source = canonical_point(*mesh_, source_in);
  const SurfacePoint target = canonical_point(*mesh_, target_in);

  if (options.initial_strip == InitialStrip::kSteinerGraph && have_steiner_) {
    SSM_TRY(steiner_strip(source, target, diag));
  } else {
    SSM_TRY(dual_.run(source, &target, diag));
    if (dual_.target_face() == kNone) {
      return diag.fail(Status::kNotFound,
                       "shortest path: the target cannot be reached from the source (another "
                       "component, or cut off by boundary / non-manifold edges)");
    }
    strip_.resize(capacity_);
    uint32_t seed = kNone;
    const long count =
        dual_.face_path(dual_.target_face(), &seed, std::span<uint32_t>(strip_.data(), capacity_));
    if (count < 0) {
      return diag.fail(Status::kOutOfMemory, "shortest path: the Dijkstra strip exceeds %zu faces",
                       capacity_);
    }
    strip_.resize(static_cast<size_t>(count));
    first_face_ = seed;
  }
  return refine(source, target, curve, report, diag, options);
}

Status ShortestPath::set_root(const SurfacePoint& root, Diagnostics& diag) {
  if (mesh_ == nullptr)
    return diag.fail(Status::kInvalidArgument, "shortest path: set_root() before create()");
  if (!have_steiner_) {
    return diag.fail(Status::kInvalidArgument,
                     "shortest path: a rooted tree needs the Steiner graph (steiner_points > 0)");
  }
  SSM_TRY(validate_point(*mesh_, root, diag));
  return steiner_.set_root(canonical_point(*mesh_, root), diag);
}

bool ShortestPath::rooted_at(const SurfacePoint& point_in) const {
  if (mesh_ == nullptr || !steiner_.has_root()) return false;
  const SurfacePoint& r = steiner_.root();
  const SurfacePoint p = canonical_point(*mesh_, point_in);
  if (p.kind != r.kind || p.index != r.index) return false;
  if (p.kind == PointKind::kEdge) return p.t == r.t;
  if (p.kind == PointKind::kFace) {
    return p.bary[0] == r.bary[0] && p.bary[1] == r.bary[1] && p.bary[2] == r.bary[2];
  }
  return true;
}

Status ShortestPath::run_from_root(const SurfacePoint& other_in, bool other_is_source,
                                   SurfaceCurve* curve, ShortestPathReport* report,
                                   Diagnostics& diag, const ShortestPathOptions& options) {
  if (mesh_ == nullptr || !steiner_.has_root()) {
    return diag.fail(Status::kInvalidArgument, "shortest path: run_from_root() without a root");
  }
  if (curve == nullptr) return diag.fail(Status::kNullArgument, "shortest path: curve is null");
  SSM_TRY(validate_point(*mesh_, other_in, diag));
  const SurfacePoint other = canonical_point(*mesh_, other_in);
  const SurfacePoint root = steiner_.root();
  SSM_TRY(steiner_.path_to_root(other, other_is_source, diag));
  SSM_TRY(strip_from_graph_path(diag));
  return other_is_source ? refine(other, root, curve, report, diag, options)
                         : refine(root, other, curve, report, diag, options);
}

Status ShortestPath::refine(const SurfacePoint& source, const SurfacePoint& target,
                            SurfaceCurve* curve, ShortestPathReport* report, Diagnostics& diag,
                            const ShortestPathOptions& options) {
  ShortestPathReport local;
  ShortestPathReport& out = report != nullptr ? *report : local;
  out = ShortestPathReport{};
  trim(source, target);

  Status status = Status::kNotConverged;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    unfold(source, target);
    funnel();
    ++out.iterations;
    if (iteration == 0) out.initial_length = polyline_length();
    size_t redirected = 0;
    SSM_TRY(redirect(&redirected, options, diag));
    if (redirected == 0) {
      status = Status::kOk;
      break;
    }
    out.redirections += static_cast<int>(redirected);
    trim(source, target);
  }
  if (status != Status::kOk) {
    unfold(source, target);
    funnel();
  }
  out.length = polyline_length();
  out.strip_faces = strip_.size() + 1;
  out.bend_vertices = corners_.size();
  out.min_bend_angle = std::numbers::pi;
  for (size_t i = 0; i < corners_.size(); ++i) {
    const Corner& c = corners_[i];
    const uint32_t v = c.side == kLeft ? left_vertex_[c.portal] : right_vertex_[c.portal];
    if (mesh_->is_boundary_vertex(v)) continue;
    uint32_t first = 0, last = 0;
    corner_run(c, &first, &last);
    const double beta = strip_side_angle(i, first, last);
    out.min_bend_angle = std::min({out.min_bend_angle, beta, mesh_->angle_sum(v) - beta});
  }
  emit_curve(source, target, curve);
  if (status != Status::kOk) {
    return diag.fail(status, "shortest path: still redirecting after %d rounds (length %.9g)",
                     options.max_iterations, out.length);
  }
  return Status::kOk;
}

}  // namespace ssm::geodesic
