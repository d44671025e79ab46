// ssmkit xray fit: shape from one or two X-ray silhouettes (thesis Sec. 7.2, eq. 7.1 with the
// contour distance D of eq. 7.3): the model weights b whose projected silhouettes match the
// given ones in the given (calibrated) cameras, the pose known (model coordinates) or corrected
// rigidly, the cameras' intrinsics K known or fitted from nominal ones, by the interval-based
// search on an image pyramid (src/xray_fit/silhouette_fit.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "../common/output_paths.h"
#include "../common/output_set.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/file_io.h"
#include "image/png_io.h"
#include "json_text.h"
#include "mesh/mesh_io.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "template_outputs.h"
#include "xray/canny.h"
#include "xray/image_features.h"
#include "xray_camera_json.h"
#include "xray_fit/silhouette_fit.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit xray fit --silhouette S.png --camera C.json [--silhouette2 S2.png\n"
      "                       --camera2 C2.json] --out FITTED.ply [--model FILE]\n"
      "                       [--report R.json] [--picture P.png] [--modes N] [--levels N]\n"
      "                       [--radiographs] [--fit-pose] [--fit-intrinsics]\n"
      "                       [--distance-step MM] [--principal-step PX]\n"
      "                       [--camera-out C.json] [--camera2-out C2.json] [--threads N]\n"
      "\n"
      "Fits the model's shape weights to one or two silhouettes (grayscale PNG, nonzero =\n"
      "inside) seen by calibrated cone-beam cameras (camera JSON, as written by\n"
      "`ssmkit xray --camera-out`), the pose being the model's own frame. The search\n"
      "evaluates the contour distance D at the bounds of an interval about the weights on an\n"
      "image pyramid (--levels, 3) over the leading --modes (8) modes, within 3 SD of the mean.\n"
      "  --radiographs  the PNGs are radiographs (as ssmkit xray drr writes them: 65535 exp(-L)),\n"
      "             not masks: each silhouette is the region its Canny edges enclose\n"
      "  --fit-pose also a rigid correction of the pose (translation, rotation about the\n"
      "             mean's centroid) with the weights; report \"pose\": mm, rotation vector\n"
      "  --fit-intrinsics  also the intrinsics K of every view, the given cameras taken as\n"
      "             nominal: the source-detector distance (the detector moves along its normal,\n"
      "             --distance-step 20 mm per unit of the interval) and the principal point (the\n"
      "             detector slides in its plane, --principal-step 4 px), the source and the\n"
      "             detector's orientation kept; report \"intrinsics\" per view: the change of\n"
      "             the distance (mm) and of the principal point (px) and the fitted camera.\n"
      "             --modes 0 fits K (and the pose with --fit-pose) alone, the shape the mean\n"
      "  --camera-out, --camera2-out  the fitted camera of view 1, 2 as camera JSON\n"
      "  --out      the fitted mesh (.ply .obj .stl .off .vtk .vtp), written atomically\n"
      "  --report   JSON: D, its RMS and Hausdorff distance per view, the Mahalanobis\n"
      "             distance, the weights, the pyramid levels\n"
      "  --picture  the targets in gray with their contours green and the fitted silhouettes'\n"
      "             contours red (yellow where they agree), the views side by side\n"
      "Default model: %s\n",
      default_model_for_help().c_str());
}

bool read_view(const char* silhouette_path, const char* camera_path, bool radiograph,
               ssm::xray::SilhouetteView* out) {
  std::string text;
  ssm::Diagnostics diag;
  if (ssm::read_whole_file(camera_path, &text, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray fit: %s\n", diag.message());
    return false;
  }
  std::string error;
  if (!parse_camera_json(text, &out->camera, &error)) {
    std::fprintf(stderr, "ssmkit xray fit: camera %s: %s\n", camera_path, error.c_str());
    return false;
  }
  ssm::GrayImage16 image;
  if (ssm::read_png_gray16(silhouette_path, &image, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray fit: %s\n", diag.message());
    return false;
  }
  if (image.width != out->camera.width || image.height != out->camera.height) {
    std::fprintf(stderr,
                 "ssmkit xray fit: silhouette %s is %u x %u pixels, but camera %s has %u x %u\n",
                 silhouette_path, image.width, image.height, camera_path, out->camera.width,
                 out->camera.height);
    return false;
  }
  const size_t n = image.values.size();
  out->mask.resize(n);
  if (!radiograph) {
    for (size_t i = 0; i < n; ++i) out->mask[i] = image.values[i] != 0;
    return true;
  }
  // A radiograph (intensity I = 65535 exp(-L)): the region its Canny edges enclose, the edges
  // found on the line integral L = -log(I / 65535).
  std::vector<float> line(n), scratch(ssm::xray::canny_scratch_floats(image.width, image.height));
  for (size_t i = 0; i < n; ++i) {
    line[i] = static_cast<float>(-std::log(std::max<double>(image.values[i], 1.0) / 65535.0));
  }
  std::vector<uint32_t> stack(n);
  std::vector<uint8_t> edges(n);
  size_t edge_count = 0;
  if (ssm::xray::canny_edges(line.data(), image.width, image.height, {}, scratch.data(),
                             scratch.size(), stack.data(), n, edges.data(), &edge_count,
                             diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray fit: radiograph %s: %s\n", silhouette_path, diag.message());
    return false;
  }
  if (ssm::xray::enclosed_region(edges.data(), image.width, image.height, 1, stack.data(),
                                 out->mask.data()) == 0) {
    std::fprintf(stderr,
                 "ssmkit xray fit: radiograph %s: its %zu Canny edge pixels enclose "
                 "nothing (no closed outline)\n",
                 silhouette_path, edge_count);
    return false;
  }
  return true;
}

}  // namespace

int xray_fit_command(int argc, char** argv) {
  const char* silhouettes[2] = {nullptr, nullptr};
  const char* cameras[2] = {nullptr, nullptr};
  const char* out = nullptr;
  const char* model_path = nullptr;
  const char* report_path = nullptr;
  const char* picture = nullptr;
  const char* camera_outs[2] = {nullptr, nullptr};
  bool radiographs = false;
  ssm::xray::SilhouetteFitOptions options;
  ssmtools::ArgumentParser parser;
  parser.value("--silhouette", &silhouettes[0]);
  parser.value("--camera", &cameras[0]);
  parser.value("--silhouette2", &silhouettes[1]);
  parser.value("--camera2", &cameras[1]);
  parser.value("--out", &out);
  parser.value("--model", &model_path);
  parser.value("--report", &report_path);
  parser.value("--picture", &picture);
  parser.flag("--radiographs", &radiographs);
  parser.flag("--fit-pose", &options.fit_pose);
  parser.flag("--fit-intrinsics", &options.fit_intrinsics);
  parser.value("--camera-out", &camera_outs[0]);
  parser.value("--camera2-out", &camera_outs[1]);
  parser.number("--distance-step", 0, 1e4, &options.intrinsic_distance_mm,
                ssmtools::Interval::kOpenBelow);
  parser.number("--principal-step", 0, 1e4, &options.intrinsic_principal_px,
                ssmtools::Interval::kOpenBelow);
  parser.whole("--modes", 0, 1000, &options.modes);
  parser.whole("--levels", 1, 8, &options.levels);
  parser.whole("--threads", 1, 64, &options.threads);
  switch (parser.parse_or_report("ssmkit xray fit", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (silhouettes[0] == nullptr || cameras[0] == nullptr || out == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  if ((silhouettes[1] == nullptr) != (cameras[1] == nullptr)) {
    std::fprintf(stderr, "ssmkit xray fit: --silhouette2 and --camera2 go together\n");
    return kExitUsage;
  }
  if (camera_outs[1] != nullptr && silhouettes[1] == nullptr) {
    std::fprintf(stderr, "ssmkit xray fit: --camera2-out needs a second view (--silhouette2)\n");
    return kExitUsage;
  }
  if (options.modes == 0 && !options.fit_pose && !options.fit_intrinsics) {
    std::fprintf(stderr,
                 "ssmkit xray fit: --modes 0 fits nothing without --fit-pose or "
                 "--fit-intrinsics\n");
    return kExitUsage;
  }
  std::string default_model;
  if (model_path == nullptr) {
    if (!resolve_default_model("ssmkit xray fit", &default_model)) return kExitDataError;
    model_path = default_model.c_str();
  }
  {
    ssm_tools::PathUses paths;
    paths.input("--silhouette", silhouettes[0]);
    paths.input("--camera", cameras[0]);
    if (silhouettes[1] != nullptr) {
      paths.input("--silhouette2", silhouettes[1]);
      paths.input("--camera2", cameras[1]);
    }
    paths.input("--model", model_path);
    paths.output("--out", out);
    if (report_path != nullptr) paths.output("--report", report_path);
    if (picture != nullptr) paths.output("--picture", picture);
    if (camera_outs[0] != nullptr) paths.output("--camera-out", camera_outs[0]);
    if (camera_outs[1] != nullptr) paths.output("--camera2-out", camera_outs[1]);
    if (!ssm_tools::paths_are_distinct("ssmkit xray fit", paths)) return kExitUsage;
  }
  const int view_count = silhouettes[1] != nullptr ? 2 : 1;
  std::vector<ssm::xray::SilhouetteView> targets(view_count);
  for (int v = 0; v < view_count; ++v) {
    if (!read_view(silhouettes[v], cameras[v], radiographs, &targets[v])) return kExitDataError;
  }
  ssm::Diagnostics diag;
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  if (ssm::model::read_file_bytes(model_path, &bytes, diag) != ssm::Status::kOk ||
      ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray fit: model %s: %s\n", model_path, diag.message());
    return kExitDataError;
  }
  if (view.triangle_count() == 0) {
    std::fprintf(stderr, "ssmkit xray fit: model %s has no triangles (no silhouette)\n",
                 model_path);
    return kExitDataError;
  }
  options.modes = std::min(options.modes, view.mode_count);
  ssm::xray::SilhouetteFitReport report;
  if (ssm::xray::fit_silhouettes(view, {}, targets, {}, options, &report, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray fit: %s\n", diag.message());
    return kExitDataError;
  }
  // The fitted silhouettes (in the fitted cameras) and their contour distance D per view
  // (eq. 7.3).
  std::vector<ssm::xray::SilhouetteView> fitted = targets;
  for (int v = 0; v < view_count; ++v) fitted[v].camera = report.cameras[v];
  if (ssm::xray::project_silhouettes(view, report.transform, report.weights, fitted, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray fit: %s\n", diag.message());
    return kExitDataError;
  }
  std::vector<ssm::xray::ContourDistance> distances(view_count);
  for (int v = 0; v < view_count; ++v) {
    const uint32_t w = targets[v].camera.width, h = targets[v].camera.height;
    const size_t n = size_t{w} * h;
    std::vector<uint8_t> ca(n), cb(n);
    std::vector<float> da(n), db(n);
    std::vector<double> scratch(ssm::xray::distance_transform_scratch(w, h));
    ssm::xray::ContourBuffers buffers{ca.data(), cb.data(),      da.data(),
                                      db.data(), scratch.data(), scratch.size()};
    if (ssm::xray::contour_distance(targets[v].mask.data(), fitted[v].mask.data(), w, h, buffers,
                                    &distances[v], diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit xray fit: %s\n", diag.message());
      return kExitDataError;
    }
  }
  double mahalanobis = 0;
  for (size_t k = 0; k < report.weights.size(); ++k) {
    mahalanobis += double(report.weights[k]) * report.weights[k] / view.variances[k];
  }
  mahalanobis = std::sqrt(mahalanobis);
  ssm::TriangleMesh mesh;
  mesh.positions.resize(3 * size_t{view.point_count});
  if (ssm::model::model_instance(view, report.weights, report.transform, mesh.positions, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray fit: %s\n", diag.message());
    return kExitDataError;
  }
  mesh.triangles.assign(view.triangles.begin(), view.triangles.end());

  std::string json = "{\"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
                     ", \"model\": " + json_string(model_path) + ", \"views\": [";
  for (int v = 0; v < view_count; ++v) {
    const auto& d = distances[v];
    json += std::string(v ? ", " : "") + "{\"silhouette\": " + json_string(silhouettes[v]) +
            ", \"camera\": " + json_string(cameras[v]) +
            ", \"contour_distance_px2\": " + json_number(d.d) +
            ", \"contour_rms_px\": " + json_number(d.rms) +
            ", \"contour_hausdorff_px\": " + json_number(d.max) +
            ", \"target_contour_pixels\": " + std::to_string(d.pixels_a) +
            ", \"fitted_contour_pixels\": " + std::to_string(d.pixels_b);
    if (options.fit_intrinsics) {
      const auto& k = report.intrinsics[v];
      json += ", \"intrinsics\": {\"distance_change_mm\": " + json_number(k[0]) +
              ", \"principal_point_change_px\": [" + json_number(k[1]) + ", " + json_number(k[2]) +
              "], \"camera\": ";
      std::string camera = camera_json(report.cameras[v]);
      camera.pop_back();  // its closing newline
      json += camera + "}";
    }
    json += "}";
  }
  json += "], \"start_rms_px\": " + json_number(report.start_rms) +
          ", \"end_rms_px\": " + json_number(report.end_rms) +
          ", \"evaluations\": " + std::to_string(report.evaluations) +
          ", \"mahalanobis\": " + json_number(mahalanobis) +
          ", \"max_mahalanobis\": " + json_number(options.max_mahalanobis) + ", \"levels\": [";
  for (size_t l = 0; l < report.levels.size(); ++l) {
    const auto& level = report.levels[l];
    json += std::string(l ? ", " : "") + "{\"width\": " + std::to_string(level.width) +
            ", \"start_rms_px\": " + json_number(level.start_rms) +
            ", \"end_rms_px\": " + json_number(level.end_rms) +
            ", \"iterations\": " + std::to_string(level.iterations) + "}";
  }
  json += "], \"weights\": [";
  for (size_t k = 0; k < report.weights.size(); ++k) {
    json += (k ? ", " : "") + json_number(report.weights[k]);
  }
  json +=
      std::string("], \"pose_fitted\": ") + (options.fit_pose ? "true" : "false") + ", \"pose\": [";
  for (int k = 0; k < 6; ++k) json += (k ? ", " : "") + json_number(report.pose[k]);
  json += std::string("], \"intrinsics_fitted\": ") + (options.fit_intrinsics ? "true" : "false");
  // The mesh and the report as one set (tools/common/output_set.h): the report last.
  ssm_tools::OutputSet set;
  std::string encoded;
  if (ssm::encode_mesh(out, mesh, &encoded, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit xray fit: %s\n", diag.message());
    return kExitDataError;
  }
  set.add("--out", out, std::move(encoded));
  for (int v = 0; v < view_count; ++v) {
    if (camera_outs[v] == nullptr) continue;
    set.add(v == 0 ? "--camera-out" : "--camera2-out", camera_outs[v],
            camera_json(report.cameras[v]));
  }
  json += ", \"outputs\": " + set.outputs_json() + "}\n";
  if (report_path != nullptr) set.report("--report", report_path, std::move(json));
  std::string error;
  if (!set.write(&error)) {
    std::fprintf(stderr, "ssmkit xray fit: %s\n", error.c_str());
    return kExitDataError;
  }
  if (picture != nullptr) {
    // The views side by side, each in its own columns (rows below a shorter view stay black).
    uint32_t width = 0, height = 0;
    for (const auto& t : targets) {
      width += t.camera.width;
      height = std::max(height, t.camera.height);
    }
    std::vector<uint8_t> rgb(3 * size_t{width} * height, 0);
    uint32_t left = 0;
    for (int v = 0; v < view_count; ++v) {
      const uint32_t w = targets[v].camera.width, h = targets[v].camera.height;
      const size_t n = size_t{w} * h;
      std::vector<uint8_t> target_edge(n), fitted_edge(n), part(3 * n);
      std::vector<float> gray(n);
      for (size_t i = 0; i < n; ++i) gray[i] = 0.5f * targets[v].mask[i];
      ssm::xray::contour(targets[v].mask.data(), w, h, target_edge.data());
      ssm::xray::contour(fitted[v].mask.data(), w, h, fitted_edge.data());
      ssm::xray::overlay_picture(gray.data(), w, h, 1.0f, fitted_edge.data(), target_edge.data(),
                                 part.data());
      for (uint32_t j = 0; j < h; ++j) {
        std::copy_n(&part[3 * (size_t{j} * w)], 3 * size_t{w},
                    &rgb[3 * (size_t{j} * width + left)]);
      }
      left += w;
    }
    if (ssm::write_png_rgb8(picture, rgb.data(), width, height, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit xray fit: %s\n", diag.message());
      return kExitDataError;
    }
  }
  std::printf("fitted         %s (%u vertices, %u modes), %.2f SD from the mean shape\n", out,
              view.point_count, options.modes, mahalanobis);
  for (int v = 0; v < view_count; ++v) {
    std::printf("view %d         D %.1f px^2, contour RMS %.3f px, Hausdorff %.2f px\n", v + 1,
                distances[v].d, distances[v].rms, distances[v].max);
    if (options.fit_intrinsics) {
      const auto& k = report.intrinsics[v];
      std::printf(
          "view %d K       source-detector distance %+.2f mm, principal point %+.2f %+.2f px\n",
          v + 1, k[0], k[1], k[2]);
    }
  }
  std::printf("search         contour RMS %.3f -> %.3f px, %u evaluations\n", report.start_rms,
              report.end_rms, report.evaluations);
  if (report_path != nullptr) std::printf("report         %s\n", report_path);
  if (picture != nullptr) std::printf("picture        %s\n", picture);
  return kExitOk;
}

}  // namespace ssmkit
