// Number types and number parsing shared by the legacy and the XML VTK readers (internal to
// src/mesh). Binary values are decoded byte by byte in the file's byte order, so the readers do
// not depend on the host's.
#pragma once

#include <charconv>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>

namespace ssm::vtk {

enum class ValueType {
  kInt8,
  kUInt8,
  kInt16,
  kUInt16,
  kInt32,
  kUInt32,
  kInt64,
  kUInt64,
  kFloat32,
  kFloat64
};

inline size_t value_size(ValueType type) {
  switch (type) {
    case ValueType::kInt8:
    case ValueType::kUInt8: return 1;
    case ValueType::kInt16:
    case ValueType::kUInt16: return 2;
    case ValueType::kInt32:
    case ValueType::kUInt32:
    case ValueType::kFloat32: return 4;
    case ValueType::kInt64:
    case ValueType::kUInt64:
    case ValueType::kFloat64: return 8;
  }
  return 1;
}

inline bool is_floating(ValueType type) {
  return type == ValueType::kFloat32 || type == ValueType::kFloat64;
}

inline uint64_t load_unsigned(const uint8_t* p, size_t size, bool big_endian) {
  uint64_t v = 0;
  for (size_t i = 0; i < size; ++i) {
    v = (v << 8) | p[big_endian ? i : size - 1 - i];
  }
  return v;
}

// The value at `p` as a double (integers above 2^53 round).
inline double load_as_double(const uint8_t* p, ValueType type, bool big_endian) {
  const uint64_t bits = load_unsigned(p, value_size(type), big_endian);
  switch (type) {
    case ValueType::kInt8: return static_cast<int8_t>(bits);
    case ValueType::kUInt8: return static_cast<double>(bits);
    case ValueType::kInt16: return static_cast<int16_t>(bits);
    case ValueType::kUInt16: return static_cast<double>(bits);
    case ValueType::kInt32: return static_cast<int32_t>(bits);
    case ValueType::kUInt32: return static_cast<double>(bits);
    case ValueType::kInt64: return static_cast<double>(static_cast<int64_t>(bits));
    case ValueType::kUInt64: return static_cast<double>(bits);
    case ValueType::kFloat32: {
      const uint32_t word = static_cast<uint32_t>(bits);
      float f;
      std::memcpy(&f, &word, sizeof f);
      return f;
    }
    case ValueType::kFloat64: {
      double d;
      std::memcpy(&d, &bits, sizeof d);
      return d;
    }
  }
  return 0.0;
}

// An integer value (cell ids, offsets); false for floating types and for unsigned 64-bit values
// above INT64_MAX.
inline bool load_as_int64(const uint8_t* p, ValueType type, bool big_endian, int64_t* out) {
  const uint64_t bits = load_unsigned(p, value_size(type), big_endian);
  switch (type) {
    case ValueType::kInt8: *out = static_cast<int8_t>(bits); return true;
    case ValueType::kInt16: *out = static_cast<int16_t>(bits); return true;
    case ValueType::kInt32: *out = static_cast<int32_t>(bits); return true;
    case ValueType::kInt64: *out = static_cast<int64_t>(bits); return true;
    case ValueType::kUInt8:
    case ValueType::kUInt16:
    case ValueType::kUInt32:
    case ValueType::kUInt64:
      if (bits > static_cast<uint64_t>(INT64_MAX)) return false;
      *out = static_cast<int64_t>(bits);
      return true;
    case ValueType::kFloat32:
    case ValueType::kFloat64: return false;
  }
  return false;
}

// The whole token as a decimal number (a leading '+' allowed; "nan"/"inf" parse and are left to
// the caller's finiteness check). False on anything else, e.g. "1.5abc" or "0x10".
inline bool parse_double(std::string_view token, double* out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), *out);
  return error == std::errc() && end == token.data() + token.size();
}

inline bool parse_int64(std::string_view token, int64_t* out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), *out);
  return error == std::errc() && end == token.data() + token.size();
}

inline bool parse_uint64(std::string_view token, uint64_t* out) {
  if (token.empty() || token.front() == '-' || token.front() == '+') return false;
  const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), *out);
  return error == std::errc() && end == token.data() + token.size();
}

inline bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
}

}  // namespace ssm::vtk
