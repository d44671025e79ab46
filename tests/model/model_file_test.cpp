// The .ssm model file: round trip, the exhaustive single-byte corruption test, truncation,
// versions, absurd counts, the atomic writer, and the fuzzer's seed corpus.
#include <gtest/gtest.h>

#include <dirent.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "core/crc32c.h"
#include "model/model_file.h"
#include "model_test_support.h"

namespace {

using ssm::Diagnostics;
using ssm::Status;
using ssm::model::ModelContents;
using ssm::model::ModelView;

bool contains(const char* text, const std::string& fragment) {
  return std::string(text).find(fragment) != std::string::npos;
}

std::vector<std::byte> serialize(const ModelContents& contents) {
  std::vector<std::byte> bytes;
  Diagnostics diag;
  EXPECT_EQ(ssm::model::serialize_model(contents, &bytes, diag), Status::kOk) << diag.message();
  return bytes;
}

Status open(const std::vector<std::byte>& bytes, Diagnostics& diag) {
  ModelView view;
  return ssm::model::open_model_view(bytes, &view, diag);
}

using ssm::model::testing::directory_entry;
using ssm::model::testing::peek;
using ssm::model::testing::poke;
using ssm::model::testing::section_offset;

void reseal(std::vector<std::byte>& bytes) { ssm::model::seal_model_checksums(bytes); }

TEST(ModelFile, RoundTripPreservesEverything) {
  const ModelContents original = ssm::model::testing::small_model(7, 3, 1);
  const auto bytes = serialize(original);
  ASSERT_EQ(bytes.size() % 64, 0u);
  ModelView view;
  Diagnostics diag;
  ASSERT_EQ(ssm::model::open_model_view(bytes, &view, diag), Status::kOk) << diag.message();
  EXPECT_EQ(view.format_version, 1u);
  EXPECT_EQ(view.point_count, 7u);
  EXPECT_EQ(view.mode_count, 3u);
  EXPECT_EQ(view.triangle_count(), 5u);
  // Zero copy: the spans point into the bytes, at 64-byte aligned offsets.
  const auto* base = reinterpret_cast<const char*>(bytes.data());
  EXPECT_GE(reinterpret_cast<const char*>(view.mean.data()), base);
  EXPECT_LT(reinterpret_cast<const char*>(view.mean.data()), base + bytes.size());
  EXPECT_EQ((reinterpret_cast<const char*>(view.modes.data()) - base) % 64, 0);
  EXPECT_EQ(view.metadata_value("builder"), "model tests");
  EXPECT_EQ(view.metadata_value("absent"), "");

  const ModelContents back = ssm::model::contents_from_view(view);
  EXPECT_EQ(back.point_count, original.point_count);
  EXPECT_EQ(back.mean, original.mean);
  EXPECT_EQ(back.modes, original.modes);
  EXPECT_EQ(back.variances, original.variances);
  EXPECT_EQ(back.triangles, original.triangles);
  ASSERT_EQ(back.landmarks.size(), original.landmarks.size());
  for (size_t i = 0; i < back.landmarks.size(); ++i) {
    EXPECT_EQ(back.landmarks[i].name, original.landmarks[i].name);
    EXPECT_EQ(back.landmarks[i].kind, original.landmarks[i].kind);
    EXPECT_EQ(back.landmarks[i].element, original.landmarks[i].element);
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(back.landmarks[i].barycentric[c], original.landmarks[i].barycentric[c]);
    }
  }
  ASSERT_EQ(back.regions.size(), 2u);
  EXPECT_EQ(back.regions[0].name, "left");
  EXPECT_EQ(back.regions[0].vertices, original.regions[0].vertices);
  EXPECT_EQ(back.regions[1].vertices, original.regions[1].vertices);
  EXPECT_EQ(back.metadata, original.metadata);
  EXPECT_EQ(back.training_shape_count, original.training_shape_count);
  EXPECT_EQ(back.total_variance, original.total_variance);
  // Serialising what was read gives the same bytes.
  EXPECT_EQ(serialize(back), bytes);
}

// Every possible change of every single byte (255 values x every position) is refused with a
// status and a message; CRC-32C detects all bursts up to 32 bits, so none can slip through.
TEST(ModelFile, EverySingleByteCorruptionIsDetected) {
  const auto original = serialize(ssm::model::testing::small_model(3, 1, 2));
  ASSERT_LE(original.size(), 2048u) << "keep the exhaustive test small";
  auto bytes = original;
  size_t checksum = 0;
  size_t other = 0;
  for (size_t at = 0; at < bytes.size(); ++at) {
    for (int change = 1; change < 256; ++change) {
      bytes[at] = original[at] ^ static_cast<std::byte>(change);
      Diagnostics diag;
      const Status status = open(bytes, diag);
      ASSERT_NE(status, Status::kOk) << "byte " << at << " ^ " << change << " was accepted";
      ASSERT_NE(diag.message()[0], '\0');
      (status == Status::kChecksum ? checksum : other) += 1;
    }
    bytes[at] = original[at];
  }
  // Only the magic is checked before the checksums; everything else must be a checksum error.
  EXPECT_EQ(other, 8u * 255u);
  EXPECT_EQ(checksum, (original.size() - 8) * 255u);
  Diagnostics diag;
  EXPECT_EQ(open(bytes, diag), Status::kOk);
}

TEST(ModelFile, EveryTruncationIsReportedAsTruncated) {
  const auto original = serialize(ssm::model::testing::small_model(4, 2, 3));
  for (size_t size = 0; size < original.size(); ++size) {
    std::vector<std::byte> prefix(original.begin(), original.begin() + static_cast<long>(size));
    Diagnostics diag;
    ASSERT_EQ(open(prefix, diag), Status::kMalformed) << size;
    ASSERT_TRUE(contains(diag.message(), "truncated")) << size << ": " << diag.message();
  }
  auto longer = original;
  longer.push_back(std::byte{0});
  Diagnostics diag;
  EXPECT_EQ(open(longer, diag), Status::kMalformed);
  EXPECT_TRUE(contains(diag.message(), "trailing")) << diag.message();
}

TEST(ModelFile, VersionsAndMagic) {
  auto bytes = serialize(ssm::model::testing::small_model(4, 2, 4));
  Diagnostics diag;
  auto newer = bytes;
  poke<uint32_t>(newer, 8, 2);
  EXPECT_EQ(open(newer, diag), Status::kChecksum);  // a corrupted version field
  EXPECT_TRUE(contains(diag.message(), "version field reads 2")) << diag.message();
  reseal(newer);  // a genuine version-2 file
  EXPECT_EQ(open(newer, diag), Status::kVersionMismatch);
  EXPECT_TRUE(contains(diag.message(), "format version 2; this ssmkit reads version 1"))
      << diag.message();

  auto not_a_model = bytes;
  std::memcpy(not_a_model.data(), "ply\nform", 8);
  EXPECT_EQ(open(not_a_model, diag), Status::kMalformed);
  EXPECT_TRUE(contains(diag.message(), "not an ssmkit model")) << diag.message();
}

TEST(ModelFile, MisalignedBuffersAreRefused) {
  const auto bytes = serialize(ssm::model::testing::small_model(4, 2, 5));
  std::vector<std::byte> shifted(bytes.size() + 1);
  std::memcpy(shifted.data() + 1, bytes.data(), bytes.size());
  ModelView view;
  Diagnostics diag;
  EXPECT_EQ(ssm::model::open_model_view(std::span(shifted).subspan(1), &view, diag),
            Status::kInvalidArgument);
  EXPECT_TRUE(contains(diag.message(), "not 4-byte aligned")) << diag.message();
}

// Files with correct checksums but impossible contents: what a buggy writer or an attacker
// could produce. Each is refused with a message naming the field.
TEST(ModelFile, AbsurdCountsAndBadContentsAreRefused) {
  const auto original = serialize(ssm::model::testing::small_model(5, 2, 6));
  struct Case {
    const char* name;
    void (*edit)(std::vector<std::byte>&);
    Status expected;
    const char* fragment;
  };
  const Case cases[] = {
      {"huge point count", [](auto& b) { poke<uint32_t>(b, 24, 0xFFFFFFFFu); }, Status::kMalformed,
       "point_count is 4294967295"},
      {"zero points", [](auto& b) { poke<uint32_t>(b, 24, 0); }, Status::kMalformed,
       "point_count is 0"},
      {"huge mode count", [](auto& b) { poke<uint32_t>(b, 28, 1u << 30); }, Status::kMalformed,
       "mode_count"},
      {"more points than stored", [](auto& b) { poke<uint32_t>(b, 24, 6); }, Status::kMalformed,
       "section MEAN has 60 bytes, but the header's counts need 72"},
      {"huge triangle count", [](auto& b) { poke<uint32_t>(b, 32, 1u << 27); }, Status::kMalformed,
       "section TRIANGLES"},
      {"huge landmark count", [](auto& b) { poke<uint32_t>(b, 36, 1u << 30); }, Status::kMalformed,
       "landmark_count"},
      {"huge file size", [](auto& b) { poke<uint64_t>(b, 16, ~uint64_t{0}); }, Status::kMalformed,
       "file_size"},
      {"modes beyond training shapes", [](auto& b) { poke<uint32_t>(b, 52, 2); },
       Status::kMalformed, "2 modes from 2 training shapes"},
      {"NaN total variance", [](auto& b) { poke<double>(b, 56, NAN); }, Status::kMalformed,
       "total_variance"},
      {"nonzero reserved", [](auto& b) { poke<uint8_t>(b, 100, 1); }, Status::kMalformed,
       "reserved header byte 100"},
      {"section count", [](auto& b) { poke<uint32_t>(b, 48, 10); }, Status::kMalformed,
       "section_count is 10"},
      {"section past the end",
       [](auto& b) { poke<uint64_t>(b, directory_entry(b, 9) + 16, uint64_t{1} << 39); },
       Status::kMalformed, "section STRINGS"},
      {"offset overflow",
       [](auto& b) { poke<uint64_t>(b, directory_entry(b, 9) + 8, ~uint64_t{63}); },
       Status::kMalformed, "runs past the end"},
      {"unaligned section",
       [](auto& b) { poke<uint64_t>(b, directory_entry(b, 1) + 8, section_offset(b, 1) + 4); },
       Status::kMalformed, "not 64-byte aligned"},
      {"duplicate section", [](auto& b) { poke<uint32_t>(b, directory_entry(b, 2), 1); },
       Status::kMalformed, "appears twice"},
      {"unknown section", [](auto& b) { poke<uint32_t>(b, directory_entry(b, 2), 77); },
       Status::kMalformed, "unknown section kind 77"},
      {"overlapping sections",
       [](auto& b) { poke<uint64_t>(b, directory_entry(b, 2) + 8, section_offset(b, 1)); },
       Status::kMalformed, "overlaps"},
      {"NaN in the mean", [](auto& b) { poke<float>(b, section_offset(b, 1) + 8, NAN); },
       Status::kNonFinite, "MEAN[2]"},
      {"infinite mode entry", [](auto& b) { poke<float>(b, section_offset(b, 2) + 4, INFINITY); },
       Status::kNonFinite, "MODES[1]"},
      {"unsorted variances", [](auto& b) { poke<float>(b, section_offset(b, 3) + 4, 1e6f); },
       Status::kMalformed, "not sorted"},
      {"negative variance", [](auto& b) { poke<float>(b, section_offset(b, 3), -1.0f); },
       Status::kMalformed, "VARIANCES[0] is -1"},
      {"triangle out of range", [](auto& b) { poke<uint32_t>(b, section_offset(b, 4) + 4, 5); },
       Status::kMalformed, "triangle 0 uses vertex 5 of 5"},
      {"landmark vertex out of range",
       [](auto& b) { poke<uint32_t>(b, section_offset(b, 5) + 12, 99); }, Status::kMalformed,
       "(nasion) is vertex 99 of 5"},
      {"landmark kind", [](auto& b) { poke<uint32_t>(b, section_offset(b, 5) + 8, 7); },
       Status::kMalformed, "kind 7"},
      {"barycentric sum", [](auto& b) { poke<float>(b, section_offset(b, 5) + 32 + 16, 0.9f); },
       Status::kMalformed, "barycentric weights (0.9"},
      {"name past strings", [](auto& b) { poke<uint32_t>(b, section_offset(b, 5), 100000); },
       Status::kMalformed, "landmark 0: name (offset 100000"},
      {"name not terminated", [](auto& b) { poke<uint32_t>(b, section_offset(b, 5) + 4, 3); },
       Status::kMalformed, "not NUL-terminated"},
      {"empty name", [](auto& b) { poke<uint32_t>(b, section_offset(b, 6) + 4, 0); },
       Status::kMalformed, "region 0: name is empty"},
      {"region gap", [](auto& b) { poke<uint32_t>(b, section_offset(b, 6) + 16 + 8, 1); },
       Status::kMalformed, "starts at 1, expected 2"},
      {"region too long", [](auto& b) { poke<uint32_t>(b, section_offset(b, 6) + 16 + 12, 9); },
       Status::kMalformed, "past the 3 REGION_VERTICES"},
      {"region vertex out of range", [](auto& b) { poke<uint32_t>(b, section_offset(b, 7), 5); },
       Status::kMalformed, "REGION_VERTICES[0] is vertex 5 of 5"},
      {"metadata value past strings",
       [](auto& b) { poke<uint32_t>(b, section_offset(b, 8) + 12, 1u << 31); }, Status::kMalformed,
       "metadata 0: value"},
  };
  for (const Case& c : cases) {
    auto bytes = original;
    c.edit(bytes);
    reseal(bytes);
    Diagnostics diag;
    EXPECT_EQ(open(bytes, diag), c.expected) << c.name << ": " << diag.message();
    EXPECT_TRUE(contains(diag.message(), c.fragment))
        << c.name << ": \"" << diag.message() << "\" lacks \"" << c.fragment << "\"";
  }
}

TEST(ModelFile, SerializeRefusesWhatAReaderWouldRefuse) {
  const ModelContents good = ssm::model::testing::small_model(5, 2, 7);
  struct Case {
    const char* name;
    void (*edit)(ModelContents&);
    const char* fragment;
  };
  const Case cases[] = {
      {"duplicate landmark", [](auto& m) { m.landmarks[1].name = "nasion"; },
       "two landmarks are named \"nasion\""},
      {"empty region name", [](auto& m) { m.regions[0].name.clear(); },
       "region 0 has an empty name"},
      {"NUL in a key", [](auto& m) { m.metadata[0].first = std::string("a\0b", 3); },
       "contains a NUL"},
      {"mean size", [](auto& m) { m.mean.pop_back(); }, "mean has 14"},
      {"no modes", [](auto& m) { m.variances.clear(); }, "0 modes"},
      {"NaN mode", [](auto& m) { m.modes[3] = NAN; }, "MODES[3]"},
      {"unsorted variances", [](auto& m) { m.variances[1] = 100; }, "not sorted"},
      {"triangle id", [](auto& m) { m.triangles[2] = 17; }, "uses vertex 17"},
      {"triangle count", [](auto& m) { m.triangles.push_back(0); }, "multiple of 3"},
  };
  for (const Case& c : cases) {
    ModelContents bad = good;
    c.edit(bad);
    std::vector<std::byte> bytes;
    Diagnostics diag;
    EXPECT_NE(ssm::model::serialize_model(bad, &bytes, diag), Status::kOk) << c.name;
    EXPECT_TRUE(bytes.empty()) << c.name;
    EXPECT_TRUE(contains(diag.message(), c.fragment))
        << c.name << ": \"" << diag.message() << "\" lacks \"" << c.fragment << "\"";
  }
}

std::vector<std::string> directory_listing(const std::string& directory) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(directory)) {
    names.push_back(entry.path().filename().string());
  }
  return names;
}

TEST(ModelFile, WriterIsAtomicAndReadsBack) {
  char pattern[] = "/tmp/ssm-model-test-XXXXXX";
  ASSERT_NE(::mkdtemp(pattern), nullptr);
  const std::string directory = pattern;
  const std::string path = directory + "/model.ssm";
  const ModelContents model = ssm::model::testing::small_model(6, 2, 8);
  Diagnostics diag;
  ASSERT_EQ(ssm::model::write_model_file(path, model, diag), Status::kOk) << diag.message();
  std::vector<std::byte> read;
  ASSERT_EQ(ssm::model::read_file_bytes(path, &read, diag), Status::kOk) << diag.message();
  EXPECT_EQ(read, serialize(model));
  EXPECT_EQ(directory_listing(directory), std::vector<std::string>{"model.ssm"});

  // A failing write leaves the old file and no temporary behind.
  ModelContents broken = model;
  broken.mean[0] = NAN;
  EXPECT_EQ(ssm::model::write_model_file(path, broken, diag), Status::kInvalidArgument);
  std::vector<std::byte> after;
  ASSERT_EQ(ssm::model::read_file_bytes(path, &after, diag), Status::kOk);
  EXPECT_EQ(after, read);
  EXPECT_EQ(directory_listing(directory), std::vector<std::string>{"model.ssm"});

  EXPECT_EQ(ssm::model::write_model_file(directory + "/missing/model.ssm", model, diag),
            Status::kIo);
  EXPECT_TRUE(contains(diag.message(), "missing/model.ssm")) << diag.message();
  EXPECT_EQ(ssm::model::read_file_bytes(directory + "/absent.ssm", &after, diag), Status::kIo);
  EXPECT_TRUE(contains(diag.message(), "absent.ssm")) << diag.message();
  std::filesystem::remove_all(directory);
}

// The fuzzer's seeds (tests/fuzz/corpus/model): valid-*.ssm are the small models below, so the
// corpus follows format changes. SSM_REGENERATE_MODEL_CORPUS=1 rewrites them.
TEST(ModelFile, FuzzSeedCorpusIsCurrent) {
  const std::string directory = std::string(SSM_SOURCE_DIR) + "/tests/fuzz/corpus/model";
  const struct {
    const char* name;
    uint32_t points;
    uint32_t modes;
  } seeds[] = {{"valid-small.ssm", 3, 1}, {"valid-medium.ssm", 8, 3}, {"valid-points.ssm", 2, 2}};
  const bool regenerate = std::getenv("SSM_REGENERATE_MODEL_CORPUS") != nullptr;
  for (const auto& seed : seeds) {
    ModelContents model = ssm::model::testing::small_model(seed.points, seed.modes, 99);
    if (seed.points == 2) {
      model.landmarks.resize(1);  // no triangles: vertex landmarks only
    }
    const auto bytes = serialize(model);
    const std::string path = directory + "/" + seed.name;
    Diagnostics diag;
    if (regenerate) {
      ASSERT_EQ(ssm::model::write_model_file(path, model, diag), Status::kOk) << diag.message();
    }
    std::vector<std::byte> stored;
    ASSERT_EQ(ssm::model::read_file_bytes(path, &stored, diag), Status::kOk)
        << diag.message() << " (run with SSM_REGENERATE_MODEL_CORPUS=1)";
    EXPECT_EQ(stored, bytes) << path << " is stale: run with SSM_REGENERATE_MODEL_CORPUS=1";
  }
}

}  // namespace
