// MetaImage reading (src/image/image.h). Oracles: the formula of tests/data/images/make_images.py
// (pixel = x + 10 y + 100 z + offset + 1000 c, written with Python's struct and zlib), and values
// of the cuMIP newborn-vault maps computed by an independent Python decoder (quoted below).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iterator>
#include <map>
#include <string>

#include "image/image.h"
#include "mesh/mesh_test_support.h"

namespace ssm {
namespace {

std::string data(const std::string& relative) {
  return test::source_path("tests/data/" + relative);
}

float pattern(size_t x, size_t y, size_t z, int c, float offset) {
  return static_cast<float>(x + 10 * y + 100 * z) + offset + 1000.0f * static_cast<float>(c);
}

TEST(MetaImage, EveryElementTypeReadsTheSamePattern) {
  const struct {
    const char* file;
    PixelType type;
    float offset;
  } kFiles[] = {{"type_met_char.mha", PixelType::kInt8, -50},
                {"type_met_uchar.mha", PixelType::kUInt8, 5},
                {"type_met_short.mha", PixelType::kInt16, -50},
                {"type_met_ushort.mha", PixelType::kUInt16, 5},
                {"type_met_int.mha", PixelType::kInt32, -50},
                {"type_met_uint.mha", PixelType::kUInt32, 5},
                {"type_met_float.mha", PixelType::kFloat32, -50},
                {"type_met_double.mha", PixelType::kFloat64, -50}};
  for (const auto& f : kFiles) {
    SCOPED_TRACE(f.file);
    Image image;
    Diagnostics diag;
    ASSERT_EQ(read_metaimage(data(std::string("images/") + f.file).c_str(), &image, diag),
              Status::kOk)
        << diag.message();
    EXPECT_EQ(image.dimension, 2);
    EXPECT_EQ(image.size[0], 3u);
    EXPECT_EQ(image.size[1], 2u);
    EXPECT_EQ(image.size[2], 1u);
    EXPECT_EQ(image.stored_type, f.type);
    ASSERT_EQ(image.values.size(), 6u);
    for (size_t y = 0; y < 2; ++y) {
      for (size_t x = 0; x < 3; ++x) EXPECT_EQ(image.at(x, y, 0, 0), pattern(x, y, 0, 0, f.offset));
    }
  }
}

TEST(MetaImage, ThreeDimensionalBigEndianCompressedWithGeometry) {
  Image image;
  Diagnostics diag;
  ImageReadReport report;
  ASSERT_EQ(read_metaimage(data("images/ct_short_msb_zlib.mha").c_str(), &image, diag, {}, &report),
            Status::kOk)
      << diag.message();
  EXPECT_TRUE(report.compressed);
  EXPECT_TRUE(report.big_endian);
  EXPECT_EQ(report.ignored_keys, 2u);  // CenterOfRotation, AnatomicalOrientation
  EXPECT_EQ(image.dimension, 3);
  EXPECT_EQ(image.size[0], 4u);
  EXPECT_EQ(image.size[1], 3u);
  EXPECT_EQ(image.size[2], 2u);
  EXPECT_EQ(image.spacing[0], 0.5);
  EXPECT_EQ(image.spacing[1], 0.75);
  EXPECT_EQ(image.spacing[2], 2.0);
  EXPECT_EQ(image.origin[0], 10.0);
  EXPECT_EQ(image.origin[1], 20.0);
  EXPECT_EQ(image.origin[2], 30.0);
  // TransformMatrix = 0 1 0 -1 0 0 0 0 1: the first axis points along +y, the second along -x.
  EXPECT_EQ(image.axis[0][0], 0.0);
  EXPECT_EQ(image.axis[0][1], 1.0);
  EXPECT_EQ(image.axis[1][0], -1.0);
  EXPECT_EQ(image.axis[2][2], 1.0);
  for (size_t z = 0; z < 2; ++z) {
    for (size_t y = 0; y < 3; ++y) {
      for (size_t x = 0; x < 4; ++x) EXPECT_EQ(image.at(x, y, z, 0), pattern(x, y, z, 0, -50));
    }
  }
}

TEST(MetaImage, ChannelsAndSeparateDataFile) {
  Image image;
  Diagnostics diag;
  ASSERT_EQ(read_metaimage(data("images/two_channels_double.mha").c_str(), &image, diag),
            Status::kOk)
      << diag.message();
  EXPECT_EQ(image.channels, 2);
  for (int c = 0; c < 2; ++c) EXPECT_EQ(image.at(2, 1, 0, c), pattern(2, 1, 0, c, -50));
  ImageReadReport report;
  ASSERT_EQ(read_metaimage(data("images/labels.mhd").c_str(), &image, diag, {}, &report),
            Status::kOk)
      << diag.message();
  EXPECT_TRUE(report.separate_data_file);
  EXPECT_EQ(image.size[2], 2u);
  EXPECT_EQ(image.spacing[2], 2.5);
  EXPECT_EQ(image.at(2, 1, 1, 0), pattern(2, 1, 1, 0, 5));
}

// Python (struct, little-endian) on the cuMIP maps: the mask has 88,284 ones and 161,716 zeros;
// the shape image's channels at pixel (250, 250) are 0x1.89e9e2p+0, -0x1.c0ad3p+2,
// 0x1.4afddep+5 and at (300, 350) 20.494510650634766, 33.000667572021484, 8.45054817199707;
// the shape image is zero wherever the mask is 0; the label histogram is below.
TEST(MetaImage, NewbornVaultMapsMatchAnIndependentDecode) {
  Image shape, mask, labels;
  Diagnostics diag;
  const std::string dir = "infant-newborn-vault/";
  ASSERT_EQ(read_metaimage(data(dir + "InitialShapeImage.mha").c_str(), &shape, diag), Status::kOk)
      << diag.message();
  ASSERT_EQ(read_metaimage(data(dir + "SphericalMaskImage.mha").c_str(), &mask, diag), Status::kOk)
      << diag.message();
  ASSERT_EQ(read_metaimage(data(dir + "averageBoneSegmentationSphericalImage.mha").c_str(), &labels,
                           diag),
            Status::kOk)
      << diag.message();
  for (const Image* image : {&shape, &mask, &labels}) {
    EXPECT_EQ(image->dimension, 2);
    EXPECT_EQ(image->size[0], 500u);
    EXPECT_EQ(image->size[1], 500u);
    EXPECT_EQ(image->spacing[0], 0.0040080160320641279);
    EXPECT_EQ(image->origin[0], -1.0);
    EXPECT_EQ(image->origin[1], -1.0);
  }
  EXPECT_EQ(shape.channels, 3);
  EXPECT_EQ(shape.stored_type, PixelType::kFloat32);
  EXPECT_EQ(mask.stored_type, PixelType::kInt8);
  EXPECT_EQ(labels.stored_type, PixelType::kFloat32);
  EXPECT_EQ(shape.at(250, 250, 0, 0), 0x1.89e9e2p+0f);
  EXPECT_EQ(shape.at(250, 250, 0, 1), -0x1.c0ad3p+2f);
  EXPECT_EQ(shape.at(250, 250, 0, 2), 0x1.4afddep+5f);
  EXPECT_EQ(shape.at(300, 350, 0, 0), 20.494510650634766f);
  EXPECT_EQ(shape.at(300, 350, 0, 1), 33.000667572021484f);
  EXPECT_EQ(shape.at(300, 350, 0, 2), 8.45054817199707f);
  size_t ones = 0, zeros = 0, nonzero_outside = 0;
  std::map<float, size_t> histogram;
  for (size_t y = 0; y < 500; ++y) {
    for (size_t x = 0; x < 500; ++x) {
      const float m = mask.at(x, y, 0, 0);
      ones += m == 1.0f;
      zeros += m == 0.0f;
      if (m == 0.0f) {
        for (int c = 0; c < 3; ++c) nonzero_outside += shape.at(x, y, 0, c) != 0.0f;
      }
      ++histogram[labels.at(x, y, 0, 0)];
    }
  }
  EXPECT_EQ(ones, 88284u);
  EXPECT_EQ(zeros, 161716u);
  EXPECT_EQ(nonzero_outside, 0u);
  const std::map<float, size_t> expected = {{-1.0f, 61952}, {0.0f, 58},    {1.0f, 21681},
                                            {2.0f, 21817},  {3.0f, 22370}, {4.0f, 22418},
                                            {5.0f, 18604},  {6.0f, 37147}, {7.0f, 43953}};
  EXPECT_EQ(histogram, expected);
}

TEST(MetaImage, MalformedFilesAreRefusedByName) {
  const struct {
    const char* file;
    Status status;
    const char* keyword;
  } kCorpus[] = {
      {"truncated.mha", Status::kMalformed, "need 24 bytes of pixel data but 19 follow"},
      {"trailing_bytes.mha", Status::kMalformed, "3 bytes after the 24 bytes of pixel data"},
      {"huge_dims.mha", Status::kMalformed, "too many pixels"},
      {"huge_dims_zlib.mha", Status::kMalformed,
       "need 10000000000 bytes, more than 12 compressed bytes"},
      {"bad_zlib.mha", Status::kMalformed, "pixel data: corrupt zlib data"},
      {"short_zlib.mha", Status::kMalformed, "zlib data inflates to 20 bytes, not the 24"},
      {"nan.mha", Status::kNonFinite, "pixel (0, 1, 0) channel 0 is nan"},
      {"met_long.mha", Status::kUnsupported, "'ElementType = MET_LONG': element type not read"},
      {"ascii_data.mha", Status::kUnsupported, "ascii pixel data is not read"},
      {"four_dims.mha", Status::kUnsupported, "only 2-D and 3-D images are read"},
      {"list_files.mhd", Status::kUnsupported, "ElementDataFile = LIST: only LOCAL"},
      {"missing_raw.mhd", Status::kIo, "missing.raw"},
      {"no_data_file.mha", Status::kMalformed, "no ElementDataFile line"},
      {"not_metaimage.mha", Status::kMalformed, "not a MetaImage header"},
      {"dims_mismatch.mha", Status::kMalformed, "too many numbers for NDims"},
      {"object_mesh.mha", Status::kUnsupported, "only ObjectType = Image is read"},
      {"empty.mha", Status::kMalformed, "empty"},
      {"huge_compressed_size.mha", Status::kMalformed, "not a byte count"},
  };
  for (const auto& e : kCorpus) {
    SCOPED_TRACE(e.file);
    Image image;
    Diagnostics diag;
    const std::string path = data(std::string("images/malformed/") + e.file);
    EXPECT_EQ(read_metaimage(path.c_str(), &image, diag), e.status)
        << status_name(diag.code()) << ": " << diag.message();
    const std::string message = diag.message();
    EXPECT_NE(message.find(e.file), std::string::npos) << message;
    EXPECT_NE(message.find(e.keyword), std::string::npos)
        << "expected '" << e.keyword << "' in: " << message;
    EXPECT_TRUE(image.values.empty());
  }
  EXPECT_EQ(test::list_dir(data("images/malformed")).size(), std::size(kCorpus));
  ImageReadOptions lenient;
  lenient.allow_non_finite = true;
  Image image;
  Diagnostics diag;
  ASSERT_EQ(read_metaimage(data("images/malformed/nan.mha").c_str(), &image, diag, lenient),
            Status::kOk);
  EXPECT_TRUE(std::isnan(image.at(0, 1, 0, 0)));
}

}  // namespace
}  // namespace ssm
