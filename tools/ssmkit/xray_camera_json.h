// The camera file of ssmkit xray: one JSON object with the cone-beam camera's fields
// (src/xray/camera.h), lengths in mm:
//   {"source": [x, y, z], "detector_origin": [x, y, z], "axis_u": [x, y, z],
//    "axis_v": [x, y, z], "pixel_size": [du, dv], "width": W, "height": H}
// `ssmkit xray --camera-out` writes it; `ssmkit xray fit --camera` reads it. Tools only.
#pragma once

#include <string>

#include "xray/camera.h"

namespace ssmkit {

std::string camera_json(const ssm::xray::Camera& camera);

// Parses a camera file's text: every field present once, no other key, numbers finite, then
// validate_camera. False with `error` naming the field (or the offending character) otherwise.
bool parse_camera_json(const std::string& text, ssm::xray::Camera* out, std::string* error);

}  // namespace ssmkit
