#include "mesh/triangle_mesh.h"

#include <algorithm>
#include <cmath>

namespace ssm {

const VertexScalarProperty* TriangleMesh::find_scalar(std::string_view name) const {
  for (const VertexScalarProperty& property : scalars) {
    if (property.name == name) {
      return &property;
    }
  }
  return nullptr;
}

VertexScalarProperty& TriangleMesh::scalar(std::string_view name) {
  for (VertexScalarProperty& property : scalars) {
    if (property.name == name) {
      return property;
    }
  }
  scalars.push_back(
      VertexScalarProperty{std::string(name), std::vector<float>(vertex_count(), 0.0f)});
  return scalars.back();
}

void TriangleMesh::clear() {
  positions.clear();
  triangles.clear();
  colors.clear();
  color_channels = 0;
  scalars.clear();
}

BoundingBox bounding_box(MeshView mesh) {
  BoundingBox box;
  const size_t n = mesh.vertex_count();
  for (size_t v = 0; v < n; ++v) {
    for (int axis = 0; axis < 3; ++axis) {
      const double x = mesh.positions[3 * v + axis];
      if (box.empty) {
        box.min[axis] = x;
        box.max[axis] = x;
      } else {
        box.min[axis] = std::min(box.min[axis], x);
        box.max[axis] = std::max(box.max[axis], x);
      }
    }
    box.empty = false;
  }
  return box;
}

double triangle_area(MeshView mesh, size_t face) {
  const float* p[3];
  for (int corner = 0; corner < 3; ++corner) {
    p[corner] = &mesh.positions[3 * size_t{mesh.triangles[3 * face + corner]}];
  }
  double e1[3];
  double e2[3];
  for (int axis = 0; axis < 3; ++axis) {
    e1[axis] = double{p[1][axis]} - double{p[0][axis]};
    e2[axis] = double{p[2][axis]} - double{p[0][axis]};
  }
  const double cx = e1[1] * e2[2] - e1[2] * e2[1];
  const double cy = e1[2] * e2[0] - e1[0] * e2[2];
  const double cz = e1[0] * e2[1] - e1[1] * e2[0];
  return 0.5 * std::sqrt(cx * cx + cy * cy + cz * cz);
}

double surface_area(MeshView mesh) {
  double total = 0.0;
  const size_t n = mesh.face_count();
  for (size_t f = 0; f < n; ++f) {
    total += triangle_area(mesh, f);
  }
  return total;
}

}  // namespace ssm
