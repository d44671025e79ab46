// Mutated files (every truncation, random byte changes from a fixed seed) of small valid meshes
// in every format: read_mesh must return with a status, a failure must name the file, and a
// success must be a mesh that passes validation. Catches crashes and hangs in the parsers
// (run it under SSM_SANITIZE=ON to catch memory errors too).
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "mesh/mesh_io.h"
#include "mesh/mesh_test_support.h"
#include "mesh/mesh_validate.h"

namespace ssm {
namespace {

void expect_clean_result(const std::string& path, const std::string& what) {
  Diagnostics diag;
  TriangleMesh mesh;
  const Status status = read_mesh(path.c_str(), &mesh, diag);
  if (status == Status::kOk) {
    Diagnostics check;
    EXPECT_EQ(validate_mesh(mesh, {}, nullptr, check), Status::kOk)
        << what << ": " << check.message();
  } else {
    const std::string name = path.substr(path.rfind('/') + 1);
    EXPECT_NE(std::string(diag.message()).find(name), std::string::npos)
        << what << ": " << diag.message();
    EXPECT_EQ(mesh.vertex_count(), 0u) << what;
  }
}

TEST(MeshMutation, TruncatedAndCorruptedFilesNeverCrash) {
  const std::string dir = test::scratch_dir("MeshMutation");
  const TriangleMesh tetra = test::make_tetrahedron();
  struct Seed {
    const char* name;
    WriteOptions options;
  };
  WriteOptions ascii;
  ascii.ascii = true;
  WriteOptions big;
  big.big_endian = true;
  const Seed seeds[] = {{"seed_a.ply", ascii}, {"seed_le.ply", {}}, {"seed_be.ply", big},
                        {"seed.off", {}},      {"seed.obj", {}},    {"seed_a.stl", ascii},
                        {"seed_b.stl", {}}};
  std::mt19937 random(20241213);
  size_t reads = 0;
  for (const Seed& seed : seeds) {
    const std::string seed_path = dir + "/" + seed.name;
    Diagnostics diag;
    ASSERT_EQ(write_mesh(seed_path.c_str(), tetra, diag, seed.options), Status::kOk);
    const std::string original = test::read_bytes(seed_path);
    const std::string ext = seed_path.substr(seed_path.rfind('.'));
    const std::string path = dir + "/mutant" + ext;

    for (size_t length = 0; length < original.size(); ++length) {
      test::write_bytes(path, original.substr(0, length));
      expect_clean_result(path, std::string(seed.name) + " cut to " + std::to_string(length));
      ++reads;
    }
    for (int round = 0; round < 300; ++round) {
      std::string bytes = original;
      const int changes = 1 + static_cast<int>(random() % 4);
      for (int c = 0; c < changes; ++c) {
        const size_t at = random() % bytes.size();
        // Half the changes pick bytes that keep text plausible (digits, separators, signs).
        static const char kText[] = "0123456789 -.\neE9n";
        bytes[at] = random() % 2 == 0 ? static_cast<char>(random() % 256)
                                      : kText[random() % (sizeof kText - 1)];
      }
      test::write_bytes(path, bytes);
      expect_clean_result(path,
                          std::string(seed.name) + " mutation round " + std::to_string(round));
      ++reads;
    }
  }
  EXPECT_GT(reads, 2000u);
}

}  // namespace
}  // namespace ssm
