// The liver's heuristic displacement rule and its intensity parameters (Lamecker 2008, Sec.
// 5.5.4-5.5.5, Alg. 5.3, 5.4 and 5.5).
//
// The intensity model: liver in G_L = [g_L - t_L, g_L + t_L], tumour (when present) in
// G_T = [g_T - t_T, g_T + t_T], below g_min definitely not liver or tumour, above
// g_max = g_L + 3 t_L definitely not liver, the liver boundary has |I'| > d_min, and a sample is
// inside liver / tumour only when at least c_min = N_p / 5 consecutive samples lie in G_L / G_T.
// I' is the derivative along the profile in intensity per mm (central differences, one-sided
// at the ends), so d_min = 0.5 t_L is in HU/mm.
//
// Alg. 5.3 on a profile x_1..x_N (first inside, last outside), read as printed; the readings
// where the text leaves a choice:
//   step 4 "n := c": the inner run of G_L samples starting at x_1 has c samples; n := c (its
//     last sample);
//   step 6 runs steps 2-4 again from the centre with G_T;
//   step 7 "all consecutive i <= N_p with I(x_i) < g_min": the run of such samples that ends
//     at x_N; when it starts before n, n := its first sample;
//   step 9: when both conditions hold at the first such i (a steep edge leaves G_L within one
//     sample) the gradient decides, n := i; the printed order (n := i - 1) would stop short
//     of every such edge by up to two samples and leave step 10 nothing to do;
//   step 10 "point of inflection x_i with smallest i > n": the first sample i > n at which |I'|
//     stops increasing (the maximum of |I'| on the edge: I'' changes sign there); then the
//     largest j <= i (printed: j < i) with I(x_j) > g_min - the printed strict inequality would
//     put every vertex at an edge whose middle value is above g_min one sample inside it;
//   step 11 "largest i < N_p with I(x_i) < g_max", literally (i ranges over 1..N_p - 1).
// The displacement of the vertex is w (x_n - x), w in {0, 0.75, 1}.
//
// Alg. 5.4 / 5.5 take the Gaussians fitted to H1 (the [0, 300] HU histogram inside the
// surface) and H2 (inside the surface grown by 5 voxels); `histogram_inside` builds both.
//
// Modelling code: uses the heap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "geometry/vec3.h"
#include "image/image.h"
#include "segment/gaussian_mixture.h"
#include "segment/profiles.h"

namespace ssm {

struct LiverIntensityModel {
  double liver_mean = 0;       // g_L
  double liver_tolerance = 0;  // t_L
  bool tumour = false;
  double tumour_mean = 0;       // g_T
  double tumour_tolerance = 0;  // t_T
  double minimum = 0;           // g_min (Table 5.1 sets it per step)
  double min_gradient = 0;      // d_min, HU/mm
  double maximum() const { return liver_mean + 3 * liver_tolerance; }  // g_max
};

struct ProfileDecision {
  int index = 0;      // n, 0-based sample index of the suggested position
  double weight = 0;  // w
  bool in_tumour = false;
};

// Alg. 5.3 on one profile of N >= 3 samples, `spacing` mm apart (L / (N - 1)).
ProfileDecision liver_profile_decision(std::span<const double> profile, double spacing,
                                       const LiverIntensityModel& model);

// Alg. 5.3 at every vertex (normals from the mesh): displacements[v] = w (x_n - x).
// `weights` (may be null) gets w per vertex. kInvalidArgument: N_p < 3, L <= 0, a bad image.
Status liver_displacements(const Image& image, std::span<const float> positions,
                           std::span<const uint32_t> triangles, const ProfileGeometry& geometry,
                           const LiverIntensityModel& model, std::vector<geometry::Vec3d>* out,
                           std::vector<double>* weights, Diagnostics& diag);

// Liver boundaries and tumour peak from one mixture (Alg. 5.4 steps 1-5).
struct PeakAnalysis {
  double lower = 0, upper = 0;  // l, u
  bool tumour = false;
  double tumour_mean = 0, tumour_sd = 0;
};
// kInvalidArgument for an empty mixture.
Status analyse_liver_peaks(std::span<const GaussianComponent> mixture, PeakAnalysis* out,
                           Diagnostics& diag);

// Alg. 5.4 + 5.5: G_L, G_T and d_min from the mixtures of H1 and H2 (g_min is left as it was;
// a caller that recomputes "G_L, d_min only", Table 5.1 steps 7 and 9, keeps its old G_T).
Status estimate_liver_intensities(std::span<const GaussianComponent> h1,
                                  std::span<const GaussianComponent> h2, LiverIntensityModel* out,
                                  Diagnostics& diag);

// Values of channel 0 inside `mask` (non-zero, same grid) and inside the mask grown by `grow`
// voxels (Euclidean distance in voxel units, <= grow), counted into [lower, upper) histograms
// of `bin_width` (Sec. 5.5.5: [0, 300] HU, grown by 5 voxels).
Status histogram_inside(const Image& image, const std::vector<unsigned char>& mask, double grow,
                        double lower, double upper, double bin_width, Histogram* inside,
                        Histogram* grown, Diagnostics& diag);

}  // namespace ssm
