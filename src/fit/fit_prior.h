// The scan fit's prior weight by default, and the plausibility bound on the fitted shape.
//
// Default noise (SurfaceFitterOptions::noise_sd_mm = 0, `ssmkit fit` without --noise): the
// model's own residual noise, probabilistic PCA's (Tipping & Bishop 1999)
//   sigma^2 = (total_variance - sum of the kept variances) / (n - 1 - d),
// the mean of the variances the model discarded: n training shapes span n - 1 directions,
// d of them kept. The prior alpha = sigma^2 / m treats the m vertex residuals as the PPCA
// likelihood does, |r|^2 / sigma^2 over all coordinates; the discarded variance is spread
// over the n - 1 - d directions it lives in, not over the 3m coordinates (shape residuals are
// smooth fields, not independent per vertex - spread over coordinates, the same variance
// gives a noise of a fraction of a millimetre, and fits that chase every bump of a scan far
// beyond the population's range). The shipped cranial model gives 7.2 mm. A model that kept
// every direction (or does not know its training count) has no such estimate: 1 mm
// (kFallbackNoiseSdMm).
//
// The bound: a fitted shape whose Mahalanobis distance sqrt(sum b_k^2 / lambda_k) exceeds
// max_mahalanobis is no plausible member of the model's population. Default (0): the larger of
// kDefaultMaxMahalanobis - the 5 SD the measurement template is held to - and the distance 99.9 %
// of the model's own population stays within: with d modes the squared distance of a member is
// chi-square with d degrees of freedom (Wilson-Hilferty quantile), so the 15-mode cranial model
// gets 6.14 SD (a fixed 5 would refuse about 2 % of healthy heads there) and a model of up to 8
// modes gets 5. Policy kRefuse (default, as the
// template): kImplausible naming the distance. Policy kConstrain: the prior weight is the
// Lagrange multiplier of that bound, so the fit is repeated with the noise raised by sqrt(2)
// at a time (warm-started, at most kMaxConstrainSteps times) until the shape lies within it;
// the result says so (verdict kConstrained) and gives the noise used.
#pragma once

#include <cstdint>

#include "model/model_file.h"

namespace ssm::fit {

inline constexpr double kDefaultMaxMahalanobis = 5.0;
inline constexpr double kFallbackNoiseSdMm = 1.0;
inline constexpr uint32_t kMaxConstrainSteps = 16;  // noise up to 256 x the start

enum class MahalanobisPolicy : uint32_t { kRefuse = 0, kConstrain = 1 };

// What the bound said about a fitted shape.
enum class FitVerdict : uint32_t {
  kPlausible = 0,    // within max_mahalanobis at the requested prior
  kConstrained = 1,  // within it only at a stronger prior (kConstrain): read as a warning
  kImplausible = 2,  // beyond it (refused)
};
const char* fit_verdict_name(FitVerdict verdict);  // "plausible", "constrained", "implausible"

// The default noise of the scan fit's prior for `view` (see above), mm.
double model_noise_sd_mm(const model::ModelView& view);
// The default bound for a model of `modes` modes (see above), in SDs.
double default_max_mahalanobis(uint32_t modes);

}  // namespace ssm::fit
