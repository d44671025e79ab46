#include "audit_log.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace ssmhost {

std::string json_string(std::string_view text) {
  std::string out = "\"";
  for (char ch : text) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (c == '"') out += "\\\"";
    else if (c == '\\') out += "\\\\";
    else if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else if (c == '\t') out += "\\t";
    else if (c < 0x20 || c >= 0x7F) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      out += b;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

std::string json_array(const double* values, int count) {
  std::string s = "[";
  for (int i = 0; i < count; ++i) s += (i ? ", " : "") + json_number(values[i]);
  return s + "]";
}

std::string json_number(double value) {
  if (!std::isfinite(value)) return "null";
  char b[40];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(b, sizeof b, "%.*g", precision, value);
    if (std::strtod(b, nullptr) == value) break;
  }
  return b;
}

JsonLine& JsonLine::raw_field(const char* key, const std::string& json) {
  if (body_.size() > 1) body_ += ",";
  body_ += json_string(key) + ":" + json;
  return *this;
}
JsonLine& JsonLine::field(const char* key, std::string_view value) { return raw_field(key, json_string(value)); }
JsonLine& JsonLine::field(const char* key, double value) { return raw_field(key, json_number(value)); }
JsonLine& JsonLine::field(const char* key, long long value) { return raw_field(key, std::to_string(value)); }

AuditLog::~AuditLog() {
  if (fd_ >= 0) ::close(fd_);
}

ssm_status AuditLog::open(const std::string& path, Error* error) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) return fail(error, SSM_ERROR_IO, "cannot open audit log %s: %s", path.c_str(), std::strerror(errno));
  path_ = path;
  return SSM_OK;
}

ssm_status AuditLog::append(const JsonLine& line, Error* error) {
  if (fd_ < 0) return fail(error, SSM_ERROR_IO, "audit log is not open");
  const std::string body = line.str();
  std::string text = "{\"time\":" + json_string(iso8601_utc(now_ns()));
  if (body.size() > 2) text += "," + body.substr(1);
  else text += "}";
  text += "\n";
  // One write per line: with O_APPEND the line lands whole at the end.
  const ssize_t n = ::write(fd_, text.data(), text.size());
  if (n != static_cast<ssize_t>(text.size())) {
    return fail(error, SSM_ERROR_IO, "audit log %s: write failed: %s", path_.c_str(), std::strerror(errno));
  }
  if (::fdatasync(fd_) != 0) {
    return fail(error, SSM_ERROR_IO, "audit log %s: sync failed: %s", path_.c_str(), std::strerror(errno));
  }
  return SSM_OK;
}

ssm_status write_file_atomic(const std::string& path, const std::string& contents, Error* error) {
  const std::string temp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return fail(error, SSM_ERROR_IO, "cannot create %s: %s", temp.c_str(), std::strerror(errno));
  size_t done = 0;
  while (done < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n <= 0) {
      const int err = errno;
      ::close(fd);
      ::unlink(temp.c_str());
      return fail(error, SSM_ERROR_IO, "cannot write %s: %s", temp.c_str(), std::strerror(err));
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(temp.c_str());
    return fail(error, SSM_ERROR_IO, "cannot flush %s", temp.c_str());
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    return fail(error, SSM_ERROR_IO, "cannot rename %s to %s: %s", temp.c_str(), path.c_str(), std::strerror(err));
  }
  const size_t slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);  // best effort: the rename is done either way
    ::close(dfd);
  }
  return SSM_OK;
}

}  // namespace ssmhost
