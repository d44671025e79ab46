// Where ssmkit and ssm-host find their shipped data (the default model and its cell complex) when
// the user names none. No absolute path of the build machine is compiled in, so a build tree, an
// installed prefix and a Debian package all work, wherever they are moved:
//  1. each directory of $SSM_MODEL_PATH (colon-separated), the file directly in it;
//  2. <directory of the running program>/../share/ssmkit/<kind>/ - the installed layout
//     (<prefix>/bin next to <prefix>/share/ssmkit) and the build tree's, which CMake fills with a
//     copy of the source tree's data/ at configure time (build/bin and build/tests next to
//     build/share/ssmkit).
// An explicit --model / --complex always wins and never searches. Header-only and kernel-free:
// firmware-host links only the C ABI.
#pragma once

#include <limits.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <string>
#include <vector>

namespace ssmtools {

// The shipped default model and cell complex, and the share/ssmkit/ folder each lives in.
inline constexpr const char* kDefaultModelFile = "infant-neurocranium.ssm";
inline constexpr const char* kDefaultComplexFile = "infant-neurocranium.json";
inline constexpr const char* kModelsKind = "models";
inline constexpr const char* kComplexesKind = "complexes";

// The canonical directory of the running program ("" if /proc/self/exe cannot be read).
inline std::string program_directory() {
  char buffer[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", buffer, sizeof buffer - 1);
  if (n <= 0) return "";
  buffer[n] = '\0';
  std::string path(buffer);
  const size_t slash = path.rfind('/');
  return slash == std::string::npos ? std::string() : path.substr(0, slash);
}

// The places searched for `file` of `kind`, in order (see the top of this file).
inline std::vector<std::string> data_search_path(const char* kind, const char* file) {
  std::vector<std::string> places;
  if (const char* list = std::getenv("SSM_MODEL_PATH")) {
    std::string entries(list);
    size_t start = 0;
    while (start <= entries.size()) {
      size_t end = entries.find(':', start);
      if (end == std::string::npos) end = entries.size();
      const std::string directory = entries.substr(start, end - start);
      if (!directory.empty()) places.push_back(directory + "/" + file);
      start = end + 1;
    }
  }
  const std::string program = program_directory();
  if (!program.empty()) {
    places.push_back(program + "/../share/ssmkit/" + kind + "/" + file);
  }
  return places;
}

// The first regular file of the search path, canonicalised (so that two programs of one tree
// report the same path). Empty if none exists; then *searched (if given) lists every place
// tried, for the error message.
inline std::string find_data_file(const char* kind, const char* file,
                                  std::string* searched = nullptr) {
  std::string tried;
  for (const std::string& place : data_search_path(kind, file)) {
    struct stat info {};
    if (::stat(place.c_str(), &info) == 0 && S_ISREG(info.st_mode)) {
      char resolved[PATH_MAX];
      if (::realpath(place.c_str(), resolved) != nullptr) return resolved;
      return place;
    }
    tried += (tried.empty() ? "" : ", ") + place;
  }
  if (searched != nullptr) *searched = tried.empty() ? "(no place to search)" : tried;
  return "";
}

// The path of a shipped default `file` of `kind`, or "" with *error naming what was missing,
// every place searched and the option that names one directly.
inline std::string default_data_path(const char* what, const char* kind, const char* file,
                                     const char* option, std::string* error) {
  std::string searched;
  std::string path = find_data_file(kind, file, &searched);
  if (path.empty() && error != nullptr) {
    *error = std::string("the default ") + what + " " + file + " was not found (searched " +
             searched + "); pass " + option + " FILE or set SSM_MODEL_PATH to its directory";
  }
  return path;
}

// The default model's path, or "" with *error naming every place searched.
inline std::string default_model_path(std::string* error = nullptr) {
  return default_data_path("model", kModelsKind, kDefaultModelFile, "--model", error);
}

// The default cell complex's path, or "" with *error naming every place searched.
inline std::string default_complex_path(std::string* error = nullptr) {
  return default_data_path("cell complex", kComplexesKind, kDefaultComplexFile, "--complex", error);
}

}  // namespace ssmtools
