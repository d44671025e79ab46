#include "model/shape_model.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>

#include "core/result.h"
#include "model/procrustes.h"

namespace ssm::model {
namespace {

using MatrixMapF = Eigen::Map<const Eigen::MatrixXf>;
using VectorMapF = Eigen::Map<const Eigen::VectorXf>;

bool all_finite(std::span<const float> values) {
  for (float value : values) {
    if (!std::isfinite(value)) {
      return false;
    }
  }
  return true;
}

// out = mean + P b over `rows` coordinates, for the first `d` modes. Four modes per sweep over
// `out`: measured 2.4x faster than Eigen's column-major GEMV for 60000 x 50 (0.40 vs 0.96 ms),
// which re-reads the output per column block. Allocates nothing (lazy expressions over Maps).
void mean_plus_modes(const float* mean, const float* modes, Eigen::Index rows, const float* b,
                     Eigen::Index d, float* out) {
  Eigen::Map<Eigen::VectorXf> result(out, rows);
  result = VectorMapF(mean, rows);
  const auto mode = [&](Eigen::Index k) { return VectorMapF(modes + k * rows, rows); };
  Eigen::Index k = 0;
  for (; k + 4 <= d; k += 4) {
    result +=
        b[k] * mode(k) + b[k + 1] * mode(k + 1) + b[k + 2] * mode(k + 2) + b[k + 3] * mode(k + 3);
  }
  for (; k < d; ++k) {
    result += b[k] * mode(k);
  }
}

// The transform U (data -> model) minimising sum_j |U(from_j) - to_j|^2 over compact point
// arrays of `count` points. Allocates nothing.
Status align_points(const float* from, const float* to, size_t count, bool with_scale,
                    Similarity* out, Diagnostics& diag) {
  Eigen::Vector3d from_centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d to_centroid = Eigen::Vector3d::Zero();
  for (size_t j = 0; j < count; ++j) {
    from_centroid += Eigen::Vector3f(from + 3 * j).cast<double>();
    to_centroid += Eigen::Vector3f(to + 3 * j).cast<double>();
  }
  from_centroid /= static_cast<double>(count);
  to_centroid /= static_cast<double>(count);
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double variance = 0;
  for (size_t j = 0; j < count; ++j) {
    const Eigen::Vector3d a = Eigen::Vector3f(from + 3 * j).cast<double>() - from_centroid;
    const Eigen::Vector3d b = Eigen::Vector3f(to + 3 * j).cast<double>() - to_centroid;
    covariance += b * a.transpose();
    variance += a.squaredNorm();
  }
  covariance /= static_cast<double>(count);
  variance /= static_cast<double>(count);
  if (!(variance > 1e-20 * (from_centroid.squaredNorm() + 1))) {
    return diag.fail(Status::kInvalidArgument,
                     "the %zu given points all lie at one place: the pose is undefined", count);
  }
  rotation_scale_from_moments(covariance, variance, with_scale, &out->rotation, &out->scale);
  out->translation = to_centroid - out->scale * (out->rotation * from_centroid);
  return Status::kOk;
}

}  // namespace

Similarity Similarity::inverse() const {
  Similarity result;
  result.scale = 1 / scale;
  result.rotation = rotation.transpose();
  result.translation = -(result.rotation * translation) / scale;
  return result;
}

Status check_similarity(const Similarity& transform, const char* what, Diagnostics& diag) {
  if (!std::isfinite(transform.scale) || !transform.rotation.allFinite() ||
      !transform.translation.allFinite()) {
    return diag.fail(Status::kNonFinite, "%s: NaN or infinity in scale, rotation or translation",
                     what);
  }
  if (!(transform.scale > 0)) {
    return diag.fail(Status::kInvalidArgument, "%s: scale %g must be > 0", what, transform.scale);
  }
  const double error =
      (transform.rotation.transpose() * transform.rotation - Eigen::Matrix3d::Identity())
          .cwiseAbs()
          .maxCoeff();
  if (error > 1e-5) {
    return diag.fail(Status::kInvalidArgument,
                     "%s: rotation is not orthonormal (max |R^T R - I| = %g > 1e-5)", what, error);
  }
  if (transform.rotation.determinant() < 0) {
    return diag.fail(Status::kInvalidArgument,
                     "%s: rotation has determinant %g: a reflection, not a rotation", what,
                     transform.rotation.determinant());
  }
  return Status::kOk;
}

Status model_instance(const ModelView& view, std::span<const float> weights,
                      const Similarity& transform, std::span<float> points, Diagnostics& diag) {
  const size_t dim = size_t{3} * view.point_count;
  if (weights.size() > view.mode_count) {
    return diag.fail(Status::kInvalidArgument, "%zu weights, but the model has %u modes",
                     weights.size(), view.mode_count);
  }
  if (points.size() < dim) {
    return diag.fail(Status::kBufferTooSmall, "the output holds %zu floats; %u points need %zu",
                     points.size(), view.point_count, dim);
  }
  if (!all_finite(weights)) {
    return diag.fail(Status::kNonFinite, "the weights contain NaN or infinity");
  }
  SSM_TRY(check_similarity(transform, "transform", diag));

  const auto d = static_cast<Eigen::Index>(weights.size());
  const auto rows = static_cast<Eigen::Index>(dim);
  mean_plus_modes(view.mean.data(), view.modes.data(), rows, weights.data(), d, points.data());
  const bool identity = transform.scale == 1 && transform.rotation == Eigen::Matrix3d::Identity() &&
                        transform.translation.isZero(0);
  if (!identity) {
    const Eigen::Matrix3f linear = (transform.scale * transform.rotation).cast<float>();
    const Eigen::Vector3f translation = transform.translation.cast<float>();
    Eigen::Map<Eigen::Matrix3Xf> xyz(points.data(), 3, view.point_count);
    for (Eigen::Index j = 0; j < xyz.cols(); ++j) {
      xyz.col(j) = linear * xyz.col(j) + translation;
    }
  }
  // Finite weights and transform can still leave the float range (a scale of 1e300): refuse,
  // and leave NaN behind, not numbers a caller that ignores the status could take for a shape.
  for (size_t i = 0; i < dim; ++i) {
    if (!std::isfinite(points[i])) {
      std::fill(points.begin(), points.begin() + static_cast<std::ptrdiff_t>(dim),
                std::numeric_limits<float>::quiet_NaN());
      return diag.fail(Status::kInvalidArgument,
                       "point %zu coordinate %c overflows float32: the transform (scale %g, "
                       "translation %g %g %g) or the weights put the instance outside the float "
                       "range",
                       i / 3, "xyz"[i % 3], transform.scale, transform.translation.x(),
                       transform.translation.y(), transform.translation.z());
    }
  }
  return Status::kOk;
}

double mahalanobis_distance(std::span<const float> variances, std::span<const float> weights) {
  double sum = 0;
  for (size_t k = 0; k < weights.size() && k < variances.size(); ++k) {
    sum += double{weights[k]} * weights[k] / variances[k];
  }
  return std::sqrt(sum);
}

double log_density(std::span<const float> variances, std::span<const float> weights) {
  double sum = 0;
  for (size_t k = 0; k < variances.size(); ++k) {
    const double b = k < weights.size() ? weights[k] : 0.0;
    sum += b * b / variances[k] + std::log(2 * std::numbers::pi * variances[k]);
  }
  return -0.5 * sum;
}

void sample_weights(std::span<const float> variances, std::mt19937_64& rng, std::span<float> out) {
  std::normal_distribution<double> normal;
  for (size_t k = 0; k < out.size(); ++k) {
    out[k] = k < variances.size()
                 ? static_cast<float>(std::sqrt(double{variances[k]}) * normal(rng))
                 : 0.0f;
  }
}

// ---- Projector ----------------------------------------------------------------------------------

namespace {

// Arena requests in init(), in order; workspace_bytes() adds them up with worst-case padding.
struct WorkspaceSizes {
  size_t doubles_dd;  // gram_, system_
  size_t doubles_d;   // rhs_, solution_
  size_t floats_d;    // solution_f_, rhs_f_
  size_t floats_3m;   // residual_, fitted_
  size_t ids_m;
  size_t bytes_m;
};

WorkspaceSizes sizes_for(const ModelView& view) {
  const size_t d = view.mode_count;
  const size_t m = view.point_count;
  return {d * d, d, d, 3 * m, m, m};
}

constexpr size_t kWorkspaceAlignment = 64;

template <typename T>
Status take(Arena& arena, size_t count, T** out) {
  void* memory = arena.allocate(count * sizeof(T), kWorkspaceAlignment);
  if (memory == nullptr) {
    return Status::kOutOfMemory;
  }
  *out = static_cast<T*>(memory);
  return Status::kOk;
}

}  // namespace

size_t Projector::workspace_bytes(const ModelView& view) {
  const WorkspaceSizes s = sizes_for(view);
  const size_t pad = kWorkspaceAlignment - 1;
  return 2 * (s.doubles_dd * sizeof(double) + pad) + 2 * (s.doubles_d * sizeof(double) + pad) +
         2 * (s.floats_d * sizeof(float) + pad) + 2 * (s.floats_3m * sizeof(float) + pad) +
         (s.ids_m * sizeof(uint32_t) + pad) + (s.bytes_m + pad);
}

Status Projector::init(const ModelView& view, Arena& arena, Diagnostics& diag) {
  const WorkspaceSizes s = sizes_for(view);
  const Arena::Mark mark = arena.mark();
  const bool taken = take(arena, s.doubles_dd, &gram_) == Status::kOk &&
                     take(arena, s.doubles_dd, &system_) == Status::kOk &&
                     take(arena, s.doubles_d, &rhs_) == Status::kOk &&
                     take(arena, s.doubles_d, &solution_) == Status::kOk &&
                     take(arena, s.floats_d, &solution_f_) == Status::kOk &&
                     take(arena, s.floats_d, &rhs_f_) == Status::kOk &&
                     take(arena, s.floats_3m, &residual_) == Status::kOk &&
                     take(arena, s.floats_3m, &fitted_) == Status::kOk &&
                     take(arena, s.ids_m, &set_ids_) == Status::kOk &&
                     take(arena, s.bytes_m, &observed_) == Status::kOk;
  if (!taken) {
    arena.reset(mark);
    return diag.fail(Status::kOutOfMemory,
                     "projection workspace: %zu bytes needed, the arena has %zu free",
                     workspace_bytes(view), arena.available());
  }
  view_ = view;
  std::memset(observed_, 0, s.bytes_m);

  const auto rows = static_cast<Eigen::Index>(3 * size_t{view.point_count});
  const auto d = static_cast<Eigen::Index>(view.mode_count);
  const MatrixMapF modes(view.modes.data(), rows, d);
  Eigen::Map<Eigen::MatrixXd> gram(gram_, d, d);
  double worst = 0;
  for (Eigen::Index k = 0; k < d; ++k) {
    for (Eigen::Index l = 0; l <= k; ++l) {
      const double dot = modes.col(k).cast<double>().dot(modes.col(l).cast<double>());
      gram(k, l) = dot;
      gram(l, k) = dot;
      worst = std::fmax(worst, std::fabs(dot - (k == l ? 1.0 : 0.0)));
    }
  }
  // open_model_view has refused such models already; this guards views made by other means.
  if (!(worst <= kModeOrthonormalityTolerance)) {
    arena.reset(mark);
    return diag.fail(Status::kMalformed,
                     "model: the modes are not orthonormal (max |P^T P - I| = %g > %g)", worst,
                     kModeOrthonormalityTolerance);
  }
  return Status::kOk;
}

void Projector::modes_transpose_times(std::span<const uint32_t> ids, const float* residual,
                                      size_t count) {
  const size_t dim = 3 * size_t{view_.point_count};
  const uint32_t d = view_.mode_count;
  if (ids.empty()) {
    Eigen::Map<Eigen::VectorXf> rhs(rhs_f_, d);
    rhs.noalias() = MatrixMapF(view_.modes.data(), static_cast<Eigen::Index>(dim), d).transpose() *
                    VectorMapF(residual, static_cast<Eigen::Index>(dim));
    for (uint32_t k = 0; k < d; ++k) {
      rhs_[k] = rhs_f_[k];
    }
    return;
  }
  for (uint32_t k = 0; k < d; ++k) {
    const float* mode = view_.modes.data() + k * dim;
    double sum = 0;
    for (size_t j = 0; j < count; ++j) {
      const float* p = mode + 3 * size_t{ids[j]};
      const float* r = residual + 3 * j;
      sum += double{p[0]} * r[0] + double{p[1]} * r[1] + double{p[2]} * r[2];
    }
    rhs_[k] = sum;
  }
}

void Projector::fitted_points(std::span<const uint32_t> ids, size_t count) {
  const size_t dim = 3 * size_t{view_.point_count};
  const uint32_t d = view_.mode_count;
  for (uint32_t k = 0; k < d; ++k) {
    solution_f_[k] = static_cast<float>(solution_[k]);
  }
  if (ids.empty()) {
    mean_plus_modes(view_.mean.data(), view_.modes.data(), static_cast<Eigen::Index>(dim),
                    solution_f_, d, fitted_);
    return;
  }
  for (size_t j = 0; j < count; ++j) {
    for (int c = 0; c < 3; ++c) {
      fitted_[3 * j + c] = view_.mean[3 * size_t{ids[j]} + c];
    }
  }
  for (uint32_t k = 0; k < d; ++k) {
    const float* mode = view_.modes.data() + k * dim;
    const float b = solution_f_[k];
    for (size_t j = 0; j < count; ++j) {
      const float* p = mode + 3 * size_t{ids[j]};
      fitted_[3 * j] += b * p[0];
      fitted_[3 * j + 1] += b * p[1];
      fitted_[3 * j + 2] += b * p[2];
    }
  }
}

Status Projector::assemble_and_factor(std::span<const uint32_t> ids, size_t count,
                                      double noise_variance, Diagnostics& diag) {
  const uint32_t m = view_.point_count;
  const uint32_t d = view_.mode_count;
  const size_t dim = 3 * size_t{m};
  Eigen::Map<Eigen::MatrixXd> system(system_, d, d);
  const Eigen::Map<const Eigen::MatrixXd> gram(gram_, d, d);
  if (ids.empty()) {
    system = gram;
  } else {
    // P_S^T P_S directly from the observed vertices, or as P^T P minus the missing ones,
    // whichever set is smaller.
    const bool from_missing = count > m - count;
    size_t set_size = 0;
    if (from_missing) {
      for (uint32_t v = 0; v < m; ++v) {
        if (observed_[v] == 0) {
          set_ids_[set_size++] = v;
        }
      }
    } else {
      std::memcpy(set_ids_, ids.data(), count * sizeof(uint32_t));
      set_size = count;
    }
    for (uint32_t k = 0; k < d; ++k) {
      const float* pk = view_.modes.data() + k * dim;
      for (uint32_t l = 0; l <= k; ++l) {
        const float* pl = view_.modes.data() + l * dim;
        double sum = 0;
        for (size_t j = 0; j < set_size; ++j) {
          const size_t at = 3 * size_t{set_ids_[j]};
          sum += double{pk[at]} * pl[at] + double{pk[at + 1]} * pl[at + 1] +
                 double{pk[at + 2]} * pl[at + 2];
        }
        const double value = from_missing ? gram(k, l) - sum : sum;
        system(k, l) = value;
        system(l, k) = value;
      }
    }
  }
  double largest_diagonal = 0;
  for (uint32_t k = 0; k < d; ++k) {
    system(k, k) += noise_variance / view_.variances[k];
    largest_diagonal = std::fmax(largest_diagonal, system(k, k));
  }
  // In place in the arena: LLT over a Ref factors the mapped memory itself.
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(system);
  double smallest_pivot = INFINITY;
  for (uint32_t k = 0; k < d; ++k) {
    smallest_pivot = std::fmin(smallest_pivot, system(k, k) * system(k, k));
  }
  if (llt.info() != Eigen::Success || !(smallest_pivot > 1e-10 * largest_diagonal)) {
    return diag.fail(Status::kInvalidArgument,
                     "%zu points (%zu coordinates) do not determine the %u modes; give "
                     "more points or a noise_variance > 0 (the Mahalanobis prior)",
                     count, 3 * count, d);
  }
  return Status::kOk;
}

void Projector::solve() {
  const uint32_t d = view_.mode_count;
  const Eigen::Map<const Eigen::MatrixXd> factor(system_, d, d);
  Eigen::Map<Eigen::VectorXd> x(solution_, d);
  x = Eigen::Map<const Eigen::VectorXd>(rhs_, d);
  factor.triangularView<Eigen::Lower>().solveInPlace(x);
  factor.triangularView<Eigen::Lower>().transpose().solveInPlace(x);
}

Status Projector::project(std::span<const float> points, std::span<const uint32_t> ids,
                          const ProjectOptions& options, std::span<float> weights,
                          Projection* projection, Diagnostics& diag) {
  if (gram_ == nullptr) {
    return diag.fail(Status::kInvalidHandle, "the projector was not initialised");
  }
  const uint32_t m = view_.point_count;
  const uint32_t d = view_.mode_count;
  const size_t count = ids.empty() ? m : ids.size();
  if (points.size() != 3 * count) {
    return ids.empty()
               ? diag.fail(Status::kInvalidArgument,
                           "%zu floats for a complete shape of %u points (need %zu)", points.size(),
                           m, 3 * count)
               : diag.fail(Status::kInvalidArgument,
                           "%zu floats for %zu point ids (need 3 per point)", points.size(), count);
  }
  if (weights.size() < d) {
    return diag.fail(Status::kBufferTooSmall, "room for %zu weights; the model has %u modes",
                     weights.size(), d);
  }
  if (!std::isfinite(options.noise_variance) || options.noise_variance < 0) {
    return diag.fail(Status::kInvalidArgument, "noise_variance %g must be finite and >= 0",
                     options.noise_variance);
  }
  const bool estimate_pose = options.pose != Pose::kNone;
  if (options.pose != Pose::kNone && options.pose != Pose::kRigid &&
      options.pose != Pose::kSimilarity) {
    return diag.fail(Status::kInvalidArgument, "pose %u is not a Pose",
                     static_cast<uint32_t>(options.pose));
  }
  if (estimate_pose) {
    if (options.max_iterations < 1 || !(options.tolerance > 0) ||
        !std::isfinite(options.tolerance)) {
      return diag.fail(Status::kInvalidArgument,
                       "max_iterations %u must be >= 1 and tolerance %g > 0",
                       options.max_iterations, options.tolerance);
    }
    if (count < 3) {
      return diag.fail(Status::kInvalidArgument,
                       "estimating the pose needs at least 3 points, got %zu", count);
    }
  }
  if (!all_finite(points)) {
    return diag.fail(Status::kNonFinite, "the points contain NaN or infinity");
  }
  for (size_t j = 0; j < ids.size(); ++j) {
    const uint32_t id = ids[j];
    const bool bad = id >= m || observed_[id] != 0;
    if (bad) {
      for (size_t i = 0; i < j; ++i) {
        observed_[ids[i]] = 0;
      }
      return id >= m ? diag.fail(Status::kInvalidArgument,
                                 "point id %u (entry %zu) is not a vertex (the model "
                                 "has %u)",
                                 id, j, m)
                     : diag.fail(Status::kInvalidArgument,
                                 "point id %u appears twice (entries before and at %zu)", id, j);
    }
    observed_[id] = 1;
  }
  const Status factored = assemble_and_factor(ids, count, options.noise_variance, diag);
  for (uint32_t id : ids) {
    observed_[id] = 0;
  }
  SSM_TRY(factored);

  auto mean_at = [&](size_t j) { return view_.mean.data() + 3 * size_t{ids.empty() ? j : ids[j]}; };
  const float* x = points.data();
  Similarity to_model;  // U: points' frame -> model frame
  double objective = INFINITY;
  uint32_t iterations = 0;
  bool converged = !estimate_pose;
  const bool with_scale = options.pose == Pose::kSimilarity;

  if (estimate_pose) {
    // Start from the mean shape (b = 0).
    for (size_t j = 0; j < count; ++j) {
      std::memcpy(fitted_ + 3 * j, mean_at(j), 3 * sizeof(float));
    }
    SSM_TRY(align_points(x, fitted_, count, with_scale, &to_model, diag));
  }
  const uint32_t rounds = estimate_pose ? options.max_iterations : 1;
  for (uint32_t round = 0; round < rounds; ++round) {
    // Residuals in the model frame: U(x_j) - mean_j.
    const Eigen::Matrix3f linear = (to_model.scale * to_model.rotation).cast<float>();
    const Eigen::Vector3f translation = to_model.translation.cast<float>();
    for (size_t j = 0; j < count; ++j) {
      const Eigen::Vector3f moved =
          estimate_pose ? Eigen::Vector3f(linear * Eigen::Vector3f(x + 3 * j) + translation)
                        : Eigen::Vector3f(x + 3 * j);
      Eigen::Map<Eigen::Vector3f>(residual_ + 3 * j) = moved - Eigen::Vector3f(mean_at(j));
    }
    modes_transpose_times(ids, residual_, count);
    solve();
    ++iterations;
    if (!estimate_pose) {
      break;
    }
    fitted_points(ids, count);
    SSM_TRY(align_points(x, fitted_, count, with_scale, &to_model, diag));
    // The objective after both steps: it never increases (each step minimises it exactly).
    double residual_sum = 0;
    const Eigen::Matrix3d linear_d = to_model.scale * to_model.rotation;
    for (size_t j = 0; j < count; ++j) {
      const Eigen::Vector3d moved =
          linear_d * Eigen::Vector3f(x + 3 * j).cast<double>() + to_model.translation;
      residual_sum += (moved - Eigen::Vector3f(fitted_ + 3 * j).cast<double>()).squaredNorm();
    }
    double prior = 0;
    for (uint32_t k = 0; k < d; ++k) {
      prior += solution_[k] * solution_[k] / view_.variances[k];
    }
    const double next = residual_sum + options.noise_variance * prior;
    if (next <= 1e-30 || (round > 0 && objective - next <= options.tolerance * objective)) {
      converged = true;
      objective = next;
      break;
    }
    objective = next;
  }

  for (uint32_t k = 0; k < d; ++k) {
    weights[k] = static_cast<float>(solution_[k]);
  }
  if (projection != nullptr) {
    // RMS in the points' frame: T(S(b)) against x.
    fitted_points(ids, count);
    const Similarity transform = estimate_pose ? to_model.inverse() : Similarity{};
    double sum = 0;
    for (size_t j = 0; j < count; ++j) {
      const Eigen::Vector3d model_point = Eigen::Vector3f(fitted_ + 3 * j).cast<double>();
      sum +=
          (transform.apply(model_point) - Eigen::Vector3f(x + 3 * j).cast<double>()).squaredNorm();
    }
    projection->transform = transform;
    projection->rms_residual = std::sqrt(sum / static_cast<double>(count));
    projection->mahalanobis = mahalanobis_distance(view_.variances, weights.first(d));
    projection->log_density = log_density(view_.variances, weights.first(d));
    projection->iterations = iterations;
    projection->converged = converged;
  }
  return Status::kOk;
}

}  // namespace ssm::model
