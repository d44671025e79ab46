// libFuzzer target: read_mesh on legacy .vtk files (the body is mesh_reader_fuzz.inc).
#define SSM_FUZZ_EXTENSION ".vtk"
#include "mesh_reader_fuzz.inc"
