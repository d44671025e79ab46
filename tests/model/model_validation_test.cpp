// One validation for every opener: .ssm files whose checksums are right but whose contents are
// not (non-orthonormal modes, absurd training-shape counts, a total variance below the modes'
// own, bad vertex-landmark weights, duplicate names, degenerate triangles) are refused by
// ssm::model::open_model_view, by ssm_model_open with the same message, and by the CLI.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "cli/cli_test_support.h"
#include "fit/head_model.h"
#include "model/model_file.h"
#include "model_test_support.h"
#include "ssm/ssm.h"

namespace {

using ssm::Diagnostics;
using ssm::Status;

using ssm::model::testing::directory_entry;
using ssm::model::testing::peek;
using ssm::model::testing::poke;
using ssm::model::testing::section_offset;

size_t section_size(const std::vector<std::byte>& bytes, uint32_t kind) {
  return static_cast<size_t>(peek<uint64_t>(bytes, directory_entry(bytes, kind) + 16));
}

constexpr uint32_t kModes = 2, kVariances = 3, kTriangles = 4, kLandmarks = 5, kRegions = 6,
                   kMetadata = 8;

struct Edit {
  const char* name;
  std::function<void(std::vector<std::byte>&)> edit;
  Status expected;
  const char* fragment;
};

std::vector<Edit> edits() {
  return {
      {"modes scaled by 3 (not orthonormal)",
       [](auto& b) {
         const size_t at = section_offset(b, kModes);
         for (size_t i = 0; i < section_size(b, kModes) / 4; ++i) {
           poke<float>(b, at + 4 * i, 3 * peek<float>(b, at + 4 * i));
         }
       },
       Status::kMalformed, "MODES are not orthonormal"},
      {"one mode doubled",
       [](auto& b) {
         const size_t at = section_offset(b, kModes);
         poke<float>(b, at, 2 * peek<float>(b, at) + 0.5f);
       },
       Status::kMalformed, "MODES are not orthonormal"},
      {"huge training-shape count", [](auto& b) { poke<uint32_t>(b, 52, 0xFFFFFFFFu); },
       Status::kMalformed, "training_shape_count is 4294967295"},
      {"total variance 0", [](auto& b) { poke<double>(b, 56, 0.0); }, Status::kMalformed,
       "total_variance is 0"},
      {"total variance below the modes'",
       [](auto& b) {
         poke<double>(b, 56,
                      0.5 * static_cast<double>(peek<float>(b, section_offset(b, kVariances))));
       },
       Status::kMalformed, "less than the sum of the VARIANCES"},
      {"NaN weight on a vertex landmark",
       [](auto& b) { poke<float>(b, section_offset(b, kLandmarks) + 16, NAN); }, Status::kMalformed,
       "landmark 0 (porion_left) is a vertex landmark with barycentric weights (nan"},
      {"weight 2 on a vertex landmark",
       [](auto& b) { poke<float>(b, section_offset(b, kLandmarks) + 16, 2.0f); },
       Status::kMalformed,
       "landmark 0 (porion_left) is a vertex landmark with barycentric weights (2, 0, 0)"},
      {"duplicate landmark",
       [](auto& b) {
         const size_t at = section_offset(b, kLandmarks);
         poke<uint32_t>(b, at + 32, peek<uint32_t>(b, at));
         poke<uint32_t>(b, at + 32 + 4, peek<uint32_t>(b, at + 4));
       },
       Status::kMalformed, "landmarks 0 and 1 are both named \"porion_left\""},
      {"triangle id out of range",
       [](auto& b) { poke<uint32_t>(b, section_offset(b, kTriangles) + 4, 2562); },
       Status::kMalformed, "triangle 0 uses vertex 2562 of 2562"},
      {"degenerate triangle",
       [](auto& b) {
         const size_t at = section_offset(b, kTriangles);
         poke<uint32_t>(b, at + 4, peek<uint32_t>(b, at));
       },
       Status::kMalformed, "triangle 0 is degenerate"},
  };
}

const ssm::fit::testing::HeadModel& head() {
  static const ssm::fit::testing::HeadModel model = ssm::fit::testing::head_model();
  return model;
}

std::vector<std::byte> head_bytes() {
  std::vector<std::byte> bytes;
  Diagnostics diag;
  EXPECT_EQ(ssm::model::serialize_model(head().contents, &bytes, diag), Status::kOk)
      << diag.message();
  return bytes;
}

bool contains(const std::string& text, const std::string& fragment) {
  return text.find(fragment) != std::string::npos;
}

TEST(ModelValidation, TheUneditedHeadModelOpens) {
  const auto bytes = head_bytes();
  ssm::model::ModelView view;
  Diagnostics diag;
  EXPECT_EQ(ssm::model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
}

TEST(ModelValidation, ViewAndAbiRefuseEachEditWithTheSameMessage) {
  const auto original = head_bytes();
  size_t required = 0;
  ASSERT_EQ(ssm_model_memory_required(original.data(), original.size(), &required), SSM_OK);
  ssm_context_options options;
  ASSERT_EQ(ssm_context_options_default(&options), SSM_OK);
  options.arena_bytes = required + 4096;
  size_t block_bytes = 0;
  ASSERT_EQ(ssm_context_memory_required(&options, &block_bytes), SSM_OK);
  std::vector<unsigned char> block(block_bytes);
  ssm_context* context = nullptr;
  ASSERT_EQ(ssm_context_create(block.data(), block.size(), &options, &context), SSM_OK);
  for (const Edit& e : edits()) {
    auto bytes = original;
    e.edit(bytes);
    ssm::model::seal_model_checksums(bytes);
    ssm::model::ModelView view;
    Diagnostics diag;
    EXPECT_EQ(ssm::model::open_model_view(bytes, &view, diag), e.expected)
        << e.name << ": " << diag.message();
    EXPECT_TRUE(contains(diag.message(), e.fragment))
        << e.name << ": \"" << diag.message() << "\" lacks \"" << e.fragment << "\"";
    ssm_model* model = nullptr;
    EXPECT_EQ(ssm_model_open(context, bytes.data(), bytes.size(), &model),
              static_cast<ssm_status>(e.expected))
        << e.name << ": " << ssm_last_error(context);
    EXPECT_EQ(model, nullptr) << e.name;
    EXPECT_EQ(std::string(ssm_last_error(context)),
              std::string("ssm_model_open: ") + diag.message())
        << e.name;
    size_t need = 0;
    EXPECT_EQ(ssm_model_memory_required(bytes.data(), bytes.size(), &need),
              static_cast<ssm_status>(e.expected))
        << e.name;
    if (model != nullptr) {
      (void)ssm_model_close(model);
    }
  }
  EXPECT_EQ(ssm_context_destroy(context), SSM_OK);
}

TEST(ModelValidation, TheCliRefusesEachEditAndWritesNothing) {
  const std::string dir = ssm::test::cli_scratch("ModelValidation");
  const auto original = head_bytes();
  int index = 0;
  for (const Edit& e : edits()) {
    auto bytes = original;
    e.edit(bytes);
    ssm::model::seal_model_checksums(bytes);
    const std::string model = dir + "/bad" + std::to_string(index++) + ".ssm";
    ssm::test::write_bytes(model,
                           std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
    const std::string out = dir + "/t.stl";
    const ssm::test::CliResult run =
        ssm::test::ssmkit(dir, "template --width 127 --length 152 --height 84 --model '" + model +
                                   "' --out '" + out + "' --report '" + dir + "/t.json'");
    EXPECT_NE(run.exit_code, 0) << e.name;
    EXPECT_TRUE(contains(run.err, e.fragment)) << e.name << ": " << run.err;
    EXPECT_FALSE(ssm::test::exists(out)) << e.name;
    EXPECT_FALSE(ssm::test::exists(dir + "/t.json")) << e.name;
  }
  // fit opens the model the same way.
  auto bytes = original;
  edits()[0].edit(bytes);
  ssm::model::seal_model_checksums(bytes);
  const std::string model = dir + "/scaled-modes.ssm";
  ssm::test::write_bytes(model,
                         std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  const ssm::test::CliResult run =
      ssm::test::ssmkit(dir, "fit --target '" + std::string(SSM_SOURCE_DIR) +
                                 "/tests/data/meshes/tetrahedron.off' --model '" + model +
                                 "' --out '" + dir + "/f.stl'");
  EXPECT_NE(run.exit_code, 0);
  EXPECT_TRUE(contains(run.err, "MODES are not orthonormal")) << run.err;
  EXPECT_FALSE(ssm::test::exists(dir + "/f.stl"));
}

}  // namespace
