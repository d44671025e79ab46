// The validation protocol of 3-D shape from X-ray projections (Lamecker 2008, Sec. 7.4,
// Table 7.1) on a corresponded population:
//
//   LI (leave all in)    the model of all shapes fitted to the silhouettes of one of them: tests
//                        the contour distance and the search (ideally zero error);
//   LO (leave one out)   the model of the other shapes fitted to its silhouettes: the real case;
//   SO (surface optim.)  the LO model fitted directly to the shape's surface (the scan fit,
//                        fit/surface_fit.h): the best the LO model can do, LO's bound.
//
// LI and LO run with one projection (coronal, CO) and two (coronal + sagittal, CO-SA), with the
// camera K and the pose T known, as in the thesis. Each reconstruction's error is the symmetric
// surface distance to the true shape (area-weighted mean, median and maximum over the vertex
// samples of both surfaces), and the table gives their mean +- SD over the shapes.
//
// The frame: the shapes are aligned by generalized Procrustes (similarity) and rotated so that
// the mean's principal axes are the coordinate axes (axis 0 the largest spread), centroid at the
// origin; views look along one of these axes, source 600 mm before the centre, detector 400 mm
// behind it, the detector covering 1.5 times the mean's largest extent. Modelling code (heap).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "query/query_device.h"
#include "xray/camera.h"
#include "xray_fit/silhouette_fit.h"

namespace ssm::xray {

// The rows of Table 7.1, in its order.
enum class ProjectionExperiment : int {
  kLeaveAllInCoronal = 0,
  kLeaveAllInTwoViews = 1,
  kLeaveOneOutCoronal = 2,
  kLeaveOneOutTwoViews = 3,
  kSurfaceOptimisation = 4,
};
inline constexpr int kProjectionExperimentCount = 5;
const char* projection_experiment_name(ProjectionExperiment e);  // "LI (CO)", ..., "SO"

// One reconstruction against its truth (mm).
struct SurfaceError {
  double mean = 0;    // area-weighted over both surfaces' vertex samples (ASD)
  double median = 0;  // the distance below which half of that weight lies
  double max = 0;     // the larger directed maximum (Hausdorff distance of the samples)
};

// The symmetric surface distance between a reconstruction and its truth, each a triangle mesh
// (any connectivity): the query engine's exact closest points from the vertex samples of both
// surfaces, weighted by one third of their triangles' area.
[[nodiscard]] Status surface_error(query::QueryDevice& device, std::span<const float> fitted,
                                   std::span<const uint32_t> fitted_triangles,
                                   std::span<const float> truth,
                                   std::span<const uint32_t> truth_triangles, SurfaceError* out,
                                   Diagnostics& diag);

struct ProjectionStudyOptions {
  int coronal_axis = 2;   // principal axis of the aligned mean the coronal view looks along
  int sagittal_axis = 0;  // the sagittal view's axis (differs from coronal_axis)
  uint32_t pixels = 64;   // image width and height at the finest pyramid level
  // The silhouette fit (fit.modes: at most this many, at most the model's modes).
  SilhouetteFitOptions fit;
  std::vector<uint32_t> cases;  // the shapes reconstructed (indices); empty = all
  unsigned threads = 2;         // the surface queries' and the scan fit's threads
};

struct ProjectionStudyCase {
  uint32_t shape = 0;
  std::array<SurfaceError, kProjectionExperimentCount> error;    // by ProjectionExperiment
  std::array<double, kProjectionExperimentCount> contour_rms{};  // px at the end (SO: 0)
  uint32_t evaluations = 0;  // projected instances over the four silhouette fits
};

// Mean and sample SD over the cases of one row's mean, median and maximum error.
struct ProjectionStudyRow {
  double mean = 0, mean_sd = 0;
  double median = 0, median_sd = 0;
  double max = 0, max_sd = 0;
};

struct ProjectionStudyResult {
  std::vector<ProjectionStudyCase> cases;
  std::array<ProjectionStudyRow, kProjectionExperimentCount> rows;
  uint32_t modes_leave_all_in = 0;  // modes fitted
  uint32_t modes_leave_one_out = 0;
  std::array<Camera, 2> cameras;    // coronal, sagittal (finest level)
  double mean_extent = 0;           // the aligned mean's largest extent (mm)
  std::array<double, 3> extents{};  // the aligned mean's extent along each axis (mm)
};

// shapes: n >= 4 shapes of m corresponding points (3 x m, any pose); triangles: their common
// connectivity. kInvalidArgument names what is wrong (too few shapes, sizes, axes, cases, no
// triangles); errors of the fits name the shape and experiment.
[[nodiscard]] Status run_projection_study(std::span<const Eigen::Matrix3Xd> shapes,
                                          std::span<const uint32_t> triangles,
                                          const ProjectionStudyOptions& options,
                                          ProjectionStudyResult* result, Diagnostics& diag);

}  // namespace ssm::xray
