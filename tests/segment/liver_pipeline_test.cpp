// The Table 5.1 pipeline on a small simulated case whose truth is known: an ellipsoidal
// "liver" label map (off the grid's centre, so the initial position matters), its simulated
// contrast CT (simulated_ct.h, with the tumour), and a liver model built from that label map
// plus synthetic variation. The MICCAI score rises from the initial position through the
// shape-model steps to the end; block downsampling keeps the mean and the geometry.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "model/model_file.h"
#include "segment/liver_pipeline.h"
#include "segment/simulated_ct.h"
#include "support/sanitized.h"
#include "support/volumes.h"

namespace ssm {
namespace {

Image ellipsoid_labels() {
  // 2.5 x 2.5 x 3 mm voxels, semi-axes 55 / 40 / 30 mm, centre 10 mm off the grid's centre
  Image labels = test::zero_volume(64, 52, 34, 2.5, 2.5, 3.0);
  for (size_t z = 0; z < labels.size[2]; ++z) {
    for (size_t y = 0; y < labels.size[1]; ++y) {
      for (size_t x = 0; x < labels.size[0]; ++x) {
        const double px = (x - 31.5) * 2.5 - 10, py = (y - 25.5) * 2.5 + 4, pz = (z - 16.5) * 3;
        const double r = std::pow(px / 55, 2) + std::pow(py / 40, 2) + std::pow(pz / 30, 2);
        if (r < 1) test::voxel(labels, x, y, z) = 255;
      }
    }
  }
  return labels;
}

// The run, once for the tests below. The recipe is Table 5.1 without step 1: after step 1 the
// liver of this texture-free simulated CT is 108 +- 1 HU, Alg. 5.4 gives t_L = 5 HU and step
// 8's g_min = g_L - 3 t_L = 93 HU lies at the top of the liver's edge (measured: score 83.5 ->
// 33.1 at step 8); without it the simulated noise (SD 15 HU) is left.
const PipelineResult& simulated_run() {
  static const PipelineResult result = [] {
    PipelineResult r;
    const Image labels = ellipsoid_labels();
    SimulatedCtOptions ct_options;
    ct_options.tumour_radius = 12;
    ct_options.body_margin = 15;
    Image ct, truth;
    Diagnostics diag;
    EXPECT_EQ(simulate_contrast_ct(labels, ct_options, &ct, &truth, diag), Status::kOk)
        << diag.message();
    SyntheticLiverOptions model_options;
    model_options.factor[0] = model_options.factor[1] = model_options.factor[2] = 2;
    model::ModelContents contents;
    EXPECT_EQ(build_synthetic_liver_model(labels, model_options, &contents, diag), Status::kOk)
        << diag.message();
    std::vector<std::byte> bytes;
    EXPECT_EQ(model::serialize_model(contents, &bytes, diag), Status::kOk) << diag.message();
    model::ModelView view;
    EXPECT_EQ(model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
    EXPECT_EQ(view.mode_count, 15u);
    std::vector<PipelineStep> recipe = table51_recipe(3.0);
    recipe.erase(recipe.begin());
    if (test::kSanitized) {  // the free-form steps are most of the time: fewer iterations
      for (PipelineStep& step : recipe) step.cffd.max_iterations = 8;
    }
    EXPECT_EQ(run_liver_pipeline(
                  ct, view, recipe, &truth,
                  [](const StepRecord& s) {
                    std::fprintf(stderr, "%-18s %s score %5.1f VOE %5.1f %% %.2f s\n",
                                 s.name.c_str(), s.skipped ? "skipped" : "", s.metrics.total_score,
                                 s.metrics.volume_overlap_error, s.seconds);
                  },
                  &r, diag),
              Status::kOk)
        << diag.message();
    return r;
  }();
  return result;
}

double score(size_t table_step) {  // by Table 5.1's step number (step 1 left out)
  return simulated_run().steps.at(table_step - 2).metrics.total_score;
}

TEST(LiverPipeline, ScoreRisesFromTheStartToTheEndOnASimulatedCase) {
  ASSERT_EQ(simulated_run().steps.size(), 14u);
  EXPECT_LT(score(2), 50);             // the box centre: 10 mm off
  EXPECT_GT(score(4), score(2) + 20);  // the pose
  EXPECT_GT(score(10), score(4));      // the shape modes
  EXPECT_GT(score(15), 75);
  EXPECT_GT(simulated_run().steps.back().metrics.dice, 0.9);
}

// Expected to fail (listed in CMakeLists.txt): the score does not rise at every step that moves
// the surface - measured, steps 4 to 10 rise (85.0, 85.4, 87.4, 87.4), then step 11 (L = 20)
// 87.4 -> 85.3 and the free-form steps 13 and 14 (85.3 -> 83.8 -> 82.0): the steps with short,
// finely sampled profiles move the surface inward (docs/segmentation.md).
TEST(LiverPipeline, ScoreRisesAtEveryStepThatMovesTheSurface) {
  for (size_t step : {4, 6, 8, 10, 11, 13, 14}) EXPECT_GE(score(step), score(step - 1)) << step;
}

TEST(LiverPipeline, DownsamplingKeepsTheMeanAndTheGeometry) {
  Image image = test::zero_volume(8, 6, 4, 0.5, 0.7, 1.0);
  image.origin[0] = 3;
  double sum = 0;
  for (size_t i = 0; i < image.values.size(); ++i) {
    image.values[i] = static_cast<float>(i % 7);
    sum += image.values[i];
  }
  const int factor[3] = {2, 3, 2};
  const Image small = downsample(image, factor, false);
  EXPECT_EQ(small.size[0], 4u);
  EXPECT_EQ(small.size[1], 2u);
  EXPECT_EQ(small.size[2], 2u);
  double small_sum = 0;
  for (float v : small.values) small_sum += v;
  EXPECT_NEAR(small_sum * 12, sum, 1e-3);
  // block (0,0,0) covers voxels x 0-1, y 0-2, z 0-1: its centre
  EXPECT_DOUBLE_EQ(small.origin[0], 3 + 0.25);
  EXPECT_DOUBLE_EQ(small.origin[1], 0.7);
  EXPECT_DOUBLE_EQ(small.origin[2], 0.5);
  EXPECT_DOUBLE_EQ(small.spacing[1], 2.1);
}

}  // namespace
}  // namespace ssm
