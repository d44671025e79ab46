// EM for a 1-D Gaussian mixture on a histogram (gaussian_mixture.h).
#include "segment/gaussian_mixture.h"

#include <algorithm>
#include <cmath>

namespace ssm {
namespace {

constexpr double kInvSqrt2Pi = 0.39894228040143267794;

double normal(double x, double mean, double sd) {
  const double z = (x - mean) / sd;
  return kInvSqrt2Pi / sd * std::exp(-0.5 * z * z);
}

}  // namespace

Status make_histogram(std::span<const float> values, double lower, double upper, double bin_width,
                      Histogram* out, Diagnostics& diag) {
  if (!(bin_width > 0) || !std::isfinite(lower) || !std::isfinite(upper) || !(upper > lower) ||
      (upper - lower) / bin_width > 1e7) {
    return diag.fail(Status::kInvalidArgument,
                     "make_histogram: range [%g, %g) with bin width %g (need lower < upper, a "
                     "positive width and at most 10^7 bins)",
                     lower, upper, bin_width);
  }
  Histogram h;
  h.lower = lower;
  h.bin_width = bin_width;
  h.counts.assign(static_cast<size_t>(std::ceil((upper - lower) / bin_width - 1e-9)), 0.0);
  for (const float v : values) {
    if (!(v >= lower) || !(v < upper)) continue;
    const size_t bin = std::min(h.counts.size() - 1, static_cast<size_t>((v - lower) / bin_width));
    h.counts[bin] += 1;
  }
  *out = std::move(h);
  return Status::kOk;
}

double mixture_density(std::span<const GaussianComponent> components, double x) {
  double sum = 0;
  for (const GaussianComponent& c : components) sum += c.weight * normal(x, c.mean, c.sd);
  return sum;
}

void merge_coincident_components(std::vector<GaussianComponent>* components, double tolerance) {
  std::vector<GaussianComponent>& c = *components;
  std::sort(c.begin(), c.end(),
            [](const GaussianComponent& a, const GaussianComponent& b) { return a.mean < b.mean; });
  std::vector<GaussianComponent> merged;
  for (const GaussianComponent& next : c) {
    if (merged.empty() || !(next.mean - merged.back().mean < tolerance)) {
      merged.push_back(next);
      continue;
    }
    GaussianComponent& a = merged.back();
    const double w = a.weight + next.weight;
    if (!(w > 0)) continue;
    const double mean = (a.weight * a.mean + next.weight * next.mean) / w;
    const double second = (a.weight * (a.sd * a.sd + a.mean * a.mean) +
                           next.weight * (next.sd * next.sd + next.mean * next.mean)) /
                          w;
    a.weight = w;
    a.mean = mean;
    a.sd = std::sqrt(std::max(0.0, second - mean * mean));
  }
  c.swap(merged);
}

Status fit_gaussian_mixture(const Histogram& histogram, const MixtureOptions& options,
                            std::vector<GaussianComponent>* out, Diagnostics& diag,
                            MixtureReport* report) {
  if (options.components < 1 || options.components > 10) {
    return diag.fail(Status::kInvalidArgument, "fit_gaussian_mixture: %d components (1 to 10)",
                     options.components);
  }
  if (!(histogram.bin_width > 0) || !std::isfinite(histogram.bin_width) ||
      !std::isfinite(histogram.lower)) {
    return diag.fail(Status::kInvalidArgument, "fit_gaussian_mixture: bin width %g",
                     histogram.bin_width);
  }
  const size_t bins = histogram.counts.size();
  double total = 0, mean = 0;
  for (size_t i = 0; i < bins; ++i) {
    const double c = histogram.counts[i];
    if (!(c >= 0) || !std::isfinite(c)) {
      return diag.fail(Status::kInvalidArgument,
                       "fit_gaussian_mixture: bin %zu has count %g (must be finite, >= 0)", i, c);
    }
    total += c;
    mean += c * histogram.center(i);
  }
  if (!(total > 0)) {
    return diag.fail(Status::kInvalidArgument, "fit_gaussian_mixture: the histogram is empty");
  }
  mean /= total;
  double variance = 0;
  for (size_t i = 0; i < bins; ++i) {
    const double d = histogram.center(i) - mean;
    variance += histogram.counts[i] * d * d;
  }
  variance /= total;
  const double h = histogram.bin_width;
  const double min_variance = 0.25 * h * h;
  const int k_count = options.components;
  std::vector<GaussianComponent> comp(static_cast<size_t>(k_count));
  {
    // Quantile starts.
    size_t bin = 0;
    double cumulative = 0;
    for (int k = 0; k < k_count; ++k) {
      const double target = (k + 0.5) / k_count * total;
      while (bin + 1 < bins && cumulative + histogram.counts[bin] < target) {
        cumulative += histogram.counts[bin];
        ++bin;
      }
      comp[static_cast<size_t>(k)].mean = histogram.center(bin);
      comp[static_cast<size_t>(k)].sd =
          std::sqrt(std::max(variance + h * h / 12, min_variance)) / k_count;
      comp[static_cast<size_t>(k)].sd = std::max(comp[static_cast<size_t>(k)].sd, 0.5 * h);
      comp[static_cast<size_t>(k)].weight = 1.0 / k_count;
    }
  }
  std::vector<double> resp(comp.size() * bins);
  MixtureReport r;
  double previous = -INFINITY;
  for (r.iterations = 1; r.iterations <= options.max_iterations; ++r.iterations) {
    // E-step and the log-likelihood of the current parameters.
    double log_likelihood = 0;
    for (size_t i = 0; i < bins; ++i) {
      if (histogram.counts[i] == 0) continue;
      const double x = histogram.center(i);
      double sum = 0;
      for (size_t k = 0; k < comp.size(); ++k) {
        const double p = comp[k].weight * normal(x, comp[k].mean, comp[k].sd);
        resp[k * bins + i] = p;
        sum += p;
      }
      if (!(sum > 0)) {  // far from every component: give it to the nearest mean
        size_t nearest = 0;
        for (size_t k = 1; k < comp.size(); ++k) {
          if (std::fabs(x - comp[k].mean) < std::fabs(x - comp[nearest].mean)) nearest = k;
        }
        for (size_t k = 0; k < comp.size(); ++k) resp[k * bins + i] = k == nearest ? 1 : 0;
        sum = 1;
        log_likelihood += histogram.counts[i] * -745.0;  // below the smallest double's log
      } else {
        for (size_t k = 0; k < comp.size(); ++k) resp[k * bins + i] /= sum;
        log_likelihood += histogram.counts[i] * std::log(sum);
      }
    }
    log_likelihood /= total;
    if (log_likelihood < previous - 1e-12 * std::fabs(previous)) {
      r.log_likelihood_decreased = true;
    }
    r.log_likelihood = log_likelihood;
    if (log_likelihood - previous < options.tolerance) {
      r.converged = true;
      break;
    }
    previous = log_likelihood;
    // M-step.
    std::vector<GaussianComponent> next;
    std::vector<size_t> kept;
    for (size_t k = 0; k < comp.size(); ++k) {
      double n = 0, sum = 0;
      for (size_t i = 0; i < bins; ++i) {
        const double w = histogram.counts[i] * resp[k * bins + i];
        n += w;
        sum += w * histogram.center(i);
      }
      if (n < 1e-9 * total) continue;  // the component died
      const double m = sum / n;
      double var = 0;
      for (size_t i = 0; i < bins; ++i) {
        const double d = histogram.center(i) - m;
        var += histogram.counts[i] * resp[k * bins + i] * d * d;
      }
      var = std::max(var / n, min_variance);
      next.push_back({n / total, m, std::sqrt(var)});
    }
    if (next.size() != comp.size()) resp.assign(next.size() * bins, 0.0);
    comp = std::move(next);
  }
  r.iterations = std::min(r.iterations, options.max_iterations);
  // Sheppard's correction: binning adds h^2 / 12 to a variance.
  for (GaussianComponent& c : comp)
    c.sd = std::sqrt(std::max(c.sd * c.sd - h * h / 12, min_variance));
  std::sort(comp.begin(), comp.end(),
            [](const GaussianComponent& a, const GaussianComponent& b) { return a.mean < b.mean; });
  *out = std::move(comp);
  if (report != nullptr) *report = r;
  return Status::kOk;
}

}  // namespace ssm
