// Principal component analysis of corresponded, aligned shapes (thesis Alg. 4.2).
//
// Shapes are the columns of a 3m x n matrix, each laid out x0 y0 z0 x1 y1 z1 ... (the storage
// of an Eigen::Matrix3Xd). The covariance is C = D D^T / (n - 1) with D the deviations from the
// mean: the unbiased sample covariance (the thesis writes 1/n; with 1/(n-1) the variances are
// unbiased estimates of the population's, which the model's prior and sampling rely on).
//
// Routes: when 3m > n the eigenproblem of the small n x n Gram matrix D^T D / (n - 1) is solved
// and its eigenvectors q_k are mapped to p_k = D q_k / |D q_k| (eq. 4.9); otherwise C itself is
// decomposed. Both give the same variances and modes (tested to 1e-5).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <span>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm::model {

enum class PcaRoute { kAuto, kGram, kDirect };

// "auto", "gram", "direct".
const char* pca_route_name(PcaRoute route);

struct PcaOptions {
  PcaRoute route = PcaRoute::kAuto;  // kAuto: Gram when 3m > n, else direct
  size_t max_modes = 0;              // keep at most this many modes; 0 = no limit
  // Keep the fewest modes whose cumulative variance is at least this fraction of the total
  // (0 < fraction <= 1; 1 keeps every mode of non-zero variance).
  double variance_fraction = 1.0;
};

struct PcaResult {
  Eigen::VectorXd mean;              // 3m
  Eigen::MatrixXd modes;             // 3m x d, orthonormal columns, sorted by variance
  Eigen::VectorXd variances;         // d, descending, > 0
  double total_variance = 0;         // trace of C: the variance of all modes, kept or not
  size_t rank = 0;                   // modes of non-zero variance available before selection
  PcaRoute route = PcaRoute::kAuto;  // the route actually taken (kGram or kDirect)
};

// Variances below this fraction of the largest are numerically zero (the data's rank is
// at most n - 1); their modes are never kept.
inline constexpr double kPcaRelativeRankTolerance = 1e-10;

// Variances below this fraction of the mean shape's squared size (the sum over its points of
// |x_j - centroid|^2, the same quantity the variances sum over) are round-off, not variation:
// a mode of variance lambda moves the shape by a relative RMS sqrt(lambda / size), and below
// sqrt(1e-14) = 1e-7 (float32's epsilon, 1.2e-7) the displacement cannot even be stored in the
// model's float32 MEAN and MODES. Such modes are never kept, and a training set whose total
// variance is below the floor (e.g. copies of one shape, which alignment leaves differing by
// ~1e-30) is refused. The shipped model's smallest kept variance is 9.7e-6 of its size.
inline constexpr double kPcaRelativeVarianceFloor = 1e-14;

// The number of modes to keep: the smallest k with variances[0] + ... + variances[k-1] >=
// fraction * total (so at an exact threshold k itself is chosen, not k + 1), capped by
// max_modes (0 = no cap) and by variances.size(). A relative slack of 1e-12 absorbs rounding in
// the sums. `variances` must be sorted in descending order.
size_t choose_mode_count(std::span<const double> variances, double total_variance, size_t max_modes,
                         double variance_fraction);

// PCA of the columns of `shapes` (3m x n, n >= 2). Fails with kInvalidArgument on bad sizes
// or options, kNonFinite on NaN/inf input, kNotConverged if the eigensolver fails, and
// kInvalidArgument when all shapes are identical up to round-off (no variance above
// kPcaRelativeVarianceFloor of the mean shape's size).
[[nodiscard]] Status principal_components(const Eigen::MatrixXd& shapes, const PcaOptions& options,
                                          PcaResult* result, Diagnostics& diag);

}  // namespace ssm::model
