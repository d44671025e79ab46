// Head measurements against closed forms: an ellipsoid whose landmarks sit at its axis ends has
// known widths, lengths, height, circumference (complete elliptic integral), diagonals and
// frontal chord; the same after a rigid motion; CVAI of a rotated ellipse contour.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "cranio/measurements.h"
#include "support/analytic_meshes.h"

namespace ssm::cranio {
namespace {

struct Ellipsoid {
  double a, b, c;  // semi-axes along lateral (x), forward (y), up (z)
};

TriangleMesh ellipsoid_mesh(const Ellipsoid& e, int level) {
  const test::SimpleMesh sphere = test::icosphere(level, 1.0);
  TriangleMesh mesh;
  mesh.triangles = sphere.triangles;
  mesh.positions.resize(sphere.positions.size());
  for (size_t v = 0; v < sphere.positions.size(); v += 3) {
    mesh.positions[v] = static_cast<float>(e.a * sphere.positions[v]);
    mesh.positions[v + 1] = static_cast<float>(e.b * sphere.positions[v + 1]);
    mesh.positions[v + 2] = static_cast<float>(e.c * sphere.positions[v + 2]);
  }
  return mesh;
}

// Perimeter of the ellipse with semi-axes p <= q: 4 q E(k), k^2 = 1 - p^2 / q^2.
double ellipse_perimeter(double p, double q) {
  if (p > q) std::swap(p, q);
  return 4 * q * std::comp_ellint_2(std::sqrt(1 - p * p / (q * q)));
}

// Chord through the centre of x^2/a^2 + y^2/b^2 = 1 along (sin t, cos t).
double centre_chord(double a, double b, double t) {
  const double s = std::sin(t), c = std::cos(t);
  return 2 / std::sqrt(s * s / (a * a) + c * c / (b * b));
}

// The ellipsoid with its landmarks at the axis ends, measured.
Status measure_ellipsoid(const Ellipsoid& e, Measurements* m, Diagnostics& diag) {
  const TriangleMesh mesh = ellipsoid_mesh(e, 6);
  BaseLandmarks lm;
  lm.porion_left = {e.a, 0, 0};
  lm.porion_right = {-e.a, 0, 0};
  lm.nasion = {0, e.b, 0};
  lm.occiput = {0, -e.b, 0};
  return measure_head(mesh.view(), lm, m, diag);
}

TEST(CranioMeasurements, EllipsoidClosedForms) {
  const Ellipsoid e{62.0, 75.0, 100.0};
  Measurements m;
  Diagnostics diag;
  ASSERT_EQ(measure_ellipsoid(e, &m, diag), Status::kOk) << diag.message();
  EXPECT_NEAR(m.frame.up.z, 1.0, 1e-12);
  EXPECT_NEAR(m.frame.forward.y, 1.0, 1e-12);
  EXPECT_NEAR(m.porion_width, 2 * e.a, 1e-9);
  EXPECT_NEAR(m.nasion_occiput, 2 * e.b, 1e-9);
  // Vertex-based extremes: the icosphere's vertices nearest the axis ends are within a few
  // micrometres of them (the extreme is flat); sections are inscribed polylines.
  EXPECT_NEAR(m.vertex_height, e.c, 0.02);
  EXPECT_NEAR(m.max_width, 2 * e.a, 0.02);
  EXPECT_NEAR(m.max_length, 2 * e.b, 0.02);
  EXPECT_NEAR(m.cephalic_index, 100 * e.a / e.b, 0.03);
  const double perimeter = ellipse_perimeter(e.a, e.b);
  EXPECT_NEAR(m.head_circumference, perimeter, 0.0005 * perimeter);
  EXPECT_LT(m.head_circumference, perimeter);  // inscribed
  EXPECT_NEAR(m.glabella.position.y, e.b, 0.01);
  EXPECT_NEAR(m.opisthocranion.position.y, -e.b, 0.01);
  const double diagonal = centre_chord(e.a, e.b, 30 * M_PI / 180);
  EXPECT_NEAR(m.diagonal_left_front, diagonal, 0.02);
  EXPECT_NEAR(m.diagonal_right_front, diagonal, 0.02);
  EXPECT_NEAR(m.cvai, 0.0, 0.03);
  // A quarter length behind the glabella (y = b/2): x = a sqrt(3)/2 either side.
  EXPECT_NEAR(m.frontal_width, std::sqrt(3.0) * e.a, 0.02);
  EXPECT_GE(m.vertex.nearest_vertex, 0);
  EXPECT_NEAR(m.vertex.position.z, m.vertex_height, 1e-9);
}

// The interfrontal angle on the ellipsoid: notches on the surface at lateral +-w and height h;
// projected onto the axial plane they lie depth = b - y behind the glabella (0, b, 0), so the
// angle is 2 atan(w / depth).
TEST(CranioMeasurements, InterfrontalAngleOfAnEllipsoid) {
  const Ellipsoid e{62.0, 75.0, 100.0};
  Measurements m;
  Diagnostics diag;
  ASSERT_EQ(measure_ellipsoid(e, &m, diag), Status::kOk) << diag.message();
  const double w = 17, h = 12;
  const double y = e.b * std::sqrt(1 - w * w / (e.a * e.a) - h * h / (e.c * e.c));
  const double expected = 2 * std::atan(w / (e.b - y)) * 180 / M_PI;  // 152.9 deg
  double angle = 0;
  ASSERT_EQ(interfrontal_angle(m, {w, y, h}, {-w, y, h}, &angle, diag), Status::kOk)
      << diag.message();
  // The measured glabella is the mesh's section point, within 0.01 mm of (0, b, 0).
  EXPECT_NEAR(angle, expected, 0.1);
  // A notch straight above the glabella has no axial direction.
  const Vec3 above{m.glabella.position.x, m.glabella.position.y, m.glabella.position.z + 5};
  EXPECT_EQ(interfrontal_angle(m, above, {-w, y, h}, &angle, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("supraorbital notch"), std::string::npos);
  EXPECT_EQ(interfrontal_angle(m, {w, y, h}, {-w, NAN, h}, &angle, diag), Status::kNonFinite);
  EXPECT_NE(std::string(diag.message()).find("right supraorbital notch"), std::string::npos)
      << diag.message();
}

TEST(CranioMeasurements, InvariantUnderRigidMotion) {
  const Ellipsoid e{58.0, 80.0, 95.0};
  TriangleMesh mesh = ellipsoid_mesh(e, 5);
  BaseLandmarks lm;
  lm.porion_left = {e.a, 0, 0};
  lm.porion_right = {-e.a, 0, 0};
  lm.nasion = {0, e.b, 0};
  lm.occiput = {0, -e.b, 0};
  Measurements reference;
  Diagnostics diag;
  ASSERT_EQ(measure_head(mesh.view(), lm, &reference, diag), Status::kOk) << diag.message();
  // Rotation about an oblique axis by 0.7 rad, then a translation.
  const Vec3 axis = {0.48, -0.6, 0.64};  // unit
  const double angle = 0.7, c = std::cos(angle), s = std::sin(angle);
  const Vec3 shift = {12.5, -40.0, 7.25};
  auto move = [&](const Vec3& p) {
    const double d = axis.x * p.x + axis.y * p.y + axis.z * p.z;
    const Vec3 k = {axis.y * p.z - axis.z * p.y, axis.z * p.x - axis.x * p.z,
                    axis.x * p.y - axis.y * p.x};
    return Vec3{p.x * c + k.x * s + axis.x * d * (1 - c) + shift.x,
                p.y * c + k.y * s + axis.y * d * (1 - c) + shift.y,
                p.z * c + k.z * s + axis.z * d * (1 - c) + shift.z};
  };
  for (size_t v = 0; v < mesh.positions.size(); v += 3) {
    const Vec3 p = move({mesh.positions[v], mesh.positions[v + 1], mesh.positions[v + 2]});
    mesh.positions[v] = static_cast<float>(p.x);
    mesh.positions[v + 1] = static_cast<float>(p.y);
    mesh.positions[v + 2] = static_cast<float>(p.z);
  }
  BaseLandmarks moved{move(lm.porion_left), move(lm.porion_right), move(lm.nasion),
                      move(lm.occiput)};
  Measurements m;
  ASSERT_EQ(measure_head(mesh.view(), moved, &m, diag), Status::kOk) << diag.message();
  EXPECT_NEAR(m.porion_width, reference.porion_width, 1e-4);
  EXPECT_NEAR(m.vertex_height, reference.vertex_height, 1e-3);
  EXPECT_NEAR(m.max_width, reference.max_width, 1e-3);
  EXPECT_NEAR(m.max_length, reference.max_length, 0.01);
  EXPECT_NEAR(m.head_circumference, reference.head_circumference, 0.02);
  EXPECT_NEAR(m.frontal_width, reference.frontal_width, 0.02);
  EXPECT_NEAR(m.cvai, reference.cvai, 0.02);
}

TEST(CranioMeasurements, CvaiOfRotatedEllipseContour) {
  // Ellipse with semi-axes 70 (major) and 55, major axis rotated 12 deg from the AP axis (y);
  // the +-30 deg diagonals through its centre then differ in closed form.
  const double major = 70, minor = 55, tilt = 12 * M_PI / 180;
  SectionPolyline contour;
  contour.closed = true;
  for (int k = 0; k < 20000; ++k) {
    const double t = 2 * M_PI * k / 20000;
    const double x = minor * std::cos(t), y = major * std::sin(t);
    // Rotate by -tilt about z (x' = x cos + y sin, y' = -x sin + y cos): major axis leans to +x.
    contour.points.push_back(
        {x * std::cos(tilt) + y * std::sin(tilt), -x * std::sin(tilt) + y * std::cos(tilt), 3.0});
  }
  ContourDiagonals d;
  Diagnostics diag;
  ASSERT_EQ(contour_diagonals(contour, {0, 0, 3}, {0, 1, 0}, {0, 0, 1}, 30.0, &d, diag),
            Status::kOk)
      << diag.message();
  // Rotating (0,1) by +30 deg about +z gives (-sin 30, cos 30): 30 + 12 deg from the major axis;
  // -30 deg gives 30 - 12 deg. Chord along angle phi from the major axis:
  auto chord = [&](double phi) {
    const double s = std::sin(phi), c = std::cos(phi);
    return 2 / std::sqrt(c * c / (major * major) + s * s / (minor * minor));
  };
  const double d_plus = chord(42 * M_PI / 180), d_minus = chord(18 * M_PI / 180);
  EXPECT_NEAR(d.d_plus, d_plus, 1e-3);
  EXPECT_NEAR(d.d_minus, d_minus, 1e-3);
  EXPECT_NEAR(d.cvai, 100 * std::fabs(d_plus - d_minus) / std::max(d_plus, d_minus), 1e-3);
  double width = 0;
  ASSERT_EQ(contour_chord(contour, {0, 0, 3}, {1, 0, 0}, &width, diag), Status::kOk);
  EXPECT_NEAR(width, chord(M_PI / 2 - tilt), 1e-3);
}

TEST(CranioMeasurements, BadLandmarksAndMeshes) {
  const TriangleMesh mesh = ellipsoid_mesh({60, 70, 90}, 3);
  BaseLandmarks lm;
  lm.porion_left = {60, 0, 0};
  lm.porion_right = {60, 0, 0};
  lm.nasion = {0, 70, 0};
  lm.occiput = {0, -70, 0};
  Measurements m;
  Diagnostics diag;
  EXPECT_EQ(measure_head(mesh.view(), lm, &m, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("coincide"), std::string::npos) << diag.message();
  lm.porion_right = {-60, 0, 0};
  lm.nasion = {30, 0, 0};  // on the porion line
  EXPECT_EQ(measure_head(mesh.view(), lm, &m, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("nasion"), std::string::npos) << diag.message();
  lm.nasion = {0, NAN, 0};
  EXPECT_EQ(measure_head(mesh.view(), lm, &m, diag), Status::kNonFinite);
  lm.nasion = {0, 70, 0};
  EXPECT_EQ(measure_head(MeshView{}, lm, &m, diag), Status::kInvalidArgument);
  // With the back cut away the circumference section is not a closed curve.
  TriangleMesh cap;
  for (size_t f = 0; f < mesh.face_count(); ++f) {
    bool above = true;
    for (int k = 0; k < 3; ++k) above &= mesh.positions[3 * mesh.triangles[3 * f + k] + 1] > -20;
    if (above) {
      for (int k = 0; k < 3; ++k) cap.triangles.push_back(mesh.triangles[3 * f + k]);
    }
  }
  cap.positions = mesh.positions;
  EXPECT_EQ(measure_head(cap.view(), lm, &m, diag), Status::kNotFound);
}

}  // namespace
}  // namespace ssm::cranio
