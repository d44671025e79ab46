// The simulated contrast CT (simulated_ct.h): on a ball-shaped liver the tissue means and the
// noise SD are the ones asked for, the tumour sits inside the liver where it is deepest, the
// boundary voxels carry partial-volume values between the tissues, the ground truth is the
// liver label with the tumour, and a seed gives one image; on the real liver label map of
// libcgal-demo the same holds at full size.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <unistd.h>

#include "image/volume_io.h"
#include "mesh/mesh_test_support.h"
#include "segment/label_metrics.h"
#include "segment/simulated_ct.h"
#include "support/sanitized.h"

namespace ssm {
namespace {

struct Stats {
  double mean = 0, sd = 0;
  size_t count = 0;
};

// Voxels of `truth` == value whose distance to any other truth value is >= depth mm.
Stats interior_stats(const Image& ct, const Image& truth, float value, double depth) {
  std::vector<unsigned char> other(truth.values.size());
  for (size_t i = 0; i < other.size(); ++i) other[i] = truth.values[i] != value;
  std::vector<double> d2;
  squared_distance_transform(other, truth.size, truth.spacing, &d2);
  double sum = 0, sum2 = 0;
  Stats s;
  for (size_t i = 0; i < other.size(); ++i) {
    if (other[i] || d2[i] < depth * depth) continue;
    sum += ct.values[i];
    sum2 += static_cast<double>(ct.values[i]) * ct.values[i];
    ++s.count;
  }
  s.mean = sum / s.count;
  s.sd = std::sqrt(sum2 / s.count - s.mean * s.mean);
  return s;
}

Image ball_liver() {
  Image labels;
  labels.dimension = 3;
  labels.size[0] = 64;
  labels.size[1] = 60;
  labels.size[2] = 36;
  labels.spacing[0] = labels.spacing[1] = 0.8;
  labels.spacing[2] = 1.5;
  labels.values.assign(labels.pixel_count(), 0.0f);
  for (size_t z = 0; z < 36; ++z) {
    for (size_t y = 0; y < 60; ++y) {
      for (size_t x = 0; x < 64; ++x) {
        const double lx = x * 0.8 - 22, ly = y * 0.8 - 24, lz = z * 1.5 - 27;
        const double ox = x * 0.8 - 40, oy = y * 0.8 - 24, oz = z * 1.5 - 27;
        float& v = labels.values[(z * 60 + y) * 64 + x];
        if (lx * lx + ly * ly + lz * lz < 15 * 15)
          v = 255;
        else if (ox * ox + oy * oy + oz * oz < 5 * 5)
          v = 127;
      }
    }
  }
  return labels;
}

TEST(SimulatedCt, TissueMeansNoiseTumourAndPartialVolumeOnABallLiver) {
  const Image labels = ball_liver();
  SimulatedCtOptions options;
  options.tumour_radius = 6;
  options.body_margin = 0;  // so that the grid's corners are air
  Image ct, truth;
  SimulatedCtReport report;
  Diagnostics diag;
  ASSERT_EQ(simulate_contrast_ct(labels, options, &ct, &truth, diag, &report), Status::kOk)
      << diag.message();
  EXPECT_EQ(ct.stored_type, PixelType::kInt16);
  // The deepest liver voxel of a ball of radius 15 is its centre (22, 24, 27), ~15 mm deep.
  EXPECT_NEAR(report.tumour_center[0], 22, 0.8);
  EXPECT_NEAR(report.tumour_center[1], 24, 0.8);
  EXPECT_NEAR(report.tumour_center[2], 27, 1.5);
  EXPECT_NEAR(report.liver_depth, 15, 1.5);
  EXPECT_EQ(report.tumour_radius, 6);
  // Ground truth: the liver label, the tumour inside it.
  size_t liver = 0, tumour = 0;
  for (size_t i = 0; i < labels.values.size(); ++i) {
    EXPECT_EQ(truth.values[i] != 0, labels.values[i] == 255) << i;
    liver += truth.values[i] == 1;
    tumour += truth.values[i] == 2;
  }
  EXPECT_EQ(tumour, report.tumour_voxels);
  const double ball = 4.0 / 3 * M_PI * 216 / (0.8 * 0.8 * 1.5);
  EXPECT_NEAR(static_cast<double>(tumour), ball, 0.1 * ball);
  // Tissue means and noise away from the edges (the PSF has no effect there).
  const Stats parenchyma = interior_stats(ct, truth, 1, 3);
  const Stats lesion = interior_stats(ct, truth, 2, 3);
  std::printf("liver %.2f +- %.2f HU (%zu voxels), tumour %.2f +- %.2f HU (%zu)\n", parenchyma.mean,
              parenchyma.sd, parenchyma.count, lesion.mean, lesion.sd, lesion.count);
  // Within 4 standard errors of the noise.
  EXPECT_NEAR(parenchyma.mean, 110, 4 * 15 / std::sqrt(parenchyma.count));
  EXPECT_NEAR(parenchyma.sd, 15, 4 * 15 / std::sqrt(2.0 * parenchyma.count));
  EXPECT_NEAR(lesion.mean, 45, 4 * 15 / std::sqrt(lesion.count));
  // Partial volume: liver voxels next to the tumour, averaged, lie between the two tissues.
  double sum = 0;
  size_t count = 0;
  for (size_t i = 0; i < truth.values.size(); ++i) {
    if (truth.values[i] != 1) continue;
    const size_t x = i % 64, y = i / 64 % 60, z = i / (64 * 60);
    const double dx = x * 0.8 - report.tumour_center[0], dy = y * 0.8 - report.tumour_center[1],
                 dz = z * 1.5 - report.tumour_center[2];
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (r > 6 && r < 6.8) {
      sum += ct.values[i];
      ++count;
    }
  }
  ASSERT_GT(count, 50u);
  EXPECT_GT(sum / count, 45 + 10);
  EXPECT_LT(sum / count, 110 - 5);
  // Air outside the body (a corner of the grid), the same image from the same seed, another from
  // another.
  EXPECT_NEAR(ct.values[0], -1000, 5 * 15);
  EXPECT_NEAR(ct.values.back(), -1000, 5 * 15);
  Image again, again_truth;
  ASSERT_EQ(simulate_contrast_ct(labels, options, &again, &again_truth, diag), Status::kOk);
  EXPECT_EQ(again.values, ct.values);
  options.seed = 2;
  ASSERT_EQ(simulate_contrast_ct(labels, options, &again, &again_truth, diag), Status::kOk);
  EXPECT_NE(again.values, ct.values);
  EXPECT_EQ(again_truth.values, truth.values);
}

TEST(SimulatedCt, RefusesAMapWithoutLiver) {
  Image labels = ball_liver();
  for (float& v : labels.values) v = v == 255 ? 0 : v;
  Image ct, truth;
  Diagnostics diag;
  EXPECT_EQ(simulate_contrast_ct(labels, {}, &ct, &truth, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("liver label 255"), std::string::npos);
}

// data/images/liver.inr.gz of libcgal-demo, extracted into the build tree once.
std::string cgal_liver() {
  const std::filesystem::path root =
      std::filesystem::path(SSM_BINARY_DIR) / "test_data" / "cgal-liver";
  const std::filesystem::path file = root / "data" / "images" / "liver.inr.gz";
  if (!std::filesystem::exists(file)) {
    EXPECT_TRUE(std::filesystem::exists(test::kCgalDataTarball))
        << "install libcgal-demo (scripts/setup)";
    const std::string staging = root.string() + ".tmp." + std::to_string(::getpid());
    std::filesystem::create_directories(staging);
    const std::string command = std::string("tar -xzf ") + test::kCgalDataTarball + " -C '" +
                                staging + "' data/images/liver.inr.gz";
    EXPECT_EQ(std::system(command.c_str()), 0) << command;
    std::error_code ignored;
    std::filesystem::rename(staging, root, ignored);
    std::filesystem::remove_all(staging, ignored);
  }
  return file.string();
}

TEST(SimulatedCt, TheRealLiverLabelMap) {
  Image labels;
  Diagnostics diag;
  ASSERT_EQ(read_volume(cgal_liver().c_str(), &labels, diag), Status::kOk) << diag.message();
  ASSERT_EQ(labels.size[0], 438u);
  ASSERT_EQ(labels.size[1], 353u);
  ASSERT_EQ(labels.size[2], 165u);
  EXPECT_NEAR(labels.spacing[0], 0.617, 0.001);
  EXPECT_NEAR(labels.spacing[2], 1.333, 0.001);
  if (test::kSanitized) {
    // Under the sanitizers: every second voxel on each axis (the same liver, 1/8 the voxels).
    Image half = labels;
    for (int a = 0; a < 3; ++a) {
      half.size[a] = labels.size[a] / 2;
      half.spacing[a] = 2 * labels.spacing[a];
    }
    half.values.resize(half.pixel_count());
    for (size_t z = 0; z < half.size[2]; ++z) {
      for (size_t y = 0; y < half.size[1]; ++y) {
        for (size_t x = 0; x < half.size[0]; ++x) {
          half.values[(z * half.size[1] + y) * half.size[0] + x] =
              labels.values[((2 * z) * labels.size[1] + 2 * y) * labels.size[0] + 2 * x];
        }
      }
    }
    labels = std::move(half);
  }
  Image ct, truth;
  SimulatedCtReport report;
  ASSERT_EQ(simulate_contrast_ct(labels, {}, &ct, &truth, diag, &report), Status::kOk)
      << diag.message();
  const Stats parenchyma = interior_stats(ct, truth, 1, 3);
  const Stats lesion = interior_stats(ct, truth, 2, 3);
  std::printf(
      "liver.inr: liver %zu voxels, deepest %.1f mm, tumour r %.1f mm at (%.1f, %.1f, "
      "%.1f) %zu voxels; HU liver %.1f +- %.1f, tumour %.1f +- %.1f\n",
      report.liver_voxels, report.liver_depth, report.tumour_radius, report.tumour_center[0],
      report.tumour_center[1], report.tumour_center[2], report.tumour_voxels, parenchyma.mean,
      parenchyma.sd, lesion.mean, lesion.sd);
  EXPECT_EQ(report.tumour_radius, 15);  // the liver is thicker than 25 mm somewhere
  EXPECT_NEAR(parenchyma.mean, 110, 4 * 15 / std::sqrt(parenchyma.count));
  EXPECT_NEAR(parenchyma.sd, 15, 4 * 15 / std::sqrt(2.0 * parenchyma.count));
  EXPECT_NEAR(lesion.mean, 45, 4 * 15 / std::sqrt(lesion.count));
  // The truth against the label map: the liver label, everywhere.
  Image liver_only = labels;
  for (float& v : liver_only.values) v = v == 255 ? 1.0f : 0.0f;
  LabelMetrics m;
  ASSERT_EQ(compare_label_maps(truth, liver_only, -1, &m, diag), Status::kOk);
  EXPECT_EQ(m.volume_overlap_error, 0);
}

}  // namespace
}  // namespace ssm
