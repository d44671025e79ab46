#include "model/model_quality.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <memory>
#include <numeric>
#include <optional>
#include <random>

#include "core/arena.h"
#include "model/model_builder.h"
#include "model/pca.h"
#include "model/shape_model.h"
#include "query/heap_scene.h"
#include "query/query_device.h"
#include "query/surface_distance.h"
#include "query/triangle_scene.h"

namespace ssm::model {
namespace {

// Symmetric mean surface distance (ASD) between shapes that share the model's triangles.
class SurfaceMeasure {
 public:
  Status init(unsigned threads, std::span<const uint32_t> triangles, uint32_t point_count,
              Diagnostics& diag) {
    triangles_ = triangles;
    point_count_ = point_count;
    if (device_.create(threads, diag) != Status::kOk) {
      return diag.add_context("model quality: ");
    }
    const size_t scratch_bytes = query::surface_distance_scratch_bytes(point_count, point_count);
    scratch_memory_.reset(new std::byte[scratch_bytes]);
    scratch_.emplace(scratch_memory_.get(), scratch_bytes);
    return Status::kOk;
  }

  // The scene of `shape` (3 x m, the model's triangles) into `out`.
  Status build(const Eigen::Matrix3Xd& shape, query::HeapScene* out, Diagnostics& diag) {
    positions_.resize(3 * static_cast<size_t>(shape.cols()));
    Eigen::Map<Eigen::Matrix3Xf>(positions_.data(), 3, shape.cols()) = shape.cast<float>();
    if (out->build(device_, positions_.data(), point_count_, triangles_, diag) != Status::kOk) {
      return diag.add_context("model quality: surface of a shape: ");
    }
    return Status::kOk;
  }

  Status average_symmetric(const query::HeapScene& a, const query::HeapScene& b, double* out,
                           Diagnostics& diag) {
    query::SurfaceDistanceReport report;
    scratch_->reset();
    if (query::surface_distance(a.scene(), b.scene(), query::SurfaceDistanceOptions{}, *scratch_,
                                &report, diag) != Status::kOk) {
      return diag.add_context("model quality: ");
    }
    *out = report.average_symmetric;
    return Status::kOk;
  }

 private:
  query::QueryDevice device_;
  std::span<const uint32_t> triangles_;
  uint32_t point_count_ = 0;
  std::vector<float> positions_;
  std::unique_ptr<std::byte[]> scratch_memory_;
  std::optional<Arena> scratch_;
};

double mean_point_distance(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b) {
  return (a - b).colwise().norm().mean();
}

void mean_and_sd(const std::vector<double>& values, double* mean, double* sd) {
  const double n = static_cast<double>(values.size());
  *mean = std::accumulate(values.begin(), values.end(), 0.0) / n;
  double squares = 0;
  for (double v : values) squares += (v - *mean) * (v - *mean);
  *sd = values.size() > 1 ? std::sqrt(squares / (n - 1)) : 0.0;
}

Eigen::Matrix3Xd as_points(const Eigen::VectorXd& column) {
  return Eigen::Map<const Eigen::Matrix3Xd>(column.data(), 3, column.size() / 3);
}

// x -> A^-1 (x - t): the inverse of an affine transform, applied to points.
Eigen::Matrix3Xd apply_inverse(const AffineTransform& transform, const Eigen::Matrix3Xd& points) {
  const Eigen::Matrix3d inverse = transform.linear.inverse();
  return inverse * (points.colwise() - transform.translation);
}

Status check_mode_counts(const std::vector<size_t>& counts, Diagnostics& diag) {
  for (size_t i = 0; i < counts.size(); ++i) {
    if (counts[i] == 0 || (i > 0 && counts[i] <= counts[i - 1])) {
      return diag.fail(Status::kInvalidArgument,
                       "model quality: mode counts must be positive and ascending (entry %zu "
                       "is %zu)",
                       i, counts[i]);
    }
  }
  return Status::kOk;
}

// The requested mode counts up to `available`, or 1..available when none were requested.
std::vector<size_t> mode_counts_up_to(const std::vector<size_t>& requested, size_t available) {
  std::vector<size_t> counts;
  if (requested.empty()) {
    for (size_t k = 1; k <= available; ++k) counts.push_back(k);
  } else {
    for (size_t k : requested) {
      if (k <= available) counts.push_back(k);
    }
  }
  return counts;
}

}  // namespace

Status fit_model_to_shape(const Eigen::VectorXd& mean, const Eigen::MatrixXd& modes,
                          const Eigen::Matrix3Xd& target, bool align, TransformKind kind,
                          Eigen::Matrix3Xd* fitted, Eigen::VectorXd* weights, Diagnostics& diag) {
  const Eigen::Index m = target.cols();
  if (mean.size() != 3 * m || modes.rows() != 3 * m) {
    return diag.fail(Status::kInvalidArgument,
                     "fit_model_to_shape: model of %td coordinates, shape of %td points",
                     mean.size(), m);
  }
  Eigen::VectorXd b = Eigen::VectorXd::Zero(modes.cols());
  Eigen::VectorXd current = mean;
  AffineTransform transform;
  double previous = std::numeric_limits<double>::infinity();
  // Affine poses trade off against modes that are themselves nearly affine, which makes the
  // alternation converge slowly; rigid and similarity converge in a few steps.
  const int max_iterations = kind == TransformKind::kAffine ? 2000 : 200;
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    const Eigen::Matrix3Xd shape = as_points(current);
    if (align && align_pair(shape, target, {}, kind, &transform, diag) != Status::kOk) {
      return diag.add_context("fit_model_to_shape: ");
    }
    if (!align || kind != TransformKind::kAffine) {
      // |T(y) - x| = s |y - T^-1(x)| for rigid and similarity T: project T^-1(x).
      const Eigen::Matrix3Xd local = align ? apply_inverse(transform, target) : target;
      const Eigen::Map<const Eigen::VectorXd> local_column(local.data(), 3 * m);
      b = modes.transpose() * (local_column - mean);
    } else {
      // Affine: least squares of (I (x) A) P b = x - t - (I (x) A) mean.
      Eigen::MatrixXd mapped(modes.rows(), modes.cols());
      for (Eigen::Index k = 0; k < modes.cols(); ++k) {
        Eigen::Map<const Eigen::Matrix3Xd> mode(modes.col(k).data(), 3, m);
        Eigen::Map<Eigen::Matrix3Xd>(mapped.col(k).data(), 3, m) = transform.linear * mode;
      }
      const Eigen::Matrix3Xd rest = target - transform.apply(as_points(mean));
      const Eigen::Map<const Eigen::VectorXd> rest_column(rest.data(), 3 * m);
      b = (mapped.transpose() * mapped).ldlt().solve(mapped.transpose() * rest_column);
    }
    current = mean + modes * b;
    const Eigen::Matrix3Xd placed =
        align ? transform.apply(as_points(current)) : as_points(current);
    const double error = (placed - target).squaredNorm();
    if (!std::isfinite(error)) {
      return diag.fail(Status::kNonFinite, "fit_model_to_shape: the fit diverged");
    }
    *fitted = placed;
    if (!align || (iteration > 0 && previous - error <= 1e-12 * previous)) {
      break;
    }
    previous = error;
  }
  if (weights != nullptr) *weights = b;
  return Status::kOk;
}

Status evaluate_model_quality(const ModelView& model, std::span<const Eigen::Matrix3Xd> shapes,
                              const QualityOptions& options, QualityReport* report,
                              Diagnostics& diag) {
  const auto start = std::chrono::steady_clock::now();
  const size_t n = shapes.size();
  const size_t m = model.point_count;
  if (n < 3) {
    return diag.fail(Status::kInvalidArgument,
                     "model quality: %zu shapes; leave-one-out needs at least 3", n);
  }
  for (size_t i = 0; i < n; ++i) {
    if (static_cast<size_t>(shapes[i].cols()) != m) {
      return diag.fail(Status::kInvalidArgument,
                       "model quality: shape %zu has %td points, the model %zu", i,
                       shapes[i].cols(), m);
    }
    if (!shapes[i].allFinite()) {
      return diag.fail(Status::kNonFinite,
                       "model quality: shape %zu has a NaN or infinite "
                       "coordinate",
                       i);
    }
  }
  if (check_mode_counts(options.mode_counts, diag) != Status::kOk) return diag.code();
  if (options.specificity_samples == 0 || options.specificity_candidates == 0) {
    return diag.fail(Status::kInvalidArgument,
                     "model quality: specificity needs at least one sample and one candidate");
  }
  const bool surfaces = options.surface_distances;
  if (surfaces && model.triangles.empty()) {
    return diag.fail(Status::kInvalidArgument,
                     "model quality: surface distances need the model's triangles (the model "
                     "has none)");
  }

  QualityReport out;
  out.shape_count = n;
  out.point_count = m;
  out.has_surface_distances = surfaces;
  const size_t d = model.mode_count;
  double cumulative = 0;
  for (size_t k = 0; k < d; ++k) {
    cumulative += model.variances[k];
    out.variances.push_back(model.variances[k]);
    out.compactness.push_back(cumulative / model.total_variance);
  }

  SurfaceMeasure measure;
  if (surfaces && measure.init(options.threads, model.triangles, static_cast<uint32_t>(m), diag) !=
                      Status::kOk) {
    return diag.code();
  }
  query::HeapScene fitted_scene;

  // ---- Generalization: leave one out, rebuild, fit the left-out shape.
  const std::vector<size_t> loo_counts = mode_counts_up_to(options.mode_counts, n - 2);
  std::vector<std::vector<double>> loo_point(loo_counts.size()), loo_surface(loo_counts.size());
  std::vector<Eigen::Matrix3Xd> others;
  others.reserve(n - 1);
  for (size_t left_out = 0; left_out < n; ++left_out) {
    others.clear();
    for (size_t i = 0; i < n; ++i) {
      if (i != left_out) others.push_back(shapes[i]);
    }
    Eigen::MatrixXd columns;
    if (options.align) {
      ProcrustesOptions procrustes;
      procrustes.kind = options.alignment;
      ProcrustesResult aligned;
      const Status status = generalized_procrustes(others, procrustes, &aligned, diag);
      if (status == Status::kNotConverged) {
        diag.clear();  // the last iterate is a usable alignment; Procrustes rarely needs 100
      } else if (status != Status::kOk) {
        return diag.add_context("model quality: leave-one-out alignment: ");
      }
      columns = shapes_as_columns(aligned.aligned);
    } else {
      columns = shapes_as_columns(others);
    }
    PcaResult pca;
    if (principal_components(columns, PcaOptions{}, &pca, diag) != Status::kOk) {
      return diag.add_context("model quality: leave-one-out PCA: ");
    }
    query::HeapScene truth_scene;
    if (surfaces && measure.build(shapes[left_out], &truth_scene, diag) != Status::kOk) {
      return diag.code();
    }
    for (size_t c = 0; c < loo_counts.size(); ++c) {
      const auto k = static_cast<Eigen::Index>(std::min<size_t>(loo_counts[c], pca.modes.cols()));
      Eigen::Matrix3Xd fitted;
      if (fit_model_to_shape(pca.mean, pca.modes.leftCols(k), shapes[left_out], options.align,
                             options.alignment, &fitted, nullptr, diag) != Status::kOk) {
        return diag.add_context("model quality: leave-one-out fit: ");
      }
      loo_point[c].push_back(mean_point_distance(fitted, shapes[left_out]));
      if (surfaces) {
        double asd = 0;
        if (measure.build(fitted, &fitted_scene, diag) != Status::kOk ||
            measure.average_symmetric(fitted_scene, truth_scene, &asd, diag) != Status::kOk) {
          return diag.code();
        }
        loo_surface[c].push_back(asd);
      }
    }
  }
  for (size_t c = 0; c < loo_counts.size(); ++c) {
    QualityPoint point;
    point.modes = loo_counts[c];
    mean_and_sd(loo_point[c], &point.point_mean, &point.point_sd);
    if (surfaces) mean_and_sd(loo_surface[c], &point.surface_mean, &point.surface_sd);
    out.generalization.push_back(point);
  }

  // ---- Specificity: random instances against the training shapes in the model frame.
  const Eigen::VectorXd mean =
      Eigen::Map<const Eigen::VectorXf>(model.mean.data(), static_cast<Eigen::Index>(3 * m))
          .cast<double>();
  const Eigen::MatrixXd modes =
      Eigen::Map<const Eigen::MatrixXf>(model.modes.data(), static_cast<Eigen::Index>(3 * m),
                                        static_cast<Eigen::Index>(d))
          .cast<double>();
  std::vector<Eigen::Matrix3Xd> training(n);
  std::vector<query::HeapScene> training_scenes(surfaces ? n : 0);
  for (size_t i = 0; i < n; ++i) {
    if (options.align) {
      AffineTransform transform;
      if (align_pair(shapes[i], as_points(mean), {}, options.alignment, &transform, diag) !=
          Status::kOk) {
        return diag.add_context("model quality: aligning a training shape to the mean: ");
      }
      training[i] = transform.apply(shapes[i]);
    } else {
      training[i] = shapes[i];
    }
    if (surfaces && measure.build(training[i], &training_scenes[i], diag) != Status::kOk) {
      return diag.code();
    }
  }
  const std::vector<size_t> sample_counts = mode_counts_up_to(options.mode_counts, d);
  std::mt19937_64 rng(options.seed);
  std::vector<float> weights(d);
  std::vector<std::pair<double, size_t>> nearest(n);
  for (size_t k : sample_counts) {
    std::vector<double> point_distances, surface_distances;
    const std::span<const float> variances = model.variances.subspan(0, k);
    for (size_t s = 0; s < options.specificity_samples; ++s) {
      sample_weights(variances, rng, std::span<float>(weights.data(), k));
      const Eigen::Map<const Eigen::VectorXf> b(weights.data(), static_cast<Eigen::Index>(k));
      const Eigen::Matrix3Xd sample =
          as_points(mean + modes.leftCols(static_cast<Eigen::Index>(k)) * b.cast<double>());
      for (size_t i = 0; i < n; ++i) nearest[i] = {mean_point_distance(sample, training[i]), i};
      const size_t candidates = std::min(options.specificity_candidates, n);
      std::partial_sort(nearest.begin(), nearest.begin() + static_cast<std::ptrdiff_t>(candidates),
                        nearest.end());
      point_distances.push_back(nearest[0].first);
      if (surfaces) {
        if (measure.build(sample, &fitted_scene, diag) != Status::kOk) return diag.code();
        double best = std::numeric_limits<double>::infinity();
        for (size_t c = 0; c < candidates; ++c) {
          double asd = 0;
          if (measure.average_symmetric(fitted_scene, training_scenes[nearest[c].second], &asd,
                                        diag) != Status::kOk) {
            return diag.code();
          }
          best = std::min(best, asd);
        }
        surface_distances.push_back(best);
      }
    }
    QualityPoint point;
    point.modes = k;
    mean_and_sd(point_distances, &point.point_mean, &point.point_sd);
    if (surfaces) mean_and_sd(surface_distances, &point.surface_mean, &point.surface_sd);
    out.specificity.push_back(point);
  }

  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  *report = std::move(out);
  return Status::kOk;
}

}  // namespace ssm::model
