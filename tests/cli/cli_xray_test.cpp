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

}  // namespace
}  // namespace ssm::test
