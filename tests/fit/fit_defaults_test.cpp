// The scan fit's defaults on the generator's pathologies, and its plausibility bound: the prior
// noise a user gets without asking (the model's own, fit/fit_prior.h) converges and keeps the
// ROI fits of the pathological skulls within the template's 5 SD (1 mm - the old default -
// stalled or over-fitted them at 8-12 SD); a shape beyond the bound is refused with its
// distance, or constrained to it and flagged; and the skin fit places the bone the soft tissue
// inside a skin scan with a face and ears.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "fit/fit_prior.h"
#include "fit/head_model.h"
#include "fit/surface_fit.h"
#include "mesh/mesh_test_support.h"
#include "model/model_file.h"
#include "population/population.h"
#include "query/query_device.h"
#include "query/surface_distance.h"
#include "query/triangle_scene.h"
#include "support/analytic_meshes.h"
#include "support/sanitized.h"

namespace ssm::fit {
namespace {

struct DefaultModel {
  std::vector<std::byte> bytes;
  model::ModelView view;
};

const DefaultModel& default_model() {
  static const DefaultModel model = [] {
    DefaultModel out;
    Diagnostics diag;
    const std::string path = std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";
    EXPECT_EQ(model::read_file_bytes(path.c_str(), &out.bytes, diag), Status::kOk) << path;
    EXPECT_EQ(model::open_model_view(out.bytes, &out.view, diag), Status::kOk) << diag.message();
    return out;
  }();
  return model;
}

// Instance `healthy` of `ssmkit population --seed 7` (any --count above it), or its
// pathological variant `variant` of `pathology` (the generator pairs variant k of pathology p
// with healthy instance (2 (p - 1) + k) mod count: --count 10 gives the ids below).
cranio::Instance instance(uint32_t healthy, cranio::Pathology pathology, uint32_t variant) {
  cranio::PopulationOptions options;
  options.seed = 7;
  Diagnostics diag;
  cranio::InstanceParameters parameters, sick;
  EXPECT_EQ(cranio::sample_instance_parameters(options, healthy, &parameters, diag), Status::kOk);
  if (pathology != cranio::Pathology::kNone) {
    EXPECT_EQ(cranio::pathological_parameters(options, parameters, pathology, variant, &sick, diag),
              Status::kOk);
    parameters = sick;
  }
  cranio::Instance out;
  EXPECT_EQ(cranio::generate_instance(options, parameters, &out, diag), Status::kOk)
      << diag.message();
  return out;
}

std::vector<uint8_t> roi_of(const model::ModelView& view, std::vector<std::string> names) {
  std::vector<uint8_t> roi(view.point_count, 0);
  for (const std::string& name : names) {
    bool found = false;
    for (size_t r = 0; r < view.regions.size(); ++r) {
      if (view.string(view.regions[r].name_offset, view.regions[r].name_length) == name) {
        for (uint32_t v : view.region(r)) roi[v] = 1;
        found = true;
      }
    }
    EXPECT_TRUE(found) << name;
  }
  return roi;
}

double asd(std::span<const float> a_positions, std::span<const uint32_t> a_triangles,
           const TriangleMesh& b) {
  Diagnostics diag;
  query::QueryDevice device;
  EXPECT_EQ(device.create(0, diag), Status::kOk);
  const query::SceneOptions options;
  const auto va = static_cast<uint32_t>(a_positions.size() / 3);
  const auto vb = static_cast<uint32_t>(b.vertex_count());
  const auto ta = static_cast<uint32_t>(a_triangles.size() / 3);
  const auto tb = static_cast<uint32_t>(b.face_count());
  std::vector<std::byte> memory(
      query::TriangleScene::arena_bytes_required(va, ta, device.thread_count(), options) +
      query::TriangleScene::arena_bytes_required(vb, tb, device.thread_count(), options) +
      query::surface_distance_scratch_bytes(va, vb));
  Arena arena(memory.data(), memory.size());
  query::TriangleScene scene_a, scene_b;
  EXPECT_EQ(
      scene_a.build(device, a_positions.data(), va, a_triangles.data(), ta, options, arena, diag),
      Status::kOk);
  EXPECT_EQ(
      scene_b.build(device, b.positions.data(), vb, b.triangles.data(), tb, options, arena, diag),
      Status::kOk);
  query::SurfaceDistanceReport report;
  EXPECT_EQ(query::surface_distance(scene_a, scene_b, {}, arena, &report, diag), Status::kOk);
  return report.average_symmetric;
}

TEST(FitPrior, ModelNoiseIsTheMeanDiscardedVariance) {
  model::ModelView view;
  const float variances[3] = {400.0f, 100.0f, 25.0f};
  view.variances = variances;
  view.mode_count = 3;
  view.training_shape_count = 20;          // 19 directions, 3 kept, 16 discarded
  view.total_variance = 525.0 + 16 * 4.0;  // discarded: 16 directions of variance 4
  EXPECT_NEAR(model_noise_sd_mm(view), 2.0, 1e-12);
  view.total_variance = 525.0;  // nothing discarded
  EXPECT_EQ(model_noise_sd_mm(view), kFallbackNoiseSdMm);
  view.total_variance = 525.0 + 64;
  view.training_shape_count = 4;  // every direction kept
  EXPECT_EQ(model_noise_sd_mm(view), kFallbackNoiseSdMm);
  view.training_shape_count = 0;  // unknown
  EXPECT_EQ(model_noise_sd_mm(view), kFallbackNoiseSdMm);
  const double shipped = model_noise_sd_mm(default_model().view);
  EXPECT_GT(shipped, 7.0);
  EXPECT_LT(shipped, 7.4);
}

TEST(FitPrior, DefaultBoundIsTheChiQuantileOrFive) {
  // chi-square 99.9 % quantiles (tables): 5 dof 20.515, 15 dof 37.697, 30 dof 59.703.
  EXPECT_EQ(default_max_mahalanobis(5), 5.0);
  EXPECT_NEAR(default_max_mahalanobis(15), std::sqrt(37.697), 0.02);
  EXPECT_NEAR(default_max_mahalanobis(30), std::sqrt(59.703), 0.02);
  EXPECT_EQ(default_max_mahalanobis(0), kDefaultMaxMahalanobis);
}

struct Case {
  const char* name;
  uint32_t healthy;
  cranio::Pathology pathology;
  uint32_t variant;
  std::vector<std::string> roi;
};

// The ROI fits of `ssmkit population --count 10 --seed 7 --pathologies` with the regions the
// pathology leaves unaffected (tools/ssmkit/evaluate_command.cpp): at noise 1 mm the anterior
// plagiocephaly 00 ran out of iterations and the others ended at 4.3-9.3 SD.
TEST(FitDefaults, PathologyRoiFitsConvergeWithinTheTemplateBound) {
  using P = cranio::Pathology;
  std::vector<Case> cases = {
      {"anterior_plagiocephaly_00_of_0006",
       6,
       P::kAnteriorPlagiocephaly,
       0,
       {"left_upper", "right_upper"}},
      {"anterior_plagiocephaly_01_of_0007",
       7,
       P::kAnteriorPlagiocephaly,
       1,
       {"left_upper", "right_upper"}},
      {"trigonocephaly_00_of_0002", 2, P::kTrigonocephaly, 0, {"left_upper", "right_upper"}},
      {"trigonocephaly_01_of_0003", 3, P::kTrigonocephaly, 1, {"left_upper", "right_upper"}},
      {"posterior_plagiocephaly_00_of_0008",
       8,
       P::kPosteriorPlagiocephaly,
       0,
       {"left_orbital", "right_orbital"}},
      {"posterior_plagiocephaly_01_of_0009",
       9,
       P::kPosteriorPlagiocephaly,
       1,
       {"left_orbital", "right_orbital"}},
  };
  if (test::kSanitized) cases.resize(2);
  const model::ModelView& view = default_model().view;
  for (const Case& c : cases) {
    const cranio::Instance skull = instance(c.healthy, c.pathology, c.variant);
    SurfaceFitOptions options;
    options.roi = roi_of(view, c.roi);
    std::vector<float> weights, fitted;
    SurfaceFitReport report;
    Diagnostics diag;
    EXPECT_EQ(fit_surface(view, skull.mesh.view(), options, &weights, &fitted, &report, diag),
              Status::kOk)
        << c.name << ": " << diag.message();
    EXPECT_TRUE(report.converged) << c.name;
    EXPECT_EQ(report.verdict, FitVerdict::kPlausible) << c.name;
    EXPECT_LT(report.mahalanobis, kDefaultMaxMahalanobis) << c.name;
    EXPECT_LT(report.distance.a_to_b.mean, 0.5) << c.name;
    std::printf("%-36s %2u iterations, %.2f SD (noise %.2f mm), ROI mean %.3f mm\n", c.name,
                report.iterations, report.mahalanobis, report.noise_sd_mm,
                report.distance.a_to_b.mean);
  }
}

// trigonocephaly_01_of_0003 fitted whole (no ROI): its pathology is no healthy shape.
TEST(FitDefaults, BeyondTheBoundAShapeIsRefusedOrConstrained) {
  const model::ModelView& view = default_model().view;
  const cranio::Instance skull = instance(3, cranio::Pathology::kTrigonocephaly, 1);
  const double bound = default_max_mahalanobis(view.mode_count);
  std::vector<float> weights, fitted;
  SurfaceFitReport report;
  Diagnostics diag;
  SurfaceFitOptions options;
  EXPECT_EQ(fit_surface(view, skull.mesh.view(), options, &weights, &fitted, &report, diag),
            Status::kImplausible);
  EXPECT_NE(std::string(diag.message()).find("beyond max_mahalanobis"), std::string::npos)
      << diag.message();
  EXPECT_EQ(report.verdict, FitVerdict::kImplausible);
  EXPECT_GT(report.mahalanobis, bound);
  EXPECT_EQ(report.max_mahalanobis, bound);
  EXPECT_TRUE(weights.empty());
  EXPECT_TRUE(fitted.empty());
  const double refused_distance = report.mahalanobis;

  options.mahalanobis_policy = MahalanobisPolicy::kConstrain;
  ASSERT_EQ(fit_surface(view, skull.mesh.view(), options, &weights, &fitted, &report, diag),
            Status::kOk)
      << diag.message();
  EXPECT_EQ(report.verdict, FitVerdict::kConstrained);
  EXPECT_LE(report.mahalanobis, bound);
  EXPECT_GT(report.constrain_steps, 0u);
  EXPECT_NEAR(report.noise_sd_mm,
              model_noise_sd_mm(view) * std::pow(std::sqrt(2.0), report.constrain_steps), 1e-9);
  std::printf(
      "refused at %.2f SD; constrained to %.2f SD (bound %.2f) at noise %.2f mm after %u "
      "steps\n",
      refused_distance, report.mahalanobis, bound, report.noise_sd_mm, report.constrain_steps);

  // An explicit bound above the refused distance lets the same fit through as plausible.
  options.mahalanobis_policy = MahalanobisPolicy::kRefuse;
  options.max_mahalanobis = refused_distance + 0.5;
  EXPECT_EQ(fit_surface(view, skull.mesh.view(), options, &weights, &fitted, &report, diag),
            Status::kOk)
      << diag.message();
  EXPECT_EQ(report.verdict, FitVerdict::kPlausible);
}

Eigen::Vector3d landmark(const cranio::Instance& skull, const char* name) {
  for (const cranio::Landmark& l : skull.landmarks) {
    if (l.name == name) return Eigen::Vector3d(l.position.x, l.position.y, l.position.z);
  }
  ADD_FAILURE() << "no landmark " << name;
  return Eigen::Vector3d::Zero();
}

// Appends an ellipsoid (centre, semi-axes along the head frame's axes) to `mesh`.
void add_ellipsoid(const Eigen::Matrix3d& frame, const Eigen::Vector3d& centre,
                   const Eigen::Vector3d& radii, TriangleMesh* mesh) {
  const test::SimpleMesh sphere = test::icosphere(3, 1.0);
  const auto base = static_cast<uint32_t>(mesh->positions.size() / 3);
  for (uint32_t v = 0; v < sphere.vertex_count(); ++v) {
    const Eigen::Vector3d u(sphere.positions[3 * v], sphere.positions[3 * v + 1],
                            sphere.positions[3 * v + 2]);
    const Eigen::Vector3d x = centre + frame * radii.cwiseProduct(u);
    for (int c = 0; c < 3; ++c) mesh->positions.push_back(static_cast<float>(x[c]));
  }
  for (uint32_t i : sphere.triangles) mesh->triangles.push_back(base + i);
}

// A skin scan of a generated head: the bone (healthy_0004 of seed 7) moved out along its
// normals by a soft tissue of 3 mm +- 0.6 mm varying smoothly over the head and 0.2 mm scanner
// noise; with_anatomy adds a face and two ears as extra surfaces. --skin assumes the table's
// 3 mm everywhere.
struct SkinScan {
  cranio::Instance bone;
  TriangleMesh skin;
};

SkinScan skin_scan(bool with_anatomy) {
  SkinScan out;
  out.bone = instance(4, cranio::Pathology::kNone, 0);
  const cranio::Instance& bone = out.bone;
  const size_t n = bone.mesh.vertex_count();
  std::vector<Eigen::Vector3d> normals(n, Eigen::Vector3d::Zero());
  auto point = [&](uint32_t v) {
    return Eigen::Vector3d(bone.mesh.positions[3 * v], bone.mesh.positions[3 * v + 1],
                           bone.mesh.positions[3 * v + 2]);
  };
  double volume = 0;
  for (size_t t = 0; t < bone.mesh.face_count(); ++t) {
    const uint32_t* c = &bone.mesh.triangles[3 * t];
    const Eigen::Vector3d area = (point(c[1]) - point(c[0])).cross(point(c[2]) - point(c[0]));
    for (int k = 0; k < 3; ++k) normals[c[k]] += area;
    volume += point(c[0]).dot(point(c[1]).cross(point(c[2])));
  }
  const double outwards = volume > 0 ? 1.0 : -1.0;
  std::mt19937 random(17);
  std::normal_distribution<double> noise(0.0, 0.2);
  out.skin = bone.mesh;
  for (uint32_t v = 0; v < n; ++v) {
    const double* u = &bone.canonical[3 * size_t{v}];  // the vertex's unit direction
    const double thickness = 3.0 + 0.6 * std::sin(2.0 * u[0] + 1.0) * std::cos(3.0 * u[1]);
    const Eigen::Vector3d x =
        point(v) + (outwards * thickness + noise(random)) * normals[v].normalized();
    for (int c = 0; c < 3; ++c) out.skin.positions[3 * size_t{v} + c] = static_cast<float>(x[c]);
  }
  if (with_anatomy) {
    // The head frame from the landmarks: x forward, y left, z up.
    const Eigen::Vector3d left_ear = landmark(bone, "porion_left");
    const Eigen::Vector3d right_ear = landmark(bone, "porion_right");
    const Eigen::Vector3d nasion = landmark(bone, "nasion");
    const Eigen::Vector3d mid = 0.5 * (left_ear + right_ear);
    const Eigen::Vector3d y = (left_ear - right_ear).normalized();
    const Eigen::Vector3d x = ((nasion - mid) - (nasion - mid).dot(y) * y).normalized();
    Eigen::Matrix3d frame;
    frame << x, y, x.cross(y);
    const Eigen::Vector3d z = frame.col(2);
    add_ellipsoid(frame, nasion + 5 * x - 40 * z, Eigen::Vector3d(25, 40, 42), &out.skin);
    add_ellipsoid(frame, left_ear + 10 * y + 5 * z, Eigen::Vector3d(12, 6, 28), &out.skin);
    add_ellipsoid(frame, right_ear - 10 * y + 5 * z, Eigen::Vector3d(12, 6, 28), &out.skin);
  }
  return out;
}

// The bone template of a skin fit against the true bone (mean symmetric surface distance),
// with and without --skin.
void fit_skin(const SkinScan& scan, double* with_skin, double* without) {
  const model::ModelView& view = default_model().view;
  std::vector<float> weights, fitted;
  SurfaceFitReport report;
  Diagnostics diag;
  SurfaceFitOptions options;
  options.skin = true;
  EXPECT_EQ(fit_surface(view, scan.skin.view(), options, &weights, &fitted, &report, diag),
            Status::kOk)
      << diag.message();
  *with_skin = fitted.empty() ? INFINITY : asd(fitted, view.triangles, scan.bone.mesh);
  options.skin = false;
  EXPECT_EQ(fit_surface(view, scan.skin.view(), options, &weights, &fitted, &report, diag),
            Status::kOk)
      << diag.message();
  *without = fitted.empty() ? INFINITY : asd(fitted, view.triangles, scan.bone.mesh);
}

TEST(FitSkin, TheBoneTemplateLiesUnderASkinScan) {
  double with_skin = 0, without = 0;
  fit_skin(skin_scan(false), &with_skin, &without);
  std::printf(
      "skin scan: bone template %.3f mm mean symmetric distance from the true bone with "
      "--skin, %.3f mm without\n",
      with_skin, without);
  EXPECT_LT(with_skin, 1.0);
  EXPECT_GT(without, 2.0);
}

// The same with a face and ears: the extra surfaces pulled the model while every target point
// counted in the target -> model term (not converged, 2.7 mm from the true bone); the robust
// pairs (points nearest the model's rim, beyond the robust bound or facing away pull nothing)
// leave them out.
TEST(FitSkin, TheBoneTemplateLiesUnderASkinScanWithFaceAndEars) {
  double with_skin = 0, without = 0;
  fit_skin(skin_scan(true), &with_skin, &without);
  std::printf(
      "skin scan with face and ears: bone template %.3f mm mean symmetric distance from "
      "the true bone with --skin\n",
      with_skin);
  EXPECT_LT(with_skin, 1.0);
}

}  // namespace
}  // namespace ssm::fit
