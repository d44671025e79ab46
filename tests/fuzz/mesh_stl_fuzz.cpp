// libFuzzer target: read_mesh on .stl files (the body is mesh_reader_fuzz.inc).
#define SSM_FUZZ_EXTENSION ".stl"
#include "mesh_reader_fuzz.inc"
