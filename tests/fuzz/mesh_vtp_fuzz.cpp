// libFuzzer target: read_mesh on VTK XML .vtp files (the body is mesh_reader_fuzz.inc).
#define SSM_FUZZ_EXTENSION ".vtp"
#include "mesh_reader_fuzz.inc"
