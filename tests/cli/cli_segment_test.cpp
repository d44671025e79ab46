// ssmkit segment-metrics and ssmkit diffuse as a user runs them: the metrics of two label maps
// written in different formats equal the library's, --json carries them, a grid mismatch and a
// missing file fail by name; diffuse writes the library's Table 5.1 result and the gradient;
// segment runs the Table 5.1 pipeline on a simulated case, reports every step, writes a
// segmentation whose score is the one reported last, and the pictures.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "cli_test_support.h"
#include "image/diffusion.h"
#include "image/volume_io.h"
#include "core/file_io.h"
#include "segment/label_metrics.h"
#include "segment/liver_pipeline.h"
#include "segment/recipe_json.h"
#include "segment/simulated_ct.h"

namespace ssm::test {
namespace {

Image ball(double cx, double radius) {
  Image image;
  image.dimension = 3;
  image.size[0] = 24;
  image.size[1] = 20;
  image.size[2] = 16;
  image.spacing[0] = image.spacing[1] = 0.75;
  image.spacing[2] = 1.25;
  image.values.assign(image.pixel_count(), 0.0f);
  for (size_t z = 0; z < 16; ++z) {
    for (size_t y = 0; y < 20; ++y) {
      for (size_t x = 0; x < 24; ++x) {
        const double d = std::hypot(x * 0.75 - cx, y * 0.75 - 7, z * 1.25 - 10);
        image.values[(z * 20 + y) * 24 + x] = d < radius ? 1.0f : 0.0f;
      }
    }
  }
  return image;
}

TEST(CliSegment, MetricsOfTwoLabelMapsInTwoFormats) {
  const std::string dir = cli_scratch("CliSegment");
  const Image a = ball(8, 5), b = ball(9, 6);
  Diagnostics diag;
  VolumeWriteOptions u8;
  u8.type = PixelType::kUInt8;
  ASSERT_EQ(write_volume((dir + "/a.nrrd").c_str(), a, diag, u8), Status::kOk);
  ASSERT_EQ(write_volume((dir + "/b.nii.gz").c_str(), b, diag, u8), Status::kOk);
  LabelMetrics m;
  ASSERT_EQ(compare_label_maps(a, b, -1, &m, diag), Status::kOk);
  const CliResult json =
      ssmkit(dir, "segment-metrics '" + dir + "/a.nrrd' '" + dir + "/b.nii.gz' --json");
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_NEAR(json_value(json.out, "volume_overlap_error_percent"), m.volume_overlap_error, 1e-9);
  EXPECT_NEAR(json_value(json.out, "average_distance_mm"), m.average_distance, 1e-9);
  EXPECT_NEAR(json_value(json.out, "maximum_distance_mm"), m.maximum_distance, 1e-9);
  EXPECT_NEAR(json_value(json.out, "total"), m.total_score, 1e-9);
  EXPECT_GT(m.volume_overlap_error, 10);
  const CliResult text =
      ssmkit(dir, "segment-metrics '" + dir + "/a.nrrd' '" + dir + "/b.nii.gz' --label 1");
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("total score"), std::string::npos) << text.out;

  Image other = ball(8, 5);
  other.size[2] = 8;
  other.values.resize(other.pixel_count());
  ASSERT_EQ(write_volume((dir + "/c.mha").c_str(), other, diag, u8), Status::kOk);
  const CliResult mismatch =
      ssmkit(dir, "segment-metrics '" + dir + "/a.nrrd' '" + dir + "/c.mha'");
  EXPECT_EQ(mismatch.exit_code, 1);
  EXPECT_NE(mismatch.err.find("the grids differ on axis 2"), std::string::npos) << mismatch.err;
  const CliResult missing = ssmkit(dir, "segment-metrics '" + dir + "/a.nrrd' /nonexistent.nii");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("/nonexistent.nii"), std::string::npos) << missing.err;
  EXPECT_EQ(ssmkit(dir, "segment-metrics '" + dir + "/a.nrrd'").exit_code, 2);
}

TEST(CliSegment, DiffuseWritesTheTableFiveOneResult) {
  const std::string dir = cli_scratch("CliSegment");
  Image ct = ball(8, 5);
  for (size_t i = 0; i < ct.values.size(); ++i) {
    ct.values[i] = ct.values[i] * 100 + static_cast<float>((i * 7919) % 23) - 11;
  }
  Diagnostics diag;
  VolumeWriteOptions i16;
  i16.type = PixelType::kInt16;
  ASSERT_EQ(write_volume((dir + "/ct.nii").c_str(), ct, diag, i16), Status::kOk);
  const CliResult run = ssmkit(dir, "diffuse --image '" + dir + "/ct.nii' --out '" + dir +
                                        "/smooth.nrrd' --gradient '" + dir + "/gradient.mha'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  Image expected = ct;
  for (int pass = 1; pass <= 2; ++pass) {
    ASSERT_EQ(diffuse(&expected, table51_pass(pass), diag), Status::kOk);
  }
  Image written, gradient;
  ASSERT_EQ(read_volume((dir + "/smooth.nrrd").c_str(), &written, diag), Status::kOk);
  ASSERT_EQ(read_volume((dir + "/gradient.mha").c_str(), &gradient, diag), Status::kOk);
  ASSERT_EQ(written.values.size(), expected.values.size());
  // The CLI runs on a thread pool: the same arithmetic, line by line.
  for (size_t i = 0; i < expected.values.size(); ++i) {
    ASSERT_NEAR(written.values[i], expected.values[i], 1e-3) << i;
  }
  EXPECT_EQ(gradient.values.size(), expected.values.size());
  const CliResult bad = ssmkit(
      dir, "diffuse --image '" + dir + "/ct.nii' --out '" + dir + "/x.nrrd' --sigma 1 --lambda 0");
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
}

TEST(CliSegment, SimulateCtWritesTheLibrarysCtAndTruth) {
  const std::string dir = cli_scratch("CliSegment");
  Image labels = ball(9, 6);
  for (float& v : labels.values) v *= 255;
  Diagnostics diag;
  VolumeWriteOptions u8;
  u8.type = PixelType::kUInt8;
  ASSERT_EQ(write_volume((dir + "/labels.nrrd").c_str(), labels, diag, u8), Status::kOk);
  const CliResult run =
      ssmkit(dir, "simulate-ct --labels '" + dir + "/labels.nrrd' --out '" + dir +
                      "/ct.nii.gz' --truth '" + dir + "/truth.mha' --seed 3 --tumour 2");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  SimulatedCtOptions options;
  options.seed = 3;
  options.tumour_radius = 2;
  Image expected_ct, expected_truth, ct, truth;
  ASSERT_EQ(simulate_contrast_ct(labels, options, &expected_ct, &expected_truth, diag),
            Status::kOk);
  ASSERT_EQ(read_volume((dir + "/ct.nii.gz").c_str(), &ct, diag), Status::kOk);
  ASSERT_EQ(read_volume((dir + "/truth.mha").c_str(), &truth, diag), Status::kOk);
  EXPECT_EQ(ct.stored_type, PixelType::kInt16);
  EXPECT_EQ(ct.values, expected_ct.values);
  EXPECT_EQ(truth.values, expected_truth.values);
  const CliResult no_liver = ssmkit(dir, "simulate-ct --labels '" + dir + "/truth.mha' --out '" +
                                             dir + "/x.nii' --truth '" + dir + "/y.nii'");
  EXPECT_EQ(no_liver.exit_code, 1);
  EXPECT_NE(no_liver.err.find("liver label 255"), std::string::npos) << no_liver.err;
}

// An ellipsoidal liver label map (2.5 x 2.5 x 3 mm voxels), its simulated CT and truth, written
// to dir as labels.nrrd, ct.nii.gz and truth.nrrd.
Image write_ellipsoid_case(const std::string& dir) {
  Image labels;
  labels.dimension = 3;
  labels.size[0] = 64;
  labels.size[1] = 52;
  labels.size[2] = 34;
  labels.spacing[0] = labels.spacing[1] = 2.5;
  labels.spacing[2] = 3;
  labels.values.assign(labels.pixel_count(), 0.0f);
  for (size_t z = 0; z < 34; ++z) {
    for (size_t y = 0; y < 52; ++y) {
      for (size_t x = 0; x < 64; ++x) {
        const double px = (x - 31.5) * 2.5 - 10, py = (y - 25.5) * 2.5 + 4, pz = (z - 16.5) * 3;
        if (std::pow(px / 55, 2) + std::pow(py / 40, 2) + std::pow(pz / 30, 2) < 1) {
          labels.values[(z * 52 + y) * 64 + x] = 255;
        }
      }
    }
  }
  SimulatedCtOptions options;
  options.body_margin = 15;
  options.tumour_radius = 12;
  Image ct, truth;
  Diagnostics diag;
  EXPECT_EQ(simulate_contrast_ct(labels, options, &ct, &truth, diag), Status::kOk);
  VolumeWriteOptions u8, i16;
  u8.type = PixelType::kUInt8;
  i16.type = PixelType::kInt16;
  EXPECT_EQ(write_volume((dir + "/labels.nrrd").c_str(), labels, diag, u8), Status::kOk);
  EXPECT_EQ(write_volume((dir + "/ct.nii.gz").c_str(), ct, diag, i16), Status::kOk);
  EXPECT_EQ(write_volume((dir + "/truth.nrrd").c_str(), truth, diag, u8), Status::kOk);
  return truth;
}

TEST(CliSegment, SegmentReportsEveryStepOfTableFiveOne) {
  const std::string dir = cli_scratch("CliSegment");
  const Image truth = write_ellipsoid_case(dir);
  Diagnostics diag;
  const CliResult run =
      ssmkit(dir, "segment --image '" + dir + "/ct.nii.gz' --labels '" + dir +
                      "/labels.nrrd' --reference '" + dir + "/truth.nrrd' --out '" + dir +
                      "/seg.nrrd' --png '" + dir + "/pic' --no-diffusion");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.err.find("one liver, not a population"), std::string::npos) << run.err;
  for (const char* step : {"2 Init", "4 Opt-SSM pose", "8 Opt-SSM m modes", "12 Remeshing",
                           "13 Opt-CFFD", "15 FillAllSlices"}) {
    EXPECT_NE(run.err.find(step), std::string::npos) << step << "\n" << run.err;
  }
  EXPECT_TRUE(exists(dir + "/pic-axial.png"));
  EXPECT_TRUE(exists(dir + "/pic-coronal.png"));
  Image segmentation;
  ASSERT_EQ(read_volume((dir + "/seg.nrrd").c_str(), &segmentation, diag), Status::kOk);
  LabelMetrics m;
  ASSERT_EQ(compare_label_maps(segmentation, truth, -1, &m, diag), Status::kOk);
  EXPECT_GT(m.dice, 0.9);  // as the library's run (tests/segment/liver_pipeline_test.cpp)
  char score[32];
  std::snprintf(score, sizeof(score), "score %5.1f\n", m.total_score);
  EXPECT_NE(run.err.find(score), std::string::npos) << score << run.err;  // the last step's
  EXPECT_EQ(ssmkit(dir, "segment --image '" + dir + "/ct.nii.gz'").exit_code, 2);
  const CliResult missing = ssmkit(dir, "segment --image /nonexistent.nii --labels '" + dir +
                                            "/labels.nrrd' --out '" + dir + "/x.nrrd'");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("/nonexistent.nii"), std::string::npos) << missing.err;
}

// --write-recipe writes the built-in recipe (the library's text for the slice thickness asked
// for); --recipe runs exactly the steps of a file; a bad recipe fails naming the field.
TEST(CliSegment, RecipeFilesAreWrittenReadAndChecked) {
  const std::string dir = cli_scratch("CliSegment");
  write_ellipsoid_case(dir);
  const CliResult write =
      ssmkit(dir, "segment --write-recipe '" + dir + "/table51.json' --slice-mm 0.4");
  ASSERT_EQ(write.exit_code, 0) << write.err;
  std::string text;
  Diagnostics diag;
  ASSERT_EQ(read_whole_file((dir + "/table51.json").c_str(), &text, diag), Status::kOk);
  EXPECT_EQ(text, recipe_json(table51_recipe(0.4)));
  const CliResult from_image =
      ssmkit(dir, "segment --write-recipe '" + dir + "/ct.json' --image '" + dir + "/ct.nii.gz'");
  ASSERT_EQ(from_image.exit_code, 0) << from_image.err;
  ASSERT_EQ(read_whole_file((dir + "/ct.json").c_str(), &text, diag), Status::kOk);
  EXPECT_EQ(text, recipe_json(table51_recipe(3.0)));  // the CT's 3 mm slices
  EXPECT_EQ(ssmkit(dir, "segment --write-recipe '" + dir + "/x.json'").exit_code, 2);

  // three steps: init, estimate, the pose
  std::vector<PipelineStep> short_recipe = table51_recipe(3.0);
  short_recipe.erase(short_recipe.begin());
  short_recipe.resize(3);
  ASSERT_EQ(write_recipe_json((dir + "/short.json").c_str(), short_recipe, diag), Status::kOk);
  const std::string images = "segment --image '" + dir + "/ct.nii.gz' --labels '" + dir +
                             "/labels.nrrd' --reference '" + dir + "/truth.nrrd' --out '" + dir +
                             "/seg.nrrd'";
  const CliResult run = ssmkit(dir, images + " --recipe '" + dir + "/short.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("3 steps"), std::string::npos) << run.out;
  EXPECT_NE(run.err.find("4 Opt-SSM pose"), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find("5 Estimate"), std::string::npos) << run.err;

  std::string bad = recipe_json(short_recipe);
  bad.replace(bad.find("\"epsilon_mm\": 0.1"), 17, "\"epsilon_mm\": -1 ");
  ASSERT_EQ(write_file_atomically((dir + "/bad.json").c_str(), bad, diag), Status::kOk);
  const CliResult refused = ssmkit(dir, images + " --recipe '" + dir + "/bad.json'");
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("bad.json: recipe step 3 ('4 Opt-SSM pose'): \"epsilon_mm\""),
            std::string::npos)
      << refused.err;
  EXPECT_EQ(ssmkit(dir, images + " --recipe '" + dir + "/short.json' --no-diffusion").exit_code, 2);
}

}  // namespace
}  // namespace ssm::test
