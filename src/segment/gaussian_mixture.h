// Intensity statistics of Lamecker 2008, Sec. 5.5.5: a mixture of up to 10 Gaussians fitted to
// a 1-D histogram by expectation maximisation, and the histogram itself.
//
// EM on binned data: every bin is a sample at its centre with weight = its count. The E-step
// gives each bin's responsibilities, the M-step the weighted means, variances and weights (the
// exact EM steps, so the log-likelihood never decreases). A variance never falls below
// (h / 2)^2 for bins of width h, so a component cannot collapse onto one bin. The SDs returned
// carry Sheppard's correction: binning adds h^2 / 12 to a variance, which is taken off, so a
// Gaussian is recovered without bias from a coarse histogram. Start: the means at
// the (k + 1/2) / K quantiles of the histogram, every SD the histogram's SD / K, equal weights
// - deterministic. Stops when the log-likelihood per sample improves by less than `tolerance`
// or after max_iterations. A component whose weight falls below 1e-9 is dropped.
//
// Modelling code: uses the heap.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm {

struct Histogram {
  double lower = 0;      // left edge of the first bin
  double bin_width = 1;  // h
  std::vector<double> counts;
  double center(size_t bin) const { return lower + (static_cast<double>(bin) + 0.5) * bin_width; }
};

// Counts `values` in [lower, upper) into bins of `bin_width`; values outside are not counted
// (Alg. 5.4 evaluates only [0, 300] HU).
Status make_histogram(std::span<const float> values, double lower, double upper, double bin_width,
                      Histogram* out, Diagnostics& diag);

struct GaussianComponent {
  double weight = 0;
  double mean = 0;
  double sd = 0;
  double peak_height() const { return weight / sd; }  // h_i = w_i / sigma_i of Alg. 5.4
};

struct MixtureOptions {
  int components = 10;  // 1..10
  int max_iterations = 1000;
  double tolerance = 1e-9;  // on the log-likelihood per sample
};

struct MixtureReport {
  int iterations = 0;
  double log_likelihood = 0;  // per sample, of the binned data at the bin centres
  bool converged = false;
  bool log_likelihood_decreased = false;  // EM must never do this (checked by the tests)
};

// Components sorted by mean. kInvalidArgument naming what was wrong: components outside 1..10,
// a negative or non-finite count, an empty histogram, a non-positive bin width.
Status fit_gaussian_mixture(const Histogram& histogram, const MixtureOptions& options,
                            std::vector<GaussianComponent>* out, Diagnostics& diag,
                            MixtureReport* report = nullptr);

// The mixture's density at x.
double mixture_density(std::span<const GaussianComponent> components, double x);

// Merges components (sorted by mean) whose means lie closer than `tolerance` into one with the
// same weight, mean and variance (moment matching). When a peak is narrower than the variance
// floor, EM puts several components onto it with equal means and SDs, each with a share of the
// peak's weight; Alg. 5.4 compares peak heights h = w / sigma of single components, so such a
// split peak would lose against a smaller peak that one component models (measured on the
// diffused simulated CT of the real liver: the liver peak split five ways, the soft tissue's
// then highest in H2).
void merge_coincident_components(std::vector<GaussianComponent>* components, double tolerance);

}  // namespace ssm
