// Refuses output paths that name the same file as another output or as an input, before
// anything is written: `--out X.stl --report X.stl` would leave the report in the STL, and an
// output equal to an input would overwrite the input.
//
// Paths are compared by identity, not by spelling: `X`, `./X`, `dir/../X`, a symlink to X and a
// hard link to X are all the same file. An existing file is identified by (st_dev, st_ino) of
// what the path resolves to; a file that does not exist yet by the canonical path of its
// parent directory (realpath) plus its name. Header-only and exception-free, for ssmkit and for
// ssm-host (which links only the C ABI); POSIX.
#pragma once

#include <sys/stat.h>

#include <climits>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace ssm_tools {

class PathUses {
 public:
  // `option` names the argument in messages ("--out"); `path` may be null or empty (not given).
  void input(const char* option, const std::string& path) { add(option, path, false); }
  void input(const char* option, const char* path) {
    input(option, path ? std::string(path) : std::string());
  }
  void output(const char* option, const std::string& path) { add(option, path, true); }
  void output(const char* option, const char* path) {
    output(option, path ? std::string(path) : std::string());
  }

  // True when no output is the same file as another output or an input. Otherwise false, and
  // `message` names both options and both paths, e.g.
  // "--report a.stl and --out ./a.stl are the same file (an output would overwrite the other)".
  bool check(std::string* message) const {
    for (size_t i = 0; i < uses_.size(); ++i) {
      if (!uses_[i].output) continue;
      for (size_t j = 0; j < uses_.size(); ++j) {
        if (j == i || (uses_[j].output && j < i) || !same_file(uses_[i], uses_[j])) continue;
        if (message != nullptr) {
          *message = uses_[i].option + " " + uses_[i].path + " and " + uses_[j].option + " " +
                     uses_[j].path + " are the same file (" +
                     (uses_[j].output ? "one output would overwrite the other"
                                      : "the output would overwrite the input") +
                     "); nothing was written";
        }
        return false;
      }
    }
    return true;
  }

 private:
  struct Use {
    std::string option, path;
    bool output = false;
    bool exists = false;
    dev_t device = 0;
    ino_t inode = 0;
    std::string canonical;  // realpath(parent) + "/" + name, or "unresolved:" + path
  };

  void add(const char* option, const std::string& path, bool output) {
    if (path.empty()) return;
    Use use;
    use.option = option;
    use.path = path;
    use.output = output;
    struct stat info;
    if (::stat(path.c_str(), &info) == 0) {
      use.exists = true;
      use.device = info.st_dev;
      use.inode = info.st_ino;
    }
    const size_t slash = path.find_last_of('/');
    const std::string parent =
        slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
    const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
    char resolved[PATH_MAX];
    if (::realpath(parent.c_str(), resolved) != nullptr) {
      use.canonical = std::string(resolved) + "/" + name;
    } else {
      // The directory does not exist (yet): no input can be in it; outputs compare by spelling.
      use.canonical = "unresolved:" + path;
    }
    uses_.push_back(use);
  }

  static bool same_file(const Use& a, const Use& b) {
    if (a.exists && b.exists) return a.device == b.device && a.inode == b.inode;
    // The same name in the same directory (a file still to be created; or a dangling symlink
    // on one side).
    return a.canonical == b.canonical;
  }

  std::vector<Use> uses_;
};

// check(), printing "<program>: <message>" to stderr on a collision. True when the paths are fine.
inline bool paths_are_distinct(const char* program, const PathUses& uses) {
  std::string message;
  if (uses.check(&message)) return true;
  std::fprintf(stderr, "%s: %s\n", program, message.c_str());
  return false;
}

}  // namespace ssm_tools
