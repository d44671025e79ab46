#include "host_error.h"

#include <cstdio>
#include <ctime>

namespace ssmhost {

ssm_status fail(Error* error, ssm_status status, const char* format, ...) {
  if (error != nullptr) {
    char buffer[512];
    va_list args;
    va_start(args, format);
    std::vsnprintf(buffer, sizeof buffer, format, args);
    va_end(args);
    error->status = status;
    error->message = buffer;
  }
  return status;
}

std::string escape_bytes(const uint8_t* data, size_t size) {
  std::string out;
  out.reserve(size);
  for (size_t i = 0; i < size; ++i) {
    const uint8_t b = data[i];
    if (b == '\r') {
      out += "\\r";
    } else if (b == '\n') {
      out += "\\n";
    } else if (b == '\\') {
      out += "\\\\";
    } else if (b >= 0x20 && b < 0x7F) {
      out += static_cast<char>(b);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02X", b);
      out += hex;
    }
  }
  return out;
}

std::string escape_bytes(const std::string& text) {
  return escape_bytes(reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::string iso8601_utc(int64_t ns) {
  const time_t seconds = static_cast<time_t>(ns / 1000000000LL);
  const long micros = static_cast<long>((ns % 1000000000LL) / 1000);
  tm parts{};
  gmtime_r(&seconds, &parts);
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "%04d-%02d-%02dT%02d:%02d:%02d.%06ldZ", parts.tm_year + 1900,
                parts.tm_mon + 1, parts.tm_mday, parts.tm_hour, parts.tm_min, parts.tm_sec, micros);
  return buffer;
}

}  // namespace ssmhost
