// The plausibility fields of ssm_fit_surface through the C ABI on the shipped model: the
// defaults (the model's own noise, the model's bound, refuse), a shape beyond the bound refused
// with SSM_ERROR_IMPLAUSIBLE and out_result filled (verdict, distance, bound) but no weights,
// the constrain policy, callers with the older (smaller) structs, the skin flag, and bad
// values named.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <string>
#include <vector>

#include "fit/fit_prior.h"
#include "mesh/mesh_test_support.h"
#include "model/model_file.h"
#include "population/population.h"
#include "ssm/ssm.h"
#include "support/alloc_counter.h"

namespace {

class FitPlausibilityAbi : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string bytes =
        ssm::test::read_bytes(std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm");
    ASSERT_FALSE(bytes.empty());
    image_.resize((bytes.size() + 3) / 4);
    std::memcpy(image_.data(), bytes.data(), bytes.size());
    ssm::Diagnostics diag;
    ASSERT_EQ(ssm::model::open_model_view(
                  std::span<const std::byte>(reinterpret_cast<const std::byte*>(image_.data()),
                                             bytes.size()),
                  &view_, diag),
              ssm::Status::kOk);
    // trigonocephaly_01_of_0003 of `ssmkit population --count 10 --seed 7 --pathologies`.
    ssm::cranio::PopulationOptions population;
    population.seed = 7;
    ssm::cranio::InstanceParameters healthy, sick;
    ASSERT_EQ(ssm::cranio::sample_instance_parameters(population, 3, &healthy, diag),
              ssm::Status::kOk);
    ASSERT_EQ(ssm::cranio::pathological_parameters(
                  population, healthy, ssm::cranio::Pathology::kTrigonocephaly, 1, &sick, diag),
              ssm::Status::kOk);
    ssm::cranio::Instance skull;
    ASSERT_EQ(ssm::cranio::generate_instance(population, sick, &skull, diag), ssm::Status::kOk);
    points_ = skull.mesh.positions;
    triangles_ = skull.mesh.triangles;

    ssm_model_open_options open_options;
    ASSERT_EQ(ssm_model_open_options_default(&open_options), SSM_OK);
    open_options.max_fit_points = static_cast<uint32_t>(points_.size() / 3);
    open_options.max_fit_triangles = static_cast<uint32_t>(triangles_.size() / 3);
    ssm_context_options options;
    ssm_context_options_default(&options);
    options.thread_count = 1;
    size_t model_bytes = 0;
    ASSERT_EQ(ssm_model_memory_required_with_options(image_.data(), bytes.size(), &open_options,
                                                     &model_bytes),
              SSM_OK);
    options.arena_bytes = model_bytes;
    size_t context_bytes = 0;
    ASSERT_EQ(ssm_context_memory_required(&options, &context_bytes), SSM_OK);
    memory_.resize(context_bytes);
    ASSERT_EQ(ssm_context_create(memory_.data(), memory_.size(), &options, &context_), SSM_OK);
    ASSERT_EQ(
        ssm_model_open_with_options(context_, image_.data(), bytes.size(), &open_options, &model_),
        SSM_OK)
        << ssm_last_error(context_);
    weights_.assign(view_.mode_count, 12345.0f);
    vertices_.assign(3 * size_t{view_.point_count}, 12345.0f);
  }
  void TearDown() override {
    if (model_ != nullptr) ssm_model_close(model_);
    if (context_ != nullptr) ssm_context_destroy(context_);
  }
  ssm_status fit(const ssm_fit_options* options, ssm_fit_result* result) {
    return ssm_fit_surface(model_, points_.data(), points_.size() / 3, triangles_.data(),
                           triangles_.size() / 3, nullptr, 0, options, weights_.data(),
                           weights_.size(), vertices_.data(), vertices_.size(), result);
  }
  bool untouched() const {
    for (float w : weights_)
      if (w != 12345.0f) return false;
    for (float x : vertices_)
      if (x != 12345.0f) return false;
    return true;
  }

  ssm::model::ModelView view_;
  ssm_context* context_ = nullptr;
  ssm_model* model_ = nullptr;
  std::vector<float> points_;
  std::vector<uint32_t> triangles_;
  std::vector<float> weights_, vertices_;

 private:
  std::vector<float> image_;
  std::vector<std::byte> memory_;
};

TEST_F(FitPlausibilityAbi, DefaultsRefuseAndConstrainAreReported) {
  ssm_fit_options options;
  ASSERT_EQ(ssm_fit_options_default(&options), SSM_OK);
  EXPECT_EQ(options.noise_sd_mm, 0.0);
  EXPECT_EQ(options.max_mahalanobis, 0.0);
  EXPECT_EQ(options.mahalanobis_policy, SSM_FIT_REFUSE);
  EXPECT_EQ(options.skin, 0u);
  EXPECT_EQ(options.soft_tissue_mm, nullptr);

  ssm_fit_result result{};
  result.struct_size = sizeof result;
  {
    ssm::test::AllocationCounter counter;
    EXPECT_EQ(fit(&options, &result), SSM_ERROR_IMPLAUSIBLE);
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  EXPECT_NE(std::string(ssm_last_error(context_)).find("beyond max_mahalanobis"), std::string::npos)
      << ssm_last_error(context_);
  EXPECT_EQ(result.verdict, SSM_FIT_IMPLAUSIBLE);
  const double bound = ssm::fit::default_max_mahalanobis(view_.mode_count);
  EXPECT_EQ(result.max_mahalanobis, bound);
  EXPECT_GT(result.mahalanobis, bound);
  EXPECT_NEAR(result.noise_sd_mm, ssm::fit::model_noise_sd_mm(view_), 1e-12);
  EXPECT_TRUE(untouched());

  options.mahalanobis_policy = SSM_FIT_CONSTRAIN;
  {
    ssm::test::AllocationCounter counter;
    ASSERT_EQ(fit(&options, &result), SSM_OK) << ssm_last_error(context_);
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  EXPECT_EQ(result.verdict, SSM_FIT_CONSTRAINED);
  EXPECT_LE(result.mahalanobis, bound);
  EXPECT_GT(result.constrain_steps, 0u);
  EXPECT_GT(result.noise_sd_mm, ssm::fit::model_noise_sd_mm(view_));

  // A skin fit (the built-in table, then the caller's thickness per vertex) in the same fixed
  // memory: the bone under a 3 mm skin lies inside the fit to the same surface as bone.
  std::vector<float> bone = vertices_;
  options.skin = 1;
  std::vector<float> thickness(view_.point_count, 3.0f);
  for (int per_vertex = 0; per_vertex < 2; ++per_vertex) {
    options.soft_tissue_mm = per_vertex ? thickness.data() : nullptr;
    options.soft_tissue_count = per_vertex ? thickness.size() : 0;
    ssm::test::AllocationCounter counter;
    ASSERT_EQ(fit(&options, &result), SSM_OK) << ssm_last_error(context_);
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
    double centre[3] = {0, 0, 0}, inside = 0;
    for (size_t i = 0; i < vertices_.size(); ++i) centre[i % 3] += bone[i] / view_.point_count;
    for (size_t v = 0; v < view_.point_count; ++v) {
      double r_bone = 0, r_skin = 0;
      for (int c = 0; c < 3; ++c) {
        r_bone += std::pow(bone[3 * v + c] - centre[c], 2);
        r_skin += std::pow(vertices_[3 * v + c] - centre[c], 2);
      }
      inside += std::sqrt(r_bone) - std::sqrt(r_skin);
    }
    inside /= view_.point_count;
    EXPECT_GT(inside, 2.0) << "the skin fit's bone lies " << inside << " mm inside";
    EXPECT_LT(inside, 4.0) << "the skin fit's bone lies " << inside << " mm inside";
  }
}

// A caller built before the fields were appended: the older option size gets the defaults, the
// older result size gets everything up to max_symmetric and nothing beyond it.
TEST_F(FitPlausibilityAbi, OlderStructSizesStillWork) {
  ssm_fit_options options;
  ASSERT_EQ(ssm_fit_options_default(&options), SSM_OK);
  options.struct_size = offsetof(ssm_fit_options, max_mahalanobis);
  options.max_mahalanobis = 1000;  // beyond the old size: must not be read
  options.mahalanobis_policy = SSM_FIT_CONSTRAIN;
  std::vector<std::byte> storage(sizeof(ssm_fit_result), std::byte{0x5a});
  auto* result = reinterpret_cast<ssm_fit_result*>(storage.data());
  result->struct_size = offsetof(ssm_fit_result, noise_sd_mm);
  EXPECT_EQ(fit(&options, result), SSM_ERROR_IMPLAUSIBLE) << ssm_last_error(context_);
  EXPECT_GT(result->mahalanobis, 5.0);
  for (size_t i = offsetof(ssm_fit_result, noise_sd_mm); i < sizeof(ssm_fit_result); ++i) {
    ASSERT_EQ(storage[i], std::byte{0x5a}) << "byte " << i << " beyond the caller's struct";
  }
  result->struct_size = offsetof(ssm_fit_result, noise_sd_mm) - 8;
  EXPECT_EQ(fit(&options, result), SSM_ERROR_VERSION_MISMATCH);
}

TEST_F(FitPlausibilityAbi, BadValuesAreNamed) {
  struct Case {
    const char* field;
    void (*edit)(ssm_fit_options&);
    ssm_status expected;
  };
  static float thickness[3] = {3, 3, 3};
  const Case cases[] = {
      {"mahalanobis_policy", [](ssm_fit_options& o) { o.mahalanobis_policy = 2; },
       SSM_ERROR_INVALID_ARGUMENT},
      {"max_mahalanobis", [](ssm_fit_options& o) { o.max_mahalanobis = -1; },
       SSM_ERROR_INVALID_ARGUMENT},
      {"max_mahalanobis", [](ssm_fit_options& o) { o.max_mahalanobis = NAN; },
       SSM_ERROR_INVALID_ARGUMENT},
      {"noise_sd_mm", [](ssm_fit_options& o) { o.noise_sd_mm = -1; }, SSM_ERROR_INVALID_ARGUMENT},
      {"skin", [](ssm_fit_options& o) { o.skin = 2; }, SSM_ERROR_INVALID_ARGUMENT},
      {"soft_tissue_count", [](ssm_fit_options& o) { o.soft_tissue_count = 3; },
       SSM_ERROR_NULL_ARGUMENT},
      {"soft_tissue_mm has 3 values",
       [](ssm_fit_options& o) {
         o.skin = 1;
         o.soft_tissue_mm = thickness;
         o.soft_tissue_count = 3;
       },
       SSM_ERROR_INVALID_ARGUMENT},
  };
  for (const Case& c : cases) {
    ssm_fit_options options;
    ASSERT_EQ(ssm_fit_options_default(&options), SSM_OK);
    c.edit(options);
    ssm_fit_result result{};
    result.struct_size = sizeof result;
    EXPECT_EQ(fit(&options, &result), c.expected) << c.field;
    EXPECT_NE(std::string(ssm_last_error(context_)).find(c.field), std::string::npos)
        << c.field << ": " << ssm_last_error(context_);
    EXPECT_TRUE(untouched()) << c.field;
  }
}

}  // namespace
