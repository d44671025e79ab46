// Checks and measures of a parameterization (orientation, distortion) and point location in uv.
#include <algorithm>
#include <cmath>

#include "param/parameterization.h"

namespace ssm::param {
namespace {

double signed_area(const double* a, const double* b, const double* c) {
  return 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
}

double percentile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0;
  const auto index = static_cast<size_t>(q * static_cast<double>(sorted.size() - 1) + 0.5);
  return sorted[std::min(index, sorted.size() - 1)];
}

}  // namespace

OrientationCheck check_orientation(const DiscPatch& patch, std::span<const double> uv) {
  OrientationCheck check;
  if (uv.size() != patch.positions.size() / 3 * 2) {  // wrong sizes: nothing can be trusted
    check.flipped = patch.triangles.size() / 3;
    check.min_signed_area = std::nan("");
    return check;
  }
  bool first = true;
  for (size_t f = 0; f + 2 < patch.triangles.size(); f += 3) {
    const double area =
        signed_area(&uv[2 * size_t{patch.triangles[f]}], &uv[2 * size_t{patch.triangles[f + 1]}],
                    &uv[2 * size_t{patch.triangles[f + 2]}]);
    if (!(area > 0)) ++check.flipped;  // NaN counts as flipped
    if (first || area < check.min_signed_area || std::isnan(area)) check.min_signed_area = area;
    first = false;
  }
  return check;
}

Distortion measure_distortion(const DiscPatch& patch, std::span<const double> uv) {
  Distortion result;
  const size_t faces = patch.triangles.size() / 3;
  if (uv.size() != patch.positions.size() / 3 * 2) {
    result.degenerate = faces;
    return result;
  }
  std::vector<double> area3(faces), area2(faces), conformal(faces);
  std::vector<char> usable(faces, 0);
  double total3 = 0, total2 = 0;
  for (size_t f = 0; f < faces; ++f) {
    const uint32_t* t = &patch.triangles[3 * f];
    const double* p0 = &patch.positions[3 * size_t{t[0]}];
    const double* p1 = &patch.positions[3 * size_t{t[1]}];
    const double* p2 = &patch.positions[3 * size_t{t[2]}];
    const double e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]};
    const double e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
    // The 3D triangle in its own orthonormal 2D frame: e1 along x.
    const double l1 = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
    const double along = l1 > 0 ? (e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2]) / l1 : 0;
    const double e2sq = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2];
    const double across = std::sqrt(std::max(0.0, e2sq - along * along));
    area3[f] = 0.5 * l1 * across;
    const double* q0 = &uv[2 * size_t{t[0]}];
    const double* q1 = &uv[2 * size_t{t[1]}];
    const double* q2 = &uv[2 * size_t{t[2]}];
    area2[f] = signed_area(q0, q1, q2);
    if (!(area3[f] > 0) || !(area2[f] > 0)) continue;
    // Jacobian J (uv -> 3D frame) from P = J Q, P = [[l1, along], [0, across]], Q = uv edges.
    const double qa = q1[0] - q0[0], qb = q2[0] - q0[0], qc = q1[1] - q0[1], qd = q2[1] - q0[1];
    const double det = qa * qd - qb * qc;
    const double ia = qd / det, ib = -qb / det, ic = -qc / det, id = qa / det;
    const double a = l1 * ia + along * ic, b = l1 * ib + along * id, c = across * ic,
                 d = across * id;
    // Singular values of a 2x2 matrix in closed form.
    const double e = 0.5 * (a + d), fh = 0.5 * (a - d), g = 0.5 * (c + b), h = 0.5 * (c - b);
    const double qv = std::hypot(e, h), rv = std::hypot(fh, g);
    const double s1 = qv + rv, s2 = std::abs(qv - rv);
    if (!(s2 > 0) || !std::isfinite(s1 / s2)) continue;
    conformal[f] = s1 / s2;
    usable[f] = 1;
    total3 += area3[f];
    total2 += area2[f];
  }
  std::vector<double> log_abs;
  log_abs.reserve(faces);
  double conformal_sum = 0;
  for (size_t f = 0; f < faces; ++f) {
    if (!usable[f]) continue;
    const double d = std::abs(std::log((area3[f] / total3) / (area2[f] / total2)));
    log_abs.push_back(d);
    result.area_log_mean_abs += d;
    result.area_log_max_abs = std::max(result.area_log_max_abs, d);
    conformal_sum += conformal[f];
    result.conformal_max = std::max(result.conformal_max, conformal[f]);
  }
  result.faces = log_abs.size();
  result.degenerate = faces - result.faces;
  if (result.faces > 0) {
    result.area_log_mean_abs /= static_cast<double>(result.faces);
    result.conformal_mean = conformal_sum / static_cast<double>(result.faces);
    std::sort(log_abs.begin(), log_abs.end());
    result.area_log_p50 = percentile(log_abs, 0.50);
    result.area_log_p90 = percentile(log_abs, 0.90);
    result.area_log_p99 = percentile(log_abs, 0.99);
  }
  return result;
}

Status UvLocator::build(std::span<const double> uv, std::span<const uint32_t> triangles,
                        Diagnostics& diag) {
  uv_.clear();
  triangles_.clear();
  cell_start_.clear();
  cell_faces_.clear();
  if (uv.size() % 2 != 0) {
    return diag.fail(Status::kInvalidArgument, "uv locator: %zu uv values, not 2 per vertex",
                     uv.size());
  }
  if (triangles.size() % 3 != 0 || triangles.empty()) {
    return diag.fail(Status::kInvalidArgument,
                     "uv locator: %zu triangle indices, need 3 per face and >= 1 face",
                     triangles.size());
  }
  const size_t vertices = uv.size() / 2;
  for (size_t i = 0; i < triangles.size(); ++i) {
    if (triangles[i] >= vertices) {
      return diag.fail(Status::kInvalidArgument,
                       "uv locator: face %zu uses vertex %u, but there are %zu uv points", i / 3,
                       triangles[i], vertices);
    }
    for (int k = 0; k < 2; ++k) {
      if (!std::isfinite(uv[2 * size_t{triangles[i]} + k])) {
        return diag.fail(Status::kNonFinite, "uv locator: uv of vertex %u is not finite",
                         triangles[i]);
      }
    }
  }
  uv_.assign(uv.begin(), uv.end());
  triangles_.assign(triangles.begin(), triangles.end());
  const size_t faces = triangles.size() / 3;

  double high[2];
  low_[0] = high[0] = uv_[2 * size_t{triangles_[0]}];
  low_[1] = high[1] = uv_[2 * size_t{triangles_[0]} + 1];
  for (uint32_t v : triangles_) {
    for (int k = 0; k < 2; ++k) {
      low_[k] = std::min(low_[k], uv_[2 * size_t{v} + k]);
      high[k] = std::max(high[k], uv_[2 * size_t{v} + k]);
    }
  }
  const double extent = std::max(high[0] - low_[0], high[1] - low_[1]);
  tolerance_ = 1e-9 * std::max(1.0, extent);
  for (int k = 0; k < 2; ++k) {
    low_[k] -= tolerance_;
    high[k] += tolerance_;
  }
  // About one face per cell, cells roughly square.
  const double width = high[0] - low_[0], height = high[1] - low_[1];
  const double per_side = std::sqrt(static_cast<double>(faces));
  const double aspect = std::sqrt(width / height);
  cells_[0] = static_cast<uint32_t>(std::clamp(per_side * aspect, 1.0, 4096.0));
  cells_[1] = static_cast<uint32_t>(std::clamp(per_side / aspect, 1.0, 4096.0));
  cell_size_[0] = width / cells_[0];
  cell_size_[1] = height / cells_[1];

  auto cell_range = [&](size_t f, uint32_t lo[2], uint32_t hi[2]) {
    for (int k = 0; k < 2; ++k) {
      double a = uv_[2 * size_t{triangles_[3 * f]} + k], b = a;
      for (int c = 1; c < 3; ++c) {
        a = std::min(a, uv_[2 * size_t{triangles_[3 * f + c]} + k]);
        b = std::max(b, uv_[2 * size_t{triangles_[3 * f + c]} + k]);
      }
      const double top = static_cast<double>(cells_[k] - 1);
      lo[k] = static_cast<uint32_t>(
          std::clamp(std::floor((a - tolerance_ - low_[k]) / cell_size_[k]), 0.0, top));
      hi[k] = static_cast<uint32_t>(
          std::clamp(std::floor((b + tolerance_ - low_[k]) / cell_size_[k]), 0.0, top));
    }
  };
  const size_t cell_count = size_t{cells_[0]} * cells_[1];
  cell_start_.assign(cell_count + 1, 0);
  uint32_t lo[2], hi[2];
  for (size_t f = 0; f < faces; ++f) {
    cell_range(f, lo, hi);
    for (uint32_t y = lo[1]; y <= hi[1]; ++y)
      for (uint32_t x = lo[0]; x <= hi[0]; ++x) ++cell_start_[size_t{y} * cells_[0] + x + 1];
  }
  for (size_t c = 0; c < cell_count; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_faces_.resize(cell_start_[cell_count]);
  std::vector<uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (size_t f = 0; f < faces; ++f) {
    cell_range(f, lo, hi);
    for (uint32_t y = lo[1]; y <= hi[1]; ++y)
      for (uint32_t x = lo[0]; x <= hi[0]; ++x)
        cell_faces_[fill[size_t{y} * cells_[0] + x]++] = static_cast<uint32_t>(f);
  }
  return Status::kOk;
}

bool UvLocator::locate(double u, double v, uint32_t* face, double bary[3]) const {
  if (triangles_.empty() || !std::isfinite(u) || !std::isfinite(v)) return false;
  const double gx = std::floor((u - low_[0]) / cell_size_[0]),
               gy = std::floor((v - low_[1]) / cell_size_[1]);
  if (gx < 0 || gy < 0 || gx >= cells_[0] || gy >= cells_[1]) return false;  // beyond the tolerance
  const size_t cell = static_cast<size_t>(gy) * cells_[0] + static_cast<size_t>(gx);
  double best_distance = tolerance_;
  bool found = false;
  for (uint32_t i = cell_start_[cell]; i < cell_start_[cell + 1]; ++i) {
    const uint32_t f = cell_faces_[i];
    const double* q[3] = {&uv_[2 * size_t{triangles_[3 * f]}],
                          &uv_[2 * size_t{triangles_[3 * f + 1]}],
                          &uv_[2 * size_t{triangles_[3 * f + 2]}]};
    const double det =
        (q[1][0] - q[0][0]) * (q[2][1] - q[0][1]) - (q[1][1] - q[0][1]) * (q[2][0] - q[0][0]);
    if (det > 0) {
      double w[3];
      for (int k = 0; k < 3; ++k) {
        const double* a = q[(k + 1) % 3];
        const double* b = q[(k + 2) % 3];
        w[k] = ((a[0] - u) * (b[1] - v) - (a[1] - v) * (b[0] - u)) / det;
      }
      if (w[0] >= 0 && w[1] >= 0 && w[2] >= 0) {
        *face = f;
        const double sum = w[0] + w[1] + w[2];
        for (int k = 0; k < 3; ++k) bary[k] = w[k] / sum;
        return true;
      }
    }
    // Not inside: the nearest point on the triangle's sides, kept if it is the closest so far.
    for (int k = 0; k < 3; ++k) {
      const double* a = q[k];
      const double* b = q[(k + 1) % 3];
      const double dx = b[0] - a[0], dy = b[1] - a[1];
      const double len2 = dx * dx + dy * dy;
      const double t =
          len2 > 0 ? std::clamp(((u - a[0]) * dx + (v - a[1]) * dy) / len2, 0.0, 1.0) : 0.0;
      const double distance = std::hypot(a[0] + t * dx - u, a[1] + t * dy - v);
      if (distance <= best_distance) {
        best_distance = distance;
        found = true;
        *face = f;
        bary[k] = 1 - t;
        bary[(k + 1) % 3] = t;
        bary[(k + 2) % 3] = 0;
      }
    }
  }
  return found;
}

}  // namespace ssm::param
