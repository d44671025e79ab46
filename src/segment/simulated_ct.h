// A simulated contrast-enhanced abdominal CT made from a real label map, so that the label map
// is the ground truth of a segmentation (the real liver label map that Debian's libcgal-demo
// package ships inside /usr/share/doc/libcgal-demo/data.tar.gz, installed by scripts/setup:
// 255 liver, 127 a second organ, 85 and 84 a small structure in the liver's box).
// Exactly, in this order:
//  1. Tissue classes on the label map's grid: the body is, in every axial slice, the ellipse
//     around the labels' bounding box in x and y grown by `body_margin` mm; outside it air.
//     Inside the body and outside the labels: soft tissue where a smooth random field (white
//     noise smoothed with sigma = `texture_sigma` mm, seeded) is positive, fat elsewhere.
//     `liver_label` is liver parenchyma, `organ_label` the second organ (its intensity is
//     `organ_hu`), any other non-zero label a contrast-filled vessel.
//  2. A tumour: a ball of radius `tumour_radius` mm centred at the liver voxel deepest inside
//     the liver (farthest from every non-liver voxel, exact distance transform), the radius
//     cut to 60 % of that depth when the liver is thinner; it replaces parenchyma and stays
//     part of the liver in the ground truth (as the MICCAI 2007 references include tumours).
//  3. Piecewise constant intensities (HU, portal venous phase): air -1000, fat -100, soft
//     tissue at 40, liver 110, tumour 45, second organ 150, vessel 180.
//  4. Partial volume and the scanner's resolution: a Gaussian point spread function of FWHM
//     `psf_fwhm_voxels` voxels on every axis (sigma = FWHM / 2.3548 times the spacing).
//  5. Noise: independent Gaussian noise of SD `noise_sd` HU per voxel (Box-Muller on
//     std::mt19937_64, so the same seed gives the same image on every platform).
//  6. Rounded to whole HU and clamped to [-1024, 3071], stored as int16.
// Ground truth: 1 liver parenchyma, 2 tumour (the liver is the non-zero voxels), on the same
// grid. One liver is one patient: results on it say nothing about a population.
//
// Modelling code: uses the heap.
#pragma once

#include <cstdint>

#include "core/diagnostics.h"
#include "core/status.h"
#include "image/image.h"

namespace ssm {

struct SimulatedCtOptions {
  int liver_label = 255;
  int organ_label = 127;
  double body_margin = 25;    // mm
  double texture_sigma = 6;   // mm
  double tumour_radius = 15;  // mm; 0: no tumour
  double psf_fwhm_voxels = 1.5;
  double noise_sd = 15;  // HU
  uint64_t seed = 1;
  // HU of each class
  double air_hu = -1000, fat_hu = -100, soft_tissue_hu = 40, liver_hu = 110, tumour_hu = 45,
         organ_hu = 150, vessel_hu = 180;
};

struct SimulatedCtReport {
  double tumour_center[3] = {0, 0, 0};  // world mm
  double tumour_radius = 0;             // mm, as placed
  double liver_depth = 0;               // mm, of the deepest liver voxel
  size_t liver_voxels = 0, tumour_voxels = 0;
};

// kInvalidArgument when `labels` is not a single-channel 3-D map, has no liver voxel, or an
// option is out of range.
Status simulate_contrast_ct(const Image& labels, const SimulatedCtOptions& options, Image* ct,
                            Image* truth, Diagnostics& diag, SimulatedCtReport* report = nullptr);

}  // namespace ssm
