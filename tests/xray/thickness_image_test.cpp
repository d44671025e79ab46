// Thickness images against analytic chords (sphere, ellipsoid) and a brute-force ray-triangle
// oracle; the same image on 1 and 2 threads; no allocation; bad input refused by name.
#include "xray/thickness_image.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "query/query_device.h"
#include "support/alloc_counter.h"
#include "support/analytic_meshes.h"
#include "support/sanitized.h"
#include "xray/image_features.h"

namespace ssm::xray {
namespace {

using query::QueryDevice;
using query::TriangleScene;
using test::SimpleMesh;

struct Scene {
  explicit Scene(const SimpleMesh& mesh, unsigned threads = 2)
      : memory(new std::byte[size_t{128} << 20]), arena(memory.get(), size_t{128} << 20) {
    EXPECT_EQ(device.create(threads, diag), Status::kOk) << diag.message();
    EXPECT_EQ(scene.build(device, mesh.positions.data(), mesh.vertex_count(), mesh.triangles.data(),
                          mesh.triangle_count(), {}, arena, diag),
              Status::kOk)
        << diag.message();
  }
  std::unique_ptr<std::byte[]> memory;
  Arena arena;
  QueryDevice device;
  TriangleScene scene;
  Diagnostics diag;
};

// Source on -z looking along +z at the origin, 1000 mm to the detector, the object centred
// 600 mm from the source (magnification 5/3). Slightly tilted so that rays are not aligned
// with the mesh's symmetry.
Camera view(uint32_t pixels, double pixel_size) {
  const double source[3] = {3, -2, -600};
  const double direction[3] = {-0.005, 0.0033, 1};
  const double up[3] = {0.02, -1, 0};
  const double size[2] = {pixel_size, pixel_size};
  const double principal[2] = {0.5 * (pixels - 1) + 0.37, 0.5 * (pixels - 1) - 0.21};
  Camera camera;
  Diagnostics diag;
  EXPECT_EQ(
      make_camera(source, direction, 1000, up, size, pixels, pixels, principal, &camera, diag),
      Status::kOk)
      << diag.message();
  return camera;
}

SimpleMesh ellipsoid(int level, double a, double b, double c) {
  const double axes[3] = {a, b, c};
  return test::ellipsoid_mesh(level, axes);
}

// Chord of the ray o + t d (unit d) through the ellipsoid x^2/a^2 + y^2/b^2 + z^2/c^2 = 1, and
// how deep inside the ray passes: 1 - (the smallest value of the quadric along the ray), so
// 0 grazes and 1 passes the centre.
double ellipsoid_chord(const double o[3], const double d[3], const double axes[3], double* depth) {
  double qa = 0, qb = 0, qc = -1;
  for (int k = 0; k < 3; ++k) {
    const double inv = 1 / (axes[k] * axes[k]);
    qa += d[k] * d[k] * inv;
    qb += 2 * o[k] * d[k] * inv;
    qc += o[k] * o[k] * inv;
  }
  const double minimum = qc + 1 - qb * qb / (4 * qa);
  *depth = 1 - minimum;
  const double disc = qb * qb - 4 * qa * qc;
  return disc <= 0 ? 0 : std::sqrt(disc) / qa;
}

void expect_analytic(const double axes[3], int level) {
  const SimpleMesh mesh = ellipsoid(level, axes[0], axes[1], axes[2]);
  Scene s(mesh);
  const uint32_t n = test::kSanitized ? 64 : 160;
  const Camera camera = view(n, 200.0 / n);  // the object spans about 3/5 of the detector
  std::vector<float> image(size_t{n} * n);
  ThicknessImageReport report;
  Diagnostics diag;
  ASSERT_EQ(thickness_image(s.scene, camera, image.data(), image.size(), &report, diag),
            Status::kOk)
      << diag.message();
  EXPECT_EQ(report.unresolved, 0u);
  EXPECT_EQ(report.overflowed, 0u);
  // The mesh is inscribed in the ellipsoid: its chord is shorter by at most the chord of the
  // sagitta shell. Level 6: relative depth error 1 - cos(half edge angle) ~ 5e-5, which
  // stretches to ~ 2.6e-4 of the axis at depth 0.1 (|chord error| ~ sagitta / sqrt(depth)).
  const double largest = std::max({axes[0], axes[1], axes[2]});
  size_t compared = 0;
  size_t inside = 0;
  for (uint32_t y = 0; y < n; ++y) {
    for (uint32_t x = 0; x < n; ++x) {
      double o[3], d[3], depth = 0;
      back_project(camera, x, y, o, d);
      const double chord = ellipsoid_chord(o, d, axes, &depth);
      const float t = image[size_t{y} * n + x];
      if (depth > 0.1) {
        EXPECT_NEAR(t, chord, 1e-3 * largest) << "pixel " << x << ", " << y;
        EXPECT_LE(t, chord + 1e-4 * largest);
        ++compared;
      } else if (depth < -0.001) {
        EXPECT_EQ(t, 0.0f) << "pixel " << x << ", " << y;
      }
      inside += t > 0;
    }
  }
  EXPECT_GT(compared, size_t{n} * n / 5);
  EXPECT_EQ(report.covered, inside);
}

TEST(XrayThickness, SphereImageMatchesTheAnalyticChords) {
  const double axes[3] = {50, 50, 50};
  expect_analytic(axes, 6);  // level 5 would need a 4x looser bound
}

TEST(XrayThickness, EllipsoidImageMatchesTheAnalyticChords) {
  const double axes[3] = {60, 35, 45};
  expect_analytic(axes, 6);  // level 5 would need a 4x looser bound
}

// Every crossing of the ray with every triangle (Moeller-Trumbore in double), sorted; the
// thickness is the sum over (entry, exit) pairs. The source is outside and rays through
// edges or vertices have probability zero here.
double brute_thickness(const SimpleMesh& mesh, const double o[3], const double d[3]) {
  std::vector<double> ts;
  for (uint32_t f = 0; f < mesh.triangle_count(); ++f) {
    double p[3][3];
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 3; ++k) p[c][k] = mesh.positions[3 * mesh.triangles[3 * f + c] + k];
    }
    double e1[3], e2[3], s[3];
    for (int k = 0; k < 3; ++k) {
      e1[k] = p[1][k] - p[0][k];
      e2[k] = p[2][k] - p[0][k];
      s[k] = o[k] - p[0][k];
    }
    const double h[3] = {d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2],
                         d[0] * e2[1] - d[1] * e2[0]};
    const double det = e1[0] * h[0] + e1[1] * h[1] + e1[2] * h[2];
    if (det == 0) continue;
    const double u = (s[0] * h[0] + s[1] * h[1] + s[2] * h[2]) / det;
    const double q[3] = {s[1] * e1[2] - s[2] * e1[1], s[2] * e1[0] - s[0] * e1[2],
                         s[0] * e1[1] - s[1] * e1[0]};
    const double v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) / det;
    const double t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) / det;
    if (u >= 0 && v >= 0 && u + v <= 1 && t > 0) ts.push_back(t);
  }
  std::sort(ts.begin(), ts.end());
  double length = 0;
  for (size_t i = 0; i + 1 < ts.size(); i += 2) length += ts[i + 1] - ts[i];
  return length;
}

// Two bodies: a hollow ball (an outer sphere and an inward-facing inner one, 4 crossings
// through the middle) beside an ellipsoid.
SimpleMesh hollow_ball_and_ellipsoid() {
  const double outer[3] = {40, 40, 40}, inner[3] = {25, 25, 25}, side[3] = {15, 30, 20};
  SimpleMesh out = test::ellipsoid_mesh(3, outer);
  test::append_mesh(out, test::ellipsoid_mesh(3, inner, 0, 0, true));
  test::append_mesh(out, test::ellipsoid_mesh(3, side, 0, 60));
  return out;
}

TEST(XrayThickness, ImageEqualsTheBruteForceRayTriangleOracle) {
  const SimpleMesh mesh = hollow_ball_and_ellipsoid();
  Scene s(mesh);
  const uint32_t n = test::kSanitized ? 48 : 96;
  const Camera camera = view(n, 300.0 / n);
  std::vector<float> image(size_t{n} * n);
  ThicknessImageReport report;
  Diagnostics diag;
  ASSERT_EQ(thickness_image(s.scene, camera, image.data(), image.size(), &report, diag),
            Status::kOk)
      << diag.message();
  EXPECT_EQ(report.unresolved, 0u);
  size_t hollow = 0;
  for (uint32_t y = 0; y < n; ++y) {
    for (uint32_t x = 0; x < n; ++x) {
      double o[3], d[3];
      back_project(camera, x, y, o, d);
      const double truth = brute_thickness(mesh, o, d);
      // Float rays and float hits: ~1e-5 of the 600 mm to the object.
      EXPECT_NEAR(image[size_t{y} * n + x], truth, 5e-3) << "pixel " << x << ", " << y;
      double along = -(o[0] * d[0] + o[1] * d[1] + o[2] * d[2]);
      double miss = 0;
      for (int k = 0; k < 3; ++k) miss += (o[k] + along * d[k]) * (o[k] + along * d[k]);
      hollow += std::sqrt(miss) < 20;  // through the cavity: four crossings
    }
  }
  EXPECT_GT(hollow, 20u);
}

TEST(XrayThickness, OneAndTwoThreadsGiveTheSameImageAndNothingIsAllocated) {
  const SimpleMesh mesh = hollow_ball_and_ellipsoid();
  Scene one(mesh, 1);
  Scene two(mesh, 2);
  const Camera camera = view(80, 4.0);
  std::vector<float> a(80 * 80), b(80 * 80);
  Diagnostics diag;
  ThicknessImageReport report;
  {
    test::AllocationCounter counter;
    ASSERT_EQ(thickness_image(one.scene, camera, a.data(), a.size(), &report, diag), Status::kOk);
    ASSERT_EQ(thickness_image(two.scene, camera, b.data(), b.size(), &report, diag), Status::kOk);
    EXPECT_EQ(counter.allocations(), 0u);
  }
  EXPECT_EQ(a, b);
  EXPECT_GT(report.covered, 100u);
}

TEST(XrayThickness, FirstHitSilhouetteIsThePositiveThicknessAndServesOpenMeshes) {
  const SimpleMesh mesh = hollow_ball_and_ellipsoid();
  Scene s(mesh);
  const Camera camera = view(96, 3.0);
  std::vector<float> image(96 * 96);
  std::vector<uint8_t> from_thickness(image.size()), from_hits(image.size());
  Diagnostics diag;
  ASSERT_EQ(thickness_image(s.scene, camera, image.data(), image.size(), nullptr, diag),
            Status::kOk);
  const size_t inside = silhouette(image.data(), image.size(), from_thickness.data());
  size_t covered = 0;
  {
    test::AllocationCounter counter;
    ASSERT_EQ(silhouette_image(s.scene, camera, from_hits.data(), from_hits.size(), &covered, diag),
              Status::kOk);
    EXPECT_EQ(counter.allocations(), 0u);
  }
  EXPECT_EQ(covered, inside);
  EXPECT_EQ(from_hits, from_thickness);
  // An open hemisphere (z > 0 half of a sphere): its silhouette from above is the disc.
  SimpleMesh cap = ellipsoid(4, 40, 40, 40);
  std::vector<uint32_t> kept;
  for (size_t i = 0; i < cap.triangles.size(); i += 3) {
    const float z = cap.positions[3 * cap.triangles[i] + 2] +
                    cap.positions[3 * cap.triangles[i + 1] + 2] +
                    cap.positions[3 * cap.triangles[i + 2] + 2];
    if (z < 0) kept.insert(kept.end(), cap.triangles.begin() + i, cap.triangles.begin() + i + 3);
  }
  cap.triangles = kept;
  Scene c(cap);
  ASSERT_FALSE(c.scene.closed());
  ASSERT_EQ(silhouette_image(c.scene, camera, from_hits.data(), from_hits.size(), &covered, diag),
            Status::kOk)
      << diag.message();
  // The open cap faces the source (z < 0 half): its rim is the sphere's equator, so its
  // silhouette is the sphere's, up to the rim's polygon.
  const SimpleMesh ball = ellipsoid(4, 40, 40, 40);
  Scene b(ball);
  std::vector<uint8_t> full(image.size());
  ASSERT_EQ(silhouette_image(b.scene, camera, full.data(), full.size(), nullptr, diag),
            Status::kOk);
  size_t differ = 0, whole = 0;
  for (size_t i = 0; i < full.size(); ++i) {
    differ += full[i] != from_hits[i];
    whole += full[i];
  }
  EXPECT_GT(covered, 1000u);
  EXPECT_LT(differ, whole / 20);
}

TEST(XrayThickness, RasterizedSilhouetteEqualsTheRayCastOne) {
  // Closed and open meshes, several views: the two differ only on pixel centres within float
  // round-off of a silhouette edge.
  SimpleMesh cap = ellipsoid(4, 40, 50, 30);
  std::vector<uint32_t> kept;
  for (size_t i = 0; i < cap.triangles.size(); i += 3) {
    if (cap.positions[3 * cap.triangles[i] + 1] < 10) {
      kept.insert(kept.end(), cap.triangles.begin() + i, cap.triangles.begin() + i + 3);
    }
  }
  cap.triangles = kept;
  const SimpleMesh meshes[] = {hollow_ball_and_ellipsoid(), cap};
  for (const SimpleMesh& mesh : meshes) {
    Scene s(mesh);
    for (const double pixel : {1.3, 2.9}) {
      const Camera camera = view(120, pixel);
      std::vector<uint8_t> cast(120 * 120), filled(120 * 120, 7);
      size_t covered = 0, skipped = 1;
      Diagnostics diag;
      ASSERT_EQ(silhouette_image(s.scene, camera, cast.data(), cast.size(), nullptr, diag),
                Status::kOk);
      {
        test::AllocationCounter counter;
        ASSERT_EQ(rasterize_silhouette(camera, mesh.positions.data(), mesh.vertex_count(),
                                       mesh.triangles.data(), mesh.triangle_count(), filled.data(),
                                       filled.size(), &covered, &skipped, diag),
                  Status::kOk)
            << diag.message();
        EXPECT_EQ(counter.allocations(), 0u);
      }
      EXPECT_EQ(skipped, 0u);
      size_t differ = 0, ones = 0;
      for (size_t i = 0; i < cast.size(); ++i) {
        differ += cast[i] != filled[i];
        ones += filled[i];
      }
      EXPECT_EQ(covered, ones);
      EXPECT_GT(ones, 500u);
      EXPECT_LE(differ, 2u) << "pixel size " << pixel;
    }
  }
  Diagnostics diag;
  const uint32_t bad[3] = {0, 1, 9};
  const float three[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  std::vector<uint8_t> mask(32 * 32);
  EXPECT_EQ(rasterize_silhouette(view(32, 5.0), three, 3, bad, 1, mask.data(), mask.size(), nullptr,
                                 nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("names vertex 9 of 3"), std::string::npos);
}

TEST(XrayThickness, BadInputIsRefusedByName) {
  Scene s(ellipsoid(2, 30, 30, 30));
  Camera camera = view(32, 5.0);
  std::vector<float> image(32 * 32);
  Diagnostics diag;
  EXPECT_EQ(thickness_image(s.scene, camera, image.data(), 100, nullptr, diag),
            Status::kBufferTooSmall);
  EXPECT_NE(std::string(diag.message()).find("needs 1024"), std::string::npos) << diag.message();
  camera.pixel_size[0] = 0;
  EXPECT_EQ(thickness_image(s.scene, camera, image.data(), image.size(), nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("pixel_size[0]"), std::string::npos);
  // An open mesh (one triangle of the sphere removed) has no inside.
  SimpleMesh open = ellipsoid(2, 30, 30, 30);
  open.triangles.resize(open.triangles.size() - 3);
  Scene o(open);
  EXPECT_EQ(thickness_image(o.scene, view(32, 5.0), image.data(), image.size(), nullptr, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("not closed"), std::string::npos);
}

}  // namespace
}  // namespace ssm::xray
