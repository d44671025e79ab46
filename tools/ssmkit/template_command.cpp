// ssmkit template --width MM --length MM --height MM [--model FILE] --out template.stl ...
// ssmkit template --measure NAME=MM[:SD] --measure ... --out template.stl ...
// The main job: caliper and tape measurements of an infant head -> the most plausible healthy
// cranial template under the model (thesis Sec. 6.4), as an STL in millimetres for printing,
// with a JSON report, an uncertainty PLY and a picture. --width/--length/--height are the
// thesis's three; --measure takes any two or more of the registry
// (src/cranio/measurement_registry.h).
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "../common/output_paths.h"
#include "commands.h"
#include "common/argument_parser.h"
#include "core/arena.h"
#include "core/crc32c.h"
#include "core/diagnostics.h"
#include "core/file_io.h"
#include "cranio/measurement_registry.h"
#include "fit/measurement_fit.h"
#include "json_text.h"
#include "mesh/mesh_io.h"
#include "mesh/triangle_mesh.h"
#include "model/model_file.h"
#include "template_outputs.h"

namespace ssmkit {
namespace {

struct TemplateArguments {
  double measurement[3] = {NAN, NAN, NAN};
  const char* model = nullptr;
  std::string default_model;  // holds the found default model's path while `model` points at it
  const char* out = nullptr;
  const char* report = nullptr;
  const char* uncertainty = nullptr;
  const char* picture = nullptr;
  int age_months = -1;
  char sex = 0;
  ssm::fit::MeasurementOptions options;
  // --measure: the registry readings (count 0: the thesis set).
  ssm::fit::MeasurementInput readings[ssm::fit::kMaxSetMeasurements];
  int reading_count = 0;
  ssm::fit::MeasurementSetOptions set_options;
  bool head_frame = true;  // --frame head (default) or model
};

// "name=value" or "name=value:sd" -> a reading; prints why not.
bool parse_reading(const char* text, ssm::fit::MeasurementInput* out) {
  const char* equals = std::strchr(text, '=');
  if (equals == nullptr) {
    std::fprintf(stderr, "ssmkit template: --measure '%s': expected NAME=MM or NAME=MM:SD\n", text);
    return false;
  }
  const std::string name(text, equals);
  const int id = ssm::cranio::find_measurement(name);
  if (id < 0) {
    std::string known;
    for (int i = 0; i < ssm::cranio::kRegistryMeasurementCount; ++i) {
      known += std::string(i ? ", " : "") + ssm::cranio::measurement_definition(i)->name;
    }
    std::fprintf(stderr,
                 "ssmkit template: --measure '%s': unknown measurement '%s' (known: "
                 "%s)\n",
                 text, name.c_str(), known.c_str());
    return false;
  }
  std::string value(equals + 1), sd;
  const size_t colon = value.find(':');
  if (colon != std::string::npos) {
    sd = value.substr(colon + 1);
    value.resize(colon);
  }
  out->id = id;
  out->sd_mm = 0;
  std::string error;
  const std::string what = "--measure " + name;
  if (!ssmtools::parse_decimal_double(value.c_str(), -ssmtools::kNoBound, ssmtools::kNoBound,
                                      what.c_str(), &out->skin_mm, &error)) {
    std::fprintf(stderr, "ssmkit template: %s\n", error.c_str());
    return false;
  }
  const std::string sd_what = what + " SD";
  if (!sd.empty() &&
      !ssmtools::parse_decimal_double(sd.c_str(), 0, 100, sd_what.c_str(), &out->sd_mm, &error,
                                      ssmtools::Interval::kOpenBelow)) {
    std::fprintf(stderr, "ssmkit template: %s\n", error.c_str());
    return false;
  }
  return true;
}

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit template --width MM --length MM --height MM --out TEMPLATE.stl\n"
      "       ssmkit template --measure NAME=MM[:SD] --measure ... --out TEMPLATE.stl\n"
      "                       [--model FILE] [--soft-tissue MM] [--age-months N --sex F|M]\n"
      "                       [--report REPORT.json] [--uncertainty U.ply] [--picture P.png]\n"
      "\n"
      "The most plausible healthy cranial shape under the model with three caliper\n"
      "measurements taken at the skin (thesis Sec. 6.4):\n"
      "  --width MM       between the entries of both auditory canals (porion to porion)\n"
      "  --length MM      nasion to occiput\n"
      "  --height MM      vertex above the midpoint of the line between the auditory canals\n"
      "  --measure NAME=MM[:SD]  instead of the three: any two or more of the registry's\n"
      "                   measurements at the skin, each weighted by its reading SD (default\n"
      "                   the registry's): %s\n"
      "  --soft-tissue MM skin-to-bone thickness at every contact point, in [0, 30) mm\n"
      "                   (default %.1f mm: an assumption; no norm here measures infant scalp\n"
      "                   thickness)\n"
      "  --model FILE     an .ssm model with landmarks porion_left, porion_right, nasion,\n"
      "                   occiput (default: %s)\n"
      "  --age-months N, --sex F|M  condition the prior on the child's age and sex (head\n"
      "                   circumference from WHO 2006, cephalic index from the growth curves;\n"
      "                   the accepted ranges of circumference, breadth and length are their\n"
      "                   norms' at that age), and compare the predicted head circumference\n"
      "                   with the WHO 2006 centiles (warning outside the 3rd-97th)\n"
      "  --out FILE       the template, binary STL in millimetres (for printing)\n"
      "  --frame head|model  the frame of every output: the head frame of the template's\n"
      "                   landmarks (default; origin the porion midpoint, x lateral, y forward,\n"
      "                   z up) or the model's\n"
      "  --report FILE    JSON: inputs, model and checksum, results, uncertainty\n"
      "  --uncertainty FILE  PLY with the posterior SD per vertex (scalar and colour)\n"
      "  --picture FILE   PNG: front, side and top views coloured by uncertainty\n"
      "All files are written atomically, and none when the input is refused.\n",
      [] {
        static std::string names;
        for (int i = 0; i < ssm::cranio::kRegistryMeasurementCount; ++i) {
          const auto* d = ssm::cranio::measurement_definition(i);
          names += std::string(i ? ", " : "") + d->name + " (" + d->abbreviation + ")";
        }
        return names.c_str();
      }(),
      ssm::fit::kDefaultSoftTissueMm, default_model_for_help().c_str());
}

bool parse_number(const char* option, const char* text, double* out,
                  double min = -ssmtools::kNoBound, double max = ssmtools::kNoBound,
                  ssmtools::Interval interval = ssmtools::Interval::kClosed) {
  std::string error;
  if (!ssmtools::parse_decimal_double(text, min, max, option, out, &error, interval)) {
    std::fprintf(stderr, "ssmkit template: %s\n", error.c_str());
    return false;
  }
  return true;
}

bool parse(int argc, char** argv, TemplateArguments* args, int* exit_code) {
  *exit_code = kExitUsage;
  // Each handler prints its own message (parse_number, parse_reading), so *error stays empty.
  ssmtools::ArgumentParser parser;
  const char* const axes[3] = {"--width", "--length", "--height"};
  for (int k = 0; k < 3; ++k) {
    const char* flag = axes[k];
    parser.custom(flag, [args, k, flag](const char* text, std::string*) {
      return parse_number(flag, text, &args->measurement[k]);
    });
  }
  parser.custom("--soft-tissue", [args](const char* text, std::string*) {
    // The kernel's bound: a soft tissue of 30 mm or more is refused.
    double number = 0;
    if (!parse_number("--soft-tissue", text, &number, 0, 30, ssmtools::Interval::kOpenAbove)) {
      return false;
    }
    for (double& t : args->options.soft_tissue_mm) t = number;
    args->set_options.soft_tissue_mm = number;
    return true;
  });
  parser.custom("--measure", [args](const char* text, std::string*) {
    if (args->reading_count == ssm::fit::kMaxSetMeasurements) {
      std::fprintf(stderr, "ssmkit template: more than %d --measure\n",
                   ssm::fit::kMaxSetMeasurements);
      return false;
    }
    if (!parse_reading(text, &args->readings[args->reading_count])) return false;
    for (int r = 0; r < args->reading_count; ++r) {
      if (args->readings[r].id == args->readings[args->reading_count].id) {
        std::fprintf(stderr, "ssmkit template: --measure %s is given twice\n",
                     ssm::cranio::measurement_definition(args->readings[r].id)->name);
        return false;
      }
    }
    ++args->reading_count;
    return true;
  });
  parser.custom("--age-months", [args](const char* text, std::string*) {
    double number = 0;
    if (!parse_number("--age-months", text, &number)) return false;
    if (!(number >= 1 && number <= 24 && number == std::floor(number))) {
      std::fprintf(stderr,
                   "ssmkit template: --age-months %s: the WHO table covers whole "
                   "months 1..24\n",
                   text);
      return false;
    }
    args->age_months = static_cast<int>(number);
    return true;
  });
  parser.custom("--sex", [args](const char* text, std::string*) {
    if (std::strcmp(text, "F") != 0 && std::strcmp(text, "M") != 0) {
      std::fprintf(stderr, "ssmkit template: --sex '%s': expected F or M\n", text);
      return false;
    }
    args->sex = text[0];
    return true;
  });
  parser.custom("--frame", [args](const char* text, std::string*) {
    if (std::strcmp(text, "head") != 0 && std::strcmp(text, "model") != 0) {
      std::fprintf(stderr, "ssmkit template: --frame '%s': expected head or model\n", text);
      return false;
    }
    args->head_frame = std::strcmp(text, "head") == 0;
    return true;
  });
  parser.value("--model", &args->model);
  parser.value("--out", &args->out);
  parser.value("--report", &args->report);
  parser.value("--uncertainty", &args->uncertainty);
  parser.value("--picture", &args->picture);
  switch (parser.parse_or_report("ssmkit template", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp:
      usage(stdout);
      *exit_code = kExitOk;
      return false;
    case ssmtools::ArgumentParser::Outcome::kError: return false;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  const char* names[3] = {"--width", "--length", "--height"};
  int thesis_given = 0;
  for (int i = 0; i < 3; ++i) thesis_given += !std::isnan(args->measurement[i]);
  if (args->reading_count > 0 && thesis_given > 0) {
    std::fprintf(stderr,
                 "ssmkit template: --measure and --width/--length/--height do not go "
                 "together (use --measure porion_width=, nasion_occiput=, vertex_height=)\n");
    return false;
  }
  if (args->reading_count == 1) {
    std::fprintf(stderr,
                 "ssmkit template: one --measure is not enough: a template needs two "
                 "or more measurements\n");
    return false;
  }
  for (int i = 0; i < 3 && args->reading_count == 0; ++i) {
    if (std::isnan(args->measurement[i])) {
      std::fprintf(stderr, "ssmkit template: %s is required (mm), or two or more --measure\n",
                   names[i]);
      return false;
    }
  }
  if (args->out == nullptr) {
    std::fprintf(stderr, "ssmkit template: --out is required\n");
    return false;
  }
  if (ssm::mesh_format_from_path(args->out) != ssm::MeshFormat::kStl) {
    std::fprintf(stderr, "ssmkit template: --out %s: the template is written as STL (.stl)\n",
                 args->out);
    return false;
  }
  if (args->uncertainty != nullptr &&
      ssm::mesh_format_from_path(args->uncertainty) != ssm::MeshFormat::kPly) {
    std::fprintf(stderr, "ssmkit template: --uncertainty %s: expected a .ply file\n",
                 args->uncertainty);
    return false;
  }
  if ((args->age_months >= 0) != (args->sex != 0)) {
    std::fprintf(stderr, "ssmkit template: --age-months and --sex go together\n");
    return false;
  }
  if (args->model == nullptr) {
    if (!resolve_default_model("ssmkit template", &args->default_model)) {
      *exit_code = kExitDataError;
      return false;
    }
    args->model = args->default_model.c_str();
  }
  ssm_tools::PathUses paths;
  paths.input("--model", args->model);
  paths.output("--out", args->out);
  paths.output("--report", args->report);
  paths.output("--uncertainty", args->uncertainty);
  paths.output("--picture", args->picture);
  std::string collision;
  if (!paths.check(&collision)) {
    std::fprintf(stderr, "ssmkit template: %s\n", collision.c_str());
    return false;
  }
  return true;
}

}  // namespace

int template_command(int argc, char** argv) {
  TemplateArguments args;
  int exit_code = kExitUsage;
  if (!parse(argc, argv, &args, &exit_code)) return exit_code;

  ssm::Diagnostics diag;
  std::vector<std::byte> bytes;
  ssm::model::ModelView view;
  if (ssm::model::read_file_bytes(args.model, &bytes, diag) != ssm::Status::kOk ||
      ssm::model::open_model_view(bytes, &view, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit template: model %s: %s\n", args.model, diag.message());
    return kExitDataError;
  }
  std::vector<std::byte> workspace(ssm::fit::MeasurementFitter::workspace_bytes(view));
  ssm::Arena arena(workspace.data(), workspace.size());
  ssm::fit::MeasurementFitter fitter;
  if (fitter.init(view, arena, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit template: model %s: %s\n", args.model, diag.message());
    return kExitDataError;
  }
  // Age and sex condition the prior (and give the WHO band).
  const ssm::cranio::WhoSex sex = args.sex == 'M'   ? ssm::cranio::WhoSex::kMale
                                  : args.sex == 'F' ? ssm::cranio::WhoSex::kFemale
                                                    : ssm::cranio::WhoSex::kUnknown;
  args.options.age_months = args.set_options.age_months = args.age_months;
  args.options.sex = args.set_options.sex = sex;
  TemplateResult result;
  result.weights.resize(view.mode_count);
  result.from_set = args.reading_count > 0;
  const ssm::Status solved =
      result.from_set
          ? fitter.solve_set(std::span<const ssm::fit::MeasurementInput>(
                                 args.readings, static_cast<size_t>(args.reading_count)),
                             args.set_options, result.weights, &result.set_fit, diag)
          : fitter.solve(args.measurement, args.options, result.weights, &result.fit, diag);
  if (solved != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit template: %s\n", diag.message());
    return kExitDataError;
  }
  result.mesh.positions.resize(3 * size_t{view.point_count});
  result.sd.resize(view.point_count);
  if (fitter.vertices(result.mesh.positions, diag) != ssm::Status::kOk ||
      fitter.posterior_sd(result.sd, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit template: %s\n", diag.message());
    return kExitDataError;
  }
  result.mesh.triangles.assign(view.triangles.begin(), view.triangles.end());
  result.model_path = args.model;
  result.model_crc32c = ssm::crc32c(bytes.data(), bytes.size());
  result.model_name = std::string(view.metadata_value("name"));
  result.options = args.options;
  result.set_options = args.set_options;
  result.head_frame_output = args.head_frame;
  result.age_months = args.age_months;
  result.sex = args.sex;
  if (!describe_template(view, &result)) return kExitDataError;

  if (!write_template_outputs(args.out, args.report, args.uncertainty, args.picture, result)) {
    return kExitDataError;
  }
  print_template_summary(result, args.out);
  return kExitOk;
}

}  // namespace ssmkit
