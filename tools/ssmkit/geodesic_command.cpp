// ssmkit geodesic MESH --from P --to Q [--json] [--out PATH.ply|.obj] [--dual-strip]
// The shortest geodesic between two surface points (thesis Alg. 3.3, geodesic/shortest_path.h),
// optionally written as a polyline.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "commands.h"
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
  std::fprintf(out,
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

bool parse_numbers(const char* text, double* out, int count) {
  const char* p = text;
  for (int i = 0; i < count; ++i) {
    char* end = nullptr;
    out[i] = std::strtod(p, &end);
    if (end == p) return false;
    p = end;
    if (i + 1 < count) {
      if (*p != ',') return false;
      ++p;
    }
  }
  return *p == '\0';
}

bool parse_point(const char* text, const ssm::geodesic::GeodesicMesh& mesh, ssm::geodesic::SurfacePoint* out) {
  using ssm::geodesic::SurfacePoint;
  if (std::strlen(text) < 3 || text[1] != ':') return false;
  const char* rest = text + 2;
  char* end = nullptr;
  switch (text[0]) {
    case 'v': {
      const unsigned long v = std::strtoul(rest, &end, 10);
      if (end == rest || *end != '\0') return false;
      *out = SurfacePoint::vertex(static_cast<uint32_t>(v));
      return true;
    }
    case 'e': {
      const unsigned long h = std::strtoul(rest, &end, 10);
      if (end == rest || *end != ':') return false;
      double t = 0.0;
      if (!parse_numbers(end + 1, &t, 1)) return false;
      *out = SurfacePoint::on_edge(static_cast<uint32_t>(h), t);
      return true;
    }
    case 'f': {
      const unsigned long f = std::strtoul(rest, &end, 10);
      if (end == rest || *end != ':') return false;
      double b[3];
      if (!parse_numbers(end + 1, b, 3)) return false;
      *out = SurfacePoint::in_face(static_cast<uint32_t>(f), b[0], b[1], b[2]);
      return true;
    }
    case 'p': {
      double x[3];
      if (!parse_numbers(rest, x, 3)) return false;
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
    default:
      return false;
  }
}

std::string polyline_text(const std::vector<Eigen::Vector3d>& points, bool ply) {
  std::string text;
  char line[160];
  if (ply) {
    text += "ply\nformat ascii 1.0\ncomment ssmkit geodesic polyline\n";
    text += "element vertex " + std::to_string(points.size()) + "\nproperty float x\nproperty float y\nproperty float z\n";
    text += "element edge " + std::to_string(points.empty() ? 0 : points.size() - 1) +
            "\nproperty int vertex1\nproperty int vertex2\nend_header\n";
    for (const auto& p : points) {
      std::snprintf(line, sizeof line, "%.9g %.9g %.9g\n", p.x(), p.y(), p.z());
      text += line;
    }
    for (size_t i = 0; i + 1 < points.size(); ++i) text += std::to_string(i) + " " + std::to_string(i + 1) + "\n";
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
  for (int i = 0; i < argc; ++i) {
    const char* arg = argv[i];
    auto value = [&](const char** slot) {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "ssmkit geodesic: %s needs a value\n", arg);
        return false;
      }
      *slot = argv[++i];
      return true;
    };
    if (std::strcmp(arg, "--help") == 0 || std::strcmp(arg, "-h") == 0) {
      usage(stdout);
      return kExitOk;
    } else if (std::strcmp(arg, "--json") == 0) {
      json = true;
    } else if (std::strcmp(arg, "--dual-strip") == 0) {
      dual = true;
    } else if (std::strcmp(arg, "--from") == 0) {
      if (!value(&from)) return kExitUsage;
    } else if (std::strcmp(arg, "--to") == 0) {
      if (!value(&to)) return kExitUsage;
    } else if (std::strcmp(arg, "--out") == 0) {
      if (!value(&out_path)) return kExitUsage;
    } else if (arg[0] == '-' && arg[1] != '\0') {
      std::fprintf(stderr, "ssmkit geodesic: unknown option '%s'\n", arg);
      return kExitUsage;
    } else if (mesh_path == nullptr) {
      mesh_path = arg;
    } else {
      std::fprintf(stderr, "ssmkit geodesic: unexpected argument '%s'\n", arg);
      return kExitUsage;
    }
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
      std::fprintf(stderr, "ssmkit geodesic: --out writes .ply or .obj; '%s' is neither\n", out_path);
      return kExitUsage;
    }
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
  if (!parse_point(from, mesh, &source)) {
    std::fprintf(stderr, "ssmkit geodesic: --from '%s' is not a point (v:I, e:H:T, f:F:B0,B1,B2, p:X,Y,Z)\n", from);
    return kExitUsage;
  }
  if (!parse_point(to, mesh, &target)) {
    std::fprintf(stderr, "ssmkit geodesic: --to '%s' is not a point (v:I, e:H:T, f:F:B0,B1,B2, p:X,Y,Z)\n", to);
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
    std::printf("{\"version\": %s, \"mesh\": %s, \"from\": %s, \"to\": %s, \"length\": %s, "
                "\"length_3d\": %s, \"euclidean\": %s, \"points\": %zu, \"faces_crossed\": %zu, "
                "\"bend_vertices\": %zu, \"iterations\": %d, \"redirections\": %d, "
                "\"initial_length\": %s, \"setup_seconds\": %s, \"query_seconds\": %s, \"out\": %s}\n",
                json_string(SSM_VERSION_STRING_FROM_BUILD).c_str(), json_string(mesh_path).c_str(),
                json_string(from).c_str(), json_string(to).c_str(), json_number(report.length).c_str(),
                json_number(ssm::geodesic::curve_length_3d(mesh, curve)).c_str(),
                json_number((a - b).norm()).c_str(), curve.points.size(), faces.size(),
                report.bend_vertices, report.iterations, report.redirections,
                json_number(report.initial_length).c_str(), json_number(setup_seconds).c_str(),
                json_number(query_seconds).c_str(), out_path != nullptr ? json_string(out_path).c_str() : "null");
  } else {
    std::printf("geodesic on %s\n", mesh_path);
    std::printf("  from %s (%s) to %s (%s)\n", from, kind_name(source.kind), to, kind_name(target.kind));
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
