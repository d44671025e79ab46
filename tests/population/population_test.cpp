// The synthetic neurocranium population: determinism, independent tessellations, disc regions,
// landmarks on the surface, a ground-truth correspondence that is true, sampled norms, WHO
// head circumference, and pathologies that move the indices the documented way.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "population/population.h"
#include "population/population_files.h"
#include "cranio/who_head_circumference.h"
#include "mesh/mesh_io.h"
#include "mesh/mesh_test_support.h"
#include "mesh/topology.h"
#include "support/sanitized.h"

namespace ssm::cranio {
namespace {

using ssm::test::kSanitized;

PopulationOptions small_options(uint64_t seed) {
  PopulationOptions options;
  options.seed = seed;
  options.min_frequency = 16;
  options.max_frequency = 22;
  return options;
}

Instance make(const PopulationOptions& options, uint32_t index,
              Pathology pathology = Pathology::kNone, uint32_t variant = 0) {
  Diagnostics diag;
  InstanceParameters p;
  EXPECT_EQ(sample_instance_parameters(options, index, &p, diag), Status::kOk) << diag.message();
  if (pathology != Pathology::kNone) {
    InstanceParameters healthy = p;
    EXPECT_EQ(pathological_parameters(options, healthy, pathology, variant, &p, diag), Status::kOk)
        << diag.message();
  }
  Instance instance;
  EXPECT_EQ(generate_instance(options, p, &instance, diag), Status::kOk) << diag.message();
  return instance;
}

const Landmark* find_landmark(const Instance& instance, const char* name) {
  for (const Landmark& lm : instance.landmarks) {
    if (lm.name == name) return &lm;
  }
  return nullptr;
}

TEST(CranioPopulation, SameSeedSameBytesOtherSeedOtherShape) {
  const PopulationOptions options = small_options(42);
  const Instance a = make(options, 3), b = make(options, 3);
  ASSERT_GT(a.mesh.vertex_count(), 0u);
  EXPECT_EQ(a.mesh.positions, b.mesh.positions);
  EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
  EXPECT_EQ(a.canonical, b.canonical);
  EXPECT_EQ(landmarks_json(a, "x.ply"), landmarks_json(b, "x.ply"));
  EXPECT_EQ(regions_json(a, "x.ply"), regions_json(b, "x.ply"));
  const Instance c = make(small_options(43), 3);
  EXPECT_NE(a.measurements.max_width, c.measurements.max_width);
}

TEST(CranioPopulation, IndependentTessellationsAndDiscRegions) {
  const PopulationOptions options = small_options(7);
  std::set<size_t> vertex_counts;
  for (uint32_t i = 0; i < 5; ++i) {
    const Instance instance = make(options, i);
    vertex_counts.insert(instance.mesh.vertex_count());
    Diagnostics diag;
    TopologyReport topology;
    ASSERT_EQ(compute_topology(instance.mesh.view(), &topology, diag), Status::kOk);
    // The cap is one disc: one component, one boundary loop, chi = 1, manifold, orientable.
    ASSERT_EQ(topology.components.size(), 1u) << "instance " << i;
    EXPECT_EQ(topology.boundary_loops.size(), 1u);
    EXPECT_EQ(topology.euler_characteristic, 1);
    EXPECT_EQ(topology.non_manifold_edges, 0u);
    EXPECT_TRUE(topology.components[0].orientable);
    EXPECT_EQ(topology.unreferenced_vertices, 0u);
    // Each of the four regions (by face label) is a disc too.
    ASSERT_EQ(instance.face_region.size(), instance.mesh.face_count());
    for (int r = 0; r < kRegionCount; ++r) {
      TriangleMesh part;
      part.positions = instance.mesh.positions;
      for (size_t f = 0; f < instance.mesh.face_count(); ++f) {
        if (instance.face_region[f] != r) continue;
        for (int k = 0; k < 3; ++k) part.triangles.push_back(instance.mesh.triangles[3 * f + k]);
      }
      ASSERT_GT(part.face_count(), 100u) << region_name(r);
      TopologyReport region;
      ASSERT_EQ(compute_topology(part.view(), &region, diag), Status::kOk);
      EXPECT_EQ(region.components.size(), 1u) << region_name(r) << " instance " << i;
      EXPECT_EQ(region.boundary_loops.size(), 1u) << region_name(r) << " instance " << i;
      EXPECT_EQ(region.euler_characteristic, 1) << region_name(r) << " instance " << i;
      EXPECT_EQ(instance.regions[r].name, region_name(r));
    }
    // Base landmarks are exact mesh vertices on the open boundary; all positions finite.
    std::set<uint32_t> boundary;
    for (const auto& loop : topology.boundary_loops) boundary.insert(loop.begin(), loop.end());
    for (const char* name : {"nasion", "porion_left", "porion_right", "occiput",
                             "coronal_base_left", "coronal_base_right"}) {
      const Landmark* lm = find_landmark(instance, name);
      ASSERT_NE(lm, nullptr) << name;
      ASSERT_GE(lm->vertex, 0);
      EXPECT_TRUE(boundary.count(static_cast<uint32_t>(lm->vertex))) << name;
      const float* p = &instance.mesh.positions[3 * static_cast<size_t>(lm->vertex)];
      EXPECT_NEAR(p[0], lm->position.x, 1e-4) << name;
      EXPECT_NEAR(p[1], lm->position.y, 1e-4) << name;
      EXPECT_NEAR(p[2], lm->position.z, 1e-4) << name;
    }
    for (const char* name : {"vertex", "euryon_left", "euryon_right", "bregma", "lambda",
                             "coronal_apex", "glabella", "opisthocranion"}) {
      const Landmark* lm = find_landmark(instance, name);
      ASSERT_NE(lm, nullptr) << name;
      EXPECT_GE(lm->vertex, 0) << name;
      EXPECT_FALSE(boundary.count(static_cast<uint32_t>(lm->vertex))) << name;
    }
    // The porions and nasion define the frame: the porion midpoint is the origin.
    EXPECT_NEAR(instance.measurements.frame.origin.x, 0, 1e-3);
    EXPECT_NEAR(instance.measurements.frame.up.z, 1, 1e-6);
    for (const NamedRegion& suture : instance.sutures) {
      if (suture.name.rfind("suture_", 0) == 0) {
        EXPECT_GT(suture.vertices.size(), 10u) << suture.name;
      }
    }
  }
  EXPECT_GE(vertex_counts.size(), 4u);
}

// Barycentric interpolation of instance A at canonical direction u (brute force over faces).
bool interpolate_at(const Instance& a, const double u[3], double out[3]) {
  for (size_t f = 0; f < a.mesh.face_count(); ++f) {
    const double* p[3];
    for (int k = 0; k < 3; ++k) p[k] = &a.canonical[3 * a.mesh.triangles[3 * f + k]];
    // Ray from the origin along u against the flat triangle of the three directions.
    double e1[3], e2[3], h[3], s[3], q[3];
    for (int k = 0; k < 3; ++k) {
      e1[k] = p[1][k] - p[0][k];
      e2[k] = p[2][k] - p[0][k];
      s[k] = -p[0][k];
    }
    h[0] = u[1] * e2[2] - u[2] * e2[1];
    h[1] = u[2] * e2[0] - u[0] * e2[2];
    h[2] = u[0] * e2[1] - u[1] * e2[0];
    const double det = e1[0] * h[0] + e1[1] * h[1] + e1[2] * h[2];
    if (std::fabs(det) < 1e-15) continue;
    const double beta = (s[0] * h[0] + s[1] * h[1] + s[2] * h[2]) / det;
    q[0] = -s[1] * e1[2] + s[2] * e1[1];
    q[1] = -s[2] * e1[0] + s[0] * e1[2];
    q[2] = -s[0] * e1[1] + s[1] * e1[0];
    const double gamma = (u[0] * q[0] + u[1] * q[1] + u[2] * q[2]) / -det;
    const double t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) / -det;
    if (beta < -1e-9 || gamma < -1e-9 || beta + gamma > 1 + 1e-9 || t <= 0) continue;
    const double w[3] = {1 - beta - gamma, beta, gamma};
    for (int k = 0; k < 3; ++k) {
      out[k] = 0;
      for (int j = 0; j < 3; ++j) {
        out[k] += w[j] * a.mesh.positions[3 * a.mesh.triangles[3 * f + j] + k];
      }
    }
    return true;
  }
  return false;
}

TEST(CranioPopulation, GroundTruthCorrespondenceIsTrue) {
  // The same anatomy tessellated twice (different frequency, rotation, jitter): a vertex of B
  // and the point of A at B's canonical direction are the same anatomical point.
  const PopulationOptions options = small_options(11);
  Diagnostics diag;
  InstanceParameters p;
  ASSERT_EQ(sample_instance_parameters(options, 2, &p, diag), Status::kOk);
  InstanceParameters q = p;
  q.frequency = p.frequency + 9;
  const double quarter_turn[9] = {0, 1, 0, -1, 0, 0, 0, 0, 1};  // 90 deg about z
  for (int k = 0; k < 9; ++k) q.rotation[k] = quarter_turn[k];
  q.tessellation_seed = p.tessellation_seed ^ 0x1234;
  Instance a, b;
  ASSERT_EQ(generate_instance(options, p, &a, diag), Status::kOk) << diag.message();
  ASSERT_EQ(generate_instance(options, q, &b, diag), Status::kOk) << diag.message();
  ASSERT_NE(a.mesh.vertex_count(), b.mesh.vertex_count());
  // Exact landmarks coincide (same canonical direction, same map).
  for (const char* name : {"nasion", "porion_left", "porion_right", "occiput", "bregma"}) {
    const Landmark *la = find_landmark(a, name), *lb = find_landmark(b, name);
    ASSERT_TRUE(la && lb);
    EXPECT_NEAR(la->position.x, lb->position.x, 1e-9) << name;
    EXPECT_NEAR(la->position.z, lb->position.z, 1e-9) << name;
  }
  // Interior vertices: A's surface at B's canonical direction is within the chord sag.
  double worst = 0, total = 0;
  int checked = 0;
  for (size_t v = 0; v < b.mesh.vertex_count(); v += 97) {
    double at[3];
    if (!interpolate_at(a, &b.canonical[3 * v], at)) continue;  // outside A's cap (boundary)
    const double d =
        std::hypot(at[0] - b.mesh.positions[3 * v], at[1] - b.mesh.positions[3 * v + 1],
                   at[2] - b.mesh.positions[3 * v + 2]);
    worst = std::max(worst, d);
    total += d;
    ++checked;
  }
  EXPECT_GT(checked, 20);
  std::printf("correspondence: %d vertices, worst %.3f mm, mean %.3f mm\n", checked, worst,
              total / checked);
  EXPECT_LT(total / checked, 0.3);
  EXPECT_LT(worst, 2.5);
  // A different anatomy at the same direction is far off somewhere.
  const Instance other = make(options, 5);
  double far = 0;
  for (size_t v = 0; v < b.mesh.vertex_count(); v += 97) {
    double at[3];
    if (!interpolate_at(other, &b.canonical[3 * v], at)) continue;
    far = std::max(far,
                   std::hypot(at[0] - b.mesh.positions[3 * v], at[1] - b.mesh.positions[3 * v + 1],
                              at[2] - b.mesh.positions[3 * v + 2]));
  }
  EXPECT_GT(far, 3.0);
}

struct Moments {
  double mean = 0, sd = 0;
};
Moments moments(const std::vector<double>& x) {
  Moments m;
  for (double v : x) m.mean += v;
  m.mean /= static_cast<double>(x.size());
  for (double v : x) m.sd += (v - m.mean) * (v - m.mean);
  m.sd = std::sqrt(m.sd / static_cast<double>(x.size() - 1));
  return m;
}

TEST(CranioPopulation, SamplerHitsTheNormsOnManyDraws) {
  // The sampled targets alone (no meshes): 20000 draws, means within 4 standard errors, SDs
  // within 4 standard errors of an SD, and the width-length correlation the norms imply.
  const PopulationOptions options = small_options(77);
  const int n = 20000;
  std::vector<double> width, length, height;
  for (int i = 0; i < n; ++i) {
    InstanceParameters p;
    Diagnostics diag;
    ASSERT_EQ(sample_instance_parameters(options, static_cast<uint32_t>(i), &p, diag), Status::kOk);
    width.push_back(p.target_width);
    length.push_back(p.target_length);
    height.push_back(p.target_height);
    ASSERT_GE(p.age_months, 1.0);
    ASSERT_LE(p.age_months, 24.0);
  }
  const InfantNorms& norms = kInfantNorms;
  const double root_n = std::sqrt(static_cast<double>(n));
  const Moments w = moments(width), l = moments(length), h = moments(height);
  EXPECT_NEAR(w.mean, norms.width_mean, 4 * norms.width_sd / root_n);
  EXPECT_NEAR(l.mean, norms.length_mean, 4 * norms.length_sd / root_n);
  EXPECT_NEAR(h.mean, norms.height_mean, 4 * norms.height_sd / root_n);
  EXPECT_NEAR(w.sd, norms.width_sd, 4 * norms.width_sd / std::sqrt(2.0 * n));
  EXPECT_NEAR(l.sd, norms.length_sd, 4 * norms.length_sd / std::sqrt(2.0 * n));
  EXPECT_NEAR(h.sd, norms.height_sd, 4 * norms.height_sd / std::sqrt(2.0 * n));
}

TEST(CranioPopulation, SampledNormsComeOut) {
  PopulationOptions options = small_options(1);
  options.min_frequency = options.max_frequency = 12;  // the statistics, not the tessellation
  const int n = kSanitized ? 40 : 200;
  std::vector<double> width, length, height, ci;
  for (int i = 0; i < n; ++i) {
    const Instance instance = make(options, static_cast<uint32_t>(i));
    width.push_back(instance.measurements.max_width);
    length.push_back(instance.measurements.max_length);
    height.push_back(instance.measurements.vertex_height);
    ci.push_back(instance.measurements.cephalic_index);
    // The calibration (on a frequency-30 mesh) hits each instance's targets on its own coarse
    // mesh up to the coarse mesh's vertex-extreme error (edges ~6 mm here).
    EXPECT_NEAR(instance.measurements.max_width, instance.parameters.target_width, 1.2);
    EXPECT_NEAR(instance.measurements.max_length, instance.parameters.target_length, 1.2);
    EXPECT_NEAR(instance.measurements.vertex_height, instance.parameters.target_height, 1.2);
  }
  const InfantNorms& norms = kInfantNorms;
  const double root_n = std::sqrt(static_cast<double>(n));
  // Means within 3 standard errors, SDs within 3 standard errors of an SD (sd / sqrt(2n)).
  const struct {
    const char* name;
    Moments got;
    double mean, sd;
  } checks[] = {
      {"width", moments(width), norms.width_mean, norms.width_sd},
      {"length", moments(length), norms.length_mean, norms.length_sd},
      {"height", moments(height), norms.height_mean, norms.height_sd},
      {"cephalic index", moments(ci), norms.cephalic_index_mean, norms.cephalic_index_sd}};
  for (const auto& check : checks) {
    std::printf("%-15s mean %.2f (norm %.2f)  sd %.2f (norm %.2f)  n %d\n", check.name,
                check.got.mean, check.mean, check.got.sd, check.sd, n);
    EXPECT_NEAR(check.got.mean, check.mean, 3 * check.sd / root_n) << check.name;
    EXPECT_NEAR(check.got.sd, check.sd, 3 * check.sd / std::sqrt(2.0 * n)) << check.name;
  }
  // Width and length are strongly correlated (the norms imply ~0.77).
  const Moments w = moments(width), l = moments(length);
  double covariance = 0;
  for (int i = 0; i < n; ++i) covariance += (width[i] - w.mean) * (length[i] - l.mean);
  const double correlation = covariance / (n - 1) / (w.sd * l.sd);
  std::printf("width-length correlation %.3f\n", correlation);
  EXPECT_GT(correlation, 0.6);
  EXPECT_LT(correlation, 0.9);
}

TEST(CranioPopulation, WhoSizeModelFollowsTheCentiles) {
  PopulationOptions options = small_options(99);
  options.size_model = SizeModel::kWhoHeadCircumference;
  options.min_frequency = options.max_frequency = 12;
  const int n = kSanitized ? 30 : 120;
  std::vector<double> z;
  int inside = 0;
  for (int i = 0; i < n; ++i) {
    const Instance instance = make(options, static_cast<uint32_t>(i));
    // Inscribed-polygon perimeter of the coarse mesh: a little short of the target.
    EXPECT_NEAR(instance.measurements.head_circumference,
                instance.parameters.target_head_circumference,
                0.006 * instance.parameters.target_head_circumference);
    z.push_back(instance.head_circumference_z);
    inside += std::fabs(instance.head_circumference_z) <= 1.8807936;
  }
  const Moments m = moments(z);
  EXPECT_NEAR(m.mean, 0, 3 / std::sqrt(static_cast<double>(n)));
  EXPECT_NEAR(m.sd, 1, 0.25);
  EXPECT_GE(inside, static_cast<int>(0.85 * n));  // 94 % expected between P3 and P97
}

// Metopic synostosis narrows the interfrontal angle: Anolik et al. (J Craniofac Surg 2012)
// measured 144.8 deg in normal infants and 117.7 deg in metopic synostosis. With half the notch
// distance w and the notches' depth d behind the glabella, cot(angle / 2) = d / w, so the
// published means put the keel 0.286 w further ahead of the notches. The generator's
// trigonocephaly is calibrated to that change (its healthy angles are smaller than the
// published ones: docs/cranio-population.md says why), and this checks it on fresh instances.
TEST(CranioPopulation, TrigonocephalyNarrowsTheInterfrontalAngleAsPublished) {
  const PopulationOptions options = small_options(11);
  const int count = kSanitized ? 3 : 10;
  const double published =
      1 / std::tan(117.74 / 2 * M_PI / 180) - 1 / std::tan(144.8 / 2 * M_PI / 180);
  double mean_change = 0, healthy_mean = 0, trigono_mean = 0;
  for (int i = 0; i < count; ++i) {
    const Instance healthy = make(options, static_cast<uint32_t>(i));
    const Instance trigono = make(options, i, Pathology::kTrigonocephaly);
    EXPECT_LT(trigono.interfrontal_angle, healthy.interfrontal_angle - 5) << "instance " << i;
    auto cot_half = [](double degrees) { return 1 / std::tan(degrees / 2 * M_PI / 180); };
    mean_change +=
        (cot_half(trigono.interfrontal_angle) - cot_half(healthy.interfrontal_angle)) / count;
    healthy_mean += healthy.interfrontal_angle / count;
    trigono_mean += trigono.interfrontal_angle / count;
  }
  std::printf(
      "interfrontal angle over %d pairs: healthy %.1f deg, trigonocephaly %.1f deg; "
      "change of cot(angle/2) %.3f (published %.3f)\n",
      count, healthy_mean, trigono_mean, mean_change, published);
  EXPECT_NEAR(mean_change, published, kSanitized ? 0.1 : 0.05);
}

// Signed left-right asymmetry of the diagonals, in % of the longer one.
double signed_asymmetry(const Measurements& m) {
  return 100 * (m.diagonal_left_front - m.diagonal_right_front) /
         std::max(m.diagonal_left_front, m.diagonal_right_front);
}

TEST(CranioPopulation, PathologiesMoveTheIndices) {
  const PopulationOptions options = small_options(5);
  const int healthy_count = kSanitized ? 2 : 6;
  double healthy_cvai = 0, plagio_cvai = 0;
  for (int i = 0; i < healthy_count; ++i) {
    const Instance healthy = make(options, static_cast<uint32_t>(i));
    const Measurements& h = healthy.measurements;
    const Measurements scapho = make(options, i, Pathology::kScaphocephaly).measurements;
    const Measurements brachy = make(options, i, Pathology::kBrachycephaly).measurements;
    const Measurements trigono = make(options, i, Pathology::kTrigonocephaly).measurements;
    const Instance anterior = make(options, i, Pathology::kAnteriorPlagiocephaly);
    const Instance posterior = make(options, i, Pathology::kPosteriorPlagiocephaly);
    EXPECT_LT(scapho.cephalic_index, h.cephalic_index - 5) << "instance " << i;
    EXPECT_GT(brachy.cephalic_index, h.cephalic_index + 5) << "instance " << i;
    EXPECT_LT(trigono.frontal_width / trigono.max_width, h.frontal_width / h.max_width - 0.03)
        << "instance " << i;
    // Plagiocephaly shortens the diagonal through the flattened quadrant: the signed asymmetry
    // moves by more than the 3.5 % severity threshold, towards the documented side. (A head's
    // own asymmetry may point the other way first, so the CVAI itself is checked on average.)
    // Left anterior flattening shortens the left-front diagonal; left posterior flattening the
    // right-front one (which ends left-back).
    const double shift_anterior = signed_asymmetry(anterior.measurements) - signed_asymmetry(h);
    const double shift_posterior = signed_asymmetry(posterior.measurements) - signed_asymmetry(h);
    EXPECT_LT(shift_anterior * anterior.parameters.side, -3.5) << "instance " << i;
    EXPECT_GT(shift_posterior * posterior.parameters.side, 3.5) << "instance " << i;
    healthy_cvai += h.cvai / healthy_count;
    plagio_cvai += (anterior.measurements.cvai + posterior.measurements.cvai) / (2 * healthy_count);
  }
  EXPECT_LT(healthy_cvai, 3.5);
  EXPECT_GT(plagio_cvai, healthy_cvai + 3.5);
}

TEST(CranioPopulation, WhoTableMatchesTheCsvAndInterpolates) {
  const std::string csv =
      std::string(SSM_SOURCE_DIR) + "/tests/data/who2006/who2006_head_circumference_centiles.csv";
  std::ifstream in(csv);
  ASSERT_TRUE(in) << "cannot open " << csv;
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("sex", 0) == 0) continue;
    std::stringstream fields(line);
    std::string sex, value;
    std::getline(fields, sex, ',');
    std::getline(fields, value, ',');
    const int month = std::stoi(value);
    const int s = sex == "male" ? 1 : 0;
    for (int c = 0; c < 5; ++c) {
      std::getline(fields, value, ',');
      EXPECT_DOUBLE_EQ(kWhoHeadCircumferenceCm[s][month - 1][c], std::stod(value)) << line;
    }
    ++rows;
  }
  EXPECT_EQ(rows, 48);
  EXPECT_DOUBLE_EQ(who_head_circumference_mm(Sex::kMale, 6, 0), 433.3);
  EXPECT_NEAR(who_head_circumference_mm(Sex::kFemale, 12, 1.880793608), 474.5, 1e-9);
  EXPECT_NEAR(who_head_circumference_mm(Sex::kFemale, 12.5, 0), 0.5 * (449.0 + 451.8), 1e-9);
  for (double z : {-3.0, -1.2, 0.3, 2.5}) {
    EXPECT_NEAR(
        who_head_circumference_z(Sex::kMale, 7.3, who_head_circumference_mm(Sex::kMale, 7.3, z)), z,
        1e-9);
  }
}

TEST(CranioPopulation, BadOptionsAreRefused) {
  PopulationOptions options;
  options.min_frequency = 60;
  options.max_frequency = 30;
  InstanceParameters p;
  Diagnostics diag;
  EXPECT_EQ(sample_instance_parameters(options, 0, &p, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("frequency"), std::string::npos);
  options = PopulationOptions();
  options.jitter = 0.9;
  EXPECT_EQ(sample_instance_parameters(options, 0, &p, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("jitter"), std::string::npos);
  options = PopulationOptions();
  ASSERT_EQ(sample_instance_parameters(options, 0, &p, diag), Status::kOk);
  InstanceParameters q;
  EXPECT_EQ(pathological_parameters(options, p, Pathology::kNone, 0, &q, diag),
            Status::kInvalidArgument);
  p.frequency = 500;
  Instance instance;
  EXPECT_EQ(generate_instance(options, p, &instance, diag), Status::kInvalidArgument);
}

TEST(CranioPopulation, FilesRoundTrip) {
  const std::string dir = test::scratch_dir("CranioPopulation.FilesRoundTrip");
  const Instance instance = make(small_options(3), 1);
  Diagnostics diag;
  ASSERT_EQ(write_instance_files(instance, dir.c_str(), "skull", diag), Status::kOk)
      << diag.message();
  TriangleMesh mesh, truth;
  ASSERT_EQ(read_mesh((dir + "/skull.ply").c_str(), &mesh, diag), Status::kOk) << diag.message();
  ASSERT_EQ(read_mesh((dir + "/skull.truth.ply").c_str(), &truth, diag), Status::kOk);
  EXPECT_EQ(mesh.positions, instance.mesh.positions);
  EXPECT_EQ(truth.triangles, instance.mesh.triangles);
  for (size_t v = 0; v < truth.vertex_count(); ++v) {
    const double r =
        std::hypot(truth.positions[3 * v], truth.positions[3 * v + 1], truth.positions[3 * v + 2]);
    ASSERT_NEAR(r, 1.0, 1e-6);
  }
  std::vector<Landmark> landmarks;
  ASSERT_EQ(read_landmarks_json((dir + "/skull.landmarks.json").c_str(), &landmarks, diag),
            Status::kOk)
      << diag.message();
  ASSERT_EQ(landmarks.size(), instance.landmarks.size());
  for (size_t i = 0; i < landmarks.size(); ++i) {
    EXPECT_EQ(landmarks[i].name, instance.landmarks[i].name);
    EXPECT_EQ(landmarks[i].vertex, instance.landmarks[i].vertex);
    EXPECT_EQ(landmarks[i].position.y, instance.landmarks[i].position.y);  // %.17g round-trips
    EXPECT_EQ(landmarks[i].on_surface, instance.landmarks[i].on_surface);
  }
  // Malformed landmark files name the problem.
  const std::string bad = dir + "/bad.json";
  std::ofstream(bad) << "{\"format\": \"ssmkit-landmarks\", \"landmarks\": [{\"name\": \"nasion\", "
                        "\"position\": [1, 2]}]}";
  EXPECT_EQ(read_landmarks_json(bad.c_str(), &landmarks, diag), Status::kMalformed);
  EXPECT_NE(std::string(diag.message()).find("nasion"), std::string::npos) << diag.message();
  std::ofstream(bad) << "{\"format\": \"ssmkit-landmarks\", \"landmarks\": [";
  EXPECT_EQ(read_landmarks_json(bad.c_str(), &landmarks, diag), Status::kMalformed);
}

// Seen with the landmarks fuzz target: a vertex id too large for int64 was converted anyway
// (undefined; on x86 it became INT64_MIN and the file was accepted).
TEST(CranioPopulation, LandmarkVertexIdsBeyondInt64AreRefused) {
  const std::string dir =
      test::scratch_dir("CranioPopulation.LandmarkVertexIdsBeyondInt64AreRefused");
  const std::string path = dir + "/huge.landmarks.json";
  Diagnostics diag;
  std::vector<Landmark> landmarks;
  for (const char* vertex : {"1e30", "9223372036854775808", "1e300"}) {
    std::ofstream(path) << "{\"format\": \"ssmkit-landmarks\", \"landmarks\": [{\"name\": "
                           "\"nasion\", \"position\": [1, 2, 3], \"vertex\": "
                        << vertex << "}]}";
    EXPECT_EQ(read_landmarks_json(path.c_str(), &landmarks, diag), Status::kMalformed) << vertex;
    EXPECT_NE(std::string(diag.message()).find("'nasion' has vertex"), std::string::npos)
        << diag.message();
  }
  // The largest ids a mesh can have still read.
  std::ofstream(path) << "{\"format\": \"ssmkit-landmarks\", \"landmarks\": [{\"name\": "
                         "\"nasion\", \"position\": [1, 2, 3], \"vertex\": 4294967295}]}";
  ASSERT_EQ(read_landmarks_json(path.c_str(), &landmarks, diag), Status::kOk) << diag.message();
  EXPECT_EQ(landmarks[0].vertex, 4294967295);
}

}  // namespace
}  // namespace ssm::cranio
