// Writes the outputs of one command as a set: old or new as a whole, never a new STL beside an
// old report.
//
//  1. stage: every file is written to a temporary ".<name>.tmp.XXXXXX" in its target directory
//     (mkstemp), fsync'ed and closed. Any failure here removes every temporary and touches no
//     target: the command fails with nothing written.
//  2. commit: the temporaries are renamed over their targets in the order they were added, the
//     report (added with `report`) last, then each directory is fsync'ed.
//
// The report carries the byte size and CRC-32C of every other file of the set (outputs_json),
// so a reader can tell a consistent set from a mixed one: a crash between two renames leaves
// the old report, whose checksums do not match the new siblings. The report object written by
// ssmkit and ssm-host is
//
//   "outputs": {"checksum": "crc32c", "files": [
//       {"option": "--out", "path": "t.stl", "bytes": 84, "crc32c": "1a2b3c4d"}, ...]}
//
// (CRC-32C, Castagnoli, as in the model files; lowercase hex, 8 digits). The report itself is
// not listed.
//
// Test hook: with SSM_OUTPUT_SET_KILL_AFTER_RENAMES=N in the environment, the process kills
// itself with SIGKILL after the N-th rename, to test readers of a set cut by a crash.
//
// Header-only and exception-free, for ssmkit and ssm-host (both link the C ABI); POSIX.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "ssm/ssm.h"

namespace ssm_tools {

// CRC-32C (Castagnoli) through the C ABI, the one implementation (SSE4.2 where present).
inline uint32_t crc32c_of(const void* data, size_t size) {
  uint32_t crc = 0;
  (void)ssm_crc32c(size == 0 ? nullptr : data, size, 0, &crc);
  return crc;
}

class OutputSet {
 public:
  OutputSet() = default;
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;
  ~OutputSet() { discard(); }

  // A file of the set (`option` names it in messages and in the report). Null/empty path: skipped.
  void add(const char* option, const std::string& path, std::string bytes) {
    if (path.empty()) return;
    files_.push_back(File{option, path, std::move(bytes), {}});
  }
  // The report: renamed last. Build its text with outputs_json() of the files added so far.
  void report(const char* option, const std::string& path, std::string bytes) {
    if (path.empty()) return;
    report_ = File{option, path, std::move(bytes), {}};
    has_report_ = true;
  }

  // The "outputs" object (see above) of the files added so far.
  std::string outputs_json() const {
    std::string out = "{\"checksum\": \"crc32c\", \"files\": [";
    for (size_t i = 0; i < files_.size(); ++i) {
      char crc[16];
      std::snprintf(crc, sizeof crc, "%08x",
                    crc32c_of(files_[i].bytes.data(), files_[i].bytes.size()));
      out += std::string(i ? ", " : "") + "{\"option\": " + quoted(files_[i].option) +
             ", \"path\": " + quoted(files_[i].path) +
             ", \"bytes\": " + std::to_string(files_[i].bytes.size()) + ", \"crc32c\": \"" + crc +
             "\"}";
    }
    return out + "]}";
  }

  // Stages every file, then renames them all (report last). False with `error` naming the file
  // and the OS error; when staging failed, no target was touched.
  bool write(std::string* error) {
    std::vector<File*> order;
    for (File& f : files_) order.push_back(&f);
    if (has_report_) order.push_back(&report_);
    for (File* f : order) {
      if (!stage(f, error)) {
        discard();
        return false;
      }
    }
    long kill_after = -1;
    if (const char* hook = std::getenv("SSM_OUTPUT_SET_KILL_AFTER_RENAMES"))
      kill_after = std::atol(hook);
    long renamed = 0;
    for (File* f : order) {
      if (::rename(f->temp.c_str(), f->path.c_str()) != 0) {
        const int e = errno;
        std::string done;
        for (File* g : order) {
          if (g == f) break;
          done += (done.empty() ? "" : ", ") + g->path;
        }
        set(error, f->option + " " + f->path +
                       ": cannot rename the temporary file into place: " + std::strerror(e) +
                       (done.empty() ? std::string("; nothing was replaced")
                                     : "; already replaced: " + done));
        discard();
        return false;
      }
      f->temp.clear();
      if (++renamed == kill_after) ::raise(SIGKILL);
    }
    // Make the renames durable; a failure here does not undo complete files.
    std::vector<std::string> directories;
    for (File* f : order) {
      const std::string d = directory_of(f->path);
      bool seen = false;
      for (const std::string& s : directories) seen = seen || s == d;
      if (seen) continue;
      directories.push_back(d);
      const int fd = ::open(d.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
      if (fd >= 0) {
        (void)::fsync(fd);
        ::close(fd);
      }
    }
    return true;
  }

 private:
  struct File {
    std::string option, path, bytes, temp;
  };

  static std::string quoted(const std::string& text) {
    std::string out = "\"";
    for (char ch : text) {
      const auto c = static_cast<unsigned char>(ch);
      if (c == '"' || c == '\\') {
        out += '\\';
        out += ch;
      } else if (c < 0x20) {
        char b[8];
        std::snprintf(b, sizeof b, "\\u%04x", c);
        out += b;
      } else {
        out += ch;
      }
    }
    return out + "\"";
  }
  static std::string directory_of(const std::string& path) {
    const size_t slash = path.rfind('/');
    return slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  }
  static void set(std::string* error, const std::string& text) {
    if (error != nullptr) *error = text;
  }

  bool stage(File* f, std::string* error) {
    const size_t slash = f->path.rfind('/');
    const std::string name = slash == std::string::npos ? f->path : f->path.substr(slash + 1);
    if (name.empty()) {
      set(error, f->option + " " + f->path + ": the path names a directory, not a file");
      return false;
    }
    struct stat existing;
    const bool exists = ::stat(f->path.c_str(), &existing) == 0;
    if (exists && S_ISDIR(existing.st_mode)) {
      set(error, f->option + " " + f->path + ": is a directory");
      return false;
    }
    std::string temp = directory_of(f->path) + "/." + name + ".tmp.XXXXXX";
    const int fd = ::mkstemp(temp.data());
    if (fd < 0) {
      set(error, f->option + " " + f->path + ": cannot create a temporary file in " +
                     directory_of(f->path) + ": " + std::strerror(errno));
      return false;
    }
    f->temp = temp;
    const mode_t mode = exists && S_ISREG(existing.st_mode) ? (existing.st_mode & 07777) : 0644;
    const char* failed = nullptr;
    int e = 0;
    if (::fchmod(fd, mode) != 0) {
      failed = "cannot set the mode of the temporary file";
      e = errno;
    }
    size_t done = 0;
    while (failed == nullptr && done < f->bytes.size()) {
      const ssize_t n = ::write(fd, f->bytes.data() + done, f->bytes.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        failed = "write failed";
        e = n < 0 ? errno : ENOSPC;
        break;
      }
      done += static_cast<size_t>(n);
    }
    if (failed == nullptr && ::fsync(fd) != 0) {
      failed = "fsync failed";
      e = errno;
    }
    if (::close(fd) != 0 && failed == nullptr) {
      failed = "close failed";
      e = errno;
    }
    if (failed != nullptr) {
      set(error, f->option + " " + f->path + ": " + failed + " after " + std::to_string(done) +
                     " of " + std::to_string(f->bytes.size()) + " bytes: " + std::strerror(e));
      return false;
    }
    return true;
  }

  // Removes every temporary not yet renamed.
  void discard() {
    for (File& f : files_) {
      if (!f.temp.empty()) ::unlink(f.temp.c_str());
      f.temp.clear();
    }
    if (has_report_ && !report_.temp.empty()) ::unlink(report_.temp.c_str());
    report_.temp.clear();
  }

  std::vector<File> files_;
  File report_;
  bool has_report_ = false;
};

}  // namespace ssm_tools
