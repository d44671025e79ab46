// Quality of a statistical shape model (thesis Sec. 4.3.1, after Davies): compactness,
// generalization (leave-one-out) and specificity, each as a curve over the number of modes.
//
// Generalization and specificity are reported twice: as the mean point-to-point distance between
// corresponding vertices, and as the mean symmetric surface distance (ASD, src/query) between the
// surfaces. Point-to-point alone rewards miscorrespondence - a model that slides points along the
// surface looks worse than it is, and one that matches wrong points can look better - so the
// surface measure is the one to compare with the thesis's 0.7 +- 0.2 mm.
//
// Modelling code: uses the heap (and an Embree device for the surface distances).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "model/model_file.h"
#include "model/procrustes.h"

namespace ssm::model {

struct QualityOptions {
  // How a shape is brought into the model frame: the same alignment the model was built with
  // (metadata "alignment"). align = false: the shapes are already in the model frame.
  bool align = true;
  TransformKind alignment = TransformKind::kSimilarity;
  // The mode counts k at which generalization and specificity are evaluated, ascending.
  // Empty: every k from 1 to the most available (n - 2 for leave-one-out models of n shapes,
  // the model's mode count for specificity).
  std::vector<size_t> mode_counts;
  size_t specificity_samples = 100;
  // Specificity by surface distance: the sample's surface distance is computed to this many
  // training shapes nearest by point-to-point distance and the smallest is taken (computing it
  // to all n shapes gives the same answer unless the two orders disagree beyond the top few).
  size_t specificity_candidates = 3;
  uint64_t seed = 1;
  bool surface_distances = true;  // needs the model's triangles
  unsigned threads = 0;           // for the surface-distance queries; 0 = all cores
};

// Mean and standard deviation (over the left-out shapes, or over the random samples) at one
// mode count.
struct QualityPoint {
  size_t modes = 0;
  double point_mean = 0;  // mean point-to-point distance (model units, mm)
  double point_sd = 0;
  double surface_mean = 0;  // mean symmetric surface distance (ASD)
  double surface_sd = 0;
};

struct QualityReport {
  size_t shape_count = 0;
  size_t point_count = 0;
  // compactness[k-1]: the fraction of the total variance in the first k modes of the model.
  std::vector<double> variances;
  std::vector<double> compactness;
  std::vector<QualityPoint> generalization;
  std::vector<QualityPoint> specificity;
  bool has_surface_distances = false;
  double seconds = 0;
};

// Evaluates `model` against its training shapes (n >= 3, each 3 x m in vertex order, any
// pose). Generalization rebuilds the model n times without shape i (the same alignment, PCA with
// every mode), fits it to shape i (pose and shape weights, alternating; errors measured in shape
// i's own frame) and averages. Specificity draws `specificity_samples` random instances with k
// modes (b_j ~ N(0, lambda_j)) and takes each one's distance to the nearest training shape
// aligned to the model mean. Errors: kInvalidArgument (sizes, options), kNonFinite.
[[nodiscard]] Status evaluate_model_quality(const ModelView& model,
                                            std::span<const Eigen::Matrix3Xd> shapes,
                                            const QualityOptions& options, QualityReport* report,
                                            Diagnostics& diag);

// The best fit of a model (mean, orthonormal modes as columns, 3m x k) to `target` (3 x m): the
// transform T and weights b minimising sum_j |T(mean + P b)_j - target_j|^2, by alternating
// (exact in each step for rigid and similarity). Returns T(mean + P b) in `fitted`.
[[nodiscard]] Status fit_model_to_shape(const Eigen::VectorXd& mean, const Eigen::MatrixXd& modes,
                                        const Eigen::Matrix3Xd& target, bool align,
                                        TransformKind kind, Eigen::Matrix3Xd* fitted,
                                        Eigen::VectorXd* weights, Diagnostics& diag);

}  // namespace ssm::model
