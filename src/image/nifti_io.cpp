// NIfTI-1 reader and writer (volume_io.h has the format as read and written). The header is a
// fixed 348-byte C struct, read field by field at its offsets in either byte order.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "core/file_io.h"
#include "core/result.h"
#include "image/volume_codec.h"
#include "image/volume_io.h"

namespace ssm {
namespace {

constexpr size_t kHeaderBytes = 348;
constexpr size_t kMaxVolumeBytes = size_t{1} << 32;  // 4 GiB inflated

struct Field {
  const uint8_t* base;
  bool swap;
  template <typename T>
  T at(size_t offset) const {
    uint8_t bytes[sizeof(T)];
    for (size_t i = 0; i < sizeof(T); ++i)
      bytes[i] = swap ? base[offset + sizeof(T) - 1 - i] : base[offset + i];
    T value;
    std::memcpy(&value, bytes, sizeof(T));
    return value;
  }
};

struct NiftiType {
  int16_t code;
  PixelType type;
  const char* name;
};
constexpr NiftiType kNiftiTypes[] = {
    {2, PixelType::kUInt8, "UINT8"},      {4, PixelType::kInt16, "INT16"},
    {8, PixelType::kInt32, "INT32"},      {16, PixelType::kFloat32, "FLOAT32"},
    {64, PixelType::kFloat64, "FLOAT64"}, {256, PixelType::kInt8, "INT8"},
    {512, PixelType::kUInt16, "UINT16"},  {768, PixelType::kUInt32, "UINT32"},
};

// Column a of the 3x3 linear part `m` (row-major) is spacing[a] * axis[a].
Status set_geometry(const double m[3][3], const double offset[3], const char* name,
                    const char* source, Image* image, Diagnostics& diag) {
  for (int a = 0; a < 3; ++a) {
    const double length = std::sqrt(m[0][a] * m[0][a] + m[1][a] * m[1][a] + m[2][a] * m[2][a]);
    if (!std::isfinite(length) || !(length > 0)) {
      return diag.fail(Status::kMalformed, "%s: the %s gives image axis %d length %g", name, source,
                       a, length);
    }
    image->spacing[a] = length;
    // RAS (NIfTI) -> LPS (Image): negate x and y.
    image->axis[a][0] = -m[0][a] / length;
    image->axis[a][1] = -m[1][a] / length;
    image->axis[a][2] = m[2][a] / length;
  }
  const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                     m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                     m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  if (!std::isfinite(det) ||
      std::fabs(det) < 1e-12 * image->spacing[0] * image->spacing[1] * image->spacing[2]) {
    return diag.fail(Status::kMalformed, "%s: the %s is singular (determinant %g)", name, source,
                     det);
  }
  for (int r = 0; r < 3; ++r) {
    if (!std::isfinite(offset[r])) {
      return diag.fail(Status::kMalformed, "%s: the %s has a non-finite offset", name, source);
    }
  }
  image->origin[0] = -offset[0];
  image->origin[1] = -offset[1];
  image->origin[2] = offset[2];
  return Status::kOk;
}

}  // namespace

Status parse_nifti(std::string_view bytes, const char* name, Image* out, Diagnostics& diag,
                   const ImageReadOptions& options) {
  out->clear();
  std::string inflated;
  if (is_gzip(bytes)) {
    SSM_TRY(gunzip(bytes, name, kMaxVolumeBytes, &inflated, diag));
    bytes = inflated;
  }
  if (bytes.size() < kHeaderBytes) {
    return diag.fail(Status::kMalformed, "%s: %zu bytes, shorter than the 348-byte NIfTI-1 header",
                     name, bytes.size());
  }
  Field f{reinterpret_cast<const uint8_t*>(bytes.data()), false};
  if (f.at<int32_t>(0) != 348) {
    f.swap = true;
    if (f.at<int32_t>(0) != 348) {
      return diag.fail(Status::kMalformed,
                       "%s: sizeof_hdr is not 348 in either byte order (not a NIfTI-1 file; "
                       "NIfTI-2 is not read)",
                       name);
    }
  }
  const std::string_view magic = bytes.substr(344, 4);
  if (magic == std::string_view("ni1\0", 4)) {
    return diag.fail(Status::kUnsupported,
                     "%s: magic 'ni1' is the two-file .hdr/.img form (read: the single-file "
                     "'n+1' .nii)",
                     name);
  }
  if (magic != std::string_view("n+1\0", 4)) {
    return diag.fail(Status::kMalformed, "%s: magic is not 'n+1' (not a NIfTI-1 file)", name);
  }
  int16_t dim[8];
  for (int i = 0; i < 8; ++i) dim[i] = f.at<int16_t>(40 + 2 * static_cast<size_t>(i));
  if (dim[0] < 2 || dim[0] > 5) {
    return diag.fail(Status::kUnsupported, "%s: dim[0] = %d (read: 2 to 5 dimensions)", name,
                     dim[0]);
  }
  uint64_t size[5] = {1, 1, 1, 1, 1};
  for (int i = 1; i <= dim[0]; ++i) {
    if (dim[i] < 1) {
      return diag.fail(Status::kMalformed, "%s: dim[%d] = %d (must be >= 1)", name, i, dim[i]);
    }
    size[i - 1] = static_cast<uint64_t>(dim[i]);
  }
  if (size[3] != 1) {
    return diag.fail(Status::kUnsupported, "%s: dim[4] = %llu time points (read: one volume)", name,
                     static_cast<unsigned long long>(size[3]));
  }
  if (size[4] > 1024) {
    return diag.fail(Status::kUnsupported, "%s: dim[5] = %llu channels (at most 1024)", name,
                     static_cast<unsigned long long>(size[4]));
  }
  const int16_t datatype = f.at<int16_t>(70);
  const int16_t bitpix = f.at<int16_t>(72);
  const NiftiType* type = nullptr;
  for (const NiftiType& t : kNiftiTypes) {
    if (t.code == datatype) type = &t;
  }
  if (type == nullptr) {
    return diag.fail(Status::kUnsupported,
                     "%s: datatype %d (read: UINT8 2, INT16 4, INT32 8, FLOAT32 16, FLOAT64 64, "
                     "INT8 256, UINT16 512, UINT32 768)",
                     name, datatype);
  }
  const size_t element = pixel_type_bytes(type->type);
  if (static_cast<size_t>(bitpix) != 8 * element) {
    return diag.fail(Status::kMalformed, "%s: bitpix %d disagrees with datatype %s (%zu bits)",
                     name, bitpix, type->name, 8 * element);
  }
  float pixdim[8];
  for (int i = 0; i < 8; ++i) pixdim[i] = f.at<float>(76 + 4 * static_cast<size_t>(i));
  const float vox_offset = f.at<float>(108);
  const float slope = f.at<float>(112), intercept = f.at<float>(116);
  const int units = bytes[123] & 0x07;
  const double unit_scale = units == 1 ? 1000.0 : units == 3 ? 0.001 : 1.0;
  const int16_t qform_code = f.at<int16_t>(252), sform_code = f.at<int16_t>(254);

  if (!std::isfinite(vox_offset) || vox_offset < 348 || vox_offset != std::floor(vox_offset) ||
      static_cast<double>(vox_offset) > static_cast<double>(bytes.size())) {
    return diag.fail(Status::kMalformed,
                     "%s: vox_offset %g (the data must start at a whole byte >= 348, within the "
                     "%zu-byte file)",
                     name, static_cast<double>(vox_offset), bytes.size());
  }
  const uint64_t count = size[0] * size[1] * size[2] * size[4];  // each < 2^15: no overflow
  const uint64_t offset = static_cast<uint64_t>(vox_offset);
  if (offset > bytes.size() || (bytes.size() - offset) / element < count) {
    return diag.fail(Status::kMalformed,
                     "%s: the header says %llu values of %zu bytes from byte %llu, the file has "
                     "%zu bytes (truncated?)",
                     name, static_cast<unsigned long long>(count), element,
                     static_cast<unsigned long long>(offset), bytes.size());
  }

  Image image;
  image.dimension = size[2] == 1 && dim[0] == 2 ? 2 : 3;
  for (int a = 0; a < 3; ++a) image.size[a] = static_cast<size_t>(size[a]);
  image.channels = static_cast<int>(size[4]);
  image.stored_type = type->type;
  if (sform_code > 0) {
    double m[3][3], t[3];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        const double v =
            f.at<float>(280 + 16 * static_cast<size_t>(r) + 4 * static_cast<size_t>(c));
        if (c < 3)
          m[r][c] = v * unit_scale;
        else
          t[r] = v * unit_scale;
      }
    }
    SSM_TRY(set_geometry(m, t, name, "sform (srow_x/y/z)", &image, diag));
  } else {
    for (int a = 1; a <= 3; ++a) {
      if (!std::isfinite(pixdim[a]) || pixdim[a] == 0) {
        return diag.fail(Status::kMalformed,
                         "%s: pixdim[%d] = %g (a spacing must be finite and "
                         "non-zero)",
                         name, a, static_cast<double>(pixdim[a]));
      }
    }
    const double s[3] = {std::fabs(pixdim[1]) * unit_scale, std::fabs(pixdim[2]) * unit_scale,
                         std::fabs(pixdim[3]) * unit_scale};
    double m[3][3] = {{s[0], 0, 0}, {0, s[1], 0}, {0, 0, s[2]}}, t[3] = {0, 0, 0};
    if (qform_code > 0) {
      const double b = f.at<float>(256), c = f.at<float>(260), d = f.at<float>(264);
      const double qfac = pixdim[0] < 0 ? -1.0 : 1.0;
      const double aa = 1.0 - (b * b + c * c + d * d);
      const double a = aa > 0 ? std::sqrt(aa) : 0.0;
      const double r[3][3] = {
          {a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)},
          {2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b)},
          {2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - c * c - b * b}};
      for (int row = 0; row < 3; ++row) {
        for (int col = 0; col < 3; ++col) {
          m[row][col] = r[row][col] * s[col] * (col == 2 ? qfac : 1.0);
        }
        t[row] = f.at<float>(268 + 4 * static_cast<size_t>(row)) * unit_scale;
      }
    }
    SSM_TRY(
        set_geometry(m, t, name, qform_code > 0 ? "qform (quaternion)" : "pixdim", &image, diag));
  }
  image.values.resize(static_cast<size_t>(count));
  const bool scaled = std::isfinite(slope) && std::isfinite(intercept) && slope != 0 &&
                      !(slope == 1 && intercept == 0);
  // NIfTI orders channels slowest (dim[5] after x, y, z); Image stores them fastest.
  const size_t pixels = image.pixel_count();
  std::vector<float> plane(image.channels > 1 ? pixels : 0);
  for (int c = 0; c < image.channels; ++c) {
    const uint8_t* src = reinterpret_cast<const uint8_t*>(bytes.data()) + offset +
                         static_cast<size_t>(c) * pixels * element;
    float* dst = image.channels > 1 ? plane.data() : image.values.data();
    SSM_TRY(
        decode_pixels(src, pixels, type->type, f.swap, options.allow_non_finite, name, dst, diag));
    if (scaled) {
      for (size_t i = 0; i < pixels; ++i) dst[i] = dst[i] * slope + intercept;
    }
    if (image.channels > 1) {
      for (size_t i = 0; i < pixels; ++i) {
        image.values[i * static_cast<size_t>(image.channels) + static_cast<size_t>(c)] = plane[i];
      }
    }
  }
  if (scaled && !options.allow_non_finite) {
    for (size_t i = 0; i < image.values.size(); ++i) {
      if (!std::isfinite(image.values[i])) {
        return diag.fail(Status::kNonFinite, "%s: value %zu is not finite after scl_slope %g", name,
                         i, static_cast<double>(slope));
      }
    }
  }
  *out = std::move(image);
  return Status::kOk;
}

Status read_nifti(const char* path, Image* out, Diagnostics& diag,
                  const ImageReadOptions& options) {
  if (path == nullptr || out == nullptr) {
    return diag.fail(Status::kNullArgument, "read_nifti: %s is null",
                     path == nullptr ? "path" : "out");
  }
  std::string bytes;
  SSM_TRY(read_whole_file(path, &bytes, diag));
  return parse_nifti(bytes, path, out, diag, options);
}

namespace {

template <typename T>
void put(std::string* header, size_t offset, T value) {
  std::memcpy(header->data() + offset, &value, sizeof(T));
}

bool ends_with(std::string_view text, std::string_view suffix) {
  return text.size() >= suffix.size() && text.substr(text.size() - suffix.size()) == suffix;
}

}  // namespace

Status write_nifti(const char* path, const Image& image, Diagnostics& diag,
                   const VolumeWriteOptions& options) {
  if (image.dimension != 3 || image.channels < 1 ||
      image.values.size() != image.pixel_count() * static_cast<size_t>(image.channels)) {
    return diag.fail(Status::kInvalidArgument, "%s: not a 3-D image with consistent values", path);
  }
  for (int a = 0; a < 3; ++a) {
    if (image.size[a] > 32767) {
      return diag.fail(Status::kInvalidArgument,
                       "%s: axis %d has %zu pixels (NIfTI-1 stores at most 32767)", path, a,
                       image.size[a]);
    }
  }
  int16_t code = 0;
  for (const NiftiType& t : kNiftiTypes) {
    if (t.type == options.type) code = t.code;
  }
  std::string bytes(352, '\0');
  put<int32_t>(&bytes, 0, 348);
  const int16_t dims[8] = {static_cast<int16_t>(image.channels > 1 ? 5 : 3),
                           static_cast<int16_t>(image.size[0]),
                           static_cast<int16_t>(image.size[1]),
                           static_cast<int16_t>(image.size[2]),
                           1,
                           static_cast<int16_t>(image.channels),
                           1,
                           1};
  for (int i = 0; i < 8; ++i) put<int16_t>(&bytes, 40 + 2 * static_cast<size_t>(i), dims[i]);
  put<int16_t>(&bytes, 70, code);
  put<int16_t>(&bytes, 72, static_cast<int16_t>(8 * pixel_type_bytes(options.type)));
  // RAS transform: column a = spacing[a] * axis[a] with x and y negated.
  double m[3][3];
  for (int a = 0; a < 3; ++a) {
    m[0][a] = -image.axis[a][0] * image.spacing[a];
    m[1][a] = -image.axis[a][1] * image.spacing[a];
    m[2][a] = image.axis[a][2] * image.spacing[a];
  }
  const double t[3] = {-image.origin[0], -image.origin[1], image.origin[2]};
  // The quaternion form needs orthonormal axes; a proper rotation times qfac = det sign.
  double r[3][3];
  bool orthonormal = true;
  for (int a = 0; a < 3; ++a) {
    for (int row = 0; row < 3; ++row) r[row][a] = m[row][a] / image.spacing[a];
  }
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      const double dot = r[0][a] * r[0][b] + r[1][a] * r[1][b] + r[2][a] * r[2][b];
      if (std::fabs(dot - (a == b ? 1.0 : 0.0)) > 1e-6) orthonormal = false;
    }
  }
  const double det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) -
                     r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
                     r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
  const float qfac = det < 0 ? -1.0f : 1.0f;
  const float pixdim[8] = {qfac,
                           static_cast<float>(image.spacing[0]),
                           static_cast<float>(image.spacing[1]),
                           static_cast<float>(image.spacing[2]),
                           1,
                           1,
                           1,
                           1};
  for (int i = 0; i < 8; ++i) put<float>(&bytes, 76 + 4 * static_cast<size_t>(i), pixdim[i]);
  put<float>(&bytes, 108, 352.0f);
  put<float>(&bytes, 112, 1.0f);
  bytes[123] = 2;  // millimetres
  if (orthonormal) {
    if (det < 0) {
      for (int row = 0; row < 3; ++row) r[row][2] = -r[row][2];
    }
    // Rotation matrix -> quaternion (a >= 0), as nifti1_io's nifti_mat44_to_quatern.
    double a = 0.5 * std::sqrt(std::max(0.0, 1.0 + r[0][0] + r[1][1] + r[2][2])), b, c, d;
    if (a > 0.5) {
      b = 0.25 * (r[2][1] - r[1][2]) / a;
      c = 0.25 * (r[0][2] - r[2][0]) / a;
      d = 0.25 * (r[1][0] - r[0][1]) / a;
    } else {
      const double xd = std::sqrt(std::max(0.0, 1.0 + r[0][0] - r[1][1] - r[2][2]));
      const double yd = std::sqrt(std::max(0.0, 1.0 - r[0][0] + r[1][1] - r[2][2]));
      const double zd = std::sqrt(std::max(0.0, 1.0 - r[0][0] - r[1][1] + r[2][2]));
      if (xd > 1.0) {
        b = 0.5 * xd;
        c = 0.25 * (r[0][1] + r[1][0]) / b;
        d = 0.25 * (r[0][2] + r[2][0]) / b;
        a = 0.25 * (r[2][1] - r[1][2]) / b;
      } else if (yd > 1.0) {
        c = 0.5 * yd;
        b = 0.25 * (r[0][1] + r[1][0]) / c;
        d = 0.25 * (r[1][2] + r[2][1]) / c;
        a = 0.25 * (r[0][2] - r[2][0]) / c;
      } else {
        d = 0.5 * zd;
        b = 0.25 * (r[0][2] + r[2][0]) / d;
        c = 0.25 * (r[1][2] + r[2][1]) / d;
        a = 0.25 * (r[1][0] - r[0][1]) / d;
      }
      if (a < 0) {
        b = -b;
        c = -c;
        d = -d;
      }
    }
    put<int16_t>(&bytes, 252, 1);  // NIFTI_XFORM_SCANNER_ANAT
    put<float>(&bytes, 256, static_cast<float>(b));
    put<float>(&bytes, 260, static_cast<float>(c));
    put<float>(&bytes, 264, static_cast<float>(d));
    for (int row = 0; row < 3; ++row) {
      put<float>(&bytes, 268 + 4 * static_cast<size_t>(row), static_cast<float>(t[row]));
    }
  }
  put<int16_t>(&bytes, 254, 1);
  for (int row = 0; row < 3; ++row) {
    for (int c = 0; c < 4; ++c) {
      put<float>(&bytes, 280 + 16 * static_cast<size_t>(row) + 4 * static_cast<size_t>(c),
                 static_cast<float>(c < 3 ? m[row][c] : t[row]));
    }
  }
  std::memcpy(bytes.data() + 344, "n+1\0", 4);
  const size_t pixels = image.pixel_count();
  if (image.channels == 1) {
    SSM_TRY(encode_pixels(image.values.data(), pixels, options.type, path, &bytes, diag));
  } else {
    std::vector<float> plane(pixels);
    for (int c = 0; c < image.channels; ++c) {
      for (size_t i = 0; i < pixels; ++i) {
        plane[i] = image.values[i * static_cast<size_t>(image.channels) + static_cast<size_t>(c)];
      }
      SSM_TRY(encode_pixels(plane.data(), pixels, options.type, path, &bytes, diag));
    }
  }
  if (ends_with(path, ".gz")) {
    std::string compressed;
    SSM_TRY(gzip_bytes(bytes, &compressed, diag));
    return write_file_atomically(path, compressed, diag);
  }
  return write_file_atomically(path, bytes, diag);
}

}  // namespace ssm
