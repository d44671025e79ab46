#include "param/parameterization.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/SparseLU>

#include "param/multifrontal_lu.h"

#include "core/result.h"

namespace ssm::param {
namespace {

constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();
constexpr double kPi = 3.14159265358979323846;

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

inline uint32_t next_halfedge(uint32_t h) { return h % 3 == 2 ? h - 2 : h + 1; }
inline uint32_t prev_halfedge(uint32_t h) { return h % 3 == 0 ? h + 2 : h - 1; }

Status check_sizes(const DiscPatch& patch, Diagnostics& diag) {
  if (patch.positions.size() % 3 != 0) {
    return diag.fail(Status::kInvalidArgument, "disc patch: %zu position values, not 3 per vertex",
                     patch.positions.size());
  }
  if (patch.triangles.size() % 3 != 0) {
    return diag.fail(Status::kInvalidArgument, "disc patch: %zu triangle indices, not 3 per face",
                     patch.triangles.size());
  }
  if (patch.triangles.empty()) return diag.fail(Status::kInvalidArgument, "disc patch: no faces");
  const size_t vertices = patch.positions.size() / 3;
  if (vertices >= kNone || patch.triangles.size() >= kNone) {
    return diag.fail(Status::kInvalidArgument,
                     "disc patch: %zu vertices / %zu faces exceed 32-bit indices", vertices,
                     patch.triangles.size() / 3);
  }
  for (size_t i = 0; i < patch.triangles.size(); ++i) {
    if (patch.triangles[i] >= vertices) {
      return diag.fail(Status::kInvalidArgument,
                       "disc patch: face %zu uses vertex %u, but there are %zu vertices", i / 3,
                       patch.triangles[i], vertices);
    }
  }
  return Status::kOk;
}

Status check_finite_positions(const DiscPatch& patch, Diagnostics& diag) {
  for (size_t i = 0; i < patch.positions.size(); ++i) {
    if (!std::isfinite(patch.positions[i])) {
      return diag.fail(Status::kNonFinite, "disc patch: vertex %zu has a non-finite coordinate %c",
                       i / 3, "xyz"[i % 3]);
    }
  }
  return Status::kOk;
}

// Half-edge h = 3 f + k runs from triangles[h] to triangles[next(h)]; its face lies on its left.
struct HalfEdges {
  std::vector<uint32_t> out_start;  // CSR per vertex over out_edges
  std::vector<uint32_t> out_edges;  // outgoing half-edges, sorted by destination
  std::vector<uint32_t> twin;       // kNone on the boundary
};

uint32_t destination(const DiscPatch& patch, uint32_t h) {
  return patch.triangles[next_halfedge(h)];
}

Status build_halfedges(const DiscPatch& patch, HalfEdges* he, Diagnostics& diag) {
  const size_t vertices = patch.positions.size() / 3;
  const auto halfedges = static_cast<uint32_t>(patch.triangles.size());
  for (size_t f = 0; f < patch.triangles.size() / 3; ++f) {
    const uint32_t a = patch.triangles[3 * f], b = patch.triangles[3 * f + 1],
                   c = patch.triangles[3 * f + 2];
    if (a == b || b == c || c == a) {
      return diag.fail(Status::kMalformed, "disc patch: face %zu (%u %u %u) repeats a vertex", f, a,
                       b, c);
    }
  }
  he->out_start.assign(vertices + 1, 0);
  for (uint32_t h = 0; h < halfedges; ++h) ++he->out_start[patch.triangles[h] + 1];
  for (size_t v = 0; v < vertices; ++v) {
    if (he->out_start[v + 1] == 0) {
      return diag.fail(Status::kMalformed, "disc patch: vertex %zu is used by no face", v);
    }
    he->out_start[v + 1] += he->out_start[v];
  }
  he->out_edges.resize(halfedges);
  std::vector<uint32_t> fill(he->out_start.begin(), he->out_start.end() - 1);
  for (uint32_t h = 0; h < halfedges; ++h) he->out_edges[fill[patch.triangles[h]]++] = h;
  for (size_t v = 0; v < vertices; ++v) {
    auto first = he->out_edges.begin() + he->out_start[v],
         last = he->out_edges.begin() + he->out_start[v + 1];
    std::sort(first, last, [&](uint32_t x, uint32_t y) {
      return destination(patch, x) < destination(patch, y);
    });
    for (auto it = first; it + 1 < last; ++it) {
      if (destination(patch, *it) == destination(patch, *(it + 1))) {
        return diag.fail(
            Status::kMalformed,
            "disc patch: edge %zu->%u is used in the same direction by faces %u and %u "
            "(inconsistent orientation or more than two faces at an edge)",
            v, destination(patch, *it), *it / 3, *(it + 1) / 3);
      }
    }
  }
  he->twin.assign(halfedges, kNone);
  for (uint32_t h = 0; h < halfedges; ++h) {
    const uint32_t from = patch.triangles[h], to = destination(patch, h);
    auto first = he->out_edges.begin() + he->out_start[to],
         last = he->out_edges.begin() + he->out_start[to + 1];
    auto it = std::lower_bound(first, last, from, [&](uint32_t g, uint32_t target) {
      return destination(patch, g) < target;
    });
    if (it != last && destination(patch, *it) == from) he->twin[h] = *it;
  }
  return Status::kOk;
}

uint32_t find_root(std::vector<uint32_t>& parent, uint32_t x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

// Everything boundary_loop checks; also hands back the half-edges for the assembly.
Status analyze_disc(const DiscPatch& patch, HalfEdges& he, std::vector<uint32_t>* loop,
                    Diagnostics& diag) {
  loop->clear();
  SSM_TRY(check_sizes(patch, diag));
  SSM_TRY(build_halfedges(patch, &he, diag));
  const size_t vertices = patch.positions.size() / 3;
  const auto halfedges = static_cast<uint32_t>(patch.triangles.size());

  std::vector<uint32_t> boundary_out(vertices, kNone);
  std::vector<uint32_t> boundary_in_count(vertices, 0);
  size_t boundary_edges = 0;
  for (uint32_t h = 0; h < halfedges; ++h) {
    if (he.twin[h] != kNone) continue;
    ++boundary_edges;
    const uint32_t from = patch.triangles[h];
    if (boundary_out[from] != kNone) {
      return diag.fail(
          Status::kMalformed,
          "disc patch: vertex %u is on the boundary twice (the patch touches itself there; "
          "cut it open so the two sides are separate vertices)",
          from);
    }
    boundary_out[from] = h;
    ++boundary_in_count[destination(patch, h)];
  }
  if (boundary_edges == 0) {
    return diag.fail(Status::kMalformed,
                     "disc patch: no boundary edges (a closed surface, not a disc)");
  }

  // Every vertex must be one fan of faces: walk around it and count the faces reached.
  for (uint32_t v = 0; v < vertices; ++v) {
    const uint32_t degree = he.out_start[v + 1] - he.out_start[v];
    const bool on_boundary = boundary_out[v] != kNone;
    if (boundary_in_count[v] != (on_boundary ? 1u : 0u)) {
      return diag.fail(Status::kMalformed,
                       "disc patch: vertex %u has %u boundary edges in and %u out", v,
                       boundary_in_count[v], on_boundary ? 1u : 0u);
    }
    const uint32_t start = on_boundary ? boundary_out[v] : he.out_edges[he.out_start[v]];
    uint32_t reached = 1;
    for (uint32_t g = he.twin[prev_halfedge(start)]; g != kNone && g != start && reached <= degree;
         g = he.twin[prev_halfedge(g)]) {
      ++reached;
    }
    if (reached != degree) {
      return diag.fail(
          Status::kMalformed,
          "disc patch: vertex %u is not manifold (its %u faces form more than one fan)", v, degree);
    }
  }

  std::vector<uint32_t> parent(vertices);
  std::iota(parent.begin(), parent.end(), 0u);
  for (uint32_t h = 0; h < halfedges; ++h) {
    const uint32_t a = find_root(parent, patch.triangles[h]),
                   b = find_root(parent, destination(patch, h));
    if (a != b) parent[a] = b;
  }
  size_t components = 0;
  for (uint32_t v = 0; v < vertices; ++v) components += find_root(parent, v) == v ? 1 : 0;
  if (components != 1) {
    return diag.fail(Status::kMalformed, "disc patch: %zu connected components, a disc has one",
                     components);
  }

  // Walk the loop from its lowest-numbered vertex, along the faces' own boundary edges.
  uint32_t first = 0;
  while (boundary_out[first] == kNone) ++first;
  for (uint32_t v = first;;) {
    loop->push_back(v);
    v = destination(patch, boundary_out[v]);
    if (v == first) break;
  }
  if (loop->size() != boundary_edges) {
    const size_t in_first = loop->size();
    loop->clear();
    return diag.fail(
        Status::kMalformed,
        "disc patch: more than one boundary loop (%zu boundary edges, %zu in the loop through "
        "vertex %u); a disc has one (an annulus or a patch with holes?)",
        boundary_edges, in_first, first);
  }
  const int64_t edges =
      (static_cast<int64_t>(halfedges) + static_cast<int64_t>(boundary_edges)) / 2;
  const int64_t euler =
      static_cast<int64_t>(vertices) - edges + static_cast<int64_t>(halfedges / 3);
  if (euler != 1) {
    loop->clear();
    return diag.fail(
        Status::kMalformed,
        "disc patch: Euler characteristic V - E + F = %zu - %lld + %u = %lld, a disc has 1 "
        "(handles inside the patch?)",
        vertices, static_cast<long long>(edges), halfedges / 3, static_cast<long long>(euler));
  }
  return Status::kOk;
}

}  // namespace

Status boundary_loop(const DiscPatch& patch, std::vector<uint32_t>* loop, Diagnostics& diag) {
  if (loop == nullptr) return diag.fail(Status::kNullArgument, "boundary_loop: loop is null");
  HalfEdges he;
  return analyze_disc(patch, he, loop, diag);
}

Status place_boundary(const DiscPatch& patch, std::span<const uint32_t> loop,
                      std::span<const uint32_t> corners, std::span<const double> corner_fraction,
                      BaseDomain domain, std::vector<double>* boundary_uv, Diagnostics& diag) {
  if (boundary_uv == nullptr)
    return diag.fail(Status::kNullArgument, "place_boundary: boundary_uv is null");
  boundary_uv->clear();
  if (patch.positions.size() % 3 != 0) {
    return diag.fail(Status::kInvalidArgument,
                     "place_boundary: %zu position values, not 3 per vertex",
                     patch.positions.size());
  }
  const size_t vertices = patch.positions.size() / 3, n = loop.size();
  if (n < 3)
    return diag.fail(Status::kInvalidArgument,
                     "place_boundary: the loop has %zu vertices, need >= 3", n);
  for (size_t i = 0; i < n; ++i) {
    if (loop[i] >= vertices) {
      return diag.fail(Status::kInvalidArgument,
                       "place_boundary: loop[%zu] = %u, but there are %zu vertices", i, loop[i],
                       vertices);
    }
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(patch.positions[3 * size_t{loop[i]} + k])) {
        return diag.fail(Status::kNonFinite,
                         "place_boundary: boundary vertex %u has a non-finite coordinate", loop[i]);
      }
    }
  }
  if (corners.size() != corner_fraction.size()) {
    return diag.fail(Status::kInvalidArgument,
                     "place_boundary: %zu corners but %zu corner fractions", corners.size(),
                     corner_fraction.size());
  }
  const size_t m = corners.size();
  for (size_t k = 0; k < m; ++k) {
    if (corners[k] >= n) {
      return diag.fail(Status::kInvalidArgument,
                       "place_boundary: corner %zu is loop index %u, the loop has %zu", k,
                       corners[k], n);
    }
    if (k > 0 && corners[k] <= corners[k - 1]) {
      return diag.fail(
          Status::kInvalidArgument,
          "place_boundary: corners out of loop order: corner %zu is loop index %u after %u", k,
          corners[k], corners[k - 1]);
    }
    if (!std::isfinite(corner_fraction[k]) || corner_fraction[k] < 0 || corner_fraction[k] >= 1) {
      return diag.fail(Status::kInvalidArgument,
                       "place_boundary: corner fraction %zu = %g, not in [0, 1)", k,
                       corner_fraction[k]);
    }
    if (k > 0 && corner_fraction[k] <= corner_fraction[k - 1]) {
      return diag.fail(Status::kInvalidArgument,
                       "place_boundary: corner fractions not increasing: %zu = %g after %g", k,
                       corner_fraction[k], corner_fraction[k - 1]);
    }
  }
  if (m > 0 && corner_fraction[0] != 0) {
    return diag.fail(Status::kInvalidArgument, "place_boundary: corner fraction 0 = %g, must be 0",
                     corner_fraction[0]);
  }
  if (domain == BaseDomain::kPolygon && (m == 1 || m == 2)) {
    return diag.fail(
        Status::kInvalidArgument,
        "place_boundary: a polygon domain needs at least 3 corners, got %zu (use kCircle)", m);
  }

  // arc[i]: 3D length along the loop from loop[0] to loop[i]; arc[n] the whole loop.
  std::vector<double> arc(n + 1, 0.0);
  for (size_t i = 0; i < n; ++i) {
    const double* p = &patch.positions[3 * size_t{loop[i]}];
    const double* q = &patch.positions[3 * size_t{loop[(i + 1) % n]}];
    arc[i + 1] = arc[i] + std::sqrt((q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]) +
                                    (q[2] - p[2]) * (q[2] - p[2]));
  }
  auto arc_at = [&](size_t i) {
    return i < n ? arc[i] : arc[n] + arc[i - n];
  };  // i < 2n, unwrapped

  boundary_uv->assign(2 * n, 0.0);
  const bool polygon = domain == BaseDomain::kPolygon && m >= 3;
  const size_t segments = m == 0 ? 1 : m;
  for (size_t k = 0; k < segments; ++k) {
    const size_t begin = m == 0 ? 0 : corners[k];
    const size_t end = m == 0 ? n : (k + 1 < m ? corners[k + 1] : corners[0] + n);
    const double f0 = m == 0 ? 0.0 : corner_fraction[k];
    const double f1 = m == 0 ? 1.0 : (k + 1 < m ? corner_fraction[k + 1] : 1.0);
    const double c0[2] = {std::cos(2 * kPi * f0), std::sin(2 * kPi * f0)};
    const double c1[2] = {std::cos(2 * kPi * f1), std::sin(2 * kPi * f1)};
    const double length = arc_at(end) - arc_at(begin);
    for (size_t i = begin; i < end; ++i) {
      const double t = length > 0
                           ? (arc_at(i) - arc_at(begin)) / length
                           : static_cast<double>(i - begin) / static_cast<double>(end - begin);
      double* out = &(*boundary_uv)[2 * (i % n)];
      if (i == begin) {
        out[0] = c0[0];  // corners exactly at their fraction
        out[1] = c0[1];
      } else if (polygon) {
        out[0] = (1 - t) * c0[0] + t * c1[0];
        out[1] = (1 - t) * c0[1] + t * c1[1];
      } else {
        const double angle = 2 * kPi * (f0 + t * (f1 - f0));
        out[0] = std::cos(angle);
        out[1] = std::sin(angle);
      }
    }
  }
  return Status::kOk;
}

Status assemble_mean_value_system(const DiscPatch& patch, std::span<const uint32_t> loop,
                                  std::span<const double> boundary_uv, MeanValueSystem* system,
                                  Diagnostics& diag) {
  if (system == nullptr)
    return diag.fail(Status::kNullArgument, "mean-value system: output is null");
  SSM_TRY(check_sizes(patch, diag));
  SSM_TRY(check_finite_positions(patch, diag));
  const size_t vertices = patch.positions.size() / 3, n = loop.size();
  if (boundary_uv.size() != 2 * n) {
    return diag.fail(Status::kInvalidArgument,
                     "mean-value map: %zu boundary uv values for a loop of %zu (need 2 each)",
                     boundary_uv.size(), n);
  }
  for (size_t i = 0; i < boundary_uv.size(); ++i) {
    if (!std::isfinite(boundary_uv[i])) {
      return diag.fail(Status::kNonFinite,
                       "mean-value map: boundary uv of loop entry %zu is not finite", i / 2);
    }
  }
  // The loop must be the patch's boundary (a rotation of boundary_loop's answer), which also
  // checks that the patch is a disc.
  std::vector<uint32_t> actual;
  HalfEdges he;
  SSM_TRY(analyze_disc(patch, he, &actual, diag));
  if (actual.size() != n) {
    return diag.fail(Status::kInvalidArgument,
                     "mean-value map: the loop has %zu vertices, the patch boundary %zu", n,
                     actual.size());
  }
  const size_t shift =
      static_cast<size_t>(std::find(actual.begin(), actual.end(), loop[0]) - actual.begin());
  for (size_t i = 0; i < n; ++i) {
    if (shift == n || actual[(shift + i) % n] != loop[i]) {
      return diag.fail(
          Status::kInvalidArgument,
          "mean-value map: loop entry %zu (vertex %u) does not follow the patch boundary in order",
          i, loop[i]);
    }
  }

  // Boundary vertices carry ~position in the loop; interior vertices get rows 0..interior-1.
  std::vector<int64_t> slot(vertices,
                            0);  // >= 0: row of an interior vertex; < 0: -(loop index + 1)
  for (size_t i = 0; i < n; ++i) slot[loop[i]] = -static_cast<int64_t>(i) - 1;
  system->interior_vertex.clear();
  for (size_t v = 0; v < vertices; ++v) {
    if (slot[v] == 0) {  // not on the loop
      slot[v] = static_cast<int64_t>(system->interior_vertex.size());
      system->interior_vertex.push_back(static_cast<uint32_t>(v));
    }
  }
  const size_t interior = system->interior_vertex.size();

  const size_t halfedges = patch.triangles.size();
  auto length = [&](uint32_t a, uint32_t b) {
    const double* p = &patch.positions[3 * size_t{a}];
    const double* q = &patch.positions[3 * size_t{b}];
    return std::sqrt((q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]) +
                     (q[2] - p[2]) * (q[2] - p[2]));
  };
  // Edge length per half-edge, and tan(a/2) of the corner at each half-edge's source.
  std::vector<double> edge_length(halfedges), tan_half(halfedges);
  double mean_edge = 0;
  for (uint32_t h = 0; h < halfedges; ++h) {
    edge_length[h] = length(patch.triangles[h], patch.triangles[next_halfedge(h)]);
    mean_edge += edge_length[h];
  }
  mean_edge /= static_cast<double>(halfedges);
  const double length_floor = 1e-9 * (mean_edge > 0 ? mean_edge : 1.0);
  system->clamped_angles = system->clamped_edges = 0;
  for (uint32_t h = 0; h < halfedges; ++h) {
    // The corner at i = source(h) between e1 = i->j (h) and e2 = i->k (the reverse of prev(h)):
    // tan(a/2) = |e1 x e2| / (|e1||e2| + e1.e2), no trigonometry, exact up to a = pi; clamped so
    // that needles, slivers and collapsed edges keep finite positive weights (Floater's
    // bijectivity needs w_ij > 0).
    const uint32_t i = patch.triangles[h], j = patch.triangles[next_halfedge(h)],
                   k = patch.triangles[prev_halfedge(h)];
    const double l1 = edge_length[h], l2 = edge_length[prev_halfedge(h)];
    if (l1 < length_floor || l2 < length_floor) {
      tan_half[h] =
          1.0;  // no angle at a collapsed edge: any positive weight keeps the combination convex
      ++system->clamped_edges;
      continue;
    }
    const double* pi = &patch.positions[3 * size_t{i}];
    const double* pj = &patch.positions[3 * size_t{j}];
    const double* pk = &patch.positions[3 * size_t{k}];
    const double e1[3] = {pj[0] - pi[0], pj[1] - pi[1], pj[2] - pi[2]};
    const double e2[3] = {pk[0] - pi[0], pk[1] - pi[1], pk[2] - pi[2]};
    const double cx = e1[1] * e2[2] - e1[2] * e2[1], cy = e1[2] * e2[0] - e1[0] * e2[2],
                 cz = e1[0] * e2[1] - e1[1] * e2[0];
    const double sine = std::sqrt(cx * cx + cy * cy + cz * cz);
    const double denominator = l1 * l2 + (e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2]);
    double t = denominator > 0 ? sine / denominator : 2e8;  // an angle of pi: clamped below
    if (!(t >= 1e-8 && t <= 1e8)) {
      t = t > 1 ? 1e8 : 1e-8;
      ++system->clamped_angles;
    }
    tan_half[h] = t;
  }

  // Row i (an interior vertex, a closed fan): for each outgoing h = i->j, the corners at i on both
  // sides of edge ij are h itself and next(twin(h)); w_ij = (t_h + t_next(twin h)) / |ij|. The
  // out-edges are sorted by j and rows are numbered in vertex order, so the rows come out sorted.
  Eigen::SparseMatrix<double, Eigen::RowMajor> rows(static_cast<Eigen::Index>(interior),
                                                    static_cast<Eigen::Index>(interior));
  size_t nonzeros = interior;
  for (uint32_t v : system->interior_vertex) {
    for (uint32_t e = he.out_start[v]; e < he.out_start[v + 1]; ++e) {
      nonzeros += slot[destination(patch, he.out_edges[e])] >= 0 ? 1 : 0;
    }
  }
  rows.reserve(static_cast<Eigen::Index>(nonzeros));
  system->rhs.setZero(static_cast<Eigen::Index>(interior), 2);
  std::vector<std::pair<Eigen::Index, double>> row_entries;
  for (size_t r = 0; r < interior; ++r) {
    const uint32_t v = system->interior_vertex[r];
    const auto row = static_cast<Eigen::Index>(r);
    double sum = 0;
    row_entries.clear();
    double bu = 0, bv = 0;
    for (uint32_t e = he.out_start[v]; e < he.out_start[v + 1]; ++e) {
      const uint32_t h = he.out_edges[e];
      const uint32_t opposite = he.twin[h];  // never kNone: v is interior
      const double w = (tan_half[h] + tan_half[next_halfedge(opposite)]) /
                       std::max(edge_length[h], length_floor);
      sum += w;
      const int64_t other = slot[destination(patch, h)];
      if (other >= 0) {
        row_entries.emplace_back(static_cast<Eigen::Index>(other), w);
      } else {
        const size_t b = static_cast<size_t>(-other - 1);
        bu += w * boundary_uv[2 * b];
        bv += w * boundary_uv[2 * b + 1];
      }
    }
    // Normalised to lambda_ij = w_ij / sum_j w_ij (eq. 2.10): unit diagonal, inserted in order.
    rows.startVec(row);
    bool diagonal_done = false;
    for (const auto& [column, w] : row_entries) {
      if (!diagonal_done && column > row) {
        rows.insertBack(row, row) = 1.0;
        diagonal_done = true;
      }
      rows.insertBack(row, column) = -w / sum;
    }
    if (!diagonal_done) rows.insertBack(row, row) = 1.0;
    system->rhs(row, 0) = bu / sum;
    system->rhs(row, 1) = bv / sum;
  }
  rows.finalize();
  system->matrix = rows;  // column-major for the solvers
  system->matrix.makeCompressed();
  return Status::kOk;
}

Status parameterize_mean_value(const DiscPatch& patch, std::span<const uint32_t> loop,
                               std::span<const double> boundary_uv, std::vector<double>* uv,
                               ParameterizeReport* report, Diagnostics& diag) {
  if (uv == nullptr) return diag.fail(Status::kNullArgument, "mean-value map: uv is null");
  ParameterizeReport local;
  ParameterizeReport& out = report != nullptr ? *report : local;
  out = ParameterizeReport{};
  auto start = std::chrono::steady_clock::now();
  MeanValueSystem system;
  SSM_TRY(assemble_mean_value_system(patch, loop, boundary_uv, &system, diag));
  out.assemble_seconds = seconds_since(start);
  out.interior = system.interior_vertex.size();
  out.clamped_angles = system.clamped_angles;
  out.clamped_edges = system.clamped_edges;

  uv->assign(patch.positions.size() / 3 * 2, 0.0);
  for (size_t i = 0; i < loop.size(); ++i) {
    (*uv)[2 * size_t{loop[i]}] = boundary_uv[2 * i];
    (*uv)[2 * size_t{loop[i]} + 1] = boundary_uv[2 * i + 1];
  }
  if (out.interior == 0) return Status::kOk;

  Eigen::Matrix<double, Eigen::Dynamic, 2> x;
  if (out.interior >= kMultifrontalMinUnknowns) {
    MultifrontalTimes times;
    SSM_TRY(solve_multifrontal(system.matrix, system.rhs, &x, &times, diag));
    out.solver = "multifrontal LU (MUMPS, AMF ordering)";
    out.factor_seconds = times.factor_seconds;
    out.solve_seconds = times.solve_seconds;
  } else {
    start = std::chrono::steady_clock::now();
    // AMD on the pattern of A + A^T suits this structurally symmetric matrix better than
    // COLAMD's A^T A ordering (bench/param_bench.cpp, param/solver/*).
    Eigen::SparseLU<Eigen::SparseMatrix<double>, SymmetricAmdOrdering> solver;
    solver.compute(system.matrix);
    out.factor_seconds = seconds_since(start);
    if (solver.info() != Eigen::Success) {
      return diag.fail(Status::kNotConverged,
                       "mean-value map: sparse LU of the %zu x %zu system failed", out.interior,
                       out.interior);
    }
    start = std::chrono::steady_clock::now();
    x = solver.solve(system.rhs);
    out.solve_seconds = seconds_since(start);
    out.solver = "sparse LU (Eigen SparseLU, AMD ordering)";
  }
  const Eigen::Matrix<double, Eigen::Dynamic, 2> r = system.matrix * x - system.rhs;
  const double scale = std::max(system.rhs.cwiseAbs().maxCoeff(), 1e-300);
  out.residual = r.cwiseAbs().maxCoeff() / scale;
  if (!std::isfinite(out.residual) || out.residual > 1e-8) {
    return diag.fail(Status::kNotConverged,
                     "mean-value map: relative residual %g after the %s (%zu unknowns)",
                     out.residual, out.solver, out.interior);
  }
  for (size_t row = 0; row < out.interior; ++row) {
    const uint32_t v = system.interior_vertex[row];
    (*uv)[2 * size_t{v}] = x(static_cast<Eigen::Index>(row), 0);
    (*uv)[2 * size_t{v} + 1] = x(static_cast<Eigen::Index>(row), 1);
  }
  return Status::kOk;
}

}  // namespace ssm::param
