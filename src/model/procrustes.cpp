#include "model/procrustes.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <cmath>

#include "core/result.h"

namespace ssm::model {
namespace {

// Weights normalised to sum 1 (uniform when none are given), validated.
Status normalised_weights(std::span<const double> given, Eigen::Index point_count, const char* what,
                          Eigen::VectorXd* out, Diagnostics& diag) {
  if (given.empty()) {
    *out = Eigen::VectorXd::Constant(point_count, 1.0 / static_cast<double>(point_count));
    return Status::kOk;
  }
  if (static_cast<Eigen::Index>(given.size()) != point_count) {
    return diag.fail(Status::kInvalidArgument, "%s: %zu weights for %td points", what, given.size(),
                     point_count);
  }
  double sum = 0;
  for (size_t j = 0; j < given.size(); ++j) {
    if (!std::isfinite(given[j]) || given[j] < 0) {
      return diag.fail(Status::kInvalidArgument,
                       "%s: weight %zu is %g (weights must be finite and >= 0)", what, j, given[j]);
    }
    sum += given[j];
  }
  if (!(sum > 0) || !std::isfinite(sum)) {
    return diag.fail(Status::kInvalidArgument, "%s: the weights sum to %g, not a positive number",
                     what, sum);
  }
  *out = Eigen::Map<const Eigen::VectorXd>(given.data(), point_count) / sum;
  return Status::kOk;
}

Status check_finite(const Eigen::Matrix3Xd& points, const char* what, const char* name,
                    Diagnostics& diag) {
  if (!points.allFinite()) {
    return diag.fail(Status::kNonFinite, "%s: the %s points contain NaN or infinity", what, name);
  }
  return Status::kOk;
}

// sum_j w_j |p_j|^2 for centred points.
double weighted_sum_squares(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& w) {
  return points.colwise().squaredNorm().dot(w);
}

// Alignment of already validated input; `w` sums to 1.
Status align_validated(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                       const Eigen::VectorXd& w, TransformKind kind, AffineTransform* out,
                       const char* what, Diagnostics& diag) {
  const Eigen::Vector3d source_centroid = source * w;
  const Eigen::Vector3d target_centroid = target * w;
  const Eigen::Matrix3Xd source_centred = source.colwise() - source_centroid;
  const Eigen::Matrix3Xd target_centred = target.colwise() - target_centroid;
  const Eigen::Matrix3Xd weighted_source = source_centred * w.asDiagonal();
  const Eigen::Matrix3d covariance = target_centred * weighted_source.transpose();
  const double source_variance = weighted_sum_squares(source_centred, w);
  // Relative to the coordinates' magnitude: a variance at rounding level is no spread at all.
  const double magnitude = source_centroid.squaredNorm() + source_variance;
  if (!(source_variance > 1e-24 * magnitude)) {
    return diag.fail(Status::kInvalidArgument,
                     "%s: the weighted source points all lie at one place (variance %g): no "
                     "rotation or scale is defined",
                     what, source_variance);
  }
  if (kind == TransformKind::kAffine) {
    const Eigen::Matrix3d second_moment = source_centred * weighted_source.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(second_moment);
    const Eigen::Vector3d spread = eigen.eigenvalues();
    if (!(spread(0) > 1e-12 * spread(2))) {
      return diag.fail(Status::kInvalidArgument,
                       "%s: the weighted source points are coplanar or collinear (second-moment "
                       "eigenvalues %g, %g, %g): an affine map is not determined",
                       what, spread(0), spread(1), spread(2));
    }
    out->linear = covariance * second_moment.inverse();
  } else {
    Eigen::Matrix3d rotation;
    double scale = 1;
    rotation_scale_from_moments(covariance, source_variance, kind == TransformKind::kSimilarity,
                                &rotation, &scale);
    out->linear = scale * rotation;
  }
  out->translation = target_centroid - out->linear * source_centroid;
  return Status::kOk;
}

Eigen::Matrix3Xd centred(const Eigen::Matrix3Xd& points, const Eigen::VectorXd& w) {
  const Eigen::Vector3d centroid = points * w;
  return points.colwise() - centroid;
}

}  // namespace

const char* transform_kind_name(TransformKind kind) {
  switch (kind) {
    case TransformKind::kRigid: return "rigid";
    case TransformKind::kSimilarity: return "similarity";
    case TransformKind::kAffine: return "affine";
  }
  return "unknown";
}

Eigen::Matrix3Xd AffineTransform::apply(const Eigen::Matrix3Xd& points) const {
  return (linear * points).colwise() + translation;
}

Eigen::Matrix4d AffineTransform::homogeneous() const {
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  matrix.topLeftCorner<3, 3>() = linear;
  matrix.topRightCorner<3, 1>() = translation;
  return matrix;
}

void rotation_scale_from_moments(const Eigen::Matrix3d& covariance, double source_variance,
                                 bool with_scale, Eigen::Matrix3d* rotation, double* scale) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  // Singular values come sorted in decreasing order: flipping the last one loses the least.
  Eigen::Vector3d signs(1, 1, 1);
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) {
    signs(2) = -1;
  }
  *rotation = svd.matrixU() * signs.asDiagonal() * svd.matrixV().transpose();
  *scale = 1;
  if (with_scale && source_variance > 0) {
    *scale = svd.singularValues().dot(signs) / source_variance;
  }
}

Status align_pair(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                  std::span<const double> weights, TransformKind kind, AffineTransform* out,
                  Diagnostics& diag) {
  constexpr const char* kWhat = "align_pair";
  if (out == nullptr) {
    return diag.fail(Status::kNullArgument, "%s: out is NULL", kWhat);
  }
  if (source.cols() != target.cols()) {
    return diag.fail(Status::kInvalidArgument, "%s: %td source points but %td target points", kWhat,
                     source.cols(), target.cols());
  }
  const Eigen::Index needed = kind == TransformKind::kAffine ? 4 : 1;
  if (source.cols() < needed) {
    return diag.fail(Status::kInvalidArgument,
                     "%s: %s alignment needs at least %td points, got %td", kWhat,
                     transform_kind_name(kind), needed, source.cols());
  }
  SSM_TRY(check_finite(source, kWhat, "source", diag));
  SSM_TRY(check_finite(target, kWhat, "target", diag));
  Eigen::VectorXd w;
  SSM_TRY(normalised_weights(weights, source.cols(), kWhat, &w, diag));
  return align_validated(source, target, w, kind, out, kWhat, diag);
}

Status generalized_procrustes(std::span<const Eigen::Matrix3Xd> shapes,
                              const ProcrustesOptions& options, ProcrustesResult* result,
                              Diagnostics& diag) {
  constexpr const char* kWhat = "generalized_procrustes";
  if (result == nullptr) {
    return diag.fail(Status::kNullArgument, "%s: result is NULL", kWhat);
  }
  *result = ProcrustesResult{};
  if (shapes.size() < 2) {
    return diag.fail(Status::kInvalidArgument, "%s: needs at least 2 shapes, got %zu", kWhat,
                     shapes.size());
  }
  if (options.reference >= shapes.size()) {
    return diag.fail(Status::kInvalidArgument, "%s: reference shape %zu of %zu shapes", kWhat,
                     options.reference, shapes.size());
  }
  if (!(options.tolerance > 0) || !std::isfinite(options.tolerance)) {
    return diag.fail(Status::kInvalidArgument, "%s: tolerance %g must be positive and finite",
                     kWhat, options.tolerance);
  }
  if (options.max_iterations < 1) {
    return diag.fail(Status::kInvalidArgument, "%s: max_iterations %d must be at least 1", kWhat,
                     options.max_iterations);
  }
  const Eigen::Index point_count = shapes[0].cols();
  const Eigen::Index needed = options.kind == TransformKind::kAffine ? 4 : 1;
  if (point_count < needed) {
    return diag.fail(Status::kInvalidArgument,
                     "%s: %s alignment needs at least %td points, got %td", kWhat,
                     transform_kind_name(options.kind), needed, point_count);
  }
  for (size_t i = 0; i < shapes.size(); ++i) {
    if (shapes[i].cols() != point_count) {
      return diag.fail(Status::kInvalidArgument,
                       "%s: shape %zu has %td points but shape 0 has %td (shapes must correspond)",
                       kWhat, i, shapes[i].cols(), point_count);
    }
    if (!shapes[i].allFinite()) {
      return diag.fail(Status::kNonFinite, "%s: shape %zu contains NaN or infinity", kWhat, i);
    }
  }
  Eigen::VectorXd w;
  SSM_TRY(normalised_weights(options.weights, point_count, kWhat, &w, diag));

  const size_t n = shapes.size();
  // Gauge targets of the mean (see the header): average radius, reference second moment.
  double target_radius = 0;
  for (const auto& shape : shapes) {
    target_radius += std::sqrt(weighted_sum_squares(centred(shape, w), w)) / static_cast<double>(n);
  }
  const Eigen::Matrix3Xd reference = centred(shapes[options.reference], w);
  const Eigen::Matrix3d reference_moment = reference * w.asDiagonal() * reference.transpose();
  if (!(target_radius > 0)) {
    return diag.fail(Status::kInvalidArgument, "%s: every shape collapses to a single point",
                     kWhat);
  }

  auto normalise = [&](Eigen::Matrix3Xd* mean, const Eigen::Matrix3Xd* previous) -> Status {
    *mean = centred(*mean, w);
    if (options.kind == TransformKind::kSimilarity) {
      const double radius = std::sqrt(weighted_sum_squares(*mean, w));
      if (!(radius > 0)) {
        return diag.fail(Status::kInvalidArgument, "%s: the mean collapsed to a point", kWhat);
      }
      *mean *= target_radius / radius;
    } else if (options.kind == TransformKind::kAffine) {
      const Eigen::Matrix3d moment = *mean * w.asDiagonal() * mean->transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(moment);
      if (!(eigen.eigenvalues()(0) > 1e-12 * eigen.eigenvalues()(2))) {
        return diag.fail(Status::kInvalidArgument,
                         "%s: the mean became planar: affine alignment is not determined", kWhat);
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> target(reference_moment);
      *mean = target.operatorSqrt() * eigen.operatorInverseSqrt() * *mean;
    }
    if (previous != nullptr) {
      const Eigen::Matrix3d covariance = *previous * w.asDiagonal() * mean->transpose();
      Eigen::Matrix3d rotation;
      double unused_scale = 1;
      rotation_scale_from_moments(covariance, 0, false, &rotation, &unused_scale);
      *mean = rotation * *mean;
    }
    return Status::kOk;
  };

  Eigen::Matrix3Xd mean = reference;
  SSM_TRY(normalise(&mean, nullptr));
  result->transforms.resize(n);
  result->aligned.resize(n);

  auto align_all = [&](const Eigen::Matrix3Xd& to) -> Status {
    for (size_t i = 0; i < n; ++i) {
      const Status status =
          align_validated(shapes[i], to, w, options.kind, &result->transforms[i], kWhat, diag);
      if (status != Status::kOk) {
        return diag.add_context("shape %zu: ", i);
      }
      result->aligned[i] = result->transforms[i].apply(shapes[i]);
    }
    return Status::kOk;
  };

  for (int iteration = 1; iteration <= options.max_iterations; ++iteration) {
    SSM_TRY(align_all(mean));
    double cost = 0;
    Eigen::Matrix3Xd next = Eigen::Matrix3Xd::Zero(3, point_count);
    for (const auto& aligned : result->aligned) {
      cost += weighted_sum_squares(aligned - mean, w);
      next += aligned;
    }
    next /= static_cast<double>(n);
    result->cost.push_back(cost);
    SSM_TRY(normalise(&next, &mean));
    result->mean_change =
        std::sqrt(weighted_sum_squares(next - mean, w) / weighted_sum_squares(mean, w));
    result->iterations = iteration;
    mean = std::move(next);
    if (result->mean_change < options.tolerance) {
      result->converged = true;
      break;
    }
  }
  // The transforms of the last iteration were computed against the previous mean.
  SSM_TRY(align_all(mean));
  result->mean = std::move(mean);
  if (!result->converged) {
    return diag.fail(Status::kNotConverged,
                     "%s: the mean still changed by %g (relative) after %d iterations; tolerance "
                     "%g",
                     kWhat, result->mean_change, result->iterations, options.tolerance);
  }
  return Status::kOk;
}

}  // namespace ssm::model
