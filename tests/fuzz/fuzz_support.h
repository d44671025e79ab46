// Helpers shared by the libFuzzer targets in tests/fuzz (built by tests/fuzz/run_fuzz.sh).
#pragma once

#include <fcntl.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace ssm_fuzz {

// An invariant that does not hold: print which one and abort, so libFuzzer keeps the input.
[[noreturn]] inline void violated(const char* what, const char* file, int line) {
  std::fprintf(stderr, "fuzz invariant violated at %s:%d: %s\n", file, line, what);
  std::abort();
}
#define FUZZ_CHECK(condition) \
  ((condition) ? (void)0 : ::ssm_fuzz::violated(#condition, __FILE__, __LINE__))

// A private directory for the files of one fuzzing process (in /dev/shm when there is one, so
// per-input files cost no disk I/O), removed at exit.
inline const std::string& scratch_directory() {
  static const std::string dir = [] {
    std::string pattern =
        access("/dev/shm", W_OK) == 0 ? "/dev/shm/ssm-fuzz-XXXXXX" : "/tmp/ssm-fuzz-XXXXXX";
    if (mkdtemp(pattern.data()) == nullptr) {
      std::perror("mkdtemp");
      std::abort();
    }
    static std::string for_exit = pattern;
    std::atexit([] { (void)std::system(("rm -rf '" + for_exit + "'").c_str()); });
    return pattern;
  }();
  return dir;
}

// Writes the input to `name` in the scratch directory (for readers that take a path) and
// returns the path.
inline std::string write_scratch_file(const char* name, const uint8_t* data, size_t size) {
  const std::string path = scratch_directory() + "/" + name;
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) {
    std::perror(path.c_str());
    std::abort();
  }
  size_t done = 0;
  while (done < size) {
    const ssize_t n = write(fd, data + done, size - done);
    if (n <= 0) {
      std::perror(path.c_str());
      std::abort();
    }
    done += static_cast<size_t>(n);
  }
  close(fd);
  return path;
}

}  // namespace ssm_fuzz
