#include "fit/initial_alignment.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace ssm::fit {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

template <typename T>
bool take(Arena& arena, size_t count, T** out) {
  std::span<T> span;
  if (arena.allocate_array(count, &span) != Status::kOk) return false;
  *out = span.data();
  return true;
}

// Weighted centroid and principal axes (columns, by descending spread) and RMS radius.
template <typename Point>
void principal_frame(size_t count, Point point, std::span<const double> weight, Vector3d* centre,
                     Matrix3d* axes, double* rms) {
  double total = 0;
  Vector3d c = Vector3d::Zero();
  for (size_t i = 0; i < count; ++i) {
    total += weight[i];
    c += weight[i] * point(i);
  }
  c /= total;
  Matrix3d covariance = Matrix3d::Zero();
  for (size_t i = 0; i < count; ++i) {
    const Vector3d r = point(i) - c;
    covariance += weight[i] * (r * r.transpose());
  }
  covariance /= total;
  const Eigen::SelfAdjointEigenSolver<Matrix3d> eigen(covariance);
  Matrix3d a;
  for (int k = 0; k < 3; ++k) a.col(k) = eigen.eigenvectors().col(2 - k);
  if (a.determinant() < 0) a.col(2) = -a.col(2);
  *centre = c;
  *axes = a;
  *rms = std::sqrt(std::max(covariance.trace(), 0.0));
}

}  // namespace

double detect_units(double target_rms_radius, double model_rms_radius) {
  constexpr double kMaxUnitsRatio = 2.0;
  if (!(target_rms_radius > 0) || !(model_rms_radius > 0)) return 1.0;
  const double ratio = std::log10(target_rms_radius / model_rms_radius);
  double best = 1.0, best_error = INFINITY;
  for (const double factor : {1.0, 10.0, 1000.0}) {
    const double error = std::fabs(ratio + std::log10(factor));
    if (error < best_error) best_error = error, best = factor;
  }
  // cm or m only when that brings the sizes within the fit's plausible scale band (a factor of
  // 2, surface_fitter.h): a target no unit makes the model's size is another object, left in
  // mm for the fit to refuse by its scale (a femur normalised to unit length is no 1 m skull).
  return best_error <= std::log10(kMaxUnitsRatio) ? best : 1.0;
}

size_t InitialAligner::workspace_bytes() {
  return 3 * (kFineSamples * sizeof(Vector3d) + alignof(Vector3d)) +
         3 * (kFineSamples * sizeof(double) + alignof(double));
}

Status InitialAligner::init(Arena& arena) {
  const bool taken =
      take(arena, kFineSamples, &sample_) && take(arena, kFineSamples, &sample_normal_) &&
      take(arena, kFineSamples, &partner_) && take(arena, kFineSamples, &sample_weight_) &&
      take(arena, kFineSamples, &squared_) && take(arena, kFineSamples, &sorted_);
  return taken ? Status::kOk : Status::kOutOfMemory;
}

double InitialAligner::pair_samples(const bvh::ClosestPointTree<float>& tree, uint32_t count,
                                    const model::Similarity& transform, double* cutoff_squared) {
  bvh::ClosestHit hit;
  uint32_t paired = 0;
  for (uint32_t i = 0; i < count; ++i) {
    const Vector3d x = transform.apply(sample_[i]);
    const double p[3] = {x.x(), x.y(), x.z()};
    if (!tree.closest(p, INFINITY, &hit)) {
      squared_[i] = NAN;
      continue;
    }
    if (!target_triangles_.empty()) {
      const uint32_t* c = &target_triangles_[3 * size_t{hit.element}];
      auto corner = [&](int k) {
        const float* q = &target_[3 * size_t{c[k]}];
        return Vector3d(q[0], q[1], q[2]);
      };
      const Vector3d n = (corner(1) - corner(0)).cross(corner(2) - corner(0));
      const double length = n.norm();
      const Vector3d model_normal = transform.rotation * sample_normal_[i];
      if (!(length > 0) || orientation_ * n.dot(model_normal) < 0.5 * length) {
        squared_[i] = NAN;  // facing another way: a miss
        continue;
      }
    }
    partner_[i] = Vector3d(hit.point[0], hit.point[1], hit.point[2]);
    squared_[i] = hit.squared_distance;
    sorted_[paired++] = hit.squared_distance;
  }
  if (paired < 3) return INFINITY;
  const auto keep = static_cast<uint32_t>(std::max(3.0, kTrimFraction * paired));
  std::nth_element(sorted_, sorted_ + (keep - 1), sorted_ + paired);
  *cutoff_squared = sorted_[keep - 1];
  // The score: every sample's squared distance, truncated at kScoreTruncation model radii - a
  // pose that leaves part of the model far from any target surface pays for all of it (a
  // trimmed score would let a half turn of a nearly symmetric cap win), yet anatomy far off
  // costs no more than a miss.
  const double truncation = kScoreTruncation * model_rms_ * transform.scale;
  const double cap = truncation * truncation;
  double sum = 0, weight = 0;
  for (uint32_t i = 0; i < count; ++i) {
    weight += sample_weight_[i];
    sum += sample_weight_[i] * (squared_[i] <= cap ? squared_[i] : cap);
  }
  return weight > 0 ? sum / weight : INFINITY;
}

double InitialAligner::icp(const bvh::ClosestPointTree<float>& tree, uint32_t count, uint32_t steps,
                           bool free_scale, model::Similarity* transform) {
  double cutoff = 0;
  double score = pair_samples(tree, count, *transform, &cutoff);
  for (uint32_t step = 0; step < steps && std::isfinite(score); ++step) {
    // Weighted Umeyama over the trimmed pairs: model point p (mean frame) -> target point q.
    double weight = 0;
    Vector3d mp = Vector3d::Zero(), mq = Vector3d::Zero();
    for (uint32_t i = 0; i < count; ++i) {
      if (!(squared_[i] <= cutoff)) continue;
      weight += sample_weight_[i];
      mp += sample_weight_[i] * sample_[i];
      mq += sample_weight_[i] * partner_[i];
    }
    if (!(weight > 0)) break;
    mp /= weight;
    mq /= weight;
    Matrix3d cross = Matrix3d::Zero();
    double spread = 0;
    for (uint32_t i = 0; i < count; ++i) {
      if (!(squared_[i] <= cutoff)) continue;
      const Vector3d p = sample_[i] - mp;
      cross += sample_weight_[i] * ((partner_[i] - mq) * p.transpose());
      spread += sample_weight_[i] * p.squaredNorm();
    }
    const Eigen::JacobiSVD<Matrix3d> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Vector3d sign(1, 1, 1);
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) sign(2) = -1;
    const Matrix3d rotation = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
    double scale = transform->scale;
    if (free_scale && spread > 0) {
      const double s = svd.singularValues().dot(sign) / spread;
      if (s > 0 && std::isfinite(s)) scale = s;
    }
    model::Similarity next;
    next.scale = scale;
    next.rotation = rotation;
    next.translation = mq - scale * (rotation * mp);
    if (!next.rotation.allFinite() || !next.translation.allFinite()) break;
    *transform = next;
    score = pair_samples(tree, count, *transform, &cutoff);
  }
  return score;
}

bool InitialAligner::align(std::span<const double> mean, std::span<const double> area,
                           std::span<const double> normals, std::span<const float> target,
                           std::span<const uint32_t> target_triangles,
                           std::span<const double> target_weight,
                           const bvh::ClosestPointTree<float>& target_tree, bool estimate_scale,
                           double orientation, AlignmentReport* report) {
  target_ = target;
  target_triangles_ = target_triangles;
  orientation_ = orientation;
  const size_t m = area.size(), n = target_weight.size();
  // Samples: every k-th vertex with area, the coarse set (every 4th of them) first.
  size_t with_area = 0;
  for (size_t v = 0; v < m; ++v) with_area += area[v] > 0 ? 1 : 0;
  if (with_area < 3) return false;
  const size_t stride = (with_area + kFineSamples - 1) / kFineSamples;
  fine_count_ = 0;
  for (int pass = 0; pass < 2; ++pass) {
    size_t seen = 0;
    for (size_t v = 0; v < m && fine_count_ < kFineSamples; ++v) {
      if (!(area[v] > 0)) continue;
      const size_t index = seen++;
      if (index % stride != 0) continue;
      const bool coarse = (index / stride) % 4 == 0;
      if (coarse != (pass == 0)) continue;
      sample_[fine_count_] = Vector3d(mean[3 * v], mean[3 * v + 1], mean[3 * v + 2]);
      sample_normal_[fine_count_] =
          Vector3d(normals[3 * v], normals[3 * v + 1], normals[3 * v + 2]);
      sample_weight_[fine_count_++] = area[v];
    }
    if (pass == 0) coarse_count_ = fine_count_;
  }
  Vector3d model_centre, target_centre;
  Matrix3d model_axes, target_axes;
  double model_rms = 0, target_rms = 0;
  principal_frame(
      m, [&](size_t v) { return Vector3d(mean[3 * v], mean[3 * v + 1], mean[3 * v + 2]); }, area,
      &model_centre, &model_axes, &model_rms);
  principal_frame(
      n, [&](size_t j) { return Vector3d(target[3 * j], target[3 * j + 1], target[3 * j + 2]); },
      target_weight, &target_centre, &target_axes, &target_rms);
  model_rms_ = model_rms;
  const double base_scale = estimate_scale && model_rms > 0 ? target_rms / model_rms : 1.0;

  // The 24 proper axis matches: target axes (permuted, signed) against the model's.
  constexpr int kPermutations[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2},
                                       {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  Matrix3d rotations[25];
  rotations[0] = Matrix3d::Identity();
  int count = 1;
  for (const auto& permutation : kPermutations) {
    for (int signs = 0; signs < 8; ++signs) {
      Matrix3d matched;
      for (int k = 0; k < 3; ++k) {
        matched.col(k) = ((signs >> k) & 1 ? -1.0 : 1.0) * target_axes.col(permutation[k]);
      }
      if (matched.determinant() < 0) continue;
      rotations[count++] = matched * model_axes.transpose();
    }
  }
  const double scale_factors[3] = {1.0, 0.85, 0.7};
  model::Similarity best[kKept];
  double best_score[kKept], best_factor[kKept];
  uint32_t best_index[kKept];
  for (int k = 0; k < kKept; ++k) best_score[k] = INFINITY, best_factor[k] = 1, best_index[k] = 0;
  uint32_t tried = 0;
  // Only the principal-axis matches are tried (r >= 1): they turn with the target, so the
  // start does not depend on the scanner's frame; the plain start (r = 0) would, and on the
  // real skull CT upside down it scored best after 4 steps and ended in a worse minimum.
  for (int r = 1; r < count; ++r) {
    for (const double factor : scale_factors) {
      if (!estimate_scale && factor != 1.0) continue;
      model::Similarity start;
      start.scale = base_scale * factor;
      start.rotation = rotations[r];
      start.translation = target_centre - start.scale * (rotations[r] * model_centre);
      ++tried;
      const double score = icp(target_tree, coarse_count_, 4, false, &start);
      // Insert into the kept list (sorted ascending).
      for (int k = 0; k < kKept; ++k) {
        if (!(score < best_score[k])) continue;
        for (int j = kKept - 1; j > k; --j) {
          best[j] = best[j - 1], best_score[j] = best_score[j - 1];
          best_index[j] = best_index[j - 1], best_factor[j] = best_factor[j - 1];
        }
        best[k] = start, best_score[k] = score, best_index[k] = static_cast<uint32_t>(r);
        best_factor[k] = factor;
        break;
      }
    }
  }
  // The refined candidates: the best of them is the start. Of those scoring within
  // kTieTolerance of the best (a model with symmetries - an ellipsoid, a nearly symmetric cap -
  // scores its equivalent turned poses alike) the one turned least from the plain start wins,
  // so a target already facing like the model keeps that orientation.
  model::Similarity refined[kKept];
  double refined_score[kKept];
  double best_refined = INFINITY;
  for (int k = 0; k < kKept; ++k) {
    refined[k] = best[k];
    refined_score[k] = std::isfinite(best_score[k])
                           ? icp(target_tree, fine_count_, 12, estimate_scale, &refined[k])
                           : INFINITY;
    best_refined = std::min(best_refined, refined_score[k]);
  }
  // Scores near zero (an exact target) are compared with a floor: a five-hundredth of the
  // model's RMS radius, squared, is a tie.
  const double floor = std::pow(0.002 * model_rms * base_scale, 2);
  double chosen_score = INFINITY, chosen_turn = INFINITY;
  for (int k = 0; k < kKept; ++k) {
    if (!(refined_score[k] <= kTieTolerance * best_refined + floor)) continue;
    const double turn = std::acos(std::clamp((refined[k].rotation.trace() - 1) / 2, -1.0, 1.0));
    if (turn < chosen_turn) {
      chosen_turn = turn;
      chosen_score = refined_score[k];
      report->transform = refined[k];
      report->chosen = best_index[k];
      report->scale_factor = best_factor[k];
    }
  }
  // The best refined candidates by score, for the fitter's trial.
  report->candidate_count = 0;
  bool taken[kKept] = {};
  for (int c = 0; c < AlignmentReport::kCandidates; ++c) {
    int best_k = -1;
    for (int k = 0; k < kKept; ++k) {
      if (taken[k] || !std::isfinite(refined_score[k])) continue;
      if (best_k < 0 || refined_score[k] < refined_score[best_k]) best_k = k;
    }
    if (best_k < 0) break;
    taken[best_k] = true;
    report->candidates[report->candidate_count] = refined[best_k];
    report->candidate_index[report->candidate_count++] = best_index[best_k];
  }
  report->hypotheses = tried;
  report->score_rms = std::sqrt(chosen_score);
  return std::isfinite(chosen_score);
}

}  // namespace ssm::fit
