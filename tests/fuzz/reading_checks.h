// Invariants of a decoded caliper reading, shared by the decoder fuzz targets.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdlib>
#include <string>
#include <string_view>

#include "decoders.h"
#include "fuzz_support.h"

namespace ssm_fuzz {

// parse_decimal allows 15 digits, so no reading reaches 1e15 (in mm, or inches times 25.4).
inline void check_reading(double mm) {
  FUZZ_CHECK(std::isfinite(mm));
  FUZZ_CHECK(std::fabs(mm) < 1e15 * ssmhost::kMillimetresPerInch);
}

// A reading accepted from `number` (the decimal text, without unit) must agree with strtod's
// correctly rounded value to within a few units in the last place.
inline void check_against_strtod(std::string_view number, double value, double factor) {
  const std::string text(number);
  char* end = nullptr;
  const double expected = std::strtod(text.c_str(), &end) * factor;
  FUZZ_CHECK(end == text.c_str() + text.size());
  FUZZ_CHECK(std::fabs(value - expected) <= 4e-16 * std::fabs(expected) + 1e-300);
}

// Each chunk of `size` bytes in turn, the last one possibly shorter.
template <typename Fn>
void for_each_chunk(const uint8_t* data, size_t size, size_t chunk, Fn fn) {
  for (size_t at = 0; at < size; at += chunk) fn(data + at, std::min(chunk, size - at));
}

}  // namespace ssm_fuzz
