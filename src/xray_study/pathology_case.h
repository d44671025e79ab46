// The cranial case of shape from X-ray projections (Lamecker 2008, Sec. 7.4 with the template
// of Sec. 6.4) on generated pathological skulls: AP and lateral bone-thickness images of each
// skull, the model fitted to them, the 3-D surface error of the estimate against the skull
// (Table 7.1's mean, median, max) and the healthy template that follows.
//
// Per case (a pathology variant of a held-out healthy skull of the model's own generator,
// population.h):
//  1. the skull (an open cap in its head frame) is made a simulated CT volume (skull_volume:
//     a bone shell inside the surface) and its AP (along the head frame's forward axis) and
//     lateral (along its lateral axis) DRRs are divided by the bone's attenuation: images of
//     the bone thickness along each ray, mm (the "thickness images"; a cap has no inside, its
//     bone has). The silhouettes are the pixels with more than min_thickness_mm of bone.
//  2. T: the model frame -> the skull's frame, the similarity from the model mean's four base
//     landmarks (porions, nasion, occiput) to the skull's (as marked in the two views; the
//     model's shapes were aligned by similarity Procrustes, so its size is in T); the fit
//     corrects it rigidly (fit_pose) while fitting b from the mean (silhouette_fit.h).
//  3. the error: the symmetric surface distance between the fitted instance and the skull.
//  4. the template that follows, as in the measurement path: the three bone measurements
//     (porion width, nasion-occiput length, vertex height) taken on the fitted instance, and
//     the template from them (fit/measurement_fit.h, no soft tissue); compared with the healthy
//     counterpart (mean symmetric distance after rigid landmark alignment), next to the
//     template from the true skull's measurements.
// Synthetic data only. Modelling code (heap).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "model/model_file.h"
#include "population/population.h"
#include "xray/camera.h"
#include "xray_study/projection_study.h"

namespace ssm::xray {

struct PathologyCaseOptions {
  uint32_t per_pathology = 2;  // variants of each pathology (each of its own healthy skull)
  uint32_t pixels = 96;        // per side of each image
  uint32_t levels = 3;
  uint32_t modes = 9;
  double spacing = 1.5;           // the simulated CT's voxels, mm
  double min_thickness_mm = 1.0;  // a silhouette pixel's least bone along its ray
  unsigned threads = 2;
  // Which pathologies (empty: all five of the generator).
  std::vector<cranio::Pathology> pathologies;
  // Keep each case's images (PathologyCase::views) for pictures.
  bool keep_images = false;
};

// One view of a case, kept with options.keep_images: the bone-thickness image (mm) and three
// silhouettes in its camera: the target's (thickness > min_thickness_mm), the estimate's and
// the mean's at the landmark T (the fit's start).
struct PathologyCaseView {
  Camera camera;
  std::vector<float> thickness_mm;
  std::vector<uint8_t> target, fitted, mean_at_t;
};

struct PathologyCase {
  cranio::Pathology pathology = cranio::Pathology::kNone;
  uint32_t healthy_index = 0;  // population index of the healthy counterpart
  uint32_t variant = 0;
  SurfaceError mean_shape;                            // the mean at T against the skull
  SurfaceError fitted;                                // the X-ray estimate against the skull
  double contour_rms_start = 0, contour_rms_end = 0;  // px, both views
  uint32_t evaluations = 0;
  double mahalanobis = 0;
  double measured_mm[3] = {};  // on the estimate: porion width, nasion-occiput, vertex height
  double truth_mm[3] = {};     // on the skull
  // The healthy templates against the healthy counterpart (mean symmetric distance, mm); NaN
  // when the template was refused (refusal says why).
  double template_xray_asd_mm = 0;
  double template_truth_asd_mm = 0;
  std::string refusal;
  std::vector<PathologyCaseView> views;  // AP, lateral; empty unless options.keep_images
};

struct PathologyCaseRow {  // mean +- sample SD over cases
  double mean = 0, mean_sd = 0, median = 0, median_sd = 0, max = 0, max_sd = 0;
};

struct PathologyCaseStudy {
  std::vector<PathologyCase> cases;
  PathologyCaseRow mean_shape, fitted;
  double template_xray_asd_mm = 0, template_truth_asd_mm = 0;  // means over the accepted
};

// kMalformed for a model without the generator's population metadata or the base landmarks;
// kInvalidArgument for options out of range; the steps' errors name the case.
[[nodiscard]] Status run_pathology_cases(const model::ModelView& view,
                                         const PathologyCaseOptions& options,
                                         PathologyCaseStudy* out, Diagnostics& diag);

}  // namespace ssm::xray
