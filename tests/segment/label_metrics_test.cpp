// Label-map metrics and the MICCAI 2007 scores (Sec. 5.5.8, Table 5.2): every metric against a
// brute-force computation on small random label maps with anisotropic voxels, the distance
// transform against brute force, concentric voxelised spheres against the analytic volumes and
// the 3 mm between their surfaces, and the scores of the thesis's Table 5.2 recomputed from its
// printed metric values within their rounding.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "segment/label_metrics.h"
#include "support/volumes.h"

namespace ssm {
namespace {

Image label_map(size_t nx, size_t ny, size_t nz, double sx, double sy, double sz) {
  return test::zero_volume(nx, ny, nz, sx, sy, sz);
}

// Random blobs: a union of random balls, labelled `label`.
void add_blobs(Image* image, unsigned seed, float label) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  for (int ball = 0; ball < 4; ++ball) {
    const double c[3] = {u(rng) * image->size[0], u(rng) * image->size[1], u(rng) * image->size[2]};
    const double r = 1.5 + 3 * u(rng);
    for (size_t z = 0; z < image->size[2]; ++z) {
      for (size_t y = 0; y < image->size[1]; ++y) {
        for (size_t x = 0; x < image->size[0]; ++x) {
          const double d = std::hypot(x - c[0], y - c[1], z - c[2]);
          if (d < r) image->values[(z * image->size[1] + y) * image->size[0] + x] = label;
        }
      }
    }
  }
}

struct Voxel {
  long x, y, z;
};

// Border voxels by the definition, coded again: an object voxel with one of its 18 neighbours
// (offsets with one or two non-zero coordinates) outside the object or the grid.
std::vector<Voxel> brute_border(const Image& image, float label) {
  std::vector<Voxel> out;
  const long n[3] = {static_cast<long>(image.size[0]), static_cast<long>(image.size[1]),
                     static_cast<long>(image.size[2])};
  auto in = [&](long x, long y, long z) {
    return x >= 0 && y >= 0 && z >= 0 && x < n[0] && y < n[1] && z < n[2] &&
           image.values[static_cast<size_t>((z * n[1] + y) * n[0] + x)] == label;
  };
  std::vector<Voxel> offsets;
  for (long dz = -1; dz <= 1; ++dz) {
    for (long dy = -1; dy <= 1; ++dy) {
      for (long dx = -1; dx <= 1; ++dx) {
        const long nonzero = (dx != 0) + (dy != 0) + (dz != 0);
        if (nonzero == 1 || nonzero == 2) offsets.push_back({dx, dy, dz});
      }
    }
  }
  EXPECT_EQ(offsets.size(), 18u);
  for (long z = 0; z < n[2]; ++z) {
    for (long y = 0; y < n[1]; ++y) {
      for (long x = 0; x < n[0]; ++x) {
        if (!in(x, y, z)) continue;
        for (const Voxel& o : offsets) {
          if (!in(x + o.x, y + o.y, z + o.z)) {
            out.push_back({x, y, z});
            break;
          }
        }
      }
    }
  }
  return out;
}

double distance(const Voxel& a, const Voxel& b, const double s[3]) {
  return std::sqrt(std::pow((a.x - b.x) * s[0], 2) + std::pow((a.y - b.y) * s[1], 2) +
                   std::pow((a.z - b.z) * s[2], 2));
}

TEST(LabelMetrics, AgreeWithBruteForceOnRandomBlobs) {
  for (unsigned seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE(seed);
    Image reference = label_map(14, 11, 9, 0.8, 0.8, 2.0);
    Image segmentation = reference;
    add_blobs(&reference, seed, 3);
    add_blobs(&segmentation, seed + 100, 3);
    add_blobs(&segmentation, seed + 200, 7);  // another label, not counted
    LabelMetrics m;
    Diagnostics diag;
    const Status status = compare_label_maps(segmentation, reference, 3, &m, diag);
    size_t va = 0, vb = 0, vi = 0;
    for (size_t i = 0; i < reference.values.size(); ++i) {
      va += segmentation.values[i] == 3;
      vb += reference.values[i] == 3;
      vi += segmentation.values[i] == 3 && reference.values[i] == 3;
    }
    if (vb == 0) {
      EXPECT_EQ(status, Status::kInvalidArgument);
      continue;
    }
    ASSERT_EQ(status, Status::kOk) << diag.message();
    if (va == 0) continue;
    EXPECT_EQ(m.segmentation_voxels, va);
    EXPECT_EQ(m.reference_voxels, vb);
    EXPECT_EQ(m.intersection_voxels, vi);
    EXPECT_NEAR(m.volume_overlap_error, 100.0 * (1 - double(vi) / double(va + vb - vi)), 1e-9);
    EXPECT_NEAR(m.relative_volume_difference, 100.0 * (double(va) - double(vb)) / double(vb), 1e-9);
    EXPECT_NEAR(m.dice, 2.0 * vi / double(va + vb), 1e-12);
    const std::vector<Voxel> ba = brute_border(segmentation, 3), bb = brute_border(reference, 3);
    EXPECT_EQ(m.segmentation_border_voxels, ba.size());
    EXPECT_EQ(m.reference_border_voxels, bb.size());
    double sum = 0, sum2 = 0, maximum = 0;
    for (const auto* pair : {&ba, &bb}) {
      const std::vector<Voxel>& from = *pair;
      const std::vector<Voxel>& to = pair == &ba ? bb : ba;
      for (const Voxel& a : from) {
        double best = INFINITY;
        for (const Voxel& b : to) best = std::min(best, distance(a, b, reference.spacing));
        sum += best;
        sum2 += best * best;
        maximum = std::max(maximum, best);
      }
    }
    const double count = static_cast<double>(ba.size() + bb.size());
    EXPECT_NEAR(m.average_distance, sum / count, 1e-9);
    EXPECT_NEAR(m.rms_distance, std::sqrt(sum2 / count), 1e-9);
    EXPECT_NEAR(m.maximum_distance, maximum, 1e-9);
    EXPECT_GT(m.maximum_distance, 0);
  }
}

TEST(LabelMetrics, DistanceTransformIsExact) {
  const size_t size[3] = {13, 9, 7};
  const double spacing[3] = {0.6, 1.1, 2.3};
  std::mt19937 rng(4);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<unsigned char> mask(13 * 9 * 7, 0);
    for (int k = 0; k < 1 + trial * 3; ++k) mask[rng() % mask.size()] = 1;
    std::vector<double> d2;
    squared_distance_transform(mask, size, spacing, &d2);
    for (size_t i = 0; i < mask.size(); ++i) {
      const Voxel p{static_cast<long>(i % 13), static_cast<long>(i / 13 % 9),
                    static_cast<long>(i / 117)};
      double best = INFINITY;
      for (size_t j = 0; j < mask.size(); ++j) {
        if (!mask[j]) continue;
        const Voxel q{static_cast<long>(j % 13), static_cast<long>(j / 13 % 9),
                      static_cast<long>(j / 117)};
        const double d = distance(p, q, spacing);
        best = std::min(best, d * d);
      }
      ASSERT_NEAR(d2[i], best, 1e-9) << trial << " " << i;
    }
  }
  std::vector<unsigned char> empty(13 * 9 * 7, 0);
  std::vector<double> d2;
  squared_distance_transform(empty, size, spacing, &d2);
  EXPECT_TRUE(std::isinf(d2[0]));
}

TEST(LabelMetrics, ConcentricSpheresMatchTheAnalyticVolumesAndGap) {
  const double h = 0.5, r_inner = 20, r_outer = 23;
  const size_t n = 110;
  Image inner = label_map(n, n, n, h, h, h), outer = inner;
  const double c = (n - 1) * h / 2;
  for (size_t z = 0; z < n; ++z) {
    for (size_t y = 0; y < n; ++y) {
      for (size_t x = 0; x < n; ++x) {
        const double d = std::hypot(x * h - c, y * h - c, z * h - c);
        const size_t i = (z * n + y) * n + x;
        inner.values[i] = d <= r_inner ? 1.0f : 0.0f;
        outer.values[i] = d <= r_outer ? 1.0f : 0.0f;
      }
    }
  }
  LabelMetrics m;
  Diagnostics diag;
  ASSERT_EQ(compare_label_maps(inner, outer, 1, &m, diag), Status::kOk) << diag.message();
  const double ratio = std::pow(r_inner / r_outer, 3);
  std::printf(
      "spheres r 20 / 23 mm at 0.5 mm: VOE %.3f %% (analytic %.3f), RVD %.3f %%, ASD %.3f "
      "mm, RMSSD %.3f, MSD %.3f\n",
      m.volume_overlap_error, 100 * (1 - ratio), m.relative_volume_difference, m.average_distance,
      m.rms_distance, m.maximum_distance);
  EXPECT_NEAR(m.volume_overlap_error, 100 * (1 - ratio), 0.5);
  EXPECT_NEAR(m.relative_volume_difference, 100 * (ratio - 1), 0.5);
  EXPECT_NEAR(m.dice, 2 * ratio / (1 + ratio), 0.005);
  // Border voxels lie within one voxel inside each sphere's surface: the gap is 3 mm +- h.
  EXPECT_NEAR(m.average_distance, 3.0, h);
  EXPECT_NEAR(m.rms_distance, 3.0, h);
  EXPECT_NEAR(m.maximum_distance, 3.0, 2 * h);
  EXPECT_LE(m.average_distance, m.rms_distance);
  EXPECT_LE(m.rms_distance, m.maximum_distance);
  // A map against itself: no error, full score.
  ASSERT_EQ(compare_label_maps(outer, outer, 1, &m, diag), Status::kOk);
  EXPECT_EQ(m.volume_overlap_error, 0);
  EXPECT_EQ(m.maximum_distance, 0);
  EXPECT_EQ(m.total_score, 100);
}

TEST(LabelMetrics, ScoresReproduceTableFiveTwoOfTheThesis) {
  // Lamecker 2008, Table 5.2: per data set VOE %, score, RVD %, score, ASD mm, score, RMSSD mm,
  // score, MSD mm, score, total score.
  const double table[10][11] = {
      {6.3, 76, -2.3, 88, 0.9, 77, 2.0, 73, 20.6, 73, 77},
      {11.5, 55, -10.8, 43, 1.6, 60, 2.4, 66, 17.0, 78, 60},
      {4.7, 82, -1.6, 91, 0.9, 77, 2.0, 72, 21.4, 72, 79},
      {7.2, 72, -0.5, 98, 1.2, 70, 2.4, 67, 18.4, 76, 76},
      {8.8, 66, -6.1, 68, 1.5, 62, 2.5, 65, 21.5, 72, 66},
      {7.0, 73, -5.6, 70, 1.3, 68, 3.3, 54, 36.5, 52, 63},
      {6.3, 76, -1.9, 90, 1.1, 74, 3.1, 57, 25.6, 66, 73},
      {4.5, 82, -0.2, 99, 0.7, 82, 1.5, 79, 13.5, 82, 85},
      {4.1, 84, -1.0, 95, 0.5, 88, 1.0, 86, 15.9, 79, 86},
      {9.2, 64, -5.7, 70, 1.3, 67, 2.3, 68, 19.1, 75, 69},
  };
  const double rater[5] = {RaterReference::kVolumeOverlapError,
                           RaterReference::kRelativeVolumeDifference,
                           RaterReference::kAverageDistance, RaterReference::kRmsDistance,
                           RaterReference::kMaximumDistance};
  for (int row = 0; row < 10; ++row) {
    double total = 0, total_bound = 0;
    for (int m = 0; m < 5; ++m) {
      const double score = challenge_score(table[row][2 * m], rater[m]);
      // The printed value is rounded to 0.1 (moving the score by up to 25 * 0.05 / rater) and
      // the printed score to 1 (0.5).
      const double bound = 25 * 0.05 / rater[m] + 0.5;
      EXPECT_NEAR(score, table[row][2 * m + 1], bound) << "data set " << row + 1 << " metric " << m;
      total += score / 5;
      total_bound += (bound - 0.5) / 5;
    }
    EXPECT_NEAR(total, table[row][10], total_bound + 0.5) << "data set " << row + 1;
  }
  EXPECT_EQ(challenge_score(2 * RaterReference::kAverageDistance, RaterReference::kAverageDistance),
            50);
  EXPECT_EQ(challenge_score(-RaterReference::kRelativeVolumeDifference,
                            RaterReference::kRelativeVolumeDifference),
            75);
  EXPECT_EQ(challenge_score(100, RaterReference::kVolumeOverlapError), 0);
}

TEST(LabelMetrics, EmptyAndMismatchedMaps) {
  Image reference = label_map(8, 8, 8, 1, 1, 1), segmentation = reference;
  add_blobs(&reference, 9, 1);
  LabelMetrics m;
  Diagnostics diag;
  ASSERT_EQ(compare_label_maps(segmentation, reference, -1, &m, diag), Status::kOk);
  EXPECT_EQ(m.volume_overlap_error, 100);
  EXPECT_EQ(m.relative_volume_difference, -100);
  EXPECT_TRUE(std::isinf(m.average_distance));
  EXPECT_EQ(m.total_score, 0);
  EXPECT_EQ(compare_label_maps(reference, segmentation, -1, &m, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("reference has no voxel"), std::string::npos);
  Image other = label_map(8, 8, 9, 1, 1, 1);
  EXPECT_EQ(compare_label_maps(other, reference, 1, &m, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("axis 2"), std::string::npos);
}

}  // namespace
}  // namespace ssm
