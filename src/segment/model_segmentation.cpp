#include "segment/model_segmentation.h"

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "core/arena.h"
#include "core/result.h"
#include "model/procrustes.h"

namespace ssm {

using geometry::Vec3d;

namespace {

Vec3d vertex(std::span<const float> p, size_t v) { return {p[3 * v], p[3 * v + 1], p[3 * v + 2]}; }

double mean_abs_change(std::span<const float> a, std::span<const float> b) {
  double sum = 0;
  for (size_t i = 0; i < a.size(); ++i) sum += std::fabs(static_cast<double>(a[i]) - b[i]);
  return a.empty() ? 0.0 : sum / static_cast<double>(a.size());
}

// The model's first `modes` modes as a view of their own.
model::ModelView truncated(const model::ModelView& view, uint32_t modes) {
  model::ModelView out = view;
  out.mode_count = modes;
  out.modes = view.modes.first(static_cast<size_t>(3) * view.point_count * modes);
  out.variances = view.variances.first(modes);
  return out;
}

}  // namespace

Status model_positions(const model::ModelView& view, const ModelState& state,
                       std::vector<float>* out, Diagnostics& diag) {
  out->assign(static_cast<size_t>(3) * view.point_count, 0.0f);
  return model::model_instance(view, state.weights, state.pose, *out, diag);
}

Status fit_model_stage(const model::ModelView& view, const Image& image,
                       const LiverIntensityModel& intensities, const SsmStageOptions& options,
                       ModelState* state, StageReport* report, Diagnostics& diag) {
  const DisplacementRule rule =
      [&](std::span<const float> positions, std::span<const uint32_t> triangles,
          std::vector<Vec3d>* displacements, std::vector<double>* weights, Diagnostics& d) {
        return liver_displacements(image, positions, triangles, options.profile, intensities,
                                   displacements, weights, d);
      };
  return fit_model_stage(view, rule, options, state, report, diag);
}

Status fit_model_stage(const model::ModelView& view, const DisplacementRule& rule,
                       const SsmStageOptions& options, ModelState* state, StageReport* report,
                       Diagnostics& diag) {
  if (options.modes > view.mode_count || state->weights.size() != view.mode_count) {
    return diag.fail(Status::kInvalidArgument,
                     "model segmentation: %u modes asked and %zu weights given for a model of %u "
                     "modes",
                     options.modes, state->weights.size(), view.mode_count);
  }
  const size_t m = view.point_count;
  StageReport local;
  StageReport& r = report != nullptr ? *report : local;
  r = StageReport{};
  const double start_scale = state->pose.scale;
  const model::ModelView sub = truncated(view, options.modes);
  std::vector<std::byte> block;
  Arena arena;
  model::Projector projector;
  if (options.shape && options.modes > 0) {
    block.resize(model::Projector::workspace_bytes(sub));
    new (&arena) Arena(block.data(), block.size());
    SSM_TRY(projector.init(sub, arena, diag));
  }
  std::vector<float> current, next, target(3 * m), sub_weights(options.modes);
  std::vector<Vec3d> displacement;
  std::vector<double> weights;
  SSM_TRY(model_positions(view, *state, &current, diag));
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    SSM_TRY(rule(current, view.triangles, &displacement, &weights, diag));
    if (displacement.size() != m || weights.size() != m) {
      return diag.fail(Status::kInternal,
                       "model segmentation: the displacement rule gave %zu vectors and %zu "
                       "weights for %zu vertices",
                       displacement.size(), weights.size(), m);
    }
    size_t moved = 0;
    for (size_t v = 0; v < m; ++v) {
      target[3 * v] = current[3 * v] + static_cast<float>(displacement[v].x);
      target[3 * v + 1] = current[3 * v + 1] + static_cast<float>(displacement[v].y);
      target[3 * v + 2] = current[3 * v + 2] + static_cast<float>(displacement[v].z);
      if (weights[v] > 0) ++moved;
    }
    r.moved_fraction = static_cast<double>(moved) / static_cast<double>(m);
    if (options.shape && options.modes > 0) {
      model::ProjectOptions project;
      project.pose = model::Pose::kSimilarity;
      project.noise_variance = options.noise_variance;
      model::Projection projection;
      SSM_TRY(projector.project(target, {}, project, sub_weights, &projection, diag));
      std::fill(state->weights.begin(), state->weights.end(), 0.0f);
      for (uint32_t k = 0; k < options.modes; ++k) {
        const float limit = static_cast<float>(options.weight_limit * std::sqrt(view.variances[k]));
        state->weights[k] = std::clamp(sub_weights[k], -limit, limit);
      }
    }
    {
      // the pose for the (possibly limited) weights: Umeyama from the model-frame shape
      ModelState frame_state{state->weights, model::Similarity{}};
      std::vector<float> shape;
      SSM_TRY(model_positions(view, frame_state, &shape, diag));
      const Eigen::Map<const Eigen::Matrix3Xf> source(shape.data(), 3,
                                                      static_cast<Eigen::Index>(m));
      const Eigen::Map<const Eigen::Matrix3Xf> goal(target.data(), 3, static_cast<Eigen::Index>(m));
      model::AffineTransform fitted;
      SSM_TRY(model::align_pair(source.cast<double>(), goal.cast<double>(), {},
                                model::TransformKind::kSimilarity, &fitted, diag));
      double scale = std::cbrt(fitted.linear.determinant());
      const Eigen::Matrix3d rotation = fitted.linear / scale;
      scale = std::clamp(scale, options.min_scale * start_scale, options.max_scale * start_scale);
      const Eigen::Vector3d source_mean = source.cast<double>().rowwise().mean();
      const Eigen::Vector3d goal_mean = goal.cast<double>().rowwise().mean();
      state->pose.scale = scale;
      state->pose.rotation = rotation;
      state->pose.translation = goal_mean - scale * (rotation * source_mean);
    }
    SSM_TRY(model_positions(view, *state, &next, diag));
    r.iterations = iteration + 1;
    r.last_change = mean_abs_change(current, next);
    current.swap(next);
    if (r.last_change < options.epsilon) {
      r.converged = true;
      break;
    }
  }
  return Status::kOk;
}

namespace {

// Segment p -> q against triangle t (Moller-Trumbore), interior crossings only.
bool segment_hits(const Vec3d& p, const Vec3d& q, const Vec3d t[3]) {
  const Vec3d d = q - p;
  const Vec3d e1 = t[1] - t[0], e2 = t[2] - t[0];
  const Vec3d h = geometry::cross(d, e2);
  const double a = geometry::dot(e1, h);
  const double scale = geometry::norm(e1) * geometry::norm(e2) * geometry::norm(d);
  if (std::fabs(a) <= 1e-12 * scale) return false;  // parallel (the coplanar case)
  const double f = 1 / a;
  const Vec3d s = p - t[0];
  const double u = f * geometry::dot(s, h);
  if (u < 0 || u > 1) return false;
  const Vec3d qv = geometry::cross(s, e1);
  const double v = f * geometry::dot(d, qv);
  if (v < 0 || u + v > 1) return false;
  const double w = f * geometry::dot(e2, qv);
  return w >= 0 && w <= 1;
}

struct TriangleGrid {
  double cell = 1;
  Vec3d lower;
  long n[3] = {1, 1, 1};
  std::vector<std::vector<uint32_t>> cells;

  long clamp_index(double x, int a) const {
    return std::clamp(static_cast<long>(std::floor(x / cell)), 0L, n[a] - 1);
  }
  template <typename Visit>
  void visit(const Vec3d& lo, const Vec3d& hi, Visit&& f) const {
    const long x0 = clamp_index(lo.x - lower.x, 0), x1 = clamp_index(hi.x - lower.x, 0);
    const long y0 = clamp_index(lo.y - lower.y, 1), y1 = clamp_index(hi.y - lower.y, 1);
    const long z0 = clamp_index(lo.z - lower.z, 2), z1 = clamp_index(hi.z - lower.z, 2);
    for (long z = z0; z <= z1; ++z) {
      for (long y = y0; y <= y1; ++y) {
        for (long x = x0; x <= x1; ++x) f(static_cast<size_t>((z * n[1] + y) * n[0] + x));
      }
    }
  }
};

void triangle_box(std::span<const float> p, const uint32_t* t, double pad, Vec3d* lo, Vec3d* hi) {
  const Vec3d a = vertex(p, t[0]), b = vertex(p, t[1]), c = vertex(p, t[2]);
  *lo = {std::min({a.x, b.x, c.x}) - pad, std::min({a.y, b.y, c.y}) - pad,
         std::min({a.z, b.z, c.z}) - pad};
  *hi = {std::max({a.x, b.x, c.x}) + pad, std::max({a.y, b.y, c.y}) + pad,
         std::max({a.z, b.z, c.z}) + pad};
}

TriangleGrid build_grid(std::span<const float> p, std::span<const uint32_t> triangles, double pad) {
  TriangleGrid grid;
  const size_t m = p.size() / 3;
  Vec3d lo = vertex(p, 0), hi = lo;
  double edge = 0;
  for (size_t v = 0; v < m; ++v) {
    const Vec3d x = vertex(p, v);
    lo = {std::min(lo.x, x.x), std::min(lo.y, x.y), std::min(lo.z, x.z)};
    hi = {std::max(hi.x, x.x), std::max(hi.y, x.y), std::max(hi.z, x.z)};
  }
  const size_t t_count = triangles.size() / 3;
  for (size_t t = 0; t < t_count; ++t) {
    edge += geometry::norm(vertex(p, triangles[3 * t + 1]) - vertex(p, triangles[3 * t]));
  }
  grid.cell = std::max(1e-3, 2 * edge / std::max<size_t>(1, t_count));
  grid.lower = lo - Vec3d{pad, pad, pad};
  const Vec3d extent = hi - lo + Vec3d{2 * pad, 2 * pad, 2 * pad};
  const double e[3] = {extent.x, extent.y, extent.z};
  for (int a = 0; a < 3; ++a) grid.n[a] = std::max(1L, static_cast<long>(e[a] / grid.cell) + 1);
  // cap the cell count: a thin grid is still correct, only slower
  while (grid.n[0] * grid.n[1] * grid.n[2] > 4'000'000) {
    grid.cell *= 2;
    for (int a = 0; a < 3; ++a) {
      grid.n[a] = std::max(1L, static_cast<long>(e[a] / grid.cell) + 1);
    }
  }
  grid.cells.resize(static_cast<size_t>(grid.n[0] * grid.n[1] * grid.n[2]));
  for (size_t t = 0; t < t_count; ++t) {
    Vec3d a, b;
    triangle_box(p, &triangles[3 * t], 0, &a, &b);
    grid.visit(a, b, [&](size_t cell) { grid.cells[cell].push_back(static_cast<uint32_t>(t)); });
  }
  return grid;
}

bool boxes_overlap(const Vec3d a[3], const Vec3d b[3]) {
  auto c = [](const Vec3d& p, int k) { return k == 0 ? p.x : k == 1 ? p.y : p.z; };
  for (int k = 0; k < 3; ++k) {
    const double lo_a = std::min({c(a[0], k), c(a[1], k), c(a[2], k)});
    const double hi_a = std::max({c(a[0], k), c(a[1], k), c(a[2], k)});
    const double lo_b = std::min({c(b[0], k), c(b[1], k), c(b[2], k)});
    const double hi_b = std::max({c(b[0], k), c(b[1], k), c(b[2], k)});
    if (hi_a < lo_b || hi_b < lo_a) return false;
  }
  return true;
}

// Whether the corners of `t` lie strictly on one side of the plane of `p`.
bool one_side_of_plane(const Vec3d p[3], const Vec3d t[3]) {
  const Vec3d n = geometry::cross(p[1] - p[0], p[2] - p[0]);
  const double length = geometry::norm(n);
  if (!(length > 0)) return false;  // degenerate: leave it to the edge tests
  double extent = 0;
  for (int i = 0; i < 3; ++i) {
    extent = std::max(extent, geometry::norm(p[i] - p[0]));
    extent = std::max(extent, geometry::norm(t[i] - p[0]));
  }
  const double margin = 1e-9 * extent;
  double d[3];
  for (int i = 0; i < 3; ++i) d[i] = geometry::dot(n, t[i] - p[0]) / length;
  return (d[0] > margin && d[1] > margin && d[2] > margin) ||
         (d[0] < -margin && d[1] < -margin && d[2] < -margin);
}

bool share_vertex(const uint32_t* a, const uint32_t* b) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (a[i] == b[j]) return true;
    }
  }
  return false;
}

}  // namespace

bool triangles_intersect(const Vec3d a[3], const Vec3d b[3]) {
  if (!boxes_overlap(a, b)) return false;
  // Moller's early outs: all corners of one triangle clearly on one side of the other's plane
  // (beyond a relative 1e-9, so that the edge tests below decide every near-touching case)
  if (one_side_of_plane(b, a) || one_side_of_plane(a, b)) return false;
  for (int i = 0; i < 3; ++i) {
    if (segment_hits(a[i], a[(i + 1) % 3], b) || segment_hits(b[i], b[(i + 1) % 3], a)) {
      return true;
    }
  }
  return false;
}

size_t self_intersections(std::span<const float> positions, std::span<const uint32_t> triangles) {
  if (positions.empty()) return 0;
  const TriangleGrid grid = build_grid(positions, triangles, 0);
  size_t pairs = 0;
  const size_t t_count = triangles.size() / 3;
  std::vector<uint32_t> seen(t_count, UINT32_MAX);
  for (size_t t = 0; t < t_count; ++t) {
    Vec3d lo, hi;
    const uint32_t* tt = &triangles[3 * t];
    triangle_box(positions, tt, 0, &lo, &hi);
    const Vec3d a[3] = {vertex(positions, tt[0]), vertex(positions, tt[1]),
                        vertex(positions, tt[2])};
    grid.visit(lo, hi, [&](size_t cell) {
      for (uint32_t u : grid.cells[cell]) {
        if (u <= t || seen[u] == t) continue;
        seen[u] = static_cast<uint32_t>(t);
        const uint32_t* uu = &triangles[3 * static_cast<size_t>(u)];
        if (share_vertex(tt, uu)) continue;
        const Vec3d b[3] = {vertex(positions, uu[0]), vertex(positions, uu[1]),
                            vertex(positions, uu[2])};
        if (triangles_intersect(a, b)) ++pairs;
      }
    });
  }
  return pairs;
}

Status free_form_stage(const Image& image, const LiverIntensityModel& intensities,
                       std::span<const float> band_centre, std::span<const uint32_t> triangles,
                       const FreeFormOptions& options, std::vector<float>* positions,
                       StageReport* report, Diagnostics& diag) {
  const size_t m = positions->size() / 3;
  if (band_centre.size() != positions->size() || m == 0 || !(options.band_radius > 0)) {
    return diag.fail(Status::kInvalidArgument,
                     "free-form segmentation: %zu band-centre and %zu current coordinates, band "
                     "radius %g mm",
                     band_centre.size(), positions->size(), options.band_radius);
  }
  for (uint32_t id : triangles) {
    if (id >= m) {
      return diag.fail(Status::kInvalidArgument,
                       "free-form segmentation: a triangle names vertex %u of %zu", id, m);
    }
  }
  StageReport local;
  StageReport& r = report != nullptr ? *report : local;
  r = StageReport{};
  const size_t t_count = triangles.size() / 3;
  std::vector<std::vector<uint32_t>> ring(m), incident(m);
  for (size_t t = 0; t < t_count; ++t) {
    for (int i = 0; i < 3; ++i) {
      const uint32_t a = triangles[3 * t + i], b = triangles[3 * t + (i + 1) % 3];
      ring[a].push_back(b);
      ring[b].push_back(a);
      incident[a].push_back(static_cast<uint32_t>(t));
    }
  }
  for (auto& neighbours : ring) {
    std::sort(neighbours.begin(), neighbours.end());
    neighbours.erase(std::unique(neighbours.begin(), neighbours.end()), neighbours.end());
  }
  std::vector<float>& p = *positions;
  std::vector<Vec3d> dr, moves(m);
  std::vector<double> w;
  std::vector<float> before;
  std::vector<uint32_t> seen(t_count, UINT32_MAX);
  uint32_t stamp = 0;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    before = p;
    SSM_TRY(liver_displacements(image, p, triangles, options.profile, intensities, &dr, &w, diag));
    double longest = 0;
    size_t moved = 0;
    for (size_t v = 0; v < m; ++v) {
      const Vec3d x = vertex(p, v);
      Vec3d centre{};
      for (uint32_t u : ring[v]) centre = centre + vertex(p, u);
      const Vec3d ds = ring[v].empty() ? Vec3d{} : centre * (1.0 / ring[v].size()) - x;
      const double lr = geometry::norm(dr[v]), ls = geometry::norm(ds);
      double wr = 1, ws = 0;
      if (lr == 0 && ls == 0) {
        wr = ws = 0;
      } else if (lr == 0) {
        wr = 0, ws = 0.15;  // item (2): w_r := 0 and c_rs := 0 in w_s = 0.15 (1 - c_rs)
      } else if (ls == 0) {
        wr = 1, ws = 0;
      } else {
        const double c = geometry::dot(dr[v], ds) / (lr * ls);
        ws = 0.15 * (1 - c);
        wr = 1 - ws;
      }
      Vec3d goal = x + dr[v] * wr + ds * ws;
      const Vec3d c = vertex(band_centre, v);
      const double off = geometry::norm(goal - c);
      if (off > options.band_radius) goal = c + (goal - c) * (options.band_radius / off);
      moves[v] = goal - x;
      longest = std::max(longest, geometry::norm(moves[v]));
      if (w[v] > 0) ++moved;
    }
    r.moved_fraction = static_cast<double>(moved) / static_cast<double>(m);
    // triangles in the cells of their boxes; a moved vertex's triangles are added to the
    // cells of their new boxes (stale entries only cost a test), so the lists stay short
    TriangleGrid grid = build_grid(p, triangles, longest);
    for (size_t v = 0; v < m; ++v) {
      const Vec3d x = vertex(p, v);
      Vec3d step = moves[v];
      if (geometry::squared_norm(step) == 0) continue;
      bool accepted = false;
      for (int attempt = 0; attempt < 5 && !accepted; ++attempt, step = step * 0.5) {
        const Vec3d y = x + step;
        p[3 * v] = static_cast<float>(y.x);
        p[3 * v + 1] = static_cast<float>(y.y);
        p[3 * v + 2] = static_cast<float>(y.z);
        bool clear = true;
        for (uint32_t t : incident[v]) {
          if (!clear) break;
          const uint32_t* tt = &triangles[3 * static_cast<size_t>(t)];
          const Vec3d a[3] = {vertex(p, tt[0]), vertex(p, tt[1]), vertex(p, tt[2])};
          Vec3d lo, hi;
          triangle_box(p, tt, 0, &lo, &hi);
          ++stamp;
          grid.visit(lo, hi, [&](size_t cell) {
            for (uint32_t u : grid.cells[cell]) {
              if (!clear || seen[u] == stamp) continue;
              seen[u] = stamp;
              const uint32_t* uu = &triangles[3 * static_cast<size_t>(u)];
              if (share_vertex(tt, uu)) continue;
              const Vec3d b[3] = {vertex(p, uu[0]), vertex(p, uu[1]), vertex(p, uu[2])};
              if (triangles_intersect(a, b)) clear = false;
            }
          });
        }
        accepted = clear;
      }
      if (!accepted) {
        p[3 * v] = static_cast<float>(x.x);
        p[3 * v + 1] = static_cast<float>(x.y);
        p[3 * v + 2] = static_cast<float>(x.z);
        ++r.rejected_moves;
        continue;
      }
      for (uint32_t t : incident[v]) {
        Vec3d lo, hi;
        triangle_box(p, &triangles[3 * static_cast<size_t>(t)], 0, &lo, &hi);
        grid.visit(lo, hi, [&](size_t cell) {
          std::vector<uint32_t>& list = grid.cells[cell];
          if (std::find(list.begin(), list.end(), t) == list.end()) list.push_back(t);
        });
      }
    }
    r.iterations = iteration + 1;
    r.last_change = mean_abs_change(before, p);
    if (r.last_change < options.epsilon) {
      r.converged = true;
      break;
    }
  }
  return Status::kOk;
}

}  // namespace ssm
