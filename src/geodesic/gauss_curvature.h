// Discrete Gauss curvature (thesis App. B): integrated curvature by angle defect, and point-wise
// curvature kappa from the mass-matrix system M kappa = K, with either the consistent (FEM,
// piecewise-linear) mass matrix or its lumped (diagonal, area / 3) form. Both satisfy
// Gauss-Bonnet: sum K = 2 pi chi and 1^T M kappa = sum K. Intrinsic: areas and angles come from
// the mesh's (possibly weighted) edge lengths. Modelling code (heap allowed).
#pragma once

#include <span>
#include <vector>

#include <Eigen/SparseCore>

#include "core/diagnostics.h"
#include "core/result.h"
#include "core/status.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/surface_point.h"

namespace ssm::geodesic {

enum class MassMatrix : uint8_t { kConsistent = 0, kLumped = 1 };

// K_i = 2 pi - Theta_i at interior vertices, pi - Theta_i at boundary vertices (walls, i.e. open or
// non-manifold fans), 0 at vertices in no face. out.size() must be the vertex count.
Status angle_defects(const GeodesicMesh& mesh, std::span<double> out, Diagnostics& diag);

// Triangle area from its intrinsic edge lengths (Heron, in the stable ordering).
double intrinsic_area(const GeodesicMesh& mesh, uint32_t face);

// M_ij = integral of phi_i phi_j over the mesh (App. B, eq. B.1):
// diagonal 1/6 of the adjacent area, off-diagonal 1/12 of the area of the edge's triangles.
Eigen::SparseMatrix<double> consistent_mass_matrix(const GeodesicMesh& mesh);
// Row sums of the consistent matrix: a third of the adjacent area.
std::vector<double> lumped_mass(const GeodesicMesh& mesh);

// kappa with M kappa = K. Vertices in no face get 0. kNotConverged if the factorisation fails
// (a mesh with only zero-area triangles round some vertex).
Status gauss_curvature(const GeodesicMesh& mesh, MassMatrix mass, std::vector<double>* kappa,
                       Diagnostics& diag);

// Linear interpolation of a per-vertex field at a surface point.
double interpolate_vertex_field(const GeodesicMesh& mesh, std::span<const double> field,
                                const SurfacePoint& point);

}  // namespace ssm::geodesic
