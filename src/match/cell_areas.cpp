#include "match/cell_areas.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numeric>
#include <set>
#include <tuple>
#include <utility>

#include <Eigen/Core>

#include "geodesic/gauss_curvature.h"

namespace ssm::match {

using geodesic::GeodesicMesh;
using geodesic::kNone;
using geodesic::PointKind;
using geodesic::SurfacePoint;

namespace {

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

struct UnionFind {
  std::vector<uint32_t> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  uint32_t find(uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void join(uint32_t a, uint32_t b) { parent[find(a)] = find(b); }
};

// A side of a polygon: kind free (a piece of mesh edge `mesh_edge`, not cut), boundary (a piece
// of a mesh boundary edge, not cut) or cut (a curve segment of complex edge `signed_edge`, the
// polygon on its left when positive).
enum class SideKind : uint8_t { kFree, kBoundary, kCut };
struct PolygonSide {
  uint32_t from = 0, to = 0;  // global nodes
  SideKind kind = SideKind::kFree;
  uint32_t mesh_edge = kNone;
  int32_t signed_edge = 0;
};

struct CutTag {
  uint32_t edge = 0;  // complex edge (0-based)
  uint32_t from = 0;  // the node the curve leaves from along this segment
};

struct Chord {
  uint32_t u, v;
  CutTag tag;
};

// The cut's per-mesh buffers, kept per thread from one computation to the next: a line search
// computes the areas thousands of times on the same mesh, and building these afresh (per
// half-edge and per face lists, a node per mesh vertex) was most of its cost in allocations.
// Only the entries the last computation filled are emptied again (dirty lists).
struct CutScratch {
  std::vector<SurfacePoint> node_point;
  uint32_t vertex_nodes = 0;  // node_point[0, vertex_nodes) are the mesh vertices 0, 1, ...
  std::vector<std::vector<uint32_t>> curve_nodes;                     // per complex edge
  std::vector<std::vector<std::pair<double, uint32_t>>> side_points;  // per half-edge
  std::vector<std::vector<uint32_t>> interior;                        // per face
  std::vector<std::vector<Chord>> chords;                             // per face
  std::vector<uint32_t> dirty_halfedges, dirty_faces;
  // Segments along mesh edges: (min node, max node), tag, insertion order; sorted by key.
  struct SideCut {
    uint32_t lo, hi;
    CutTag tag;
    uint32_t order;
  };
  std::vector<SideCut> side_cuts;
  // Curve points at mesh vertices: (node, edge, at a stop), in insertion order until sorted.
  struct User {
    uint32_t node, edge;
    bool stop;
  };
  std::vector<User> users;
  std::vector<uint8_t> touched;
  std::vector<PolygonSide> sides;
  std::vector<uint32_t> poly_begin, poly_face;
  std::vector<double> poly_area;
  std::vector<uint32_t> side_begin, side_bucket;  // match_free_sides
  std::vector<uint8_t> face_mask;                 // update_cell_areas
  std::vector<uint32_t> per_face;
  // cut_face's local graph (a few dozen nodes and edges per face)
  std::vector<uint32_t> face_nodes;
  std::vector<std::pair<uint32_t, uint32_t>> face_seen;
  std::vector<std::pair<double, uint32_t>> side_pts;
  std::vector<std::vector<uint32_t>> out_of;
  std::vector<double> angle;
  std::vector<uint32_t> order, sorted, rank, cycle;
  std::vector<uint32_t> stop_vertex;  // register_curves
  std::vector<uint8_t> used;
};

// Signed complex edge id (+-(e + 1), the polygon on the left when positive) -> the cell that
// lists it (the last one that does), -1 if none.
class CellOfSignedEdge {
 public:
  explicit CellOfSignedEdge(const correspond::CellComplex& complex)
      : edges_(static_cast<int32_t>(complex.edges.size())),
        cell_(2 * complex.edges.size() + 1, -1) {
    for (size_t c = 0; c < complex.cells.size(); ++c) {
      for (int32_t id : complex.cells[c].edges) {
        if (std::abs(id) <= edges_) {
          cell_[static_cast<size_t>(id + edges_)] = static_cast<int32_t>(c);
        }
      }
    }
  }
  int32_t operator()(int32_t id) const {
    return std::abs(id) <= edges_ ? cell_[static_cast<size_t>(id + edges_)] : -1;
  }

 private:
  int32_t edges_;
  std::vector<int32_t> cell_;
};

CutScratch& cut_scratch() {
  static thread_local CutScratch scratch;
  return scratch;
}

// Pairs the free sides (pieces of interior mesh edges no curve runs along) of the polygons with
// their partners, the same piece seen from the polygon across the mesh edge: join(s, t) per
// pair, unmatched(s) for a side without one. Bucketed by mesh edge (linear time).
template <class Join, class Unmatched>
void match_free_sides(const std::vector<PolygonSide>& sides, size_t edge_count, Join join,
                      Unmatched unmatched) {
  std::vector<uint32_t>& begin = cut_scratch().side_begin;
  begin.assign(edge_count + 2, 0);
  for (const PolygonSide& side : sides) {
    if (side.kind == SideKind::kFree) ++begin[side.mesh_edge + 2];
  }
  for (size_t e = 2; e < begin.size(); ++e) begin[e] += begin[e - 1];
  std::vector<uint32_t>& bucket = cut_scratch().side_bucket;
  bucket.assign(begin.back(), 0);
  for (uint32_t s = 0; s < sides.size(); ++s) {
    if (sides[s].kind == SideKind::kFree) bucket[begin[sides[s].mesh_edge + 1]++] = s;
  }
  // begin[e] .. begin[e + 1]: the sides on mesh edge e (usually two; more when cut in pieces).
  for (size_t e = 0; e < edge_count; ++e) {
    for (uint32_t i = begin[e]; i < begin[e + 1]; ++i) {
      const uint32_t s = bucket[i];
      if (s == kNone) continue;
      const PolygonSide& a = sides[s];
      bool found = false;
      for (uint32_t j = i + 1; j < begin[e + 1] && !found; ++j) {
        const uint32_t t = bucket[j];
        if (t == kNone) continue;
        const PolygonSide& b = sides[t];
        if (std::min(a.from, a.to) == std::min(b.from, b.to) &&
            std::max(a.from, a.to) == std::max(b.from, b.to)) {
          found = true;
          bucket[j] = kNone;
          join(s, t);
        }
      }
      if (!found) unmatched(s);
    }
  }
}

class Cutter {
 public:
  Cutter(const EmbeddedComplex& emb, Diagnostics& diag)
      : emb_(emb), mesh_(*emb.mesh), complex_(*emb.complex), diag_(diag) {}

  Status run(CellAreas* out);
  // Cuts only the faces with face_mask[f] != 0 and fills only the regions of the cells with
  // star[c] != 0 (every curve is still registered, so the polygons of those faces are exactly
  // the full computation's). Any doubt (a star cell's region reaching an unmasked face, a region
  // of no cell inside the mask, a region of two cells) fails: the caller recomputes in full.
  Status run_restricted(const std::vector<uint8_t>& face_mask, const std::vector<uint8_t>& star,
                        CellAreas* out);

 private:
  uint32_t node_for(const SurfacePoint& p, bool stop, uint32_t vertex_id);
  Status register_curves();
  Status cut_face(uint32_t f);
  Status fill(CellAreas* out);
  Status fill_star(const std::vector<uint8_t>& star, CellAreas* out);
  Eigen::Vector2d layout_position(uint32_t f, const Eigen::Vector2d corner[3], uint32_t node) const;
  const char* name(size_t e) {
    static thread_local char buffers[2][32];
    static thread_local int which = 0;
    which ^= 1;
    return edge_label(complex_, e, buffers[which]);
  }

  const EmbeddedComplex& emb_;
  const GeodesicMesh& mesh_;
  const correspond::CellComplex& complex_;
  Diagnostics& diag_;

  CutScratch& scratch_ = cut_scratch();
  std::vector<SurfacePoint>& node_point_ = scratch_.node_point;
  std::vector<std::vector<uint32_t>>& curve_nodes_ = scratch_.curve_nodes;  // per curve point
  std::vector<std::vector<std::pair<double, uint32_t>>>& side_points_ = scratch_.side_points;
  std::vector<std::vector<uint32_t>>& interior_ = scratch_.interior;  // per face
  std::vector<std::vector<Chord>>& chords_ = scratch_.chords;         // per face
  std::vector<uint8_t>& touched_ = scratch_.touched;  // per face: a curve point or segment on it

  std::vector<PolygonSide>& sides_ = scratch_.sides;  // all polygons' sides, polygon by polygon
  // polygon p: sides_[poly_begin_[p], poly_begin_[p + 1])
  std::vector<uint32_t>& poly_begin_ = scratch_.poly_begin;
  std::vector<uint32_t>& poly_face_ = scratch_.poly_face;
  std::vector<double>& poly_area_ = scratch_.poly_area;

  // The side cut along the mesh-edge piece between nodes u and v, or nullptr.
  const CutTag* side_cut(uint32_t u, uint32_t v) const;
};

const CutTag* Cutter::side_cut(uint32_t u, uint32_t v) const {
  const auto key = std::minmax(u, v);
  const auto& cuts = scratch_.side_cuts;
  auto it = std::lower_bound(cuts.begin(), cuts.end(), key, [](const auto& c, const auto& k) {
    return std::make_pair(c.lo, c.hi) < std::make_pair(k.first, k.second);
  });
  if (it == cuts.end() || it->lo != key.first || it->hi != key.second) return nullptr;
  return &it->tag;
}

uint32_t Cutter::node_for(const SurfacePoint& p, bool stop, uint32_t vertex_id) {
  if (p.kind == PointKind::kVertex) return p.index;
  if (stop) return static_cast<uint32_t>(mesh_.vertex_count()) + vertex_id;
  node_point_.push_back(p);
  return static_cast<uint32_t>(node_point_.size() - 1);
}

Status Cutter::register_curves() {
  const uint32_t nv = static_cast<uint32_t>(mesh_.vertex_count());
  const uint32_t nc = static_cast<uint32_t>(complex_.vertices.size());
  // Node ids: mesh vertices, then complex vertices off mesh vertices, then other curve points.
  // The first entries are the mesh vertices whatever the mesh: kept from the last computation
  // as far as they reach.
  node_point_.resize(std::min<size_t>(node_point_.size(), std::min(nv, scratch_.vertex_nodes)));
  for (uint32_t v = static_cast<uint32_t>(node_point_.size()); v < nv; ++v) {
    node_point_.push_back(SurfacePoint::vertex(v));
  }
  scratch_.vertex_nodes = nv;
  for (uint32_t c = 0; c < nc; ++c) node_point_.push_back(emb_.points[c]);
  curve_nodes_.resize(emb_.edges.size());
  for (auto& nodes : curve_nodes_) nodes.clear();
  // Which curves pass through each node, and whether at a stop.
  auto& users = scratch_.users;
  users.clear();
  for (size_t e = 0; e < emb_.edges.size(); ++e) {
    const EmbeddedEdge& edge = emb_.edges[e];
    const correspond::ComplexEdge& ce = complex_.edges[e];
    std::vector<uint32_t>& stop_vertex = scratch_.stop_vertex;
    stop_vertex.clear();
    stop_vertex.push_back(ce.a);
    stop_vertex.insert(stop_vertex.end(), ce.via.begin(), ce.via.end());
    stop_vertex.push_back(ce.b);
    size_t next_stop = 0;
    for (size_t i = 0; i < edge.curve.points.size(); ++i) {
      const bool stop = next_stop < edge.stops.size() && edge.stops[next_stop] == i;
      const uint32_t cv = stop ? stop_vertex[next_stop] : 0;
      if (stop) ++next_stop;
      const SurfacePoint p = geodesic::canonical_point(mesh_, edge.curve.points[i]);
      const uint32_t node = node_for(p, stop, cv);
      curve_nodes_[e].push_back(node);
      if (node < nv) users.push_back({node, static_cast<uint32_t>(e), stop});
    }
    // A curve visits each node once (a closed loop returns to its start only at its end).
    std::vector<uint32_t>& sorted = scratch_.sorted;
    sorted.assign(curve_nodes_[e].begin(), curve_nodes_[e].end());
    if (sorted.size() > 1 && sorted.front() == sorted.back()) sorted.pop_back();
    std::sort(sorted.begin(), sorted.end());
    if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
      return diag_.fail(Status::kInvalidArgument, "embedding: edge '%s' visits a point twice",
                        name(e));
    }
  }
  // Curves meet only at complex vertices both stop at (nodes in increasing order, each node's
  // users in the order they were found).
  std::stable_sort(
      users.begin(), users.end(),
      [](const CutScratch::User& x, const CutScratch::User& y) { return x.node < y.node; });
  for (size_t first = 0, end = 0; first < users.size(); first = end) {
    end = first;
    while (end < users.size() && users[end].node == users[first].node) ++end;
    for (size_t a = first; a < end; ++a) {
      for (size_t b = a + 1; b < end; ++b) {
        if (!(users[a].stop && users[b].stop)) {
          const uint32_t ea = users[a].edge, eb = users[b].edge;
          if (ea == eb) continue;  // a closed loop's two ends
          return diag_.fail(Status::kInvalidArgument,
                            "embedding: edges '%s' and '%s' touch at mesh vertex %u", name(ea),
                            name(eb), users[first].node);
        }
      }
    }
  }
  // Scatter the points onto faces and the segments into chords or cut pieces of mesh edges.
  if (side_points_.size() != mesh_.halfedge_count() || interior_.size() != mesh_.face_count()) {
    side_points_.assign(mesh_.halfedge_count(), {});
    interior_.assign(mesh_.face_count(), {});
    chords_.assign(mesh_.face_count(), {});
  } else {
    for (uint32_t h : scratch_.dirty_halfedges) side_points_[h].clear();
    for (uint32_t f : scratch_.dirty_faces) {
      interior_[f].clear();
      chords_[f].clear();
    }
  }
  scratch_.dirty_halfedges.clear();
  scratch_.dirty_faces.clear();
  auto& side_cuts = scratch_.side_cuts;
  side_cuts.clear();
  touched_.assign(mesh_.face_count(), 0);
  for (uint32_t node = nv; node < node_point_.size(); ++node) {
    const SurfacePoint& p = node_point_[node];
    if (p.kind == PointKind::kFace) {
      interior_[p.index].push_back(node);
      scratch_.dirty_faces.push_back(p.index);
      touched_[p.index] = 1;
    } else if (p.kind == PointKind::kEdge) {
      side_points_[p.index].push_back({p.t, node});
      scratch_.dirty_halfedges.push_back(p.index);
      touched_[GeodesicMesh::face_of(p.index)] = 1;
      const uint32_t tw = mesh_.twin(p.index);
      if (tw != kNone) {
        side_points_[tw].push_back({1.0 - p.t, node});
        scratch_.dirty_halfedges.push_back(tw);
        touched_[GeodesicMesh::face_of(tw)] = 1;
      }
    }
  }
  for (size_t e = 0; e < emb_.edges.size(); ++e) {
    const geodesic::SurfaceCurve& curve = emb_.edges[e].curve;
    for (size_t i = 0; i + 1 < curve.points.size(); ++i) {
      const uint32_t u = curve_nodes_[e][i], v = curve_nodes_[e][i + 1];
      if (u == v) continue;
      const uint32_t g = curve.segment_faces[i];
      const CutTag tag{static_cast<uint32_t>(e), u};
      // Along a side of g when both ends lie on the same side.
      const SurfacePoint& pu = node_point_[u];
      const SurfacePoint& pv = node_point_[v];
      bool along = false;
      uint32_t along_side = kNone;
      for (int k = 0; k < 3 && !along; ++k) {
        double su, sv;
        const uint32_t h = 3 * g + static_cast<uint32_t>(k);
        auto on_side = [&](const SurfacePoint& p, double* s) {
          if (p.kind == PointKind::kVertex) {
            if (mesh_.origin(h) == p.index) return *s = 0.0, true;
            if (mesh_.target(h) == p.index) return *s = 1.0, true;
            return false;
          }
          if (p.kind == PointKind::kEdge) {
            if (p.index == h) return *s = p.t, true;
            if (mesh_.twin(h) != kNone && p.index == mesh_.twin(h)) return *s = 1.0 - p.t, true;
          }
          return false;
        };
        if (on_side(pu, &su) && on_side(pv, &sv)) {
          along = true;
          along_side = h;
        }
      }
      if (along) {
        touched_[g] = 1;
        const uint32_t tw = mesh_.twin(along_side);
        if (tw != kNone) touched_[GeodesicMesh::face_of(tw)] = 1;
        const auto key = std::minmax(u, v);
        side_cuts.push_back({key.first, key.second, tag, static_cast<uint32_t>(side_cuts.size())});
      } else {
        chords_[g].push_back({u, v, tag});
        scratch_.dirty_faces.push_back(g);
        touched_[g] = 1;
      }
    }
  }
  // Two segments along the same piece of mesh edge: the second one found is named (nothing
  // else in the loop above can fail, so reporting it here names the same edge).
  std::sort(side_cuts.begin(), side_cuts.end(),
            [](const CutScratch::SideCut& x, const CutScratch::SideCut& y) {
              return std::tie(x.lo, x.hi, x.order) < std::tie(y.lo, y.hi, y.order);
            });
  uint32_t first_repeat = kNone;
  for (size_t i = 1; i < side_cuts.size(); ++i) {
    if (side_cuts[i].lo == side_cuts[i - 1].lo && side_cuts[i].hi == side_cuts[i - 1].hi) {
      first_repeat = std::min(first_repeat, side_cuts[i].order);
    }
  }
  if (first_repeat != kNone) {
    uint32_t e = 0;
    for (const CutScratch::SideCut& c : side_cuts) {
      if (c.order == first_repeat) e = c.tag.edge;
    }
    return diag_.fail(Status::kInvalidArgument,
                      "embedding: edge '%s' runs along a mesh edge another curve runs along too",
                      name(e));
  }
  return Status::kOk;
}

Eigen::Vector2d Cutter::layout_position(uint32_t f, const Eigen::Vector2d corner[3],
                                        uint32_t node) const {
  const SurfacePoint& p = node_point_[node];
  double b[3];
  geodesic::barycentric_in_face(mesh_, p, f, b);
  return b[0] * corner[0] + b[1] * corner[1] + b[2] * corner[2];
}

Status Cutter::cut_face(uint32_t f) {
  // Most faces no curve touches: the face itself is the one polygon (no allocation).
  if (!touched_[f]) {
    poly_begin_.push_back(static_cast<uint32_t>(sides_.size()));
    poly_face_.push_back(f);
    poly_area_.push_back(geodesic::intrinsic_area(mesh_, f));
    for (int k = 0; k < 3; ++k) {
      const uint32_t h = 3 * f + static_cast<uint32_t>(k);
      sides_.push_back({mesh_.origin(h), mesh_.target(h),
                        mesh_.twin(h) == kNone ? SideKind::kBoundary : SideKind::kFree,
                        mesh_.edge_of(h), 0});
    }
    return Status::kOk;
  }
  Eigen::Vector2d corner[3];
  mesh_.layout_face(f, corner);
  // Local graph: nodes and undirected edges (few per face: linear searches, reused buffers).
  std::vector<uint32_t>& nodes = scratch_.face_nodes;
  nodes.clear();
  auto add_node = [&](uint32_t g) {
    const auto it = std::find(nodes.begin(), nodes.end(), g);
    if (it != nodes.end()) return static_cast<uint32_t>(it - nodes.begin());
    nodes.push_back(g);
    return static_cast<uint32_t>(nodes.size() - 1);
  };
  struct LocalEdge {
    uint32_t a, b;     // local nodes
    PolygonSide side;  // as traversed a -> b
  };
  std::vector<LocalEdge> edges;
  std::vector<std::pair<uint32_t, uint32_t>>& seen = scratch_.face_seen;
  seen.clear();
  // Inserts the undirected pair; false if it was there.
  auto insert_seen = [&seen](std::pair<uint32_t, uint32_t> key) {
    if (std::find(seen.begin(), seen.end(), key) != seen.end()) return false;
    seen.push_back(key);
    return true;
  };
  for (int k = 0; k < 3; ++k) {
    const uint32_t h = 3 * f + static_cast<uint32_t>(k);
    std::vector<std::pair<double, uint32_t>>& pts = scratch_.side_pts;
    pts.assign(side_points_[h].begin(), side_points_[h].end());
    pts.push_back({0.0, mesh_.origin(h)});
    pts.push_back({1.0, mesh_.target(h)});
    std::sort(pts.begin(), pts.end());
    pts.erase(std::unique(pts.begin(), pts.end(),
                          [](const auto& x, const auto& y) { return x.second == y.second; }),
              pts.end());
    for (size_t i = 0; i + 1 < pts.size(); ++i) {
      if (!(pts[i + 1].first - pts[i].first > 1e-12)) {
        return diag_.fail(Status::kInvalidArgument,
                          "embedding: two curve points coincide on mesh edge %u (curves touch "
                          "or cross there)",
                          mesh_.edge_of(h));
      }
      const uint32_t u = pts[i].second, v = pts[i + 1].second;
      PolygonSide side{u, v, SideKind::kFree, mesh_.edge_of(h), 0};
      if (const CutTag* cut = side_cut(u, v)) {
        side.kind = SideKind::kCut;
        const int32_t id = static_cast<int32_t>(cut->edge) + 1;
        side.signed_edge = cut->from == u ? id : -id;
      } else if (mesh_.twin(h) == kNone) {
        side.kind = SideKind::kBoundary;
      }
      edges.push_back({add_node(u), add_node(v), side});
      insert_seen(std::minmax(u, v));
    }
  }
  for (uint32_t node : interior_[f]) add_node(node);
  for (const Chord& c : chords_[f]) {
    if (!insert_seen(std::minmax(c.u, c.v))) {
      return diag_.fail(Status::kInvalidArgument,
                        "embedding: edge '%s' and another curve share a segment in face %u",
                        name(c.tag.edge), f);
    }
    const int32_t id = static_cast<int32_t>(c.tag.edge) + 1;
    edges.push_back({add_node(c.u), add_node(c.v),
                     PolygonSide{c.u, c.v, SideKind::kCut, kNone, c.tag.from == c.u ? id : -id}});
  }
  std::vector<Eigen::Vector2d> pos(nodes.size());
  for (size_t i = 0; i < nodes.size(); ++i) pos[i] = layout_position(f, corner, nodes[i]);
  // Crossing chords (proper intersection of two segments in the face's plane).
  const size_t first_chord = edges.size() - chords_[f].size();
  for (size_t i = first_chord; i < edges.size(); ++i) {
    for (size_t j = i + 1; j < edges.size(); ++j) {
      const Eigen::Vector2d &a = pos[edges[i].a], &b = pos[edges[i].b];
      const Eigen::Vector2d &c = pos[edges[j].a], &d = pos[edges[j].b];
      const double o1 = cross2(b - a, c - a), o2 = cross2(b - a, d - a);
      const double o3 = cross2(d - c, a - c), o4 = cross2(d - c, b - c);
      if (o1 * o2 < 0.0 && o3 * o4 < 0.0) {
        const int32_t ei = std::abs(edges[i].side.signed_edge) - 1;
        const int32_t ej = std::abs(edges[j].side.signed_edge) - 1;
        return diag_.fail(Status::kInvalidArgument,
                          "embedding: edges '%s' and '%s' cross in face %u",
                          name(static_cast<size_t>(ei)), name(static_cast<size_t>(ej)), f);
      }
    }
  }
  // Directed edges 2 i (a -> b) and 2 i + 1 (b -> a), sorted by angle round their origin.
  const size_t nd = 2 * edges.size();
  auto d_from = [&](size_t d) { return d % 2 == 0 ? edges[d / 2].a : edges[d / 2].b; };
  auto d_to = [&](size_t d) { return d % 2 == 0 ? edges[d / 2].b : edges[d / 2].a; };
  std::vector<std::vector<uint32_t>>& out_of = scratch_.out_of;
  if (out_of.size() < nodes.size()) out_of.resize(nodes.size());
  for (size_t i = 0; i < nodes.size(); ++i) out_of[i].clear();
  for (uint32_t d = 0; d < nd; ++d) out_of[d_from(d)].push_back(d);
  std::vector<uint32_t>& rank = scratch_.rank;
  rank.assign(nd, 0);
  for (size_t node = 0; node < nodes.size(); ++node) {
    std::vector<uint32_t>& list = out_of[node];
    std::vector<double>& angle = scratch_.angle;
    angle.clear();
    for (uint32_t d : list) {
      const Eigen::Vector2d v = pos[d_to(d)] - pos[d_from(d)];
      angle.push_back(std::atan2(v.y(), v.x()));
    }
    std::vector<uint32_t>& order = scratch_.order;
    order.resize(list.size());
    std::iota(order.begin(), order.end(), 0u);
    std::sort(order.begin(), order.end(),
              [&](uint32_t x, uint32_t y) { return angle[x] < angle[y]; });
    std::vector<uint32_t>& sorted = scratch_.sorted;
    sorted.clear();
    for (uint32_t o : order) sorted.push_back(list[o]);
    for (size_t i = 0; i + 1 < order.size(); ++i) {
      if (angle[order[i]] == angle[order[i + 1]]) {
        return diag_.fail(Status::kInvalidArgument,
                          "embedding: two curve segments overlap in face %u", f);
      }
    }
    list.assign(sorted.begin(), sorted.end());
    for (uint32_t i = 0; i < list.size(); ++i) rank[list[i]] = i;
  }
  // next(a -> b): the edge leaving b just clockwise of b -> a (the face on the left).
  auto next = [&](uint32_t d) {
    const uint32_t twin = d ^ 1u;
    const auto& list = out_of[d_from(twin)];
    const uint32_t r = rank[twin];
    return list[(r + list.size() - 1) % list.size()];
  };
  std::vector<uint8_t>& used = scratch_.used;
  used.assign(nd, 0);
  size_t outer = 0;
  for (uint32_t start = 0; start < nd; ++start) {
    if (used[start]) continue;
    std::vector<uint32_t>& cycle = scratch_.cycle;
    cycle.clear();
    uint32_t d = start;
    bool reverse_side = false;
    while (!used[d]) {
      used[d] = 1;
      cycle.push_back(d);
      // Sides were added from lower to higher parameter; their reverse is the outside.
      if (d % 2 == 1 && edges[d / 2].side.mesh_edge != kNone) reverse_side = true;
      d = next(d);
    }
    double area = 0.0;
    for (uint32_t c : cycle) area += cross2(pos[d_from(c)], pos[d_to(c)]);
    area *= 0.5;
    if (reverse_side) {
      ++outer;
      continue;
    }
    if (!(area > 0.0)) {
      return diag_.fail(Status::kInvalidArgument,
                        "embedding: curve segments in face %u enclose no area (a curve lying "
                        "within one face?)",
                        f);
    }
    poly_begin_.push_back(static_cast<uint32_t>(sides_.size()));
    poly_face_.push_back(f);
    poly_area_.push_back(area);
    for (uint32_t c : cycle) {
      PolygonSide side = edges[c / 2].side;
      if (c % 2 == 1) {
        std::swap(side.from, side.to);
        side.signed_edge = -side.signed_edge;
      }
      sides_.push_back(side);
    }
  }
  if (outer != 1) {
    return diag_.fail(Status::kInvalidArgument,
                      "embedding: the curves in face %u split it inconsistently", f);
  }
  return Status::kOk;
}

Status Cutter::fill(CellAreas* out) {
  poly_begin_.push_back(static_cast<uint32_t>(sides_.size()));
  const size_t np = poly_face_.size();
  auto sides_of = [&](size_t p) { return std::make_pair(poly_begin_[p], poly_begin_[p + 1]); };
  // Regions: polygons joined across free sides; corners joined across them for the Euler count.
  UnionFind region(np), corner(sides_.size());
  std::vector<uint32_t> side_poly(sides_.size());
  for (size_t p = 0; p < np; ++p) {
    const auto [b, e] = sides_of(p);
    for (uint32_t s = b; s < e; ++s) side_poly[s] = static_cast<uint32_t>(p);
  }
  size_t unmatched = 0;
  match_free_sides(
      sides_, mesh_.edge_count(),
      [&](uint32_t s, uint32_t t) {
        const uint32_t p = side_poly[s];
        region.join(p, side_poly[t]);
        // Corner of side s is its `from` node; the corner after it (next side) is its `to` node.
        const auto [b, e] = sides_of(p);
        const uint32_t s_next = s + 1 < e ? s + 1 : b;
        const auto [tb, te] = sides_of(side_poly[t]);
        const uint32_t t_next = t + 1 < te ? t + 1 : tb;
        corner.join(s, t_next);  // both at side.from
        corner.join(s_next, t);  // both at side.to
      },
      [&](uint32_t) { ++unmatched; });
  if (unmatched != 0) {
    return diag_.fail(Status::kInternal,
                      "cell areas: %zu pieces of interior mesh edges have no partner", unmatched);
  }
  // Signed complex edge -> the cell on its left.
  const size_t ncell = complex_.cells.size();
  const CellOfSignedEdge cell_of(complex_);
  std::vector<int32_t> region_cell(np, -1);  // per region root
  for (size_t p = 0; p < np; ++p) {
    const auto [b, e] = sides_of(p);
    const uint32_t r = region.find(static_cast<uint32_t>(p));
    for (uint32_t s = b; s < e; ++s) {
      if (sides_[s].kind != SideKind::kCut) continue;
      const int32_t id = sides_[s].signed_edge;
      const int32_t cell = cell_of(id);
      if (cell < 0) {
        return diag_.fail(Status::kInvalidArgument,
                          "embedding: the region on the %s of edge '%s' belongs to no cell",
                          id > 0 ? "left" : "right", name(static_cast<size_t>(std::abs(id) - 1)));
      }
      if (region_cell[r] >= 0 && region_cell[r] != cell) {
        return diag_.fail(Status::kInvalidArgument,
                          "embedding: cells '%s' and '%s' are one region (their curves do not "
                          "separate them: crossing or open curves)",
                          complex_.cells[static_cast<size_t>(region_cell[r])].name.c_str(),
                          complex_.cells[static_cast<size_t>(cell)].name.c_str());
      }
      region_cell[r] = cell;
    }
  }
  std::vector<size_t> regions_per_cell(ncell, 0);
  for (size_t r = 0; r < np; ++r) {
    if (region.find(static_cast<uint32_t>(r)) == r && region_cell[r] >= 0) {
      ++regions_per_cell[static_cast<size_t>(region_cell[r])];
    }
  }
  for (size_t c = 0; c < ncell; ++c) {
    if (regions_per_cell[c] != 1) {
      return diag_.fail(Status::kInvalidArgument,
                        "embedding: cell '%s' is %zu regions, not one (curves touching or "
                        "crossing?)",
                        complex_.cells[c].name.c_str(), regions_per_cell[c]);
    }
  }
  out->cell_area.assign(ncell, 0.0);
  out->face_cell.assign(mesh_.face_count(), -1);
  out->polygons.clear();
  out->split_faces = 0;
  std::vector<uint32_t> polys_in_face(mesh_.face_count(), 0);
  std::vector<int64_t> faces(ncell, 0), half_free(ncell, 0), closed(ncell, 0);
  // Corner classes per cell (a class lies in one region, so in one cell).
  std::vector<int64_t> corner_classes(ncell, 0);
  std::vector<uint8_t> corner_seen(sides_.size(), 0);
  for (size_t p = 0; p < np; ++p) {
    const int32_t c = region_cell[region.find(static_cast<uint32_t>(p))];
    if (c < 0) {
      return diag_.fail(Status::kInvalidArgument,
                        "embedding: the region of mesh face %u borders no curve (a surface part "
                        "outside every cell)",
                        poly_face_[p]);
    }
    const size_t cu = static_cast<size_t>(c);
    out->cell_area[cu] += poly_area_[p];
    const auto [b, e] = sides_of(p);
    out->polygons.push_back({poly_face_[p], c, poly_area_[p], e - b});
    ++polys_in_face[poly_face_[p]];
    out->face_cell[poly_face_[p]] = c;
    ++faces[cu];
    for (uint32_t s = b; s < e; ++s) {
      if (sides_[s].kind == SideKind::kFree) {
        ++half_free[cu];
      } else {
        ++closed[cu];
      }
      const uint32_t root = corner.find(s);
      if (!corner_seen[root]) {
        corner_seen[root] = 1;
        ++corner_classes[cu];
      }
    }
  }
  for (uint32_t f = 0; f < mesh_.face_count(); ++f) {
    if (polys_in_face[f] > 1) {
      out->face_cell[f] = -1;
      ++out->split_faces;
    }
  }
  out->euler.assign(ncell, 0);
  for (size_t c = 0; c < ncell; ++c) {
    const int64_t chi = corner_classes[c] - (half_free[c] / 2 + closed[c]) + faces[c];
    out->euler[c] = static_cast<int32_t>(chi);
    if (chi != 1) {
      return diag_.fail(Status::kInvalidArgument,
                        "embedding: cell '%s' is not a topological disc (Euler characteristic "
                        "%lld of the cell cut open along its curves)",
                        complex_.cells[c].name.c_str(), static_cast<long long>(chi));
    }
  }
  return Status::kOk;
}

Status Cutter::run(CellAreas* out) {
  if (emb_.mesh == nullptr || emb_.complex == nullptr ||
      emb_.edges.size() != complex_.edges.size()) {
    return diag_.fail(Status::kInvalidArgument, "cell areas: the embedding is incomplete");
  }
  Status st = register_curves();
  if (st != Status::kOk) return st;
  sides_.clear();
  poly_begin_.clear();
  poly_face_.clear();
  poly_area_.clear();
  for (uint32_t f = 0; f < mesh_.face_count(); ++f) {
    st = cut_face(f);
    if (st != Status::kOk) return st;
  }
  out->recut_faces = mesh_.face_count();
  out->mesh_area = 0.0;
  for (uint32_t f = 0; f < mesh_.face_count(); ++f) {
    out->mesh_area += geodesic::intrinsic_area(mesh_, f);
  }
  return fill(out);
}

Status Cutter::run_restricted(const std::vector<uint8_t>& face_mask,
                              const std::vector<uint8_t>& star, CellAreas* out) {
  Status st = register_curves();
  if (st != Status::kOk) return st;
  sides_.clear();
  poly_begin_.clear();
  poly_face_.clear();
  poly_area_.clear();
  for (uint32_t f = 0; f < mesh_.face_count(); ++f) {
    if (!face_mask[f]) continue;
    st = cut_face(f);
    if (st != Status::kOk) return st;
  }
  return fill_star(star, out);
}

Status Cutter::fill_star(const std::vector<uint8_t>& star, CellAreas* out) {
  poly_begin_.push_back(static_cast<uint32_t>(sides_.size()));
  const size_t np = poly_face_.size();
  auto sides_of = [&](size_t p) { return std::make_pair(poly_begin_[p], poly_begin_[p + 1]); };
  UnionFind region(np), corner(sides_.size());
  std::vector<uint32_t> side_poly(sides_.size());
  for (size_t p = 0; p < np; ++p) {
    const auto [b, e] = sides_of(p);
    for (uint32_t s = b; s < e; ++s) side_poly[s] = static_cast<uint32_t>(p);
  }
  std::vector<uint32_t> open_polys;  // polygons with a free side whose partner is not cut here
  match_free_sides(
      sides_, mesh_.edge_count(),
      [&](uint32_t s, uint32_t t) {
        const uint32_t p = side_poly[s];
        region.join(p, side_poly[t]);
        const auto [b, e] = sides_of(p);
        const uint32_t s_next = s + 1 < e ? s + 1 : b;
        const auto [tb, te] = sides_of(side_poly[t]);
        const uint32_t t_next = t + 1 < te ? t + 1 : tb;
        corner.join(s, t_next);
        corner.join(s_next, t);
      },
      [&](uint32_t s) { open_polys.push_back(side_poly[s]); });
  std::vector<uint8_t> open(np, 0);
  for (uint32_t p : open_polys) open[region.find(p)] = 1;
  const size_t ncell = complex_.cells.size();
  const CellOfSignedEdge cell_of(complex_);
  // Region -> cell (-1: borders no curve). A cut side of an unknown edge side, or a region
  // bordering two cells, is left to the full computation to report.
  std::vector<int32_t> region_cell(np, -2);
  for (size_t p = 0; p < np; ++p) {
    const auto [b, e] = sides_of(p);
    const uint32_t r = region.find(static_cast<uint32_t>(p));
    if (region_cell[r] == -2) region_cell[r] = -1;
    for (uint32_t s = b; s < e; ++s) {
      if (sides_[s].kind != SideKind::kCut) continue;
      const int32_t cell = cell_of(sides_[s].signed_edge);
      if (cell < 0) return Status::kInvalidArgument;
      if (region_cell[r] >= 0 && region_cell[r] != cell) return Status::kInvalidArgument;
      region_cell[r] = cell;
    }
  }
  std::vector<size_t> regions_per_cell(ncell, 0);
  for (size_t r = 0; r < np; ++r) {
    if (region.find(static_cast<uint32_t>(r)) != r) continue;
    const int32_t c = region_cell[r];
    if (c < 0) {
      if (!open[r]) return Status::kInvalidArgument;  // inside the mask, bordering no curve
      continue;
    }
    if (!star[static_cast<size_t>(c)]) continue;   // a piece of a cell outside the star
    if (open[r]) return Status::kInvalidArgument;  // a star cell reaches beyond the mask
    ++regions_per_cell[static_cast<size_t>(c)];
  }
  std::vector<int64_t> faces(ncell, 0), half_free(ncell, 0), closed(ncell, 0);
  // Corner classes per cell (a class lies in one region, so in one cell).
  std::vector<int64_t> corner_classes(ncell, 0);
  std::vector<uint8_t> corner_seen(sides_.size(), 0);
  for (size_t c = 0; c < ncell; ++c) {
    if (star[c] && regions_per_cell[c] != 1) return Status::kInvalidArgument;
    if (star[c]) out->cell_area[c] = 0.0;
  }
  out->polygons.clear();
  for (size_t p = 0; p < np; ++p) {
    const int32_t c = region_cell[region.find(static_cast<uint32_t>(p))];
    if (c < 0 || !star[static_cast<size_t>(c)]) continue;
    const size_t cu = static_cast<size_t>(c);
    out->cell_area[cu] += poly_area_[p];
    const auto [b, e] = sides_of(p);
    out->polygons.push_back({poly_face_[p], c, poly_area_[p], e - b});
    ++faces[cu];
    for (uint32_t s = b; s < e; ++s) {
      if (sides_[s].kind == SideKind::kFree) {
        ++half_free[cu];
      } else {
        ++closed[cu];
      }
      const uint32_t root = corner.find(s);
      if (!corner_seen[root]) {
        corner_seen[root] = 1;
        ++corner_classes[cu];
      }
    }
  }
  for (size_t c = 0; c < ncell; ++c) {
    if (!star[c]) continue;
    const int64_t chi = corner_classes[c] - (half_free[c] / 2 + closed[c]) + faces[c];
    out->euler[c] = static_cast<int32_t>(chi);
    if (chi != 1) return Status::kInvalidArgument;
  }
  return Status::kOk;
}

}  // namespace

Status compute_cell_areas(const EmbeddedComplex& embedded, CellAreas* out, Diagnostics& diag) {
  if (embedded.mesh == nullptr || embedded.complex == nullptr) {
    return diag.fail(Status::kInvalidArgument, "cell areas: the embedding is empty");
  }
  Cutter cutter(embedded, diag);
  return cutter.run(out);
}

}  // namespace ssm::match

namespace ssm::match {

Status update_cell_areas(const EmbeddedComplex& embedded, uint32_t vertex, const CellAreas& before,
                         CellAreas* after, Diagnostics& diag, bool cells_only) {
  if (embedded.mesh == nullptr || embedded.complex == nullptr) {
    return diag.fail(Status::kInvalidArgument, "cell areas: the embedding is empty");
  }
  const GeodesicMesh& mesh = *embedded.mesh;
  const correspond::CellComplex& complex = *embedded.complex;
  const size_t ncell = complex.cells.size();
  auto full = [&]() { return compute_cell_areas(embedded, after, diag); };
  if (vertex >= complex.vertices.size() || before.cell_area.size() != ncell ||
      before.face_cell.size() != mesh.face_count() ||
      embedded.edges.size() != complex.edges.size()) {
    return full();
  }
  // The star: the cells with an edge through the vertex, and the faces they covered.
  std::vector<uint8_t> moved(complex.edges.size(), 0), star(ncell, 0);
  for (size_t e = 0; e < complex.edges.size(); ++e) {
    const correspond::ComplexEdge& edge = complex.edges[e];
    bool uses = edge.a == vertex || edge.b == vertex;
    for (uint32_t v : edge.via) uses = uses || v == vertex;
    moved[e] = uses ? 1 : 0;
  }
  for (size_t c = 0; c < ncell; ++c) {
    for (int32_t id : complex.cells[c].edges) {
      if (moved[static_cast<size_t>(std::abs(id) - 1)]) star[c] = 1;
    }
  }
  // Kept per thread (cut_scratch); face_mask is all zero again when this returns.
  std::vector<uint8_t>& face_mask = cut_scratch().face_mask;
  face_mask.resize(mesh.face_count(), 0);
  std::vector<uint32_t> masked;  // the faces of face_mask, each once, in the order first seen
  double star_area = 0.0;
  for (const CellPolygon& p : before.polygons) {
    if (p.cell >= 0 && star[static_cast<size_t>(p.cell)] && !face_mask[p.face]) {
      face_mask[p.face] = 1;
      masked.push_back(p.face);
    }
  }
  struct ClearMask {
    std::vector<uint8_t>& mask;
    const std::vector<uint32_t>& faces;
    ~ClearMask() {
      for (uint32_t f : faces) mask[f] = 0;
    }
  } clear_mask{face_mask, masked};
  for (size_t c = 0; c < ncell; ++c) {
    if (star[c]) star_area += before.cell_area[c];
  }
  // The star's union does not change when only its vertex moves; a moved curve outside those
  // faces has left it (crossed another curve): the full computation reports that.
  for (size_t e = 0; e < complex.edges.size(); ++e) {
    if (!moved[e]) continue;
    for (uint32_t f : embedded.edges[e].curve.segment_faces) {
      if (!face_mask[f]) return full();
    }
  }
  CellAreas updated;
  updated.cell_area = before.cell_area;
  updated.euler = before.euler;
  Diagnostics quiet;
  {
    Cutter cutter(embedded, quiet);
    if (cutter.run_restricted(face_mask, star, &updated) != Status::kOk) return full();
  }
  double new_area = 0.0;
  for (size_t c = 0; c < ncell; ++c) {
    if (star[c]) new_area += updated.cell_area[c];
  }
  if (!(std::abs(new_area - star_area) <= 1e-9 * before.mesh_area)) return full();
  after->recut_faces = masked.size();
  after->mesh_area = before.mesh_area;
  if (cells_only) {
    after->cell_area = std::move(updated.cell_area);
    after->euler = std::move(updated.euler);
    return Status::kOk;
  }
  // Merge: the other cells' polygons stay, the star's are replaced. Both lists are in face
  // order, so a stable merge (kept polygons first within a face, as a stable sort of the two
  // lists appended would put them) is linear.
  std::vector<CellPolygon>& polygons = after->polygons;
  polygons.clear();
  polygons.reserve(before.polygons.size() + updated.polygons.size());
  auto new_it = updated.polygons.begin();
  for (const CellPolygon& p : before.polygons) {
    if (p.cell >= 0 && star[static_cast<size_t>(p.cell)]) continue;
    for (; new_it != updated.polygons.end() && new_it->face < p.face; ++new_it) {
      polygons.push_back(*new_it);
    }
    polygons.push_back(p);
  }
  polygons.insert(polygons.end(), new_it, updated.polygons.end());
  // Only the masked faces' polygons changed: their cells and split counts are redone, every
  // other face keeps its entry (before is the result of the same rule).
  after->face_cell = before.face_cell;
  after->split_faces = before.split_faces;
  std::vector<uint32_t>& per_face = cut_scratch().per_face;
  per_face.resize(mesh.face_count(), 0);
  for (uint32_t f : masked) {
    if (before.face_cell[f] == -1) --after->split_faces;
  }
  for (const CellPolygon& p : polygons) {
    if (!face_mask[p.face]) continue;
    ++per_face[p.face];
    after->face_cell[p.face] = p.cell;
  }
  for (uint32_t f : masked) {
    if (per_face[f] > 1) {
      after->face_cell[f] = -1;
      ++after->split_faces;
    }
    per_face[f] = 0;
  }
  after->cell_area = std::move(updated.cell_area);
  after->euler = std::move(updated.euler);
  return Status::kOk;
}

Status update_cell_areas(const EmbeddedComplex& embedded, uint32_t vertex, CellAreas* areas,
                         Diagnostics& diag) {
  if (embedded.mesh == nullptr || embedded.complex == nullptr) {
    return diag.fail(Status::kInvalidArgument, "cell areas: the embedding is empty");
  }
  static thread_local CellAreas next;
  if (update_cell_areas(embedded, vertex, *areas, &next, diag) != Status::kOk) {
    // As the full computation in place leaves it (and reports).
    return compute_cell_areas(embedded, areas, diag);
  }
  std::swap(*areas, next);
  return Status::kOk;
}

}  // namespace ssm::match
