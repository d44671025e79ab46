#include "population/population.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <random>
#include <unordered_map>

#include "core/result.h"
#include "cranio/who_head_circumference.h"

namespace ssm::cranio {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Azimuth 0 = forward (+y), positive towards the patient's left (+x); elevation up (+z).
Vec3 direction(double azimuth_deg, double elevation_deg) {
  const double az = azimuth_deg * kDeg, el = elevation_deg * kDeg;
  return {std::sin(az) * std::cos(el), std::cos(az) * std::cos(el), std::sin(el)};
}

uint64_t splitmix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Own uniform and normal draws from the raw engine output: std::*_distribution results are
// implementation-defined, these are the same with every standard library.
class Random {
 public:
  explicit Random(uint64_t seed) : engine_(seed) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    const double radius = std::sqrt(-2.0 * std::log(u1));
    spare_ = radius * std::sin(2.0 * M_PI * u2);
    has_spare_ = true;
    return radius * std::cos(2.0 * M_PI * u2);
  }
  double clamped_normal(double limit) { return std::clamp(normal(), -limit, limit); }
  uint64_t bits() { return engine_(); }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0;
  bool has_spare_ = false;
};

// ---- Anatomy of the healthy template (raw frame: origin at the vault centre, mm) ----

struct FeatureSpec {
  const char* name;
  double azimuth, elevation, width_deg, amplitude;  // amplitude of log r
};
// Radial features of the infant neurocranium (Gaussian bumps of log r in angle). Azimuths are
// given for the left side; the right twin mirrors them.
constexpr FeatureSpec kFeatures[16] = {
    {"frontal_boss_left", 28, 28, 22, 0.045},
    {"frontal_boss_right", -28, 28, 22, 0.045},
    {"parietal_boss_left", 105, 30, 25, 0.040},
    {"parietal_boss_right", -105, 30, 25, 0.040},
    {"occipital_curve", 180, 5, 25, 0.035},
    {"occipital_underside", 180, -45, 18, -0.080},
    {"temporal_squama_left", 85, -18, 20, -0.050},
    {"temporal_squama_right", -85, -18, 20, -0.050},
    {"supraorbital_margin_left", 24, -13, 8, 0.035},
    {"supraorbital_margin_right", -24, -13, 8, 0.035},
    {"orbital_roof_left", 24, -27, 10, -0.240},
    {"orbital_roof_right", -24, -27, 10, -0.240},
    {"glabella", 0, -12, 8, 0.015},
    {"nasion_notch", 0, -25, 6, -0.020},
    {"forehead_slope", 0, 10, 30, 0.020},
    {"bregma_flat", 0, 65, 20, -0.010},
};

// Canonical directions (azimuth, elevation in degrees) of the surface landmarks.
struct CanonicalLandmark {
  const char* name;
  double azimuth, elevation;
};
constexpr CanonicalLandmark kCanonicalLandmarks[] = {
    {"nasion", 0, -25},          {"porion_left", 98, -37},
    {"porion_right", -98, -37},  {"occiput", 180, -30},
    {"bregma", 0, 55},           {"lambda", 180, 40},
    {"pterion_left", 60, -8},    {"pterion_right", -60, -8},
    {"asterion_left", 130, -28}, {"asterion_right", -130, -28},
};
constexpr int kNasion = 0, kPorionLeft = 1, kPorionRight = 2, kOcciput = 3;
// Supraorbital notches: on the supraorbital margin's crest (elevation -13), at the junction of
// its medial and middle thirds (the margin spans about 8-40 deg of azimuth); they are the lateral
// points of the interfrontal angle (measurements.h).
constexpr double kNotchAzimuth = 15, kNotchElevation = -13;
// Sella turcica centre, an interior point of the raw frame (ahead of and above the porions).
constexpr Vec3 kSellaRaw = {0, 5, -25};

struct SutureSpec {
  const char* name;
  double nodes[5][2];  // (azimuth, elevation) polyline; the first `count` nodes are used
  int count;
};
constexpr SutureSpec kSutures[] = {
    {"suture_metopic", {{0, -25}, {0, 15}, {0, 55}}, 3},
    {"suture_sagittal", {{0, 55}, {0, 90}, {180, 70}, {180, 40}}, 4},
    {"suture_coronal_left", {{0, 55}, {35, 25}, {60, -8}}, 3},
    {"suture_coronal_right", {{0, 55}, {-35, 25}, {-60, -8}}, 3},
    {"suture_lambdoid_left", {{180, 40}, {150, 10}, {130, -28}}, 3},
    {"suture_lambdoid_right", {{180, 40}, {-150, 10}, {-130, -28}}, 3},
    {"suture_squamosal_left", {{60, -8}, {80, -2}, {105, -5}, {130, -28}}, 4},
    {"suture_squamosal_right", {{-60, -8}, {-80, -2}, {-105, -5}, {-130, -28}}, 4},
};

// Real orthonormal spherical harmonic Y_lm at direction u, for l <= 4 (index l*l + l + m).
// Angles come from u itself (no trigonometric calls): cos/sin(m phi) by the multiple-angle
// recurrence.
void spherical_harmonics(const Vec3& u, double out[25]) {
  static const double factorial[9] = {1, 1, 2, 6, 24, 120, 720, 5040, 40320};
  static const auto normalisation = [] {
    std::array<double, 25> k{};
    for (int l = 0; l <= 4; ++l) {
      for (int m = -l; m <= l; ++m) {
        const int am = m < 0 ? -m : m;
        k[l * l + l + m] =
            std::sqrt((2 * l + 1) / (4 * M_PI) * factorial[l - am] / factorial[l + am]) *
            (m == 0 ? 1.0 : M_SQRT2);
      }
    }
    return k;
  }();
  const double x = std::clamp(u.z, -1.0, 1.0);  // cos(theta) from the up axis
  const double s = std::sqrt(std::max(0.0, 1 - x * x));
  const double cos_phi = s > 1e-12 ? u.x / s : 1.0, sin_phi = s > 1e-12 ? u.y / s : 0.0;
  double cos_m[5] = {1, cos_phi, 0, 0, 0}, sin_m[5] = {0, sin_phi, 0, 0, 0};
  for (int m = 2; m <= 4; ++m) {
    cos_m[m] = cos_m[m - 1] * cos_phi - sin_m[m - 1] * sin_phi;
    sin_m[m] = sin_m[m - 1] * cos_phi + cos_m[m - 1] * sin_phi;
  }
  double legendre[5][5] = {};
  legendre[0][0] = 1;
  for (int m = 1; m <= 4; ++m) legendre[m][m] = -(2 * m - 1) * s * legendre[m - 1][m - 1];
  for (int m = 0; m < 4; ++m) legendre[m + 1][m] = x * (2 * m + 1) * legendre[m][m];
  for (int m = 0; m <= 4; ++m) {
    for (int l = m + 2; l <= 4; ++l) {
      legendre[l][m] =
          ((2 * l - 1) * x * legendre[l - 1][m] - (l + m - 1) * legendre[l - 2][m]) / (l - m);
    }
  }
  for (int l = 0; l <= 4; ++l) {
    for (int m = -l; m <= l; ++m) {
      const int am = m < 0 ? -m : m;
      const double angular = m > 0 ? cos_m[am] : (m < 0 ? sin_m[am] : 1.0);
      out[l * l + l + m] = normalisation[l * l + l + m] * legendre[l][am] * angular;
    }
  }
}

// Whether the unit direction u is within angle `band` of the great-circle arc a->b (unit
// vectors, `normal` = unit(a x b)): compares cosines and sines, no inverse trigonometry.
bool near_arc(const Vec3& u, const Vec3& a, const Vec3& b, const Vec3& normal, double cos_band,
              double sin_band) {
  if (dot(u, a) >= cos_band || dot(u, b) >= cos_band) return true;
  const double off_plane = dot(u, normal);
  if (std::fabs(off_plane) > sin_band) return false;
  const Vec3 projected = u - normal * off_plane;
  return dot(cross(a, projected), normal) >= 0 && dot(cross(projected, b), normal) >= 0 &&
         dot(projected, a + b) > 0;
}

struct Bump {
  Vec3 centre;
  double cos_limit;  // beyond 4 widths the bump is treated as zero
  double inverse_two_sigma2;
  double amplitude;
};

Bump make_bump(double azimuth, double elevation, double width_deg, double amplitude) {
  const double sigma = width_deg * kDeg;
  return {direction(azimuth, elevation), std::cos(std::min(M_PI, 4 * sigma)),
          1.0 / (2 * sigma * sigma), amplitude};
}

double bump_value(const Bump& bump, const Vec3& u) {
  const double c = dot(bump.centre, u);
  if (c < bump.cos_limit) return 0;
  const double angle = std::acos(std::clamp(c, -1.0, 1.0));
  return bump.amplitude * std::exp(-angle * angle * bump.inverse_two_sigma2);
}

// The pathology deformations (docs/cranio-population.md): radial bumps of log r anchored on the
// canonical sutures, and a linear map about the vault centre in head-frame axes.
struct PathologyModel {
  std::vector<Bump> bumps;
  double axis_scale[3] = {1, 1, 1};
};

PathologyModel pathology_model(Pathology pathology, int side, double severity) {
  PathologyModel model;
  const double s = severity;
  const double l = side >= 0 ? 1.0 : -1.0;  // azimuth sign of the affected side
  switch (pathology) {
    case Pathology::kNone: break;
    case Pathology::kScaphocephaly:
      // No growth across the sagittal suture: narrow, compensatory length, frontal bossing and
      // an occipital "bullet".
      model.axis_scale[0] = 1 - 0.08 * s;
      model.axis_scale[1] = 1 + 0.04 * s;
      model.bumps.push_back(make_bump(0, 20, 25, 0.05 * s));
      model.bumps.push_back(make_bump(180, 10, 22, 0.07 * s));
      model.bumps.push_back(make_bump(95, 25, 30, -0.04 * s));
      model.bumps.push_back(make_bump(-95, 25, 30, -0.04 * s));
      break;
    case Pathology::kTrigonocephaly:
      // Metopic ridge and a triangular forehead: frontotemporal pinch, retruded lateral
      // supraorbital rims (the bar a fronto-orbital advancement brings forward), parietal
      // compensation. The rim retrusion's amplitude sets the interfrontal angle change to the
      // published one (docs/cranio-population.md).
      model.bumps.push_back(make_bump(45, 15, 18, -0.10 * s));
      model.bumps.push_back(make_bump(-45, 15, 18, -0.10 * s));
      model.bumps.push_back(make_bump(30, -10, 12, -0.065 * s));
      model.bumps.push_back(make_bump(-30, -10, 12, -0.065 * s));
      model.bumps.push_back(make_bump(0, 20, 8, 0.04 * s));
      model.bumps.push_back(make_bump(110, 25, 28, 0.03 * s));
      model.bumps.push_back(make_bump(-110, 25, 28, 0.03 * s));
      break;
    case Pathology::kBrachycephaly:
      // No growth across both coronal sutures: short, wide and tall, flat forehead and occiput.
      model.axis_scale[0] = 1 + 0.05 * s;
      model.axis_scale[1] = 1 - 0.06 * s;
      model.axis_scale[2] = 1 + 0.03 * s;
      model.bumps.push_back(make_bump(0, 15, 35, -0.05 * s));
      model.bumps.push_back(make_bump(180, 10, 35, -0.04 * s));
      model.bumps.push_back(make_bump(0, 90, 30, 0.04 * s));
      break;
    case Pathology::kAnteriorPlagiocephaly:
      // One coronal suture: ipsilateral forehead flattened, contralateral frontal bossing,
      // ipsilateral temporal bulge.
      model.bumps.push_back(make_bump(l * 30, 25, 22, -0.16 * s));
      model.bumps.push_back(make_bump(-l * 30, 25, 22, 0.05 * s));
      model.bumps.push_back(make_bump(l * 90, -5, 20, 0.04 * s));
      break;
    case Pathology::kPosteriorPlagiocephaly:
      // One lambdoid suture: ipsilateral occipito-parietal flattening, contralateral parietal
      // bossing, ipsilateral mastoid bulge.
      model.bumps.push_back(make_bump(l * 145, 15, 25, -0.20 * s));
      model.bumps.push_back(make_bump(-l * 120, 25, 25, 0.05 * s));
      model.bumps.push_back(make_bump(l * 130, -30, 15, 0.05 * s));
      break;
  }
  return model;
}

// The instance's map from the canonical sphere to the head frame.
class SurfaceMap {
 public:
  explicit SurfaceMap(const InstanceParameters& p) {
    for (int i = 0; i < 16; ++i) {
      features_[i] = make_bump(p.feature_azimuth[i], p.feature_elevation[i], p.feature_width[i],
                               p.feature_amplitude[i]);
    }
    for (int i = 0; i < 25; ++i) harmonics_[i] = p.harmonics[i];
    pathology_ = pathology_model(p.pathology, p.side, p.severity);
    // Head frame from the raw landmarks.
    BaseLandmarks raw;
    raw.nasion = raw_surface(landmark_direction(kNasion));
    raw.porion_left = raw_surface(landmark_direction(kPorionLeft));
    raw.porion_right = raw_surface(landmark_direction(kPorionRight));
    raw.occiput = raw_surface(landmark_direction(kOcciput));
    Diagnostics unused;
    if (head_frame(raw, &frame_, unused) != Status::kOk) valid_ = false;
  }
  bool valid() const { return valid_; }

  static Vec3 landmark_direction(int i) {
    return direction(kCanonicalLandmarks[i].azimuth, kCanonicalLandmarks[i].elevation);
  }

  void set_scale(const double scale[3]) {
    for (int k = 0; k < 3; ++k) scale_[k] = scale[k];
  }

  // The healthy surface in the raw frame.
  Vec3 raw_surface(const Vec3& u) const {
    const double a = 63.0 * (1 - 0.05 * u.y);
    const double b = u.y > 0 ? 72.0 : 80.0;
    const double h = u.z > 0 ? 70.0 : 58.0;
    const double q = (u.x / a) * (u.x / a) + (u.y / b) * (u.y / b) + (u.z / h) * (u.z / h);
    double log_r = 0;
    for (const Bump& bump : features_) log_r += bump_value(bump, u);
    double y[25];
    spherical_harmonics(u, y);
    for (int i = 4; i < 25; ++i) log_r += harmonics_[i] * y[i];
    return u * (std::exp(log_r) / std::sqrt(q));
  }

  Vec3 to_head(const Vec3& raw) const {
    const Vec3 d = raw - frame_.origin;
    return {scale_[0] * dot(d, frame_.lateral), scale_[1] * dot(d, frame_.forward),
            scale_[2] * dot(d, frame_.up)};
  }

  Vec3 pathological(const Vec3& healthy, double log_m) const {
    const Vec3 c = to_head({0, 0, 0});
    const Vec3 d = (healthy - c) * std::exp(log_m);
    return c + Vec3{pathology_.axis_scale[0] * d.x, pathology_.axis_scale[1] * d.y,
                    pathology_.axis_scale[2] * d.z};
  }

  Vec3 evaluate(const Vec3& u) const {
    const Vec3 healthy = to_head(raw_surface(u));
    if (pathology_.bumps.empty() && pathology_.axis_scale[0] == 1 &&
        pathology_.axis_scale[1] == 1 && pathology_.axis_scale[2] == 1) {
      return healthy;
    }
    double log_m = 0;
    for (const Bump& bump : pathology_.bumps) log_m += bump_value(bump, u);
    return pathological(healthy, log_m);
  }

  // An interior raw point (sella): the linear part of the pathology only.
  Vec3 evaluate_interior(const Vec3& raw) const { return pathological(to_head(raw), 0); }

 private:
  Bump features_[16];
  double harmonics_[25] = {};
  PathologyModel pathology_;
  HeadFrame frame_;
  double scale_[3] = {1, 1, 1};
  bool valid_ = true;
};

// ---- Tessellation: a geodesic sphere of frequency n, rotated and jittered ----

struct WorkMesh {
  std::vector<Vec3> u;  // canonical directions
  std::vector<Vec3> p;  // positions
  std::vector<uint32_t> triangles;
  std::vector<uint8_t> locked;  // on a cut or a landmark: never moved
  std::vector<uint8_t> label;   // per face, inherited through splits
};

void geodesic_sphere(int n, std::vector<Vec3>* vertices, std::vector<uint32_t>* triangles) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  const double ico[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                             {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                             {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  const uint32_t faces[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                 {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                 {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                 {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  vertices->clear();
  triangles->clear();
  Vec3 corner[12];
  for (int i = 0; i < 12; ++i) {
    corner[i] = unit(Vec3{ico[i][0], ico[i][1], ico[i][2]});
    vertices->push_back(corner[i]);
  }
  std::unordered_map<uint32_t, uint32_t> edge_base;  // key lo*12+hi -> first interior vertex
  auto edge_vertex = [&](uint32_t a, uint32_t b, int k) -> uint32_t {
    if (k == 0) return a;
    if (k == n) return b;
    const uint32_t lo = std::min(a, b), hi = std::max(a, b);
    const int kk = a < b ? k : n - k;
    const uint32_t key = lo * 12 + hi;
    auto found = edge_base.find(key);
    if (found == edge_base.end()) {
      const uint32_t base = static_cast<uint32_t>(vertices->size());
      for (int j = 1; j < n; ++j) {
        vertices->push_back(unit(corner[lo] * (n - j) + corner[hi] * j));
      }
      found = edge_base.emplace(key, base).first;
    }
    return found->second + static_cast<uint32_t>(kk - 1);
  };
  std::vector<uint32_t> grid;
  for (const auto& f : faces) {
    const Vec3 &A = corner[f[0]], &B = corner[f[1]], &C = corner[f[2]];
    grid.assign(static_cast<size_t>((n + 1) * (n + 1)), 0);
    auto at = [&](int i, int j) -> uint32_t& { return grid[static_cast<size_t>(i * (n + 1) + j)]; };
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; i + j <= n; ++j) {
        if (j == 0) {
          at(i, j) = edge_vertex(f[0], f[1], i);
        } else if (i == 0) {
          at(i, j) = edge_vertex(f[0], f[2], j);
        } else if (i + j == n) {
          at(i, j) = edge_vertex(f[1], f[2], j);
        } else {
          at(i, j) = static_cast<uint32_t>(vertices->size());
          vertices->push_back(unit(A * (n - i - j) + B * i + C * j));
        }
      }
    }
    for (int i = 0; i < n; ++i) {
      for (int j = 0; i + j < n; ++j) {
        triangles->insert(triangles->end(), {at(i, j), at(i + 1, j), at(i, j + 1)});
        if (i + j < n - 1) {
          triangles->insert(triangles->end(), {at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)});
        }
      }
    }
  }
}

Vec3 rotate(const double r[9], const Vec3& v) {
  return {r[0] * v.x + r[1] * v.y + r[2] * v.z, r[3] * v.x + r[4] * v.y + r[5] * v.z,
          r[6] * v.x + r[7] * v.y + r[8] * v.z};
}

void random_rotation(Random& random, double r[9]) {
  // Uniform unit quaternion (Shoemake).
  const double u1 = random.uniform(), u2 = random.uniform(), u3 = random.uniform();
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  const double w = a * std::sin(2 * M_PI * u2), x = a * std::cos(2 * M_PI * u2);
  const double y = b * std::sin(2 * M_PI * u3), z = b * std::cos(2 * M_PI * u3);
  const double m[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
                       2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                       2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
  for (int i = 0; i < 9; ++i) r[i] = m[i];
}

// ---- Fold checks in the parameter domain ----

bool positively_oriented(const Vec3& a, const Vec3& b, const Vec3& c) {
  return dot(cross(b - a, c - a), a + b + c) > 0;
}

// Faces around each vertex (CSR).
struct VertexFaces {
  std::vector<uint32_t> offset, faces;
};
VertexFaces vertex_faces(const std::vector<uint32_t>& triangles, size_t vertex_count) {
  VertexFaces out;
  out.offset.assign(vertex_count + 1, 0);
  for (uint32_t v : triangles) ++out.offset[v + 1];
  for (size_t v = 0; v < vertex_count; ++v) out.offset[v + 1] += out.offset[v];
  out.faces.resize(triangles.size());
  std::vector<uint32_t> fill(out.offset.begin(), out.offset.end() - 1);
  for (size_t i = 0; i < triangles.size(); ++i) {
    out.faces[fill[triangles[i]]++] = static_cast<uint32_t>(i / 3);
  }
  return out;
}

// Whether moving vertex v to direction u keeps all its faces unfolded.
bool move_keeps_orientation(const std::vector<Vec3>& directions,
                            const std::vector<uint32_t>& triangles, const VertexFaces& incidence,
                            uint32_t v, const Vec3& u) {
  for (uint32_t k = incidence.offset[v]; k < incidence.offset[v + 1]; ++k) {
    const uint32_t* t = &triangles[3 * incidence.faces[k]];
    Vec3 corner[3];
    for (int j = 0; j < 3; ++j) corner[j] = t[j] == v ? u : directions[t[j]];
    if (!positively_oriented(corner[0], corner[1], corner[2])) return false;
  }
  return true;
}

// ---- Cutting by a signed function of position ----

using SignedFunction = std::function<double(const Vec3&)>;

Vec3 arc_point(const Vec3& a, const Vec3& b, double t) { return unit(a * (1 - t) + b * t); }

// The canonical direction between ua and ub where g(F(u)) = 0 (ga > 0 > gb or the reverse).
Vec3 find_zero(const SurfaceMap& map, const SignedFunction& g, const Vec3& ua, const Vec3& ub,
               double ga) {
  double lo = 0, hi = 1;
  const bool a_positive = ga > 0;
  for (int iteration = 0; iteration < 52 && hi - lo > 1e-13; ++iteration) {
    const double mid = 0.5 * (lo + hi);
    const double gm = g(map.evaluate(arc_point(ua, ub, mid)));
    if ((gm > 0) == a_positive) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return arc_point(ua, ub, 0.5 * (lo + hi));
}

// Splits every face crossing g = 0 into pieces on one side; new vertices lie on the surface and
// on the zero set. Vertices within `snap` (fraction of an edge) of the zero set are first moved
// onto it, so the cut makes no slivers. Faces of the negative side are dropped when
// `discard_negative`; `side` gets +1/-1 per resulting face.
void split_mesh(WorkMesh& mesh, const SurfaceMap& map, const SignedFunction& g,
                bool discard_negative, double epsilon, std::vector<int8_t>* side) {
  const size_t nv = mesh.u.size();
  std::vector<double> s(nv);
  for (size_t v = 0; v < nv; ++v) {
    s[v] = g(mesh.p[v]);
    if (std::fabs(s[v]) < epsilon) s[v] = 0;
  }
  constexpr double kSnap = 0.2;
  std::vector<uint8_t> moved(nv, 0);
  const VertexFaces incidence = vertex_faces(mesh.triangles, nv);
  for (size_t f = 0; f < mesh.triangles.size(); f += 3) {
    for (int e = 0; e < 3; ++e) {
      const uint32_t a = mesh.triangles[f + e], b = mesh.triangles[f + (e + 1) % 3];
      if (!((s[a] > 0 && s[b] < 0) || (s[a] < 0 && s[b] > 0))) continue;
      const double t = s[a] / (s[a] - s[b]);
      const uint32_t target = t < kSnap ? a : (t > 1 - kSnap ? b : UINT32_MAX);
      if (target == UINT32_MAX || mesh.locked[target] || moved[target]) continue;
      const uint32_t other = target == a ? b : a;
      const Vec3 u = find_zero(map, g, mesh.u[target], mesh.u[other], s[target]);
      if (!move_keeps_orientation(mesh.u, mesh.triangles, incidence, target, u)) continue;
      mesh.u[target] = u;
      mesh.p[target] = map.evaluate(mesh.u[target]);
      s[target] = 0;
      moved[target] = 1;
    }
  }
  for (size_t v = 0; v < nv; ++v) {
    if (s[v] == 0) mesh.locked[v] = 1;
  }
  std::unordered_map<uint64_t, uint32_t> crossing;
  auto crossing_vertex = [&](uint32_t a, uint32_t b) {
    const uint64_t key = (static_cast<uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
    auto found = crossing.find(key);
    if (found != crossing.end()) return found->second;
    const Vec3 u = find_zero(map, g, mesh.u[a], mesh.u[b], s[a]);
    mesh.u.push_back(u);
    mesh.p.push_back(map.evaluate(u));
    mesh.locked.push_back(1);
    s.push_back(0);
    const uint32_t id = static_cast<uint32_t>(mesh.u.size() - 1);
    crossing.emplace(key, id);
    return id;
  };
  std::vector<uint32_t> triangles;
  std::vector<uint8_t> labels;
  side->clear();
  auto emit = [&](const uint32_t* polygon, int count, int8_t which, uint8_t label) {
    if (count < 3 || (discard_negative && which < 0)) return;
    if (count == 3) {
      triangles.insert(triangles.end(), {polygon[0], polygon[1], polygon[2]});
      labels.push_back(label);
      side->push_back(which);
      return;
    }
    // A quad: split along the shorter diagonal.
    const double d02 = norm(mesh.p[polygon[0]] - mesh.p[polygon[2]]);
    const double d13 = norm(mesh.p[polygon[1]] - mesh.p[polygon[3]]);
    const int k = d02 <= d13 ? 0 : 1;
    triangles.insert(triangles.end(), {polygon[k], polygon[k + 1], polygon[(k + 2) % 4]});
    triangles.insert(triangles.end(), {polygon[k], polygon[(k + 2) % 4], polygon[(k + 3) % 4]});
    labels.insert(labels.end(), {label, label});
    side->insert(side->end(), {which, which});
  };
  for (size_t f = 0; f < mesh.triangles.size(); f += 3) {
    const uint32_t* t = &mesh.triangles[f];
    const uint8_t label = mesh.label[f / 3];
    const bool any_positive = s[t[0]] > 0 || s[t[1]] > 0 || s[t[2]] > 0;
    const bool any_negative = s[t[0]] < 0 || s[t[1]] < 0 || s[t[2]] < 0;
    if (!(any_positive && any_negative)) {
      emit(t, 3, any_negative ? -1 : 1, label);
      continue;
    }
    uint32_t positive[4], negative[4];
    int np = 0, nn = 0;
    for (int e = 0; e < 3; ++e) {
      const uint32_t a = t[e], b = t[(e + 1) % 3];
      if (s[a] >= 0) positive[np++] = a;
      if (s[a] <= 0) negative[nn++] = a;
      if ((s[a] > 0 && s[b] < 0) || (s[a] < 0 && s[b] > 0)) {
        const uint32_t x = crossing_vertex(a, b);
        positive[np++] = x;
        negative[nn++] = x;
      }
    }
    emit(positive, np, 1, label);
    emit(negative, nn, -1, label);
  }
  mesh.triangles.swap(triangles);
  mesh.label.swap(labels);
}

// Drops vertices no face uses and renumbers.
void compact(WorkMesh& mesh) {
  std::vector<uint32_t> remap(mesh.u.size(), UINT32_MAX);
  WorkMesh out;
  for (uint32_t& v : mesh.triangles) {
    if (remap[v] == UINT32_MAX) {
      remap[v] = static_cast<uint32_t>(out.u.size());
      out.u.push_back(mesh.u[v]);
      out.p.push_back(mesh.p[v]);
      out.locked.push_back(mesh.locked[v]);
    }
    v = remap[v];
  }
  mesh.u.swap(out.u);
  mesh.p.swap(out.p);
  mesh.locked.swap(out.locked);
}

// The lower boundary: the surface above the two half-planes hinged on the porion line, one
// through the nasion and one through the occiput (the thesis's cutting planes). The function is
// the angle to the nearer half-plane around the hinge, times the distance from the hinge.
SignedFunction base_cut(const Vec3& porion_left, const Vec3& porion_right, const Vec3& nasion,
                        const Vec3& occiput) {
  const Vec3 origin = (porion_left + porion_right) * 0.5;
  const Vec3 axis = unit(porion_left - porion_right);
  Vec3 e1 = nasion - origin;
  e1 = unit(e1 - axis * dot(e1, axis));
  const Vec3 e2 = cross(axis, e1);  // up, towards the vault
  const Vec3 o = occiput - origin;
  double span = std::atan2(dot(o, e2), dot(o, e1));
  if (span < 0) span += 2 * M_PI;
  const double cut_middle = span + (2 * M_PI - span) / 2;
  return [=](const Vec3& p) {
    const Vec3 d = p - origin;
    const double a = dot(d, e1), b = dot(d, e2);
    double psi = std::atan2(b, a);
    if (psi < 0) psi += 2 * M_PI;
    if (psi >= cut_middle) psi -= 2 * M_PI;
    return std::hypot(a, b) * std::min(psi, span - psi);
  };
}

SignedFunction plane_function(const Vec3& point, const Vec3& normal) {
  return [=](const Vec3& p) { return dot(p - point, normal); };
}

struct Cap {
  WorkMesh mesh;
  std::vector<int64_t> landmark_vertex;  // per kCanonicalLandmarks entry, -1 if cut away
  Vec3 sella;
};

// Snaps the nearest vertex to each canonical landmark (locking it), evaluates, cuts the base.
Cap build_cap(const SurfaceMap& map, WorkMesh mesh) {
  Cap cap;
  const size_t landmark_count = sizeof kCanonicalLandmarks / sizeof kCanonicalLandmarks[0];
  std::vector<uint32_t> snapped(landmark_count);
  mesh.locked.assign(mesh.u.size(), 0);
  for (size_t i = 0; i < landmark_count; ++i) {
    const Vec3 u = SurfaceMap::landmark_direction(static_cast<int>(i));
    uint32_t best = 0;
    double best_dot = -2;
    for (uint32_t v = 0; v < mesh.u.size(); ++v) {
      const double d = dot(u, mesh.u[v]);
      if (d > best_dot) {
        best_dot = d;
        best = v;
      }
    }
    // Move the nearest vertex onto the landmark when that folds nothing; otherwise split the
    // face that contains the landmark direction into three.
    const VertexFaces incidence = vertex_faces(mesh.triangles, mesh.u.size());
    if (!mesh.locked[best] && move_keeps_orientation(mesh.u, mesh.triangles, incidence, best, u)) {
      mesh.u[best] = u;
    } else {
      size_t containing = SIZE_MAX;
      for (size_t f = 0; f < mesh.triangles.size() && containing == SIZE_MAX; f += 3) {
        const Vec3& a = mesh.u[mesh.triangles[f]];
        const Vec3& b = mesh.u[mesh.triangles[f + 1]];
        const Vec3& c = mesh.u[mesh.triangles[f + 2]];
        if (dot(cross(a, b), u) >= 0 && dot(cross(b, c), u) >= 0 && dot(cross(c, a), u) >= 0 &&
            dot(u, a + b + c) > 0) {
          containing = f;
        }
      }
      best = static_cast<uint32_t>(mesh.u.size());
      mesh.u.push_back(u);
      mesh.locked.push_back(0);
      if (containing != SIZE_MAX) {
        const uint32_t a = mesh.triangles[containing], b = mesh.triangles[containing + 1],
                       c = mesh.triangles[containing + 2];
        mesh.triangles[containing + 2] = best;  // (a, b, new)
        mesh.triangles.insert(mesh.triangles.end(), {b, c, best, c, a, best});
      }
    }
    mesh.locked[best] = 1;
    snapped[i] = best;
  }
  mesh.p.resize(mesh.u.size());
  for (size_t v = 0; v < mesh.u.size(); ++v) mesh.p[v] = map.evaluate(mesh.u[v]);
  mesh.label.assign(mesh.triangles.size() / 3, 0);
  const Vec3 nasion = mesh.p[snapped[kNasion]], occiput = mesh.p[snapped[kOcciput]];
  const Vec3 pl = mesh.p[snapped[kPorionLeft]], pr = mesh.p[snapped[kPorionRight]];
  // Tag the landmark vertices through the cut and compaction via a side table.
  std::vector<Vec3> landmark_u(landmark_count);
  for (size_t i = 0; i < landmark_count; ++i) landmark_u[i] = mesh.u[snapped[i]];
  std::vector<int8_t> side;
  split_mesh(mesh, map, base_cut(pl, pr, nasion, occiput), true, 1e-9, &side);
  compact(mesh);
  cap.landmark_vertex.assign(landmark_count, -1);
  for (size_t v = 0; v < mesh.u.size(); ++v) {
    for (size_t i = 0; i < landmark_count; ++i) {
      if (mesh.u[v].x == landmark_u[i].x && mesh.u[v].y == landmark_u[i].y &&
          mesh.u[v].z == landmark_u[i].z) {
        cap.landmark_vertex[i] = static_cast<int64_t>(v);
      }
    }
  }
  cap.sella = map.evaluate_interior(kSellaRaw);
  cap.mesh = std::move(mesh);
  return cap;
}

TriangleMesh to_triangle_mesh(const WorkMesh& mesh) {
  TriangleMesh out;
  out.positions.reserve(3 * mesh.p.size());
  for (const Vec3& p : mesh.p) {
    out.positions.insert(out.positions.end(), {static_cast<float>(p.x), static_cast<float>(p.y),
                                               static_cast<float>(p.z)});
  }
  out.triangles = mesh.triangles;
  return out;
}

BaseLandmarks base_landmarks(const Cap& cap, const double scale[3]) {
  auto at = [&](int i) {
    const Vec3& p = cap.mesh.p[static_cast<size_t>(cap.landmark_vertex[i])];
    return Vec3{p.x * scale[0], p.y * scale[1], p.z * scale[2]};
  };
  BaseLandmarks lm;
  lm.nasion = at(kNasion);
  lm.porion_left = at(kPorionLeft);
  lm.porion_right = at(kPorionRight);
  lm.occiput = at(kOcciput);
  return lm;
}

// Measures the cap with its positions scaled per axis (exact: the cut commutes with the scaling).
Status measure_scaled(const Cap& cap, const double scale[3], Measurements* m, Diagnostics& diag) {
  TriangleMesh mesh;
  mesh.positions.reserve(3 * cap.mesh.p.size());
  for (const Vec3& p : cap.mesh.p) {
    mesh.positions.insert(mesh.positions.end(),
                          {static_cast<float>(p.x * scale[0]), static_cast<float>(p.y * scale[1]),
                           static_cast<float>(p.z * scale[2])});
  }
  mesh.triangles = cap.mesh.triangles;
  return measure_head(mesh.view(), base_landmarks(cap, scale), m, diag);
}

// Axis scales that give the healthy shape its target width, length and height (and, in the WHO
// size model, its target head circumference by a final uniform factor).
Status calibrate(const InstanceParameters& healthy, double scale[3], Diagnostics& diag) {
  SurfaceMap map(healthy);
  if (!map.valid()) {
    return diag.fail(Status::kInternal, "population: instance %u has degenerate raw landmarks",
                     healthy.index);
  }
  WorkMesh sphere;
  geodesic_sphere(30, &sphere.u, &sphere.triangles);
  const Cap cap = build_cap(map, std::move(sphere));
  for (int i = 0; i < 4; ++i) {
    if (cap.landmark_vertex[i] < 0) {
      return diag.fail(Status::kInternal, "population: landmark %s was cut away",
                       kCanonicalLandmarks[i].name);
    }
  }
  scale[0] = scale[1] = scale[2] = 1;
  Measurements m;
  for (int iteration = 0; iteration < 4; ++iteration) {
    SSM_TRY(measure_scaled(cap, scale, &m, diag));
    scale[0] *= healthy.target_width / m.max_width;
    scale[1] *= healthy.target_length / m.max_length;
    scale[2] *= healthy.target_height / m.vertex_height;
  }
  if (healthy.target_head_circumference > 0) {
    SSM_TRY(measure_scaled(cap, scale, &m, diag));
    const double k = healthy.target_head_circumference / m.head_circumference;
    for (int i = 0; i < 3; ++i) scale[i] *= k;
  }
  return Status::kOk;
}

// Mean and SD of the WHO median head circumference over the age range (uniform, both sexes):
// they standardise the age effect on size in the norms model.
void who_median_moments(double* mean, double* sd) {
  double sum = 0, sum2 = 0;
  int count = 0;
  for (int sex = 0; sex < 2; ++sex) {
    for (int k = 0; k <= 2300; ++k) {
      const double hc = who_head_circumference_mm(static_cast<Sex>(sex), 1 + k * 0.01, 0);
      sum += hc;
      sum2 += hc * hc;
      ++count;
    }
  }
  *mean = sum / count;
  *sd = std::sqrt(std::max(0.0, sum2 / count - *mean * *mean));
}

constexpr double kCentileZ[5] = {-1.880793608, -1.036433389, 0.0, 1.036433389, 1.880793608};

void who_centiles_mm(Sex sex, double age_months, double out[5]) {
  const double age = std::clamp(age_months, 1.0, 24.0);
  const int lo = std::min(static_cast<int>(std::floor(age)), 23);
  const double f = age - lo;
  const int s = sex == Sex::kMale ? 1 : 0;
  for (int c = 0; c < 5; ++c) {
    out[c] = 10.0 * (kWhoHeadCircumferenceCm[s][lo - 1][c] * (1 - f) +
                     kWhoHeadCircumferenceCm[s][lo][c] * f);
  }
}

}  // namespace

const char* pathology_name(Pathology pathology) {
  switch (pathology) {
    case Pathology::kNone: return "none";
    case Pathology::kScaphocephaly: return "scaphocephaly";
    case Pathology::kTrigonocephaly: return "trigonocephaly";
    case Pathology::kBrachycephaly: return "brachycephaly";
    case Pathology::kAnteriorPlagiocephaly: return "anterior_plagiocephaly";
    case Pathology::kPosteriorPlagiocephaly: return "posterior_plagiocephaly";
  }
  return "unknown";
}

const char* pathology_suture(Pathology pathology) {
  switch (pathology) {
    case Pathology::kNone: return "none";
    case Pathology::kScaphocephaly: return "sagittal";
    case Pathology::kTrigonocephaly: return "metopic";
    case Pathology::kBrachycephaly: return "bicoronal";
    case Pathology::kAnteriorPlagiocephaly: return "unicoronal";
    case Pathology::kPosteriorPlagiocephaly: return "unilambdoid";
  }
  return "unknown";
}

const char* region_name(int region) {
  static const char* const names[kRegionCount] = {"left_orbital", "right_orbital", "left_upper",
                                                  "right_upper"};
  return region >= 0 && region < kRegionCount ? names[region] : "unknown";
}

double who_head_circumference_mm(Sex sex, double age_months, double z) {
  double c[5];
  who_centiles_mm(sex, age_months, c);
  if (z <= kCentileZ[0])
    return c[0] + (z - kCentileZ[0]) * (c[1] - c[0]) / (kCentileZ[1] - kCentileZ[0]);
  for (int k = 0; k < 4; ++k) {
    if (z <= kCentileZ[k + 1]) {
      return c[k] + (z - kCentileZ[k]) * (c[k + 1] - c[k]) / (kCentileZ[k + 1] - kCentileZ[k]);
    }
  }
  return c[4] + (z - kCentileZ[4]) * (c[4] - c[3]) / (kCentileZ[4] - kCentileZ[3]);
}

double who_head_circumference_z(Sex sex, double age_months, double hc) {
  double c[5];
  who_centiles_mm(sex, age_months, c);
  if (hc <= c[0]) return kCentileZ[0] + (hc - c[0]) * (kCentileZ[1] - kCentileZ[0]) / (c[1] - c[0]);
  for (int k = 0; k < 4; ++k) {
    if (hc <= c[k + 1]) {
      return kCentileZ[k] + (hc - c[k]) * (kCentileZ[k + 1] - kCentileZ[k]) / (c[k + 1] - c[k]);
    }
  }
  return kCentileZ[4] + (hc - c[4]) * (kCentileZ[4] - kCentileZ[3]) / (c[4] - c[3]);
}

Status sample_instance_parameters(const PopulationOptions& options, uint32_t index,
                                  InstanceParameters* out, Diagnostics& diag) {
  if (options.min_frequency < 8 || options.max_frequency > 120 ||
      options.min_frequency > options.max_frequency) {
    return diag.fail(Status::kInvalidArgument,
                     "population: frequency range %d..%d is not within "
                     "8..120 (min <= max)",
                     options.min_frequency, options.max_frequency);
  }
  if (!(options.jitter >= 0 && options.jitter <= 0.35)) {
    return diag.fail(Status::kInvalidArgument, "population: jitter %g is not in 0..0.35",
                     options.jitter);
  }
  InstanceParameters p;
  p.index = index;
  p.stream_seed = splitmix64(splitmix64(options.seed) ^ (0x5ca1ab1eULL + index));
  Random random(p.stream_seed);
  const InfantNorms& norms = kInfantNorms;
  p.sex = random.uniform() < 0.5 ? Sex::kFemale : Sex::kMale;
  p.age_months = 1 + 23 * random.uniform();
  // Correlations (docs): length with the age effect 0.8; cephalic index with length -0.43 (what
  // the published means and SDs of width = CI * length / 100 imply); height with length 0.6.
  const double z_ci_free = random.clamped_normal(3.5);
  const double z_length_free = random.clamped_normal(3.5);
  const double z_height_free = random.clamped_normal(3.5);
  const double z_hc = random.clamped_normal(3.0);
  constexpr double kAgeLink = 0.8, kCiLength = -0.43, kHeightLength = 0.6;
  if (options.size_model == SizeModel::kPublishedNorms) {
    static const std::array<double, 2> age_moments = [] {
      std::array<double, 2> m{};
      who_median_moments(&m[0], &m[1]);
      return m;
    }();
    const double mean = age_moments[0], sd = age_moments[1];
    const double z_age = (who_head_circumference_mm(p.sex, p.age_months, 0) - mean) / sd;
    const double z_length = kAgeLink * z_age + std::sqrt(1 - kAgeLink * kAgeLink) * z_length_free;
    const double z_ci = kCiLength * z_length + std::sqrt(1 - kCiLength * kCiLength) * z_ci_free;
    const double z_height =
        kHeightLength * z_length + std::sqrt(1 - kHeightLength * kHeightLength) * z_height_free;
    p.target_length = norms.length_mean + norms.length_sd * z_length;
    const double ci = norms.cephalic_index_mean + norms.cephalic_index_sd * z_ci;
    p.target_width = ci * p.target_length / 100.0;
    p.target_height = norms.height_mean + norms.height_sd * z_height;
  } else {
    const double ci = norms.cephalic_index_mean + norms.cephalic_index_sd * z_ci_free;
    p.target_length = norms.length_mean;
    p.target_width = ci * p.target_length / 100.0;
    // Height in proportion to length, with the spread the norms leave after size (SD ~6 %).
    p.target_height =
        norms.height_mean / norms.length_mean * p.target_length * (1 + 0.06 * z_height_free);
    p.target_head_circumference = who_head_circumference_mm(p.sex, p.age_months, z_hc);
  }
  // Individual anatomy: feature amplitudes +-25 %, centres +-3 deg, widths +-10 %.
  // Left/right twins (entries i, i+1 with mirrored azimuths) share 80 % of their variance, so
  // healthy asymmetry stays small.
  double shared[4] = {};
  for (int i = 0; i < 16; ++i) {
    const FeatureSpec& f = kFeatures[i];
    const bool right_twin = i > 0 && kFeatures[i - 1].azimuth == -f.azimuth && f.azimuth < 0;
    const bool left_twin = i + 1 < 16 && kFeatures[i + 1].azimuth == -f.azimuth && f.azimuth > 0;
    double z[4];
    for (double& value : z) value = random.clamped_normal(3);
    if (left_twin) {
      for (int k = 0; k < 4; ++k) shared[k] = z[k];
    }
    if (left_twin || right_twin) {
      for (int k = 0; k < 4; ++k) z[k] = 0.894 * shared[k] + 0.447 * z[k];
    }
    const double mirror = right_twin ? -1.0 : 1.0;  // a shared azimuth shift mirrors
    p.feature_amplitude[i] = f.amplitude * (1 + 0.25 * z[0]);
    p.feature_azimuth[i] = f.azimuth + mirror * 3 * z[1];
    p.feature_elevation[i] = f.elevation + 3 * z[2];
    p.feature_width[i] = f.width_deg * (1 + 0.10 * z[3]);
  }
  // Smooth individual variation: spherical harmonics of degree 2..4, SD 0.03 / (l - 1).
  // Terms odd under left-right mirroring (cos m phi with odd m, sin m phi with even m; phi from
  // the lateral axis) get a third of that: healthy heads are nearly symmetric (CVAI ~1-2 %).
  for (int l = 2; l <= 4; ++l) {
    for (int m = -l; m <= l; ++m) {
      const int am = m < 0 ? -m : m;
      const bool mirror_odd = m > 0 ? (am % 2 == 1) : (m < 0 && am % 2 == 0);
      p.harmonics[l * l + l + m] = (mirror_odd ? 0.01 : 0.03) / (l - 1) * random.clamped_normal(3);
    }
  }
  p.frequency = options.min_frequency +
                static_cast<int>(random.bits() % static_cast<uint64_t>(options.max_frequency -
                                                                       options.min_frequency + 1));
  random_rotation(random, p.rotation);
  p.tessellation_seed = random.bits();
  *out = p;
  return Status::kOk;
}

Status pathological_parameters(const PopulationOptions& options, const InstanceParameters& healthy,
                               Pathology pathology, uint32_t variant, InstanceParameters* out,
                               Diagnostics& diag) {
  if (pathology == Pathology::kNone || static_cast<int>(pathology) < 0 ||
      static_cast<int>(pathology) >= kPathologyCount) {
    return diag.fail(Status::kInvalidArgument, "population: %d is not a pathology",
                     static_cast<int>(pathology));
  }
  InstanceParameters p = healthy;
  p.stream_seed = splitmix64(healthy.stream_seed ^ splitmix64(0x9a70ULL + 16 * variant +
                                                              static_cast<uint64_t>(pathology)));
  Random random(p.stream_seed);
  p.pathology = pathology;
  p.side = random.uniform() < 0.5 ? 1 : -1;
  p.severity = 0.8 + 0.5 * random.uniform();
  p.frequency = options.min_frequency +
                static_cast<int>(random.bits() % static_cast<uint64_t>(options.max_frequency -
                                                                       options.min_frequency + 1));
  random_rotation(random, p.rotation);
  p.tessellation_seed = random.bits();
  *out = p;
  return Status::kOk;
}

Status generate_instance(const PopulationOptions& options, const InstanceParameters& parameters,
                         Instance* out, Diagnostics& diag) {
  if (parameters.frequency < 8 || parameters.frequency > 120) {
    return diag.fail(Status::kInvalidArgument, "population: frequency %d is not in 8..120",
                     parameters.frequency);
  }
  Instance instance;
  instance.parameters = parameters;
  InstanceParameters healthy = parameters;
  healthy.pathology = Pathology::kNone;
  SSM_TRY(calibrate(healthy, instance.scale, diag));
  SurfaceMap map(parameters);
  map.set_scale(instance.scale);

  // Tessellation: rotated, jittered geodesic sphere.
  WorkMesh sphere;
  geodesic_sphere(parameters.frequency, &sphere.u, &sphere.triangles);
  Random random(parameters.tessellation_seed);
  const double edge = 1.1071487 / parameters.frequency;  // icosahedron edge angle / n
  for (Vec3& u : sphere.u) {
    u = rotate(parameters.rotation, u);
    // Uniform in a disc of the tangent plane.
    const Vec3 helper = std::fabs(u.z) < 0.9 ? Vec3{0, 0, 1} : Vec3{1, 0, 0};
    const Vec3 t1 = unit(cross(u, helper)), t2 = cross(u, t1);
    const double radius = options.jitter * edge * std::sqrt(random.uniform());
    const double angle = 2 * M_PI * random.uniform();
    u = unit(u + (t1 * (radius * std::cos(angle)) + t2 * (radius * std::sin(angle))));
  }
  Cap cap = build_cap(map, std::move(sphere));
  WorkMesh& mesh = cap.mesh;
  for (int i = 0; i < 4; ++i) {
    if (cap.landmark_vertex[i] < 0) {
      return diag.fail(Status::kInternal, "population: landmark %s was cut away",
                       kCanonicalLandmarks[i].name);
    }
  }
  auto landmark = [&](int i) { return mesh.p[static_cast<size_t>(cap.landmark_vertex[i])]; };
  const Vec3 nasion = landmark(kNasion), occiput = landmark(kOcciput);
  // Region cuts: the mid-sagittal plane through nasion, sella and occiput, then the coronal plane
  // through the sella perpendicular to it and to the nasion-occiput line.
  Vec3 sagittal_normal = cross(cap.sella - nasion, occiput - nasion);
  if (dot(sagittal_normal, landmark(kPorionLeft) - landmark(kPorionRight)) < 0) {
    sagittal_normal = sagittal_normal * -1;
  }
  sagittal_normal = unit(sagittal_normal);
  Vec3 coronal_normal = nasion - occiput;
  coronal_normal = unit(coronal_normal - sagittal_normal * dot(coronal_normal, sagittal_normal));
  const SignedFunction sagittal = plane_function(nasion, sagittal_normal);
  const SignedFunction coronal = plane_function(cap.sella, coronal_normal);
  std::vector<int8_t> side;
  split_mesh(mesh, map, sagittal, false, 1e-9, &side);
  for (size_t f = 0; f < side.size(); ++f) mesh.label[f] = side[f] > 0 ? 0 : 1;
  split_mesh(mesh, map, coronal, false, 1e-9, &side);
  instance.face_region.resize(side.size());
  for (size_t f = 0; f < side.size(); ++f) {
    instance.face_region[f] = static_cast<uint8_t>(mesh.label[f] + (side[f] > 0 ? 0 : 2));
  }
  // Every face must keep its orientation in the parameter domain (no folds from jitter/snaps).
  for (size_t f = 0; f < mesh.triangles.size(); f += 3) {
    const Vec3& a = mesh.u[mesh.triangles[f]];
    const Vec3& b = mesh.u[mesh.triangles[f + 1]];
    const Vec3& c = mesh.u[mesh.triangles[f + 2]];
    if (!positively_oriented(a, b, c)) {
      return diag.fail(Status::kInternal,
                       "population: instance %u face %zu is folded in the "
                       "parameter domain",
                       parameters.index, f / 3);
    }
  }
  instance.mesh = to_triangle_mesh(mesh);
  instance.canonical.reserve(3 * mesh.u.size());
  for (const Vec3& u : mesh.u) instance.canonical.insert(instance.canonical.end(), {u.x, u.y, u.z});

  // Regions as vertex sets (border vertices belong to both sides).
  const size_t nv = mesh.u.size();
  std::vector<uint8_t> in_region(kRegionCount * nv, 0);
  for (size_t f = 0; f < instance.face_region.size(); ++f) {
    for (int k = 0; k < 3; ++k)
      in_region[instance.face_region[f] * nv + mesh.triangles[3 * f + k]] = 1;
  }
  for (int r = 0; r < kRegionCount; ++r) {
    NamedRegion region;
    region.name = region_name(r);
    for (uint32_t v = 0; v < nv; ++v) {
      if (in_region[r * nv + v]) region.vertices.push_back(v);
    }
    instance.regions.push_back(std::move(region));
  }
  // Suture bands (2 mm either side of the canonical suture curve) and the fontanelles, whose
  // size shrinks with age (anterior closes by ~18 months, posterior by ~2 months).
  const double mean_radius =
      0.25 * (instance.scale[0] * 63 + instance.scale[1] * 76 + instance.scale[2] * 64 + 63);
  const double band = 2.0 / mean_radius;
  for (const SutureSpec& suture : kSutures) {
    NamedRegion region;
    region.name = suture.name;
    Vec3 nodes[5], normals[4];
    for (int k = 0; k < suture.count; ++k)
      nodes[k] = direction(suture.nodes[k][0], suture.nodes[k][1]);
    for (int k = 0; k + 1 < suture.count; ++k) normals[k] = unit(cross(nodes[k], nodes[k + 1]));
    const double cos_band = std::cos(band), sin_band = std::sin(band);
    for (uint32_t v = 0; v < nv; ++v) {
      for (int k = 0; k + 1 < suture.count; ++k) {
        if (near_arc(mesh.u[v], nodes[k], nodes[k + 1], normals[k], cos_band, sin_band)) {
          region.vertices.push_back(v);
          break;
        }
      }
    }
    instance.sutures.push_back(std::move(region));
  }
  const struct {
    const char* name;
    int landmark;
    double radius_mm;
  } fontanelles[] = {
      {"fontanelle_anterior", 4, 12.0 * std::max(0.0, 1 - parameters.age_months / 18.0)},
      {"fontanelle_posterior", 5, 5.0 * std::max(0.0, 1 - parameters.age_months / 2.0)},
  };
  for (const auto& fontanelle : fontanelles) {
    NamedRegion region;
    region.name = fontanelle.name;
    const Vec3 centre = SurfaceMap::landmark_direction(fontanelle.landmark);
    const double cos_radius = std::cos(fontanelle.radius_mm / mean_radius);
    if (fontanelle.radius_mm > 0) {
      for (uint32_t v = 0; v < nv; ++v) {
        if (dot(centre, mesh.u[v]) >= cos_radius) region.vertices.push_back(v);
      }
    }
    instance.sutures.push_back(std::move(region));
  }

  // Measurements and landmarks.
  BaseLandmarks base;
  base.nasion = nasion;
  base.occiput = occiput;
  base.porion_left = landmark(kPorionLeft);
  base.porion_right = landmark(kPorionRight);
  SSM_TRY(measure_head(instance.mesh.view(), base, &instance.measurements, diag));
  const Measurements& m = instance.measurements;
  instance.head_circumference_z =
      who_head_circumference_z(parameters.sex, parameters.age_months, m.head_circumference);
  SSM_TRY(interfrontal_angle(m, map.evaluate(direction(kNotchAzimuth, kNotchElevation)),
                             map.evaluate(direction(-kNotchAzimuth, kNotchElevation)),
                             &instance.interfrontal_angle, diag));
  const size_t landmark_count = sizeof kCanonicalLandmarks / sizeof kCanonicalLandmarks[0];
  for (size_t i = 0; i < landmark_count; ++i) {
    if (cap.landmark_vertex[i] < 0) continue;
    Landmark lm;
    lm.name = kCanonicalLandmarks[i].name;
    lm.vertex = cap.landmark_vertex[i];
    lm.position = mesh.p[static_cast<size_t>(lm.vertex)];
    lm.has_canonical = true;
    lm.canonical = mesh.u[static_cast<size_t>(lm.vertex)];
    instance.landmarks.push_back(lm);
    if (i == kOcciput) {
      // The same point under its anthropometric name (the thesis's "occiput").
      lm.name = "inion";
      instance.landmarks.push_back(lm);
    }
  }
  auto add_measured = [&](const char* name, const SurfacePoint& point, bool exact) {
    Landmark lm;
    lm.name = name;
    lm.position = point.position;
    lm.vertex = point.nearest_vertex;
    lm.exact_vertex = exact;
    if (point.nearest_vertex >= 0) {
      lm.has_canonical = exact;
      lm.canonical = mesh.u[static_cast<size_t>(point.nearest_vertex)];
    }
    instance.landmarks.push_back(lm);
  };
  add_measured("vertex", m.vertex, true);
  add_measured("euryon_left", m.euryon_left, true);
  add_measured("euryon_right", m.euryon_right, true);
  add_measured("glabella", m.glabella, false);
  add_measured("opisthocranion", m.opisthocranion, false);
  {
    Landmark sella;
    sella.name = "sella";
    sella.position = cap.sella;
    sella.on_surface = false;
    sella.exact_vertex = false;
    double best = 1e300;
    for (uint32_t v = 0; v < nv; ++v) {
      const double d = norm(mesh.p[v] - cap.sella);
      if (d < best) {
        best = d;
        sella.vertex = v;
      }
    }
    instance.landmarks.push_back(sella);
  }
  // Corners of the four regions: where the coronal cut meets the midline (apex) and the lower
  // boundary (left/right). Vertices on a cut have |g| ~ 0.
  {
    std::unordered_map<uint64_t, int> edge_faces;
    for (size_t f = 0; f < mesh.triangles.size(); f += 3) {
      for (int e = 0; e < 3; ++e) {
        const uint32_t a = mesh.triangles[f + e], b = mesh.triangles[f + (e + 1) % 3];
        ++edge_faces[(static_cast<uint64_t>(std::min(a, b)) << 32) | std::max(a, b)];
      }
    }
    std::vector<uint8_t> boundary(nv, 0);
    for (const auto& [key, count] : edge_faces) {
      if (count == 1) {
        boundary[key >> 32] = 1;
        boundary[key & 0xffffffffULL] = 1;
      }
    }
    int64_t apex = -1, base_left = -1, base_right = -1;
    double apex_score = 1e300, left_score = 1e300, right_score = 1e300;
    for (uint32_t v = 0; v < nv; ++v) {
      const double gc = std::fabs(coronal(mesh.p[v]));
      if (gc > 1e-6) continue;
      const double gs = sagittal(mesh.p[v]);
      if (std::fabs(gs) < apex_score && !boundary[v]) {
        apex_score = std::fabs(gs);
        apex = v;
      }
      const double up = dot(mesh.p[v] - m.frame.origin, m.frame.up);
      if (boundary[v] && gs > 0 && up < left_score) {
        left_score = up;
        base_left = v;
      }
      if (boundary[v] && gs < 0 && up < right_score) {
        right_score = up;
        base_right = v;
      }
    }
    const std::pair<const char*, int64_t> corners[] = {{"coronal_apex", apex},
                                                       {"coronal_base_left", base_left},
                                                       {"coronal_base_right", base_right}};
    for (const auto& [name, v] : corners) {
      if (v < 0) {
        return diag.fail(Status::kInternal, "population: instance %u has no %s corner",
                         parameters.index, name);
      }
      Landmark lm;
      lm.name = name;
      lm.vertex = v;
      lm.position = mesh.p[static_cast<size_t>(v)];
      lm.has_canonical = true;
      lm.canonical = mesh.u[static_cast<size_t>(v)];
      instance.landmarks.push_back(lm);
    }
  }
  *out = std::move(instance);
  return Status::kOk;
}

}  // namespace ssm::cranio
