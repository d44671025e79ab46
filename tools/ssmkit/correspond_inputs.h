// Inputs of `ssmkit correspond` and `ssmkit build-default-model`: a mesh with named landmarks
// (the ssmkit-landmarks JSON of docs/cranio-population.md), turned into one surface point per
// vertex of a cell complex.
#pragma once

#include <string>
#include <vector>

#include "correspond/decompose.h"
#include "population/population.h"
#include "geodesic/surface_point.h"
#include "mesh/triangle_mesh.h"

namespace ssmkit {

// The surface point of each complex vertex, found by name among `landmarks`: an exact vertex
// landmark is that vertex; any other on-surface landmark is the closest surface point to its
// position. Returns false with `error` naming the missing or unusable landmark.
bool complex_landmark_points(const ssm::correspond::CellComplex& complex,
                             const std::vector<ssm::cranio::Landmark>& landmarks,
                             const ssm::TriangleMesh& mesh,
                             std::vector<ssm::geodesic::SurfacePoint>* points, std::string* error);

// "dir/x.ply" -> "dir/x" + suffix (e.g. ".landmarks.json", ".truth.ply").
std::string sibling_path(const std::string& mesh_path, const char* suffix);

}  // namespace ssmkit
