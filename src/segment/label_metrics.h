// Comparison of a segmentation with a reference label map (Lamecker 2008, Sec. 5.5.8, Table
// 5.2; the MICCAI 2007 "3D Segmentation in the Clinic" liver challenge): volumetric overlap
// error, relative volume difference, Dice, and the average, root-mean-square and maximum
// symmetric surface distances, with the challenge's scores.
//
// Definitions (as the challenge computes them, on voxels):
//   VOE = 100 (1 - |A n B| / |A u B|) %,  RVD = 100 (|A| - |B|) / |B| %  (A segmentation,
//   B reference), Dice = 2 |A n B| / (|A| + |B|).
//   Border voxels: object voxels with at least one of their 18 neighbours (faces and edges)
//   outside the object; outside the grid counts as outside. For every border voxel of A the
//   Euclidean distance (mm, by the spacing) to the nearest border voxel centre of B, and vice
//   versa: ASD = the mean of both sets together, RMSSD = the root of the mean square, MSD = the
//   maximum. Distances come from an exact Euclidean distance transform (Felzenszwalb and
//   Huttenlocher's separable lower envelope, with the anisotropic spacing).
// Scores: score_m = max(0, 100 - 25 |m| / m_rater) per metric and the total is their mean, so a
// result as far from the reference as the challenge's second human rater scores 75. m_rater,
// the second rater's mean errors on the challenge's test data: VOE 6.4 %, RVD 4.7 %, ASD 1.0
// mm, RMSSD 1.8 mm, MSD 19 mm (Heimann et al. 2009, IEEE TMI 28(8), "Comparison and evaluation
// of methods for liver segmentation from CT datasets", the challenge's report). The thesis
// prints no reference values, but every score of its Table 5.2 follows from its metric values
// with these (tests/segment/label_metrics_test.cpp checks all 50 within rounding).
//
// The label maps must share size and spacing (the axes are taken as orthogonal). A voxel is in
// the object when its value equals `label`, or, with label < 0, when it is non-zero.
//
// Modelling code: uses the heap.
#pragma once

#include <cstddef>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "image/image.h"

namespace ssm {

struct LabelMetrics {
  size_t segmentation_voxels = 0, reference_voxels = 0, intersection_voxels = 0;
  double volume_overlap_error = 0;        // %
  double relative_volume_difference = 0;  // %, signed
  double dice = 0;
  double average_distance = 0;  // mm (ASD)
  double rms_distance = 0;      // mm (RMSSD)
  double maximum_distance = 0;  // mm (MSD)
  size_t segmentation_border_voxels = 0, reference_border_voxels = 0;
  // The challenge's scores (0..100), and their mean.
  double voe_score = 0, rvd_score = 0, asd_score = 0, rmssd_score = 0, msd_score = 0;
  double total_score = 0;
};

// The second rater's errors that score 75 (see above).
struct RaterReference {
  static constexpr double kVolumeOverlapError = 6.4;
  static constexpr double kRelativeVolumeDifference = 4.7;
  static constexpr double kAverageDistance = 1.0;
  static constexpr double kRmsDistance = 1.8;
  static constexpr double kMaximumDistance = 19.0;
};

// max(0, 100 - 25 |value| / rater).
double challenge_score(double value, double rater);

// Fills `out`. kInvalidArgument when the grids differ, a map is not single-channel 3-D, or the
// reference is empty. An empty segmentation gets VOE 100 %, RVD -100 %, Dice 0, infinite
// distances and score 0.
Status compare_label_maps(const Image& segmentation, const Image& reference, int label,
                          LabelMetrics* out, Diagnostics& diag);

// Squared Euclidean distance (mm^2) of every voxel to the nearest voxel with mask != 0 (an
// infinite value when there is none).
void squared_distance_transform(const std::vector<unsigned char>& mask, const size_t size[3],
                                const double spacing[3], std::vector<double>* out);

// Border voxels (the 18-neighbourhood rule above) of `mask`.
std::vector<unsigned char> border_voxels(const std::vector<unsigned char>& mask,
                                         const size_t size[3]);

}  // namespace ssm
