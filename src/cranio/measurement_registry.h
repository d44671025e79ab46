// The registry of the head measurements a template can be made from: every supported caliper
// and tape measurement with its anthropometric definition (landmarks as in Farkas, Anthropometry
// of the Head and Face, 1994, and Martin & Saller; abbreviations g glabella, op opisthocranion,
// eu euryon, po porion, v vertex, n nasion, t tragion), its definition on a model instance (the
// one the template fit and measure_definitions() compute), the instrument, the skin contacts
// (for the soft-tissue correction), the SD of one reading and the definition's version.
//
// Every definition on a model instance is in the head frame of the instance's landmarks: origin
// o the porion midpoint, up the unit normal of the porion-nasion plane on the side of the vertex
// (the farther extreme), forward the unit direction in that plane perpendicular to the porion
// line towards the nasion, lateral = forward x up along the porion line (a right-handed frame;
// towards porion_left when the landmarks follow the convention of head_frame() in
// measurements.h, as the shipped model's do):
//
//   porion_width        |porion_left - porion_right|
//   nasion_occiput      |nasion - occiput|
//   vertex_height       max_v (x_v - o) . up
//   head_breadth        max_v (x_v - o) . lateral + max_v -(x_v - o) . lateral
//   head_length         max_v (x_v - o) . forward + max_v -(x_v - o) . forward
//   head_circumference  the perimeter of the convex hull of the vertices projected onto the
//                       plane spanned by lateral and forward: by Cauchy's formula the integral of
//                       the outline's support function h(theta) = max_v (x_v - o) . u(theta),
//                       u(theta) = cos(theta) forward + sin(theta) lateral, taken by the
//                       trapezoid rule over kCircumferenceDirections directions (exact for a
//                       circle, spectrally accurate for a smooth outline)
//
// The maxima are exact here; the template fit replaces each by a smooth maximum (see
// src/fit/measurement_fit.h) and reports the exact value. Kernel code: no allocation.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm::cranio {

// Ids are stable (append-only): they are the C ABI's measurement ids.
enum MeasurementId : int {
  kPorionWidth = 0,
  kNasionOcciput = 1,
  kVertexHeight = 2,
  kHeadBreadth = 3,
  kHeadLength = 4,
  kHeadCircumference = 5,
};
inline constexpr int kRegistryMeasurementCount = 6;
// The thesis's three (Lamecker 2008, Sec. 6.4): ids 0..2.
inline constexpr int kThesisMeasurementCount = 3;

enum class Instrument : int { kSpreadingCaliper = 0, kSlidingCaliper = 1, kTape = 2 };
const char* instrument_name(Instrument instrument);  // "spreading_caliper", ...

// Directions of the support function in the circumference (see above).
inline constexpr int kCircumferenceDirections = 64;

struct MeasurementDefinition {
  MeasurementId id;
  const char* name;          // "head_circumference": the CLI's and the ABI's name
  const char* abbreviation;  // anthropometric landmarks: "g-op", "eu-eu", ...
  const char* anatomical;    // the definition in anthropometric terms
  const char* on_model;      // the definition on a model instance (the header above)
  Instrument instrument;
  // Caliper contacts on the skin (each adds one soft-tissue thickness between skin and bone);
  // 0 for the tape, which lies on the skin all round.
  int skin_contacts;
  // Bone = skin - soft_tissue_factor * thickness: the contacts for a caliper, 2 pi for the tape
  // (a convex outline offset outwards by t grows in perimeter by 2 pi t).
  double soft_tissue_factor;
  // SD of one reading (mm): the measurement's weight in the template. An ASSUMPTION (no norm
  // here measures reading reproducibility): 0.5 mm for a caliper, 1.0 mm for the tape.
  double reading_sd_mm;
  // Accepted skin-level range (mm): the infant norms +- 5 SD (docs/cranial-template.md).
  double min_mm, max_mm;
  uint32_t version;  // of the definition on the model: raised when it changes
};

// The definition of `id`, or nullptr for an unknown id.
const MeasurementDefinition* measurement_definition(int id);
// The id of the measurement called `name`, or -1.
int find_measurement(std::string_view name);

struct RegistryLandmarks {
  double porion_left[3], porion_right[3], nasion[3], occiput[3];
};

// Every registry measurement of the instance with vertices `positions` (3 floats per vertex)
// and landmarks `landmarks`, by the exact definitions above, into out[kRegistryMeasurementCount]
// (mm). frame (may be null): origin, lateral, forward, up (12 doubles, the head frame above).
// Errors: kInvalidArgument
// (no vertices, a degenerate frame), kNonFinite. Allocates nothing.
[[nodiscard]] Status measure_definitions(std::span<const float> positions,
                                         const RegistryLandmarks& landmarks,
                                         double out[kRegistryMeasurementCount], double* frame,
                                         Diagnostics& diag);

// Rewrites `positions` (3 floats per vertex) from the model frame into the head frame
// `frame` (origin, lateral, forward, up: 12 doubles, as measure_definitions() writes it):
// x' = ((x - o) . lateral, (x - o) . forward, (x - o) . up). Allocates nothing.
void to_head_frame(const double frame[12], std::span<float> positions);

}  // namespace ssm::cranio
