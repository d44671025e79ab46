#include "match/multilevel.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <string>
#include <utility>

#include <Eigen/Core>

#include "core/result.h"
#include "match/stretching.h"

namespace ssm::match {

using correspond::CellComplex;
using correspond::ComplexCell;
using correspond::ComplexEdge;
using geodesic::GeodesicMesh;
using geodesic::kNone;
using geodesic::SurfaceCurve;
using geodesic::SurfacePoint;

namespace {

double segment_length(const GeodesicMesh& mesh, const SurfaceCurve& c, size_t i) {
  const uint32_t f = c.segment_faces[i];
  Eigen::Vector2d corner[3];
  mesh.layout_face(f, corner);
  double a[3], b[3];
  if (!geodesic::barycentric_in_face(mesh, c.points[i], f, a) ||
      !geodesic::barycentric_in_face(mesh, c.points[i + 1], f, b)) {
    return 0.0;
  }
  Eigen::Vector2d d = Eigen::Vector2d::Zero();
  for (int k = 0; k < 3; ++k) d += (b[k] - a[k]) * corner[k];
  return d.norm();
}

// The pieces of a curve between consecutive stops.
SurfaceCurve sub_curve(const SurfaceCurve& c, uint32_t from, uint32_t to) {
  SurfaceCurve out;
  out.points.assign(c.points.begin() + from, c.points.begin() + to + 1);
  out.segment_faces.assign(c.segment_faces.begin() + from, c.segment_faces.begin() + to);
  return out;
}

// The complex with every edge split at its via points, and the curves of both sides per piece.
struct FlatComplex {
  CellComplex k;  // vertices as the coarse complex; no via points
  std::vector<SurfaceCurve> curves[2];
  std::vector<std::vector<int32_t>> cells;  // per coarse cell: signed flat edge ids
};

Status flatten(const EmbeddedComplex* sides[2], FlatComplex* out, Diagnostics& diag) {
  const CellComplex& k = *sides[0]->complex;
  out->k.vertices = k.vertices;
  std::vector<std::vector<int32_t>> pieces(k.edges.size());
  for (size_t e = 0; e < k.edges.size(); ++e) {
    const ComplexEdge& ce = k.edges[e];
    std::vector<uint32_t> stop_vertex;
    stop_vertex.push_back(ce.a);
    stop_vertex.insert(stop_vertex.end(), ce.via.begin(), ce.via.end());
    stop_vertex.push_back(ce.b);
    for (int s = 0; s < 2; ++s) {
      if (sides[s]->edges[e].stops.size() != stop_vertex.size()) {
        char label[32];
        return diag.fail(Status::kInternal, "refine: edge '%s' has %zu stops for %zu vertices",
                         edge_label(k, e, label), sides[s]->edges[e].stops.size(),
                         stop_vertex.size());
      }
    }
    for (size_t j = 0; j + 1 < stop_vertex.size(); ++j) {
      ComplexEdge piece;
      piece.a = stop_vertex[j];
      piece.b = stop_vertex[j + 1];
      piece.boundary = ce.boundary;
      char label[32];
      piece.name = edge_label(k, e, label);
      if (stop_vertex.size() > 2) piece.name += "." + std::to_string(j);
      out->k.edges.push_back(piece);
      for (int s = 0; s < 2; ++s) {
        const EmbeddedEdge& emb = sides[s]->edges[e];
        out->curves[s].push_back(sub_curve(emb.curve, emb.stops[j], emb.stops[j + 1]));
      }
      pieces[e].push_back(static_cast<int32_t>(out->k.edges.size()));
    }
  }
  for (const ComplexCell& cell : k.cells) {
    std::vector<int32_t> ids;
    for (int32_t id : cell.edges) {
      const auto& p = pieces[static_cast<size_t>(std::abs(id) - 1)];
      if (id > 0) {
        ids.insert(ids.end(), p.begin(), p.end());
      } else {
        for (auto it = p.rbegin(); it != p.rend(); ++it) ids.push_back(-*it);
      }
    }
    out->cells.push_back(std::move(ids));
  }
  return Status::kOk;
}

// The centre of the mesh face of cell c farthest (in face steps) from the cell's boundary.
Status cell_centre(const EmbeddedComplex& emb, const CellAreas& areas, size_t c, SurfacePoint* out,
                   Diagnostics& diag) {
  const GeodesicMesh& mesh = *emb.mesh;
  const int32_t cell = static_cast<int32_t>(c);
  std::vector<int32_t> dist(mesh.face_count(), -1);
  std::deque<uint32_t> queue;
  for (uint32_t f = 0; f < mesh.face_count(); ++f) {
    if (areas.face_cell[f] != cell) continue;
    bool rim = false;
    for (uint32_t k = 0; k < 3 && !rim; ++k) {
      const uint32_t tw = mesh.twin(3 * f + k);
      rim = tw == kNone || areas.face_cell[GeodesicMesh::face_of(tw)] != cell;
    }
    if (rim) {
      dist[f] = 0;
      queue.push_back(f);
    }
  }
  if (queue.empty()) {
    return diag.fail(Status::kInvalidArgument,
                     "refine: cell '%s' contains no whole mesh face (the mesh is too coarse for "
                     "a vertex inside it)",
                     emb.complex->cells[c].name.c_str());
  }
  uint32_t best = queue.front();
  while (!queue.empty()) {
    const uint32_t f = queue.front();
    queue.pop_front();
    if (dist[f] > dist[best] || (dist[f] == dist[best] && f < best)) best = f;
    for (uint32_t k = 0; k < 3; ++k) {
      const uint32_t tw = mesh.twin(3 * f + k);
      if (tw == kNone) continue;
      const uint32_t g = GeodesicMesh::face_of(tw);
      if (areas.face_cell[g] != cell || dist[g] >= 0) continue;
      dist[g] = dist[f] + 1;
      queue.push_back(g);
    }
  }
  *out = SurfacePoint::in_face(best, 1.0 / 3, 1.0 / 3, 1.0 / 3);
  return Status::kOk;
}

// The midpoint of a flat edge's curve: half its length; on a boundary edge the boundary vertex
// nearest to that.
Status edge_midpoint(const GeodesicMesh& mesh, const SurfaceCurve& c, bool boundary,
                     const char* name, SurfacePoint* out, Diagnostics& diag) {
  double total = 0.0;
  std::vector<double> at(c.points.size(), 0.0);
  for (size_t i = 0; i + 1 < c.points.size(); ++i) {
    total += segment_length(mesh, c, i);
    at[i + 1] = total;
  }
  if (!boundary) {
    *out = point_along(mesh, c, 0.5 * total);
    return Status::kOk;
  }
  size_t best = 0;
  for (size_t i = 1; i + 1 < c.points.size(); ++i) {
    if (best == 0 || std::abs(at[i] - 0.5 * total) < std::abs(at[best] - 0.5 * total)) best = i;
  }
  if (best == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "refine: boundary edge '%s' has no mesh vertex between its ends to put its "
                     "midpoint on (the boundary is too coarse for the next level)",
                     name);
  }
  *out = c.points[best];
  return Status::kOk;
}

}  // namespace

SurfacePoint point_along(const GeodesicMesh& mesh, const SurfaceCurve& curve, double s) {
  if (curve.points.size() < 2 || s <= 0.0) return curve.points.front();
  double along = 0.0;
  for (size_t i = 0; i + 1 < curve.points.size(); ++i) {
    const double len = segment_length(mesh, curve, i);
    if (along + len >= s && len > 0.0) {
      const double lambda = (s - along) / len;
      const uint32_t f = curve.segment_faces[i];
      double a[3], b[3];
      geodesic::barycentric_in_face(mesh, curve.points[i], f, a);
      geodesic::barycentric_in_face(mesh, curve.points[i + 1], f, b);
      double w[3];
      for (int k = 0; k < 3; ++k) w[k] = (1.0 - lambda) * a[k] + lambda * b[k];
      return geodesic::canonical_point(mesh, SurfacePoint::in_face(f, w[0], w[1], w[2]));
    }
    along += len;
  }
  return curve.points.back();
}

Status refine_complex(const EmbeddedComplex& m, const CellAreas& m_areas,
                      const EmbeddedComplex& m_tilde, const CellAreas& m_tilde_areas,
                      RefinedComplex* out, Diagnostics& diag) {
  if (m.complex == nullptr || m_tilde.complex == nullptr || m.mesh == nullptr ||
      m_tilde.mesh == nullptr || m.edges.size() != m_tilde.edges.size() ||
      m.complex->edges.size() != m.edges.size() ||
      m.complex->cells.size() != m_tilde.complex->cells.size() ||
      m_areas.face_cell.size() != m.mesh->face_count() ||
      m_tilde_areas.face_cell.size() != m_tilde.mesh->face_count()) {
    return diag.fail(Status::kInvalidArgument,
                     "refine: the two sides do not embed the same complex (or have no areas)");
  }
  const EmbeddedComplex* sides[2] = {&m, &m_tilde};
  const CellAreas* areas[2] = {&m_areas, &m_tilde_areas};
  FlatComplex flat;
  SSM_TRY(flatten(sides, &flat, diag));
  const CellComplex& coarse = *m.complex;
  *out = RefinedComplex{};
  CellComplex& k = out->complex;
  k.vertices = flat.k.vertices;
  for (int s = 0; s < 2; ++s) out->points[s] = sides[s]->points;
  out->coarse_vertex.resize(k.vertices.size());
  for (uint32_t v = 0; v < k.vertices.size(); ++v) out->coarse_vertex[v] = v;
  auto corners_of = [&](const std::vector<int32_t>& ids) {
    std::vector<uint32_t> c;
    for (int32_t id : ids) c.push_back(correspond::signed_edge_start(flat.k, id));
    return c;
  };
  auto add_vertex = [&](std::string name, const SurfacePoint& p0, const SurfacePoint& p1) {
    k.vertices.push_back(std::move(name));
    out->points[0].push_back(p0);
    out->points[1].push_back(p1);
    out->coarse_vertex.push_back(kNone);
    return static_cast<uint32_t>(k.vertices.size() - 1);
  };
  auto add_edge = [&](uint32_t a, uint32_t b, bool boundary, std::string name) {
    ComplexEdge e;
    e.a = a;
    e.b = b;
    e.boundary = boundary;
    e.name = std::move(name);
    k.edges.push_back(std::move(e));
    return static_cast<int32_t>(k.edges.size());
  };
  bool fan = false;
  for (const auto& ids : flat.cells) fan = fan || ids.size() != 3;
  out->fanned = fan;
  if (fan) {
    k.edges = flat.k.edges;
    for (size_t c = 0; c < flat.cells.size(); ++c) {
      const std::vector<int32_t>& ids = flat.cells[c];
      const std::string& name = coarse.cells[c].name;
      if (ids.size() == 3) {
        k.cells.push_back({name, ids});
        continue;
      }
      std::vector<uint32_t> corner = corners_of(ids);
      std::vector<uint32_t> sorted = corner;
      std::sort(sorted.begin(), sorted.end());
      if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
        return diag.fail(Status::kInvalidArgument,
                         "refine: cell '%s' passes one vertex twice: no centre can be joined "
                         "to its corners",
                         name.c_str());
      }
      SurfacePoint centre[2];
      for (int s = 0; s < 2; ++s) SSM_TRY(cell_centre(*sides[s], *areas[s], c, &centre[s], diag));
      const uint32_t z = add_vertex("centre(" + name + ")", centre[0], centre[1]);
      std::vector<int32_t> spoke;
      for (size_t j = 0; j < corner.size(); ++j) {
        spoke.push_back(add_edge(z, corner[j], false, name + ":" + k.vertices[corner[j]]));
      }
      for (size_t j = 0; j < corner.size(); ++j) {
        const size_t next = (j + 1) % corner.size();
        k.cells.push_back({name + "." + std::to_string(j), {ids[j], -spoke[next], spoke[j]}});
      }
    }
    return validate_complex(k, diag);
  }
  // 1:4 refinement: halves of every flat edge, three inner edges per cell.
  const size_t ne = flat.k.edges.size();
  std::vector<uint32_t> mid(ne);
  std::vector<int32_t> half0(ne), half1(ne);
  for (size_t e = 0; e < ne; ++e) {
    const ComplexEdge& fe = flat.k.edges[e];
    SurfacePoint p[2];
    for (int s = 0; s < 2; ++s) {
      SSM_TRY(edge_midpoint(*sides[s]->mesh, flat.curves[s][e], fe.boundary, fe.name.c_str(), &p[s],
                            diag));
    }
    mid[e] = add_vertex("mid(" + fe.name + ")", p[0], p[1]);
    half0[e] = add_edge(fe.a, mid[e], fe.boundary, fe.name + ".0");
    half1[e] = add_edge(mid[e], fe.b, fe.boundary, fe.name + ".1");
  }
  auto first = [&](int32_t s) {
    const size_t e = static_cast<size_t>(std::abs(s) - 1);
    return s > 0 ? half0[e] : -half1[e];
  };
  auto second = [&](int32_t s) {
    const size_t e = static_cast<size_t>(std::abs(s) - 1);
    return s > 0 ? half1[e] : -half0[e];
  };
  auto mid_of = [&](int32_t s) { return mid[static_cast<size_t>(std::abs(s) - 1)]; };
  for (size_t c = 0; c < flat.cells.size(); ++c) {
    const std::vector<int32_t>& s = flat.cells[c];
    const std::string& name = coarse.cells[c].name;
    const int32_t i1 = add_edge(mid_of(s[0]), mid_of(s[1]), false, name + ":inner.0");
    const int32_t i2 = add_edge(mid_of(s[1]), mid_of(s[2]), false, name + ":inner.1");
    const int32_t i3 = add_edge(mid_of(s[2]), mid_of(s[0]), false, name + ":inner.2");
    k.cells.push_back({name + ".0", {first(s[0]), -i3, second(s[2])}});
    k.cells.push_back({name + ".1", {first(s[1]), -i1, second(s[0])}});
    k.cells.push_back({name + ".2", {first(s[2]), -i2, second(s[1])}});
    k.cells.push_back({name + ".3", {i1, i2, i3}});
  }
  return validate_complex(k, diag);
}

Status minimise_multilevel(const CellComplex& k1, const std::vector<SurfacePoint> (&start)[2],
                           const std::vector<uint8_t> (&fixed)[2], const MultilevelOptions& options,
                           MultilevelResult* result, Diagnostics& diag) {
  for (int s = 0; s < 2; ++s) {
    if (result->sides[s].mesh == nullptr || result->sides[s].paths == nullptr) {
      return diag.fail(Status::kInvalidArgument, "multi-level: side %d has no mesh or paths", s);
    }
  }
  if (options.levels < 1) {
    return diag.fail(Status::kInvalidArgument, "multi-level: %d levels (at least 1)",
                     options.levels);
  }
  result->complexes.clear();
  result->levels.clear();
  result->complexes.push_back(std::make_unique<CellComplex>(k1));
  std::vector<SurfacePoint> points[2] = {start[0], start[1]};
  std::vector<uint8_t> flags[2] = {fixed[0], fixed[1]};
  for (int level = 1; level <= options.levels; ++level) {
    const auto level_start = std::chrono::steady_clock::now();
    const CellComplex& k = *result->complexes.back();
    MatchSurface surface[2];
    for (int s = 0; s < 2; ++s) {
      MultilevelSide& side = result->sides[s];
      SSM_TRY(embed_complex(*side.mesh, k, points[s], *side.paths, &side.embedded, diag));
      SSM_TRY(compute_cell_areas(side.embedded, &side.areas, diag));
      if (options.fixed_side == s) flags[s].assign(k.vertices.size(), 1);
      if (flags[s].empty()) flags[s].assign(k.vertices.size(), 0);
      side.fixed = flags[s];
      surface[s].embedded = &side.embedded;
      surface[s].areas = &side.areas;
      surface[s].paths = side.paths;
      surface[s].fixed = side.fixed;
      surface[s].kappa = side.kappa;
    }
    LevelReport report;
    report.vertices = k.vertices.size();
    report.edges = k.edges.size();
    report.cells = k.cells.size();
    StretchingValue value;
    SSM_TRY(stretching_functional({surface[0].embedded, surface[0].areas},
                                  {surface[1].embedded, surface[1].areas}, options.minimise.weights,
                                  &value, diag));
    report.prolonged = value.value;
    SSM_TRY(minimise_stretching(surface[0], surface[1], options.minimise, &report.minimise, diag));
    report.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - level_start).count();
    result->levels.push_back(report);
    if (options.progress != nullptr) {
      std::fprintf(options.progress,
                   "match: level %d: %zu vertices, %zu cells: F_h %.6g after prolongation, "
                   "%.6g after %d sweeps%s\n",
                   level, report.vertices, report.cells, report.prolonged, report.minimise.final,
                   report.minimise.sweeps, report.minimise.converged ? "" : " (not converged)");
      std::fflush(options.progress);
    }
    if (options.after_level) SSM_TRY(options.after_level(level, k, result->sides, diag));
    if (level == options.levels) break;
    RefinedComplex refined;
    SSM_TRY(refine_complex(result->sides[0].embedded, result->sides[0].areas,
                           result->sides[1].embedded, result->sides[1].areas, &refined, diag));
    for (int s = 0; s < 2; ++s) {
      std::vector<uint8_t> next(refined.complex.vertices.size(), 0);
      for (size_t v = 0; v < next.size(); ++v) {
        const uint32_t cv = refined.coarse_vertex[v];
        if (cv != kNone) next[v] = flags[s][cv];
      }
      flags[s] = std::move(next);
      points[s] = std::move(refined.points[s]);
    }
    result->complexes.push_back(std::make_unique<CellComplex>(std::move(refined.complex)));
  }
  return Status::kOk;
}

}  // namespace ssm::match
