// ssmkit build --shapes LIST --out MODEL.ssm [--align KIND] [--modes K | --variance F] ...
// Builds a statistical shape model from corresponded meshes: generalized Procrustes alignment
// (Alg. 4.1), PCA (Alg. 4.2), written as an .ssm file (docs/model-format.md).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <string_view>

#include "../common/output_paths.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "json_text.h"
#include "model/model_builder.h"
#include "model/model_file.h"
#include "shape_list.h"

namespace ssmkit {
namespace {

struct BuildArguments {
  const char* shapes = nullptr;
  const char* out = nullptr;
  const char* align = "similarity";
  const char* date = nullptr;
  std::string date_text;  // --date as stored
  long modes = 0;
  double variance = 1.0;
  bool variance_given = false;
  bool json = false;
};

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit build --shapes LIST --out MODEL.ssm [--align KIND]\n"
      "                    [--modes K | --variance F] [--date DATE] [--json]\n"
      "\n"
      "Builds a statistical shape model from corresponded meshes (same vertex count and\n"
      "triangles): generalized Procrustes alignment, then PCA. The model keeps the first\n"
      "mesh's triangles. The file is written atomically.\n"
      "\n"
      "  --shapes LIST     a text file naming one mesh per line (.ply .obj .stl .off);\n"
      "                    '#' starts a comment; relative paths are relative to LIST\n"
      "  --out MODEL.ssm   the model file to write\n"
      "  --align KIND      similarity (default), rigid, affine, or none (already aligned)\n"
      "  --modes K         keep at most K modes\n"
      "  --variance F      keep the fewest modes holding at least fraction F (0 < F <= 1)\n"
      "                    of the total variance (default 1: every mode)\n"
      "  --date DATE       the build date stored in the file: YYYY-MM-DD or\n"
      "                    YYYY-MM-DDTHH:MM:SSZ (UTC), or @SECONDS since 1970 (stored as the\n"
      "                    latter); default SOURCE_DATE_EPOCH if set, else now; fix it for a\n"
      "                    reproducible file\n"
      "  --json            print the build report as JSON\n");
}

constexpr uint64_t kLastEpochSecond = 253402300799;  // 9999-12-31T23:59:59Z

std::string iso_from_epoch(uint64_t seconds) {
  const std::time_t time = static_cast<std::time_t>(seconds);
  std::tm utc{};
  gmtime_r(&time, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

// --date: a calendar date YYYY-MM-DD, a UTC time YYYY-MM-DDTHH:MM:SSZ (years 1970..9999, real
// days of the month, leap years), or @SECONDS (decimal, converted to the second form). Anything
// else ("yesterday", "2024-02-30", "2024-1-5") is refused.
bool parse_date(const char* text, std::string* out, std::string* error) {
  const std::string_view s(text);
  if (!s.empty() && s[0] == '@') {
    uint64_t seconds = 0;
    if (!ssmtools::parse_decimal_uint(s.substr(1), 0, kLastEpochSecond, "--date @SECONDS", &seconds,
                                      error)) {
      return false;
    }
    *out = iso_from_epoch(seconds);
    return true;
  }
  const auto field = [&](size_t at, size_t width, int* value) {
    if (at + width > s.size()) return false;
    int v = 0;
    for (size_t i = at; i < at + width; ++i) {
      if (s[i] < '0' || s[i] > '9') return false;
      v = v * 10 + (s[i] - '0');
    }
    *value = v;
    return true;
  };
  int year = 0, month = 0, day = 0, hour = 0, minute = 0, second = 0;
  const bool date = s.size() >= 10 && field(0, 4, &year) && s[4] == '-' && field(5, 2, &month) &&
                    s[7] == '-' && field(8, 2, &day);
  const bool time = s.size() == 20 && s[10] == 'T' && field(11, 2, &hour) && s[13] == ':' &&
                    field(14, 2, &minute) && s[16] == ':' && field(17, 2, &second) && s[19] == 'Z';
  if (!date || (s.size() != 10 && !time)) {
    *error = std::string("--date '") + text +
             "' is not a date (YYYY-MM-DD, YYYY-MM-DDTHH:MM:SSZ or @SECONDS)";
    return false;
  }
  static const int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  const int days = month >= 1 && month <= 12 ? kDays[month - 1] + (month == 2 && leap) : 0;
  if (year < 1970 || days == 0 || day < 1 || day > days || hour > 23 || minute > 59 ||
      second > 59) {
    *error = std::string("--date '") + text + "' is not a real date and time in 1970..9999";
    return false;
  }
  *out = s;
  return true;
}

bool parse(int argc, char** argv, BuildArguments* args, int* exit_code) {
  *exit_code = kExitUsage;
  ssmtools::ArgumentParser parser;
  parser.flag("--json", &args->json);
  parser.value("--shapes", &args->shapes);
  parser.value("--out", &args->out);
  parser.value("--align", &args->align);
  parser.custom("--date", [args](const char* text, std::string* error) {
    return parse_date(text, &args->date_text, error);
  });
  parser.whole("--modes", 1, 100000, &args->modes);
  parser.custom("--variance", [args](const char* text, std::string* error) {
    args->variance_given = true;
    return ssmtools::parse_decimal_double(text, 0, 1, "--variance (a fraction)", &args->variance,
                                          error, ssmtools::Interval::kOpenBelow);
  });
  switch (parser.parse_or_report("ssmkit build", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp:
      usage(stdout);
      *exit_code = kExitOk;
      return false;
    case ssmtools::ArgumentParser::Outcome::kError: return false;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (!args->date_text.empty()) args->date = args->date_text.c_str();
  if (args->shapes == nullptr || args->out == nullptr) {
    usage(stderr);
    return false;
  }
  if (args->modes > 0 && args->variance_given) {
    std::fprintf(stderr, "ssmkit build: give --modes or --variance, not both\n");
    return false;
  }
  return true;
}

// SOURCE_DATE_EPOCH (reproducible-builds.org) as ISO 8601, or "" when unset.
std::string source_date() {
  const char* epoch = std::getenv("SOURCE_DATE_EPOCH");
  if (epoch == nullptr || *epoch == '\0') return {};
  uint64_t seconds = 0;
  if (!ssmtools::parse_decimal_uint(epoch, 0, kLastEpochSecond, "SOURCE_DATE_EPOCH", &seconds,
                                    nullptr)) {
    return {};
  }
  return iso_from_epoch(seconds);
}

}  // namespace

int build_command(int argc, char** argv) {
  BuildArguments args;
  int exit_code = kExitUsage;
  if (!parse(argc, argv, &args, &exit_code)) return exit_code;

  ssm::model::BuildOptions options;
  if (std::strcmp(args.align, "none") == 0) {
    options.align = false;
  } else if (std::strcmp(args.align, "similarity") == 0) {
    options.alignment.kind = ssm::model::TransformKind::kSimilarity;
  } else if (std::strcmp(args.align, "rigid") == 0) {
    options.alignment.kind = ssm::model::TransformKind::kRigid;
  } else if (std::strcmp(args.align, "affine") == 0) {
    options.alignment.kind = ssm::model::TransformKind::kAffine;
  } else {
    std::fprintf(stderr,
                 "ssmkit build: --align '%s': expected similarity, rigid, affine or "
                 "none\n",
                 args.align);
    return kExitUsage;
  }
  options.pca.max_modes = static_cast<size_t>(args.modes);
  options.pca.variance_fraction = args.variance;
  options.builder = "ssmkit build";
  options.date = args.date != nullptr ? std::string(args.date) : source_date();

  {
    ssm_tools::PathUses paths;
    paths.input("--shapes", args.shapes);
    paths.output("--out", args.out);
    if (!ssm_tools::paths_are_distinct("ssmkit build", paths)) return kExitUsage;
  }
  ShapeSet set;
  if (!load_shape_list("build", args.shapes, &set)) return kExitDataError;
  options.inputs = set.paths;
  {
    // The model must not replace one of the shapes it is built from.
    ssm_tools::PathUses paths;
    for (const std::string& shape : set.paths) paths.input("a shape of --shapes:", shape);
    paths.output("--out", args.out);
    if (!ssm_tools::paths_are_distinct("ssmkit build", paths)) return kExitUsage;
  }

  ssm::Diagnostics diag;
  ssm::model::ModelContents model;
  ssm::model::BuildReport report;
  if (ssm::model::build_model(set.shapes, set.triangles, options, &model, &report, diag) !=
          ssm::Status::kOk ||
      ssm::model::write_model_file(args.out, model, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit build: %s\n", diag.message());
    return kExitDataError;
  }

  if (args.json) {
    std::printf(
        "{\"version\": %s, \"model\": %s, \"shapes\": %zu, \"points\": %u, "
        "\"triangles\": %zu, \"alignment\": %s, \"alignment_iterations\": %d, "
        "\"pca_route\": %s, \"rank\": %zu, \"modes\": %zu, \"variance_kept\": %s, "
        "\"seconds_alignment\": %s, \"seconds_pca\": %s}\n",
        json_string(SSM_VERSION_STRING_FROM_BUILD).c_str(), json_string(args.out).c_str(),
        set.shapes.size(), model.point_count, model.triangles.size() / 3,
        json_string(args.align).c_str(), report.alignment_iterations,
        json_string(ssm::model::pca_route_name(report.pca_route)).c_str(), report.rank,
        report.modes, json_number(report.variance_kept).c_str(),
        json_number(report.seconds_alignment).c_str(), json_number(report.seconds_pca).c_str());
  } else {
    std::printf("model          %s\n", args.out);
    std::printf("shapes         %zu of %u points, %zu triangles\n", set.shapes.size(),
                model.point_count, model.triangles.size() / 3);
    std::printf("alignment      %s (%d iterations, %.3f s)\n", args.align,
                report.alignment_iterations, report.seconds_alignment);
    std::printf(
        "pca            %s route, rank %zu, %zu modes kept holding %.2f%% of the "
        "variance (%.3f s)\n",
        ssm::model::pca_route_name(report.pca_route), report.rank, report.modes,
        100 * report.variance_kept, report.seconds_pca);
  }
  return kExitOk;
}

}  // namespace ssmkit
