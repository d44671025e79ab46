// ssmkit population, run as a user would: the files it promises, identical bytes on a rerun with
// the same seed, pairing of the pathological variants, and usage errors.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "population/population_files.h"
#include "mesh/mesh_io.h"
#include "cli_test_support.h"
#include "mesh/mesh_test_support.h"

namespace ssm {
namespace {

using test::CliResult;
using test::exists;
using test::json_value;
using test::ssmkit;

size_t count_of(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(CliPopulation, WritesThePopulationDeterministically) {
  const std::string dir = test::scratch_dir("CliPopulation.Writes");
  const std::string a = dir + "/a", b = dir + "/b";
  const std::string options =
      " --count 2 --seed 17 --pathologies --per-pathology 1 "
      "--min-frequency 14 --max-frequency 20";
  CliResult run = ssmkit(dir, "population --out '" + a + "'" + options);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  run = ssmkit(dir, "population --threads 1 --out '" + b + "'" + options);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string manifest = test::read_bytes(a + "/manifest.json");
  EXPECT_NE(manifest.find("\"version\": \"0.1.0\""), std::string::npos);
  EXPECT_NE(manifest.find("\"synthetic\": true"), std::string::npos);
  EXPECT_EQ(count_of(manifest, "\"kind\": \"healthy\""), 2u);
  EXPECT_EQ(count_of(manifest, "\"kind\": \"pathological\""), 5u);
  EXPECT_EQ(count_of(manifest, "\"paired_with\": \"healthy_0000\""), 3u);  // round robin
  EXPECT_EQ(count_of(manifest, "\"paired_with\": \"healthy_0001\""), 2u);
  for (const char* word :
       {"scaphocephaly", "trigonocephaly", "brachycephaly", "anterior_plagiocephaly",
        "posterior_plagiocephaly", "cephalic_index", "head_circumference", "\"cvai\""}) {
    EXPECT_NE(manifest.find(word), std::string::npos) << word;
  }
  // Every file of every instance exists and is the same bytes in both runs (threads differ).
  size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(a)) {
    const std::string name = entry.path().filename().string();
    EXPECT_EQ(test::read_bytes(a + "/" + name), test::read_bytes(b + "/" + name)) << name;
    ++files;
  }
  EXPECT_EQ(files, 7u * 4 + 1);
  // The mesh, its landmarks and its ground truth agree.
  TriangleMesh mesh, truth;
  Diagnostics diag;
  ASSERT_EQ(read_mesh((a + "/healthy_0001.ply").c_str(), &mesh, diag), Status::kOk)
      << diag.message();
  ASSERT_EQ(read_mesh((a + "/healthy_0001.truth.ply").c_str(), &truth, diag), Status::kOk);
  EXPECT_EQ(mesh.vertex_count(), truth.vertex_count());
  EXPECT_EQ(mesh.triangles, truth.triangles);
  std::vector<cranio::Landmark> landmarks;
  ASSERT_EQ(
      cranio::read_landmarks_json((a + "/healthy_0001.landmarks.json").c_str(), &landmarks, diag),
      Status::kOk)
      << diag.message();
  bool found_nasion = false;
  for (const cranio::Landmark& lm : landmarks) {
    if (lm.name != "nasion") continue;
    found_nasion = true;
    ASSERT_GE(lm.vertex, 0);
    ASSERT_LT(static_cast<size_t>(lm.vertex), mesh.vertex_count());
    EXPECT_NEAR(mesh.positions[3 * lm.vertex + 1], lm.position.y, 1e-4);
  }
  EXPECT_TRUE(found_nasion);
  const std::string regions = test::read_bytes(a + "/healthy_0001.regions.json");
  for (const char* region : {"left_orbital", "right_orbital", "left_upper", "right_upper",
                             "suture_sagittal", "suture_metopic", "face_regions"}) {
    EXPECT_NE(regions.find(region), std::string::npos) << region;
  }
}

TEST(CliPopulation, UsageErrors) {
  const std::string dir = test::scratch_dir("CliPopulation.UsageErrors");
  CliResult run = ssmkit(dir, "population --count 0 --seed 1 --out '" + dir + "/x'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--count"), std::string::npos) << run.err;
  run = ssmkit(dir, "population --count 2 --seed 1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--out"), std::string::npos) << run.err;
  run = ssmkit(dir, "population --count 2 --seed -4 --out '" + dir + "/x'");
  EXPECT_EQ(run.exit_code, 2);
  run = ssmkit(dir, "population --count 2 --seed 1 --size-model cubes --out '" + dir + "/x'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("cubes"), std::string::npos) << run.err;
  run = ssmkit(dir, "population --count 2 --seed 1 --min-frequency 30 --max-frequency 20 --out '" +
                        dir + "/x'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(dir + "/x/manifest.json"));
  // The output path is a file, not a directory.
  std::ofstream(dir + "/plain") << "not a directory";
  run = ssmkit(dir, "population --count 1 --seed 1 --out '" + dir + "/plain'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("not a directory"), std::string::npos) << run.err;
}

}  // namespace
}  // namespace ssm
