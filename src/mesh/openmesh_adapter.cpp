// GCC 12 reports a false "may be used uninitialized" inside OpenMesh's PropertyT<Vec3uc>::
// push_back (value-initialised colour) at -O2; the warning is located in a libstdc++ header, so
// it can only be silenced for the whole file, before any include.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include "mesh/openmesh_adapter.h"

#include <exception>
#include <memory>
#include <new>
#include <utility>

#include "mesh/openmesh_trimesh.h"

namespace ssm {

OpenMeshMesh::~OpenMeshMesh() { delete impl_; }

OpenMeshMesh::OpenMeshMesh(OpenMeshMesh&& other) noexcept
    : impl_(std::exchange(other.impl_, nullptr)) {}

OpenMeshMesh& OpenMeshMesh::operator=(OpenMeshMesh&& other) noexcept {
  if (this != &other) {
    delete impl_;
    impl_ = std::exchange(other.impl_, nullptr);
  }
  return *this;
}

size_t OpenMeshMesh::vertex_count() const { return impl_ ? impl_->mesh.n_vertices() : 0; }
size_t OpenMeshMesh::face_count() const { return impl_ ? impl_->mesh.n_faces() : 0; }
size_t OpenMeshMesh::edge_count() const { return impl_ ? impl_->mesh.n_edges() : 0; }

Status to_openmesh(const TriangleMesh& mesh, OpenMeshMesh* out, Diagnostics& diag) {
  if (out == nullptr) {
    return diag.fail(Status::kNullArgument, "to_openmesh: out is null");
  }
  try {
    auto impl = std::make_unique<OpenMeshMesh::Impl>();
    OmTriMesh& om = impl->mesh;
    const size_t n = mesh.vertex_count();
    om.reserve(n, 3 * mesh.face_count() / 2, mesh.face_count());
    if (mesh.has_colors()) {
      om.request_vertex_colors();
    }
    for (size_t v = 0; v < n; ++v) {
      const float* p = &mesh.positions[3 * v];
      const auto vh = om.add_vertex(OmTriMesh::Point(p[0], p[1], p[2]));
      if (mesh.has_colors()) {
        const uint8_t* c = &mesh.colors[static_cast<size_t>(mesh.color_channels) * v];
        om.set_color(vh, OmTriMesh::Color(c[0], c[1], c[2]));
      }
    }
    for (size_t f = 0; f < mesh.face_count(); ++f) {
      const uint32_t* t = &mesh.triangles[3 * f];
      if (t[0] >= n || t[1] >= n || t[2] >= n) {
        return diag.fail(Status::kInvalidArgument,
                         "to_openmesh: face %zu has an index out of range", f);
      }
      const auto fh = om.add_face(OpenMesh::VertexHandle(static_cast<int>(t[0])),
                                  OpenMesh::VertexHandle(static_cast<int>(t[1])),
                                  OpenMesh::VertexHandle(static_cast<int>(t[2])));
      if (!fh.is_valid()) {
        return diag.fail(Status::kMalformed,
                         "to_openmesh: OpenMesh refused face %zu (%u, %u, %u): it would make an "
                         "edge or vertex non-manifold, or repeats a vertex",
                         f, t[0], t[1], t[2]);
      }
    }
    for (const VertexScalarProperty& scalar : mesh.scalars) {
      OpenMesh::VPropHandleT<float> handle;
      om.add_property(handle, scalar.name);
      for (size_t v = 0; v < n && v < scalar.values.size(); ++v) {
        om.property(handle, OpenMesh::VertexHandle(static_cast<int>(v))) = scalar.values[v];
      }
      impl->scalars.push_back(handle);
    }
    delete out->impl_;
    out->impl_ = impl.release();
  } catch (const std::bad_alloc&) {
    return diag.fail(Status::kOutOfMemory, "to_openmesh: out of memory");
  } catch (const std::exception& e) {
    return diag.fail(Status::kInternal, "to_openmesh: OpenMesh failed: %s", e.what());
  } catch (...) {
    return diag.fail(Status::kInternal, "to_openmesh: OpenMesh failed with an unknown exception");
  }
  return Status::kOk;
}

Status from_openmesh(const OpenMeshMesh& mesh, TriangleMesh* out, Diagnostics& diag) {
  if (out == nullptr) {
    return diag.fail(Status::kNullArgument, "from_openmesh: out is null");
  }
  out->clear();
  if (mesh.empty()) {
    return Status::kOk;
  }
  try {
    const OmTriMesh& om = mesh.impl()->mesh;
    out->positions.reserve(3 * om.n_vertices());
    for (const auto vh : om.vertices()) {
      const OmTriMesh::Point& p = om.point(vh);
      out->positions.insert(out->positions.end(), {p[0], p[1], p[2]});
      if (om.has_vertex_colors()) {
        const OmTriMesh::Color& c = om.color(vh);
        out->colors.insert(out->colors.end(), {c[0], c[1], c[2]});
      }
    }
    out->color_channels = om.has_vertex_colors() ? 3 : 0;
    out->triangles.reserve(3 * om.n_faces());
    for (const auto fh : om.faces()) {
      for (const auto vh : om.fv_range(fh)) {
        out->triangles.push_back(static_cast<uint32_t>(vh.idx()));
      }
    }
    for (const auto& handle : mesh.impl()->scalars) {
      const auto& property = om.property(handle);
      out->scalars.push_back(VertexScalarProperty{property.name(), property.data_vector()});
    }
  } catch (const std::bad_alloc&) {
    out->clear();
    return diag.fail(Status::kOutOfMemory, "from_openmesh: out of memory");
  } catch (const std::exception& e) {
    out->clear();
    return diag.fail(Status::kInternal, "from_openmesh: %s", e.what());
  }
  return Status::kOk;
}

}  // namespace ssm
