// Bad input to ssmkit, as a careless user or an attacker would give it: FIFOs in place of input
// files (refused at once, never waited on), numbers that are not plain decimals or are out of
// range (refused, never wrapped or read as hex), dates that are not dates, and meshes so large
// that the distances overflow (the right mesh is named).
#include <sys/stat.h>

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "cli_test_support.h"

namespace ssm::test {
namespace {

std::string scratch() { return cli_scratch("CliInput"); }

std::string fifo(const std::string& dir, const std::string& name) {
  const std::string path = dir + "/" + name;
  EXPECT_EQ(::mkfifo(path.c_str(), 0600), 0) << path;
  return path;
}

const std::string kTetrahedron = source_path("tests/data/meshes/tetrahedron.off");

// A tetrahedron scaled by `scale` as an OFF file.
std::string write_tetrahedron(const std::string& path, double scale) {
  std::ofstream out(path);
  out << "OFF\n4 4 0\n0 0 0\n"
      << scale << " 0 0\n0 " << scale << " 0\n0 0 " << scale
      << "\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  return path;
}

TEST(CliInput, InfoRefusesAFifoInsteadOfBlocking) {
  const std::string dir = scratch();
  const std::string f = fifo(dir, "f.off");
  const CliResult run = ssmkit_with_deadline(dir, "info '" + f + "'");
  EXPECT_EQ(run.exit_code, 1) << "blocked or crashed: " << run.err;
  EXPECT_NE(run.err.find("f.off is a FIFO, not a regular file"), std::string::npos) << run.err;
}

TEST(CliInput, FitRefusesAFifoTarget) {
  const std::string dir = scratch();
  const std::string f = fifo(dir, "scan.ply");
  const CliResult run =
      ssmkit_with_deadline(dir, "fit --target '" + f + "' --out '" + dir + "/fitted.stl'");
  EXPECT_EQ(run.exit_code, 1) << "blocked or crashed: " << run.err;
  EXPECT_NE(run.err.find("scan.ply is a FIFO, not a regular file"), std::string::npos) << run.err;
  EXPECT_FALSE(exists(dir + "/fitted.stl"));
}

TEST(CliInput, TemplateRefusesAFifoModel) {
  const std::string dir = scratch();
  const std::string f = fifo(dir, "model.ssm");
  const CliResult run = ssmkit_with_deadline(
      dir, "template --model '" + f + "' --width 120 --length 150 --height 100 --out '" + dir +
               "/t.stl'");
  EXPECT_EQ(run.exit_code, 1) << "blocked or crashed: " << run.err;
  EXPECT_NE(run.err.find("model.ssm is a FIFO, not a regular file"), std::string::npos) << run.err;
  EXPECT_FALSE(exists(dir + "/t.stl"));
}

TEST(CliInput, ShapeListsAndRoiFilesThatAreFifosAreRefused) {
  const std::string dir = scratch();
  const std::string list = fifo(dir, "shapes.txt");
  CliResult run =
      ssmkit_with_deadline(dir, "build --shapes '" + list + "' --out '" + dir + "/m.ssm'");
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find("shapes.txt is a FIFO, not a regular file"), std::string::npos) << run.err;
  const std::string roi = fifo(dir, "roi.txt");
  run = ssmkit_with_deadline(
      dir, "distance '" + kTetrahedron + "' '" + kTetrahedron + "' --roi-a '" + roi + "'");
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find("roi.txt is a FIFO, not a regular file"), std::string::npos) << run.err;
}

TEST(CliInput, TemplateMeasurementsAreDecimalAndFinite) {
  const std::string dir = scratch();
  const std::string out = " --out '" + dir + "/t.stl'";
  // Hex was read by strtod as 95 mm.
  CliResult run = ssmkit(dir, "template --width 0x5f --length 150 --height 100" + out);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--width '0x5f' is not a decimal number (hexadecimal is not accepted)"),
            std::string::npos)
      << run.err;
  // NaN was taken and then reported as a missing option.
  run = ssmkit(dir, "template --width nan --length 150 --height 100" + out);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--width 'nan' is not a finite number"), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find("is required"), std::string::npos) << run.err;
  run = ssmkit(dir, "template --width 120 --length inf --height 100" + out);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--length 'inf' is not a finite number"), std::string::npos) << run.err;
  run = ssmkit(dir, "template --width 120 --length 150 --height ' 100'" + out);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--height ' 100' is not a decimal number"), std::string::npos) << run.err;
  EXPECT_FALSE(exists(dir + "/t.stl"));
}

TEST(CliInput, SoftTissueRangeMessageMatchesTheBound) {
  const std::string dir = scratch();
  const std::string base =
      "template --width 120 --length 150 --height 100 --out '" + dir + "/t.stl' --soft-tissue ";
  CliResult run = ssmkit(dir, base + "30");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--soft-tissue 30 is outside [0, 30)"), std::string::npos) << run.err;
  run = ssmkit(dir, base + "-1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--soft-tissue -1 is outside [0, 30)"), std::string::npos) << run.err;
  run = ssmkit(dir, base + "nan");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("not a finite number"), std::string::npos) << run.err;
  EXPECT_FALSE(exists(dir + "/t.stl"));
}

TEST(CliInput, GeodesicIndicesDoNotWrapAndPointsAreFinite) {
  const std::string dir = scratch();
  const std::string mesh = "geodesic '" + kTetrahedron + "' ";
  // 2^32 was read as vertex 0.
  CliResult run = ssmkit(dir, mesh + "--from v:4294967296 --to v:1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("vertex index 4294967296 is outside [0, 4294967295]"), std::string::npos)
      << run.err;
  run = ssmkit(dir, mesh + "--from v:0 --to e:18446744073709551617:0.5");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("half-edge index 18446744073709551617 is outside"), std::string::npos)
      << run.err;
  run = ssmkit(dir, mesh + "--from p:inf,0,0 --to v:1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("point coordinate 'inf' is not a finite number"), std::string::npos)
      << run.err;
  run = ssmkit(dir, mesh + "--from p:0,0,nan --to v:1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("'nan' is not a finite number"), std::string::npos) << run.err;
  run = ssmkit(dir, mesh + "--from v:0x1 --to v:1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("hexadecimal is not accepted"), std::string::npos) << run.err;
  run = ssmkit(dir, mesh + "--from f:0:0.2,0.3 --to v:1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("barycentric weight needs 3 numbers"), std::string::npos) << run.err;
  // Plain decimals still work.
  run = ssmkit(dir, mesh + "--from v:0 --to p:0,0,1 --json");
  EXPECT_EQ(run.exit_code, 0) << run.err;
}

TEST(CliInput, BuildDateMustBeADate) {
  const std::string dir = scratch();
  const std::string list = dir + "/shapes.txt";
  std::ofstream(list) << write_tetrahedron(dir + "/a.off", 1) << "\n"
                      << write_tetrahedron(dir + "/b.off", 1.2) << "\n"
                      << write_tetrahedron(dir + "/c.off", 0.9) << "\n";
  const std::string build = "build --shapes '" + list + "' --out '" + dir + "/m.ssm' --date ";
  for (const char* bad :
       {"yesterday", "2024-02-30", "2023-02-29", "2024-1-5", "2024-01-05T25:00:00Z",
        "2024-01-05 10:00", "@-1", "@0x10", "@99999999999999999999", ""}) {
    SCOPED_TRACE(bad);
    const CliResult run = ssmkit(dir, build + "'" + bad + "'");
    EXPECT_EQ(run.exit_code, 2) << run.err;
    EXPECT_NE(run.err.find("--date"), std::string::npos) << run.err;
    EXPECT_FALSE(exists(dir + "/m.ssm"));
  }
  // The date is stored as metadata text in the model file.
  CliResult run = ssmkit(dir, build + "2024-02-29 --align none");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(read_bytes(dir + "/m.ssm").find("2024-02-29"), std::string::npos);
  run = ssmkit(dir, build + "@86400 --align none");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(read_bytes(dir + "/m.ssm").find("1970-01-02T00:00:00Z"), std::string::npos);
}

TEST(CliInput, CountsAndThreadsAreRangeCheckedDecimals) {
  const std::string dir = scratch();
  CliResult run =
      ssmkit(dir, "distance '" + kTetrahedron + "' '" + kTetrahedron + "' --threads 4294967297");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--threads 4294967297 is outside [0, 64]"), std::string::npos) << run.err;
  run = ssmkit(dir, "fit --target '" + kTetrahedron + "' --out '" + dir + "/f.stl' --noise 0x1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--noise (mm) '0x1' is not a decimal number"), std::string::npos)
      << run.err;
  run = ssmkit(dir, "build --shapes x --out '" + dir + "/m.ssm' --modes 1e3");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--modes '1e3' is not a whole number in [1, 100000]"), std::string::npos)
      << run.err;
  run = ssmkit(dir, "build --shapes x --out '" + dir + "/m.ssm' --variance inf");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("'inf' is not a finite number"), std::string::npos) << run.err;
}

TEST(CliInput, RoiVertexIdsAreDecimal) {
  const std::string dir = scratch();
  const std::string roi = dir + "/roi.txt";
  std::ofstream(roi) << "0 1\n0x2\n";
  const CliResult run =
      ssmkit(dir, "distance '" + kTetrahedron + "' '" + kTetrahedron + "' --roi-a '" + roi + "'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("roi.txt:2: '0x2' is not a vertex id (vertex id '0x2' is not a decimal "
                         "whole number (hexadecimal is not accepted))"),
            std::string::npos)
      << run.err;
}

TEST(CliInput, DistanceOverflowNamesTheMeshThatIsTooLarge) {
  const std::string dir = scratch();
  const std::string small = write_tetrahedron(dir + "/small.off", 1);
  const std::string huge = write_tetrahedron(dir + "/huge.off", 1e20);
  // Coordinates of 1e20 are beyond what a scene takes (Embree's range), so the huge mesh is
  // refused when its scene is built, by its own path, on either side - never the small one, and
  // never "empty ROI?" (which side A was reported as before).
  CliResult run = ssmkit(dir, "distance '" + small + "' '" + huge + "'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find(huge + ": scene: vertex 1 coordinate x is 1e+20"), std::string::npos)
      << run.err;
  EXPECT_EQ(run.err.find(small + ":"), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find("empty ROI"), std::string::npos) << run.err;
  run = ssmkit(dir, "distance '" + huge + "' '" + small + "'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find(huge + ": scene: vertex 1 coordinate x is 1e+20"), std::string::npos)
      << run.err;
  EXPECT_EQ(run.err.find(small + ":"), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find("empty ROI"), std::string::npos) << run.err;
  run = ssmkit(dir, "distance '" + small + "' '" + small + "'");
  EXPECT_EQ(run.exit_code, 0) << run.err;
}

}  // namespace
}  // namespace ssm::test
