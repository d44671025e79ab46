// Opening an input file for the command-line programs (ssmkit and ssm-host) without blocking on
// what is not a regular file. A plain open() of a FIFO waits for a writer forever, and a device
// node may block or have side effects, so the file is opened with O_NONBLOCK (which never waits),
// checked with fstat() on the open descriptor (no race between the check and the use), and only
// then made blocking again. Header-only and kernel-free (firmware-host links only the C ABI);
// src/core/file_io.h does the same for the kernel's readers.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

namespace ssmtools {

// What a non-regular file is, for messages: "a FIFO", "a directory", ...
inline const char* file_type_name(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "a special file";
}

// Opens `path` read-only; returns the descriptor (blocking, close-on-exec), or -1 with *error
// "PATH: cannot open: ..." or "PATH is a FIFO, not a regular file".
inline int open_regular_file(const char* path, std::string* error) {
  const int fd = ::open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    if (error != nullptr) *error = std::string(path) + ": cannot open: " + std::strerror(errno);
    return -1;
  }
  struct stat info {};
  if (::fstat(fd, &info) != 0) {
    const int e = errno;
    ::close(fd);
    if (error != nullptr) *error = std::string(path) + ": cannot stat: " + std::strerror(e);
    return -1;
  }
  if (!S_ISREG(info.st_mode)) {
    ::close(fd);
    if (error != nullptr) {
      *error = std::string(path) + " is " + file_type_name(info.st_mode) + ", not a regular file";
    }
    return -1;
  }
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags < 0 || ::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK) != 0) {
    const int e = errno;
    ::close(fd);
    if (error != nullptr) *error = std::string(path) + ": cannot open: " + std::strerror(e);
    return -1;
  }
  return fd;
}

// The same as a stdio stream ("r" or "rb"); nullptr with *error on failure.
inline FILE* fopen_regular_file(const char* path, const char* mode, std::string* error) {
  const int fd = open_regular_file(path, error);
  if (fd < 0) return nullptr;
  FILE* file = ::fdopen(fd, mode);
  if (file == nullptr) {
    const int e = errno;
    ::close(fd);
    if (error != nullptr) *error = std::string(path) + ": cannot open: " + std::strerror(e);
  }
  return file;
}

}  // namespace ssmtools
