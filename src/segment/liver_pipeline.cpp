#include "segment/liver_pipeline.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <random>

#include "core/result.h"
#include "image/diffusion.h"
#include "image/isosurface.h"
#include "model/model_builder.h"
#include "segment/gaussian_mixture.h"
#include "segment/scan_convert.h"

namespace ssm {

using geometry::Vec3d;

namespace {
constexpr size_t kMaxRecipeSteps = 32;
}  // namespace

std::vector<PipelineStep> table51_recipe(double slice_mm) {
  std::vector<PipelineStep> steps;
  // The references add() returns must stay valid while later steps are added: room for every
  // step up front (the recipe has 15), so push_back never reallocates.
  steps.reserve(kMaxRecipeSteps);
  auto add = [&](StepKind kind, const char* name) -> PipelineStep& {
    if (steps.size() == steps.capacity()) std::abort();  // a recipe longer than the reserve
    steps.push_back(PipelineStep{});
    steps.back().kind = kind;
    steps.back().name = name;
    return steps.back();
  };
  add(StepKind::kPreprocess, "1 Preproc");
  add(StepKind::kInit, "2 Init");
  add(StepKind::kEstimate, "3 Estimate");
  PipelineStep& pose = add(StepKind::kSsm, "4 Opt-SSM pose");
  pose.ssm.shape = false;
  pose.ssm.profile = {50, 50};
  add(StepKind::kEstimate, "5 Estimate");
  PipelineStep& five = add(StepKind::kSsm, "6 Opt-SSM 5 modes");
  five.ssm.shape = true;
  five.ssm.modes = 5;
  five.ssm.profile = {60, 60};
  five.ssm.epsilon = 0.1;
  add(StepKind::kEstimate, "7 Estimate G_L").estimate_tumour = false;
  PipelineStep& many = add(StepKind::kSsm, "8 Opt-SSM m modes");
  many.ssm.shape = true;
  // without tumour; with a tumour the run caps it at 30 (see run_liver_pipeline)
  many.ssm.modes = static_cast<uint32_t>(std::min(50.0, std::max(20.0, -75 * slice_mm + 57.5)));
  many.ssm.profile = {60, 60};
  many.ssm.epsilon = 0.05;
  many.minimum = MinimumRule::kLiverOrTumour;
  add(StepKind::kEstimate, "9 Estimate G_L").estimate_tumour = false;
  PipelineStep& ten = add(StepKind::kSsm, "10 Opt-SSM L 40");
  ten = many;
  ten.name = "10 Opt-SSM L 40";
  ten.ssm.profile = {40, 40};
  PipelineStep& eleven = add(StepKind::kSsm, "11 Opt-SSM L 20");
  eleven = many;
  eleven.name = "11 Opt-SSM L 20";
  eleven.ssm.profile = {20, 40};
  eleven.only_without_tumour = true;
  add(StepKind::kRemesh, "12 Remeshing");
  PipelineStep& cffd = add(StepKind::kFreeForm, "13 Opt-CFFD");
  cffd.minimum = MinimumRule::kLiverOrTumour;
  cffd.cffd.band_radius = 10;
  cffd.cffd.profile = {30, 60};
  cffd.cffd.epsilon = 0.04;
  cffd.cffd.max_iterations = 30;
  PipelineStep& fine = add(StepKind::kFreeForm, "14 Opt-CFFD L 10");
  fine = cffd;
  fine.name = "14 Opt-CFFD L 10";
  fine.cffd.profile = {10, 50};
  fine.only_without_tumour = true;
  add(StepKind::kFillSlices, "15 FillAllSlices");
  return steps;
}

Image downsample(const Image& image, const int factor[3], bool labels) {
  Image out;
  out.dimension = 3;
  out.channels = 1;
  out.stored_type = labels ? PixelType::kUInt8 : PixelType::kFloat32;
  for (int a = 0; a < 3; ++a) {
    const size_t f = static_cast<size_t>(std::max(1, factor[a]));
    out.size[a] = std::max<size_t>(1, image.size[a] / f);
    out.spacing[a] = image.spacing[a] * static_cast<double>(f);
    for (int b = 0; b < 3; ++b) out.axis[a][b] = image.axis[a][b];
  }
  for (int b = 0; b < 3; ++b) {
    out.origin[b] = image.origin[b];
    for (int a = 0; a < 3; ++a) {
      out.origin[b] += 0.5 * (std::max(1, factor[a]) - 1) * image.spacing[a] * image.axis[a][b];
    }
  }
  const size_t f[3] = {static_cast<size_t>(std::max(1, factor[0])),
                       static_cast<size_t>(std::max(1, factor[1])),
                       static_cast<size_t>(std::max(1, factor[2]))};
  out.values.assign(out.pixel_count(), 0.0f);
  const double count = static_cast<double>(f[0] * f[1] * f[2]);
  for (size_t z = 0; z < out.size[2]; ++z) {
    for (size_t y = 0; y < out.size[1]; ++y) {
      for (size_t x = 0; x < out.size[0]; ++x) {
        double sum = 0;
        for (size_t k = 0; k < f[2]; ++k) {
          for (size_t j = 0; j < f[1]; ++j) {
            for (size_t i = 0; i < f[0]; ++i) {
              const float v = image.at(x * f[0] + i, y * f[1] + j, z * f[2] + k, 0);
              sum += labels ? (v != 0 ? 1.0 : 0.0) : v;
            }
          }
        }
        const double mean = sum / count;
        out.values[(z * out.size[1] + y) * out.size[0] + x] =
            labels ? (mean > 0.5 ? 1.0f : 0.0f) : static_cast<float>(mean);
      }
    }
  }
  return out;
}

namespace {

Status surface_mask(std::span<const float> positions, std::span<const uint32_t> triangles,
                    const Image& grid, std::vector<unsigned char>* mask, Diagnostics& diag) {
  SSM_TRY(scan_convert(positions, triangles, grid, mask, diag));
  fill_holes(mask, grid.size);
  return Status::kOk;
}

Status estimate(const Image& filtered, std::span<const float> positions,
                std::span<const uint32_t> triangles, bool tumour, LiverIntensityModel* model,
                Diagnostics& diag) {
  std::vector<unsigned char> mask;
  SSM_TRY(surface_mask(positions, triangles, filtered, &mask, diag));
  Histogram h1, h2;
  SSM_TRY(histogram_inside(filtered, mask, 5, 0, 300, 2, &h1, &h2, diag));
  std::vector<GaussianComponent> g1, g2;
  SSM_TRY(fit_gaussian_mixture(h1, {}, &g1, diag));
  SSM_TRY(fit_gaussian_mixture(h2, {}, &g2, diag));
  // one peak split over several coinciding components is one peak (gaussian_mixture.h)
  merge_coincident_components(&g1, h1.bin_width);
  merge_coincident_components(&g2, h2.bin_width);
  LiverIntensityModel next = *model;
  SSM_TRY(estimate_liver_intensities(g1, g2, &next, diag));
  if (!tumour) {  // "G_L, d_min only"
    next.tumour = model->tumour;
    next.tumour_mean = model->tumour_mean;
    next.tumour_tolerance = model->tumour_tolerance;
  }
  *model = next;
  return Status::kOk;
}

void apply_minimum(MinimumRule rule, LiverIntensityModel* m) {
  if (rule == MinimumRule::kZero) {
    m->minimum = 0;
  } else {
    m->minimum =
        m->tumour ? m->tumour_mean - m->tumour_tolerance : m->liver_mean - 3 * m->liver_tolerance;
  }
}

}  // namespace

Status run_liver_pipeline(const Image& ct, const model::ModelView& model,
                          const std::vector<PipelineStep>& steps, const Image* reference,
                          const std::function<void(const StepRecord&)>& progress,
                          PipelineResult* out, Diagnostics& diag) {
  if (ct.dimension != 3 || ct.channels != 1 || ct.pixel_count() == 0) {
    return diag.fail(Status::kInvalidArgument, "liver pipeline: the CT is not a 3-D volume");
  }
  if (reference != nullptr && reference->pixel_count() != ct.pixel_count()) {
    return diag.fail(Status::kInvalidArgument,
                     "liver pipeline: the reference has %zu voxels, the CT %zu",
                     reference->pixel_count(), ct.pixel_count());
  }
  out->steps.clear();
  out->filtered = ct;
  out->state.weights.assign(model.mode_count, 0.0f);
  out->state.pose = model::Similarity{};
  SSM_TRY(model_positions(model, out->state, &out->positions, diag));
  out->triangles.assign(model.triangles.begin(), model.triangles.end());
  bool on_model = true;  // the surface is S(b, T) (until remeshing)
  std::vector<float> band_centre;
  LiverIntensityModel intensities;
  intensities.liver_mean = 110;  // until the first estimate
  intensities.liver_tolerance = 40;
  intensities.min_gradient = 20;
  std::vector<unsigned char> mask;
  bool slices_filled = false;
  for (const PipelineStep& step : steps) {
    StepRecord record;
    record.name = step.name;
    const auto start = std::chrono::steady_clock::now();
    if (step.only_without_tumour && intensities.tumour) {
      record.skipped = true;
    } else {
      switch (step.kind) {
        case StepKind::kPreprocess:
          for (const DiffusionParameters& pass : step.passes) {
            SSM_TRY(diffuse(&out->filtered, pass, diag));
          }
          break;
        case StepKind::kInit: {
          Vec3d centre{};
          if (step.init_lungs) {
            RightLung lung;
            SSM_TRY(find_right_lung(ct, LungOptions{}, &lung, diag));
            out->state.weights.assign(model.mode_count, 0.0f);
            SSM_TRY(liver_pose_below_lung(model, lung, step.init_lung, &out->state.pose, diag));
            SSM_TRY(model_positions(model, out->state, &out->positions, diag));
            out->triangles.assign(model.triangles.begin(), model.triangles.end());
            on_model = true;
            break;
          }
          if (step.init_box_centre) {
            VoxelFrame frame;
            SSM_TRY(frame.init(ct, diag));
            centre = frame.to_world(
                {0.5 * (ct.size[0] - 1.0), 0.5 * (ct.size[1] - 1.0), 0.5 * (ct.size[2] - 1.0)});
          } else {
            centre = {step.init_position[0], step.init_position[1], step.init_position[2]};
          }
          out->state.weights.assign(model.mode_count, 0.0f);
          out->state.pose = model::Similarity{};
          out->state.pose.translation = Eigen::Vector3d(centre.x, centre.y, centre.z);
          SSM_TRY(model_positions(model, out->state, &out->positions, diag));
          out->triangles.assign(model.triangles.begin(), model.triangles.end());
          on_model = true;
          break;
        }
        case StepKind::kEstimate:
          SSM_TRY(estimate(out->filtered, out->positions, out->triangles, step.estimate_tumour,
                           &intensities, diag));
          break;
        case StepKind::kSsm: {
          if (!on_model) {
            return diag.fail(Status::kInvalidArgument,
                             "liver pipeline: step '%s' fits the shape model after remeshing",
                             step.name.c_str());
          }
          SsmStageOptions options = step.ssm;
          if (options.shape) {
            uint32_t modes = options.modes;
            if (intensities.tumour && step.minimum == MinimumRule::kLiverOrTumour) {
              modes = std::min<uint32_t>(modes, 30);  // step 8 with tumour
            }
            options.modes = std::min(modes, model.mode_count);
          }
          apply_minimum(step.minimum, &intensities);
          SSM_TRY(fit_model_stage(model, out->filtered, intensities, options, &out->state,
                                  &record.stage, diag));
          SSM_TRY(model_positions(model, out->state, &out->positions, diag));
          break;
        }
        case StepKind::kRemesh: {
          SSM_TRY(surface_mask(out->positions, out->triangles, out->filtered, &mask, diag));
          Image label = mask_to_label_map(mask, out->filtered);
          Isosurface surface;
          SSM_TRY(extract_isosurface(label, 0.5, 0, &surface, diag));
          if (surface.triangles.empty()) {
            return diag.fail(Status::kNotConverged,
                             "liver pipeline: step '%s': the surface encloses no voxel",
                             step.name.c_str());
          }
          out->positions = surface.positions;
          out->triangles = surface.triangles;
          band_centre = out->positions;
          on_model = false;
          break;
        }
        case StepKind::kFreeForm: {
          if (band_centre.size() != out->positions.size()) band_centre = out->positions;
          apply_minimum(step.minimum, &intensities);
          // every free-form stage's band is around the surface it starts from
          band_centre = out->positions;
          SSM_TRY(free_form_stage(out->filtered, intensities, band_centre, out->triangles,
                                  step.cffd, &out->positions, &record.stage, diag));
          break;
        }
        case StepKind::kFillSlices: slices_filled = true; break;
      }
    }
    SSM_TRY(surface_mask(out->positions, out->triangles, out->filtered, &mask, diag));
    if (slices_filled) fill_slice_holes(&mask, out->filtered.size);
    out->labels = mask_to_label_map(mask, out->filtered);
    record.intensities = intensities;
    record.vertices = out->positions.size() / 3;
    record.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (reference != nullptr) {
      SSM_TRY(compare_label_maps(out->labels, *reference, -1, &record.metrics, diag));
      record.have_metrics = true;
    }
    out->steps.push_back(record);
    if (progress) progress(record);
  }
  return Status::kOk;
}

Status build_synthetic_liver_model(const Image& labels, const SyntheticLiverOptions& options,
                                   model::ModelContents* out, Diagnostics& diag) {
  if (labels.dimension != 3 || labels.channels != 1 || options.shapes < 2) {
    return diag.fail(Status::kInvalidArgument,
                     "synthetic liver model: need a single-channel 3-D label map and >= 2 shapes");
  }
  Image liver = labels;
  for (float& v : liver.values) v = v == static_cast<float>(options.label) ? 1.0f : 0.0f;
  // block fractions, then level 0.5: the label's boundary on a coarse grid
  Image coarse = downsample(liver, options.factor, false);
  Isosurface surface;
  SSM_TRY(extract_isosurface(coarse, 0.5, 0, &surface, diag));
  if (surface.triangles.empty()) {
    return diag.fail(Status::kInvalidArgument, "synthetic liver model: no voxel of label %d",
                     options.label);
  }
  const size_t m = surface.positions.size() / 3;
  Eigen::Matrix3Xd base(3, static_cast<Eigen::Index>(m));
  for (size_t v = 0; v < m; ++v) {
    for (int a = 0; a < 3; ++a)
      base(a, static_cast<Eigen::Index>(v)) = surface.positions[3 * v + a];
  }
  const Eigen::Vector3d centroid = base.rowwise().mean();
  const std::vector<Vec3d> normals = vertex_normals(surface.positions, surface.triangles);
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> normal(0, 1);
  std::uniform_int_distribution<size_t> pick(0, m - 1);
  std::vector<Eigen::Matrix3Xd> shapes = {base};
  for (int s = 1; s < options.shapes; ++s) {
    const double deg = options.rotation_sd_deg * M_PI / 180;
    const Eigen::Matrix3d rotation =
        (Eigen::AngleAxisd(deg * normal(rng), Eigen::Vector3d::UnitX()) *
         Eigen::AngleAxisd(deg * normal(rng), Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(deg * normal(rng), Eigen::Vector3d::UnitZ()))
            .toRotationMatrix();
    Eigen::Vector3d scale;
    for (int a = 0; a < 3; ++a) scale[a] = 1 + options.scale_sd * normal(rng);
    std::vector<size_t> centres;
    std::vector<double> amplitudes;
    for (int b = 0; b < options.bumps; ++b) {
      centres.push_back(pick(rng));
      amplitudes.push_back(options.bump_sd * normal(rng));
    }
    Eigen::Matrix3Xd shape(3, static_cast<Eigen::Index>(m));
    for (size_t v = 0; v < m; ++v) {
      const Eigen::Vector3d p = base.col(static_cast<Eigen::Index>(v));
      double lift = 0;
      for (size_t b = 0; b < centres.size(); ++b) {
        const double d2 = (p - base.col(static_cast<Eigen::Index>(centres[b]))).squaredNorm();
        lift += amplitudes[b] * std::exp(-d2 / (2 * options.bump_width * options.bump_width));
      }
      const Eigen::Vector3d n(normals[v].x, normals[v].y, normals[v].z);
      shape.col(static_cast<Eigen::Index>(v)) =
          centroid + rotation * scale.asDiagonal() * (p - centroid) + lift * n;
    }
    shapes.push_back(shape);
  }
  model::BuildOptions build;
  build.date = "2000-01-01T00:00:00Z";  // reproducible bytes for one seed
  build.builder = "ssmkit: one liver label map plus synthetic variation";
  return model::build_model(shapes, surface.triangles, build, out, nullptr, diag);
}

}  // namespace ssm
