// A synthetic infant neurocranium population with ground truth (thesis Sec. 6.4).
// No infant skull data is reachable here, so the skulls are generated from a parametric surface
// whose proportions are sampled from published infant norms and whose size follows the WHO head
// circumference curves (docs/cranio-population.md has the model, the sources and the limits).
//
// Every instance is the image of the canonical parameter domain (the unit sphere of directions)
// under its own smooth map F: S^2 -> R^3:
//   F(u) = S * R * (r(u) u - o)            healthy: radial function r = ellipsoid x anatomical
//                                           features x low-order spherical harmonics; R, o put it
//                                           in its head frame (measurements.h); S scales the axes
//                                           to the sampled width/length/height
//   F_p(u) = c + A (m(u) (F(u) - c))       a pathology: a radial modulation m and a linear map A
//                                           about the vault centre c, applied to the healthy map
// Each instance is tessellated on its own randomly rotated, jittered geodesic sphere (different
// vertex counts and connectivity), cut by the planes through its landmarks into an open cap made
// of four disc-shaped sub-regions, and keeps each vertex's canonical direction u as the ground-
// truth correspondence (for evaluation only). Deterministic: an instance depends only on the
// options and its index (its own std::mt19937_64 stream), not on the count or on threading.
// Modelling code: heap allowed, no exceptions.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "cranio/measurements.h"
#include "mesh/triangle_mesh.h"

namespace ssm::cranio {

enum class Pathology : int {
  kNone = 0,
  kScaphocephaly = 1,           // sagittal synostosis
  kTrigonocephaly = 2,          // metopic synostosis
  kBrachycephaly = 3,           // bicoronal synostosis
  kAnteriorPlagiocephaly = 4,   // unicoronal synostosis
  kPosteriorPlagiocephaly = 5,  // unilambdoid synostosis
};
inline constexpr int kPathologyCount = 6;
const char* pathology_name(Pathology pathology);    // "none", "scaphocephaly", ...
const char* pathology_suture(Pathology pathology);  // "sagittal", "metopic", ...

enum class SizeModel : int {
  // Width, length, height and cephalic index sampled to the published infant-head norms
  // (means, SDs and the width-length correlation they imply), size linked to age through the
  // WHO median head-circumference curve.
  kPublishedNorms = 0,
  // Head circumference drawn from the WHO 2006 centiles for the sampled age and sex (exactly);
  // cephalic index and height proportion from the norms.
  kWhoHeadCircumference = 1,
};

struct PopulationOptions {
  uint64_t seed = 1;
  SizeModel size_model = SizeModel::kPublishedNorms;
  // Geodesic sphere frequency range: the sphere has 10 n^2 + 2 vertices, the cap ~60-65 % of them
  // (n = 36..46 gives ~8k-14k cap vertices before the cuts add boundary vertices).
  int min_frequency = 40;
  int max_frequency = 52;
  double jitter = 0.25;  // tangential vertex jitter, fraction of the edge length (0..0.35)
};

enum class Sex : int { kFemale = 0, kMale = 1 };

// Everything that determines one instance; sampled by sample_instance_parameters().
struct InstanceParameters {
  uint32_t index = 0;
  uint64_t stream_seed = 0;  // seed of this instance's random stream
  double age_months = 0;
  Sex sex = Sex::kFemale;
  // Targets of the healthy shape (measured on the cap with measurements.h).
  double target_width = 0, target_length = 0, target_height = 0;
  double target_head_circumference = 0;  // kWhoHeadCircumference only (0 otherwise)
  // Individual shape: real spherical-harmonic coefficients of log r for degrees 2..4 (index
  // l*l + l + m), and the anatomical feature amplitudes and centres.
  double harmonics[25] = {};
  double feature_amplitude[16] = {};
  double feature_azimuth[16] = {};
  double feature_elevation[16] = {};
  double feature_width[16] = {};
  // Tessellation.
  int frequency = 0;
  double rotation[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  uint64_t tessellation_seed = 0;
  // Pathology (kNone for a healthy instance); side +1 = the patient's left, -1 = right.
  Pathology pathology = Pathology::kNone;
  int side = 0;
  double severity = 0;
};

struct Landmark {
  std::string name;
  Vec3 position;
  int64_t vertex = -1;     // mesh vertex id; for on-surface landmarks the vertex is the landmark
  bool on_surface = true;  // false: an interior point (sella); `vertex` is then its nearest vertex
  bool exact_vertex = true;  // position == the vertex position (else the nearest vertex)
  bool has_canonical = false;
  Vec3 canonical;  // parameter-domain direction, when defined
};

struct NamedRegion {
  std::string name;
  std::vector<uint32_t> vertices;  // sorted vertex ids
};

// The four sub-regions of the cap (thesis Fig. 6.7 d), face labels in this order.
inline constexpr int kRegionCount = 4;
const char* region_name(
    int region);  // "left_orbital", "right_orbital", "left_upper", "right_upper"

struct Instance {
  InstanceParameters parameters;
  TriangleMesh mesh;
  std::vector<double> canonical;     // 3 per vertex: the vertex's unit direction (ground truth)
  std::vector<uint8_t> face_region;  // per face, 0..3 as region_name()
  std::vector<NamedRegion> regions;  // the four sub-regions (vertices on their borders are shared)
  std::vector<NamedRegion> sutures;  // suture bands and fontanelles
  std::vector<Landmark> landmarks;
  Measurements measurements;
  double head_circumference_z = 0;  // WHO z-score of the measured circumference (age, sex)
  // Interfrontal angle (measurements.h), degrees, with the supraorbital notches taken from the
  // generator's anatomy (evaluation data: the landmark files do not carry the notches).
  double interfrontal_angle = 0;
  double scale[3] = {1, 1, 1};  // the calibrated axis scales S
};

// The parameters of healthy instance `index` of the population.
Status sample_instance_parameters(const PopulationOptions& options, uint32_t index,
                                  InstanceParameters* out, Diagnostics& diag);

// The parameters of a pathological variant of `healthy`: same anatomy, its own tessellation,
// pathology side and severity drawn from a stream of (seed, healthy index, pathology, variant).
Status pathological_parameters(const PopulationOptions& options, const InstanceParameters& healthy,
                               Pathology pathology, uint32_t variant, InstanceParameters* out,
                               Diagnostics& diag);

// Builds the instance: calibrates the axis scales on the healthy shape, tessellates, cuts,
// labels regions and sutures, places landmarks and measures.
Status generate_instance(const PopulationOptions& options, const InstanceParameters& parameters,
                         Instance* out, Diagnostics& diag);

// WHO 2006 head circumference-for-age (cm -> here mm): the centile value for a z-score
// (piecewise linear through the 3rd, 15th, 50th, 85th, 97th centiles, linearly extrapolated),
// and its inverse. Age is clamped to 1..24 months and interpolated linearly between months.
double who_head_circumference_mm(Sex sex, double age_months, double z);
double who_head_circumference_z(Sex sex, double age_months, double circumference_mm);

// The published norms the population is calibrated to (data-sources.md).
struct InfantNorms {
  double width_mean = 125.8, width_sd = 13.6;
  double length_mean = 151.3, length_sd = 17.4;
  double height_mean = 112.5, height_sd = 11.1;
  double cephalic_index_mean = 83.5, cephalic_index_sd = 6.3;
};
inline constexpr InfantNorms kInfantNorms{};

}  // namespace ssm::cranio
