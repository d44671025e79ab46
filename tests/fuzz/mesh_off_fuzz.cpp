// libFuzzer target: read_mesh on .off files (the body is mesh_reader_fuzz.inc).
#define SSM_FUZZ_EXTENSION ".off"
#include "mesh_reader_fuzz.inc"
