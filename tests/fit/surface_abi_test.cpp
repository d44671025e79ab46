// ssm_fit_surface through the C ABI: a model opened in caller memory with a fit capacity, a
// scan fit with zero heap allocations per call, and the errors the ABI names (capacity, NaN,
// sizes, handles, structs).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "fit/head_model.h"
#include "model/shape_model.h"
#include "ssm/ssm.h"
#include "support/alloc_counter.h"

namespace {

struct Opened {
  std::vector<std::byte> context_memory;
  ssm_context* context = nullptr;
  ssm_model* model = nullptr;
  ssm::fit::testing::HeadModel head;

  // threads: the context's thread_count (0 = all cores, the default).
  explicit Opened(uint32_t max_points, uint32_t max_triangles, uint32_t threads = 0,
                  bool landmarks = false)
      : head(ssm::fit::testing::head_model(landmarks, 4, 5)) {
    ssm_model_open_options open_options;
    EXPECT_EQ(ssm_model_open_options_default(&open_options), SSM_OK);
    open_options.max_fit_points = max_points;
    open_options.max_fit_triangles = max_triangles;
    ssm_context_options options;
    ssm_context_options_default(&options);
    options.thread_count = threads;
    size_t model_bytes = 0;
    EXPECT_EQ(ssm_model_memory_required_with_options(head.bytes.data(), head.bytes.size(),
                                                     &open_options, &model_bytes),
              SSM_OK);
    options.arena_bytes = model_bytes;
    size_t bytes = 0;
    EXPECT_EQ(ssm_context_memory_required(&options, &bytes), SSM_OK);
    context_memory.resize(bytes);
    EXPECT_EQ(ssm_context_create(context_memory.data(), bytes, &options, &context), SSM_OK);
    EXPECT_EQ(ssm_model_open_with_options(context, head.bytes.data(), head.bytes.size(),
                                          &open_options, &model),
              SSM_OK)
        << ssm_last_error(context);
  }
  ~Opened() {
    if (model != nullptr) ssm_model_close(model);
    if (context != nullptr) ssm_context_destroy(context);
  }
};

// T(mean + P b) of the head model with known b and T.
struct Target {
  std::vector<float> weights;
  ssm::model::Similarity transform;
  std::vector<float> points;
};

Target target(const ssm::model::ModelView& view) {
  Target out;
  for (uint32_t k = 0; k < view.mode_count; ++k) {
    out.weights.push_back(static_cast<float>((k % 2 ? -0.7 : 0.9) * std::sqrt(view.variances[k])));
  }
  out.transform.scale = 1.0;  // rigid: the head model's stretch modes can trade against scale
  out.transform.rotation =
      Eigen::AngleAxisd(-0.2, Eigen::Vector3d(1, 0.5, 0).normalized()).toRotationMatrix();
  out.transform.translation = Eigen::Vector3d(-4, 10, 30);
  out.points.resize(3 * size_t{view.point_count});
  ssm::Diagnostics diag;
  EXPECT_EQ(ssm::model::model_instance(view, out.weights, out.transform, out.points, diag),
            ssm::Status::kOk);
  return out;
}

// A target turned 150 degrees, moved 100 mm and written in cm: the fit detects the units,
// starts from the three landmarks given (or, without them, from the automatic alignment) and
// recovers the shape - in fixed memory, without allocating.
TEST(SurfaceFitAbi, PosedTargetInCentimetresWithLandmarksWithoutAllocation) {
  Opened opened(5000, 10000, 1, true);
  const ssm::model::ModelView& view = opened.head.view;
  const uint32_t m = view.point_count, d = view.mode_count;
  Target truth = target(view);
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(150 * M_PI / 180, Eigen::Vector3d(1, 1, 0.3).normalized())
          .toRotationMatrix();
  for (size_t i = 0; i < truth.points.size(); i += 3) {
    const Eigen::Vector3d p =
        turn * Eigen::Vector3d(truth.points[i], truth.points[i + 1], truth.points[i + 2]) +
        Eigen::Vector3d(100, -60, 80);
    for (int c = 0; c < 3; ++c) truth.points[i + c] = static_cast<float>(p[c] / 10);  // cm
  }
  ssm_fit_options options;
  ASSERT_EQ(ssm_fit_options_default(&options), SSM_OK);
  options.noise_sd_mm = 1e-3;
  options.tolerance = 1e-12;
  options.estimate_scale = 0;
  options.landmark_count = 3;
  const char* names[3] = {"porion_left", "porion_right", "nasion"};
  for (int k = 0; k < 3; ++k) {
    uint32_t index = 0;
    ASSERT_EQ(ssm_model_find_landmark(opened.model, names[k], &index), SSM_OK);
    ASSERT_EQ(ssm_model_landmark_position(opened.model, index, truth.points.data(),
                                          truth.points.size(), &options.landmarks[3 * k]),
              SSM_OK);
  }
  std::vector<float> weights(d), vertices(3 * size_t{m});
  ssm_fit_result results[2];
  {
    ssm::test::AllocationCounter counter;
    for (int round = 0; round < 2; ++round) {
      options.landmark_count = round == 0 ? 3 : 0;
      results[round].struct_size = sizeof(ssm_fit_result);
      ASSERT_EQ(ssm_fit_surface(opened.model, truth.points.data(), m, view.triangles.data(),
                                view.triangle_count(), nullptr, 0, &options, weights.data(), d,
                                vertices.data(), vertices.size(), &results[round]),
                SSM_OK)
          << round << ": " << ssm_last_error(opened.context);
      if (round == 0) {
        for (uint32_t k = 0; k < d; ++k) {
          ASSERT_NEAR(weights[k], truth.weights[k], 1e-2 * std::sqrt(view.variances[k])) << k;
        }
      }
    }
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  EXPECT_EQ(results[0].alignment_chosen, 100u);
  EXPECT_EQ(results[0].alignment_hypotheses, 0u);
  EXPECT_LT(results[0].landmark_rms_mm, 0.05);
  EXPECT_EQ(results[1].alignment_hypotheses, 24u);  // 24 axis matches at one size (rigid)
  for (const ssm_fit_result& r : results) {
    EXPECT_EQ(r.target_units_mm, 10.0);
    EXPECT_EQ(r.units_detected, 1u);
    EXPECT_LT(r.model_to_target.mean, 0.05);  // mm
    EXPECT_GT(r.target_used_fraction, 0.99);
    EXPECT_EQ(r.target_used + r.target_outside_roi + r.target_on_model_boundary +
                  r.target_beyond_bound + r.target_normal_mismatch,
              m);
  }
  // Landmarks the model does not have, a landmark count other than 0 or 3.
  Opened plain(5000, 10000, 1, false);
  options.landmark_count = 3;
  EXPECT_EQ(ssm_fit_surface(plain.model, truth.points.data(), m, view.triangles.data(),
                            view.triangle_count(), nullptr, 0, &options, weights.data(), d, nullptr,
                            0, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(ssm_last_error(plain.context)).find("porion_left"), std::string::npos);
  options.landmark_count = 2;
  EXPECT_EQ(ssm_fit_surface(opened.model, truth.points.data(), m, view.triangles.data(),
                            view.triangle_count(), nullptr, 0, &options, weights.data(), d, nullptr,
                            0, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(ssm_last_error(opened.context)).find("landmark_count"), std::string::npos);
}

TEST(SurfaceFitAbi, ScanFitInFixedMemoryWithoutAllocation) {
  Opened opened(5000, 10000);
  const ssm::model::ModelView& view = opened.head.view;
  const uint32_t m = view.point_count, d = view.mode_count;
  const Target truth = target(view);
  std::vector<float> weights(d), vertices(3 * size_t{m});
  ssm_fit_options options;
  ASSERT_EQ(ssm_fit_options_default(&options), SSM_OK);
  options.noise_sd_mm = 1e-3;
  options.tolerance = 1e-12;
  options.estimate_scale = 0;
  ssm_fit_result result;
  result.struct_size = sizeof result;
  {
    ssm::test::AllocationCounter counter;
    for (int round = 0; round < 2; ++round) {
      // A mesh target, then the same instance as a bare point cloud.
      const size_t triangles = round == 0 ? view.triangle_count() : 0;
      ASSERT_EQ(
          ssm_fit_surface(opened.model, truth.points.data(), m,
                          round == 0 ? view.triangles.data() : nullptr, triangles, nullptr, 0,
                          &options, weights.data(), d, vertices.data(), vertices.size(), &result),
          SSM_OK)
          << ssm_last_error(opened.context);
      for (uint32_t k = 0; k < d; ++k) {
        ASSERT_NEAR(weights[k], truth.weights[k], 1e-3 * std::sqrt(view.variances[k])) << round;
      }
    }
    EXPECT_EQ(counter.allocations(), 0u) << ssm::test::allocation_counter_mechanism();
  }
  EXPECT_EQ(result.converged, 1u);
  EXPECT_NEAR(result.transform.scale, truth.transform.scale, 1e-4);
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(result.transform.translation[c], truth.transform.translation[c], 1e-2);
  EXPECT_LT(result.max_symmetric, 1e-3);
  double worst = 0;
  for (size_t i = 0; i < vertices.size(); ++i)
    worst = std::max(worst, double{std::fabs(vertices[i] - truth.points[i])});
  EXPECT_LT(worst, 1e-3);
  // Optional outputs left out, default options.
  ASSERT_EQ(ssm_fit_surface(opened.model, truth.points.data(), m, nullptr, 0, nullptr, 0, nullptr,
                            weights.data(), d, nullptr, 0, nullptr),
            SSM_OK)
      << ssm_last_error(opened.context);
}

// Threads of this process (Linux /proc/self/status).
int process_threads() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("Threads:", 0) == 0) return std::stoi(line.substr(8));
  }
  return -1;
}

// The pairings run on the context's worker threads: 1, 2 and 3 threads give the same bits, the
// threaded fit allocates nothing per call, and a context destroyed with its model still open
// stops the threads (no hang, no leak under the sanitizers).
TEST(SurfaceFitAbi, ContextThreadsGiveTheSameFitToTheBit) {
  std::vector<float> reference_weights, reference_vertices;
  const int threads_before = process_threads();
  ASSERT_GT(threads_before, 0);
  for (uint32_t threads : {1u, 2u, 3u}) {
    Opened opened(5000, 10000, threads);
    // The model's open started the context's workers (the caller is one of the threads).
    EXPECT_EQ(process_threads(), threads_before + static_cast<int>(threads) - 1);
    const ssm::model::ModelView& view = opened.head.view;
    const uint32_t m = view.point_count, d = view.mode_count;
    const Target truth = target(view);
    // A noisy target (every model vertex moved a little), so the fit takes several alternations.
    std::vector<float> noisy = truth.points;
    for (size_t i = 0; i < noisy.size(); ++i)
      noisy[i] += 0.05f * std::sin(0.7f * static_cast<float>(i));
    std::vector<float> weights(d), vertices(3 * size_t{m});
    ssm_fit_result result;
    result.struct_size = sizeof result;
    {
      ssm::test::AllocationCounter counter;
      ASSERT_EQ(ssm_fit_surface(opened.model, noisy.data(), m, view.triangles.data(),
                                view.triangle_count(), nullptr, 0, nullptr, weights.data(), d,
                                vertices.data(), vertices.size(), &result),
                SSM_OK)
          << ssm_last_error(opened.context);
      EXPECT_EQ(counter.allocations(), 0u)
          << threads << " threads, " << ssm::test::allocation_counter_mechanism();
    }
    EXPECT_GT(result.iterations, 1u);
    if (threads == 1) {
      reference_weights = weights;
      reference_vertices = vertices;
    } else {
      EXPECT_EQ(weights, reference_weights) << threads << " threads";
      EXPECT_EQ(vertices, reference_vertices) << threads << " threads";
    }
    if (threads == 3) {
      // Destroy the context first: its threads stop although the model was not closed.
      ASSERT_EQ(ssm_context_destroy(opened.context), SSM_OK);
      opened.context = nullptr;
      opened.model = nullptr;
      EXPECT_EQ(process_threads(), threads_before);
    }
  }
  EXPECT_EQ(process_threads(), threads_before);
}

TEST(SurfaceFitAbi, ErrorsNameTheProblem) {
  Opened opened(1000, 3000);
  const ssm::model::ModelView& view = opened.head.view;
  const uint32_t m = view.point_count, d = view.mode_count;
  const Target truth = target(view);
  std::vector<float> weights(d, -7.0f);
  auto error = [&] { return std::string(ssm_last_error(opened.context)); };
  // The capacity fixed at open.
  EXPECT_EQ(ssm_fit_surface(opened.model, truth.points.data(), m, nullptr, 0, nullptr, 0, nullptr,
                            weights.data(), d, nullptr, 0, nullptr),
            SSM_ERROR_BUFFER_TOO_SMALL);
  EXPECT_NE(error().find("the target has 2562 points, the model was opened for at most 1000"),
            std::string::npos)
      << error();
  for (float w : weights) ASSERT_EQ(w, -7.0f);
  const uint32_t n = 900;
  EXPECT_EQ(ssm_fit_surface(opened.model, truth.points.data(), 0, nullptr, 0, nullptr, 0, nullptr,
                            weights.data(), d, nullptr, 0, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(error().find("empty"), std::string::npos) << error();
  std::vector<float> broken(truth.points.begin(), truth.points.begin() + 3 * n);
  broken[3 * 17 + 1] = NAN;
  EXPECT_EQ(ssm_fit_surface(opened.model, broken.data(), n, nullptr, 0, nullptr, 0, nullptr,
                            weights.data(), d, nullptr, 0, nullptr),
            SSM_ERROR_NON_FINITE);
  EXPECT_NE(error().find("point 17"), std::string::npos) << error();
  std::vector<uint8_t> roi(m - 1, 1);
  EXPECT_EQ(ssm_fit_surface(opened.model, truth.points.data(), n, nullptr, 0, roi.data(),
                            roi.size(), nullptr, weights.data(), d, nullptr, 0, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(error().find("roi_count"), std::string::npos) << error();
  const uint32_t out_of_range[3] = {0, 1, n};
  EXPECT_EQ(ssm_fit_surface(opened.model, truth.points.data(), n, out_of_range, 1, nullptr, 0,
                            nullptr, weights.data(), d, nullptr, 0, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(ssm_fit_surface(opened.model, nullptr, n, nullptr, 0, nullptr, 0, nullptr,
                            weights.data(), d, nullptr, 0, nullptr),
            SSM_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(ssm_fit_surface(opened.model, truth.points.data(), n, nullptr, 3, nullptr, 0, nullptr,
                            weights.data(), d, nullptr, 0, nullptr),
            SSM_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(ssm_fit_surface(opened.model, truth.points.data(), n, nullptr, 0, nullptr, 0, nullptr,
                            weights.data(), d - 1, nullptr, 0, nullptr),
            SSM_ERROR_BUFFER_TOO_SMALL);
  ssm_fit_options options;
  ssm_fit_options_default(&options);
  options.struct_size = 4;
  EXPECT_EQ(ssm_fit_surface(opened.model, truth.points.data(), n, nullptr, 0, nullptr, 0, &options,
                            weights.data(), d, nullptr, 0, nullptr),
            SSM_ERROR_VERSION_MISMATCH);
  ssm_fit_options_default(&options);
  options.noise_sd_mm = NAN;
  EXPECT_EQ(ssm_fit_surface(opened.model, truth.points.data(), n, nullptr, 0, nullptr, 0, &options,
                            weights.data(), d, nullptr, 0, nullptr),
            SSM_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(error().find("noise_sd_mm"), std::string::npos) << error();
  ssm_fit_result result;
  result.struct_size = 8;
  EXPECT_EQ(ssm_fit_surface(opened.model, truth.points.data(), n, nullptr, 0, nullptr, 0, nullptr,
                            weights.data(), d, nullptr, 0, &result),
            SSM_ERROR_VERSION_MISMATCH);
  EXPECT_EQ(ssm_fit_surface(nullptr, truth.points.data(), n, nullptr, 0, nullptr, 0, nullptr,
                            weights.data(), d, nullptr, 0, nullptr),
            SSM_ERROR_NULL_ARGUMENT);
  for (float w : weights) ASSERT_EQ(w, -7.0f);

  // The plain ssm_model_open reserves no fit capacity: the arena it needs is the same as with
  // max_fit_points 0.
  size_t plain = 0, none = 0;
  ssm_model_open_options zero;
  ssm_model_open_options_default(&zero);
  zero.max_fit_points = 0;
  zero.max_fit_triangles = 0;
  ASSERT_EQ(ssm_model_memory_required(opened.head.bytes.data(), opened.head.bytes.size(), &plain),
            SSM_OK);
  ASSERT_EQ(ssm_model_memory_required_with_options(opened.head.bytes.data(),
                                                   opened.head.bytes.size(), &zero, &none),
            SSM_OK);
  EXPECT_EQ(plain, none);
  ssm_model_open_options defaults;
  ssm_model_open_options_default(&defaults);
  EXPECT_EQ(defaults.max_fit_points, SSM_FIT_DEFAULT_MAX_POINTS);
  size_t with_default = 0;
  ASSERT_EQ(ssm_model_memory_required_with_options(
                opened.head.bytes.data(), opened.head.bytes.size(), nullptr, &with_default),
            SSM_OK);
  EXPECT_GT(with_default, plain + size_t{SSM_FIT_DEFAULT_MAX_POINTS} * 16);
  Opened without(0, 0);
  EXPECT_EQ(ssm_fit_surface(without.model, truth.points.data(), n, nullptr, 0, nullptr, 0, nullptr,
                            weights.data(), d, nullptr, 0, nullptr),
            SSM_ERROR_UNSUPPORTED);
  EXPECT_NE(std::string(ssm_last_error(without.context)).find("max_fit_points"), std::string::npos);
}

}  // namespace
