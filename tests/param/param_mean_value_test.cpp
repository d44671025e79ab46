// Mean-value parameterization: linear precision, bijectivity on hard patches, boundary placement,
// topology checks and named errors.
#include <gtest/gtest.h>

#include <Eigen/SparseLU>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "param/param_test_support.h"
#include "param/multifrontal_lu.h"
#include "param/parameterization.h"

namespace ssm::param {
namespace {

using test::Patch;

struct Parameterized {
  std::vector<uint32_t> loop;
  std::vector<double> boundary_uv;
  std::vector<double> uv;
  ParameterizeReport report;
};

// boundary_loop -> place_boundary -> parameterize_mean_value, asserting success.
Parameterized parameterize(const Patch& patch, const std::vector<uint32_t>& corner_vertices,
                           BaseDomain domain) {
  Parameterized out;
  Diagnostics diag;
  EXPECT_EQ(boundary_loop(patch.view(), &out.loop, diag), Status::kOk) << diag.message();
  std::vector<uint32_t> corners;
  std::vector<double> fractions;
  if (!corner_vertices.empty()) {
    out.loop = test::rotate_loop(out.loop, corner_vertices[0]);
    test::corners_by_arc(patch, out.loop, corner_vertices, &corners, &fractions);
    EXPECT_EQ(corners.size(), corner_vertices.size());
  }
  EXPECT_EQ(
      place_boundary(patch.view(), out.loop, corners, fractions, domain, &out.boundary_uv, diag),
      Status::kOk)
      << diag.message();
  EXPECT_EQ(
      parameterize_mean_value(patch.view(), out.loop, out.boundary_uv, &out.uv, &out.report, diag),
      Status::kOk)
      << diag.message();
  return out;
}

void expect_bijective(const Patch& patch, const Parameterized& result) {
  ASSERT_EQ(result.uv.size(), 2 * patch.vertex_count());
  for (double x : result.uv) ASSERT_TRUE(std::isfinite(x));
  const OrientationCheck check = check_orientation(patch.view(), result.uv);
  EXPECT_EQ(check.flipped, 0u) << "min signed area " << check.min_signed_area;
  EXPECT_GT(check.min_signed_area, 0.0);
  EXPECT_LT(result.report.residual, 1e-10);
}

// A planar patch mapped with its boundary at its own xy: the largest |uv - xy| (mean-value
// weights have linear precision, so round-off), and the report.
double linear_precision_error(const Patch& flat, ParameterizeReport* report) {
  Diagnostics diag;
  std::vector<uint32_t> loop;
  EXPECT_EQ(boundary_loop(flat.view(), &loop, diag), Status::kOk) << diag.message();
  std::vector<double> boundary_uv;
  for (uint32_t v : loop)
    boundary_uv.insert(boundary_uv.end(), {flat.positions[3 * v], flat.positions[3 * v + 1]});
  std::vector<double> uv;
  EXPECT_EQ(parameterize_mean_value(flat.view(), loop, boundary_uv, &uv, report, diag), Status::kOk)
      << diag.message();
  if (uv.size() != 2 * flat.vertex_count()) return INFINITY;
  double worst = 0;
  for (size_t v = 0; v < flat.vertex_count(); ++v) {
    worst = std::max(worst, std::abs(uv[2 * v] - flat.positions[3 * v]));
    worst = std::max(worst, std::abs(uv[2 * v + 1] - flat.positions[3 * v + 1]));
  }
  return worst;
}

TEST(ParamMeanValue, PlanarDiscReproducesLinearFunctions) {
  // Mean-value weights have linear precision: with the boundary at its own xy, uv == xy.
  Patch flat = test::sphere_cap(4, 0.1);
  for (size_t v = 0; v < flat.vertex_count(); ++v) {
    // A non-trivial planar embedding: squash and shear the projected cap.
    const double x = flat.positions[3 * v], y = flat.positions[3 * v + 1];
    flat.positions[3 * v] = 2.0 * x + 0.7 * y * y;
    flat.positions[3 * v + 1] = 0.5 * y + 0.3 * x * x;
    flat.positions[3 * v + 2] = 0.0;
  }
  ParameterizeReport report;
  const double worst = linear_precision_error(flat, &report);
  EXPECT_GT(report.interior, 1000u);
  EXPECT_LT(worst, 1e-9);
}

TEST(ParamMeanValue, JitteredPlanarGridReproducesLinearFunctions) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.25, 0.25);
  const uint32_t n = 30;
  Patch flat = test::grid(n, n, [&](uint32_t i, uint32_t j, double* p) {
    const bool border = i == 0 || j == 0 || i == n || j == n;
    p[0] = i + (border ? 0 : jitter(rng));
    p[1] = j + (border ? 0 : jitter(rng));
    p[2] = 0;
  });
  Diagnostics diag;
  std::vector<uint32_t> loop;
  ASSERT_EQ(boundary_loop(flat.view(), &loop, diag), Status::kOk) << diag.message();
  std::vector<double> boundary_uv;
  for (uint32_t v : loop)
    boundary_uv.insert(boundary_uv.end(), {flat.positions[3 * v], flat.positions[3 * v + 1]});
  std::vector<double> uv;
  ASSERT_EQ(parameterize_mean_value(flat.view(), loop, boundary_uv, &uv, nullptr, diag),
            Status::kOk);
  for (size_t v = 0; v < flat.vertex_count(); ++v) {
    EXPECT_NEAR(uv[2 * v], flat.positions[3 * v], 1e-9);
    EXPECT_NEAR(uv[2 * v + 1], flat.positions[3 * v + 1], 1e-9);
  }
}

TEST(ParamMeanValue, CurvedPatchIsNotPlanarInUv) {
  // Guard against an oracle that cannot fail: on a curved cap, uv is not the projection xy.
  const Patch cap = test::sphere_cap(3, 0.0);
  const Parameterized result = parameterize(cap, {}, BaseDomain::kCircle);
  double worst = 0;
  for (size_t v = 0; v < cap.vertex_count(); ++v)
    worst = std::max(worst, std::abs(result.uv[2 * v] - cap.positions[3 * v]));
  EXPECT_GT(worst, 1e-3);
}

TEST(ParamMeanValue, HalfSphereOnCircleAndPolygonIsBijective) {
  const Patch cap = test::sphere_cap(4, 0.0);
  expect_bijective(cap, parameterize(cap, {}, BaseDomain::kCircle));
  std::vector<uint32_t> loop;
  Diagnostics diag;
  ASSERT_EQ(boundary_loop(cap.view(), &loop, diag), Status::kOk);
  const size_t n = loop.size();
  const std::vector<uint32_t> corners = {loop[1], loop[n / 5], loop[n / 2], loop[2 * n / 3],
                                         loop[n - 3]};
  expect_bijective(cap, parameterize(cap, corners, BaseDomain::kPolygon));
  expect_bijective(cap, parameterize(cap, corners, BaseDomain::kCircle));
}

TEST(ParamMeanValue, ThinLongStripIsBijective) {
  const Patch strip = test::thin_strip(400, 4);
  const uint32_t nx = 400, ny = 4;
  const std::vector<uint32_t> corners = {test::grid_id(nx, 0, 0), test::grid_id(nx, nx, 0),
                                         test::grid_id(nx, nx, ny), test::grid_id(nx, 0, ny)};
  expect_bijective(strip, parameterize(strip, corners, BaseDomain::kPolygon));
  expect_bijective(strip, parameterize(strip, {}, BaseDomain::kCircle));
}

TEST(ParamMeanValue, SphereMinusSmallCapIsBijective) {
  const Patch most = test::sphere_minus_cap(4, 0.95);
  const Parameterized result = parameterize(most, {}, BaseDomain::kCircle);
  expect_bijective(most, result);
  // Most of the sphere crowds into the middle of the disc: strongly curved indeed.
  const Distortion distortion = measure_distortion(most.view(), result.uv);
  EXPECT_GT(distortion.area_log_max_abs, 2.0);
}

TEST(ParamMeanValue, BadlyShapedTrianglesAreBijective) {
  for (uint32_t seed : {1u, 2u, 3u}) {
    const Patch bad = test::badly_shaped(40, seed);
    const uint32_t n = 40;
    const Parameterized circle = parameterize(bad, {}, BaseDomain::kCircle);
    expect_bijective(bad, circle);
    const std::vector<uint32_t> corners = {test::grid_id(n, 0, 0), test::grid_id(n, n, 0),
                                           test::grid_id(n, n, n), test::grid_id(n, 0, n)};
    expect_bijective(bad, parameterize(bad, corners, BaseDomain::kPolygon));
    // The patch really has needles and slivers: some 3D angles below 0.1 degree and above 179.
    double smallest = test::kTestPi, largest = 0;
    for (size_t f = 0; f < bad.triangles.size(); f += 3) {
      for (int c = 0; c < 3; ++c) {
        const double* p = &bad.positions[3 * size_t{bad.triangles[f + c]}];
        const double* q = &bad.positions[3 * size_t{bad.triangles[f + (c + 1) % 3]}];
        const double* r = &bad.positions[3 * size_t{bad.triangles[f + (c + 2) % 3]}];
        double a[3], b[3];
        for (int k = 0; k < 3; ++k) a[k] = q[k] - p[k], b[k] = r[k] - p[k];
        const double cosine = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) /
                              std::sqrt((a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) *
                                        (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]));
        const double angle = std::acos(std::clamp(cosine, -1.0, 1.0));
        smallest = std::min(smallest, angle);
        largest = std::max(largest, angle);
      }
    }
    EXPECT_LT(smallest * 180 / test::kTestPi, 0.1);
    EXPECT_GT(largest * 180 / test::kTestPi, 179.0);
  }
}

TEST(ParamMeanValue, SelfTouchingTorusCutOpenIsBijective) {
  // A torus cut along a meridian and a longitude is one disc whose boundary touches itself along
  // both cuts and whose four corners coincide in space (Def. 2.15, Fig. 2.2).
  const uint32_t nu = 48, nv = 16;
  const Patch torus = test::torus_cut_open(nu, nv, 2.0, 0.6);
  const std::vector<uint32_t> corners = {test::grid_id(nu, 0, 0), test::grid_id(nu, nu, 0),
                                         test::grid_id(nu, nu, nv), test::grid_id(nu, 0, nv)};
  expect_bijective(torus, parameterize(torus, corners, BaseDomain::kPolygon));
  expect_bijective(torus, parameterize(torus, corners, BaseDomain::kCircle));
}

TEST(ParamMeanValue, DegenerateTrianglesGiveFiniteWeightsAndAreCounted) {
  // A planar grid where one interior vertex sits exactly on another (zero-length edge) and one
  // sits exactly on the segment between its neighbours (an angle of pi): clamped, never NaN.
  const uint32_t n = 8;
  Patch flat = test::grid(n, n, [](uint32_t i, uint32_t j, double* p) {
    p[0] = i;
    p[1] = j;
    p[2] = 0.1 * i * j / 64.0;
  });
  double* collapsed = &flat.positions[3 * size_t{test::grid_id(n, 3, 3)}];
  const double* onto = &flat.positions[3 * size_t{test::grid_id(n, 4, 4)}];
  for (int k = 0; k < 3; ++k) collapsed[k] = onto[k];
  double* straight = &flat.positions[3 * size_t{test::grid_id(n, 6, 2)}];
  const double* a = &flat.positions[3 * size_t{test::grid_id(n, 7, 2)}];
  const double* b = &flat.positions[3 * size_t{test::grid_id(n, 7, 3)}];
  for (int k = 0; k < 3; ++k) straight[k] = 0.5 * (a[k] + b[k]);
  const Parameterized result = parameterize(flat, {}, BaseDomain::kCircle);
  expect_bijective(flat, result);
  EXPECT_GT(result.report.clamped_edges, 0u);
  EXPECT_GT(result.report.clamped_angles, 0u);
}

// ---- boundary placement -------------------------------------------------------------------------

TEST(ParamBoundary, CornersExactAndChordsSpacedByArcLength) {
  const Patch cap = test::sphere_cap(3, 0.2);
  std::vector<uint32_t> loop;
  Diagnostics diag;
  ASSERT_EQ(boundary_loop(cap.view(), &loop, diag), Status::kOk);
  const size_t n = loop.size();
  const std::vector<uint32_t> corners = {
      2, static_cast<uint32_t>(n / 4), static_cast<uint32_t>(n / 2), static_cast<uint32_t>(n - 4)};
  const std::vector<double> fractions = {0.0, 0.2, 0.45, 0.8};
  const std::vector<double> arc = test::loop_arc(cap, loop);
  for (BaseDomain domain : {BaseDomain::kPolygon, BaseDomain::kCircle}) {
    std::vector<double> uv;
    ASSERT_EQ(place_boundary(cap.view(), loop, corners, fractions, domain, &uv, diag), Status::kOk)
        << diag.message();
    ASSERT_EQ(uv.size(), 2 * n);
    for (size_t k = 0; k < corners.size(); ++k) {
      EXPECT_EQ(uv[2 * corners[k]], std::cos(2 * test::kTestPi * fractions[k]));
      EXPECT_EQ(uv[2 * corners[k] + 1], std::sin(2 * test::kTestPi * fractions[k]));
    }
    for (size_t k = 0; k < corners.size(); ++k) {
      const size_t begin = corners[k],
                   end = k + 1 < corners.size() ? corners[k + 1] : corners[0] + n;
      const double f0 = fractions[k], f1 = k + 1 < corners.size() ? fractions[k + 1] : 1.0;
      auto unwrapped = [&](size_t i) { return i < n ? arc[i] : arc[n] + arc[i - n]; };
      const double length = unwrapped(end) - unwrapped(begin);
      const double c0[2] = {std::cos(2 * test::kTestPi * f0), std::sin(2 * test::kTestPi * f0)};
      const double c1[2] = {std::cos(2 * test::kTestPi * f1), std::sin(2 * test::kTestPi * f1)};
      const double chord = std::hypot(c1[0] - c0[0], c1[1] - c0[1]);
      for (size_t i = begin + 1; i < end; ++i) {
        const double t = (unwrapped(i) - unwrapped(begin)) / length;
        const double* p = &uv[2 * (i % n)];
        if (domain == BaseDomain::kPolygon) {
          // On the chord, at distance t * chord from the first corner.
          const double cross = (c1[0] - c0[0]) * (p[1] - c0[1]) - (c1[1] - c0[1]) * (p[0] - c0[0]);
          EXPECT_NEAR(cross, 0.0, 1e-14);
          EXPECT_NEAR(std::hypot(p[0] - c0[0], p[1] - c0[1]), t * chord, 1e-12);
        } else {
          EXPECT_NEAR(std::hypot(p[0], p[1]), 1.0, 1e-14);
          double angle = std::atan2(p[1], p[0]) / (2 * test::kTestPi);
          if (angle < f0 - 1e-12) angle += 1;
          EXPECT_NEAR(angle, f0 + t * (f1 - f0), 1e-12);
        }
      }
    }
  }
  // No corners: the whole loop on the circle by arc length from loop[0].
  std::vector<double> uv;
  ASSERT_EQ(place_boundary(cap.view(), loop, {}, {}, BaseDomain::kCircle, &uv, diag), Status::kOk);
  EXPECT_EQ(uv[0], 1.0);
  EXPECT_EQ(uv[1], 0.0);
  for (size_t i = 1; i < n; ++i) {
    double angle = std::atan2(uv[2 * i + 1], uv[2 * i]) / (2 * test::kTestPi);
    if (angle < 0) angle += 1;
    EXPECT_NEAR(angle, arc[i] / arc[n], 1e-12);
  }
}

TEST(ParamBoundary, RejectsBadCornersNamingTheProblem) {
  const Patch cap = test::sphere_cap(2, 0.2);
  std::vector<uint32_t> loop;
  Diagnostics diag;
  ASSERT_EQ(boundary_loop(cap.view(), &loop, diag), Status::kOk);
  std::vector<double> uv;
  auto fails = [&](std::vector<uint32_t> corners, std::vector<double> fractions, BaseDomain domain,
                   const char* what) {
    Diagnostics d;
    EXPECT_EQ(place_boundary(cap.view(), loop, corners, fractions, domain, &uv, d),
              Status::kInvalidArgument)
        << what;
    EXPECT_NE(std::string(d.message()).find(what), std::string::npos) << d.message();
  };
  fails({3, 1, 5}, {0, 0.3, 0.6}, BaseDomain::kPolygon, "out of loop order");
  fails({1, 3, 5}, {0, 0.6, 0.3}, BaseDomain::kPolygon, "not increasing");
  fails({1, 3, 5}, {0.1, 0.3, 0.6}, BaseDomain::kPolygon, "must be 0");
  fails({1, 3, 5}, {0, 0.3, 1.0}, BaseDomain::kPolygon, "not in [0, 1)");
  fails({1, 3, 500}, {0, 0.3, 0.6}, BaseDomain::kPolygon, "the loop has");
  fails({1, 3}, {0, 0.3, 0.6}, BaseDomain::kPolygon, "corner fractions");
  fails({1, 3}, {0, 0.5}, BaseDomain::kPolygon, "at least 3 corners");
  EXPECT_EQ(place_boundary(cap.view(), loop, std::vector<uint32_t>{1, 3},
                           std::vector<double>{0, 0.5}, BaseDomain::kCircle, &uv, diag),
            Status::kOk);
}

// ---- topology and bad input ---------------------------------------------------------------------

TEST(ParamTopology, LoopRunsCounterClockwiseSeenFromTheFront) {
  // The cap z > 0.5 seen from outside (+z): its loop must turn counter-clockwise in xy.
  const Patch cap = test::sphere_cap(3, 0.5);
  std::vector<uint32_t> loop;
  Diagnostics diag;
  ASSERT_EQ(boundary_loop(cap.view(), &loop, diag), Status::kOk);
  double twice_area = 0;
  for (size_t i = 0; i < loop.size(); ++i) {
    const double* p = &cap.positions[3 * size_t{loop[i]}];
    const double* q = &cap.positions[3 * size_t{loop[(i + 1) % loop.size()]}];
    twice_area += p[0] * q[1] - p[1] * q[0];
  }
  EXPECT_GT(twice_area, 0.0);
  for (uint32_t v : loop) EXPECT_NEAR(cap.positions[3 * v + 2], 0.5, 0.2);
}

Status loop_status(const Patch& patch, std::string* message) {
  std::vector<uint32_t> loop;
  Diagnostics diag;
  const Status status = boundary_loop(patch.view(), &loop, diag);
  *message = diag.message();
  return status;
}

TEST(ParamTopology, RejectsPatchesThatAreNotDiscs) {
  std::string message;
  // Annulus: a cylinder without its caps.
  const uint32_t nu = 24, nv = 4;
  Patch annulus;
  for (uint32_t j = 0; j <= nv; ++j) {
    for (uint32_t i = 0; i < nu; ++i) {
      const double u = 2 * test::kTestPi * i / nu;
      annulus.positions.insert(annulus.positions.end(), {std::cos(u), std::sin(u), 0.25 * j});
    }
  }
  for (uint32_t j = 0; j < nv; ++j) {
    for (uint32_t i = 0; i < nu; ++i) {
      const uint32_t a = j * nu + i, b = j * nu + (i + 1) % nu, c = (j + 1) * nu + (i + 1) % nu,
                     d = (j + 1) * nu + i;
      annulus.triangles.insert(annulus.triangles.end(), {a, b, c, a, c, d});
    }
  }
  EXPECT_EQ(loop_status(annulus, &message), Status::kMalformed);
  EXPECT_NE(message.find("more than one boundary loop"), std::string::npos) << message;

  // Two components: two caps side by side.
  Patch two = test::sphere_cap(2, 0.3);
  const Patch other = test::sphere_cap(2, 0.3);
  const auto offset = static_cast<uint32_t>(two.vertex_count());
  for (size_t i = 0; i < other.positions.size(); ++i)
    two.positions.push_back(other.positions[i] + (i % 3 == 0 ? 5.0 : 0.0));
  for (uint32_t t : other.triangles) two.triangles.push_back(t + offset);
  EXPECT_EQ(loop_status(two, &message), Status::kMalformed);
  EXPECT_NE(message.find("2 connected components"), std::string::npos) << message;

  // A closed sphere has no boundary.
  const test::SimpleMesh sphere = test::icosphere(1);
  Patch closed = test::select_faces(sphere, [](double, double, double) { return true; });
  EXPECT_EQ(loop_status(closed, &message), Status::kMalformed);
  EXPECT_NE(message.find("no boundary"), std::string::npos) << message;

  // A torus with one hole: one loop but Euler characteristic -1.
  Patch holed = test::select_faces(test::torus(2.0, 0.6, 24, 12),
                                   [](double, double, double) { return true; });
  holed.triangles.erase(holed.triangles.begin(), holed.triangles.begin() + 3);
  EXPECT_EQ(loop_status(holed, &message), Status::kMalformed);
  EXPECT_NE(message.find("Euler characteristic"), std::string::npos) << message;

  // One face flipped: inconsistent orientation.
  Patch flipped = test::sphere_cap(2, 0.0);
  std::swap(flipped.triangles[10], flipped.triangles[11]);
  EXPECT_EQ(loop_status(flipped, &message), Status::kMalformed);
  EXPECT_NE(message.find("same direction"), std::string::npos) << message;

  // Two discs sharing one vertex (a bow-tie): the shared vertex is on the boundary twice.
  Patch bowtie;
  bowtie.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0};
  bowtie.triangles = {0, 1, 2, 0, 3, 4};
  EXPECT_EQ(loop_status(bowtie, &message), Status::kMalformed);
  EXPECT_NE(message.find("vertex 0 is on the boundary twice"), std::string::npos) << message;
}

TEST(ParamTopology, RejectsBadSizesIndicesAndNaNNamingThem) {
  Patch cap = test::sphere_cap(2, 0.0);
  std::string message;
  Patch odd = cap;
  odd.positions.pop_back();
  EXPECT_EQ(loop_status(odd, &message), Status::kInvalidArgument);
  EXPECT_NE(message.find("not 3 per vertex"), std::string::npos) << message;
  Patch short_faces = cap;
  short_faces.triangles.pop_back();
  EXPECT_EQ(loop_status(short_faces, &message), Status::kInvalidArgument);
  EXPECT_NE(message.find("not 3 per face"), std::string::npos) << message;
  Patch out_of_range = cap;
  out_of_range.triangles[7] = 100000;
  EXPECT_EQ(loop_status(out_of_range, &message), Status::kInvalidArgument);
  EXPECT_NE(message.find("face 2 uses vertex 100000"), std::string::npos) << message;
  Patch repeated = cap;
  repeated.triangles[4] = repeated.triangles[3];
  EXPECT_EQ(loop_status(repeated, &message), Status::kMalformed);
  EXPECT_NE(message.find("face 1"), std::string::npos) << message;
  Patch unused = cap;
  unused.positions.insert(unused.positions.end(), {0, 0, 0});
  EXPECT_EQ(loop_status(unused, &message), Status::kMalformed);
  EXPECT_NE(message.find("used by no face"), std::string::npos) << message;

  Diagnostics diag;
  std::vector<uint32_t> loop;
  ASSERT_EQ(boundary_loop(cap.view(), &loop, diag), Status::kOk);
  std::vector<double> boundary_uv;
  ASSERT_EQ(place_boundary(cap.view(), loop, {}, {}, BaseDomain::kCircle, &boundary_uv, diag),
            Status::kOk);
  std::vector<double> uv;
  // Wrong boundary uv size.
  std::vector<double> short_uv(boundary_uv.begin(), boundary_uv.end() - 1);
  EXPECT_EQ(parameterize_mean_value(cap.view(), loop, short_uv, &uv, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("boundary uv values"), std::string::npos)
      << diag.message();
  // NaN in a position and in the boundary uv.
  Patch nan = cap;
  nan.positions[3 * 5 + 1] = std::nan("");
  EXPECT_EQ(parameterize_mean_value(nan.view(), loop, boundary_uv, &uv, nullptr, diag),
            Status::kNonFinite);
  EXPECT_NE(std::string(diag.message()).find("vertex 5"), std::string::npos) << diag.message();
  std::vector<double> nan_uv = boundary_uv;
  nan_uv[3] = std::nan("");
  EXPECT_EQ(parameterize_mean_value(cap.view(), loop, nan_uv, &uv, nullptr, diag),
            Status::kNonFinite);
  EXPECT_NE(std::string(diag.message()).find("loop entry 1"), std::string::npos) << diag.message();
  Patch nan_boundary = cap;
  nan_boundary.positions[3 * size_t{loop[2]}] = std::nan("");
  std::vector<double> unused_uv;
  EXPECT_EQ(
      place_boundary(nan_boundary.view(), loop, {}, {}, BaseDomain::kCircle, &unused_uv, diag),
      Status::kNonFinite);
  EXPECT_NE(std::string(diag.message()).find("boundary vertex " + std::to_string(loop[2])),
            std::string::npos)
      << diag.message();
  // A loop that is not the boundary (reversed).
  std::vector<uint32_t> reversed(loop.rbegin(), loop.rend());
  EXPECT_EQ(parameterize_mean_value(cap.view(), reversed, boundary_uv, &uv, nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("does not follow the patch boundary"),
            std::string::npos)
      << diag.message();
  // A rotated loop is fine.
  std::vector<uint32_t> rotated = test::rotate_loop(loop, loop[3]);
  ASSERT_EQ(place_boundary(cap.view(), rotated, {}, {}, BaseDomain::kCircle, &boundary_uv, diag),
            Status::kOk);
  EXPECT_EQ(parameterize_mean_value(cap.view(), rotated, boundary_uv, &uv, nullptr, diag),
            Status::kOk)
      << diag.message();
  // An empty loop is not the boundary.
  EXPECT_EQ(parameterize_mean_value(cap.view(), std::vector<uint32_t>{}, std::vector<double>{}, &uv,
                                    nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("the loop has 0 vertices"), std::string::npos)
      << diag.message();
}

}  // namespace
}  // namespace ssm::param

namespace ssm::param {
namespace {

// Large systems go to MUMPS (kMultifrontalMinUnknowns): on a ~24k-unknown bumpy cap it must
// give Eigen's SparseLU solution (an independent direct solver) to round-off, stay bijective,
// and keep the planar case's linear precision.
TEST(ParamMeanValue, LargeSystemsUseTheMultifrontalSolverAndMatchSparseLu) {
  test::Patch cap = test::sphere_cap(6, -0.2);
  for (size_t v = 0; v < cap.vertex_count(); ++v) {
    double* p = &cap.positions[3 * v];
    const double scale = 1.0 + 0.08 * std::sin(6 * p[0]) * std::sin(5 * p[1]) * std::cos(4 * p[2]);
    for (int k = 0; k < 3; ++k) p[k] *= scale;
  }
  const Parameterized result = parameterize(cap, {}, BaseDomain::kCircle);
  ASSERT_GE(result.report.interior, kMultifrontalMinUnknowns);
  EXPECT_NE(std::string(result.report.solver).find("MUMPS"), std::string::npos)
      << result.report.solver;
  expect_bijective(cap, result);

  MeanValueSystem system;
  Diagnostics diag;
  ASSERT_EQ(assemble_mean_value_system(cap.view(), result.loop, result.boundary_uv, &system, diag),
            Status::kOk)
      << diag.message();
  Eigen::SparseLU<Eigen::SparseMatrix<double>, SymmetricAmdOrdering> lu;
  lu.compute(system.matrix);
  ASSERT_EQ(lu.info(), Eigen::Success);
  const Eigen::Matrix<double, Eigen::Dynamic, 2> expected = lu.solve(system.rhs);
  double worst = 0;
  for (size_t row = 0; row < system.interior_vertex.size(); ++row) {
    const uint32_t v = system.interior_vertex[row];
    worst =
        std::max(worst, std::abs(result.uv[2 * v] - expected(static_cast<Eigen::Index>(row), 0)));
    worst = std::max(worst,
                     std::abs(result.uv[2 * v + 1] - expected(static_cast<Eigen::Index>(row), 1)));
  }
  EXPECT_LT(worst, 1e-12);

  // Planar: uv == xy (linear precision) through the same solver.
  test::Patch flat = test::sphere_cap(6, -0.2);
  for (size_t v = 0; v < flat.vertex_count(); ++v) {
    const double x = flat.positions[3 * v], y = flat.positions[3 * v + 1],
                 z = flat.positions[3 * v + 2];
    flat.positions[3 * v] = x * (2 - z);  // a planar embedding of the cap: radial stretch
    flat.positions[3 * v + 1] = y * (2 - z);
    flat.positions[3 * v + 2] = 0.0;
  }
  ParameterizeReport report;
  const double planar_worst = linear_precision_error(flat, &report);
  ASSERT_GE(report.interior, kMultifrontalMinUnknowns);
  EXPECT_LT(planar_worst, 1e-9);
}

TEST(ParamMultifrontal, SingularAndMismatchedSystemsAreNamed) {
  Diagnostics diag;
  Eigen::Matrix<double, Eigen::Dynamic, 2> x;
  // Two equal rows: structurally fine, numerically singular.
  Eigen::SparseMatrix<double> singular(3, 3);
  singular.insert(0, 0) = 1;
  singular.insert(0, 1) = 2;
  singular.insert(1, 0) = 1;
  singular.insert(1, 1) = 2;
  singular.insert(2, 2) = 1;
  singular.makeCompressed();
  Eigen::Matrix<double, Eigen::Dynamic, 2> rhs =
      Eigen::Matrix<double, Eigen::Dynamic, 2>::Ones(3, 2);
  EXPECT_EQ(solve_multifrontal(singular, rhs, &x, nullptr, diag), Status::kNotConverged);
  EXPECT_NE(std::string(diag.message()).find("INFOG(1) = -10"), std::string::npos)
      << diag.message();

  Eigen::Matrix<double, Eigen::Dynamic, 2> short_rhs =
      Eigen::Matrix<double, Eigen::Dynamic, 2>::Ones(2, 2);
  EXPECT_EQ(solve_multifrontal(singular, short_rhs, &x, nullptr, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("2 rows"), std::string::npos) << diag.message();

  // A small regular system solves exactly.
  Eigen::SparseMatrix<double> regular(3, 3);
  regular.insert(0, 0) = 4;
  regular.insert(0, 1) = -1;
  regular.insert(1, 0) = -2;
  regular.insert(1, 1) = 4;
  regular.insert(2, 1) = -1;
  regular.insert(2, 2) = 3;
  regular.makeCompressed();
  MultifrontalTimes times;
  ASSERT_EQ(solve_multifrontal(regular, rhs, &x, &times, diag), Status::kOk) << diag.message();
  EXPECT_LT((regular * x - rhs).cwiseAbs().maxCoeff(), 1e-14);
}

}  // namespace
}  // namespace ssm::param
