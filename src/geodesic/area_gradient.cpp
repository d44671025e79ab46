#include "geodesic/area_gradient.h"

#include <algorithm>
#include <cmath>

#include "geodesic/gauss_curvature.h"

namespace ssm::geodesic {

Status area_gradient_magnitude(std::span<const double> kappa, double length,
                               std::span<double> scratch, double* sigma, Diagnostics& diag) {
  if (sigma == nullptr) return diag.fail(Status::kNullArgument, "area gradient: sigma is null");
  const size_t m = kappa.size();
  if (m < 3) {
    return diag.fail(Status::kInvalidArgument,
                     "area gradient: %zu curvature samples; at least 3 needed", m);
  }
  if (!std::isfinite(length) || !(length > 0.0)) {
    return diag.fail(Status::kInvalidArgument, "area gradient: length %g must be finite and > 0",
                     length);
  }
  if (scratch.size() < area_gradient_scratch_size(m)) {
    return diag.fail(Status::kBufferTooSmall, "area gradient: scratch has %zu doubles, %zu needed",
                     scratch.size(), area_gradient_scratch_size(m));
  }
  for (size_t i = 0; i < m; ++i) {
    if (!std::isfinite(kappa[i])) {
      return diag.fail(Status::kNonFinite, "area gradient: curvature sample %zu is not finite", i);
    }
  }
  const size_t n = m - 1;
  const double h = length / static_cast<double>(n);
  // Unknowns u_1 .. u_{n-1}; u_0 = 0 and u_n = 1 moved to the right-hand side. Rows:
  // u_{i-1} + (h^2 kappa_i - 2) u_i + u_{i+1} = 0. Tridiagonal LU with partial pivoting (the
  // system is indefinite when h^2 kappa_i > 2 or past a conjugate point), as LAPACK's dgtsv.
  const size_t k = n - 1;
  double* dl = scratch.data();  // sub-diagonal; after elimination the second super-diagonal
  double* d = dl + m;
  double* du = d + m;
  double* b = du + m;
  for (size_t i = 0; i < k; ++i) {
    dl[i] = 1.0;
    d[i] = h * h * kappa[i + 1] - 2.0;
    du[i] = 1.0;
    b[i] = 0.0;
  }
  b[k - 1] = -1.0;  // the known u_n = 1 moved to the right
  auto singular = [&]() {
    return diag.fail(
        Status::kNotConverged,
        "area gradient: the Jacobi system is singular (length %g at a conjugate point?)", length);
  };
  for (size_t i = 0; i + 1 < k; ++i) {
    const bool last = i + 2 == k;
    if (std::abs(d[i]) >= std::abs(dl[i])) {
      if (d[i] == 0.0) return singular();
      const double factor = dl[i] / d[i];
      d[i + 1] -= factor * du[i];
      b[i + 1] -= factor * b[i];
      dl[i] = 0.0;
    } else {
      const double factor = d[i] / dl[i];
      d[i] = dl[i];
      const double temp = d[i + 1];
      d[i + 1] = du[i] - factor * temp;
      if (!last) {
        dl[i] = du[i + 1];
        du[i + 1] = -factor * dl[i];
      } else {
        dl[i] = 0.0;
      }
      du[i] = temp;
      const double r = b[i];
      b[i] = b[i + 1];
      b[i + 1] = r - factor * b[i + 1];
    }
  }
  if (d[k - 1] == 0.0) return singular();
  b[k - 1] /= d[k - 1];
  if (k >= 2) b[k - 2] = (b[k - 2] - du[k - 2] * b[k - 1]) / d[k - 2];
  for (size_t i = k >= 2 ? k - 2 : 0; i-- > 0;) {
    b[i] = (b[i] - du[i] * b[i + 1] - dl[i] * b[i + 2]) / d[i];
  }
  const double* rhs = b;
  double integral = 0.5 * (0.0 + 1.0);
  for (size_t i = 0; i < k; ++i) integral += rhs[i];
  integral *= h;
  if (!std::isfinite(integral)) {
    return diag.fail(Status::kNotConverged,
                     "area gradient: the Jacobi system is (nearly) singular");
  }
  *sigma = integral;
  return Status::kOk;
}

Status sample_along_curve(const GeodesicMesh& mesh, const SurfaceCurve& curve,
                          std::span<const double> vertex_kappa, std::span<double> kappa_out,
                          Diagnostics& diag) {
  if (vertex_kappa.size() != mesh.vertex_count()) {
    return diag.fail(Status::kInvalidArgument, "curvature sampling: %zu values for %zu vertices",
                     vertex_kappa.size(), mesh.vertex_count());
  }
  if (kappa_out.size() < 2 || curve.points.size() < 2) {
    return diag.fail(Status::kInvalidArgument,
                     "curvature sampling: need >= 2 samples and >= 2 curve points");
  }
  const double total = curve_length_3d(mesh, curve);
  const size_t n = kappa_out.size() - 1;
  size_t segment = 0;
  double start = 0.0;
  for (size_t i = 0; i <= n; ++i) {
    const double s = total * static_cast<double>(i) / static_cast<double>(n);
    double seg_len = 0.0;
    for (;;) {
      seg_len = (point_position(mesh, curve.points[segment + 1]) -
                 point_position(mesh, curve.points[segment]))
                    .norm();
      if (start + seg_len >= s || segment + 2 >= curve.points.size()) break;
      start += seg_len;
      ++segment;
    }
    const double t = seg_len > 0.0 ? std::clamp((s - start) / seg_len, 0.0, 1.0) : 0.0;
    const double a = interpolate_vertex_field(mesh, vertex_kappa, curve.points[segment]);
    const double b = interpolate_vertex_field(mesh, vertex_kappa, curve.points[segment + 1]);
    kappa_out[i] = (1.0 - t) * a + t * b;
  }
  return Status::kOk;
}

}  // namespace ssm::geodesic
