// The files of a generated instance (format in docs/cranio-population.md):
//   <id>.ply              the cap mesh (mm, head frame)
//   <id>.landmarks.json   named landmarks: position, vertex id, on-surface flags
//   <id>.regions.json     the four sub-regions, per-face region labels, suture bands
//   <id>.truth.ply        ground truth only: the same triangles with every vertex at its
//                         canonical direction on the unit sphere (the parameter domain)
// All written atomically. Modelling code.
#pragma once

#include <string>

#include "core/diagnostics.h"
#include "core/status.h"
#include "population/population.h"

namespace ssm::cranio {

std::string landmarks_json(const Instance& instance, const char* mesh_file);
std::string regions_json(const Instance& instance, const char* mesh_file);
// The instance's tessellation on the unit sphere (vertex i = canonical direction of vertex i).
TriangleMesh canonical_mesh(const Instance& instance);
// A JSON object of the measurements (snake_case keys, mm).
std::string measurements_json(const Measurements& m);

// Writes the four files `<directory>/<id>.*`; kIo naming the file on failure.
Status write_instance_files(const Instance& instance, const char* directory, const char* id,
                            Diagnostics& diag);

// Reads a landmarks file written by landmarks_json (or by hand in that format): fills `out`
// with name, position, vertex id and the flags. kMalformed naming the problem and the offset.
Status read_landmarks_json(const char* path, std::vector<Landmark>* out, Diagnostics& diag);

}  // namespace ssm::cranio
