// ssmkit evaluate-model: the acceptance experiments of the cranial template on a model
// built from a generated population (the default model unless --model):
//  1. held-out healthy skulls (instances of the model's own population seed beyond the ones it
//     was built from): the template from their three bone-level measurements, its measurement
//     residuals, and its mean symmetric surface distance to the true skull next to the plain
//     mean shape's (both rigidly aligned to the skull: the measurements fix the size, so no
//     scaling is allowed);
//  2. each pathology: the pathological skull, the template from its measurements and the model
//     fitted to its unaffected regions (the scan path), each compared with the healthy
//     counterpart, over the whole skull and over the regions the pathology deforms.
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "../common/output_paths.h"
#include "commands.h"
#include "common/number_parse.h"
#include "core/arena.h"
#include "core/diagnostics.h"
#include "core/file_io.h"
#include "cranio/measurements.h"
#include "population/population.h"
#include "fit/measurement_fit.h"
#include "fit/surface_fit.h"
#include "json_text.h"
#include "model/model_file.h"
#include "query/heap_scene.h"
#include "query/query_device.h"
#include "query/surface_distance.h"
#include "template_outputs.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(out,
      "usage: ssmkit evaluate-model [--model FILE] [--held-out N] [--per-pathology K]\n"
      "                             [--roi-noise-sd MM] [--report R.json]\n"
      "\n"
      "Runs the cranial-template experiments on skulls the model was not built from: N\n"
      "held-out healthy instances of the model's population (default 20; template from the\n"
      "three measurements vs the mean shape, mean symmetric surface distance to the truth)\n"
      "and K variants of each pathology (default 2; template and ROI scan fit vs the\n"
      "pathological input, distance to the healthy counterpart, over the whole skull and\n"
      "over the regions the pathology deforms). --held-out 0 runs the\n"
      "pathologies only. --roi-noise-sd: the scan fit's noise_sd_mm (its prior weight;\n"
      "default 8 mm: the unaffected regions of a synostosis are not healthy to 1 mm).\n"
      "Synthetic data (docs/cranio-population.md).\n"
      "Default model: %s\n", default_model_for_help().c_str());
}

using Matrix3X = Eigen::Matrix<double, 3, Eigen::Dynamic>;

Matrix3X as_matrix(const std::vector<float>& positions) {
  return Eigen::Map<const Eigen::Matrix3Xf>(positions.data(), 3,
                                            static_cast<Eigen::Index>(positions.size() / 3))
      .cast<double>();
}

struct Evaluator {
  ssm::query::QueryDevice device;
  ssm::Diagnostics diag;

  // Rigid ICP of `moving` (vertices, triangles) onto `fixed`, starting from the landmark
  // alignment `start`; returns the moved positions.
  std::vector<float> align_rigid(const std::vector<float>& moving, const ssm::TriangleMesh& fixed,
                                 const Eigen::Isometry3d& start) {
    ssm::query::HeapScene scene;
    std::vector<float> out(moving.size());
    if (scene.build(device, fixed.positions.data(), static_cast<uint32_t>(fixed.vertex_count()),
                    fixed.triangles, diag) != ssm::Status::kOk) {
      return {};
    }
    Matrix3X x = start * as_matrix(moving);
    Matrix3X partner(3, x.cols());
    for (int iteration = 0; iteration < 30; ++iteration) {
      for (Eigen::Index i = 0; i < x.cols(); ++i) {
        const float p[3] = {static_cast<float>(x(0, i)), static_cast<float>(x(1, i)),
                            static_cast<float>(x(2, i))};
        ssm::query::ClosestPoint hit;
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

  // ASD between two triangle meshes; optional vertex masks restrict which vertices of each side
  // are measured (against the other side's whole surface).
  double asd(const std::vector<float>& a, const std::vector<uint32_t>& a_triangles,
             const ssm::TriangleMesh& b, const std::vector<uint8_t>* roi_a = nullptr,
             const std::vector<uint8_t>* roi_b = nullptr) {
    ssm::query::HeapScene sa, sb;
    if (sa.build(device, a.data(), static_cast<uint32_t>(a.size() / 3), a_triangles, diag) !=
            ssm::Status::kOk ||
        sb.build(device, b.positions.data(), static_cast<uint32_t>(b.vertex_count()), b.triangles,
                 diag) != ssm::Status::kOk) {
      return NAN;
    }
    std::vector<std::byte> scratch(ssm::query::surface_distance_scratch_bytes(
        static_cast<uint32_t>(a.size() / 3), static_cast<uint32_t>(b.vertex_count())));
    ssm::Arena arena(scratch.data(), scratch.size());
    ssm::query::SurfaceDistanceReport report;
    ssm::query::SurfaceDistanceOptions options;
    if (roi_a != nullptr) options.roi_a = roi_a->data();
    if (roi_b != nullptr) options.roi_b = roi_b->data();
    if (ssm::query::surface_distance(sa.scene(), sb.scene(), options, arena, &report, diag) !=
        ssm::Status::kOk) {
      return NAN;
    }
    return report.average_symmetric;
  }
};

// The four base landmarks of a model instance (positions `x`, 3 floats per vertex).
bool model_base_landmarks(const ssm::model::ModelView& view, const std::vector<float>& x,
                          Eigen::Matrix<double, 3, 4>* out) {
  const char* names[4] = {"porion_left", "porion_right", "nasion", "occiput"};
  for (int k = 0; k < 4; ++k) {
    const uint32_t index = view.find_landmark(names[k]);
    if (index == ssm::model::ModelView::kNotFound) return false;
    double p[3];
    view.landmark_position(index, x, p);
    out->col(k) = Eigen::Vector3d(p[0], p[1], p[2]);
  }
  return true;
}

Eigen::Matrix<double, 3, 4> instance_base_landmarks(const ssm::cranio::Instance& instance) {
  Eigen::Matrix<double, 3, 4> out;
  const char* names[4] = {"porion_left", "porion_right", "nasion", "occiput"};
  for (int k = 0; k < 4; ++k) {
    for (const auto& l : instance.landmarks) {
      if (l.name == names[k]) out.col(k) = Eigen::Vector3d(l.position.x, l.position.y, l.position.z);
    }
  }
  return out;
}

ssm::cranio::BaseLandmarks base_of(const Eigen::Matrix<double, 3, 4>& p) {
  auto v = [&](int k) { return ssm::cranio::Vec3{p(0, k), p(1, k), p(2, k)}; };
  return {v(0), v(1), v(2), v(3)};
}

struct Stats {
  std::vector<double> values;
  double mean() const {
    double s = 0;
    for (double v : values) s += v;
    return values.empty() ? NAN : s / static_cast<double>(values.size());
  }
  double sd() const {
    if (values.size() < 2) return 0;
    const double m = mean();
    double s = 0;
    for (double v : values) s += (v - m) * (v - m);
    return std::sqrt(s / static_cast<double>(values.size() - 1));
  }
  double max() const {
    double m = 0;
    for (double v : values) m = std::max(m, v);
    return m;
  }
};

// Regions a pathology leaves unaffected; the scan fit uses only these. Empty: none is. What
// the generator deforms (src/population/population.cpp, pathology_model(); azimuth 0 = forward,
// l = the affected side; the model's regions split front (orbital) from back (upper) by the
// coronal cut through the sella, left from right by the mid-sagittal plane):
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
std::vector<std::string> unaffected_regions(ssm::cranio::Pathology p) {
  using P = ssm::cranio::Pathology;
  switch (p) {
    case P::kTrigonocephaly: return {"left_upper", "right_upper"};
    case P::kAnteriorPlagiocephaly: return {"left_upper", "right_upper"};
    case P::kPosteriorPlagiocephaly: return {"left_orbital", "right_orbital"};
    default: return {};
  }
}

// The regions the pathology deforms: the complement of the unaffected ones (all four when none
// is unaffected). For trigonocephaly and anterior plagiocephaly these are the orbital regions,
// the frontal bone that fronto-orbital remodelling reshapes (thesis Fig. 6.9).
std::vector<std::string> affected_regions(ssm::cranio::Pathology p) {
  const std::vector<std::string> unaffected = unaffected_regions(p);
  std::vector<std::string> out;
  for (int r = 0; r < ssm::cranio::kRegionCount; ++r) {
    const std::string name = ssm::cranio::region_name(r);
    bool listed = false;
    for (const std::string& u : unaffected) listed = listed || u == name;
    if (!listed) out.push_back(name);
  }
  return out;
}

bool listed_in(const std::vector<std::string>& names, std::string_view name) {
  for (const std::string& n : names) {
    if (n == name) return true;
  }
  return false;
}

// Vertex masks of the named regions, on the model's topology and on a generated instance.
std::vector<uint8_t> model_region_mask(const ssm::model::ModelView& view,
                                       const std::vector<std::string>& names) {
  std::vector<uint8_t> mask(view.point_count, 0);
  for (uint32_t r = 0; r < view.regions.size(); ++r) {
    if (!listed_in(names, view.region_name(r))) continue;
    for (uint32_t v : view.region(r)) mask[v] = 1;
  }
  return mask;
}

std::vector<uint8_t> instance_region_mask(const ssm::cranio::Instance& instance,
                                          const std::vector<std::string>& names) {
  std::vector<uint8_t> mask(instance.mesh.vertex_count(), 0);
  for (const auto& region : instance.regions) {
    if (!listed_in(names, region.name)) continue;
    for (uint32_t v : region.vertices) mask[v] = 1;
  }
  return mask;
}

}  // namespace

int evaluate_command(int argc, char** argv) {
  const char* model_path = nullptr;
  const char* report_path = nullptr;
  uint32_t held_out = 20;
  uint32_t per_pathology = 2;
  double roi_noise_sd = 8.0;
  for (int i = 0; i < argc; ++i) {
    const char* arg = argv[i];
    auto value = [&](const char** dest) {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "ssmkit evaluate-model: %s needs a value\n", arg);
        return false;
      }
      *dest = argv[++i];
      return true;
    };
    auto count = [&](uint32_t* dest, uint32_t high) {
      const char* text = nullptr;
      if (!value(&text)) return false;
      std::string error;
      if (!ssmtools::parse_decimal_uint_as(text, 0, high, arg, dest, &error)) {
        std::fprintf(stderr, "ssmkit evaluate-model: %s\n", error.c_str());
        return false;
      }
      return true;
    };
    if (std::strcmp(arg, "--help") == 0 || std::strcmp(arg, "-h") == 0) {
      usage(stdout);
      return kExitOk;
    } else if (std::strcmp(arg, "--model") == 0) {
      if (!value(&model_path)) return kExitUsage;
    } else if (std::strcmp(arg, "--report") == 0) {
      if (!value(&report_path)) return kExitUsage;
    } else if (std::strcmp(arg, "--held-out") == 0) {
      if (!count(&held_out, 1000)) return kExitUsage;
    } else if (std::strcmp(arg, "--per-pathology") == 0) {
      if (!count(&per_pathology, 100)) return kExitUsage;
    } else if (std::strcmp(arg, "--roi-noise-sd") == 0) {
      const char* text = nullptr;
      if (!value(&text)) return kExitUsage;
      std::string error;
      if (!ssmtools::parse_decimal_double(text, 0, ssmtools::kNoBound, "--roi-noise-sd (mm)",
                                          &roi_noise_sd, &error, ssmtools::Interval::kOpenBelow)) {
        std::fprintf(stderr, "ssmkit evaluate-model: %s\n", error.c_str());
        return kExitUsage;
      }
    } else {
      std::fprintf(stderr, "ssmkit evaluate-model: unknown argument '%s'\n", arg);
      return kExitUsage;
    }
  }
  std::string default_model;
  if (model_path == nullptr) {
    if (!resolve_default_model("ssmkit evaluate-model", &default_model)) return kExitDataError;
    model_path = default_model.c_str();
  }
  {
    ssm_tools::PathUses paths;
    paths.input("--model", model_path);
    paths.output("--report", report_path);
    if (!ssm_tools::paths_are_distinct("ssmkit evaluate-model", paths)) return kExitUsage;
  }
  Evaluator ev;
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  if (ssm::model::read_file_bytes(model_path, &bytes, ev.diag) != ssm::Status::kOk ||
      ssm::model::open_model_view(bytes, &view, ev.diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit evaluate-model: model %s: %s\n", model_path, ev.diag.message());
    return kExitDataError;
  }
  // The population the model was built from (its metadata): held-out skulls come after it.
  const std::string_view seed_text = view.metadata_value("population_seed");
  const std::string_view count_text = view.metadata_value("population_count");
  if (seed_text.empty() || count_text.empty()) {
    std::fprintf(stderr, "ssmkit evaluate-model: model %s has no population_seed / "
                 "population_count metadata (not built by build-default-model)\n", model_path);
    return kExitDataError;
  }
  ssm::cranio::PopulationOptions population;
  uint32_t trained = 0;
  std::string metadata_error;
  if (!ssmtools::parse_decimal_uint(seed_text, 0, UINT64_MAX, "population_seed", &population.seed,
                                    &metadata_error) ||
      !ssmtools::parse_decimal_uint_as(count_text, 1, UINT32_MAX, "population_count", &trained,
                                       &metadata_error)) {
    std::fprintf(stderr, "ssmkit evaluate-model: model %s: metadata %s\n", model_path,
                 metadata_error.c_str());
    return kExitDataError;
  }
  if (ev.device.create(0, ev.diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit evaluate-model: %s\n", ev.diag.message());
    return kExitDataError;
  }
  std::vector<std::byte> workspace(ssm::fit::MeasurementFitter::workspace_bytes(view));
  ssm::Arena arena(workspace.data(), workspace.size());
  ssm::fit::MeasurementFitter fitter;
  if (fitter.init(view, arena, ev.diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit evaluate-model: model %s: %s\n", model_path, ev.diag.message());
    return kExitDataError;
  }
  const std::vector<uint32_t> triangles(view.triangles.begin(), view.triangles.end());
  const std::vector<float> mean(view.mean.begin(), view.mean.end());
  Eigen::Matrix<double, 3, 4> mean_landmarks;
  if (!model_base_landmarks(view, mean, &mean_landmarks)) {
    std::fprintf(stderr, "ssmkit evaluate-model: the model lacks porion/nasion/occiput landmarks\n");
    return kExitDataError;
  }
  ssm::fit::MeasurementOptions measurement_options;
  // The experiments give bone-level values: no soft tissue.
  for (double& t : measurement_options.soft_tissue_mm) t = 0;

  // The template from an instance's three bone measurements, rigidly aligned to `onto`.
  struct TemplateOutcome {
    bool ok = false;
    std::string error;
    double residual[3] = {};
    std::vector<float> aligned;
  };
  auto template_of = [&](const ssm::cranio::Instance& measured, const ssm::TriangleMesh& onto,
                         const Eigen::Matrix<double, 3, 4>& onto_landmarks) {
    TemplateOutcome out;
    const double bone[3] = {measured.measurements.porion_width, measured.measurements.nasion_occiput,
                            measured.measurements.vertex_height};
    std::vector<float> weights(view.mode_count);
    ssm::fit::MeasurementFitReport report;
    std::vector<float> vertices(3 * size_t{view.point_count});
    if (fitter.solve(bone, measurement_options, weights, &report, ev.diag) != ssm::Status::kOk ||
        fitter.vertices(vertices, ev.diag) != ssm::Status::kOk) {
      out.error = ev.diag.message();
      return out;
    }
    // The residuals re-measured on the template itself (an independent check of the fit).
    Eigen::Matrix<double, 3, 4> landmarks;
    model_base_landmarks(view, vertices, &landmarks);
    ssm::cranio::Measurements m;
    ssm::MeshView mesh_view{vertices, triangles};
    if (ssm::cranio::measure_head(mesh_view, base_of(landmarks), &m, ev.diag) != ssm::Status::kOk) {
      out.error = ev.diag.message();
      return out;
    }
    out.residual[0] = m.porion_width - bone[0];
    out.residual[1] = m.nasion_occiput - bone[1];
    out.residual[2] = m.vertex_height - bone[2];
    const Eigen::Isometry3d start(
        Eigen::umeyama(landmarks, onto_landmarks, false));
    out.aligned = ev.align_rigid(vertices, onto, start);
    out.ok = !out.aligned.empty();
    return out;
  };
  auto mean_aligned = [&](const ssm::TriangleMesh& onto, const Eigen::Matrix<double, 3, 4>& onto_landmarks) {
    const Eigen::Isometry3d start(Eigen::umeyama(mean_landmarks, onto_landmarks, false));
    return ev.align_rigid(mean, onto, start);
  };

  // 1. Held-out healthy skulls.
  Stats template_asd, mean_asd, worst_residual;
  std::string held_json;
  for (uint32_t k = 0; k < held_out; ++k) {
    const uint32_t index = trained + k;
    ssm::cranio::InstanceParameters parameters;
    ssm::cranio::Instance skull;
    if (ssm::cranio::sample_instance_parameters(population, index, &parameters, ev.diag) != ssm::Status::kOk ||
        ssm::cranio::generate_instance(population, parameters, &skull, ev.diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit evaluate-model: held-out instance %u: %s\n", index, ev.diag.message());
      return kExitDataError;
    }
    const Eigen::Matrix<double, 3, 4> truth_landmarks = instance_base_landmarks(skull);
    const TemplateOutcome t = template_of(skull, skull.mesh, truth_landmarks);
    if (!t.ok) {
      std::fprintf(stderr, "ssmkit evaluate-model: held-out instance %u: template: %s\n", index,
                   t.error.c_str());
      return kExitDataError;
    }
    const double d_template = ev.asd(t.aligned, triangles, skull.mesh);
    const double d_mean = ev.asd(mean_aligned(skull.mesh, truth_landmarks), triangles, skull.mesh);
    template_asd.values.push_back(d_template);
    mean_asd.values.push_back(d_mean);
    const double worst = std::max({std::fabs(t.residual[0]), std::fabs(t.residual[1]), std::fabs(t.residual[2])});
    worst_residual.values.push_back(worst);
    std::printf("held-out %u: width %.1f length %.1f height %.1f mm; residuals %+.3f %+.3f %+.3f mm; "
                "ASD template %.2f mm, mean shape %.2f mm\n",
                index, skull.measurements.porion_width, skull.measurements.nasion_occiput,
                skull.measurements.vertex_height, t.residual[0], t.residual[1], t.residual[2],
                d_template, d_mean);
    held_json += std::string(k ? ",\n    " : "\n    ") + "{\"instance\": " + std::to_string(index) +
                 ", \"residual_mm\": [" + json_number(t.residual[0]) + ", " + json_number(t.residual[1]) +
                 ", " + json_number(t.residual[2]) + "], \"asd_template_mm\": " + json_number(d_template) +
                 ", \"asd_mean_shape_mm\": " + json_number(d_mean) + "}";
  }
  if (held_out > 0) {
    std::printf("held-out summary (%u skulls): ASD template %.2f +- %.2f mm, mean shape %.2f +- %.2f mm; "
                "largest measurement residual %.3f mm\n",
                held_out, template_asd.mean(), template_asd.sd(), mean_asd.mean(), mean_asd.sd(),
                worst_residual.max());
  }

  // 2. Pathologies: healthy counterparts are held-out instances too.
  std::string pathology_json;
  bool first = true;
  for (int p = 1; p < ssm::cranio::kPathologyCount; ++p) {
    const auto pathology = static_cast<ssm::cranio::Pathology>(p);
    Stats input_d, template_d, scan_d, input_a, template_a, scan_a;
    // The input again over the variants whose template was not refused, to compare like with like.
    Stats input_accepted_d, input_accepted_a;
    const std::vector<std::string> affected = affected_regions(pathology);
    const std::vector<uint8_t> model_affected_mask = model_region_mask(view, affected);
    std::string affected_list;
    for (const std::string& name : affected) affected_list += (affected_list.empty() ? "" : ",") + name;
    for (uint32_t k = 0; k < per_pathology; ++k) {
      const uint32_t index = trained + k;
      ssm::cranio::InstanceParameters healthy_parameters, sick_parameters;
      ssm::cranio::Instance healthy, sick;
      if (ssm::cranio::sample_instance_parameters(population, index, &healthy_parameters, ev.diag) != ssm::Status::kOk ||
          ssm::cranio::generate_instance(population, healthy_parameters, &healthy, ev.diag) != ssm::Status::kOk ||
          ssm::cranio::pathological_parameters(population, healthy_parameters, pathology, k, &sick_parameters, ev.diag) != ssm::Status::kOk ||
          ssm::cranio::generate_instance(population, sick_parameters, &sick, ev.diag) != ssm::Status::kOk) {
        std::fprintf(stderr, "ssmkit evaluate-model: %s %u: %s\n", ssm::cranio::pathology_name(pathology), k,
                     ev.diag.message());
        return kExitDataError;
      }
      const Eigen::Matrix<double, 3, 4> healthy_landmarks = instance_base_landmarks(healthy);
      // The pathological input itself, rigidly aligned to its healthy counterpart.
      const Eigen::Isometry3d start(Eigen::umeyama(instance_base_landmarks(sick), healthy_landmarks, false));
      const std::vector<float> sick_aligned = ev.align_rigid(sick.mesh.positions, healthy.mesh, start);
      const double d_input = ev.asd(sick_aligned, sick.mesh.triangles, healthy.mesh);
      // The same distances restricted to the deformed regions, where the surgeon reshapes.
      const std::vector<uint8_t> sick_mask = instance_region_mask(sick, affected);
      const std::vector<uint8_t> healthy_mask = instance_region_mask(healthy, affected);
      const double a_input = ev.asd(sick_aligned, sick.mesh.triangles, healthy.mesh, &sick_mask, &healthy_mask);
      const TemplateOutcome t = template_of(sick, healthy.mesh, healthy_landmarks);
      const double d_template = t.ok ? ev.asd(t.aligned, triangles, healthy.mesh) : NAN;
      const double a_template =
          t.ok ? ev.asd(t.aligned, triangles, healthy.mesh, &model_affected_mask, &healthy_mask) : NAN;
      double a_scan = NAN;
      // The scan path: the model fitted to the unaffected regions of the pathological skull.
      double d_scan = NAN;
      std::string scan_detail;
      const std::vector<std::string> regions = unaffected_regions(pathology);
      if (!regions.empty()) {
        ssm::fit::SurfaceFitOptions fit_options;
        fit_options.noise_sd_mm = roi_noise_sd;
        fit_options.roi = model_region_mask(view, regions);
        std::vector<float> weights, fitted;
        ssm::fit::SurfaceFitReport fit_report;
        const ssm::Status status =
            ssm::fit::fit_surface(view, sick.mesh.view(), fit_options, &weights, &fitted, &fit_report, ev.diag);
        scan_detail = "; scan fit: " + std::to_string(fit_report.iterations) + " iterations" +
                      (fit_report.converged ? "" : " (not converged)") + ", scale " +
                      json_number(fit_report.transform.scale) + ", Mahalanobis " +
                      json_number(fit_report.mahalanobis) + ", ROI to scan " +
                      json_number(fit_report.distance.a_to_b.mean) + " mm";
        if (status == ssm::Status::kOk || status == ssm::Status::kNotConverged) {
          Eigen::Matrix<double, 3, 4> fitted_landmarks;
          model_base_landmarks(view, fitted, &fitted_landmarks);
          const Eigen::Isometry3d fit_start(Eigen::umeyama(fitted_landmarks, healthy_landmarks, false));
          const std::vector<float> fitted_aligned = ev.align_rigid(fitted, healthy.mesh, fit_start);
          d_scan = ev.asd(fitted_aligned, triangles, healthy.mesh);
          a_scan = ev.asd(fitted_aligned, triangles, healthy.mesh, &model_affected_mask, &healthy_mask);
        }
      }
      input_d.values.push_back(d_input);
      input_a.values.push_back(a_input);
      if (t.ok) {
        template_d.values.push_back(d_template);
        template_a.values.push_back(a_template);
        input_accepted_d.values.push_back(d_input);
        input_accepted_a.values.push_back(a_input);
      }
      if (std::isfinite(d_scan)) scan_d.values.push_back(d_scan);
      if (std::isfinite(a_scan)) scan_a.values.push_back(a_scan);
      std::printf("%s %u (side %+d, severity %.2f): ASD to the healthy skull: input %.2f mm, "
                  "template from measurements %.2f mm, ROI scan fit %s%s\n",
                  ssm::cranio::pathology_name(pathology), k, sick.parameters.side,
                  sick.parameters.severity, d_input, d_template,
                  std::isfinite(d_scan) ? (json_number(d_scan) + " mm").c_str() : "n/a",
                  scan_detail.c_str());
      if (!t.ok) {
        std::printf("%s %u: the template from measurements was refused: %s\n",
                    ssm::cranio::pathology_name(pathology), k, t.error.c_str());
      }
      std::printf("%s %u: in the deformed regions (%s): input %.2f mm, template from measurements "
                  "%.2f mm, ROI scan fit %s\n",
                  ssm::cranio::pathology_name(pathology), k, affected_list.c_str(), a_input, a_template,
                  std::isfinite(a_scan) ? (json_number(a_scan) + " mm").c_str() : "n/a");
    }
    const size_t refused = per_pathology - template_d.values.size();
    auto mean_or_nan = [](const Stats& stats) { return stats.values.empty() ? NAN : stats.mean(); };
    std::string refused_note;
    if (refused > 0) {
      refused_note = " (template refused for " + std::to_string(refused) + "; over the other " +
                     std::to_string(template_d.values.size()) + " the input is " +
                     json_number(mean_or_nan(input_accepted_d)) + " / " +
                     json_number(mean_or_nan(input_accepted_a)) + " mm)";
    }
    std::printf("%s summary (%u variants): ASD input %.2f, template %.2f, ROI scan fit %s mm; "
                "deformed regions (%s): input %.2f, template %.2f, ROI scan fit %s mm%s\n",
                ssm::cranio::pathology_name(pathology), per_pathology, input_d.mean(),
                mean_or_nan(template_d),
                scan_d.values.empty() ? "n/a" : json_number(scan_d.mean()).c_str(), affected_list.c_str(),
                input_a.mean(), mean_or_nan(template_a),
                scan_a.values.empty() ? "n/a" : json_number(scan_a.mean()).c_str(), refused_note.c_str());
    pathology_json += std::string(first ? "\n    " : ",\n    ") + "{\"pathology\": " +
                      json_string(ssm::cranio::pathology_name(pathology)) +
                      ", \"variants\": " + std::to_string(per_pathology) +
                      ", \"asd_input_mm\": " + json_number(input_d.mean()) +
                      ", \"templates_refused\": " + std::to_string(refused) +
                      ", \"asd_input_where_template_mm\": " + json_number(mean_or_nan(input_accepted_d)) +
                      ", \"asd_template_mm\": " + json_number(mean_or_nan(template_d)) +
                      ", \"asd_scan_fit_mm\": " + json_number(scan_d.values.empty() ? NAN : scan_d.mean()) +
                      ", \"deformed_regions\": " + json_string(affected_list.c_str()) +
                      ", \"deformed_asd_input_mm\": " + json_number(input_a.mean()) +
                      ", \"deformed_asd_input_where_template_mm\": " + json_number(mean_or_nan(input_accepted_a)) +
                      ", \"deformed_asd_template_mm\": " + json_number(mean_or_nan(template_a)) +
                      ", \"deformed_asd_scan_fit_mm\": " + json_number(scan_a.values.empty() ? NAN : scan_a.mean()) + "}";
    first = false;
  }

  if (report_path != nullptr) {
    std::string json = "{\n  \"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
                       ",\n  \"model\": " + json_string(model_path) +
                       ",\n  \"held_out\": {\"count\": " + std::to_string(held_out) +
                       ", \"asd_template_mean_mm\": " + json_number(template_asd.mean()) +
                       ", \"asd_template_sd_mm\": " + json_number(template_asd.sd()) +
                       ", \"asd_mean_shape_mean_mm\": " + json_number(mean_asd.mean()) +
                       ", \"asd_mean_shape_sd_mm\": " + json_number(mean_asd.sd()) +
                       ", \"max_residual_mm\": " + json_number(worst_residual.max()) +
                       ", \"skulls\": [" + held_json + "]},\n  \"pathologies\": [" + pathology_json +
                       "]\n}\n";
    if (ssm::write_file_atomically(report_path, json, ev.diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit evaluate-model: %s: %s\n", report_path, ev.diag.message());
      return kExitDataError;
    }
  }
  return kExitOk;
}

}  // namespace ssmkit
