#include "cranio/measurement_registry.h"

#include <cmath>

namespace ssm::cranio {
namespace {

constexpr MeasurementDefinition kDefinitions[kRegistryMeasurementCount] = {
    {kPorionWidth, "porion_width", "po-po",
     "Width between the porions (the upper edges of both external auditory canals), spreading "
     "caliper tips in the ear canals; the bony counterpart of the bitragion width t-t (Farkas), "
     "which is taken at the tragi just in front. The thesis's first measurement.",
     "|porion_left - porion_right|", Instrument::kSpreadingCaliper, 2, 2.0, 0.5, 57.8, 193.8, 1},
    {kNasionOcciput, "nasion_occiput", "n-occiput",
     "Distance from the nasion (the frontonasal suture in the mid-sagittal plane) to the "
     "occiput point of the thesis (the posterior midline point of the skull's landmark set), "
     "spreading caliper. The thesis's second measurement; not Martin's g-op (see head_length).",
     "|nasion - occiput|", Instrument::kSpreadingCaliper, 2, 2.0, 0.5, 64.3, 238.3, 1},
    {kVertexHeight, "vertex_height", "po-v",
     "Auricular height po-v (Farkas): the projective height of the vertex (the highest point of "
     "the head) above the porion level, taken with the head in the porion-nasion plane and a "
     "sliding caliper or head spanner from the ear canal. The thesis's third measurement.",
     "max_v (x_v - o) . up", Instrument::kSlidingCaliper, 1, 1.0, 0.5, 57.0, 168.0, 1},
    {kHeadBreadth, "head_breadth", "eu-eu",
     "Maximum head breadth eu-eu (Martin no. 8, Farkas): the greatest breadth of the head "
     "perpendicular to the mid-sagittal plane, between the euryons, spreading caliper.",
     "max_v (x_v - o) . lateral + max_v -(x_v - o) . lateral", Instrument::kSpreadingCaliper, 2,
     2.0, 0.5, 57.8, 193.8, 1},
    {kHeadLength, "head_length", "g-op",
     "Maximum head length g-op (Martin no. 1, Farkas): the greatest length of the head in the "
     "mid-sagittal plane from the glabella to the opisthocranion, spreading caliper.",
     "max_v (x_v - o) . forward + max_v -(x_v - o) . forward", Instrument::kSpreadingCaliper, 2,
     2.0, 0.5, 64.3, 238.3, 1},
    {kHeadCircumference, "head_circumference", "g-op tape (OFC)",
     "Occipitofrontal head circumference (Farkas, WHO): the maximum circumference of the head, "
     "a non-stretch tape passing over the glabella and the opisthocranion, pulled snug.",
     "perimeter of the convex hull of the vertices projected onto the lateral-forward plane "
     "(support function integral over 64 directions)",
     Instrument::kTape, 0, 2.0 * M_PI, 1.0, 300.0, 560.0, 1},
};

void sub3(const double a[3], const double b[3], double out[3]) {
  for (int c = 0; c < 3; ++c) out[c] = a[c] - b[c];
}
double dot3(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
void cross3(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

}  // namespace

const char* instrument_name(Instrument instrument) {
  switch (instrument) {
    case Instrument::kSpreadingCaliper: return "spreading_caliper";
    case Instrument::kSlidingCaliper: return "sliding_caliper";
    case Instrument::kTape: return "tape";
  }
  return "unknown";
}

const MeasurementDefinition* measurement_definition(int id) {
  if (id < 0 || id >= kRegistryMeasurementCount) return nullptr;
  return &kDefinitions[id];
}

int find_measurement(std::string_view name) {
  for (const MeasurementDefinition& d : kDefinitions) {
    if (name == d.name) return d.id;
  }
  return -1;
}

Status measure_definitions(std::span<const float> positions, const RegistryLandmarks& lm,
                           double out[kRegistryMeasurementCount], double* frame,
                           Diagnostics& diag) {
  const size_t m = positions.size() / 3;
  if (m == 0 || positions.size() % 3 != 0) {
    return diag.fail(Status::kInvalidArgument,
                     "measure definitions: %zu coordinates are no "
                     "vertices",
                     positions.size());
  }
  for (const double* p : {lm.porion_left, lm.porion_right, lm.nasion, lm.occiput}) {
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
      return diag.fail(Status::kNonFinite, "measure definitions: a landmark is not finite");
    }
  }
  double e[3], origin[3], f[3], normal[3], nl[3];
  sub3(lm.porion_left, lm.porion_right, e);
  for (int c = 0; c < 3; ++c) origin[c] = 0.5 * (lm.porion_left[c] + lm.porion_right[c]);
  sub3(lm.nasion, origin, f);
  sub3(lm.nasion, lm.occiput, nl);
  cross3(e, f, normal);
  const double width = std::sqrt(dot3(e, e));
  const double normal_length = std::sqrt(dot3(normal, normal));
  if (!(width > 1e-9) || !(normal_length > 1e-9 * width * std::sqrt(dot3(f, f)))) {
    return diag.fail(Status::kInvalidArgument,
                     "measure definitions: the porions coincide or "
                     "lie in line with the nasion: no head frame");
  }
  double lateral[3], up[3], forward[3];
  for (int c = 0; c < 3; ++c) {
    lateral[c] = e[c] / width;
    up[c] = normal[c] / normal_length;
  }
  // up towards the skull cap: the side with the farther extreme (the fitter's rule).
  double high = -INFINITY, low = INFINITY;
  for (size_t v = 0; v < m; ++v) {
    double q[3];
    for (int c = 0; c < 3; ++c) q[c] = positions[3 * v + c] - origin[c];
    if (!std::isfinite(q[0] + q[1] + q[2])) {
      return diag.fail(Status::kNonFinite, "measure definitions: vertex %zu is not finite", v);
    }
    const double h = dot3(q, up);
    high = std::fmax(high, h);
    low = std::fmin(low, h);
  }
  const double sign = high < -low ? -1.0 : 1.0;
  for (double& c : up) c *= sign;
  cross3(up, lateral, forward);
  double extreme[5] = {-INFINITY, -INFINITY, -INFINITY, -INFINITY, -INFINITY};
  double support[kCircumferenceDirections];
  double cosine[kCircumferenceDirections], sine[kCircumferenceDirections];
  for (int k = 0; k < kCircumferenceDirections; ++k) {
    support[k] = -INFINITY;
    cosine[k] = std::cos(2 * M_PI * k / kCircumferenceDirections);
    sine[k] = std::sin(2 * M_PI * k / kCircumferenceDirections);
  }
  for (size_t v = 0; v < m; ++v) {
    double q[3];
    for (int c = 0; c < 3; ++c) q[c] = positions[3 * v + c] - origin[c];
    const double h = dot3(q, up), x = dot3(q, lateral), y = dot3(q, forward);
    extreme[0] = std::fmax(extreme[0], h);
    extreme[1] = std::fmax(extreme[1], x);
    extreme[2] = std::fmax(extreme[2], -x);
    extreme[3] = std::fmax(extreme[3], y);
    extreme[4] = std::fmax(extreme[4], -y);
    for (int k = 0; k < kCircumferenceDirections; ++k) {
      support[k] = std::fmax(support[k], cosine[k] * y + sine[k] * x);
    }
  }
  double perimeter = 0;
  for (double s : support) perimeter += s;
  out[kPorionWidth] = width;
  out[kNasionOcciput] = std::sqrt(dot3(nl, nl));
  out[kVertexHeight] = extreme[0];
  out[kHeadBreadth] = extreme[1] + extreme[2];
  out[kHeadLength] = extreme[3] + extreme[4];
  out[kHeadCircumference] = perimeter * 2 * M_PI / kCircumferenceDirections;
  if (frame != nullptr) {
    for (int c = 0; c < 3; ++c) {
      frame[c] = origin[c];
      // Right-handed with forward towards the nasion: a flipped up turns lateral with it.
      frame[3 + c] = sign * lateral[c];
      frame[6 + c] = sign * forward[c];
      frame[9 + c] = up[c];
    }
  }
  return Status::kOk;
}

void to_head_frame(const double frame[12], std::span<float> positions) {
  for (size_t v = 0; v + 2 < positions.size(); v += 3) {
    double q[3];
    for (int c = 0; c < 3; ++c) q[c] = positions[v + c] - frame[c];
    for (int r = 0; r < 3; ++r) positions[v + r] = static_cast<float>(dot3(q, frame + 3 + 3 * r));
  }
}

}  // namespace ssm::cranio
