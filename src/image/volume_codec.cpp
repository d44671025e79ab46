// Pixel decoding and encoding of the volume files (volume_codec.h).
#include "image/volume_codec.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

namespace ssm {
namespace {

template <typename T>
T load(const uint8_t* p, bool big_endian) {
  uint8_t bytes[sizeof(T)];
  for (size_t i = 0; i < sizeof(T); ++i) bytes[i] = big_endian ? p[sizeof(T) - 1 - i] : p[i];
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

template <typename T>
Status encode(const float* values, size_t count, const char* name, std::string* out,
              Diagnostics& diag) {
  const size_t start = out->size();
  out->resize(start + count * sizeof(T));
  char* p = out->data() + start;
  for (size_t i = 0; i < count; ++i) {
    T stored;
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(values[i])) {
        return diag.fail(Status::kNonFinite, "%s: value %zu is %g (not finite)", name, i,
                         static_cast<double>(values[i]));
      }
      stored = static_cast<T>(values[i]);
    } else {
      const double rounded = std::nearbyint(static_cast<double>(values[i]));
      if (!std::isfinite(values[i]) || rounded < std::numeric_limits<T>::min() ||
          rounded > std::numeric_limits<T>::max()) {
        return diag.fail(Status::kInvalidArgument,
                         "%s: value %zu is %g, outside the range [%g, %g] of the element type",
                         name, i, static_cast<double>(values[i]),
                         static_cast<double>(std::numeric_limits<T>::min()),
                         static_cast<double>(std::numeric_limits<T>::max()));
      }
      stored = static_cast<T>(rounded);
    }
    std::memcpy(p + i * sizeof(T), &stored, sizeof(T));  // little-endian hosts only (x86, ARM)
  }
  return Status::kOk;
}

}  // namespace

size_t pixel_type_bytes(PixelType type) {
  switch (type) {
    case PixelType::kInt8:
    case PixelType::kUInt8: return 1;
    case PixelType::kInt16:
    case PixelType::kUInt16: return 2;
    case PixelType::kInt32:
    case PixelType::kUInt32:
    case PixelType::kFloat32: return 4;
    case PixelType::kFloat64: return 8;
  }
  return 0;
}

Status decode_pixels(const uint8_t* p, size_t count, PixelType type, bool big_endian,
                     bool allow_non_finite, const char* name, float* v, Diagnostics& diag) {
  for (size_t i = 0; i < count; ++i) {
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
      case PixelType::kFloat64: {
        const double d = load<double>(p + 8 * i, big_endian);
        // Beyond float range (or NaN) becomes inf / NaN, refused below unless allowed.
        v[i] = !(std::fabs(d) > std::numeric_limits<float>::max())
                   ? static_cast<float>(d)
                   : std::copysign(std::numeric_limits<float>::infinity(),
                                   static_cast<float>(d > 0 ? 1 : -1));
        break;
      }
    }
    if (!allow_non_finite && !std::isfinite(v[i])) {
      return diag.fail(Status::kNonFinite, "%s: value %zu is %g (non-finite%s)", name, i,
                       static_cast<double>(v[i]),
                       type == PixelType::kFloat64 ? " or beyond float range" : "");
    }
  }
  return Status::kOk;
}

Status encode_pixels(const float* values, size_t count, PixelType type, const char* name,
                     std::string* out, Diagnostics& diag) {
  switch (type) {
    case PixelType::kUInt8: return encode<uint8_t>(values, count, name, out, diag);
    case PixelType::kInt16: return encode<int16_t>(values, count, name, out, diag);
    case PixelType::kUInt16: return encode<uint16_t>(values, count, name, out, diag);
    case PixelType::kFloat32: return encode<float>(values, count, name, out, diag);
    default: break;
  }
  return diag.fail(Status::kUnsupported,
                   "%s: the writers store uint8, int16, uint16 or float32 (not %s)", name,
                   metaimage_type_name(type));
}

}  // namespace ssm
