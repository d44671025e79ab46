// ssmkit xray --mesh IN --out PROJECTION.png: the simulated X-ray projection of a surface
// (thesis Ch. 7): a cone-beam camera along a coordinate axis through the mesh's centre, the
// thickness image of a closed mesh (or the silhouette of an open one) as a 16-bit PNG, and a
// picture with the silhouette's contour drawn over it.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "../common/output_paths.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "image/png_io.h"
#include "core/file_io.h"
#include "mesh/mesh_io.h"
#include "query/query_device.h"
#include "query/triangle_scene.h"
#include "xray/image_features.h"
#include "xray/thickness_image.h"
#include "xray_camera_json.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit xray --mesh IN --out PROJECTION.png [--picture P.png] [--view AXIS]\n"
      "                   [--pixels N] [--unit MM] [--source-distance MM]\n"
      "                   [--detector-distance MM] [--camera-out C.json] [--threads N]\n"
      "       ssmkit xray fit ... (shape from silhouettes: ssmkit xray fit --help)\n"
      "       ssmkit xray study ... (the Table 7.1 protocol: ssmkit xray study --help)\n"
      "       ssmkit xray pathology-study ... (the cranial case on generated pathological\n"
      "         skulls: ssmkit xray pathology-study --help)\n"
      "       ssmkit xray drr ... (radiographs of CT volumes: ssmkit xray drr --help)\n"
      "       ssmkit xray skull-volume ... (a skull surface as CT: ... --help)\n"
      "\n"
      "Projects a surface (.ply .obj .stl .off .vtk .vtp, mm) with a cone-beam X-ray camera:\n"
      "the source --source-distance (600) before the centre of the mesh's bounding box, the\n"
      "central ray along --view (x, y or z: the positive axis; default y), the detector\n"
      "--detector-distance (1000) from the source with N x N square pixels (--pixels, 512)\n"
      "covering 1.5 times the magnified largest extent of the mesh.\n"
      "A closed mesh gives its thickness image (the length inside the mesh along each pixel's\n"
      "ray), written as a 16-bit grayscale PNG of thickness / --unit (0.01 mm per gray level;\n"
      "clamped at 65535); an open mesh (a skull cap) gives its silhouette (65535 where the ray\n"
      "hits the surface). --picture: an 8-bit RGB picture of the projection with the\n"
      "silhouette's contour in red. Pixels whose rays find no consistent crossing sequence\n"
      "(grazing an edge within float round-off) are written as 0 and counted.\n"
      "--camera-out: the camera as JSON (source, detector_origin, axis_u, axis_v, pixel_size,\n"
      "width, height; mm), as ssmkit xray fit reads it.\n");
}

}  // namespace

int xray_command(int argc, char** argv) {
  if (argc > 0 && std::strcmp(argv[0], "fit") == 0) return xray_fit_command(argc - 1, argv + 1);
  if (argc > 0 && std::strcmp(argv[0], "drr") == 0) return xray_drr_command(argc - 1, argv + 1);
  if (argc > 0 && std::strcmp(argv[0], "skull-volume") == 0) {
    return xray_skull_volume_command(argc - 1, argv + 1);
  }
  if (argc > 0 && std::strcmp(argv[0], "study") == 0) {
    return xray_study_command(argc - 1, argv + 1);
  }
  if (argc > 0 && std::strcmp(argv[0], "pathology-study") == 0) {
    return xray_pathology_study_command(argc - 1, argv + 1);
  }
  const char* mesh_path = nullptr;
  const char* camera_out = nullptr;
  const char* out = nullptr;
  const char* picture = nullptr;
  std::string view = "y";
  uint32_t pixels = 512;
  uint32_t threads = 2;
  double unit = 0.01;
  double source_distance = 600;
  double detector_distance = 1000;
  ssmtools::ArgumentParser parser;
  parser.value("--mesh", &mesh_path);
  parser.value("--out", &out);
  parser.value("--picture", &picture);
  parser.value("--view", &view);
  parser.value("--camera-out", &camera_out);
  parser.whole("--pixels", 1, 8192, &pixels);
  parser.whole("--threads", 1, 64, &threads);
  parser.number("--unit", 0, 1e6, &unit, ssmtools::Interval::kOpenBelow, "--unit (mm)");
  parser.number("--source-distance", 0, 1e6, &source_distance, ssmtools::Interval::kOpenBelow);
  parser.number("--detector-distance", 0, 1e6, &detector_distance, ssmtools::Interval::kOpenBelow);
  switch (parser.parse_or_report("ssmkit xray", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (mesh_path == nullptr || out == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  if (view != "x" && view != "y" && view != "z") {
    std::fprintf(stderr, "ssmkit xray: --view is '%s', expected x, y or z\n", view.c_str());
    return kExitUsage;
  }
  if (!(detector_distance > source_distance)) {
    std::fprintf(stderr,
                 "ssmkit xray: --detector-distance %g must exceed --source-distance %g (the "
                 "detector lies behind the object)\n",
                 detector_distance, source_distance);
    return kExitUsage;
  }
  {
    ssm_tools::PathUses paths;
    paths.input("--mesh", mesh_path);
    paths.output("--out", out);
    if (picture != nullptr) paths.output("--picture", picture);
    if (camera_out != nullptr) paths.output("--camera-out", camera_out);
    if (!ssm_tools::paths_are_distinct("ssmkit xray", paths)) return kExitUsage;
  }
  ssm::Diagnostics diag;
  ssm::TriangleMesh mesh;
  if (ssm::read_mesh(mesh_path, &mesh, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray: %s\n", diag.message());
    return kExitDataError;
  }
  const uint32_t vertex_count = static_cast<uint32_t>(mesh.positions.size() / 3);
  const uint32_t triangle_count = static_cast<uint32_t>(mesh.triangles.size() / 3);
  double low[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, high[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    low[i % 3] = std::min(low[i % 3], double(mesh.positions[i]));
    high[i % 3] = std::max(high[i % 3], double(mesh.positions[i]));
  }
  const int axis = view[0] - 'x';
  double direction[3] = {0, 0, 0}, up[3] = {0, 0, 0}, source[3];
  direction[axis] = 1;
  up[axis == 2 ? 1 : 2] = 1;
  double extent = 0;
  for (int k = 0; k < 3; ++k) {
    extent = std::max(extent, high[k] - low[k]);
    source[k] = 0.5 * (low[k] + high[k]) - source_distance * direction[k];
  }
  const double pixel = 1.5 * extent * detector_distance / source_distance / pixels;
  const double size[2] = {pixel, pixel};
  const double principal[2] = {0.5 * (pixels - 1.0), 0.5 * (pixels - 1.0)};
  ssm::xray::Camera camera;
  if (ssm::xray::make_camera(source, direction, detector_distance, up, size, pixels, pixels,
                             principal, &camera, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray: %s: %s\n", mesh_path, diag.message());
    return kExitDataError;
  }
  ssm::query::QueryDevice device;
  if (device.create(threads, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray: %s\n", diag.message());
    return kExitDataError;
  }
  const size_t bytes = ssm::query::TriangleScene::arena_bytes_required(
      vertex_count, triangle_count, device.thread_count(), ssm::query::SceneOptions{});
  std::unique_ptr<std::byte[]> memory(new std::byte[bytes]);
  ssm::Arena arena(memory.get(), bytes);
  ssm::query::TriangleScene scene;
  if (scene.build(device, mesh.positions.data(), vertex_count, mesh.triangles.data(),
                  triangle_count, ssm::query::SceneOptions{}, arena, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray: %s: %s\n", mesh_path, diag.message());
    return kExitDataError;
  }
  const size_t count = size_t{pixels} * pixels;
  std::vector<float> values(count);
  std::vector<uint8_t> mask(count);
  const auto start = std::chrono::steady_clock::now();
  ssm::xray::ThicknessImageReport report;
  const bool closed = scene.closed();
  if (closed) {
    if (ssm::xray::thickness_image(scene, camera, values.data(), count, &report, diag) !=
        ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit xray: %s: %s\n", mesh_path, diag.message());
      return kExitDataError;
    }
    ssm::xray::silhouette(values.data(), count, mask.data());
  } else {
    if (ssm::xray::silhouette_image(scene, camera, mask.data(), count, &report.covered, diag) !=
        ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit xray: %s: %s\n", mesh_path, diag.message());
      return kExitDataError;
    }
    for (size_t i = 0; i < count; ++i) values[i] = mask[i];
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  float largest = 0;
  for (const float v : values) largest = std::max(largest, std::isnan(v) ? 0.0f : v);
  std::vector<uint16_t> gray(count);
  for (size_t i = 0; i < count; ++i) {
    const double level = closed ? values[i] / unit : 65535.0 * values[i];
    gray[i] =
        static_cast<uint16_t>(std::isnan(level) ? 0 : std::clamp(std::lround(level), 0L, 65535L));
  }
  if (ssm::write_png_gray16(out, gray.data(), pixels, pixels, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray: %s\n", diag.message());
    return kExitDataError;
  }
  if (picture != nullptr) {
    std::vector<uint8_t> edge(count), rgb(3 * count);
    ssm::xray::contour(mask.data(), pixels, pixels, edge.data());
    ssm::xray::overlay_picture(values.data(), pixels, pixels, largest, edge.data(), nullptr,
                               rgb.data());
    if (ssm::write_png_rgb8(picture, rgb.data(), pixels, pixels, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit xray: %s\n", diag.message());
      return kExitDataError;
    }
  }
  std::printf(
      "camera         view +%s, source (%.1f, %.1f, %.1f) mm, detector %g mm away, "
      "%u x %u pixels of %.4f mm\n",
      view.c_str(), source[0], source[1], source[2], detector_distance, pixels, pixels, pixel);
  if (closed) {
    std::printf(
        "thickness      %s: max %.3f mm, %zu pixels covered, %zu unresolved, %zu "
        "overflowed (%.3f s on %u threads)\n",
        out, largest, report.covered, report.unresolved, report.overflowed, seconds,
        device.thread_count());
  } else {
    std::printf("silhouette     %s: open mesh (no thickness), %zu pixels covered (%.3f s)\n", out,
                report.covered, seconds);
  }
  if (camera_out != nullptr) {
    if (ssm::write_file_atomically(camera_out, camera_json(camera), diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit xray: %s\n", diag.message());
      return kExitDataError;
    }
  }
  if (picture != nullptr) std::printf("picture        %s\n", picture);
  if (camera_out != nullptr) std::printf("camera         %s\n", camera_out);
  if (report.unresolved + report.overflowed > 0) {
    std::fprintf(stderr,
                 "ssmkit xray: warning: %zu pixels had no consistent crossing sequence (written "
                 "as 0)\n",
                 report.unresolved + report.overflowed);
  }
  return kExitOk;
}

}  // namespace ssmkit
