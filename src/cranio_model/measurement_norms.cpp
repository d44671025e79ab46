#include "cranio_model/measurement_norms.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/result.h"
#include "cranio/age_norms.h"
#include "cranio/who_head_circumference.h"
#include "fit/soft_tissue.h"
#include "fit/template_readouts.h"
#include "model/shape_model.h"

namespace ssm::cranio_model {
namespace {

constexpr const char* kHeadShapeSource = "Heutinck et al. 2021, n = 65, 0-2 years";

// The WHO table's centile `c` for `sex` (0 girls, 1 boys) at a fractional month in [1, 24] (cm).
double who_centile_cm(int sex, double month, int c) {
  const double clamped = std::clamp(month, 1.0, double{cranio::kWhoMonths});
  const int lower = std::min(static_cast<int>(std::floor(clamped)), cranio::kWhoMonths - 1);
  const double t = clamped - lower;
  return (1 - t) * cranio::kWhoHeadCircumferenceCm[sex][lower - 1][c] +
         t * cranio::kWhoHeadCircumferenceCm[sex][lower][c];
}

// Running moments (Welford): stable for thousands of samples.
struct Moments {
  double count = 0, mean = 0, m2 = 0;
  void add(double x) {
    count += 1;
    const double delta = x - mean;
    mean += delta / count;
    m2 += delta * (x - mean);
  }
  double sd() const { return count > 1 ? std::sqrt(m2 / (count - 1)) : 0; }
};

}  // namespace

NormalMoments who_head_circumference_mixture(double first_month, double last_month) {
  // E[X] and E[X^2] of the mixture over ages (trapezoid rule on a fine grid) and both sexes.
  constexpr int kSteps = 2300;
  double weight_sum = 0, first = 0, second = 0;
  for (int i = 0; i <= kSteps; ++i) {
    const double month = first_month + (last_month - first_month) * i / kSteps;
    const double weight = (i == 0 || i == kSteps) ? 0.5 : 1.0;
    for (int sex = 0; sex < 2; ++sex) {
      const double median = 10 * who_centile_cm(sex, month, 2);
      const double sd = 10 * (who_centile_cm(sex, month, 4) - who_centile_cm(sex, month, 0)) /
                        (2 * cranio::kWhoP97Z);
      first += weight * median;
      second += weight * (sd * sd + median * median);
      weight_sum += weight;
    }
  }
  NormalMoments out;
  out.mean = first / weight_sum;
  out.sd = std::sqrt(std::max(0.0, second / weight_sum - out.mean * out.mean));
  return out;
}

PublishedNorm published_measurement_norm(int row) {
  PublishedNorm norm;
  switch (row) {
    case cranio::kHeadBreadth: norm = {true, 125.8, 13.6, kHeadShapeSource}; break;
    case cranio::kHeadLength: norm = {true, 151.3, 17.4, kHeadShapeSource}; break;
    case cranio::kVertexHeight: norm = {true, 112.5, 11.1, kHeadShapeSource}; break;
    case kCephalicIndexRow: norm = {true, 83.5, 6.3, kHeadShapeSource}; break;
    case cranio::kHeadCircumference: {
      const NormalMoments who = who_head_circumference_mixture(1, cranio::kWhoMonths);
      norm = {true, who.mean, who.sd, "WHO 2006, girls and boys, ages uniform in 1-24 months"};
      break;
    }
    default: norm.source = "no published infant norm here"; break;
  }
  return norm;
}

namespace {

// One head's measurements (bone level, registry order) into the moments of every row.
struct RowMoments {
  Moments bone[kNormRowCount], skin[kNormRowCount], nop_over_length;
  void add(const double measured[cranio::kRegistryMeasurementCount], double soft_tissue_mm) {
    double at_skin[cranio::kRegistryMeasurementCount];
    for (int id = 0; id < cranio::kRegistryMeasurementCount; ++id) {
      at_skin[id] =
          measured[id] + cranio::measurement_definition(id)->soft_tissue_factor * soft_tissue_mm;
      bone[id].add(measured[id]);
      skin[id].add(at_skin[id]);
    }
    const double index = 100 * at_skin[cranio::kHeadBreadth] / at_skin[cranio::kHeadLength];
    bone[kCephalicIndexRow].add(index);
    skin[kCephalicIndexRow].add(index);
    nop_over_length.add(measured[cranio::kNasionOcciput] / measured[cranio::kHeadLength]);
  }
  MeasurementNormRow row(int r) const {
    MeasurementNormRow out;
    out.name = r == kCephalicIndexRow ? "cephalic_index" : cranio::measurement_definition(r)->name;
    out.bone_mean = bone[r].mean;
    out.bone_sd = bone[r].sd();
    out.skin_mean = skin[r].mean;
    out.skin_sd = skin[r].sd();
    out.norm = published_measurement_norm(r);
    if (out.norm.available) {
      out.mean_offset_in_norm_sd = (out.skin_mean - out.norm.mean) / out.norm.sd;
      out.sd_ratio = out.skin_sd / out.norm.sd;
      out.mean_agrees = std::abs(out.mean_offset_in_norm_sd) <= 0.25;
      out.sd_agrees = out.sd_ratio >= 0.8 && out.sd_ratio <= 1.2;
    }
    return out;
  }
};

void copy3(const double from[3], double to[3]) {
  for (int c = 0; c < 3; ++c) to[c] = from[c];
}

// The generated heads of the population, measured on their own landmarks.
Status measure_population(const MeasurementNormsOptions& options, RowMoments* moments,
                          Diagnostics& diag) {
  for (uint32_t i = 0; i < options.population_count; ++i) {
    cranio::InstanceParameters parameters;
    cranio::Instance head;
    SSM_TRY(cranio::sample_instance_parameters(options.population, i, &parameters, diag));
    SSM_TRY(cranio::generate_instance(options.population, parameters, &head, diag));
    cranio::RegistryLandmarks landmarks;
    double* targets[4] = {landmarks.porion_left, landmarks.porion_right, landmarks.nasion,
                          landmarks.occiput};
    for (int l = 0; l < 4; ++l) {
      const cranio::Landmark* found = nullptr;
      for (const cranio::Landmark& landmark : head.landmarks) {
        if (landmark.name == fit::kBaseLandmarkNames[l]) found = &landmark;
      }
      if (found == nullptr) {
        return diag.fail(Status::kNotFound, "measurement norms: generated head %u has no %s", i,
                         fit::kBaseLandmarkNames[l]);
      }
      const double position[3] = {found->position.x, found->position.y, found->position.z};
      copy3(position, targets[l]);
    }
    double measured[cranio::kRegistryMeasurementCount];
    Diagnostics head_diag;
    if (const Status status = cranio::measure_definitions(head.mesh.positions, landmarks, measured,
                                                          nullptr, head_diag);
        status != Status::kOk) {
      return diag.fail(status, "measurement norms: generated head %u: %s", i, head_diag.message());
    }
    moments->add(measured, options.soft_tissue_mm);
  }
  return Status::kOk;
}

// Shapes sampled from the model at its mean size.
Status measure_model(const model::ModelView& view, const MeasurementNormsOptions& options,
                     RowMoments* moments, uint32_t* refused, Diagnostics& diag) {
  uint32_t landmark[4];
  for (int l = 0; l < 4; ++l) {
    landmark[l] = view.find_landmark(fit::kBaseLandmarkNames[l]);
    if (landmark[l] == model::ModelView::kNotFound) {
      return diag.fail(Status::kNotFound, "measurement norms: the model has no landmark %s",
                       fit::kBaseLandmarkNames[l]);
    }
  }
  std::mt19937_64 rng(options.model_seed);
  std::vector<float> weights(view.mode_count);
  std::vector<float> points(3 * size_t{view.point_count});
  Diagnostics sample_diag;
  *refused = 0;
  for (uint32_t s = 0; s < options.model_samples; ++s) {
    model::sample_weights(view.variances, rng, weights);
    SSM_TRY(model::model_instance(view, weights, model::Similarity{}, points, diag));
    cranio::RegistryLandmarks landmarks;
    view.landmark_position(landmark[0], points, landmarks.porion_left);
    view.landmark_position(landmark[1], points, landmarks.porion_right);
    view.landmark_position(landmark[2], points, landmarks.nasion);
    view.landmark_position(landmark[3], points, landmarks.occiput);
    double measured[cranio::kRegistryMeasurementCount];
    if (cranio::measure_definitions(points, landmarks, measured, nullptr, sample_diag) !=
        Status::kOk) {
      ++*refused;
      continue;
    }
    moments->add(measured, options.soft_tissue_mm);
  }
  if (*refused * 100 > options.model_samples) {
    return diag.fail(Status::kInvalidArgument,
                     "measurement norms: %u of %u model samples could not be measured (last: %s)",
                     *refused, options.model_samples, sample_diag.message());
  }
  return Status::kOk;
}

}  // namespace

Status check_measurement_norms(const model::ModelView& view, const MeasurementNormsOptions& options,
                               MeasurementNormsReport* out, Diagnostics& diag) {
  if (view.mode_count == 0) {
    return diag.fail(Status::kInvalidArgument, "measurement norms: the model has no modes");
  }
  if (options.model_samples == 0) {
    return diag.fail(Status::kInvalidArgument, "measurement norms: 0 model samples");
  }
  if (!(options.soft_tissue_mm >= 0 && options.soft_tissue_mm < fit::kMaxSoftTissueMm)) {
    return diag.fail(Status::kInvalidArgument,
                     "measurement norms: soft tissue %g mm (must be in [0, %g))",
                     options.soft_tissue_mm, fit::kMaxSoftTissueMm);
  }
  MeasurementNormsReport report;
  RowMoments model_moments;
  SSM_TRY(measure_model(view, options, &model_moments, &report.model_refused, diag));
  report.model_samples = options.model_samples;
  report.model_cephalic_index = model_moments.row(kCephalicIndexRow);
  report.model_nop_over_length_mean = model_moments.nop_over_length.mean;
  report.model_nop_over_length_sd = model_moments.nop_over_length.sd();

  report.population_count = options.population_count;
  if (options.population_count == 0) {
    *out = std::move(report);
    return Status::kOk;
  }
  RowMoments population_moments;
  SSM_TRY(measure_population(options, &population_moments, diag));
  for (int row = 0; row < kNormRowCount; ++row) {
    report.population.push_back(population_moments.row(row));
  }
  report.population_nop_over_length_mean = population_moments.nop_over_length.mean;
  report.population_nop_over_length_sd = population_moments.nop_over_length.sd();
  *out = std::move(report);
  return Status::kOk;
}

}  // namespace ssm::cranio_model
