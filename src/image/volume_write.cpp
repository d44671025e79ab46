// NRRD and MetaImage writers, and the reader / writer picked by the file's name (volume_io.h).
#include <zlib.h>

#include <climits>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/file_io.h"
#include "core/result.h"
#include "image/volume_codec.h"
#include "image/volume_io.h"

namespace ssm {
namespace {

bool ends_with(std::string_view text, std::string_view suffix) {
  return text.size() >= suffix.size() && text.substr(text.size() - suffix.size()) == suffix;
}

Status check_writable(const char* path, const Image& image, Diagnostics& diag) {
  if (path == nullptr) return diag.fail(Status::kNullArgument, "volume writer: path is null");
  if (image.dimension != 3 || image.channels < 1 ||
      image.values.size() != image.pixel_count() * static_cast<size_t>(image.channels)) {
    return diag.fail(Status::kInvalidArgument,
                     "%s: not a 3-D image whose value count is pixels x channels", path);
  }
  for (int a = 0; a < 3; ++a) {
    if (image.size[a] < 1 || !(image.spacing[a] > 0) || !std::isfinite(image.spacing[a])) {
      return diag.fail(Status::kInvalidArgument, "%s: axis %d has size %zu, spacing %g", path, a,
                       image.size[a], image.spacing[a]);
    }
  }
  return Status::kOk;
}

// %.17g: doubles read back exactly.
std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.17g", v == 0 ? 0.0 : v);
  return text;
}

const char* nrrd_type(PixelType type) {
  switch (type) {
    case PixelType::kUInt8: return "uint8";
    case PixelType::kInt16: return "int16";
    case PixelType::kUInt16: return "uint16";
    default: return "float";
  }
}

}  // namespace

Status write_nrrd(const char* path, const Image& image, Diagnostics& diag,
                  const VolumeWriteOptions& options) {
  SSM_TRY(check_writable(path, image, diag));
  const bool channels = image.channels > 1;
  std::string header = "NRRD0005\n# written by ssmkit\n";
  header += std::string("type: ") + nrrd_type(options.type) + "\n";
  header += std::string("dimension: ") + (channels ? "4" : "3") + "\n";
  header += "space: left-posterior-superior\nsizes:";
  if (channels) header += " " + std::to_string(image.channels);
  for (int a = 0; a < 3; ++a) header += " " + std::to_string(image.size[a]);
  header += "\nspace directions:";
  if (channels) header += " none";
  for (int a = 0; a < 3; ++a) {
    header += " (";
    for (int c = 0; c < 3; ++c) {
      header += number(image.axis[a][c] * image.spacing[a]) + (c < 2 ? "," : ")");
    }
  }
  header += std::string("\nkinds:") + (channels ? " vector" : "") + " domain domain domain\n";
  header += "space origin: (" + number(image.origin[0]) + "," + number(image.origin[1]) + "," +
            number(image.origin[2]) + ")\n";
  header +=
      std::string("endian: little\nencoding: ") + (options.compress ? "gzip" : "raw") + "\n\n";
  std::string data;
  SSM_TRY(encode_pixels(image.values.data(), image.values.size(), options.type, path, &data, diag));
  if (options.compress) {
    std::string compressed;
    SSM_TRY(gzip_bytes(data, &compressed, diag));
    data = std::move(compressed);
  }
  return write_file_atomically(path, header + data, diag);
}

Status write_metaimage(const char* path, const Image& image, Diagnostics& diag,
                       const VolumeWriteOptions& options) {
  SSM_TRY(check_writable(path, image, diag));
  std::string data;
  SSM_TRY(encode_pixels(image.values.data(), image.values.size(), options.type, path, &data, diag));
  if (options.compress) {
    uLongf size = compressBound(static_cast<uLong>(data.size()));
    std::string compressed(size, '\0');
    if (data.size() > UINT_MAX ||
        compress2(reinterpret_cast<Bytef*>(compressed.data()), &size,
                  reinterpret_cast<const Bytef*>(data.data()), static_cast<uLong>(data.size()),
                  Z_DEFAULT_COMPRESSION) != Z_OK) {
      return diag.fail(Status::kUnsupported, "%s: zlib could not compress %zu bytes", path,
                       data.size());
    }
    compressed.resize(size);
    data = std::move(compressed);
  }
  std::string header = "ObjectType = Image\nNDims = 3\nBinaryData = True\n";
  header += "BinaryDataByteOrderMSB = False\n";
  header += std::string("CompressedData = ") + (options.compress ? "True" : "False") + "\n";
  if (options.compress) header += "CompressedDataSize = " + std::to_string(data.size()) + "\n";
  header += "TransformMatrix =";
  for (int a = 0; a < 3; ++a) {
    for (int c = 0; c < 3; ++c) header += " " + number(image.axis[a][c]);
  }
  header += "\nOffset = " + number(image.origin[0]) + " " + number(image.origin[1]) + " " +
            number(image.origin[2]) + "\n";
  header += "ElementSpacing = " + number(image.spacing[0]) + " " + number(image.spacing[1]) + " " +
            number(image.spacing[2]) + "\n";
  header += "DimSize = " + std::to_string(image.size[0]) + " " + std::to_string(image.size[1]) +
            " " + std::to_string(image.size[2]) + "\n";
  if (image.channels > 1) {
    header += "ElementNumberOfChannels = " + std::to_string(image.channels) + "\n";
  }
  header += std::string("ElementType = ") + metaimage_type_name(options.type) + "\n";
  header += "ElementDataFile = LOCAL\n";
  return write_file_atomically(path, header + data, diag);
}

Status read_volume(const char* path, Image* out, Diagnostics& diag,
                   const ImageReadOptions& options) {
  if (path == nullptr || out == nullptr) {
    return diag.fail(Status::kNullArgument, "read_volume: %s is null",
                     path == nullptr ? "path" : "out");
  }
  out->clear();  // also when the file cannot be opened
  const std::string_view name(path);
  if (ends_with(name, ".nii") || ends_with(name, ".nii.gz")) {
    return read_nifti(path, out, diag, options);
  }
  if (ends_with(name, ".nrrd") || ends_with(name, ".nhdr")) {
    return read_nrrd(path, out, diag, options);
  }
  if (ends_with(name, ".mha") || ends_with(name, ".mhd")) {
    return read_metaimage(path, out, diag, options);
  }
  if (ends_with(name, ".inr") || ends_with(name, ".inr.gz")) {
    std::string bytes;
    SSM_TRY(read_whole_file(path, &bytes, diag));
    if (is_gzip(bytes)) {
      std::string inflated;
      SSM_TRY(gunzip(bytes, path, size_t{1} << 32, &inflated, diag));
      bytes = std::move(inflated);
    }
    return parse_inrimage(bytes, path, out, diag, options);
  }
  return diag.fail(Status::kUnsupported,
                   "%s: unknown volume file ending (read: .nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd, "
                   ".inr, .inr.gz)",
                   path);
}

Status write_volume(const char* path, const Image& image, Diagnostics& diag,
                    const VolumeWriteOptions& options) {
  if (path == nullptr) return diag.fail(Status::kNullArgument, "write_volume: path is null");
  const std::string_view name(path);
  if (ends_with(name, ".nii") || ends_with(name, ".nii.gz")) {
    return write_nifti(path, image, diag, options);
  }
  if (ends_with(name, ".nrrd")) return write_nrrd(path, image, diag, options);
  if (ends_with(name, ".mha")) return write_metaimage(path, image, diag, options);
  return diag.fail(Status::kUnsupported,
                   "%s: unknown volume file ending (write: .nii, .nii.gz, .nrrd, .mha)", path);
}

}  // namespace ssm
