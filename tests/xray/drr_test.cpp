// DRRs against oracles: a homogeneous box (the trilinear interpolant's half level is the box
// grown by half a voxel, so its line integral is mu times the analytic chord of that box) in a
// rotated, anisotropic grid, also as CT numbers; a partial-volume sphere against the analytic
// chord; a binary volume against the thickness image of its isosurface; 1 and 2 threads give
// the same image; no allocation; bad input refused by name.
#include "xray/drr.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "image/image.h"
#include "image/isosurface.h"
#include "query/heap_scene.h"
#include "query/query_device.h"
#include "support/alloc_counter.h"
#include "xray/thickness_image.h"

namespace ssm::xray {
namespace {

// A camera looking from `source` at `target`, 1000 mm to the detector.
Camera look_at(const Eigen::Vector3d& source, const Eigen::Vector3d& target, uint32_t pixels,
               double pixel) {
  const Eigen::Vector3d d = (target - source).normalized();
  const double up[3] = {0.1, 0.05, 1};
  const double size[2] = {pixel, pixel};
  const double principal[2] = {0.5 * (pixels - 1) + 0.3, 0.5 * (pixels - 1) - 0.2};
  Camera camera;
  Diagnostics diag;
  EXPECT_EQ(make_camera(source.data(), d.data(), 1000, up, size, pixels, pixels, principal, &camera,
                        diag),
            Status::kOk)
      << diag.message();
  return camera;
}

struct Grid {
  std::vector<float> values;
  VolumeView view;
  Eigen::Matrix3d m;  // columns axis[a] * spacing[a]
  Eigen::Vector3d world(const Eigen::Vector3d& index) const {
    return Eigen::Vector3d(view.origin[0], view.origin[1], view.origin[2]) + m * index;
  }
};

Grid make_grid(uint32_t nx, uint32_t ny, uint32_t nz, const Eigen::Vector3d& spacing,
               const Eigen::Matrix3d& rotation, const Eigen::Vector3d& origin) {
  Grid g;
  g.values.assign(size_t{nx} * ny * nz, 0.0f);
  g.view.values = g.values.data();
  g.view.size[0] = nx;
  g.view.size[1] = ny;
  g.view.size[2] = nz;
  for (int a = 0; a < 3; ++a) {
    g.view.spacing[a] = spacing[a];
    g.view.origin[a] = origin[a];
    for (int k = 0; k < 3; ++k) g.view.axis[a][k] = rotation(k, a);
  }
  g.m = rotation * spacing.asDiagonal();
  return g;
}

// The ray from the camera's source through pixel (x, y) in the grid's index space.
void index_ray(const Grid& g, const Camera& c, uint32_t x, uint32_t y, Eigen::Vector3d* q0,
               Eigen::Vector3d* dq, double* length) {
  double p[3];
  detector_point(c, x, y, p);
  const Eigen::Vector3d s(c.source[0], c.source[1], c.source[2]);
  const Eigen::Vector3d d = Eigen::Vector3d(p[0], p[1], p[2]) - s;
  *length = d.norm();
  const Eigen::Matrix3d inverse = g.m.inverse();
  *q0 = inverse * (s - Eigen::Vector3d(g.view.origin[0], g.view.origin[1], g.view.origin[2]));
  *dq = inverse * d.normalized();
}

TEST(XrayDrr, BoxLineIntegralsAreMuTimesTheAnalyticChord) {
  const Eigen::Matrix3d rotation =
      (Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  Grid g = make_grid(40, 30, 24, Eigen::Vector3d(1.0, 1.25, 1.5), rotation,
                     Eigen::Vector3d(-20, -17, -15));
  const double mu = 0.02;
  const int lo[3] = {6, 5, 4}, hi[3] = {33, 24, 19};  // voxels inside (inclusive)
  for (uint32_t z = 0; z < 24; ++z) {
    for (uint32_t y = 0; y < 30; ++y) {
      for (uint32_t x = 0; x < 40; ++x) {
        const bool in = int(x) >= lo[0] && int(x) <= hi[0] && int(y) >= lo[1] && int(y) <= hi[1] &&
                        int(z) >= lo[2] && int(z) <= hi[2];
        g.values[(size_t{z} * 30 + y) * 40 + x] = in ? static_cast<float>(mu) : 0.0f;
      }
    }
  }
  const Eigen::Vector3d centre = g.world(Eigen::Vector3d(19.5, 14.5, 11.5));
  const Camera camera =
      look_at(centre + 600 * Eigen::Vector3d(0.3, -0.5, -0.8).normalized(), centre, 64, 1.5);
  std::vector<float> drr(64 * 64);
  DrrOptions options;
  options.step = 0.1;
  Diagnostics diag;
  DrrReport report;
  ASSERT_EQ(
      drr_line_integrals(g.view, camera, options, drr.data(), drr.size(), nullptr, &report, diag),
      Status::kOk)
      << diag.message();
  size_t checked = 0, outside = 0;
  double worst = 0;
  for (uint32_t y = 0; y < 64; ++y) {
    for (uint32_t x = 0; x < 64; ++x) {
      Eigen::Vector3d q0, dq;
      double length;
      index_ray(g, camera, x, y, &q0, &dq, &length);
      // The half-level box [lo - 0.5, hi + 0.5] by slabs.
      double t0 = 0, t1 = length;
      for (int a = 0; a < 3; ++a) {
        double ta = (lo[a] - 0.5 - q0[a]) / dq[a], tb = (hi[a] + 0.5 - q0[a]) / dq[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
      }
      const float value = drr[size_t{y} * 64 + x];
      if (t1 <= t0) {
        // Misses the box grown by a whole voxel: nothing on the ray.
        double s0 = 0, s1 = length;
        for (int a = 0; a < 3; ++a) {
          double ta = (lo[a] - 1 - q0[a]) / dq[a], tb = (hi[a] + 1 - q0[a]) / dq[a];
          if (ta > tb) std::swap(ta, tb);
          s0 = std::max(s0, ta);
          s1 = std::min(s1, tb);
        }
        if (s1 <= s0) {
          EXPECT_EQ(value, 0.0f) << x << ", " << y;
          ++outside;
        }
        continue;
      }
      // Where the ray enters and leaves through faces at least a voxel from their edges, the
      // interpolant along it is the 1-D ramp of the face: exact up to the marching's
      // midpoint rule at its 4 kinks (|error| <= 4 x mu / voxel x step^2 / 8 ~ 1e-4).
      bool clear = true;
      for (const double t : {t0, t1}) {
        const Eigen::Vector3d q = q0 + t * dq;
        int on = 0;
        for (int a = 0; a < 3; ++a) {
          if (std::fabs(q[a] - (lo[a] - 0.5)) < 1e-9 || std::fabs(q[a] - (hi[a] + 0.5)) < 1e-9) {
            on = a;
          }
        }
        // Across the face's ramp (half a voxel either side along axis `on`) every other
        // coordinate stays where its neighbour voxels are all inside.
        for (const double side : {-0.5, 0.5}) {
          const Eigen::Vector3d r = q + (side / dq[on]) * dq;
          for (int a = 0; a < 3; ++a) {
            if (a != on && (r[a] < lo[a] || r[a] > hi[a])) clear = false;
          }
        }
      }
      if (!clear) continue;
      const double truth = mu * (t1 - t0);
      EXPECT_NEAR(value, truth, 2e-4) << x << ", " << y;
      worst = std::max(worst, std::fabs(value - truth));
      ++checked;
    }
  }
  EXPECT_GT(checked, 300u);
  EXPECT_GT(outside, 100u);
  std::printf("box: %zu rays within %.2e of mu x chord, %zu rays outside exactly 0\n", checked,
              worst, outside);
  // Beer-Lambert.
  std::vector<float> intensity(drr.size());
  drr_intensity(drr.data(), drr.size(), 65535, intensity.data());
  for (size_t i = 0; i < drr.size(); ++i) {
    EXPECT_NEAR(intensity[i], 65535 * std::exp(-double{drr[i]}), 1e-2);
  }
  // The same box as CT numbers: water (0 HU) in air (-1000 HU) at mu_water = mu.
  for (float& v : g.values) v = v > 0 ? 0.0f : -1000.0f;
  options.values = VolumeValues::kHounsfield;
  options.mu_water = mu;
  std::vector<float> ct(drr.size());
  ASSERT_EQ(
      drr_line_integrals(g.view, camera, options, ct.data(), ct.size(), nullptr, nullptr, diag),
      Status::kOk);
  for (size_t i = 0; i < drr.size(); ++i) EXPECT_NEAR(ct[i], drr[i], 1e-5) << i;
}

TEST(XrayDrr, PartialVolumeSphereGivesTheAnalyticChord) {
  const double radius = 18, mu = 0.015;
  Grid g = make_grid(48, 48, 48, Eigen::Vector3d(1, 1, 1), Eigen::Matrix3d::Identity(),
                     Eigen::Vector3d(-23.5, -23.5, -23.5));
  for (uint32_t z = 0; z < 48; ++z) {
    for (uint32_t y = 0; y < 48; ++y) {
      for (uint32_t x = 0; x < 48; ++x) {
        const double r = g.world(Eigen::Vector3d(x, y, z)).norm();
        g.values[(size_t{z} * 48 + y) * 48 + x] =
            static_cast<float>(mu * std::clamp(0.5 + radius - r, 0.0, 1.0));
      }
    }
  }
  const Camera camera = look_at(Eigen::Vector3d(100, 200, -550), Eigen::Vector3d(0, 0, 0), 48, 1.4);
  std::vector<float> drr(48 * 48);
  Diagnostics diag;
  ASSERT_EQ(drr_line_integrals(g.view, camera, {}, drr.data(), drr.size(), nullptr, nullptr, diag),
            Status::kOk)
      << diag.message();
  size_t inside = 0;
  double worst = 0;
  for (uint32_t y = 0; y < 48; ++y) {
    for (uint32_t x = 0; x < 48; ++x) {
      double p[3];
      detector_point(camera, x, y, p);
      const Eigen::Vector3d s(camera.source[0], camera.source[1], camera.source[2]);
      const Eigen::Vector3d d = (Eigen::Vector3d(p[0], p[1], p[2]) - s).normalized();
      const double miss = (s - s.dot(d) * d).norm();  // the ray's distance from the centre
      const float value = drr[size_t{y} * 48 + x];
      // The interpolant vanishes beyond r = R + 0.5 + sqrt(3) (the ramp's outer end plus a
      // cell diagonal).
      if (miss > radius + 0.5 + std::sqrt(3.0)) {
        EXPECT_EQ(value, 0.0f);
      } else if (miss < 0.9 * radius) {
        // The DRR's chord is that of a sphere of radius sqrt(miss^2 + (L / 2 mu)^2): within the
        // ramp's curvature error (h^2 / R ~ 0.06 voxel) and the trilinear smoothing of its
        // kinks of R, far less than the binary sphere's half voxel.
        const double implied = std::sqrt(miss * miss + 0.25 * (value / mu) * (value / mu));
        EXPECT_NEAR(implied, radius, 0.15) << x << ", " << y;
        worst = std::max(worst, std::fabs(implied - radius));
        ++inside;
      }
    }
  }
  EXPECT_GT(inside, 200u);
  std::printf("sphere: %zu rays, implied radius within %.3f mm of R\n", inside, worst);
}

TEST(XrayDrr, BinaryVolumeMatchesTheThicknessImageOfItsIsosurface) {
  // An ellipsoid, 1 inside and 0 outside, on a 0.8 mm grid; mu = 1 per unit.
  Image image;
  image.dimension = 3;
  image.size[0] = 56;
  image.size[1] = 44;
  image.size[2] = 40;
  for (double& s : image.spacing) s = 0.8;
  image.origin[0] = -22;
  image.origin[1] = -17.2;
  image.origin[2] = -15.6;
  image.values.assign(image.pixel_count(), 0.0f);
  for (size_t z = 0; z < image.size[2]; ++z) {
    for (size_t y = 0; y < image.size[1]; ++y) {
      for (size_t x = 0; x < image.size[0]; ++x) {
        const double px = image.origin[0] + 0.8 * x, py = image.origin[1] + 0.8 * y,
                     pz = image.origin[2] + 0.8 * z;
        const double r = px * px / (18.0 * 18) + py * py / (13.0 * 13) + pz * pz / (11.0 * 11);
        image.values[(z * image.size[1] + y) * image.size[0] + x] = r <= 1 ? 1.0f : 0.0f;
      }
    }
  }
  Isosurface surface;
  Diagnostics diag;
  ASSERT_EQ(extract_isosurface(image, 0.5, 0, &surface, diag), Status::kOk) << diag.message();
  query::QueryDevice device;
  ASSERT_EQ(device.create(2, diag), Status::kOk);
  query::HeapScene scene;
  ASSERT_EQ(
      scene.build(device, surface.positions.data(),
                  static_cast<uint32_t>(surface.positions.size() / 3), surface.triangles, diag),
      Status::kOk)
      << diag.message();
  const Camera camera =
      look_at(Eigen::Vector3d(-150, 300, -480), Eigen::Vector3d(0, 0, 0), 64, 1.0);
  std::vector<float> thickness(64 * 64), drr(64 * 64);
  ASSERT_EQ(
      thickness_image(scene.scene(), camera, thickness.data(), thickness.size(), nullptr, diag),
      Status::kOk);
  VolumeView volume;
  volume.values = image.values.data();
  for (int a = 0; a < 3; ++a) {
    volume.size[a] = static_cast<uint32_t>(image.size[a]);
    volume.spacing[a] = image.spacing[a];
    volume.origin[a] = image.origin[a];
  }
  ThreadPool pool;
  ASSERT_EQ(pool.start(2, diag), Status::kOk);
  ASSERT_EQ(drr_line_integrals(volume, camera, {}, drr.data(), drr.size(), &pool, nullptr, diag),
            Status::kOk);
  // Where the ray crosses the ellipsoid steeply (it passes deeper than a quarter inside:
  // 1 - the quadric's minimum along it > 0.25), both are the path length through the half
  // level of the trilinear and of the tetrahedral interpolant: they differ by the gap between
  // those level sets at the two crossings, a fraction of a voxel each.
  double sum = 0, worst = 0;
  size_t deep = 0, missed = 0;
  const double axes[3] = {18, 13, 11};
  for (uint32_t y = 0; y < 64; ++y) {
    for (uint32_t x = 0; x < 64; ++x) {
      double o[3], d[3];
      back_project(camera, x, y, o, d);
      // Minimum of sum (o + t d)_k^2 / a_k^2 over t, for the ellipsoid and for it grown by
      // two voxels (beyond which the interpolant is 0).
      auto least = [&](double grow) {
        double qa = 0, qb = 0, qc = 0;
        for (int k = 0; k < 3; ++k) {
          const double inv = 1 / ((axes[k] + grow) * (axes[k] + grow));
          qa += d[k] * d[k] * inv;
          qb += 2 * o[k] * d[k] * inv;
          qc += o[k] * o[k] * inv;
        }
        return qc - qb * qb / (4 * qa);
      };
      const size_t i = size_t{y} * 64 + x;
      if (least(2 * 0.8) > 1) {
        EXPECT_EQ(drr[i], 0.0f) << x << ", " << y;
        EXPECT_EQ(thickness[i], 0.0f) << x << ", " << y;
        ++missed;
      }
      if (1 - least(0) <= 0.25) continue;
      const double e = std::fabs(drr[i] - thickness[i]);
      EXPECT_LT(e, 0.8) << x << ", " << y;  // one voxel
      sum += e;
      worst = std::max(worst, e);
      ++deep;
    }
  }
  EXPECT_GT(missed, 400u);
  EXPECT_GT(deep, 400u);
  EXPECT_LT(sum / deep, 0.2);  // a quarter voxel on average
  std::printf("isosurface: %zu rays, mean |DRR - thickness| %.3f mm, max %.3f mm\n", deep,
              sum / deep, worst);
}

TEST(XrayDrr, OneAndTwoThreadsAgreeAndNothingIsAllocated) {
  Grid g = make_grid(20, 20, 20, Eigen::Vector3d(2, 2, 2), Eigen::Matrix3d::Identity(),
                     Eigen::Vector3d(-19, -19, -19));
  for (size_t i = 0; i < g.values.size(); ++i) g.values[i] = static_cast<float>((i * 37) % 11);
  const Camera camera = look_at(Eigen::Vector3d(0, -600, 30), Eigen::Vector3d(0, 0, 0), 40, 2.0);
  std::vector<float> a(40 * 40), b(40 * 40);
  Diagnostics diag;
  ThreadPool pool;
  ASSERT_EQ(pool.start(2, diag), Status::kOk);
  DrrOptions options;
  options.scale = 0.001;
  {
    test::AllocationCounter counter;
    ASSERT_EQ(
        drr_line_integrals(g.view, camera, options, a.data(), a.size(), nullptr, nullptr, diag),
        Status::kOk);
    ASSERT_EQ(drr_line_integrals(g.view, camera, options, b.data(), b.size(), &pool, nullptr, diag),
              Status::kOk);
    drr_intensity(a.data(), a.size(), 1.0, a.data());
    drr_intensity(b.data(), b.size(), 1.0, b.data());
    EXPECT_EQ(counter.allocations(), 0u);
  }
  EXPECT_EQ(a, b);
}

TEST(XrayDrr, BadInputIsRefusedByName) {
  Grid g = make_grid(4, 4, 4, Eigen::Vector3d(1, 1, 1), Eigen::Matrix3d::Identity(),
                     Eigen::Vector3d(0, 0, 0));
  const Camera camera = look_at(Eigen::Vector3d(0, -600, 0), Eigen::Vector3d(0, 0, 0), 8, 1.0);
  std::vector<float> out(64);
  Diagnostics diag;
  auto expect = [&](const VolumeView& v, const Camera& c, const DrrOptions& o, size_t count,
                    Status status, const char* word) {
    EXPECT_EQ(drr_line_integrals(v, c, o, out.data(), count, nullptr, nullptr, diag), status);
    EXPECT_NE(std::string(diag.message()).find(word), std::string::npos) << diag.message();
  };
  expect(g.view, camera, {}, 63, Status::kBufferTooSmall, "63");
  VolumeView v = g.view;
  v.size[1] = 0;
  expect(v, camera, {}, 64, Status::kInvalidArgument, "size[1]");
  v = g.view;
  v.spacing[2] = -1;
  expect(v, camera, {}, 64, Status::kInvalidArgument, "spacing[2]");
  v = g.view;
  v.axis[2][0] = 1;
  v.axis[2][2] = 0;
  expect(v, camera, {}, 64, Status::kInvalidArgument, "span");
  v = g.view;
  v.values = nullptr;
  expect(v, camera, {}, 64, Status::kNullArgument, "values");
  DrrOptions o;
  o.step = -1;
  expect(g.view, camera, o, 64, Status::kInvalidArgument, "step");
  Camera bad = camera;
  bad.pixel_size[0] = 0;
  EXPECT_NE(drr_line_integrals(g.view, bad, {}, out.data(), 64, nullptr, nullptr, diag),
            Status::kOk);
  EXPECT_NE(std::string(diag.message()).find("DRR"), std::string::npos) << diag.message();
}

}  // namespace
}  // namespace ssm::xray
