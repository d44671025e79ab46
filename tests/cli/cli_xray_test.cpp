// ssmkit xray: a closed sphere gives its thickness image (the central chord is the diameter,
// the 16-bit PNG holds thickness / unit), an open generated skull cap its silhouette; bad
// options are refused by name.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_test_support.h"
#include "core/file_io.h"
#include "image/png_io.h"
#include "mesh/mesh_io.h"
#include "model/model_file.h"
#include "model/shape_model.h"
#include "support/analytic_meshes.h"
#include "support/sanitized.h"

namespace ssm::test {
namespace {

TEST(CliXray, ProjectsAClosedSphereAndAnOpenSkullCap) {
  const std::string dir = cli_scratch("CliXray");
  // A sphere of radius 50 mm as OFF.
  const SimpleMesh sphere = icosphere(5, 50.0);
  const std::string off = dir + "/sphere.off";
  std::FILE* f = std::fopen(off.c_str(), "w");
  std::fprintf(f, "OFF\n%u %u 0\n", sphere.vertex_count(), sphere.triangle_count());
  for (size_t i = 0; i < sphere.positions.size(); i += 3) {
    std::fprintf(f, "%.9g %.9g %.9g\n", sphere.positions[i], sphere.positions[i + 1],
                 sphere.positions[i + 2]);
  }
  for (size_t i = 0; i < sphere.triangles.size(); i += 3) {
    std::fprintf(f, "3 %u %u %u\n", sphere.triangles[i], sphere.triangles[i + 1],
                 sphere.triangles[i + 2]);
  }
  std::fclose(f);
  const CliResult run =
      ssmkit(dir, "xray --mesh '" + off + "' --out '" + dir + "/t.png' --picture '" + dir +
                      "/p.png' --pixels 65 --view z --unit 0.01");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("thickness"), std::string::npos) << run.out;
  GrayImage16 image;
  Diagnostics diag;
  ASSERT_EQ(read_png_gray16((dir + "/t.png").c_str(), &image, diag), Status::kOk) << diag.message();
  ASSERT_EQ(image.width, 65u);
  // The centre pixel's ray passes through the centre: the diameter (polygonal: within 0.1 %).
  EXPECT_NEAR(image.values[32 * 65 + 32] * 0.01, 100.0, 0.1);
  EXPECT_EQ(image.values[0], 0);
  GrayImage16 colour;
  EXPECT_EQ(read_png_gray16((dir + "/p.png").c_str(), &colour, diag), Status::kUnsupported);

  ASSERT_EQ(ssmkit(dir,
                   "population --count 1 --seed 5 --min-frequency 20 --max-frequency 20 "
                   "--out '" +
                       dir + "/pop'")
                .exit_code,
            0);
  const CliResult cap = ssmkit(dir, "xray --mesh '" + dir + "/pop/healthy_0000.ply' --out '" + dir +
                                        "/cap.png' --pixels 64");
  ASSERT_EQ(cap.exit_code, 0) << cap.err;
  EXPECT_NE(cap.out.find("open mesh (no thickness)"), std::string::npos) << cap.out;
  ASSERT_EQ(read_png_gray16((dir + "/cap.png").c_str(), &image, diag), Status::kOk);
  size_t covered = 0;
  for (const uint16_t v : image.values) covered += v == 65535;
  EXPECT_GT(covered, 400u);
  EXPECT_NE(cap.out.find(std::to_string(covered) + " pixels covered"), std::string::npos)
      << cap.out;

  const CliResult bad = ssmkit(dir, "xray --mesh '" + off + "' --out '" + dir + "/x.png' --view w");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--view is 'w'"), std::string::npos) << bad.err;
  const CliResult near =
      ssmkit(dir, "xray --mesh '" + off + "' --out '" + dir + "/x.png' --source-distance 1200");
  EXPECT_EQ(near.exit_code, 2);
  EXPECT_NE(near.err.find("must exceed --source-distance"), std::string::npos) << near.err;
  EXPECT_EQ(ssmkit(dir, "xray --mesh '" + off + "' --out '" + off + "'").exit_code, 2);
}

double rms_vertex_distance(const std::vector<float>& a, const std::vector<float>& b) {
  double sum = 0;
  for (size_t i = 0; i < a.size(); ++i) sum += (double(a[i]) - b[i]) * (double(a[i]) - b[i]);
  return std::sqrt(sum / (a.size() / 3));
}

double json_value(const std::string& text, const std::string& key) {
  const size_t at = text.find("\"" + key + "\": ");
  return at == std::string::npos ? NAN : std::atof(text.c_str() + at + key.size() + 4);
}

// The generated case: an instance of the default model with known weights, projected along y
// and x by ssmkit xray (with its cameras), fitted back by ssmkit xray fit from the mean; the
// surface error of the fitted mesh against the truth, measured here, must fall below half of
// the mean's and the silhouettes must match to half a pixel.
TEST(CliXray, FitRecoversAModelInstanceFromItsTwoSilhouettes) {
  const std::string dir = cli_scratch("CliXrayFit");
  const std::string model_path =
      std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";
  std::vector<std::byte> bytes;
  model::ModelView view;
  Diagnostics diag;
  ASSERT_EQ(model::read_file_bytes(model_path, &bytes, diag), Status::kOk) << diag.message();
  ASSERT_EQ(model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
  const uint32_t modes = 3;
  const double sd[modes] = {1.2, -1.0, 0.8};
  std::vector<float> truth(modes), zero(modes, 0.0f);
  for (uint32_t k = 0; k < modes; ++k) {
    truth[k] = static_cast<float>(sd[k] * std::sqrt(double(view.variances[k])));
  }
  TriangleMesh truth_mesh, mean_mesh;
  truth_mesh.positions.resize(3 * size_t{view.point_count});
  mean_mesh.positions.resize(truth_mesh.positions.size());
  ASSERT_EQ(model::model_instance(view, truth, {}, truth_mesh.positions, diag), Status::kOk);
  ASSERT_EQ(model::model_instance(view, zero, {}, mean_mesh.positions, diag), Status::kOk);
  truth_mesh.triangles.assign(view.triangles.begin(), view.triangles.end());
  ASSERT_EQ(write_mesh((dir + "/truth.ply").c_str(), truth_mesh, diag), Status::kOk)
      << diag.message();
  // The same 96-pixel views under the sanitizers: at 64 pixels two views of the cap leave
  // the three modes underdetermined (the fit ends at 2.7 mm), which is not a sanitizer finding.
  const std::string pixels = "96";
  for (const char* axis : {"y", "x"}) {
    const CliResult run = ssmkit(dir, std::string("xray --mesh '") + dir + "/truth.ply' --out '" +
                                          dir + "/" + axis + ".png' --view " + axis + " --pixels " +
                                          pixels + " --camera-out '" + dir + "/" + axis + ".json'");
    ASSERT_EQ(run.exit_code, 0) << run.err;
  }
  const CliResult fit = ssmkit(
      dir, "xray fit --model '" + model_path + "' --silhouette '" + dir + "/y.png' --camera '" +
               dir + "/y.json' --silhouette2 '" + dir + "/x.png' --camera2 '" + dir +
               "/x.json' --out '" + dir + "/fit.ply' --report '" + dir + "/r.json' --picture '" +
               dir + "/p.png' --modes 3 --levels 3");
  ASSERT_EQ(fit.exit_code, 0) << fit.err;
  TriangleMesh fitted;
  ASSERT_EQ(read_mesh((dir + "/fit.ply").c_str(), &fitted, diag), Status::kOk) << diag.message();
  ASSERT_EQ(fitted.positions.size(), truth_mesh.positions.size());
  const double before = rms_vertex_distance(mean_mesh.positions, truth_mesh.positions);
  const double after = rms_vertex_distance(fitted.positions, truth_mesh.positions);
  std::string report;
  ASSERT_EQ(read_whole_file((dir + "/r.json").c_str(), &report, diag), Status::kOk);
  const double end_rms = json_value(report, "end_rms_px");
  const double mahalanobis = json_value(report, "mahalanobis");
  std::printf(
      "xray fit: RMS vertex error mean %.3f mm -> fitted %.3f mm; contour RMS %.3f px; "
      "%.2f SD (truth %.2f SD)\n",
      before, after, end_rms, mahalanobis,
      std::sqrt(sd[0] * sd[0] + sd[1] * sd[1] + sd[2] * sd[2]));
  EXPECT_LT(after, 0.5 * before);
  EXPECT_LT(end_rms, 0.5);
  EXPECT_GT(mahalanobis, 0.0);
  EXPECT_NE(report.find("\"contour_distance_px2\": "), std::string::npos) << report;
  EXPECT_EQ(report.find("\"views\": [{"), report.find("\"views\": "));
  GrayImage16 colour;
  EXPECT_EQ(read_png_gray16((dir + "/p.png").c_str(), &colour, diag), Status::kUnsupported)
      << "the picture is RGB";

  // Bad input by name.
  std::string camera_text;
  ASSERT_EQ(read_whole_file((dir + "/y.json").c_str(), &camera_text, diag), Status::kOk);
  const size_t width_at = camera_text.find("\"width\": " + pixels);
  ASSERT_NE(width_at, std::string::npos) << camera_text;
  camera_text.replace(width_at, 9 + pixels.size(), "\"width\": 50");
  ASSERT_EQ(write_file_atomically((dir + "/narrow.json").c_str(), camera_text, diag), Status::kOk);
  const CliResult wrong_size =
      ssmkit(dir, "xray fit --model '" + model_path + "' --silhouette '" + dir +
                      "/y.png' --camera '" + dir + "/narrow.json' --out '" + dir + "/f2.ply'");
  EXPECT_EQ(wrong_size.exit_code, 1);
  EXPECT_NE(wrong_size.err.find("but camera"), std::string::npos) << wrong_size.err;
  std::FILE* f = std::fopen((dir + "/bad.json").c_str(), "w");
  std::fprintf(f, "{\"source\": [0, 0, 0], \"focal\": 3}");
  std::fclose(f);
  const CliResult bad =
      ssmkit(dir, "xray fit --model '" + model_path + "' --silhouette '" + dir +
                      "/y.png' --camera '" + dir + "/bad.json' --out '" + dir + "/f3.ply'");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("unknown key \"focal\""), std::string::npos) << bad.err;
  const CliResult half =
      ssmkit(dir, "xray fit --silhouette '" + dir + "/y.png' --camera '" + dir +
                      "/y.json' --silhouette2 '" + dir + "/x.png' --out '" + dir + "/f4.ply'");
  EXPECT_EQ(half.exit_code, 2);
  EXPECT_NE(half.err.find("--camera2"), std::string::npos) << half.err;
}

// The numbers of a JSON array "key": [a, b, ...] after `from` in text (count of them).
std::vector<double> json_array(const std::string& text, const std::string& key, size_t count,
                               size_t from = 0) {
  std::vector<double> out;
  size_t at = text.find("\"" + key + "\": [", from);
  if (at == std::string::npos) return out;
  at += key.size() + 5;
  for (size_t k = 0; k < count; ++k) {
    char* end = nullptr;
    out.push_back(std::strtod(text.c_str() + at, &end));
    at = static_cast<size_t>(end - text.c_str()) + 1;  // past the ',' or ']'
  }
  return out;
}

std::string json_triple(const double* v) {
  char text[160];
  std::snprintf(text, sizeof text, "[%.17g, %.17g, %.17g]", v[0], v[1], v[2]);
  return text;
}

// The cameras' intrinsics K fitted from nominal ones: the mean shape projected along y and x by
// ssmkit xray with its cameras (the truth), the cameras handed to ssmkit xray fit with K
// changed by a known amount (source-detector distance mm, principal point u, v px; the detector
// moved along its normal and slid in its plane, as in projection_fit.h), K fitted with the
// shape known (--modes 0); the fit must undo the change: the principal point within 0.5 px,
// the distance within 8 mm (0.8 % of the 1000 mm distance: the silhouette's size changes by
// under half a pixel per 1 %), and --camera-out holds the fitted camera.
TEST(CliXray, FitIntrinsicsRecoversTheKOfPerturbedCameras) {
  const std::string dir = cli_scratch("CliXrayFitK");
  const std::string model_path =
      std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";
  std::vector<std::byte> bytes;
  model::ModelView view;
  Diagnostics diag;
  ASSERT_EQ(model::read_file_bytes(model_path, &bytes, diag), Status::kOk) << diag.message();
  ASSERT_EQ(model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
  TriangleMesh mean_mesh;
  mean_mesh.positions.resize(3 * size_t{view.point_count});
  ASSERT_EQ(model::model_instance(view, {}, {}, mean_mesh.positions, diag), Status::kOk);
  mean_mesh.triangles.assign(view.triangles.begin(), view.triangles.end());
  ASSERT_EQ(write_mesh((dir + "/mean.ply").c_str(), mean_mesh, diag), Status::kOk);
  const std::string pixels = ssm::test::kSanitized ? "96" : "160";
  // The change the fit must find: nominal = truth with K changed by -change.
  const double change[2][3] = {{25.0, 3.0, -2.0}, {-20.0, -2.5, 1.5}};
  const char* axes[2] = {"y", "x"};
  for (int v = 0; v < 2; ++v) {
    const std::string name = dir + "/" + axes[v];
    const CliResult run =
        ssmkit(dir, "xray --mesh '" + dir + "/mean.ply' --out '" + name + ".png' --view " +
                        axes[v] + " --pixels " + pixels + " --camera-out '" + name + ".json'");
    ASSERT_EQ(run.exit_code, 0) << run.err;
    std::string text;
    ASSERT_EQ(read_whole_file((name + ".json").c_str(), &text, diag), Status::kOk);
    const std::vector<double> origin = json_array(text, "detector_origin", 3);
    const std::vector<double> u = json_array(text, "axis_u", 3);
    const std::vector<double> w = json_array(text, "axis_v", 3);
    const std::vector<double> size = json_array(text, "pixel_size", 2);
    const std::vector<double> source = json_array(text, "source", 3);
    ASSERT_EQ(origin.size(), 3u) << text;
    // The detector's unit normal pointing away from the source.
    double normal[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                        u[0] * w[1] - u[1] * w[0]};
    double side = 0;
    for (int k = 0; k < 3; ++k) side += (origin[k] - source[k]) * normal[k];
    for (double& n : normal) n = side < 0 ? -n : n;
    double nominal[3];
    for (int k = 0; k < 3; ++k) {
      nominal[k] = origin[k] - (change[v][0] * normal[k] - change[v][1] * size[0] * u[k] -
                                change[v][2] * size[1] * w[k]);
    }
    const std::string old = "\"detector_origin\": [";
    const size_t at = text.find(old);
    const size_t end = text.find(']', at);
    text.replace(at, end + 1 - at, "\"detector_origin\": " + json_triple(nominal));
    ASSERT_EQ(write_file_atomically((name + "-nominal.json").c_str(), text, diag), Status::kOk);
  }
  const std::string views = " --silhouette '" + dir + "/y.png' --camera '" + dir +
                            "/y-nominal.json' --silhouette2 '" + dir + "/x.png' --camera2 '" + dir +
                            "/x-nominal.json' --model '" + model_path + "'";
  const CliResult nothing =
      ssmkit(dir, "xray fit" + views + " --out '" + dir + "/n.ply' --modes 0");
  EXPECT_EQ(nothing.exit_code, 2);
  EXPECT_NE(nothing.err.find("--modes 0 fits nothing"), std::string::npos) << nothing.err;
  const CliResult fit =
      ssmkit(dir, "xray fit" + views + " --out '" + dir +
                      "/fit.ply' --modes 0 --fit-intrinsics --levels 3 "
                      "--report '" +
                      dir + "/r.json' --camera-out '" + dir + "/y-fitted.json' --camera2-out '" +
                      dir + "/x-fitted.json'");
  ASSERT_EQ(fit.exit_code, 0) << fit.err;
  EXPECT_NE(fit.out.find("view 2 K       source-detector distance"), std::string::npos) << fit.out;
  std::string report;
  ASSERT_EQ(read_whole_file((dir + "/r.json").c_str(), &report, diag), Status::kOk);
  EXPECT_NE(report.find("\"intrinsics_fitted\": true"), std::string::npos) << report;
  size_t from = 0;
  for (int v = 0; v < 2; ++v) {
    from = report.find("\"intrinsics\": {", from);
    ASSERT_NE(from, std::string::npos) << report;
    const double distance = json_value(report.substr(from), "distance_change_mm");
    const std::vector<double> principal = json_array(report, "principal_point_change_px", 2, from);
    ASSERT_EQ(principal.size(), 2u);
    std::printf(
        "xray fit --fit-intrinsics view %d: distance %+.2f mm (truth %+.1f), principal point "
        "%+.2f %+.2f px (truth %+.1f %+.1f)\n",
        v + 1, distance, change[v][0], principal[0], principal[1], change[v][1], change[v][2]);
    EXPECT_NEAR(principal[0], change[v][1], 0.5);
    EXPECT_NEAR(principal[1], change[v][2], 0.5);
    EXPECT_NEAR(distance, change[v][0], 8.0);
    // The fitted camera file against the truth's: the detector origin within the fit's
    // tolerances (0.5 px in the plane and 8 mm along the normal: under 9 mm in all).
    std::string truth_text, fitted_text;
    ASSERT_EQ(read_whole_file((dir + "/" + axes[v] + ".json").c_str(), &truth_text, diag),
              Status::kOk);
    ASSERT_EQ(read_whole_file((dir + "/" + axes[v] + "-fitted.json").c_str(), &fitted_text, diag),
              Status::kOk);
    const std::vector<double> truth_origin = json_array(truth_text, "detector_origin", 3);
    const std::vector<double> fitted_origin = json_array(fitted_text, "detector_origin", 3);
    ASSERT_EQ(fitted_origin.size(), 3u) << fitted_text;
    double gap = 0;
    for (int k = 0; k < 3; ++k) {
      gap += (truth_origin[k] - fitted_origin[k]) * (truth_origin[k] - fitted_origin[k]);
    }
    EXPECT_LT(std::sqrt(gap), 9.0) << fitted_text;
    from += 1;
  }
  EXPECT_LT(json_value(report, "end_rms_px"), 0.5 * json_value(report, "start_rms_px"));
}

}  // namespace
}  // namespace ssm::test
