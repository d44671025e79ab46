// 16-bit grayscale PNG round trips; RGB pictures; bad files refused by name.
#include "image/png_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "core/file_io.h"

namespace ssm {
namespace {

std::string temp_path(const char* name) {
  return std::string(::testing::TempDir()) + "/" + std::to_string(::getpid()) + "_" + name;
}

TEST(Png, Gray16RoundTripIsExact) {
  std::mt19937 rng(21);
  const uint32_t w = 37, h = 23;
  std::vector<uint16_t> values(w * h);
  for (uint16_t& v : values) v = static_cast<uint16_t>(rng());
  values[0] = 0;
  values[1] = 65535;
  values[2] = 256;
  const std::string path = temp_path("gray16.png");
  Diagnostics diag;
  ASSERT_EQ(write_png_gray16(path.c_str(), values.data(), w, h, diag), Status::kOk)
      << diag.message();
  GrayImage16 back;
  ASSERT_EQ(read_png_gray16(path.c_str(), &back, diag), Status::kOk) << diag.message();
  EXPECT_EQ(back.width, w);
  EXPECT_EQ(back.height, h);
  EXPECT_EQ(back.values, values);
  std::remove(path.c_str());
}

TEST(Png, ColourPicturesAreWrittenAndRefusedAsGrayInput) {
  const uint32_t w = 4, h = 3;
  std::vector<uint8_t> rgb(w * h * 3, 200);
  const std::string path = temp_path("rgb.png");
  Diagnostics diag;
  ASSERT_EQ(write_png_rgb8(path.c_str(), rgb.data(), w, h, diag), Status::kOk) << diag.message();
  GrayImage16 back;
  EXPECT_EQ(read_png_gray16(path.c_str(), &back, diag), Status::kUnsupported);
  EXPECT_NE(std::string(diag.message()).find("a colour image"), std::string::npos)
      << diag.message();
  std::remove(path.c_str());
}

TEST(Png, BrokenFilesAreRefusedByName) {
  const std::string path = temp_path("broken.png");
  Diagnostics diag;
  // Not a PNG at all.
  ASSERT_EQ(write_file_atomically(path.c_str(), "P5 not a png", diag), Status::kOk);
  GrayImage16 back;
  EXPECT_EQ(read_png_gray16(path.c_str(), &back, diag), Status::kMalformed);
  EXPECT_NE(std::string(diag.message()).find("no PNG signature"), std::string::npos);
  // A real one cut short.
  std::vector<uint16_t> values(64 * 64, 1234);
  ASSERT_EQ(write_png_gray16(path.c_str(), values.data(), 64, 64, diag), Status::kOk);
  std::string bytes;
  ASSERT_EQ(read_whole_file(path.c_str(), &bytes, diag), Status::kOk);
  ASSERT_EQ(write_file_atomically(path.c_str(), bytes.substr(0, bytes.size() / 2), diag),
            Status::kOk);
  EXPECT_EQ(read_png_gray16(path.c_str(), &back, diag), Status::kMalformed);
  EXPECT_NE(std::string(diag.message()).find(path), std::string::npos) << diag.message();
  EXPECT_EQ(back.width, 0u);
  // Missing file; empty image.
  EXPECT_EQ(read_png_gray16((path + ".missing").c_str(), &back, diag), Status::kIo);
  EXPECT_EQ(write_png_gray16(path.c_str(), values.data(), 0, 5, diag), Status::kInvalidArgument);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace ssm
