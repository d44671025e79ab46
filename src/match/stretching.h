// The discrete stretching functional of a map between two surfaces (thesis Sec. 3.4-3.5) and its
// first variation.
//
// The same cell complex K embedded in M (points P) and M~ (points P~) defines the discrete map
// phi_h. Eq. 3.10:
//   F_h(P, P~) = lambda_L sum_e k(L_e / L, L~_e / L~) + lambda_A sum_c k(A_c / A, A~_c / A~)
// with the stretching density (eq. 3.11) k(x, y) = (1 - x / y)^2 + (1 - y / x)^2, L the total
// edge length and A the total cell area of each side. F_h depends only on intrinsic lengths and
// areas, relative to their totals: rigid motions and uniform scaling of either surface leave it
// unchanged, k(x, y) = k(y, x) makes it symmetric in M and M~, and it is zero for an isometry.
//
// First variation with respect to one vertex p_j on M (eq. 3.12, 3.13): the length of a geodesic
// ending in p_j has gradient w (the unit tangent of the geodesic at p_j, pointing away from the
// other end); the area of a cell with boundary ... a -> j -> b ... (counter-clockwise) has
// gradient sigma_aj w_aj^perp - sigma_bj w_bj^perp, w^perp the tangent rotated 90 degrees
// clockwise and sigma the area-gradient magnitude of the geodesic (geodesic/area_gradient.h):
// from the Jacobi equation with the point-wise Gauss curvature (App. B, C; the thesis), or half
// the length from the last mesh vertex the geodesic bends at (L / 2 if none): the exact
// derivative of the discrete, polyhedral area, since the unfolded strip is flat. The normalisation
// by L enters the length term (moving p_j changes L); A is the mesh area and does not change. The
// gradient for p~_j is the same function with the two sides swapped. Modelling code: heap allowed,
// no exceptions.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "core/diagnostics.h"
#include "core/status.h"
#include "geodesic/geodesic_mesh.h"
#include "match/cell_areas.h"
#include "match/embedded_complex.h"

namespace ssm::match {

struct StretchingWeights {
  double lambda_length = 1.0;  // lambda_L
  double lambda_area = 1.0;    // lambda_A
};

// k(x, y) of eq. 3.11 and its partial derivative in x.
double stretching_density(double x, double y);
double stretching_density_dx(double x, double y);

// One side of the map: the embedding and its cell areas.
struct MatchSide {
  const EmbeddedComplex* embedded = nullptr;
  const CellAreas* areas = nullptr;
};

struct StretchingValue {
  double value = 0.0;                   // F_h
  double length_term = 0.0;             // sum_e k(...) (before lambda_L)
  double area_term = 0.0;               // sum_c k(...) (before lambda_A)
  double total_length[2] = {0.0, 0.0};  // L, L~
  double total_area[2] = {0.0, 0.0};    // A, A~
};

// F_h of eq. 3.10. Both sides must embed the same complex (same edge and cell counts); every
// edge length and cell area must be positive (k is singular at 0): kInvalidArgument naming the
// edge or cell otherwise.
Status stretching_functional(const MatchSide& m, const MatchSide& m_tilde,
                             const StretchingWeights& weights, StretchingValue* out,
                             Diagnostics& diag);

enum class AreaSigma : uint8_t {
  kJacobi = 0,  // Jacobi boundary-value problem with the point-wise Gauss curvature (thesis)
  kFlat = 1,    // L / 2 from the last bend: the exact variation of the polyhedral area
};

struct GradientOptions {
  AreaSigma sigma = AreaSigma::kJacobi;
  // Per mesh vertex point-wise Gauss curvature of `self`'s mesh (geodesic/gauss_curvature.h);
  // needed for kJacobi.
  std::span<const double> kappa;
  size_t kappa_samples = 33;  // samples along each geodesic for the Jacobi problem (>= 3)
  // A complex vertex on a mesh vertex v: the face incident to v whose corner the gradient is
  // given for (kNone: the corner holding the steepest descent direction).
  uint32_t vertex_face = geodesic::kNone;
  // With vertex_face: the direction (in its plane) the gradient is taken round; zero: the
  // corner's bisector. Exact for directions within Theta / 2 of every geodesic's opposite side
  // as seen from it (the linear form changes where a direction passes a geodesic's opposite).
  Eigen::Vector3d vertex_direction = Eigen::Vector3d::Zero();
};

struct VertexGradient {
  Eigen::Vector3d gradient = Eigen::Vector3d::Zero();  // in the plane of `face`
  uint32_t face = 0;  // the reference face: tangent vectors at p_j are given in its plane
  Eigen::Vector3d length_part = Eigen::Vector3d::Zero();  // lambda_L term alone
  Eigen::Vector3d area_part = Eigen::Vector3d::Zero();    // lambda_A term alone
  // The unit direction of steepest descent (in the plane of `face`) and F_h's slope along it
  // (<= 0). Inside a face or on an edge: -gradient / |gradient|. At a mesh vertex the gradient
  // is valid only for directions inside `face`'s corner, and the descent direction is the best
  // one over all corners (possibly a corner's side).
  Eigen::Vector3d descent = Eigen::Vector3d::Zero();
  double slope = 0.0;
};

// The gradient of F_h with respect to complex vertex `vertex` of `self` (with `other` fixed),
// as a tangent vector of self's surface at that point: its directional derivative along v is
// gradient . v for v in the plane of `face`. At an interior mesh vertex (the tangent "plane" is
// a cone of angle Theta) directions are polar angles round the vertex: a geodesic leaving at
// angle phi_o is seen from `face`'s corner rotated by phi_o - phi (wrapped into [-Theta/2,
// Theta/2], clamped to [-pi, pi] where Theta > 2 pi), so gradient . v is the one-sided
// derivative along exp_p(t v) for v inside that corner. kUnsupported for a vertex of a boundary
// edge (it slides along the boundary) and at a mesh boundary vertex.
Status vertex_gradient(const MatchSide& self, const MatchSide& other, uint32_t vertex,
                       const StretchingWeights& weights, const GradientOptions& options,
                       VertexGradient* out, Diagnostics& diag);

// Point-wise Gauss curvature for the Jacobi sigma (App. B, lumped mass): kappa_i = K_i / m_i
// with K_i the angle defect at interior vertices and 0 at boundary vertices, where pi - Theta is
// the boundary's turning, not Gauss curvature (a flat plane has kappa = 0 everywhere).
Status interior_gauss_curvature(const geodesic::GeodesicMesh& mesh, std::vector<double>* kappa,
                                Diagnostics& diag);

// The gradients of one edge length L_e (eq. 3.12; length_part) and of one cell area A_c
// (eq. 3.13; area_part) at complex vertex `vertex`, same conventions.
Status length_gradient(const EmbeddedComplex& embedded, uint32_t vertex, uint32_t edge,
                       VertexGradient* out, Diagnostics& diag);
Status area_gradient(const EmbeddedComplex& embedded, uint32_t vertex, uint32_t cell,
                     const GradientOptions& options, VertexGradient* out, Diagnostics& diag);

}  // namespace ssm::match
