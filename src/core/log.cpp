#include "core/log.h"

#include <cstdarg>
#include <cstdio>

namespace ssm {

void LogSink::log(LogLevel level, const char* format, ...) const {
  if (!enabled(level)) {
    return;
  }
  char message[1024];
  va_list args;
  va_start(args, format);
  std::vsnprintf(message, sizeof message, format, args);
  va_end(args);
  function(user, level, message);
}

const char* log_level_name(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug: return "debug";
    case LogLevel::kInfo: return "info";
    case LogLevel::kWarning: return "warning";
    case LogLevel::kError: return "error";
    case LogLevel::kOff: return "off";
  }
  return "unknown";
}

}  // namespace ssm
