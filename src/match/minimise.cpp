#include "match/minimise.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/result.h"
#include "geodesic/straightest.h"

namespace ssm::match {

using geodesic::GeodesicMesh;
using geodesic::PointKind;
using geodesic::SurfaceCurve;
using geodesic::SurfacePoint;

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

double value_of(const EmbeddedComplex& e, const CellAreas& a, const MatchSurface& other,
                const StretchingWeights& w) {
  StretchingValue v;
  Diagnostics d;
  if (stretching_functional({&e, &a}, {other.embedded, other.areas}, w, &v, d) != Status::kOk) {
    return kInfinity;
  }
  return v.value;
}

bool incident(const correspond::ComplexEdge& e, uint32_t v) {
  if (e.a == v || e.b == v) return true;
  for (uint32_t x : e.via) {
    if (x == v) return true;
  }
  return false;
}

// How vertex v of this side moves: not at all (fixed, at a mesh boundary vertex, on a boundary
// edge), on the surface, or along the boundary (slide: on exactly two boundary edges as an end,
// at a boundary mesh vertex, via point of no edge).
enum class Motion { kNone, kSurface, kBoundary };

Motion motion_of(const MatchSurface& s, uint32_t v, bool slide) {
  if (!s.fixed.empty() && s.fixed[v]) return Motion::kNone;
  const EmbeddedComplex& e = *s.embedded;
  const SurfacePoint p = geodesic::canonical_point(*e.mesh, e.points[v]);
  const bool at_boundary = p.kind == PointKind::kVertex && e.mesh->is_boundary_vertex(p.index);
  size_t boundary_ends = 0;
  bool on_boundary = false, via = false;
  for (const correspond::ComplexEdge& edge : e.complex->edges) {
    if (edge.boundary && incident(edge, v)) {
      on_boundary = true;
      if (edge.a == v || edge.b == v) ++boundary_ends;
    }
    for (uint32_t x : edge.via) via = via || x == v;
  }
  if (!at_boundary && !on_boundary) return Motion::kSurface;
  if (slide && at_boundary && boundary_ends == 2 && !via) return Motion::kBoundary;
  return Motion::kNone;
}

// Arc length along `walk` to the first crossing of an embedded curve not incident to v.
double first_touch(const EmbeddedComplex& emb, uint32_t v, const SurfaceCurve& walk) {
  const GeodesicMesh& mesh = *emb.mesh;
  double along = 0.0;
  for (size_t j = 0; j + 1 < walk.points.size(); ++j) {
    const uint32_t f = walk.segment_faces[j];
    Eigen::Vector2d corner[3];
    mesh.layout_face(f, corner);
    auto layout = [&](const SurfacePoint& p, Eigen::Vector2d* out) {
      double b[3];
      if (!geodesic::barycentric_in_face(mesh, p, f, b)) return false;
      *out = b[0] * corner[0] + b[1] * corner[1] + b[2] * corner[2];
      return true;
    };
    Eigen::Vector2d a, b;
    if (!layout(walk.points[j], &a) || !layout(walk.points[j + 1], &b)) continue;
    const double seg = (b - a).norm();
    double best = kInfinity;
    for (size_t e = 0; e < emb.edges.size(); ++e) {
      if (incident(emb.complex->edges[e], v)) continue;
      const SurfaceCurve& c = emb.edges[e].curve;
      for (size_t i = 0; i + 1 < c.points.size(); ++i) {
        Eigen::Vector2d p, q;
        if (!layout(c.points[i], &p) || !layout(c.points[i + 1], &q)) continue;
        const double den = cross2(b - a, q - p);
        if (den == 0.0) continue;
        const double s = cross2(p - a, q - p) / den, r = cross2(p - a, b - a) / den;
        if (s >= 0.0 && s <= 1.0 && r >= 0.0 && r <= 1.0) best = std::min(best, s);
      }
    }
    if (best < kInfinity) return along + best * seg;
    along += seg;
  }
  return kInfinity;
}

class VertexSmoother {
 public:
  VertexSmoother(MatchSurface& self, const MatchSurface& other, const MinimiseOptions& options)
      : self_(self), other_(other), options_(options) {}

  // Alg. 3.1 for vertex v; returns the number of accepted steps.
  Status run(uint32_t v, size_t* moves, Diagnostics& diag);
  // The line search of a boundary vertex along its boundary loop (MinimiseOptions::
  // slide_boundary).
  Status slide(uint32_t v, size_t* moves, Diagnostics& diag);

 private:
  // The gradient (at a mesh vertex: of the corner holding the steepest descent, `descent`).
  Status gradient(uint32_t v, Eigen::Vector3d* g, Eigen::Vector3d* normal, Eigen::Vector3d* descent,
                  Diagnostics& diag);
  // F_h with vertex v at exp_p(t u); the trial embedding is kept in trial_*.
  double trial(uint32_t v, const SurfacePoint& p, const Eigen::Vector3d& u, double t);
  // F_h with vertex v at q (trial_emb_ a copy of self's embedding but for v).
  double value_with(uint32_t v, const SurfacePoint& q);
  // Moves v to q for good (its curves and the cell areas).
  Status accept(uint32_t v, const SurfacePoint& q, Diagnostics& diag);

  Status update_edges(EmbeddedComplex& emb, uint32_t v, Diagnostics& diag) {
    return options_.incremental_geodesics ? update_vertex_edges(emb, v, *self_.trees, diag)
                                          : update_vertex_edges(emb, v, *self_.paths, diag);
  }

  MatchSurface& self_;
  const MatchSurface& other_;
  const MinimiseOptions& options_;
  EmbeddedComplex trial_emb_;
  CellAreas trial_areas_;
};

Status VertexSmoother::gradient(uint32_t v, Eigen::Vector3d* g, Eigen::Vector3d* normal,
                                Eigen::Vector3d* descent, Diagnostics& diag) {
  GradientOptions go;
  go.sigma = options_.sigma;
  go.kappa = self_.kappa;
  VertexGradient vg;
  SSM_TRY(vertex_gradient({self_.embedded, self_.areas}, {other_.embedded, other_.areas}, v,
                          options_.weights, go, &vg, diag));
  *g = vg.gradient;
  *descent = vg.slope < 0.0 ? Eigen::Vector3d(-vg.slope * vg.descent) : Eigen::Vector3d::Zero();
  const GeodesicMesh& mesh = *self_.embedded->mesh;
  const Eigen::Vector3d p0 = mesh.position(mesh.corner_vertex(vg.face, 0));
  *normal = (mesh.position(mesh.corner_vertex(vg.face, 1)) - p0)
                .cross(mesh.position(mesh.corner_vertex(vg.face, 2)) - p0)
                .normalized();
  return Status::kOk;
}

double VertexSmoother::trial(uint32_t v, const SurfacePoint& p, const Eigen::Vector3d& u,
                             double t) {
  Diagnostics d;
  geodesic::StraightestResult walk;
  if (geodesic::straightest_geodesic(*self_.embedded->mesh, p, u, t, Eigen::Vector3d::Zero(), &walk,
                                     nullptr, d) != Status::kOk) {
    return kInfinity;
  }
  return value_with(v, walk.end);
}

double VertexSmoother::value_with(uint32_t v, const SurfacePoint& q) {
  Diagnostics d;
  // trial_emb_ is self's embedding but for v's point and curves (copied in run()).
  trial_emb_.points[v] = q;
  if (update_edges(trial_emb_, v, d) != Status::kOk) return kInfinity;
  Status st;
  if (options_.incremental_areas) {
    st = update_cell_areas(trial_emb_, v, *self_.areas, &trial_areas_, d, /*cells_only=*/true);
  } else {
    st = compute_cell_areas(trial_emb_, &trial_areas_, d);
  }
  if (st != Status::kOk) return kInfinity;
  return value_of(trial_emb_, trial_areas_, other_, options_.weights);
}

Status VertexSmoother::run(uint32_t v, size_t* moves, Diagnostics& diag) {
  const GeodesicMesh& mesh = *self_.embedded->mesh;
  const double scale = std::sqrt(self_.areas->mesh_area);
  Eigen::Vector3d g, n, d;
  SSM_TRY(gradient(v, &g, &n, &d, diag));
  trial_emb_ = *self_.embedded;
  double f0 = value_of(*self_.embedded, *self_.areas, other_, options_.weights);
  for (int it = 0; it < options_.cg_iterations; ++it) {
    if (!(d.norm() > 0.0) || !(g.norm() > 1e-300)) break;
    const Eigen::Vector3d u = d.normalized();
    const SurfacePoint p = self_.embedded->points[v];
    const bool at_vertex = geodesic::canonical_point(mesh, p).kind == PointKind::kVertex;
    // Bound: the straightest geodesic until it touches a curve not incident to v.
    geodesic::StraightestResult walk;
    SurfaceCurve path;
    const double cap = total_length(*self_.embedded);
    SSM_TRY(geodesic::straightest_geodesic(mesh, p, u, cap, Eigen::Vector3d::Zero(), &walk, &path,
                                           diag));
    double t_max = std::min(walk.travelled, first_touch(*self_.embedded, v, path));
    t_max *= 0.95;
    if (!(t_max > 0.0)) break;
    // Sampling with recursive refinement round the best sample.
    double lo = 0.0, hi = t_max, best_t = 0.0, best_f = f0;
    const int n_ls = std::max(2, options_.line_samples);
    while (hi - lo > options_.h_min * scale) {
      const double step = (hi - lo) / n_ls;
      double centre = best_t;
      for (int k = 0; k <= n_ls; ++k) {
        const double t = lo + k * step;
        if (t <= 0.0) continue;
        const double f = trial(v, p, u, t);
        if (f < best_f) {
          best_f = f;
          best_t = t;
        }
      }
      centre = best_t;
      lo = std::max(0.0, centre - step);
      hi = std::min(t_max, centre + step);
    }
    if (!(best_t > 0.0) || !(best_f < f0)) break;
    // Accept: move, and carry the old direction and gradient along (vector transport).
    geodesic::StraightestResult moved_d, moved_g;
    SSM_TRY(geodesic::straightest_geodesic(mesh, p, u, best_t, d, &moved_d, nullptr, diag));
    SSM_TRY(geodesic::straightest_geodesic(mesh, p, u, best_t, g, &moved_g, nullptr, diag));
    SSM_TRY(accept(v, moved_d.end, diag));
    ++*moves;
    f0 = best_f;
    Eigen::Vector3d g1, n1, d1;
    SSM_TRY(gradient(v, &g1, &n1, &d1, diag));
    if (at_vertex || geodesic::canonical_point(mesh, moved_d.end).kind == PointKind::kVertex) {
      // From or onto a cone apex: no common tangent plane to carry d along; restart.
      d = d1;
      g = g1;
      continue;
    }
    auto tangent = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(x - x.dot(n1) * n1); };
    const Eigen::Vector3d td = tangent(moved_d.transported), tg = tangent(moved_g.transported);
    const double beta = std::max(0.0, g1.dot(g1 - tg) / g.dot(g));  // Polak-Ribiere (+)
    d = -g1 + beta * td;
    if (d.dot(g1) >= 0.0) d = -g1;  // not a descent direction: restart
    g = g1;
  }
  return Status::kOk;
}

Status VertexSmoother::accept(uint32_t v, const SurfacePoint& q, Diagnostics& diag) {
  self_.embedded->points[v] = q;
  SSM_TRY(update_edges(*self_.embedded, v, diag));
  return options_.incremental_areas ? update_cell_areas(*self_.embedded, v, self_.areas, diag)
                                    : compute_cell_areas(*self_.embedded, self_.areas, diag);
}

Status VertexSmoother::slide(uint32_t v, size_t* moves, Diagnostics& diag) {
  const BoundarySlide range = boundary_slide_range(*self_.embedded, v);
  if (range.vertices.size() < 2) return Status::kOk;
  trial_emb_ = *self_.embedded;
  const double f0 = value_of(*self_.embedded, *self_.areas, other_, options_.weights);
  const size_t n_ls = static_cast<size_t>(std::max(2, options_.line_samples));
  size_t lo = 0, hi = range.vertices.size() - 1, best = range.at;
  double best_f = f0;
  // Evenly spaced samples over the range, then round the best one, down to one vertex apart.
  for (;;) {
    const size_t step = std::max<size_t>(1, (hi - lo) / n_ls);
    for (size_t i = lo;; i = std::min(hi, i + step)) {
      if (i != range.at) {
        const double f = value_with(v, SurfacePoint::vertex(range.vertices[i]));
        if (f < best_f) {
          best_f = f;
          best = i;
        }
      }
      if (i == hi) break;
    }
    if (step == 1) break;
    lo = best > lo + step ? best - step : lo;
    hi = std::min(hi, best + step);
  }
  if (best == range.at || !(best_f < f0)) return Status::kOk;
  SSM_TRY(accept(v, SurfacePoint::vertex(range.vertices[best]), diag));
  ++*moves;
  return Status::kOk;
}

}  // namespace

Status minimise_stretching(MatchSurface& m, MatchSurface& m_tilde, const MinimiseOptions& options,
                           MinimiseReport* report, Diagnostics& diag) {
  MatchSurface* sides[2] = {&m, &m_tilde};
  for (MatchSurface* s : sides) {
    if (s->embedded == nullptr || s->areas == nullptr || s->paths == nullptr) {
      return diag.fail(Status::kInvalidArgument, "minimise: a side has no embedding");
    }
    if (!s->fixed.empty() && s->fixed.size() != s->embedded->points.size()) {
      return diag.fail(Status::kInvalidArgument, "minimise: %zu fixed flags for %zu vertices",
                       s->fixed.size(), s->embedded->points.size());
    }
    if (options.sigma == AreaSigma::kJacobi &&
        s->kappa.size() != s->embedded->mesh->vertex_count()) {
      return diag.fail(Status::kInvalidArgument,
                       "minimise: the Jacobi sigma needs the curvature of every mesh vertex");
    }
  }
  // Trees for the sides that bring none (kept for the whole call: across sweeps a fixed
  // neighbour's tree stays valid).
  GeodesicTrees own_trees[2];
  MatchSurface with_trees[2] = {m, m_tilde};
  if (options.incremental_geodesics) {
    for (int s = 0; s < 2; ++s) {
      if (with_trees[s].trees != nullptr) continue;
      SSM_TRY(own_trees[s].create(
          *sides[s]->embedded->mesh,
          std::max<size_t>(1, max_pieces_at_a_vertex(*sides[s]->embedded->complex)), diag));
      with_trees[s].trees = &own_trees[s];
    }
    sides[0] = &with_trees[0];
    sides[1] = &with_trees[1];
  }
  *report = MinimiseReport{};
  StretchingValue value;
  SSM_TRY(stretching_functional({m.embedded, m.areas}, {m_tilde.embedded, m_tilde.areas},
                                options.weights, &value, diag));
  report->initial = report->final = value.value;
  for (int sweep = 0; sweep < options.max_sweeps; ++sweep) {
    const double before = report->final;
    for (int s = 0; s < 2; ++s) {
      VertexSmoother smoother(*sides[s], *sides[1 - s], options);
      for (uint32_t v = 0; v < sides[s]->embedded->points.size(); ++v) {
        switch (motion_of(*sides[s], v, options.slide_boundary)) {
          case Motion::kNone: break;
          case Motion::kSurface: SSM_TRY(smoother.run(v, &report->moves, diag)); break;
          case Motion::kBoundary: SSM_TRY(smoother.slide(v, &report->moves, diag)); break;
        }
      }
    }
    SSM_TRY(stretching_functional({m.embedded, m.areas}, {m_tilde.embedded, m_tilde.areas},
                                  options.weights, &value, diag));
    report->final = value.value;
    report->sweeps = sweep + 1;
    if (before - report->final <= options.relative_change * before || report->final < 1e-30) {
      report->converged = true;
      break;
    }
  }
  return Status::kOk;
}

}  // namespace ssm::match
