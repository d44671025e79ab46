// The template's acceptance experiments as a library call, on the shipped default model: the
// held-out templates reproduce their measurements (re-measured on the template, an
// independent oracle of the fit), every pathology is evaluated with the scan fit exactly where
// it leaves regions unaffected, and a model without its population metadata is refused by
// name. (The acceptance numbers themselves: CliEvaluateModel.*.)
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "cranio_model/evaluation.h"
#include "model/model_file.h"
#include "support/sanitized.h"

namespace {

using ssm::Status;

struct OpenedModel {
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  explicit OpenedModel(const ssm::model::ModelContents* contents = nullptr) {
    ssm::Diagnostics diag;
    if (contents != nullptr) {
      EXPECT_EQ(ssm::model::serialize_model(*contents, &bytes, diag), Status::kOk);
    } else {
      const std::string path = std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";
      EXPECT_EQ(ssm::model::read_file_bytes(path, &bytes, diag), Status::kOk) << diag.message();
    }
    EXPECT_EQ(ssm::model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
  }
};

TEST(CranialEvaluation, HeldOutTemplatesReproduceTheirMeasurementsAndEveryPathologyRuns) {
  const OpenedModel model;
  ssm::cranio_model::EvaluationOptions options;
  options.held_out = 2;
  options.per_pathology = ssm::test::kSanitized ? 0 : 1;
  options.threads = 2;
  ssm::cranio_model::ModelEvaluation evaluation;
  ssm::Diagnostics diag;
  ASSERT_EQ(ssm::cranio_model::evaluate_cranial_model(model.view, options, &evaluation, diag),
            Status::kOk)
      << diag.message();

  ASSERT_EQ(evaluation.held_out.size(), 2u);
  uint32_t trained = 0;
  const std::string count(model.view.metadata_value("population_count"));
  trained = static_cast<uint32_t>(std::stoul(count));
  for (size_t k = 0; k < evaluation.held_out.size(); ++k) {
    const auto& skull = evaluation.held_out[k];
    EXPECT_EQ(skull.instance, trained + k) << "held-out skulls follow the model's population";
    for (int i = 0; i < 3; ++i) {
      EXPECT_GT(skull.bone_mm[i], 50.0);
      EXPECT_LT(std::fabs(skull.residual_mm[i]), 0.05) << "measurement " << i;
    }
    EXPECT_TRUE(std::isfinite(skull.asd_template_mm));
    EXPECT_GT(skull.asd_template_mm, 0.0);
    EXPECT_TRUE(std::isfinite(skull.asd_mean_shape_mm));
  }

  ASSERT_EQ(evaluation.pathologies.size(), 5u);
  for (const auto& p : evaluation.pathologies) {
    // Affected and unaffected regions partition the model's four regions.
    std::vector<std::string> all = p.affected_regions;
    all.insert(all.end(), p.unaffected_regions.begin(), p.unaffected_regions.end());
    std::sort(all.begin(), all.end());
    EXPECT_EQ(all, (std::vector<std::string>{"left_orbital", "left_upper", "right_orbital",
                                             "right_upper"}));
    ASSERT_EQ(p.variants.size(), options.per_pathology);
    for (const auto& v : p.variants) {
      EXPECT_EQ(v.scan_ran, !p.unaffected_regions.empty());
      EXPECT_EQ(std::isfinite(v.asd_scan_mm), v.scan_ran);
      EXPECT_GT(v.asd_input_mm, 0.0);
      EXPECT_TRUE(std::isfinite(v.deformed_asd_input_mm));
      EXPECT_EQ(std::isfinite(v.asd_template_mm), !v.template_refused);
    }
  }
}

TEST(CranialEvaluation, AModelWithoutItsPopulationIsRefusedByName) {
  ssm::model::ModelContents contents;
  {
    const OpenedModel shipped;
    ssm::Diagnostics diag;
    contents.point_count = shipped.view.point_count;
    contents.mean.assign(shipped.view.mean.begin(), shipped.view.mean.end());
    contents.modes.assign(shipped.view.modes.begin(), shipped.view.modes.end());
    contents.variances.assign(shipped.view.variances.begin(), shipped.view.variances.end());
    contents.triangles.assign(shipped.view.triangles.begin(), shipped.view.triangles.end());
    contents.total_variance = shipped.view.total_variance;
    contents.training_shape_count = shipped.view.training_shape_count;
  }
  const OpenedModel bare(&contents);
  ssm::cranio_model::ModelEvaluation evaluation;
  ssm::Diagnostics diag;
  EXPECT_EQ(ssm::cranio_model::evaluate_cranial_model(bare.view, {}, &evaluation, diag),
            Status::kMalformed);
  EXPECT_NE(std::strstr(diag.message(), "population_seed"), nullptr) << diag.message();
}

}  // namespace
