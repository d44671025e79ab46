// libFuzzer target: read_mesh on .obj files (the body is mesh_reader_fuzz.inc).
#define SSM_FUZZ_EXTENSION ".obj"
#include "mesh_reader_fuzz.inc"
