// The liver model's initial position from the lungs (Lamecker 2008, Sec. 5.5.6): the patient's
// position in the scanner is known (here: the image's world frame is LPS, so the feet -> head
// direction is +z and the patient's right is -x). All connected components (6-neighbours) of
// voxels below -600 HU are found; of those adjacent to the upper (head-end) border of the
// volume the largest two are the left and right lobes of the lung; the one on the patient's
// right is projected along the patient axis from feet to head, and the centre and orientation
// of the resulting area are determined; the liver model is translated and oriented according
// to the centre, back-projected onto the lower rim of the right lobe, and that orientation.
//
// Readings where the text leaves a choice:
//   - "adjacent to the upper border" and a lung: a component that touches the head-end face and
//     none of the four side faces (the air around the body touches those);
//   - the orientation: the angle (about +z, from +x towards +y) of the principal axis of the
//     projected area; an axis has no sign, so the angle is taken in (-90, 90] degrees;
//   - back-projected onto the lower rim: the most inferior lobe voxel in the column of the
//     projected area nearest its centre;
//   - the model below it: the mean shape, turned about +z by the lobe's angle minus
//     `reference_angle_deg` (the lobe's angle in the frame the model was built in; the model
//     is not turned when they agree), is moved so that its most superior vertex lies
//     `gap_mm` below the rim point (the liver's dome under the lung's base).
//
// Modelling code: uses the heap.
#pragma once

#include <cstddef>

#include "core/diagnostics.h"
#include "core/status.h"
#include "geometry/vec3.h"
#include "image/image.h"
#include "model/model_file.h"
#include "model/shape_model.h"

namespace ssm {

struct LungOptions {
  double air_threshold = -600;  // HU
};

struct RightLung {
  size_t voxels = 0;        // of the right lobe
  size_t other_voxels = 0;  // of the left lobe
  geometry::Vec3d centre;   // world mm: the projected area's centre on the lower rim
  double angle_deg = 0;     // orientation of the projected area, about +z, in (-90, 90]
  double area_mm2 = 0;      // of the projected area
};

// kNotFound naming what is missing when fewer than two lung components exist; kInvalidArgument
// for an image that is not a 3-D single-channel volume or whose axes have no head-end face.
Status find_right_lung(const Image& ct, const LungOptions& options, RightLung* out,
                       Diagnostics& diag);

struct LungPlacementOptions {
  double reference_angle_deg = 0;
  double gap_mm = 0;
};

// T^0 of Alg. 5.1 (b = 0) for `model` below the right lung.
Status liver_pose_below_lung(const model::ModelView& model, const RightLung& lung,
                             const LungPlacementOptions& options, model::Similarity* pose,
                             Diagnostics& diag);

}  // namespace ssm
