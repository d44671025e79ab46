// Measurements -> the most plausible shape (thesis Sec. 6.4): caliper and tape measurements of
// an infant head, brought from the skin to the bone by a soft-tissue thickness per skin contact,
// and the shape weights b (and scale s) of a neurocranium model that reproduce them while
// staying most probable under the model:
//
//   minimise  sum_i (s g_i(b) - m_i)^2 / sigma_i^2  +  sum_k b_k^2 / lambda_k  (+ scale prior)
//
// over any subset of two or more measurements of the registry (src/cranio/measurement_registry.h,
// each with its reading SD sigma_i), or the thesis's three with one SD (solve()):
//
// g_1 = |porion_left - porion_right|                 width between the auditory canals
// g_2 = |nasion - occiput|                           nasion to occiput
// g_3 = max_v (x_v - o) . up                          vertex height above the porion midpoint o
// g_4 = max_v (x_v - o) . lateral + max_v -(...)      head breadth eu-eu
// g_5 = max_v (x_v - o) . forward + max_v -(...)      head length g-op
// g_6 = (2 pi / K) sum_k max_v (x_v - o) . u_k        head circumference (support function)
// with up the unit normal of the plane through both porions and the nasion, oriented towards the
// skull cap, lateral = unit(porion_left - porion_right), forward = up x lateral (the head frame
// of src/cranio/measurements.h), each maximum sought among the model vertices that can realise
// it (on the mean at least 85 % of the extreme's reach from o).
//
// A maximum has creases where two vertices are equally extreme, and the optimum often lies on
// one (the template a little too tall, pushing its two highest vertices down together); a solve
// that holds one vertex fixed cycles there between the two. So every maximum is replaced by the
// smooth maximum tau log sum_v exp(h_v / tau) (>= the maximum, by at most tau log(count)), solved
// by Levenberg-Marquardt on (b, log s) at tau = 0.1, 0.01 and 0.001 mm in turn, each from the
// previous solution. The normal matrix is the diagonal prior plus the measurement rows (A^T A)
// plus, where a maximum comes out too large, the smooth maximum's own curvature
// (1/tau) Cov_softmax(grad h_v), which keeps the steps Newton-like as tau shrinks: a dense
// (d+1) x (d+1) Cholesky solve. A step is kept only if it lowers the (smoothed) objective; the
// solve has converged when a step's predicted decrease is below the tolerance. The report gives
// the exact maxima. The posterior covariance of (b, log s) at the solution gives a per-vertex
// standard deviation of the template's position: where the surgeon can trust it; it shrinks
// with every measurement given and with a smaller reading SD.
//
// With an age (whole months 1..24) and a sex, the prior N(0, I) on b is multiplied by Gaussian
// factors on the model's own registry measurements, from the norms at that age and sex
// (cranio/age_norms.h): log(s g_circumference) ~ N(log(WHO P50 - 2 pi t), (SD / P50)^2) and
// log(s g_breadth / s g_length) ~ N(log(CI / 100), (SD_CI / CI)^2). They are residual rows like
// the readings (Gauss-Newton, no curvature term: their SDs are 20-50x the readings'), so the
// template's mean and spread move with age and sex where the readings leave them free; the
// posterior SD includes them. Without an age the problem is today's, bit for bit.
//
// Kernel code: init() takes its workspace from an Arena (workspace_bytes()); solve(),
// solve_set() and posterior_sd() allocate nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/arena.h"
#include "core/diagnostics.h"
#include "core/status.h"
#include "cranio/age_norms.h"
#include "cranio/measurement_registry.h"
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

// The age- and sex-conditioned prior of a solve: which norms, their values, and the template's.
inline constexpr int kMaxPriorFactors = 2;
struct AgePriorReport {
  bool applied = false;  // an age and sex were given
  int age_months = -1;
  cranio::WhoSex sex = cranio::WhoSex::kUnknown;
  cranio::AgeNorms norms;                 // at the skin (circumference) and the index
  double head_circumference_bone_mm = 0;  // the factor's mean: WHO P50 - 2 pi t
  double template_head_circumference_bone_mm = 0;
  double template_cephalic_index = 0;  // 100 breadth / length of the template
  // The skin-level accepted ranges of breadth and length derived from the norms (circumference
  // and index through the model's outline): mean, SD and the +- 5 SD range (mm).
  double breadth_mm = 0, breadth_sd_mm = 0, length_mm = 0, length_sd_mm = 0;
};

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
  // The age- and sex-conditioned prior (above): whole months 1..24 and a sex, or -1 and
  // kUnknown (no age factors: the plain prior). The tape's soft tissue is the contacts' mean.
  int age_months = -1;
  cranio::WhoSex sex = cranio::WhoSex::kUnknown;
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
  AgePriorReport age_prior;
};

// One reading of a registry measurement (cranio::MeasurementId) at the skin; sd_mm 0 means the
// registry's reading SD.
struct MeasurementInput {
  int id = 0;
  double skin_mm = 0;
  double sd_mm = 0;
};
inline constexpr int kMaxSetMeasurements = cranio::kRegistryMeasurementCount;

struct MeasurementSetOptions {
  // Soft tissue between skin and bone at every skin contact (mm, [0, kMaxSoftTissueMm)); the
  // tape's bone-level circumference is the skin's minus 2 pi times it.
  double soft_tissue_mm = kDefaultSoftTissueMm;
  bool estimate_scale = true;
  double log_scale_sd = 0;
  uint32_t max_iterations = 200;
  double tolerance = 1e-9;
  double max_residual_mm = 2.0;
  double max_mahalanobis = 5.0;
  // As MeasurementOptions. With an age the accepted ranges of head_circumference, head_breadth
  // and head_length are their norms' at that age and sex (+- 5 SD), and a set may hold fewer
  // than two readings (none: the template of the age and sex's mean).
  int age_months = -1;
  cranio::WhoSex sex = cranio::WhoSex::kUnknown;
};

struct MeasurementSetReport {
  int count = 0;  // of the inputs, in their order
  int id[kMaxSetMeasurements] = {};
  double skin_mm[kMaxSetMeasurements] = {};
  double bone_mm[kMaxSetMeasurements] = {};
  double sd_mm[kMaxSetMeasurements] = {};  // the SD used (given or the registry's)
  double fitted_mm[kMaxSetMeasurements] = {};
  double residual_mm[kMaxSetMeasurements] = {};
  // Every registry measurement of the template (bone level, exact maxima), by id.
  double template_mm[cranio::kRegistryMeasurementCount] = {};
  // The template's landmarks (exact surface points; porion_left, porion_right, nasion,
  // occiput, 3 each) and its head frame (origin, lateral, forward, up), in the model frame (mm).
  double landmarks_mm[12] = {};
  double head_frame[12] = {};
  double scale = 1;
  double mahalanobis = 0;
  uint32_t iterations = 0;
  bool converged = false;
  AgePriorReport age_prior;
};

class MeasurementFitter {
 public:
  // 0 for a model init() refuses (no landmarks, no head frame).
  static size_t workspace_bytes(const model::ModelView& view);

  // Finds the landmarks (kNotFound names a missing one), orients `up` on the mean, selects the
  // vertices that can realise each maximum, and precomputes the prior per-vertex variance.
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

  // Any two or more distinct registry measurements, each weighted by its SD; the accepted
  // ranges are the registry's (with an age, the norms' where the measurement has one). Errors
  // as solve(), plus kInvalidArgument for fewer than two inputs (without an age), an unknown or
  // repeated id, an SD outside [0, 100] mm, or an age / sex that is not one of the norms'.
  // Allocates nothing.
  [[nodiscard]] Status solve_set(std::span<const MeasurementInput> inputs,
                                 const MeasurementSetOptions& options, std::span<float> weights,
                                 MeasurementSetReport* report, Diagnostics& diag);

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
  // A maximum over vertices of (x_v - o) . a, a = axis[0] up + axis[1] lateral + axis[2]
  // forward; its candidates are members_[begin, begin + count) (indices into the pool).
  struct Extreme {
    double axis[3] = {};
    uint32_t begin = 0, count = 0;
    uint32_t working_count = 0;
    // At the last evaluation: the value, the highest member (index into members_), the
    // softmax-weighted offset q (3) and the sum of the exponentials.
    double value = 0, offset[3] = {}, sum = 0;
    uint32_t best = 0;
  };
  static constexpr int kExtremeCount = 5 + cranio::kCircumferenceDirections;
  // The fit's problem: which measurements, their bone-level targets and SDs.
  // Entries [0, count) are readings (one residual row each); [count, entries) are measured
  // only for the factors. Each factor is a residual row (sum_t c_t log(s g_t) - mean) / sigma.
  struct Factor {
    int terms = 0;
    int entry[2] = {};
    double coefficient[2] = {};
    double mean = 0, sigma = 1;
  };
  struct Problem {
    int count = 0;
    int entries = 0;
    int id[kMaxSetMeasurements] = {};
    double target[kMaxSetMeasurements] = {};
    double sigma[kMaxSetMeasurements] = {};
    int factor_count = 0;
    Factor factor[kMaxPriorFactors];
  };
  static constexpr int kMaxRows = kMaxSetMeasurements + kMaxPriorFactors;
  // Adds the age factors of `norms` (bone-level circumference: the tape's minus 2 pi tissue).
  static void add_age_factors(const cranio::AgeNorms& norms, double tissue_mm, Problem* problem);
  // The residual rows over (b, log s) (rows x (d + 1), into jacobian_) and residuals from g and
  // entry_rows_ at scale s; returns the row count.
  int residual_rows(const Problem& problem, const double* g, double s, double* residual);
  // The age prior's norms, and breadth and length norms derived from them through the mean
  // shape's outline (circumference / (breadth + length)); false for no age or sex.
  bool age_prior(int age_months, cranio::WhoSex sex, double tissue_mm, AgePriorReport* out) const;
  struct Control {
    bool estimate_scale = true;
    double log_scale_sd = 0;
    uint32_t max_iterations = 200;
    double tolerance = 1e-9;
  };

  // The landmarks of `view` on its mean; false if one is missing (`missing` names it).
  static bool find_landmarks(const model::ModelView& view, LandmarkTerm terms[4],
                             const char** missing);
  // On the mean: the extremes' axes and reach, up's orientation; false for no head frame.
  // Counts (and, when the out pointers are set, writes) the pool and the extremes' members.
  static bool select_candidates(const model::ModelView& view, const LandmarkTerm terms[4],
                                double* up_sign, Extreme extremes[kExtremeCount],
                                size_t* pool_count, size_t* member_count, uint32_t* pool_ids,
                                uint32_t* members);
  // The extremes measurement `id` sums, and their coefficient.
  static void extremes_of(int id, int* first, int* count, double* coefficient);
  // Evaluates the problem's measurements g (and, with rows != nullptr, dg/db as count x d) at b;
  // temperature 0: exact maxima. Leaves the frame rows and each used extreme's state for
  // add_curvature().
  void evaluate(const Problem& problem, const double* b, double temperature, double* g,
                double* rows);
  // Adds coefficient * the smooth maximum's Hessian of extreme e (d x d) into `hessian` with
  // row stride `stride` (after an evaluate() with rows at temperature > 0).
  void add_curvature(int e, double temperature, double coefficient, double* hessian,
                     uint32_t stride);
  void extreme_value(int e, double temperature, double* gradient);
  void rebuild_working_set(const Problem& problem, double temperature);
  bool working_sets_hold(const Problem& problem, double temperature);
  // The prior's precision of the log-scale: fixed, from its SD, or nearly flat.
  static double log_scale_precision(const Control& control);
  // diagonal_ = the prior's precisions (1 / lambda_k, then the log-scale's) for the posterior.
  void set_prior_diagonal(const Control& control);
  // sqrt(sum_k b_k^2 / lambda_k) of the current weights.
  double weights_mahalanobis() const;
  [[nodiscard]] Status run(const Problem& problem, const Control& control, uint32_t* iterations,
                           bool* converged, Diagnostics& diag);
  // The exact measurements of the solution and the posterior pieces for posterior_sd().
  [[nodiscard]] Status finish(const Problem& problem, double* fitted, Diagnostics& diag);
  double objective(const Problem& problem, const double* x, double temperature,
                   double scale_precision);

  model::ModelView view_;
  uint32_t mode_count_ = 0;
  double up_sign_ = 1;
  // Landmarks are linear in b: mean positions (4 x 3) and Jacobians (12 x d, row-major).
  double landmark_mean_[12] = {};
  double* landmark_jacobian_ = nullptr;
  // The pool: every vertex that is a candidate of some extreme, copied vertex-major so that
  // evaluating them streams: ids, mean (3 per vertex) and mode rows (3 x d per vertex).
  std::span<const uint32_t> pool_;
  const float* pool_mean_ = nullptr;
  const float* pool_modes_ = nullptr;
  double* pool_offset_ = nullptr;   // 3 per pool vertex: x_v - o at the last evaluation
  uint32_t* pool_stamp_ = nullptr;  // the evaluation that computed pool_offset_
  uint32_t stamp_ = 0;
  const double* b_eval_ = nullptr;  // the weights of the evaluation in progress
  Extreme extremes_[kExtremeCount];
  const uint32_t* members_ = nullptr;      // pool indices, per extreme (ascending)
  uint32_t* working_ = nullptr;            // per extreme: the members the iterations scan
  double* member_height_ = nullptr;        // per member: its height at the last evaluation
  double* member_weight_ = nullptr;        // per member: exp((h - top) / tau) then (0: cut off)
  double* extreme_rows_ = nullptr;         // 4 x d: an extreme's d axis (3) and constant per mode
  bool scan_all_ = true;                   // evaluate() scans every member
  const float* prior_variance_ = nullptr;  // per vertex: sum_k lambda_k |P_vk|^2
  // The frame at the last evaluation: origin, up, lateral, forward; and per mode their
  // derivatives (12 per mode: d origin, d up, d lateral, d forward).
  double origin_[3] = {}, up_[3] = {}, lateral_[3] = {}, forward_[3] = {};
  double* frame_rows_ = nullptr;
  // Workspace.
  double* b_ = nullptr;           // d + 1: the weights and log s
  double* trial_ = nullptr;       // d + 1
  double* gradient_ = nullptr;    // d + 1
  double* diagonal_ = nullptr;    // d + 1
  double* jacobian_ = nullptr;    // R x (d + 1): residual rows over (b, log s)
  double* entry_rows_ = nullptr;  // entries x d: dg/db of the last evaluation
  double mean_registry_[cranio::kRegistryMeasurementCount] = {};  // of the mean shape
  double* gain_ = nullptr;                       // (d + 1) x N: D^-1 A^T at the solution
  double* weighted_rows_ = nullptr;              // 3 x d: an extreme's softmax-weighted mode rows
  double* extreme_gradient_ = nullptr;           // kExtremeCount x d
  double* height_row_ = nullptr;                 // d: one candidate's height gradient
  double* hessian_ = nullptr;                    // (d + 1) x (d + 1): the damped normal matrix
  double* step_ = nullptr;                       // d + 1
  float* posterior_scratch_ = nullptr;           // (3 + 3 N) m: the template and P G (posterior_sd)
  float* float_vector_[2] = {nullptr, nullptr};  // d each: b and a gain column as floats
  double posterior_inner_[kMaxRows * kMaxRows] = {};
  int posterior_rows_ = 0;
  double last_scale_ = 1;
  bool solved_ = false;
};

}  // namespace ssm::fit
