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

size_t padded(size_t bytes) {
  return (bytes + kAlignment - 1) / kAlignment * kAlignment + kAlignment;
}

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
      terms[l] =
          LandmarkTerm{{t[0], t[1], t[2]},
                       {found->barycentric[0], found->barycentric[1], found->barycentric[2]}};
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

namespace {

// (I + A D^-1 A^T)^-1 for the n x (d+1) rows A and the diagonal D: the small matrix of the
// Woodbury identity (n <= kMaxResidualRows), column by column. False if singular.
constexpr int kMaxResidualRows = kMaxSetMeasurements + kMaxPriorFactors;
bool woodbury_inner_inverse(const double* rows, int n, const double* diagonal, uint32_t d,
                            double* out) {
  double inner[kMaxResidualRows * kMaxResidualRows];
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      double value = i == j ? 1.0 : 0.0;
      for (uint32_t k = 0; k <= d; ++k) {
        value += rows[i * (d + 1) + k] * rows[j * (d + 1) + k] / diagonal[k];
      }
      inner[n * i + j] = value;
    }
  }
  for (int j = 0; j < n; ++j) {
    double factor[kMaxResidualRows * kMaxResidualRows], unit[kMaxResidualRows] = {};
    double column[kMaxResidualRows];
    std::memcpy(factor, inner, sizeof(double) * size_t(n) * size_t(n));
    unit[j] = 1;
    if (!cholesky_solve(factor, static_cast<uint32_t>(n), unit, column)) return false;
    for (int i = 0; i < n; ++i) out[n * i + j] = column[i];
  }
  return true;
}

// Per mode k of the frame rows: d origin, d up, d lateral, d forward (3 each).
constexpr int kFrameRow = 12;

}  // namespace

void MeasurementFitter::extremes_of(int id, int* first, int* count, double* coefficient) {
  *first = 0;
  *count = 0;
  *coefficient = 1;
  switch (id) {
    case cranio::kVertexHeight:
      *first = 0;
      *count = 1;
      break;
    case cranio::kHeadBreadth:
      *first = 1;
      *count = 2;
      break;
    case cranio::kHeadLength:
      *first = 3;
      *count = 2;
      break;
    case cranio::kHeadCircumference:
      *first = 5;
      *count = cranio::kCircumferenceDirections;
      *coefficient = 2 * M_PI / cranio::kCircumferenceDirections;
      break;
    default: break;
  }
}

// On the mean: up oriented so that the skull cap lies on its positive side; every extreme's
// members are the vertices at least kVertexCandidateFraction of its reach from o; the pool is
// their union. Writes ids and members when the pointers are set.
bool MeasurementFitter::select_candidates(const model::ModelView& view, const LandmarkTerm terms[4],
                                          double* up_sign, Extreme extremes[kExtremeCount],
                                          size_t* pool_count, size_t* member_count,
                                          uint32_t* pool_ids, uint32_t* members) {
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
    return false;
  }
  const uint32_t m = view.point_count;
  double lateral[3], up[3], forward[3];
  for (int c = 0; c < 3; ++c) {
    lateral[c] = e[c] / norm(e);
    up[c] = normal[c] / normal_length;
  }
  double highest = -INFINITY, lowest = INFINITY;
  for (uint32_t v = 0; v < m; ++v) {
    double q[3];
    for (int c = 0; c < 3; ++c) q[c] = view.mean[3 * size_t{v} + c] - origin[c];
    highest = std::max(highest, dot(q, up));
    lowest = std::min(lowest, dot(q, up));
  }
  *up_sign = highest >= -lowest ? 1.0 : -1.0;
  for (double& c : up) c *= *up_sign;
  cross(up, lateral, forward);
  const double fixed_axes[5][3] = {{1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (int x = 0; x < kExtremeCount; ++x) {
    Extreme& ex = extremes[x];
    if (x < 5) {
      std::memcpy(ex.axis, fixed_axes[x], sizeof ex.axis);
    } else {
      const double theta = 2 * M_PI * (x - 5) / cranio::kCircumferenceDirections;
      ex.axis[0] = 0;
      ex.axis[1] = std::sin(theta);
      ex.axis[2] = std::cos(theta);
    }
  }
  auto height = [&](uint32_t v, const double axis[3]) {
    double q[3];
    for (int c = 0; c < 3; ++c) q[c] = view.mean[3 * size_t{v} + c] - origin[c];
    return axis[0] * dot(q, up) + axis[1] * dot(q, lateral) + axis[2] * dot(q, forward);
  };
  double top[kExtremeCount];
  for (int x = 0; x < kExtremeCount; ++x) top[x] = -INFINITY;
  for (uint32_t v = 0; v < m; ++v) {
    for (int x = 0; x < kExtremeCount; ++x) top[x] = std::max(top[x], height(v, extremes[x].axis));
  }
  for (int x = 0; x < kExtremeCount; ++x) {
    if (!(top[x] > 0)) return false;  // o outside the head: no frame to measure in
  }
  uint32_t counts[kExtremeCount] = {};
  size_t pool = 0;
  for (uint32_t v = 0; v < m; ++v) {
    bool in_pool = false;
    for (int x = 0; x < kExtremeCount; ++x) {
      if (height(v, extremes[x].axis) >= kVertexCandidateFraction * top[x]) {
        ++counts[x];
        in_pool = true;
      }
    }
    pool += in_pool;
  }
  size_t total = 0;
  for (int x = 0; x < kExtremeCount; ++x) {
    extremes[x].begin = static_cast<uint32_t>(total);
    extremes[x].count = counts[x];
    extremes[x].working_count = counts[x];
    total += counts[x];
  }
  *pool_count = pool;
  *member_count = total;
  if (pool_ids == nullptr || members == nullptr) return true;
  uint32_t cursor[kExtremeCount];
  for (int x = 0; x < kExtremeCount; ++x) cursor[x] = extremes[x].begin;
  uint32_t next = 0;
  for (uint32_t v = 0; v < m; ++v) {
    bool in_pool = false;
    for (int x = 0; x < kExtremeCount; ++x) {
      if (height(v, extremes[x].axis) >= kVertexCandidateFraction * top[x]) {
        members[cursor[x]++] = next;
        in_pool = true;
      }
    }
    if (in_pool) pool_ids[next++] = v;
  }
  return true;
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
  Extreme extremes[kExtremeCount];
  size_t pool = 0, members = 0;
  if (!select_candidates(view, terms, &up_sign, extremes, &pool, &members, nullptr, nullptr)) {
    return 0;
  }
  const size_t n = kMaxResidualRows;
  return 4 * padded((d + 1) * sizeof(double)) + 2 * padded(n * (d + 1) * sizeof(double)) +
         padded(kMaxSetMeasurements * d * sizeof(double)) + padded(12 * d * sizeof(double)) +
         padded(pool * sizeof(uint32_t)) + padded(3 * pool * sizeof(float)) +
         padded(3 * pool * d * sizeof(float)) + padded(3 * pool * sizeof(double)) +
         padded(pool * sizeof(uint32_t)) + 2 * padded(members * sizeof(uint32_t)) +
         2 * padded(members * sizeof(double)) + padded(4 * d * sizeof(double)) +
         padded(m * sizeof(float)) + padded((3 + 3 * n) * m * sizeof(float)) +
         2 * padded(d * sizeof(float)) + padded(3 * d * sizeof(double)) +
         padded(kExtremeCount * d * sizeof(double)) + padded(d * sizeof(double)) +
         padded((d + 1) * (d + 1) * sizeof(double)) + padded((d + 1) * sizeof(double)) +
         padded(kFrameRow * d * sizeof(double));
}

void MeasurementFitter::extreme_value(int e, double temperature, double* gradient) {
  const uint32_t d = mode_count_;
  Extreme& x = extremes_[e];
  double a[3];
  for (int c = 0; c < 3; ++c) {
    a[c] = x.axis[0] * up_[c] + x.axis[1] * lateral_[c] + x.axis[2] * forward_[c];
  }
  const uint32_t count = scan_all_ ? x.count : x.working_count;
  double best = -INFINITY;
  uint32_t best_member = x.begin;
  for (uint32_t j = 0; j < count; ++j) {
    const uint32_t mi = scan_all_ ? x.begin + j : working_[x.begin + j];
    const uint32_t p = members_[mi];
    double* q = pool_offset_ + 3 * size_t{p};
    if (pool_stamp_[p] != stamp_) {
      // The three coordinates in one pass: three independent sums instead of one long chain.
      const float* r0 = pool_modes_ + 3 * size_t{d} * p;
      const float* r1 = r0 + d;
      const float* r2 = r1 + d;
      double v0 = pool_mean_[3 * size_t{p}], v1 = pool_mean_[3 * size_t{p} + 1];
      double v2 = pool_mean_[3 * size_t{p} + 2];
      for (uint32_t k = 0; k < d; ++k) {
        const double bk = b_eval_[k];
        v0 += r0[k] * bk;
        v1 += r1[k] * bk;
        v2 += r2[k] * bk;
      }
      q[0] = v0 - origin_[0];
      q[1] = v1 - origin_[1];
      q[2] = v2 - origin_[2];
      pool_stamp_[p] = stamp_;
    }
    const double h = dot(q, a);
    member_height_[mi] = h;
    if (h > best) {
      best = h;
      best_member = mi;
    }
  }
  x.best = best_member;
  // The point whose height is the value and whose motion gives its gradient: the highest
  // member (exact maximum), or the softmax-weighted mean of the members for the smooth maximum
  // tau log sum_v exp(h_v / tau), whose gradient is sum_v softmax_v grad h_v (and grad h_v is
  // linear in the member's offset and mode rows, so their weighted means give it exactly).
  double* rows_mean = weighted_rows_;  // 3 x d
  if (!(temperature > 0)) {
    x.value = best;
    x.sum = 1;
    std::memcpy(x.offset, pool_offset_ + 3 * size_t{members_[best_member]}, sizeof x.offset);
    if (gradient == nullptr) return;
    const float* rows = pool_modes_ + 3 * size_t{d} * members_[best_member];
    for (size_t k = 0; k < 3 * size_t{d}; ++k) rows_mean[k] = rows[k];
  } else {
    double sum = 0;
    for (uint32_t j = 0; j < count; ++j) {
      const uint32_t mi = scan_all_ ? x.begin + j : working_[x.begin + j];
      const double z = (member_height_[mi] - best) / temperature;
      const double e = z > -kSoftmaxCutoff ? std::exp(z) : 0.0;
      member_weight_[mi] = e;  // for the gradient below and add_curvature()
      sum += e;
    }
    x.value = best + temperature * std::log(sum);
    x.sum = sum;
    if (gradient == nullptr) return;
    for (double& c : x.offset) c = 0;
    for (size_t k = 0; k < 3 * size_t{d}; ++k) rows_mean[k] = 0;
    for (uint32_t j = 0; j < count; ++j) {
      const uint32_t mi = scan_all_ ? x.begin + j : working_[x.begin + j];
      if (!(member_weight_[mi] > 0)) continue;
      const double weight = member_weight_[mi] / sum;
      const uint32_t p = members_[mi];
      const double* q = pool_offset_ + 3 * size_t{p};
      for (int c = 0; c < 3; ++c) x.offset[c] += weight * q[c];
      const float* rows = pool_modes_ + 3 * size_t{d} * p;
      for (size_t k = 0; k < 3 * size_t{d}; ++k) rows_mean[k] += weight * rows[k];
    }
  }
  // d/db [(x_v - o) . a] = a . (dx_v - do) + (x_v - o) . da.
  for (uint32_t k = 0; k < d; ++k) {
    const double* fr = frame_rows_ + kFrameRow * size_t{k};
    double value = 0;
    for (int c = 0; c < 3; ++c) {
      const double da = x.axis[0] * fr[3 + c] + x.axis[1] * fr[6 + c] + x.axis[2] * fr[9 + c];
      value += a[c] * (rows_mean[c * size_t{d} + k] - fr[c]) + x.offset[c] * da;
    }
    gradient[k] = value;
  }
}

void MeasurementFitter::evaluate(const Problem& problem, const double* b, double temperature,
                                 double* g, double* rows) {
  const uint32_t d = mode_count_;
  b_eval_ = b;
  if (++stamp_ == 0) {  // after 2^32 evaluations: start the stamps afresh
    std::fill(pool_stamp_, pool_stamp_ + pool_.size(), 0u);
    stamp_ = 1;
  }
  double p[4][3];
  for (int l = 0; l < 4; ++l) {
    for (int c = 0; c < 3; ++c) {
      const double* row = landmark_jacobian_ + (3 * l + c) * size_t{d};
      double value = landmark_mean_[3 * l + c];
      for (uint32_t k = 0; k < d; ++k) value += row[k] * b[k];
      p[l][c] = value;
    }
  }
  double e[3], f[3], nl[3], normal[3], unit_normal[3];
  sub(p[0], p[1], e);
  for (int c = 0; c < 3; ++c) origin_[c] = 0.5 * (p[0][c] + p[1][c]);
  sub(p[2], origin_, f);
  sub(p[2], p[3], nl);
  cross(e, f, normal);
  const double width = norm(e), length = norm(nl), normal_length = norm(normal);
  for (int c = 0; c < 3; ++c) {
    lateral_[c] = e[c] / width;
    unit_normal[c] = normal[c] / normal_length;
    up_[c] = up_sign_ * unit_normal[c];
  }
  cross(up_, lateral_, forward_);
  const double* jl = landmark_jacobian_;  // 3 x d each, row-major
  const double* jr = landmark_jacobian_ + 3 * size_t{d};
  const double* jn = landmark_jacobian_ + 6 * size_t{d};
  const double* jo = landmark_jacobian_ + 9 * size_t{d};
  if (rows != nullptr) {
    // d up = sign (I - n n^T) (de x f + e x df) / |e x f|, d lateral = (I - l l^T) de / |e|,
    // d forward = d up x lateral + up x d lateral.
    for (uint32_t k = 0; k < d; ++k) {
      double de[3], dorigin[3], df[3], dn1[3], dn2[3], dnormal[3], dup[3], dlat[3], t1[3], t2[3];
      for (int c = 0; c < 3; ++c) {
        de[c] = jl[c * d + k] - jr[c * d + k];
        dorigin[c] = 0.5 * (jl[c * d + k] + jr[c * d + k]);
        df[c] = jn[c * d + k] - dorigin[c];
      }
      cross(de, f, dn1);
      cross(e, df, dn2);
      for (int c = 0; c < 3; ++c) dnormal[c] = dn1[c] + dn2[c];
      const double along = dot(unit_normal, dnormal), lateral_along = dot(lateral_, de);
      for (int c = 0; c < 3; ++c) {
        dup[c] = up_sign_ * (dnormal[c] - along * unit_normal[c]) / normal_length;
        dlat[c] = (de[c] - lateral_along * lateral_[c]) / width;
      }
      cross(dup, lateral_, t1);
      cross(up_, dlat, t2);
      double* fr = frame_rows_ + kFrameRow * size_t{k};
      for (int c = 0; c < 3; ++c) {
        fr[c] = dorigin[c];
        fr[3 + c] = dup[c];
        fr[6 + c] = dlat[c];
        fr[9 + c] = t1[c] + t2[c];
      }
    }
  }
  for (int i = 0; i < problem.entries; ++i) {
    double* row = rows != nullptr ? rows + i * size_t{d} : nullptr;
    const int id = problem.id[i];
    if (id == cranio::kPorionWidth) {
      g[i] = width;
      if (row != nullptr) {
        for (uint32_t k = 0; k < d; ++k) {
          double value = 0;
          for (int c = 0; c < 3; ++c) value += lateral_[c] * (jl[c * d + k] - jr[c * d + k]);
          row[k] = value;
        }
      }
      continue;
    }
    if (id == cranio::kNasionOcciput) {
      g[i] = length;
      if (row != nullptr) {
        for (uint32_t k = 0; k < d; ++k) {
          double value = 0;
          for (int c = 0; c < 3; ++c) value += nl[c] / length * (jn[c * d + k] - jo[c * d + k]);
          row[k] = value;
        }
      }
      continue;
    }
    int first = 0, count = 0;
    double coefficient = 1;
    extremes_of(id, &first, &count, &coefficient);
    double value = 0;
    if (row != nullptr) std::fill(row, row + d, 0.0);
    for (int x = first; x < first + count; ++x) {
      double* gradient = row != nullptr ? extreme_gradient_ + x * size_t{d} : nullptr;
      extreme_value(x, temperature, gradient);
      value += extremes_[x].value;
      if (row != nullptr) {
        for (uint32_t k = 0; k < d; ++k) row[k] += coefficient * gradient[k];
      }
    }
    g[i] = coefficient * value;
  }
}

void MeasurementFitter::add_curvature(int e, double temperature, double coefficient,
                                      double* hessian, uint32_t stride) {
  // (1/tau) sum_v softmax_v (grad h_v - grad g)(grad h_v - grad g)^T: what makes the small
  // temperatures solvable - without it, Gauss-Newton sees the maximum as linear and overshoots
  // the crease between two members.
  if (!(temperature > 0)) return;
  // Weights below this add nothing a Newton step notices.
  constexpr double kNegligibleWeight = 1e-9;
  const uint32_t d = mode_count_;
  const Extreme& x = extremes_[e];
  double a[3];
  for (int c = 0; c < 3; ++c) {
    a[c] = x.axis[0] * up_[c] + x.axis[1] * lateral_[c] + x.axis[2] * forward_[c];
  }
  // grad h_v - grad g = a . P_v + q_v . da - (a . d origin + grad g): per mode, da (3) and the
  // member-independent constant, once per extreme.
  const double* mean_gradient = extreme_gradient_ + e * size_t{d};
  double* rows = extreme_rows_;  // 4 per mode: da, constant
  for (uint32_t k = 0; k < d; ++k) {
    const double* fr = frame_rows_ + kFrameRow * size_t{k};
    double* r = rows + 4 * size_t{k};
    r[3] = -mean_gradient[k];
    for (int c = 0; c < 3; ++c) {
      r[c] = x.axis[0] * fr[3 + c] + x.axis[1] * fr[6 + c] + x.axis[2] * fr[9 + c];
      r[3] -= a[c] * fr[c];
    }
  }
  const uint32_t count = scan_all_ ? x.count : x.working_count;
  double* u = height_row_;
  for (uint32_t j = 0; j < count; ++j) {
    const uint32_t mi = scan_all_ ? x.begin + j : working_[x.begin + j];
    const double weight = member_weight_[mi] / x.sum;
    if (!(weight > kNegligibleWeight)) continue;
    const uint32_t p = members_[mi];
    const double* q = pool_offset_ + 3 * size_t{p};
    const float* modes = pool_modes_ + 3 * size_t{d} * p;
    for (uint32_t k = 0; k < d; ++k) {
      const double* r = rows + 4 * size_t{k};
      u[k] = a[0] * modes[k] + a[1] * modes[d + k] + a[2] * modes[2 * size_t{d} + k] + q[0] * r[0] +
             q[1] * r[1] + q[2] * r[2] + r[3];
    }
    const double factor = coefficient * weight / temperature;
    for (uint32_t k = 0; k < d; ++k) {
      double* row = hessian + k * size_t{stride};
      const double uk = factor * u[k];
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
                     "porion_right, nasion, occiput)",
                     missing);
  }
  size_t pool = 0, member_count = 0;
  if (!select_candidates(view, terms, &up_sign_, extremes_, &pool, &member_count, nullptr,
                         nullptr)) {
    return diag.fail(Status::kInvalidArgument,
                     "measurement fit: the model's porions coincide or lie in line with the "
                     "nasion, nasion and occiput coincide, or the porion midpoint lies outside "
                     "the mean head: no head frame");
  }
  const size_t n = kMaxResidualRows;
  b_ = take<double>(arena, d + 1);
  trial_ = take<double>(arena, d + 1);
  gradient_ = take<double>(arena, d + 1);
  diagonal_ = take<double>(arena, d + 1);
  jacobian_ = take<double>(arena, n * (d + 1));
  entry_rows_ = take<double>(arena, kMaxSetMeasurements * size_t{d});
  gain_ = take<double>(arena, n * (d + 1));
  landmark_jacobian_ = take<double>(arena, 12 * size_t{d});
  uint32_t* pool_ids = take<uint32_t>(arena, pool);
  float* pool_mean = take<float>(arena, 3 * pool);
  float* pool_modes = take<float>(arena, 3 * pool * d);
  pool_offset_ = take<double>(arena, 3 * pool);
  pool_stamp_ = take<uint32_t>(arena, pool);
  uint32_t* members = take<uint32_t>(arena, member_count);
  working_ = take<uint32_t>(arena, member_count);
  member_height_ = take<double>(arena, member_count);
  member_weight_ = take<double>(arena, member_count);
  extreme_rows_ = take<double>(arena, 4 * size_t{d});
  float* prior_variance = take<float>(arena, m);
  posterior_scratch_ = take<float>(arena, (3 + 3 * n) * size_t{m});
  float_vector_[0] = take<float>(arena, d);
  float_vector_[1] = take<float>(arena, d);
  weighted_rows_ = take<double>(arena, 3 * size_t{d});
  extreme_gradient_ = take<double>(arena, kExtremeCount * size_t{d});
  height_row_ = take<double>(arena, d);
  hessian_ = take<double>(arena, size_t{d + 1} * (d + 1));
  step_ = take<double>(arena, d + 1);
  frame_rows_ = take<double>(arena, kFrameRow * size_t{d});
  const void* taken[] = {b_,
                         trial_,
                         gradient_,
                         diagonal_,
                         jacobian_,
                         entry_rows_,
                         gain_,
                         landmark_jacobian_,
                         pool_ids,
                         pool_mean,
                         pool_modes,
                         pool_offset_,
                         pool_stamp_,
                         members,
                         working_,
                         member_height_,
                         member_weight_,
                         extreme_rows_,
                         prior_variance,
                         posterior_scratch_,
                         float_vector_[0],
                         float_vector_[1],
                         weighted_rows_,
                         extreme_gradient_,
                         height_row_,
                         hessian_,
                         step_,
                         frame_rows_};
  for (const void* block : taken) {
    if (block == nullptr) {
      return diag.fail(Status::kOutOfMemory,
                       "measurement fit: the arena cannot hold the "
                       "%zu-byte workspace",
                       workspace_bytes(view));
    }
  }
  select_candidates(view, terms, &up_sign_, extremes_, &pool, &member_count, pool_ids, members);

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
  for (size_t i = 0; i < pool; ++i) {
    const size_t base = 3 * size_t{pool_ids[i]};
    for (int c = 0; c < 3; ++c) {
      pool_mean[3 * i + c] = view.mean[base + c];
      for (uint32_t k = 0; k < d; ++k) {
        pool_modes[(3 * i + c) * d + k] = view.modes[k * m3 + base + c];
      }
    }
  }
  std::fill(pool_stamp_, pool_stamp_ + pool, 0u);
  stamp_ = 0;
  for (uint32_t v = 0; v < m; ++v) prior_variance[v] = 0;
  for (uint32_t k = 0; k < d; ++k) {
    const float lambda = view.variances[k];
    const float* mode = view.modes.data() + k * m3;
    for (uint32_t v = 0; v < m; ++v) {
      const float* x = mode + 3 * size_t{v};
      prior_variance[v] += lambda * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    }
  }
  pool_ = std::span<const uint32_t>(pool_ids, pool);
  pool_mean_ = pool_mean;
  pool_modes_ = pool_modes;
  members_ = members;
  prior_variance_ = prior_variance;
  mode_count_ = d;
  // The mean shape's registry measurements (the age prior's outline of breadth and length).
  Problem all;
  all.count = all.entries = cranio::kRegistryMeasurementCount;
  for (int i = 0; i < all.count; ++i) all.id[i] = i;
  std::fill(trial_, trial_ + d + 1, 0.0);
  scan_all_ = true;
  evaluate(all, trial_, 0, mean_registry_, nullptr);
  return Status::kOk;
}

namespace {

struct Field {
  const char* name;
  double value;
  double low;  // value > low, or >= low when inclusive
  bool inclusive;
  double high;  // value <= high
};

Status check_fields(std::span<const Field> fields, Diagnostics& diag) {
  for (const Field& f : fields) {
    const bool above = f.inclusive ? f.value >= f.low : f.value > f.low;
    if (!(above && f.value <= f.high)) {
      return diag.fail(Status::kInvalidArgument,
                       "measurement fit: option %s is %g (must be finite and in %c%g, %g])", f.name,
                       f.value, f.inclusive ? '[' : '(', f.low, f.high);
    }
  }
  return Status::kOk;
}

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
  const Field fields[] = {
      {"measurement_sd_mm", o.measurement_sd_mm, 0, false, 100},
      {"log_scale_sd", o.log_scale_sd, 0, true, 10},
      {"tolerance", o.tolerance, 0, true, 0.5},
      {"max_residual_mm", o.max_residual_mm, 0, false, 1e3},
      {"max_mahalanobis", o.max_mahalanobis, 0, false, 1e3},
  };
  SSM_TRY(check_fields(fields, diag));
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

Status check_set_options(const MeasurementSetOptions& o, Diagnostics& diag) {
  if (!(o.soft_tissue_mm >= 0 && o.soft_tissue_mm < kMaxSoftTissueMm)) {
    return diag.fail(Status::kInvalidArgument,
                     "measurement fit: option soft_tissue_mm is %g mm "
                     "(must be finite and in [0, %g) mm)",
                     o.soft_tissue_mm, kMaxSoftTissueMm);
  }
  const Field fields[] = {
      {"log_scale_sd", o.log_scale_sd, 0, true, 10},
      {"tolerance", o.tolerance, 0, true, 0.5},
      {"max_residual_mm", o.max_residual_mm, 0, false, 1e3},
      {"max_mahalanobis", o.max_mahalanobis, 0, false, 1e3},
  };
  SSM_TRY(check_fields(fields, diag));
  if (o.max_iterations == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "measurement fit: option max_iterations is 0 (must be >= 1)");
  }
  return Status::kOk;
}

}  // namespace

double MeasurementFitter::objective(const Problem& problem, const double* x, double temperature,
                                    double scale_precision) {
  const uint32_t d = mode_count_;
  double g[kMaxSetMeasurements];
  evaluate(problem, x, temperature, g, nullptr);
  const double s = std::exp(x[d]);
  double value = 0;
  for (int i = 0; i < problem.count; ++i) {
    const double r = (s * g[i] - problem.target[i]) / problem.sigma[i];
    value += r * r;
  }
  for (int f = 0; f < problem.factor_count; ++f) {
    const Factor& factor = problem.factor[f];
    double r = -factor.mean;
    for (int t = 0; t < factor.terms; ++t) {
      r += factor.coefficient[t] * std::log(s * g[factor.entry[t]]);
    }
    r /= factor.sigma;
    value += r * r;
  }
  for (uint32_t k = 0; k < d; ++k) value += x[k] * x[k] / view_.variances[k];
  return value + scale_precision * x[d] * x[d];
}

// The iterations scan a working set per maximum: the members within kWorkingWindowMm + the
// softmax cutoff of the top at a full scan.
void MeasurementFitter::rebuild_working_set(const Problem& problem, double temperature) {
  scan_all_ = true;
  double g[kMaxSetMeasurements];
  evaluate(problem, b_, 0, g, nullptr);
  const double relevant = kSoftmaxCutoff * temperature;
  for (int i = 0; i < problem.entries; ++i) {
    int first = 0, count = 0;
    double coefficient = 1;
    extremes_of(problem.id[i], &first, &count, &coefficient);
    for (int e = first; e < first + count; ++e) {
      Extreme& x = extremes_[e];
      const double floor = member_height_[x.best] - relevant - kWorkingWindowMm;
      x.working_count = 0;
      for (uint32_t j = 0; j < x.count; ++j) {
        if (member_height_[x.begin + j] >= floor) {
          working_[x.begin + x.working_count++] = x.begin + j;
        }
      }
    }
  }
  scan_all_ = false;
}

// After a level has settled: a full scan checks that no other member has come within the cutoff
// of its maximum's top (it would carry weight).
bool MeasurementFitter::working_sets_hold(const Problem& problem, double temperature) {
  scan_all_ = true;
  double g[kMaxSetMeasurements];
  evaluate(problem, b_, 0, g, nullptr);
  scan_all_ = false;
  const double relevant = kSoftmaxCutoff * temperature;
  for (int i = 0; i < problem.entries; ++i) {
    int first = 0, count = 0;
    double coefficient = 1;
    extremes_of(problem.id[i], &first, &count, &coefficient);
    for (int e = first; e < first + count; ++e) {
      const Extreme& x = extremes_[e];
      const double floor = member_height_[x.best] - relevant;
      size_t inside = 0, outside = 0;
      for (uint32_t j = 0; j < x.count; ++j) outside += member_height_[x.begin + j] > floor;
      for (uint32_t j = 0; j < x.working_count; ++j) {
        inside += member_height_[working_[x.begin + j]] > floor;
      }
      if (inside != outside) return false;
    }
  }
  return true;
}

double MeasurementFitter::log_scale_precision(const Control& control) {
  if (!control.estimate_scale) return kFixedLogScalePrecision;
  return control.log_scale_sd > 0 ? 1.0 / (control.log_scale_sd * control.log_scale_sd)
                                  : kFlatLogScalePrecision;
}

void MeasurementFitter::set_prior_diagonal(const Control& control) {
  const uint32_t d = mode_count_;
  for (uint32_t k = 0; k < d; ++k) diagonal_[k] = 1.0 / view_.variances[k];
  diagonal_[d] = log_scale_precision(control);
}

double MeasurementFitter::weights_mahalanobis() const {
  double sum = 0;
  for (uint32_t k = 0; k < mode_count_; ++k) sum += b_[k] * b_[k] / view_.variances[k];
  return std::sqrt(sum);
}

Status MeasurementFitter::run(const Problem& problem, const Control& control, uint32_t* iterations,
                              bool* converged, Diagnostics& diag) {
  const uint32_t d = mode_count_;
  const uint32_t n = d + 1;
  const int rows = problem.count + problem.factor_count;
  const double scale_precision = log_scale_precision(control);
  // Start at the mean shape with the (weighted) least-squares scale; without readings (the age
  // prior alone), the scale of the first factor that sets one.
  std::fill(b_, b_ + d + 1, 0.0);
  scan_all_ = true;
  {
    double g[kMaxSetMeasurements];
    evaluate(problem, b_, 0, g, nullptr);
    double gt = 0, gg = 0;
    for (int i = 0; i < problem.count; ++i) {
      const double w = 1.0 / (problem.sigma[i] * problem.sigma[i]);
      gt += w * g[i] * problem.target[i];
      gg += w * g[i] * g[i];
    }
    if (control.estimate_scale && problem.count > 0) b_[d] = std::log(gt / gg);
    for (int f = 0; control.estimate_scale && problem.count == 0 && f < problem.factor_count; ++f) {
      const Factor& factor = problem.factor[f];
      double along = 0, value = factor.mean;
      for (int t = 0; t < factor.terms; ++t) {
        along += factor.coefficient[t];
        value -= factor.coefficient[t] * std::log(g[factor.entry[t]]);
      }
      if (along != 0) {
        b_[d] = value / along;
        break;
      }
    }
  }
  // A maximum over vertices is piecewise smooth, with a crease wherever two members are equally
  // extreme. Where the template comes out too large (r > 0) the optimum sits on such a crease,
  // neighbouring vertices tied. A solve that held one vertex fixed converged, switched to the
  // highest, and on a crease cycled between the two neighbours (instrumented on 104.1 / 117.3 /
  // 102.1 mm: vertices 7824 and 7825 alternated 16 times, each pass leaving the other 0.25-1 um
  // higher, until the 200 iterations ran out). So each maximum is the smooth maximum
  // tau log sum_v exp(h_v / tau), solved at falling temperatures (each from the previous
  // solution) down to 1 um, with its own curvature in the normal matrix; the report measures
  // the exact maxima.
  uint32_t iteration = 0;
  bool settled = false;
  for (double temperature : kTemperaturesMm) {
    rebuild_working_set(problem, temperature);
    double current = objective(problem, b_, temperature, scale_precision);
    double damping = 1e-3;
    settled = false;
    for (; iteration < control.max_iterations && !settled; ++iteration) {
      double g[kMaxSetMeasurements];
      // dg/db, entries x d.
      evaluate(problem, b_, temperature, g, entry_rows_);
      const double s = std::exp(b_[d]);
      // Residual rows A (rows x (d+1)) over (b, log s).
      double residual[kMaxResidualRows];
      residual_rows(problem, g, s, residual);
      // Gradient (half of it) and the damped normal matrix D (1 + damping) + A^T A, plus the
      // smooth maxima's curvature where a maximum is too large (r > 0: there the objective is
      // convex in it, and the term keeps the matrix positive definite).
      for (uint32_t k = 0; k <= d; ++k) {
        double value = k < d ? b_[k] / view_.variances[k] : scale_precision * b_[d];
        for (int i = 0; i < rows; ++i) value += jacobian_[i * n + k] * residual[i];
        gradient_[k] = value;
        const double prior = k < d ? 1.0 / view_.variances[k] : scale_precision;
        for (uint32_t l = 0; l <= d; ++l) {
          double entry = l == k ? prior * (1 + damping) : 0.0;
          for (int i = 0; i < rows; ++i) entry += jacobian_[i * n + k] * jacobian_[i * n + l];
          hessian_[k * n + l] = entry;
        }
      }
      for (int i = 0; i < problem.count; ++i) {  // the factors' curvature is left out
        if (!(residual[i] > 0)) continue;
        int first = 0, count = 0;
        double coefficient = 1;
        extremes_of(problem.id[i], &first, &count, &coefficient);
        const double factor = residual[i] * s / problem.sigma[i] * coefficient;
        for (int e = first; e < first + count; ++e) {
          add_curvature(e, temperature, factor, hessian_, n);
        }
      }
      if (!cholesky_solve(hessian_, n, gradient_, step_)) {
        return diag.fail(Status::kNotConverged, "measurement fit: singular normal equations");
      }
      for (uint32_t k = 0; k <= d; ++k) trial_[k] = b_[k] - step_[k];
      const double candidate = objective(problem, trial_, temperature, scale_precision);
      // Stationary to the tolerance when the step's predicted decrease g . delta (a lower
      // bound of the Gauss-Newton model's, in objective units) is negligible. This, not the
      // damping, decides a rejected step: the old rule also asked for damping <= 1e-6, and a
      // fit that reached its minimum with the damping at 1e-6 + round-off (1e-3 x 0.1^3) had
      // every later step rejected at an ever larger damping until the iterations ran out.
      double predicted = 0;
      for (uint32_t k = 0; k <= d; ++k) predicted += gradient_[k] * step_[k];
      const double negligible = control.tolerance * current + kRoundOff * (1 + current);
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
      if (settled && !working_sets_hold(problem, temperature)) {
        rebuild_working_set(problem, temperature);
        current = objective(problem, b_, temperature, scale_precision);
        damping = 1e-3;
        settled = false;
      }
    }
    if (!settled) break;  // out of iterations
  }
  scan_all_ = true;
  *iterations = iteration;
  *converged = settled;
  return Status::kOk;
}

Status MeasurementFitter::finish(const Problem& problem, double* fitted, Diagnostics& diag) {
  const uint32_t d = mode_count_;
  const uint32_t n = d + 1;
  scan_all_ = true;
  double g[kMaxSetMeasurements];
  evaluate(problem, b_, kTemperaturesMm[std::size(kTemperaturesMm) - 1], g, entry_rows_);
  double g_exact[kMaxSetMeasurements];
  evaluate(problem, b_, 0, g_exact, nullptr);
  const double s = std::exp(b_[d]);
  for (int i = 0; i < problem.count; ++i) fitted[i] = s * g_exact[i];
  double sum = 0;
  for (int i = 0; i < problem.entries; ++i) sum += g[i];
  if (!std::isfinite(s) || !std::isfinite(sum)) {
    return diag.fail(Status::kNotConverged, "measurement fit: the solve diverged");
  }
  double residual[kMaxResidualRows];
  const int rows = residual_rows(problem, g, s, residual);
  // The scale's precision as in run() (diagonal_ holds the prior's).
  if (!woodbury_inner_inverse(jacobian_, rows, diagonal_, d, posterior_inner_)) {
    return diag.fail(Status::kNotConverged, "measurement fit: singular posterior");
  }
  for (uint32_t k = 0; k <= d; ++k) {
    for (int i = 0; i < rows; ++i) gain_[k * rows + i] = jacobian_[i * n + k] / diagonal_[k];
  }
  posterior_rows_ = rows;
  last_scale_ = s;
  return Status::kOk;
}

int MeasurementFitter::residual_rows(const Problem& problem, const double* g, double s,
                                     double* residual) {
  const uint32_t d = mode_count_;
  const size_t n = size_t{d} + 1;
  for (int i = 0; i < problem.count; ++i) {
    residual[i] = (s * g[i] - problem.target[i]) / problem.sigma[i];
    double* row = jacobian_ + i * n;
    const double* raw = entry_rows_ + i * size_t{d};
    for (uint32_t k = 0; k < d; ++k) row[k] = s * raw[k] / problem.sigma[i];
    row[d] = s * g[i] / problem.sigma[i];
  }
  // A factor (sum_t c_t log(s g_t) - mean) / sigma: d/db = sum_t c_t (dg_t/db) / g_t / sigma,
  // d/dlog s = sum_t c_t / sigma.
  for (int f = 0; f < problem.factor_count; ++f) {
    const Factor& factor = problem.factor[f];
    const int r = problem.count + f;
    double* row = jacobian_ + r * n;
    std::fill(row, row + d, 0.0);
    double value = -factor.mean, along = 0;
    for (int t = 0; t < factor.terms; ++t) {
      const int e = factor.entry[t];
      const double c = factor.coefficient[t];
      value += c * std::log(s * g[e]);
      along += c;
      const double* raw = entry_rows_ + e * size_t{d};
      for (uint32_t k = 0; k < d; ++k) row[k] += c * raw[k] / (g[e] * factor.sigma);
    }
    row[d] = along / factor.sigma;
    residual[r] = value / factor.sigma;
  }
  return problem.count + problem.factor_count;
}

void MeasurementFitter::add_age_factors(const cranio::AgeNorms& norms, double tissue_mm,
                                        Problem* problem) {
  auto entry_of = [problem](int id) {
    for (int i = 0; i < problem->entries; ++i) {
      if (problem->id[i] == id) return i;
    }
    problem->id[problem->entries] = id;
    return problem->entries++;
  };
  const double circumference = norms.head_circumference_mm - 2 * M_PI * tissue_mm;
  Factor& hc = problem->factor[problem->factor_count++];
  hc.terms = 1;
  hc.entry[0] = entry_of(cranio::kHeadCircumference);
  hc.coefficient[0] = 1;
  hc.mean = std::log(circumference);
  hc.sigma = norms.head_circumference_sd_mm / circumference;
  Factor& ci = problem->factor[problem->factor_count++];
  ci.terms = 2;
  ci.entry[0] = entry_of(cranio::kHeadBreadth);
  ci.coefficient[0] = 1;
  ci.entry[1] = entry_of(cranio::kHeadLength);
  ci.coefficient[1] = -1;
  ci.mean = std::log(norms.cephalic_index / 100);
  ci.sigma = norms.cephalic_index_sd / norms.cephalic_index;
}

bool MeasurementFitter::age_prior(int age_months, cranio::WhoSex sex, double tissue_mm,
                                  AgePriorReport* out) const {
  cranio::AgeNorms norms;
  if (!cranio::age_norms(age_months, sex, &norms)) return false;
  AgePriorReport r;
  r.applied = true;
  r.age_months = age_months;
  r.sex = sex;
  r.norms = norms;
  r.head_circumference_bone_mm = norms.head_circumference_mm - 2 * M_PI * tissue_mm;
  // Breadth and length have no age norm of their own here: the circumference and the index
  // give them through the mean shape's outline, circumference = k (breadth + length), so
  // length = C / (k (1 + c)) and breadth = c length (c = CI / 100); their SDs by the delta
  // method, the circumference and the index independent.
  const double c = norms.cephalic_index / 100;
  const double k = mean_registry_[cranio::kHeadCircumference] /
                   (mean_registry_[cranio::kHeadBreadth] + mean_registry_[cranio::kHeadLength]);
  const double length = r.head_circumference_bone_mm / (k * (1 + c));
  const double relative_hc = norms.head_circumference_sd_mm / r.head_circumference_bone_mm;
  const double sd_c = norms.cephalic_index_sd / 100;
  const double relative_length = std::hypot(relative_hc, sd_c / (1 + c));
  const double relative_breadth = std::hypot(relative_hc, sd_c / (c * (1 + c)));
  const double contacts = 2;  // both are spreading-caliper readings
  r.length_mm = length + contacts * tissue_mm;
  r.length_sd_mm = length * relative_length;
  r.breadth_mm = c * length + contacts * tissue_mm;
  r.breadth_sd_mm = c * length * relative_breadth;
  *out = r;
  return true;
}

namespace {

const char* sex_plural(cranio::WhoSex sex) {
  return sex == cranio::WhoSex::kMale ? "boys" : "girls";
}

// The age and sex of a solve: both or neither, a month of the norms.
Status check_age(int age_months, cranio::WhoSex sex, Diagnostics& diag) {
  const bool no_age = age_months == -1, no_sex = sex == cranio::WhoSex::kUnknown;
  if (no_age && no_sex) return Status::kOk;
  if (no_age != no_sex) {
    return diag.fail(Status::kInvalidArgument,
                     "measurement fit: option age_months (%d) and sex go together: give both "
                     "or neither",
                     age_months);
  }
  if (age_months < 1 || age_months > cranio::kWhoMonths) {
    return diag.fail(Status::kInvalidArgument,
                     "measurement fit: option age_months is %d (the norms cover whole months "
                     "1..%d; -1: unknown)",
                     age_months, cranio::kWhoMonths);
  }
  if (sex != cranio::WhoSex::kFemale && sex != cranio::WhoSex::kMale) {
    return diag.fail(Status::kInvalidArgument, "measurement fit: option sex is %d",
                     static_cast<int>(sex));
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
    return diag.fail(Status::kBufferTooSmall,
                     "measurement fit: room for %zu weights, the model "
                     "has %u modes",
                     weights.size(), d);
  }
  SSM_TRY(check_measurement_options(options, diag));
  SSM_TRY(check_age(options.age_months, options.sex, diag));
  MeasurementFitReport out;
  const int contacts[3][2] = {{kPorionLeft, kPorionRight}, {kNasion, kOcciput}, {kVertex, -1}};
  Problem problem;
  problem.count = kMeasurementCount;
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
                       "tissue",
                       measurement_name(i), value, out.bone_mm[i], tissue);
    }
    problem.id[i] = i;  // the thesis's three are the registry's ids 0..2
    problem.target[i] = out.bone_mm[i];
    problem.sigma[i] = options.measurement_sd_mm;
  }
  problem.entries = problem.count;
  double tape_tissue = 0;  // the tape lies on the skin all round: the contacts' mean
  for (double t : options.soft_tissue_mm) tape_tissue += t / kContactCount;
  if (age_prior(options.age_months, options.sex, tape_tissue, &out.age_prior)) {
    add_age_factors(out.age_prior.norms, tape_tissue, &problem);
  }
  static_assert(int{kPorionWidth} == int{cranio::kPorionWidth} &&
                int{kNasionOcciput} == int{cranio::kNasionOcciput} &&
                int{kVertexHeight} == int{cranio::kVertexHeight});
  const Control control{options.estimate_scale, options.log_scale_sd, options.max_iterations,
                        options.tolerance};
  uint32_t iterations = 0;
  bool converged = false;
  SSM_TRY(run(problem, control, &iterations, &converged, diag));
  set_prior_diagonal(control);
  const Status finished = finish(problem, out.fitted_mm, diag);
  out.vertex_id = pool_[members_[extremes_[0].best]];
  if (out.age_prior.applied) {
    Problem all;
    all.count = all.entries = cranio::kRegistryMeasurementCount;
    for (int i = 0; i < all.count; ++i) all.id[i] = i;
    double g[cranio::kRegistryMeasurementCount];
    scan_all_ = true;
    evaluate(all, b_, 0, g, nullptr);
    out.age_prior.template_head_circumference_bone_mm = last_scale_ * g[cranio::kHeadCircumference];
    out.age_prior.template_cephalic_index = 100 * g[cranio::kHeadBreadth] / g[cranio::kHeadLength];
  }
  out.scale = last_scale_;
  out.mahalanobis = weights_mahalanobis();
  out.iterations = iterations;
  out.converged = converged;
  double worst = 0;
  int worst_index = 0;
  for (int i = 0; i < 3; ++i) {
    out.residual_mm[i] = out.fitted_mm[i] - out.bone_mm[i];
    if (std::fabs(out.residual_mm[i]) > worst) {
      worst = std::fabs(out.residual_mm[i]);
      worst_index = i;
    }
  }
  if (report != nullptr) *report = out;
  if (finished != Status::kOk) return finished;
  if (worst > options.max_residual_mm) {
    return diag.fail(Status::kImplausible,
                     "measurement fit: no plausible shape has these measurements together: "
                     "%s comes out %.2f mm from its bone-level value %.2f mm (width %.1f, "
                     "length %.1f, height %.1f mm at the skin)",
                     measurement_name(worst_index), worst, out.bone_mm[worst_index], skin_mm[0],
                     skin_mm[1], skin_mm[2]);
  }
  if (out.mahalanobis > options.max_mahalanobis) {
    return diag.fail(Status::kImplausible,
                     "measurement fit: no plausible shape has these measurements together: the "
                     "closest is %.1f SD from the mean shape (limit %.1f; width %.1f, length "
                     "%.1f, height %.1f mm at the skin)",
                     out.mahalanobis, options.max_mahalanobis, skin_mm[0], skin_mm[1], skin_mm[2]);
  }
  if (!converged) {
    return diag.fail(Status::kNotConverged, "measurement fit: not converged after %u iterations",
                     iterations);
  }
  for (uint32_t k = 0; k < d; ++k) weights[k] = static_cast<float>(b_[k]);
  solved_ = true;
  return Status::kOk;
}

Status MeasurementFitter::solve_set(std::span<const MeasurementInput> inputs,
                                    const MeasurementSetOptions& options, std::span<float> weights,
                                    MeasurementSetReport* report, Diagnostics& diag) {
  solved_ = false;
  if (!ready()) {
    return diag.fail(Status::kInvalidArgument, "measurement fit: not initialised");
  }
  const uint32_t d = mode_count_;
  if (weights.size() < d) {
    return diag.fail(Status::kBufferTooSmall,
                     "measurement fit: room for %zu weights, the model "
                     "has %u modes",
                     weights.size(), d);
  }
  SSM_TRY(check_age(options.age_months, options.sex, diag));
  const bool with_age = options.age_months != -1;
  if ((!with_age && inputs.size() < 2) || inputs.size() > size_t{kMaxSetMeasurements}) {
    return diag.fail(Status::kInvalidArgument,
                     "measurement fit: %zu measurements given (a "
                     "template needs 2 to %d distinct ones; with an age and sex 0 to %d)",
                     inputs.size(), kMaxSetMeasurements, kMaxSetMeasurements);
  }
  SSM_TRY(check_set_options(options, diag));
  MeasurementSetReport out;
  age_prior(options.age_months, options.sex, options.soft_tissue_mm, &out.age_prior);
  Problem problem;
  problem.count = static_cast<int>(inputs.size());
  out.count = problem.count;
  bool seen[cranio::kRegistryMeasurementCount] = {};
  for (int i = 0; i < problem.count; ++i) {
    const MeasurementInput& input = inputs[size_t(i)];
    const cranio::MeasurementDefinition* def = cranio::measurement_definition(input.id);
    if (def == nullptr) {
      return diag.fail(Status::kInvalidArgument,
                       "measurement fit: measurement %d has the "
                       "unknown id %d (the registry has ids 0..%d)",
                       i, input.id, cranio::kRegistryMeasurementCount - 1);
    }
    if (seen[input.id]) {
      return diag.fail(Status::kInvalidArgument, "measurement fit: %s is given twice", def->name);
    }
    seen[input.id] = true;
    if (!std::isfinite(input.skin_mm) || !std::isfinite(input.sd_mm)) {
      return diag.fail(Status::kNonFinite,
                       "measurement fit: %s (value %g, sd %g) is not a "
                       "finite number",
                       def->name, input.skin_mm, input.sd_mm);
    }
    if (!(input.sd_mm >= 0 && input.sd_mm <= 100)) {
      return diag.fail(Status::kInvalidArgument,
                       "measurement fit: the SD of %s is %g mm (must "
                       "be in [0, 100] mm; 0 = the registry's %g mm)",
                       def->name, input.sd_mm, def->reading_sd_mm);
    }
    // With an age, the measurement's own norm at that age and sex where it has one.
    const AgePriorReport& prior = out.age_prior;
    double norm = 0, norm_sd = 0;
    const char* source = "";
    if (prior.applied && input.id == cranio::kHeadCircumference) {
      norm = prior.norms.head_circumference_mm;
      norm_sd = prior.norms.head_circumference_sd_mm;
      source = "WHO 2006";
    } else if (prior.applied && input.id == cranio::kHeadBreadth) {
      norm = prior.breadth_mm;
      norm_sd = prior.breadth_sd_mm;
      source = "from WHO 2006 circumference and the cephalic-index curve";
    } else if (prior.applied && input.id == cranio::kHeadLength) {
      norm = prior.length_mm;
      norm_sd = prior.length_sd_mm;
      source = "from WHO 2006 circumference and the cephalic-index curve";
    }
    if (norm > 0) {
      const double low = norm - 5 * norm_sd, high = norm + 5 * norm_sd;
      if (!(input.skin_mm >= low && input.skin_mm <= high)) {
        return diag.fail(Status::kImplausible,
                         "measurement fit: %s = %g mm is outside the accepted range %.1f..%.1f "
                         "mm for %d-month %s (the norm %.1f +- %.1f mm at the skin, %s, +- 5 SD)",
                         def->name, input.skin_mm, low, high, prior.age_months,
                         sex_plural(prior.sex), norm, norm_sd, source);
      }
    } else if (!(input.skin_mm >= def->min_mm && input.skin_mm <= def->max_mm)) {
      if (prior.applied) {
        return diag.fail(Status::kImplausible,
                         "measurement fit: %s = %g mm is outside the accepted range %g..%g mm "
                         "(no norm of its own by age: the range of 0-2 years, both sexes)",
                         def->name, input.skin_mm, def->min_mm, def->max_mm);
      }
      return diag.fail(Status::kImplausible,
                       "measurement fit: %s = %g mm is outside the accepted range %g..%g mm",
                       def->name, input.skin_mm, def->min_mm, def->max_mm);
    }
    const double tissue = def->soft_tissue_factor * options.soft_tissue_mm;
    out.id[i] = input.id;
    out.skin_mm[i] = input.skin_mm;
    out.bone_mm[i] = input.skin_mm - tissue;
    out.sd_mm[i] = input.sd_mm > 0 ? input.sd_mm : def->reading_sd_mm;
    if (!(out.bone_mm[i] > 0.25 * input.skin_mm)) {
      return diag.fail(Status::kImplausible,
                       "measurement fit: %s = %g mm leaves %g mm of bone after %g mm of soft "
                       "tissue",
                       def->name, input.skin_mm, out.bone_mm[i], tissue);
    }
    problem.id[i] = input.id;
    problem.target[i] = out.bone_mm[i];
    problem.sigma[i] = out.sd_mm[i];
  }
  problem.entries = problem.count;
  if (out.age_prior.applied) add_age_factors(out.age_prior.norms, options.soft_tissue_mm, &problem);
  const Control control{options.estimate_scale, options.log_scale_sd, options.max_iterations,
                        options.tolerance};
  uint32_t iterations = 0;
  bool converged = false;
  SSM_TRY(run(problem, control, &iterations, &converged, diag));
  set_prior_diagonal(control);
  const Status finished = finish(problem, out.fitted_mm, diag);
  {
    // Every registry measurement of the template, exact (the posterior pieces stay the
    // problem's: this evaluation writes no rows).
    Problem all;
    all.count = all.entries = cranio::kRegistryMeasurementCount;
    for (int i = 0; i < all.count; ++i) all.id[i] = i;
    double g[cranio::kRegistryMeasurementCount];
    scan_all_ = true;
    evaluate(all, b_, 0, g, nullptr);
    for (int i = 0; i < all.count; ++i) out.template_mm[i] = last_scale_ * g[i];
    if (out.age_prior.applied) {
      out.age_prior.template_head_circumference_bone_mm =
          out.template_mm[cranio::kHeadCircumference];
      out.age_prior.template_cephalic_index =
          100 * g[cranio::kHeadBreadth] / g[cranio::kHeadLength];
    }
    // That evaluation left the frame at the solution; the template is s (mean + P b).
    for (int l = 0; l < 4; ++l) {
      for (int c = 0; c < 3; ++c) {
        const double* row = landmark_jacobian_ + (3 * l + c) * size_t{d};
        double value = landmark_mean_[3 * l + c];
        for (uint32_t k = 0; k < d; ++k) value += row[k] * b_[k];
        out.landmarks_mm[3 * l + c] = last_scale_ * value;
      }
    }
    // The frame written out is right-handed with forward towards the nasion: where up had to
    // be flipped towards the vertex, lateral and forward turn with it (as in
    // cranio::measure_definitions()).
    for (int c = 0; c < 3; ++c) {
      out.head_frame[c] = last_scale_ * origin_[c];
      out.head_frame[3 + c] = up_sign_ * lateral_[c];
      out.head_frame[6 + c] = up_sign_ * forward_[c];
      out.head_frame[9 + c] = up_[c];
    }
  }
  out.scale = last_scale_;
  out.mahalanobis = weights_mahalanobis();
  out.iterations = iterations;
  out.converged = converged;
  double worst = 0;
  int worst_index = 0;
  for (int i = 0; i < problem.count; ++i) {
    out.residual_mm[i] = out.fitted_mm[i] - out.bone_mm[i];
    if (std::fabs(out.residual_mm[i]) > worst) {
      worst = std::fabs(out.residual_mm[i]);
      worst_index = i;
    }
  }
  if (report != nullptr) *report = out;
  if (finished != Status::kOk) return finished;
  const char* worst_name = cranio::measurement_definition(out.id[worst_index])->name;
  if (worst > options.max_residual_mm) {
    return diag.fail(Status::kImplausible,
                     "measurement fit: no plausible shape has these measurements together: "
                     "%s comes out %.2f mm from its bone-level value %.2f mm",
                     worst_name, worst, out.bone_mm[worst_index]);
  }
  if (out.mahalanobis > options.max_mahalanobis) {
    return diag.fail(Status::kImplausible,
                     "measurement fit: no plausible shape has these measurements together: the "
                     "closest is %.1f SD from the mean shape (limit %.1f)",
                     out.mahalanobis, options.max_mahalanobis);
  }
  if (!converged) {
    return diag.fail(Status::kNotConverged, "measurement fit: not converged after %u iterations",
                     iterations);
  }
  for (uint32_t k = 0; k < d; ++k) weights[k] = static_cast<float>(b_[k]);
  solved_ = true;
  return Status::kOk;
}

Status MeasurementFitter::vertices(std::span<float> out, Diagnostics& diag) const {
  const size_t m3 = 3 * size_t{view_.point_count};
  if (!solved_) return diag.fail(Status::kInvalidArgument, "measurement fit: no solution yet");
  if (out.size() < m3) {
    return diag.fail(Status::kBufferTooSmall,
                     "measurement fit: room for %zu floats, the "
                     "template needs %zu",
                     out.size(), m3);
  }
  // x = s (mean + P b): one matrix-vector product over the mode-major modes (Eigen, into
  // caller memory: no temporaries).
  const auto d = static_cast<Eigen::Index>(mode_count_);
  Eigen::Map<Eigen::VectorXf> weights(float_vector_[0], d);
  for (Eigen::Index k = 0; k < d; ++k) weights(k) = static_cast<float>(b_[k]);
  Eigen::Map<Eigen::VectorXf> x(out.data(), static_cast<Eigen::Index>(m3));
  const Eigen::Map<const Eigen::MatrixXf> modes(view_.modes.data(), static_cast<Eigen::Index>(m3),
                                                d);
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
    return diag.fail(Status::kBufferTooSmall,
                     "measurement fit: room for %zu floats, one per "
                     "vertex needs %u",
                     out.size(), m);
  }
  // Cov(x_v) = J_v D^-1 J_v^T - B_v S^-1 B_v^T with J_v = [s P_v, x_v], B = J D^-1 A^T =
  // s P G_b + x G_s^T (G = D^-1 A^T). The products stream over the mode-major modes.
  float* x = posterior_scratch_;        // 3m: the template
  float* pg = posterior_scratch_ + m3;  // N x 3m: columns of P G_b
  const int rows = posterior_rows_;
  if (vertices(std::span<float>(x, m3), diag) != Status::kOk) return diag.code();
  const Eigen::Map<const Eigen::MatrixXf> modes(view_.modes.data(), static_cast<Eigen::Index>(m3),
                                                static_cast<Eigen::Index>(d));
  Eigen::Map<Eigen::VectorXf> gain(float_vector_[1], static_cast<Eigen::Index>(d));
  for (int i = 0; i < rows; ++i) {
    for (uint32_t k = 0; k < d; ++k) gain(k) = static_cast<float>(gain_[k * rows + i]);
    Eigen::Map<Eigen::VectorXf>(pg + i * m3, static_cast<Eigen::Index>(m3)).noalias() =
        modes * gain;
  }
  const double s = last_scale_;
  const double scale_variance = 1.0 / diagonal_[d];
  for (uint32_t v = 0; v < m; ++v) {
    const float* xv = x + 3 * size_t{v};
    double bv[3 * kMaxResidualRows];  // row c, column i
    for (int c = 0; c < 3; ++c) {
      for (int i = 0; i < rows; ++i) {
        bv[rows * c + i] = s * pg[i * m3 + 3 * size_t{v} + c] + xv[c] * gain_[d * rows + i];
      }
    }
    const double xx = double{xv[0]} * xv[0] + double{xv[1]} * xv[1] + double{xv[2]} * xv[2];
    double variance = s * s * prior_variance_[v] + xx * scale_variance;
    for (int c = 0; c < 3; ++c) {
      const double* row = bv + rows * c;
      for (int i = 0; i < rows; ++i) {
        double si = 0;
        for (int j = 0; j < rows; ++j) si += posterior_inner_[rows * i + j] * row[j];
        variance -= row[i] * si;
      }
    }
    out[v] = static_cast<float>(std::sqrt(std::max(variance, 0.0)));
  }
  return Status::kOk;
}

}  // namespace ssm::fit
