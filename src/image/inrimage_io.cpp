// Inrimage reader (image.h has the format as read).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <string>
#include <string_view>

#include "core/file_io.h"
#include "core/result.h"
#include "image/image.h"

namespace ssm {
namespace {

constexpr std::string_view kMagic = "#INRIMAGE-4#{";
constexpr std::string_view kEnd = "##}";
constexpr size_t kBlock = 256;
constexpr size_t kMaxHeaderBytes = 1 << 20;
constexpr uint64_t kMaxAxisSize = uint64_t{1} << 31;
constexpr uint64_t kMaxChannels = 1024;

std::string_view trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t' || text.front() == '\r')) {
    text.remove_prefix(1);
  }
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t' || text.back() == '\r')) {
    text.remove_suffix(1);
  }
  return text;
}

int shown(std::string_view text) { return static_cast<int>(std::min<size_t>(text.size(), 60)); }

template <typename T>
T load(const uint8_t* p, bool big_endian) {
  uint8_t bytes[sizeof(T)];
  for (size_t i = 0; i < sizeof(T); ++i) bytes[i] = big_endian ? p[sizeof(T) - 1 - i] : p[i];
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

}  // namespace

Status parse_inrimage(std::string_view bytes, const char* name, Image* out, Diagnostics& diag,
                      const ImageReadOptions& options) {
  out->clear();
  if (bytes.substr(0, kMagic.size()) != kMagic) {
    return diag.fail(Status::kMalformed,
                     "%s: does not start with '#INRIMAGE-4#{' (not an "
                     "Inrimage file)",
                     name);
  }
  const size_t search = std::min(bytes.size(), kMaxHeaderBytes);
  const size_t end = bytes.substr(0, search).find(std::string("\n") + std::string(kEnd));
  if (end == std::string_view::npos) {
    return diag.fail(Status::kMalformed, "%s: the header has no closing '##}' line %s", name,
                     bytes.size() > kMaxHeaderBytes ? "in its first 1 MiB" : "(truncated?)");
  }
  size_t header_size = end + 1 + kEnd.size();
  if (header_size < bytes.size() && bytes[header_size] == '\n') ++header_size;
  if (header_size % kBlock != 0) {
    return diag.fail(Status::kMalformed,
                     "%s: the header is %zu bytes (an Inrimage header is a multiple of %zu)", name,
                     header_size, kBlock);
  }
  uint64_t dims[4] = {0, 0, 0, 1};  // XDIM YDIM ZDIM VDIM
  double spacing[3] = {1, 1, 1}, origin[3] = {0, 0, 0};
  std::string_view type_text, pixsize_text, cpu_text = "decm";
  const std::string_view header = bytes.substr(kMagic.size(), end - kMagic.size());
  size_t pos = 0, line_number = 1;
  while (pos <= header.size()) {
    const size_t stop = std::min(header.find('\n', pos), header.size());
    const std::string_view line = trim(header.substr(pos, stop - pos));
    pos = stop + 1;
    ++line_number;
    if (line.empty() || line.front() == '#') continue;
    const size_t equals = line.find('=');
    if (equals == std::string_view::npos) {
      return diag.fail(Status::kMalformed, "%s: header line %zu '%.*s': expected KEY=value", name,
                       line_number, shown(line), line.data());
    }
    const std::string_view key = trim(line.substr(0, equals));
    const std::string_view value = trim(line.substr(equals + 1));
    auto integer = [&](uint64_t limit, uint64_t* target) {
      uint64_t parsed = 0;
      const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), parsed);
      if (ec != std::errc() || ptr != value.data() + value.size() || parsed < 1 ||
          parsed >= limit) {
        return diag.fail(Status::kMalformed,
                         "%s: header line %zu '%.*s=%.*s': expected an integer in [1, %llu)", name,
                         line_number, shown(key), key.data(), shown(value), value.data(),
                         static_cast<unsigned long long>(limit));
      }
      *target = parsed;
      return Status::kOk;
    };
    auto real = [&](double* target) {
      double parsed = 0;
      const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), parsed);
      if (ec != std::errc() || ptr != value.data() + value.size() || !std::isfinite(parsed)) {
        return diag.fail(Status::kMalformed,
                         "%s: header line %zu '%.*s=%.*s': expected a finite number", name,
                         line_number, shown(key), key.data(), shown(value), value.data());
      }
      *target = parsed;
      return Status::kOk;
    };
    if (key == "XDIM") {
      SSM_TRY(integer(kMaxAxisSize, &dims[0]));
    } else if (key == "YDIM") {
      SSM_TRY(integer(kMaxAxisSize, &dims[1]));
    } else if (key == "ZDIM") {
      SSM_TRY(integer(kMaxAxisSize, &dims[2]));
    } else if (key == "VDIM") {
      SSM_TRY(integer(kMaxChannels + 1, &dims[3]));
    } else if (key == "VX" || key == "VY" || key == "VZ") {
      double* target = &spacing[key[1] - 'X'];
      SSM_TRY(real(target));
      if (!(*target > 0)) {
        return diag.fail(Status::kMalformed, "%s: header line %zu: %.*s=%g (a spacing must be > 0)",
                         name, line_number, shown(key), key.data(), *target);
      }
    } else if (key == "XO" || key == "YO" || key == "ZO") {
      SSM_TRY(real(&origin[key[0] - 'X']));
    } else if (key == "TYPE") {
      type_text = value;
    } else if (key == "PIXSIZE") {
      pixsize_text = value;
    } else if (key == "CPU") {
      cpu_text = value;
    }  // SCALE and others: descriptive
  }
  for (int a = 0; a < 3; ++a) {
    if (dims[a] == 0) {
      return diag.fail(Status::kMalformed, "%s: the header has no %cDIM", name, "XYZ"[a]);
    }
  }
  bool big_endian = false;
  if (cpu_text == "decm" || cpu_text == "alpha" || cpu_text == "pc") {
    big_endian = false;
  } else if (cpu_text == "sun" || cpu_text == "sgi") {
    big_endian = true;
  } else {
    return diag.fail(Status::kUnsupported,
                     "%s: CPU=%.*s (known: decm, alpha, pc little-endian; sun, sgi big-endian)",
                     name, shown(cpu_text), cpu_text.data());
  }
  unsigned bits = 0;
  {
    const auto [ptr, ec] =
        std::from_chars(pixsize_text.data(), pixsize_text.data() + pixsize_text.size(), bits);
    if (pixsize_text.empty() || ec != std::errc() ||
        trim(std::string_view(
            ptr, static_cast<size_t>(pixsize_text.data() + pixsize_text.size() - ptr))) != "bits") {
      return diag.fail(Status::kMalformed, "%s: PIXSIZE='%.*s' (expected 'N bits')", name,
                       shown(pixsize_text), pixsize_text.data());
    }
  }
  PixelType type;
  if (type_text == "float" && (bits == 32 || bits == 64)) {
    type = bits == 32 ? PixelType::kFloat32 : PixelType::kFloat64;
  } else if (type_text == "unsigned fixed" && (bits == 8 || bits == 16 || bits == 32)) {
    type = bits == 8 ? PixelType::kUInt8 : bits == 16 ? PixelType::kUInt16 : PixelType::kUInt32;
  } else if (type_text == "signed fixed" && (bits == 8 || bits == 16 || bits == 32)) {
    type = bits == 8 ? PixelType::kInt8 : bits == 16 ? PixelType::kInt16 : PixelType::kInt32;
  } else {
    return diag.fail(Status::kUnsupported,
                     "%s: TYPE='%.*s' with PIXSIZE=%u bits (known: float 32/64, unsigned fixed "
                     "and signed fixed 8/16/32)",
                     name, shown(type_text), type_text.data(), bits);
  }
  const uint64_t bytes_per_value = bits / 8;
  // Each factor < 2^31 and the file holds the product: checked against the size without
  // overflow by dividing.
  uint64_t values = 1;
  const uint64_t available = bytes.size() - header_size;
  for (const uint64_t factor : dims) {
    if (values > available / factor) {
      values = UINT64_MAX;
      break;
    }
    values *= factor;
  }
  if (values == UINT64_MAX || values * bytes_per_value != available) {
    return diag.fail(
        Status::kMalformed,
        "%s: the header says %llu x %llu x %llu x %llu values of %u bits, the file "
        "has %llu data bytes after the %zu-byte header",
        name, static_cast<unsigned long long>(dims[0]), static_cast<unsigned long long>(dims[1]),
        static_cast<unsigned long long>(dims[2]), static_cast<unsigned long long>(dims[3]), bits,
        static_cast<unsigned long long>(available), header_size);
  }
  Image image;
  image.dimension = dims[2] == 1 ? 2 : 3;
  for (int a = 0; a < 3; ++a) {
    image.size[a] = static_cast<size_t>(dims[a]);
    image.spacing[a] = spacing[a];
    image.origin[a] = origin[a];
  }
  image.channels = static_cast<int>(dims[3]);
  image.stored_type = type;
  image.values.resize(static_cast<size_t>(values));
  const auto* p = reinterpret_cast<const uint8_t*>(bytes.data() + header_size);
  float* v = image.values.data();
  for (size_t i = 0; i < image.values.size(); ++i) {
    switch (type) {
      case PixelType::kInt8: v[i] = load<int8_t>(p + i, big_endian); break;
      case PixelType::kUInt8: v[i] = load<uint8_t>(p + i, big_endian); break;
      case PixelType::kInt16: v[i] = load<int16_t>(p + 2 * i, big_endian); break;
      case PixelType::kUInt16: v[i] = load<uint16_t>(p + 2 * i, big_endian); break;
      case PixelType::kInt32:
        v[i] = static_cast<float>(load<int32_t>(p + 4 * i, big_endian));
        break;
      case PixelType::kUInt32:
        v[i] = static_cast<float>(load<uint32_t>(p + 4 * i, big_endian));
        break;
      case PixelType::kFloat32: v[i] = load<float>(p + 4 * i, big_endian); break;
      case PixelType::kFloat64:
        v[i] = static_cast<float>(load<double>(p + 8 * i, big_endian));
        break;
    }
    if (!options.allow_non_finite && !std::isfinite(v[i])) {
      return diag.fail(Status::kNonFinite, "%s: value %zu is %g (non-finite%s)", name, i,
                       static_cast<double>(v[i]),
                       type == PixelType::kFloat64 ? " or beyond float range" : "");
    }
  }
  *out = std::move(image);
  return Status::kOk;
}

Status read_inrimage(const char* path, Image* out, Diagnostics& diag,
                     const ImageReadOptions& options) {
  if (path == nullptr || out == nullptr) {
    return diag.fail(Status::kNullArgument, "read_inrimage: %s is null",
                     path == nullptr ? "path" : "out");
  }
  std::string bytes;
  SSM_TRY(read_whole_file(path, &bytes, diag));
  return parse_inrimage(bytes, path, out, diag, options);
}

}  // namespace ssm
