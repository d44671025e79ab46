// ssmkit convert: .h5 <-> .ssm through the real program, as a user runs it.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "cli_test_support.h"
#include "model/model_file.h"
#include "model/shape_model.h"

namespace {

using ssm::test::CliResult;

std::string scratch() { return ssm::test::cli_scratch("CliConvert"); }

const std::string kDefaultModel =
    std::string(SSM_SOURCE_DIR) + "/data/models/infant-neurocranium.ssm";
const std::string kAsmModel =
    std::string(SSM_SOURCE_DIR) + "/tests/data/scalismo-models/asm-model.h5";

// Names in `dir` other than the captured out/err: what a command left behind.
std::vector<std::string> leftovers(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name != "out" && name != "err") names.push_back(name);
  }
  return names;
}

TEST(CliConvert, SsmToH5AndBackGivesTheSameBytes) {
  const std::string dir = scratch();
  CliResult run = ssm::test::ssmkit(dir, "convert '" + kDefaultModel + "' '" + dir + "/m.h5'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(run.err, "");
  EXPECT_NE(run.out.find("8209 points, 15 modes"), std::string::npos) << run.out;
  run = ssm::test::ssmkit(dir, "convert '" + dir + "/m.h5' '" + dir + "/back.ssm'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(ssm::test::read_bytes(dir + "/back.ssm"), ssm::test::read_bytes(kDefaultModel));
  // Only the two outputs: the temporaries were renamed into place.
  std::vector<std::string> names = leftovers(dir);
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"back.ssm", "m.h5"}));
}

TEST(CliConvert, ScalismoModelConvertsToAnSsmThatOpens) {
  const std::string dir = scratch();
  const CliResult run = ssm::test::ssmkit(dir, "convert '" + kAsmModel + "' '" + dir + "/a.ssm'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("1400 points, 50 modes, 2800 triangles"), std::string::npos) << run.out;
  std::vector<std::byte> bytes;
  ssm::Diagnostics diag;
  ASSERT_EQ(ssm::model::read_file_bytes(dir + "/a.ssm", &bytes, diag), ssm::Status::kOk);
  ssm::model::ModelView view;
  ASSERT_EQ(ssm::model::open_model_view(bytes, &view, diag), ssm::Status::kOk) << diag.message();
  EXPECT_EQ(view.point_count, 1400u);
  EXPECT_EQ(view.metadata_value("statismo_representer"), "itkStandardMeshRepresenter");
}

TEST(CliConvert, BadInputsAreNamedAndNothingIsWritten) {
  const std::string dir = scratch();
  ssm::test::write_bytes(dir + "/text.h5", "not a model\n");
  CliResult run = ssm::test::ssmkit(dir, "convert '" + dir + "/text.h5' '" + dir + "/x.ssm'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find(dir + "/text.h5: not an HDF5 file"), std::string::npos) << run.err;
  EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << "one line, no HDF5 trace";
  EXPECT_FALSE(ssm::test::exists(dir + "/x.ssm"));

  const std::string tetra =
      std::string(SSM_SOURCE_DIR) + "/tests/data/scalismo-models/TetraMeshModel1.h5";
  run = ssm::test::ssmkit(dir, "convert '" + tetra + "' '" + dir + "/t.ssm'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("TetraMeshModel1.h5"), std::string::npos) << run.err;
  EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
  EXPECT_EQ(run.err.find("HDF5-DIAG"), std::string::npos) << run.err;
  EXPECT_FALSE(ssm::test::exists(dir + "/t.ssm"));

  ssm::test::write_bytes(dir + "/bad.ssm", "\x89SSM");
  run = ssm::test::ssmkit(dir, "convert '" + dir + "/bad.ssm' '" + dir + "/y.h5'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find(dir + "/bad.ssm"), std::string::npos) << run.err;
  EXPECT_FALSE(ssm::test::exists(dir + "/y.h5"));

  // A FIFO is refused by name, never waited on (HDF5 never opens the path itself).
  ASSERT_EQ(mkfifo((dir + "/pipe.h5").c_str(), 0600), 0);
  run = ssm::test::ssmkit_with_deadline(dir, "convert '" + dir + "/pipe.h5' '" + dir + "/p.ssm'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("pipe.h5 is a FIFO"), std::string::npos) << run.err;

  run = ssm::test::ssmkit(dir, "convert '" + dir + "/missing.h5' '" + dir + "/z.ssm'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("missing.h5"), std::string::npos) << run.err;
}

TEST(CliConvert, InfoModelReadsBothFormats) {
  const std::string dir = scratch();
  CliResult run = ssm::test::ssmkit(dir, "info --model '" + kAsmModel + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("points                1400\n"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("modes                 50\n"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("triangles             2800\n"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("statismo_representer itkStandardMeshRepresenter"), std::string::npos)
      << run.out;
  run = ssm::test::ssmkit(dir, "info --model '" + kDefaultModel + "' --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(ssm::test::json_value(run.out, "points"), 8209);
  EXPECT_EQ(ssm::test::json_value(run.out, "modes"), 15);
  run = ssm::test::ssmkit(dir, "info --model '" + std::string(SSM_SOURCE_DIR) +
                                   "/tests/data/scalismo-models/TetraMeshModel1.h5'");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("TetraMeshModel1.h5"), std::string::npos) << run.err;
  run = ssm::test::ssmkit(dir, "info mesh.ply --model '" + kDefaultModel + "'");
  EXPECT_EQ(run.exit_code, 2);
}

TEST(CliConvert, UsageErrors) {
  const std::string dir = scratch();
  CliResult run = ssm::test::ssmkit(dir, "convert");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("usage: ssmkit convert IN OUT"), std::string::npos) << run.err;
  run = ssm::test::ssmkit(dir, "convert '" + kDefaultModel + "' '" + dir + "/m.vtk'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("m.vtk: unknown model format"), std::string::npos) << run.err;
  run = ssm::test::ssmkit(dir, "convert '" + kDefaultModel + "' '" + kDefaultModel + "'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("the same file"), std::string::npos) << run.err;
  run = ssm::test::ssmkit(dir, "convert --fast a.ssm b.h5");
  EXPECT_EQ(run.exit_code, 2);
  run = ssm::test::ssmkit(dir, "convert --help");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_NE(run.out.find("Statismo"), std::string::npos);
  run = ssm::test::ssmkit(dir, "--help");
  EXPECT_NE(run.out.find("convert IN OUT"), std::string::npos);
}

}  // namespace
