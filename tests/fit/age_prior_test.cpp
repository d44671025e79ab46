// The template's prior conditioned on age and sex (fit/measurement_fit.h, cranio/age_norms.h):
// the norms against their tables, the solution against the conditioned objective evaluated
// independently (exact definitions over every vertex), the relations the norms imply between a
// 3-month-old girl and a 20-month-old boy, the accepted ranges by age, zero allocations.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <span>
#include <string>
#include <tuple>
#include <vector>

#include "cranio/age_norms.h"
#include "cranio/measurement_registry.h"
#include "fit/head_model.h"
#include "fit/measurement_fit.h"
#include "support/alloc_counter.h"

namespace ssm::fit {
namespace {

using testing::head_model;
using testing::HeadModel;

struct Fitter {
  std::vector<std::byte> memory;
  Arena arena;
  MeasurementFitter fitter;
  explicit Fitter(const model::ModelView& view)
      : memory(MeasurementFitter::workspace_bytes(view)), arena(memory.data(), memory.size()) {
    Diagnostics diag;
    EXPECT_EQ(fitter.init(view, arena, diag), Status::kOk) << diag.message();
  }
};

TEST(AgeNorms, FollowTheWhoTableAndTheGrowthCurveFile) {
  cranio::AgeNorms n;
  ASSERT_TRUE(cranio::age_norms(3, cranio::WhoSex::kFemale, &n));
  // WHO 2006 girls, 3 months (cm): 3rd 37.20, 50th 39.53, 97th 41.87.
  EXPECT_DOUBLE_EQ(n.head_circumference_mm, 395.3);
  EXPECT_NEAR(n.head_circumference_sd_mm, 10 * (41.87 - 37.20) / (2 * 1.880793608), 1e-9);
  // 3 months = 0.25 years: halfway between the 0.2 and 0.3 rows (82.75, 82.41).
  EXPECT_NEAR(n.cephalic_index, 0.5 * (82.75 + 82.41), 1e-9);
  EXPECT_EQ(n.cephalic_index_sd, 6.3);
  ASSERT_TRUE(cranio::age_norms(24, cranio::WhoSex::kMale, &n));
  EXPECT_DOUBLE_EQ(n.head_circumference_mm, 482.5);
  EXPECT_NEAR(n.cephalic_index, 81.49, 1e-9);  // the 2.0-year row
  EXPECT_FALSE(cranio::age_norms(0, cranio::WhoSex::kMale, &n));
  EXPECT_FALSE(cranio::age_norms(25, cranio::WhoSex::kMale, &n));
  EXPECT_FALSE(cranio::age_norms(6, cranio::WhoSex::kUnknown, &n));

  // The embedded rows are the file's (ages 0.0 .. 2.0 years).
  std::ifstream file(std::string(SSM_SOURCE_DIR) + "/tests/data/infant-normative-growth/CI.csv");
  ASSERT_TRUE(file) << "CI.csv";
  std::string line;
  std::getline(file, line);  // header: Age (years),CI male,CI female
  for (int row = 0; row < cranio::kCephalicIndexRows; ++row) {
    ASSERT_TRUE(std::getline(file, line));
    std::stringstream fields(line);
    std::string age, male, female;
    std::getline(fields, age, ',');
    std::getline(fields, male, ',');
    std::getline(fields, female, ',');
    EXPECT_NEAR(std::stod(age), 0.1 * row, 1e-9);
    EXPECT_EQ(cranio::kCephalicIndexBySex[1][row], std::stod(male)) << "row " << row;
    EXPECT_EQ(cranio::kCephalicIndexBySex[0][row], std::stod(female)) << "row " << row;
  }
}

// s (mean + P b) of the model.
std::vector<float> instance(const model::ModelView& view, const std::vector<double>& b,
                            double scale) {
  const size_t m3 = 3 * size_t{view.point_count};
  std::vector<float> x(m3);
  for (size_t i = 0; i < m3; ++i) {
    double value = view.mean[i];
    for (size_t k = 0; k < b.size(); ++k) value += view.modes[k * m3 + i] * b[k];
    x[i] = static_cast<float>(scale * value);
  }
  return x;
}

// Every registry measurement of x by the exact definitions, landmarks from the model's.
std::array<double, cranio::kRegistryMeasurementCount> measure(const model::ModelView& view,
                                                              const std::vector<float>& x) {
  cranio::RegistryLandmarks lm;
  double* targets[4] = {lm.porion_left, lm.porion_right, lm.nasion, lm.occiput};
  const char* names[4] = {kLandmarkPorionLeft, kLandmarkPorionRight, kLandmarkNasion,
                          kLandmarkOcciput};
  for (int n = 0; n < 4; ++n) {
    for (const auto& l : view.landmarks) {
      if (view.string(l.name_offset, l.name_length) != names[n]) continue;
      EXPECT_EQ(l.kind, static_cast<uint32_t>(model::LandmarkKind::kVertex));
      for (int c = 0; c < 3; ++c) targets[n][c] = x[3 * size_t{l.element} + c];
    }
  }
  std::array<double, cranio::kRegistryMeasurementCount> out{};
  Diagnostics diag;
  EXPECT_EQ(cranio::measure_definitions(x, lm, out.data(), nullptr, diag), Status::kOk)
      << diag.message();
  return out;
}

// The conditioned objective, computed from the exact measurements of the instance.
double objective(const model::ModelView& view, const std::vector<double>& b, double log_scale,
                 std::span<const MeasurementInput> inputs, double tissue,
                 const cranio::AgeNorms* norms) {
  const auto g = measure(view, instance(view, b, std::exp(log_scale)));
  double value = 0;
  for (const MeasurementInput& input : inputs) {
    const auto* def = cranio::measurement_definition(input.id);
    const double r =
        (g[input.id] - (input.skin_mm - def->soft_tissue_factor * tissue)) / def->reading_sd_mm;
    value += r * r;
  }
  if (norms != nullptr) {
    const double hc = norms->head_circumference_mm - 2 * M_PI * tissue;
    const double r1 = (std::log(g[cranio::kHeadCircumference]) - std::log(hc)) /
                      (norms->head_circumference_sd_mm / hc);
    const double r2 = (std::log(g[cranio::kHeadBreadth] / g[cranio::kHeadLength]) -
                       std::log(norms->cephalic_index / 100)) /
                      (norms->cephalic_index_sd / norms->cephalic_index);
    value += r1 * r1 + r2 * r2;
  }
  for (size_t k = 0; k < b.size(); ++k) value += b[k] * b[k] / view.variances[k];
  return value + log_scale * log_scale / 100;  // the flat scale prior's 10-unit SD
}

struct Solved {
  std::vector<double> b;
  double log_scale = 0;
  MeasurementSetReport report;
  std::vector<float> sd;
};

Solved solve(MeasurementFitter& fitter, const model::ModelView& view,
             std::span<const MeasurementInput> inputs, int age, cranio::WhoSex sex) {
  MeasurementSetOptions options;
  options.age_months = age;
  options.sex = sex;
  std::vector<float> weights(view.mode_count);
  Solved out;
  Diagnostics diag;
  EXPECT_EQ(fitter.solve_set(inputs, options, weights, &out.report, diag), Status::kOk)
      << diag.message();
  out.b.assign(weights.begin(), weights.end());
  out.log_scale = std::log(out.report.scale);
  out.sd.resize(view.point_count);
  EXPECT_EQ(fitter.posterior_sd(out.sd, diag), Status::kOk) << diag.message();
  return out;
}

double mean_of(const std::vector<float>& v) {
  double sum = 0;
  for (float x : v) sum += x;
  return sum / static_cast<double>(v.size());
}

// Nasion-occiput and vertex height: the breadth, and with it the circumference, is left to the
// prior - and with an age, to the norms.
constexpr MeasurementInput kCalipers[2] = {{cranio::kNasionOcciput, 150, 0},
                                           {cranio::kVertexHeight, 76, 0}};

TEST(AgePrior, TheSolutionMinimisesTheConditionedObjective) {
  const HeadModel model = head_model();
  Fitter f(model.view);
  const double tissue = MeasurementSetOptions().soft_tissue_mm;
  for (const auto& [age, sex] :
       {std::pair{3, cranio::WhoSex::kFemale}, std::pair{20, cranio::WhoSex::kMale}}) {
    cranio::AgeNorms norms;
    ASSERT_TRUE(cranio::age_norms(age, sex, &norms));
    const Solved conditioned = solve(f.fitter, model.view, kCalipers, age, sex);
    const Solved plain = solve(f.fitter, model.view, kCalipers, -1, cranio::WhoSex::kUnknown);
    const double at =
        objective(model.view, conditioned.b, conditioned.log_scale, kCalipers, tissue, &norms);
    // Each solution is the better one of its own objective.
    EXPECT_LT(at, objective(model.view, plain.b, plain.log_scale, kCalipers, tissue, &norms))
        << age;
    EXPECT_LT(
        objective(model.view, plain.b, plain.log_scale, kCalipers, tissue, nullptr),
        objective(model.view, conditioned.b, conditioned.log_scale, kCalipers, tissue, nullptr))
        << age;
    // ... and a minimum of it: no step of 0.3 SD along a mode, or 1 % in scale, lowers it.
    for (size_t k = 0; k <= conditioned.b.size(); ++k) {
      for (double sign : {-1.0, 1.0}) {
        std::vector<double> b = conditioned.b;
        double log_scale = conditioned.log_scale;
        if (k < b.size()) {
          b[k] += sign * 0.3 * std::sqrt(model.view.variances[k]);
        } else {
          log_scale += sign * 0.01;
        }
        EXPECT_GT(objective(model.view, b, log_scale, kCalipers, tissue, &norms), at)
            << "age " << age << " direction " << k << " sign " << sign;
      }
    }
    // The report's template values are the exact measurements of the template.
    const auto g =
        measure(model.view, instance(model.view, conditioned.b, std::exp(conditioned.log_scale)));
    const AgePriorReport& p = conditioned.report.age_prior;
    ASSERT_TRUE(p.applied);
    EXPECT_NEAR(p.template_head_circumference_bone_mm, g[cranio::kHeadCircumference], 1e-2);
    EXPECT_NEAR(p.template_cephalic_index, 100 * g[cranio::kHeadBreadth] / g[cranio::kHeadLength],
                1e-3);
    EXPECT_NEAR(p.head_circumference_bone_mm, norms.head_circumference_mm - 2 * M_PI * tissue,
                1e-9);
    // The factors add information: the posterior is tighter than the plain one.
    EXPECT_LT(mean_of(conditioned.sd), mean_of(plain.sd));
    EXPECT_FALSE(plain.report.age_prior.applied);
  }
}

TEST(AgePrior, SameCalipersAtThreeAndTwentyMonthsFollowTheirNorms) {
  const HeadModel model = head_model();
  Fitter f(model.view);
  const Solved plain = solve(f.fitter, model.view, kCalipers, -1, cranio::WhoSex::kUnknown);
  const Solved girl = solve(f.fitter, model.view, kCalipers, 3, cranio::WhoSex::kFemale);
  const Solved boy = solve(f.fitter, model.view, kCalipers, 20, cranio::WhoSex::kMale);
  const double hc_plain = plain.report.template_mm[cranio::kHeadCircumference];
  const double hc_girl = girl.report.template_mm[cranio::kHeadCircumference];
  const double hc_boy = boy.report.template_mm[cranio::kHeadCircumference];
  // The 20-month boys' circumference norm (bone 461 mm) lies far above the 3-month girls'
  // (376 mm): the templates' circumferences are ordered so, and each moved from the plain
  // template towards its own norm without passing it.
  EXPECT_GT(hc_boy, hc_girl + 2) << hc_girl << " " << hc_boy;
  for (const Solved* s : {&girl, &boy}) {
    const double norm = s->report.age_prior.head_circumference_bone_mm;
    const double hc = s->report.template_mm[cranio::kHeadCircumference];
    EXPECT_GT((hc - hc_plain) * (norm - hc_plain), 0) << hc << " " << norm << " " << hc_plain;
    EXPECT_LT(std::fabs(hc - hc_plain), std::fabs(norm - hc_plain));
  }
  // The unmeasured breadth carries the difference; both still reproduce the readings.
  EXPECT_GT(boy.report.template_mm[cranio::kHeadBreadth],
            girl.report.template_mm[cranio::kHeadBreadth]);
  for (const Solved* s : {&girl, &boy}) {
    for (int i = 0; i < s->report.count; ++i) EXPECT_LT(std::fabs(s->report.residual_mm[i]), 2);
  }
}

TEST(AgePrior, WithoutReadingsTheTemplateIsTheAgeMean) {
  const HeadModel model = head_model();
  Fitter f(model.view);
  MeasurementSetOptions options;
  std::vector<float> weights(model.view.mode_count);
  MeasurementSetReport report;
  Diagnostics diag;
  // Without an age a set needs two readings.
  EXPECT_EQ(f.fitter.solve_set({}, options, weights, &report, diag), Status::kInvalidArgument);
  for (const auto& [age, sex] :
       {std::pair{3, cranio::WhoSex::kFemale}, std::pair{20, cranio::WhoSex::kMale}}) {
    options.age_months = age;
    options.sex = sex;
    ASSERT_EQ(f.fitter.solve_set({}, options, weights, &report, diag), Status::kOk)
        << diag.message();
    // The index factor does not depend on the scale, so at the optimum the circumference
    // factor's residual is zero: the template has the norm's circumference.
    EXPECT_NEAR(report.template_mm[cranio::kHeadCircumference],
                report.age_prior.head_circumference_bone_mm, 0.05);
    // Its index lies between the mean shape's and the norm's.
    const auto mean = measure(model.view, instance(model.view, {}, 1));
    const double ci_mean = 100 * mean[cranio::kHeadBreadth] / mean[cranio::kHeadLength];
    const double ci = report.age_prior.template_cephalic_index;
    const double ci_norm = report.age_prior.norms.cephalic_index;
    EXPECT_GE((ci - ci_mean) * (ci_norm - ci_mean), 0) << ci << " " << ci_mean << " " << ci_norm;
    EXPECT_LE(std::fabs(ci - ci_mean), std::fabs(ci_norm - ci_mean) + 1e-9);
  }
}

TEST(AgePrior, AcceptedRangesComeFromTheNormAtThatAge) {
  const HeadModel model = head_model();
  Fitter f(model.view);
  std::vector<float> weights(model.view.mode_count);
  MeasurementSetReport report;
  Diagnostics diag;
  MeasurementSetOptions options;
  // 330 mm is inside the 0-2 year range (300-560 mm) but 11 SD below the 20-month boys' norm.
  const MeasurementInput small[2] = {{cranio::kHeadCircumference, 330, 0},
                                     {cranio::kNasionOcciput, 120, 0}};
  options.age_months = 20;
  options.sex = cranio::WhoSex::kMale;
  ASSERT_EQ(f.fitter.solve_set(small, options, weights, &report, diag), Status::kImplausible);
  const std::string message = diag.message();
  for (const char* part :
       {"head_circumference = 330", "20-month boys", "476.9", "WHO 2006", "+- 5 SD"}) {
    EXPECT_NE(message.find(part), std::string::npos) << part << ": " << message;
  }
  // 500 mm is above the 3-month girls' 395.3 + 5 x 12.4 mm.
  const MeasurementInput large[2] = {{cranio::kHeadCircumference, 500, 0},
                                     {cranio::kNasionOcciput, 150, 0}};
  options.age_months = 3;
  options.sex = cranio::WhoSex::kFemale;
  ASSERT_EQ(f.fitter.solve_set(large, options, weights, &report, diag), Status::kImplausible);
  EXPECT_NE(std::string(diag.message()).find("3-month girls"), std::string::npos) << diag.message();
  // Breadth and length: their derived norms; a 3-month head cannot be 200 mm long.
  const MeasurementInput longer[2] = {{cranio::kHeadLength, 200, 0},
                                      {cranio::kNasionOcciput, 150, 0}};
  ASSERT_EQ(f.fitter.solve_set(longer, options, weights, &report, diag), Status::kImplausible);
  EXPECT_NE(std::string(diag.message()).find("head_length = 200"), std::string::npos)
      << diag.message();
  options.age_months = -1;
  options.sex = cranio::WhoSex::kUnknown;
  // Without an age the 0-2 year range (up to 238.3 mm) applies.
  if (f.fitter.solve_set(longer, options, weights, &report, diag) != Status::kOk) {
    EXPECT_EQ(std::string(diag.message()).find("accepted range"), std::string::npos)
        << diag.message();
  }
  // The derived norms: mean +- SD at the skin, breadth / length = the index norm.
  options.age_months = 20;
  options.sex = cranio::WhoSex::kMale;
  ASSERT_EQ(f.fitter.solve_set(kCalipers, options, weights, &report, diag), Status::kOk);
  const AgePriorReport& p = report.age_prior;
  const double tissue = options.soft_tissue_mm;
  EXPECT_NEAR(100 * (p.breadth_mm - 2 * tissue) / (p.length_mm - 2 * tissue),
              p.norms.cephalic_index, 1e-9);
  EXPECT_GT(p.length_sd_mm, 0);
  EXPECT_GT(p.breadth_sd_mm, 0);
  // Ages and sexes outside the norms are refused by name.
  for (const auto& [age, sex, name] : {std::tuple{0, cranio::WhoSex::kMale, "age_months is 0"},
                                       std::tuple{25, cranio::WhoSex::kFemale, "age_months is 25"},
                                       std::tuple{6, cranio::WhoSex::kUnknown, "go together"},
                                       std::tuple{-1, cranio::WhoSex::kMale, "go together"}}) {
    options.age_months = age;
    options.sex = sex;
    EXPECT_EQ(f.fitter.solve_set(kCalipers, options, weights, &report, diag),
              Status::kInvalidArgument);
    EXPECT_NE(std::string(diag.message()).find(name), std::string::npos) << diag.message();
  }
}

TEST(AgePrior, BothSolvesAllocateNothingAndRepeatToTheBit) {
  const HeadModel model = head_model();
  Fitter f(model.view);
  const uint32_t d = model.view.mode_count;
  const uint32_t m = model.view.point_count;
  std::vector<float> weights(d), again(d), vertices(3 * m), sd(m);
  MeasurementSetOptions set_options;
  set_options.age_months = 20;
  set_options.sex = cranio::WhoSex::kMale;
  MeasurementOptions options;
  options.age_months = 3;
  options.sex = cranio::WhoSex::kFemale;
  const double skin[3] = {128, 150, 80};
  MeasurementSetReport set_report;
  MeasurementFitReport report;
  Diagnostics diag;
  {
    test::AllocationCounter counter;
    ASSERT_EQ(f.fitter.solve_set(kCalipers, set_options, weights, &set_report, diag), Status::kOk)
        << diag.message();
    ASSERT_EQ(f.fitter.vertices(vertices, diag), Status::kOk);
    ASSERT_EQ(f.fitter.posterior_sd(sd, diag), Status::kOk);
    ASSERT_EQ(f.fitter.solve_set({}, set_options, weights, &set_report, diag), Status::kOk)
        << diag.message();
    ASSERT_EQ(f.fitter.solve(skin, options, weights, &report, diag), Status::kOk) << diag.message();
    ASSERT_EQ(f.fitter.posterior_sd(sd, diag), Status::kOk);
    EXPECT_EQ(counter.allocations(), 0u);
  }
  EXPECT_TRUE(report.age_prior.applied);
  EXPECT_EQ(report.age_prior.age_months, 3);
  ASSERT_EQ(f.fitter.solve(skin, options, again, &report, diag), Status::kOk);
  EXPECT_EQ(std::memcmp(weights.data(), again.data(), d * sizeof(float)), 0);
  // The thesis's three at 3 months vs without an age: a different template.
  options.age_months = -1;
  options.sex = cranio::WhoSex::kUnknown;
  ASSERT_EQ(f.fitter.solve(skin, options, again, &report, diag), Status::kOk);
  EXPECT_FALSE(report.age_prior.applied);
  EXPECT_NE(std::memcmp(weights.data(), again.data(), d * sizeof(float)), 0);
}

}  // namespace
}  // namespace ssm::fit
