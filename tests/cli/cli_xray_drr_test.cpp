// ssmkit xray drr: a homogeneous box volume gives exp(-mu L) on the central ray (L the box's
// extent between its outermost voxel centres), CT numbers through --hounsfield; ssmkit xray
// skull-volume -> two DRRs -> ssmkit xray fit --radiographs recovers a model instance of the
// vault (the cranial case on the command line); ssmkit xray study on four Scalismo faces;
// bad options refused by name.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_test_support.h"
#include "core/file_io.h"
#include "image/image.h"
#include "image/png_io.h"
#include "image/volume_io.h"
#include "mesh/mesh_io.h"
#include "model/model_file.h"
#include "model/shape_model.h"

namespace ssm::test {
namespace {

TEST(CliXrayDrr, BoxVolumeGivesBeerLambertOnTheCentralRay) {
  const std::string dir = cli_scratch("CliXrayDrr");
  Image box;
  box.dimension = 3;
  box.size[0] = 21;
  box.size[1] = 17;
  box.size[2] = 11;
  box.spacing[0] = 2;
  box.spacing[1] = 2;
  box.spacing[2] = 3;
  box.origin[0] = -20;
  box.origin[1] = -16;
  box.origin[2] = -15;
  box.values.assign(box.pixel_count(), 0.01f);  // mu = 0.01 / mm everywhere
  Diagnostics diag;
  ASSERT_EQ(write_volume((dir + "/box.nrrd").c_str(), box, diag), Status::kOk) << diag.message();
  const CliResult run =
      ssmkit(dir, "xray drr --volume '" + dir + "/box.nrrd' --out '" + dir + "/d.png' --picture '" +
                      dir + "/p.png' --camera-out '" + dir + "/c.json' --view z --pixels 33");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("drr"), std::string::npos) << run.out;
  GrayImage16 image;
  ASSERT_EQ(read_png_gray16((dir + "/d.png").c_str(), &image, diag), Status::kOk);
  ASSERT_EQ(image.width, 33u);
  // The central ray runs along z through the box centre: L = mu x 10 voxels x 3 mm.
  EXPECT_NEAR(image.values[16 * 33 + 16], 65535 * std::exp(-0.01 * 30), 1.0);
  EXPECT_EQ(image.values[0], 65535);  // the corner pixel's ray misses the box
  EXPECT_TRUE(exists(dir + "/c.json"));
  // The same as CT numbers: water 0 HU at --mu-water 0.01.
  for (float& v : box.values) v = 0.0f;
  ASSERT_EQ(write_volume((dir + "/water.nrrd").c_str(), box, diag), Status::kOk);
  ASSERT_EQ(ssmkit(dir, "xray drr --volume '" + dir + "/water.nrrd' --out '" + dir +
                            "/w.png' --view z --pixels 33 --hounsfield --mu-water 0.01")
                .exit_code,
            0);
  GrayImage16 water;
  ASSERT_EQ(read_png_gray16((dir + "/w.png").c_str(), &water, diag), Status::kOk);
  EXPECT_EQ(water.values, image.values);
  // Bad options by name.
  const CliResult view =
      ssmkit(dir, "xray drr --volume '" + dir + "/box.nrrd' --out '" + dir + "/e.png' --view w");
  EXPECT_EQ(view.exit_code, 2);
  EXPECT_NE(view.err.find("--view"), std::string::npos) << view.err;
  const CliResult missing =
      ssmkit(dir, "xray drr --volume '" + dir + "/none.nrrd' --out '" + dir + "/e.png'");
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.err.find("none.nrrd"), std::string::npos) << missing.err;
}

TEST(CliXrayDrr, VaultFromTwoRadiographsOfItsSkullVolume) {
  const std::string dir = cli_scratch("CliXrayRadiographs");
  const std::string model_path =
      std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";
  std::vector<std::byte> bytes;
  model::ModelView view;
  Diagnostics diag;
  ASSERT_EQ(model::read_file_bytes(model_path, &bytes, diag), Status::kOk) << diag.message();
  ASSERT_EQ(model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
  const double sd[3] = {1.2, -1.0, 0.8};
  std::vector<float> truth(3);
  for (int k = 0; k < 3; ++k) truth[k] = static_cast<float>(sd[k] * std::sqrt(view.variances[k]));
  TriangleMesh truth_mesh, mean_mesh;
  truth_mesh.positions.resize(3 * size_t{view.point_count});
  mean_mesh.positions.resize(truth_mesh.positions.size());
  ASSERT_EQ(model::model_instance(view, truth, {}, truth_mesh.positions, diag), Status::kOk);
  ASSERT_EQ(model::model_instance(view, {}, {}, mean_mesh.positions, diag), Status::kOk);
  truth_mesh.triangles.assign(view.triangles.begin(), view.triangles.end());
  ASSERT_EQ(write_mesh((dir + "/truth.ply").c_str(), truth_mesh, diag), Status::kOk);
  const CliResult volume = ssmkit(dir, "xray skull-volume --mesh '" + dir + "/truth.ply' --out '" +
                                           dir + "/ct.nrrd' --spacing 1.5");
  ASSERT_EQ(volume.exit_code, 0) << volume.err;
  for (const char* axis : {"y", "x"}) {
    const CliResult run =
        ssmkit(dir, "xray drr --hounsfield --volume '" + dir + "/ct.nrrd' --pixels 96 --view " +
                        axis + " --out '" + dir + "/" + axis + ".png' --camera-out '" + dir + "/" +
                        axis + ".json'");
    ASSERT_EQ(run.exit_code, 0) << run.err;
  }
  const CliResult fit =
      ssmkit(dir, "xray fit --radiographs --model '" + model_path + "' --silhouette '" + dir +
                      "/y.png' --camera '" + dir + "/y.json' --silhouette2 '" + dir +
                      "/x.png' --camera2 '" + dir + "/x.json' --out '" + dir +
                      "/fit.ply' --picture '" + dir + "/p.png' --modes 3 --levels 3");
  ASSERT_EQ(fit.exit_code, 0) << fit.err;
  TriangleMesh fitted;
  ASSERT_EQ(read_mesh((dir + "/fit.ply").c_str(), &fitted, diag), Status::kOk);
  ASSERT_EQ(fitted.positions.size(), truth_mesh.positions.size());
  auto rms = [&](const std::vector<float>& a) {
    double sum = 0;
    for (size_t i = 0; i < a.size(); ++i) {
      sum += (a[i] - truth_mesh.positions[i]) * (a[i] - truth_mesh.positions[i]);
    }
    return std::sqrt(sum / view.point_count);
  };
  const double before = rms(mean_mesh.positions), after = rms(fitted.positions);
  std::printf("xray fit --radiographs: RMS vertex error mean %.2f mm -> fitted %.2f mm\n", before,
              after);
  EXPECT_LT(after, 0.5 * before);
  // A radiograph without a closed outline: a flat image.
  std::vector<uint16_t> flat(96 * 96, 65535);
  ASSERT_EQ(write_png_gray16((dir + "/flat.png").c_str(), flat.data(), 96, 96, diag), Status::kOk);
  const CliResult empty =
      ssmkit(dir, "xray fit --radiographs --model '" + model_path + "' --silhouette '" + dir +
                      "/flat.png' --camera '" + dir + "/y.json' --out '" + dir + "/e.ply'");
  EXPECT_NE(empty.exit_code, 0);
  EXPECT_NE(empty.err.find("enclose nothing"), std::string::npos) << empty.err;
}

TEST(CliXrayDrr, StudyWritesTheTableOfTheProtocol) {
  const std::string dir = cli_scratch("CliXrayStudy");
  const std::string faces = std::string(SSM_SOURCE_DIR) + "/tests/data/scalismo-faces";
  const CliResult run = ssmkit(dir, "xray study --dir '" + faces + "' --cases 1 --pixels 32 " +
                                        "--levels 1 --modes 3 --table '" + dir +
                                        "/t.md' --report '" + dir + "/r.json'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::string table, report;
  Diagnostics diag;
  ASSERT_EQ(read_whole_file((dir + "/t.md").c_str(), &table, diag), Status::kOk);
  ASSERT_EQ(read_whole_file((dir + "/r.json").c_str(), &report, diag), Status::kOk);
  for (const char* row :
       {"| LI (CO) |", "| LI (CO-SA) |", "| LO (CO) |", "| LO (CO-SA) |", "| SO |"}) {
    EXPECT_NE(table.find(row), std::string::npos) << table;
  }
  EXPECT_NE(report.find("\"modes_leave_one_out\": 3"), std::string::npos) << report;
  const CliResult same =
      ssmkit(dir, "xray study --dir '" + faces + "' --coronal-axis 1 --sagittal-axis 1");
  EXPECT_EQ(same.exit_code, 2);
  EXPECT_NE(same.err.find("--sagittal-axis"), std::string::npos) << same.err;
  const CliResult few = ssmkit(dir, "xray study --dir '" + dir + "'");
  EXPECT_NE(few.exit_code, 0);
  EXPECT_NE(few.err.find("at least 4"), std::string::npos) << few.err;
}

}  // namespace
}  // namespace ssm::test
