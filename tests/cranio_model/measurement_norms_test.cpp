// The measurement-norms check: the WHO mixture against the table and a Monte Carlo draw, the
// model's proportions on a model whose distribution is known in closed form, the population's
// measurements against a brute-force recomputation on the generated heads, and the must-show
// criterion on the default model's population (every measurement with a published norm:
// mean within 0.25 norm SD, SD within 20 %).
#include "cranio_model/measurement_norms.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <random>
#include <vector>

#include "cranio/age_norms.h"
#include "cranio/who_head_circumference.h"
#include "cranio_model/default_model.h"
#include "model/model_file.h"
#include "support/analytic_meshes.h"

namespace ssm::cranio_model {
namespace {

TEST(MeasurementNorms, WhoMixtureOfOneMonthIsTheTwoSexesRows) {
  for (int month : {1, 6, 24}) {
    const NormalMoments mixture = who_head_circumference_mixture(month, month);
    double medians[2], variances[2];
    for (int sex = 0; sex < 2; ++sex) {
      const double* row = cranio::kWhoHeadCircumferenceCm[sex][month - 1];
      medians[sex] = 10 * row[2];
      const double sd = 10 * (row[4] - row[0]) / (2 * cranio::kWhoP97Z);
      variances[sex] = sd * sd;
    }
    const double mean = (medians[0] + medians[1]) / 2;
    const double spread = (medians[0] - medians[1]) / 2;
    EXPECT_NEAR(mixture.mean, mean, 1e-9) << month;
    EXPECT_NEAR(mixture.sd, std::sqrt((variances[0] + variances[1]) / 2 + spread * spread), 1e-9)
        << month;
  }
}

TEST(MeasurementNorms, WhoMixtureOverTheAgesAgreesWithAMonteCarloDraw) {
  // Draw age uniform in [1, 24], a sex, and z; the head circumference is the interpolated
  // median + z x the interpolated SD.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> age(1, 24);
  std::normal_distribution<double> z;
  constexpr int kDraws = 400000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < kDraws; ++i) {
    const double month = age(rng);
    const int sex = static_cast<int>(rng() & 1);
    const int lower = std::min(static_cast<int>(month), 23);
    const double t = month - lower;
    auto centile = [&](int c) {
      return 10 * ((1 - t) * cranio::kWhoHeadCircumferenceCm[sex][lower - 1][c] +
                   t * cranio::kWhoHeadCircumferenceCm[sex][lower][c]);
    };
    const double value = centile(2) + z(rng) * (centile(4) - centile(0)) / (2 * cranio::kWhoP97Z);
    sum += value;
    sum2 += value * value;
  }
  const double mean = sum / kDraws;
  const double sd = std::sqrt(sum2 / kDraws - mean * mean);
  const NormalMoments mixture = who_head_circumference_mixture(1, 24);
  // Standard errors: sd / sqrt(n) = 0.05 mm for the mean, ~0.035 mm for the SD.
  EXPECT_NEAR(mixture.mean, mean, 0.25);
  EXPECT_NEAR(mixture.sd, sd, 0.2);
  EXPECT_GT(mixture.sd, 20);  // the ages spread it far beyond one age's ~13 mm
}

// A head-like ellipsoid whose one mode stretches it sideways: x' = (x, (1 + e) y, z) with
// e = b sd / |y field|, so head_breadth = B0 (1 + e), and head_length, the frame and the other
// measurements stay those of the mean (the porions are mirror vertices on the lateral axis, the
// porion-nasion plane holds the lateral direction).
struct StretchModel {
  model::ModelContents contents;
  std::vector<std::byte> bytes;
  model::ModelView view;
  double stretch_sd = 0;  // SD of e
};

StretchModel stretch_model(double stretch_sd) {
  const test::SimpleMesh sphere = test::icosphere(4, 1.0);
  const uint32_t m = sphere.vertex_count();
  StretchModel out;
  out.stretch_sd = stretch_sd;
  model::ModelContents& c = out.contents;
  c.point_count = m;
  double field_norm2 = 0;
  for (uint32_t v = 0; v < m; ++v) {
    const double y = 62.0 * sphere.positions[3 * v + 1];
    field_norm2 += y * y;
  }
  const double field_norm = std::sqrt(field_norm2);
  for (uint32_t v = 0; v < m; ++v) {
    const float* p = &sphere.positions[3 * v];
    const double mean[3] = {75.0 * p[0], 62.0 * p[1], 58.0 * p[2]};
    for (int k = 0; k < 3; ++k) c.mean.push_back(static_cast<float>(mean[k]));
    c.modes.push_back(0.0f);
    c.modes.push_back(static_cast<float>(mean[1] / field_norm));
    c.modes.push_back(0.0f);
  }
  // e = b sd_b / |field| with b ~ N(0, sd_b^2): sd_b = stretch_sd |field|.
  const double sd_b = stretch_sd * field_norm;
  c.variances.push_back(static_cast<float>(sd_b * sd_b));
  c.total_variance = sd_b * sd_b;
  c.training_shape_count = 30;
  c.triangles = sphere.triangles;
  auto nearest = [&](double x, double y, double z) {
    uint32_t best = 0;
    double best_d = 1e300;
    for (uint32_t v = 0; v < m; ++v) {
      const double d = std::pow(c.mean[3 * v] - x, 2) + std::pow(c.mean[3 * v + 1] - y, 2) +
                       std::pow(c.mean[3 * v + 2] - z, 2);
      if (d < best_d) best_d = d, best = v;
    }
    return best;
  };
  c.landmarks.push_back(
      {"porion_left", model::LandmarkKind::kVertex, nearest(0, 62, 0), {1, 0, 0}});
  c.landmarks.push_back(
      {"porion_right", model::LandmarkKind::kVertex, nearest(0, -62, 0), {1, 0, 0}});
  c.landmarks.push_back({"nasion", model::LandmarkKind::kVertex, nearest(75, 0, 10), {1, 0, 0}});
  c.landmarks.push_back({"occiput", model::LandmarkKind::kVertex, nearest(-75, 0, 10), {1, 0, 0}});
  Diagnostics diag;
  EXPECT_EQ(model::serialize_model(c, &out.bytes, diag), Status::kOk) << diag.message();
  EXPECT_EQ(model::open_model_view(out.bytes, &out.view, diag), Status::kOk) << diag.message();
  return out;
}

TEST(MeasurementNorms, ModelShapesOfASidewaysStretchHaveTheClosedFormCephalicIndex) {
  const StretchModel stretch = stretch_model(0.05);
  // The mean's own breadth and length: the extents of its vertices along y and x (the frame's
  // lateral and forward axes by the mirror symmetry of the landmarks).
  double breadth = 0, length = 0, min_y = 1e300, max_y = -1e300, min_x = 1e300, max_x = -1e300;
  for (uint32_t v = 0; v < stretch.contents.point_count; ++v) {
    min_x = std::min(min_x, double{stretch.contents.mean[3 * v]});
    max_x = std::max(max_x, double{stretch.contents.mean[3 * v]});
    min_y = std::min(min_y, double{stretch.contents.mean[3 * v + 1]});
    max_y = std::max(max_y, double{stretch.contents.mean[3 * v + 1]});
  }
  breadth = max_y - min_y;
  length = max_x - min_x;
  MeasurementNormsOptions options;
  options.population_count = 0;
  options.model_samples = 4000;
  options.soft_tissue_mm = 3;
  MeasurementNormsReport report;
  Diagnostics diag;
  ASSERT_EQ(check_measurement_norms(stretch.view, options, &report, diag), Status::kOk)
      << diag.message();
  EXPECT_TRUE(report.population.empty());
  EXPECT_EQ(report.model_refused, 0u);
  // CI = 100 (B0 (1 + e) + 6) / (L0 + 6), linear in e: mean at e = 0, SD 100 B0 sd_e / (L0 + 6).
  const double ci_mean = 100 * (breadth + 6) / (length + 6);
  const double ci_sd = 100 * breadth * stretch.stretch_sd / (length + 6);
  const double se_mean = ci_sd / std::sqrt(4000.0);
  EXPECT_NEAR(report.model_cephalic_index.skin_mean, ci_mean, 4 * se_mean);
  EXPECT_NEAR(report.model_cephalic_index.skin_sd, ci_sd, 0.05 * ci_sd);
  // The nasion-occiput distance and the length do not move: their ratio has no spread.
  EXPECT_LT(report.model_nop_over_length_sd, 1e-5);
  EXPECT_TRUE(report.model_cephalic_index.norm.available);
}

TEST(MeasurementNorms, PopulationRowsAreTheHeadsOwnMeasurementsAtBoneAndSkin) {
  // Three small generated heads, measured here by brute force in the head frame of their own
  // landmarks, against the check's rows; the skin rows are the bone plus factor x thickness.
  MeasurementNormsOptions options;
  options.population.seed = 5;
  options.population.min_frequency = 16;
  options.population.max_frequency = 18;
  options.population_count = 3;
  options.model_samples = 1;
  options.soft_tissue_mm = 2.5;
  const StretchModel stretch = stretch_model(0.05);
  MeasurementNormsReport report;
  Diagnostics diag;
  ASSERT_EQ(check_measurement_norms(stretch.view, options, &report, diag), Status::kOk)
      << diag.message();
  ASSERT_EQ(report.population.size(), size_t{kNormRowCount});

  double breadth_sum = 0, length_sum = 0, width_sum = 0;
  for (uint32_t i = 0; i < 3; ++i) {
    cranio::InstanceParameters parameters;
    cranio::Instance head;
    ASSERT_EQ(cranio::sample_instance_parameters(options.population, i, &parameters, diag),
              Status::kOk);
    ASSERT_EQ(cranio::generate_instance(options.population, parameters, &head, diag), Status::kOk);
    Eigen::Vector3d at[4];
    const char* names[4] = {"porion_left", "porion_right", "nasion", "occiput"};
    for (int l = 0; l < 4; ++l) {
      for (const cranio::Landmark& landmark : head.landmarks) {
        if (landmark.name == names[l]) {
          at[l] = {landmark.position.x, landmark.position.y, landmark.position.z};
        }
      }
    }
    const Eigen::Vector3d origin = (at[0] + at[1]) / 2;
    const Eigen::Vector3d lateral = (at[0] - at[1]).normalized();
    Eigen::Vector3d forward = at[2] - origin;
    forward = (forward - forward.dot(lateral) * lateral).normalized();
    double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
    const std::vector<float>& p = head.mesh.positions;
    for (size_t v = 0; v < p.size() / 3; ++v) {
      const Eigen::Vector3d x = Eigen::Vector3d(p[3 * v], p[3 * v + 1], p[3 * v + 2]) - origin;
      const double coords[2] = {x.dot(lateral), x.dot(forward)};
      for (int k = 0; k < 2; ++k)
        lo[k] = std::min(lo[k], coords[k]), hi[k] = std::max(hi[k], coords[k]);
    }
    breadth_sum += hi[0] - lo[0];
    length_sum += hi[1] - lo[1];
    width_sum += (at[0] - at[1]).norm();
  }
  const auto& rows = report.population;
  EXPECT_NEAR(rows[cranio::kHeadBreadth].bone_mean, breadth_sum / 3, 1e-3);
  EXPECT_NEAR(rows[cranio::kHeadLength].bone_mean, length_sum / 3, 1e-3);
  EXPECT_NEAR(rows[cranio::kPorionWidth].bone_mean, width_sum / 3, 1e-3);
  for (int id = 0; id < cranio::kRegistryMeasurementCount; ++id) {
    const double factor = cranio::measurement_definition(id)->soft_tissue_factor;
    EXPECT_NEAR(rows[id].skin_mean - rows[id].bone_mean, factor * 2.5, 1e-9) << rows[id].name;
    EXPECT_NEAR(rows[id].skin_sd, rows[id].bone_sd, 1e-9) << rows[id].name;
  }
  EXPECT_EQ(rows[kCephalicIndexRow].name, "cephalic_index");
  EXPECT_FALSE(rows[cranio::kPorionWidth].norm.available);
  EXPECT_FALSE(rows[cranio::kPorionWidth].mean_agrees);
  EXPECT_FALSE(rows[cranio::kNasionOcciput].norm.available);
}

TEST(MeasurementNorms, BadInputsAreRefusedByName) {
  StretchModel stretch = stretch_model(0.05);
  MeasurementNormsOptions options;
  options.population_count = 0;
  MeasurementNormsReport report;
  Diagnostics diag;
  options.model_samples = 0;
  EXPECT_EQ(check_measurement_norms(stretch.view, options, &report, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("0 model samples"), std::string::npos);
  options.model_samples = 10;
  options.soft_tissue_mm = 30;
  EXPECT_EQ(check_measurement_norms(stretch.view, options, &report, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("soft tissue"), std::string::npos);
  options.soft_tissue_mm = 3;
  stretch.contents.landmarks.pop_back();  // no occiput
  ASSERT_EQ(model::serialize_model(stretch.contents, &stretch.bytes, diag), Status::kOk);
  ASSERT_EQ(model::open_model_view(stretch.bytes, &stretch.view, diag), Status::kOk);
  EXPECT_EQ(check_measurement_norms(stretch.view, options, &report, diag), Status::kNotFound);
  EXPECT_NE(std::string(diag.message()).find("occiput"), std::string::npos);
}

// The must-show criterion on the population the default model is built from (its recipe, 200
// heads): every measurement with a published norm agrees at the skin - mean within 0.25 norm
// SD, SD within 20 % - and the model's own shapes agree in the cephalic index. Measured on the
// shipped model (ssmkit norms-check, docs/measurement-norms.md): the means are 0.35-0.47 SD
// high (the generator puts the norms on the bone, the norms are head surfaces) and the head
// circumference's SD is 1.45 x the WHO mixture's. Registered as an expected failure until the
// generator is calibrated.
TEST(MeasurementNorms, TheDefaultPopulationAgreesWithEveryPublishedNorm) {
  std::vector<std::byte> bytes;
  model::ModelView view;
  Diagnostics diag;
  ASSERT_EQ(model::read_file_bytes(
                std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm", &bytes, diag),
            Status::kOk);
  ASSERT_EQ(model::open_model_view(bytes, &view, diag), Status::kOk);
  const DefaultModelRecipe recipe;
  MeasurementNormsOptions options;
  options.population.seed = recipe.seed;
  options.population.min_frequency = recipe.min_frequency;
  options.population.max_frequency = recipe.max_frequency;
  MeasurementNormsReport report;
  ASSERT_EQ(check_measurement_norms(view, options, &report, diag), Status::kOk) << diag.message();
  for (const MeasurementNormRow& row : report.population) {
    if (!row.norm.available) continue;
    EXPECT_TRUE(row.mean_agrees) << row.name << ": " << row.skin_mean << " against "
                                 << row.norm.mean << " +- " << row.norm.sd << " ("
                                 << row.mean_offset_in_norm_sd << " SD)";
    EXPECT_TRUE(row.sd_agrees) << row.name << ": SD " << row.skin_sd << " against " << row.norm.sd;
  }
  EXPECT_TRUE(report.model_cephalic_index.mean_agrees && report.model_cephalic_index.sd_agrees)
      << report.model_cephalic_index.skin_mean << " +- " << report.model_cephalic_index.skin_sd;
}

}  // namespace
}  // namespace ssm::cranio_model
