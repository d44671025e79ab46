// Straightest geodesics (Alg. 3.2): straight lines on a plane, great circles on a sphere, equal
// angles through a cone vertex (checked by the cone's mirror symmetry), boundary stops, parallel
// transport.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "geodesic/geodesic_test_support.h"
#include "geodesic/straightest.h"
#include "mesh/mesh_test_support.h"
#include "support/alloc_counter.h"

namespace ssm {
namespace {

using geodesic::GeodesicMesh;
using geodesic::StraightestResult;
using geodesic::SurfaceCurve;
using geodesic::SurfacePoint;

TEST(GeodesicStraightest, PlaneGivesStraightLinesAndStopsAtTheBoundary) {
  GeodesicMesh mesh;
  Diagnostics diag;
  ASSERT_EQ(mesh.build(test::make_grid(10).view(), diag), Status::kOk);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> angle(0.0, 2 * std::numbers::pi);
  SurfaceCurve curve;
  for (int i = 0; i < 100; ++i) {
    const SurfacePoint start = test::random_point(mesh, rng);
    const Eigen::Vector3d p0 = geodesic::point_position(mesh, start);
    const double a = angle(rng);
    const Eigen::Vector3d d(std::cos(a), std::sin(a), 0.0);
    const Eigen::Vector3d transport(-std::sin(a + 0.3), std::cos(a + 0.3), 0.0);
    StraightestResult r;
    ASSERT_EQ(geodesic::straightest_geodesic(mesh, start, d, 0.1, transport, &r, &curve, diag),
              Status::kOk)
        << diag.message();
    if (!r.hit_boundary) {
      EXPECT_NEAR(r.travelled, 0.1, 1e-12);
      EXPECT_LT((r.end_position - (p0 + 0.1 * d)).norm(), 1e-9);
    }
    // Long walks stop at the square's boundary, on the straight line.
    ASSERT_EQ(geodesic::straightest_geodesic(mesh, start, d, 5.0, transport, &r, &curve, diag),
              Status::kOk);
    EXPECT_TRUE(r.hit_boundary);
    EXPECT_LT(r.travelled, 5.0);
    EXPECT_LT((r.end_position - (p0 + r.travelled * d)).norm(), 1e-9);
    const Eigen::Vector3d e = r.end_position;
    const double to_side = std::min({e.x(), e.y(), 1.0 - e.x(), 1.0 - e.y()});
    EXPECT_LT(std::abs(to_side), 1e-9);
    // On a plane parallel transport keeps the vector.
    EXPECT_LT((r.transported - transport).norm(), 1e-9);
    EXPECT_LT((r.end_direction - d).norm(), 1e-9);
    for (const SurfacePoint& p : curve.points) {
      EXPECT_LT((geodesic::point_position(mesh, p) - p0).cross(d).norm(), 1e-9);
    }
  }
}

// Closest approach to the start over the second half of a 2 pi r walk, for `walks` random starts
// and directions (sorted). The inscribed polyhedron's great circles are a little shorter than
// 2 pi r, so the walk passes the start shortly before its end.
std::vector<double> sphere_return_misses(int level, double r, int walks) {
  GeodesicMesh mesh;
  Diagnostics diag;
  EXPECT_EQ(mesh.build(test::to_triangle_mesh(test::icosphere(level, r)).view(), diag),
            Status::kOk);
  std::mt19937 rng(9);
  std::vector<double> misses;
  SurfaceCurve curve;
  for (int i = 0; i < walks; ++i) {
    const SurfacePoint start = test::random_point(mesh, rng, false);
    const Eigen::Vector3d p0 = geodesic::point_position(mesh, start);
    const Eigen::Vector3d n = p0.normalized();
    const Eigen::Vector3d d = n.cross(Eigen::Vector3d(0.3, 0.8, 0.5)).normalized();
    StraightestResult result;
    EXPECT_EQ(geodesic::straightest_geodesic(mesh, start, d, 2 * std::numbers::pi * r, n.cross(d),
                                             &result, &curve, diag),
              Status::kOk)
        << diag.message();
    EXPECT_FALSE(result.hit_boundary);
    double closest = (result.end_position - p0).norm();
    for (size_t k = curve.points.size() / 2; k + 1 < curve.points.size(); ++k) {
      const Eigen::Vector3d a = geodesic::point_position(mesh, curve.points[k]);
      const Eigen::Vector3d b = geodesic::point_position(mesh, curve.points[k + 1]);
      const double t =
          std::clamp((p0 - a).dot(b - a) / std::max((b - a).squaredNorm(), 1e-300), 0.0, 1.0);
      closest = std::min(closest, (a + t * (b - a) - p0).norm());
    }
    misses.push_back(closest / r);
  }
  std::sort(misses.begin(), misses.end());
  std::printf("icosphere level %d: return miss / r: median %.3g, worst %.3g over %d walks\n", level,
              misses[misses.size() / 2], misses.back(), walks);
  return misses;
}

TEST(GeodesicStraightest, SphereWalkReturnsAfterOneGreatCircle) {
  // Straightest geodesics on the inscribed polyhedron drift sideways from the great circle by a
  // discretisation error that shrinks with refinement. Measured (20 walks each): level 7 (328k
  // faces) worst 2.1e-3 r, median 2.3e-4 r; level 8 (1.3M faces) worst 5.2e-4 r, median 6.9e-5 r.
  // The 1e-3 r goal of the issue is asserted for every walk at level 8. The sanitizer build runs
  // levels 6 and 7 (the level-8 mesh takes too long there) and checks the median and the trend.
#if defined(__SANITIZE_ADDRESS__)
  const int coarse_level = 6;
  const int fine_level = 7;
#else
  const int coarse_level = 7;
  const int fine_level = 8;
#endif
  const std::vector<double> coarse = sphere_return_misses(coarse_level, 2.0, 20);
  const std::vector<double> fine = sphere_return_misses(fine_level, 2.0, 20);
  EXPECT_LT(coarse[coarse.size() / 2], 1e-3);
  EXPECT_LT(fine[fine.size() / 2], 1e-3);
  EXPECT_LT(fine.back(), 0.6 * coarse.back());
#if !defined(__SANITIZE_ADDRESS__)
  EXPECT_LT(fine.back(), 1e-3);
#endif
}

// From a mesh vertex of a curved mesh, a direction given in one face's plane inside its corner
// may also project into a neighbouring corner: the walk must start in the face whose plane holds
// it (its first segment lies in that face).
TEST(GeodesicStraightest, FromAVertexStartsInTheCornerWhosePlaneHoldsTheDirection) {
  GeodesicMesh mesh;
  Diagnostics diag;
  ASSERT_EQ(mesh.build(test::noisy_sphere(2, 0.3, 5).view(), diag), Status::kOk);
  size_t walks = 0;
  for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
    for (uint32_t f : mesh.vertex_faces(v)) {
      const int c = mesh.corner_of(f, v);
      const Eigen::Vector3d o = mesh.position(v);
      const Eigen::Vector3d a = (mesh.position(mesh.corner_vertex(f, (c + 1) % 3)) - o);
      const Eigen::Vector3d b = (mesh.position(mesh.corner_vertex(f, (c + 2) % 3)) - o);
      for (double s : {0.002, 0.05, 0.5, 0.95, 0.998}) {
        const Eigen::Vector3d dir = (1 - s) * a.normalized() + s * b.normalized();
        geodesic::StraightestResult walk;
        geodesic::SurfaceCurve curve;
        ASSERT_EQ(
            geodesic::straightest_geodesic(mesh, SurfacePoint::vertex(v), dir, 0.01 * a.norm(),
                                           Eigen::Vector3d::Zero(), &walk, &curve, diag),
            Status::kOk);
        ASSERT_FALSE(curve.segment_faces.empty());
        EXPECT_EQ(curve.segment_faces[0], f) << v << " " << s;
        ++walks;
      }
    }
  }
  EXPECT_GT(walks, 100u);
}

TEST(GeodesicStraightest, ConeVertexSplitsTheAngleEvenly) {
  // Cone: apex 0 over a regular 12-gon (open at the rim). Start on the mirror line of face 0,
  // aim at the apex: equal angles on both sides send the walk down the mirror line of the
  // opposite face, to the midpoint of its rim edge.
  const int n = 12;
  const double height = 0.7;
  TriangleMesh cone;
  cone.positions = {0.0f, 0.0f, static_cast<float>(height)};
  for (int i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * i / n;
    cone.positions.insert(cone.positions.end(),
                          {static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)), 0.0f});
  }
  for (int i = 0; i < n; ++i) {
    cone.triangles.insert(cone.triangles.end(), {0u, static_cast<uint32_t>(1 + i),
                                                 static_cast<uint32_t>(1 + (i + 1) % n)});
  }
  GeodesicMesh mesh;
  Diagnostics diag;
  ASSERT_EQ(mesh.build(cone.view(), diag), Status::kOk);
  ASSERT_FALSE(mesh.is_boundary_vertex(0));
  ASSERT_LT(mesh.angle_sum(0), 2 * std::numbers::pi);  // a spherical (cone) vertex
  const SurfacePoint start = SurfacePoint::in_face(0, 0.2, 0.4, 0.4);
  const Eigen::Vector3d p0 = geodesic::point_position(mesh, start);
  const Eigen::Vector3d d = mesh.position(0) - p0;
  StraightestResult result;
  SurfaceCurve curve;
  ASSERT_EQ(geodesic::straightest_geodesic(mesh, start, d, 10.0, Eigen::Vector3d::Zero(), &result,
                                           &curve, diag),
            Status::kOk)
      << diag.message();
  EXPECT_TRUE(result.hit_boundary);
  EXPECT_EQ(result.vertices_crossed, 1u);
  const Eigen::Vector3d rim_mid =
      0.5 * (mesh.position(1 + n / 2) + mesh.position(1 + (n / 2 + 1) % n));
  EXPECT_LT((result.end_position - rim_mid).norm(), 1e-9);
  EXPECT_NEAR(result.last_vertex_left_angle, result.last_vertex_right_angle, 1e-12);
  // Starting at the apex: every direction leaves into the face that contains it.
  ASSERT_EQ(
      geodesic::straightest_geodesic(mesh, SurfacePoint::vertex(0), rim_mid - mesh.position(0),
                                     10.0, Eigen::Vector3d::Zero(), &result, nullptr, diag),
      Status::kOk);
  EXPECT_TRUE(result.hit_boundary);
  EXPECT_LT((result.end_position - rim_mid).norm(), 1e-9);
}

TEST(GeodesicStraightest, RejectsBadInputAndDoesNotAllocate) {
  GeodesicMesh mesh;
  Diagnostics diag;
  ASSERT_EQ(mesh.build(test::to_triangle_mesh(test::icosphere(3)).view(), diag), Status::kOk);
  StraightestResult r;
  const SurfacePoint p = SurfacePoint::in_face(3, 0.3, 0.3, 0.4);
  EXPECT_EQ(geodesic::straightest_geodesic(mesh, p, Eigen::Vector3d(std::nan(""), 0, 0), 1.0,
                                           Eigen::Vector3d::Zero(), &r, nullptr, diag),
            Status::kNonFinite);
  EXPECT_EQ(geodesic::straightest_geodesic(mesh, p, Eigen::Vector3d(1, 0, 0), -1.0,
                                           Eigen::Vector3d::Zero(), &r, nullptr, diag),
            Status::kInvalidArgument);
  const Eigen::Vector3d normal = geodesic::point_position(mesh, p).normalized();
  EXPECT_EQ(geodesic::straightest_geodesic(mesh, p, normal * 0.0, 1.0, Eigen::Vector3d::Zero(), &r,
                                           nullptr, diag),
            Status::kInvalidArgument);
  test::AllocationCounter counter;
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(geodesic::straightest_geodesic(mesh, p, normal.cross(Eigen::Vector3d(0, 0, 1)),
                                             3.0 + i, Eigen::Vector3d(1, 0, 0), &r, nullptr, diag),
              Status::kOk);
  }
  EXPECT_EQ(counter.allocations(), 0u);
}

}  // namespace
}  // namespace ssm
