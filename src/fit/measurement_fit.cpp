#include "fit/measurement_fit.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string_view>
#include <iterator>

#include "core/result.h"

namespace ssm::fit {
namespace {

constexpr size_t kAlignment = 64;
// A flat scale prior is approximated by a log-scale SD of 10 (a factor e^10): it keeps the
// normal equations' diagonal positive for the Woodbury solve and pulls on nothing.
constexpr double kFlatLogScalePrecision = 1.0 / (10.0 * 10.0);
// A fixed scale: a precision so large that no step moves log s.
constexpr double kFixedLogScalePrecision = 1e16;
// The vertex is sought among the mean's vertices at least this fraction of its height high.
constexpr double kVertexCandidateFraction = 0.85;
// Candidates more than this many temperatures below the top weigh < e^-30 relative: left out of
// the smooth maximum's sums (a fixed rule, so the result stays bit-reproducible).
constexpr double kSoftmaxCutoff = 30;
// The solve's working set reaches this far (mm) below the softmax cutoff under the top.
constexpr double kWorkingWindowMm = 0.5;
// Relative changes of the objective below this are round-off.
constexpr double kRoundOff = 1e-14;
// The smooth maximum's temperatures (mm), solved in turn from the previous solution.
constexpr double kTemperaturesMm[] = {0.1, 0.01, 0.001};

size_t padded(size_t bytes) { return (bytes + kAlignment - 1) / kAlignment * kAlignment + kAlignment; }

template <typename T>
T* take(Arena& arena, size_t count) {
  return static_cast<T*>(arena.allocate(std::max<size_t>(count, 1) * sizeof(T), kAlignment));
}

void sub(const double a[3], const double b[3], double out[3]) {
  for (int c = 0; c < 3; ++c) out[c] = a[c] - b[c];
}
double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
void cross(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}
double norm(const double a[3]) { return std::sqrt(dot(a, a)); }

// Inverse of a symmetric positive definite 3x3 matrix (row-major); false if singular.
bool invert3(const double m[9], double out[9]) {
  const double c00 = m[4] * m[8] - m[5] * m[7];
  const double c01 = m[5] * m[6] - m[3] * m[8];
  const double c02 = m[3] * m[7] - m[4] * m[6];
  const double det = m[0] * c00 + m[1] * c01 + m[2] * c02;
  if (!(std::fabs(det) > 1e-300)) return false;
  const double inv = 1.0 / det;
  out[0] = c00 * inv;
  out[1] = (m[2] * m[7] - m[1] * m[8]) * inv;
  out[2] = (m[1] * m[5] - m[2] * m[4]) * inv;
  out[3] = c01 * inv;
  out[4] = (m[0] * m[8] - m[2] * m[6]) * inv;
  out[5] = (m[2] * m[3] - m[0] * m[5]) * inv;
  out[6] = c02 * inv;
  out[7] = (m[1] * m[6] - m[0] * m[7]) * inv;
  out[8] = (m[0] * m[4] - m[1] * m[3]) * inv;
  return true;
}

// (I + A D^-1 A^T)^-1 for the 3 x (d+1) rows A and the diagonal D: the small matrix of the
// Woodbury identity. False if singular.
bool woodbury_inner_inverse(const double* rows, const double* diagonal, uint32_t d,
                            double out[9]) {
  double inner[9];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      double value = i == j ? 1.0 : 0.0;
      for (uint32_t k = 0; k <= d; ++k) {
        value += rows[i * (d + 1) + k] * rows[j * (d + 1) + k] / diagonal[k];
      }
      inner[3 * i + j] = value;
    }
  }
  return invert3(inner, out);
}

// Solves a x = rhs for the symmetric positive definite n x n matrix a (row-major, overwritten by
// its Cholesky factor). False if a is not positive definite to round-off.
bool cholesky_solve(double* a, uint32_t n, const double* rhs, double* x) {
  for (uint32_t j = 0; j < n; ++j) {
    double pivot = a[j * n + j];
    for (uint32_t k = 0; k < j; ++k) pivot -= a[j * n + k] * a[j * n + k];
    if (!(pivot > 0)) return false;
    const double root = std::sqrt(pivot);
    a[j * n + j] = root;
    for (uint32_t i = j + 1; i < n; ++i) {
      double value = a[i * n + j];
      for (uint32_t k = 0; k < j; ++k) value -= a[i * n + k] * a[j * n + k];
      a[i * n + j] = value / root;
    }
  }
  for (uint32_t i = 0; i < n; ++i) {  // L y = rhs
    double value = rhs[i];
    for (uint32_t k = 0; k < i; ++k) value -= a[i * n + k] * x[k];
    x[i] = value / a[i * n + i];
  }
  for (uint32_t i = n; i-- > 0;) {  // L^T x = y
    double value = x[i];
    for (uint32_t k = i + 1; k < n; ++k) value -= a[k * n + i] * x[k];
    x[i] = value / a[i * n + i];
  }
  return true;
}

}  // namespace

const char* measurement_name(int measurement) {
  switch (measurement) {
    case kPorionWidth: return "porion_width";
    case kNasionOcciput: return "nasion_occiput";
    case kVertexHeight: return "vertex_height";
    default: return "unknown";
  }
}

const char* contact_name(int contact) {
  switch (contact) {
    case kPorionLeft: return "porion_left";
    case kPorionRight: return "porion_right";
    case kNasion: return "nasion";
    case kOcciput: return "occiput";
    case kVertex: return "vertex";
    default: return "unknown";
  }
}

bool MeasurementFitter::find_landmarks(const model::ModelView& view, LandmarkTerm terms[4],
                                       const char** missing) {
  const char* names[4] = {kLandmarkPorionLeft, kLandmarkPorionRight, kLandmarkNasion,
                          kLandmarkOcciput};
  for (int l = 0; l < 4; ++l) {
    const model::LandmarkRecord* found = nullptr;
    for (const auto& record : view.landmarks) {
      if (view.string(record.name_offset, record.name_length) == std::string_view(names[l])) {
        found = &record;
      }
    }
    if (found == nullptr) {
      *missing = names[l];
      return false;
    }
    if (found->kind == static_cast<uint32_t>(model::LandmarkKind::kVertex)) {
      terms[l] = LandmarkTerm{{found->element, 0, 0}, {1, 0, 0}};
    } else {
      const uint32_t* t = &view.triangles[3 * size_t{found->element}];
      terms[l] = LandmarkTerm{{t[0], t[1], t[2]},
                              {found->barycentric[0], found->barycentric[1],
                               found->barycentric[2]}};
    }
  }
  return true;
}

namespace {

void mean_landmark(const model::ModelView& view, const double weight[3], const uint32_t vertex[3],
                   double out[3]) {
  for (int c = 0; c < 3; ++c) {
    out[c] = 0;
    for (int j = 0; j < 3; ++j) out[c] += weight[j] * view.mean[3 * size_t{vertex[j]} + c];
  }
}

}  // namespace

// On the mean: up oriented so that the skull cap lies on its positive side, and the vertices
// at least kVertexCandidateFraction of the top height high. Returns their count (0: degenerate
// frame); writes their ids to `out` when it is not null.
size_t MeasurementFitter::count_candidates(const model::ModelView& view,
                                           const LandmarkTerm terms[4], double* up_sign,
                                           uint32_t* out) {
  double p[4][3];
  for (int l = 0; l < 4; ++l) mean_landmark(view, terms[l].weight, terms[l].vertex, p[l]);
  double e[3], f[3], origin[3], normal[3], nl[3];
  sub(p[0], p[1], e);
  for (int c = 0; c < 3; ++c) origin[c] = 0.5 * (p[0][c] + p[1][c]);
  sub(p[2], origin, f);
  cross(e, f, normal);
  sub(p[2], p[3], nl);
  const double normal_length = norm(normal);
  if (!(norm(e) > 0) || !(norm(nl) > 0) || !(normal_length > 1e-9 * norm(e) * norm(f))) {
    return 0;
  }
  const uint32_t m = view.point_count;
  double highest = -INFINITY, lowest = INFINITY;
  for (uint32_t v = 0; v < m; ++v) {
    double q[3];
    for (int c = 0; c < 3; ++c) q[c] = view.mean[3 * size_t{v} + c] - origin[c];
    const double h = dot(q, normal) / normal_length;
    highest = std::max(highest, h);
    lowest = std::min(lowest, h);
  }
  *up_sign = highest >= -lowest ? 1.0 : -1.0;
  const double top = *up_sign > 0 ? highest : -lowest;
  size_t count = 0;
  for (uint32_t v = 0; v < m; ++v) {
    double q[3];
    for (int c = 0; c < 3; ++c) q[c] = view.mean[3 * size_t{v} + c] - origin[c];
    if (*up_sign * dot(q, normal) / normal_length >= kVertexCandidateFraction * top) {
      if (out != nullptr) out[count] = v;
      ++count;
    }
  }
  return count;
}

size_t MeasurementFitter::workspace_bytes(const model::ModelView& view) {
  const size_t d = view.mode_count;
  const size_t m = view.point_count;
  LandmarkTerm terms[4];
  const char* missing = nullptr;
  double up_sign = 1;
  // A model without the landmarks (or without a head frame) gets no workspace: init() refuses
  // it before taking any.
  if (d == 0 || !find_landmarks(view, terms, &missing)) return 0;
  const size_t candidates = count_candidates(view, terms, &up_sign, nullptr);
  if (candidates == 0) return 0;
  return 4 * padded((d + 1) * sizeof(double)) + 2 * padded(3 * (d + 1) * sizeof(double)) +
         padded(12 * d * sizeof(double)) + padded(candidates * sizeof(uint32_t)) +
         padded(3 * candidates * sizeof(float)) + padded(3 * candidates * d * sizeof(float)) +
         padded(m * sizeof(float)) + padded(12 * m * sizeof(float)) +
         2 * padded(d * sizeof(float)) + padded(3 * candidates * sizeof(double)) +
         padded(candidates * sizeof(double)) + padded(3 * d * sizeof(double)) +
         padded(d * sizeof(double)) + padded((d + 1) * (d + 1) * sizeof(double)) +
         padded((d + 1) * sizeof(double)) + padded(d * d * sizeof(double)) +
         padded(6 * d * sizeof(double)) + padded(candidates * sizeof(uint32_t));
}

void MeasurementFitter::evaluate(const double* b, double temperature, double g[3],
                                 double* jacobian, size_t* highest, double* curvature) const {
  const uint32_t d = mode_count_;
  double p[4][3];
  for (int l = 0; l < 4; ++l) {
    for (int c = 0; c < 3; ++c) {
      const double* row = landmark_jacobian_ + (3 * l + c) * size_t{d};
      double value = landmark_mean_[3 * l + c];
      for (uint32_t k = 0; k < d; ++k) value += row[k] * b[k];
      p[l][c] = value;
    }
  }
  const double* left = p[0];
  const double* right = p[1];
  const double* nasion = p[2];
  const double* occiput = p[3];

  double e[3], f[3], origin[3], width_dir[3], length_dir[3], nl[3], normal[3], up[3];
  sub(left, right, e);
  for (int c = 0; c < 3; ++c) origin[c] = 0.5 * (left[c] + right[c]);
  sub(nasion, origin, f);
  g[kPorionWidth] = norm(e);
  for (int c = 0; c < 3; ++c) width_dir[c] = e[c] / g[kPorionWidth];
  sub(nasion, occiput, nl);
  g[kNasionOcciput] = norm(nl);
  for (int c = 0; c < 3; ++c) length_dir[c] = nl[c] / g[kNasionOcciput];
  cross(e, f, normal);
  const double normal_length = norm(normal);
  for (int c = 0; c < 3; ++c) up[c] = up_sign_ * normal[c] / normal_length;

  // Every candidate's position relative to o and its height along up; the highest one.
  // The candidates scanned: all, or the working set the solve keeps (see solve()).
  const size_t count = scan_all_ ? candidates_.size() : working_count_;
  double best = -INFINITY;
  size_t best_index = 0;
  for (size_t j = 0; j < count; ++j) {
    const size_t i = scan_all_ ? j : working_[j];
    const float* rows = candidate_modes_ + 3 * d * i;
    double* q = candidate_offset_ + 3 * i;
    for (int c = 0; c < 3; ++c) {
      const float* row = rows + c * size_t{d};
      double value = candidate_mean_[3 * i + c];
      for (uint32_t k = 0; k < d; ++k) value += row[k] * b[k];
      q[c] = value - origin[c];
    }
    const double h = dot(q, up);
    candidate_height_[i] = h;
    if (h > best) {
      best = h;
      best_index = i;
    }
  }
  if (highest != nullptr) *highest = best_index;
  // The vertex point whose height is g_3 and whose motion gives its Jacobian: the highest
  // candidate (exact maximum), or the softmax-weighted mean of the candidates for the smooth
  // maximum tau log sum_v exp(h_v / tau), whose gradient is sum_v softmax_v grad h_v (and
  // grad h_v is linear in the candidate's position and mode rows, so the weighted mean of
  // positions and rows gives it exactly).
  double vertex_q[3];
  double* vertex_rows = weighted_rows_;  // 3 x d
  double sum = 0;  // of the softmax's exponentials
  if (!(temperature > 0)) {
    g[kVertexHeight] = best;
    std::memcpy(vertex_q, candidate_offset_ + 3 * best_index, sizeof vertex_q);
    if (jacobian == nullptr) return;
    const float* rows = candidate_modes_ + 3 * d * best_index;
    for (size_t k = 0; k < 3 * size_t{d}; ++k) vertex_rows[k] = rows[k];
  } else {
    for (size_t j = 0; j < count; ++j) {
      const size_t i = scan_all_ ? j : working_[j];
      const double z = (candidate_height_[i] - best) / temperature;
      if (z > -kSoftmaxCutoff) sum += std::exp(z);
    }
    g[kVertexHeight] = best + temperature * std::log(sum);
    if (jacobian == nullptr) return;
    for (int c = 0; c < 3; ++c) vertex_q[c] = 0;
    for (size_t k = 0; k < 3 * size_t{d}; ++k) vertex_rows[k] = 0;
    for (size_t j = 0; j < count; ++j) {
      const size_t i = scan_all_ ? j : working_[j];
      const double z = (candidate_height_[i] - best) / temperature;
      if (!(z > -kSoftmaxCutoff)) continue;
      const double weight = std::exp(z) / sum;
      const double* q = candidate_offset_ + 3 * i;
      for (int c = 0; c < 3; ++c) vertex_q[c] += weight * q[c];
      const float* rows = candidate_modes_ + 3 * d * i;
      for (size_t k = 0; k < 3 * size_t{d}; ++k) vertex_rows[k] += weight * rows[k];
    }
  }

  const double* jl = landmark_jacobian_;  // 3 x d each, row-major
  const double* jr = landmark_jacobian_ + 3 * size_t{d};
  const double* jn = landmark_jacobian_ + 6 * size_t{d};
  const double* jo = landmark_jacobian_ + 9 * size_t{d};
  const double* jv = vertex_rows;
  // Height: d/db [(x_v - o) . up] = up . (dx_v - do) + w . (de x f + e x df), where
  // w = sign (q - (q.n)n) / |e x f| and n = unit(e x f); the triple products are rearranged
  // as de . (f x w) + df . (w x e).
  double unit_normal[3], w[3], fw[3], we[3];
  for (int c = 0; c < 3; ++c) unit_normal[c] = normal[c] / normal_length;
  const double along = dot(vertex_q, unit_normal);
  for (int c = 0; c < 3; ++c) w[c] = up_sign_ * (vertex_q[c] - along * unit_normal[c]) / normal_length;
  cross(f, w, fw);
  cross(w, e, we);
  for (uint32_t k = 0; k < d; ++k) {
    double de[3], dorigin[3], df[3], dv[3], dlen[3];
    for (int c = 0; c < 3; ++c) {
      de[c] = jl[c * d + k] - jr[c * d + k];
      dorigin[c] = 0.5 * (jl[c * d + k] + jr[c * d + k]);
      df[c] = jn[c * d + k] - dorigin[c];
      dv[c] = jv[c * d + k] - dorigin[c];
      dlen[c] = jn[c * d + k] - jo[c * d + k];
    }
    jacobian[0 * d + k] = dot(width_dir, de);
    jacobian[1 * d + k] = dot(length_dir, dlen);
    jacobian[2 * d + k] = dot(up, dv) + dot(de, fw) + dot(df, we);
  }

  // The smooth maximum's own curvature, (1/tau) sum_v softmax_v (grad h_v - grad g_3)
  // (grad h_v - grad g_3)^T, into `curvature` (d x d, row-major). It is what makes the small
  // temperatures solvable: without it, Gauss-Newton sees g_3 as linear and overshoots the
  // crease between two candidates.
  if (curvature == nullptr) return;
  std::fill(curvature, curvature + size_t{d} * d, 0.0);
  if (!(temperature > 0)) return;
  // Weights below this add nothing a Newton step notices.
  constexpr double kNegligibleWeight = 1e-9;
  // grad h_v - grad g_3 = up . (P_v - P_mean) + de . (f x dw) + df . (dw x e), dw = w_v - w_mean:
  // the common rows de, df per mode first (6 x d).
  double* common = frame_rows_;
  for (uint32_t k = 0; k < d; ++k) {
    for (int c = 0; c < 3; ++c) {
      const double dorigin = 0.5 * (jl[c * d + k] + jr[c * d + k]);
      common[6 * k + c] = jl[c * d + k] - jr[c * d + k];
      common[6 * k + 3 + c] = jn[c * d + k] - dorigin;
    }
  }
  double* u = height_row_;  // d
  for (size_t j = 0; j < count; ++j) {
    const size_t i = scan_all_ ? j : working_[j];
    const double z = (candidate_height_[i] - best) / temperature;
    if (!(z > -kSoftmaxCutoff)) continue;
    const double weight = std::exp(z) / sum;
    if (!(weight > kNegligibleWeight)) continue;
    const double* q = candidate_offset_ + 3 * i;
    const double along_i = dot(q, unit_normal);
    double dw[3], fdw[3], dwe[3];
    for (int c = 0; c < 3; ++c) {
      dw[c] = up_sign_ * (q[c] - along_i * unit_normal[c]) / normal_length - w[c];
    }
    cross(f, dw, fdw);
    cross(dw, e, dwe);
    const float* rows = candidate_modes_ + 3 * d * i;
    for (uint32_t k = 0; k < d; ++k) {
      double value = dot(common + 6 * k, fdw) + dot(common + 6 * k + 3, dwe);
      for (int c = 0; c < 3; ++c) value += up[c] * (rows[c * d + k] - jv[c * d + k]);
      u[k] = value;
    }
    const double coefficient = weight / temperature;
    for (uint32_t k = 0; k < d; ++k) {
      double* row = curvature + k * size_t{d};
      const double uk = coefficient * u[k];
      for (uint32_t l = 0; l < d; ++l) row[l] += uk * u[l];
    }
  }
}

Status MeasurementFitter::init(const model::ModelView& view, Arena& arena, Diagnostics& diag) {
  mode_count_ = 0;
  solved_ = false;
  view_ = view;
  const uint32_t d = view.mode_count;
  const uint32_t m = view.point_count;
  if (d == 0 || m == 0) {
    return diag.fail(Status::kInvalidArgument, "measurement fit: the model has no modes");
  }
  LandmarkTerm terms[4];
  const char* missing = nullptr;
  if (!find_landmarks(view, terms, &missing)) {
    return diag.fail(Status::kNotFound,
                     "measurement fit: the model has no landmark '%s' (needed: porion_left, "
                     "porion_right, nasion, occiput)", missing);
  }
  const size_t count = count_candidates(view, terms, &up_sign_, nullptr);
  if (count == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "measurement fit: the model's porions coincide or lie in line with the "
                     "nasion, or nasion and occiput coincide: no head frame");
  }

  b_ = take<double>(arena, d + 1);
  trial_ = take<double>(arena, d + 1);
  gradient_ = take<double>(arena, d + 1);
  diagonal_ = take<double>(arena, d + 1);
  jacobian_ = take<double>(arena, 3 * (d + 1));
  gain_ = take<double>(arena, 3 * (d + 1));
  landmark_jacobian_ = take<double>(arena, 12 * size_t{d});
  uint32_t* candidates = take<uint32_t>(arena, count);
  float* candidate_mean = take<float>(arena, 3 * count);
  float* candidate_modes = take<float>(arena, 3 * count * d);
  float* prior_variance = take<float>(arena, m);
  posterior_scratch_ = take<float>(arena, 12 * size_t{m});
  float_vector_[0] = take<float>(arena, d);
  float_vector_[1] = take<float>(arena, d);
  candidate_offset_ = take<double>(arena, 3 * count);
  candidate_height_ = take<double>(arena, count);
  weighted_rows_ = take<double>(arena, 3 * size_t{d});
  height_row_ = take<double>(arena, d);
  hessian_ = take<double>(arena, size_t{d + 1} * (d + 1));
  step_ = take<double>(arena, d + 1);
  curvature_ = take<double>(arena, size_t{d} * d);
  frame_rows_ = take<double>(arena, 6 * size_t{d});
  working_ = take<uint32_t>(arena, count);
  if (working_ == nullptr || curvature_ == nullptr || frame_rows_ == nullptr || height_row_ == nullptr || hessian_ == nullptr || step_ == nullptr ||
      candidate_offset_ == nullptr || candidate_height_ == nullptr || weighted_rows_ == nullptr ||
      b_ == nullptr || trial_ == nullptr || gradient_ == nullptr || diagonal_ == nullptr ||
      jacobian_ == nullptr || gain_ == nullptr || landmark_jacobian_ == nullptr ||
      candidates == nullptr || candidate_mean == nullptr || candidate_modes == nullptr ||
      prior_variance == nullptr || posterior_scratch_ == nullptr || float_vector_[0] == nullptr ||
      float_vector_[1] == nullptr) {
    return diag.fail(Status::kOutOfMemory, "measurement fit: the arena cannot hold the %zu-byte "
                     "workspace", workspace_bytes(view));
  }
  count_candidates(view, terms, &up_sign_, candidates);

  const size_t m3 = 3 * size_t{m};
  for (int l = 0; l < 4; ++l) {
    mean_landmark(view, terms[l].weight, terms[l].vertex, landmark_mean_ + 3 * l);
    for (int c = 0; c < 3; ++c) {
      double* row = landmark_jacobian_ + (3 * l + c) * size_t{d};
      for (uint32_t k = 0; k < d; ++k) {
        double value = 0;
        for (int j = 0; j < 3; ++j) {
          value += terms[l].weight[j] * view.modes[k * m3 + 3 * size_t{terms[l].vertex[j]} + c];
        }
        row[k] = value;
      }
    }
  }
  for (size_t i = 0; i < count; ++i) {
    const size_t base = 3 * size_t{candidates[i]};
    for (int c = 0; c < 3; ++c) {
      candidate_mean[3 * i + c] = view.mean[base + c];
      for (uint32_t k = 0; k < d; ++k) {
        candidate_modes[(3 * i + c) * d + k] = view.modes[k * m3 + base + c];
      }
    }
  }
  for (uint32_t v = 0; v < m; ++v) prior_variance[v] = 0;
  for (uint32_t k = 0; k < d; ++k) {
    const float lambda = view.variances[k];
    const float* mode = view.modes.data() + k * m3;
    for (uint32_t v = 0; v < m; ++v) {
      const float* x = mode + 3 * size_t{v};
      prior_variance[v] += lambda * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    }
  }
  candidates_ = std::span<const uint32_t>(candidates, count);
  candidate_mean_ = candidate_mean;
  candidate_modes_ = candidate_modes;
  prior_variance_ = prior_variance;
  mode_count_ = d;
  return Status::kOk;
}

namespace {

// Every option by name: finite and in its range (a NaN tolerance is a caller's bug, not an
// endless fit; the ranges are MeasurementOptions' comments).
Status check_measurement_options(const MeasurementOptions& o, Diagnostics& diag) {
  for (int c = 0; c < kContactCount; ++c) {
    const double t = o.soft_tissue_mm[c];
    if (!(t >= 0 && t < kMaxSoftTissueMm)) {
      return diag.fail(Status::kInvalidArgument,
                       "measurement fit: option soft_tissue_mm[%d] (%s) is %g mm (must be finite "
                       "and in [0, %g) mm)",
                       c, contact_name(c), t, kMaxSoftTissueMm);
    }
  }
  struct Field {
    const char* name;
    double value;
    double low;   // value > low, or >= low when inclusive
    bool inclusive;
    double high;  // value <= high
  };
  const Field fields[] = {
      {"measurement_sd_mm", o.measurement_sd_mm, 0, false, 100},
      {"log_scale_sd", o.log_scale_sd, 0, true, 10},
      {"tolerance", o.tolerance, 0, true, 0.5},
      {"max_residual_mm", o.max_residual_mm, 0, false, 1e3},
      {"max_mahalanobis", o.max_mahalanobis, 0, false, 1e3},
  };
  for (const Field& f : fields) {
    const bool above = f.inclusive ? f.value >= f.low : f.value > f.low;
    if (!(above && f.value <= f.high)) {
      return diag.fail(Status::kInvalidArgument,
                       "measurement fit: option %s is %g (must be finite and in %c%g, %g])",
                       f.name, f.value, f.inclusive ? '[' : '(', f.low, f.high);
    }
  }
  for (int i = 0; i < kMeasurementCount; ++i) {
    if (!(o.min_mm[i] >= 0 && o.min_mm[i] < o.max_mm[i] && o.max_mm[i] <= 1e4)) {
      return diag.fail(Status::kInvalidArgument,
                       "measurement fit: options min_mm[%d] and max_mm[%d] (%s) are %g and %g mm "
                       "(must be finite with 0 <= min < max <= 1e4)",
                       i, i, measurement_name(i), o.min_mm[i], o.max_mm[i]);
    }
  }
  if (o.max_iterations == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "measurement fit: option max_iterations is 0 (must be >= 1)");
  }
  return Status::kOk;
}

}  // namespace

Status MeasurementFitter::solve(const double skin_mm[kMeasurementCount],
                                const MeasurementOptions& options, std::span<float> weights,
                                MeasurementFitReport* report, Diagnostics& diag) {
  solved_ = false;
  if (!ready()) {
    return diag.fail(Status::kInvalidArgument, "measurement fit: not initialised");
  }
  const uint32_t d = mode_count_;
  if (skin_mm == nullptr) {
    return diag.fail(Status::kNullArgument, "measurement fit: measurements are NULL");
  }
  if (weights.size() < d) {
    return diag.fail(Status::kBufferTooSmall, "measurement fit: room for %zu weights, the model "
                     "has %u modes", weights.size(), d);
  }
  SSM_TRY(check_measurement_options(options, diag));
  MeasurementFitReport out;
  const int contacts[3][2] = {{kPorionLeft, kPorionRight}, {kNasion, kOcciput}, {kVertex, -1}};
  for (int i = 0; i < kMeasurementCount; ++i) {
    const double value = skin_mm[i];
    if (!std::isfinite(value)) {
      return diag.fail(Status::kNonFinite, "measurement fit: %s is not a finite number",
                       measurement_name(i));
    }
    if (!(value >= options.min_mm[i] && value <= options.max_mm[i])) {
      return diag.fail(Status::kImplausible,
                       "measurement fit: %s = %g mm is outside the accepted range %g..%g mm",
                       measurement_name(i), value, options.min_mm[i], options.max_mm[i]);
    }
    double tissue = 0;
    for (int end : contacts[i]) {
      if (end < 0) continue;
      tissue += options.soft_tissue_mm[end];  // checked by check_measurement_options
    }
    out.skin_mm[i] = value;
    out.bone_mm[i] = value - tissue;
    if (!(out.bone_mm[i] > 0.25 * value)) {
      return diag.fail(Status::kImplausible,
                       "measurement fit: %s = %g mm leaves %g mm of bone after %g mm of soft "
                       "tissue", measurement_name(i), value, out.bone_mm[i], tissue);
    }
  }

  const double sigma = options.measurement_sd_mm;
  const double scale_precision =
      !options.estimate_scale ? kFixedLogScalePrecision
      : options.log_scale_sd > 0 ? 1.0 / (options.log_scale_sd * options.log_scale_sd)
                                 : kFlatLogScalePrecision;
  const double* target = out.bone_mm;

  // Objective at (b, t) with the vertex height at `temperature` (0: the exact maximum):
  // measurement misfit + Mahalanobis prior + scale prior.
  auto objective = [&](const double* x, double temperature) {
    double g[3];
    evaluate(x, temperature, g, nullptr, nullptr);
    const double s = std::exp(x[d]);
    double value = 0;
    for (int i = 0; i < 3; ++i) value += (s * g[i] - target[i]) * (s * g[i] - target[i]);
    value /= sigma * sigma;
    for (uint32_t k = 0; k < d; ++k) value += x[k] * x[k] / view_.variances[k];
    return value + scale_precision * x[d] * x[d];
  };

  // Start at the mean shape with the least-squares scale.
  std::fill(b_, b_ + d + 1, 0.0);
  scan_all_ = true;
  {
    double g[3];
    evaluate(b_, 0, g, nullptr, nullptr);
    if (options.estimate_scale) b_[d] = std::log(dot(g, target) / dot(g, g));
  }
  // The vertex height is a maximum over vertices: piecewise smooth, with a crease wherever two
  // candidates are equally high. Where the template comes out too tall (r_3 > 0) the optimum
  // sits on such a crease, neighbouring vertices tied. The old solve held one vertex fixed,
  // converged, and switched to the highest: on a crease it cycled between the two neighbours
  // (instrumented on 104.1 / 117.3 / 102.1 mm: vertices 7824 and 7825 alternated 16 times,
  // each pass leaving the other 0.25-1 um higher, until the 200 iterations ran out). So the
  // height is the smooth maximum tau log sum_v exp(h_v / tau), solved at falling temperatures
  // (each from the previous solution) down to 1 um, with its own curvature in the normal
  // matrix; the report measures the exact maximum.
  uint32_t iteration = 0;
  bool converged = false;
  for (double temperature : kTemperaturesMm) {
    // The iterations scan a working set: the candidates within kWorkingWindowMm + the softmax
    // cutoff of the top at a full scan. After the level has settled, a full scan checks that
    // no other candidate has come within the cutoff (it would carry weight); if one has, the
    // set is rebuilt there and the level goes on.
    const double relevant = kSoftmaxCutoff * temperature;
    auto rebuild_working_set = [&] {
      scan_all_ = true;
      double g[3];
      size_t top = 0;
      evaluate(b_, 0, g, nullptr, &top);
      const double floor = candidate_height_[top] - relevant - kWorkingWindowMm;
      working_count_ = 0;
      for (size_t i = 0; i < candidates_.size(); ++i) {
        if (candidate_height_[i] >= floor) working_[working_count_++] = static_cast<uint32_t>(i);
      }
      scan_all_ = false;
    };
    rebuild_working_set();
    double current = objective(b_, temperature);
    double damping = 1e-3;
    bool settled = false;
    for (; iteration < options.max_iterations && !settled; ++iteration) {
      double g[3];
      // dg/db, 3 x d (the first 3d doubles), and the smooth maximum's curvature.
      evaluate(b_, temperature, g, jacobian_, nullptr, curvature_);
      const double s = std::exp(b_[d]);
      // Residual rows A (3 x (d+1)) over (b, log s), spread in place from the back.
      double residual[3];
      for (int i = 0; i < 3; ++i) residual[i] = (s * g[i] - target[i]) / sigma;
      for (int i = 2; i >= 0; --i) {
        for (uint32_t k = d; k-- > 0;) jacobian_[i * (d + 1) + k] = s * jacobian_[i * d + k] / sigma;
      }
      for (int i = 0; i < 3; ++i) jacobian_[i * (d + 1) + d] = s * g[i] / sigma;
      // Gradient (half of it) and the damped normal matrix D (1 + damping) + A^T A, plus the
      // smooth maximum's curvature where the vertex height is too large (r_3 > 0: there the
      // objective is convex in g_3, and the term keeps the matrix positive definite).
      const uint32_t n = d + 1;
      for (uint32_t k = 0; k <= d; ++k) {
        double value = k < d ? b_[k] / view_.variances[k] : scale_precision * b_[d];
        for (int i = 0; i < 3; ++i) value += jacobian_[i * (d + 1) + k] * residual[i];
        gradient_[k] = value;
        const double prior = k < d ? 1.0 / view_.variances[k] : scale_precision;
        for (uint32_t l = 0; l <= d; ++l) {
          double entry = l == k ? prior * (1 + damping) : 0.0;
          for (int i = 0; i < 3; ++i) entry += jacobian_[i * n + k] * jacobian_[i * n + l];
          hessian_[k * n + l] = entry;
        }
      }
      if (residual[kVertexHeight] > 0) {
        const double factor = residual[kVertexHeight] * s / sigma;
        for (uint32_t k = 0; k < d; ++k) {
          for (uint32_t l = 0; l < d; ++l) hessian_[k * n + l] += factor * curvature_[k * d + l];
        }
      }
      if (!cholesky_solve(hessian_, n, gradient_, step_)) {
        return diag.fail(Status::kNotConverged, "measurement fit: singular normal equations");
      }
      for (uint32_t k = 0; k <= d; ++k) trial_[k] = b_[k] - step_[k];
      const double candidate = objective(trial_, temperature);
      // Stationary to the tolerance when the step's predicted decrease g . delta (a lower
      // bound of the Gauss-Newton model's, in objective units) is negligible. This, not the
      // damping, decides a rejected step: the old rule also asked for damping <= 1e-6, and a
      // fit that reached its minimum with the damping at 1e-6 + round-off (1e-3 x 0.1^3) had
      // every later step rejected at an ever larger damping until the iterations ran out.
      double predicted = 0;
      for (uint32_t k = 0; k <= d; ++k) predicted += gradient_[k] * step_[k];
      const double negligible = options.tolerance * current + kRoundOff * (1 + current);
      if (candidate < current) {
        const double decrease = current - candidate;
        std::memcpy(b_, trial_, (d + 1) * sizeof(double));
        settled = decrease <= negligible || predicted <= negligible;
        current = candidate;
        damping = std::max(damping * 0.1, 1e-9);
      } else {
        // No decrease: at the minimum to round-off, or the step was too long.
        settled = predicted <= negligible;
        damping *= 10;
      }
      if (settled) {
        scan_all_ = true;
        double g[3];
        size_t top = 0;
        evaluate(b_, 0, g, nullptr, &top);
        const double floor = candidate_height_[top] - relevant;
        size_t inside = 0, outside = 0;
        for (size_t i = 0; i < candidates_.size(); ++i) outside += candidate_height_[i] > floor;
        for (size_t j = 0; j < working_count_; ++j) inside += candidate_height_[working_[j]] > floor;
        scan_all_ = false;
        if (inside != outside) {
          rebuild_working_set();
          current = objective(b_, temperature);
          damping = 1e-3;
          settled = false;
        }
      }
    }
    converged = settled;
    if (!settled) break;  // out of iterations
  }
  scan_all_ = true;

  // Report, and the undamped posterior pieces for posterior_sd().
  double g[3];
  size_t highest = 0;
  evaluate(b_, kTemperaturesMm[std::size(kTemperaturesMm) - 1], g, jacobian_, nullptr);
  double g_exact[3];
  evaluate(b_, 0, g_exact, nullptr, &highest);
  out.vertex_id = candidates_[highest];
  const double s = std::exp(b_[d]);
  for (int i = 2; i >= 0; --i) {
    for (uint32_t k = d; k-- > 0;) jacobian_[i * (d + 1) + k] = s * jacobian_[i * d + k] / sigma;
  }
  for (int i = 0; i < 3; ++i) jacobian_[i * (d + 1) + d] = s * g[i] / sigma;
  for (uint32_t k = 0; k <= d; ++k) diagonal_[k] = k < d ? 1.0 / view_.variances[k] : scale_precision;
  if (!woodbury_inner_inverse(jacobian_, diagonal_, d, posterior_inner_)) {
    return diag.fail(Status::kNotConverged, "measurement fit: singular posterior");
  }
  for (uint32_t k = 0; k <= d; ++k) {
    for (int i = 0; i < 3; ++i) gain_[k * 3 + i] = jacobian_[i * (d + 1) + k] / diagonal_[k];
  }
  last_scale_ = s;
  out.scale = s;
  double mahalanobis = 0;
  for (uint32_t k = 0; k < d; ++k) mahalanobis += b_[k] * b_[k] / view_.variances[k];
  out.mahalanobis = std::sqrt(mahalanobis);
  out.iterations = iteration;
  out.converged = converged;
  double worst = 0;
  int worst_index = 0;
  for (int i = 0; i < 3; ++i) {
    out.fitted_mm[i] = s * g_exact[i];
    out.residual_mm[i] = out.fitted_mm[i] - target[i];
    if (std::fabs(out.residual_mm[i]) > worst) {
      worst = std::fabs(out.residual_mm[i]);
      worst_index = i;
    }
  }
  if (report != nullptr) *report = out;
  if (!std::isfinite(s) || !std::isfinite(g[0] + g[1] + g[2])) {
    return diag.fail(Status::kNotConverged, "measurement fit: the solve diverged");
  }
  if (worst > options.max_residual_mm) {
    return diag.fail(Status::kImplausible,
                     "measurement fit: no plausible shape has these measurements together: "
                     "%s comes out %.2f mm from its bone-level value %.2f mm (width %.1f, "
                     "length %.1f, height %.1f mm at the skin)",
                     measurement_name(worst_index), worst, target[worst_index], skin_mm[0],
                     skin_mm[1], skin_mm[2]);
  }
  if (out.mahalanobis > options.max_mahalanobis) {
    return diag.fail(Status::kImplausible,
                     "measurement fit: no plausible shape has these measurements together: the "
                     "closest is %.1f SD from the mean shape (limit %.1f; width %.1f, length "
                     "%.1f, height %.1f mm at the skin)",
                     out.mahalanobis, options.max_mahalanobis, skin_mm[0], skin_mm[1],
                     skin_mm[2]);
  }
  if (!converged) {
    return diag.fail(Status::kNotConverged,
                     "measurement fit: not converged after %u iterations", iteration);
  }
  for (uint32_t k = 0; k < d; ++k) weights[k] = static_cast<float>(b_[k]);
  solved_ = true;
  return Status::kOk;
}

Status MeasurementFitter::vertices(std::span<float> out, Diagnostics& diag) const {
  const size_t m3 = 3 * size_t{view_.point_count};
  if (!solved_) return diag.fail(Status::kInvalidArgument, "measurement fit: no solution yet");
  if (out.size() < m3) {
    return diag.fail(Status::kBufferTooSmall, "measurement fit: room for %zu floats, the "
                     "template needs %zu", out.size(), m3);
  }
  // x = s (mean + P b): one matrix-vector product over the mode-major modes (Eigen, into
  // caller memory: no temporaries).
  const auto d = static_cast<Eigen::Index>(mode_count_);
  Eigen::Map<Eigen::VectorXf> weights(float_vector_[0], d);
  for (Eigen::Index k = 0; k < d; ++k) weights(k) = static_cast<float>(b_[k]);
  Eigen::Map<Eigen::VectorXf> x(out.data(), static_cast<Eigen::Index>(m3));
  const Eigen::Map<const Eigen::MatrixXf> modes(view_.modes.data(), static_cast<Eigen::Index>(m3), d);
  x = Eigen::Map<const Eigen::VectorXf>(view_.mean.data(), static_cast<Eigen::Index>(m3));
  x.noalias() += modes * weights;
  x *= static_cast<float>(last_scale_);
  return Status::kOk;
}

Status MeasurementFitter::posterior_sd(std::span<float> out, Diagnostics& diag) {
  const uint32_t m = view_.point_count;
  const uint32_t d = mode_count_;
  const size_t m3 = 3 * size_t{m};
  if (!solved_) return diag.fail(Status::kInvalidArgument, "measurement fit: no solution yet");
  if (out.size() < m) {
    return diag.fail(Status::kBufferTooSmall, "measurement fit: room for %zu floats, one per "
                     "vertex needs %u", out.size(), m);
  }
  // Cov(x_v) = J_v D^-1 J_v^T - B_v S^-1 B_v^T with J_v = [s P_v, x_v], B = J D^-1 A^T =
  // s P G_b + x G_s^T (G = D^-1 A^T). The products stream over the mode-major modes.
  float* x = posterior_scratch_;            // 3m: the template
  float* pg = posterior_scratch_ + m3;      // 3 x 3m: columns of P G_b
  if (vertices(std::span<float>(x, m3), diag) != Status::kOk) return diag.code();
  const Eigen::Map<const Eigen::MatrixXf> modes(view_.modes.data(), static_cast<Eigen::Index>(m3),
                                                static_cast<Eigen::Index>(d));
  Eigen::Map<Eigen::VectorXf> gain(float_vector_[1], static_cast<Eigen::Index>(d));
  for (int i = 0; i < 3; ++i) {
    for (uint32_t k = 0; k < d; ++k) gain(k) = static_cast<float>(gain_[k * 3 + i]);
    Eigen::Map<Eigen::VectorXf>(pg + i * m3, static_cast<Eigen::Index>(m3)).noalias() = modes * gain;
  }
  const double s = last_scale_;
  const double scale_variance = 1.0 / diagonal_[d];
  for (uint32_t v = 0; v < m; ++v) {
    const float* xv = x + 3 * size_t{v};
    double bv[9];  // row c, column i
    for (int c = 0; c < 3; ++c) {
      for (int i = 0; i < 3; ++i) {
        bv[3 * c + i] = s * pg[i * m3 + 3 * size_t{v} + c] + xv[c] * gain_[d * 3 + i];
      }
    }
    const double xx = double{xv[0]} * xv[0] + double{xv[1]} * xv[1] + double{xv[2]} * xv[2];
    double variance = s * s * prior_variance_[v] + xx * scale_variance;
    for (int c = 0; c < 3; ++c) {
      const double* row = bv + 3 * c;
      for (int i = 0; i < 3; ++i) {
        double si = 0;
        for (int j = 0; j < 3; ++j) si += posterior_inner_[3 * i + j] * row[j];
        variance -= row[i] * si;
      }
    }
    out[v] = static_cast<float>(std::sqrt(std::max(variance, 0.0)));
  }
  return Status::kOk;
}

}  // namespace ssm::fit
