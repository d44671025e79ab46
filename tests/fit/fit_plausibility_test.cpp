// What a fit refuses before and after it runs: degenerate targets (one point, copies of one
// point, points on a line or a plane), coordinates beyond the range the fit computes in, a
// fitted scale outside the plausible band, and options out of range or not finite - each by
// name, with the outputs untouched. Through the kernel, the C ABI and `ssmkit fit`.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "cli/cli_test_support.h"
#include "fit/head_model.h"
#include "fit/measurement_fit.h"
#include "fit/surface_fitter.h"
#include "mesh/mesh_io.h"
#include "mesh/mesh_test_support.h"
#include "ssm/ssm.h"

namespace ssm::fit {
namespace {

bool contains(const std::string& text, const std::string& fragment) {
  return text.find(fragment) != std::string::npos;
}

const testing::HeadModel& head() {
  static const testing::HeadModel model = testing::head_model(true);
  return model;
}

struct Kernel {
  std::vector<std::byte> memory;
  Arena arena;
  SurfaceFitter fitter;
  Kernel(const model::ModelView& view, uint32_t max_points, uint32_t max_triangles)
      : memory(SurfaceFitter::workspace_bytes(view, max_points, max_triangles)),
        arena(memory.data(), memory.size()) {
    Diagnostics diag;
    EXPECT_EQ(fitter.init(view, max_points, max_triangles, arena, diag), Status::kOk)
        << diag.message();
  }
};

// The model's mean under a similarity of the given scale: a point cloud on the model's vertices.
std::vector<float> instance(double scale) {
  const model::ModelView& view = head().view;
  model::Similarity transform;
  transform.scale = scale;
  transform.rotation = Eigen::AngleAxisd(0.2, Eigen::Vector3d(0, 1, 0)).toRotationMatrix();
  transform.translation = Eigen::Vector3d(5, -3, 2);
  std::vector<float> points(3 * size_t{view.point_count});
  Diagnostics diag;
  EXPECT_EQ(model::model_instance(view, {}, transform, points, diag), Status::kOk);
  return points;
}

struct Outcome {
  Status status;
  std::string message;
  bool untouched;  // weights and fitted still hold the sentinel
};

Outcome fit(const std::vector<float>& target, SurfaceFitterOptions options = {}) {
  const model::ModelView& view = head().view;
  Kernel kernel(view, static_cast<uint32_t>(std::max<size_t>(target.size() / 3, 1)), 0);
  std::vector<float> weights(view.mode_count, 12345.0f);
  std::vector<float> fitted(3 * size_t{view.point_count}, 12345.0f);
  SurfaceFitResult result;
  result.iterations = 777;
  Diagnostics diag;
  Outcome out;
  out.status = kernel.fitter.fit(target, {}, {}, options, weights, fitted, &result, diag);
  out.message = diag.message();
  out.untouched = result.iterations == 777;
  for (float w : weights) out.untouched = out.untouched && w == 12345.0f;
  for (float x : fitted) out.untouched = out.untouched && x == 12345.0f;
  return out;
}

TEST(FitPlausibility, APlausibleTargetStillFits) {
  const Outcome ok = fit(instance(1.1));
  EXPECT_EQ(ok.status, Status::kOk) << ok.message;
}

TEST(FitPlausibility, DegenerateTargetsAreRefusedBeforeFitting) {
  const std::vector<float> one = {10, 20, 30};
  std::vector<float> copies;
  for (int i = 0; i < 3000; ++i) copies.insert(copies.end(), {10.5f, -2.0f, 7.0f});
  std::vector<float> two = copies;
  two[3 * 1500] += 40;
  std::vector<float> line, plane;
  for (int i = 0; i < 500; ++i) {
    const float t = static_cast<float>(i) * 0.3f - 75;
    line.insert(line.end(), {t, 0.5f * t + 3, -0.25f * t});
    const float a = static_cast<float>(i) * 2.39996f, r = 70.0f * std::sqrt(i / 500.0f);
    plane.insert(plane.end(), {r * std::cos(a), r * std::sin(a), 12.0f});
  }
  struct Case {
    const char* name;
    const std::vector<float>* target;
    Status expected;
    const char* fragment;
  };
  const Case cases[] = {
      {"one point", &one, Status::kInvalidArgument, "the target has 1 point, 1 distinct"},
      {"3,000 copies of one point", &copies, Status::kInvalidArgument,
       "the target has 3000 points, 1 distinct"},
      {"two distinct points", &two, Status::kInvalidArgument,
       "the target has 3000 points, 2 distinct"},
      {"collinear points", &line, Status::kInvalidArgument, "500 points lie on a line"},
      {"coplanar points", &plane, Status::kImplausible, "500 points lie in a plane"},
  };
  for (const Case& c : cases) {
    const Outcome out = fit(*c.target);
    EXPECT_EQ(out.status, c.expected) << c.name << ": " << out.message;
    EXPECT_TRUE(contains(out.message, c.fragment)) << c.name << ": " << out.message;
    EXPECT_TRUE(out.untouched) << c.name;
  }
}

TEST(FitPlausibility, CoordinatesBeyondTheComputedRangeAreRefusedUpFront) {
  for (double factor : {3e38 / 100, 1e12}) {
    std::vector<float> target = instance(1.0);
    for (float& x : target) x = static_cast<float>(x * factor);
    const Outcome out = fit(target);
    EXPECT_EQ(out.status, Status::kInvalidArgument) << factor << ": " << out.message;
    EXPECT_TRUE(contains(out.message, "outside the range the fit computes in (|x| <= 1e+09"))
        << out.message;
    EXPECT_TRUE(out.untouched);
  }
}

TEST(FitPlausibility, AFittedScaleOutsideThePlausibleBandIsRefused) {
  for (double scale : {0.003, 0.3, 3.0, 1000.0}) {
    const Outcome out = fit(instance(scale));
    EXPECT_EQ(out.status, Status::kImplausible) << scale << ": " << out.message;
    EXPECT_TRUE(contains(out.message, "outside the plausible band [0.5, 2]")) << out.message;
    EXPECT_TRUE(out.untouched) << scale;
  }
}

TEST(FitPlausibility, EveryOptionIsCheckedByName) {
  const std::vector<float> target = instance(1.0);
  struct Case {
    const char* field;
    void (*edit)(SurfaceFitterOptions&);
  };
  const Case cases[] = {
      {"noise_sd_mm", [](SurfaceFitterOptions& o) { o.noise_sd_mm = NAN; }},
      {"noise_sd_mm", [](SurfaceFitterOptions& o) { o.noise_sd_mm = -1; }},  // 0: the model's
      {"max_mahalanobis", [](SurfaceFitterOptions& o) { o.max_mahalanobis = -1; }},
      {"max_mahalanobis", [](SurfaceFitterOptions& o) { o.max_mahalanobis = NAN; }},
      {"mahalanobis_policy",
       [](SurfaceFitterOptions& o) { o.mahalanobis_policy = static_cast<MahalanobisPolicy>(7); }},
      {"noise_sd_mm", [](SurfaceFitterOptions& o) { o.noise_sd_mm = INFINITY; }},
      {"noise_sd_mm", [](SurfaceFitterOptions& o) { o.noise_sd_mm = 1e200; }},
      {"max_iterations", [](SurfaceFitterOptions& o) { o.max_iterations = 0; }},
      {"tolerance", [](SurfaceFitterOptions& o) { o.tolerance = NAN; }},
      {"tolerance", [](SurfaceFitterOptions& o) { o.tolerance = -1; }},
      {"tolerance", [](SurfaceFitterOptions& o) { o.tolerance = INFINITY; }},
      {"tolerance", [](SurfaceFitterOptions& o) { o.tolerance = 1; }},
      {"coarse_levels", [](SurfaceFitterOptions& o) { o.coarse_levels = 3; }},
      {"overrelaxation", [](SurfaceFitterOptions& o) { o.overrelaxation = NAN; }},
      {"overrelaxation", [](SurfaceFitterOptions& o) { o.overrelaxation = 0.5; }},
      {"overrelaxation", [](SurfaceFitterOptions& o) { o.overrelaxation = INFINITY; }},
  };
  for (const Case& c : cases) {
    SurfaceFitterOptions options;
    c.edit(options);
    const Outcome out = fit(target, options);
    EXPECT_EQ(out.status, Status::kInvalidArgument) << c.field << ": " << out.message;
    EXPECT_TRUE(contains(out.message, std::string("option ") + c.field)) << out.message;
    EXPECT_TRUE(out.untouched) << c.field;
  }
}

// ---- The C ABI -----------------------------------------------------------------------------

struct Opened {
  std::vector<unsigned char> block;
  ssm_context* context = nullptr;
  ssm_model* model = nullptr;
  explicit Opened(uint32_t max_fit_points) {
    const auto& bytes = head().bytes;
    ssm_model_open_options oo;
    EXPECT_EQ(ssm_model_open_options_default(&oo), SSM_OK);
    oo.max_fit_points = max_fit_points;
    size_t required = 0;
    EXPECT_EQ(ssm_model_memory_required_with_options(bytes.data(), bytes.size(), &oo, &required),
              SSM_OK);
    ssm_context_options co;
    EXPECT_EQ(ssm_context_options_default(&co), SSM_OK);
    co.arena_bytes = required;
    size_t block_bytes = 0;
    EXPECT_EQ(ssm_context_memory_required(&co, &block_bytes), SSM_OK);
    block.resize(block_bytes);
    EXPECT_EQ(ssm_context_create(block.data(), block.size(), &co, &context), SSM_OK);
    EXPECT_EQ(ssm_model_open_with_options(context, bytes.data(), bytes.size(), &oo, &model), SSM_OK)
        << ssm_last_error(context);
  }
  ~Opened() {
    if (model != nullptr) (void)ssm_model_close(model);
    (void)ssm_context_destroy(context);
  }
};

TEST(FitPlausibility, TheAbiRefusesADegenerateScanInsteadOfFittingItAtScaleZero) {
  Opened opened(4000);
  const uint32_t d = head().view.mode_count, m = head().view.point_count;
  std::vector<float> copies;
  for (int i = 0; i < 3000; ++i) copies.insert(copies.end(), {1.0f, 2.0f, 3.0f});
  std::vector<float> weights(d, 5.0f), vertices(3 * size_t{m}, 5.0f);
  ssm_fit_result result{};
  result.struct_size = sizeof result;
  EXPECT_EQ(ssm_fit_surface(opened.model, copies.data(), 3000, nullptr, 0, nullptr, 0, nullptr,
                            weights.data(), d, vertices.data(), vertices.size(), &result),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(opened.context), "3000 points, 1 distinct"))
      << ssm_last_error(opened.context);
  EXPECT_EQ(result.transform.scale, 0.0);  // not filled
  EXPECT_EQ(vertices[0], 5.0f);
  EXPECT_EQ(ssm_fit_surface(opened.model, copies.data(), 1, nullptr, 0, nullptr, 0, nullptr,
                            weights.data(), d, vertices.data(), vertices.size(), &result),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(opened.context), "1 point, 1 distinct"));
}

TEST(FitPlausibility, TheAbiRefusesFlagsOtherThanZeroOrOne) {
  Opened opened(4000);
  const uint32_t d = head().view.mode_count;
  const std::vector<float> target = instance(1.0);
  std::vector<float> weights(d);
  ssm_fit_options options;
  ASSERT_EQ(ssm_fit_options_default(&options), SSM_OK);
  options.estimate_scale = 7;
  EXPECT_EQ(ssm_fit_surface(opened.model, target.data(), target.size() / 3, nullptr, 0, nullptr, 0,
                            &options, weights.data(), d, nullptr, 0, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(opened.context),
                       "option ssm_fit_options.estimate_scale is 7 (must be 0 or 1)"))
      << ssm_last_error(opened.context);

  const double skin[3] = {127, 152, 84};
  ssm_template_options t;
  ASSERT_EQ(ssm_template_options_default(&t), SSM_OK);
  t.estimate_scale = 7;
  EXPECT_EQ(ssm_template_from_measurements(opened.model, skin, &t, weights.data(), d, nullptr, 0,
                                           nullptr, 0, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_TRUE(contains(ssm_last_error(opened.context),
                       "option ssm_template_options.estimate_scale is 7 (must be 0 or 1)"))
      << ssm_last_error(opened.context);
  ASSERT_EQ(ssm_template_options_default(&t), SSM_OK);
  EXPECT_EQ(ssm_template_from_measurements(opened.model, skin, &t, weights.data(), d, nullptr, 0,
                                           nullptr, 0, nullptr),
            SSM_OK)
      << ssm_last_error(opened.context);
}

TEST(FitPlausibility, EveryTemplateOptionIsCheckedByName) {
  Opened opened(0 + 1);
  const uint32_t d = head().view.mode_count;
  std::vector<float> weights(d);
  const double skin[3] = {127, 152, 84};
  struct Case {
    const char* field;
    void (*edit)(ssm_template_options&);
  };
  const Case cases[] = {
      {"tolerance", [](ssm_template_options& o) { o.tolerance = NAN; }},
      {"tolerance", [](ssm_template_options& o) { o.tolerance = -1; }},
      {"tolerance", [](ssm_template_options& o) { o.tolerance = INFINITY; }},
      {"measurement_sd_mm", [](ssm_template_options& o) { o.measurement_sd_mm = NAN; }},
      {"measurement_sd_mm", [](ssm_template_options& o) { o.measurement_sd_mm = INFINITY; }},
      {"measurement_sd_mm", [](ssm_template_options& o) { o.measurement_sd_mm = 0; }},
      {"log_scale_sd", [](ssm_template_options& o) { o.log_scale_sd = NAN; }},
      {"log_scale_sd", [](ssm_template_options& o) { o.log_scale_sd = -0.1; }},
      {"max_residual_mm", [](ssm_template_options& o) { o.max_residual_mm = NAN; }},
      {"max_residual_mm", [](ssm_template_options& o) { o.max_residual_mm = INFINITY; }},
      {"max_mahalanobis", [](ssm_template_options& o) { o.max_mahalanobis = NAN; }},
      {"max_mahalanobis", [](ssm_template_options& o) { o.max_mahalanobis = INFINITY; }},
      {"min_mm[1]", [](ssm_template_options& o) { o.min_mm[1] = NAN; }},
      {"max_mm[2]", [](ssm_template_options& o) { o.max_mm[2] = NAN; }},
      {"min_mm[0]", [](ssm_template_options& o) { o.min_mm[0] = o.max_mm[0] + 1; }},
      {"soft_tissue_mm[3]", [](ssm_template_options& o) { o.soft_tissue_mm[3] = NAN; }},
      {"soft_tissue_mm[0]", [](ssm_template_options& o) { o.soft_tissue_mm[0] = -1; }},
      {"soft_tissue_mm[4]", [](ssm_template_options& o) { o.soft_tissue_mm[4] = 30; }},
      {"max_iterations", [](ssm_template_options& o) { o.max_iterations = 0; }},
  };
  for (const Case& c : cases) {
    ssm_template_options options;
    ASSERT_EQ(ssm_template_options_default(&options), SSM_OK);
    c.edit(options);
    std::fill(weights.begin(), weights.end(), 9.0f);
    EXPECT_EQ(ssm_template_from_measurements(opened.model, skin, &options, weights.data(), d,
                                             nullptr, 0, nullptr, 0, nullptr),
              SSM_ERROR_INVALID_ARGUMENT)
        << c.field << ": " << ssm_last_error(opened.context);
    EXPECT_TRUE(contains(ssm_last_error(opened.context), c.field))
        << c.field << ": " << ssm_last_error(opened.context);
    EXPECT_EQ(weights[0], 9.0f) << c.field;
  }
}

// ---- ssmkit fit ------------------------------------------------------------------------------

void write_cloud(const std::string& path, const std::vector<float>& points) {
  std::string text = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(points.size() / 3) +
                     "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  char line[128];
  for (size_t i = 0; i < points.size(); i += 3) {
    std::snprintf(line, sizeof line, "%.9g %.9g %.9g\n", points[i], points[i + 1], points[i + 2]);
    text += line;
  }
  test::write_bytes(path, text);
}

TEST(FitPlausibility, SsmkitFitRefusesAndWritesNothing) {
  const std::string dir = test::cli_scratch("FitPlausibility");
  const std::string model = dir + "/head.ssm";
  Diagnostics diag;
  ASSERT_EQ(model::write_model_file(model, head().contents, diag), Status::kOk) << diag.message();
  std::vector<float> copies;
  for (int i = 0; i < 3000; ++i) copies.insert(copies.end(), {1.0f, 2.0f, 3.0f});
  std::vector<float> huge = instance(1.0);
  for (float& x : huge) x *= 3e36f;  // the head's ~100 mm become ~3e38
  const struct {
    const char* name;
    std::vector<float> points;
    const char* fragment;
  } cases[] = {
      {"copies", copies, "3000 points, 1 distinct"},
      {"huge", huge, "outside the range the fit computes in"},
      {"small", instance(0.003), "outside the plausible band [0.5, 2]"},
  };
  for (const auto& c : cases) {
    const std::string target = dir + "/" + c.name + ".ply";
    write_cloud(target, c.points);
    const std::string out = dir + "/" + c.name + ".stl", report = dir + "/" + c.name + ".json";
    const test::CliResult run =
        test::ssmkit(dir, "fit --model '" + model + "' --target '" + target + "' --out '" + out +
                              "' --report '" + report + "'");
    EXPECT_NE(run.exit_code, 0) << c.name;
    EXPECT_TRUE(contains(run.err, c.fragment)) << c.name << ": " << run.err;
    EXPECT_FALSE(test::exists(out)) << c.name;
    EXPECT_FALSE(test::exists(report)) << c.name;
  }
}

// The femur of Debian's libcgal-demo on the shipped cranial model used to be "fitted" at scale
// 0.0027.
TEST(FitPlausibility, SsmkitFitRefusesTheFemurOnTheCranialModel) {
  const std::string femur = test::cgal_mesh("femur.off");
  ASSERT_FALSE(femur.empty()) << "no femur.off: scripts/setup installs libcgal-demo";
  const std::string dir = test::cli_scratch("FitPlausibility");
  const std::string out = dir + "/femur.stl";
  const test::CliResult run = test::ssmkit(dir, "fit --target '" + femur + "' --out '" + out + "'");
  EXPECT_NE(run.exit_code, 0) << run.out;
  EXPECT_TRUE(contains(run.err, "outside the plausible band [0.5, 2]")) << run.err;
  EXPECT_FALSE(test::exists(out));
}

}  // namespace
}  // namespace ssm::fit
