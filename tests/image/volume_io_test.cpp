// The NIfTI-1 and NRRD readers and the NRRD / NIfTI-1 / MetaImage writers: round trips of
// rotated, anisotropic, multi-channel volumes through every writer and element type, world
// coordinates across formats (NIfTI's RAS turned into LPS), hand-made headers of the forms the
// writers never produce (quaternion, big-endian, scl_slope, detached NRRD, RAS space, ascii),
// truncations and byte flips that must fail with a message, and the real Colin27 MRI of
// mricron-data against an independent numpy decode.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "image/image.h"
#include "image/volume_io.h"
#include "mesh/mesh_test_support.h"

namespace ssm {
namespace {

// World position of voxel (i, j, k) in the Image convention.
void world(const Image& image, double i, double j, double k, double out[3]) {
  const double index[3] = {i, j, k};
  for (int c = 0; c < 3; ++c) {
    out[c] = image.origin[c];
    for (int a = 0; a < 3; ++a) out[c] += index[a] * image.spacing[a] * image.axis[a][c];
  }
}

// A 6 x 5 x 4 volume, rotated 30 degrees about z then 20 about x, anisotropic, off the origin.
Image rotated_volume(int channels, bool integers) {
  Image image;
  image.dimension = 3;
  image.size[0] = 6;
  image.size[1] = 5;
  image.size[2] = 4;
  image.spacing[0] = 0.7;
  image.spacing[1] = 1.3;
  image.spacing[2] = 2.5;
  image.origin[0] = -12.25;
  image.origin[1] = 40.5;
  image.origin[2] = 7.125;
  const double a = 30 * M_PI / 180, b = 20 * M_PI / 180;
  const double rz[3][3] = {
      {std::cos(a), std::sin(a), 0}, {-std::sin(a), std::cos(a), 0}, {0, 0, 1}};
  for (int axis = 0; axis < 3; ++axis) {
    const double v[3] = {rz[axis][0], rz[axis][1], rz[axis][2]};
    image.axis[axis][0] = v[0];
    image.axis[axis][1] = std::cos(b) * v[1] - std::sin(b) * v[2];
    image.axis[axis][2] = std::sin(b) * v[1] + std::cos(b) * v[2];
  }
  image.channels = channels;
  image.values.resize(image.pixel_count() * static_cast<size_t>(channels));
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0, 250);
  for (float& v : image.values) v = integers ? std::round(u(rng)) : u(rng) - 100.5f;
  return image;
}

void expect_same_volume(const Image& a, const Image& b, double geometry_tolerance) {
  ASSERT_EQ(b.dimension, 3);
  ASSERT_EQ(b.channels, a.channels);
  for (int i = 0; i < 3; ++i) ASSERT_EQ(b.size[i], a.size[i]);
  ASSERT_EQ(b.values.size(), a.values.size());
  for (size_t i = 0; i < a.values.size(); ++i) ASSERT_EQ(b.values[i], a.values[i]) << i;
  // The corners land on the same world points.
  for (int corner = 0; corner < 8; ++corner) {
    const double i = (corner & 1) ? a.size[0] - 1 : 0, j = (corner & 2) ? a.size[1] - 1 : 0,
                 k = (corner & 4) ? a.size[2] - 1 : 0;
    double pa[3], pb[3];
    world(a, i, j, k, pa);
    world(b, i, j, k, pb);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(pb[c], pa[c], geometry_tolerance) << corner;
  }
}

TEST(VolumeIo, RoundTripsThroughEveryWriterAndType) {
  const std::string dir = test::scratch_dir("volume_io_round_trip");
  struct Case {
    const char* name;
    bool compress;
    double tolerance;  // NIfTI stores its transform as float32
  };
  const Case cases[] = {{"v.nrrd", false, 1e-12}, {"vz.nrrd", true, 1e-12},
                        {"v.nii", false, 1e-4},   {"v.nii.gz", false, 1e-4},
                        {"v.mha", false, 1e-12},  {"vz.mha", true, 1e-12}};
  const PixelType types[] = {PixelType::kUInt8, PixelType::kInt16, PixelType::kUInt16,
                             PixelType::kFloat32};
  for (const Case& c : cases) {
    for (const PixelType type : types) {
      for (const int channels : {1, 3}) {
        SCOPED_TRACE(std::string(c.name) + " " + metaimage_type_name(type) + " channels " +
                     std::to_string(channels));
        const Image image = rotated_volume(channels, type != PixelType::kFloat32);
        const std::string path = dir + "/" + c.name;
        Diagnostics diag;
        VolumeWriteOptions options;
        options.type = type;
        options.compress = c.compress;
        ASSERT_EQ(write_volume(path.c_str(), image, diag, options), Status::kOk) << diag.message();
        Image back;
        ASSERT_EQ(read_volume(path.c_str(), &back, diag), Status::kOk) << diag.message();
        EXPECT_EQ(back.stored_type, type);
        expect_same_volume(image, back, c.tolerance);
        for (int a = 0; a < 3; ++a) EXPECT_NEAR(back.spacing[a], image.spacing[a], 1e-5);
      }
    }
  }
  // No temporary file is left beside the outputs.
  for (const std::string& name : test::list_dir(dir))
    EXPECT_EQ(name.find(".tmp."), std::string::npos);
}

TEST(VolumeIo, WriterRefusesValuesOutsideTheTypeNamingTheVoxel) {
  Image image = rotated_volume(1, true);
  image.values[17] = 300;
  const std::string path = test::scratch_dir("volume_io_range") + "/label.nrrd";
  Diagnostics diag;
  VolumeWriteOptions options;
  options.type = PixelType::kUInt8;
  EXPECT_EQ(write_nrrd(path.c_str(), image, diag, options), Status::kInvalidArgument);
  EXPECT_NE(std::string(diag.message()).find("value 17 is 300"), std::string::npos)
      << diag.message();
  EXPECT_FALSE(std::filesystem::exists(path));
  image.values[17] = NAN;
  options.type = PixelType::kFloat32;
  EXPECT_EQ(write_nifti(path.c_str(), image, diag, options), Status::kNonFinite);
  Image flat = rotated_volume(1, true);
  flat.dimension = 2;
  EXPECT_EQ(write_metaimage(path.c_str(), flat, diag), Status::kInvalidArgument);
}

// NIfTI header bytes built here field by field (the layout of nifti1.h).
std::string nifti_header(const int16_t dims[8], int16_t datatype, int16_t bitpix,
                         const float pixdim[8], bool big_endian) {
  std::string h(352, '\0');
  auto put = [&](size_t offset, const void* value, size_t size) {
    for (size_t i = 0; i < size; ++i) {
      h[offset + i] = static_cast<const char*>(value)[big_endian ? size - 1 - i : i];
    }
  };
  const int32_t sizeof_hdr = 348;
  put(0, &sizeof_hdr, 4);
  for (int i = 0; i < 8; ++i) put(40 + 2 * static_cast<size_t>(i), &dims[i], 2);
  put(70, &datatype, 2);
  put(72, &bitpix, 2);
  for (int i = 0; i < 8; ++i) put(76 + 4 * static_cast<size_t>(i), &pixdim[i], 4);
  const float vox_offset = 352;
  put(108, &vox_offset, 4);
  std::memcpy(h.data() + 344, "n+1\0", 4);
  return h;
}

TEST(VolumeIo, NiftiQuaternionBigEndianAndSlope) {
  // 90 degrees about z: quaternion (a, b, c, d) = (cos 45, 0, 0, sin 45); qfac -1 flips k.
  const int16_t dims[8] = {3, 2, 3, 2, 1, 1, 1, 1};
  const float pixdim[8] = {-1, 2, 3, 4, 0, 0, 0, 0};
  for (const bool big : {false, true}) {
    SCOPED_TRACE(big ? "big-endian" : "little-endian");
    std::string bytes = nifti_header(dims, 4, 16, pixdim, big);
    auto put = [&](size_t offset, const void* value, size_t size) {
      for (size_t i = 0; i < size; ++i) {
        bytes[offset + i] = static_cast<const char*>(value)[big ? size - 1 - i : i];
      }
    };
    const int16_t qform = 1;
    put(252, &qform, 2);
    const float d = static_cast<float>(std::sin(M_PI / 4)), zero = 0, qx = 10, qy = -20, qz = 5;
    put(256, &zero, 4);
    put(260, &zero, 4);
    put(264, &d, 4);
    put(268, &qx, 4);
    put(272, &qy, 4);
    put(276, &qz, 4);
    const float slope = 0.5f, intercept = -3;
    put(112, &slope, 4);
    put(116, &intercept, 4);
    for (int16_t v = 0; v < 12; ++v) {
      const int16_t stored = static_cast<int16_t>(v * 10 - 40);
      char raw[2];
      std::memcpy(raw, &stored, 2);
      if (big) std::swap(raw[0], raw[1]);
      bytes.append(raw, 2);
    }
    Image image;
    Diagnostics diag;
    ASSERT_EQ(parse_nifti(bytes, "q.nii", &image, diag), Status::kOk) << diag.message();
    EXPECT_EQ(image.stored_type, PixelType::kInt16);
    for (int v = 0; v < 12; ++v) EXPECT_FLOAT_EQ(image.values[v], (v * 10 - 40) * 0.5f - 3);
    // RAS: i -> (0, 2, 0), j -> (-3, 0, 0), k -> (0, 0, -4) (qfac); LPS negates x and y.
    double p[3];
    world(image, 1, 1, 1, p);
    EXPECT_NEAR(p[0], -(10 - 3), 1e-5);
    EXPECT_NEAR(p[1], -(-20 + 2), 1e-5);
    EXPECT_NEAR(p[2], 5 - 4, 1e-5);
    EXPECT_NEAR(image.spacing[0], 2, 1e-6);
    EXPECT_NEAR(image.spacing[2], 4, 1e-6);
  }
}

TEST(VolumeIo, NrrdDetachedRasAsciiAndChannels) {
  const std::string dir = test::scratch_dir("volume_io_nrrd");
  // Detached big-endian int16 data in RAS space: x and y of directions and origin flip.
  {
    std::ofstream(dir + "/d.raw", std::ios::binary).write("\x00\x01\xff\xfe\x7f\xff\x80\x00", 8);
    std::ofstream(dir + "/d.nhdr")
        << "NRRD0004\n# comment\ntype: short\ndimension: 3\nspace: right-anterior-superior\n"
           "sizes: 2 2 1\nspace directions: (0, 2, 0) (-1.5,0,0) (0,0,3)\n"
           "space origin: (1,2,3)\nkinds: domain domain domain\nendian: big\nencoding: raw\n"
           "my key:=my value\ndata file: d.raw\n";
    Image image;
    Diagnostics diag;
    ASSERT_EQ(read_volume((dir + "/d.nhdr").c_str(), &image, diag), Status::kOk) << diag.message();
    const float expected[4] = {1, -2, 32767, -32768};
    for (int i = 0; i < 4; ++i) EXPECT_EQ(image.values[i], expected[i]);
    double p[3];
    world(image, 1, 1, 0, p);
    EXPECT_DOUBLE_EQ(p[0], -(1 - 1.5));
    EXPECT_DOUBLE_EQ(p[1], -(2 + 2));
    EXPECT_DOUBLE_EQ(p[2], 3);
    EXPECT_DOUBLE_EQ(image.spacing[0], 2);
    EXPECT_DOUBLE_EQ(image.spacing[1], 1.5);
  }
  // Attached ascii floats with spacings only, and a 4-D vector image (channels first).
  {
    Image image;
    Diagnostics diag;
    const std::string text =
        "NRRD0001\ntype: float\ndimension: 2\nsizes: 3 2\nspacings: 0.5 2\nencoding: ascii\n\n"
        "1 2.5 -3\n4e2 5 6\n";
    ASSERT_EQ(parse_nrrd(text, "a.nrrd", "", &image, diag), Status::kOk) << diag.message();
    EXPECT_EQ(image.dimension, 2);
    EXPECT_EQ(image.values[3], 400.0f);
    EXPECT_DOUBLE_EQ(image.spacing[0], 0.5);
    EXPECT_DOUBLE_EQ(image.spacing[1], 2);
    const std::string vector =
        "NRRD0005\ntype: uint8\ndimension: 4\nspace: left-posterior-superior\nsizes: 2 2 1 1\n"
        "space directions: none (1,0,0) (0,1,0) (0,0,1)\nencoding: raw\n\n" +
        std::string("\x01\x02\x03\x04", 4);
    ASSERT_EQ(parse_nrrd(vector, "v.nrrd", "", &image, diag), Status::kOk) << diag.message();
    EXPECT_EQ(image.channels, 2);
    EXPECT_EQ(image.size[0], 2u);
    EXPECT_EQ(image.at(1, 0, 0, 0), 3.0f);
  }
}

TEST(VolumeIo, TruncationsAndByteFlipsFailWithAMessage) {
  const std::string dir = test::scratch_dir("volume_io_damage");
  const Image image = rotated_volume(1, true);
  for (const char* name : {"d.nii", "d.nrrd", "dz.nrrd", "d.nii.gz"}) {
    SCOPED_TRACE(name);
    const std::string path = dir + "/" + name;
    Diagnostics diag;
    VolumeWriteOptions options;
    options.type = PixelType::kInt16;
    options.compress = std::string(name) == "dz.nrrd";
    ASSERT_EQ(write_volume(path.c_str(), image, diag, options), Status::kOk);
    const std::string bytes = test::read_bytes(path);
    const bool nifti = std::string(name).find(".nii") != std::string::npos;
    auto parse = [&](const std::string& data, Image* out) {
      return nifti ? parse_nifti(data, name, out, diag) : parse_nrrd(data, name, "", out, diag);
    };
    for (size_t cut = 0; cut < bytes.size(); cut += 7) {
      Image out;
      EXPECT_NE(parse(bytes.substr(0, cut), &out), Status::kOk) << cut;
      EXPECT_NE(std::string(diag.message()).find(name), std::string::npos);
      EXPECT_TRUE(out.values.empty());
    }
    std::mt19937 rng(3);
    for (int trial = 0; trial < 300; ++trial) {
      std::string damaged = bytes;
      damaged[rng() % damaged.size()] = static_cast<char>(rng());
      Image out;
      if (parse(damaged, &out) == Status::kOk) {
        EXPECT_EQ(out.values.size(), out.pixel_count() * static_cast<size_t>(out.channels));
      } else {
        EXPECT_GT(std::strlen(diag.message()), 0u);
      }
    }
  }
}

constexpr const char* kColin27 = "/usr/share/mricron/templates/ch2.nii.gz";

TEST(VolumeIo, ReadsTheRealColin27MriAsNumpyDecodesIt) {
  ASSERT_TRUE(std::filesystem::exists(kColin27))
      << kColin27 << " is missing: install the Debian package mricron-data (scripts/setup)";
  Image image;
  Diagnostics diag;
  ASSERT_EQ(read_volume(kColin27, &image, diag), Status::kOk) << diag.message();
  // The header (also printed by the decode below): 181 x 217 x 181 voxels of 1 mm, uint8,
  // sform (MNI) with origin (-90, -125, -71) RAS.
  EXPECT_EQ(image.size[0], 181u);
  EXPECT_EQ(image.size[1], 217u);
  EXPECT_EQ(image.size[2], 181u);
  for (int a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(image.spacing[a], 1.0);
  EXPECT_EQ(image.stored_type, PixelType::kUInt8);
  EXPECT_DOUBLE_EQ(image.origin[0], 90);
  EXPECT_DOUBLE_EQ(image.origin[1], 125);
  EXPECT_DOUBLE_EQ(image.origin[2], -71);

  const std::string command = std::string(SSM_PYTHON) + " " +
                              test::source_path("tests/image/nifti_reference_decode.py") + " " +
                              kColin27;
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  char buffer[4096];
  while (size_t n = std::fread(buffer, 1, sizeof(buffer), pipe)) output.append(buffer, n);
  ASSERT_EQ(pclose(pipe), 0) << command << "\n" << output;
  std::istringstream lines(output);
  std::string key;
  double sum = 0, maximum = 0;
  size_t nonzero = 0;
  for (const float v : image.values) {
    sum += v;
    nonzero += v != 0 ? 1 : 0;
    maximum = std::max(maximum, static_cast<double>(v));
  }
  int voxels = 0;
  while (lines >> key) {
    if (key == "dims") {
      size_t x, y, z;
      lines >> x >> y >> z;
      EXPECT_EQ(x, image.size[0]);
      EXPECT_EQ(y, image.size[1]);
      EXPECT_EQ(z, image.size[2]);
    } else if (key == "pixdim") {
      double x, y, z;
      lines >> x >> y >> z;
      EXPECT_DOUBLE_EQ(x, image.spacing[0]);
    } else if (key == "sum") {
      double expected;
      lines >> expected;
      EXPECT_DOUBLE_EQ(sum, expected);
    } else if (key == "nonzero") {
      size_t expected;
      lines >> expected;
      EXPECT_EQ(nonzero, expected);
    } else if (key == "max") {
      double expected;
      lines >> expected;
      EXPECT_DOUBLE_EQ(maximum, expected);
    } else if (key == "voxel") {
      size_t i, j, k;
      double value, x, y, z;
      lines >> i >> j >> k >> value >> x >> y >> z;
      EXPECT_EQ(image.at(i, j, k, 0), value) << i << " " << j << " " << k;
      double p[3];
      world(image, static_cast<double>(i), static_cast<double>(j), static_cast<double>(k), p);
      EXPECT_NEAR(p[0], x, 1e-9);
      EXPECT_NEAR(p[1], y, 1e-9);
      EXPECT_NEAR(p[2], z, 1e-9);
      ++voxels;
    }
  }
  EXPECT_EQ(voxels, 4) << output;
  EXPECT_GT(nonzero, image.values.size() / 4);  // a head fills a good part of the box
}

}  // namespace
}  // namespace ssm
