// The correspondence map (eq. 2.8) on generated infant skulls, whose true correspondence is
// known (each vertex's canonical direction, population/population.h):
//  - a mesh mapped onto itself is the identity;
//  - complex vertices land exactly on the target's landmarks, cut vertices on the target's cuts;
//  - the same anatomy tessellated twice: the error is small and shrinks as the meshes get finer;
//  - different skulls: the error is bounded and reported per cell (the MVC map is not the
//    generator's map, so it does not vanish).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <cstdio>
#include <vector>

#include "correspond/correspond_population.h"
#include "correspond/correspondence_truth.h"
#include "population/population.h"
#include "population/population_files.h"
#include "support/sanitized.h"

namespace ssm::correspond {
namespace {

using ssm::test::kSanitized;

// The thesis's four skull patches (Fig. 6.7 d): left/right orbital and upper regions, cut along
// the midline and the coronal lines, bounded below by the open boundary.
CellComplex skull_complex() {
  CellComplex k;
  k.vertices = {"nasion",      "coronal_apex",       "occiput",     "coronal_base_left",
                "porion_left", "coronal_base_right", "porion_right"};
  enum { N, A, O, BL, PL, BR, PR };
  auto edge = [](uint32_t a, uint32_t b, bool boundary, std::vector<uint32_t> via,
                 const char* name) {
    ComplexEdge e;
    e.a = a;
    e.b = b;
    e.boundary = boundary;
    e.via = std::move(via);
    e.name = name;
    return e;
  };
  k.edges = {edge(N, A, false, {}, "midline_front"),       // 1
             edge(A, O, false, {}, "midline_back"),        // 2
             edge(A, BL, false, {}, "coronal_left"),       // 3
             edge(A, BR, false, {}, "coronal_right"),      // 4
             edge(BL, N, true, {}, "base_left_front"),     // 5
             edge(O, BL, true, {PL}, "base_left_back"),    // 6
             edge(N, BR, true, {}, "base_right_front"),    // 7
             edge(BR, O, true, {PR}, "base_right_back")};  // 8
  k.cells = {{"left_orbital", {1, 3, 5}},
             {"right_orbital", {7, -4, -1}},
             {"left_upper", {-3, 2, 6}},
             {"right_upper", {8, -2, 4}}};
  return k;
}

cranio::Instance make(const cranio::PopulationOptions& options,
                      const cranio::InstanceParameters& p) {
  Diagnostics diag;
  cranio::Instance instance;
  EXPECT_EQ(cranio::generate_instance(options, p, &instance, diag), Status::kOk) << diag.message();
  return instance;
}

cranio::InstanceParameters parameters(const cranio::PopulationOptions& options, uint32_t index) {
  Diagnostics diag;
  cranio::InstanceParameters p;
  EXPECT_EQ(cranio::sample_instance_parameters(options, index, &p, diag), Status::kOk);
  return p;
}

std::vector<geodesic::SurfacePoint> landmark_points(const CellComplex& k,
                                                    const cranio::Instance& instance) {
  std::vector<geodesic::SurfacePoint> points;
  for (const std::string& name : k.vertices) {
    for (const cranio::Landmark& l : instance.landmarks) {
      if (l.name == name) {
        EXPECT_TRUE(l.exact_vertex) << name;
        points.push_back(geodesic::SurfacePoint::vertex(static_cast<uint32_t>(l.vertex)));
      }
    }
  }
  EXPECT_EQ(points.size(), k.vertices.size());
  return points;
}

struct Pair {
  cranio::Instance reference, target;
  PopulationCorrespondence result;
  CorrespondenceError error;
};

// Corresponds target to reference and scores it against the generator's truth.
void correspond_pair(const CellComplex& k, Pair* pair) {
  const TriangleMesh* meshes[2] = {&pair->reference.mesh, &pair->target.mesh};
  const std::vector<geodesic::SurfacePoint> points[2] = {landmark_points(k, pair->reference),
                                                         landmark_points(k, pair->target)};
  Diagnostics diag;
  PopulationCorrespondenceOptions options;
  options.threads = 2;
  ASSERT_EQ(correspond_population(meshes, points, k, options, &pair->result, diag), Status::kOk)
      << diag.message();
  const TriangleMesh reference_truth = cranio::canonical_mesh(pair->reference);
  const TriangleMesh target_truth = cranio::canonical_mesh(pair->target);
  ASSERT_EQ(correspondence_error(
                {&pair->reference.mesh, &reference_truth}, {&pair->target.mesh, &target_truth},
                pair->result.reference_mesh().positions, pair->result.resampled[1],
                pair->result.parameterized[0].vertex_patch, k.cells.size(), &pair->error, diag),
            Status::kOk)
      << diag.message();
}

TEST(CorrespondenceMap, MeshOntoItselfIsTheIdentity) {
  cranio::PopulationOptions options;
  options.seed = 5;
  options.min_frequency = options.max_frequency = 16;
  const cranio::Instance skull = make(options, parameters(options, 0));
  const CellComplex k = skull_complex();
  const TriangleMesh* meshes[2] = {&skull.mesh, &skull.mesh};
  const std::vector<geodesic::SurfacePoint> points[2] = {landmark_points(k, skull),
                                                         landmark_points(k, skull)};
  PopulationCorrespondence result;
  Diagnostics diag;
  ASSERT_EQ(correspond_population(meshes, points, k, {}, &result, diag), Status::kOk)
      << diag.message();
  const std::vector<float>& cut = result.reference_mesh().positions;
  ASSERT_EQ(result.resampled[1].size(), cut.size());
  double worst = 0;
  for (size_t i = 0; i < cut.size(); ++i)
    worst = std::max(worst, double{std::fabs(result.resampled[1][i] - cut[i])});
  EXPECT_LT(worst, 5e-3);  // mm: float positions (1e-5 relative at ~100 mm), double parameters
  // Every cell's map is bijective.
  for (const PatchParameterization& patch : result.parameterized[0].patches) {
    EXPECT_EQ(patch.orientation.flipped, patch.boundary_ears);  // only zero-area ears on a side
  }
}

TEST(CorrespondenceMap, LandmarksAndCutsMapOntoTheTargetsLandmarksAndCuts) {
  cranio::PopulationOptions options;
  options.seed = 8;
  options.min_frequency = 16;
  options.max_frequency = 22;
  Pair pair;
  pair.reference = make(options, parameters(options, 0));
  pair.target = make(options, parameters(options, 1));
  const CellComplex k = skull_complex();
  correspond_pair(k, &pair);
  const Decomposition& ref = pair.result.decompositions[0];
  const Decomposition& tgt = pair.result.decompositions[1];
  for (size_t c = 0; c < k.vertices.size(); ++c) {
    // Corners land exactly; the porions are only via points of the boundary edges (placed by
    // arc length along their side, like any other boundary vertex).
    if (k.vertices[c] == "porion_left" || k.vertices[c] == "porion_right") continue;
    const uint32_t v = ref.landmark_vertex[c];
    const uint32_t w = tgt.landmark_vertex[c];
    for (int axis = 0; axis < 3; ++axis) {
      EXPECT_NEAR(pair.result.resampled[1][3 * v + axis], tgt.mesh.positions[3 * w + axis], 1e-3)
          << k.vertices[c];
    }
  }
  // A vertex on a reference cut lands on the same cut of the target: on a segment of the
  // target's polyline for that edge (continuity across the cuts).
  for (size_t e = 0; e < k.edges.size(); ++e) {
    const std::vector<uint32_t>& polyline = tgt.edge_vertices[e];
    for (uint32_t v : ref.edge_vertices[e]) {
      const float* p = &pair.result.resampled[1][3 * size_t{v}];
      double nearest = INFINITY;
      for (size_t s = 0; s + 1 < polyline.size(); ++s) {
        const float* a = &tgt.mesh.positions[3 * size_t{polyline[s]}];
        const float* b = &tgt.mesh.positions[3 * size_t{polyline[s + 1]}];
        double ab2 = 0, ap_ab = 0;
        for (int i = 0; i < 3; ++i) {
          ab2 += double{b[i] - a[i]} * (b[i] - a[i]);
          ap_ab += double{p[i] - a[i]} * (b[i] - a[i]);
        }
        const double t = ab2 > 0 ? std::clamp(ap_ab / ab2, 0.0, 1.0) : 0.0;
        double d2 = 0;
        for (int i = 0; i < 3; ++i) {
          const double d = p[i] - (a[i] + t * (b[i] - a[i]));
          d2 += d * d;
        }
        nearest = std::min(nearest, std::sqrt(d2));
      }
      EXPECT_LT(nearest, 1e-3) << "edge " << k.edges[e].name << " vertex " << v;
    }
  }
}

TEST(CorrespondenceMap, SameAnatomyRetessellatedConvergesWithResolution) {
  // Frequencies: coarse, then about twice as fine (the sanitizer run uses smaller meshes).
  const int coarse = kSanitized ? 12 : 14;
  const int fine = kSanitized ? 24 : 28;
  const CellComplex k = skull_complex();
  double mean_error[2] = {0, 0};
  for (int level = 0; level < 2; ++level) {
    cranio::PopulationOptions options;
    options.seed = 21;
    const int f = level == 0 ? coarse : fine;
    options.min_frequency = options.max_frequency = f;
    cranio::InstanceParameters p = parameters(options, 3);
    cranio::InstanceParameters q = p;
    q.frequency = f + 3;
    const double quarter_turn[9] = {0, 1, 0, -1, 0, 0, 0, 0, 1};
    for (int i = 0; i < 9; ++i) q.rotation[i] = quarter_turn[i];
    q.tessellation_seed = p.tessellation_seed ^ 0x5151;
    Pair pair;
    pair.reference = make(options, p);
    pair.target = make(options, q);
    ASSERT_NE(pair.reference.mesh.vertex_count(), pair.target.mesh.vertex_count());
    correspond_pair(k, &pair);
    mean_error[level] = pair.error.mean;
    std::printf(
        "same anatomy, frequency %d: %zu reference vertices, error mean %.3f mm (%.5f of "
        "the size), max %.3f mm; per cell",
        f, pair.result.reference_mesh().vertex_count(), pair.error.mean,
        pair.error.mean / pair.error.size, pair.error.max);
    for (double e : pair.error.cell_mean) std::printf(" %.3f", e);
    std::printf("\n");
    EXPECT_LT(pair.error.mean / pair.error.size, 0.01);
  }
  EXPECT_LT(mean_error[1], 0.75 * mean_error[0]);
}

// At frequency 10 the cuts leave edges joining two points of one curve (a vertex wedged
// against a cut has all its neighbours on one side of the polygon); before decompose split
// them the map had zero-area parameter triangles and was refused. Now it maps, with no ears.
TEST(CorrespondenceMap, CoarseMeshesWithDividingEdgesStillMapOneToOne) {
  const CellComplex k = skull_complex();
  cranio::PopulationOptions options;
  options.seed = 21;
  options.min_frequency = options.max_frequency = 10;
  cranio::InstanceParameters p = parameters(options, 3);
  cranio::InstanceParameters q = p;
  q.frequency = 13;
  q.tessellation_seed = p.tessellation_seed ^ 0x5151;
  Pair pair;
  pair.reference = make(options, p);
  pair.target = make(options, q);
  correspond_pair(k, &pair);
  ASSERT_FALSE(HasFatalFailure());
  size_t split = 0, ears = 0;
  for (const Decomposition& d : pair.result.decompositions) split += d.report.dividing_edges_split;
  for (const ParameterizedMesh& m : pair.result.parameterized) {
    for (const auto& patch : m.patches) ears += patch.boundary_ears;
  }
  EXPECT_GT(split, 0u);
  EXPECT_EQ(ears, 0u);
  EXPECT_LT(pair.error.mean / pair.error.size, 0.01);
}

TEST(CorrespondenceMap, DifferentSkullsHaveABoundedErrorPerCell) {
  if (kSanitized) GTEST_SKIP() << "covered by the smaller cases under the sanitizers";
  cranio::PopulationOptions options;
  options.seed = 34;
  options.min_frequency = 20;
  options.max_frequency = 26;
  Pair pair;
  pair.reference = make(options, parameters(options, 0));
  pair.target = make(options, parameters(options, 1));
  const CellComplex k = skull_complex();
  correspond_pair(k, &pair);
  std::printf(
      "different skulls: error mean %.3f mm (%.4f of the size), median %.3f, max %.3f mm; per cell",
      pair.error.mean, pair.error.mean / pair.error.size, pair.error.median, pair.error.max);
  for (double e : pair.error.cell_mean) std::printf(" %.3f", e);
  std::printf("\n");
  // The MVC map differs from the generator's canonical map inside the cells; it must still
  // be a few percent of the skull's size at most.
  EXPECT_LT(pair.error.mean / pair.error.size, 0.03);
}

// Two different skulls at three resolutions. The geodesic cuts and the mean-value map inside
// the cells are a different correspondence from the generator's canonical one (same direction
// on its sphere), so the error against it tends to a limit, not to zero. Measured: 5.97, 5.95,
// 6.12 mm (2.5 % of the size) at frequencies 12, 24, 48 - already converged at 12. The test
// checks it stays bounded and settles.
TEST(CorrespondenceMap, DifferentSkullsErrorSettlesWithResolution) {
  if (kSanitized) GTEST_SKIP() << "covered by the smaller cases under the sanitizers";
  const CellComplex k = skull_complex();
  const int frequencies[3] = {12, 24, 48};
  double mean_error[3] = {0, 0, 0};
  for (int level = 0; level < 3; ++level) {
    cranio::PopulationOptions options;
    options.seed = 34;
    options.min_frequency = options.max_frequency = frequencies[level];
    cranio::InstanceParameters p = parameters(options, 0);
    cranio::InstanceParameters q = parameters(options, 1);
    q.frequency = frequencies[level] + 3;
    Pair pair;
    pair.reference = make(options, p);
    pair.target = make(options, q);
    correspond_pair(k, &pair);
    ASSERT_FALSE(HasFatalFailure());
    mean_error[level] = pair.error.mean;
    EXPECT_LT(pair.error.mean / pair.error.size, 0.03);
    std::printf(
        "different skulls, frequency %d: %zu reference vertices, error mean %.3f mm (%.4f of "
        "the size), median %.3f mm; per cell",
        frequencies[level], pair.result.reference_mesh().vertex_count(), pair.error.mean,
        pair.error.mean / pair.error.size, pair.error.median);
    for (double e : pair.error.cell_mean) std::printf(" %.3f", e);
    std::printf("\n");
  }
  EXPECT_LT(std::abs(mean_error[2] - mean_error[1]), 0.05 * mean_error[1]);
}

TEST(CorrespondenceMap, RefusesMismatchedInputs) {
  Diagnostics diag;
  PopulationCorrespondence result;
  const CellComplex k = skull_complex();
  EXPECT_EQ(correspond_population({}, {}, k, {}, &result, diag), Status::kInvalidArgument);
  TriangleMesh mesh;
  const TriangleMesh* meshes[1] = {&mesh};
  EXPECT_EQ(correspond_population(meshes, {}, k, {}, &result, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("landmark"), std::string::npos) << diag.message();
}

}  // namespace
}  // namespace ssm::correspond
