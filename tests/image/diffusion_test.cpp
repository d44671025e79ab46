// Nonlinear isotropic diffusion (eq. 5.3-5.4, AOS), Gaussian smoothing and gradient magnitude:
// a constant volume stays constant, the sum of the values is conserved and no value leaves the
// input's range (the discrete maximum principle) with the large time step of Table 5.1, a noisy
// step edge stays sharp where a Gaussian blur of the same diffusion time (sigma = sqrt(2 t))
// smears it while the noise is smoothed away, the flux g(s) s peaks at s = lambda (Weickert's
// C_4 = 3.315), and the gradient magnitude of a linear ramp is its analytic slope.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "image/diffusion.h"
#include "support/volumes.h"

namespace ssm {
namespace {

Image volume(size_t nx, size_t ny, size_t nz, double sx, double sy, double sz) {
  return test::zero_volume(nx, ny, nz, sx, sy, sz);
}

float& at(Image& image, size_t x, size_t y, size_t z) { return test::voxel(image, x, y, z); }

TEST(Diffusion, TableFiveOneParameters) {
  const DiffusionParameters one = table51_pass(1), two = table51_pass(2);
  EXPECT_EQ(one.time, 30);
  EXPECT_EQ(one.time_step, 5);
  EXPECT_EQ(one.sigma, 3);
  EXPECT_EQ(two.sigma, 1);
  EXPECT_EQ(two.time, 30);
  // eq. 5.4 as printed, g(s) = 1 - exp(-3.315 / (s / 10)^4) with s = |grad u_sigma|^2 and
  // Table 5.1's lambda = 10, is the diffusivity of both passes
  for (const DiffusionParameters& pass : {one, two}) {
    for (double gradient : {0.5, 2.0, 3.0, 3.5, 5.0, 9.3, 20.0}) {
      const double s = gradient * gradient;
      const double printed = 1 - std::exp(-3.315 / std::pow(s / 10, 4));
      EXPECT_NEAR(diffusivity(gradient, pass.lambda), printed, 1e-12) << gradient;
    }
  }
}

TEST(Diffusion, FluxPeaksAtLambda) {
  const double lambda = 10;
  EXPECT_EQ(diffusivity(0, lambda), 1.0);
  EXPECT_NEAR(diffusivity(lambda, lambda), 1 - std::exp(-3.315), 1e-12);
  auto flux = [&](double s) { return s * diffusivity(s, lambda); };
  double best = 0, best_s = 0;
  for (double s = 0.1; s < 30; s += 0.001) {
    if (flux(s) > best) {
      best = flux(s);
      best_s = s;
    }
    EXPECT_LE(diffusivity(s + 0.001, lambda), diffusivity(s, lambda));  // decreasing
  }
  EXPECT_NEAR(best_s, lambda, 0.01);
}

TEST(Diffusion, ConstantVolumeStaysConstant) {
  Image image = volume(20, 16, 12, 0.6, 0.6, 1.3);
  for (float& v : image.values) v = 42.5f;
  Diagnostics diag;
  for (int pass = 1; pass <= 2; ++pass) {
    ASSERT_EQ(diffuse(&image, table51_pass(pass), diag), Status::kOk) << diag.message();
  }
  for (const float v : image.values) ASSERT_NEAR(v, 42.5f, 1e-4f);
}

TEST(Diffusion, ConservesMassAndStaysWithinTheInputRange) {
  Image image = volume(24, 20, 10, 0.617, 0.617, 1.333);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-100, 200);
  for (float& v : image.values) v = u(rng);
  double sum0 = 0, lo = 1e30, hi = -1e30, var0 = 0;
  for (const float v : image.values) {
    sum0 += v;
    lo = std::min(lo, static_cast<double>(v));
    hi = std::max(hi, static_cast<double>(v));
  }
  for (const float v : image.values)
    var0 += (v - sum0 / image.values.size()) * (v - sum0 / image.values.size());
  ThreadPool pool;
  Diagnostics diag;
  ASSERT_EQ(pool.start(2, diag), Status::kOk);
  for (int pass = 1; pass <= 2; ++pass) {
    ASSERT_EQ(diffuse(&image, table51_pass(pass), diag, &pool), Status::kOk) << diag.message();
  }
  double sum = 0, var = 0;
  for (const float v : image.values) {
    sum += v;
    ASSERT_GE(v, lo - 1e-3);
    ASSERT_LE(v, hi + 1e-3);
  }
  for (const float v : image.values)
    var += (v - sum / image.values.size()) * (v - sum / image.values.size());
  EXPECT_NEAR(sum, sum0, 1e-5 * std::fabs(sum0) + 1e-2);
  EXPECT_LT(var, 0.5 * var0);  // the filter did smooth
}

TEST(Diffusion, KeepsAStepEdgeThatAGaussianBlurOfTheSameTimeSmears) {
  Image step = volume(32, 10, 10, 1, 1, 1);
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0, 3);
  for (size_t z = 0; z < 10; ++z) {
    for (size_t y = 0; y < 10; ++y) {
      for (size_t x = 0; x < 32; ++x) at(step, x, y, z) = (x >= 16 ? 100.0f : 0.0f) + noise(rng);
    }
  }
  auto profile = [](Image& image, size_t x) {
    double sum = 0;
    for (size_t z = 0; z < 10; ++z) {
      for (size_t y = 0; y < 10; ++y) sum += at(image, x, y, z);
    }
    return sum / 100;
  };
  auto noise_sd = [](Image& image) {  // in the flat part x < 10
    double sum = 0, sum2 = 0;
    size_t n = 0;
    for (size_t z = 0; z < 10; ++z) {
      for (size_t y = 0; y < 10; ++y) {
        for (size_t x = 0; x < 10; ++x) {
          sum += at(image, x, y, z);
          sum2 += at(image, x, y, z) * at(image, x, y, z);
          ++n;
        }
      }
    }
    return std::sqrt(sum2 / n - (sum / n) * (sum / n));
  };
  Image diffused = step, blurred = step;
  Diagnostics diag;
  const DiffusionParameters p = table51_pass(2);
  ASSERT_EQ(diffuse(&diffused, p, diag), Status::kOk);
  ASSERT_EQ(gaussian_smooth(&blurred, std::sqrt(2 * p.time), diag), Status::kOk);
  const double jump_diffused = profile(diffused, 18) - profile(diffused, 13);
  const double jump_blurred = profile(blurred, 18) - profile(blurred, 13);
  std::printf(
      "edge jump over 5 voxels: diffusion %.1f, Gaussian %.1f (of 100); noise SD %.2f -> "
      "%.2f\n",
      jump_diffused, jump_blurred, noise_sd(step), noise_sd(diffused));
  EXPECT_GT(jump_diffused, 90);
  EXPECT_LT(jump_blurred, 50);
  EXPECT_LT(noise_sd(diffused), 0.5 * noise_sd(step));
}

TEST(Diffusion, GradientMagnitudeOfALinearRampIsItsSlope) {
  Image ramp = volume(9, 7, 5, 0.5, 1.0, 2.0);
  for (size_t z = 0; z < 5; ++z) {
    for (size_t y = 0; y < 7; ++y) {
      for (size_t x = 0; x < 9; ++x) {
        at(ramp, x, y, z) = static_cast<float>(2 * (x * 0.5) - 3 * (y * 1.0) + 0.5 * (z * 2.0));
      }
    }
  }
  Image g;
  Diagnostics diag;
  ASSERT_EQ(gradient_magnitude(ramp, &g, diag), Status::kOk);
  for (const float v : g.values) ASSERT_NEAR(v, std::sqrt(4 + 9 + 0.25), 1e-5);
  // Smoothing keeps a linear ramp in the interior (symmetric kernel), far from the border.
  Image smoothed = volume(40, 3, 3, 1, 1, 1);
  for (size_t z = 0; z < 3; ++z) {
    for (size_t y = 0; y < 3; ++y) {
      for (size_t x = 0; x < 40; ++x) at(smoothed, x, y, z) = static_cast<float>(x);
    }
  }
  ASSERT_EQ(gaussian_smooth(&smoothed, 2.0, diag), Status::kOk);
  for (size_t x = 7; x < 33; ++x) EXPECT_NEAR(at(smoothed, x, 1, 1), x, 1e-4);
}

TEST(Diffusion, RefusesBadParameters) {
  Image image = volume(4, 4, 4, 1, 1, 1);
  Diagnostics diag;
  DiffusionParameters p;
  p.time_step = 0;
  EXPECT_EQ(diffuse(&image, p, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("time_step"), std::string::npos);
  p = DiffusionParameters();
  p.lambda = NAN;
  EXPECT_EQ(diffuse(&image, p, diag), Status::kInvalidArgument);
  image.channels = 2;
  EXPECT_EQ(diffuse(&image, DiffusionParameters(), diag), Status::kInvalidArgument);
}

}  // namespace
}  // namespace ssm
