// Shape alignment (thesis Sec. 4.2): pairwise weighted least-squares alignment (Kabsch for
// rigid, Umeyama for similarity, normal equations for affine) and generalized Procrustes
// analysis, Alg. 4.1. Shapes are 3 x m matrices (one column per corresponding point).
//
// Modelling code: may use the heap. The 3x3 core (`rotation_scale_from_moments`) allocates
// nothing and is shared with the kernel's projection.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm::model {

enum class TransformKind { kRigid, kSimilarity, kAffine };

// "rigid", "similarity", "affine".
const char* transform_kind_name(TransformKind kind);

// x -> linear * x + translation. Rigid: linear = R; similarity: s R; affine: any matrix.
struct AffineTransform {
  Eigen::Matrix3d linear = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Matrix3Xd apply(const Eigen::Matrix3Xd& points) const;
  Eigen::Matrix4d homogeneous() const;
};

// The rotation R (det +1) and scale s maximising trace(R^T covariance) for
// covariance = sum_j w_j (t_j - mean_t)(s_j - mean_s)^T and source variance
// sum_j w_j |s_j - mean_s|^2 (weights summing to 1). Reflections are excluded by flipping the
// sign of the smallest singular direction (Umeyama 1991, eq. 39-43). Allocates nothing.
void rotation_scale_from_moments(const Eigen::Matrix3d& covariance, double source_variance,
                                 bool with_scale, Eigen::Matrix3d* rotation, double* scale);

// The transform T of `kind` minimising sum_j w_j |T(source_j) - target_j|^2.
// weights: empty = uniform; otherwise one finite, non-negative weight per point with a positive
// sum. Fails (kInvalidArgument) when the problem is degenerate: all weighted source points at
// one place, or (affine) coplanar source points.
[[nodiscard]] Status align_pair(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                std::span<const double> weights, TransformKind kind,
                                AffineTransform* out, Diagnostics& diag);

struct ProcrustesOptions {
  TransformKind kind = TransformKind::kSimilarity;
  std::vector<double> weights;  // per point (e.g. vertex areas); empty = uniform
  double tolerance = 1e-8;      // stop when RMS change of the mean / RMS radius of the mean < this
  int max_iterations = 100;
  size_t reference = 0;  // the shape used as the first estimate of the mean (step 2)
};

struct ProcrustesResult {
  std::vector<Eigen::Matrix3Xd> aligned;  // aligned[i] = transforms[i].apply(shapes[i])
  std::vector<AffineTransform> transforms;
  Eigen::Matrix3Xd mean;  // the normalised mean the shapes were aligned to
  int iterations = 0;
  bool converged = false;
  double mean_change = 0;    // the last relative change of the mean
  std::vector<double> cost;  // D of eq. 4.6 after each iteration (weighted)
};

// Generalized Procrustes analysis (Alg. 4.1). Each iteration aligns every input shape to the
// current mean and averages. The mean is then normalised so that the problem's gauge freedom
// cannot make it drift or collapse: weighted centroid at the origin; orientation fixed by
// rotating it onto the previous mean; for similarity its RMS radius is the average RMS radius of
// the inputs (so results stay in input units, e.g. mm); for affine its 3x3 second-moment matrix
// is that of the reference shape. Returns kNotConverged (result filled with the last iterate)
// when max_iterations pass before the tolerance is met.
[[nodiscard]] Status generalized_procrustes(std::span<const Eigen::Matrix3Xd> shapes,
                                            const ProcrustesOptions& options,
                                            ProcrustesResult* result, Diagnostics& diag);

}  // namespace ssm::model
