// Filters of 3-D scalar images: Gaussian smoothing, gradient magnitude and the nonlinear
// isotropic diffusion of Lamecker 2008, Sec. 5.5.4, eq. 5.3-5.4 (after Weickert):
//   d/dt u = div(g(|grad u_sigma|^2) grad u),  u(x, 0) = I(x),
//   g = 1 for a zero gradient, else 1 - exp(-3.315 / (|grad u_sigma| / lambda)^8).
// Here lambda is the gradient magnitude (intensity per millimetre) above which the flux falls
// (Weickert's diffusivity, m = 4, C_4 = 3.315). Eq. 5.4 prints the exponent as (s / lambda)^4
// with s = |grad u_sigma|^2, so its lambda is a squared gradient: Table 5.1's lambda = 10 is
// a gradient of sqrt(10) = 3.16 HU/mm here (`table51_pass`). Read as 10 HU/mm, pass 1 (sigma
// 3 mm) smooths a 70 HU liver / soft-tissue step away (its smoothed gradient, 70 / (3
// sqrt(2 pi)) = 9.3 HU/mm, lies below 10) and the liver's edge becomes an 8 mm ramp; at
// 3.16 HU/mm that edge stays while the noise is smoothed (docs/segmentation.md).
//
// Discretisation: Weickert's additive operator splitting (AOS), semi-implicit and so stable for
// the time step dt = 5 of Table 5.1 (an explicit scheme would need dt < h^2/6):
//   u^{k+1} = 1/3 sum_{axis} (I - 3 dt A_axis(u^k))^{-1} u^k,
// A_axis the 1-D diffusion along the axis (half-point diffusivities as means of the neighbours,
// no flux through the image border), each inverse a tridiagonal solve along every line. Each
// factor has unit row and column sums, so the scheme conserves the sum of the values (mass)
// and keeps a constant image constant. Steps: ceil(t / dt), the last one shortened so they add
// up to t. Lengths are millimetres: sigma and the differences use the image spacing (the axes
// are taken as orthogonal). Gaussian smoothing: separable, truncated at 3 sigma and normalised,
// the values beyond the image's border taken as the border's.
//
// Modelling code: allocates scratch volumes (heap); a thread pool, when given, runs the lines.
#pragma once

#include "core/diagnostics.h"
#include "core/status.h"
#include "core/thread_pool.h"
#include "image/image.h"

namespace ssm {

struct DiffusionParameters {
  double time = 30;      // t, total diffusion time
  double time_step = 5;  // dt
  double lambda = 10;    // contrast (intensity / mm)
  double sigma = 3;      // mm, pre-smoothing of the gradient in the diffusivity
};

// Table 5.1, step 1: two passes with t = 30, dt = 5, lambda = 10 (eq. 5.4's squared units, so
// lambda = sqrt(10) HU/mm here); sigma 3 then 1.
DiffusionParameters table51_pass(int pass);  // pass 1 or 2

// Weickert's diffusivity as a function of the gradient magnitude.
double diffusivity(double gradient_magnitude, double lambda);

// In place on a 3-D single-channel image. kInvalidArgument naming the parameter otherwise.
Status diffuse(Image* image, const DiffusionParameters& parameters, Diagnostics& diag,
               ThreadPool* pool = nullptr);

// Gaussian smoothing with standard deviation sigma (mm) on each axis.
Status gaussian_smooth(Image* image, double sigma, Diagnostics& diag, ThreadPool* pool = nullptr);

// The same with its own sigma (mm) on each axis (0: that axis is left alone).
Status gaussian_smooth_axes(Image* image, const double sigma[3], Diagnostics& diag,
                            ThreadPool* pool = nullptr);

// |grad u| with central differences (one-sided at the border) in intensity per mm; `out` gets
// the geometry of `image`.
Status gradient_magnitude(const Image& image, Image* out, Diagnostics& diag,
                          ThreadPool* pool = nullptr);

}  // namespace ssm
