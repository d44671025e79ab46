#include "cranio_model/evaluation.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <span>

#include "core/arena.h"
#include "core/result.h"
#include "cranio/measurements.h"
#include "fit/measurement_fit.h"
#include "fit/surface_fit.h"
#include "query/heap_scene.h"
#include "query/query_device.h"
#include "query/surface_distance.h"

namespace ssm::cranio_model {
namespace {

using Matrix3X = Eigen::Matrix<double, 3, Eigen::Dynamic>;
using BaseMatrix = Eigen::Matrix<double, 3, 4>;

constexpr const char* kBaseLandmarks[4] = {"porion_left", "porion_right", "nasion", "occiput"};

Matrix3X as_matrix(const std::vector<float>& positions) {
  return Eigen::Map<const Eigen::Matrix3Xf>(positions.data(), 3,
                                            static_cast<Eigen::Index>(positions.size() / 3))
      .cast<double>();
}

// The closest-point device and the two measurements every comparison uses.
struct Evaluator {
  query::QueryDevice device;
  Diagnostics diag;

  // Rigid ICP of `moving` (vertices) onto `fixed`, starting from the landmark alignment
  // `start`; the moved positions, empty when the scene cannot be built.
  std::vector<float> align_rigid(const std::vector<float>& moving, const TriangleMesh& fixed,
                                 const Eigen::Isometry3d& start) {
    query::HeapScene scene;
    std::vector<float> out(moving.size());
    if (scene.build(device, fixed.positions.data(), static_cast<uint32_t>(fixed.vertex_count()),
                    fixed.triangles, diag) != Status::kOk) {
      return {};
    }
    Matrix3X x = start * as_matrix(moving);
    Matrix3X partner(3, x.cols());
    for (int iteration = 0; iteration < 30; ++iteration) {
      for (Eigen::Index i = 0; i < x.cols(); ++i) {
        const float p[3] = {static_cast<float>(x(0, i)), static_cast<float>(x(1, i)),
                            static_cast<float>(x(2, i))};
        query::ClosestPoint hit;
        if (scene.scene().closest_point(p, INFINITY, &hit)) {
          partner.col(i) = Eigen::Vector3d(hit.point[0], hit.point[1], hit.point[2]);
        } else {
          partner.col(i) = x.col(i);
        }
      }
      const Eigen::Matrix4d step = Eigen::umeyama(x, partner, false);
      x = (step.topLeftCorner<3, 3>() * x).colwise() + step.topRightCorner<3, 1>();
      if ((step - Eigen::Matrix4d::Identity()).norm() < 1e-7) break;
    }
    for (Eigen::Index i = 0; i < x.cols(); ++i) {
      for (int c = 0; c < 3; ++c) out[3 * i + c] = static_cast<float>(x(c, i));
    }
    return out;
  }

  // Average symmetric surface distance between two meshes; optional vertex masks restrict
  // which vertices of each side are measured (against the other side's whole surface).
  double asd(const std::vector<float>& a, const std::vector<uint32_t>& a_triangles,
             const TriangleMesh& b, const std::vector<uint8_t>* roi_a = nullptr,
             const std::vector<uint8_t>* roi_b = nullptr) {
    query::HeapScene sa, sb;
    if (sa.build(device, a.data(), static_cast<uint32_t>(a.size() / 3), a_triangles, diag) !=
            Status::kOk ||
        sb.build(device, b.positions.data(), static_cast<uint32_t>(b.vertex_count()), b.triangles,
                 diag) != Status::kOk) {
      return NAN;
    }
    std::vector<std::byte> scratch(query::surface_distance_scratch_bytes(
        static_cast<uint32_t>(a.size() / 3), static_cast<uint32_t>(b.vertex_count())));
    Arena arena(scratch.data(), scratch.size());
    query::SurfaceDistanceReport report;
    query::SurfaceDistanceOptions options;
    if (roi_a != nullptr) options.roi_a = roi_a->data();
    if (roi_b != nullptr) options.roi_b = roi_b->data();
    if (query::surface_distance(sa.scene(), sb.scene(), options, arena, &report, diag) !=
        Status::kOk) {
      return NAN;
    }
    return report.average_symmetric;
  }
};

// The four base landmarks of a model instance (positions `x`, 3 floats per vertex).
bool model_base_landmarks(const model::ModelView& view, const std::vector<float>& x,
                          BaseMatrix* out) {
  for (int k = 0; k < 4; ++k) {
    const uint32_t index = view.find_landmark(kBaseLandmarks[k]);
    if (index == model::ModelView::kNotFound) return false;
    double p[3];
    view.landmark_position(index, x, p);
    out->col(k) = Eigen::Vector3d(p[0], p[1], p[2]);
  }
  return true;
}

BaseMatrix instance_base_landmarks(const cranio::Instance& instance) {
  BaseMatrix out;
  for (int k = 0; k < 4; ++k) {
    for (const auto& l : instance.landmarks) {
      if (l.name == kBaseLandmarks[k]) {
        out.col(k) = Eigen::Vector3d(l.position.x, l.position.y, l.position.z);
      }
    }
  }
  return out;
}

cranio::BaseLandmarks base_of(const BaseMatrix& p) {
  auto v = [&](int k) { return cranio::Vec3{p(0, k), p(1, k), p(2, k)}; };
  return {v(0), v(1), v(2), v(3)};
}

bool listed_in(const std::vector<std::string>& names, std::string_view name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

std::vector<uint8_t> instance_region_mask(const cranio::Instance& instance,
                                          const std::vector<std::string>& names) {
  std::vector<uint8_t> mask(instance.mesh.vertex_count(), 0);
  for (const auto& region : instance.regions) {
    if (!listed_in(names, region.name)) continue;
    for (uint32_t v : region.vertices) mask[v] = 1;
  }
  return mask;
}

template <typename T>
bool parse_metadata(std::string_view text, T* out) {
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), *out);
  return error == std::errc() && end == text.data() + text.size();
}

// The template from an instance's three bone measurements, rigidly aligned to `onto`.
struct TemplateOutcome {
  bool ok = false;
  Status code = Status::kOk;
  std::string error;
  double residual[3] = {};
  std::vector<float> aligned;
};

}  // namespace

// What the generator deforms (src/population/population.cpp, pathology_model(); azimuth 0 =
// forward, l = the affected side; the model's regions split front (orbital) from back (upper)
// by the coronal cut through the sella, left from right by the mid-sagittal plane):
//   scaphocephaly (sagittal)   a linear map of the whole skull (narrower, longer) plus frontal,
//                              occipital and biparietal bumps: nothing is unaffected;
//   brachycephaly (bicoronal)  a linear map of the whole skull (wider, shorter, taller) plus
//                              forehead, occiput and vertex bumps: nothing is unaffected;
//   trigonocephaly (metopic)   frontotemporal pinch (+-45 deg), metopic keel: the orbital
//                              (front) regions; a mild parietal compensation (+-110 deg, +3 %)
//                              reaches into the upper regions -> ROI: both upper regions;
//   anterior plagiocephaly     ipsilateral frontal flattening and contralateral frontal bossing
//   (unicoronal)               (+-30 deg): both orbital regions; an ipsilateral temporal bulge
//                              (90 l deg, low) on the front edge of the upper region -> ROI:
//                              both upper regions;
//   posterior plagiocephaly    ipsilateral occipito-parietal flattening (145 l deg), mastoid
//   (unilambdoid)              bulge, contralateral parietal bossing (-120 l deg): both upper
//                              regions -> ROI: both orbital regions.
std::vector<std::string> unaffected_regions(cranio::Pathology p) {
  using P = cranio::Pathology;
  switch (p) {
    case P::kTrigonocephaly: return {"left_upper", "right_upper"};
    case P::kAnteriorPlagiocephaly: return {"left_upper", "right_upper"};
    case P::kPosteriorPlagiocephaly: return {"left_orbital", "right_orbital"};
    default: return {};
  }
}

// For trigonocephaly and anterior plagiocephaly these are the orbital regions, the frontal
// bone that fronto-orbital remodelling reshapes (thesis Fig. 6.9).
std::vector<std::string> affected_regions(cranio::Pathology p) {
  const std::vector<std::string> unaffected = unaffected_regions(p);
  std::vector<std::string> out;
  for (int r = 0; r < cranio::kRegionCount; ++r) {
    const std::string name = cranio::region_name(r);
    if (!listed_in(unaffected, name)) out.push_back(name);
  }
  return out;
}

std::vector<uint8_t> model_region_mask(const model::ModelView& view,
                                       const std::vector<std::string>& names) {
  std::vector<uint8_t> mask(view.point_count, 0);
  for (uint32_t r = 0; r < view.regions.size(); ++r) {
    if (!listed_in(names, view.region_name(r))) continue;
    for (uint32_t v : view.region(r)) mask[v] = 1;
  }
  return mask;
}

Status evaluate_cranial_model(const model::ModelView& view, const EvaluationOptions& options,
                              ModelEvaluation* out, Diagnostics& diag) {
  *out = ModelEvaluation{};
  // The population the model was built from: held-out skulls come after it.
  cranio::PopulationOptions population;
  uint32_t trained = 0;
  const std::string_view seed_text = view.metadata_value("population_seed");
  const std::string_view count_text = view.metadata_value("population_count");
  if (!parse_metadata(seed_text, &population.seed) || !parse_metadata(count_text, &trained)) {
    return diag.fail(Status::kMalformed,
                     "the model has no valid population_seed / population_count metadata "
                     "(\"%.*s\" / \"%.*s\"; not built by build-default-model)",
                     static_cast<int>(std::min<size_t>(seed_text.size(), 32)), seed_text.data(),
                     static_cast<int>(std::min<size_t>(count_text.size(), 32)), count_text.data());
  }
  Evaluator ev;
  if (ev.device.create(options.threads, ev.diag) != Status::kOk) {
    return diag.fail(ev.diag.code(), "%s", ev.diag.message());
  }
  std::vector<std::byte> workspace(fit::MeasurementFitter::workspace_bytes(view));
  Arena arena(workspace.data(), workspace.size());
  fit::MeasurementFitter fitter;
  SSM_TRY(fitter.init(view, arena, diag));
  const std::vector<uint32_t> triangles(view.triangles.begin(), view.triangles.end());
  const std::vector<float> mean(view.mean.begin(), view.mean.end());
  BaseMatrix mean_landmarks;
  if (!model_base_landmarks(view, mean, &mean_landmarks)) {
    return diag.fail(Status::kMalformed, "the model lacks porion/nasion/occiput landmarks");
  }
  fit::MeasurementOptions measurement_options;
  // The experiments give bone-level values: no soft tissue.
  for (double& t : measurement_options.soft_tissue_mm) t = 0;

  auto template_of = [&](const cranio::Instance& measured, const TriangleMesh& onto,
                         const BaseMatrix& onto_landmarks) {
    TemplateOutcome result;
    const double bone[3] = {measured.measurements.porion_width,
                            measured.measurements.nasion_occiput,
                            measured.measurements.vertex_height};
    std::vector<float> weights(view.mode_count);
    fit::MeasurementFitReport report;
    std::vector<float> vertices(3 * size_t{view.point_count});
    if (fitter.solve(bone, measurement_options, weights, &report, ev.diag) != Status::kOk ||
        fitter.vertices(vertices, ev.diag) != Status::kOk) {
      result.code = ev.diag.code();
      result.error = ev.diag.message();
      return result;
    }
    // The residuals re-measured on the template itself (an independent check of the fit).
    BaseMatrix landmarks;
    model_base_landmarks(view, vertices, &landmarks);
    cranio::Measurements m;
    MeshView mesh_view{vertices, triangles};
    if (cranio::measure_head(mesh_view, base_of(landmarks), &m, ev.diag) != Status::kOk) {
      result.code = ev.diag.code();
      result.error = ev.diag.message();
      return result;
    }
    result.residual[0] = m.porion_width - bone[0];
    result.residual[1] = m.nasion_occiput - bone[1];
    result.residual[2] = m.vertex_height - bone[2];
    const Eigen::Isometry3d start(Eigen::umeyama(landmarks, onto_landmarks, false));
    result.aligned = ev.align_rigid(vertices, onto, start);
    result.ok = !result.aligned.empty();
    return result;
  };
  auto mean_aligned = [&](const TriangleMesh& onto, const BaseMatrix& onto_landmarks) {
    const Eigen::Isometry3d start(Eigen::umeyama(mean_landmarks, onto_landmarks, false));
    return ev.align_rigid(mean, onto, start);
  };

  // 1. Held-out healthy skulls.
  for (uint32_t k = 0; k < options.held_out; ++k) {
    const uint32_t index = trained + k;
    cranio::InstanceParameters parameters;
    cranio::Instance skull;
    if (cranio::sample_instance_parameters(population, index, &parameters, diag) != Status::kOk ||
        cranio::generate_instance(population, parameters, &skull, diag) != Status::kOk) {
      return diag.add_context("held-out instance %u: ", index);
    }
    const BaseMatrix truth_landmarks = instance_base_landmarks(skull);
    const TemplateOutcome t = template_of(skull, skull.mesh, truth_landmarks);
    if (!t.ok) {
      return diag.fail(t.code == Status::kOk ? Status::kInternal : t.code,
                       "held-out instance %u: template: %s", index, t.error.c_str());
    }
    HeldOutSkull row;
    row.instance = index;
    row.bone_mm[0] = skull.measurements.porion_width;
    row.bone_mm[1] = skull.measurements.nasion_occiput;
    row.bone_mm[2] = skull.measurements.vertex_height;
    for (int i = 0; i < 3; ++i) row.residual_mm[i] = t.residual[i];
    row.asd_template_mm = ev.asd(t.aligned, triangles, skull.mesh);
    row.asd_mean_shape_mm =
        ev.asd(mean_aligned(skull.mesh, truth_landmarks), triangles, skull.mesh);
    out->held_out.push_back(row);
  }

  // 2. Pathologies: healthy counterparts are held-out instances too.
  for (int p = 1; p < cranio::kPathologyCount; ++p) {
    PathologyEvaluation evaluation;
    evaluation.pathology = static_cast<cranio::Pathology>(p);
    evaluation.affected_regions = affected_regions(evaluation.pathology);
    evaluation.unaffected_regions = unaffected_regions(evaluation.pathology);
    const std::vector<uint8_t> model_affected_mask =
        model_region_mask(view, evaluation.affected_regions);
    for (uint32_t k = 0; k < options.per_pathology; ++k) {
      const uint32_t index = trained + k;
      cranio::InstanceParameters healthy_parameters, sick_parameters;
      cranio::Instance healthy, sick;
      if (cranio::sample_instance_parameters(population, index, &healthy_parameters, diag) !=
              Status::kOk ||
          cranio::generate_instance(population, healthy_parameters, &healthy, diag) !=
              Status::kOk ||
          cranio::pathological_parameters(population, healthy_parameters, evaluation.pathology, k,
                                          &sick_parameters, diag) != Status::kOk ||
          cranio::generate_instance(population, sick_parameters, &sick, diag) != Status::kOk) {
        return diag.add_context("%s %u: ", cranio::pathology_name(evaluation.pathology), k);
      }
      PathologyVariant row;
      row.variant = k;
      row.side = sick.parameters.side;
      row.severity = sick.parameters.severity;
      const BaseMatrix healthy_landmarks = instance_base_landmarks(healthy);
      // The pathological input itself, rigidly aligned to its healthy counterpart.
      const Eigen::Isometry3d start(
          Eigen::umeyama(instance_base_landmarks(sick), healthy_landmarks, false));
      const std::vector<float> sick_aligned =
          ev.align_rigid(sick.mesh.positions, healthy.mesh, start);
      row.asd_input_mm = ev.asd(sick_aligned, sick.mesh.triangles, healthy.mesh);
      // The same distances restricted to the deformed regions, where the surgeon reshapes.
      const std::vector<uint8_t> sick_mask =
          instance_region_mask(sick, evaluation.affected_regions);
      const std::vector<uint8_t> healthy_mask =
          instance_region_mask(healthy, evaluation.affected_regions);
      row.deformed_asd_input_mm =
          ev.asd(sick_aligned, sick.mesh.triangles, healthy.mesh, &sick_mask, &healthy_mask);
      const TemplateOutcome t = template_of(sick, healthy.mesh, healthy_landmarks);
      row.template_refused = !t.ok;
      row.refusal = t.error;
      row.asd_template_mm = t.ok ? ev.asd(t.aligned, triangles, healthy.mesh) : NAN;
      row.deformed_asd_template_mm =
          t.ok ? ev.asd(t.aligned, triangles, healthy.mesh, &model_affected_mask, &healthy_mask)
               : NAN;
      // The scan path: the model fitted to the unaffected regions of the pathological skull.
      row.asd_scan_mm = NAN;
      row.deformed_asd_scan_mm = NAN;
      if (!evaluation.unaffected_regions.empty()) {
        fit::SurfaceFitOptions fit_options;
        fit_options.noise_sd_mm = options.roi_noise_sd_mm;
        fit_options.roi = model_region_mask(view, evaluation.unaffected_regions);
        std::vector<float> weights, fitted;
        fit::SurfaceFitReport fit_report;
        const Status status = fit::fit_surface(view, sick.mesh.view(), fit_options, &weights,
                                               &fitted, &fit_report, ev.diag);
        row.scan_ran = true;
        row.scan_iterations = fit_report.iterations;
        row.scan_converged = fit_report.converged;
        row.scan_scale = fit_report.transform.scale;
        row.scan_mahalanobis = fit_report.mahalanobis;
        row.scan_roi_to_target_mm = fit_report.distance.a_to_b.mean;
        if (status == Status::kOk || status == Status::kNotConverged) {
          BaseMatrix fitted_landmarks;
          model_base_landmarks(view, fitted, &fitted_landmarks);
          const Eigen::Isometry3d fit_start(
              Eigen::umeyama(fitted_landmarks, healthy_landmarks, false));
          const std::vector<float> fitted_aligned = ev.align_rigid(fitted, healthy.mesh, fit_start);
          row.asd_scan_mm = ev.asd(fitted_aligned, triangles, healthy.mesh);
          row.deformed_asd_scan_mm =
              ev.asd(fitted_aligned, triangles, healthy.mesh, &model_affected_mask, &healthy_mask);
        }
      }
      evaluation.variants.push_back(std::move(row));
    }
    out->pathologies.push_back(std::move(evaluation));
  }
  return Status::kOk;
}

const char* study_set_name(StudySet set) {
  switch (set) {
    case StudySet::kAgeSexMean: return "age_sex_mean";
    case StudySet::kCircumferenceLengthBreadth: return "hc_length_breadth";
    case StudySet::kThesis: return "thesis";
  }
  return "unknown";
}

Status run_template_study(const model::ModelView& view, const TemplateStudyOptions& options,
                          TemplateStudy* out, Diagnostics& diag) {
  *out = TemplateStudy{};
  cranio::PopulationOptions population;
  uint32_t trained = 0;
  if (!parse_metadata(view.metadata_value("population_seed"), &population.seed) ||
      !parse_metadata(view.metadata_value("population_count"), &trained)) {
    return diag.fail(Status::kMalformed,
                     "the model has no valid population_seed / population_count metadata (not "
                     "built by build-default-model)");
  }
  if (!(options.soft_tissue_mm >= 0 && options.soft_tissue_mm < fit::kMaxSoftTissueMm)) {
    return diag.fail(Status::kInvalidArgument,
                     "template study: soft tissue %g mm (must be in "
                     "[0, %g))",
                     options.soft_tissue_mm, fit::kMaxSoftTissueMm);
  }
  Evaluator ev;
  if (ev.device.create(options.threads, ev.diag) != Status::kOk) {
    return diag.fail(ev.diag.code(), "%s", ev.diag.message());
  }
  std::vector<std::byte> workspace(fit::MeasurementFitter::workspace_bytes(view));
  Arena arena(workspace.data(), workspace.size());
  fit::MeasurementFitter fitter;
  SSM_TRY(fitter.init(view, arena, diag));
  const std::vector<uint32_t> triangles(view.triangles.begin(), view.triangles.end());
  constexpr int kSetIds[kStudySetCount][3] = {
      {-1, -1, -1},
      {cranio::kHeadCircumference, cranio::kHeadLength, cranio::kHeadBreadth},
      {cranio::kPorionWidth, cranio::kNasionOcciput, cranio::kVertexHeight}};
  for (uint32_t k = 0; k < options.held_out; ++k) {
    const uint32_t index = trained + k;
    cranio::InstanceParameters parameters;
    cranio::Instance skull;
    if (cranio::sample_instance_parameters(population, index, &parameters, diag) != Status::kOk ||
        cranio::generate_instance(population, parameters, &skull, diag) != Status::kOk) {
      return diag.add_context("held-out instance %u: ", index);
    }
    const BaseMatrix truth_landmarks = instance_base_landmarks(skull);
    cranio::RegistryLandmarks lm;
    for (int c = 0; c < 3; ++c) {
      lm.porion_left[c] = truth_landmarks(c, 0);
      lm.porion_right[c] = truth_landmarks(c, 1);
      lm.nasion[c] = truth_landmarks(c, 2);
      lm.occiput[c] = truth_landmarks(c, 3);
    }
    double truth[cranio::kRegistryMeasurementCount];
    if (cranio::measure_definitions(skull.mesh.positions, lm, truth, nullptr, diag) !=
        Status::kOk) {
      return diag.add_context("held-out instance %u: measurements: ", index);
    }
    TemplateStudySkull row;
    row.instance = index;
    row.age_months = parameters.age_months;
    row.age_whole_months =
        std::clamp(static_cast<int>(std::lround(parameters.age_months)), 1, cranio::kWhoMonths);
    row.male = parameters.sex == cranio::Sex::kMale;
    for (int set = 0; set < kStudySetCount; ++set) {
      for (int conditioned = 0; conditioned < 2; ++conditioned) {
        double& asd = row.asd_mm[set][conditioned];
        asd = NAN;
        if (set == 0 && conditioned == 1) continue;  // the mean needs the age
        fit::MeasurementInput inputs[3];
        int count = 0;
        for (int id : kSetIds[set]) {
          if (id < 0) continue;
          const auto* def = cranio::measurement_definition(id);
          inputs[count++] = {id, truth[id] + def->soft_tissue_factor * options.soft_tissue_mm, 0};
        }
        fit::MeasurementSetOptions set_options;
        set_options.soft_tissue_mm = options.soft_tissue_mm;
        if (conditioned == 0) {
          set_options.age_months = row.age_whole_months;
          set_options.sex = row.male ? cranio::WhoSex::kMale : cranio::WhoSex::kFemale;
        }
        std::vector<float> weights(view.mode_count);
        std::vector<float> vertices(3 * size_t{view.point_count});
        fit::MeasurementSetReport report;
        if (fitter.solve_set(std::span<const fit::MeasurementInput>(inputs, size_t(count)),
                             set_options, weights, &report, ev.diag) != Status::kOk ||
            fitter.vertices(vertices, ev.diag) != Status::kOk) {
          row.refused[set][conditioned] = true;
          row.refusal[set][conditioned] = ev.diag.message();
          continue;
        }
        BaseMatrix landmarks;
        model_base_landmarks(view, vertices, &landmarks);
        const Eigen::Isometry3d start(Eigen::umeyama(landmarks, truth_landmarks, false));
        const std::vector<float> aligned = ev.align_rigid(vertices, skull.mesh, start);
        if (aligned.empty()) return diag.fail(ev.diag.code(), "%s", ev.diag.message());
        asd = ev.asd(aligned, triangles, skull.mesh);
      }
    }
    out->skulls.push_back(std::move(row));
  }
  return Status::kOk;
}

}  // namespace ssm::cranio_model
