// Vendor exports: PLY (ascii, binary LE/BE, with faces and extra properties), STL (ascii and
// binary, vertices shared by facets counted once), OBJ (v / vn). Files are written here from
// known points, so the expected cloud is known exactly; damaged files give a status.
#include "cloud_import.h"
#include "scan_session.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace ssmhost {
namespace {

std::vector<uint8_t> bytes(const std::string& s) {
  return std::vector<uint8_t>(s.begin(), s.end());
}

PointCloud parse_ok(const std::vector<uint8_t>& data) {
  PointCloud c;
  Error e;
  EXPECT_EQ(parse_point_cloud(data.data(), data.size(), &c, &e), SSM_OK) << e.message;
  return c;
}

template <typename T>
void put(std::vector<uint8_t>* out, T v, bool big) {
  uint8_t b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big) std::reverse(b, b + sizeof(T));
  out->insert(out->end(), b, b + sizeof(T));
}

TEST(CloudImport, AsciiPlyFromOurScanWriterRoundTrips) {
  scanstream::Scan scan;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-100.f, 100.f);
  for (int i = 0; i < 300; ++i) scan.xyz.push_back(u(rng));
  for (int i = 0; i < 300; ++i) scan.normals.push_back(u(rng) / 100.f);
  const PointCloud c = parse_ok(bytes(scan_to_ply(scan, {"a comment"})));
  EXPECT_STREQ(c.format, "ply");
  EXPECT_EQ(c.xyz, scan.xyz);  // %.9g text reads back bit-exactly
  EXPECT_EQ(c.normals, scan.normals);
}

TEST(CloudImport, BinaryPlyBothEndiansWithFacesAndExtraProperties) {
  const float pts[4][3] = {{0, 0, 0}, {1.5f, 0, 0}, {0, 2.25f, 0}, {0, 0, -3.125f}};
  for (bool big : {false, true}) {
    std::string header =
        std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
        " 1.0\ncomment vendor export\nelement vertex 4\nproperty double x\nproperty float y\n"
        "property float z\nproperty uchar red\nproperty short quality\n"
        "element face 2\nproperty list uchar int vertex_indices\nend_header\n";
    std::vector<uint8_t> data = bytes(header);
    for (const auto& p : pts) {
      put<double>(&data, p[0], big);
      put<float>(&data, p[1], big);
      put<float>(&data, p[2], big);
      data.push_back(200);
      put<int16_t>(&data, -7, big);
    }
    for (int f = 0; f < 2; ++f) {
      data.push_back(3);
      for (int k = 0; k < 3; ++k) put<int32_t>(&data, f + k, big);
    }
    const PointCloud c = parse_ok(data);
    ASSERT_EQ(c.xyz.size(), 12u);
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 3; ++k) EXPECT_EQ(c.xyz[3 * i + k], pts[i][k]);
    EXPECT_TRUE(c.normals.empty());
    // Truncated inside the vertices: refused.
    data.resize(header.size() + 30);
    PointCloud bad;
    EXPECT_EQ(parse_point_cloud(data.data(), data.size(), &bad, nullptr), SSM_ERROR_MALFORMED);
  }
}

TEST(CloudImport, StlAsciiAndBinaryShareVertices) {
  const std::string ascii =
      "solid tet\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 "
      "1 0\n"
      "  endloop\n endfacet\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 0 1 0\n"
      "   vertex 0 0 1\n  endloop\n endfacet\nendsolid tet\n";
  PointCloud a = parse_ok(bytes(ascii));
  EXPECT_STREQ(a.format, "stl");
  EXPECT_EQ(a.xyz, (std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}));
  // The same two facets in binary, with a header that starts with "solid" (as many tools write).
  std::vector<uint8_t> bin(80, ' ');
  std::memcpy(bin.data(), "solid binary header", 19);
  put<uint32_t>(&bin, 2, false);
  const float tris[2][9] = {{0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 0, 0, 0, 1, 0, 0, 0, 1}};
  for (const auto& t : tris) {
    for (int k = 0; k < 3; ++k) put<float>(&bin, 0.f, false);
    for (float v : t) put<float>(&bin, v, false);
    put<uint16_t>(&bin, 0, false);
  }
  EXPECT_EQ(parse_ok(bin).xyz, a.xyz);
  PointCloud bad;
  const std::string truncated = ascii.substr(0, ascii.size() - 15);
  EXPECT_EQ(parse_point_cloud(reinterpret_cast<const uint8_t*>(truncated.data()), truncated.size(),
                              &bad, nullptr),
            SSM_ERROR_MALFORMED);
}

TEST(CloudImport, ObjWithNormalsAndErrors) {
  const PointCloud c =
      parse_ok(bytes("# scanner\nv 1 2 3\nv 4 5 6 0.5 0.5 0.5\nvn 0 0 1\nvn 0 1 0\nf 1 2 1\n"));
  EXPECT_STREQ(c.format, "obj");
  EXPECT_EQ(c.xyz, (std::vector<float>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(c.normals, (std::vector<float>{0, 0, 1, 0, 1, 0}));
  PointCloud bad;
  Error e;
  const std::string broken = "v 1 2\n";
  EXPECT_EQ(
      parse_point_cloud(reinterpret_cast<const uint8_t*>(broken.data()), broken.size(), &bad, &e),
      SSM_ERROR_MALFORMED);
  EXPECT_NE(e.message.find("line 1"), std::string::npos);
  const std::string nan = "v 1 nan 3\n";
  EXPECT_EQ(parse_point_cloud(reinterpret_cast<const uint8_t*>(nan.data()), nan.size(), &bad, &e),
            SSM_ERROR_NON_FINITE);
  EXPECT_EQ(import_point_cloud("/nonexistent/scan.ply", &bad, &e), SSM_ERROR_IO);
}

// Seen with the cloud fuzz target: an element without properties before the vertices was "read" row
// by row, zero bytes each, for as many rows as its count said (up to 10^12: a hang), and then
// the file was accepted.
TEST(CloudImport, AnElementCountTheFileCannotHoldIsRefused) {
  const std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement junk 3000000000\n"
      "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
      "end_header\n" +
      std::string(12, '\0');
  PointCloud c;
  Error e;
  ASSERT_EQ(parse_point_cloud(reinterpret_cast<const uint8_t*>(ply.data()), ply.size(), &c, &e),
            SSM_ERROR_MALFORMED);
  EXPECT_NE(e.message.find("3000000000 junk"), std::string::npos) << e.message;
}

TEST(CloudImport, HugeCountsAndRandomDamageGiveStatuses) {
  const std::string lie =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n";
  PointCloud c;
  EXPECT_EQ(
      parse_point_cloud(reinterpret_cast<const uint8_t*>(lie.data()), lie.size(), &c, nullptr),
      SSM_ERROR_MALFORMED);
  scanstream::Scan scan;
  for (int i = 0; i < 60; ++i) scan.xyz.push_back(static_cast<float>(i) * 0.5f);
  const std::vector<uint8_t> good = bytes(scan_to_ply(scan, {}));
  std::mt19937 rng(9);
  for (int trial = 0; trial < 3000; ++trial) {
    std::vector<uint8_t> d = good;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < edits; ++k) d[rng() % d.size()] = static_cast<uint8_t>(rng());
    if (rng() % 3 == 0) d.resize(rng() % d.size());
    Error e;
    const ssm_status s = parse_point_cloud(d.data(), d.size(), &c, &e);
    if (s == SSM_OK) {
      for (float v : c.xyz) ASSERT_TRUE(std::isfinite(v));
    } else {
      ASSERT_FALSE(e.message.empty());
    }
  }
}

}  // namespace
}  // namespace ssmhost
