// The cranial case on generated pathological skulls (xray_study/pathology_case.h): bone-
// thickness images of held-out pathological skulls, the fit, its 3-D error against the skull,
// the measurements of the estimate and the healthy template that follows.
#include "xray_study/pathology_case.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "model/model_file.h"
#include "support/sanitized.h"

namespace ssm::xray {
namespace {

// The study of three synostoses, run once for the tests below.
class XrayPathologyCase : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    Diagnostics diag;
    const std::string path = std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";
    ASSERT_EQ(model::read_file_bytes(path, &bytes_, diag), Status::kOk) << diag.message();
    ASSERT_EQ(model::open_model_view(bytes_, &view_, diag), Status::kOk) << diag.message();
    options_.per_pathology = 1;
    options_.pixels = test::kSanitized ? 48 : 64;
    options_.levels = 3;
    options_.modes = test::kSanitized ? 4 : 6;
    options_.spacing = test::kSanitized ? 3.0 : 2.0;
    options_.pathologies = {cranio::Pathology::kScaphocephaly, cranio::Pathology::kTrigonocephaly,
                            cranio::Pathology::kPosteriorPlagiocephaly};
    if (test::kSanitized) options_.pathologies.resize(1);
    status_ = run_pathology_cases(view_, options_, &study_, diag);
    message_ = diag.message();
    for (const PathologyCase& c : study_.cases) {
      std::printf(
          "%-24s mean shape %.2f mm -> fitted %.2f (median %.2f, max %.2f) mm; contour %.2f -> "
          "%.2f px; measured %.1f %.1f %.1f vs %.1f %.1f %.1f mm; template %.2f (from the "
          "skull's measurements %.2f) mm\n",
          cranio::pathology_name(c.pathology), c.mean_shape.mean, c.fitted.mean, c.fitted.median,
          c.fitted.max, c.contour_rms_start, c.contour_rms_end, c.measured_mm[0], c.measured_mm[1],
          c.measured_mm[2], c.truth_mm[0], c.truth_mm[1], c.truth_mm[2], c.template_xray_asd_mm,
          c.template_truth_asd_mm);
    }
  }
  static void TearDownTestSuite() {
    study_ = {};
    view_ = {};
    bytes_.clear();
  }
  static inline std::vector<std::byte> bytes_;
  static inline model::ModelView view_;
  static inline PathologyCaseOptions options_;
  static inline PathologyCaseStudy study_;
  static inline Status status_ = Status::kInternal;
  static inline std::string message_;
};

TEST_F(XrayPathologyCase, EstimateFromTwoThicknessImagesBeatsTheMeanAndGivesTheTemplate) {
  ASSERT_EQ(status_, Status::kOk) << message_;
  ASSERT_EQ(study_.cases.size(), options_.pathologies.size());
  double mean_shape = 0, fitted = 0;
  for (const PathologyCase& c : study_.cases) {
    SCOPED_TRACE(cranio::pathology_name(c.pathology));
    // Criteria: the estimate is closer to the skull than the mean at the landmark pose and
    // its silhouettes match to below a pixel.
    EXPECT_LT(c.fitted.mean, c.mean_shape.mean);
    EXPECT_LT(c.contour_rms_end, 1.0);
    // The template that follows: accepted, and within 1 mm of the template from the skull's
    // own measurements in its distance to the healthy counterpart.
    EXPECT_TRUE(std::isfinite(c.template_xray_asd_mm)) << c.refusal;
    EXPECT_LT(c.template_xray_asd_mm, c.template_truth_asd_mm + 1.0);
    mean_shape += c.mean_shape.mean;
    fitted += c.fitted.mean;
  }
  // Over the cases the fit removes at least a quarter of the mean shape's error.
  EXPECT_LT(fitted, 0.75 * mean_shape);
  EXPECT_NEAR(study_.fitted.mean, fitted / study_.cases.size(), 1e-12);
}

// Registered as an expected failure (SSM_EXPECTED_FAILURES in CMakeLists.txt): the criterion,
// fixed before the first run, that the estimate's three measurements lie within one pixel at
// the object of the skull's. The porions sit on the cap's lower rim, which the silhouettes
// do not see, so the vertex height above them is not pinned: posterior plagiocephaly's is
// 4.6 mm off against the bound of 4.25 mm (64 pixels); the width and length pass.
TEST_F(XrayPathologyCase, MeasurementsOfTheEstimateWithinOnePixelAtTheObject) {
  ASSERT_EQ(status_, Status::kOk) << message_;
  double low[3] = {1e30, 1e30, 1e30}, high[3] = {-1e30, -1e30, -1e30};
  for (uint32_t i = 0; i < view_.point_count; ++i) {
    for (int k = 0; k < 3; ++k) {
      low[k] = std::min(low[k], double(view_.mean[3 * i + k]));
      high[k] = std::max(high[k], double(view_.mean[3 * i + k]));
    }
  }
  double extent = 0;
  for (int k = 0; k < 3; ++k) extent = std::max(extent, high[k] - low[k]);
  // The cameras cover 1.5 x the skull's extent (within 20 % of the mean's) over `pixels`.
  const double object_pixel = 1.2 * 1.5 * extent / options_.pixels;
  for (const PathologyCase& c : study_.cases) {
    SCOPED_TRACE(cranio::pathology_name(c.pathology));
    for (int m = 0; m < 3; ++m) EXPECT_NEAR(c.measured_mm[m], c.truth_mm[m], object_pixel) << m;
  }
}

TEST_F(XrayPathologyCase, BadInputIsRefusedByName) {
  Diagnostics diag;
  PathologyCaseOptions options;
  options.pixels = 8;
  PathologyCaseStudy study;
  EXPECT_EQ(run_pathology_cases(view_, options, &study, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("pixels 8"), std::string::npos) << diag.message();
  options.pixels = 64;
  options.modes = view_.mode_count + 1;
  EXPECT_EQ(run_pathology_cases(view_, options, &study, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("modes"), std::string::npos) << diag.message();
}

}  // namespace
}  // namespace ssm::xray
