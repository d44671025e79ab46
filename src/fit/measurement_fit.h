// Measurements -> the most plausible shape (thesis Sec. 6.4): the three non-invasive caliper
// measurements of an infant head, brought from the skin to the bone by a soft-tissue thickness
// per contact point, and the shape weights b (and scale s) of a neurocranium model that
// reproduce them while staying most probable under the model:
//
//   minimise  sum_i (s g_i(b) - m_i)^2 / sigma^2  +  sum_k b_k^2 / lambda_k  (+ scale prior)
//
// g_1 = |porion_left - porion_right|                 width between the auditory canals
// g_2 = |nasion - occiput|                           nasion to occiput
// g_3 = max_v (x_v - o) . up                          vertex height above the porion midpoint o
// with up the unit normal of the plane through both porions and the nasion, oriented towards the
// skull cap (the definitions of src/cranio/measurements.h and docs/cranio-population.md), the
// vertex found among the model vertices that can be highest.
//
// The maximum has creases where two vertices are equally high, and the optimum often lies on
// one (the template a little too tall, pushing its two highest vertices down together); a solve
// that holds one vertex fixed cycles there between the two. So g_3 is replaced by the smooth
// maximum tau log sum_v exp(h_v / tau) (>= the maximum, by at most tau log(count)), solved by
// Levenberg-Marquardt on (b, log s) at tau = 0.1, 0.01 and 0.001 mm in turn, each from the
// previous solution. The normal matrix is the diagonal prior plus the three measurement rows
// (A^T A) plus, where the height comes out too large, the smooth maximum's own curvature
// (1/tau) Cov_softmax(grad h_v), which keeps the steps Newton-like as tau shrinks: a dense
// (d+1) x (d+1) Cholesky solve. A step is kept only if it lowers the (smoothed) objective; the
// solve has converged when a step's predicted decrease is below the tolerance. The report gives
// the exact maximum. The posterior covariance of (b, log s) at the solution gives a per-vertex
// standard deviation of the template's position: where the surgeon can trust it.
//
// Kernel code: init() takes its workspace from an Arena (workspace_bytes()); solve() and
// posterior_sd() allocate nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/arena.h"
#include "core/diagnostics.h"
#include "core/status.h"
#include "fit/fit_prior.h"
#include "fit/soft_tissue.h"
#include "model/model_file.h"

namespace ssm::fit {

inline constexpr int kMeasurementCount = 3;
enum Measurement : int { kPorionWidth = 0, kNasionOcciput = 1, kVertexHeight = 2 };
// The caliper's contact points, each with its own soft-tissue thickness.
inline constexpr int kContactCount = 5;
enum Contact : int { kPorionLeft = 0, kPorionRight = 1, kNasion = 2, kOcciput = 3, kVertex = 4 };

const char* measurement_name(int measurement);  // "porion_width", ...
const char* contact_name(int contact);          // "porion_left", ...

// The model landmarks the measurements need (vertex ids or surface points).
inline constexpr const char* kLandmarkPorionLeft = "porion_left";
inline constexpr const char* kLandmarkPorionRight = "porion_right";
inline constexpr const char* kLandmarkNasion = "nasion";
inline constexpr const char* kLandmarkOcciput = "occiput";

// Default soft tissue between skin and bone at every contact point (mm): kDefaultSoftTissueMm of
// fit/soft_tissue.h, the table the skin-scan fit shares. An ASSUMPTION: none of the norms this
// project has measures infant scalp thickness (docs/cranial-template.md). Soft tissue per
// contact is accepted in [0, kMaxSoftTissueMm) mm.

struct MeasurementOptions {
  double soft_tissue_mm[kContactCount] = {kDefaultSoftTissueMm, kDefaultSoftTissueMm,
                                          kDefaultSoftTissueMm, kDefaultSoftTissueMm,
                                          kDefaultSoftTissueMm};
  // Standard deviation of a caliper reading (mm): how much a measurement may be traded for
  // plausibility. Small values reproduce the measurements closely.
  double measurement_sd_mm = 0.25;
  // Accepted skin-level range per measurement (mm); outside it: kImplausible. Defaults: the
  // published infant norms (0-2 years, n = 65) +- 5 SD of the closest norm.
  double min_mm[kMeasurementCount] = {57.8, 64.3, 57.0};
  double max_mm[kMeasurementCount] = {193.8, 238.3, 168.0};
  // Scale: the model's mean has the training population's average size (similarity GPA), so
  // the head's size is a free parameter. log_scale_sd = 0 means a flat prior.
  bool estimate_scale = true;
  double log_scale_sd = 0;
  // Over all temperatures. A sweep of 10,000+ triples (tests/fit/measurement_sweep_test.cpp)
  // needs 8-13 on healthy skulls and at most a few dozen anywhere (docs/cranial-template.md).
  uint32_t max_iterations = 200;
  double tolerance = 1e-9;  // relative decrease of the objective at which to stop
  // After the fit, a measurement further than this from its target (mm) means the combination
  // cannot be reached by a plausible shape: kImplausible.
  double max_residual_mm = 2.0;
  // ... and a fit whose shape weights lie further than this from the mean (Mahalanobis
  // distance, in SDs) is no plausible healthy head: kImplausible. The three measurements
  // constrain about three directions, so a typical head needs well under 3.
  double max_mahalanobis = kDefaultMaxMahalanobis;  // fit/fit_prior.h, shared with the scan fit
};

struct MeasurementFitReport {
  double skin_mm[kMeasurementCount] = {};
  double bone_mm[kMeasurementCount] = {};    // skin minus the soft tissue at both ends
  double fitted_mm[kMeasurementCount] = {};  // the template's own measurements
  double residual_mm[kMeasurementCount] = {};
  double scale = 1;
  double mahalanobis = 0;  // of the shape weights
  uint32_t vertex_id = 0;  // the template vertex that realises the vertex height
  uint32_t iterations = 0;
  bool converged = false;
};

class MeasurementFitter {
 public:
  // 0 for a model init() refuses (no landmarks, no head frame).
  static size_t workspace_bytes(const model::ModelView& view);

  // Finds the landmarks (kNotFound names a missing one), orients `up` on the mean, selects the
  // vertices that can be the vertex, and precomputes the prior per-vertex variance.
  [[nodiscard]] Status init(const model::ModelView& view, Arena& arena, Diagnostics& diag);
  bool ready() const { return mode_count_ != 0; }

  // skin_mm: the three caliper readings. weights: at least d floats (written on success;
  // `report` is filled whenever the fit ran, also when it is then refused). Errors:
  // kNonFinite / kInvalidArgument (bad inputs or options), kImplausible (outside the accepted
  // range, nothing left after the soft tissue, or not reproducible by the model - the message
  // names the measurement and the range), kNotConverged only when options.max_iterations is
  // set below what the solve needs (the default 200 is never reached by the 10,000-triple
  // sweep: at most 36). Allocates nothing.
  [[nodiscard]] Status solve(const double skin_mm[kMeasurementCount],
                             const MeasurementOptions& options, std::span<float> weights,
                             MeasurementFitReport* report, Diagnostics& diag);

  // After a successful solve: the template's vertices s (mean + P b) (3m floats, model frame).
  [[nodiscard]] Status vertices(std::span<float> out, Diagnostics& diag) const;
  // After a successful solve: per vertex, the posterior standard deviation of its position
  // (sqrt of the trace of its 3x3 covariance, mm) under the linearised model. m floats.
  [[nodiscard]] Status posterior_sd(std::span<float> out, Diagnostics& diag);

 private:
  struct LandmarkTerm {
    uint32_t vertex[3];
    double weight[3];
  };
  // The landmarks and the vertex candidates of `view` on its mean; false if a landmark is
  // missing (`missing` names it) or the head frame is degenerate.
  static bool find_landmarks(const model::ModelView& view, LandmarkTerm terms[4],
                             const char** missing);
  static size_t count_candidates(const model::ModelView& view, const LandmarkTerm terms[4],
                                 double* up_sign, uint32_t* out);
  // Evaluates g (and, when jacobian != nullptr, dg/db as 3 x d row-major) at b. The vertex
  // height is the exact maximum over the candidates when temperature is 0, else their smooth
  // maximum tau log sum_v exp(h_v / tau) (tau = temperature, mm). *highest: the index of the
  // highest candidate. curvature (d x d, needs jacobian): the smooth maximum's Hessian part
  // (1/tau) sum_v softmax_v (grad h_v - grad g_3)(grad h_v - grad g_3)^T (0 when exact).
  void evaluate(const double* b, double temperature, double g[3], double* jacobian,
                size_t* highest, double* curvature = nullptr) const;

  model::ModelView view_;
  uint32_t mode_count_ = 0;
  double up_sign_ = 1;
  // Landmarks are linear in b: mean positions (4 x 3) and Jacobians (12 x d, row-major).
  double landmark_mean_[12] = {};
  double* landmark_jacobian_ = nullptr;
  // Vertex candidates, copied vertex-major so that evaluating them streams: ids, mean (3 per
  // candidate) and mode rows (3 x d per candidate).
  std::span<const uint32_t> candidates_;
  const float* candidate_mean_ = nullptr;
  const float* candidate_modes_ = nullptr;
  const float* prior_variance_ = nullptr;  // per vertex: sum_k lambda_k |P_vk|^2
  // Workspace.
  double* b_ = nullptr;          // d + 1: the weights and log s
  double* trial_ = nullptr;      // d + 1
  double* gradient_ = nullptr;   // d + 1
  double* diagonal_ = nullptr;   // d + 1
  double* jacobian_ = nullptr;   // 3 x (d + 1): residual rows over (b, log s)
  double* gain_ = nullptr;       // (d + 1) x 3: D^-1 A^T at the solution
  double* candidate_offset_ = nullptr;  // 3 per candidate: x_v - o at the last evaluation
  double* candidate_height_ = nullptr;  // per candidate: its height at the last evaluation
  double* weighted_rows_ = nullptr;     // 3 x d: the vertex point's mode rows
  double* height_row_ = nullptr;        // d: one candidate's height gradient
  double* curvature_ = nullptr;         // d x d: the smooth maximum's curvature
  double* frame_rows_ = nullptr;        // 6 x d: d(porion difference), d(nasion - o) per mode
  uint32_t* working_ = nullptr;         // the candidates the iterations scan (ascending)
  size_t working_count_ = 0;
  bool scan_all_ = true;                // evaluate() scans every candidate
  double* hessian_ = nullptr;           // (d + 1) x (d + 1): the damped normal matrix
  double* step_ = nullptr;              // d + 1
  float* posterior_scratch_ = nullptr;  // 12m: the template and P G (posterior_sd)
  float* float_vector_[2] = {nullptr, nullptr};  // d each: b and a gain column as floats
  double posterior_inner_[9] = {};      // (I + A D^-1 A^T)^-1 at the solution
  double last_scale_ = 1;
  bool solved_ = false;
};

}  // namespace ssm::fit
