// Property: a template from any subset of two or more registry measurements never stalls. For
// every one of the 57 subsets of the six measurements, over measurement vectors of generated
// healthy skulls (src/population, measured by the registry's exact definitions), a Gaussian
// sample of their distribution and +-3 SD excursions along each measurement, every solve ends
// in a template (kOk, converged) or a refusal (kImplausible) whose message names the
// measurement or the reason - never in kNotConverged. Templates are checked against the
// registry's exact definitions over every vertex (a sample of them) and re-solved for
// bit-reproducibility. And the posterior uncertainty follows what was given: more measurements
// or a smaller reading SD never leave the template less certain.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "cranio/measurement_registry.h"
#include "fit/measurement_fit.h"
#include "model/model_file.h"
#include "population/population.h"
#include "support/sanitized.h"

namespace ssm::fit {
namespace {

using ssm::test::kSanitized;
constexpr int kCount = cranio::kRegistryMeasurementCount;
using Vector = std::array<double, kCount>;

bool find_landmark(const std::vector<cranio::Landmark>& landmarks, const char* name,
                   double out[3]) {
  for (const cranio::Landmark& l : landmarks) {
    if (l.name != name) continue;
    out[0] = l.position.x;
    out[1] = l.position.y;
    out[2] = l.position.z;
    return true;
  }
  ADD_FAILURE() << "no landmark " << name;
  return false;
}

// The registry measurements (bone level) of generated healthy skulls.
std::vector<Vector> population_measurements(uint64_t seed, uint32_t count) {
  cranio::PopulationOptions options;
  options.seed = seed;
  options.min_frequency = 20;  // coarse: the measurements barely depend on it
  options.max_frequency = 26;
  std::vector<Vector> out;
  for (uint32_t index = 0; index < count; ++index) {
    Diagnostics diag;
    cranio::InstanceParameters parameters;
    cranio::Instance instance;
    EXPECT_EQ(cranio::sample_instance_parameters(options, index, &parameters, diag), Status::kOk)
        << diag.message();
    EXPECT_EQ(cranio::generate_instance(options, parameters, &instance, diag), Status::kOk)
        << diag.message();
    cranio::RegistryLandmarks lm;
    find_landmark(instance.landmarks, kLandmarkPorionLeft, lm.porion_left);
    find_landmark(instance.landmarks, kLandmarkPorionRight, lm.porion_right);
    find_landmark(instance.landmarks, kLandmarkNasion, lm.nasion);
    find_landmark(instance.landmarks, kLandmarkOcciput, lm.occiput);
    Vector v;
    EXPECT_EQ(cranio::measure_definitions(instance.mesh.positions, lm, v.data(), nullptr, diag),
              Status::kOk)
        << diag.message();
    out.push_back(v);
  }
  return out;
}

// The template's registry measurements by the exact definitions over every vertex, with the
// landmarks as exact surface points of the template (the oracle for the fitter's candidates).
Vector measure_template(const model::ModelView& view, const std::vector<float>& x) {
  cranio::RegistryLandmarks lm;
  double* targets[4] = {lm.porion_left, lm.porion_right, lm.nasion, lm.occiput};
  const char* names[4] = {kLandmarkPorionLeft, kLandmarkPorionRight, kLandmarkNasion,
                          kLandmarkOcciput};
  for (int n = 0; n < 4; ++n) {
    bool found = false;
    for (const auto& l : view.landmarks) {
      if (view.string(l.name_offset, l.name_length) != names[n]) continue;
      found = true;
      for (int c = 0; c < 3; ++c) targets[n][c] = 0;
      if (l.kind == static_cast<uint32_t>(model::LandmarkKind::kVertex)) {
        for (int c = 0; c < 3; ++c) targets[n][c] = x[3 * size_t{l.element} + c];
      } else {
        const uint32_t* t = &view.triangles[3 * size_t{l.element}];
        for (int j = 0; j < 3; ++j) {
          for (int c = 0; c < 3; ++c) targets[n][c] += l.barycentric[j] * x[3 * size_t{t[j]} + c];
        }
      }
    }
    EXPECT_TRUE(found) << names[n];
  }
  Vector out;
  Diagnostics diag;
  EXPECT_EQ(cranio::measure_definitions(x, lm, out.data(), nullptr, diag), Status::kOk)
      << diag.message();
  return out;
}

bool names_the_reason(const std::string& message) {
  for (int i = 0; i < kCount; ++i) {
    if (message.find(cranio::measurement_definition(i)->name) != std::string::npos) return true;
  }
  return message.find("SD from the mean shape") != std::string::npos;
}

struct Fitter {
  explicit Fitter(const model::ModelView& v)
      : view(v),
        memory(MeasurementFitter::workspace_bytes(v)),
        arena(memory.data(), memory.size()) {
    Diagnostics diag;
    EXPECT_EQ(fitter.init(view, arena, diag), Status::kOk) << diag.message();
  }
  model::ModelView view;
  std::vector<std::byte> memory;
  Arena arena;
  MeasurementFitter fitter;
};

model::ModelView shipped_model(std::vector<std::byte>* bytes) {
  Diagnostics diag;
  EXPECT_EQ(model::read_file_bytes(
                std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm", bytes, diag),
            Status::kOk)
      << diag.message();
  model::ModelView view;
  EXPECT_EQ(model::open_model_view(*bytes, &view, diag), Status::kOk) << diag.message();
  return view;
}

TEST(MeasurementSetSweep, EverySubsetEndsInATemplateOrANamedRefusal) {
  std::vector<std::byte> bytes;
  const model::ModelView view = shipped_model(&bytes);
  ASSERT_GT(view.mode_count, 0u);
  Fitter f(view);

  const uint32_t skull_count = 8;
  const std::vector<Vector> skulls = population_measurements(11, skull_count);
  // The distribution of the skulls' measurements (a larger sample for the moments).
  const std::vector<Vector> sample = population_measurements(12, kSanitized ? 24 : 48);
  Eigen::Matrix<double, kCount, 1> mean = Eigen::Matrix<double, kCount, 1>::Zero();
  for (const Vector& v : sample) {
    mean += Eigen::Map<const Eigen::Matrix<double, kCount, 1>>(v.data());
  }
  mean /= static_cast<double>(sample.size());
  Eigen::Matrix<double, kCount, kCount> cov = Eigen::Matrix<double, kCount, kCount>::Zero();
  for (const Vector& v : sample) {
    const auto x = Eigen::Map<const Eigen::Matrix<double, kCount, 1>>(v.data()) - mean;
    cov += x * x.transpose();
  }
  cov /= static_cast<double>(sample.size() - 1);
  const Eigen::Matrix<double, kCount, kCount> root = cov.llt().matrixL();

  std::vector<Vector> vectors = skulls;
  std::mt19937_64 rng(20261224);
  std::normal_distribution<double> normal;
  const int draws = 8;
  for (int n = 0; n < draws; ++n) {
    Eigen::Matrix<double, kCount, 1> z;
    for (int i = 0; i < kCount; ++i) z(i) = normal(rng);
    const Eigen::Matrix<double, kCount, 1> x = mean + root * z;
    Vector v;
    for (int i = 0; i < kCount; ++i) v[size_t(i)] = x(i);
    vectors.push_back(v);
  }
  for (int i = 0; i < kCount; ++i) {  // +-3 SD along each measurement, the others at the mean
    for (double sign : {-3.0, 3.0}) {
      Vector v;
      for (int j = 0; j < kCount; ++j) v[size_t(j)] = mean(j);
      v[size_t(i)] += sign * std::sqrt(cov(i, i));
      vectors.push_back(v);
    }
  }

  MeasurementSetOptions options;
  options.soft_tissue_mm = 0;  // the vectors are bone-level
  const uint32_t d = view.mode_count;
  std::vector<float> weights(d), again(d), vertices(3 * size_t{view.point_count});
  const auto start = std::chrono::steady_clock::now();
  size_t total = 0, ok = 0, refused = 0, checked = 0, skulls_refused = 0;
  std::vector<uint32_t> iterations;
  int subsets = 0;
  for (int mask = 0; mask < (1 << kCount); ++mask) {
    if (__builtin_popcount(static_cast<unsigned>(mask)) < 2) continue;
    ++subsets;
    // Under the sanitizers every subset meets every 6th vector (a different sixth per subset,
    // so that all of them are still met by some subsets).
    const size_t stride = kSanitized ? 6 : 1;
    for (size_t n = static_cast<size_t>(mask) % stride; n < vectors.size(); n += stride) {
      MeasurementInput inputs[kCount];
      int count = 0;
      for (int i = 0; i < kCount; ++i) {
        if (mask & (1 << i)) inputs[count++] = {i, vectors[n][size_t(i)], 0};
      }
      Diagnostics diag;
      MeasurementSetReport report;
      const std::span<const MeasurementInput> given(inputs, static_cast<size_t>(count));
      const Status status = f.fitter.solve_set(given, options, weights, &report, diag);
      ++total;
      if (status == Status::kImplausible) {
        ++refused;
        skulls_refused += n < skulls.size();
        EXPECT_TRUE(names_the_reason(diag.message())) << diag.message();
        continue;
      }
      ASSERT_EQ(status, Status::kOk)
          << "subset " << mask << " vector " << n << ": " << diag.message();
      ++ok;
      iterations.push_back(report.iterations);
      EXPECT_TRUE(report.converged);
      for (int i = 0; i < count; ++i) {
        EXPECT_LE(std::fabs(report.residual_mm[i]), options.max_residual_mm);
      }
      if (ok % (kSanitized ? 7 : 29) == 1) {
        ASSERT_EQ(f.fitter.vertices(vertices, diag), Status::kOk) << diag.message();
        const Vector measured = measure_template(view, vertices);
        for (int i = 0; i < count; ++i) {
          EXPECT_NEAR(measured[size_t(report.id[i])], report.fitted_mm[i], 2e-3)
              << cranio::measurement_definition(report.id[i])->name << " subset " << mask;
        }
        for (int i = 0; i < kCount; ++i) {
          EXPECT_NEAR(measured[size_t(i)], report.template_mm[i], 2e-3)
              << cranio::measurement_definition(i)->name << " subset " << mask;
        }
        MeasurementSetReport second;
        ASSERT_EQ(f.fitter.solve_set(given, options, again, &second, diag), Status::kOk);
        EXPECT_EQ(std::memcmp(weights.data(), again.data(), d * sizeof(float)), 0);
        EXPECT_EQ(second.iterations, report.iterations);
        ++checked;
      }
    }
  }
  std::sort(iterations.begin(), iterations.end());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf(
      "[ sweep    ] %d subsets x %zu vectors (every %zu-th): %zu solves, %zu "
      "templates, %zu refused (%zu of them healthy skulls); iterations median %u p99 %u "
      "max %u; %zu checked in full; solves %.1f s\n",
      subsets, vectors.size(), kSanitized ? size_t{6} : size_t{1}, total, ok, refused,
      skulls_refused, iterations.empty() ? 0 : iterations[iterations.size() / 2],
      iterations.empty() ? 0 : iterations[iterations.size() * 99 / 100],
      iterations.empty() ? 0 : iterations.back(), checked, seconds);
  EXPECT_EQ(subsets, 57);
  EXPECT_GT(checked, kSanitized ? 15u : 40u);
  // The generator's healthy skulls are what the model was built for: every subset of their
  // own measurements gives a template.
  EXPECT_EQ(skulls_refused, 0u);
}

double mean_sd(MeasurementFitter& fitter, std::span<const MeasurementInput> inputs,
               const MeasurementSetOptions& options, uint32_t d, uint32_t m) {
  std::vector<float> weights(d), sd(m);
  Diagnostics diag;
  MeasurementSetReport report;
  EXPECT_EQ(fitter.solve_set(inputs, options, weights, &report, diag), Status::kOk)
      << diag.message();
  EXPECT_EQ(fitter.posterior_sd(sd, diag), Status::kOk) << diag.message();
  double sum = 0;
  for (float s : sd) sum += s;
  return sum / m;
}

TEST(MeasurementSet, PosteriorUncertaintyFollowsWhatWasGiven) {
  std::vector<std::byte> bytes;
  const model::ModelView view = shipped_model(&bytes);
  Fitter f(view);
  // The mean shape's own measurements: every template of them is the mean, so the posterior
  // pieces are evaluated at the same shape and the comparisons are between nested models.
  std::vector<float> mean(view.mean.begin(), view.mean.end());
  const Vector at_mean = measure_template(view, mean);
  MeasurementSetOptions options;
  options.soft_tissue_mm = 0;
  const uint32_t d = view.mode_count, m = view.point_count;
  auto sd_of = [&](std::initializer_list<int> ids, double sd_mm = 0) {
    std::vector<MeasurementInput> inputs;
    for (int id : ids) inputs.push_back({id, at_mean[size_t(id)], sd_mm});
    return mean_sd(f.fitter, inputs, options, d, m);
  };
  using namespace cranio;
  const double two = sd_of({kHeadCircumference, kHeadLength});
  const double three = sd_of({kHeadCircumference, kHeadLength, kHeadBreadth});
  const double all = sd_of({0, 1, 2, 3, 4, 5});
  const double thesis = sd_of({kPorionWidth, kNasionOcciput, kVertexHeight});
  const double precise = sd_of({kHeadCircumference, kHeadLength, kHeadBreadth}, 0.1);
  const double loose = sd_of({kHeadCircumference, kHeadLength, kHeadBreadth}, 5.0);
  std::printf(
      "[ posterior] mean posterior SD (mm): HC+L %.3f, HC+L+B %.3f, all six %.3f, "
      "thesis three %.3f; HC+L+B at SD 0.1 %.3f, at SD 5 %.3f\n",
      two, three, all, thesis, precise, loose);
  EXPECT_LT(three, two);
  EXPECT_LT(all, three);
  EXPECT_LT(all, thesis);
  EXPECT_LT(precise, three);
  EXPECT_GT(loose, three);
}

TEST(MeasurementSet, BadReadingsAreRefusedByName) {
  std::vector<std::byte> bytes;
  const model::ModelView view = shipped_model(&bytes);
  Fitter f(view);
  std::vector<float> weights(view.mode_count);
  MeasurementSetOptions options;
  Diagnostics diag;
  auto solve = [&](std::vector<MeasurementInput> inputs) {
    return f.fitter.solve_set(inputs, options, weights, nullptr, diag);
  };
  EXPECT_EQ(solve({{cranio::kHeadLength, 150, 0}}), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("2 to"), std::string::npos) << diag.message();
  EXPECT_EQ(solve({{cranio::kHeadLength, 150, 0}, {cranio::kHeadLength, 151, 0}}),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("head_length is given twice"), std::string::npos);
  EXPECT_EQ(solve({{cranio::kHeadLength, 150, 0}, {17, 151, 0}}), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("unknown id 17"), std::string::npos);
  EXPECT_EQ(solve({{cranio::kHeadLength, 150, 0}, {cranio::kHeadBreadth, NAN, 0}}),
            Status::kNonFinite);
  EXPECT_EQ(solve({{cranio::kHeadLength, 150, 0}, {cranio::kHeadBreadth, 120, -1}}),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("SD of head_breadth"), std::string::npos);
  EXPECT_EQ(solve({{cranio::kHeadLength, 150, 0}, {cranio::kHeadCircumference, 900, 0}}),
            Status::kImplausible);
  EXPECT_NE(std::string(diag.message()).find("head_circumference = 900"), std::string::npos);
  options.soft_tissue_mm = 31;
  EXPECT_EQ(solve({{cranio::kHeadLength, 150, 0}, {cranio::kHeadBreadth, 120, 0}}),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("soft_tissue_mm"), std::string::npos);
}

}  // namespace
}  // namespace ssm::fit
