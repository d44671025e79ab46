// Building a statistical shape model from corresponded shapes: generalized Procrustes alignment
// (Alg. 4.1), PCA (Alg. 4.2) and provenance, giving the contents of an .ssm file. This is the
// C++ entry point for `ssmkit build`:
//
//   ssm::model::BuildOptions options;               // similarity GPA, all modes
//   options.pca.variance_fraction = 0.98;
//   options.inputs = {"a.ply", "b.ply"};
//   ssm::model::ModelContents model;
//   SSM_TRY(ssm::model::build_model(shapes, triangles, options, &model, &report, diag));
//   SSM_TRY(ssm::model::write_model_file("out.ssm", model, diag));
//
// Modelling code: uses the heap.
#pragma once

#include <Eigen/Core>
#include <span>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "model/model_file.h"
#include "model/pca.h"
#include "model/procrustes.h"

namespace ssm::model {

struct BuildOptions {
  bool align = true;                // false: the shapes are already in one frame
  ProcrustesOptions alignment;      // kind (default similarity), point weights, tolerance
  PcaOptions pca;                   // route, max_modes, variance_fraction
  std::string builder = "ssmkit";   // provenance: the program or person that built the model
  std::vector<std::string> inputs;  // provenance: the shapes' sources, in order (e.g. file names)
  // provenance: the build date (ISO 8601). Empty = now; fix it (e.g. from SOURCE_DATE_EPOCH) for
  // a model file that is reproducible bit for bit.
  std::string date;
};

struct BuildReport {
  int alignment_iterations = 0;
  double alignment_change = 0;  // the last relative change of the mean
  PcaRoute pca_route = PcaRoute::kAuto;
  size_t rank = 0;           // modes of non-zero variance
  size_t modes = 0;          // modes kept
  double variance_kept = 0;  // their fraction of the total variance
  double seconds_alignment = 0;
  double seconds_pca = 0;
};

// Builds a model from n >= 2 shapes of m corresponding points each (3 x m). `triangles`
// (3 ids per triangle, may be empty) is the reference connectivity stored with the model.
// Metadata written: builder, inputs, date, tool_version, alignment, pca_route,
// variance_fraction. `report` may be null.
[[nodiscard]] Status build_model(std::span<const Eigen::Matrix3Xd> shapes,
                                 std::span<const uint32_t> triangles, const BuildOptions& options,
                                 ModelContents* model, BuildReport* report, Diagnostics& diag);

// The shapes as the columns of a 3m x n matrix (x0 y0 z0 x1 ...), the layout PCA takes.
Eigen::MatrixXd shapes_as_columns(std::span<const Eigen::Matrix3Xd> shapes);

}  // namespace ssm::model
