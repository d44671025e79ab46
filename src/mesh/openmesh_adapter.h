// TriangleMesh <-> OpenMesh::TriMesh_ArrayKernelT<> for the processing units that need halfedge
// connectivity (curvature, decomposition, parameterisation). This header has no OpenMesh type:
// OpenMeshMesh is an owning, opaque handle. Code that needs the OpenMesh mesh itself lives in a
// translation unit whose name contains "openmesh" and includes mesh/openmesh_trimesh.h.
#pragma once

#include <cstddef>

#include "core/diagnostics.h"
#include "core/status.h"
#include "mesh/triangle_mesh.h"

namespace ssm {

class OpenMeshMesh {
 public:
  struct Impl;  // defined in openmesh_adapter.cpp / openmesh_trimesh.h

  OpenMeshMesh() noexcept = default;
  ~OpenMeshMesh();
  OpenMeshMesh(OpenMeshMesh&& other) noexcept;
  OpenMeshMesh& operator=(OpenMeshMesh&& other) noexcept;
  OpenMeshMesh(const OpenMeshMesh&) = delete;
  OpenMeshMesh& operator=(const OpenMeshMesh&) = delete;

  bool empty() const { return impl_ == nullptr; }
  size_t vertex_count() const;
  size_t face_count() const;
  size_t edge_count() const;  // OpenMesh's edges: built from the halfedge structure

  Impl* impl() { return impl_; }
  const Impl* impl() const { return impl_; }

 private:
  friend Status to_openmesh(const TriangleMesh&, OpenMeshMesh*, Diagnostics&);
  Impl* impl_ = nullptr;
};

// Builds the OpenMesh mesh (positions, vertex colours, scalar properties as float vertex
// properties of the same names). OpenMesh refuses faces that would make a vertex or edge
// non-manifold; any refused face fails the conversion with kMalformed naming it, so validate
// first. kOutOfMemory if OpenMesh runs out of memory.
Status to_openmesh(const TriangleMesh& mesh, OpenMeshMesh* out, Diagnostics& diag);

// Back to flat arrays (vertex order kept, faces in OpenMesh's face order).
Status from_openmesh(const OpenMeshMesh& mesh, TriangleMesh* out, Diagnostics& diag);

}  // namespace ssm
