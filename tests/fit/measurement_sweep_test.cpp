// Property: the template from measurements never stalls. Over more than 10,000 measurement
// triples per model - the bone-level measurements of generated healthy skulls (several seeds of
// src/cranio's population), a Gaussian sample of that distribution and a +-4 SD grid over it -
// every solve ends in a template (kOk, converged) or in a refusal (kImplausible) whose message
// names the measurement or the reason, never in kNotConverged. Run on the shipped model and on
// the same model cut to its first 5 modes. Templates are checked against a brute-force
// re-measurement over every vertex (a sample of them) and re-solved for bit-reproducibility.
// Prints the refusal rate and the iteration distribution (docs/cranial-template.md quotes it).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "population/population.h"
#include "fit/measurement_fit.h"
#include "model/model_file.h"
#include "support/sanitized.h"

namespace ssm::fit {
namespace {

using ssm::test::kSanitized;

using Triple = std::array<double, 3>;

struct Source {
  std::string name;
  std::vector<Triple> triples;
};

// Bone-level porion width, nasion-occiput and vertex height of generated healthy skulls.
std::vector<Triple> population_measurements(uint64_t seed, uint32_t count, int min_frequency,
                                            int max_frequency) {
  cranio::PopulationOptions options;
  options.seed = seed;
  options.min_frequency = min_frequency;
  options.max_frequency = max_frequency;
  std::vector<Triple> out;
  for (uint32_t index = 0; index < count; ++index) {
    Diagnostics diag;
    cranio::InstanceParameters parameters;
    cranio::Instance instance;
    EXPECT_EQ(cranio::sample_instance_parameters(options, index, &parameters, diag), Status::kOk)
        << diag.message();
    EXPECT_EQ(cranio::generate_instance(options, parameters, &instance, diag), Status::kOk)
        << diag.message();
    const cranio::Measurements& m = instance.measurements;
    out.push_back({m.porion_width, m.nasion_occiput, m.vertex_height});
  }
  return out;
}

// Mean and covariance of the generated skulls' measurements.
void moments(const std::vector<Triple>& triples, Eigen::Vector3d* mean, Eigen::Matrix3d* cov) {
  mean->setZero();
  for (const Triple& t : triples) *mean += Eigen::Vector3d(t[0], t[1], t[2]);
  *mean /= static_cast<double>(triples.size());
  cov->setZero();
  for (const Triple& t : triples) {
    const Eigen::Vector3d x = Eigen::Vector3d(t[0], t[1], t[2]) - *mean;
    *cov += x * x.transpose();
  }
  *cov /= static_cast<double>(triples.size() - 1);
}

// The three measurements by their definitions over every vertex of the template (the oracle for
// the fitter's candidate cap and its exact maximum).
Triple brute_force_measurements(const model::ModelView& view, const std::vector<float>& x) {
  auto landmark = [&](const char* name) {
    for (const auto& l : view.landmarks) {
      if (view.string(l.name_offset, l.name_length) != name) continue;
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      if (l.kind == static_cast<uint32_t>(model::LandmarkKind::kVertex)) {
        for (int c = 0; c < 3; ++c) p(c) = x[3 * size_t{l.element} + c];
      } else {
        const uint32_t* t = &view.triangles[3 * size_t{l.element}];
        for (int j = 0; j < 3; ++j) {
          for (int c = 0; c < 3; ++c) p(c) += l.barycentric[j] * x[3 * size_t{t[j]} + c];
        }
      }
      return p;
    }
    ADD_FAILURE() << "no landmark " << name;
    return Eigen::Vector3d(0, 0, 0);
  };
  const Eigen::Vector3d left = landmark(kLandmarkPorionLeft),
                        right = landmark(kLandmarkPorionRight);
  const Eigen::Vector3d nasion = landmark(kLandmarkNasion), occiput = landmark(kLandmarkOcciput);
  const Eigen::Vector3d origin = (left + right) / 2;
  const Eigen::Vector3d up = (left - right).cross(nasion - origin).normalized();
  double highest = -INFINITY, lowest = INFINITY;
  for (uint32_t v = 0; v < view.point_count; ++v) {
    const Eigen::Vector3d q(x[3 * size_t{v}] - origin(0), x[3 * size_t{v} + 1] - origin(1),
                            x[3 * size_t{v} + 2] - origin(2));
    highest = std::max(highest, q.dot(up));
    lowest = std::min(lowest, q.dot(up));
  }
  return {(left - right).norm(), (nasion - occiput).norm(), highest >= -lowest ? highest : -lowest};
}

uint32_t percentile(std::vector<uint32_t> values, double fraction) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const size_t at = static_cast<size_t>(fraction * static_cast<double>(values.size() - 1) + 0.5);
  return values[std::min(at, values.size() - 1)];
}

bool names_the_reason(const std::string& message) {
  for (int i = 0; i < kMeasurementCount; ++i) {
    if (message.find(measurement_name(i)) != std::string::npos) return true;
  }
  return message.find("SD from the mean shape") != std::string::npos;
}

struct Tally {
  size_t total = 0, ok = 0, refused = 0;
  std::vector<uint32_t> iterations;  // of the templates
};

// Sweeps every source on `view`; returns per-source tallies (printed) and checks each call.
std::vector<Tally> sweep(const char* model_name, const model::ModelView& view,
                         const std::vector<Source>& sources) {
  std::vector<std::byte> memory(MeasurementFitter::workspace_bytes(view));
  Arena arena(memory.data(), memory.size());
  MeasurementFitter fitter;
  Diagnostics diag;
  EXPECT_EQ(fitter.init(view, arena, diag), Status::kOk) << diag.message();
  MeasurementOptions options;
  for (double& t : options.soft_tissue_mm) t = 0;  // the triples are bone-level
  const uint32_t d = view.mode_count;
  std::vector<float> weights(d), again(d), vertices(3 * size_t{view.point_count});
  std::vector<Tally> tallies;
  size_t checked = 0;
  for (const Source& source : sources) {
    Tally tally;
    for (const Triple& triple : source.triples) {
      MeasurementFitReport report;
      const Status status = fitter.solve(triple.data(), options, weights, &report, diag);
      ++tally.total;
      if (status == Status::kImplausible) {
        ++tally.refused;
        EXPECT_TRUE(names_the_reason(diag.message())) << diag.message();
        continue;
      }
      EXPECT_EQ(status, Status::kOk)
          << model_name << " " << source.name << ": " << triple[0] << " / " << triple[1] << " / "
          << triple[2] << " mm: " << diag.message();
      if (status != Status::kOk) continue;
      ++tally.ok;
      tally.iterations.push_back(report.iterations);
      EXPECT_TRUE(report.converged);
      for (int i = 0; i < 3; ++i)
        EXPECT_LE(std::fabs(report.residual_mm[i]), options.max_residual_mm);
      // Every 97th template (every 37th in the sanitizers' smaller sweep) is checked in full.
      if (tally.ok % (kSanitized ? 37 : 97) == 1) {
        // Oracle: the template re-measured over every vertex; and the same call again gives
        // the same weights to the bit.
        EXPECT_EQ(fitter.vertices(vertices, diag), Status::kOk) << diag.message();
        const Triple measured = brute_force_measurements(view, vertices);
        for (int i = 0; i < 3; ++i) {
          EXPECT_NEAR(measured[i], report.fitted_mm[i], 2e-3) << measurement_name(i);
          EXPECT_NEAR(measured[i], triple[i], options.max_residual_mm + 2e-3)
              << measurement_name(i);
        }
        MeasurementFitReport second;
        EXPECT_EQ(fitter.solve(triple.data(), options, again, &second, diag), Status::kOk);
        EXPECT_EQ(std::memcmp(weights.data(), again.data(), d * sizeof(float)), 0);
        EXPECT_EQ(second.iterations, report.iterations);
        ++checked;
      }
    }
    std::printf(
        "[ sweep    ] %s, %s: %zu triples, %zu templates, %zu refused (%.1f %%); "
        "iterations min %u median %u p99 %u max %u\n",
        model_name, source.name.c_str(), tally.total, tally.ok, tally.refused,
        100.0 * static_cast<double>(tally.refused) / static_cast<double>(tally.total),
        percentile(tally.iterations, 0), percentile(tally.iterations, 0.5),
        percentile(tally.iterations, 0.99), percentile(tally.iterations, 1));
    tallies.push_back(std::move(tally));
  }
  EXPECT_GT(checked, 10u);
  return tallies;
}

model::ModelView open_or_fail(const std::vector<std::byte>& bytes) {
  model::ModelView view;
  Diagnostics diag;
  EXPECT_EQ(model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
  return view;
}

TEST(MeasurementSweep, EveryTripleEndsInATemplateOrANamedRefusal) {
  // Healthy skulls: the population of seed 11 at the default tessellation (the one whose 5 of
  // 200 skulls stalled the old active-set solve), and two more seeds, tessellated coarser to
  // keep the test fast (the measurements barely depend on it).
  const uint32_t main_count = kSanitized ? 40 : 200;
  const uint32_t extra_count = kSanitized ? 20 : 100;
  Source skulls{"healthy skulls (seeds 11, 12, 13)",
                population_measurements(11, main_count, 40, 52)};
  for (uint64_t seed : {12u, 13u}) {
    for (const Triple& t : population_measurements(seed, extra_count, 20, 26)) {
      skulls.triples.push_back(t);
    }
  }
  // The triples that stalled before (bone level, from ssmkit population --count 200 --seed 11).
  Source stalled{"formerly stalled", {{104.1, 117.3, 102.1}, {103.7, 123.3, 108.3}}};

  Eigen::Vector3d mean;
  Eigen::Matrix3d cov;
  moments(skulls.triples, &mean, &cov);
  const Eigen::Matrix3d root = cov.llt().matrixL();
  Source gaussian{"Gaussian sample of the skulls' distribution", {}};
  std::mt19937_64 rng(20261219);
  std::normal_distribution<double> normal;
  const int draws = kSanitized ? 300 : 3000;
  for (int n = 0; n < draws; ++n) {
    const Eigen::Vector3d z(normal(rng), normal(rng), normal(rng));
    const Eigen::Vector3d x = mean + root * z;
    gaussian.triples.push_back({x(0), x(1), x(2)});
  }
  Source grid{"+-4 SD grid", {}};
  const int steps = kSanitized ? 9 : 19;
  for (int i = 0; i < steps; ++i) {
    for (int j = 0; j < steps; ++j) {
      for (int k = 0; k < steps; ++k) {
        const int at[3] = {i, j, k};
        Triple t;
        for (int c = 0; c < 3; ++c) {
          t[c] = mean(c) + (-4.0 + 8.0 * at[c] / (steps - 1)) * std::sqrt(cov(c, c));
        }
        grid.triples.push_back(t);
      }
    }
  }
  const std::vector<Source> sources = {skulls, stalled, gaussian, grid};
  size_t total = 0;
  for (const Source& s : sources) total += s.triples.size();
  if (!kSanitized) {
    EXPECT_GE(total, 10000u);
  }

  Diagnostics diag;
  std::vector<std::byte> shipped;
  ASSERT_EQ(
      model::read_file_bytes(std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm",
                             &shipped, diag),
      Status::kOk)
      << diag.message();
  const model::ModelView full = open_or_fail(shipped);
  ASSERT_GT(full.mode_count, 5u);
  const std::vector<Tally> on_full = sweep("shipped model", full, sources);
  // The generator's healthy skulls are what the model was built for: every one gets a template.
  EXPECT_EQ(on_full[0].refused, 0u);
  EXPECT_EQ(on_full[1].ok, 2u);

  // The same model cut to its first 5 modes: a stiffer model, fewer shapes to trade with.
  model::ModelContents cut = model::contents_from_view(full);
  const size_t m3 = 3 * size_t{full.point_count};
  cut.modes.resize(5 * m3);
  cut.variances.resize(5);
  std::vector<std::byte> cut_bytes;
  ASSERT_EQ(model::serialize_model(cut, &cut_bytes, diag), Status::kOk) << diag.message();
  const model::ModelView five = open_or_fail(cut_bytes);
  ASSERT_EQ(five.mode_count, 5u);
  sweep("5-mode model", five, sources);
}

}  // namespace
}  // namespace ssm::fit
