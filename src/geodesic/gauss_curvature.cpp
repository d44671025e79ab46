#include "geodesic/gauss_curvature.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/SparseCholesky>

namespace ssm::geodesic {

Status angle_defects(const GeodesicMesh& mesh, std::span<double> out, Diagnostics& diag) {
  if (out.size() != mesh.vertex_count()) {
    return diag.fail(Status::kInvalidArgument,
                     "angle defects: output has %zu entries for %zu vertices", out.size(),
                     mesh.vertex_count());
  }
  for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
    if (mesh.vertex_halfedge(v) == kNone) {
      out[v] = 0.0;
    } else {
      out[v] = (mesh.is_boundary_vertex(v) ? std::numbers::pi : 2.0 * std::numbers::pi) -
               mesh.angle_sum(v);
    }
  }
  return Status::kOk;
}

double intrinsic_area(const GeodesicMesh& mesh, uint32_t face) {
  double l[3] = {mesh.length(3 * face), mesh.length(3 * face + 1), mesh.length(3 * face + 2)};
  std::sort(l, l + 3, [](double x, double y) { return x > y; });
  const double a = l[0], b = l[1], c = l[2];
  // Kahan's form of Heron's formula, accurate for needle triangles.
  const double p = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c));
  return p > 0.0 ? 0.25 * std::sqrt(p) : 0.0;
}

Eigen::SparseMatrix<double> consistent_mass_matrix(const GeodesicMesh& mesh) {
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(9 * mesh.face_count());
  for (uint32_t f = 0; f < mesh.face_count(); ++f) {
    const double area = intrinsic_area(mesh, f);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        entries.emplace_back(mesh.corner_vertex(f, i), mesh.corner_vertex(f, j),
                             area / (i == j ? 6.0 : 12.0));
      }
    }
  }
  Eigen::SparseMatrix<double> m(static_cast<Eigen::Index>(mesh.vertex_count()),
                                static_cast<Eigen::Index>(mesh.vertex_count()));
  m.setFromTriplets(entries.begin(), entries.end());
  return m;
}

std::vector<double> lumped_mass(const GeodesicMesh& mesh) {
  std::vector<double> m(mesh.vertex_count(), 0.0);
  for (uint32_t f = 0; f < mesh.face_count(); ++f) {
    const double third = intrinsic_area(mesh, f) / 3.0;
    for (int i = 0; i < 3; ++i) m[mesh.corner_vertex(f, i)] += third;
  }
  return m;
}

Status gauss_curvature(const GeodesicMesh& mesh, MassMatrix mass, std::vector<double>* kappa,
                       Diagnostics& diag) {
  if (kappa == nullptr) return diag.fail(Status::kNullArgument, "gauss curvature: kappa is null");
  std::vector<double> k(mesh.vertex_count());
  SSM_TRY(angle_defects(mesh, k, diag));
  kappa->assign(mesh.vertex_count(), 0.0);
  if (mass == MassMatrix::kLumped) {
    const std::vector<double> m = lumped_mass(mesh);
    for (size_t v = 0; v < m.size(); ++v) {
      if (m[v] > 0.0) {
        (*kappa)[v] = k[v] / m[v];
      } else if (mesh.vertex_halfedge(static_cast<uint32_t>(v)) != kNone) {
        return diag.fail(Status::kNotConverged,
                         "gauss curvature: vertex %zu has zero area round it (lumped mass 0)", v);
      }
    }
    return Status::kOk;
  }
  Eigen::SparseMatrix<double> m = consistent_mass_matrix(mesh);
  // Vertices in no face have an empty row: pin them to 0 so the system stays regular.
  for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
    if (mesh.vertex_halfedge(v) == kNone) m.coeffRef(v, v) = 1.0;
  }
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(m);
  if (solver.info() != Eigen::Success) {
    return diag.fail(Status::kNotConverged,
                     "gauss curvature: the consistent mass matrix could not be factored (zero-area "
                     "triangles?)");
  }
  const Eigen::Map<const Eigen::VectorXd> rhs(k.data(), static_cast<Eigen::Index>(k.size()));
  const Eigen::VectorXd x = solver.solve(rhs);
  if (solver.info() != Eigen::Success || !x.allFinite()) {
    return diag.fail(Status::kNotConverged, "gauss curvature: the mass-matrix solve failed");
  }
  for (size_t v = 0; v < k.size(); ++v) (*kappa)[v] = x[static_cast<Eigen::Index>(v)];
  return Status::kOk;
}

double interpolate_vertex_field(const GeodesicMesh& mesh, std::span<const double> field,
                                const SurfacePoint& point) {
  const uint32_t f = some_face_of(mesh, point);
  if (f == kNone) return 0.0;
  double b[3];
  barycentric_in_face(mesh, point, f, b);
  return b[0] * field[mesh.corner_vertex(f, 0)] + b[1] * field[mesh.corner_vertex(f, 1)] +
         b[2] * field[mesh.corner_vertex(f, 2)];
}

}  // namespace ssm::geodesic
