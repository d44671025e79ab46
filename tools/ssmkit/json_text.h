// Small JSON helpers for the ssmkit reports (snake_case keys, a "version" field; DESIGN.md).
#pragma once

#include <cmath>
#include <cstdio>
#include <string>

namespace ssmkit {

// A JSON string literal with quotes, backslashes and control characters escaped.
inline std::string json_string(const char* text) {
  std::string out = "\"";
  for (const char* p = text; *p != '\0'; ++p) {
    const unsigned char c = static_cast<unsigned char>(*p);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20) {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\u%04x", c);
      out += escaped;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

// A JSON number; non-finite values (not representable in JSON) become null.
inline std::string json_number(double value) {
  if (!std::isfinite(value)) {
    return "null";
  }
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", value);
  return text;
}

}  // namespace ssmkit
