#include "fit/fit_prior.h"

#include <cmath>

namespace ssm::fit {

const char* fit_verdict_name(FitVerdict verdict) {
  switch (verdict) {
    case FitVerdict::kPlausible: return "plausible";
    case FitVerdict::kConstrained: return "constrained";
    case FitVerdict::kImplausible: return "implausible";
  }
  return "unknown";
}

double model_noise_sd_mm(const model::ModelView& view) {
  double kept = 0;
  for (float v : view.variances) kept += v;
  const double discarded = view.total_variance - kept;
  const double directions =
      static_cast<double>(view.training_shape_count) - 1.0 - static_cast<double>(view.mode_count);
  // total_variance may fall short of the float sum by round-off (model::kTotalVarianceSlack).
  if (!(directions >= 1) || !(discarded > model::kTotalVarianceSlack * view.total_variance)) {
    return kFallbackNoiseSdMm;
  }
  return std::sqrt(discarded / directions);
}

double default_max_mahalanobis(uint32_t modes) {
  if (modes == 0) return kDefaultMaxMahalanobis;
  // Wilson-Hilferty: (chi2_d / d)^(1/3) is nearly normal, mean 1 - 2/(9d), variance 2/(9d).
  constexpr double kZ999 = 3.090232;  // the standard normal's 99.9 % quantile
  const double d = modes, v = 2.0 / (9.0 * d);
  const double cube = 1.0 - v + kZ999 * std::sqrt(v);
  return std::fmax(kDefaultMaxMahalanobis, std::sqrt(d * cube * cube * cube));
}

}  // namespace ssm::fit
