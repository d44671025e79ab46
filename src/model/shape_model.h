// The shape model at run time (thesis eq. 4.10 and 4.11) over a ModelView: instances
// S(b, T) = T(mean + P b), projection of complete or partial shapes onto the model, and the
// Gaussian prior of the shape weights b (Mahalanobis distance, log-density, sampling).
//
// Kernel code: nothing here allocates. Projector::init takes all the workspace projection needs
// from an Arena (sized by Projector::workspace_bytes), so project() runs in fixed memory.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <random>
#include <span>

#include "core/arena.h"
#include "core/diagnostics.h"
#include "core/status.h"
#include "model/model_file.h"

namespace ssm::model {

// x -> scale * rotation * x + translation, with rotation proper (orthonormal, det +1).
struct Similarity {
  double scale = 1;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d apply(const Eigen::Vector3d& point) const {
    return scale * (rotation * point) + translation;
  }
  Similarity inverse() const;
};

// kInvalidArgument / kNonFinite unless scale > 0 and finite, rotation orthonormal to 1e-5 with
// det +1, translation finite. `what` starts the message (e.g. "ssm_model_instance: transform").
[[nodiscard]] Status check_similarity(const Similarity& transform, const char* what,
                                      Diagnostics& diag);

// points (3m floats) = T(mean + P b). `weights` may hold fewer than d values (the rest are 0).
// Allocates nothing. Errors: kInvalidArgument (too many weights, bad transform),
// kBufferTooSmall (points), kNonFinite (weights, or an instance that overflows float: points
// is then zeroed).
[[nodiscard]] Status model_instance(const ModelView& view, std::span<const float> weights,
                                    const Similarity& transform, std::span<float> points,
                                    Diagnostics& diag);

// sqrt(sum_k b_k^2 / lambda_k) over the given weights (missing ones are 0).
double mahalanobis_distance(std::span<const float> variances, std::span<const float> weights);

// log N(b; 0, diag(lambda)) = -1/2 sum_k (b_k^2 / lambda_k + log(2 pi lambda_k)): the density of
// the d shape weights (not of the 3m coordinates).
double log_density(std::span<const float> variances, std::span<const float> weights);

// A random plausible shape's weights: b_k = sqrt(lambda_k) z_k with z standard normal.
void sample_weights(std::span<const float> variances, std::mt19937_64& rng, std::span<float> out);

enum class Pose : uint32_t { kNone = 0, kRigid = 1, kSimilarity = 2 };

struct ProjectOptions {
  // sigma^2 of the Mahalanobis prior (model units squared, e.g. mm^2): minimises
  // sum_j |S(b)_j - x_j|^2 + sigma^2 sum_k b_k^2 / lambda_k. 0 = plain least squares (eq. 4.11
  // for a complete shape); partial shapes with fewer than d/3 points need sigma^2 > 0.
  double noise_variance = 0;
  // kNone: the points are in the model frame. Otherwise T is estimated too (alternating with b;
  // needs >= 3 points, not all in one place).
  Pose pose = Pose::kNone;
  uint32_t max_iterations = 100;  // alternations when estimating the pose
  double tolerance = 1e-10;       // stop when the objective drops by less than this (relative)
};

struct Projection {
  Similarity transform;     // model frame -> points' frame (identity for Pose::kNone)
  double rms_residual = 0;  // RMS of |T(S(b))_j - x_j| over the given points
  double mahalanobis = 0;
  double log_density = 0;
  uint32_t iterations = 0;  // 1 for Pose::kNone
  bool converged = false;   // the tolerance was met (always true for Pose::kNone)
};

// Projection of a shape onto the model: the weights b (and pose T) that explain given points
// x_j of vertices ids[j] best. The least-squares system P_S^T P_S + sigma^2 Lambda^-1 over the
// observed vertices S is assembled from P^T P precomputed at init (subtracting the missing
// vertices when fewer are missing than observed) and factored in arena memory.
class Projector {
 public:
  // Arena bytes init() takes for `view` (including alignment padding).
  static size_t workspace_bytes(const ModelView& view);

  // Reserves the workspace from `arena` and precomputes P^T P, checking that the modes are
  // orthonormal (kMalformed otherwise). kOutOfMemory if the arena is too small.
  [[nodiscard]] Status init(const ModelView& view, Arena& arena, Diagnostics& diag);

  // points: 3k floats x0 y0 z0 ...; ids: the k vertex ids they observe (distinct, < m), or empty
  // for a complete shape (k = m, in vertex order). weights: at least d floats; the first d are
  // written. `projection` may be null. Allocates nothing. Not thread-safe (uses the workspace).
  [[nodiscard]] Status project(std::span<const float> points, std::span<const uint32_t> ids,
                               const ProjectOptions& options, std::span<float> weights,
                               Projection* projection, Diagnostics& diag);

  const ModelView& view() const { return view_; }

 private:
  // rhs = P_S^T r for compact residuals r (3k); y = mean_S + P_S b (3k).
  void modes_transpose_times(std::span<const uint32_t> ids, const float* residual, size_t count);
  void fitted_points(std::span<const uint32_t> ids, size_t count);
  Status assemble_and_factor(std::span<const uint32_t> ids, size_t count, double noise_variance,
                             Diagnostics& diag);
  void solve();

  ModelView view_;
  double* gram_ = nullptr;       // P^T P, d x d, column-major
  double* system_ = nullptr;     // the factored system of the current call, d x d
  double* rhs_ = nullptr;        // d
  double* solution_ = nullptr;   // d
  float* solution_f_ = nullptr;  // d, for the float products
  float* rhs_f_ = nullptr;       // d
  float* residual_ = nullptr;    // 3m
  float* fitted_ = nullptr;      // 3m
  uint32_t* set_ids_ = nullptr;  // m: the smaller of the observed / missing vertex sets
  uint8_t* observed_ = nullptr;  // m: 1 where a vertex was given in the current call
};

}  // namespace ssm::model
