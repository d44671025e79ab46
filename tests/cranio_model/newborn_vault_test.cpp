// The real newborn mean vault: its mesh against an independent decode of the maps, the growth
// curves' reading, and the default model fitted to the vault scaled to each age (the criterion
// the model is to be calibrated to: within 3 SD of the mean, under 1 mm from the vault).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cranio_model/newborn_vault.h"
#include "model/model_file.h"

namespace {

using ssm::Status;
using ssm::cranio_model::GrowthCurve;
using ssm::cranio_model::NewbornVault;

std::string data(const std::string& name) {
  return std::string(SSM_SOURCE_DIR) + "/tests/data/" + name;
}

// Python (struct, little-endian) on the maps: every 4th pixel of the mask's grid gives 5,517
// vertices and 10,698 triangles (squares with four corners in the vault); the bounding box is
// (-45.7409134, -72.8634186, -45.0753212) .. (46.1476059, 39.0755463, 43.8854828).
TEST(NewbornVault, MeshMatchesAnIndependentDecodeOfTheMaps) {
  NewbornVault vault;
  ssm::Diagnostics diag;
  ASSERT_EQ(ssm::cranio_model::read_newborn_vault(data("infant-newborn-vault"), 4, &vault, diag),
            Status::kOk)
      << diag.message();
  EXPECT_EQ(vault.mesh.positions.size(), 3u * 5517);
  EXPECT_EQ(vault.mesh.triangles.size(), 3u * 10698);
  EXPECT_EQ(vault.bone.size(), 5517u);
  float low[3] = {1e9f, 1e9f, 1e9f}, high[3] = {-1e9f, -1e9f, -1e9f};
  for (size_t i = 0; i < vault.mesh.positions.size(); ++i) {
    low[i % 3] = std::min(low[i % 3], vault.mesh.positions[i]);
    high[i % 3] = std::max(high[i % 3], vault.mesh.positions[i]);
  }
  const float expected_low[3] = {-45.7409134f, -72.8634186f, -45.0753212f};
  const float expected_high[3] = {46.1476059f, 39.0755463f, 43.8854828f};
  for (int c = 0; c < 3; ++c) {
    EXPECT_FLOAT_EQ(low[c], expected_low[c]) << c;
    EXPECT_FLOAT_EQ(high[c], expected_high[c]) << c;
  }
  // Every vertex carries a bone label 1..7 except where the map has none.
  size_t labelled = 0;
  for (uint8_t label : vault.bone) labelled += label >= 1 && label <= 7;
  EXPECT_GT(labelled, 5400u);
  EXPECT_FLOAT_EQ(static_cast<float>(vault.nasion[1]), 0x1.5d5d9p+5f);
  // Every pixel: the mask's 88,284 ones.
  ASSERT_EQ(ssm::cranio_model::read_newborn_vault(data("infant-newborn-vault"), 1, &vault, diag),
            Status::kOk);
  EXPECT_EQ(vault.mesh.positions.size(), 3u * 88284);
}

TEST(NewbornVault, BadInputsAreRefusedByName) {
  NewbornVault vault;
  ssm::Diagnostics diag;
  EXPECT_EQ(ssm::cranio_model::read_newborn_vault(data("infant-newborn-vault"), 0, &vault, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("pixel step 0"), std::string::npos);
  EXPECT_NE(ssm::cranio_model::read_newborn_vault(data("no-such-vault"), 4, &vault, diag),
            Status::kOk);
  EXPECT_NE(std::string(diag.message()).find("InitialShapeImage.mha"), std::string::npos)
      << diag.message();
  EXPECT_TRUE(vault.mesh.positions.empty());
}

TEST(GrowthCurve, ReadsTheTableAndInterpolates) {
  GrowthCurve icv;
  ssm::Diagnostics diag;
  ASSERT_EQ(
      ssm::cranio_model::read_growth_curve(data("infant-normative-growth/ICV.csv"), &icv, diag),
      Status::kOk)
      << diag.message();
  ASSERT_EQ(icv.age_years.size(), 101u);
  // The file's first two rows: 0, 377.81, 333.93 and 0.1, 492.62, 439.45.
  EXPECT_DOUBLE_EQ(icv.at(0, ssm::cranio::Sex::kMale), 377.81);
  EXPECT_DOUBLE_EQ(icv.at(0, ssm::cranio::Sex::kFemale), 333.93);
  EXPECT_NEAR(icv.at(0.05, ssm::cranio::Sex::kMale), 0.5 * (377.81 + 492.62), 1e-9);
  EXPECT_DOUBLE_EQ(icv.at(-1, ssm::cranio::Sex::kMale), 377.81);  // clamped
  EXPECT_DOUBLE_EQ(icv.at(99, ssm::cranio::Sex::kMale), icv.male.back());

  const std::string bad = testing::TempDir() + "/bad_growth.csv";
  for (const char* text : {"age,m,f\n0,1,2\n0.1,x,3\n", "age,m,f\n0,1\n", "age,m,f\n",
                           "age,m,f\n0.2,1,2\n0.1,1,2\n"}) {
    std::FILE* f = std::fopen(bad.c_str(), "w");
    std::fputs(text, f);
    std::fclose(f);
    EXPECT_EQ(ssm::cranio_model::read_growth_curve(bad, &icv, diag), Status::kMalformed) << text;
    EXPECT_NE(std::string(diag.message()).find("bad_growth.csv"), std::string::npos);
  }
}

// The shipped default model and the growth curves both checks against the vault use.
struct ShippedModelAndCurves {
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  GrowthCurve icv, ci;
  ShippedModelAndCurves() {
    ssm::Diagnostics diag;
    EXPECT_EQ(
        ssm::model::read_file_bytes(
            std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm", &bytes, diag),
        Status::kOk);
    EXPECT_EQ(ssm::model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
    EXPECT_EQ(
        ssm::cranio_model::read_growth_curve(data("infant-normative-growth/ICV.csv"), &icv, diag),
        Status::kOk);
    EXPECT_EQ(
        ssm::cranio_model::read_growth_curve(data("infant-normative-growth/CI.csv"), &ci, diag),
        Status::kOk);
  }
};

// The default model fitted to the real newborn mean vault scaled to 0-20 months: the shape
// must be a plausible member of the model (within 3 SD) and follow the vault (mean vault ->
// model distance under 1 mm). The generated population is not yet calibrated to real anatomy,
// so this is registered as an expected failure (CMakeLists.txt) until it is.
TEST(NewbornVault, DefaultModelFitsTheRealVaultAtEveryAgeWithin3SdAnd1Mm) {
  const ShippedModelAndCurves shipped;
  ASSERT_FALSE(HasFailure());
  const ssm::model::ModelView& view = shipped.view;
  const GrowthCurve &icv = shipped.icv, &ci = shipped.ci;
  ssm::Diagnostics diag;
  NewbornVault vault;
  ASSERT_EQ(ssm::cranio_model::read_newborn_vault(data("infant-newborn-vault"), 4, &vault, diag),
            Status::kOk);
  std::vector<ssm::cranio_model::VaultAgeCheck> rows;
  ASSERT_EQ(ssm::cranio_model::check_against_newborn_vault(view, vault, icv, ci, {}, &rows, diag),
            Status::kOk)
      << diag.message();
  ASSERT_EQ(rows.size(), 10u);
  for (const auto& row : rows) {
    SCOPED_TRACE(testing::Message() << row.age_months << " months, "
                                    << (row.sex == ssm::cranio::Sex::kMale ? "male" : "female"));
    EXPECT_TRUE(row.fit_ok) << row.fit_error;
    EXPECT_LT(row.mahalanobis, 3.0);
    EXPECT_LT(row.vault_to_model_mm, 1.0);
  }
}

// The check on a vault that is the model's own mean shape (with the mean's nasion), turned and
// moved: at every age the fit stays at the mean, on the vault, with the nasions together and the
// proportions of the vault and the fit equal - the oracle that the check measures what it says.
TEST(NewbornVault, TheModelsOwnMeanShapePassesTheCheckAtEveryAge) {
  const ShippedModelAndCurves shipped;
  ASSERT_FALSE(HasFailure());
  const ssm::model::ModelView& view = shipped.view;
  const GrowthCurve &icv = shipped.icv, &ci = shipped.ci;
  ssm::Diagnostics diag;
  NewbornVault vault;
  vault.mesh.positions.assign(view.mean.begin(), view.mean.end());
  vault.mesh.triangles.assign(view.triangles.begin(), view.triangles.end());
  // Turned by 8 degrees about the lateral axis and moved away, so the check's own start
  // (nasion on nasion, no rotation) leaves the fit work to do.
  const double angle = 8 * M_PI / 180;
  for (size_t i = 0; i < vault.mesh.positions.size(); i += 3) {
    const double y = vault.mesh.positions[i + 1], z = vault.mesh.positions[i + 2];
    vault.mesh.positions[i + 1] =
        static_cast<float>(std::cos(angle) * y - std::sin(angle) * z - 40);
    vault.mesh.positions[i + 2] =
        static_cast<float>(std::sin(angle) * y + std::cos(angle) * z - 25);
  }
  const uint32_t nasion = view.find_landmark("nasion");
  ASSERT_NE(nasion, ssm::model::ModelView::kNotFound);
  view.landmark_position(nasion, vault.mesh.positions, vault.nasion);
  ssm::cranio_model::VaultCheckOptions options;
  options.ages_months = {0, 12};
  std::vector<ssm::cranio_model::VaultAgeCheck> rows;
  ASSERT_EQ(
      ssm::cranio_model::check_against_newborn_vault(view, vault, icv, ci, options, &rows, diag),
      Status::kOk)
      << diag.message();
  ASSERT_EQ(rows.size(), 4u);
  for (const auto& row : rows) {
    SCOPED_TRACE(testing::Message() << row.age_months << " months");
    EXPECT_TRUE(row.fit_ok) << row.fit_error;
    EXPECT_LT(row.mahalanobis, 0.05);
    EXPECT_NEAR(row.fit_scale, row.scale_to_age, 1e-3);
    EXPECT_LT(row.vault_to_model_mm, 0.01);
    EXPECT_LT(row.model_to_vault_mm, 0.01);
    // The fit stops at a relative energy change of 1e-4: the turn is undone to a few
    // hundredths of a millimetre at the nasion.
    EXPECT_LT(row.model_nasion_to_vault_nasion_mm, 0.1);
    EXPECT_LT(row.mean_vault_to_model_mm, 0.01);
    EXPECT_LT(row.mean_nasion_to_vault_nasion_mm, 0.01);
    EXPECT_NEAR(row.vault.nasion_occiput_over_length, row.fitted.nasion_occiput_over_length, 1e-3);
    EXPECT_NEAR(row.vault.cephalic_index, row.fitted.cephalic_index, 0.01);
  }
  // The scale follows the volume curve: 12-month boys against birth.
  EXPECT_NEAR(rows[3].scale_to_age,
              std::cbrt(icv.at(1.0, ssm::cranio::Sex::kMale) /
                        (0.5 * (icv.at(0, ssm::cranio::Sex::kMale) +
                                icv.at(0, ssm::cranio::Sex::kFemale)))),
              1e-12);
}

}  // namespace
