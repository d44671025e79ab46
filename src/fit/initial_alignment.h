// The automatic start of the scan fit: a target in any rigid pose (a scanner's frame is
// arbitrary) brought near the model before the Gauss-Newton fit of surface_fitter.h, which by
// itself recovers only rotations of a few tens of degrees.
//
// Hypotheses: the principal axes of the target's points matched to those of the model's mean
// in all 24 proper ways (6 axis orders x 4 sign choices with det +1 - principal axes carry no
// sign, and a target with extra anatomy - a face, a neck - may order its axes differently);
// centroids matched; the size from the RMS radii, times 1, 0.85 and 0.7 (extra anatomy only
// makes a target larger). Every hypothesis is defined by the target's own principal frame, so
// the set turns with the target and the choice does not depend on the scanner's frame (the
// plain start, no turn, is not among them: it would). Each hypothesis runs a few coarse rigid
// ICP steps on the model's support - every k-th vertex of the mean to its closest target point,
// trimmed to the closest kTrimFraction of the pairs, so anatomy the model does not cover does
// not pull - and is scored by the mean squared distance of all samples it ends at, each
// truncated at a tenth of the model's RMS radius. The best kKept are refined (more samples,
// more steps, the scale free) and the best of those is the start; of those within
// kTieTolerance of the best (a symmetric model scores its equivalent turns alike) the one
// turned least from no turn at all.
//
// Units: a target in metres or centimetres is 1000 or 10 times smaller than the model (mm);
// detect_units() picks the factor among 1, 10, 1000 that brings the RMS radii closest together.
//
// Kernel code: init() takes a fixed workspace from the Arena; align() allocates nothing.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>

#include "bvh/closest_point_tree.h"
#include "core/arena.h"
#include "core/status.h"
#include "model/shape_model.h"

namespace ssm::fit {

// Millimetres per target unit from the RMS radii (about the centroids) of the target's points
// and the model mean's: 1, 10 or 1000, whichever makes the ratio closest to 1 (log scale); 1
// when even that one leaves the ratio beyond a factor of 2 (another object: the fit refuses it
// by its scale band).
double detect_units(double target_rms_radius, double model_rms_radius);

struct AlignmentReport {
  model::Similarity transform;  // model frame -> target frame (mm)
  double score_rms = 0;         // truncated RMS distance of the chosen start (mm)
  uint32_t hypotheses = 0;      // tried
  uint32_t chosen = 0;          // 1..24: the principal-axis match chosen
  double scale_factor = 1;      // of the chosen hypothesis' start, times the RMS-radius ratio
  // The refined candidates in order of their score (the chosen one need not be first), for the
  // fitter's trial of the shape fit from each (surface_fitter.h).
  static constexpr int kCandidates = 3;
  model::Similarity candidates[kCandidates];
  uint32_t candidate_index[kCandidates] = {};
  uint32_t candidate_count = 0;
};

class InitialAligner {
 public:
  static constexpr double kTrimFraction = 0.7;
  static constexpr uint32_t kCoarseSamples = 256;
  static constexpr uint32_t kFineSamples = 1024;
  static constexpr double kScoreTruncation = 0.1;
  static constexpr double kTieTolerance = 1.001;  // see align()
  static constexpr int kKept = 6;                 // hypotheses refined

  static size_t workspace_bytes();
  [[nodiscard]] Status init(Arena& arena);

  // mean: 3m doubles, area: m vertex weights (0: unused); target: 3n floats, target_weight: n;
  // target_tree: built on the target (its triangles or points). estimate_scale: false keeps
  // scale 1 throughout. Allocates nothing; false when nothing could be paired.
  // normals: 3m unit vertex normals of the mean; target_triangles: the target tree's
  // triangles (empty for a cloud); orientation: +1 when the target's triangles face outwards,
  // -1 inwards. On a mesh target a pair whose normals are more than 60 degrees apart is a miss
  // (the inner table of a skull is no partner for the model's outer surface).
  bool align(std::span<const double> mean, std::span<const double> area,
             std::span<const double> normals, std::span<const float> target,
             std::span<const uint32_t> target_triangles, std::span<const double> target_weight,
             const bvh::ClosestPointTree<float>& target_tree, bool estimate_scale,
             double orientation, AlignmentReport* report);

 private:
  // ICP from *transform over `count` samples, `steps` steps; returns the trimmed mean squared
  // distance at the end.
  double icp(const bvh::ClosestPointTree<float>& tree, uint32_t count, uint32_t steps,
             bool free_scale, model::Similarity* transform);
  double pair_samples(const bvh::ClosestPointTree<float>& tree, uint32_t count,
                      const model::Similarity& transform, double* cutoff_squared);

  Eigen::Vector3d* sample_ = nullptr;         // kFineSamples model points (mean frame)
  Eigen::Vector3d* sample_normal_ = nullptr;  // kFineSamples unit normals (mean frame)
  double* sample_weight_ = nullptr;           // kFineSamples
  Eigen::Vector3d* partner_ = nullptr;        // kFineSamples closest target points
  double* squared_ = nullptr;                 // kFineSamples
  double* sorted_ = nullptr;                  // kFineSamples scratch for the trim quantile
  uint32_t coarse_count_ = 0, fine_count_ = 0;
  double model_rms_ = 0;  // RMS radius of the model's mean (mm)
  std::span<const float> target_;
  std::span<const uint32_t> target_triangles_;
  double orientation_ = 1;
};

}  // namespace ssm::fit
