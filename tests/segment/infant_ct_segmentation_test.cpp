// Model-based segmentation (Alg. 5.1) of simulated infant head CTs with the default infant
// model and the bone rule (segment/bone_displacement.h), against the known truth: each CT is
// made from a held-out skull of the model's own generator (population.h; indices past the
// training set; three healthy, a sagittal and a metopic synostosis), so its surface is the
// exact answer. The CT (xray_study/skull_volume.h): the skull's bone shell of 3 mm at 1000 HU
// inside its outer surface, soft tissue at 40 HU all around it (brain and scalp), partial
// volume, 1.5 mm voxels, plus seeded Gaussian noise of SD 30 HU. The start: the model's mean
// placed by the similarity from its four base landmarks (porions, nasion, occiput) to the
// skull's. The error: the symmetric surface distance (area-weighted mean, median, max) between
// the segmentation and the skull's surface.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "model/model_file.h"
#include "population/population.h"
#include "query/query_device.h"
#include "segment/bone_displacement.h"
#include "segment/model_segmentation.h"
#include "support/sanitized.h"
#include "xray_study/projection_study.h"
#include "xray_study/skull_volume.h"

namespace ssm {
namespace {

using Base = Eigen::Matrix<double, 3, 4>;
constexpr const char* kBase[4] = {"porion_left", "porion_right", "nasion", "occiput"};
constexpr double kBoneHu = 1000, kSoftHu = 40, kNoiseHu = 30;

struct Case {
  xray::SurfaceError start, pose, segmented;
  double moved = 0;  // fraction of vertices with a crossing in the last iteration
};

// The cases, once for the tests below.
const std::vector<Case>& cases() {
  static const std::vector<Case> result = [] {
    std::vector<Case> out;
    Diagnostics diag;
    std::vector<std::byte> bytes;
    model::ModelView view;
    const std::string path = std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";
    EXPECT_EQ(model::read_file_bytes(path, &bytes, diag), Status::kOk) << diag.message();
    EXPECT_EQ(model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
    cranio::PopulationOptions population;
    uint32_t trained = 0;
    const std::string_view seed = view.metadata_value("population_seed");
    const std::string_view count = view.metadata_value("population_count");
    std::from_chars(seed.data(), seed.data() + seed.size(), population.seed);
    std::from_chars(count.data(), count.data() + count.size(), trained);
    EXPECT_GT(trained, 0u);
    Base mean_base;
    const std::vector<float> mean(view.mean.begin(), view.mean.end());
    for (int k = 0; k < 4; ++k) {
      const uint32_t index = view.find_landmark(kBase[k]);
      EXPECT_NE(index, model::ModelView::kNotFound) << kBase[k];
      double p[3];
      view.landmark_position(index, mean, p);
      mean_base.col(k) = Eigen::Vector3d(p[0], p[1], p[2]);
    }
    query::QueryDevice device;
    EXPECT_EQ(device.create(2, diag), Status::kOk) << diag.message();
    // three healthy skulls, then a sagittal and a metopic synostosis of two more
    const cranio::Pathology kinds[] = {cranio::Pathology::kNone, cranio::Pathology::kNone,
                                       cranio::Pathology::kNone, cranio::Pathology::kScaphocephaly,
                                       cranio::Pathology::kTrigonocephaly};
    const uint32_t case_count = test::kSanitized ? 1 : 5;
    for (uint32_t c = 0; c < case_count; ++c) {
      cranio::InstanceParameters healthy, parameters;
      cranio::Instance skull;
      EXPECT_EQ(cranio::sample_instance_parameters(population, trained + c, &healthy, diag),
                Status::kOk)
          << diag.message();
      parameters = healthy;
      if (kinds[c] != cranio::Pathology::kNone) {
        EXPECT_EQ(
            cranio::pathological_parameters(population, healthy, kinds[c], 0, &parameters, diag),
            Status::kOk)
            << diag.message();
      }
      EXPECT_EQ(cranio::generate_instance(population, parameters, &skull, diag), Status::kOk)
          << diag.message();
      Base skull_base;
      for (int k = 0; k < 4; ++k) {
        for (const auto& l : skull.landmarks) {
          if (l.name == kBase[k]) {
            skull_base.col(k) = Eigen::Vector3d(l.position.x, l.position.y, l.position.z);
          }
        }
      }
      // the simulated CT
      xray::SkullVolumeOptions volume_options;
      volume_options.spacing = 1.5;
      volume_options.bone_hu = kBoneHu;
      volume_options.air_hu = kSoftHu;
      xray::SkullVolume volume;
      EXPECT_EQ(xray::skull_volume(skull.mesh.positions.data(),
                                   static_cast<uint32_t>(skull.mesh.vertex_count()),
                                   skull.mesh.triangles.data(),
                                   static_cast<uint32_t>(skull.mesh.triangles.size() / 3),
                                   volume_options, &volume, diag),
                Status::kOk)
          << diag.message();
      Image ct;
      ct.dimension = 3;
      for (int a = 0; a < 3; ++a) {
        ct.size[a] = volume.view.size[a];
        ct.spacing[a] = volume.view.spacing[a];
        ct.origin[a] = volume.view.origin[a];
        for (int b = 0; b < 3; ++b) ct.axis[a][b] = volume.view.axis[a][b];
      }
      ct.values = volume.values;
      std::mt19937_64 rng(100 + c);
      std::normal_distribution<double> noise(0, kNoiseHu);
      for (float& v : ct.values) v += static_cast<float>(noise(rng));
      // the start and the stages (Alg. 5.1: pose, then few modes, then more)
      const Eigen::Matrix4d m = Eigen::umeyama(mean_base, skull_base, true);
      ModelState state;
      state.weights.assign(view.mode_count, 0.0f);
      const Eigen::Matrix3d sr = m.topLeftCorner<3, 3>();
      state.pose.scale = std::cbrt(sr.determinant());
      state.pose.rotation = sr / state.pose.scale;
      state.pose.translation = m.topRightCorner<3, 1>();
      Case result;
      const auto error = [&](xray::SurfaceError* e) {
        std::vector<float> x;
        EXPECT_EQ(model_positions(view, state, &x, diag), Status::kOk) << diag.message();
        EXPECT_EQ(xray::surface_error(device, x, view.triangles, skull.mesh.positions,
                                      skull.mesh.triangles, e, diag),
                  Status::kOk)
            << diag.message();
      };
      error(&result.start);
      struct Stage {
        bool shape;
        uint32_t modes;
        double length;
        int samples;
      };
      const Stage stages[] = {{false, 0, 20, 41},
                              {true, 5, 20, 41},
                              {true, std::min<uint32_t>(20, view.mode_count), 10, 41}};
      for (const Stage& s : stages) {
        ProfileGeometry geometry;
        geometry.length = s.length;
        geometry.samples = s.samples;
        const DisplacementRule rule =
            [&](std::span<const float> x, std::span<const uint32_t> triangles,
                std::vector<geometry::Vec3d>* d, std::vector<double>* w, Diagnostics& dg) {
              return bone_displacements(ct, x, triangles, geometry, 0.5 * (kBoneHu + kSoftHu), d, w,
                                        dg);
            };
        SsmStageOptions options;
        options.shape = s.shape;
        options.modes = s.modes;
        options.epsilon = 0.02;
        options.max_iterations = 40;
        StageReport report;
        EXPECT_EQ(fit_model_stage(view, rule, options, &state, &report, diag), Status::kOk)
            << diag.message();
        result.moved = report.moved_fraction;
        if (!s.shape) error(&result.pose);
      }
      error(&result.segmented);
      std::printf(
          "infant CT %u (%s): mean at the landmark pose %.2f / %.2f / %.2f mm, after the pose %.2f "
          "/ "
          "%.2f / %.2f, segmented %.2f / %.2f / %.2f (mean / median / max; %.0f %% of the "
          "vertices found a crossing)\n",
          trained + c, cranio::pathology_name(kinds[c]), result.start.mean, result.start.median,
          result.start.max, result.pose.mean, result.pose.median, result.pose.max,
          result.segmented.mean, result.segmented.median, result.segmented.max, 100 * result.moved);
      out.push_back(result);
    }
    return out;
  }();
  return result;
}

TEST(InfantCtSegmentation, EveryStageBringsTheSurfaceCloserToTheTruth) {
  ASSERT_FALSE(cases().empty());
  for (const Case& c : cases()) {
    EXPECT_LT(c.pose.mean, c.start.mean);
    EXPECT_LT(c.segmented.mean, c.pose.mean);
  }
}

// Measured 0.32-0.59 mm mean, 0.27-0.42 mm median on the five skulls (docs/segmentation.md).
TEST(InfantCtSegmentation, SegmentedSurfaceWithinHalfAVoxelOfTheTruth) {
  ASSERT_FALSE(cases().empty());
  for (const Case& c : cases()) {
    EXPECT_LT(c.segmented.mean, 0.75);   // half of the 1.5 mm voxel
    EXPECT_LT(c.segmented.median, 0.5);  // a third of it
    EXPECT_GT(c.moved, 0.95);            // nearly every vertex found the outer table
  }
}

}  // namespace
}  // namespace ssm
