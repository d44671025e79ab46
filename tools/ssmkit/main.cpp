// ssmkit: the command-line program of the statistical-shape-model kernel. Subcommand dispatch;
// the commands live in their own files (commands.h).
#include <cstdio>
#include <cstring>

#include "commands.h"

namespace {

#ifndef SSM_VERSION_STRING_FROM_BUILD
#error "the build defines SSM_VERSION_STRING_FROM_BUILD (CMakeLists.txt)"
#endif

void print_usage(FILE* out) {
  std::fprintf(out,
               "usage: ssmkit <command> [options]\n"
               "       ssmkit --help | --version\n"
               "\n"
               "commands:\n"
               "  info MESH [--json]   counts, bounding box, area, topology and validation of a\n"
               "                       mesh (.ply .obj .stl .off .vtk .vtp)\n"
               "  distance A B [--json] [--roi-a F] [--roi-b F] [--colour OUT.ply]\n"
               "                       surface distance between two meshes (mean, median,\n"
               "                       RMS, Hausdorff, area beyond 2/3/4 mm; ASD/RMSD/MSD)\n"
               "  build --shapes LIST --out MODEL.ssm [--align KIND] [--modes K | --variance F]\n"
               "                       a shape model from corresponded meshes (GPA + PCA)\n"
               "  quality MODEL.ssm --shapes LIST [--json] [--plot OUT.png]\n"
               "                       compactness, generalization, specificity of a model\n"
               "  template --width MM --length MM --height MM --out TEMPLATE.stl [--model F]\n"
               "                       the cranial template from three caliper measurements\n"
               "  fit --target SCAN --out FITTED.stl [--model F] [--roi REGIONS] [--report R]\n"
               "                       the model fitted to a surface (eq. 6.2), Table 6.1 stats\n"
               "  isosurface --image VOLUME --level L --out MESH\n"
               "                       the surface {value = L} of a CT or MR volume\n"
               "                       (.nii .nii.gz .nrrd .nhdr .mha .mhd .inr .inr.gz)\n"
               "  diffuse --image IN --out OUT [--gradient OUT]\n"
               "                       nonlinear diffusion of a volume (Table 5.1 step 1)\n"
               "  segment-metrics SEGMENTATION REFERENCE [--label L] [--json]\n"
               "                       VOE, RVD, Dice, ASD/RMSSD/MSD of two label maps and\n"
               "                       the MICCAI 2007 liver scores\n"
               "  simulate-ct --labels MAP --out CT --truth TRUTH\n"
               "                       a simulated contrast CT of a real label map (liver)\n"
               "  segment --image CT --labels MAP --out SEGMENTATION [--reference TRUTH]\n"
               "                       the liver pipeline of Table 5.1, metrics per step\n"
               "  cut --mesh IN --landmarks L.json --out OUT\n"
               "                       a skull or head surface cut to the modelled neurocranium\n"
               "  xray --mesh IN --out PROJECTION.png [--picture P.png] [--view AXIS]\n"
               "                       the cone-beam X-ray thickness image (16-bit PNG) of a\n"
               "                       surface, its silhouette drawn over it\n"
               "  xray fit --silhouette S.png --camera C.json [--silhouette2 ... --camera2 ...]\n"
               "           --out FITTED.ply\n"
               "                       the model shape whose silhouettes match one or two\n"
               "                       X-ray silhouettes (the fitted mesh, a report, a picture)\n"
               "  xray drr --volume CT --out DRR.png [--picture P.png] [--view AXIS]\n"
               "                       the digitally reconstructed radiograph of a CT volume\n"
               "  xray study --dir MESHES [--table T.md]\n"
               "                       the Table 7.1 protocol (LI, LO, SO; one and two views)\n"
               "                       on a corresponded population\n"
               "  population --count N --seed S --out DIR [--pathologies]\n"
               "                       a synthetic infant neurocranium population with\n"
               "                       landmarks, regions and ground-truth correspondence\n"
               "  geodesic MESH --from P --to Q [--json] [--out PATH.ply|.obj]\n"
               "                       shortest geodesic between two surface points\n"
               "  correspond --complex K.json --reference R.ply --target T.ply --out C.ply\n"
               "                       correspondence by consistent decomposition and\n"
               "                       mean-value parameterization (or --targets LIST)\n"
               "  match --complex K.json --reference R.ply --target T.ply --out C.ply\n"
               "                       correspondence by variational matching (multi-level\n"
               "                       minimisation of the stretching, then as correspond)\n"
               "  convert IN OUT       a shape model between .ssm and Statismo / Scalismo .h5\n"
               "                       (format by extension; validated, written atomically)\n"
               "  build-default-model  rebuild the shipped infant neurocranium model\n"
               "  evaluate-model       template and scan-fit experiments on held-out and\n"
               "                       pathological generated skulls\n"
               "  template-study       templates from {HC, length, breadth} and the thesis's\n"
               "                       three vs the age/sex mean on held-out generated skulls\n"
               "  newborn-check        the model against the real newborn mean vault, scaled\n"
               "                       to each age by the normative growth curves\n"
               "  norms-check          the model's measurements against the published\n"
               "                       infant norms\n"
               "  defect-study         the reconstruction protocol (Sec. 6.3, Table 6.1):\n"
               "                       leave one out, remove a region, fit the rest\n"
               "\n"
               "Run 'ssmkit <command> --help' for a command's options.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    print_usage(stderr);
    return ssmkit::kExitUsage;
  }
  const char* command = argv[1];
  if (std::strcmp(command, "--help") == 0 || std::strcmp(command, "-h") == 0 ||
      std::strcmp(command, "help") == 0) {
    print_usage(stdout);
    return ssmkit::kExitOk;
  }
  if (std::strcmp(command, "--version") == 0) {
    std::printf("ssmkit %s\n", SSM_VERSION_STRING_FROM_BUILD);
    return ssmkit::kExitOk;
  }
  if (std::strcmp(command, "info") == 0) {
    return ssmkit::info_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "distance") == 0) {
    return ssmkit::distance_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "isosurface") == 0) {
    return ssmkit::isosurface_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "xray") == 0) {
    return ssmkit::xray_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "diffuse") == 0) {
    return ssmkit::diffuse_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "simulate-ct") == 0) {
    return ssmkit::simulate_ct_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "segment") == 0) {
    return ssmkit::segment_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "segment-metrics") == 0) {
    return ssmkit::segment_metrics_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "cut") == 0) {
    return ssmkit::cut_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "fit") == 0) {
    return ssmkit::fit_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "template") == 0) {
    return ssmkit::template_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "build") == 0) {
    return ssmkit::build_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "quality") == 0) {
    return ssmkit::quality_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "population") == 0) {
    return ssmkit::population_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "correspond") == 0) {
    return ssmkit::correspond_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "match") == 0) {
    return ssmkit::match_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "defect-study") == 0) {
    return ssmkit::defect_study_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "newborn-check") == 0) {
    return ssmkit::newborn_check_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "norms-check") == 0) {
    return ssmkit::norms_check_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "template-study") == 0) {
    return ssmkit::template_study_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "evaluate-model") == 0) {
    return ssmkit::evaluate_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "build-default-model") == 0) {
    return ssmkit::build_default_model_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "convert") == 0) {
    return ssmkit::convert_command(argc - 2, argv + 2);
  }
  if (std::strcmp(command, "geodesic") == 0) {
    return ssmkit::geodesic_command(argc - 2, argv + 2);
  }
  std::fprintf(stderr, "ssmkit: unknown command '%s' (see 'ssmkit --help')\n", command);
  return ssmkit::kExitUsage;
}
