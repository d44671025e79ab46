// The OpenMesh type behind OpenMeshMesh. Include ONLY from translation units whose file name
// contains "openmesh" (compiled with exceptions and RTTI); never from a header that other code
// includes.
#pragma once

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <string>
#include <vector>

#include "mesh/openmesh_adapter.h"

namespace ssm {

using OmTriMesh = OpenMesh::TriMesh_ArrayKernelT<>;

struct OpenMeshMesh::Impl {
  OmTriMesh mesh;
  // Handles of the scalar properties copied from TriangleMesh::scalars, in the same order.
  std::vector<OpenMesh::VPropHandleT<float>> scalars;
};

}  // namespace ssm
