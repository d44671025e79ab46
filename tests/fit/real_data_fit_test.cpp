// The scan fit on real anatomy in arbitrary poses: the shipped cranial model fitted to the bone
// surface of a real skull CT (libcgal-demo's data/images/skull_2.9.inr, 64^3 voxels of ~3.9 mm,
// isosurface at 2.9 - the level the file's name gives) and to a real head surface
// (data/meshes/head.off), each in random rigid poses including upside down. Real anatomy has no
// ground truth, so the oracle is invariance: every pose, mapped back, gives the same fitted
// shape (< 0.5 mm mean vertex distance between any two), converged, with a plausible Mahalanobis
// distance and >= 90 % of the model within 2 mm of the target. Both are adults and the shipped
// model is an infant neurocranium: unconstrained, its best fit lies beyond the plausibility
// bound (refused), so these fits use the documented `constrain` policy (the prior raised until
// the shape lies within the bound, verdict kConstrained) - the plausible Mahalanobis distance
// is then that bound, and the criteria are checked on the constrained fit. A generated skull (the
// population generator's healthy instance) rotated up to 180 degrees and moved up to 150 mm
// lands at the unrotated fit's quality (model -> target mean within 5 % + 0.01 mm of it, a
// plausible shape); the vertex distance to the unrotated fit is printed.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "fit/surface_fitter.h"
#include "image/image.h"
#include "image/isosurface.h"
#include "mesh/mesh_io.h"
#include "mesh/mesh_test_support.h"
#include "model/model_file.h"
#include "population/population.h"
#include "support/sanitized.h"

namespace ssm::fit {
namespace {

using ssm::test::kSanitized;

// A file of libcgal-demo's data extracted once into the build tree (like test::cgal_mesh).
std::string cgal_file(const std::string& relative) {
  const std::filesystem::path root =
      std::filesystem::path(SSM_BINARY_DIR) / "test_data" / "cgal-real-fit";
  const std::filesystem::path file = root / relative;
  if (std::filesystem::exists(file)) return file.string();
  if (!std::filesystem::exists(test::kCgalDataTarball)) {
    ADD_FAILURE() << test::kCgalDataTarball << " is missing: install libcgal-demo (scripts/setup)";
    return file.string();
  }
  const std::filesystem::path staging = root.string() + ".tmp." + std::to_string(::getpid());
  std::filesystem::remove_all(staging);
  std::filesystem::create_directories(staging);
  const std::string command = std::string("tar -xzf ") + test::kCgalDataTarball + " -C '" +
                              staging.string() + "' data/images/skull_2.9.inr data/meshes/head.off";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  std::filesystem::create_directories(root.parent_path());
  std::error_code ignored;
  std::filesystem::rename(staging, root, ignored);
  std::filesystem::remove_all(staging, ignored);
  EXPECT_TRUE(std::filesystem::exists(file)) << file;
  return file.string();
}

struct DefaultModel {
  std::vector<std::byte> bytes;
  model::ModelView view;
  DefaultModel() {
    const std::string text =
        test::read_bytes(std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm");
    bytes.resize(text.size());
    std::memcpy(bytes.data(), text.data(), text.size());
    Diagnostics diag;
    EXPECT_EQ(model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
  }
};

const DefaultModel& default_model() {
  static const DefaultModel model;
  return model;
}

struct Mesh {
  std::vector<float> positions;
  std::vector<uint32_t> triangles;
};

Mesh skull_surface() {
  Image image;
  Diagnostics diag;
  EXPECT_EQ(read_inrimage(cgal_file("data/images/skull_2.9.inr").c_str(), &image, diag),
            Status::kOk)
      << diag.message();
  Isosurface surface;
  EXPECT_EQ(extract_isosurface(image, 2.9, 0, &surface, diag), Status::kOk) << diag.message();
  return {surface.positions, surface.triangles};
}

Mesh head_surface() {
  TriangleMesh mesh;
  Diagnostics diag;
  EXPECT_EQ(read_mesh(cgal_file("data/meshes/head.off").c_str(), &mesh, diag), Status::kOk)
      << diag.message();
  return {mesh.positions, mesh.triangles};
}

Mesh generated_skull() {
  cranio::PopulationOptions options;
  options.seed = 11;
  cranio::InstanceParameters parameters;
  cranio::Instance instance;
  Diagnostics diag;
  EXPECT_EQ(cranio::sample_instance_parameters(options, 7, &parameters, diag), Status::kOk);
  EXPECT_EQ(cranio::generate_instance(options, parameters, &instance, diag), Status::kOk)
      << diag.message();
  return {instance.mesh.positions, instance.mesh.triangles};
}

struct Pose {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
};

// Pose 0 is upside down (180 degrees about the first axis), the others uniformly random
// rotations and translations up to `max_shift` (in the target's units) per axis.
std::vector<Pose> random_poses(int count, double max_shift, uint32_t seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> shift(-max_shift, max_shift);
  std::vector<Pose> out;
  out.push_back({Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix(),
                 Eigen::Vector3d(shift(random), shift(random), shift(random))});
  while (static_cast<int>(out.size()) < count) {
    Eigen::Quaterniond q(normal(random), normal(random), normal(random), normal(random));
    q.normalize();
    out.push_back(
        {q.toRotationMatrix(), Eigen::Vector3d(shift(random), shift(random), shift(random))});
  }
  return out;
}

std::vector<float> posed(const std::vector<float>& points, const Pose& pose) {
  std::vector<float> out(points.size());
  for (size_t i = 0; i < points.size(); i += 3) {
    const Eigen::Vector3d p =
        pose.rotation * Eigen::Vector3d(points[i], points[i + 1], points[i + 2]) + pose.translation;
    for (int c = 0; c < 3; ++c) out[i + c] = static_cast<float>(p[c]);
  }
  return out;
}

struct Fitted {
  Status status = Status::kInternal;
  std::string message;
  SurfaceFitResult result;
  std::vector<double> vertices;  // mapped back into the unposed target frame
};

Fitted fit(const Mesh& target, const Pose& pose, const SurfaceFitterOptions& options = {}) {
  const model::ModelView& view = default_model().view;
  const auto n = static_cast<uint32_t>(target.positions.size() / 3);
  const auto t = static_cast<uint32_t>(target.triangles.size() / 3);
  std::vector<std::byte> memory(SurfaceFitter::workspace_bytes(view, n, t));
  Arena arena(memory.data(), memory.size());
  SurfaceFitter fitter;
  Diagnostics diag;
  Fitted out;
  EXPECT_EQ(fitter.init(view, n, t, arena, diag), Status::kOk) << diag.message();
  std::vector<float> weights(view.mode_count), vertices(3 * size_t{view.point_count});
  const std::vector<float> points = posed(target.positions, pose);
  out.status =
      fitter.fit(points, target.triangles, {}, options, weights, vertices, &out.result, diag);
  out.message = diag.message();
  out.vertices.resize(vertices.size());
  for (size_t i = 0; i < vertices.size(); i += 3) {
    const Eigen::Vector3d p =
        pose.rotation.transpose() *
        (Eigen::Vector3d(vertices[i], vertices[i + 1], vertices[i + 2]) - pose.translation);
    for (int c = 0; c < 3; ++c) out.vertices[i + c] = p[c];
  }
  return out;
}

// Mean distance of corresponding vertices (the same model vertex) of two fits, in mm.
double mean_vertex_distance(const Fitted& a, const Fitted& b, double units_mm) {
  double sum = 0;
  for (size_t i = 0; i < a.vertices.size(); i += 3) {
    sum += std::sqrt(std::pow(a.vertices[i] - b.vertices[i], 2) +
                     std::pow(a.vertices[i + 1] - b.vertices[i + 1], 2) +
                     std::pow(a.vertices[i + 2] - b.vertices[i + 2], 2));
  }
  return units_mm * sum / static_cast<double>(a.vertices.size() / 3);
}

// Fits `target` in `count` random poses; checks every criterion and prints the numbers.
void expect_pose_invariant(const char* name, const Mesh& target, int count, double max_shift) {
  const std::vector<Pose> poses = random_poses(count, max_shift, 2026);
  std::vector<Fitted> fits;
  double worst_mahalanobis = 0, worst_beyond_2mm = 0;
  SurfaceFitterOptions options;
  options.mahalanobis_policy = MahalanobisPolicy::kConstrain;  // adult anatomy: see the top
  for (size_t p = 0; p < poses.size(); ++p) {
    fits.push_back(fit(target, poses[p], options));
    const Fitted& f = fits.back();
    const SurfaceFitResult& r = f.result;
    std::printf(
        "%s pose %zu: %s, %u iterations, Mahalanobis %.2f (%u constrain steps), scale %.3f, units "
        "%g mm, "
        "model->target mean %.3f mm, beyond 2 mm %.1f %%, target used %.1f %% (roi %u, "
        "boundary %u, beyond %.2f mm %u, normals %u), start %u\n",
        name, p, f.status == Status::kOk ? "converged" : f.message.c_str(), r.iterations,
        r.mahalanobis, r.constrain_steps, r.transform.scale * r.target_units_mm, r.target_units_mm,
        r.model_to_target.mean, 100 * r.model_to_target.fraction_above[0],
        100 * r.target_used_fraction, r.target_outside_roi, r.target_on_model_boundary,
        r.robust_bound_mm, r.target_beyond_bound, r.target_normal_mismatch, r.alignment_chosen);
    EXPECT_EQ(f.status, Status::kOk) << name << " pose " << p << ": " << f.message;
    EXPECT_TRUE(r.converged) << name << " pose " << p;
    EXPECT_NE(r.verdict, FitVerdict::kImplausible) << name << " pose " << p;
    EXPECT_LE(r.mahalanobis, r.max_mahalanobis) << name << " pose " << p;
    EXPECT_LE(r.model_to_target.fraction_above[0], 0.10) << name << " pose " << p;
    worst_mahalanobis = std::max(worst_mahalanobis, r.mahalanobis);
    worst_beyond_2mm = std::max(worst_beyond_2mm, r.model_to_target.fraction_above[0]);
  }
  double worst = 0;
  for (size_t a = 0; a < fits.size(); ++a) {
    for (size_t b = a + 1; b < fits.size(); ++b) {
      const double distance =
          mean_vertex_distance(fits[a], fits[b], fits[a].result.target_units_mm);
      worst = std::max(worst, distance);
      EXPECT_LT(distance, 0.5) << name << " poses " << a << " and " << b;
    }
  }
  std::printf(
      "%s: %zu poses, worst pairwise mean vertex distance %.3f mm, worst Mahalanobis "
      "%.2f, worst fraction of the model beyond 2 mm %.1f %%\n",
      name, fits.size(), worst, worst_mahalanobis, 100 * worst_beyond_2mm);
}

constexpr int kPoses = kSanitized ? 3 : 20;

TEST(RealDataFit, SkullCtBoneSurfaceInTwentyPoses) {
  const Mesh skull = skull_surface();
  ASSERT_GT(skull.triangles.size(), 3000u);
  expect_pose_invariant("skull CT", skull, kPoses, 150.0);
}

TEST(RealDataFit, HeadSurfaceInTwentyPoses) {
  const Mesh head = head_surface();
  ASSERT_GT(head.triangles.size(), 3000u);
  // head.off is in centimetres (about 15 units wide): the fit detects that; shifts in its units.
  expect_pose_invariant("head.off", head, kPoses, 15.0);
}

// A generated skull (seed 11, healthy instance 7) rotated up to 180 degrees and moved up to
// 150 mm lands at the unrotated fit's quality (model -> target mean within 5 % + 0.01 mm, a
// plausible shape); the vertex distance to the unrotated fit is printed, not bounded.
TEST(RealDataFit, GeneratedSkullInRandomPosesMatchesItsUnrotatedFit) {
  const Mesh skull = generated_skull();
  const Pose identity{Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()};
  const Fitted reference = fit(skull, identity);
  ASSERT_EQ(reference.status, Status::kOk) << reference.message;
  const std::vector<Pose> poses = random_poses(kSanitized ? 2 : 6, 150.0, 7);
  for (size_t p = 0; p < poses.size(); ++p) {
    const Fitted f = fit(skull, poses[p]);
    const double distance = mean_vertex_distance(f, reference, 1.0);
    std::printf(
        "generated skull pose %zu: Mahalanobis %.2f (unrotated %.2f), model->target "
        "mean %.3f mm (unrotated %.3f), %.3f mm from the unrotated fit\n",
        p, f.result.mahalanobis, reference.result.mahalanobis, f.result.model_to_target.mean,
        reference.result.model_to_target.mean, distance);
    EXPECT_EQ(f.status, Status::kOk) << f.message;
    EXPECT_LE(f.result.mahalanobis, f.result.max_mahalanobis) << "pose " << p;
    EXPECT_LT(f.result.model_to_target.mean, reference.result.model_to_target.mean * 1.05 + 0.01)
        << "pose " << p;
  }
}

}  // namespace
}  // namespace ssm::fit
