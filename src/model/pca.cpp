#include "model/pca.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "core/result.h"

namespace ssm::model {
namespace {

// A dense covariance beyond this many rows (8 * 16384^2 = 2 GiB) is refused: use the other route.
constexpr Eigen::Index kMaxDenseEigenproblem = 16384;

// Eigen returns ascending eigenvalues; we want the `rank` largest, descending, each above
// `variance_floor` (the round-off level of the data) too.
Eigen::Index numerical_rank(const Eigen::VectorXd& ascending, double variance_floor) {
  const double largest = ascending(ascending.size() - 1);
  Eigen::Index rank = 0;
  for (Eigen::Index k = ascending.size() - 1; k >= 0; --k) {
    if (!(ascending(k) > kPcaRelativeRankTolerance * largest) || !(ascending(k) > variance_floor)) {
      break;
    }
    ++rank;
  }
  return rank;
}

// Makes each mode's largest-magnitude entry positive, so results do not depend on the solver's
// arbitrary sign (and the two routes agree entry by entry).
void fix_signs(Eigen::MatrixXd* modes) {
  for (Eigen::Index k = 0; k < modes->cols(); ++k) {
    Eigen::Index largest = 0;
    modes->col(k).cwiseAbs().maxCoeff(&largest);
    if ((*modes)(largest, k) < 0) {
      modes->col(k) *= -1;
    }
  }
}

}  // namespace

const char* pca_route_name(PcaRoute route) {
  switch (route) {
    case PcaRoute::kAuto: return "auto";
    case PcaRoute::kGram: return "gram";
    case PcaRoute::kDirect: return "direct";
  }
  return "unknown";
}

size_t choose_mode_count(std::span<const double> variances, double total_variance, size_t max_modes,
                         double variance_fraction) {
  size_t limit = variances.size();
  if (max_modes > 0 && max_modes < limit) {
    limit = max_modes;
  }
  const double threshold = variance_fraction * total_variance * (1 - 1e-12);
  double cumulative = 0;
  for (size_t k = 0; k < variances.size(); ++k) {
    cumulative += variances[k];
    if (cumulative >= threshold) {
      return std::min(k + 1, limit);
    }
  }
  return limit;
}

Status principal_components(const Eigen::MatrixXd& shapes, const PcaOptions& options,
                            PcaResult* result, Diagnostics& diag) {
  constexpr const char* kWhat = "principal_components";
  if (result == nullptr) {
    return diag.fail(Status::kNullArgument, "%s: result is NULL", kWhat);
  }
  *result = PcaResult{};
  const Eigen::Index dim = shapes.rows();
  const Eigen::Index n = shapes.cols();
  if (dim < 3 || dim % 3 != 0) {
    return diag.fail(Status::kInvalidArgument,
                     "%s: shape vectors have %td rows; expected 3 per point (x y z)", kWhat, dim);
  }
  if (n < 2) {
    return diag.fail(Status::kInvalidArgument, "%s: needs at least 2 shapes, got %td", kWhat, n);
  }
  if (!(options.variance_fraction > 0 && options.variance_fraction <= 1)) {
    return diag.fail(Status::kInvalidArgument, "%s: variance_fraction %g is not in (0, 1]", kWhat,
                     options.variance_fraction);
  }
  if (!shapes.allFinite()) {
    return diag.fail(Status::kNonFinite, "%s: the shapes contain NaN or infinity", kWhat);
  }
  PcaRoute route = options.route;
  if (route == PcaRoute::kAuto) {
    route = dim > n ? PcaRoute::kGram : PcaRoute::kDirect;
  }
  const Eigen::Index size = route == PcaRoute::kGram ? n : dim;
  if (size > kMaxDenseEigenproblem) {
    return diag.fail(Status::kInvalidArgument,
                     "%s: the %s route needs a %td x %td eigenproblem (limit %td); use the %s "
                     "route",
                     kWhat, pca_route_name(route), size, size, kMaxDenseEigenproblem,
                     route == PcaRoute::kGram ? "direct" : "Gram");
  }

  result->route = route;
  result->mean = shapes.rowwise().mean();
  const Eigen::MatrixXd deviations = shapes.colwise() - result->mean;
  const double normaliser = 1.0 / static_cast<double>(n - 1);
  result->total_variance = deviations.squaredNorm() * normaliser;
  if (!(result->total_variance > 0)) {
    return diag.fail(Status::kInvalidArgument, "%s: all %td shapes are identical (no variance)",
                     kWhat, n);
  }
  // The mean shape's squared size about its centroid (its squared norm for a single point).
  const Eigen::Map<const Eigen::Matrix3Xd> mean_points(result->mean.data(), 3, dim / 3);
  double shape_size = (mean_points.colwise() - mean_points.rowwise().mean()).squaredNorm();
  if (!(shape_size > 0)) {
    shape_size = result->mean.squaredNorm();
  }
  const double variance_floor = kPcaRelativeVarianceFloor * shape_size;
  if (!(result->total_variance > variance_floor)) {
    return diag.fail(Status::kInvalidArgument,
                     "%s: all %td shapes are identical up to round-off (total variance %g is %g "
                     "of the mean shape's squared size %g; variation needs more than %g)",
                     kWhat, n, result->total_variance, result->total_variance / shape_size,
                     shape_size, kPcaRelativeVarianceFloor);
  }

  // Only the lower triangle is formed (rankUpdate) and read (the solver uses the lower part).
  Eigen::MatrixXd matrix = Eigen::MatrixXd::Zero(size, size);
  if (route == PcaRoute::kGram) {
    matrix.selfadjointView<Eigen::Lower>().rankUpdate(deviations.transpose(), normaliser);
  } else {
    matrix.selfadjointView<Eigen::Lower>().rankUpdate(deviations, normaliser);
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(matrix);
  if (eigen.info() != Eigen::Success) {
    return diag.fail(Status::kNotConverged, "%s: the %td x %td eigensolver did not converge", kWhat,
                     size, size);
  }
  const Eigen::VectorXd& ascending = eigen.eigenvalues();
  const Eigen::Index rank = numerical_rank(ascending, variance_floor);
  if (rank == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "%s: no mode of the %td shapes has a variance above round-off (the largest, "
                     "%g, is %g of the mean shape's squared size %g; a mode needs more than %g)",
                     kWhat, n, ascending(ascending.size() - 1),
                     ascending(ascending.size() - 1) / shape_size, shape_size,
                     kPcaRelativeVarianceFloor);
  }
  result->rank = static_cast<size_t>(rank);
  Eigen::VectorXd all_variances(rank);
  for (Eigen::Index k = 0; k < rank; ++k) {
    all_variances(k) = ascending(size - 1 - k);
  }
  const auto kept = static_cast<Eigen::Index>(
      choose_mode_count(std::span<const double>(all_variances.data(), rank), result->total_variance,
                        options.max_modes, options.variance_fraction));
  result->variances = all_variances.head(kept);

  // The eigenvectors of the kept variances, largest first.
  Eigen::MatrixXd vectors(size, kept);
  for (Eigen::Index k = 0; k < kept; ++k) {
    vectors.col(k) = eigen.eigenvectors().col(size - 1 - k);
  }
  if (route == PcaRoute::kGram) {
    // eq. 4.9: p_k = D q_k, normalised (|D q_k|^2 = (n - 1) mu_k).
    result->modes = deviations * vectors;
    for (Eigen::Index k = 0; k < kept; ++k) {
      result->modes.col(k).normalize();
    }
  } else {
    result->modes = std::move(vectors);
  }
  fix_signs(&result->modes);
  return Status::kOk;
}

}  // namespace ssm::model
