// The real newborn mean cranial vault, and how a cranial model compares with it.
//
// The vault is the mean outer calvarium at birth of a paediatric CT population (Liu et al.,
// Sci Rep 13, 2023; docs/newborn-vault.md): 2-D spherical maps in MetaImage files - the 3-D
// position of the surface per pixel, a mask, the bone labels - and four cranial-base landmarks
// (VTK XML). read_newborn_vault() meshes the mask's pixel grid (every `pixel_step`-th pixel; each
// grid square whose four corners are in the vault gives two triangles) in the data's own frame:
// y towards the nasion, z towards the vertex, millimetres.
//
// check_against_newborn_vault() scales the vault to each age by the normative intracranial
// volume curve (linear size = cube root of the volume ratio to birth) and fits the model to it
// (Alg. 6.1 with the model's default prior, from a start that puts the vault's nasion on the
// mean shape's); it reports the fitted shape's Mahalanobis distance and both mean distances,
// the mean shape's distance after a similarity alignment alone (the shape weights held at 0),
// and the vault's and the fit's proportions measured alike (cranio/measurements.h). The vault
// has a nasion but no porions, sella or occiput, so those come from the fitted model: the
// vault's nasion-occiput and maximal length are taken in the fitted head frame, with the fitted
// occiput - a model-transferred definition, stated in every report.
//
// Real-data-derived anatomy; modelling code (heap).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "mesh/triangle_mesh.h"
#include "model/model_file.h"
#include "population/population.h"

namespace ssm::cranio_model {

struct NewbornVault {
  TriangleMesh mesh;                 // data frame, mm
  std::vector<uint8_t> bone;         // per vertex: the bone label 1..7 of the map (0: none)
  double nasion[3] = {};             // the landmark in front of the frontal bone, on the midline
  double base_landmarks[4][3] = {};  // the file's four points in its order (nasion first)
};

// Reads InitialShapeImage.mha, SphericalMaskImage.mha, averageBoneSegmentationSphericalImage.mha
// and InitialLandmarks.vtp from `dir`. pixel_step 1..16. Errors name the file and the problem
// (sizes that disagree, a mask without a vault, a landmark file without four points, a nasion
// that is not the most anterior landmark).
[[nodiscard]] Status read_newborn_vault(const std::string& dir, int pixel_step, NewbornVault* out,
                                        Diagnostics& diag);

// A normative curve by age (years) for both sexes, from a CSV whose header line is followed by
// rows "age, male, female" (the cuMIP normative growth tables: ICV.csv, CI.csv).
struct GrowthCurve {
  std::vector<double> age_years, male, female;
  // Linear interpolation, clamped to the table's ages.
  double at(double age_years_value, cranio::Sex sex) const;
};
[[nodiscard]] Status read_growth_curve(const std::string& path, GrowthCurve* out,
                                       Diagnostics& diag);

struct VaultCheckOptions {
  std::vector<double> ages_months = {0, 3, 6, 12, 20};
  unsigned threads = 1;
};

struct VaultProportions {
  double nasion_occiput = 0, max_length = 0, max_width = 0, cephalic_index = 0;
  double nasion_occiput_over_length = 0;
};

struct VaultAgeCheck {
  double age_months = 0;
  cranio::Sex sex = cranio::Sex::kFemale;
  double scale_to_age = 1;  // the vault's linear scale from birth (cube root of the ICV ratio)
  double norm_cephalic_index = 0;  // the normative curve's value at that age and sex
  // The model fitted to the vault.
  bool fit_ok = false;
  std::string fit_error;
  uint32_t iterations = 0;
  double mahalanobis = 0, fit_scale = 0;
  double vault_to_model_mm = 0, model_to_vault_mm = 0;  // mean closest-point distances
  double model_nasion_to_vault_nasion_mm = 0;
  // The mean shape, similarity-aligned (the prior's noise at its largest, 1e4 mm, holds the
  // shape weights near 0).
  double mean_vault_to_model_mm = 0, mean_model_to_vault_mm = 0;
  double mean_nasion_to_vault_nasion_mm = 0;
  double mean_mahalanobis = 0;     // what the strong prior left (near 0)
  VaultProportions vault, fitted;  // both in the fitted model's head frame
};

// Every age of `options` for both sexes. `icv` scales the vault; `cephalic_index` is reported
// beside the measured ones. kMalformed: the model lacks porion_left/right, nasion or occiput.
[[nodiscard]] Status check_against_newborn_vault(const model::ModelView& view,
                                                 const NewbornVault& vault, const GrowthCurve& icv,
                                                 const GrowthCurve& cephalic_index,
                                                 const VaultCheckOptions& options,
                                                 std::vector<VaultAgeCheck>* out,
                                                 Diagnostics& diag);

}  // namespace ssm::cranio_model
