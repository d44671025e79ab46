// The Inrimage reader: headers built here (every pixel type, both byte orders, spacing and
// origin) read back exactly, each malformed header refused by name, truncations and byte flips
// of a valid file never crash and fail with a message, and the real CT volume of libcgal-demo
// (data/images/skull_2.9.inr) reads with the header's size and spacing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "image/image.h"
#include "mesh/mesh_test_support.h"

namespace ssm {
namespace {

// A header padded to 256-byte blocks, then the raw values.
std::string inr(const std::string& keys, const std::string& data) {
  std::string header = "#INRIMAGE-4#{\n" + keys;
  const std::string end = "##}\n";
  const size_t padded = (header.size() + end.size() + 255) / 256 * 256;
  header.append(padded - header.size() - end.size(), '\n');
  return header + end + data;
}

template <typename T>
std::string raw(const std::vector<T>& values, bool big_endian = false) {
  std::string out;
  for (const T& v : values) {
    char bytes[sizeof(T)];
    std::memcpy(bytes, &v, sizeof(T));
    for (size_t i = 0; i < sizeof(T); ++i) out += bytes[big_endian ? sizeof(T) - 1 - i : i];
  }
  return out;
}

Status parse(const std::string& bytes, Image* image, std::string* message) {
  Diagnostics diag;
  const Status status = parse_inrimage(bytes, "test.inr", image, diag);
  *message = diag.message();
  return status;
}

TEST(Inrimage, ReadsEveryTypeInBothByteOrders) {
  Image image;
  std::string message;
  const std::vector<float> floats = {0.5f, -1.25f, 3e5f, 7.0f, 0.0f, -0.0f};
  ASSERT_EQ(parse(inr("XDIM=3\nYDIM=2\nZDIM=1\nTYPE=float\nPIXSIZE=32 bits\nCPU=decm\nVX=0.5\n"
                      "VY=2\nXO=-4\nZO=1.5\n",
                      raw(floats)),
                  &image, &message),
            Status::kOk)
      << message;
  EXPECT_EQ(image.dimension, 2);
  EXPECT_EQ(image.size[0], 3u);
  EXPECT_EQ(image.size[1], 2u);
  EXPECT_EQ(image.spacing[0], 0.5);
  EXPECT_EQ(image.spacing[1], 2.0);
  EXPECT_EQ(image.spacing[2], 1.0);
  EXPECT_EQ(image.origin[0], -4.0);
  EXPECT_EQ(image.origin[2], 1.5);
  EXPECT_EQ(image.values, floats);
  EXPECT_EQ(image.at(1, 1, 0, 0), 0.0f);

  const std::vector<int16_t> shorts = {-32768, 32767, 5, -5, 0, 1, 2, 3};
  ASSERT_EQ(parse(inr("XDIM=2\nYDIM=2\nZDIM=2\nTYPE=signed fixed\nPIXSIZE=16 bits\nCPU=sun\n",
                      raw(shorts, true)),
                  &image, &message),
            Status::kOk)
      << message;
  EXPECT_EQ(image.dimension, 3);
  EXPECT_EQ(image.stored_type, PixelType::kInt16);
  for (size_t i = 0; i < shorts.size(); ++i) EXPECT_EQ(image.values[i], shorts[i]);

  const std::vector<uint8_t> bytes = {0, 255, 17, 42};
  ASSERT_EQ(parse(inr("XDIM=2\nYDIM=1\nZDIM=1\nVDIM=2\nTYPE=unsigned fixed\nPIXSIZE=8 bits\n"
                      "SCALE=2**0\n#GEOMETRY=CARTESIAN\n",
                      raw(bytes)),
                  &image, &message),
            Status::kOk)
      << message;
  EXPECT_EQ(image.channels, 2);
  EXPECT_EQ(image.at(1, 0, 0, 1), 42.0f);

  const std::vector<double> doubles = {1.0 / 3.0, -2.5};
  ASSERT_EQ(parse(inr("XDIM=1\nYDIM=1\nZDIM=2\nTYPE=float\nPIXSIZE=64 bits\nCPU=sgi\n",
                      raw(doubles, true)),
                  &image, &message),
            Status::kOk)
      << message;
  EXPECT_EQ(image.values[0], static_cast<float>(1.0 / 3.0));
  EXPECT_EQ(image.values[1], -2.5f);
}

TEST(Inrimage, MalformedHeadersAreRefusedByName) {
  const std::string ok = "XDIM=2\nYDIM=1\nZDIM=1\nTYPE=unsigned fixed\nPIXSIZE=8 bits\n";
  const std::string two = std::string(2, '\x01');
  struct Case {
    std::string bytes;
    Status status;
    const char* fragment;
  };
  const Case cases[] = {
      {"P5\n2 2\n", Status::kMalformed, "not an Inrimage"},
      {"#INRIMAGE-4#{\nXDIM=2\n", Status::kMalformed, "no closing"},
      {"#INRIMAGE-4#{\n" + ok + "##}\n" + two, Status::kMalformed, "multiple of 256"},
      {inr("XDIM=0\nYDIM=1\nZDIM=1\nTYPE=float\nPIXSIZE=32 bits\n", ""), Status::kMalformed,
       "XDIM=0"},
      {inr("XDIM=abc\nYDIM=1\nZDIM=1\n", ""), Status::kMalformed, "XDIM=abc"},
      {inr("YDIM=1\nZDIM=1\nTYPE=float\nPIXSIZE=32 bits\n", ""), Status::kMalformed, "no XDIM"},
      {inr(ok + "VX=-1\n", two), Status::kMalformed, "spacing"},
      {inr(ok + "VY=nan\n", two), Status::kMalformed, "VY=nan"},
      {inr(ok + "garbage line\n", two), Status::kMalformed, "KEY=value"},
      {inr("XDIM=2\nYDIM=1\nZDIM=1\nTYPE=complex\nPIXSIZE=8 bits\n", two), Status::kUnsupported,
       "TYPE='complex'"},
      {inr("XDIM=2\nYDIM=1\nZDIM=1\nTYPE=float\nPIXSIZE=16 bits\n", two), Status::kUnsupported,
       "PIXSIZE=16"},
      {inr("XDIM=2\nYDIM=1\nZDIM=1\nTYPE=float\nPIXSIZE=32\n", two), Status::kMalformed, "N bits"},
      {inr(ok + "CPU=vax\n", two), Status::kUnsupported, "CPU=vax"},
      {inr(ok, std::string(3, '\x01')), Status::kMalformed, "3 data bytes"},
      {inr("XDIM=2147483647\nYDIM=2147483647\nZDIM=2147483647\nVDIM=1024\nTYPE=float\n"
           "PIXSIZE=64 bits\n",
           two),
       Status::kMalformed, "2 data bytes"},
      {inr("XDIM=1\nYDIM=1\nZDIM=1\nTYPE=float\nPIXSIZE=32 bits\n", raw(std::vector<float>{NAN})),
       Status::kNonFinite, "non-finite"},
  };
  for (const Case& c : cases) {
    Image image;
    image.dimension = 3;
    std::string message;
    EXPECT_EQ(parse(c.bytes, &image, &message), c.status) << message;
    EXPECT_NE(message.find(c.fragment), std::string::npos) << message;
    EXPECT_NE(message.find("test.inr"), std::string::npos) << message;
    EXPECT_EQ(image.dimension, 0) << "a failed read leaves the image cleared";
  }
}

// Every truncation and many random byte flips of a valid file: no crash, and a failure always
// comes with a message (the reader is run under the sanitizers in CI).
TEST(Inrimage, TruncatedAndCorruptedFilesFailCleanly) {
  std::vector<float> values(4 * 3 * 2);
  for (size_t i = 0; i < values.size(); ++i) values[i] = static_cast<float>(i) * 0.5f;
  const std::string valid =
      inr("XDIM=4\nYDIM=3\nZDIM=2\nTYPE=float\nPIXSIZE=32 bits\nVX=1.5\n", raw(values));
  for (size_t size = 0; size < valid.size(); ++size) {
    Image image;
    std::string message;
    EXPECT_NE(parse(valid.substr(0, size), &image, &message), Status::kOk) << size;
    EXPECT_FALSE(message.empty());
  }
  std::mt19937 random(5);
  for (int trial = 0; trial < 3000; ++trial) {
    std::string bytes = valid;
    const int flips = 1 + trial % 4;
    for (int k = 0; k < flips; ++k) {
      bytes[random() % 300] = static_cast<char>(random() % 256);
    }
    Image image;
    std::string message;
    if (parse(bytes, &image, &message) == Status::kOk) {
      EXPECT_EQ(image.values.size(), image.pixel_count() * static_cast<size_t>(image.channels));
    } else {
      EXPECT_FALSE(message.empty());
    }
  }
}

TEST(Inrimage, ReadsTheRealSkullCt) {
  const std::filesystem::path root =
      std::filesystem::path(SSM_BINARY_DIR) / "test_data" / "cgal-inr";
  const std::filesystem::path file = root / "data" / "images" / "skull_2.9.inr";
  if (!std::filesystem::exists(file)) {
    ASSERT_TRUE(std::filesystem::exists(test::kCgalDataTarball))
        << "install libcgal-demo (scripts/setup)";
    const std::string staging = root.string() + ".tmp." + std::to_string(::getpid());
    std::filesystem::create_directories(staging);
    const std::string command = std::string("tar -xzf ") + test::kCgalDataTarball + " -C '" +
                                staging + "' data/images/skull_2.9.inr";
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
    std::error_code ignored;
    std::filesystem::rename(staging, root, ignored);
    std::filesystem::remove_all(staging, ignored);
  }
  Image image;
  Diagnostics diag;
  ASSERT_EQ(read_inrimage(file.c_str(), &image, diag), Status::kOk) << diag.message();
  EXPECT_EQ(image.dimension, 3);
  for (int a = 0; a < 3; ++a) EXPECT_EQ(image.size[a], 64u);
  EXPECT_DOUBLE_EQ(image.spacing[0], 3.943050);
  EXPECT_DOUBLE_EQ(image.spacing[1], 3.943050);
  EXPECT_DOUBLE_EQ(image.spacing[2], 3.650790);
  EXPECT_EQ(image.stored_type, PixelType::kFloat32);
  size_t above = 0;
  for (const float v : image.values) above += v >= 2.9f ? 1 : 0;
  std::printf("skull_2.9.inr: %zu of %zu voxels at or above 2.9\n", above, image.values.size());
  EXPECT_GT(above, 1000u);
  EXPECT_LT(above, image.values.size() / 2);
  EXPECT_NE(read_inrimage("/nonexistent/x.inr", &image, diag), Status::kOk);
  EXPECT_NE(std::string(diag.message()).find("/nonexistent/x.inr"), std::string::npos);
}

}  // namespace
}  // namespace ssm
