// The whole correspondence pipeline over a population that shares one cell complex:
// decompose every mesh along its geodesic cuts, average the base domains over all of them,
// parameterize every cell, and resample every mesh with the topology of mesh 0 (the reference,
// as cut). The resampled shapes are in correspondence vertex for vertex and go straight into
// model building. Meshes are processed in parallel. Modelling code.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "correspond/correspondence_map.h"
#include "correspond/decompose.h"
#include "geodesic/surface_point.h"
#include "mesh/triangle_mesh.h"

namespace ssm::correspond {

struct PopulationCorrespondenceOptions {
  DecomposeOptions decompose;
  unsigned threads = 0;  // 0: all cores
};

struct PopulationCorrespondence {
  std::vector<Decomposition> decompositions;  // per input mesh; [0] is the reference
  BaseDomains domains;
  std::vector<ParameterizedMesh> parameterized;
  // Per input mesh: its points at the reference cut mesh's vertices (3 floats each), and where
  // each reference vertex landed on the mesh's own cut mesh. Mesh 0 maps onto itself.
  std::vector<std::vector<float>> resampled;
  std::vector<std::vector<MappedPoint>> mapped;
  double seconds_decompose = 0, seconds_parameterize = 0, seconds_map = 0;

  const TriangleMesh& reference_mesh() const { return decompositions[0].mesh; }
};

// meshes[i] with landmarks[i] (one surface point per complex vertex, in complex order).
// Errors name the mesh index (the caller adds its file name) and the failing step.
[[nodiscard]] Status correspond_population(
    std::span<const TriangleMesh* const> meshes,
    std::span<const std::vector<geodesic::SurfacePoint>> landmarks, const CellComplex& complex,
    const PopulationCorrespondenceOptions& options, PopulationCorrespondence* out,
    Diagnostics& diag, size_t* failed_mesh = nullptr);

}  // namespace ssm::correspond
