// ssmkit diffuse --image IN --out OUT [--sigma S] [--time T] [--step DT] [--lambda L]
// [--gradient OUT]: nonlinear isotropic diffusion of a CT or MR volume (eq. 5.3-5.4,
// src/image/diffusion.h); by default the two passes of Table 5.1 step 1 (t = 30, dt = 5,
// lambda = 10 of eq. 5.4, i.e. 3.16 HU/mm, sigma 3 then 1). The output is float32 in the format of
// its name.
#include <chrono>
#include <cstdio>
#include <string>

#include "commands.h"
#include "common/argument_parser.h"
#include "image/diffusion.h"
#include "image/volume_io.h"

namespace ssmkit {
namespace {

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit diffuse --image IN --out OUT [--sigma S] [--time T] [--step DT]\n"
      "                      [--lambda L] [--gradient OUT]\n"
      "\n"
      "Nonlinear isotropic diffusion (Weickert's diffusivity, AOS scheme) of a 3-D\n"
      "volume (.nii .nii.gz .nrrd .nhdr .mha .mhd .inr .inr.gz). Without --sigma:\n"
      "the two passes of Table 5.1 step 1 (t 30, dt 5, sigma 3 then 1 mm, lambda 10\n"
      "of eq. 5.4, a squared gradient: 3.16 HU/mm). With --sigma: one pass with the\n"
      "given parameters (defaults t 30, dt 5, lambda 3.16; --lambda is a gradient\n"
      "in intensity per mm). OUT (.nii .nii.gz .nrrd .mha) is float32; --gradient also writes\n"
      "the gradient magnitude of the result.\n");
}

}  // namespace

int diffuse_command(int argc, char** argv) {
  const char* in = nullptr;
  const char* out = nullptr;
  const char* gradient_out = nullptr;
  double sigma = -1;
  ssm::DiffusionParameters one_pass = ssm::table51_pass(1);  // t, dt, lambda of Table 5.1
  ssmtools::ArgumentParser parser;
  parser.value("--image", &in);
  parser.value("--out", &out);
  parser.value("--gradient", &gradient_out);
  parser.number("--sigma", 0, 1e3, &sigma);
  parser.number("--time", 1e-6, 1e6, &one_pass.time);
  parser.number("--step", 1e-6, 1e6, &one_pass.time_step);
  parser.number("--lambda", 1e-9, 1e9, &one_pass.lambda);
  switch (parser.parse_or_report("ssmkit diffuse", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError: return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (in == nullptr || out == nullptr) {
    usage(stderr);
    return kExitUsage;
  }
  ssm::Diagnostics diag;
  ssm::Image image;
  if (ssm::read_volume(in, &image, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit diffuse: %s\n", diag.message());
    return kExitDataError;
  }
  ssm::ThreadPool pool;
  if (pool.start(0, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit diffuse: %s\n", diag.message());
    return kExitDataError;
  }
  const auto start = std::chrono::steady_clock::now();
  const bool table = sigma < 0;
  for (int pass = 1; pass <= (table ? 2 : 1); ++pass) {
    ssm::DiffusionParameters p = one_pass;
    if (table) {
      p = ssm::table51_pass(pass);
    } else {
      p.sigma = sigma;
    }
    if (ssm::diffuse(&image, p, diag, &pool) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit diffuse: %s: %s\n", in, diag.message());
      return kExitDataError;
    }
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (ssm::write_volume(out, image, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit diffuse: %s\n", diag.message());
    return kExitDataError;
  }
  if (gradient_out != nullptr) {
    ssm::Image gradient;
    if (ssm::gradient_magnitude(image, &gradient, diag, &pool) != ssm::Status::kOk ||
        ssm::write_volume(gradient_out, gradient, diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit diffuse: %s\n", diag.message());
      return kExitDataError;
    }
  }
  std::printf("diffuse        %s: %zu x %zu x %zu voxels, %s, %.1f s on %u threads\n", out,
              image.size[0], image.size[1], image.size[2],
              table ? "Table 5.1 step 1 (two passes)" : "one pass", seconds, pool.size());
  return kExitOk;
}

}  // namespace ssmkit
