// ssmkit info MESH [--json]: what a mesh file holds and whether it is fit for the kernel.
// ssmkit info --model MODEL [--json]: the counts, variances and metadata of a shape model
// (.ssm, or Statismo / Scalismo .h5 read through src/statismo), validated as the kernel would.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "commands.h"
#include "common/argument_parser.h"
#include "json_text.h"
#include "core/diagnostics.h"
#include "mesh/mesh_io.h"
#include "mesh/topology.h"
#include "mesh/triangle_mesh.h"
#include "model/model_file.h"
#include "statismo/statismo_file.h"

namespace ssmkit {
namespace {

struct InfoArguments {
  const char* mesh = nullptr;
  const char* model = nullptr;
  bool json = false;
  ssm::ReadOptions read;
};

const char* colour_name(const ssm::TriangleMesh& mesh) {
  return mesh.color_channels == 4 ? "rgba" : mesh.color_channels == 3 ? "rgb" : "none";
}

void print_text(const InfoArguments& args, const ssm::TriangleMesh& mesh,
                const ssm::ReadReport& read, const ssm::TopologyReport& topo,
                const ssm::BoundingBox& box, double area) {
  std::printf("file                  %s\n", args.mesh);
  std::printf("format                %s (%s)\n", ssm::mesh_format_name(read.format),
              read.binary ? "binary" : "ascii");
  std::printf("vertices              %zu\n", mesh.vertex_count());
  std::printf("faces                 %zu", mesh.face_count());
  if (read.triangulated_polygons > 0) {
    std::printf(" (from %zu file faces, %zu polygons fan-triangulated)", read.file_faces,
                read.triangulated_polygons);
  }
  std::printf("\nedges                 %zu\n", topo.edges);
  std::printf("bounding box min      %.9g %.9g %.9g\n", box.min[0], box.min[1], box.min[2]);
  std::printf("bounding box max      %.9g %.9g %.9g\n", box.max[0], box.max[1], box.max[2]);
  std::printf("bounding box size     %.9g %.9g %.9g\n", box.size(0), box.size(1), box.size(2));
  std::printf("surface area          %.10g\n", area);
  std::printf("boundary loops        %zu", topo.boundary_loops.size());
  if (!topo.boundary_loops.empty()) {
    std::printf(" (lengths");
    for (const auto& loop : topo.boundary_loops) {
      std::printf(" %zu", loop.size());
    }
    std::printf(")");
  }
  std::printf("\nconnected components  %zu\n", topo.components.size());
  std::printf("euler characteristic  %lld\n", static_cast<long long>(topo.euler_characteristic));
  if (topo.genus_defined) {
    std::printf("genus                 %lld\n", static_cast<long long>(topo.genus));
  } else {
    std::printf("genus                 undefined (non-manifold or non-orientable component)\n");
  }
  std::printf("closed                %s\n", topo.closed() ? "yes" : "no");
  std::printf("colours               %s\n", colour_name(mesh));
  std::printf("scalar properties    ");
  if (mesh.scalars.empty()) {
    std::printf(" none");
  }
  for (const auto& scalar : mesh.scalars) {
    std::printf(" %s", scalar.name.c_str());
  }
  std::printf("\n");

  const ssm::ValidationReport& v = read.validation;
  std::printf("warnings             ");
  if (!v.has_warnings() && read.dropped_stl_facets == 0 && read.skipped_scalar_properties == 0) {
    std::printf(" none");
  }
  if (v.degenerate_faces > 0) {
    std::printf(" %zu zero-area face(s) (first: face %zu);", v.degenerate_faces,
                v.first_degenerate_face);
  }
  if (v.unreferenced_vertices > 0) {
    std::printf(" %zu unreferenced vertex(es) (first: vertex %zu);", v.unreferenced_vertices,
                v.first_unreferenced_vertex);
  }
  if (v.duplicate_faces > 0) {
    std::printf(" %zu duplicate face(s) (allowed);", v.duplicate_faces);
  }
  if (v.non_manifold_edges > 0) {
    std::printf(" %zu non-manifold edge(s) (allowed);", v.non_manifold_edges);
  }
  if (read.dropped_stl_facets > 0) {
    std::printf(" %zu collapsed STL facet(s) dropped;", read.dropped_stl_facets);
  }
  if (read.skipped_scalar_properties > 0) {
    std::printf(" %zu PLY scalar propert(ies) skipped (ascii with 1-byte custom properties);",
                read.skipped_scalar_properties);
  }
  std::printf("\n");
}

void print_json(const InfoArguments& args, const ssm::TriangleMesh& mesh,
                const ssm::ReadReport& read, const ssm::TopologyReport& topo,
                const ssm::BoundingBox& box, double area) {
  std::printf("{\"version\":%s,\"command\":\"info\",\"file\":%s,\"format\":\"%s\",\"binary\":%s,",
              json_string(SSM_VERSION_STRING_FROM_BUILD).c_str(), json_string(args.mesh).c_str(),
              ssm::mesh_format_name(read.format), read.binary ? "true" : "false");
  std::printf(
      "\"vertices\":%zu,\"faces\":%zu,\"edges\":%zu,\"file_faces\":%zu,"
      "\"triangulated_polygons\":%zu,",
      mesh.vertex_count(), mesh.face_count(), topo.edges, read.file_faces,
      read.triangulated_polygons);
  std::printf(
      "\"bounding_box\":{\"min\":[%.9g,%.9g,%.9g],\"max\":[%.9g,%.9g,%.9g],"
      "\"size\":[%.9g,%.9g,%.9g]},",
      box.min[0], box.min[1], box.min[2], box.max[0], box.max[1], box.max[2], box.size(0),
      box.size(1), box.size(2));
  std::printf("\"surface_area\":%.10g,\"boundary_loops\":%zu,\"boundary_loop_lengths\":[", area,
              topo.boundary_loops.size());
  for (size_t i = 0; i < topo.boundary_loops.size(); ++i) {
    std::printf("%s%zu", i > 0 ? "," : "", topo.boundary_loops[i].size());
  }
  std::printf("],\"connected_components\":%zu,\"euler_characteristic\":%lld,",
              topo.components.size(), static_cast<long long>(topo.euler_characteristic));
  if (topo.genus_defined) {
    std::printf("\"genus\":%lld,", static_cast<long long>(topo.genus));
  } else {
    std::printf("\"genus\":null,");
  }
  std::printf("\"closed\":%s,\"color_channels\":%d,\"scalar_properties\":[",
              topo.closed() ? "true" : "false", mesh.color_channels);
  for (size_t i = 0; i < mesh.scalars.size(); ++i) {
    std::printf("%s%s", i > 0 ? "," : "", json_string(mesh.scalars[i].name.c_str()).c_str());
  }
  const ssm::ValidationReport& v = read.validation;
  std::printf(
      "],\"warnings\":{\"degenerate_faces\":%zu,\"unreferenced_vertices\":%zu,"
      "\"duplicate_faces\":%zu,\"non_manifold_edges\":%zu,\"dropped_stl_facets\":%zu,"
      "\"skipped_scalar_properties\":%zu}}\n",
      v.degenerate_faces, v.unreferenced_vertices, v.duplicate_faces, v.non_manifold_edges,
      read.dropped_stl_facets, read.skipped_scalar_properties);
}

int model_info(const InfoArguments& args) {
  ssm::Diagnostics diag;
  ssm::model::ModelContents contents;
  if (ssm::statismo::has_statismo_extension(args.model)) {
    if (ssm::statismo::read_statismo_file(args.model, &contents, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit info: %s [%s]\n", diag.message(), ssm::status_name(diag.code()));
      return kExitDataError;
    }
  } else {
    std::vector<std::byte> bytes;
    ssm::model::ModelView view;
    if (ssm::model::read_file_bytes(args.model, &bytes, diag) != ssm::Status::kOk ||
        ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit info: %s: %s [%s]\n", args.model, diag.message(),
                   ssm::status_name(diag.code()));
      return kExitDataError;
    }
    contents = ssm::model::contents_from_view(view);
  }
  double kept = 0;
  for (float variance : contents.variances) kept += variance;
  if (args.json) {
    std::printf(
        "{\"version\": 1, \"file\": %s, \"points\": %u, \"modes\": %u, "
        "\"triangles\": %zu, \"landmarks\": %zu, \"regions\": %zu, "
        "\"training_shapes\": %u, \"total_variance\": %s, \"kept_variance\": %s, "
        "\"variances\": [",
        json_string(args.model).c_str(), contents.point_count, contents.mode_count(),
        contents.triangles.size() / 3, contents.landmarks.size(), contents.regions.size(),
        contents.training_shape_count, json_number(contents.total_variance).c_str(),
        json_number(kept).c_str());
    for (size_t k = 0; k < contents.variances.size(); ++k) {
      std::printf("%s%s", k > 0 ? ", " : "", json_number(contents.variances[k]).c_str());
    }
    std::printf("], \"metadata\": {");
    for (size_t i = 0; i < contents.metadata.size(); ++i) {
      const auto& [key, value] = contents.metadata[i];
      std::printf("%s%s: %s", i > 0 ? ", " : "", json_string(key.c_str()).c_str(),
                  json_string(value.c_str()).c_str());
    }
    std::printf("}}\n");
    return kExitOk;
  }
  std::printf("file                  %s\n", args.model);
  std::printf("points                %u\n", contents.point_count);
  std::printf("modes                 %u\n", contents.mode_count());
  std::printf("triangles             %zu\n", contents.triangles.size() / 3);
  std::printf("landmarks             %zu\n", contents.landmarks.size());
  std::printf("regions               %zu\n", contents.regions.size());
  std::printf("training shapes       %u (0 = unknown)\n", contents.training_shape_count);
  std::printf("total variance        %.9g\n", contents.total_variance);
  std::printf("kept variance         %.9g\n", kept);
  std::printf("variances             ");
  for (size_t k = 0; k < contents.variances.size(); ++k) {
    std::printf("%s%.6g", k > 0 ? " " : "", static_cast<double>(contents.variances[k]));
  }
  std::printf("\n");
  for (const auto& [key, value] : contents.metadata) {
    std::printf("metadata %-12s %s\n", key.c_str(), value.c_str());
  }
  return kExitOk;
}

}  // namespace

void print_info_usage(bool to_stderr) {
  std::fprintf(to_stderr ? stderr : stdout,
               "usage: ssmkit info MESH [--json] [--allow-non-manifold] [--allow-duplicates]\n"
               "       ssmkit info --model MODEL [--json]\n"
               "\n"
               "Reads MESH (.ply .obj .stl .off .vtk .vtp), validates it and prints vertex, face\n"
               "and edge counts, the bounding box (min, max, size), the surface area (file\n"
               "units), boundary loops, connected components (faces sharing a vertex), the\n"
               "Euler characteristic, the genus and validation warnings.\n"
               "\n"
               "  --json                one JSON object with snake_case keys on stdout\n"
               "  --allow-non-manifold  report edges with more than two faces instead of failing\n"
               "  --allow-duplicates    report duplicate faces instead of failing\n"
               "\n"
               "  --model MODEL         a shape model instead (.ssm, or Statismo / Scalismo .h5):\n"
               "                        points, modes, triangles, landmarks, regions, variances\n"
               "                        and metadata, after the kernel's validation\n"
               "\n"
               "Exit status: 0 ok, 1 the mesh is unreadable or invalid, 2 usage error.\n");
}

int info_command(int argc, char** argv) {
  InfoArguments args;
  ssmtools::ArgumentParser parser;
  parser.flag("--json", &args.json);
  parser.value("--model", &args.model);
  parser.needs("--model", "a MODEL file");
  parser.flag("--allow-non-manifold", &args.read.validation.allow_non_manifold_edges);
  parser.flag("--allow-duplicates", &args.read.validation.allow_duplicate_faces);
  parser.unknown_word("option");
  parser.positional([&args](const char* text, std::string* error) {
    if (args.mesh != nullptr) {
      *error = std::string("one MESH only (got '") + args.mesh + "' and '" + text + "')";
      return false;
    }
    args.mesh = text;
    return true;
  });
  switch (parser.parse_or_report("ssmkit info", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: print_info_usage(false); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError:
      if (parser.stopped_at_unknown()) print_info_usage(true);
      return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (args.model != nullptr) {
    if (args.mesh != nullptr) {
      std::fprintf(stderr, "ssmkit info: MESH or --model MODEL, not both\n");
      return kExitUsage;
    }
    return model_info(args);
  }
  if (args.mesh == nullptr) {
    std::fprintf(stderr, "ssmkit info: missing MESH\n");
    print_info_usage(true);
    return kExitUsage;
  }

  ssm::Diagnostics diag;
  ssm::TriangleMesh mesh;
  ssm::ReadReport read;
  if (ssm::read_mesh(args.mesh, &mesh, diag, args.read, &read) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit info: %s [%s]\n", diag.message(), ssm::status_name(diag.code()));
    return kExitDataError;
  }
  ssm::TopologyReport topo;
  if (ssm::compute_topology(mesh.view(), &topo, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit info: %s: %s [%s]\n", args.mesh, diag.message(),
                 ssm::status_name(diag.code()));
    return kExitDataError;
  }
  const ssm::BoundingBox box = ssm::bounding_box(mesh.view());
  const double area = ssm::surface_area(mesh.view());
  if (args.json) {
    print_json(args, mesh, read, topo, box, area);
  } else {
    print_text(args, mesh, read, topo, box, area);
  }
  return kExitOk;
}

}  // namespace ssmkit
