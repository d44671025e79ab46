// The thesis's reconstruction protocol (Lamecker 2008, Sec. 6.3, Table 6.1) on a corresponded
// population of open surfaces (faces): leave one shape out, remove a region of it (a stand-in
// for a defect), build the model of the others (similarity GPA + PCA, model/model_builder.h),
// move the left-out shape rigidly onto the model's mean by its unaffected vertices, fit the
// model to the unaffected part only (Alg. 6.1 with an ROI, fit/surface_fit.h) and measure the
// fitted surface in the defect region against the true shape. The baseline is the others' mean
// shape, fitted with a prior so strong that only the similarity pose moves.
//
// Regions (find_face_regions, on the generalized Procrustes mean of all shapes, so the same
// vertex ids in every shape):
//   forward f = from the centroid of the surface's boundary loop to the centroid of its vertices
//     (a face bulges forward from its rim); nose tip = the vertex farthest along f;
//   lateral l = of the two principal axes across f, the one the mean is mirror-symmetric about;
//   vertical v = the other, pointing away from the end of the face nearer to the nose tip (the
//     nose lies below the face's middle); l is then re-taken as v x f;
//   nose  = vertices within 25 mm of the nose tip;
//   chin  = vertices within 25 mm of the lowest vertex (along v) of the central strip |l| < 15 mm;
//   cheek = vertices within 25 mm of the vertex nearest to the nose tip + 45 mm along l (one side).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "query/distance_summary.h"

namespace ssm::reconstruction {

inline constexpr int kDefectRegionCount = 3;
inline constexpr const char* kDefectRegionNames[kDefectRegionCount] = {"chin", "nose", "cheek"};
inline constexpr double kRegionRadiusMm = 25.0;
inline constexpr double kStripHalfWidthMm = 15.0;
inline constexpr double kCheekOffsetMm = 45.0;
inline constexpr double kBaselineNoiseMm = 1e4;  // prior weight 1e8 / m: the shape stays the mean

struct FaceRegions {
  // masks[r][i] = 1 when vertex i lies in region r (kDefectRegionNames order).
  std::vector<std::vector<uint8_t>> masks;
  uint32_t anchors[kDefectRegionCount] = {0, 0, 0};  // the vertex each region is centred on
  double tip_ahead_mm = 0;                           // nose tip ahead of the centre, along forward
  double chin_to_tip_mm = 0;                         // chin anchor to nose tip
  double cheek_to_tip_mm = 0;                        // cheek anchor to nose tip
  double lateral_mirror_error_mm = 0;   // mean distance of the mirrored mean to itself, about l
  double vertical_mirror_error_mm = 0;  // ... about the other axis across f
  double face_height_mm = 0;            // extent along v
};

// The regions on `mean` (3 x m, mm) with the shapes' triangles (see the file comment).
// kInvalidArgument: the surface has no boundary, or no vertex lies in the central strip.
[[nodiscard]] Status find_face_regions(const Eigen::Matrix3Xd& mean,
                                       const std::vector<uint32_t>& triangles, FaceRegions* regions,
                                       Diagnostics& diag);

// find_face_regions on the generalized Procrustes mean of all `shapes` (3 x m each, mm).
[[nodiscard]] Status population_face_regions(const std::vector<Eigen::Matrix3Xd>& shapes,
                                             const std::vector<uint32_t>& triangles,
                                             FaceRegions* regions, Diagnostics& diag);

// The reconstruction of one region of one left-out shape: the fitted region against the truth.
struct RegionReconstruction {
  query::DistanceSummary distance;  // fitted region -> true surface (Table 6.1)
  double mahalanobis = 0;           // of the fitted shape weights
  std::string verdict;              // fit_verdict_name(), or "not converged"
};

struct DefectStudyOptions {
  size_t left_out = 0;  // leave out only the first N shapes; 0: every shape
};

struct DefectStudyResult {
  // [region][left-out shape]: the model of the others, and the baseline (their mean shape).
  std::vector<std::vector<RegionReconstruction>> fit;
  std::vector<std::vector<RegionReconstruction>> baseline;
};

// shapes: corresponded, 3 x m each (mm), at least 4; names: one per shape, used in messages;
// regions: masks of m vertices (population_face_regions, or any others). kInvalidArgument
// (fewer than 4 shapes, sizes that differ, masks of another size), and the statuses of model
// building, alignment and fitting, each with the shape and region named.
[[nodiscard]] Status defect_study(const std::vector<Eigen::Matrix3Xd>& shapes,
                                  const std::vector<uint32_t>& triangles,
                                  const std::vector<std::string>& names, const FaceRegions& regions,
                                  const DefectStudyOptions& options, DefectStudyResult* result,
                                  Diagnostics& diag);

}  // namespace ssm::reconstruction
