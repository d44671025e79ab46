// The liver segmentation pipeline of Lamecker 2008, Table 5.1, as a configurable sequence of
// steps with a report after every step, and what it needs around it: block downsampling of
// volumes and a liver shape model built from one label map plus synthetic variation.
//
// Steps (Table 5.1 rows):
//   preprocess  nonlinear diffusion passes (Table 5.1 step 1: two, `table51_pass`)
//   init        T^0: the model's mean (centred at its frame's origin, as Procrustes leaves
//               it) below the right lung (Sec. 5.5.6, `init_lungs`; the image needs lungs),
//               at the image's box centre (Sec. 5.3's generic start) or at a given position
//   estimate    G_L, G_T, d_min from the current surface (Alg. 5.4/5.5); `tumour` false keeps
//               G_T ("recompute G_L, d_min only")
//   ssm         one Alg. 5.1 stage (pose only or pose and `modes` shape modes); g_min from
//               `minimum`: zero, g_L - 3 t_L without tumour / g_T - t_T with tumour (step 8)
//   remesh      scan conversion, interior holes filled, a new surface by marching tetrahedra
//               (step 12): the following free-form steps move that surface
//   cffd        one Alg. 5.2 stage (narrow band around the surface the stage starts from)
//   fill_slices the scan-converted result with every xy-slice's holes filled (step 15)
// A step with `only_without_tumour` is skipped when a tumour range is known (steps 11, 14).
// After every step the surface is scan-converted on the image's grid and, when a reference
// is given, compared with it (Table 5.2's metrics and score).
//
// Modelling code: uses the heap.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "image/diffusion.h"
#include "image/image.h"
#include "model/model_file.h"
#include "segment/label_metrics.h"
#include "segment/initial_position.h"
#include "segment/liver_displacement.h"
#include "segment/model_segmentation.h"

namespace ssm {

enum class StepKind { kPreprocess, kInit, kEstimate, kSsm, kRemesh, kFreeForm, kFillSlices };
enum class MinimumRule { kZero, kLiverOrTumour };

struct PipelineStep {
  StepKind kind = StepKind::kSsm;
  std::string name;  // for the report, e.g. "4 Opt-SSM"
  bool only_without_tumour = false;
  // preprocess: the diffusion passes, in order (Table 5.1 step 1)
  std::vector<DiffusionParameters> passes = {table51_pass(1), table51_pass(2)};
  // init
  bool init_box_centre = true;
  double init_position[3] = {0, 0, 0};  // world mm, when not the box centre
  bool init_lungs = false;  // Sec. 5.5.6: below the right lung (initial_position.h); first
  LungPlacementOptions init_lung;
  // estimate
  bool estimate_tumour = true;
  // ssm / cffd
  MinimumRule minimum = MinimumRule::kZero;
  SsmStageOptions ssm;
  FreeFormOptions cffd;
};

// Table 5.1 for a CT of slice thickness `slice_mm` (step 8's modes: min(50, max(20, -75 z +
// 57.5)) without tumour, min(30, ...) with; the model's mode count caps them). Step 8's mode
// count is decided when the step runs, from whether a tumour is known then.
std::vector<PipelineStep> table51_recipe(double slice_mm);

struct StepRecord {
  std::string name;
  bool skipped = false;
  double seconds = 0;
  bool have_metrics = false;
  LabelMetrics metrics;
  LiverIntensityModel intensities;
  StageReport stage;
  size_t vertices = 0;
};

struct PipelineResult {
  std::vector<StepRecord> steps;
  std::vector<float> positions;  // the final surface
  std::vector<uint32_t> triangles;
  Image labels;    // the final segmentation (uint8, 1 = liver) on the image's grid
  Image filtered;  // the preprocessed image
  ModelState state;
};

// Runs `steps` on `ct` (HU). `reference` (may be null): a label map on the same grid, non-zero
// = liver. `progress` (may be empty) is called after every step.
Status run_liver_pipeline(const Image& ct, const model::ModelView& model,
                          const std::vector<PipelineStep>& steps, const Image* reference,
                          const std::function<void(const StepRecord&)>& progress,
                          PipelineResult* out, Diagnostics& diag);

// Block downsampling by integer factors: the mean of every block (labels: 1 where more than
// half the block is non-zero); voxel centres at the blocks' centres, the same axes.
Image downsample(const Image& image, const int factor[3], bool labels);

// A liver shape model from one label map: its surface (marching tetrahedra on the label map
// downsampled by `factor`, level 0.5 of the block fractions) and `shapes` - 1 synthetic
// variants: each a random anisotropic scaling about the centroid (SD `scale_sd` per axis) and
// a rotation (SD `rotation_sd_deg` about each axis), plus `bumps` smooth normal displacements
// (Gaussian bumps of width `bump_width` mm at random vertices, amplitude SD `bump_sd` mm);
// then similarity Procrustes and PCA (all modes). Seeded: one seed gives one model.
struct SyntheticLiverOptions {
  int label = 255;
  int factor[3] = {4, 4, 2};
  int shapes = 16;
  double scale_sd = 0.06;
  double rotation_sd_deg = 3;
  int bumps = 6;
  double bump_width = 40;
  double bump_sd = 4;
  uint64_t seed = 1;
};
Status build_synthetic_liver_model(const Image& labels, const SyntheticLiverOptions& options,
                                   model::ModelContents* out, Diagnostics& diag);

}  // namespace ssm
