#include "audit_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace ssmhost {

JsonLine& JsonLine::raw_field(const char* key, const std::string& json) {
  if (body_.size() > 1) body_ += ",";
  body_ += json_string(key) + ":" + json;
  return *this;
}
JsonLine& JsonLine::field(const char* key, std::string_view value) {
  return raw_field(key, json_string(value));
}
JsonLine& JsonLine::field(const char* key, double value) {
  return raw_field(key, json_number(value));
}
JsonLine& JsonLine::field(const char* key, long long value) {
  return raw_field(key, std::to_string(value));
}

AuditLog::~AuditLog() {
  if (fd_ >= 0) ::close(fd_);
}

ssm_status AuditLog::open(const std::string& path, Error* error) {
  // Read access too, to look at the last byte (a write-only file is appended to unchecked).
  // O_NONBLOCK until the type is known: a FIFO would otherwise take the records and block once
  // its pipe is full (or, write-only, block in open() until a reader comes).
  fd_ = ::open(path.c_str(), O_RDWR | O_APPEND | O_CREAT | O_CLOEXEC | O_NONBLOCK | O_NOCTTY, 0644);
  const bool readable = fd_ >= 0;
  if (fd_ < 0 && errno == EACCES) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  }
  if (fd_ < 0)
    return fail(error, SSM_ERROR_IO, "cannot open audit log %s: %s", path.c_str(),
                std::strerror(errno));
  {
    // Whole lines, fsync and truncation need a file; a character device (/dev/null) is fine too.
    struct stat type;
    if (::fstat(fd_, &type) != 0 || !(S_ISREG(type.st_mode) || S_ISCHR(type.st_mode))) {
      const bool fifo = S_ISFIFO(type.st_mode);
      ::close(fd_);
      fd_ = -1;
      return fail(error, SSM_ERROR_IO, "audit log %s is %s, not a regular file", path.c_str(),
                  fifo ? "a FIFO" : "not a file (a directory, socket or block device)");
    }
    const int flags = ::fcntl(fd_, F_GETFL);
    if (flags < 0 || ::fcntl(fd_, F_SETFL, flags & ~O_NONBLOCK) != 0) {
      const int e = errno;
      ::close(fd_);
      fd_ = -1;
      return fail(error, SSM_ERROR_IO, "cannot open audit log %s: %s", path.c_str(),
                  std::strerror(e));
    }
  }
  path_ = path;
  repair_note_.clear();
  struct stat info;
  char last = '\n';
  if (readable && ::fstat(fd_, &info) == 0 && S_ISREG(info.st_mode) && info.st_size > 0 &&
      ::pread(fd_, &last, 1, info.st_size - 1) == 1 && last != '\n') {
    // A crash or a full disk under an older writer left a line without its end: end it, so the
    // broken tail stays a line of its own and the next record is not glued onto it.
    const off_t size = info.st_size;
    ssize_t n;
    do n = ::write(fd_, "\n", 1);
    while (n < 0 && errno == EINTR);
    if (n != 1) {
      const int e = n < 0 ? errno : 0;
      ::close(fd_);
      fd_ = -1;
      return fail(error, SSM_ERROR_IO,
                  "audit log %s does not end in a newline and one cannot be added: %s",
                  path.c_str(), e ? std::strerror(e) : "no bytes written");
    }
    repair_note_ = "the audit log " + path + " ended in an incomplete line (" +
                   std::to_string(size) +
                   " bytes, no final newline); a newline was added, so that line stays on its own";
    JsonLine note;
    note.field("event", "audit_log_repaired")
        .field("detail", repair_note_)
        .field("incomplete_line_ends_at_byte", static_cast<long long>(size));
    const ssm_status s = append(note, error);
    if (s != SSM_OK) return s;
  }
  return SSM_OK;
}

ssm_status AuditLog::append(const JsonLine& line, Error* error) {
  if (fd_ < 0) return fail(error, SSM_ERROR_IO, "audit log is not open");
  const std::string body = line.str();
  std::string text = "{\"time\":" + json_string(iso8601_utc(now_ns()));
  if (body.size() > 2)
    text += "," + body.substr(1);
  else
    text += "}";
  text += "\n";
  // Where the record starts: O_APPEND writes at the end, and this process is the only writer.
  struct stat info;
  const bool regular = ::fstat(fd_, &info) == 0 && S_ISREG(info.st_mode);
  const off_t start = regular ? info.st_size : 0;
  // One write of the whole line. A short write (full disk, file size limit) is continued, to
  // learn the error; if the rest does not go, the part written is cut off again so that no
  // half line stays in the log.
  size_t done = 0;
  int e = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd_, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      e = n < 0 ? errno : 0;
      break;
    }
    done += static_cast<size_t>(n);
  }
  if (done < text.size()) {
    const char* reason = e ? std::strerror(e) : "no bytes written";
    if (done == 0) {
      return fail(error, SSM_ERROR_IO, "audit log %s: write failed, record not written: %s",
                  path_.c_str(), reason);
    }
    if (regular && ::ftruncate(fd_, start) == 0) {
      return fail(
          error, SSM_ERROR_IO,
          "audit log %s: write failed after %zu of %zu bytes: %s; the partial record was removed",
          path_.c_str(), done, text.size(), reason);
    }
    const int te = errno;
    return fail(
        error, SSM_ERROR_IO,
        "audit log %s: write failed after %zu of %zu bytes: %s; the partial record could not be "
        "removed (%s): the next session marks it",
        path_.c_str(), done, text.size(), reason,
        regular ? std::strerror(te) : "not a regular file");
  }
  // Durable before the caller goes on (each record is synced: the log is small and sessions
  // are slow, and a record of a decision must not be lost after the decision was acted on).
  if (::fdatasync(fd_) != 0 && regular) {
    return fail(error, SSM_ERROR_IO, "audit log %s: sync failed: %s", path_.c_str(),
                std::strerror(errno));
  }
  return SSM_OK;
}

ssm_status write_file_atomic(const std::string& path, const std::string& contents, Error* error) {
  const std::string temp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    return fail(error, SSM_ERROR_IO, "cannot create %s: %s", temp.c_str(), std::strerror(errno));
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
    return fail(error, SSM_ERROR_IO, "cannot rename %s to %s: %s", temp.c_str(), path.c_str(),
                std::strerror(err));
  }
  const size_t slash = path.rfind('/');
  const std::string dir =
      slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);  // best effort: the rename is done either way
    ::close(dfd);
  }
  return SSM_OK;
}

}  // namespace ssmhost
