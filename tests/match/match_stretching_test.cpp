// The discrete stretching functional F_h (eq. 3.10, 3.11) and its first variation (eq. 3.12,
// 3.13): the value against lengths and areas computed by hand for a planar affine map, its
// invariances (rigid motion, scaling, swapping the surfaces, isometry), and the gradients
// against central differences of F_h along exp-map curves (straightest geodesics).
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <numbers>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <gtest/gtest.h>

#include "correspond/correspond_test_support.h"
#include "geodesic/gauss_curvature.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/shortest_path.h"
#include "geodesic/straightest.h"
#include "match/cell_areas.h"
#include "match/embedded_complex.h"
#include "match/match_test_support.h"
#include "match/stretching.h"
#include "support/analytic_meshes.h"

namespace ssm::match {
namespace {

using geodesic::SurfacePoint;

using Side = test::MatchFixtureSide;
using test::transformed;

double functional(const Side& a, const Side& b, const StretchingWeights& w = {}) {
  StretchingValue value;
  Diagnostics diag;
  EXPECT_EQ(stretching_functional(a.side(), b.side(), w, &value, diag), Status::kOk)
      << diag.message();
  return value.value;
}

std::vector<SurfacePoint> corners(uint32_t n) {
  return {SurfacePoint::vertex(0), SurfacePoint::vertex(n), SurfacePoint::vertex(n * (n + 1) + n),
          SurfacePoint::vertex(n * (n + 1))};
}

TEST(MatchStretching, DensityIsSymmetricZeroOnTheDiagonalAndItsDerivativeMatches) {
  EXPECT_EQ(stretching_density(0.3, 0.3), 0.0);
  EXPECT_DOUBLE_EQ(stretching_density(0.2, 0.7), stretching_density(0.7, 0.2));
  EXPECT_NEAR(stretching_density(1.0, 2.0), 0.25 + 1.0, 1e-15);
  for (double x : {0.1, 0.5, 2.0}) {
    for (double y : {0.3, 1.0}) {
      const double h = 1e-6;
      const double fd = (stretching_density(x + h, y) - stretching_density(x - h, y)) / (2 * h);
      EXPECT_NEAR(stretching_density_dx(x, y), fd, 1e-6 * (1 + std::abs(fd)));
    }
  }
}

// A planar affine map of the fan complex: the area term vanishes (affine maps keep area ratios),
// the length term is the sum of k over the hand-computed normalised lengths.
TEST(MatchStretching, PlanarAffineMapMatchesLengthsComputedByHand) {
  const correspond::CellComplex k = test::fan_complex(true);
  const uint32_t n = 8;
  const TriangleMesh plane = test::plane_grid(1.0, 1.0, n, n);
  Eigen::Matrix3d affine;
  affine << 1.6, 0.3, 0, 0, 0.9, 0, 0, 0, 1;
  std::vector<SurfacePoint> pts = corners(n);
  pts.push_back(test::plane_point(plane, 0.37, 0.61));
  Side m(plane, k, pts);
  Side mt(transformed(plane, affine, Eigen::Vector3d(2, -1, 0.5)), k, pts);
  const Eigen::Vector2d P[5] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0.37, 0.61}};
  double len[8], len_t[8], total = 0, total_t = 0;
  for (size_t e = 0; e < 8; ++e) {
    const Eigen::Vector2d d = P[k.edges[e].b] - P[k.edges[e].a];
    len[e] = d.norm();
    len_t[e] = (affine.topLeftCorner<2, 2>() * d).norm();
    total += len[e];
    total_t += len_t[e];
  }
  double expected = 0;
  for (size_t e = 0; e < 8; ++e) expected += stretching_density(len[e] / total, len_t[e] / total_t);
  StretchingValue value;
  Diagnostics diag;
  const StretchingWeights w{0.7, 1.9};
  ASSERT_EQ(stretching_functional(m.side(), mt.side(), w, &value, diag), Status::kOk);
  EXPECT_NEAR(value.length_term, expected, 1e-6);
  EXPECT_NEAR(value.area_term, 0.0, 1e-10);
  EXPECT_NEAR(value.value, 0.7 * expected, 1e-6);
  EXPECT_GT(expected, 1e-3);  // a real stretch, not a trivially zero case
  EXPECT_NEAR(value.total_area[1], affine.determinant(), 1e-6);
}

// A closed, curved pair: a bumpy sphere against an ellipsoid, the octahedral complex.
correspond::CellComplex octahedron_complex() {
  correspond::CellComplex k;
  k.vertices = {"+x", "-x", "+y", "-y", "+z", "-z"};
  const uint32_t ring[4] = {0, 2, 1, 3};
  for (int i = 0; i < 4; ++i)
    test::add_edge(&k, "ring" + std::to_string(i), ring[i], ring[(i + 1) % 4]);
  for (int i = 0; i < 4; ++i) test::add_edge(&k, "up" + std::to_string(i), ring[i], 4);
  for (int i = 0; i < 4; ++i) test::add_edge(&k, "down" + std::to_string(i), ring[i], 5);
  for (int i = 0; i < 4; ++i) {
    const int32_t r = i + 1, u0 = 5 + i, u1 = 5 + (i + 1) % 4, d0 = 9 + i, d1 = 9 + (i + 1) % 4;
    k.cells.push_back({"top" + std::to_string(i), {r, u1, -u0}});
    k.cells.push_back({"bottom" + std::to_string(i), {-r, d0, -d1}});
  }
  return k;
}

TriangleMesh bumpy_sphere(int level) {
  TriangleMesh m = test::to_mesh(test::icosphere(level));
  for (size_t v = 0; v < m.vertex_count(); ++v) {
    const double x = m.positions[3 * v], y = m.positions[3 * v + 1], z = m.positions[3 * v + 2];
    const double s = 1.0 + 0.08 * std::sin(3 * x + 1) * std::cos(2 * y) + 0.05 * z * z;
    for (int k = 0; k < 3; ++k)
      m.positions[3 * v + k] = static_cast<float>(m.positions[3 * v + k] * s);
  }
  return m;
}

std::vector<SurfacePoint> octahedron_points(const TriangleMesh& m) {
  const double dirs[6][3] = {{1, 0.12, 0.05},   {-1, 0.07, -0.1}, {0.1, 1, 0.04},
                             {-0.06, -1, 0.11}, {0.09, 0.13, 1},  {0.05, -0.08, -1}};
  std::vector<SurfacePoint> pts;
  for (const auto& d : dirs)
    pts.push_back(test::radial_point(m, Eigen::Vector3d(d[0], d[1], d[2])));
  return pts;
}

TEST(MatchStretching, RigidMotionsScalingAndSwappingLeaveItUnchanged) {
  const correspond::CellComplex k = octahedron_complex();
  const TriangleMesh a = bumpy_sphere(3);
  Eigen::Matrix3d stretch = Eigen::Vector3d(1.3, 1.0, 0.75).asDiagonal();
  const TriangleMesh b = transformed(a, stretch, Eigen::Vector3d::Zero());
  // The same surface points (face, barycentrics) on both: phi_h maps them onto each other.
  const std::vector<SurfacePoint> pts = octahedron_points(a);
  Side m(a, k, pts), mt(b, k, pts);
  const double f = functional(m, mt);
  EXPECT_GT(f, 1e-3);
  // Swapping M and M~: exactly the same sum.
  EXPECT_DOUBLE_EQ(functional(mt, m), f);
  // Rigid motion and scale of each side separately.
  const Eigen::Matrix3d r1 =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Matrix3d r2 =
      Eigen::AngleAxisd(-2.1, Eigen::Vector3d(-1, 0.5, 0.2).normalized()).toRotationMatrix();
  Side m2(transformed(a, 2.7 * r1, Eigen::Vector3d(5, -3, 1)), k, pts);
  Side mt2(transformed(b, 0.4 * r2, Eigen::Vector3d(-1, 8, 2)), k, pts);
  // Float vertex positions: the transformed meshes differ from the originals by ~1e-7.
  EXPECT_NEAR(functional(m2, mt2), f, 1e-5 * f);
  EXPECT_NEAR(functional(m2, mt), f, 1e-5 * f);
}

TEST(MatchStretching, IsZeroForAnIsometryAndPositiveOtherwise) {
  // A plane grid folded by 90 degrees along the mesh line x = 0.5: an exact isometry.
  const correspond::CellComplex k = test::fan_complex(true);
  const uint32_t n = 10;
  const TriangleMesh plane = test::plane_grid(1.0, 1.0, n, n);
  TriangleMesh folded = plane;
  for (size_t v = 0; v < folded.vertex_count(); ++v) {
    const double x = folded.positions[3 * v];
    if (x > 0.5) {
      folded.positions[3 * v] = 0.5f;
      folded.positions[3 * v + 2] = static_cast<float>(x - 0.5);
    }
  }
  std::vector<SurfacePoint> pts = corners(n);
  pts.push_back(test::plane_point(plane, 0.71, 0.33));  // P beyond the fold: PA, PD cross it
  Side m(plane, k, pts), mt(folded, k, pts);
  EXPECT_NEAR(mt.emb.edges[4].length, std::hypot(0.71, 0.33), 1e-6);
  EXPECT_LT(functional(m, mt), 1e-10);
  // P~ elsewhere: not an isometry any more.
  std::vector<SurfacePoint> moved = pts;
  moved[4] = test::plane_point(plane, 0.55, 0.40);
  Side mt_moved(folded, k, moved);
  EXPECT_GT(functional(m, mt_moved), 1e-3);
}

// Central difference of g(t) = F_h after moving `vertex` of `side` to exp_p(t v).
double directional_fd(Side& side, uint32_t vertex, const Eigen::Vector3d& v, double h,
                      const std::function<double()>& value) {
  const SurfacePoint p0 = side.emb.points[vertex];
  double f[2];
  for (int s = 0; s < 2; ++s) {
    geodesic::StraightestResult walk;
    Diagnostics diag;
    const Eigen::Vector3d dir = s == 0 ? v : Eigen::Vector3d(-v);
    EXPECT_EQ(geodesic::straightest_geodesic(side.geo, p0, dir, h * v.norm(),
                                             Eigen::Vector3d::Zero(), &walk, nullptr, diag),
              Status::kOk)
        << diag.message();
    side.move(vertex, walk.end);
    f[s] = value();
  }
  side.move(vertex, p0);
  return (f[0] - f[1]) / (2 * h);
}

// Two tangent directions in the plane of face f.
std::array<Eigen::Vector3d, 2> face_directions(const geodesic::GeodesicMesh& g, uint32_t f) {
  const Eigen::Vector3d p0 = g.position(g.corner_vertex(f, 0));
  const Eigen::Vector3d e1 = (g.position(g.corner_vertex(f, 1)) - p0).normalized();
  const Eigen::Vector3d n = e1.cross(g.position(g.corner_vertex(f, 2)) - p0).normalized();
  const Eigen::Vector3d e2 = n.cross(e1);
  return {0.8 * e1 + 0.6 * e2, -0.28 * e1 + 0.96 * e2};
}

TEST(MatchStretching, PlanarGradientMatchesFiniteDifferencesAlongExpMapCurves) {
  const correspond::CellComplex k = test::fan_complex(true);
  const uint32_t n = 8;
  const TriangleMesh plane = test::plane_grid(1.0, 1.0, n, n);
  Eigen::Matrix3d affine;
  affine << 1.6, 0.3, 0, 0, 0.9, 0, 0, 0, 1;
  std::vector<SurfacePoint> pts = corners(n), pts_t = corners(n);
  pts.push_back(test::plane_point(plane, 0.37, 0.61));
  pts_t.push_back(test::plane_point(plane, 0.52, 0.44));  // not the affine image: F_h > 0
  Side m(plane, k, pts), mt(transformed(plane, affine, Eigen::Vector3d::Zero()), k, pts_t);
  const StretchingWeights w{0.7, 1.3};
  for (int which = 0; which < 2; ++which) {
    Side& self = which == 0 ? m : mt;
    Side& other = which == 0 ? mt : m;
    auto value = [&] { return functional(self, other, w); };
    GradientOptions options;
    std::vector<double> kappa;
    Diagnostics diag;
    ASSERT_EQ(interior_gauss_curvature(self.geo, &kappa, diag), Status::kOk);
    for (double x : kappa) ASSERT_LT(std::abs(x), 1e-12);  // a plane: the Jacobi sigma is L / 2
    options.kappa = kappa;
    VertexGradient g;
    ASSERT_EQ(vertex_gradient(self.side(), other.side(), 4, w, options, &g, diag), Status::kOk)
        << diag.message();
    EXPECT_GT(g.length_part.norm(), 1e-3);
    EXPECT_GT(g.area_part.norm(), 1e-3);
    for (const Eigen::Vector3d& v : face_directions(self.geo, g.face)) {
      const double fd = directional_fd(self, 4, v, 1e-5, value);
      EXPECT_NEAR(g.gradient.dot(v), fd, 1e-6 + 1e-5 * std::abs(fd)) << which;
    }
  }
}

// On a curved mesh: the length gradient (eq. 3.12) and, with sigma = L / 2 (the polyhedral
// strip is flat), the area gradient are the exact derivatives of the discrete quantities.
TEST(MatchStretching, CurvedGradientMatchesFiniteDifferencesAlongExpMapCurves) {
  const correspond::CellComplex k = octahedron_complex();
  const TriangleMesh a = bumpy_sphere(3);
  const TriangleMesh b =
      transformed(a, Eigen::Vector3d(1.3, 1.0, 0.75).asDiagonal(), Eigen::Vector3d::Zero());
  const std::vector<SurfacePoint> pts = octahedron_points(a);
  std::vector<SurfacePoint> pts_t = pts;
  pts_t[4] = test::radial_point(b, Eigen::Vector3d(0.3, -0.2, 1));
  Side m(a, k, pts), mt(b, k, pts_t);
  const StretchingWeights w{1.0, 0.8};
  GradientOptions options;
  options.sigma = AreaSigma::kFlat;
  for (uint32_t vertex : {4u, 0u}) {
    for (int which = 0; which < 2; ++which) {
      Side& self = which == 0 ? m : mt;
      Side& other = which == 0 ? mt : m;
      auto value = [&] { return functional(self, other, w); };
      VertexGradient g;
      Diagnostics diag;
      ASSERT_EQ(vertex_gradient(self.side(), other.side(), vertex, w, options, &g, diag),
                Status::kOk)
          << diag.message();
      for (const Eigen::Vector3d& v : face_directions(self.geo, g.face)) {
        const double fd = directional_fd(self, vertex, v, 1e-6, value);
        EXPECT_NEAR(g.gradient.dot(v), fd, 1e-6 + 1e-4 * std::abs(fd)) << vertex << " " << which;
      }
    }
  }
}

// The point at distance t from mesh vertex v along unit u inside face f (the exp map from the
// cone apex, before the walk leaves f).
SurfacePoint from_vertex(const geodesic::GeodesicMesh& g, uint32_t v, uint32_t f,
                         const Eigen::Vector3d& u, double t) {
  const int c = g.corner_of(f, v);
  const Eigen::Vector3d o = g.position(v);
  const Eigen::Vector3d a = g.position(g.corner_vertex(f, (c + 1) % 3)) - o;
  const Eigen::Vector3d b = g.position(g.corner_vertex(f, (c + 2) % 3)) - o;
  Eigen::Matrix<double, 3, 2> basis;
  basis << a, b;
  const Eigen::Vector2d s = basis.colPivHouseholderQr().solve(t * u);
  double bary[3];
  bary[c] = 1.0 - s[0] - s[1];
  bary[(c + 1) % 3] = s[0];
  bary[(c + 2) % 3] = s[1];
  return SurfacePoint::in_face(f, bary[0], bary[1], bary[2]);
}

// One-sided derivative of F_h along exp_v(t u) at t = 0, second order (Richardson).
double one_sided_fd(Side& side, uint32_t vertex, uint32_t f, const Eigen::Vector3d& u, double h,
                    const std::function<double()>& value) {
  const SurfacePoint p0 = side.emb.points[vertex];
  const double f0 = value();
  side.move(vertex, from_vertex(side.geo, p0.index, f, u, h));
  const double f1 = value();
  side.move(vertex, from_vertex(side.geo, p0.index, f, u, h / 2));
  const double f2 = value();
  side.move(vertex, p0);
  return (4 * (f2 - f0) - (f1 - f0)) / h;
}

// Unit directions inside the corner of face f at mesh vertex v (at 1/5, 1/2, 4/5 of its angle).
std::vector<Eigen::Vector3d> corner_directions(const geodesic::GeodesicMesh& g, uint32_t v,
                                               uint32_t f) {
  const int c = g.corner_of(f, v);
  const Eigen::Vector3d o = g.position(v);
  const Eigen::Vector3d a = (g.position(g.corner_vertex(f, (c + 1) % 3)) - o).normalized();
  const Eigen::Vector3d b = (g.position(g.corner_vertex(f, (c + 2) % 3)) - o).normalized();
  const Eigen::Vector3d e2 = (b - b.dot(a) * a).normalized();
  const double angle = std::acos(std::clamp(a.dot(b), -1.0, 1.0));
  std::vector<Eigen::Vector3d> out;
  for (double s : {0.2, 0.5, 0.8})
    out.push_back(std::cos(s * angle) * a + std::sin(s * angle) * e2);
  return out;
}

// A complex vertex on a mesh vertex (a landmark): in every corner of the cone, the gradient for
// that corner is the one-sided derivative along exp-map curves leaving the vertex into it. On a
// plane all corners see the same vector; on a curved mesh (flat sigma: exact for the polyhedral
// areas) the check is against finite differences.
TEST(MatchStretching, MeshVertexGradientMatchesOneSidedDifferencesInEveryCorner) {
  const StretchingWeights w{0.7, 1.3};
  {
    const correspond::CellComplex k = test::fan_complex(true);
    const uint32_t n = 8;
    const TriangleMesh plane = test::plane_grid(1.0, 1.0, n, n);
    Eigen::Matrix3d affine;
    affine << 1.6, 0.3, 0, 0, 0.9, 0, 0, 0, 1;
    std::vector<SurfacePoint> pts = corners(n), pts_t = corners(n);
    pts.push_back(SurfacePoint::vertex(5 * (n + 1) + 3));  // (0.375, 0.625), a mesh vertex
    pts_t.push_back(test::plane_point(plane, 0.52, 0.44));
    Side m(plane, k, pts), mt(transformed(plane, affine, Eigen::Vector3d::Zero()), k, pts_t);
    auto value = [&] { return functional(m, mt, w); };
    GradientOptions options;
    std::vector<double> kappa;
    Diagnostics diag;
    ASSERT_EQ(interior_gauss_curvature(m.geo, &kappa, diag), Status::kOk);
    options.kappa = kappa;
    VertexGradient best;
    ASSERT_EQ(vertex_gradient(m.side(), mt.side(), 4, w, options, &best, diag), Status::kOk)
        << diag.message();
    EXPECT_NEAR(best.slope, -best.gradient.norm(), 1e-12);  // a flat cone: -grad is in a corner
    EXPECT_GT(best.gradient.norm(), 1e-3);
    const uint32_t v = pts[4].index;
    for (uint32_t f : m.geo.vertex_faces(v)) {
      options.vertex_face = f;
      VertexGradient g;
      ASSERT_EQ(vertex_gradient(m.side(), mt.side(), 4, w, options, &g, diag), Status::kOk);
      EXPECT_EQ(g.face, f);
      EXPECT_LT((g.gradient - best.gradient).norm(), 1e-9 * best.gradient.norm());
      for (const Eigen::Vector3d& u : corner_directions(m.geo, v, f)) {
        const double fd = one_sided_fd(m, 4, f, u, 1e-5, value);
        EXPECT_NEAR(g.gradient.dot(u), fd, 1e-6 + 1e-5 * std::abs(fd)) << f;
      }
    }
  }
  {
    const correspond::CellComplex k = octahedron_complex();
    const TriangleMesh a = bumpy_sphere(3);
    const TriangleMesh b =
        transformed(a, Eigen::Vector3d(1.3, 1.0, 0.75).asDiagonal(), Eigen::Vector3d::Zero());
    std::vector<SurfacePoint> pts = octahedron_points(a);
    std::vector<SurfacePoint> pts_t = pts;
    pts_t[4] = test::radial_point(b, Eigen::Vector3d(0.3, -0.2, 1));
    // Vertex 4 on M: the mesh vertex nearest its point.
    geodesic::GeodesicMesh geo;
    Diagnostics diag;
    ASSERT_EQ(geo.build(a.view(), diag), Status::kOk);
    const Eigen::Vector3d target = geodesic::point_position(geo, pts[4]);
    uint32_t nearest = 0;
    for (uint32_t v = 1; v < geo.vertex_count(); ++v) {
      if ((geo.position(v) - target).norm() < (geo.position(nearest) - target).norm()) nearest = v;
    }
    pts[4] = SurfacePoint::vertex(nearest);
    ASSERT_LT(geo.angle_sum(nearest), 2 * std::numbers::pi);  // a convex cone apex
    Side m(a, k, pts), mt(b, k, pts_t);
    auto value = [&] { return functional(m, mt, w); };
    GradientOptions options;
    options.sigma = AreaSigma::kFlat;
    size_t checked = 0;
    for (uint32_t f : m.geo.vertex_faces(nearest)) {
      options.vertex_face = f;
      VertexGradient g;
      ASSERT_EQ(vertex_gradient(m.side(), mt.side(), 4, w, options, &g, diag), Status::kOk)
          << diag.message();
      for (const Eigen::Vector3d& u : corner_directions(m.geo, nearest, f)) {
        options.vertex_direction = u;  // the linear form round u (a cone: exact there)
        ASSERT_EQ(vertex_gradient(m.side(), mt.side(), 4, w, options, &g, diag), Status::kOk);
        const double fd = one_sided_fd(m, 4, f, u, 1e-6, value);
        EXPECT_NEAR(g.gradient.dot(u), fd, 1e-6 + 1e-4 * std::abs(fd)) << f;
        ++checked;
      }
    }
    EXPECT_GE(checked, 9u);
  }
}

// Spherical excess of the triangle a b c of unit vectors (the area on the unit sphere).
double spherical_area(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                      const Eigen::Vector3d& c) {
  return 2 * std::atan2(std::abs(a.dot(b.cross(c))), 1 + a.dot(b) + b.dot(c) + c.dot(a));
}

// The Jacobi sigma (App. C) with the point-wise Gauss curvature (App. B) gives the area gradient
// of the smooth surface: on a fine sphere it matches the derivative of the spherical triangle's
// area (an analytic oracle), where sigma = L / 2 (the discrete strip) is off by ~25 %.
TEST(MatchStretching, JacobiAreaGradientMatchesTheSmoothSphere) {
  const correspond::CellComplex k = octahedron_complex();
  const TriangleMesh sphere = test::to_mesh(test::icosphere(5));
  const std::vector<SurfacePoint> pts = octahedron_points(sphere);
  Side m(sphere, k, pts), mt(sphere, k, pts);
  std::vector<double> kappa;
  Diagnostics diag;
  ASSERT_EQ(geodesic::gauss_curvature(m.geo, geodesic::MassMatrix::kConsistent, &kappa, diag),
            Status::kOk);
  GradientOptions options;
  options.kappa = kappa;
  const uint32_t vertex = 4, cell = 0;  // +z, cell top0 = (+x, +y, +z)
  VertexGradient jacobi, flat;
  ASSERT_EQ(area_gradient(m.emb, vertex, cell, options, &jacobi, diag), Status::kOk)
      << diag.message();
  options.sigma = AreaSigma::kFlat;
  ASSERT_EQ(area_gradient(m.emb, vertex, cell, options, &flat, diag), Status::kOk);
  auto unit = [&](const SurfacePoint& p) {
    return geodesic::point_position(m.geo, p).normalized();
  };
  const Eigen::Vector3d px = unit(pts[0]), py = unit(pts[2]);
  // The smooth gradient from central differences along two orthonormal directions of the face.
  const geodesic::GeodesicMesh& g = m.geo;
  const uint32_t f = jacobi.face;
  const Eigen::Vector3d p0 = g.position(g.corner_vertex(f, 0));
  const Eigen::Vector3d e1 = (g.position(g.corner_vertex(f, 1)) - p0).normalized();
  const Eigen::Vector3d n = e1.cross(g.position(g.corner_vertex(f, 2)) - p0).normalized();
  const Eigen::Vector3d e2 = n.cross(e1);
  Eigen::Vector3d smooth = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& v : {e1, e2}) {
    const double h = 1e-4;
    double area[2];
    for (int s = 0; s < 2; ++s) {
      geodesic::StraightestResult walk;
      ASSERT_EQ(geodesic::straightest_geodesic(m.geo, pts[vertex], s == 0 ? v : Eigen::Vector3d(-v),
                                               h, Eigen::Vector3d::Zero(), &walk, nullptr, diag),
                Status::kOk);
      area[s] = spherical_area(px, py, walk.end_position.normalized());
    }
    smooth += (area[0] - area[1]) / (2 * h) * v;
  }
  EXPECT_GT(smooth.norm(), 0.5);
  EXPECT_LT((jacobi.area_part - smooth).norm(), 0.03 * smooth.norm());
  EXPECT_GT((flat.area_part - smooth).norm(), 0.1 * smooth.norm());
}

TEST(MatchStretching, RejectsMismatchedSidesBoundaryVerticesAndForeignCorners) {
  const correspond::CellComplex k = test::fan_complex(true);
  const uint32_t n = 6;
  const TriangleMesh plane = test::plane_grid(1.0, 1.0, n, n);
  std::vector<SurfacePoint> pts = corners(n);
  pts.push_back(SurfacePoint::vertex(3 * (n + 1) + 3));
  Side m(plane, k, pts);
  VertexGradient g;
  Diagnostics diag;
  EXPECT_EQ(vertex_gradient(m.side(), m.side(), 4, {}, {}, &g, diag), Status::kOk)
      << diag.message();
  GradientOptions not_incident;
  not_incident.vertex_face = 0;  // a corner face, not incident to P's mesh vertex
  EXPECT_EQ(vertex_gradient(m.side(), m.side(), 4, {}, not_incident, &g, diag),
            Status::kInvalidArgument);
  EXPECT_EQ(vertex_gradient(m.side(), m.side(), 0, {}, {}, &g, diag), Status::kUnsupported);
  CellAreas fewer = m.areas;
  fewer.cell_area.pop_back();
  StretchingValue value;
  EXPECT_EQ(stretching_functional(m.side(), {&m.emb, &fewer}, {}, &value, diag),
            Status::kInvalidArgument);
}

}  // namespace
}  // namespace ssm::match
