// libFuzzer target: read_mesh on .ply files (the body is mesh_reader_fuzz.inc).
#define SSM_FUZZ_EXTENSION ".ply"
#include "mesh_reader_fuzz.inc"
