// The ssmkit subcommands. Each takes the arguments after its name and returns the exit status:
// 0 success, 1 data error (unreadable or invalid input), 2 usage error. Errors go to stderr and
// name the file and the problem; results go to stdout.
#pragma once

namespace ssmkit {

inline constexpr int kExitOk = 0;
inline constexpr int kExitDataError = 1;
inline constexpr int kExitUsage = 2;

int info_command(int argc, char** argv);
int xray_command(int argc, char** argv);
int xray_fit_command(int argc, char** argv);
int xray_study_command(int argc, char** argv);
int xray_pathology_study_command(int argc, char** argv);
int xray_drr_command(int argc, char** argv);
int xray_skull_volume_command(int argc, char** argv);
int distance_command(int argc, char** argv);
int build_command(int argc, char** argv);
int quality_command(int argc, char** argv);
int template_command(int argc, char** argv);
int fit_command(int argc, char** argv);
int population_command(int argc, char** argv);
int geodesic_command(int argc, char** argv);
int correspond_command(int argc, char** argv);
int match_command(int argc, char** argv);
int build_default_model_command(int argc, char** argv);
int evaluate_command(int argc, char** argv);
int template_study_command(int argc, char** argv);
int defect_study_command(int argc, char** argv);
int convert_command(int argc, char** argv);
int isosurface_command(int argc, char** argv);
int diffuse_command(int argc, char** argv);
int segment_metrics_command(int argc, char** argv);
int simulate_ct_command(int argc, char** argv);
int segment_command(int argc, char** argv);
int cut_command(int argc, char** argv);
int newborn_check_command(int argc, char** argv);
int norms_check_command(int argc, char** argv);
void print_info_usage(bool to_stderr);

}  // namespace ssmkit
