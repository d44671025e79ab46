// ssmkit xray drr --volume CT --out DRR.png: the digitally reconstructed radiograph of a CT
// volume (src/xray/drr.h): a cone-beam camera along a coordinate axis through the volume's
// centre, the Beer-Lambert intensity as a 16-bit PNG, a picture with the Canny edges, and the
// camera file that ssmkit xray fit reads.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "../common/output_paths.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/file_io.h"
#include "core/thread_pool.h"
#include "image/image.h"
#include "image/png_io.h"
#include "image/volume_io.h"
#include "xray/canny.h"
#include "xray/drr.h"
#include "xray/image_features.h"
#include "xray_camera_json.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit xray drr --volume CT --out DRR.png [--picture P.png] [--view AXIS]\n"
      "                       [--hounsfield] [--mu-water PER_MM] [--mu-scale S] [--step MM]\n"
      "                       [--pixels N] [--source-distance MM] [--detector-distance MM]\n"
      "                       [--camera-out C.json] [--threads N]\n"
      "\n"
      "The digitally reconstructed radiograph of a 3-D volume (.nrrd .nhdr .nii .nii.gz .mha\n"
      ".mhd .inr): per pixel the line integral L of the attenuation along the ray from the\n"
      "source, by ray marching (steps of at most --step mm, default half the finest spacing)\n"
      "through the trilinear interpolant, written as the Beer-Lambert intensity\n"
      "65535 exp(-L) (16-bit grayscale: bright where little is absorbed). Values are\n"
      "attenuation coefficients per mm times --mu-scale (default 1), or with --hounsfield CT\n"
      "numbers: mu = --mu-water (default 0.02 per mm) x (1 + HU / 1000), at least 0.\n"
      "The camera: the source --source-distance (600) before the centre of the volume's box,\n"
      "the central ray along --view (x, y or z, default y), the detector\n"
      "--detector-distance (1000) from the source, N x N pixels (--pixels, 512) covering 1.5\n"
      "times the magnified largest extent of the box. --picture: the radiograph (attenuation\n"
      "bright) with its Canny edges in green. --camera-out: the camera file of xray fit.\n");
}

}  // namespace

int xray_drr_command(int argc, char** argv) {
  const char* volume_path = nullptr;
  const char* out = nullptr;
  const char* picture = nullptr;
  const char* camera_out = nullptr;
  std::string view = "y";
  bool hounsfield = false;
  uint32_t pixels = 512, threads = 2;
  double mu_water = 0.02, mu_scale = 1, step = 0;
  double source_distance = 600, detector_distance = 1000;
  ssmtools::ArgumentParser parser;
  parser.value("--volume", &volume_path);
  parser.value("--out", &out);
  parser.value("--picture", &picture);
  parser.value("--camera-out", &camera_out);
  parser.value("--view", &view);
  parser.flag("--hounsfield", &hounsfield);
  parser.whole("--pixels", 1, 8192, &pixels);
  parser.whole("--threads", 1, 64, &threads);
  parser.number("--mu-water", 0, 1e3, &mu_water, ssmtools::Interval::kOpenBelow);
  parser.number("--mu-scale", 0, 1e9, &mu_scale, ssmtools::Interval::kOpenBelow);
  parser.number("--step", 0, 1e3, &step, ssmtools::Interval::kOpenBelow);
  parser.number("--source-distance", 0, 1e6, &source_distance, ssmtools::Interval::kOpenBelow);
  parser.number("--detector-distance", 0, 1e6, &detector_distance, ssmtools::Interval::kOpenBelow);
  switch (parser.parse_or_report("ssmkit xray drr", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (volume_path == nullptr || out == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  if (view != "x" && view != "y" && view != "z") {
    std::fprintf(stderr, "ssmkit xray drr: --view is '%s', expected x, y or z\n", view.c_str());
    return kExitUsage;
  }
  if (!(detector_distance > source_distance)) {
    std::fprintf(stderr,
                 "ssmkit xray drr: --detector-distance %g must exceed --source-distance %g (the "
                 "detector lies behind the object)\n",
                 detector_distance, source_distance);
    return kExitUsage;
  }
  {
    ssm_tools::PathUses paths;
    paths.input("--volume", volume_path);
    paths.output("--out", out);
    if (picture != nullptr) paths.output("--picture", picture);
    if (camera_out != nullptr) paths.output("--camera-out", camera_out);
    if (!ssm_tools::paths_are_distinct("ssmkit xray drr", paths)) return kExitUsage;
  }
  ssm::Diagnostics diag;
  ssm::Image image;
  if (ssm::read_volume(volume_path, &image, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray drr: %s\n", diag.message());
    return kExitDataError;
  }
  if (image.dimension != 3 || image.channels != 1) {
    std::fprintf(stderr, "ssmkit xray drr: %s: a %d-D image of %d channels (needs 3-D, one)\n",
                 volume_path, image.dimension, image.channels);
    return kExitDataError;
  }
  ssm::xray::VolumeView volume;
  volume.values = image.values.data();
  for (int a = 0; a < 3; ++a) {
    volume.size[a] = static_cast<uint32_t>(image.size[a]);
    volume.spacing[a] = image.spacing[a];
    volume.origin[a] = image.origin[a];
    for (int k = 0; k < 3; ++k) volume.axis[a][k] = image.axis[a][k];
  }
  // The box of the voxel centres in world coordinates, by its 8 corners.
  double low[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, high[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
  for (int corner = 0; corner < 8; ++corner) {
    double p[3] = {image.origin[0], image.origin[1], image.origin[2]};
    for (int a = 0; a < 3; ++a) {
      const double index = (corner >> a & 1) ? double(image.size[a] - 1) : 0.0;
      for (int k = 0; k < 3; ++k) p[k] += index * image.spacing[a] * image.axis[a][k];
    }
    for (int k = 0; k < 3; ++k) {
      low[k] = std::min(low[k], p[k]);
      high[k] = std::max(high[k], p[k]);
    }
  }
  const int axis = view[0] - 'x';
  double direction[3] = {0, 0, 0}, up[3] = {0, 0, 0}, source[3], extent = 0;
  direction[axis] = 1;
  up[axis == 2 ? 1 : 2] = 1;
  for (int k = 0; k < 3; ++k) {
    extent = std::max(extent, high[k] - low[k]);
    source[k] = 0.5 * (low[k] + high[k]) - source_distance * direction[k];
  }
  const double pixel = 1.5 * std::max(extent, 1e-6) * detector_distance / source_distance / pixels;
  const double size[2] = {pixel, pixel};
  const double principal[2] = {0.5 * (pixels - 1.0), 0.5 * (pixels - 1.0)};
  ssm::xray::Camera camera;
  if (ssm::xray::make_camera(source, direction, detector_distance, up, size, pixels, pixels,
                             principal, &camera, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray drr: %s: %s\n", volume_path, diag.message());
    return kExitDataError;
  }
  ssm::ThreadPool pool;
  if (pool.start(threads, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray drr: %s\n", diag.message());
    return kExitDataError;
  }
  ssm::xray::DrrOptions options;
  options.values =
      hounsfield ? ssm::xray::VolumeValues::kHounsfield : ssm::xray::VolumeValues::kAttenuation;
  options.mu_water = mu_water;
  options.scale = mu_scale;
  options.step = step;
  const size_t count = size_t{pixels} * pixels;
  std::vector<float> line(count);
  ssm::xray::DrrReport report;
  const auto start = std::chrono::steady_clock::now();
  if (ssm::xray::drr_line_integrals(volume, camera, options, line.data(), count, &pool, &report,
                                    diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray drr: %s: %s\n", volume_path, diag.message());
    return kExitDataError;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::vector<float> intensity(count);
  ssm::xray::drr_intensity(line.data(), count, 65535.0, intensity.data());
  std::vector<uint16_t> gray(count);
  for (size_t i = 0; i < count; ++i) {
    gray[i] = static_cast<uint16_t>(std::clamp(std::lround(intensity[i]), 0L, 65535L));
  }
  if (ssm::write_png_gray16(out, gray.data(), pixels, pixels, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray drr: %s\n", diag.message());
    return kExitDataError;
  }
  size_t edge_count = 0;
  if (picture != nullptr) {
    std::vector<float> scratch(ssm::xray::canny_scratch_floats(pixels, pixels));
    std::vector<uint32_t> stack(count);
    std::vector<uint8_t> edges(count), rgb(3 * count);
    if (ssm::xray::canny_edges(line.data(), pixels, pixels, {}, scratch.data(), scratch.size(),
                               stack.data(), stack.size(), edges.data(), &edge_count,
                               diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit xray drr: %s\n", diag.message());
      return kExitDataError;
    }
    ssm::xray::overlay_picture(line.data(), pixels, pixels,
                               static_cast<float>(report.max_line_integral), nullptr, edges.data(),
                               rgb.data());
    if (ssm::write_png_rgb8(picture, rgb.data(), pixels, pixels, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit xray drr: %s\n", diag.message());
      return kExitDataError;
    }
  }
  if (camera_out != nullptr &&
      ssm::write_file_atomically(camera_out, camera_json(camera), diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray drr: %s\n", diag.message());
    return kExitDataError;
  }
  std::printf(
      "camera         view +%s, source (%.1f, %.1f, %.1f) mm, detector %g mm away, "
      "%u x %u pixels of %.4f mm\n",
      view.c_str(), source[0], source[1], source[2], detector_distance, pixels, pixels, pixel);
  std::printf(
      "drr            %s: max line integral %.3f (transmission %.4f), %zu pixels "
      "attenuated (%.3f s on %u threads)\n",
      out, report.max_line_integral, std::exp(-report.max_line_integral), report.covered, seconds,
      pool.size());
  if (picture != nullptr)
    std::printf("picture        %s (%zu Canny edge pixels)\n", picture, edge_count);
  if (camera_out != nullptr) std::printf("camera         %s\n", camera_out);
  return kExitOk;
}

}  // namespace ssmkit
