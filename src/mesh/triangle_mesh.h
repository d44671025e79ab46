// TriangleMesh: the flat triangle mesh of the modelling world (heap-backed, owning), and
// MeshView: the non-owning span view the kernel works on. Positions are float32 xyz interleaved;
// triangles are three uint32 vertex indices each. Optional per-vertex data: colours (uint8 RGB or
// RGBA) and named float scalars (e.g. "distance", for distance colouring).
//
// Nothing here checks indices: a TriangleMesh read by read_mesh() has been validated
// (mesh/mesh_validate.h); one built in code should be validated before geometry is computed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ssm {

// A non-owning view for kernel code: no heap, no ownership, valid while the source lives.
struct MeshView {
  std::span<const float> positions;     // 3 per vertex
  std::span<const uint32_t> triangles;  // 3 per face

  size_t vertex_count() const { return positions.size() / 3; }
  size_t face_count() const { return triangles.size() / 3; }
};

struct VertexScalarProperty {
  std::string name;
  std::vector<float> values;  // one per vertex
};

struct TriangleMesh {
  std::vector<float> positions;
  std::vector<uint32_t> triangles;
  // Empty, or color_channels (3 = RGB, 4 = RGBA) bytes per vertex.
  std::vector<uint8_t> colors;
  int color_channels = 0;
  std::vector<VertexScalarProperty> scalars;

  size_t vertex_count() const { return positions.size() / 3; }
  size_t face_count() const { return triangles.size() / 3; }
  bool has_colors() const { return color_channels != 0; }

  MeshView view() const { return MeshView{positions, triangles}; }

  // nullptr when there is no scalar property of that name.
  const VertexScalarProperty* find_scalar(std::string_view name) const;
  // Returns the property, creating it (zero-filled, one value per current vertex) if missing.
  // Creating one may move the others: references from earlier calls are then invalid.
  VertexScalarProperty& scalar(std::string_view name);

  void clear();
};

struct BoundingBox {
  double min[3] = {0.0, 0.0, 0.0};
  double max[3] = {0.0, 0.0, 0.0};
  bool empty = true;  // no vertices: min/max are meaningless

  double size(int axis) const { return empty ? 0.0 : max[axis] - min[axis]; }
};

// Over all vertices, referenced by a face or not.
BoundingBox bounding_box(MeshView mesh);

// Area of one triangle, computed in double from the float coordinates.
double triangle_area(MeshView mesh, size_t face);

// Sum of triangle areas, accumulated in double (file units squared).
double surface_area(MeshView mesh);

}  // namespace ssm
