// ssmkit distance A B [--roi-a FILE] [--roi-b FILE] [--json] [--colour OUT.ply]
// Surface distance between two meshes (thesis eq. 6.2, Table 6.1; MICCAI 2007 ASD/RMSD/MSD),
// optionally writing A with the per-vertex distance as a scalar and a colour map.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "../common/output_paths.h"
#include "colour_map.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "common/regular_file.h"
#include "core/arena.h"
#include "core/diagnostics.h"
#include "json_text.h"
#include "mesh/mesh_io.h"
#include "mesh/triangle_mesh.h"
#include "query/query_device.h"
#include "query/surface_distance.h"
#include "query/triangle_scene.h"

namespace ssmkit {
namespace {

struct DistanceArguments {
  const char* a = nullptr;
  const char* b = nullptr;
  const char* roi_a = nullptr;
  const char* roi_b = nullptr;
  const char* colour = nullptr;
  bool json = false;
  unsigned threads = 0;
};

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit distance A B [--roi-a FILE] [--roi-b FILE] [--json]\n"
      "                           [--colour OUT.ply] [--threads N]\n"
      "\n"
      "Surface distance between meshes A and B: every vertex of one against the other's\n"
      "surface, weighted by one third of its triangles' area. Reports both one-sided\n"
      "distances (mean, median, RMS, max, area beyond 2/3/4 mm) and the symmetric\n"
      "ASD, RMSD, MSD (Hausdorff) and d2 of eq. 6.2. Lengths in the meshes' units (mm).\n"
      "\n"
      "  --roi-a FILE, --roi-b FILE  sample only these vertices of A / B: a text file of\n"
      "                              0-based vertex ids ('#' starts a comment)\n"
      "  --colour OUT.ply            write A with scalar 'distance' and a colour map\n"
      "                              (blue 0 -> red at the largest distance; grey outside\n"
      "                              the ROI)\n"
      "  --json                      one JSON object on stdout\n"
      "  --threads N                 worker threads (default: all cores)\n");
}

// Reads a vertex-id list; every problem names the file and line.
bool read_roi(const char* path, size_t vertex_count, std::vector<uint8_t>* mask) {
  std::string why;
  FILE* file = ssmtools::fopen_regular_file(path, "r", &why);
  if (file == nullptr) {
    std::fprintf(stderr, "ssmkit distance: ROI file %s\n", why.c_str());
    return false;
  }
  mask->assign(vertex_count, 0);
  char line[4096];
  size_t line_number = 0;
  size_t selected = 0;
  bool ok = true;
  while (ok && std::fgets(line, sizeof line, file) != nullptr) {
    ++line_number;
    if (char* comment = std::strchr(line, '#')) *comment = '\0';
    for (char* token = std::strtok(line, " \t\r\n,"); token != nullptr;
         token = std::strtok(nullptr, " \t\r\n,")) {
      uint64_t id = 0;
      std::string error;
      if (!ssmtools::parse_decimal_uint(token, 0, UINT64_MAX, "vertex id", &id, &error)) {
        std::fprintf(stderr, "ssmkit distance: %s:%zu: '%s' is not a vertex id (%s)\n", path,
                     line_number, token, error.c_str());
        ok = false;
        break;
      }
      if (id >= vertex_count) {
        std::fprintf(stderr,
                     "ssmkit distance: %s:%zu: vertex id %llu is out of range (the mesh "
                     "has %zu vertices)\n",
                     path, line_number, static_cast<unsigned long long>(id), vertex_count);
        ok = false;
        break;
      }
      selected += (*mask)[id] == 0;
      (*mask)[id] = 1;
    }
  }
  std::fclose(file);
  if (ok && selected == 0) {
    std::fprintf(stderr, "ssmkit distance: ROI file %s selects no vertex\n", path);
    ok = false;
  }
  return ok;
}

std::string summary_json(const ssm::query::DistanceSummary& s) {
  return "{\"mean\": " + json_number(s.mean) + ", \"median\": " + json_number(s.median) +
         ", \"rms\": " + json_number(s.rms) + ", \"max\": " + json_number(s.max) +
         ", \"area\": " + json_number(s.weight) +
         ", \"fraction_above_2mm\": " + json_number(s.fraction_above[0]) +
         ", \"fraction_above_3mm\": " + json_number(s.fraction_above[1]) +
         ", \"fraction_above_4mm\": " + json_number(s.fraction_above[2]) +
         ", \"vertex_count\": " + std::to_string(s.sample_count) + "}";
}

void print_summary(const char* title, const ssm::query::DistanceSummary& s) {
  std::printf("%s (%u vertices, area %.6g mm^2)\n", title, s.sample_count, s.weight);
  std::printf("  mean %.4f  median %.4f  rms %.4f  max %.4f mm\n", s.mean, s.median, s.rms, s.max);
  std::printf("  area beyond 2 / 3 / 4 mm: %.2f%% / %.2f%% / %.2f%%\n", 100 * s.fraction_above[0],
              100 * s.fraction_above[1], 100 * s.fraction_above[2]);
}

bool parse(int argc, char** argv, DistanceArguments* args, int* exit_code) {
  std::vector<const char*> positional;  // into argv
  ssmtools::ArgumentParser parser;
  parser.flag("--json", &args->json);
  parser.value("--roi-a", &args->roi_a);
  parser.value("--roi-b", &args->roi_b);
  parser.value("--colour", &args->colour);
  parser.value("--color", &args->colour);
  parser.whole("--threads", 0, 64, &args->threads);
  parser.unknown_word("option");
  parser.positional([&positional](const char* text, std::string*) {
    positional.push_back(text);
    return true;
  });
  switch (parser.parse_or_report("ssmkit distance", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp:
      usage(stdout);
      *exit_code = kExitOk;
      return false;
    case ssmtools::ArgumentParser::Outcome::kError: *exit_code = kExitUsage; return false;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (positional.size() != 2) {
    usage(stderr);
    *exit_code = kExitUsage;
    return false;
  }
  if (args->colour != nullptr &&
      ssm::mesh_format_from_path(args->colour) != ssm::MeshFormat::kPly) {
    std::fprintf(stderr,
                 "ssmkit distance: --colour writes PLY (scalars and colours); '%s' does "
                 "not end in .ply\n",
                 args->colour);
    *exit_code = kExitUsage;
    return false;
  }
  args->a = positional[0];
  args->b = positional[1];
  ssm_tools::PathUses paths;
  paths.input("mesh A", args->a);
  paths.input("mesh B", args->b);
  paths.input("--roi-a", args->roi_a);
  paths.input("--roi-b", args->roi_b);
  paths.output("--colour", args->colour);
  std::string collision;
  if (!paths.check(&collision)) {
    std::fprintf(stderr, "ssmkit distance: %s\n", collision.c_str());
    *exit_code = kExitUsage;
    return false;
  }
  return true;
}

}  // namespace

int distance_command(int argc, char** argv) {
  DistanceArguments args;
  int exit_code = kExitUsage;
  if (!parse(argc, argv, &args, &exit_code)) {
    return exit_code;
  }
  ssm::Diagnostics diag;
  ssm::TriangleMesh mesh_a, mesh_b;
  if (ssm::read_mesh(args.a, &mesh_a, diag) != ssm::Status::kOk ||
      ssm::read_mesh(args.b, &mesh_b, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit distance: %s\n", diag.message());
    return kExitDataError;
  }
  std::vector<uint8_t> roi_a, roi_b;
  if ((args.roi_a != nullptr && !read_roi(args.roi_a, mesh_a.vertex_count(), &roi_a)) ||
      (args.roi_b != nullptr && !read_roi(args.roi_b, mesh_b.vertex_count(), &roi_b))) {
    return kExitDataError;
  }

  ssm::query::QueryDevice device;
  if (device.create(args.threads, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit distance: %s\n", diag.message());
    return kExitDataError;
  }
  const auto va = static_cast<uint32_t>(mesh_a.vertex_count());
  const auto vb = static_cast<uint32_t>(mesh_b.vertex_count());
  const auto ta = static_cast<uint32_t>(mesh_a.face_count());
  const auto tb = static_cast<uint32_t>(mesh_b.face_count());
  const ssm::query::SceneOptions options;
  const size_t arena_bytes =
      ssm::query::TriangleScene::arena_bytes_required(va, ta, device.thread_count(), options) +
      ssm::query::TriangleScene::arena_bytes_required(vb, tb, device.thread_count(), options) +
      ssm::query::surface_distance_scratch_bytes(va, vb);
  std::unique_ptr<std::byte[]> memory(new std::byte[arena_bytes]);
  ssm::Arena arena(memory.get(), arena_bytes);
  ssm::query::TriangleScene scene_a, scene_b;
  if (scene_a.build(device, mesh_a.positions.data(), va, mesh_a.triangles.data(), ta, options,
                    arena, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit distance: %s: %s\n", args.a, diag.message());
    return kExitDataError;
  }
  if (scene_b.build(device, mesh_b.positions.data(), vb, mesh_b.triangles.data(), tb, options,
                    arena, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit distance: %s: %s\n", args.b, diag.message());
    return kExitDataError;
  }
  std::vector<float> per_vertex(va);
  ssm::query::SurfaceDistanceOptions distance_options;
  distance_options.roi_a = roi_a.empty() ? nullptr : roi_a.data();
  distance_options.roi_b = roi_b.empty() ? nullptr : roi_b.data();
  distance_options.per_vertex_a = per_vertex.data();
  ssm::query::SurfaceDistanceReport report;
  if (ssm::query::surface_distance(scene_a, scene_b, distance_options, arena, &report, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit distance: %s (mesh A = %s, mesh B = %s)\n", diag.message(), args.a,
                 args.b);
    return kExitDataError;
  }

  if (args.colour != nullptr) {
    ssm::TriangleMesh coloured = mesh_a;
    coloured.scalar("distance").values = per_vertex;
    coloured.color_channels = 3;
    coloured.colors.assign(3 * size_t{va}, 128);
    const float top = report.a_to_b.max > 0 ? static_cast<float>(report.a_to_b.max) : 1.0f;
    for (uint32_t v = 0; v < va; ++v) {
      if (!std::isnan(per_vertex[v])) colour_map(per_vertex[v] / top, &coloured.colors[3 * v]);
    }
    if (ssm::write_mesh(args.colour, coloured, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit distance: %s\n", diag.message());
      return kExitDataError;
    }
  }

  if (args.json) {
    std::printf(
        "{\"version\": %s, \"units\": \"mm\", \"a\": %s, \"b\": %s, \"a_to_b\": %s, "
        "\"b_to_a\": %s, \"average_symmetric\": %s, \"rms_symmetric\": %s, "
        "\"max_symmetric\": %s, \"squared_symmetric\": %s, \"colour_output\": %s}\n",
        json_string(SSM_VERSION_STRING_FROM_BUILD).c_str(), json_string(args.a).c_str(),
        json_string(args.b).c_str(), summary_json(report.a_to_b).c_str(),
        summary_json(report.b_to_a).c_str(), json_number(report.average_symmetric).c_str(),
        json_number(report.rms_symmetric).c_str(), json_number(report.max_symmetric).c_str(),
        json_number(report.squared_symmetric).c_str(),
        args.colour != nullptr ? json_string(args.colour).c_str() : "null");
  } else {
    std::printf("A = %s\nB = %s\n", args.a, args.b);
    print_summary("A -> B", report.a_to_b);
    print_summary("B -> A", report.b_to_a);
    std::printf("symmetric: ASD %.4f  RMSD %.4f  MSD (Hausdorff) %.4f mm  d2 %.6g mm^2\n",
                report.average_symmetric, report.rms_symmetric, report.max_symmetric,
                report.squared_symmetric);
    if (args.colour != nullptr) std::printf("wrote %s\n", args.colour);
  }
  return kExitOk;
}

}  // namespace ssmkit
