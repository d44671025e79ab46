// The fixed-memory head indices (cranio/head_indices.h) against an independent oracle and
// closed forms. The oracle keeps no loops: it takes the section as a soup of one segment per
// crossed face, groups the segments into curves by their shared edges (std::map, union-find),
// and measures on the segments themselves (perimeter = sum of lengths, chords = the farthest
// segment crossings), so it shares nothing with the kernel's walk. Generated skulls (healthy
// and plagiocephalic, open caps) must agree with it to rounding; a sphere's great circle, an
// ellipsoid's and a rotated ellipsoid's sections give circumference and CVAI in closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "cranio/head_indices.h"
#include "cranio/measurements.h"
#include "population/population.h"
#include "support/alloc_counter.h"
#include "support/analytic_meshes.h"

namespace ssm::cranio {
namespace {

// ---- The oracle: a section as a segment soup. -------------------------------------------

struct Segment {
  Vec3 p, q;
};

struct SoupSection {
  std::vector<Segment> segments;
  std::vector<int> curve;  // per segment: its connected curve
};

Vec3 vertex(MeshView mesh, uint32_t v) {
  return {mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]};
}

SoupSection soup_section(MeshView mesh, const Vec3& point, const Vec3& normal) {
  SoupSection out;
  auto side = [&](uint32_t v) { return dot(vertex(mesh, v) - point, normal); };
  std::map<std::pair<uint32_t, uint32_t>, std::vector<size_t>> segments_of_edge;
  for (size_t f = 0; f < mesh.face_count(); ++f) {
    const uint32_t* t = &mesh.triangles[3 * f];
    Vec3 ends[2];
    std::pair<uint32_t, uint32_t> keys[2];
    int found = 0;
    for (int e = 0; e < 3; ++e) {
      uint32_t a = t[e], b = t[(e + 1) % 3];
      if ((side(a) >= 0) == (side(b) >= 0)) continue;
      if (a > b) std::swap(a, b);
      const double s = side(a) / (side(a) - side(b));
      ends[found] = vertex(mesh, a) + (vertex(mesh, b) - vertex(mesh, a)) * s;
      keys[found++] = {a, b};
    }
    if (found != 2) continue;
    for (int k = 0; k < 2; ++k) segments_of_edge[keys[k]].push_back(out.segments.size());
    out.segments.push_back({ends[0], ends[1]});
  }
  std::vector<int> parent(out.segments.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (const auto& [edge, list] : segments_of_edge) {
    for (size_t k = 1; k < list.size(); ++k) {
      parent[root(static_cast<int>(list[k]))] = root(static_cast<int>(list[0]));
    }
  }
  for (size_t i = 0; i < out.segments.size(); ++i) out.curve.push_back(root(static_cast<int>(i)));
  return out;
}

// The chord of the segments of `curve` through `centre` along unit `direction` (in the plane
// with unit `normal`): the farthest crossings on both sides.
double soup_chord(const SoupSection& s, int curve, const Vec3& centre, const Vec3& direction,
                  const Vec3& normal) {
  const Vec3 across = cross(normal, direction);
  double t_min = std::numeric_limits<double>::infinity(), t_max = -t_min;
  for (size_t i = 0; i < s.segments.size(); ++i) {
    if (s.curve[i] != curve) continue;
    const Vec3 p = s.segments[i].p - centre, q = s.segments[i].q - centre;
    const double bp = dot(p, across), bq = dot(q, across);
    if ((bp >= 0) == (bq >= 0)) continue;
    const double t = dot(p, direction) + bp / (bp - bq) * (dot(q, direction) - dot(p, direction));
    t_min = std::fmin(t_min, t);
    t_max = std::fmax(t_max, t);
  }
  return t_max - t_min;
}

Vec3 rotate(const Vec3& v, const Vec3& n, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return v * c + cross(n, v) * s + n * (dot(n, v) * (1 - c));
}

struct OracleIndices {
  Vec3 glabella, opisthocranion;
  double max_length = 0, head_circumference = 0, d_plus = 0, d_minus = 0, cvai = 0;
};

// The definitions of cranio/measurements.h on segment soups (the frame from head_frame()).
OracleIndices oracle(MeshView mesh, const HeadFrame& f) {
  OracleIndices o;
  const SoupSection sagittal = soup_section(mesh, f.origin, f.lateral);
  double best_forward = -std::numeric_limits<double>::infinity();
  for (const Segment& s : sagittal.segments) {
    for (const Vec3& p : {s.p, s.q}) {
      if (dot(p - f.origin, f.forward) > best_forward) {
        best_forward = dot(p - f.origin, f.forward);
        o.glabella = p;
      }
    }
  }
  for (const Segment& s : sagittal.segments) {
    for (const Vec3& p : {s.p, s.q}) {
      if (norm(p - o.glabella) > o.max_length) {
        o.max_length = norm(p - o.glabella);
        o.opisthocranion = p;
      }
    }
  }
  const Vec3 g_to_op = o.opisthocranion - o.glabella;
  const Vec3 normal = unit(cross(g_to_op, f.lateral));
  const SoupSection hc = soup_section(mesh, o.glabella, normal);
  int curve = -1;
  double nearest = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < hc.segments.size(); ++i) {
    for (const Vec3& p : {hc.segments[i].p, hc.segments[i].q}) {
      if (norm(p - o.glabella) < nearest) {
        nearest = norm(p - o.glabella);
        curve = hc.curve[i];
      }
    }
  }
  for (size_t i = 0; i < hc.segments.size(); ++i) {
    if (hc.curve[i] == curve) o.head_circumference += norm(hc.segments[i].q - hc.segments[i].p);
  }
  const Vec3 centre = o.glabella + g_to_op * 0.5;
  const Vec3 forward_axis = g_to_op * (-1.0 / o.max_length);
  o.d_plus = soup_chord(hc, curve, centre, rotate(forward_axis, normal, M_PI / 6), normal);
  o.d_minus = soup_chord(hc, curve, centre, rotate(forward_axis, normal, -M_PI / 6), normal);
  o.cvai = 100 * std::fabs(o.d_plus - o.d_minus) / std::fmax(o.d_plus, o.d_minus);
  return o;
}

// ---- The kernel in caller memory. -----------------------------------------------------------

struct Sections {
  std::vector<std::byte> memory;
  Arena arena;
  SectionWorkspace workspace;
  explicit Sections(MeshView mesh)
      : memory(SectionWorkspace::bytes_required(mesh.vertex_count(), mesh.face_count())),
        arena(memory.data(), memory.size()) {
    Diagnostics diag;
    EXPECT_EQ(workspace.init(mesh.vertex_count(), mesh.face_count(), arena, diag), Status::kOk)
        << diag.message();
  }
};

BaseLandmarks base_of(const Instance& instance) {
  BaseLandmarks base;
  for (const Landmark& lm : instance.landmarks) {
    if (lm.name == "porion_left") base.porion_left = lm.position;
    if (lm.name == "porion_right") base.porion_right = lm.position;
    if (lm.name == "nasion") base.nasion = lm.position;
    if (lm.name == "occiput") base.occiput = lm.position;
  }
  return base;
}

Instance generated(uint32_t index, Pathology pathology) {
  PopulationOptions options;
  options.seed = 11;
  options.min_frequency = 16;
  options.max_frequency = 22;
  Diagnostics diag;
  InstanceParameters p;
  EXPECT_EQ(sample_instance_parameters(options, index, &p, diag), Status::kOk) << diag.message();
  if (pathology != Pathology::kNone) {
    const InstanceParameters healthy = p;
    EXPECT_EQ(pathological_parameters(options, healthy, pathology, 0, &p, diag), Status::kOk)
        << diag.message();
  }
  Instance instance;
  EXPECT_EQ(generate_instance(options, p, &instance, diag), Status::kOk) << diag.message();
  return instance;
}

TEST(HeadIndices, GeneratedSkullsMatchTheSegmentOracleAndTheModellingCall) {
  int asymmetric = 0;
  for (const auto& [index, pathology] :
       {std::pair{0u, Pathology::kNone}, std::pair{1u, Pathology::kNone},
        std::pair{2u, Pathology::kAnteriorPlagiocephaly},
        std::pair{3u, Pathology::kPosteriorPlagiocephaly}}) {
    SCOPED_TRACE("instance " + std::to_string(index));
    const Instance instance = generated(index, pathology);
    const MeshView mesh = instance.mesh.view();
    const BaseLandmarks base = base_of(instance);
    Sections sections(mesh);
    Measurements fixed, modelling;
    Diagnostics diag;
    {
      test::AllocationCounter counter;
      ASSERT_EQ(measure_head(mesh, base, sections.workspace, &fixed, diag), Status::kOk)
          << diag.message();
      EXPECT_EQ(counter.allocations(), 0u) << test::allocation_counter_mechanism();
    }
    ASSERT_EQ(measure_head(mesh, base, &modelling, diag), Status::kOk) << diag.message();
    // The modelling call is the same computation on heap scratch: the same bits.
    EXPECT_EQ(fixed.head_circumference, modelling.head_circumference);
    EXPECT_EQ(fixed.cvai, modelling.cvai);
    EXPECT_EQ(fixed.cephalic_index, modelling.cephalic_index);
    EXPECT_EQ(fixed.max_width, modelling.max_width);
    EXPECT_EQ(fixed.max_length, modelling.max_length);
    EXPECT_EQ(fixed.frontal_width, modelling.frontal_width);
    // ... and the generator's own measurements (taken when the instance was made).
    EXPECT_EQ(fixed.head_circumference, instance.measurements.head_circumference);
    EXPECT_EQ(fixed.cvai, instance.measurements.cvai);

    const OracleIndices o = oracle(mesh, fixed.frame);
    EXPECT_EQ(fixed.glabella.position.y, o.glabella.y);
    EXPECT_EQ(fixed.opisthocranion.position.x, o.opisthocranion.x);
    EXPECT_DOUBLE_EQ(fixed.max_length, o.max_length);
    EXPECT_NEAR(fixed.head_circumference, o.head_circumference, 1e-9 * o.head_circumference);
    EXPECT_NEAR(fixed.diagonal_right_front, o.d_plus, 1e-9);
    EXPECT_NEAR(fixed.diagonal_left_front, o.d_minus, 1e-9);
    EXPECT_NEAR(fixed.cvai, o.cvai, 1e-9);
    EXPECT_GT(fixed.head_circumference, 300);  // an infant's head, in mm
    if (fixed.cvai > 1.0) ++asymmetric;
  }
  EXPECT_GE(asymmetric, 1) << "the plagiocephalic skulls should show an asymmetry";
}

// A mesh on the unit icosphere mapped by (x, y, z) -> R (a x, b y, c z) with R a rotation
// about z by `tilt`: an ellipsoid whose horizontal section leans by tilt.
TriangleMesh ellipsoid(double a, double b, double c, double tilt, int level) {
  const test::SimpleMesh sphere = test::icosphere(level, 1.0);
  TriangleMesh mesh;
  mesh.triangles = sphere.triangles;
  mesh.positions.resize(sphere.positions.size());
  const double ct = std::cos(tilt), st = std::sin(tilt);
  for (size_t v = 0; v < sphere.positions.size(); v += 3) {
    const double x = a * sphere.positions[v], y = b * sphere.positions[v + 1];
    mesh.positions[v] = static_cast<float>(ct * x - st * y);
    mesh.positions[v + 1] = static_cast<float>(st * x + ct * y);
    mesh.positions[v + 2] = static_cast<float>(c * sphere.positions[v + 2]);
  }
  return mesh;
}

// Landmarks on the coordinate axes (porions +-x, nasion +y, occiput -y): the head frame is the
// coordinate frame, whatever the surface.
BaseLandmarks axis_landmarks(double half_width, double half_length) {
  BaseLandmarks lm;
  lm.porion_left = {half_width, 0, 0};
  lm.porion_right = {-half_width, 0, 0};
  lm.nasion = {0, half_length, 0};
  lm.occiput = {0, -half_length, 0};
  return lm;
}

TEST(HeadIndices, SphereGivesTheGreatCircleAndNoAsymmetry) {
  const double r = 70;
  const TriangleMesh mesh = ellipsoid(r, r, r, 0, 6);
  Sections sections(mesh.view());
  Measurements m;
  Diagnostics diag;
  ASSERT_EQ(measure_head(mesh.view(), axis_landmarks(r, r), sections.workspace, &m, diag),
            Status::kOk)
      << diag.message();
  // The section is the great circle z = 0, as an inscribed polygon.
  EXPECT_NEAR(m.head_circumference, 2 * M_PI * r, 5e-4 * 2 * M_PI * r);
  EXPECT_LT(m.head_circumference, 2 * M_PI * r);
  EXPECT_NEAR(m.cvai, 0, 0.01);
  EXPECT_NEAR(m.diagonal_left_front, 2 * r, 0.05);
  EXPECT_NEAR(m.cephalic_index, 100, 0.05);
}

TEST(HeadIndices, RotatedEllipsoidGivesTheClosedFormCvai) {
  // Semi-axes 65 (forward before the tilt) and 52 (lateral), 48 up; the horizontal ellipse
  // leans by 10 deg. The mid-sagittal plane x = 0 meets the ellipsoid in an ellipse whose most
  // anterior and posterior points lie on the y axis (the tilt is about z), so the circumference
  // plane is z = 0 and the diagonals through the origin are at 30 -+ 10 deg from the major
  // axis: chord(phi) = 2 / sqrt(cos^2 phi / A^2 + sin^2 phi / B^2).
  const double major = 65, minor = 52, up = 48, tilt = 10 * M_PI / 180;
  const TriangleMesh mesh = ellipsoid(minor, major, up, tilt, 6);
  auto chord = [&](double phi) {
    const double s = std::sin(phi), c = std::cos(phi);
    return 2 / std::sqrt(c * c / (major * major) + s * s / (minor * minor));
  };
  const double half_length = chord(tilt) / 2, half_width = chord(M_PI / 2 - tilt) / 2;
  Sections sections(mesh.view());
  Measurements m;
  Diagnostics diag;
  ASSERT_EQ(measure_head(mesh.view(), axis_landmarks(half_width, half_length), sections.workspace,
                         &m, diag),
            Status::kOk)
      << diag.message();
  EXPECT_NEAR(m.max_length, 2 * half_length, 0.02);
  // The major axis (0, 1) maps to (-sin tilt, cos tilt): it leans towards -x. The circumference
  // normal (op - g) x lateral is +z, and +30 deg about it turns forward (+y) towards -x too, so
  // the +30 deg diagonal (diagonal_right_front) is 30 - 10 deg from the major axis.
  const double d_near = chord(20 * M_PI / 180), d_far = chord(40 * M_PI / 180);
  EXPECT_NEAR(m.diagonal_right_front, d_near, 0.03);
  EXPECT_NEAR(m.diagonal_left_front, d_far, 0.03);
  const double cvai = 100 * (d_near - d_far) / d_near;  // 5.3 %
  EXPECT_NEAR(m.cvai, cvai, 0.05);
  EXPECT_GT(cvai, 5);
  // The circumference is that of the ellipse (4 A E(k)), inscribed.
  const double perimeter =
      4 * major * std::comp_ellint_2(std::sqrt(1 - minor * minor / (major * major)));
  EXPECT_NEAR(m.head_circumference, perimeter, 5e-4 * perimeter);
}

TEST(HeadIndices, WorkspaceBoundsAreChecked) {
  const TriangleMesh mesh = ellipsoid(60, 70, 50, 0, 3);
  const MeshView view = mesh.view();
  const size_t bytes = SectionWorkspace::bytes_required(view.vertex_count(), view.face_count());
  std::vector<std::byte> memory(bytes);
  Diagnostics diag;
  {
    Arena small(memory.data(), bytes / 2);
    SectionWorkspace workspace;
    EXPECT_EQ(workspace.init(view.vertex_count(), view.face_count(), small, diag),
              Status::kOutOfMemory);
    EXPECT_NE(std::string(diag.message()).find("need"), std::string::npos) << diag.message();
    EXPECT_EQ(small.used(), 0u) << "a refused init gives its memory back";
  }
  Arena arena(memory.data(), bytes);
  SectionWorkspace workspace;
  ASSERT_EQ(workspace.init(view.vertex_count() - 1, view.face_count(), arena, diag), Status::kOk);
  Measurements m;
  EXPECT_EQ(measure_head(view, axis_landmarks(60, 70), workspace, &m, diag),
            Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("workspace"), std::string::npos) << diag.message();
}

}  // namespace
}  // namespace ssm::cranio
