// Topology of a triangle mesh: edges, boundary loops, connected components, Euler characteristic
// and genus. No OpenMesh; works on the flat arrays.
//
// Definitions used (so the numbers can be checked by hand):
//  - Vertices counted are the vertices referenced by at least one face; unreferenced vertices are
//    reported separately and belong to no component.
//  - An edge is an unordered vertex pair that is a side of at least one face (sides of collapsed
//    faces with a repeated index, a == b, are not edges). A boundary edge has exactly one face.
//  - Boundary loops: the boundary edges chained into cycles through shared vertices. Where a
//    vertex has more than two boundary edges (two holes touching), the walk picks any unused edge,
//    so the loop count is still the number of cycles but their split is arbitrary.
//  - Connected components: faces are connected when they share a vertex (not only an edge), so
//    two surfaces touching in one vertex are one component.
//  - Euler characteristic chi = V - E + F, overall and per component.
//  - Genus per component: g = (2 - chi - b) / 2 with b its boundary loops, defined only for a
//    component whose edges all have one or two faces and that is orientable; otherwise undefined.
//    The overall genus is the sum over components, defined when every component's is; then
//    chi = sum over components of (2 - 2 g - b).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace ssm {

struct ComponentTopology {
  size_t vertices = 0;
  size_t edges = 0;
  size_t faces = 0;
  size_t boundary_loops = 0;
  int64_t euler_characteristic = 0;
  bool edge_manifold = true;  // every edge has one or two faces
  bool orientable = true;     // faces can be oriented consistently (checked over manifold edges)
  bool genus_defined = false;
  int64_t genus = 0;  // meaningful when genus_defined
};

struct TopologyReport {
  size_t vertices = 0;  // referenced by faces
  size_t unreferenced_vertices = 0;
  size_t edges = 0;
  size_t faces = 0;
  size_t boundary_edges = 0;
  size_t non_manifold_edges = 0;
  std::vector<std::vector<uint32_t>> boundary_loops;  // vertex cycles (first vertex not repeated)
  std::vector<ComponentTopology> components;
  int64_t euler_characteristic = 0;
  bool genus_defined = false;
  int64_t genus = 0;  // sum over components, meaningful when genus_defined

  bool closed() const { return boundary_edges == 0; }
};

// Requires every index < vertex count (kInvalidArgument otherwise, naming the face).
Status compute_topology(MeshView mesh, TopologyReport* report, Diagnostics& diag);

}  // namespace ssm
