// ssmkit segment-metrics SEGMENTATION REFERENCE [--label L] [--json]: the volumetric overlap
// error, relative volume difference, Dice and the average / RMS / maximum symmetric surface
// distances between two label maps on one grid, with the MICCAI 2007 liver challenge's scores
// (src/segment/label_metrics.h; Lamecker 2008, Table 5.2).
#include <cstdio>
#include <string>
#include <vector>

#include "commands.h"
#include "common/argument_parser.h"
#include "image/volume_io.h"
#include "json_text.h"
#include "segment/label_metrics.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(out,
               "usage: ssmkit segment-metrics SEGMENTATION REFERENCE [--label L] [--json]\n"
               "\n"
               "Compares two label maps on the same grid (.nii .nii.gz .nrrd .nhdr .mha .mhd\n"
               ".inr .inr.gz): volumetric overlap error, relative volume difference, Dice,\n"
               "average / RMS / maximum symmetric surface distance (border voxels, mm) and\n"
               "the MICCAI 2007 scores (75 = the second human rater).\n"
               "  --label L   the object is the voxels equal to L (default: every non-zero)\n"
               "  --json      one JSON object on stdout\n");
}

}  // namespace

int segment_metrics_command(int argc, char** argv) {
  std::vector<const char*> positional;
  double label = -1;
  bool json = false;
  ssmtools::ArgumentParser parser;
  parser.positional([&positional](const char* text, std::string*) {
    positional.push_back(text);
    return true;
  });
  parser.number("--label", 0, 1e9, &label);
  parser.flag("--json", &json);
  switch (parser.parse_or_report("ssmkit segment-metrics", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (positional.size() != 2) {
    usage(stderr);
    return kExitUsage;
  }
  if (label >= 0 && label != static_cast<double>(static_cast<int>(label))) {
    std::fprintf(stderr, "ssmkit segment-metrics: --label %g is not a whole number\n", label);
    return kExitUsage;
  }
  ssm::Diagnostics diag;
  ssm::Image maps[2];
  for (int i = 0; i < 2; ++i) {
    if (ssm::read_volume(positional[static_cast<size_t>(i)], &maps[i], diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit segment-metrics: %s\n", diag.message());
      return kExitDataError;
    }
  }
  ssm::LabelMetrics m;
  if (ssm::compare_label_maps(maps[0], maps[1], static_cast<int>(label), &m, diag) !=
      ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit segment-metrics: %s against %s: %s\n", positional[0],
                 positional[1], diag.message());
    return kExitDataError;
  }
  if (json) {
    std::printf(
        "{\"segmentation\": %s, \"reference\": %s, \"segmentation_voxels\": %zu, "
        "\"reference_voxels\": %zu, \"volume_overlap_error_percent\": %s, "
        "\"relative_volume_difference_percent\": %s, \"dice\": %s, \"average_distance_mm\": %s, "
        "\"rms_distance_mm\": %s, \"maximum_distance_mm\": %s, \"scores\": {\"voe\": %s, "
        "\"rvd\": %s, \"asd\": %s, \"rmssd\": %s, \"msd\": %s, \"total\": %s}}\n",
        json_string(positional[0]).c_str(), json_string(positional[1]).c_str(),
        m.segmentation_voxels, m.reference_voxels, json_number(m.volume_overlap_error).c_str(),
        json_number(m.relative_volume_difference).c_str(), json_number(m.dice).c_str(),
        json_number(m.average_distance).c_str(), json_number(m.rms_distance).c_str(),
        json_number(m.maximum_distance).c_str(), json_number(m.voe_score).c_str(),
        json_number(m.rvd_score).c_str(), json_number(m.asd_score).c_str(),
        json_number(m.rmssd_score).c_str(), json_number(m.msd_score).c_str(),
        json_number(m.total_score).c_str());
    return kExitOk;
  }
  std::printf("segmentation   %s: %zu voxels\n", positional[0], m.segmentation_voxels);
  std::printf("reference      %s: %zu voxels\n", positional[1], m.reference_voxels);
  std::printf("                      value   score\n");
  std::printf("overlap error    %9.2f %%  %6.1f\n", m.volume_overlap_error, m.voe_score);
  std::printf("volume diff.     %9.2f %%  %6.1f\n", m.relative_volume_difference, m.rvd_score);
  std::printf("avg. distance    %8.2f mm  %6.1f\n", m.average_distance, m.asd_score);
  std::printf("RMS distance     %8.2f mm  %6.1f\n", m.rms_distance, m.rmssd_score);
  std::printf("max. distance    %8.2f mm  %6.1f\n", m.maximum_distance, m.msd_score);
  std::printf("Dice             %10.4f\n", m.dice);
  std::printf("total score                 %6.1f  (75 = the second human rater)\n", m.total_score);
  return kExitOk;
}

}  // namespace ssmkit
