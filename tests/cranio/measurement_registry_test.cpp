// The measurement registry: complete entries, names and ids that round-trip, and the exact
// definitions on a model instance against analytic values on a sampled ellipsoid.
#include "cranio/measurement_registry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

namespace ssm::cranio {
namespace {

TEST(MeasurementRegistry, EveryEntryIsCompleteAndFoundByItsName) {
  std::set<std::string> names;
  for (int id = 0; id < kRegistryMeasurementCount; ++id) {
    const MeasurementDefinition* d = measurement_definition(id);
    ASSERT_NE(d, nullptr) << id;
    EXPECT_EQ(d->id, id);
    for (const char* text : {d->name, d->abbreviation, d->anatomical, d->on_model}) {
      ASSERT_NE(text, nullptr);
      EXPECT_GT(std::string(text).size(), 2u) << d->name;
    }
    EXPECT_TRUE(names.insert(d->name).second) << "duplicate name " << d->name;
    EXPECT_EQ(find_measurement(d->name), id);
    EXPECT_GT(d->reading_sd_mm, 0) << d->name;
    EXPECT_LT(d->min_mm, d->max_mm) << d->name;
    EXPECT_GE(d->version, 1u);
    EXPECT_STRNE(instrument_name(d->instrument), "unknown");
    if (d->instrument == Instrument::kTape) {
      EXPECT_EQ(d->skin_contacts, 0) << d->name;
      EXPECT_DOUBLE_EQ(d->soft_tissue_factor, 2 * M_PI);
    } else {
      EXPECT_DOUBLE_EQ(d->soft_tissue_factor, d->skin_contacts) << d->name;
    }
  }
  // The thesis's three keep their ids and names.
  EXPECT_STREQ(measurement_definition(kPorionWidth)->name, "porion_width");
  EXPECT_STREQ(measurement_definition(kNasionOcciput)->name, "nasion_occiput");
  EXPECT_STREQ(measurement_definition(kVertexHeight)->name, "vertex_height");
  EXPECT_STREQ(measurement_definition(kHeadLength)->abbreviation, "g-op");
  EXPECT_STREQ(measurement_definition(kHeadBreadth)->abbreviation, "eu-eu");
  EXPECT_EQ(measurement_definition(kHeadCircumference)->instrument, Instrument::kTape);
  EXPECT_EQ(measurement_definition(-1), nullptr);
  EXPECT_EQ(measurement_definition(kRegistryMeasurementCount), nullptr);
  EXPECT_EQ(find_measurement("head_circumferenc"), -1);
  EXPECT_EQ(find_measurement(""), -1);
}

// Perimeter of an ellipse with semi-axes a, b: the series in h = ((a-b)/(a+b))^2 (Gauss-Kummer),
// to well below a micrometre for these axes.
double ellipse_perimeter(double a, double b) {
  const double h = (a - b) * (a - b) / ((a + b) * (a + b));
  double sum = 1, term = 1, hn = 1;
  for (int n = 1; n < 30; ++n) {
    // binomial(1/2, n)^2
    term *= (0.5 - (n - 1)) / n;
    hn *= h;
    sum += term * term * hn;
  }
  return M_PI * (a + b) * sum;
}

TEST(MeasurementRegistry, DefinitionsOnASampledEllipsoidMatchTheAnalyticValues) {
  // Ellipsoid with semi-axes a (lateral x), b (forward y), c (up z) around a centre offset from
  // the porion midpoint (the origin): rotated into an arbitrary frame to check the head frame.
  const double a = 62, b = 74, c = 58, centre_y = 9, centre_z = 12;
  const double angle = 0.7;  // about the axis (1, 2, 2) / 3
  const double axis[3] = {1.0 / 3, 2.0 / 3, 2.0 / 3};
  auto rotate = [&](const double p[3], double out[3]) {
    const double cs = std::cos(angle), sn = std::sin(angle);
    const double d = axis[0] * p[0] + axis[1] * p[1] + axis[2] * p[2];
    const double cross[3] = {axis[1] * p[2] - axis[2] * p[1], axis[2] * p[0] - axis[0] * p[2],
                             axis[0] * p[1] - axis[1] * p[0]};
    for (int k = 0; k < 3; ++k) out[k] = p[k] * cs + cross[k] * sn + axis[k] * d * (1 - cs) + 5 * k;
  };
  std::vector<float> positions;
  const int rings = 400, segments = 2000;
  for (int i = 0; i <= rings; ++i) {
    const double phi = M_PI * i / rings - M_PI / 2;  // includes the equator (i = rings / 2)
    for (int j = 0; j < segments; ++j) {
      const double theta = 2 * M_PI * j / segments;
      const double p[3] = {a * std::cos(phi) * std::cos(theta),
                           b * std::cos(phi) * std::sin(theta) + centre_y,
                           c * std::sin(phi) + centre_z};
      double q[3];
      rotate(p, q);
      for (double v : q) positions.push_back(static_cast<float>(v));
    }
  }
  RegistryLandmarks lm;
  const double left[3] = {40, 0, 0}, right[3] = {-40, 0, 0}, nasion[3] = {0, 70, -3},
               occiput[3] = {0, -60, 0};
  rotate(left, lm.porion_left);
  rotate(right, lm.porion_right);
  rotate(nasion, lm.nasion);
  rotate(occiput, lm.occiput);
  double out[kRegistryMeasurementCount], frame[12];
  Diagnostics diag;
  ASSERT_EQ(measure_definitions(positions, lm, out, frame, diag), Status::kOk) << diag.message();
  // up = lateral x (nasion - origin), normalised: x x (0, 70, -3) = (0, 3, 70), z tilted
  // towards y; forward = up x lateral = (0, cos, -sin).
  const double tilt = std::atan2(3.0, 70.0);
  EXPECT_NEAR(out[kPorionWidth], 80, 1e-4);
  EXPECT_NEAR(out[kNasionOcciput], std::sqrt(130.0 * 130.0 + 9.0), 1e-4);
  // In the tilted frame (rotation by `tilt` about x): the extents of the ellipse section.
  const double up_reach =
      std::sqrt(b * b * std::sin(tilt) * std::sin(tilt) + c * c * std::cos(tilt) * std::cos(tilt)) +
      (centre_z * std::cos(tilt) + centre_y * std::sin(tilt));
  EXPECT_NEAR(out[kVertexHeight], up_reach, 0.02);
  EXPECT_NEAR(out[kHeadBreadth], 2 * a, 0.02);
  const double forward_extent = 2 * std::sqrt(b * b * std::cos(tilt) * std::cos(tilt) +
                                              c * c * std::sin(tilt) * std::sin(tilt));
  EXPECT_NEAR(out[kHeadLength], forward_extent, 0.02);
  // The circumference: the perimeter of the ellipsoid's outline projected along up, an
  // ellipse with semi-axes a and the forward half-extent.
  EXPECT_NEAR(out[kHeadCircumference], ellipse_perimeter(a, forward_extent / 2), 0.05);
  // The frame maps the landmarks where they were placed.
  std::vector<float> points = {
      static_cast<float>(lm.porion_left[0]), static_cast<float>(lm.porion_left[1]),
      static_cast<float>(lm.porion_left[2]), static_cast<float>(lm.nasion[0]),
      static_cast<float>(lm.nasion[1]),      static_cast<float>(lm.nasion[2])};
  to_head_frame(frame, points);
  EXPECT_NEAR(points[0], 40, 1e-4);
  EXPECT_NEAR(points[1], 0, 1e-4);
  EXPECT_NEAR(points[2], 0, 1e-4);
  EXPECT_NEAR(points[3], 0, 1e-4);
  EXPECT_NEAR(points[4], std::sqrt(70.0 * 70.0 + 9.0), 1e-4);  // on the forward axis
  EXPECT_NEAR(points[5], 0, 1e-4);
}

TEST(MeasurementRegistry, DegenerateInputsAreRefusedByName) {
  std::vector<float> positions = {0, 0, 10, 1, 0, 0, 0, 1, 0};
  RegistryLandmarks lm = {{1, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}};
  double out[kRegistryMeasurementCount];
  Diagnostics diag;
  EXPECT_EQ(measure_definitions(positions, lm, out, nullptr, diag), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("head frame"), std::string::npos);
  lm.porion_right[0] = -1;
  lm.nasion[1] = NAN;
  EXPECT_EQ(measure_definitions(positions, lm, out, nullptr, diag), Status::kNonFinite);
  lm.nasion[1] = 1;
  EXPECT_EQ(measure_definitions({}, lm, out, nullptr, diag), Status::kInvalidArgument);
  EXPECT_EQ(measure_definitions(positions, lm, out, nullptr, diag), Status::kOk);
}

}  // namespace
}  // namespace ssm::cranio
