#include "match/embedded_complex.h"

#include <algorithm>
#include <cstdio>

#include "core/result.h"

namespace ssm::match {

using geodesic::GeodesicMesh;
using geodesic::kNone;
using geodesic::PointKind;
using geodesic::SurfaceCurve;
using geodesic::SurfacePoint;

const char* edge_label(const correspond::CellComplex& complex, size_t e, char (&buffer)[32]) {
  if (e < complex.edges.size() && !complex.edges[e].name.empty()) {
    return complex.edges[e].name.c_str();
  }
  std::snprintf(buffer, sizeof buffer, "#%zu", e + 1);
  return buffer;
}

namespace {

// The boundary half-edge leaving the target of boundary half-edge h (interior on its left).
uint32_t next_boundary_halfedge(const GeodesicMesh& mesh, uint32_t h) {
  uint32_t g = GeodesicMesh::next(h);
  for (size_t guard = 0; guard < mesh.halfedge_count() && mesh.twin(g) != kNone; ++guard) {
    g = GeodesicMesh::next(mesh.twin(g));
  }
  return mesh.twin(g) == kNone ? g : kNone;
}

uint32_t boundary_halfedge_from(const GeodesicMesh& mesh, uint32_t v) {
  for (uint32_t f : mesh.vertex_faces(v)) {
    const uint32_t h = 3 * f + static_cast<uint32_t>(mesh.corner_of(f, v));
    if (mesh.twin(h) == kNone) return h;
  }
  return kNone;
}

// The boundary arc from vertex `from` to vertex `to` along the boundary direction, as a vertex
// list; empty if `to` is not reached.
std::vector<uint32_t> boundary_arc(const GeodesicMesh& mesh, uint32_t from, uint32_t to) {
  std::vector<uint32_t> arc;
  uint32_t h = boundary_halfedge_from(mesh, from);
  if (h == kNone) return arc;
  arc.push_back(from);
  for (size_t guard = 0; guard <= mesh.halfedge_count() && h != kNone; ++guard) {
    const uint32_t v = mesh.target(h);
    arc.push_back(v);
    if (v == to) return arc;
    if (v == from) break;
    h = next_boundary_halfedge(mesh, h);
  }
  arc.clear();
  return arc;
}

void append_curve(SurfaceCurve* out, const SurfaceCurve& piece) {
  const size_t skip = out->points.empty() ? 0 : 1;  // the shared stop
  for (size_t i = skip; i < piece.points.size(); ++i) out->points.push_back(piece.points[i]);
  out->segment_faces.insert(out->segment_faces.end(), piece.segment_faces.begin(),
                            piece.segment_faces.end());
}

Status embed_boundary_edge(const EmbeddedComplex& emb, size_t e, EmbeddedEdge* out,
                           Diagnostics& diag) {
  const GeodesicMesh& mesh = *emb.mesh;
  const correspond::ComplexEdge& edge = emb.complex->edges[e];
  char label[32];
  const char* name = edge_label(*emb.complex, e, label);
  std::vector<uint32_t> stops_v;
  stops_v.push_back(edge.a);
  stops_v.insert(stops_v.end(), edge.via.begin(), edge.via.end());
  stops_v.push_back(edge.b);
  for (uint32_t s : stops_v) {
    const SurfacePoint& p = emb.points[s];
    if (p.kind != PointKind::kVertex || boundary_halfedge_from(mesh, p.index) == kNone) {
      return diag.fail(Status::kInvalidArgument,
                       "embedding: boundary edge '%s': vertex '%s' is not a mesh vertex on the "
                       "mesh boundary",
                       name, emb.complex->vertices[s].c_str());
    }
  }
  std::vector<uint8_t> is_stop(emb.points.size(), 0);
  for (uint32_t s : stops_v) is_stop[s] = 1;
  // Complex vertices at mesh vertices, to reject arcs through a foreign one.
  auto arc_is_clean = [&](const std::vector<uint32_t>& arc) {
    for (size_t i = 1; i + 1 < arc.size(); ++i) {
      for (size_t c = 0; c < emb.points.size(); ++c) {
        if (!is_stop[c] && emb.points[c].kind == PointKind::kVertex &&
            emb.points[c].index == arc[i]) {
          return false;
        }
      }
    }
    return true;
  };
  const auto build = [&](bool forward, std::vector<uint32_t>* vertices, std::vector<uint32_t>* at) {
    vertices->clear();
    at->clear();
    for (size_t k = 0; k + 1 < stops_v.size(); ++k) {
      const uint32_t u = emb.points[stops_v[k]].index, w = emb.points[stops_v[k + 1]].index;
      std::vector<uint32_t> arc = forward ? boundary_arc(mesh, u, w) : boundary_arc(mesh, w, u);
      if (arc.empty() || !arc_is_clean(arc)) return false;
      if (!forward) std::vector<uint32_t>(arc.rbegin(), arc.rend()).swap(arc);
      if (vertices->empty()) {
        at->push_back(0);
        vertices->push_back(arc.front());
      }
      vertices->insert(vertices->end(), arc.begin() + 1, arc.end());
      at->push_back(static_cast<uint32_t>(vertices->size() - 1));
    }
    return true;
  };
  std::vector<uint32_t> vertices, at;
  if (!build(true, &vertices, &at) && !build(false, &vertices, &at)) {
    return diag.fail(Status::kInvalidArgument,
                     "embedding: boundary edge '%s': no arc of the mesh boundary joins its ends "
                     "without passing another complex vertex",
                     name);
  }
  out->curve.clear();
  out->stops = at;
  for (size_t i = 0; i < vertices.size(); ++i) {
    out->curve.points.push_back(SurfacePoint::vertex(vertices[i]));
    if (i == 0) continue;
    // The boundary face of the mesh edge between the two vertices.
    uint32_t face = kNone;
    for (uint32_t f : mesh.vertex_faces(vertices[i - 1])) {
      const int c = mesh.corner_of(f, vertices[i - 1]);
      const uint32_t h = 3 * f + static_cast<uint32_t>(c);
      const uint32_t hp = GeodesicMesh::prev(h);
      if ((mesh.target(h) == vertices[i] && mesh.twin(h) == kNone) ||
          (mesh.origin(hp) == vertices[i] && mesh.twin(hp) == kNone)) {
        face = f;
        break;
      }
    }
    out->curve.segment_faces.push_back(face);
  }
  out->length = geodesic::curve_length(mesh, out->curve);
  return Status::kOk;
}

// piece(from, to, curve, diag) computes the shortest geodesic between stops `from` and `to`
// (complex vertex indices).
template <typename Piece>
Status embed_geodesic_edge(const EmbeddedComplex& emb, size_t e, Piece&& piece_path,
                           EmbeddedEdge* out, Diagnostics& diag) {
  const correspond::ComplexEdge& edge = emb.complex->edges[e];
  // Kept per thread: a line search re-embeds a vertex's edges thousands of times.
  static thread_local std::vector<uint32_t> stops_v;
  stops_v.clear();
  stops_v.push_back(edge.a);
  stops_v.insert(stops_v.end(), edge.via.begin(), edge.via.end());
  stops_v.push_back(edge.b);
  out->curve.clear();
  out->stops.clear();
  out->stops.push_back(0);
  // Not reserved to the strip's capacity (megabytes on a big mesh, per edge and trial): a curve
  // has a few hundred points and grows as needed (kept per thread, so it grows once).
  static thread_local SurfaceCurve piece;
  for (size_t k = 0; k + 1 < stops_v.size(); ++k) {
    const Status st = piece_path(stops_v[k], stops_v[k + 1], &piece, diag);
    if (st != Status::kOk) {
      char label[32];
      return diag.add_context(
          "embedding: edge '%s' from '%s' to '%s': ", edge_label(*emb.complex, e, label),
          emb.complex->vertices[stops_v[k]].c_str(), emb.complex->vertices[stops_v[k + 1]].c_str());
    }
    append_curve(&out->curve, piece);
    // The path ends at the stop itself: pin the exact point (its canonical form).
    out->curve.points.back() = emb.points[stops_v[k + 1]];
    out->stops.push_back(static_cast<uint32_t>(out->curve.points.size() - 1));
  }
  out->curve.points.front() = emb.points[stops_v.front()];
  out->length = geodesic::curve_length(*emb.mesh, out->curve);
  return Status::kOk;
}

auto plain_pieces(const EmbeddedComplex& emb, geodesic::ShortestPath& paths) {
  return [&emb, &paths](uint32_t from, uint32_t to, SurfaceCurve* curve, Diagnostics& diag) {
    return paths.run(emb.points[from], emb.points[to], curve, nullptr, diag);
  };
}

}  // namespace

Status embed_complex(const GeodesicMesh& mesh, const correspond::CellComplex& complex,
                     std::span<const SurfacePoint> points, geodesic::ShortestPath& paths,
                     EmbeddedComplex* out, Diagnostics& diag) {
  SSM_TRY(correspond::validate_complex(complex, diag));
  if (points.size() != complex.vertices.size()) {
    return diag.fail(Status::kInvalidArgument,
                     "embedding: %zu surface points for a complex of %zu vertices", points.size(),
                     complex.vertices.size());
  }
  out->mesh = &mesh;
  out->complex = &complex;
  out->points.clear();
  for (size_t i = 0; i < points.size(); ++i) {
    const Status st = geodesic::validate_point(mesh, points[i], diag);
    if (st != Status::kOk) {
      return diag.add_context("embedding: vertex '%s': ", complex.vertices[i].c_str());
    }
    out->points.push_back(geodesic::canonical_point(mesh, points[i]));
  }
  out->edges.assign(complex.edges.size(), EmbeddedEdge{});
  for (size_t e = 0; e < complex.edges.size(); ++e) {
    if (complex.edges[e].boundary) {
      SSM_TRY(embed_boundary_edge(*out, e, &out->edges[e], diag));
    } else {
      SSM_TRY(embed_geodesic_edge(*out, e, plain_pieces(*out, paths), &out->edges[e], diag));
    }
  }
  return Status::kOk;
}

namespace {

template <typename Piece>
Status update_edges_with(EmbeddedComplex& embedded, uint32_t vertex, Piece&& piece,
                         Diagnostics& diag) {
  const correspond::CellComplex& complex = *embedded.complex;
  embedded.points[vertex] = geodesic::canonical_point(*embedded.mesh, embedded.points[vertex]);
  for (size_t e = 0; e < complex.edges.size(); ++e) {
    const correspond::ComplexEdge& edge = complex.edges[e];
    bool uses = edge.a == vertex || edge.b == vertex;
    for (uint32_t v : edge.via) uses = uses || v == vertex;
    if (!uses) continue;
    if (edge.boundary) {
      // A vertex sliding along the boundary (its new point a boundary mesh vertex).
      SSM_TRY(embed_boundary_edge(embedded, e, &embedded.edges[e], diag));
      continue;
    }
    SSM_TRY(embed_geodesic_edge(embedded, e, piece, &embedded.edges[e], diag));
  }
  return Status::kOk;
}

}  // namespace

Status update_vertex_edges(EmbeddedComplex& embedded, uint32_t vertex,
                           geodesic::ShortestPath& paths, Diagnostics& diag) {
  return update_edges_with(embedded, vertex, plain_pieces(embedded, paths), diag);
}

Status update_vertex_edges(EmbeddedComplex& embedded, uint32_t vertex, GeodesicTrees& trees,
                           Diagnostics& diag) {
  const EmbeddedComplex& emb = embedded;
  auto piece = [&](uint32_t from, uint32_t to, SurfaceCurve* curve, Diagnostics& d) {
    if (from == vertex && to != vertex) {
      return trees.run(emb.points[from], emb.points[to], true, curve, d);
    }
    if (to == vertex && from != vertex) {
      return trees.run(emb.points[to], emb.points[from], false, curve, d);
    }
    return trees.plain().run(emb.points[from], emb.points[to], curve, nullptr, d);
  };
  return update_edges_with(embedded, vertex, piece, diag);
}

Status GeodesicTrees::create(const GeodesicMesh& mesh, size_t slots, Diagnostics& diag) {
  if (slots == 0) return diag.fail(Status::kInvalidArgument, "geodesic trees: no slots");
  mesh_ = &mesh;
  slots_.clear();
  slots_.resize(slots);
  last_use_.assign(slots, 0);
  plain_ = std::make_unique<geodesic::ShortestPath>();
  SSM_TRY(plain_->create(mesh, diag));
  clock_ = 0;
  roots_set_ = queries_ = 0;
  return Status::kOk;
}

Status GeodesicTrees::run(const SurfacePoint& moving, const SurfacePoint& root,
                          bool moving_is_source, SurfaceCurve* curve, Diagnostics& diag) {
  if (mesh_ == nullptr) return diag.fail(Status::kInvalidArgument, "geodesic trees: not created");
  size_t slot = slots_.size();
  for (size_t i = 0; i < slots_.size(); ++i) {
    if (slots_[i] && slots_[i]->rooted_at(root)) slot = i;
  }
  if (slot == slots_.size()) {
    slot = 0;
    for (size_t i = 1; i < slots_.size(); ++i) {
      if (last_use_[i] < last_use_[slot]) slot = i;
    }
    if (!slots_[slot]) {
      slots_[slot] = std::make_unique<geodesic::ShortestPath>();
      SSM_TRY(slots_[slot]->create(*mesh_, diag));
    }
    SSM_TRY(slots_[slot]->set_root(root, diag));
    ++roots_set_;
  }
  last_use_[slot] = ++clock_;
  ++queries_;
  return slots_[slot]->run_from_root(moving, moving_is_source, curve, nullptr, diag);
}

BoundarySlide boundary_slide_range(const EmbeddedComplex& embedded, uint32_t vertex) {
  BoundarySlide out;
  const GeodesicMesh& mesh = *embedded.mesh;
  const SurfacePoint p = geodesic::canonical_point(mesh, embedded.points[vertex]);
  if (p.kind != PointKind::kVertex) return out;
  const uint32_t start = boundary_halfedge_from(mesh, p.index);
  if (start == kNone) return out;
  // The whole loop from the vertex on, in the boundary's direction.
  std::vector<uint32_t> loop{p.index};
  uint32_t h = start;
  for (size_t guard = 0; guard <= mesh.halfedge_count() && h != kNone; ++guard) {
    const uint32_t v = mesh.target(h);
    if (v == p.index) break;
    loop.push_back(v);
    h = next_boundary_halfedge(mesh, h);
  }
  std::vector<uint8_t> taken(loop.size(), 0);
  bool other = false;
  for (size_t c = 0; c < embedded.points.size(); ++c) {
    if (c == vertex) continue;
    const SurfacePoint q = geodesic::canonical_point(mesh, embedded.points[c]);
    for (size_t i = 1; i < loop.size(); ++i) {
      if (q.kind == PointKind::kVertex && q.index == loop[i]) {
        taken[i] = 1;
        other = true;
      }
    }
  }
  if (!other) {
    out.vertices.push_back(p.index);
    return out;
  }
  size_t last_free = 1;  // forward: up to the first taken vertex
  while (last_free < loop.size() && !taken[last_free]) ++last_free;
  size_t first_free = loop.size();  // backward: down to the last taken vertex
  while (first_free > last_free && !taken[first_free - 1]) --first_free;
  for (size_t i = first_free; i < loop.size(); ++i) out.vertices.push_back(loop[i]);
  out.at = out.vertices.size();
  for (size_t i = 0; i < last_free; ++i) out.vertices.push_back(loop[i]);
  return out;
}

size_t max_pieces_at_a_vertex(const correspond::CellComplex& complex) {
  std::vector<size_t> count(complex.vertices.size(), 0);
  for (const correspond::ComplexEdge& edge : complex.edges) {
    if (edge.boundary) continue;
    uint32_t previous = edge.a;
    auto stop = [&](uint32_t v) {
      ++count[previous];
      ++count[v];
      previous = v;
    };
    for (uint32_t v : edge.via) stop(v);
    stop(edge.b);
  }
  size_t most = 0;
  for (size_t c : count) most = std::max(most, c);
  return most;
}

double total_length(const EmbeddedComplex& embedded) {
  double sum = 0.0;
  for (const EmbeddedEdge& e : embedded.edges) sum += e.length;
  return sum;
}

}  // namespace ssm::match
