// Reads an enum's stored integer without loading it as the enum type. C callers may put any
// integer into an enum field; loading an out-of-range value as the C++ enum is undefined
// behaviour (UBSan's -fsanitize=enum flags it), so validation goes through the raw bytes.
#pragma once

#include <cstring>
#include <type_traits>

namespace ssm {

template <typename Enum>
long long raw_enum_value(const Enum& value) {
  static_assert(std::is_enum_v<Enum>);
  std::underlying_type_t<Enum> raw;
  std::memcpy(&raw, &value, sizeof raw);
  return static_cast<long long>(raw);
}

}  // namespace ssm
