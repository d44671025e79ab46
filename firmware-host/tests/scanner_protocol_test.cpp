// Scanner stream v1: frames round-trip bit-exactly, every damaged frame is caught, and the
// assembler finds lost, duplicated, reordered and conflicting frames in randomized streams.
#include "scanner_protocol.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace ssmhost::scanstream {
namespace {

struct Cloud {
  std::vector<float> xyz, normals;
};

Cloud random_cloud(std::mt19937* rng, size_t n) {
  std::uniform_real_distribution<float> u(-150.f, 150.f);
  Cloud c;
  for (size_t i = 0; i < 3 * n; ++i) c.xyz.push_back(u(*rng));
  for (size_t i = 0; i < n; ++i) {
    float v[3] = {u(*rng), u(*rng), u(*rng) + 200.f};
    const float len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (float x : v) c.normals.push_back(x / len);
  }
  return c;
}

// The frames a device sends for `cloud`, `per_frame` points each, plus the end frame.
std::vector<std::vector<uint8_t>> frames_for(const Cloud& c, uint32_t scan_id, size_t per_frame,
                                             bool normals) {
  std::vector<std::vector<uint8_t>> out;
  const size_t n = c.xyz.size() / 3;
  uint32_t seq = 0;
  for (size_t first = 0; first < n; first += per_frame, ++seq) {
    const uint32_t count = static_cast<uint32_t>(std::min(per_frame, n - first));
    out.push_back(encode_points_frame(scan_id, seq, c.xyz.data() + 3 * first,
                                      normals ? c.normals.data() + 3 * first : nullptr, count));
  }
  out.push_back(encode_end_frame(scan_id, seq, seq, n, normals));
  return out;
}

TEST(ScanStream, FrameRoundTripAndCrcMatchesAbi) {
  const float xyz[6] = {1.f, 2.f, 3.f, -4.5f, 5.25f, 1e-3f};
  const auto f = encode_points_frame(7, 0, xyz, nullptr, 2);
  ASSERT_EQ(f.size(), kHeaderBytes + 24 + kCrcBytes);
  uint32_t crc = 0;
  ASSERT_EQ(ssm_crc32c(f.data(), f.size() - 4, 0, &crc), SSM_OK);
  uint32_t stored;
  std::memcpy(&stored, f.data() + f.size() - 4, 4);
  EXPECT_EQ(crc, stored);
  Frame parsed;
  ASSERT_EQ(parse_frame(f.data(), f.size(), &parsed, nullptr), SSM_OK);
  EXPECT_EQ(parsed.point_count, 2u);
  EXPECT_EQ(parsed.scan_id, 7u);
  // CRC-32C check value of "123456789" is 0xE3069283: the ABI function is the Castagnoli CRC.
  ASSERT_EQ(ssm_crc32c("123456789", 9, 0, &crc), SSM_OK);
  EXPECT_EQ(crc, 0xE3069283u);
}

TEST(ScanStream, EveryDamagedFrameIsCaught) {
  std::mt19937 rng(1);
  const Cloud c = random_cloud(&rng, 20);
  const auto good = encode_points_frame(1, 0, c.xyz.data(), c.normals.data(), 20);
  Frame f;
  // Every single-bit flip anywhere in the frame is rejected (CRC-32C detects all 1-bit errors).
  for (size_t byte = 0; byte < good.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      auto bad = good;
      bad[byte] ^= static_cast<uint8_t>(1 << bit);
      ASSERT_NE(parse_frame(bad.data(), bad.size(), &f, nullptr), SSM_OK) << byte << ":" << bit;
    }
  }
  // Truncated and extended transfers.
  for (size_t n = 0; n < good.size(); n += 7) {
    ASSERT_EQ(parse_frame(good.data(), n, &f, nullptr), SSM_ERROR_MALFORMED) << n;
  }
  auto longer = good;
  longer.push_back(0);
  EXPECT_EQ(parse_frame(longer.data(), longer.size(), &f, nullptr), SSM_ERROR_MALFORMED);
  // CRC error named as such.
  auto crc_bad = good;
  crc_bad[kHeaderBytes + 5] ^= 0x40;
  Error e;
  EXPECT_EQ(parse_frame(crc_bad.data(), crc_bad.size(), &f, &e), SSM_ERROR_CHECKSUM);
  EXPECT_NE(e.message.find("CRC32C"), std::string::npos);
  // A NaN with a valid CRC is still refused.
  float nan_xyz[3] = {0.f, std::numeric_limits<float>::quiet_NaN(), 1.f};
  const auto nan_frame = encode_points_frame(1, 0, nan_xyz, nullptr, 1);
  EXPECT_EQ(parse_frame(nan_frame.data(), nan_frame.size(), &f, &e), SSM_ERROR_NON_FINITE);
  // Another version is a version mismatch, not garbage (CRC recomputed).
  auto v2 = good;
  v2[4] = 2;
  uint32_t crc = 0;
  ASSERT_EQ(ssm_crc32c(v2.data(), v2.size() - 4, 0, &crc), SSM_OK);
  std::memcpy(v2.data() + v2.size() - 4, &crc, 4);
  EXPECT_EQ(parse_frame(v2.data(), v2.size(), &f, &e), SSM_ERROR_VERSION_MISMATCH);
}

TEST(ScanStream, CleanStreamAssemblesBitExactly) {
  std::mt19937 rng(2);
  const Cloud c = random_cloud(&rng, 1000);
  for (bool normals : {false, true}) {
    Assembler a(42, {});
    for (const auto& f : frames_for(c, 42, 128, normals))
      ASSERT_NE(a.feed(f.data(), f.size(), nullptr), Assembler::Result::kCorrupt);
    Scan s;
    ASSERT_EQ(a.finish(&s, nullptr), SSM_OK);
    EXPECT_TRUE(s.complete);
    EXPECT_EQ(s.xyz, c.xyz);
    if (normals) {
      EXPECT_EQ(s.normals, c.normals);
    } else {
      EXPECT_TRUE(s.normals.empty());
    }
  }
}

TEST(ScanStream, LostFrameRefusedOrFlagged) {
  std::mt19937 rng(3);
  const Cloud c = random_cloud(&rng, 500);
  auto frames = frames_for(c, 9, 100, false);  // 5 point frames + end
  frames.erase(frames.begin() + 2);
  for (bool allow : {false, true}) {
    Assembler a(9, {allow, 1u << 16});
    for (const auto& f : frames) a.feed(f.data(), f.size(), nullptr);
    Scan s;
    Error e;
    const ssm_status st = a.finish(&s, &e);
    if (!allow) {
      EXPECT_EQ(st, SSM_ERROR_MALFORMED);
      EXPECT_NE(e.message.find("first: 2"), std::string::npos) << e.message;
    } else {
      ASSERT_EQ(st, SSM_OK);
      EXPECT_FALSE(s.complete);
      EXPECT_EQ(s.missing_frames, std::vector<uint32_t>{2});
      EXPECT_EQ(s.xyz.size(), 400u * 3);
    }
  }
}

TEST(ScanStream, NoEndFrameAndConflictsRefused) {
  std::mt19937 rng(4);
  const Cloud c = random_cloud(&rng, 300);
  auto frames = frames_for(c, 1, 100, false);
  Assembler a(1, {true, 1u << 16});
  for (size_t i = 0; i + 1 < frames.size(); ++i)
    a.feed(frames[i].data(), frames[i].size(), nullptr);
  Scan s;
  EXPECT_EQ(a.finish(&s, nullptr), SSM_ERROR_MALFORMED);

  // Frame 1 twice with different content (both CRC-valid).
  Cloud other = random_cloud(&rng, 100);
  const auto forged = encode_points_frame(1, 1, other.xyz.data(), nullptr, 100);
  Assembler b(1, {true, 1u << 16});
  for (const auto& f : frames) b.feed(f.data(), f.size(), nullptr);
  Error e;
  EXPECT_EQ(b.feed(forged.data(), forged.size(), &e), Assembler::Result::kCorrupt);
  EXPECT_EQ(b.finish(&s, &e), SSM_ERROR_MALFORMED);
  EXPECT_NE(e.message.find("different content"), std::string::npos);

  // End totals that disagree with the frames.
  auto lying = frames;
  lying.back() = encode_end_frame(1, 3, 3, 299, false);
  Assembler d(1, {});
  for (const auto& f : lying) d.feed(f.data(), f.size(), nullptr);
  EXPECT_EQ(d.finish(&s, &e), SSM_ERROR_MALFORMED);

  // A frame of another scan is corrupt, not data.
  const auto stranger = encode_points_frame(2, 0, c.xyz.data(), nullptr, 10);
  Assembler g(1, {});
  EXPECT_EQ(g.feed(stranger.data(), stranger.size(), &e), Assembler::Result::kCorrupt);
}

// Random streams: shuffle, duplicate, drop and corrupt frames; the assembler's verdict must
// match what was done, and an accepted scan must equal the cloud exactly.
TEST(ScanStream, RandomizedStreams) {
  std::mt19937 rng(20261213);
  std::uniform_int_distribution<int> pct(0, 99);
  for (int trial = 0; trial < 300; ++trial) {
    const size_t n = 1 + rng() % 2000;
    const bool normals = pct(rng) < 50;
    const Cloud c = random_cloud(&rng, n);
    auto frames = frames_for(c, 5, 1 + rng() % 300, normals);
    const uint32_t total = static_cast<uint32_t>(frames.size() - 1);
    std::vector<std::vector<uint8_t>> sent;
    std::vector<bool> delivered(total, false);
    for (uint32_t s = 0; s < total; ++s) {
      const int roll = pct(rng);
      if (roll < 5) continue;  // lost
      if (roll < 10) {         // corrupted (then lost, since no resend)
        auto bad = frames[s];
        bad[rng() % bad.size()] ^= static_cast<uint8_t>(1 + rng() % 255);
        sent.push_back(bad);
        continue;
      }
      sent.push_back(frames[s]);
      delivered[s] = true;
      if (roll < 15) sent.push_back(frames[s]);  // duplicated
    }
    // Local reordering: swap some neighbours.
    for (size_t i = 1; i < sent.size(); ++i) {
      if (pct(rng) < 10) std::swap(sent[i - 1], sent[i]);
    }
    sent.push_back(frames.back());
    const bool allow = pct(rng) < 50;
    Assembler a(5, {allow, 1u << 16});
    for (const auto& f : sent) a.feed(f.data(), f.size(), nullptr);
    const bool all = std::all_of(delivered.begin(), delivered.end(), [](bool b) { return b; });
    Scan s;
    Error e;
    const ssm_status st = a.finish(&s, &e);
    if (all) {
      ASSERT_EQ(st, SSM_OK) << e.message;
      ASSERT_TRUE(s.complete);
      ASSERT_EQ(s.xyz, c.xyz);
    } else if (!allow) {
      ASSERT_EQ(st, SSM_ERROR_MALFORMED);
    } else {
      ASSERT_EQ(st, SSM_OK) << e.message;
      ASSERT_FALSE(s.complete);
      std::vector<uint32_t> missing;
      for (uint32_t k = 0; k < total; ++k) {
        if (!delivered[k]) missing.push_back(k);
      }
      ASSERT_EQ(s.missing_frames, missing);
    }
  }
}

TEST(ScanStream, IdentityRoundTrip) {
  Identity id;
  id.version = kVersion;
  id.max_points_per_frame = 2000;
  id.capabilities = 1;
  std::strcpy(id.serial, "SCN0001");
  std::strcpy(id.model, "Handheld 3D Scanner");
  uint8_t buf[kIdentifyBytes];
  encode_identity(id, buf);
  Identity back;
  ASSERT_EQ(parse_identity(buf, sizeof buf, &back, nullptr), SSM_OK);
  EXPECT_STREQ(back.serial, "SCN0001");
  EXPECT_STREQ(back.model, "Handheld 3D Scanner");
  EXPECT_EQ(back.max_points_per_frame, 2000);
  EXPECT_EQ(parse_identity(buf, 63, &back, nullptr), SSM_ERROR_MALFORMED);
  buf[4] = 9;
  EXPECT_EQ(parse_identity(buf, sizeof buf, &back, nullptr), SSM_ERROR_VERSION_MISMATCH);
}

}  // namespace
}  // namespace ssmhost::scanstream
