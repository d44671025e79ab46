#include "shape_list.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <thread>

#include "common/number_parse.h"
#include "common/regular_file.h"
#include "core/diagnostics.h"
#include "mesh/mesh_io.h"
#include "mesh/triangle_mesh.h"

namespace ssmkit {
namespace {

std::string directory_of(const std::string& path) {
  const size_t slash = path.rfind('/');
  return slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
}

std::string trim(const std::string& text) {
  const char* space = " \t\r\n";
  const size_t first = text.find_first_not_of(space);
  if (first == std::string::npos) return {};
  return text.substr(first, text.find_last_not_of(space) - first + 1);
}

}  // namespace

bool load_shape_list(const char* command, const char* list_path, ShapeSet* out) {
  std::string why;
  FILE* file = ssmtools::fopen_regular_file(list_path, "r", &why);
  if (file == nullptr) {
    std::fprintf(stderr, "ssmkit %s: shape list %s\n", command, why.c_str());
    return false;
  }
  std::vector<std::pair<std::string, size_t>> entries;  // path, line
  const std::string base = directory_of(list_path);
  char line[8192];
  size_t line_number = 0;
  while (std::fgets(line, sizeof line, file) != nullptr) {
    ++line_number;
    if (std::strchr(line, '\n') == nullptr && !std::feof(file)) {
      std::fprintf(stderr, "ssmkit %s: %s:%zu: line longer than %zu characters\n", command,
                   list_path, line_number, sizeof line - 1);
      std::fclose(file);
      return false;
    }
    if (char* comment = std::strchr(line, '#')) *comment = '\0';
    const std::string entry = trim(line);
    if (entry.empty()) continue;
    entries.emplace_back(entry[0] == '/' ? entry : base + entry, line_number);
  }
  std::fclose(file);
  if (entries.size() < 2) {
    std::fprintf(stderr, "ssmkit %s: %s names %zu meshes; a model needs at least 2\n", command,
                 list_path, entries.size());
    return false;
  }

  // Read in parallel (reading and validating dominates a build); report in list order.
  std::vector<ssm::TriangleMesh> meshes(entries.size());
  std::vector<std::string> errors(entries.size());
  std::atomic<size_t> next{0};
  auto reader = [&]() {
    ssm::Diagnostics diag;
    for (size_t i = next++; i < entries.size(); i = next++) {
      if (ssm::read_mesh(entries[i].first.c_str(), &meshes[i], diag) != ssm::Status::kOk) {
        errors[i] = diag.message();
      }
    }
  };
  const unsigned workers = std::max(1u, std::min<unsigned>(std::thread::hardware_concurrency(),
                                                           static_cast<unsigned>(entries.size())));
  std::vector<std::thread> threads;
  for (unsigned t = 1; t < workers; ++t) threads.emplace_back(reader);
  reader();
  for (auto& thread : threads) thread.join();

  for (size_t i = 0; i < entries.size(); ++i) {
    const auto& [path, number] = entries[i];
    const ssm::TriangleMesh& mesh = meshes[i];
    if (!errors[i].empty()) {
      std::fprintf(stderr, "ssmkit %s: %s:%zu: %s\n", command, list_path, number,
                   errors[i].c_str());
      return false;
    }
    if (out->shapes.empty()) {
      out->triangles = mesh.triangles;
    } else if (mesh.vertex_count() != static_cast<size_t>(out->shapes[0].cols()) ||
               mesh.triangles != out->triangles) {
      std::fprintf(stderr,
                   "ssmkit %s: %s:%zu: %s has %zu vertices and %zu triangles, %s %zu and %zu%s; "
                   "the shapes must be corresponded (same vertices, same triangles)\n",
                   command, list_path, number, path.c_str(), mesh.vertex_count(), mesh.face_count(),
                   out->paths[0].c_str(), static_cast<size_t>(out->shapes[0].cols()),
                   out->triangles.size() / 3,
                   mesh.vertex_count() == static_cast<size_t>(out->shapes[0].cols()) &&
                           mesh.face_count() == out->triangles.size() / 3
                       ? " but other triangles"
                       : "");
      return false;
    }
    out->shapes.push_back(
        Eigen::Map<const Eigen::Matrix3Xf>(mesh.positions.data(), 3,
                                           static_cast<Eigen::Index>(mesh.vertex_count()))
            .cast<double>());
    out->paths.push_back(path);
    meshes[i] = ssm::TriangleMesh();  // free as we go
  }
  return true;
}

bool parse_count_list(const char* command, const char* option, const char* text,
                      std::vector<size_t>* out) {
  out->clear();
  const std::string_view list(text);
  size_t start = 0;
  while (start < list.size()) {
    const size_t comma = std::min(list.find(',', start), list.size());
    const std::string_view item = list.substr(start, comma - start);
    const size_t dash = std::min(item.find('-'), item.size());
    uint64_t first = 0;
    uint64_t last = 0;
    std::string error;
    bool ok = ssmtools::parse_decimal_uint(item.substr(0, dash), 1, 100000, option, &first, &error);
    last = first;
    if (ok && dash < item.size()) {
      ok =
          ssmtools::parse_decimal_uint(item.substr(dash + 1), first, 100000, option, &last, &error);
    }
    if (!ok) {
      std::fprintf(stderr,
                   "ssmkit %s: %s '%s': expected positive counts like 1,2,5 or 1-10 "
                   "(%s)\n",
                   command, option, text, error.c_str());
      return false;
    }
    for (uint64_t k = first; k <= last; ++k) out->push_back(static_cast<size_t>(k));
    start = comma + 1;
    if (comma + 1 == list.size()) {
      std::fprintf(stderr, "ssmkit %s: %s '%s' ends with a comma\n", command, option, text);
      return false;
    }
  }
  std::sort(out->begin(), out->end());
  out->erase(std::unique(out->begin(), out->end()), out->end());
  if (out->empty()) {
    std::fprintf(stderr, "ssmkit %s: %s is empty\n", command, option);
    return false;
  }
  return true;
}

}  // namespace ssmkit
