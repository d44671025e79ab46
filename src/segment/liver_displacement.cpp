#include "segment/liver_displacement.h"

#include <algorithm>
#include <cmath>

#include "core/result.h"
#include "segment/label_metrics.h"

namespace ssm {

using geometry::Vec3d;

namespace {

struct Range {
  double centre, tolerance;
  bool contains(double v) const { return std::fabs(v - centre) <= tolerance; }
};

// Steps 2-4 of Alg. 5.3 for one range from the centre index: the inside sample or -1.
int find_inside(std::span<const double> p, int centre, const Range& range, int c_min) {
  const int count = static_cast<int>(p.size());
  int n = centre;
  if (!range.contains(p[static_cast<size_t>(n)])) {  // step 2
    int i = n - 1;
    while (i >= 0 && !range.contains(p[static_cast<size_t>(i)])) --i;
    if (i < 0) return -1;
    n = i;
  }
  int run = 0;  // step 3: consecutive samples in range ending at n
  for (int i = n; i >= 0 && range.contains(p[static_cast<size_t>(i)]); --i) ++run;
  if (run >= c_min) return n;
  int inner = 0;  // step 4: the run starting at the inner end
  while (inner < count && range.contains(p[static_cast<size_t>(inner)])) ++inner;
  if (inner >= c_min) return inner - 1;
  return -1;
}

}  // namespace

ProfileDecision liver_profile_decision(std::span<const double> p, double spacing,
                                       const LiverIntensityModel& model) {
  const int count = static_cast<int>(p.size());
  const int c_min = std::max(1, count / 5);
  const Range liver{model.liver_mean, model.liver_tolerance};
  const Range tumour{model.tumour_mean, model.tumour_tolerance};
  auto value = [&](int i) { return p[static_cast<size_t>(i)]; };
  auto derivative = [&](int i) {
    const int a = std::max(0, i - 1), b = std::min(count - 1, i + 1);
    return (value(b) - value(a)) / ((b - a) * spacing);
  };
  ProfileDecision d;
  const int centre = (count + 1) / 2 - 1;  // step 1: n := (N_p + 1) / 2, 1-based
  d.index = centre;
  d.weight = 1;
  const int liver_inside = find_inside(p, centre, liver, c_min);  // steps 2-4
  bool inside = liver_inside >= 0;
  if (inside) {
    d.index = liver_inside;
  } else {
    // where steps 2-4 left n: step 2's move (the largest i < n in G_L) if any
    int n = centre;
    if (!liver.contains(value(n))) {
      int i = n - 1;
      while (i >= 0 && !liver.contains(value(i))) --i;
      if (i >= 0) n = i;
    }
    d.index = n;
    d.weight = 0;  // step 5
  }
  if (!liver.contains(value(d.index)) && model.tumour) {  // step 6
    const int t = find_inside(p, centre, tumour, c_min);
    if (t >= 0) {
      d.index = t;
      d.weight = 0.75;
      d.in_tumour = true;
      inside = true;
    }
  }
  const bool in_union =
      liver.contains(value(d.index)) || (model.tumour && tumour.contains(value(d.index)));
  if (!in_union) {  // step 7: the dark run that ends at the outer end
    int first = count;
    while (first > 0 && value(first - 1) < model.minimum) --first;
    if (first < count && first < d.index) {
      d.index = first;
      d.weight = 0.75;
      d.in_tumour = false;
      return d;
    }
  }
  if (d.weight == 0 || !inside) {  // step 8
    d.weight = 0;
    return d;
  }
  const Range& range = d.in_tumour ? tumour : liver;  // step 9
  int n = d.index;
  for (int i = n + 1; i < count; ++i) {
    if (std::fabs(derivative(i)) > model.min_gradient) {  // the gradient first (see the header)
      n = i;
      break;
    }
    if (!range.contains(value(i))) {
      n = i - 1;
      break;
    }
  }
  if (std::fabs(derivative(n)) > model.min_gradient) {  // step 10
    int i = n + 1;
    while (i + 1 < count && std::fabs(derivative(i + 1)) > std::fabs(derivative(i))) ++i;
    if (i < count) {
      int j = i;  // j <= i (see the header)
      while (j >= 0 && !(value(j) > model.minimum)) --j;
      if (j >= 0) n = j;
    }
  }
  int bright = count - 2;  // step 11: largest i < N_p (1-based) with I < g_max
  while (bright >= 0 && !(value(bright) < model.maximum())) --bright;
  if (bright >= 0 && bright < n) n = bright;
  d.index = n;
  return d;
}

Status liver_displacements(const Image& image, std::span<const float> positions,
                           std::span<const uint32_t> triangles, const ProfileGeometry& geometry,
                           const LiverIntensityModel& model, std::vector<Vec3d>* out,
                           std::vector<double>* weights, Diagnostics& diag) {
  if (geometry.samples < 3 || !(geometry.length > 0)) {
    return diag.fail(Status::kInvalidArgument,
                     "liver displacements: need N_p >= 3 and L > 0 (got %d, %g mm)",
                     geometry.samples, geometry.length);
  }
  const double spacing = geometry.length / (geometry.samples - 1);
  return profile_displacements(
      image, positions, triangles, geometry,
      [&](std::span<const double> profile) {
        const ProfileDecision d = liver_profile_decision(profile, spacing, model);
        return ProfileMove{profile_sample_offset(geometry, d.index), d.weight};
      },
      out, weights, diag);
}

Status analyse_liver_peaks(std::span<const GaussianComponent> g, PeakAnalysis* out,
                           Diagnostics& diag) {
  if (g.empty()) return diag.fail(Status::kInvalidArgument, "liver peaks: empty mixture");
  size_t top = 0;  // step 1
  for (size_t j = 1; j < g.size(); ++j) {
    if (g[j].peak_height() > g[top].peak_height()) top = j;
  }
  const double h_i = g[top].peak_height();
  const double near = std::max(15.0, std::min(20.0, 3 * g[top].sd));
  double lower = g[top].mean, upper = g[top].mean, r = 0;
  bool first = true;
  for (const GaussianComponent& c : g) {  // steps 2-3
    if (!(std::fabs(g[top].mean - c.mean) < near && c.peak_height() > 0.02 * h_i)) continue;
    const double ratio = c.peak_height() / h_i;
    const double width = c.sd * std::max(1.0, std::min(3.0, 50 * ratio * ratio));
    lower = first ? c.mean - width : std::min(lower, c.mean - width);
    upper = first ? c.mean + width : std::max(upper, c.mean + width);
    first = false;
    r += c.peak_height();
  }
  out->lower = lower;
  out->upper = upper;
  out->tumour = false;
  double sd_min = 0;  // step 4
  bool any = false;
  for (const GaussianComponent& c : g) {
    if (c.mean < lower && c.peak_height() > 0.05 * r) {
      sd_min = any ? std::min(sd_min, c.sd) : c.sd;
      any = true;
    }
  }
  if (!any) return Status::kOk;
  for (const GaussianComponent& c : g) {
    if (!(c.mean < lower && c.peak_height() > 0.05 * r) || c.sd > 2 * sd_min) continue;
    if (!out->tumour || c.mean > out->tumour_mean) {
      out->tumour = true;
      out->tumour_mean = c.mean;
      out->tumour_sd = c.sd;
    }
  }
  return Status::kOk;
}

Status estimate_liver_intensities(std::span<const GaussianComponent> h1,
                                  std::span<const GaussianComponent> h2, LiverIntensityModel* out,
                                  Diagnostics& diag) {
  PeakAnalysis a1, a2;
  SSM_TRY(analyse_liver_peaks(h1, &a1, diag));  // Alg. 5.4
  SSM_TRY(analyse_liver_peaks(h2, &a2, diag));  // Alg. 5.5 step 1-2
  out->tumour = a1.tumour;
  if (a1.tumour) {  // Alg. 5.4 step 5
    out->tumour_mean = a1.tumour_mean;
    out->tumour_tolerance = std::min(20.0, 3 * a1.tumour_sd);
  } else if (a2.tumour && a2.tumour_mean > 0.5 * (a2.lower + a2.upper) - 30) {
    out->tumour = true;
    out->tumour_mean = a2.tumour_mean;
    out->tumour_tolerance = std::min(20.0, 3 * a2.tumour_sd);
  }
  double lower = a2.lower;  // step 3
  const double upper = std::max(a1.upper, a2.upper);
  if (a1.lower < a2.lower && !(out->tumour && out->tumour_mean > a1.lower)) lower = a1.lower;
  out->liver_mean = 0.5 * (lower + upper);  // step 4
  out->liver_tolerance = 0.5 * (upper - lower);
  out->min_gradient = 0.5 * out->liver_tolerance;
  return Status::kOk;
}

Status histogram_inside(const Image& image, const std::vector<unsigned char>& mask, double grow,
                        double lower, double upper, double bin_width, Histogram* inside,
                        Histogram* grown, Diagnostics& diag) {
  const size_t count = image.pixel_count();
  if (image.dimension != 3 || image.channels != 1 || mask.size() != count) {
    return diag.fail(Status::kInvalidArgument,
                     "intensity histograms: the image must be a single-channel volume with one "
                     "mask value per voxel (%zu voxels, %zu mask values)",
                     count, mask.size());
  }
  std::vector<float> in_values, grown_values;
  std::vector<double> distance;
  const double unit[3] = {1, 1, 1};
  squared_distance_transform(mask, image.size, unit, &distance);
  for (size_t i = 0; i < count; ++i) {
    if (mask[i] != 0) in_values.push_back(image.values[i]);
    if (distance[i] <= grow * grow) grown_values.push_back(image.values[i]);
  }
  SSM_TRY(make_histogram(in_values, lower, upper, bin_width, inside, diag));
  return make_histogram(grown_values, lower, upper, bin_width, grown, diag);
}

}  // namespace ssm
