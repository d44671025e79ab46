// Small text helpers shared by the host tests: whole files and counts of a substring.
#pragma once

#include <cstddef>
#include <fstream>
#include <sstream>
#include <string>

namespace ssmhost::testing {

inline std::string read_all(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// How often `what` occurs in `text` (overlapping occurrences count).
inline size_t count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

}  // namespace ssmhost::testing
