#include "match/stretching.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <map>
#include <vector>

#include <Eigen/Geometry>

#include "core/result.h"
#include "geodesic/area_gradient.h"
#include "geodesic/gauss_curvature.h"

namespace ssm::match {

using geodesic::GeodesicMesh;
using geodesic::kNone;
using geodesic::PointKind;
using geodesic::SurfaceCurve;
using geodesic::SurfacePoint;

double stretching_density(double x, double y) {
  const double a = 1.0 - x / y, b = 1.0 - y / x;
  return a * a + b * b;
}

double stretching_density_dx(double x, double y) {
  return -2.0 * (1.0 - x / y) / y + 2.0 * (1.0 - y / x) * y / (x * x);
}

namespace {

Status check_sides(const MatchSide& m, const MatchSide& mt, Diagnostics& diag) {
  const MatchSide* sides[2] = {&m, &mt};
  for (const MatchSide* s : sides) {
    if (s->embedded == nullptr || s->areas == nullptr || s->embedded->complex == nullptr) {
      return diag.fail(Status::kInvalidArgument, "stretching: a side has no embedding or areas");
    }
  }
  if (m.embedded->edges.size() != mt.embedded->edges.size() ||
      m.areas->cell_area.size() != mt.areas->cell_area.size() ||
      m.embedded->complex->cells.size() != m.areas->cell_area.size()) {
    return diag.fail(Status::kInvalidArgument,
                     "stretching: the two sides embed different complexes (%zu / %zu edges, %zu "
                     "/ %zu cells)",
                     m.embedded->edges.size(), mt.embedded->edges.size(), m.areas->cell_area.size(),
                     mt.areas->cell_area.size());
  }
  const correspond::CellComplex& k = *m.embedded->complex;
  for (int side = 0; side < 2; ++side) {
    const MatchSide& s = *sides[side];
    for (size_t e = 0; e < s.embedded->edges.size(); ++e) {
      if (!(s.embedded->edges[e].length > 0.0)) {
        char label[32];
        return diag.fail(Status::kInvalidArgument,
                         "stretching: edge '%s' has length %g on surface %d (must be > 0)",
                         edge_label(k, e, label), s.embedded->edges[e].length, side + 1);
      }
    }
    for (size_t c = 0; c < s.areas->cell_area.size(); ++c) {
      if (!(s.areas->cell_area[c] > 0.0)) {
        return diag.fail(Status::kInvalidArgument,
                         "stretching: cell '%s' has area %g on surface %d (must be > 0)",
                         k.cells[c].name.c_str(), s.areas->cell_area[c], side + 1);
      }
    }
  }
  return Status::kOk;
}

double total_area(const CellAreas& a) {
  double sum = 0.0;
  for (double x : a.cell_area) sum += x;
  return sum;
}

Eigen::Vector3d face_normal(const GeodesicMesh& mesh, uint32_t f) {
  const Eigen::Vector3d p0 = mesh.position(mesh.corner_vertex(f, 0));
  const Eigen::Vector3d p1 = mesh.position(mesh.corner_vertex(f, 1));
  const Eigen::Vector3d p2 = mesh.position(mesh.corner_vertex(f, 2));
  return (p1 - p0).cross(p2 - p0).normalized();
}

// Unit vector in face f's plane perpendicular to half-edge h's edge, pointing into f.
Eigen::Vector3d into_face(const GeodesicMesh& mesh, uint32_t h, uint32_t f) {
  const Eigen::Vector3d o = mesh.position(mesh.origin(h));
  const Eigen::Vector3d e = (mesh.position(mesh.target(h)) - o).normalized();
  uint32_t apex = kNone;
  for (int k = 0; k < 3; ++k) {
    const uint32_t v = mesh.corner_vertex(f, k);
    if (v != mesh.origin(h) && v != mesh.target(h)) apex = v;
  }
  const Eigen::Vector3d x = mesh.position(apex) - o;
  return (x - x.dot(e) * e).normalized();
}

// The unit tangent at the end of curve points [first, last] (last = p_j), pointing forward,
// in the plane of face `ref` (unfolded across the edge of an edge point when the last segment
// lies in the other face). `forward` false: the curve is walked from `last` down to `first`.
Eigen::Vector3d end_tangent(const GeodesicMesh& mesh, const SurfaceCurve& curve, size_t from,
                            size_t to, uint32_t ref, const SurfacePoint& pj) {
  const Eigen::Vector3d end = geodesic::point_position(mesh, curve.points[to]);
  const int step = to > from ? -1 : 1;
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  uint32_t face = kNone;
  for (size_t i = to; i != from;) {
    const size_t prev = static_cast<size_t>(static_cast<long>(i) + step);
    const Eigen::Vector3d q = geodesic::point_position(mesh, curve.points[prev]);
    face = curve.segment_faces[std::min(i, prev)];
    w = end - q;
    if (w.norm() > 1e-14 * (1.0 + end.norm())) break;
    i = prev;
  }
  w.normalize();
  if (face != ref && pj.kind == PointKind::kEdge) {
    const uint32_t h = pj.index;
    const Eigen::Vector3d o = mesh.position(mesh.origin(h));
    const Eigen::Vector3d e = (mesh.position(mesh.target(h)) - o).normalized();
    const Eigen::Vector3d m_other = into_face(mesh, h, face);
    const Eigen::Vector3d m_ref = into_face(mesh, h, ref);
    w = w.dot(e) * e - w.dot(m_other) * m_ref;
  }
  return w;
}

// Polar angles round an interior mesh vertex v (the cone of angle Theta = sum of its corner
// angles): the incident faces counter-clockwise, each with the angle its corner starts at (its
// side v -> next corner).
struct VertexCone {
  uint32_t vertex = kNone;
  std::vector<uint32_t> faces, halfedges;
  std::vector<double> start;
  double total = 0.0;
};

bool build_cone(const GeodesicMesh& mesh, uint32_t v, VertexCone* cone) {
  *cone = VertexCone{};
  cone->vertex = v;
  const auto faces = mesh.vertex_faces(v);
  if (faces.empty() || mesh.is_boundary_vertex(v)) return false;
  const uint32_t first = 3 * faces[0] + static_cast<uint32_t>(mesh.corner_of(faces[0], v));
  uint32_t h = first;
  for (size_t n = 0; n < faces.size(); ++n) {
    cone->faces.push_back(GeodesicMesh::face_of(h));
    cone->halfedges.push_back(h);
    cone->start.push_back(cone->total);
    cone->total += mesh.corner_angle(h);
    h = mesh.twin(GeodesicMesh::prev(h));
    if (h == kNone) return false;
    if (h == first) return n + 1 == faces.size();
  }
  return false;
}

// The orthonormal frame of face slot i's corner: e1 along its first side, e2 = n x e1.
void corner_frame(const GeodesicMesh& mesh, const VertexCone& cone, size_t i, Eigen::Vector3d* e1,
                  Eigen::Vector3d* e2) {
  const uint32_t h = cone.halfedges[i];
  const Eigen::Vector3d o = mesh.position(cone.vertex);
  *e1 = (mesh.position(mesh.target(h)) - o).normalized();
  const Eigen::Vector3d n = face_normal(mesh, cone.faces[i]);
  *e2 = n.cross(*e1);
}

size_t cone_slot(const VertexCone& cone, uint32_t face) {
  for (size_t i = 0; i < cone.faces.size(); ++i) {
    if (cone.faces[i] == face) return i;
  }
  return cone.faces.size();
}

// The direction u (in the plane of `face`, incident to the vertex) as a polar angle.
double polar_angle(const GeodesicMesh& mesh, const VertexCone& cone, uint32_t face,
                   const Eigen::Vector3d& u) {
  const size_t i = cone_slot(cone, face);
  Eigen::Vector3d e1, e2;
  corner_frame(mesh, cone, i, &e1, &e2);
  return cone.start[i] + std::atan2(u.dot(e2), u.dot(e1));
}

// The direction at polar angle phi as seen from slot i's corner: rotated from the reference
// angle `around` (relative to the corner's start) by phi - around wrapped into [-Theta/2,
// Theta/2] and clamped to [-pi, pi].
Eigen::Vector3d direction_in_corner(const GeodesicMesh& mesh, const VertexCone& cone, size_t i,
                                    double around, double phi) {
  const double half = around;
  double delta = std::remainder(phi - (cone.start[i] + half), cone.total);
  delta = std::clamp(delta, -std::numbers::pi, std::numbers::pi);
  Eigen::Vector3d e1, e2;
  corner_frame(mesh, cone, i, &e1, &e2);
  return std::cos(half + delta) * e1 + std::sin(half + delta) * e2;
}

// The face of the last non-degenerate segment of curve points [from, to] arriving at `to`.
uint32_t arrival_face(const SurfaceCurve& curve, size_t from, size_t to, const GeodesicMesh& mesh) {
  const Eigen::Vector3d end = geodesic::point_position(mesh, curve.points[to]);
  const int step = to > from ? -1 : 1;
  uint32_t face = kNone;
  for (size_t i = to; i != from;) {
    const size_t prev = static_cast<size_t>(static_cast<long>(i) + step);
    face = curve.segment_faces[std::min(i, prev)];
    const Eigen::Vector3d q = geodesic::point_position(mesh, curve.points[prev]);
    if ((end - q).norm() > 1e-14 * (1.0 + end.norm())) break;
    i = prev;
  }
  return face;
}

Status piece_sigma(const GeodesicMesh& mesh, const SurfaceCurve& curve, size_t a, size_t b,
                   const GradientOptions& options, double* sigma, Diagnostics& diag) {
  const size_t lo = std::min(a, b), hi = std::max(a, b);
  SurfaceCurve piece;
  for (size_t i = lo; i <= hi; ++i) piece.points.push_back(curve.points[i]);
  for (size_t i = lo; i < hi; ++i) piece.segment_faces.push_back(curve.segment_faces[i]);
  const double length = geodesic::curve_length(mesh, piece);
  if (options.sigma == AreaSigma::kFlat) {
    // The polyhedral swept area is the triangle from the last mesh vertex the geodesic bends at
    // (it stays there under a small move) to p_j, in the flat unfolded strip.
    SurfaceCurve tail;
    const size_t n = piece.points.size();
    auto is_vertex = [&](size_t i) {
      return geodesic::canonical_point(mesh, piece.points[i]).kind == PointKind::kVertex;
    };
    const size_t end = b > a ? n - 1 : 0;  // p_j
    size_t start = b > a ? 0 : n - 1;      // the fixed end, or the bend nearest p_j
    if (b > a) {
      for (size_t i = 1; i + 1 < n; ++i) {
        if (is_vertex(i)) start = i;
      }
    } else {
      for (size_t i = n - 2; i >= 1; --i) {
        if (is_vertex(i)) start = i;
      }
    }
    const size_t lo2 = std::min(start, end), hi2 = std::max(start, end);
    for (size_t i = lo2; i <= hi2; ++i) tail.points.push_back(piece.points[i]);
    for (size_t i = lo2; i < hi2; ++i) tail.segment_faces.push_back(piece.segment_faces[i]);
    *sigma = 0.5 * geodesic::curve_length(mesh, tail);
    return Status::kOk;
  }
  if (options.kappa.size() != mesh.vertex_count() || options.kappa_samples < 3) {
    return diag.fail(Status::kInvalidArgument,
                     "stretching gradient: the Jacobi sigma needs one curvature per mesh vertex "
                     "(%zu given, %zu vertices) and >= 3 samples",
                     options.kappa.size(), mesh.vertex_count());
  }
  std::vector<double> kappa(options.kappa_samples);
  std::vector<double> scratch(geodesic::area_gradient_scratch_size(options.kappa_samples));
  SSM_TRY(geodesic::sample_along_curve(mesh, piece, options.kappa, kappa, diag));
  return geodesic::area_gradient_magnitude(kappa, length, scratch, sigma, diag);
}

}  // namespace

Status stretching_functional(const MatchSide& m, const MatchSide& mt,
                             const StretchingWeights& weights, StretchingValue* out,
                             Diagnostics& diag) {
  SSM_TRY(check_sides(m, mt, diag));
  *out = StretchingValue{};
  out->total_length[0] = total_length(*m.embedded);
  out->total_length[1] = total_length(*mt.embedded);
  out->total_area[0] = total_area(*m.areas);
  out->total_area[1] = total_area(*mt.areas);
  for (size_t e = 0; e < m.embedded->edges.size(); ++e) {
    out->length_term += stretching_density(m.embedded->edges[e].length / out->total_length[0],
                                           mt.embedded->edges[e].length / out->total_length[1]);
  }
  for (size_t c = 0; c < m.areas->cell_area.size(); ++c) {
    out->area_term += stretching_density(m.areas->cell_area[c] / out->total_area[0],
                                         mt.areas->cell_area[c] / out->total_area[1]);
  }
  out->value = weights.lambda_length * out->length_term + weights.lambda_area * out->area_term;
  return Status::kOk;
}

namespace {

// sum_e edge_coefficient[e] grad L_e + sum_(signed edge s) area_coefficient(s) grad A_(cell left
// of s), both at complex vertex `vertex`.
Status gradient_parts(const EmbeddedComplex& emb, uint32_t vertex,
                      std::span<const double> edge_coefficient,
                      const std::map<int32_t, double>& area_coefficient,
                      const GradientOptions& options, VertexGradient* out, Diagnostics& diag) {
  const correspond::CellComplex& k = *emb.complex;
  const GeodesicMesh& mesh = *emb.mesh;
  if (vertex >= emb.points.size()) {
    return diag.fail(Status::kInvalidArgument, "stretching gradient: vertex %u out of range (%zu)",
                     vertex, emb.points.size());
  }
  const SurfacePoint pj = geodesic::canonical_point(mesh, emb.points[vertex]);
  VertexCone cone;
  size_t slot = 0;
  uint32_t ref = kNone;
  double around = 0.0;  // the reference direction's angle in the corner
  if (pj.kind == PointKind::kVertex) {
    if (!build_cone(mesh, pj.index, &cone)) {
      return diag.fail(Status::kUnsupported,
                       "stretching gradient: vertex '%s' sits on mesh vertex %u, which is on the "
                       "mesh boundary or not manifold (no closed cone of directions)",
                       k.vertices[vertex].c_str(), pj.index);
    }
    slot = cone_slot(cone, options.vertex_face);
    if (slot == cone.faces.size()) {
      return diag.fail(Status::kInvalidArgument,
                       "stretching gradient: face %u is not incident to mesh vertex %u (vertex "
                       "'%s')",
                       options.vertex_face, pj.index, k.vertices[vertex].c_str());
    }
    ref = cone.faces[slot];
    around = 0.5 * mesh.corner_angle(cone.halfedges[slot]);
    if (options.vertex_direction.squaredNorm() > 0.0) {
      around = polar_angle(mesh, cone, ref, options.vertex_direction) - cone.start[slot];
    }
  } else {
    ref = pj.kind == PointKind::kFace ? pj.index : GeodesicMesh::face_of(pj.index);
  }
  const Eigen::Vector3d normal = face_normal(mesh, ref);
  auto coefficient = [&](int32_t id) {
    auto it = area_coefficient.find(id);
    return it == area_coefficient.end() ? 0.0 : it->second;
  };
  *out = VertexGradient{};
  out->face = ref;
  for (size_t e = 0; e < emb.edges.size(); ++e) {
    const correspond::ComplexEdge& ce = k.edges[e];
    std::vector<uint32_t> stop_vertex;
    stop_vertex.push_back(ce.a);
    stop_vertex.insert(stop_vertex.end(), ce.via.begin(), ce.via.end());
    stop_vertex.push_back(ce.b);
    const EmbeddedEdge& edge = emb.edges[e];
    for (size_t si = 0; si < stop_vertex.size(); ++si) {
      if (stop_vertex[si] != vertex) continue;
      if (ce.boundary) {
        char label[32];
        return diag.fail(Status::kUnsupported,
                         "stretching gradient: vertex '%s' is on boundary edge '%s' (it slides "
                         "along the boundary, not supported yet)",
                         k.vertices[vertex].c_str(), edge_label(k, e, label));
      }
      const int32_t id = static_cast<int32_t>(e) + 1;
      const double left = coefficient(id), right = coefficient(-id);
      // The piece arriving at p_j (walked forward) and the one leaving it (walked backward).
      for (int dir = 0; dir < 2; ++dir) {
        if (dir == 0 && si == 0) continue;
        if (dir == 1 && si + 1 == stop_vertex.size()) continue;
        const size_t here = edge.stops[si];
        const size_t there = dir == 0 ? edge.stops[si - 1] : edge.stops[si + 1];
        Eigen::Vector3d w = end_tangent(mesh, edge.curve, there, here, ref, pj);
        if (pj.kind == PointKind::kVertex) {
          // w lies in the plane of the segment's face at the apex: carry its reverse (the
          // direction the geodesic leaves in) round the cone into the reference corner.
          const uint32_t seg_face = arrival_face(edge.curve, there, here, mesh);
          if (cone_slot(cone, seg_face) == cone.faces.size()) {
            return diag.fail(Status::kInternal,
                             "stretching gradient: a geodesic leaves mesh vertex %u through "
                             "face %u, not incident to it",
                             pj.index, seg_face);
          }
          const double phi = polar_angle(mesh, cone, seg_face, -w);
          w = -direction_in_corner(mesh, cone, slot, around, phi);
        }
        out->length_part += edge_coefficient[e] * w;
        if (left == 0.0 && right == 0.0) continue;
        double sigma = 0.0;
        SSM_TRY(piece_sigma(mesh, edge.curve, there, here, options, &sigma, diag));
        const Eigen::Vector3d w_cw = w.cross(normal);  // w rotated 90 degrees clockwise
        // Walking towards p_j forward, the edge's left cell is on the left; backward, on the
        // right. Moving p_j to the left of the walk shrinks the cell on that side.
        const double on_left = dir == 0 ? left : right, on_right = dir == 0 ? right : left;
        out->area_part += sigma * (on_left - on_right) * w_cw;
      }
    }
  }
  out->gradient = out->length_part + out->area_part;
  return Status::kOk;
}

}  // namespace

Status interior_gauss_curvature(const GeodesicMesh& mesh, std::vector<double>* kappa,
                                Diagnostics& diag) {
  kappa->assign(mesh.vertex_count(), 0.0);
  SSM_TRY(geodesic::angle_defects(mesh, *kappa, diag));
  const std::vector<double> mass = geodesic::lumped_mass(mesh);
  for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
    const bool interior = mesh.vertex_halfedge(v) != kNone && !mesh.is_boundary_vertex(v);
    (*kappa)[v] = interior && mass[v] > 0.0 ? (*kappa)[v] / mass[v] : 0.0;
  }
  return Status::kOk;
}

Status length_gradient(const EmbeddedComplex& embedded, uint32_t vertex, uint32_t edge,
                       VertexGradient* out, Diagnostics& diag) {
  if (embedded.complex == nullptr || edge >= embedded.edges.size()) {
    return diag.fail(Status::kInvalidArgument, "length gradient: edge %u out of range", edge);
  }
  std::vector<double> coefficient(embedded.edges.size(), 0.0);
  coefficient[edge] = 1.0;
  return gradient_parts(embedded, vertex, coefficient, {}, GradientOptions{}, out, diag);
}

Status area_gradient(const EmbeddedComplex& embedded, uint32_t vertex, uint32_t cell,
                     const GradientOptions& options, VertexGradient* out, Diagnostics& diag) {
  if (embedded.complex == nullptr || cell >= embedded.complex->cells.size()) {
    return diag.fail(Status::kInvalidArgument, "area gradient: cell %u out of range", cell);
  }
  std::vector<double> none(embedded.edges.size(), 0.0);
  std::map<int32_t, double> coefficient;
  for (int32_t id : embedded.complex->cells[cell].edges) coefficient[id] = 1.0;
  return gradient_parts(embedded, vertex, none, coefficient, options, out, diag);
}

Status vertex_gradient(const MatchSide& self, const MatchSide& other, uint32_t vertex,
                       const StretchingWeights& weights, const GradientOptions& options,
                       VertexGradient* out, Diagnostics& diag) {
  SSM_TRY(check_sides(self, other, diag));
  const EmbeddedComplex& emb = *self.embedded;
  const correspond::CellComplex& k = *emb.complex;
  const double L = total_length(emb), Lt = total_length(*other.embedded);
  const double A = total_area(*self.areas), At = total_area(*other.areas);
  // Length: c_e = lambda_L / L (k_x(x_e, y_e) - sum_f k_x(x_f, y_f) x_f), since L moves too.
  double s = 0.0;
  std::vector<double> kx(emb.edges.size()), c_len(emb.edges.size());
  for (size_t e = 0; e < emb.edges.size(); ++e) {
    const double x = emb.edges[e].length / L, y = other.embedded->edges[e].length / Lt;
    kx[e] = stretching_density_dx(x, y);
    s += kx[e] * x;
  }
  for (size_t e = 0; e < emb.edges.size(); ++e) c_len[e] = weights.lambda_length / L * (kx[e] - s);
  // Area: d_c = lambda_A k_x(a_c, b_c) / A on every signed edge of cell c (A is constant).
  std::map<int32_t, double> c_area;
  for (size_t c = 0; c < k.cells.size(); ++c) {
    const double d =
        weights.lambda_area *
        stretching_density_dx(self.areas->cell_area[c] / A, other.areas->cell_area[c] / At) / A;
    for (int32_t id : k.cells[c].edges) c_area[id] += d;
  }
  if (vertex >= emb.points.size()) {
    return diag.fail(Status::kInvalidArgument, "stretching gradient: vertex %u out of range (%zu)",
                     vertex, emb.points.size());
  }
  const GeodesicMesh& mesh = *emb.mesh;
  const SurfacePoint pj = geodesic::canonical_point(mesh, emb.points[vertex]);
  if (pj.kind != PointKind::kVertex) {
    SSM_TRY(gradient_parts(emb, vertex, c_len, c_area, options, out, diag));
    const double norm = out->gradient.norm();
    out->slope = -norm;
    if (norm > 0.0) out->descent = -out->gradient / norm;
    return Status::kOk;
  }
  if (options.vertex_face != kNone) {  // the linear form of one corner, round one direction
    SSM_TRY(gradient_parts(emb, vertex, c_len, c_area, options, out, diag));
    const double norm = out->gradient.norm();
    out->slope = -norm;
    if (norm > 0.0) out->descent = -out->gradient / norm;
    return Status::kOk;
  }
  // The steepest descent over all corners: in corner f the slope along unit u is g_f . u, least
  // at -g_f / |g_f| when that lies inside the corner, else at one of the corner's sides.
  bool found = false;
  VertexGradient best;
  for (uint32_t f : mesh.vertex_faces(pj.index)) {
    GradientOptions corner_options = options;
    corner_options.vertex_face = f;
    VertexGradient g;
    SSM_TRY(gradient_parts(emb, vertex, c_len, c_area, corner_options, &g, diag));
    const int c = mesh.corner_of(f, pj.index);
    const Eigen::Vector3d o = mesh.position(pj.index);
    const Eigen::Vector3d s1 = (mesh.position(mesh.corner_vertex(f, (c + 1) % 3)) - o).normalized();
    const Eigen::Vector3d s2 = (mesh.position(mesh.corner_vertex(f, (c + 2) % 3)) - o).normalized();
    const Eigen::Vector3d n = face_normal(mesh, f);
    Eigen::Vector3d candidates[4] = {s1, s2, (s1 + s2).normalized(), Eigen::Vector3d::Zero()};
    const double norm = g.gradient.norm();
    if (norm > 0.0) {
      const Eigen::Vector3d u = -g.gradient / norm;
      if (s1.cross(u).dot(n) >= 0.0 && u.cross(s2).dot(n) >= 0.0) candidates[3] = u;
    }
    for (const Eigen::Vector3d& u : candidates) {
      if (u.squaredNorm() == 0.0) continue;
      // The slope along u from the gradient taken round u itself (exact for u; the linear form
      // changes where u passes the opposite of a geodesic, Theta / 2 away from it).
      corner_options.vertex_direction = u;
      SSM_TRY(gradient_parts(emb, vertex, c_len, c_area, corner_options, &g, diag));
      const double slope = g.gradient.dot(u);
      if (!found || slope < best.slope) {
        found = true;
        best = g;
        best.descent = u;
        best.slope = slope;
      }
    }
  }
  if (!found) {
    return diag.fail(Status::kInvalidArgument, "stretching gradient: no corner at vertex '%s'",
                     k.vertices[vertex].c_str());
  }
  *out = best;
  return Status::kOk;
}

}  // namespace ssm::match
