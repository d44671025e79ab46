// The outputs of ssmkit as a user's careless paths would meet them: an output that names the
// same file as another output or as an input (by any spelling: ./X, dir/../X, a symlink, a hard
// link) is refused before anything is written; a command's outputs are written as one set, so
// a failing later output leaves every earlier target as it was, and the report's "outputs"
// checksums tell a set cut by a crash (SIGKILL between the renames) from a consistent one.
#include <gtest/gtest.h>
#include <dirent.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "cli_test_support.h"
#include "core/crc32c.h"
#include "fit/head_model.h"
#include "mesh/mesh_io.h"
#include "mesh/mesh_test_support.h"
#include "model/model_file.h"

namespace ssm {
namespace {

using test::CliResult;
using test::exists;
using test::read_bytes;
using test::ssmkit;
using test::write_bytes;

std::string scratch() { return test::cli_scratch("CliOutputs"); }

std::string q(const std::string& path) { return "'" + path + "'"; }

std::string write_model(const std::string& dir) {
  const fit::testing::HeadModel head = fit::testing::head_model();
  const std::string path = dir + "/head.ssm";
  Diagnostics diag;
  EXPECT_EQ(model::write_model_file(path, head.contents, diag), Status::kOk) << diag.message();
  return path;
}

// The model's mean shape as a mesh file (a "scan", a shape, a mesh to measure on).
std::string write_mean(const std::string& path, float shift = 0) {
  const fit::testing::HeadModel head = fit::testing::head_model();
  TriangleMesh mesh;
  mesh.positions.assign(head.view.mean.begin(), head.view.mean.end());
  for (size_t i = 0; i < mesh.positions.size(); i += 3) mesh.positions[i] += shift;
  mesh.triangles.assign(head.view.triangles.begin(), head.view.triangles.end());
  Diagnostics diag;
  EXPECT_EQ(write_mesh(path.c_str(), mesh, diag), Status::kOk) << diag.message();
  return path;
}

// The names in `dir` (to see that no temporary file stays behind).
std::vector<std::string> listing(const std::string& dir) {
  std::vector<std::string> names;
  if (DIR* d = opendir(dir.c_str())) {
    while (const dirent* e = readdir(d)) {
      const std::string name = e->d_name;
      // "out" and "err" hold the captured stdout and stderr of the runs.
      if (name != "." && name != ".." && name != "out" && name != "err") names.push_back(name);
    }
    closedir(d);
  }
  return names;
}
bool has_temporary(const std::string& dir) {
  for (const std::string& name : listing(dir)) {
    if (name.find(".tmp.") != std::string::npos) return true;
  }
  return false;
}

// Expects exit 2, both options named in the message, and `files` unchanged byte for byte.
void expect_refused(const std::string& dir, const std::string& arguments, const char* option_a,
                    const char* option_b, const std::vector<std::string>& files) {
  std::vector<std::string> before;
  for (const std::string& f : files) before.push_back(read_bytes(f));
  const std::vector<std::string> names = listing(dir);
  const CliResult run = ssmkit(dir, arguments);
  EXPECT_EQ(run.exit_code, 2) << arguments << "\n" << run.err;
  EXPECT_NE(run.err.find(option_a), std::string::npos) << run.err;
  EXPECT_NE(run.err.find(option_b), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("same file"), std::string::npos) << run.err;
  for (size_t i = 0; i < files.size(); ++i) {
    EXPECT_EQ(read_bytes(files[i]), before[i]) << files[i] << " changed by: " << arguments;
  }
  std::vector<std::string> after = listing(dir);
  EXPECT_EQ(after.size(), names.size()) << "a file was created by: " << arguments;
}

// True when every file the report's "outputs" object lists has the size and CRC-32C recorded
// there (the check a reader of a set does); `listed` counts them.
bool outputs_match(const std::string& report, size_t* listed = nullptr) {
  const size_t object = report.find("\"outputs\": {\"checksum\": \"crc32c\", \"files\": [");
  EXPECT_NE(object, std::string::npos) << report;
  if (object == std::string::npos) return false;
  bool all = true;
  size_t count = 0;
  for (size_t at = report.find("{\"option\": ", object); at != std::string::npos;
       at = report.find("{\"option\": ", at + 1)) {
    const size_t p = report.find("\"path\": \"", at) + 9;
    const std::string path = report.substr(p, report.find('"', p) - p);
    const size_t bytes =
        std::strtoull(report.c_str() + report.find("\"bytes\": ", at) + 9, nullptr, 10);
    const size_t c = report.find("\"crc32c\": \"", at) + 11;
    const uint32_t crc =
        static_cast<uint32_t>(std::strtoul(report.substr(c, 8).c_str(), nullptr, 16));
    const std::string file = read_bytes(path);
    all = all && file.size() == bytes && crc32c(file.data(), file.size()) == crc;
    ++count;
  }
  if (listed != nullptr) *listed = count;
  return all;
}

TEST(CliOutputs, TemplateRefusesAReportOnItsOwnStlBySpellingOrLink) {
  const std::string dir = scratch();
  const std::string model = write_model(dir);
  const std::string base = "template --width 127 --length 152 --height 84 --model " + q(model);
  write_bytes(dir + "/x.stl", "the STL a surgeon printed yesterday");
  ::mkdir((dir + "/sub").c_str(), 0755);
  expect_refused(dir, base + " --out " + q(dir + "/x.stl") + " --report " + q(dir + "/x.stl"),
                 "--out", "--report", {dir + "/x.stl"});
  expect_refused(dir,
                 base + " --out " + q(dir + "/x.stl") + " --report " + q(dir + "/sub/../x.stl"),
                 "--out", "--report", {dir + "/x.stl"});
  // A file that does not exist yet: the same directory entry by two spellings.
  expect_refused(dir,
                 base + " --out " + q(dir + "/new.stl") + " --picture " + q(dir + "/./new.stl"),
                 "--out", "--picture", {});
  EXPECT_FALSE(exists(dir + "/new.stl"));
  // The model is an input: no output may replace it (a symlink and a hard link to it).
  ASSERT_EQ(::symlink(model.c_str(), (dir + "/link.json").c_str()), 0);
  ASSERT_EQ(::link(model.c_str(), (dir + "/hard.ply").c_str()), 0);
  expect_refused(dir, base + " --out " + q(dir + "/t.stl") + " --report " + q(dir + "/link.json"),
                 "--model", "--report", {model});
  expect_refused(dir,
                 base + " --out " + q(dir + "/t.stl") + " --uncertainty " + q(dir + "/hard.ply"),
                 "--model", "--uncertainty", {model});
  EXPECT_FALSE(exists(dir + "/t.stl"));
}

TEST(CliOutputs, FitRefusesOutputsOnItsTargetOrOnEachOther) {
  const std::string dir = scratch();
  const std::string model = write_model(dir);
  const std::string scan = write_mean(dir + "/scan.stl", 3);
  const std::string base = "fit --model " + q(model) + " --target " + q(scan);
  expect_refused(dir, base + " --out " + q(dir + "/./scan.stl"), "--target", "--out", {scan});
  expect_refused(dir, base + " --out " + q(dir + "/f.stl") + " --report " + q(model), "--model",
                 "--report", {model});
  expect_refused(dir, base + " --out " + q(dir + "/f.stl") + " --report " + q(dir + "/f.stl"),
                 "--out", "--report", {});
  EXPECT_FALSE(exists(dir + "/f.stl"));
}

TEST(CliOutputs, DistanceGeodesicBuildQualityAndEvaluateKeepTheirInputs) {
  const std::string dir = scratch();
  const std::string model = write_model(dir);
  const std::string a = write_mean(dir + "/a.ply");
  const std::string b = write_mean(dir + "/b.ply", 1);
  ASSERT_EQ(::link(a.c_str(), (dir + "/a-again.ply").c_str()), 0);
  expect_refused(dir, "distance " + q(a) + " " + q(b) + " --colour " + q(dir + "/a-again.ply"),
                 "mesh A", "--colour", {a});
  expect_refused(dir, "distance " + q(a) + " " + q(b) + " --colour " + q(b), "mesh B", "--colour",
                 {b});
  expect_refused(dir,
                 "geodesic " + q(a) + " --from v:0 --to v:5 --out " +
                     q(dir + "/../" + dir.substr(dir.rfind('/') + 1) + "/a.ply"),
                 "MESH", "--out", {a});
  write_bytes(dir + "/shapes.txt", "a.ply\nb.ply\n");
  expect_refused(dir,
                 "build --shapes " + q(dir + "/shapes.txt") + " --out " + q(dir + "/shapes.txt"),
                 "--shapes", "--out", {dir + "/shapes.txt"});
  expect_refused(dir, "build --shapes " + q(dir + "/shapes.txt") + " --out " + q(dir + "/./b.ply"),
                 "a shape of --shapes", "--out", {b});
  expect_refused(
      dir, "quality " + q(model) + " --shapes " + q(dir + "/shapes.txt") + " --report " + q(model),
      "MODEL", "--report", {model});
  expect_refused(dir,
                 "quality " + q(model) + " --shapes " + q(dir + "/shapes.txt") + " --report " +
                     q(dir + "/r.json") + " --plot " + q(dir + "/r.json"),
                 "--report", "--plot", {});
  expect_refused(dir, "evaluate-model --model " + q(model) + " --report " + q(model), "--model",
                 "--report", {model});
}

TEST(CliOutputs, CorrespondAndBuildDefaultModelKeepTheirInputs) {
  const std::string dir = scratch();
  const std::string complex_copy = dir + "/complex.json";
  write_bytes(complex_copy,
              read_bytes(std::string(SSM_SOURCE_DIR) + "/data/complexes/infant-neurocranium.json"));
  const std::string target = write_mean(dir + "/target.ply");
  const std::string reference = write_mean(dir + "/reference.ply", 1);
  const std::string base = "correspond --complex " + q(complex_copy) + " --reference " +
                           q(reference) + " --target " + q(target);
  expect_refused(dir, base + " --out " + q(dir + "/./target.ply"), "--target", "--out", {target});
  expect_refused(dir, base + " --out " + q(dir + "/c.ply") + " --reference-out " + q(reference),
                 "--reference", "--reference-out", {reference});
  expect_refused(dir, base + " --out " + q(dir + "/c.ply") + " --report " + q(complex_copy),
                 "--complex", "--report", {complex_copy});
  expect_refused(dir,
                 "build-default-model --complex " + q(complex_copy) + " --out " +
                     q(dir + "/m.ssm") + " --report " + q(complex_copy),
                 "--complex", "--report", {complex_copy});
  EXPECT_FALSE(exists(dir + "/c.ply"));
  EXPECT_FALSE(exists(dir + "/m.ssm"));
}

TEST(CliOutputs, ALaterOutputThatCannotBeWrittenLeavesEveryTargetAsItWas) {
  const std::string dir = scratch();
  const std::string model = write_model(dir);
  write_bytes(dir + "/t.stl", "old stl");
  write_bytes(dir + "/t.json", "old report");
  // The picture's directory does not exist: the STL, the PLY and the report were staged
  // before it, and none of them may reach its target.
  const CliResult run =
      ssmkit(dir, "template --width 127 --length 152 --height 84 --model " + q(model) + " --out " +
                      q(dir + "/t.stl") + " --report " + q(dir + "/t.json") + " --uncertainty " +
                      q(dir + "/u.ply") + " --picture " + q(dir + "/missing/t.png"));
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find("--picture"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("No such file or directory"), std::string::npos) << run.err;
  EXPECT_EQ(read_bytes(dir + "/t.stl"), "old stl");
  EXPECT_EQ(read_bytes(dir + "/t.json"), "old report");
  EXPECT_FALSE(exists(dir + "/u.ply"));
  EXPECT_FALSE(has_temporary(dir));

  // fit: the report's directory is a file.
  const std::string scan = write_mean(dir + "/scan.ply", 2);
  write_bytes(dir + "/f.stl", "old fitted stl");
  write_bytes(dir + "/plain", "a file, not a directory");
  const CliResult fit =
      ssmkit(dir, "fit --model " + q(model) + " --target " + q(scan) + " --out " +
                      q(dir + "/f.stl") + " --report " + q(dir + "/plain/f.json"));
  EXPECT_EQ(fit.exit_code, 1) << fit.err;
  EXPECT_NE(fit.err.find("--report"), std::string::npos) << fit.err;
  EXPECT_NE(fit.err.find("Not a directory"), std::string::npos) << fit.err;
  EXPECT_EQ(read_bytes(dir + "/f.stl"), "old fitted stl");
  EXPECT_FALSE(has_temporary(dir));
}

TEST(CliOutputs, CorrespondWritesItsMeshesAndReportAsOneSet) {
  const std::string dir = scratch();
  ASSERT_EQ(
      ssmkit(dir, "population --count 2 --seed 4 --min-frequency 12 --max-frequency 14 --out " +
                      q(dir + "/pop"))
          .exit_code,
      0);
  const std::string base =
      "correspond --complex " +
      q(std::string(SSM_SOURCE_DIR) + "/data/complexes/infant-neurocranium.json") +
      " --reference " + q(dir + "/pop/healthy_0000.ply") + " --target " +
      q(dir + "/pop/healthy_0001.ply") + " --out " + q(dir + "/c.ply");
  write_bytes(dir + "/c.ply", "old corresponded mesh");
  // The report cannot be written: the corresponded mesh keeps its old contents.
  CliResult run = ssmkit(dir, base + " --reference-out " + q(dir + "/r.ply") + " --report " +
                                  q(dir + "/missing/c.json"));
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find("--report"), std::string::npos) << run.err;
  EXPECT_EQ(read_bytes(dir + "/c.ply"), "old corresponded mesh");
  EXPECT_FALSE(exists(dir + "/r.ply"));
  EXPECT_FALSE(has_temporary(dir));
  run = ssmkit(dir,
               base + " --reference-out " + q(dir + "/r.ply") + " --report " + q(dir + "/c.json"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  size_t listed = 0;
  EXPECT_TRUE(outputs_match(read_bytes(dir + "/c.json"), &listed));
  EXPECT_EQ(listed, 2u);
}

TEST(CliOutputs, TheReportsChecksumsTellASetCutBySigkillFromAWholeOne) {
  const std::string dir = scratch();
  const std::string model = write_model(dir);
  const std::string outputs = " --model " + q(model) + " --out " + q(dir + "/t.stl") +
                              " --report " + q(dir + "/t.json") + " --uncertainty " +
                              q(dir + "/u.ply");
  CliResult run = ssmkit(dir, "template --width 127 --length 152 --height 84" + outputs);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string old_report = read_bytes(dir + "/t.json");
  size_t listed = 0;
  EXPECT_TRUE(outputs_match(old_report, &listed)) << old_report;
  EXPECT_EQ(listed, 2u);  // the STL and the PLY; the report does not list itself
  const std::string old_stl = read_bytes(dir + "/t.stl");

  // Killed after the first rename: the new STL, the old PLY and the old report. The set is
  // mixed, and the old report's checksums say so.
  ASSERT_EQ(::setenv("SSM_OUTPUT_SET_KILL_AFTER_RENAMES", "1", 1), 0);
  run = ssmkit(dir, "template --width 125 --length 150 --height 86" + outputs);
  ::unsetenv("SSM_OUTPUT_SET_KILL_AFTER_RENAMES");
  EXPECT_NE(run.exit_code, 0);
  EXPECT_NE(read_bytes(dir + "/t.stl"), old_stl);
  EXPECT_EQ(read_bytes(dir + "/t.json"), old_report);
  EXPECT_FALSE(outputs_match(read_bytes(dir + "/t.json")));

  // Killed after the last sibling but before the report: still detected.
  ASSERT_EQ(::setenv("SSM_OUTPUT_SET_KILL_AFTER_RENAMES", "2", 1), 0);
  run = ssmkit(dir, "template --width 126 --length 151 --height 85" + outputs);
  ::unsetenv("SSM_OUTPUT_SET_KILL_AFTER_RENAMES");
  EXPECT_NE(run.exit_code, 0);
  EXPECT_EQ(read_bytes(dir + "/t.json"), old_report);
  EXPECT_FALSE(outputs_match(read_bytes(dir + "/t.json")));

  // A complete run makes the set whole again; so does a fit with its report.
  run = ssmkit(dir, "template --width 126 --length 151 --height 85" + outputs);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(outputs_match(read_bytes(dir + "/t.json")));
  const std::string scan = write_mean(dir + "/scan.ply", 2);
  run = ssmkit(dir, "fit --model " + q(model) + " --target " + q(scan) + " --out " +
                        q(dir + "/f.stl") + " --report " + q(dir + "/f.json"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(outputs_match(read_bytes(dir + "/f.json"), &listed));
  EXPECT_EQ(listed, 1u);
}

}  // namespace
}  // namespace ssm
