#include "fit/surface_fitter.h"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/result.h"

namespace ssm::fit {
namespace {

// Jacobian rows per blocked rank update: large enough for Eigen's kernels, small enough that
// their packing buffers stay on the stack (EIGEN_STACK_ALLOCATION_LIMIT) - no heap.
constexpr Eigen::Index kChunk = 64;
constexpr uint32_t kNone = UINT32_MAX;
// Each start candidate's trial (fit()): Gauss-Newton steps at most, the truncation of its score
// (model RMS radii) and the relative lead a later candidate needs.
constexpr uint32_t kTrialBudget = 30;
constexpr double kTrialTruncation = 0.1;
constexpr double kTrialTie = 1e-3;
constexpr uint32_t kTrialPoints = 1000;  // target points of a trial (a subsample)
// The lead a turned candidate's full fit needs over the plain fit's (fit()): below kFitLead
// times its score, less kFitLeadFloor squared truncation distances - round-off of an exact fit
// decides nothing.
constexpr double kFitLead = 0.8;
constexpr double kFitLeadFloor = 1e-3;

using Eigen::Map;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;

template <typename T>
size_t array_bytes(size_t count) {
  return count * sizeof(T) + alignof(T);
}

template <typename T>
bool take(Arena& arena, size_t count, T** out) {
  std::span<T> span;
  if (arena.allocate_array(count, &span) != Status::kOk) return false;
  *out = span.data();
  return true;
}

// M = F^T F for a symmetric positive semi-definite 3x3 M (xx yy zz xy xz yz): the columns of
// its Cholesky factor, with pivots below `floor` treated as zero (rank-deficient M: a vertex
// paired along one or two normals only).
int factor_rows(const double* a, double rows[3][3]) {
  const double floor = 1e-14 * (a[0] + a[1] + a[2]);
  int count = 0;
  const double l00 = a[0] > floor ? std::sqrt(a[0]) : 0.0;
  const double l10 = l00 > 0 ? a[3] / l00 : 0.0;
  const double l20 = l00 > 0 ? a[4] / l00 : 0.0;
  const double d11 = a[1] - l10 * l10;
  const double l11 = d11 > floor ? std::sqrt(d11) : 0.0;
  const double l21 = l11 > 0 ? (a[5] - l20 * l10) / l11 : 0.0;
  const double d22 = a[2] - l20 * l20 - l21 * l21;
  const double l22 = d22 > floor ? std::sqrt(d22) : 0.0;
  if (l00 > 0) {
    rows[count][0] = l00, rows[count][1] = l10, rows[count][2] = l20;
    ++count;
  }
  if (l11 > 0) {
    rows[count][0] = 0, rows[count][1] = l11, rows[count][2] = l21;
    ++count;
  }
  if (l22 > 0) {
    rows[count][0] = 0, rows[count][1] = 0, rows[count][2] = l22;
    ++count;
  }
  return count;
}

// Adds w n n^T and w n r to a 9-slot aggregate.
void add_plane(double* slot, const Vector3d& n, double r, double w) {
  slot[0] += w * n.x() * n.x();
  slot[1] += w * n.y() * n.y();
  slot[2] += w * n.z() * n.z();
  slot[3] += w * n.x() * n.y();
  slot[4] += w * n.x() * n.z();
  slot[5] += w * n.y() * n.z();
  slot[6] += w * n.x() * r;
  slot[7] += w * n.y() * r;
  slot[8] += w * n.z() * r;
}

Vector3d triangle_normal(const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  const Vector3d n = (b - a).cross(c - a);
  const double length = n.norm();
  return length > 0 ? Vector3d(n / length) : Vector3d::Zero();
}

Vector3d float_point(const float* p) { return Vector3d(p[0], p[1], p[2]); }

// The Table 6.1 summary (query/distance_summary.h); sorts the samples (by
// distance, through the index-free pair arrays: distances and weights swapped together).
query::DistanceSummary summarise(double* distance, double* weight, size_t count,
                                 query::DistanceSums* sums) {
  // Sort (distance, weight) pairs by distance with an in-place heap sort on two arrays: no
  // scratch, O(count log count).
  auto swap_at = [&](size_t i, size_t j) {
    std::swap(distance[i], distance[j]);
    std::swap(weight[i], weight[j]);
  };
  auto sift = [&](size_t root, size_t end) {
    while (2 * root + 1 < end) {
      size_t child = 2 * root + 1;
      if (child + 1 < end && distance[child] < distance[child + 1]) ++child;
      if (!(distance[root] < distance[child])) return;
      swap_at(root, child);
      root = child;
    }
  };
  for (size_t i = count / 2; i-- > 0;) sift(i, count);
  for (size_t end = count; end > 1; --end) {
    swap_at(0, end - 1);
    sift(0, end - 1);
  }
  return query::summarise_sorted(
      count, [distance](size_t i) { return distance[i]; }, [weight](size_t i) { return weight[i]; },
      sums);
}

// The options, each by name: finite and in range.
Status check_options(const SurfaceFitterOptions& o, Diagnostics& diag) {
  if (!(o.noise_sd_mm >= 0 && o.noise_sd_mm <= 1e4)) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: option noise_sd_mm is %g (must be finite, in [0, 1e4] mm; 0: "
                     "the model's own)",
                     o.noise_sd_mm);
  }
  if (!(o.max_mahalanobis >= 0 && o.max_mahalanobis <= 1000)) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: option max_mahalanobis is %g (must be finite, in [0, 1000]; 0: "
                     "the model's default)",
                     o.max_mahalanobis);
  }
  if (o.mahalanobis_policy != MahalanobisPolicy::kRefuse &&
      o.mahalanobis_policy != MahalanobisPolicy::kConstrain) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: option mahalanobis_policy is %u (must be 0 refuse or 1 "
                     "constrain)",
                     static_cast<unsigned>(o.mahalanobis_policy));
  }
  if (o.max_iterations == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: option max_iterations is 0 (must be "
                     ">= 1)");
  }
  if (!(o.tolerance >= 0 && o.tolerance < 1)) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: option tolerance is %g (must be finite and in [0, 1))",
                     o.tolerance);
  }
  if (o.coarse_levels > 2) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: option coarse_levels is %u (must be 0, 1 or 2)",
                     o.coarse_levels);
  }
  if (!(o.landmark_weight >= 0 && o.landmark_weight <= 1e6)) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: option landmark_weight is %g (must be finite, in [0, 1e6])",
                     o.landmark_weight);
  }
  if (!o.landmarks.empty() && o.landmarks.size() != 9) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: %zu landmark coordinates given (needs 9: porion left, porion "
                     "right, nasion, or none)",
                     o.landmarks.size());
  }
  for (size_t i = 0; i < o.landmarks.size(); ++i) {
    if (!std::isfinite(o.landmarks[i])) {
      return diag.fail(Status::kNonFinite,
                       "surface fit: landmark %s has a NaN or infinite coordinate",
                       i < 3 ? "porion left" : (i < 6 ? "porion right" : "nasion"));
    }
  }
  if (!(o.overrelaxation >= 1 && o.overrelaxation <= 16)) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: option overrelaxation is %g (must be finite and in [1, 16])",
                     o.overrelaxation);
  }
  return Status::kOk;
}

// Principal standard deviations (descending) of weighted points about `centre`.
template <typename Point>
Vector3d principal_spreads(uint32_t count, Point point, const double* weight, double total,
                           const Vector3d& centre) {
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (uint32_t j = 0; j < count; ++j) {
    const Vector3d r = point(j) - centre;
    covariance += weight[j] * (r * r.transpose());
  }
  covariance /= total;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance, Eigen::EigenvaluesOnly);
  const Vector3d ascending = eigen.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return Vector3d(ascending(2), ascending(1), ascending(0));
}

// Every output finite, and the scale within [kMinPlausibleScale, kMaxPlausibleScale].
Status check_result(const SurfaceFitResult& r, const double* b, uint32_t d, const double* placed,
                    uint32_t m, Diagnostics& diag) {
  bool finite = std::isfinite(r.transform.scale) && r.transform.rotation.allFinite() &&
                r.transform.translation.allFinite() && std::isfinite(r.energy) &&
                std::isfinite(r.mahalanobis) && std::isfinite(r.average_symmetric) &&
                std::isfinite(r.rms_symmetric) && std::isfinite(r.max_symmetric);
  for (const query::DistanceSummary* s : {&r.model_to_target, &r.target_to_model}) {
    finite = finite && std::isfinite(s->mean) && std::isfinite(s->median) &&
             std::isfinite(s->rms) && std::isfinite(s->max) && std::isfinite(s->weight);
  }
  for (uint32_t k = 0; k < d && finite; ++k) {
    finite = std::isfinite(static_cast<float>(b[k]));
  }
  for (size_t i = 0; i < 3 * size_t{m} && finite; ++i) {
    finite = std::isfinite(static_cast<float>(placed[i]));
  }
  if (!finite) {
    return diag.fail(Status::kNonFinite,
                     "surface fit: the result is not finite (scale %g, energy %g mm^2, "
                     "Mahalanobis %g): nothing was written",
                     r.transform.scale, r.energy, r.mahalanobis);
  }
  if (!(r.transform.scale >= kMinPlausibleScale && r.transform.scale <= kMaxPlausibleScale)) {
    return diag.fail(Status::kImplausible,
                     "surface fit: the fitted scale %g is outside the plausible band [%g, %g] "
                     "(the model's modes carry its population's size in its own units, mm): the "
                     "target is another object or in other units; nothing was written",
                     r.transform.scale, kMinPlausibleScale, kMaxPlausibleScale);
  }
  return Status::kOk;
}

// Flags the open boundary of a triangle list: edge k of a triangle (corners c_k, c_k+1) is on
// it when no other triangle has that edge, and its corners are boundary vertices. keys: 3t
// scratch (sorted in place: no allocation).
void mark_boundary(const uint32_t* triangles, size_t count, uint64_t* keys, uint8_t* edges,
                   uint8_t* vertices, size_t vertex_count) {
  auto key = [&](size_t t, int k) {
    const uint64_t a = triangles[3 * t + k], b = triangles[3 * t + (k + 1) % 3];
    return std::min(a, b) << 32 | std::max(a, b);
  };
  for (size_t t = 0; t < count; ++t) {
    for (int k = 0; k < 3; ++k) keys[3 * t + k] = key(t, k);
  }
  std::sort(keys, keys + 3 * count);
  std::fill(vertices, vertices + vertex_count, uint8_t{0});
  for (size_t t = 0; t < count; ++t) {
    edges[t] = 0;
    for (int k = 0; k < 3; ++k) {
      const uint64_t e = key(t, k);
      const uint64_t* first = std::lower_bound(keys, keys + 3 * count, e);
      const bool shared = first + 1 < keys + 3 * count && first[1] == e;
      if (shared) continue;
      edges[t] |= static_cast<uint8_t>(1u << k);
      vertices[triangles[3 * t + k]] = 1;
      vertices[triangles[3 * t + (k + 1) % 3]] = 1;
    }
  }
}

// Robust pairing: the bound is kRobustSigmas robust standard deviations (1.4826 x the median
// unsigned distance of the model's vertices to the target), at least kMinRobustBoundMm; the
// pairs fade out over its outer half, so a pair within 3 robust SD (at least 2 mm: the scale of
// a good fit's own residuals) pulls with its full weight - a clean target is fitted as without
// the robust pairing; normals agree when their angle is below 60 degrees.
constexpr double kRobustSigmas = 6.0;
constexpr double kMinRobustBoundMm = 4.0;
constexpr double kNormalAgreement = 0.5;
// A model vertex this many edge rings or fewer from the model's own open boundary that pairs
// with the target's boundary meets the matching rim (a skull surface ends where the model
// does, give or take its rim's fit), not a hole: it still pulls.
constexpr uint8_t kRimRings = 3;

}  // namespace

bool SurfaceFitter::on_boundary(const uint8_t* triangle_edges, const uint8_t* vertex_flags,
                                const uint32_t* corners, double u, double v) {
  constexpr double kEdge = 1e-9;
  const double bary[3] = {1 - u - v, u, v};
  for (int k = 0; k < 3; ++k) {
    // Edge k (c_k, c_k+1) is opposite corner k+2; a corner with weight ~1 is that vertex.
    if ((triangle_edges[0] >> k & 1) != 0 && bary[(k + 2) % 3] <= kEdge) return true;
    if (vertex_flags[corners[k]] == 1 && bary[k] >= 1 - kEdge) return true;
  }
  return false;
}

double SurfaceFitter::robust_bound(uint32_t vertex_stride, std::span<const uint8_t> roi) {
  size_t count = 0;
  for (uint32_t v = 0; v < point_count_; v += vertex_stride) {
    if ((!roi.empty() && roi[v] == 0) || !(model_area_[v] > 0)) continue;
    if (!(forward_squared_[v] >= 0)) continue;
    sample_distance_[count++] = forward_squared_[v];
  }
  if (count == 0) return INFINITY;
  std::nth_element(sample_distance_, sample_distance_ + count / 2, sample_distance_ + count);
  const double sigma = 1.4826 * std::sqrt(sample_distance_[count / 2]);
  return std::max(kRobustSigmas * sigma, kMinRobustBoundMm);
}

size_t SurfaceFitter::workspace_bytes(const model::ModelView& view, uint32_t max_points,
                                      uint32_t max_triangles) {
  if (view.triangles.empty() || view.point_count == 0 || max_points == 0) return 0;
  const size_t m = view.point_count, d = view.mode_count, u = 7 + d;
  const auto triangles = static_cast<uint32_t>(view.triangle_count());
  const size_t samples = std::max<size_t>(m, max_points);
  return array_bytes<double>(3 * m * d) + 5 * array_bytes<double>(3 * m) +
         2 * array_bytes<double>(m) + array_bytes<double>(3 * size_t{triangles}) +
         2 * array_bytes<double>(9 * m) + array_bytes<double>(u * kChunk) +
         2 * array_bytes<double>(u * u) + 2 * array_bytes<double>(u) + 2 * array_bytes<double>(d) +
         array_bytes<uint32_t>(m) + array_bytes<uint32_t>(max_points) +
         array_bytes<double>(max_points) + 2 * array_bytes<double>(samples) +
         array_bytes<double>(m) + array_bytes<double>(max_points) + array_bytes<double>(3 * m) +
         array_bytes<uint8_t>(max_points) +
         bvh::ClosestPointTree<double>::bytes_required(triangles) +
         bvh::ClosestPointTree<float>::bytes_required(std::max(max_points, max_triangles)) +
         InitialAligner::workspace_bytes() + 2 * array_bytes<float>(3 * size_t{max_points}) +
         array_bytes<double>(2 * m) + array_bytes<double>(2 * size_t{max_points}) +
         array_bytes<uint8_t>(triangles) + array_bytes<uint8_t>(m) +
         array_bytes<uint8_t>(std::max(max_triangles, 1u)) + array_bytes<uint8_t>(max_points) +
         array_bytes<uint64_t>(3 * size_t{std::max(triangles, max_triangles)});
}

Status SurfaceFitter::init(const model::ModelView& view, uint32_t max_points,
                           uint32_t max_triangles, Arena& arena, Diagnostics& diag,
                           unsigned threads) {
  point_count_ = 0;
  if (view.triangles.empty() || view.point_count == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fitter: the model has no triangles (a surface fit needs the "
                     "model's surface)");
  }
  if (max_points == 0) {
    return diag.fail(Status::kInvalidArgument, "surface fitter: max_points is 0");
  }
  const size_t m = view.point_count, d = view.mode_count, u = 7 + d;
  const auto triangles = static_cast<uint32_t>(view.triangle_count());
  const size_t samples = std::max<size_t>(m, max_points);
  const bool taken =
      take(arena, 3 * m * d, &modes_) && take(arena, 3 * m, &mean_) &&
      take(arena, 3 * m, &shape_) && take(arena, 3 * m, &placed_) && take(arena, 3 * m, &y_) &&
      take(arena, 3 * m, &vertex_normals_) && take(arena, m, &model_area_) &&
      take(arena, m, &thickness_) && take(arena, 3 * size_t{triangles}, &model_normals_) &&
      take(arena, 9 * m, &aggregate_) && take(arena, 9 * m, &reverse_) &&
      take(arena, u * kChunk, &rows_) && take(arena, u * u, &normal_) &&
      take(arena, u * u, &factor_) && take(arena, u, &gradient_) &&
      take(arena, u, &previous_step_) && take(arena, d, &b_) && take(arena, d, &saved_b_) &&
      take(arena, m, &model_partner_) && take(arena, max_points, &target_partner_) &&
      take(arena, max_points, &target_weight_) && take(arena, samples, &sample_distance_) &&
      take(arena, samples, &sample_weight_) && take(arena, m, &forward_squared_) &&
      take(arena, max_points, &backward_squared_) && take(arena, 3 * m, &forward_point_) &&
      take(arena, max_points, &reverse_corner_) &&
      model_tree_.init(triangles, arena) == Status::kOk &&
      target_tree_.init(std::max(max_points, max_triangles), arena) == Status::kOk &&
      aligner_.init(arena) == Status::kOk && take(arena, 3 * size_t{max_points}, &scaled_target_) &&
      take(arena, 3 * size_t{max_points}, &target_normals_) && take(arena, 2 * m, &forward_bary_) &&
      take(arena, 2 * size_t{max_points}, &reverse_bary_) &&
      take(arena, triangles, &model_edge_boundary_) && take(arena, m, &model_vertex_boundary_) &&
      take(arena, std::max(max_triangles, 1u), &target_edge_boundary_) &&
      take(arena, max_points, &target_vertex_boundary_) &&
      take(arena, 3 * size_t{std::max(triangles, max_triangles)}, &edge_keys_);
  if (!taken) {
    return diag.fail(Status::kOutOfMemory, "surface fitter: needs %zu arena bytes, %zu are free",
                     workspace_bytes(view, max_points, max_triangles), arena.available());
  }
  view_ = view;
  mode_count_ = view.mode_count;
  max_points_ = max_points;
  max_triangles_ = max_triangles;
  // P vertex-major: the rows of one vertex are contiguous for the per-vertex Jacobian blocks.
  for (size_t k = 0; k < d; ++k) {
    for (size_t i = 0; i < 3 * m; ++i) modes_[i * d + k] = view.modes[k * 3 * m + i];
  }
  for (size_t i = 0; i < 3 * m; ++i) mean_[i] = placed_[i] = view.mean[i];
  for (size_t v = 0; v < m; ++v) model_area_[v] = 0;
  for (size_t t = 0; t < triangles; ++t) {
    const uint32_t* c = &view.triangles[3 * t];
    const Vector3d a = Map<const Vector3d>(mean_ + 3 * size_t{c[0]});
    const Vector3d b = Map<const Vector3d>(mean_ + 3 * size_t{c[1]});
    const Vector3d e = Map<const Vector3d>(mean_ + 3 * size_t{c[2]});
    const double third = (b - a).cross(e - a).norm() / 6.0;
    for (int k = 0; k < 3; ++k) model_area_[c[k]] += third;
  }
  mark_boundary(view.triangles.data(), triangles, edge_keys_, model_edge_boundary_,
                model_vertex_boundary_, m);
  // The rim band: vertices within kRimRings edge rings of the model's open boundary get
  // 2..kRimRings+1 (the boundary itself 1), see pair().
  for (uint8_t ring = 1; ring <= kRimRings; ++ring) {
    for (size_t t = 0; t < triangles; ++t) {
      const uint32_t* c = &view.triangles[3 * t];
      if (model_vertex_boundary_[c[0]] != ring && model_vertex_boundary_[c[1]] != ring &&
          model_vertex_boundary_[c[2]] != ring) {
        continue;
      }
      for (int k = 0; k < 3; ++k) {
        if (model_vertex_boundary_[c[k]] == 0) model_vertex_boundary_[c[k]] = ring + 1;
      }
    }
  }
  constexpr const char* kLandmarkNames[kLandmarks] = {"porion_left", "porion_right", "nasion"};
  for (int k = 0; k < kLandmarks; ++k) {
    model_landmark_[k] = view.find_landmark(kLandmarkNames[k]);
  }
  // Built once on the mean; every fit refits it to the moving instance.
  if (model_tree_.build_triangles(placed_, view.triangles.data(), triangles) != Status::kOk) {
    return diag.fail(Status::kInternal, "surface fitter: the model tree could not be built");
  }
  own_pool_.stop();
  pool_ = &own_pool_;
  if (threads != 1 && own_pool_.start(threads, diag) != Status::kOk) {
    return diag.add_context("surface fitter: ");
  }
  point_count_ = view.point_count;
  return Status::kOk;
}

void SurfaceFitter::place(const model::Similarity& transform) {
  const Eigen::Index m3 = 3 * Eigen::Index{point_count_};
  Map<VectorXd> shape(shape_, m3);
  shape.noalias() = Map<const MatrixXd>(modes_, mode_count_, m3).transpose() *
                    Map<const VectorXd>(b_, mode_count_);
  shape += Map<const VectorXd>(mean_, m3);
  const Eigen::Matrix3d sr = transform.scale * transform.rotation;
  for (uint32_t v = 0; v < point_count_; ++v) {
    Map<Vector3d>(placed_ + 3 * size_t{v}) =
        sr * Map<const Vector3d>(shape_ + 3 * size_t{v}) + transform.translation;
  }
}

void SurfaceFitter::update_model_normals() {
  const size_t triangles = view_.triangle_count();
  std::fill(vertex_normals_, vertex_normals_ + 3 * size_t{point_count_}, 0.0);
  for (size_t t = 0; t < triangles; ++t) {
    const uint32_t* c = &view_.triangles[3 * t];
    const Vector3d a = Map<const Vector3d>(placed_ + 3 * size_t{c[0]});
    const Vector3d area_normal = (Map<const Vector3d>(placed_ + 3 * size_t{c[1]}) - a)
                                     .cross(Map<const Vector3d>(placed_ + 3 * size_t{c[2]}) - a);
    const double length = area_normal.norm();
    Map<Vector3d>(model_normals_ + 3 * t) =
        length > 0 ? Vector3d(area_normal / length) : Vector3d::Zero();
    // Area-weighted vertex normals, for the model -> point-cloud residuals.
    for (int k = 0; k < 3; ++k) Map<Vector3d>(vertex_normals_ + 3 * size_t{c[k]}) += area_normal;
  }
  for (uint32_t v = 0; v < point_count_; ++v) {
    Map<Vector3d> normal(vertex_normals_ + 3 * size_t{v});
    const double length = normal.norm();
    if (length > 0) normal /= length;
  }
}

void SurfaceFitter::query_forward(size_t begin, size_t end) {
  bvh::ClosestHit hit, guess;
  for (size_t index = begin; index < end; ++index) {
    const auto v = static_cast<uint32_t>(index * job_.vertex_stride);
    if ((!job_.roi.empty() && job_.roi[v] == 0) || !(model_area_[v] > 0)) continue;
    const double* x = placed_ + 3 * size_t{v};
    double radius = INFINITY;
    if (model_partner_[v] != kNone) {
      radius = std::sqrt(target_tree_.squared_distance_to(x, model_partner_[v], &guess));
    }
    if (!target_tree_.closest(x, radius, &hit) && !target_tree_.closest(x, INFINITY, &hit)) {
      forward_squared_[v] = NAN;
      continue;
    }
    model_partner_[v] = hit.element;
    forward_squared_[v] = hit.squared_distance;
    for (int c = 0; c < 3; ++c) forward_point_[3 * size_t{v} + c] = hit.point[c];
    forward_bary_[2 * size_t{v}] = hit.u;
    forward_bary_[2 * size_t{v} + 1] = hit.v;
  }
}

void SurfaceFitter::query_reverse(size_t begin, size_t end) {
  bvh::ClosestHit hit, guess;
  const uint32_t model_triangles = model_tree_.element_count();
  const float* target = job_.target;
  for (size_t index = begin; index < end; ++index) {
    const auto i = static_cast<uint32_t>(index * job_.stride);
    const uint32_t j = target_is_mesh_ ? i : target_tree_.element_in_leaf_order(i);
    if (!(target_weight_[j] > 0)) continue;
    const double q[3] = {target[3 * size_t{j}], target[3 * size_t{j} + 1],
                         target[3 * size_t{j} + 2]};
    double radius = INFINITY;
    if (target_partner_[j] < model_triangles) {
      radius = std::sqrt(model_tree_.squared_distance_to(q, target_partner_[j], &guess));
    }
    if (!model_tree_.closest(q, radius, &hit) && !model_tree_.closest(q, INFINITY, &hit)) {
      backward_squared_[j] = NAN;
      continue;
    }
    target_partner_[j] = hit.element;
    backward_squared_[j] = hit.squared_distance;
    const double bary[3] = {1 - hit.u - hit.v, hit.u, hit.v};
    reverse_bary_[2 * size_t{j}] = hit.u;
    reverse_bary_[2 * size_t{j} + 1] = hit.v;
    reverse_corner_[j] =
        bary[0] >= bary[1] ? (bary[0] >= bary[2] ? 0 : 2) : (bary[1] >= bary[2] ? 1 : 2);
  }
}

double SurfaceFitter::pair(std::span<const float> target, std::span<const uint32_t> triangles,
                           std::span<const uint8_t> roi, uint32_t stride, uint32_t vertex_stride,
                           bool aggregate) {
  const uint32_t m = point_count_;
  const auto n = static_cast<uint32_t>(target.size() / 3);
  auto in_roi = [&](uint32_t v) { return roi.empty() || roi[v] != 0; };
  // The closest-point queries (the cost) run on the pool, each writing only its own sample's
  // slots; the sums and aggregates follow in one thread in a fixed order, so the result does
  // not depend on the thread count.
  job_.target = target.data();
  job_.roi = roi;
  job_.stride = stride;
  job_.vertex_stride = vertex_stride;
  const size_t forward_count = (size_t{m} + vertex_stride - 1) / vertex_stride;
  const size_t reverse_count = (size_t{n} + stride - 1) / stride;
  pool_->parallel_for(
      forward_count, 256,
      [](void* self, size_t begin, size_t end, unsigned) {
        static_cast<SurfaceFitter*>(self)->query_forward(begin, end);
      },
      this);
  pool_->parallel_for(
      reverse_count, 256,
      [](void* self, size_t begin, size_t end, unsigned) {
        static_cast<SurfaceFitter*>(self)->query_reverse(begin, end);
      },
      this);
  if (aggregate) {
    std::fill(aggregate_, aggregate_ + 9 * size_t{m}, 0.0);
    std::fill(reverse_, reverse_ + 9 * size_t{m}, 0.0);
  }
  // Robust pairing: the distance bound from this pairing's model -> target distances.
  // It only tightens during a fit (a bound that breathes with the residuals keeps the set of
  // pairs - and E - from settling), and pairs fade out over its outer half instead of dropping:
  // the taper keeps E continuous as the pairs move.
  if (robust_) {
    const double bound = robust_bound(vertex_stride, roi);
    bound_squared_ = std::min(bound_squared_, bound * bound);
  }
  auto taper = [&](double squared) {
    if (!robust_ || squared <= 0.25 * bound_squared_) return 1.0;
    if (!(squared < bound_squared_)) return 0.0;
    const double half = 0.5 * std::sqrt(bound_squared_);
    const double x = (std::sqrt(squared) - half) / half;
    return (1 - x * x) * (1 - x * x);
  };
  // Model -> target: every (vertex_stride-th) ROI vertex with area (robust: not paired with
  // the target's open boundary - a hole - and normals agreeing). No distance bound here: the
  // model covers only what it describes, so a far vertex is a misfit to pull in, not extra
  // anatomy (trimming it left the ROI fits of pathological skulls 20 % farther off).
  double forward = 0, forward_used = 0;
  for (uint32_t v = 0; v < m; v += vertex_stride) {
    if (!in_roi(v) || !(model_area_[v] > 0) || !(forward_squared_[v] >= 0)) continue;
    Vector3d normal = Map<const Vector3d>(vertex_normals_ + 3 * size_t{v});
    if (target_is_mesh_) {
      const uint32_t partner = model_partner_[v];
      const uint32_t* c = &triangles[3 * size_t{partner}];
      const Vector3d target_normal = triangle_normal(float_point(&target[3 * size_t{c[0]}]),
                                                     float_point(&target[3 * size_t{c[1]}]),
                                                     float_point(&target[3 * size_t{c[2]}]));
      if (robust_ &&
          (orientation_ * target_normal.dot(normal) < kNormalAgreement ||
           (model_vertex_boundary_[v] == 0 &&
            on_boundary(target_edge_boundary_ + partner, target_vertex_boundary_, c,
                        forward_bary_[2 * size_t{v}], forward_bary_[2 * size_t{v} + 1])))) {
        continue;
      }
      normal = target_normal;
    }
    const double w = model_area_[v] / model_total_;
    forward_used += w;
    forward += w * forward_squared_[v];
    if (!aggregate) continue;
    const Vector3d r = Map<const Vector3d>(placed_ + 3 * size_t{v}) -
                       Map<const Vector3d>(forward_point_ + 3 * size_t{v});
    double* slot = aggregate_ + 9 * size_t{v};
    if (target_is_mesh_) {
      add_plane(slot, normal, normal.dot(r), w);
    } else {
      // A cloud has no normals: the plane is the model's own tangent plane at x_v.
      const Vector3d normal = Map<const Vector3d>(vertex_normals_ + 3 * size_t{v});
      add_plane(slot, normal, normal.dot(r), w);
    }
  }
  // Target -> model: each (subsampled) point to its closest model triangle, assigned to that
  // triangle's dominant corner. Cloud points are visited in the target tree's leaf order: every
  // stride-th is then an even subsample, and consecutive queries walk the same model nodes.
  double used = 0, backward = 0, total = 0;
  uint32_t counts[5] = {0, 0, 0, 0, 0};  // used, outside ROI, on boundary, far, normals
  for (uint32_t i = 0; i < n; i += stride) {
    const uint32_t j = target_is_mesh_ ? i : target_tree_.element_in_leaf_order(i);
    double w = target_weight_[j];
    if (!(w > 0) || !(backward_squared_[j] >= 0)) continue;
    total += w;
    const uint32_t f = target_partner_[j];
    const uint32_t* c = &view_.triangles[3 * size_t{f}];
    // With an ROI a target point counts only when its closest model point lies on a triangle
    // inside the ROI (all three corners): points nearest to the excluded part - the
    // pathology - or to the ROI's border pull nothing.
    if (!in_roi(c[0]) || !in_roi(c[1]) || !in_roi(c[2])) {
      ++counts[1];
      continue;
    }
    // Robust: a point whose closest model point is on the model's open boundary is anatomy
    // the model does not cover (a face, the skull base); one beyond the bound or facing
    // another way (the inner table of a skull, a table under the head) is no partner either.
    if (robust_) {
      if (on_boundary(model_edge_boundary_ + f, model_vertex_boundary_, c,
                      reverse_bary_[2 * size_t{j}], reverse_bary_[2 * size_t{j} + 1])) {
        ++counts[2];
        continue;
      }
      if (backward_squared_[j] > bound_squared_) {
        ++counts[3];
        continue;
      }
      if (target_is_mesh_ &&
          orientation_ * Map<const Eigen::Vector3f>(target_normals_ + 3 * size_t{j})
                             .cast<double>()
                             .dot(Map<const Vector3d>(model_normals_ + 3 * size_t{f})) <
              kNormalAgreement) {
        ++counts[4];
        continue;
      }
    }
    ++counts[0];
    w *= taper(backward_squared_[j]);
    used += w;
    backward += w * backward_squared_[j];
    if (!aggregate) continue;
    const uint32_t l = c[reverse_corner_[j]];
    const Vector3d normal = Map<const Vector3d>(model_normals_ + 3 * size_t{target_partner_[j]});
    const Vector3d r =
        Map<const Vector3d>(placed_ + 3 * size_t{l}) -
        Vector3d(target[3 * size_t{j}], target[3 * size_t{j} + 1], target[3 * size_t{j} + 2]);
    add_plane(reverse_ + 9 * size_t{l}, normal, normal.dot(r), w);
  }
  reverse_scale_ = used > 0 ? 1.0 / used : 0.0;
  // 1 on all vertices (the weights are normalised over the ROI); a subsample, or the vertices
  // a robust pairing kept, is renormalised.
  forward_scale_ =
      vertex_stride == 1 && !robust_ ? 1.0 : (forward_used > 0 ? 1.0 / forward_used : 0.0);
  if (stride == 1) {
    used_count_ = counts[0], roi_count_ = counts[1], boundary_count_ = counts[2];
    far_count_ = counts[3], normal_count_ = counts[4];
    used_weight_ = used, target_weight_total_ = total;
    model_used_weight_ = vertex_stride == 1 ? forward_used : model_used_weight_;
  }
  // Every point paired at this instance: measure() can reuse these distances.
  paired_all_ = stride == 1 && vertex_stride == 1;
  return forward * forward_scale_ + backward * reverse_scale_ + landmark_term(aggregate);
}

bool SurfaceFitter::step(model::Similarity* transform, bool estimate_scale, double alpha,
                         double overrelaxation) {
  const Eigen::Index d = mode_count_, u = 7 + d, m3 = 3 * Eigen::Index{point_count_};
  Map<MatrixXd> normal(normal_, u, u);
  Map<VectorXd> gradient(gradient_, u);
  Map<MatrixXd> rows(rows_, u, kChunk);
  normal.setZero();
  gradient.setZero();
  Map<VectorXd> y(y_, m3);
  y.setZero();
  const Eigen::Matrix3d sr = transform->scale * transform->rotation;
  const Eigen::Matrix3d srt = sr.transpose();
  const Map<const MatrixXd> modes(modes_, d, m3);  // column 3v + c: d/db of coordinate c of v
  Eigen::Index filled = 0;
  for (uint32_t v = 0; v < point_count_; ++v) {
    double a[9];
    const double* f = aggregate_ + 9 * size_t{v};
    const double* r = reverse_ + 9 * size_t{v};
    bool any = false;
    for (int k = 0; k < 9; ++k) {
      a[k] = forward_scale_ * f[k] + reverse_scale_ * r[k];
      any = any || a[k] != 0;
    }
    if (!any) continue;
    const Vector3d x = Map<const Vector3d>(placed_ + 3 * size_t{v});
    const Vector3d g(a[6], a[7], a[8]);
    // J_v = [x, -[x]_x, I, sR P_v]: the left-applied log-scale, rotation, translation and b.
    gradient(0) += g.dot(x);
    gradient.segment<3>(1) += x.cross(g);
    gradient.segment<3>(4) += g;
    y.segment<3>(3 * v) = srt * g;
    double factor[3][3];
    const int count = factor_rows(a, factor);
    for (int i = 0; i < count; ++i) {
      const Vector3d l(factor[i][0], factor[i][1], factor[i][2]);
      auto column = rows.col(filled);
      column(0) = l.dot(x);
      column.segment<3>(1) = x.cross(l);
      column.segment<3>(4) = l;
      const Vector3d h = srt * l;
      column.tail(d).noalias() = modes.middleCols<3>(3 * Eigen::Index{v}) * h;
      if (++filled == kChunk) {
        normal.selfadjointView<Eigen::Lower>().rankUpdate(rows);
        filled = 0;
      }
    }
  }
  if (filled > 0) normal.selfadjointView<Eigen::Lower>().rankUpdate(rows.leftCols(filled));
  gradient.tail(d).noalias() += modes * y;
  for (Eigen::Index k = 0; k < d; ++k) {
    normal(7 + k, 7 + k) += alpha / view_.variances[k];
    gradient(7 + k) += alpha * b_[k] / view_.variances[k];
  }
  if (!estimate_scale) {
    normal.row(0).setZero();
    normal.col(0).setZero();
    normal(0, 0) = 1;
    gradient(0) = 0;
  }
  // A whisper of damping keeps the pose block regular; more if the factorisation fails.
  double damping = 1e-9 * normal.diagonal().cwiseAbs().maxCoeff() + 1e-300;
  Map<MatrixXd> factor(factor_, u, u);
  for (int attempt = 0; attempt < 6; ++attempt, damping *= 1e3) {
    factor.triangularView<Eigen::Lower>() = normal.triangularView<Eigen::Lower>();
    factor.diagonal().array() += damping;
    Eigen::LLT<Eigen::Ref<MatrixXd>> llt(factor);
    if (llt.info() != Eigen::Success) continue;
    gradient = -gradient;
    llt.solveInPlace(gradient);
    if (!gradient.allFinite()) return false;
    // Late in a fit the pairs change a little at every step and successive steps point the
    // same way (the fit creeps along a shallow valley); then the step is lengthened. E is
    // still evaluated exactly at every iterate: this changes the path, not the objective.
    Map<VectorXd> previous_step(previous_step_, u);
    const double norms = gradient.norm() * previous_step.norm();
    const bool creeping = norms > 0 && gradient.dot(previous_step) > 0.7 * norms;
    previous_step = gradient;
    if (creeping && overrelaxation > 1) gradient *= overrelaxation;
    const double grow = std::exp(gradient(0));
    const Vector3d omega = gradient.segment<3>(1);
    const Eigen::Matrix3d turn =
        omega.norm() > 0 ? Eigen::AngleAxisd(omega.norm(), omega.normalized()).toRotationMatrix()
                         : Eigen::Matrix3d::Identity();
    transform->scale *= grow;
    transform->rotation = turn * transform->rotation;
    transform->translation = grow * (turn * transform->translation) + gradient.segment<3>(4);
    Map<VectorXd>(b_, d) += gradient.tail(d);
    return true;
  }
  return false;
}

Vector3d SurfaceFitter::landmark_point(int k) const {
  const model::ModelView::LandmarkWeights w = view_.landmark_weights(model_landmark_[k]);
  Vector3d x = Vector3d::Zero();
  for (int c = 0; c < 3; ++c)
    x += w.weight[c] * Map<const Vector3d>(placed_ + 3 * size_t{w.vertex[c]});
  return x;
}

double SurfaceFitter::landmark_term(bool aggregate) {
  if (!(landmark_weight_ > 0)) return 0;
  const double w = landmark_weight_ / kLandmarks;
  double sum = 0;
  for (int k = 0; k < kLandmarks; ++k) {
    const Vector3d r = landmark_point(k) - target_landmark_[k];
    sum += w * r.squaredNorm();
    if (!aggregate || !(forward_scale_ > 0)) continue;
    // The landmark's Jacobian is that of its dominant corner (exact for a vertex landmark):
    // three point-to-plane rows along the axes, weighted so that step()'s forward scale
    // restores w.
    const model::ModelView::LandmarkWeights lw = view_.landmark_weights(model_landmark_[k]);
    const int dominant = lw.weight[0] >= lw.weight[1] ? (lw.weight[0] >= lw.weight[2] ? 0 : 2)
                                                      : (lw.weight[1] >= lw.weight[2] ? 1 : 2);
    double* slot = aggregate_ + 9 * size_t{lw.vertex[dominant]};
    for (int axis = 0; axis < 3; ++axis) {
      add_plane(slot, Vector3d::Unit(axis), r(axis), w / forward_scale_);
    }
  }
  return sum;
}

void SurfaceFitter::measure(std::span<const float> target, std::span<const uint8_t> roi,
                            SurfaceFitResult* result) {
  const auto n = static_cast<uint32_t>(target.size() / 3);
  bvh::ClosestHit hit, guess;
  // The last pair() at this instance visited every sample: its distances are the answer.
  // Otherwise query again (exact, warm-started like pair()).
  const bool fresh = paired_all_;
  size_t count = 0;
  for (uint32_t v = 0; v < point_count_; ++v) {
    if ((!roi.empty() && roi[v] == 0) || !(model_area_[v] > 0)) continue;
    double squared = forward_squared_[v];
    if (!fresh) {
      const double* x = placed_ + 3 * size_t{v};
      double radius = INFINITY;
      if (model_partner_[v] != kNone) {
        radius = std::sqrt(target_tree_.squared_distance_to(x, model_partner_[v], &guess));
      }
      if (!target_tree_.closest(x, radius, &hit) && !target_tree_.closest(x, INFINITY, &hit))
        continue;
      squared = hit.squared_distance;
    }
    if (!(squared >= 0)) continue;
    sample_distance_[count] = std::sqrt(squared);
    sample_weight_[count++] = model_area_[v];
  }
  query::DistanceSums forward, backward;
  result->model_to_target = summarise(sample_distance_, sample_weight_, count, &forward);
  count = 0;
  const uint32_t model_triangles = model_tree_.element_count();
  for (uint32_t j = 0; j < n; ++j) {
    if (!(target_weight_[j] > 0)) continue;
    double squared = backward_squared_[j];
    if (!fresh) {
      const double q[3] = {target[3 * size_t{j}], target[3 * size_t{j} + 1],
                           target[3 * size_t{j} + 2]};
      double radius = INFINITY;
      if (target_partner_[j] < model_triangles) {
        radius = std::sqrt(model_tree_.squared_distance_to(q, target_partner_[j], &guess));
      }
      if (!model_tree_.closest(q, radius, &hit) && !model_tree_.closest(q, INFINITY, &hit))
        continue;
      squared = hit.squared_distance;
    }
    if (!(squared >= 0)) continue;
    sample_distance_[count] = std::sqrt(squared);
    sample_weight_[count++] = target_weight_[j];
  }
  result->target_to_model = summarise(sample_distance_, sample_weight_, count, &backward);
  const query::SymmetricDistances symmetric = query::symmetric_distances(
      result->model_to_target, forward, result->target_to_model, backward);
  result->average_symmetric = symmetric.average;
  result->rms_symmetric = symmetric.rms;
  result->max_symmetric = symmetric.max;
}

Status SurfaceFitter::check_target_extent(std::span<const float> target,
                                          const Vector3d& target_centre, double target_total,
                                          Diagnostics& diag) const {
  const auto n = static_cast<uint32_t>(target.size() / 3);
  // Distinct points, up to three (enough to tell a point and a segment from the rest).
  Vector3d distinct[3] = {Vector3d::Zero(), Vector3d::Zero(), Vector3d::Zero()};
  uint32_t distinct_count = 0;
  for (uint32_t j = 0; j < n && distinct_count < 3; ++j) {
    const Vector3d p = float_point(&target[3 * size_t{j}]);
    bool seen = false;
    for (uint32_t k = 0; k < distinct_count; ++k) seen = seen || p == distinct[k];
    if (!seen) distinct[distinct_count++] = p;
  }
  if (distinct_count < 3) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: the target has %u point%s, %u distinct (the first at %g, %g, "
                     "%g): a similarity needs at least 3 points not on a line",
                     n, n == 1 ? "" : "s", distinct_count, distinct[0].x(), distinct[0].y(),
                     distinct[0].z());
  }
  const Vector3d spread = principal_spreads(
      n, [&](uint32_t j) { return float_point(&target[3 * size_t{j}]); }, target_weight_,
      target_total, target_centre);
  double mean_total = 0;
  Vector3d model_centre = Vector3d::Zero();
  for (uint32_t v = 0; v < point_count_; ++v) {
    mean_total += model_area_[v];
    model_centre += model_area_[v] * Map<const Vector3d>(mean_ + 3 * size_t{v});
  }
  model_centre /= mean_total;
  const Vector3d model_spread = principal_spreads(
      point_count_,
      [&](uint32_t v) { return Vector3d(Map<const Vector3d>(mean_ + 3 * size_t{v})); }, model_area_,
      mean_total, model_centre);
  const double s1 = spread(0), m1 = model_spread(0);
  if (!(spread(1) >= kDegenerateExtentRatio * (model_spread(1) / m1) * s1) || !(s1 > 0)) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: the target's %u points lie on a line (principal spreads %g, "
                     "%g, %g mm; the model's %g, %g, %g mm): a similarity needs points not on a "
                     "line",
                     n, spread(0), spread(1), spread(2), model_spread(0), model_spread(1),
                     model_spread(2));
  }
  if (!(spread(2) >= kDegenerateExtentRatio * (model_spread(2) / m1) * s1)) {
    return diag.fail(Status::kImplausible,
                     "surface fit: the target's %u points lie in a plane (principal spreads %g, "
                     "%g, %g mm; the model's %g, %g, %g mm): thinnest / widest spread %g is "
                     "below %g of the model's own %g",
                     n, spread(0), spread(1), spread(2), model_spread(0), model_spread(1),
                     model_spread(2), spread(2) / s1, kDegenerateExtentRatio, model_spread(2) / m1);
  }
  return Status::kOk;
}

Status SurfaceFitter::fit(std::span<const float> target_positions,
                          std::span<const uint32_t> target_triangles, std::span<const uint8_t> roi,
                          const SurfaceFitterOptions& options, std::span<float> weights,
                          std::span<float> fitted, SurfaceFitResult* result, Diagnostics& diag) {
  if (!ready()) {
    return diag.fail(Status::kInvalidArgument, "surface fit: the fitter is not initialised");
  }
  const uint32_t m = point_count_, d = mode_count_;
  if (target_positions.empty() || target_positions.size() % 3 != 0) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: the target has %zu coordinates (needs 3 per point, at least one "
                     "point)",
                     target_positions.size());
  }
  if (target_triangles.size() % 3 != 0) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: the target has %zu triangle indices (needs 3 per triangle)",
                     target_triangles.size());
  }
  const size_t n_size = target_positions.size() / 3, t_size = target_triangles.size() / 3;
  if (n_size > max_points_) {
    return diag.fail(Status::kBufferTooSmall,
                     "surface fit: the target has %zu points, the fitter was set up for at most %u",
                     n_size, max_points_);
  }
  if (t_size > max_triangles_) {
    return diag.fail(Status::kBufferTooSmall,
                     "surface fit: the target has %zu triangles, the fitter was set up for at "
                     "most %u",
                     t_size, max_triangles_);
  }
  const auto n = static_cast<uint32_t>(n_size);
  for (size_t i = 0; i < target_triangles.size(); ++i) {
    if (target_triangles[i] >= n) {
      return diag.fail(Status::kInvalidArgument,
                       "surface fit: target triangle %zu has vertex id %u, the target has %u "
                       "points",
                       i / 3, target_triangles[i], n);
    }
  }
  if (!roi.empty() && roi.size() != m) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: ROI has %zu entries, the model %u vertices", roi.size(), m);
  }
  if (weights.size() < d) {
    return diag.fail(Status::kBufferTooSmall,
                     "surface fit: room for %zu weights, the model has %u modes", weights.size(),
                     d);
  }
  if (!fitted.empty() && fitted.size() < 3 * size_t{m}) {
    return diag.fail(Status::kBufferTooSmall,
                     "surface fit: room for %zu fitted coordinates, the model needs 3 x %u",
                     fitted.size(), m);
  }
  SSM_TRY(check_options(options, diag));
  if (options.skin) SSM_TRY(load_thickness(options, diag));
  for (size_t i = 0; i < target_positions.size(); ++i) {
    if (!std::isfinite(target_positions[i])) {
      return diag.fail(Status::kNonFinite,
                       "surface fit: target point %zu has a NaN or infinite "
                       "coordinate",
                       i / 3);
    }
  }
  for (size_t i = 0; i < target_positions.size(); ++i) {
    if (!(std::fabs(target_positions[i]) <= kMaxTargetCoordinate)) {
      return diag.fail(Status::kInvalidArgument,
                       "surface fit: target point %zu has coordinate %c = %g, outside the range "
                       "the fit computes in (|x| <= %g model units, mm)",
                       i / 3, "xyz"[i % 3], static_cast<double>(target_positions[i]),
                       kMaxTargetCoordinate);
    }
  }
  if (!(options.target_units_mm >= 0 && options.target_units_mm <= 1e6)) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: option target_units_mm is %g (must be 0 to detect, or the "
                     "millimetres per target unit in (0, 1e6])",
                     options.target_units_mm);
  }
  // Units: the fit runs in mm (the model's units, and those of noise_sd and the bounds); a
  // target in other units is scaled into the workspace and the outputs scaled back.
  double units = options.target_units_mm;
  {
    Vector3d target_mean = Vector3d::Zero(), model_mean = Vector3d::Zero();
    for (uint32_t j = 0; j < n; ++j) target_mean += float_point(&target_positions[3 * size_t{j}]);
    for (uint32_t v = 0; v < m; ++v) model_mean += Map<const Vector3d>(mean_ + 3 * size_t{v});
    target_mean /= n;
    model_mean /= m;
    double target_rms = 0, model_rms = 0;
    for (uint32_t j = 0; j < n; ++j) {
      target_rms += (float_point(&target_positions[3 * size_t{j}]) - target_mean).squaredNorm();
    }
    for (uint32_t v = 0; v < m; ++v) {
      model_rms += (Map<const Vector3d>(mean_ + 3 * size_t{v}) - model_mean).squaredNorm();
    }
    if (units == 0) units = detect_units(std::sqrt(target_rms / n), std::sqrt(model_rms / m));
  }
  if (units != 1) {
    for (size_t i = 0; i < target_positions.size(); ++i) {
      const double scaled = target_positions[i] * units;
      if (!(std::fabs(scaled) <= kMaxTargetCoordinate)) {
        return diag.fail(Status::kInvalidArgument,
                         "surface fit: target point %zu has coordinate %c = %g x %g mm per unit, "
                         "outside the range the fit computes in (|x| <= %g mm)",
                         i / 3, "xyz"[i % 3], static_cast<double>(target_positions[i]), units,
                         kMaxTargetCoordinate);
      }
      scaled_target_[i] = static_cast<float>(scaled);
    }
    target_positions = std::span<const float>(scaled_target_, target_positions.size());
  }
  landmark_weight_ = 0;
  if (!options.landmarks.empty()) {
    for (int k = 0; k < kLandmarks; ++k) {
      if (model_landmark_[k] == model::ModelView::kNotFound) {
        return diag.fail(Status::kInvalidArgument,
                         "surface fit: landmarks were given, but the model has no landmark "
                         "named %s",
                         k == 0 ? "porion_left" : (k == 1 ? "porion_right" : "nasion"));
      }
      target_landmark_[k] = units * Vector3d(options.landmarks[3 * k], options.landmarks[3 * k + 1],
                                             options.landmarks[3 * k + 2]);
    }
    const Vector3d lateral = target_landmark_[1] - target_landmark_[0];
    const Vector3d forward =
        target_landmark_[2] - 0.5 * (target_landmark_[0] + target_landmark_[1]);
    if (!(lateral.norm() > 0 && lateral.cross(forward).norm() > 1e-6 * lateral.squaredNorm())) {
      return diag.fail(Status::kInvalidArgument,
                       "surface fit: the landmarks are degenerate (the porions coincide or the "
                       "nasion lies on the line through them)");
    }
    landmark_weight_ = options.landmark_weight;
  }
  robust_ = options.robust;
  bound_squared_ = INFINITY;
  orientation_ = 1;
  auto in_roi = [&](uint32_t v) { return roi.empty() || roi[v] != 0; };
  model_total_ = 0;
  for (uint32_t v = 0; v < m; ++v) model_total_ += in_roi(v) ? model_area_[v] : 0.0;
  if (!(model_total_ > 0)) {
    return diag.fail(Status::kInvalidArgument,
                     "surface fit: the ROI holds no model vertex with area (empty ROI?)");
  }
  // Target weights: vertex areas on a mesh, equal on a cloud.
  target_is_mesh_ = !target_triangles.empty();
  double target_total = 0;
  if (target_is_mesh_) {
    std::fill(target_weight_, target_weight_ + n, 0.0);
    for (size_t t = 0; t < t_size; ++t) {
      const uint32_t* c = &target_triangles[3 * t];
      const Vector3d a = float_point(&target_positions[3 * size_t{c[0]}]);
      const Vector3d b = float_point(&target_positions[3 * size_t{c[1]}]);
      const Vector3d e = float_point(&target_positions[3 * size_t{c[2]}]);
      const double third = (b - a).cross(e - a).norm() / 6.0;
      for (int k = 0; k < 3; ++k) target_weight_[c[k]] += third;
      target_total += 3 * third;
    }
  } else {
    std::fill(target_weight_, target_weight_ + n, 1.0);
    target_total = n;
  }
  if (!(target_total > 0)) {
    return diag.fail(Status::kInvalidArgument, "surface fit: the target mesh has no area");
  }
  if (target_is_mesh_ && robust_) {
    // Vertex normals (area-weighted) and the open boundary of the target, for the robust pairs.
    std::fill(target_normals_, target_normals_ + 3 * size_t{n}, 0.0f);
    for (size_t t = 0; t < t_size; ++t) {
      const uint32_t* c = &target_triangles[3 * t];
      const Vector3d a = float_point(&target_positions[3 * size_t{c[0]}]);
      const Eigen::Vector3f area_normal =
          (float_point(&target_positions[3 * size_t{c[1]}]) - a)
              .cross(float_point(&target_positions[3 * size_t{c[2]}]) - a)
              .cast<float>();
      for (int k = 0; k < 3; ++k)
        Map<Eigen::Vector3f>(target_normals_ + 3 * size_t{c[k]}) += area_normal;
    }
    for (uint32_t j = 0; j < n; ++j) {
      Map<Eigen::Vector3f> normal(target_normals_ + 3 * size_t{j});
      const float length = normal.norm();
      if (length > 0) normal /= length;
    }
    mark_boundary(target_triangles.data(), t_size, edge_keys_, target_edge_boundary_,
                  target_vertex_boundary_, n);
  }
  {
    Vector3d centre = Vector3d::Zero();
    for (uint32_t j = 0; j < n; ++j)
      centre += target_weight_[j] * float_point(&target_positions[3 * size_t{j}]);
    SSM_TRY(check_target_extent(target_positions, centre / target_total, target_total, diag));
  }
  const Status built = target_is_mesh_ ? target_tree_.build_triangles(target_positions.data(),
                                                                      target_triangles.data(),
                                                                      static_cast<uint32_t>(t_size))
                                       : target_tree_.build_points(target_positions.data(), n);
  if (built != Status::kOk) {
    return diag.fail(Status::kInternal, "surface fit: the target tree could not be built");
  }
  std::fill(model_partner_, model_partner_ + m, kNone);
  paired_all_ = false;
  std::fill(target_partner_, target_partner_ + n, kNone);

  // Start: centroids matched, sizes matched by RMS radius, no rotation (the target should face
  // roughly like the model; rotations of a few tens of degrees are recovered). The whole mean
  // is matched to the whole target even with an ROI: the target is a scan of the whole head
  // (the ROI says which part of it to trust, not which part is there); matching the ROI's
  // centroid to the whole target's would start the fit tens of millimetres off.
  double mean_total = 0;
  for (uint32_t v = 0; v < m; ++v) mean_total += model_area_[v];
  Vector3d model_centre = Vector3d::Zero(), target_centre = Vector3d::Zero();
  for (uint32_t v = 0; v < m; ++v) {
    model_centre += model_area_[v] * Map<const Vector3d>(mean_ + 3 * size_t{v});
  }
  model_centre /= mean_total;
  for (uint32_t j = 0; j < n; ++j)
    target_centre += target_weight_[j] * float_point(&target_positions[3 * size_t{j}]);
  target_centre /= target_total;
  double model_radius = 0, target_radius = 0;
  for (uint32_t v = 0; v < m; ++v) {
    model_radius +=
        model_area_[v] * (Map<const Vector3d>(mean_ + 3 * size_t{v}) - model_centre).squaredNorm();
  }
  for (uint32_t j = 0; j < n; ++j) {
    target_radius += target_weight_[j] *
                     (float_point(&target_positions[3 * size_t{j}]) - target_centre).squaredNorm();
  }
  model::Similarity transform;
  transform.scale = options.estimate_scale && model_radius > 0
                        ? std::sqrt((target_radius / target_total) / (model_radius / mean_total))
                        : 1.0;
  transform.translation = target_centre - transform.scale * model_centre;
  // The target's orientation: outward when its triangles enclose a positive volume about its
  // centroid (an isosurface, a closed scan; an open head scan still encloses most of its
  // volume) - inward-facing meshes are paired with their normals turned.
  orientation_ = 1;
  if (target_is_mesh_) {
    double volume = 0;
    for (size_t t = 0; t < t_size; ++t) {
      const uint32_t* c = &target_triangles[3 * t];
      const Vector3d a = float_point(&target_positions[3 * size_t{c[0]}]) - target_centre;
      const Vector3d b = float_point(&target_positions[3 * size_t{c[1]}]) - target_centre;
      const Vector3d e = float_point(&target_positions[3 * size_t{c[2]}]) - target_centre;
      volume += a.dot(b.cross(e));
    }
    orientation_ = volume >= 0 ? 1.0 : -1.0;
  }
  AlignmentReport alignment;
  if (!options.landmarks.empty()) {
    // The start from the landmarks: the similarity taking the mean's three onto the target's.
    Eigen::Matrix3d from, to;
    for (int k = 0; k < kLandmarks; ++k) {
      const model::ModelView::LandmarkWeights w = view_.landmark_weights(model_landmark_[k]);
      Vector3d x = Vector3d::Zero();
      for (int c = 0; c < 3; ++c)
        x += w.weight[c] * Map<const Vector3d>(mean_ + 3 * size_t{w.vertex[c]});
      from.col(k) = x;
      to.col(k) = target_landmark_[k];
    }
    const Eigen::Matrix4d h = Eigen::umeyama(from, to, options.estimate_scale);
    transform.scale = options.estimate_scale ? h.block<3, 1>(0, 0).norm() : 1.0;
    transform.rotation = h.block<3, 3>(0, 0) / transform.scale;
    transform.translation = h.block<3, 1>(0, 3);
    alignment.chosen = kLandmarkStart;
  }
  std::fill(b_, b_ + d, 0.0);
  std::fill(previous_step_, previous_step_ + 7 + d, 0.0);

  // The prior's noise: the caller's, or the model's own (fit/fit_prior.h); raised under the
  // kConstrain policy below.
  double noise = options.noise_sd_mm > 0 ? options.noise_sd_mm : model_noise_sd_mm(view_);
  double alpha = noise * noise / m;
  const double bound =
      options.max_mahalanobis > 0 ? options.max_mahalanobis : default_max_mahalanobis(d);
  auto prior = [&] {
    double sum = 0;
    for (uint32_t k = 0; k < d; ++k) sum += b_[k] * b_[k] / view_.variances[k];
    return sum;
  };
  // Coarse to fine: level 0 is every target point and model vertex; a target with more than
  // coarse_points points starts on about coarse_points of them (level 1) and, with
  // coarse_levels 2, before that on an eighth of those against every 8th model vertex
  // (level 2), where the many small late steps of a fit are cheap.
  uint32_t strides[3] = {1, 1, 1}, vertex_strides[3] = {1, 1, 1};
  int coarsest_level = 0;
  if (options.coarse_points > 0 && n > options.coarse_points) {
    strides[1] = (n + options.coarse_points - 1) / options.coarse_points;
    coarsest_level = 1;
    const uint32_t coarsest = std::max<uint32_t>(options.coarse_points / 8, 1);
    if (options.coarse_levels >= 2 && n > coarsest && m >= 8 * 256) {
      strides[2] = (n + coarsest - 1) / coarsest;
      vertex_strides[2] = 8;
      coarsest_level = 2;
    }
  }
  double energy = INFINITY;
  uint32_t iteration = 0, coarse_iterations = 0;
  // One stage: Gauss-Newton steps from the current pose and weights until E settles on every
  // point, or `budget` steps. stage_roi: the ROI of this stage (empty: all vertices).
  auto run_stage = [&](std::span<const uint8_t> stage_roi, bool estimate_scale, uint32_t budget,
                       bool* stage_converged) {
    *stage_converged = false;
    model_total_ = 0;
    for (uint32_t v = 0; v < m; ++v) {
      model_total_ += stage_roi.empty() || stage_roi[v] != 0 ? model_area_[v] : 0.0;
    }
    std::fill(previous_step_, previous_step_ + 7 + d, 0.0);
    int level = coarsest_level;
    double previous = INFINITY;
    uint32_t fine_steps = 0;  // steps taken on every point in this stage
    for (uint32_t taken = 0; taken < budget; ++taken, ++iteration) {
      place_compared(transform, options.skin);
      energy = pair(target_positions, target_triangles, stage_roi, strides[level],
                    vertex_strides[level], true) +
               alpha * prior();
      // Relative change, with a floor of tolerance x noise_sd^2 - changes the scan's noise
      // cannot resolve (a model whose modes can trade against the scale drifts along that
      // direction only as fast as the weak prior asks) - plus 1e-9 mm^2: float coordinates of
      // ~100 mm leave an exact fit's E at round-off there.
      const double floor = options.tolerance * noise * noise + 1e-9;
      // On every point after a coarser level had converged, the pairs of all 50k-odd points
      // still shuffle a little at each step and E wanders at that level: a step that does not
      // lower E ends the fit there (the iterate is kept; E rose by less than the shuffle).
      const bool settled_fine = level == 0 && coarsest_level > 0 && fine_steps > 0 &&
                                options.stop_when_fine_rises && energy >= previous;
      if (settled_fine) {
        *stage_converged = true;
        return true;
      }
      // On a coarse level of an ROI stage the subsample's pairs switch in and out of the ROI
      // and E can cycle between two iterates: a step that does not lower E ends that level too.
      const bool settled_coarse = level > 0 && taken > 0 && !stage_roi.empty() &&
                                  options.stop_when_fine_rises && std::isfinite(previous) &&
                                  energy >= previous;
      if (settled_coarse || (std::isfinite(previous) && std::fabs(previous - energy) <=
                                                            options.tolerance * previous + floor)) {
        if (level == 0) {
          *stage_converged = true;
          return true;
        }
        // This level has converged: on to the next finer one. Points left out start from the
        // partner of the subsampled point before them (a neighbour in space: see pair()).
        const uint32_t stride = strides[level];
        for (uint32_t i = 0; i < n; ++i) {
          const uint32_t j = target_is_mesh_ ? i : target_tree_.element_in_leaf_order(i);
          if (i % stride == 0 || target_partner_[j] != kNone) continue;
          const uint32_t from = i - i % stride;
          target_partner_[j] =
              target_partner_[target_is_mesh_ ? from : target_tree_.element_in_leaf_order(from)];
        }
        --level;
        energy = pair(target_positions, target_triangles, stage_roi, strides[level],
                      vertex_strides[level], true) +
                 alpha * prior();
      }
      previous = energy;
      coarse_iterations += level > 0 ? 1 : 0;
      fine_steps += level == 0 ? 1 : 0;
      if (!step(&transform, estimate_scale, alpha, options.overrelaxation)) return false;
    }
    return true;
  };
  // With an ROI, the whole model is first fitted to the whole target: that fixes the pose and
  // the size from all of the scan; the ROI stage then refines pose and shape with the scale
  // held (a part of a skull alone lets the scale trade against the shape modes).
  const bool roi_stages = !roi.empty() && options.roi_whole_first;
  // One full fit from `start`: the stages above (with an ROI the whole model first), from zero
  // weights and fresh pairs; false when a step diverged.
  uint32_t solve_iterations = 0, solve_coarse = 0;
  auto solve = [&](const model::Similarity& start, bool* solved) {
    transform = start;
    std::fill(b_, b_ + d, 0.0);
    std::fill(previous_step_, previous_step_ + 7 + d, 0.0);
    std::fill(model_partner_, model_partner_ + m, kNone);
    std::fill(target_partner_, target_partner_ + n, kNone);
    bound_squared_ = INFINITY;
    paired_all_ = false;
    iteration = 0;
    coarse_iterations = 0;
    *solved = false;
    bool ok = true;
    if (roi_stages) {
      bool whole_converged = false;
      ok = run_stage({}, options.estimate_scale, options.max_iterations, &whole_converged) &&
           run_stage(roi, false, options.max_iterations, solved);
    } else {
      ok = run_stage(roi, options.estimate_scale, options.max_iterations, solved);
    }
    solve_iterations = iteration;
    solve_coarse = coarse_iterations;
    return ok;
  };
  bool converged = false;
  const model::Similarity first_start = transform;  // the plain start, or the landmarks'
  const bool first_ok = solve(first_start, &converged);
  // Pose-free (align, no landmarks): the plain start (centroids, RMS radii, no turn) has had its
  // full fit above; the aligner's candidates (fit/initial_alignment.h) may replace it, but only
  // a full fit that is clearly better by one objective - the score: every sample's squared
  // distance truncated at kTrialTruncation model RMS radii (both directions; with an ROI only
  // the ROI's vertices to the target, the part to trust) plus the prior term at the caller's
  // noise, every pair counted (no robust trimming), comparable between fits. A target that
  // faces like the model thus never gets a worse fit than without alignment: a model with
  // symmetries (an ellipsoid, a nearly symmetric cap) fits its turned equivalents equally well
  // and keeps the plain pose. Each candidate first runs a trial of the shape fit on a coarse
  // subsample (at most kTrialBudget steps); only the best, and only when its trial already
  // scores below the plain fit on that subsample, gets a full fit.
  if (options.align && options.landmarks.empty()) {
    double model_rms = 0;
    {
      double total = 0;
      Vector3d centre = Vector3d::Zero();
      for (uint32_t v = 0; v < m; ++v) {
        total += model_area_[v];
        centre += model_area_[v] * Map<const Vector3d>(mean_ + 3 * size_t{v});
      }
      centre /= total;
      for (uint32_t v = 0; v < m; ++v) {
        model_rms +=
            model_area_[v] * (Map<const Vector3d>(mean_ + 3 * size_t{v}) - centre).squaredNorm();
      }
      model_rms = std::sqrt(model_rms / total);
    }
    // On about kTrialPoints target points and every 8th model vertex (a model of at least
    // 2048), whatever the fit's own levels: the trials stay cheap on small targets too.
    const uint32_t trial_stride =
        std::max(strides[coarsest_level], (n + kTrialPoints - 1) / kTrialPoints);
    const uint32_t trial_vertex_stride = m >= 8 * 256 ? 8 : 1;
    // The score of the current instance over every stride-th sample (a fresh pairing, all
    // pairs; the robust flag is restored).
    auto score = [&](uint32_t stride, uint32_t vertex_stride) {
      const bool saved_robust = robust_;
      const double saved_bound = bound_squared_;
      robust_ = false;
      place_compared(transform, options.skin);
      pair(target_positions, target_triangles, {}, stride, vertex_stride, false);
      robust_ = saved_robust;
      bound_squared_ = saved_bound;
      paired_all_ = false;
      const double cap = std::pow(kTrialTruncation * model_rms * transform.scale, 2);
      double forward = 0, forward_weight = 0, backward = 0, backward_weight = 0;
      for (uint32_t v = 0; v < m; v += vertex_stride) {
        if (!(model_area_[v] > 0) || !in_roi(v) || !(forward_squared_[v] >= 0)) continue;
        forward_weight += model_area_[v];
        forward += model_area_[v] * std::min(forward_squared_[v], cap);
      }
      for (uint32_t i = 0; i < n && roi.empty(); i += stride) {
        const uint32_t j = target_is_mesh_ ? i : target_tree_.element_in_leaf_order(i);
        if (!(target_weight_[j] > 0) || !(backward_squared_[j] >= 0)) continue;
        backward_weight += target_weight_[j];
        backward += target_weight_[j] * std::min(backward_squared_[j], cap);
      }
      return (forward_weight > 0 ? forward / forward_weight : cap) +
             (backward_weight > 0 ? backward / backward_weight : 0.0) + alpha * prior();
    };
    // The plain fit, kept aside (a diverged one scores infinitely bad).
    const double plain_trial_score = first_ok ? score(trial_stride, trial_vertex_stride) : INFINITY;
    const double plain_score = first_ok ? score(1, 1) : INFINITY;
    const model::Similarity plain_fit = transform;
    const double plain_bound = bound_squared_;
    const bool plain_converged = converged;
    const uint32_t plain_iterations = solve_iterations, plain_coarse = solve_coarse;
    std::copy(b_, b_ + d, saved_b_);
    // The aligner needs the mean's vertex normals.
    std::fill(b_, b_ + d, 0.0);
    place(model::Similarity());
    update_model_normals();
    const bool aligned = aligner_.align(
        std::span<const double>(mean_, 3 * size_t{m}), std::span<const double>(model_area_, m),
        std::span<const double>(vertex_normals_, 3 * size_t{m}), target_positions, target_triangles,
        std::span<const double>(target_weight_, n), target_tree_, options.estimate_scale,
        orientation_, &alignment);
    // Trials: Gauss-Newton steps from each candidate on the subsample, every pair pulling,
    // until E settles; the lowest score (ties to the earlier) is the challenger.
    const double floor = options.tolerance * noise * noise + 1e-9;
    double best_trial = INFINITY;
    int best = -1;
    for (uint32_t c = 0; aligned && c < alignment.candidate_count; ++c) {
      const bool saved_robust = robust_;
      robust_ = false;
      model_total_ = 0;
      for (uint32_t v = 0; v < m; ++v) model_total_ += model_area_[v];
      transform = alignment.candidates[c];
      std::fill(b_, b_ + d, 0.0);
      std::fill(previous_step_, previous_step_ + 7 + d, 0.0);
      std::fill(model_partner_, model_partner_ + m, kNone);
      std::fill(target_partner_, target_partner_ + n, kNone);
      bound_squared_ = INFINITY;
      double previous = INFINITY;
      bool finite = true;
      for (uint32_t k = 0; k < kTrialBudget && finite; ++k) {
        place_compared(transform, options.skin);
        const double trial_energy =
            pair(target_positions, target_triangles, {}, trial_stride, trial_vertex_stride, true) +
            alpha * prior();
        if (std::isfinite(previous) &&
            std::fabs(previous - trial_energy) <= options.tolerance * previous + floor) {
          break;
        }
        previous = trial_energy;
        finite = step(&transform, options.estimate_scale, alpha, options.overrelaxation);
      }
      robust_ = saved_robust;
      const double trial = finite ? score(trial_stride, trial_vertex_stride) : INFINITY;
      if (trial < (1 - kTrialTie) * best_trial) {
        best_trial = trial;
        best = static_cast<int>(c);
      }
    }
    // The challenger's full fit replaces the plain one only when it scores below kFitLead
    // times the plain fit's score less kFitLeadFloor truncation caps: an exact fit (score at
    // round-off) is never displaced by a turned equivalent.
    bool replaced = false;
    const double plain_cap = std::pow(kTrialTruncation * model_rms * plain_fit.scale, 2);
    if (best >= 0 && best_trial < plain_trial_score - kFitLeadFloor * plain_cap) {
      bool candidate_converged = false;
      if (solve(alignment.candidates[best], &candidate_converged)) {
        const double cap = std::pow(kTrialTruncation * model_rms * transform.scale, 2);
        const double candidate_score = score(1, 1);
        if (candidate_score < kFitLead * plain_score - kFitLeadFloor * cap) {
          replaced = true;
          converged = candidate_converged;
          alignment.chosen = alignment.candidate_index[best];
        }
      }
    }
    if (!replaced) {
      if (!first_ok) {
        return diag.fail(Status::kNonFinite, "surface fit: the Gauss-Newton step diverged");
      }
      transform = plain_fit;
      std::copy(saved_b_, saved_b_ + d, b_);
      bound_squared_ = plain_bound;
      converged = plain_converged;
      solve_iterations = plain_iterations;
      solve_coarse = plain_coarse;
      alignment.chosen = 0;
    }
    // The chosen fit's own pairs again (robust, every sample): the usage counts and measure().
    model_total_ = 0;
    for (uint32_t v = 0; v < m; ++v) model_total_ += in_roi(v) ? model_area_[v] : 0.0;
    place_compared(transform, options.skin);
    energy = pair(target_positions, target_triangles, roi, 1, 1, false) + alpha * prior();
  } else if (!first_ok) {
    return diag.fail(Status::kNonFinite, "surface fit: the Gauss-Newton step diverged");
  }
  iteration = solve_iterations;
  coarse_iterations = solve_coarse;
  // The plausibility bound (fit/fit_prior.h). Under kConstrain the prior weight is the bound's
  // Lagrange multiplier: the last stage runs again, warm-started, with the noise raised by
  // sqrt(2) each time until the shape lies within the bound.
  uint32_t constrain_steps = 0;
  if (converged && options.mahalanobis_policy == MahalanobisPolicy::kConstrain) {
    while (std::sqrt(prior()) > bound && constrain_steps < kMaxConstrainSteps) {
      ++constrain_steps;
      noise *= std::sqrt(2.0);
      alpha = noise * noise / m;
      const bool estimate = roi_stages ? false : options.estimate_scale;
      if (!run_stage(roi, estimate, options.max_iterations, &converged)) {
        return diag.fail(Status::kNonFinite, "surface fit: the Gauss-Newton step diverged");
      }
      if (!converged) break;
    }
  }
  if (!converged) {
    place_compared(transform, options.skin);
    energy = pair(target_positions, target_triangles, roi, 1, 1, false) + alpha * prior();
  }
  SurfaceFitResult out;
  measure(target_positions, roi, &out);
  out.transform = transform;
  out.energy = energy;
  out.mahalanobis = std::sqrt(prior());
  out.iterations = iteration;
  out.coarse_iterations = coarse_iterations;
  out.converged = converged;
  out.noise_sd_mm = noise;
  out.max_mahalanobis = bound;
  out.constrain_steps = constrain_steps;
  out.target_units_mm = units;
  out.units_detected = options.target_units_mm == 0;
  out.alignment_hypotheses = options.align && options.landmarks.empty() ? alignment.hypotheses : 0;
  if (landmark_weight_ > 0) {
    double sum = 0;
    for (int k = 0; k < kLandmarks; ++k)
      sum += (landmark_point(k) - target_landmark_[k]).squaredNorm();
    out.landmark_rms_mm = std::sqrt(sum / kLandmarks);
  }
  out.alignment_chosen = alignment.chosen;
  out.target_used = used_count_;
  out.target_outside_roi = roi_count_;
  out.target_on_model_boundary = boundary_count_;
  out.target_beyond_bound = far_count_;
  out.target_normal_mismatch = normal_count_;
  out.target_used_fraction = target_weight_total_ > 0 ? used_weight_ / target_weight_total_ : 0.0;
  out.model_used_fraction = model_used_weight_;
  out.robust_bound_mm = std::isfinite(bound_squared_) ? std::sqrt(bound_squared_) : 0.0;
  out.verdict = out.mahalanobis > bound ? FitVerdict::kImplausible
                : constrain_steps > 0   ? FitVerdict::kConstrained
                                        : FitVerdict::kPlausible;
  // The outputs are the bone: a skin fit's compared surface lies thickness_ outside it.
  if (options.skin) place(transform);
  SSM_TRY(check_result(out, b_, d, placed_, m, diag));
  // Back to the target's units: the fit ran on the target scaled to mm.
  out.transform.scale /= units;
  out.transform.translation /= units;
  if (converged && out.verdict == FitVerdict::kImplausible) {
    if (result != nullptr) *result = out;
    return diag.fail(Status::kImplausible,
                     "surface fit: the fitted shape is %.2f SD from the model's mean "
                     "(Mahalanobis distance), beyond max_mahalanobis %g%s: the target is no "
                     "plausible member of the model's population at noise_sd_mm %g; the weights "
                     "and vertices were not written",
                     out.mahalanobis, bound,
                     constrain_steps > 0 ? " even at the strongest prior tried" : "", noise);
  }
  for (uint32_t k = 0; k < d; ++k) weights[k] = static_cast<float>(b_[k]);
  if (!fitted.empty()) {
    for (size_t i = 0; i < 3 * size_t{m}; ++i) fitted[i] = static_cast<float>(placed_[i] / units);
  }
  if (result != nullptr) *result = out;
  if (!converged) {
    return diag.fail(Status::kNotConverged,
                     "surface fit: not converged after %u iterations (energy %.6g mm^2)", iteration,
                     energy);
  }
  return Status::kOk;
}

}  // namespace ssm::fit
