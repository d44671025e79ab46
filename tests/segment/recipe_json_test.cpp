// The liver recipe as JSON: Table 5.1 (and an edited recipe with every kind of value) reads back
// equal field by field and writes the same text again; bad input is refused with the step and
// the field named.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "segment/recipe_json.h"

namespace ssm {
namespace {

void expect_same(const std::vector<PipelineStep>& a, const std::vector<PipelineStep>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE(a[i].name);
    EXPECT_EQ(a[i].kind, b[i].kind);
    EXPECT_EQ(a[i].name, b[i].name);
    EXPECT_EQ(a[i].only_without_tumour, b[i].only_without_tumour);
    EXPECT_EQ(a[i].minimum, b[i].minimum);
    switch (a[i].kind) {
      case StepKind::kPreprocess:
        ASSERT_EQ(a[i].passes.size(), b[i].passes.size());
        for (size_t p = 0; p < a[i].passes.size(); ++p) {
          EXPECT_EQ(a[i].passes[p].time, b[i].passes[p].time);
          EXPECT_EQ(a[i].passes[p].time_step, b[i].passes[p].time_step);
          EXPECT_EQ(a[i].passes[p].lambda, b[i].passes[p].lambda);
          EXPECT_EQ(a[i].passes[p].sigma, b[i].passes[p].sigma);
        }
        break;
      case StepKind::kInit:
        EXPECT_EQ(a[i].init_lungs, b[i].init_lungs);
        if (a[i].init_lungs) {  // the box centre and a position do not apply then
          EXPECT_EQ(a[i].init_lung.reference_angle_deg, b[i].init_lung.reference_angle_deg);
          EXPECT_EQ(a[i].init_lung.gap_mm, b[i].init_lung.gap_mm);
          break;
        }
        EXPECT_EQ(a[i].init_box_centre, b[i].init_box_centre);
        if (!a[i].init_box_centre) {
          for (int k = 0; k < 3; ++k) EXPECT_EQ(a[i].init_position[k], b[i].init_position[k]);
        }
        break;
      case StepKind::kEstimate: EXPECT_EQ(a[i].estimate_tumour, b[i].estimate_tumour); break;
      case StepKind::kSsm:
        EXPECT_EQ(a[i].ssm.shape, b[i].ssm.shape);
        EXPECT_EQ(a[i].ssm.modes, b[i].ssm.modes);
        EXPECT_EQ(a[i].ssm.profile.length, b[i].ssm.profile.length);
        EXPECT_EQ(a[i].ssm.profile.samples, b[i].ssm.profile.samples);
        EXPECT_EQ(a[i].ssm.epsilon, b[i].ssm.epsilon);
        EXPECT_EQ(a[i].ssm.max_iterations, b[i].ssm.max_iterations);
        EXPECT_EQ(a[i].ssm.min_scale, b[i].ssm.min_scale);
        EXPECT_EQ(a[i].ssm.max_scale, b[i].ssm.max_scale);
        EXPECT_EQ(a[i].ssm.weight_limit, b[i].ssm.weight_limit);
        EXPECT_EQ(a[i].ssm.noise_variance, b[i].ssm.noise_variance);
        break;
      case StepKind::kFreeForm:
        EXPECT_EQ(a[i].cffd.band_radius, b[i].cffd.band_radius);
        EXPECT_EQ(a[i].cffd.profile.length, b[i].cffd.profile.length);
        EXPECT_EQ(a[i].cffd.profile.samples, b[i].cffd.profile.samples);
        EXPECT_EQ(a[i].cffd.epsilon, b[i].cffd.epsilon);
        EXPECT_EQ(a[i].cffd.max_iterations, b[i].cffd.max_iterations);
        break;
      case StepKind::kRemesh:
      case StepKind::kFillSlices: break;
    }
  }
}

TEST(RecipeJson, TableFiveOneReadsBackEqual) {
  for (double slice : {0.4, 1.0, 3.0}) {
    const std::vector<PipelineStep> recipe = table51_recipe(slice);
    const std::string text = recipe_json(recipe);
    std::vector<PipelineStep> back;
    Diagnostics diag;
    ASSERT_EQ(parse_recipe_json(text, "table51.json", &back, diag), Status::kOk)
        << diag.message() << "\n"
        << text;
    expect_same(recipe, back);
    EXPECT_EQ(recipe_json(back), text);
  }
  // the values the text carries are Table 5.1's (spot checks against the table)
  const std::string text = recipe_json(table51_recipe(3.0));
  EXPECT_NE(text.find("\"name\": \"11 Opt-SSM L 20\", \"only_without_tumour\": true"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("\"band_radius_mm\": 10, \"profile_length_mm\": 30, \"profile_samples\": 60"),
            std::string::npos)
      << text;
}

TEST(RecipeJson, AnEditedRecipeReadsBackEqual) {
  std::vector<PipelineStep> recipe = table51_recipe(1.0);
  recipe[0].passes.resize(1);
  recipe[0].passes[0].lambda = 0.1 + 0.2;  // not a short decimal: 17 digits must carry it
  recipe[1].init_box_centre = false;
  recipe[1].init_position[0] = -12.5;
  recipe[1].init_position[1] = 1.0 / 3;
  recipe[1].init_position[2] = 1e-7;
  recipe[2].estimate_tumour = false;
  recipe[3].name = "pose \"quoted\" \\ step";
  recipe[3].ssm.noise_variance = 2.25;
  recipe[3].ssm.min_scale = 0.8;
  recipe.back().only_without_tumour = true;
  recipe.insert(recipe.begin() + 2, recipe[1]);  // a second init, from the lungs
  recipe[2].init_lungs = true;
  recipe[2].init_lung.reference_angle_deg = -35.5;
  recipe[2].init_lung.gap_mm = 4;
  const std::string text = recipe_json(recipe);
  std::vector<PipelineStep> back;
  Diagnostics diag;
  ASSERT_EQ(parse_recipe_json(text, "edited.json", &back, diag), Status::kOk) << diag.message();
  expect_same(recipe, back);
  EXPECT_EQ(back[0].passes[0].lambda, 0.1 + 0.2);
}

// Replaces the first occurrence of `from` in the Table 5.1 text by `to`.
std::string edited(const std::string& from, const std::string& to) {
  std::string text = recipe_json(table51_recipe(3.0));
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(RecipeJson, BadInputNamesTheStepAndTheField) {
  struct Case {
    std::string text;
    const char* message;
  };
  const std::vector<Case> cases = {
      {edited("\"profile_samples\": 50", "\"profile_samples\": 2"),
       "recipe step 4 ('4 Opt-SSM pose'): \"profile_samples\" must be a number >= 3"},
      {edited("\"profile_samples\": 50", "\"profile_samples\": 50.5"),
       "step 4 ('4 Opt-SSM pose'): \"profile_samples\" must be a whole number (got 50.5)"},
      {edited("\"profile_length_mm\": 50", "\"profile_length_mm\": -1"),
       "step 4 ('4 Opt-SSM pose'): \"profile_length_mm\" must be a number > 0"},
      {edited("\"epsilon_mm\": 0.1", "\"epsilon_mm\": \"small\""),
       "step 4 ('4 Opt-SSM pose'): \"epsilon_mm\" must be a number > 0"},
      {edited("\"profile_length_mm\": 50, ", ""),
       "step 4 ('4 Opt-SSM pose'): \"profile_length_mm\" is missing"},
      {edited("\"shape\": false", "\"shape\": false, \"band_radius_mm\": 3"),
       "step 4 ('4 Opt-SSM pose'): \"band_radius_mm\" is not a field of a \"ssm\" step"},
      {edited("\"kind\": \"ssm\"", "\"kind\": \"snake\""),
       "recipe step 4: \"kind\" must be one of"},
      {edited("\"g_min\": \"zero\"", "\"g_min\": 0"),
       "step 4 ('4 Opt-SSM pose'): \"g_min\" must be \"zero\" or \"liver_or_tumour\""},
      {edited("\"shape\": true, \"modes\": 5", "\"shape\": true, \"modes\": 0"),
       "step 6 ('6 Opt-SSM 5 modes'): \"modes\" must be >= 1 when \"shape\" is true"},
      {edited("\"min_scale\": 0.5", "\"min_scale\": 1.5"),
       "\"min_scale\" must be a number > 0 and <= 1 (got 1.5)"},
      {edited("\"position\": \"box_centre\"", "\"position\": [1, 2]"),
       "step 2 ('2 Init'): \"position\" must be \"lungs\", \"box_centre\" or [x, y, z]"},
      {edited("\"position\": \"box_centre\"", "\"position\": \"box_centre\", \"gap_mm\": 2"),
       "step 2 ('2 Init'): \"gap_mm\" belongs to \"position\": \"lungs\" only"},
      {edited("\"position\": \"box_centre\"",
              "\"position\": \"lungs\", \"reference_angle_deg\": 200"),
       "step 2 ('2 Init'): \"reference_angle_deg\" must be a number >= -180 and <= 180"},
      {edited("\"tumour\": true", "\"tumour\": 1"),
       "step 3 ('3 Estimate'): \"tumour\" must be true or false"},
      {edited("\"only_without_tumour\": true", "\"only_without_tumour\": \"yes\""),
       "step 11 ('11 Opt-SSM L 20'): \"only_without_tumour\" must be true or false"},
      {edited("\"lambda\": ", "\"lambda\": -"),
       "step 1 ('1 Preproc'): \"passes[0].lambda\" must be a number > 0"},
      {edited("\"sigma_mm\": 3", "\"sigma_mm\": 3, \"radius\": 2"),
       "step 1 ('1 Preproc'): \"passes[0].radius\" is not a field of a diffusion pass"},
      {edited("\"band_radius_mm\": 10", "\"band_radius_mm\": 0"),
       "step 13 ('13 Opt-CFFD'): \"band_radius_mm\" must be a number > 0"},
      {edited("\"name\": \"12 Remeshing\"", "\"name\": \"12 Remeshing\", \"modes\": 3"),
       "step 12 ('12 Remeshing'): \"modes\" is not a field of a \"remesh\" step"},
      {edited("\"name\": \"2 Init\"", "\"name\": \"\""), "step 2: \"name\" must be a non-empty"},
      {edited("\"ssmkit-liver-recipe\"", "\"something-else\""), "not a liver recipe"},
      {edited("\"version\": 1", "\"version\": 2"), "recipe \"version\" must be 1"},
      {edited("\"version\": 1", "\"version\": 1, \"author\": \"me\""),
       "\"author\" is not a field of a recipe"},
      {"{\"format\": \"ssmkit-liver-recipe\", \"version\": 1, \"steps\": []}",
       "\"steps\" must be an array of 1 to 64 steps"},
      {edited("\"tumour\": true", "\"tumour\": true, \"tumour\": false"),
       "duplicate key \"tumour\""},
      {recipe_json(table51_recipe(3.0)).substr(0, 200), "recipe JSON: "},
      {edited("\"epsilon_mm\": 0.1", "\"epsilon_mm\": 1e999"), "malformed number"},
  };
  for (const Case& c : cases) {
    std::vector<PipelineStep> out = table51_recipe(3.0);
    const size_t before = out.size();
    Diagnostics diag;
    EXPECT_EQ(parse_recipe_json(c.text, "bad.json", &out, diag), Status::kMalformed) << c.message;
    EXPECT_NE(std::string(diag.message()).find(c.message), std::string::npos)
        << "expected: " << c.message << "\ngot: " << diag.message();
    EXPECT_NE(std::string(diag.message()).find("bad.json"), std::string::npos) << diag.message();
    EXPECT_EQ(out.size(), before);  // left as it was
  }
}

TEST(RecipeJson, ReadsAndWritesFiles) {
  const std::string path = std::string(SSM_BINARY_DIR) + "/recipe_json_test.json";
  const std::vector<PipelineStep> recipe = table51_recipe(2.0);
  Diagnostics diag;
  ASSERT_EQ(write_recipe_json(path.c_str(), recipe, diag), Status::kOk) << diag.message();
  std::vector<PipelineStep> back;
  ASSERT_EQ(read_recipe_json(path.c_str(), &back, diag), Status::kOk) << diag.message();
  expect_same(recipe, back);
  EXPECT_NE(read_recipe_json("/nonexistent/recipe.json", &back, diag), Status::kOk);
  EXPECT_NE(std::string(diag.message()).find("/nonexistent/recipe.json"), std::string::npos)
      << diag.message();
  std::remove(path.c_str());
}

}  // namespace
}  // namespace ssm
