// The session's append-only audit log: one JSON object per line, written with O_APPEND and
// flushed to disk line by line, so a crash loses at most the line being written.
//
// Write policy: each record is built in memory and written with one write() of the complete
// line, then fdatasync'ed before append() returns. A short write (full disk: ENOSPC; file size
// limit: EFBIG) is continued; if the rest fails too, the file is truncated back to where the
// record started, so the log holds whole lines only, and the error names errno's text. On
// open, a file whose last byte is not a newline (a crash or full disk under an older writer)
// first gets a newline, so its broken tail stays a separate line, and an "audit_log_repaired"
// record says so (repair_note() has the text for stderr).
#pragma once

#include "common/json_text.h"
#include "host_error.h"

#include <string>
#include <string_view>

namespace ssmhost {

// The JSON text both programs write (common/json_text.h): escaped strings, numbers in the
// shortest text that reads back exactly, arrays of them.
using ssmtools::json_array;
using ssmtools::json_number;
using ssmtools::json_string;

class JsonLine {
 public:
  JsonLine& field(const char* key, std::string_view value);
  JsonLine& field(const char* key, double value);
  JsonLine& field(const char* key, long long value);
  JsonLine& raw_field(const char* key, const std::string& json);
  std::string str() const { return body_ + "}"; }

 private:
  std::string body_ = "{";
};

class AuditLog {
 public:
  AuditLog() = default;
  ~AuditLog();
  AuditLog(const AuditLog&) = delete;
  AuditLog& operator=(const AuditLog&) = delete;

  ssm_status open(const std::string& path, Error* error);
  // Adds "time" first, then the line's fields.
  ssm_status append(const JsonLine& line, Error* error);
  bool is_open() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }
  // Non-empty when open() found the file ending in an incomplete line and ended it.
  const std::string& repair_note() const { return repair_note_; }

 private:
  int fd_ = -1;
  std::string path_;
  std::string repair_note_;
};

// Writes `contents` to `path` atomically: a temp file beside it, fsync, rename, fsync the
// directory. Readers see the old file or the new one, never half of one.
ssm_status write_file_atomic(const std::string& path, const std::string& contents, Error* error);

}  // namespace ssmhost
