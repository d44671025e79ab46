// ssmkit geodesic MESH --from P --to Q [--json] [--out PATH.ply|.obj] [--dual-strip]
// The shortest geodesic between two surface points (thesis Alg. 3.3, geodesic/shortest_path.h),
// optionally written as a polyline.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "../common/output_paths.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "core/file_io.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/shortest_path.h"
#include "geodesic/surface_point.h"
#include "json_text.h"
#include "mesh/mesh_io.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit geodesic MESH --from P --to Q [--json] [--out PATH.ply|.obj]\n"
      "                            [--dual-strip]\n"
      "\n"
      "Shortest geodesic on MESH between two surface points (strip unfolding, funnel,\n"
      "redirection round vertices until locally shortest). A point is one of\n"
      "  v:INDEX                 a vertex\n"
      "  e:HALFEDGE:T            on half-edge HALFEDGE (= 3 face + corner) at T in [0, 1]\n"
      "  f:FACE:B0,B1,B2         in face FACE with barycentric weights\n"
      "  p:X,Y,Z                 the mesh vertex nearest to a 3D point\n"
      "\n"
      "  --json          one JSON object on stdout (length in mesh units)\n"
      "  --out PATH      write the path as a polyline (.obj: 'l' element; .ply: edges)\n"
      "  --dual-strip    start from the plain dual-graph strip instead of the Steiner graph\n");
}

// `count` finite decimals separated by commas (common/number_parse.h rules).
bool parse_numbers(std::string_view text, const char* name, double* out, int count,
                   std::string* error) {
  for (int i = 0; i < count; ++i) {
    const size_t comma = i + 1 < count ? text.find(',') : std::string_view::npos;
    if (i + 1 < count && comma == std::string_view::npos) {
      *error = std::string(name) + " needs " + std::to_string(count) + " numbers";
      return false;
    }
    if (!ssmtools::parse_decimal_double(text.substr(0, comma), -ssmtools::kNoBound,
                                        ssmtools::kNoBound, name, &out[i], error)) {
      return false;
    }
    text = comma == std::string_view::npos ? std::string_view() : text.substr(comma + 1);
  }
  return true;
}

// An element index before ':' (or the end): a decimal in 0..2^32-1, never wrapped.
bool parse_index(std::string_view text, const char* name, uint32_t* out, std::string* error) {
  return ssmtools::parse_decimal_uint_as(text, 0, UINT32_MAX, name, out, error);
}

bool parse_point(const char* text, const ssm::geodesic::GeodesicMesh& mesh,
                 ssm::geodesic::SurfacePoint* out, std::string* error) {
  using ssm::geodesic::SurfacePoint;
  if (std::strlen(text) < 3 || text[1] != ':') return false;
  const std::string_view rest(text + 2);
  const size_t colon = std::min(rest.find(':'), rest.size());
  const std::string_view index_text = rest.substr(0, colon);
  const std::string_view after = colon < rest.size() ? rest.substr(colon + 1) : std::string_view();
  uint32_t index = 0;
  switch (text[0]) {
    case 'v': {
      if (!parse_index(rest, "vertex index", &index, error)) return false;
      *out = SurfacePoint::vertex(index);
      return true;
    }
    case 'e': {
      if (colon == rest.size() || !parse_index(index_text, "half-edge index", &index, error)) {
        return false;
      }
      double t = 0.0;
      if (!parse_numbers(after, "edge parameter T", &t, 1, error)) return false;
      *out = SurfacePoint::on_edge(index, t);
      return true;
    }
    case 'f': {
      if (colon == rest.size() || !parse_index(index_text, "face index", &index, error)) {
        return false;
      }
      double b[3];
      if (!parse_numbers(after, "barycentric weight", b, 3, error)) return false;
      *out = SurfacePoint::in_face(index, b[0], b[1], b[2]);
      return true;
    }
    case 'p': {
      double x[3];
      if (!parse_numbers(rest, "point coordinate", x, 3, error)) return false;
      const Eigen::Vector3d q(x[0], x[1], x[2]);
      uint32_t best = 0;
      double best_d = -1.0;
      for (uint32_t v = 0; v < mesh.vertex_count(); ++v) {
        if (mesh.vertex_halfedge(v) == ssm::geodesic::kNone) continue;
        const double d = (mesh.position(v) - q).squaredNorm();
        if (best_d < 0.0 || d < best_d) {
          best_d = d;
          best = v;
        }
      }
      *out = SurfacePoint::vertex(best);
      return best_d >= 0.0;
    }
    default: return false;
  }
}

std::string polyline_text(const std::vector<Eigen::Vector3d>& points, bool ply) {
  std::string text;
  char line[160];
  if (ply) {
    text += "ply\nformat ascii 1.0\ncomment ssmkit geodesic polyline\n";
    text += "element vertex " + std::to_string(points.size()) +
            "\nproperty float x\nproperty float y\nproperty float z\n";
    text += "element edge " + std::to_string(points.empty() ? 0 : points.size() - 1) +
            "\nproperty int vertex1\nproperty int vertex2\nend_header\n";
    for (const auto& p : points) {
      std::snprintf(line, sizeof line, "%.9g %.9g %.9g\n", p.x(), p.y(), p.z());
      text += line;
    }
    for (size_t i = 0; i + 1 < points.size(); ++i)
      text += std::to_string(i) + " " + std::to_string(i + 1) + "\n";
  } else {
    text += "# ssmkit geodesic polyline\n";
    for (const auto& p : points) {
      std::snprintf(line, sizeof line, "v %.9g %.9g %.9g\n", p.x(), p.y(), p.z());
      text += line;
    }
    text += "l";
    for (size_t i = 0; i < points.size(); ++i) text += " " + std::to_string(i + 1);
    text += "\n";
  }
  return text;
}

const char* kind_name(ssm::geodesic::PointKind kind) {
  switch (kind) {
    case ssm::geodesic::PointKind::kVertex: return "vertex";
    case ssm::geodesic::PointKind::kEdge: return "edge";
    case ssm::geodesic::PointKind::kFace: return "face";
  }
  return "?";
}

}  // namespace

int geodesic_command(int argc, char** argv) {
  const char* mesh_path = nullptr;
  const char* from = nullptr;
  const char* to = nullptr;
  const char* out_path = nullptr;
  bool json = false, dual = false;
  ssmtools::ArgumentParser parser;
  parser.flag("--json", &json);
  parser.flag("--dual-strip", &dual);
  parser.value("--from", &from);
  parser.value("--to", &to);
  parser.value("--out", &out_path);
  parser.unknown_word("option");
  parser.positional([&mesh_path](const char* text, std::string* error) {
    if (mesh_path != nullptr) {
      *error = std::string("unexpected argument '") + text + "'";
      return false;
    }
    mesh_path = text;
    return true;
  });
  switch (parser.parse_or_report("ssmkit geodesic", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (mesh_path == nullptr || from == nullptr || to == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  bool ply = false;
  if (out_path != nullptr) {
    const size_t n = std::strlen(out_path);
    ply = n >= 4 && std::strcmp(out_path + n - 4, ".ply") == 0;
    const bool obj = n >= 4 && std::strcmp(out_path + n - 4, ".obj") == 0;
    if (!ply && !obj) {
      std::fprintf(stderr, "ssmkit geodesic: --out writes .ply or .obj; '%s' is neither\n",
                   out_path);
      return kExitUsage;
    }
  }
  {
    ssm_tools::PathUses paths;
    paths.input("MESH", mesh_path);
    paths.output("--out", out_path);
    if (!ssm_tools::paths_are_distinct("ssmkit geodesic", paths)) return kExitUsage;
  }
  ssm::Diagnostics diag;
  ssm::TriangleMesh triangle_mesh;
  if (ssm::read_mesh(mesh_path, &triangle_mesh, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit geodesic: %s\n", diag.message());
    return kExitDataError;
  }
  ssm::geodesic::GeodesicMesh mesh;
  if (mesh.build(triangle_mesh.view(), diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit geodesic: %s: %s\n", mesh_path, diag.message());
    return kExitDataError;
  }
  ssm::geodesic::SurfacePoint source, target;
  std::string point_error;
  if (!parse_point(from, mesh, &source, &point_error)) {
    std::fprintf(
        stderr,
        "ssmkit geodesic: --from '%s' is not a point (v:I, e:H:T, f:F:B0,B1,B2, p:X,Y,Z)%s%s\n",
        from, point_error.empty() ? "" : ": ", point_error.c_str());
    return kExitUsage;
  }
  point_error.clear();
  if (!parse_point(to, mesh, &target, &point_error)) {
    std::fprintf(
        stderr,
        "ssmkit geodesic: --to '%s' is not a point (v:I, e:H:T, f:F:B0,B1,B2, p:X,Y,Z)%s%s\n", to,
        point_error.empty() ? "" : ": ", point_error.c_str());
    return kExitUsage;
  }
  const auto setup_start = std::chrono::steady_clock::now();
  ssm::geodesic::ShortestPath path;
  if (path.create(mesh, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit geodesic: %s\n", diag.message());
    return kExitDataError;
  }
  const auto query_start = std::chrono::steady_clock::now();
  ssm::geodesic::SurfaceCurve curve;
  ssm::geodesic::ShortestPathReport report;
  ssm::geodesic::ShortestPathOptions options;
  if (dual) options.initial_strip = ssm::geodesic::InitialStrip::kDualGraph;
  const ssm::Status status = path.run(source, target, &curve, &report, diag, options);
  const auto query_end = std::chrono::steady_clock::now();
  if (status != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit geodesic: %s: %s\n", mesh_path, diag.message());
    return kExitDataError;
  }
  std::vector<Eigen::Vector3d> points;
  for (const auto& p : curve.points) points.push_back(ssm::geodesic::point_position(mesh, p));
  if (out_path != nullptr &&
      ssm::write_file_atomically(out_path, polyline_text(points, ply), diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit geodesic: %s\n", diag.message());
    return kExitDataError;
  }
  std::vector<uint32_t> faces;
  ssm::geodesic::curve_faces(curve, &faces);
  const double setup_seconds = std::chrono::duration<double>(query_start - setup_start).count();
  const double query_seconds = std::chrono::duration<double>(query_end - query_start).count();
  const Eigen::Vector3d a = points.front(), b = points.back();
  if (json) {
    std::printf(
        "{\"version\": %s, \"mesh\": %s, \"from\": %s, \"to\": %s, \"length\": %s, "
        "\"length_3d\": %s, \"euclidean\": %s, \"points\": %zu, \"faces_crossed\": %zu, "
        "\"bend_vertices\": %zu, \"iterations\": %d, \"redirections\": %d, "
        "\"initial_length\": %s, \"setup_seconds\": %s, \"query_seconds\": %s, \"out\": %s}\n",
        json_string(SSM_VERSION_STRING_FROM_BUILD).c_str(), json_string(mesh_path).c_str(),
        json_string(from).c_str(), json_string(to).c_str(), json_number(report.length).c_str(),
        json_number(ssm::geodesic::curve_length_3d(mesh, curve)).c_str(),
        json_number((a - b).norm()).c_str(), curve.points.size(), faces.size(),
        report.bend_vertices, report.iterations, report.redirections,
        json_number(report.initial_length).c_str(), json_number(setup_seconds).c_str(),
        json_number(query_seconds).c_str(),
        out_path != nullptr ? json_string(out_path).c_str() : "null");
  } else {
    std::printf("geodesic on %s\n", mesh_path);
    std::printf("  from %s (%s) to %s (%s)\n", from, kind_name(source.kind), to,
                kind_name(target.kind));
    std::printf("  length %.9g (straight-line distance %.9g)\n", report.length, (a - b).norm());
    std::printf("  %zu points, %zu faces crossed, %zu vertices on the path\n", curve.points.size(),
                faces.size(), report.bend_vertices);
    std::printf("  %d rounds, %d redirections, first strip length %.9g\n", report.iterations,
                report.redirections, report.initial_length);
    std::printf("  set-up %.3f ms, query %.3f ms\n", 1e3 * setup_seconds, 1e3 * query_seconds);
    if (out_path != nullptr) std::printf("  polyline written to %s\n", out_path);
  }
  return kExitOk;
}

}  // namespace ssmkit
