// The log hook: the library never writes to stdout/stderr itself. A context carries a LogSink;
// messages below its level are dropped before formatting. Formatting uses a stack buffer.
#pragma once

namespace ssm {

enum class LogLevel : int { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kOff = 4 };

using LogFunction = void (*)(void* user, LogLevel level, const char* message);

struct LogSink {
  LogFunction function = nullptr;
  void* user = nullptr;
  LogLevel min_level = LogLevel::kWarning;

  bool enabled(LogLevel level) const {
    return function != nullptr && level != LogLevel::kOff && level >= min_level;
  }
  // Formats into at most 1 KiB (truncating) and calls the function; no heap.
  void log(LogLevel level, const char* format, ...) const __attribute__((format(printf, 3, 4)));
};

const char* log_level_name(LogLevel level);

}  // namespace ssm
