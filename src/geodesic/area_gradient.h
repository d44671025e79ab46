// Magnitude sigma of the area gradient of a cut (thesis Sec. 3.5, eq. 3.14-3.16, App. C): along a
// geodesic of length L with Gauss curvature kappa sampled at s_i = i L / n (i = 0..n), solve the
// Jacobi equation u'' + kappa u = 0 with u(0) = 0, u(L) = 1 by central differences (a
// non-symmetric, possibly indefinite tridiagonal system) and integrate u by the trapezoidal rule.
// Checks: kappa = 0 gives L / 2; kappa = 1 gives (1 - cos L) / sin L.
//
// Kernel-style: no allocation; the caller passes scratch of at least 4 (n + 1) doubles.
#pragma once

#include <span>

#include "core/diagnostics.h"
#include "core/status.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/surface_point.h"

namespace ssm::geodesic {

inline size_t area_gradient_scratch_size(size_t samples) { return 4 * samples; }

// kappa: n + 1 >= 3 samples. kNotConverged when the system is singular (L at a conjugate point,
// e.g. L = pi on the unit sphere, where sigma is unbounded).
Status area_gradient_magnitude(std::span<const double> kappa, double length,
                               std::span<double> scratch, double* sigma, Diagnostics& diag);

// Samples a per-vertex curvature field along a curve at n + 1 equally spaced arc-length
// positions (linear inside each segment's face) into kappa_out (size n + 1 >= 3).
Status sample_along_curve(const GeodesicMesh& mesh, const SurfaceCurve& curve,
                          std::span<const double> vertex_kappa, std::span<double> kappa_out,
                          Diagnostics& diag);

}  // namespace ssm::geodesic
