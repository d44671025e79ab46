// ssmkit simulate-ct --labels MAP --out CT --truth TRUTH [--seed S] [--noise HU] [--tumour MM]:
// a simulated contrast-enhanced CT of a real label map whose ground truth is that map
// (src/segment/simulated_ct.h has exactly how), e.g. of the liver of libcgal-demo.
#include <cstdio>
#include <string>

#include "commands.h"
#include "common/argument_parser.h"
#include "image/volume_io.h"
#include "segment/simulated_ct.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(out,
               "usage: ssmkit simulate-ct --labels MAP --out CT --truth TRUTH [--seed S]\n"
               "                          [--noise HU] [--tumour MM]\n"
               "\n"
               "A simulated portal-venous CT of a label map (255 liver, 127 a second organ,\n"
               "other labels vessels): body, fat and soft tissue, a tumour ball at the deepest\n"
               "liver voxel (--tumour radius, default 15 mm; 0 for none), a Gaussian PSF of\n"
               "1.5 voxels for partial volume, Gaussian noise (--noise SD, default 15 HU).\n"
               "CT is int16 HU; TRUTH is uint8 (1 liver, 2 tumour). Formats by name (.nii\n"
               ".nii.gz .nrrd .mha).\n");
}

}  // namespace

int simulate_ct_command(int argc, char** argv) {
  const char* labels_path = nullptr;
  const char* out = nullptr;
  const char* truth_path = nullptr;
  ssm::SimulatedCtOptions options;
  ssmtools::ArgumentParser parser;
  parser.value("--labels", &labels_path);
  parser.value("--out", &out);
  parser.value("--truth", &truth_path);
  parser.whole("--seed", 0, UINT64_MAX, &options.seed);
  parser.number("--noise", 0, 1000, &options.noise_sd);
  parser.number("--tumour", 0, 200, &options.tumour_radius);
  switch (parser.parse_or_report("ssmkit simulate-ct", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (labels_path == nullptr || out == nullptr || truth_path == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  ssm::Diagnostics diag;
  ssm::Image labels, ct, truth;
  ssm::SimulatedCtReport report;
  if (ssm::read_volume(labels_path, &labels, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit simulate-ct: %s\n", diag.message());
    return kExitDataError;
  }
  if (ssm::simulate_contrast_ct(labels, options, &ct, &truth, diag, &report) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit simulate-ct: %s: %s\n", labels_path, diag.message());
    return kExitDataError;
  }
  ssm::VolumeWriteOptions hu, label;
  hu.type = ssm::PixelType::kInt16;
  label.type = ssm::PixelType::kUInt8;
  if (ssm::write_volume(out, ct, diag, hu) != ssm::Status::kOk ||
      ssm::write_volume(truth_path, truth, diag, label) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit simulate-ct: %s\n", diag.message());
    return kExitDataError;
  }
  std::printf(
      "simulate-ct    %s: %zu x %zu x %zu voxels; liver %zu voxels, tumour r %.1f mm at (%.1f, "
      "%.1f, %.1f) mm, %zu voxels; truth %s\n",
      out, ct.size[0], ct.size[1], ct.size[2], report.liver_voxels, report.tumour_radius,
      report.tumour_center[0], report.tumour_center[1], report.tumour_center[2],
      report.tumour_voxels, truth_path);
  return kExitOk;
}

}  // namespace ssmkit
