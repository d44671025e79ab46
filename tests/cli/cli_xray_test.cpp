// ssmkit xray: a closed sphere gives its thickness image (the central chord is the diameter,
// the 16-bit PNG holds thickness / unit), an open generated skull cap its silhouette; bad
// options are refused by name.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "cli_test_support.h"
#include "image/png_io.h"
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

}  // namespace
}  // namespace ssm::test
