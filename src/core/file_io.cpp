#include "core/file_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "core/result.h"

namespace ssm {
namespace {

// Closes a descriptor and removes the temporary file unless released (the rename succeeded).
class TempFile {
 public:
  TempFile(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  ~TempFile() {
    if (fd_ >= 0) {
      ::close(fd_);
    }
    if (!released_) {
      ::unlink(path_.c_str());
    }
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;

  int fd() const { return fd_; }
  const std::string& path() const { return path_; }
  // Closes now so that the error of close() (deferred write errors on some filesystems) counts.
  bool close() {
    const int fd = fd_;
    fd_ = -1;
    return ::close(fd) == 0;
  }
  void release() { released_ = true; }

 private:
  int fd_;
  std::string path_;
  bool released_ = false;
};

const char* file_type_name(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "a special file";
}

}  // namespace

Status open_regular_file(const char* path, int* fd_out, Diagnostics& diag) {
  *fd_out = -1;
  const int fd = ::open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    return diag.fail(Status::kIo, "%s: cannot open: %s", path, std::strerror(errno));
  }
  struct stat info;
  if (::fstat(fd, &info) != 0) {
    const int error = errno;
    ::close(fd);
    return diag.fail(Status::kIo, "%s: cannot stat: %s", path, std::strerror(error));
  }
  if (!S_ISREG(info.st_mode)) {
    ::close(fd);
    return diag.fail(Status::kIo, "%s is %s, not a regular file", path,
                     file_type_name(info.st_mode));
  }
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags < 0 || ::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK) != 0) {
    const int error = errno;
    ::close(fd);
    return diag.fail(Status::kIo, "%s: cannot open: %s", path, std::strerror(error));
  }
  *fd_out = fd;
  return Status::kOk;
}

Status check_regular_file(const char* path, Diagnostics& diag) {
  struct stat info;
  if (::stat(path, &info) != 0) {
    return diag.fail(Status::kIo, "%s: cannot open: %s", path, std::strerror(errno));
  }
  if (!S_ISREG(info.st_mode)) {
    return diag.fail(Status::kIo, "%s is %s, not a regular file", path,
                     file_type_name(info.st_mode));
  }
  return Status::kOk;
}

Status read_whole_file(const char* path, std::string* bytes, Diagnostics& diag) {
  bytes->clear();
  int fd = -1;
  SSM_TRY(open_regular_file(path, &fd, diag));
  struct stat info;
  if (::fstat(fd, &info) != 0) {
    const int error = errno;
    ::close(fd);
    return diag.fail(Status::kIo, "%s: cannot stat: %s", path, std::strerror(error));
  }
  bytes->resize(static_cast<size_t>(info.st_size));
  size_t done = 0;
  while (done < bytes->size()) {
    const ssize_t n = ::read(fd, bytes->data() + done, bytes->size() - done);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n <= 0) {
      const int error = n < 0 ? errno : 0;
      ::close(fd);
      bytes->clear();
      return diag.fail(Status::kIo, "%s: read failed after %zu of %zu bytes%s%s", path, done,
                       static_cast<size_t>(info.st_size), error ? ": " : " (file shrank)",
                       error ? std::strerror(error) : "");
    }
    done += static_cast<size_t>(n);
  }
  ::close(fd);
  return Status::kOk;
}

Status write_file_atomically(const char* path, std::string_view bytes, Diagnostics& diag) {
  const std::string target(path);
  const size_t slash = target.rfind('/');
  const std::string directory =
      slash == std::string::npos ? "." : (slash == 0 ? "/" : target.substr(0, slash));
  const std::string name = slash == std::string::npos ? target : target.substr(slash + 1);
  if (name.empty()) {
    return diag.fail(Status::kIo, "%s: the path names a directory, not a file", path);
  }
  std::string temp_path = directory + "/." + name + ".tmp.XXXXXX";
  const int fd = ::mkstemp(temp_path.data());
  if (fd < 0) {
    return diag.fail(Status::kIo, "%s: cannot create a temporary file in %s: %s", path,
                     directory.c_str(), std::strerror(errno));
  }
  TempFile temp(fd, temp_path);

  struct stat existing;
  const mode_t mode =
      ::stat(path, &existing) == 0 && S_ISREG(existing.st_mode) ? (existing.st_mode & 07777) : 0644;
  if (::fchmod(fd, mode) != 0) {
    return diag.fail(Status::kIo, "%s: cannot set the mode of %s: %s", path, temp_path.c_str(),
                     std::strerror(errno));
  }
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n <= 0) {
      return diag.fail(Status::kIo, "%s: write failed after %zu of %zu bytes: %s", path, done,
                       bytes.size(), n < 0 ? std::strerror(errno) : "no progress");
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) {
    return diag.fail(Status::kIo, "%s: fsync failed: %s", path, std::strerror(errno));
  }
  if (!temp.close()) {
    return diag.fail(Status::kIo, "%s: close failed: %s", path, std::strerror(errno));
  }
  if (::rename(temp_path.c_str(), path) != 0) {
    return diag.fail(Status::kIo, "%s: cannot rename the temporary file into place: %s", path,
                     std::strerror(errno));
  }
  temp.release();
  // Make the rename itself durable; failure here does not undo a complete write.
  const int dir_fd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    (void)::fsync(dir_fd);
    ::close(dir_fd);
  }
  return Status::kOk;
}

}  // namespace ssm
