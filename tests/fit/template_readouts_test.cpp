// The template's read-outs (fit/template_readouts.h) on the synthetic head model, whose mean is
// an ellipsoid (72 mm forward, 60 lateral, 58 up): landmarks against the model file's own
// look-up, the registry against measure_definitions, the head indices against the ellipse
// through glabella and opisthocranion, and the WHO bands against the table's own rows.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "cranio/measurement_registry.h"
#include "cranio/who_head_circumference.h"
#include "fit/template_readouts.h"
#include "head_model.h"

namespace ssm::fit {
namespace {

TriangleMesh mean_mesh(const model::ModelView& view) {
  TriangleMesh mesh;
  mesh.positions.assign(view.mean.begin(), view.mean.end());
  mesh.triangles.assign(view.triangles.begin(), view.triangles.end());
  return mesh;
}

TEST(TemplateReadouts, MatchTheModelsLandmarksTheRegistryAndTheEllipse) {
  const testing::HeadModel head = testing::head_model();
  const TriangleMesh mesh = mean_mesh(head.view);
  TemplateReadouts r;
  Diagnostics diag;
  ReadoutOptions options;
  options.soft_tissue_mm = 2.0;
  ASSERT_EQ(template_readouts(head.view, mesh, options, &r, diag), Status::kOk) << diag.message();
  cranio::RegistryLandmarks lm;
  double* rows[4] = {lm.porion_left, lm.porion_right, lm.nasion, lm.occiput};
  for (int l = 0; l < 4; ++l) {
    const uint32_t index = head.view.find_landmark(kBaseLandmarkNames[l]);
    ASSERT_NE(index, model::ModelView::kNotFound) << kBaseLandmarkNames[l];
    head.view.landmark_position(index, mesh.positions, rows[l]);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(r.landmarks[l][c], rows[l][c], 1e-9);
  }
  double registry[cranio::kRegistryMeasurementCount];
  double frame[12];
  ASSERT_EQ(cranio::measure_definitions(mesh.positions, lm, registry, frame, diag), Status::kOk);
  for (int k = 0; k < cranio::kRegistryMeasurementCount; ++k) {
    EXPECT_NEAR(r.registry_mm[k], registry[k], 1e-9) << k;
  }
  for (int k = 0; k < 12; ++k) EXPECT_NEAR(r.head_frame[k], frame[k], 1e-12) << k;
  ASSERT_TRUE(r.measured) << r.indices_error;
  // The circumference plane is z = 12 through the ellipsoid's centre: an ellipse with
  // semi-axes 72 and 60 (Ramanujan's perimeter); the polygon on the sphere mesh lies inside.
  const double a = 72, b = 60;
  const double ellipse = M_PI * (3 * (a + b) - std::sqrt((3 * a + b) * (a + 3 * b)));
  EXPECT_NEAR(r.head_circumference_bone_mm, ellipse, 0.01 * ellipse);
  EXPECT_LE(r.head_circumference_bone_mm, ellipse);
  EXPECT_NEAR(r.head_circumference_skin_mm - r.head_circumference_bone_mm, 2 * M_PI * 2.0, 1e-9);
  EXPECT_NEAR(r.cephalic_index, 100 * b / a, 1.0);
  EXPECT_NEAR(r.max_length_mm, 2 * a, 0.02 * 2 * a);
  EXPECT_NEAR(r.max_width_mm, 2 * b, 0.02 * 2 * b);
  EXPECT_NEAR(r.cvai, 0, 1.0);  // the ellipse is symmetric
}

TEST(TemplateReadouts, AMissingLandmarkIsNamed) {
  const testing::HeadModel head = testing::head_model(false);
  TemplateReadouts r;
  Diagnostics diag;
  EXPECT_EQ(template_readouts(head.view, mean_mesh(head.view), ReadoutOptions{}, &r, diag),
            Status::kNotFound);
  EXPECT_NE(std::string(diag.message()).find("porion_left"), std::string::npos) << diag.message();
}

TEST(TemplateReadouts, WhoBandsFollowTheTable) {
  for (int male = 0; male < 2; ++male) {
    for (int month = 1; month <= cranio::kWhoMonths; ++month) {
      const double* row = cranio::kWhoHeadCircumferenceCm[male][month - 1];
      const cranio::WhoComparison mid = cranio::compare_with_who(row[2], month, male != 0);
      EXPECT_EQ(mid.p3_cm, row[0]);
      EXPECT_EQ(mid.p50_cm, row[2]);
      EXPECT_EQ(mid.p97_cm, row[4]);
      EXPECT_STREQ(mid.band, "3rd-97th centile");
      EXPECT_STREQ(cranio::compare_with_who(row[0], month, male != 0).band, "3rd-97th centile");
      EXPECT_STREQ(cranio::compare_with_who(row[0] - 0.01, month, male != 0).band,
                   "below the 3rd centile");
      EXPECT_STREQ(cranio::compare_with_who(row[4] + 0.01, month, male != 0).band,
                   "above the 97th centile");
    }
  }
}

}  // namespace
}  // namespace ssm::fit
