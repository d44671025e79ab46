// Gauss curvature (App. B) against Gauss-Bonnet and the sphere; the area-gradient magnitude
// (App. C) against its closed forms for kappa = 0 and kappa = 1.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "geodesic/area_gradient.h"
#include "geodesic/gauss_curvature.h"
#include "geodesic/geodesic_test_support.h"
#include "geodesic/shortest_path.h"
#include "mesh/mesh_io.h"
#include "mesh/mesh_test_support.h"
#include "support/alloc_counter.h"

namespace ssm {
namespace {

using geodesic::GeodesicMesh;
using geodesic::MassMatrix;

double sum(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return s;
}

void expect_gauss_bonnet(const TriangleMesh& triangle_mesh, int euler, const char* name) {
  SCOPED_TRACE(name);
  GeodesicMesh mesh;
  Diagnostics diag;
  ASSERT_EQ(mesh.build(triangle_mesh.view(), diag), Status::kOk) << diag.message();
  std::vector<double> k(mesh.vertex_count());
  ASSERT_EQ(geodesic::angle_defects(mesh, k, diag), Status::kOk);
  EXPECT_NEAR(sum(k), 2 * std::numbers::pi * euler, 1e-9);
  // 1^T M kappa = sum K for both mass matrices.
  for (MassMatrix mass : {MassMatrix::kConsistent, MassMatrix::kLumped}) {
    std::vector<double> kappa;
    ASSERT_EQ(geodesic::gauss_curvature(mesh, mass, &kappa, diag), Status::kOk) << diag.message();
    double integral = 0.0;
    if (mass == MassMatrix::kLumped) {
      const std::vector<double> m = geodesic::lumped_mass(mesh);
      for (size_t v = 0; v < m.size(); ++v) integral += m[v] * kappa[v];
    } else {
      const Eigen::SparseMatrix<double> m = geodesic::consistent_mass_matrix(mesh);
      const Eigen::Map<const Eigen::VectorXd> x(kappa.data(),
                                                static_cast<Eigen::Index>(kappa.size()));
      integral = (m * x).sum();
    }
    EXPECT_NEAR(integral, 2 * std::numbers::pi * euler, 1e-8);
  }
}

TEST(GeodesicCurvature, GaussBonnetOnClosedAndBoundedMeshes) {
  expect_gauss_bonnet(test::to_triangle_mesh(test::icosphere(3)), 2, "icosphere");
  expect_gauss_bonnet(test::noisy_sphere(3, 0.05, 3), 2, "noisy sphere");
  expect_gauss_bonnet(test::to_triangle_mesh(test::torus(2.0, 0.7, 40, 20)), 0, "torus");
  expect_gauss_bonnet(test::make_grid(6), 1, "grid (disc)");
  for (auto [name, euler] : {std::pair<const char*, int>{"femur.off", -2}, {"head.off", -1}}) {
    TriangleMesh mesh;
    Diagnostics diag;
    const std::string path = test::cgal_mesh(name);
    ASSERT_EQ(read_mesh(path.c_str(), &mesh, diag), Status::kOk) << diag.message();
    expect_gauss_bonnet(mesh, euler, name);
  }
}

TEST(GeodesicCurvature, SphereOfRadiusTwoHasKappaOneQuarter) {
  GeodesicMesh mesh;
  Diagnostics diag;
  ASSERT_EQ(mesh.build(test::to_triangle_mesh(test::icosphere(4, 2.0)).view(), diag), Status::kOk);
  for (MassMatrix mass : {MassMatrix::kConsistent, MassMatrix::kLumped}) {
    std::vector<double> kappa;
    ASSERT_EQ(geodesic::gauss_curvature(mesh, mass, &kappa, diag), Status::kOk);
    // Point-wise values scatter round the 12 valence-5 vertices of the icosphere (angle defects
    // are not uniform there; the consistent solve scatters more than the lumped one), so the
    // check is on the median deviation and the mean.
    std::vector<double> deviation;
    for (double x : kappa) deviation.push_back(std::abs(x - 0.25));
    std::nth_element(deviation.begin(), deviation.begin() + static_cast<long>(deviation.size() / 2),
                     deviation.end());
    EXPECT_LT(deviation[deviation.size() / 2], 0.25 * 0.05);
    EXPECT_NEAR(sum(kappa) / static_cast<double>(kappa.size()), 0.25, 0.25 * 0.01);
  }
}

double sigma_for(double kappa_value, double length, size_t n) {
  std::vector<double> kappa(n + 1, kappa_value),
      scratch(geodesic::area_gradient_scratch_size(n + 1));
  double sigma = 0.0;
  Diagnostics diag;
  EXPECT_EQ(geodesic::area_gradient_magnitude(kappa, length, scratch, &sigma, diag), Status::kOk)
      << diag.message();
  return sigma;
}

TEST(GeodesicAreaGradient, FlatAndUnitCurvatureClosedForms) {
  for (double length : {0.3, 1.0, 7.5}) {
    for (size_t n : {2u, 10u, 1000u})
      EXPECT_NEAR(sigma_for(0.0, length, n), length / 2, 1e-12 * length);
  }
  for (double length : {0.5, 1.0, 2.0, 2.8, 4.0}) {
    const double exact = (1 - std::cos(length)) / std::sin(length);
    EXPECT_NEAR(sigma_for(1.0, length, 4000), exact, 1e-5 * std::abs(exact)) << length;
    // Second order: halving h quarters the error.
    const double e1 = std::abs(sigma_for(1.0, length, 200) - exact);
    const double e2 = std::abs(sigma_for(1.0, length, 400) - exact);
    EXPECT_NEAR(e1 / e2, 4.0, 0.2) << length;
  }
}

TEST(GeodesicAreaGradient, RejectsBadInputAndDoesNotAllocate) {
  std::vector<double> kappa(11, 1.0), scratch(geodesic::area_gradient_scratch_size(11));
  double sigma = 0.0;
  Diagnostics diag;
  std::vector<double> small(10);
  EXPECT_EQ(geodesic::area_gradient_magnitude(kappa, 1.0, small, &sigma, diag),
            Status::kBufferTooSmall);
  EXPECT_EQ(geodesic::area_gradient_magnitude(kappa, -1.0, scratch, &sigma, diag),
            Status::kInvalidArgument);
  EXPECT_EQ(geodesic::area_gradient_magnitude(std::span<const double>(kappa.data(), 2), 1.0,
                                              scratch, &sigma, diag),
            Status::kInvalidArgument);
  kappa[3] = std::nan("");
  EXPECT_EQ(geodesic::area_gradient_magnitude(kappa, 1.0, scratch, &sigma, diag),
            Status::kNonFinite);
  kappa[3] = 1.0;
  test::AllocationCounter counter;
  for (int i = 0; i < 100; ++i) {
    ASSERT_EQ(geodesic::area_gradient_magnitude(kappa, 1.0 + 0.01 * i, scratch, &sigma, diag),
              Status::kOk);
  }
  EXPECT_EQ(counter.allocations(), 0u);
}

TEST(GeodesicAreaGradient, AlongASphereGeodesic) {
  // Unit sphere: sampled mesh curvature along a mesh geodesic gives sigma near (1 - cos L)/sin L.
  GeodesicMesh mesh;
  Diagnostics diag;
  ASSERT_EQ(mesh.build(test::to_triangle_mesh(test::icosphere(4)).view(), diag), Status::kOk);
  std::vector<double> kappa;
  ASSERT_EQ(geodesic::gauss_curvature(mesh, MassMatrix::kConsistent, &kappa, diag), Status::kOk);
  geodesic::ShortestPath path;
  ASSERT_EQ(path.create(mesh, diag), Status::kOk);
  geodesic::SurfaceCurve curve;
  geodesic::ShortestPathReport report;
  ASSERT_EQ(path.run(geodesic::SurfacePoint::vertex(0), geodesic::SurfacePoint::vertex(1), &curve,
                     &report, diag),
            Status::kOk);
  std::vector<double> samples(401), scratch(geodesic::area_gradient_scratch_size(401));
  ASSERT_EQ(geodesic::sample_along_curve(mesh, curve, kappa, samples, diag), Status::kOk)
      << diag.message();
  double sigma = 0.0;
  ASSERT_EQ(geodesic::area_gradient_magnitude(samples, report.length, scratch, &sigma, diag),
            Status::kOk);
  const double exact = (1 - std::cos(report.length)) / std::sin(report.length);
  EXPECT_NEAR(sigma, exact, 0.03 * exact) << report.length;
}

}  // namespace
}  // namespace ssm
