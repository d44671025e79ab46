// Thickness images (Lamecker 2008, Sec. 7.2, Fig. 7.2): per detector pixel, the length inside
// a closed mesh along the ray from the source to the pixel centre, i.e. the simulated X-ray
// path length through the shape. Each ray is the query engine's thickness query (Embree all
// hits, crossing sequence checked, retried sideways when inconsistent); rows are spread over
// the scene's device thread pool.
//
// Kernel code: fixed memory. The caller gives the output array; nothing is allocated.
#pragma once

#include <cstddef>

#include "core/diagnostics.h"
#include "query/triangle_scene.h"
#include "xray/camera.h"

namespace ssm::xray {

struct ThicknessImageReport {
  size_t unresolved = 0;  // pixels whose crossings stayed inconsistent (NaN in the image)
  size_t overflowed = 0;  // pixels with more crossings than the scene's hit buffer (NaN)
  size_t covered = 0;     // pixels with thickness > 0
};

// Fills out[row * width + column] (camera.width * camera.height floats, `count`) with the
// thickness in the mesh's length unit. kInvalidArgument for a bad camera (validate_camera), a
// source farther out than query::kMaxRayCoordinate, or an open scene (it has no inside);
// kBufferTooSmall when count is short. Pixels the query cannot resolve are NaN and
// counted in the report (the call still returns kOk; callers decide what a NaN pixel means).
[[nodiscard]] Status thickness_image(const query::TriangleScene& scene, const Camera& camera,
                                     float* out, size_t count, ThicknessImageReport* report,
                                     Diagnostics& diag);

// mask[row * width + column] = 1 where the ray from the source through the pixel centre hits
// the mesh at all (first hit), else 0: the silhouette of any mesh, also of an open surface
// such as a skull cap, which has no inside and so no thickness. For a closed mesh it equals
// silhouette(thickness image) except on rays that only graze an edge. *covered (optional):
// the number of 1s. Same errors as thickness_image() except that open meshes are fine.
[[nodiscard]] Status silhouette_image(const query::TriangleScene& scene, const Camera& camera,
                                      uint8_t* mask, size_t count, size_t* covered,
                                      Diagnostics& diag);

// The same silhouette without a scene: every triangle projected and filled on the pixel grid
// (a pixel is covered when its centre lies inside or on the edge of a projected triangle, i.e.
// when the ray to the centre meets the triangle). For the many silhouettes of a fit, where a
// scene build per instance would cost more than the rays. positions: 3 floats per vertex;
// triangles: 3 indices each (checked against vertex_count). Triangles with a corner not in
// front of the source are skipped and counted in *skipped (optional). The mask is cleared
// first; *covered (optional) counts its 1s.
[[nodiscard]] Status rasterize_silhouette(const Camera& camera, const float* positions,
                                          uint32_t vertex_count, const uint32_t* triangles,
                                          uint32_t triangle_count, uint8_t* mask, size_t count,
                                          size_t* covered, size_t* skipped, Diagnostics& diag);

}  // namespace ssm::xray
