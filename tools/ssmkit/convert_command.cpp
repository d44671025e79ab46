// ssmkit convert IN OUT: a shape model between ssmkit's .ssm and Statismo / Scalismo's .h5, the
// format of each side chosen by its extension (src/statismo/statismo_file.h has the mapping).
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "../common/output_paths.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "model/model_file.h"
#include "statismo/statismo_file.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit convert IN OUT\n"
      "\n"
      "Converts a shape model between .ssm (ssmkit) and .h5 (Statismo 0.9, as Scalismo reads\n"
      "and writes it); each side's format comes from its extension (.ssm or .h5). The model is\n"
      "validated on reading; OUT is written atomically (a temporary file, then a rename).\n"
      "Landmarks, regions and metadata travel in an extra /ssmkit group that Scalismo ignores,\n"
      "so .ssm -> .h5 -> .ssm gives the same bytes. Statismo .h5 files read: triangle meshes\n"
      "(POLYGON_MESH) and point sets (POINT_SET), versions 0.8, 0.9 and 1.x.\n"
      "\n"
      "  IN    the model to read (.ssm or .h5)\n"
      "  OUT   the model to write (.ssm or .h5)\n");
}

bool is_ssm(const char* path) {
  const size_t length = std::strlen(path);
  return length >= 4 && std::strcmp(path + length - 4, ".ssm") == 0;
}

}  // namespace

int convert_command(int argc, char** argv) {
  std::vector<const char*> positional;
  ssmtools::ArgumentParser parser;
  parser.unknown_word("option");
  parser.positional([&positional](const char* text, std::string*) {
    positional.push_back(text);
    return true;
  });
  switch (parser.parse_or_report("ssmkit convert", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: usage(stderr); return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (positional.size() != 2) {
    std::fprintf(stderr, "ssmkit convert: expected IN and OUT, got %zu argument(s)\n",
                 positional.size());
    usage(stderr);
    return kExitUsage;
  }
  const char* in = positional[0];
  const char* out = positional[1];
  for (const char* path : {in, out}) {
    if (!is_ssm(path) && !ssm::statismo::has_statismo_extension(path)) {
      std::fprintf(stderr, "ssmkit convert: %s: unknown model format (use .ssm or .h5)\n", path);
      return kExitUsage;
    }
  }
  ssm_tools::PathUses uses;
  uses.input("IN", in);
  uses.output("OUT", out);
  std::string clash;
  if (!uses.check(&clash)) {
    std::fprintf(stderr, "ssmkit convert: %s\n", clash.c_str());
    return kExitUsage;
  }

  ssm::Diagnostics diag;
  ssm::model::ModelContents contents;
  if (ssm::statismo::has_statismo_extension(in)) {
    if (ssm::statismo::read_statismo_file(in, &contents, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit convert: %s\n", diag.message());
      return kExitDataError;
    }
  } else {
    std::vector<std::byte> bytes;
    ssm::model::ModelView view;
    if (ssm::model::read_file_bytes(in, &bytes, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit convert: %s\n", diag.message());
      return kExitDataError;
    }
    if (ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit convert: %s: %s\n", in, diag.message());
      return kExitDataError;
    }
    contents = ssm::model::contents_from_view(view);
  }

  const ssm::Status written = ssm::statismo::has_statismo_extension(out)
                                  ? ssm::statismo::write_statismo_file(out, contents, diag)
                                  : ssm::model::write_model_file(out, contents, diag);
  if (written != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit convert: %s\n", diag.message());
    return kExitDataError;
  }
  std::printf("%s -> %s: %u points, %u modes, %zu triangles, %zu landmarks, %zu regions\n", in, out,
              contents.point_count, contents.mode_count(), contents.triangles.size() / 3,
              contents.landmarks.size(), contents.regions.size());
  return kExitOk;
}

}  // namespace ssmkit
