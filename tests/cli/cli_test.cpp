// Runs build/bin/ssmkit as a user would and checks exit status, stdout and stderr.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "mesh/mesh_test_support.h"

namespace ssm {
namespace {

struct CliRun {
  int exit_code = -1;
  std::string out;
  std::string err;
};

CliRun ssmkit(const std::string& arguments) {
  // One folder per test (ctest may run the tests of this file in parallel processes).
  const std::string dir = test::scratch_dir(
      std::string("MeshCli.") + testing::UnitTest::GetInstance()->current_test_info()->name());
  const std::string command = std::string(SSM_BINARY_DIR) + "/bin/ssmkit " + arguments + " > '" +
                              dir + "/out' 2> '" + dir + "/err'";
  const int status = std::system(command.c_str());
  CliRun run;
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.out = test::read_bytes(dir + "/out");
  run.err = test::read_bytes(dir + "/err");
  return run;
}

std::string corpus(const char* name) {
  return "'" + test::source_path(std::string("tests/data/malformed/") + name) + "'";
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(MeshCli, VersionAndHelp) {
  CliRun run = ssmkit("--version");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_EQ(run.out, "ssmkit 0.1.0\n");
  run = ssmkit("--help");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_TRUE(contains(run.out, "info MESH [--json]")) << run.out;
  for (const char* command :
       {"build --shapes", "quality MODEL", "template --width", "fit --target"}) {
    EXPECT_TRUE(contains(run.out, command)) << command << " in " << run.out;
  }
  run = ssmkit("info --help");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_TRUE(contains(run.out, "--allow-non-manifold")) << run.out;
}

TEST(MeshCli, UsageErrorsExitWithTwo) {
  for (const char* arguments : {"", "frobnicate", "info", "info a.off b.off", "info --bogus x.off",
                                "distance a.off", "distance a.off b.off --colour x.obj",
                                "distance --threads many a.off b.off", "template x"}) {
    SCOPED_TRACE(arguments);
    const CliRun run = ssmkit(arguments);
    EXPECT_EQ(run.exit_code, 2);
    EXPECT_EQ(run.out, "");
    EXPECT_FALSE(run.err.empty());
  }
  EXPECT_TRUE(contains(ssmkit("template x").err, "unknown argument 'x'"));
}

TEST(MeshCli, InfoOnARealMesh) {
  const std::string femur = "'" + test::cgal_mesh("femur.off") + "'";
  CliRun run = ssmkit("info " + femur);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(run.err, "");
  for (const char* line :
       {"vertices              3897\n", "faces                 7798\n",
        "edges                 11697\n", "boundary loops        0\n", "connected components  1\n",
        "euler characteristic  -2\n", "genus                 2\n", "closed                yes\n",
        "bounding box size     0.398687989 0.337731987 1\n", "warnings              none\n"}) {
    EXPECT_TRUE(contains(run.out, line)) << "missing '" << line << "' in:\n" << run.out;
  }

  run = ssmkit("info --json " + femur);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  for (const char* field :
       {"\"version\":\"0.1.0\"", "\"vertices\":3897", "\"faces\":7798", "\"edges\":11697",
        "\"boundary_loops\":0", "\"connected_components\":1", "\"euler_characteristic\":-2",
        "\"genus\":2", "\"closed\":true", "\"surface_area\":", "\"bounding_box\":{\"min\":["}) {
    EXPECT_TRUE(contains(run.out, field)) << "missing " << field << " in " << run.out;
  }
  // One JSON object that a JSON parser accepts.
  const std::string dir = test::scratch_dir("MeshCli.json");
  test::write_bytes(dir + "/info.json", run.out);
  const std::string check =
      "python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); "
      "sys.exit(0 if d[\"vertices\"]==3897 and d[\"genus\"]==2 else 1)' '" +
      dir + "/info.json'";
  EXPECT_EQ(std::system(check.c_str()), 0) << run.out;
}

TEST(MeshCli, InfoReportsBoundariesAndWarnings) {
  const CliRun head = ssmkit("info --json '" + test::cgal_mesh("head.off") + "'");
  ASSERT_EQ(head.exit_code, 0) << head.err;
  EXPECT_TRUE(contains(head.out, "\"boundary_loops\":3,\"boundary_loop_lengths\":[")) << head.out;
  EXPECT_TRUE(contains(head.out, "\"closed\":false")) << head.out;

  const CliRun sliver = ssmkit("info " + corpus("zero_area.off"));
  ASSERT_EQ(sliver.exit_code, 0) << sliver.err;
  EXPECT_TRUE(contains(sliver.out, "1 zero-area face(s) (first: face 4)")) << sliver.out;
  EXPECT_TRUE(contains(sliver.out, "connected components  2")) << sliver.out;

  const CliRun fin = ssmkit("info --allow-non-manifold --json " + corpus("non_manifold_edge.off"));
  ASSERT_EQ(fin.exit_code, 0) << fin.err;
  EXPECT_TRUE(contains(fin.out, "\"genus\":null")) << fin.out;
  EXPECT_TRUE(contains(fin.out, "\"non_manifold_edges\":1")) << fin.out;
}

TEST(MeshCli, DataErrorsExitWithOneAndNameFileAndProblem) {
  struct Bad {
    const char* file;
    const char* problem;
  };
  for (const Bad& bad :
       {Bad{"truncated_binary.stl", "truncated"}, Bad{"nan_ascii.off", "non-finite"},
        Bad{"huge_count.off", "4000000000 vertices"},
        Bad{"non_manifold_edge.off", "non-manifold edge"}, Bad{"garbage.ply", "not a PLY file"},
        Bad{"empty.obj", "empty"}}) {
    SCOPED_TRACE(bad.file);
    const CliRun run = ssmkit("info " + corpus(bad.file));
    EXPECT_EQ(run.exit_code, 1);
    EXPECT_EQ(run.out, "");
    EXPECT_TRUE(contains(run.err, bad.file)) << run.err;
    EXPECT_TRUE(contains(run.err, bad.problem)) << run.err;
  }
  const CliRun missing = ssmkit("info /nonexistent/femur.ply");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_TRUE(contains(missing.err, "/nonexistent/femur.ply: cannot open")) << missing.err;
}

}  // namespace
}  // namespace ssm
