// The default model's pipeline as a library call: one recipe gives one model, bit for bit, for
// any thread count; the model carries the complex's landmarks and cells; bad recipes and
// missing landmarks are refused by name. (The full 60-instance recipe against the shipped file
// is CliDefaultModel.RebuildsTheShippedModelBitForBit.)
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "correspond/cell_complex.h"
#include "cranio_model/default_model.h"
#include "model/model_file.h"

namespace {

using ssm::Status;
using ssm::cranio_model::DefaultModel;
using ssm::cranio_model::DefaultModelRecipe;

ssm::correspond::CellComplex shipped_complex() {
  ssm::correspond::CellComplex complex;
  ssm::Diagnostics diag;
  const std::string path = std::string(SSM_SOURCE_DIR) + "/data/complexes/infant-neurocranium.json";
  EXPECT_EQ(ssm::correspond::read_complex_json(path.c_str(), &complex, diag), Status::kOk)
      << diag.message();
  return complex;
}

// A small recipe: the minimum count on coarse instances, so the test takes seconds.
DefaultModelRecipe small_recipe() {
  DefaultModelRecipe recipe;
  recipe.count = 10;
  recipe.seed = 7;
  recipe.min_frequency = 22;
  recipe.max_frequency = 24;
  return recipe;
}

std::vector<std::byte> bytes_of(const DefaultModel& model) {
  std::vector<std::byte> bytes;
  ssm::Diagnostics diag;
  EXPECT_EQ(ssm::model::serialize_model(model.contents, &bytes, diag), Status::kOk)
      << diag.message();
  return bytes;
}

TEST(DefaultModelRecipe, OneRecipeGivesOneModelForAnyThreadCount) {
  const ssm::correspond::CellComplex complex = shipped_complex();
  ssm::Diagnostics diag;
  DefaultModel one, two;
  ASSERT_EQ(ssm::cranio_model::build_default_model(complex, small_recipe(), 1, &one, diag),
            Status::kOk)
      << diag.message();
  ASSERT_EQ(ssm::cranio_model::build_default_model(complex, small_recipe(), 2, &two, diag),
            Status::kOk)
      << diag.message();
  EXPECT_EQ(bytes_of(one), bytes_of(two));

  // What the model is made of: 10 corresponded shapes of its point count, at most 9 modes.
  const ssm::model::ModelContents& c = one.contents;
  ASSERT_EQ(one.shapes.size(), 10u);
  EXPECT_EQ(static_cast<uint32_t>(one.shapes[0].cols()), c.point_count);
  EXPECT_GE(c.mode_count(), 1u);
  EXPECT_LE(c.mode_count(), 9u);
  EXPECT_EQ(one.triangles, c.triangles);
  EXPECT_GE(one.build.variance_kept, 0.98);

  // Every complex vertex is an exact vertex landmark; the cells are the regions and cover
  // every vertex.
  for (const std::string& name : complex.vertices) {
    bool found = false;
    for (const auto& landmark : c.landmarks) {
      if (landmark.name != name) continue;
      found = true;
      EXPECT_EQ(landmark.kind, ssm::model::LandmarkKind::kVertex) << name;
      EXPECT_LT(landmark.element, c.point_count) << name;
    }
    EXPECT_TRUE(found) << "landmark " << name;
  }
  ASSERT_EQ(c.regions.size(), complex.cells.size());
  std::vector<bool> covered(c.point_count, false);
  for (size_t r = 0; r < c.regions.size(); ++r) {
    EXPECT_EQ(c.regions[r].name, complex.cells[r].name);
    for (uint32_t v : c.regions[r].vertices) covered[v] = true;
  }
  for (uint32_t v = 0; v < c.point_count; ++v) ASSERT_TRUE(covered[v]) << "vertex " << v;

  // The provenance names the recipe.
  bool seed_found = false;
  for (const auto& [key, value] : c.metadata) {
    if (key == "population_seed") seed_found = value == "7";
  }
  EXPECT_TRUE(seed_found);
}

TEST(DefaultModelRecipe, RefusesABadRecipeAndAMissingLandmarkByName) {
  const ssm::correspond::CellComplex complex = shipped_complex();
  ssm::Diagnostics diag;
  DefaultModel model;
  DefaultModelRecipe recipe = small_recipe();
  recipe.count = 9;
  EXPECT_EQ(ssm::cranio_model::build_default_model(complex, recipe, 1, &model, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::strstr(diag.message(), "count 9"), nullptr) << diag.message();

  std::vector<ssm::cranio::Instance> instances;
  ssm::cranio::PopulationOptions options;
  options.min_frequency = 22;
  options.max_frequency = 22;
  ASSERT_EQ(ssm::cranio_model::generate_healthy_population(options, 1, 1, &instances, diag),
            Status::kOk)
      << diag.message();
  std::vector<ssm::cranio::Landmark> landmarks = instances[0].landmarks;
  const std::string dropped = complex.vertices[0];
  std::erase_if(landmarks, [&](const ssm::cranio::Landmark& l) { return l.name == dropped; });
  std::vector<ssm::geodesic::SurfacePoint> points;
  EXPECT_EQ(ssm::cranio_model::complex_landmark_points(complex, landmarks, instances[0].mesh,
                                                       &points, diag),
            Status::kMalformed);
  EXPECT_NE(std::strstr(diag.message(), ("no landmark '" + dropped + "'").c_str()), nullptr)
      << diag.message();
  // With all of them: one point per complex vertex.
  ASSERT_EQ(ssm::cranio_model::complex_landmark_points(complex, instances[0].landmarks,
                                                       instances[0].mesh, &points, diag),
            Status::kOk)
      << diag.message();
  EXPECT_EQ(points.size(), complex.vertices.size());
}

}  // namespace
