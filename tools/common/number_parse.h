// The one number parser of the command-line programs (ssmkit and ssm-host): options, option
// lists and the small text files they read. Header-only, free of exceptions, and independent of the
// kernel, so that firmware-host (which links only the C ABI) includes it as well as tools/ssmkit.
//
// Rules (the same for every caller):
//  - Decimal only. A double is  -?D+(.D+)?([eE][-+]?D+)?  (D = 0-9): an optional minus, digits,
//    optionally a point followed by digits, optionally a decimal exponent ("1e3" = 1000). An
//    unsigned integer is  D+  (no sign, point or exponent: "1e3", "1.0", "-0" are refused).
//    Leading zeros are decimal ("010" = 10, never octal).
//  - Nothing else: no leading '+', no whitespace around the number, no hexadecimal ("0x5f"), no
//    "inf"/"infinity"/"nan" in any case, nothing after the number.
//  - Finite and in range: a double that overflows ("1e999") or underflows to zero from a
//    non-zero text ("1e-400") is refused; "-0" is 0 (returned as +0.0). An integer above the
//    range of uint64_t is refused, never wrapped. Then the value must lie in the caller's range;
//    the message names the option and gives the range exactly ("[0, 30)", "[1, 64]",
//    "greater than 0").
// Every failure writes one message to *error that starts with `name` and quotes the text, e.g.
//   --width '0x5f' is not a decimal number (hexadecimal is not accepted)
//   --width 'nan' is not a finite number
//   --threads 0 is outside [1, 64]
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>

namespace ssmtools {

// A double range without a bound on that side: -kNoBound / kNoBound.
inline constexpr double kNoBound = std::numeric_limits<double>::infinity();

// Which ends of a double range belong to it.
enum class Interval { kClosed, kOpenBelow, kOpenAbove, kOpen };

// True for the spellings of infinity and NaN that strtod would take ("inf", "-Infinity", "NaN",
// "nan(123)", any case, optionally signed): the parsers name these as not finite.
inline bool names_non_finite(std::string_view text) {
  if (!text.empty() && (text[0] == '+' || text[0] == '-')) text.remove_prefix(1);
  std::string word;
  for (char c : text) word += c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c;
  return word == "inf" || word == "infinity" || word == "nan" || word.rfind("nan(", 0) == 0;
}

namespace number_parse_detail {

inline bool is_digit(char c) { return c >= '0' && c <= '9'; }

inline char lower(char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; }

// The text as shown in a message: at most 40 characters, non-printable bytes as '?'.
inline std::string shown(std::string_view text) {
  std::string out;
  for (size_t i = 0; i < text.size() && i < 40; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    out += c >= 0x20 && c < 0x7f ? static_cast<char>(c) : '?';
  }
  if (text.size() > 40) out += "...";
  return out;
}

inline std::string shortest(double value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

inline std::string decimal(uint64_t value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

inline bool fail(std::string* error, std::string message) {
  if (error != nullptr) *error = std::move(message);
  return false;
}

inline std::string not_decimal(const char* name, std::string_view text, const char* what) {
  std::string message = std::string(name) + " '" + shown(text) + "' is not " + what;
  std::string_view body = text;
  if (!body.empty() && body[0] == '-') body.remove_prefix(1);
  if (body.size() > 1 && body[0] == '0' && lower(body[1]) == 'x') {
    message += " (hexadecimal is not accepted)";
  } else if (!text.empty() && text[0] == '+') {
    message += " (write it without '+')";
  } else if (text.empty()) {
    message += " (it is empty)";
  } else if (text.front() == ' ' || text.front() == '\t' || text.back() == ' ' ||
             text.back() == '\t' || text.back() == '\n' || text.back() == '\r') {
    message += " (remove the spaces around it)";
  }
  return message;
}

// Length of the longest prefix of `text` that is a decimal double in the grammar above; 0 when
// none. Sets *integral when it has neither point nor exponent.
inline size_t decimal_double_length(std::string_view text, bool* integral) {
  size_t i = 0;
  if (i < text.size() && text[i] == '-') ++i;
  const size_t digits_start = i;
  while (i < text.size() && is_digit(text[i])) ++i;
  if (i == digits_start) return 0;
  *integral = true;
  if (i < text.size() && text[i] == '.') {
    const size_t fraction_start = ++i;
    while (i < text.size() && is_digit(text[i])) ++i;
    if (i == fraction_start) return 0;
    *integral = false;
  }
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    size_t j = i + 1;
    if (j < text.size() && (text[j] == '+' || text[j] == '-')) ++j;
    const size_t exponent_start = j;
    while (j < text.size() && is_digit(text[j])) ++j;
    if (j == exponent_start) return 0;
    i = j;
    *integral = false;
  }
  return i;
}

}  // namespace number_parse_detail

// The range as the messages write it: "[0, 30)", "(0, 100)", "greater than 0", "at least 2".
// An infinite bound means "no bound" on that side.
inline std::string describe_range(double min, double max, Interval interval) {
  using number_parse_detail::shortest;
  const bool open_below = interval == Interval::kOpenBelow || interval == Interval::kOpen;
  const bool open_above = interval == Interval::kOpenAbove || interval == Interval::kOpen;
  if (std::isinf(max) && std::isinf(min)) return "finite";
  if (std::isinf(max)) return (open_below ? "greater than " : "at least ") + shortest(min);
  if (std::isinf(min)) return (open_above ? "less than " : "at most ") + shortest(max);
  return std::string(open_below ? "(" : "[") + shortest(min) + ", " + shortest(max) +
         (open_above ? ")" : "]");
}

// Parses `text` as a finite decimal double within [min, max] (ends per `interval`; pass
// -/+infinity for no bound). On failure *out is untouched and *error names `name`.
inline bool parse_decimal_double(std::string_view text, double min, double max, const char* name,
                                 double* out, std::string* error,
                                 Interval interval = Interval::kClosed) {
  using namespace number_parse_detail;
  if (names_non_finite(text)) {
    return fail(error, std::string(name) + " '" + shown(text) + "' is not a finite number");
  }
  bool integral = false;
  const size_t length = decimal_double_length(text, &integral);
  if (length == 0 || length != text.size()) {
    return fail(error, not_decimal(name, text, "a decimal number"));
  }
  double value = 0;
  const auto result =
      std::from_chars(text.data(), text.data() + text.size(), value, std::chars_format::general);
  if (result.ec == std::errc::result_out_of_range) {
    return fail(error, std::string(name) + " '" + shown(text) +
                           "' is beyond the range of a double (must be " +
                           describe_range(min, max, interval) + ")");
  }
  if (result.ec != std::errc() || result.ptr != text.data() + text.size() ||
      !std::isfinite(value)) {
    return fail(error, not_decimal(name, text, "a decimal number"));
  }
  if (value == 0) value = 0.0;  // "-0" is 0
  const bool open_below = interval == Interval::kOpenBelow || interval == Interval::kOpen;
  const bool open_above = interval == Interval::kOpenAbove || interval == Interval::kOpen;
  const bool below = open_below ? !(value > min) : !(value >= min);
  const bool above = open_above ? !(value < max) : !(value <= max);
  if (below || above) {
    const std::string range = describe_range(min, max, interval);
    const bool words = std::isinf(min) || std::isinf(max);
    return fail(error, std::string(name) + " " + shown(text) +
                           (words ? " is not " : " is outside ") + range);
  }
  *out = value;
  return true;
}

// Parses `text` as a decimal unsigned integer within [min, max]. On failure *out is untouched.
inline bool parse_decimal_uint(std::string_view text, uint64_t min, uint64_t max, const char* name,
                               uint64_t* out, std::string* error) {
  using namespace number_parse_detail;
  const auto range = [&] { return "[" + decimal(min) + ", " + decimal(max) + "]"; };
  size_t i = 0;
  while (i < text.size() && is_digit(text[i])) ++i;
  if (i == 0 || i != text.size()) {
    if (names_non_finite(text)) {
      return fail(error, std::string(name) + " '" + shown(text) + "' is not a finite number");
    }
    bool integral = false;
    const size_t length = decimal_double_length(text, &integral);
    if (length != 0 && length == text.size()) {
      return fail(error,
                  std::string(name) + " '" + shown(text) + "' is not a whole number in " + range());
    }
    return fail(error, not_decimal(name, text, "a decimal whole number"));
  }
  uint64_t value = 0;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), value, 10);
  if (result.ec == std::errc::result_out_of_range ||
      (result.ec == std::errc() && (value < min || value > max))) {
    return fail(error, std::string(name) + " " + shown(text) + " is outside " + range());
  }
  if (result.ec != std::errc() || result.ptr != text.data() + text.size()) {
    return fail(error, not_decimal(name, text, "a decimal whole number"));
  }
  *out = value;
  return true;
}

// The same into narrower types (the range must fit the type).
template <typename Unsigned>
inline bool parse_decimal_uint_as(std::string_view text, uint64_t min, uint64_t max,
                                  const char* name, Unsigned* out, std::string* error) {
  static_assert(std::numeric_limits<Unsigned>::is_integer);
  uint64_t value = 0;
  if (!parse_decimal_uint(text, min, max, name, &value, error)) return false;
  *out = static_cast<Unsigned>(value);
  return true;
}

}  // namespace ssmtools
