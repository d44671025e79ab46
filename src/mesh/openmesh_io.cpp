// OpenMesh side of mesh IO: our own BaseImporter / BaseExporter over flat arrays, so OpenMesh's
// readers and writers do the parsing and formatting while no halfedge mesh is ever built.
// Compiled with -fexceptions -frtti (file name contains "openmesh"); every OpenMesh call is
// wrapped so nothing escapes this file but a Status.
//
// What OpenMesh 9.0 does with bad input (found by testing, and why the code below is as it is):
//  - Its stream readers loop over declared counts while ignoring stream failure: a PLY header
//    without end_header, an element count that overflows, or a non-number in ascii OFF/PLY data
//    made them spin forever or fill the mesh with zeros. So for PLY and OFF the input stream
//    throws on the first failed extraction (failbit), which unwinds out of the reader; the
//    offset where it stopped names the line and the token. OBJ and ascii STL readers rely on
//    hitting end-of-file, so their streams throw on badbit only (mesh_io's line scan covers them).
//  - The stream entry point does not re-detect the file type: the OFF reader keeps the flags of
//    the last file it inspected, and the STL reader must be told binary or ascii. The OFF
//    reader is therefore primed with can_u_read(path) and STL gets Options::Binary from the
//    preflight.
//  - Custom PLY properties (our per-vertex scalars) are read and written by OpenMesh too, through
//    BaseImporter::kernel() / BaseExporter::kernel(): a bare BaseKernel sized alongside our
//    arrays, from which float/double vertex properties are copied out. One gap: in ascii PLY
//    OpenMesh reads 1-byte custom properties as characters, which shifts every later value, so
//    for such files custom properties are not requested (mesh_preflight decides; ReadReport
//    counts the skipped float properties). No PLY code of our own is needed otherwise.
//  - Diagnostics go to omerr()/omlog() and, in places, straight to std::cerr. During each call
//    the standard streams are redirected into a buffer and restored afterwards; the readers
//    also toggle omerr() themselves and leave it disabled when they are unwound, so its state is
//    saved and restored too. The first captured line is folded into error messages.
//  - Readers and writers are singletons with per-file state: one mutex serialises all calls.
#include "mesh/openmesh_io.h"

#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/Options.hh>
#include <OpenMesh/Core/IO/exporter/BaseExporter.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <OpenMesh/Core/IO/reader/OFFReader.hh>
#include <OpenMesh/Core/Mesh/BaseKernel.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <OpenMesh/Core/Utils/Property.hh>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <mutex>
#include <new>
#include <sstream>
#include <string>

#include "core/file_io.h"

namespace ssm {
namespace {

namespace OM = OpenMesh;
namespace OMIO = OpenMesh::IO;

std::mutex& openmesh_io_mutex() {
  static std::mutex mutex;
  return mutex;
}

// Redirects everything OpenMesh may print while one IO call runs.
class OutputCapture {
 public:
  OutputCapture()
      : cerr_(std::cerr.rdbuf(buffer_.rdbuf())),
        clog_(std::clog.rdbuf(buffer_.rdbuf())),
        cout_(std::cout.rdbuf(buffer_.rdbuf())),
        omerr_enabled_(omerr().is_enabled()),
        omlog_enabled_(omlog().is_enabled()) {}

  ~OutputCapture() {
    omerr().flush();  // OpenMesh's streams buffer partial lines until a newline or a flush
    omlog().flush();
    std::cerr.rdbuf(cerr_);
    std::clog.rdbuf(clog_);
    std::cout.rdbuf(cout_);
    omerr_enabled_ ? omerr().enable() : omerr().disable();
    omlog_enabled_ ? omlog().enable() : omlog().disable();
  }

  // The first non-empty captured line without OpenMesh's "[PLYReader] : " style prefix.
  std::string first_line() {
    omerr().flush();
    omlog().flush();
    std::istringstream lines(buffer_.str());
    std::string line;
    while (std::getline(lines, line)) {
      const size_t prefix = line.find("] : ");
      if (line.rfind('[', 0) == 0 && prefix != std::string::npos) {
        line.erase(0, prefix + 4);
      }
      while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) {
        line.pop_back();
      }
      if (!line.empty()) {
        return line;
      }
    }
    return std::string();
  }

 private:
  std::ostringstream buffer_;
  std::streambuf* cerr_;
  std::streambuf* clog_;
  std::streambuf* cout_;
  bool omerr_enabled_;
  bool omlog_enabled_;
};

// Property storage for OpenMesh's custom PLY properties: a bare kernel whose property arrays we
// keep as long as our vertex and face arrays.
class PropertyKernel : public OM::BaseKernel {
 public:
  void resize(size_t vertices, size_t faces) {
    if (vertices != vertices_) {
      vertices_ = vertices;
      vprops_resize(vertices);
    }
    if (faces != faces_) {
      faces_ = faces;
      fprops_resize(faces);
    }
  }
  size_t n_vertices() const override { return vertices_; }
  size_t n_faces() const override { return faces_; }

 private:
  size_t vertices_ = 0;
  size_t faces_ = 0;
};

uint8_t color_byte(float value) {
  const float scaled = std::round(value * 255.0f);
  return static_cast<uint8_t>(std::clamp(std::isfinite(scaled) ? scaled : 0.0f, 0.0f, 255.0f));
}

// Collects what a reader delivers into a PolygonSoup: positions, raw polygons, colours.
// Everything else (normals, texture coordinates, status, halfedges) is accepted and dropped.
class SoupImporter : public OMIO::BaseImporter {
 public:
  SoupImporter(PolygonSoup* soup, const OpenMeshReadRequest& request)
      : soup_(soup), request_(request) {}

  OM::VertexHandle add_vertex(const OM::Vec3f& p) override {
    soup_->positions.insert(soup_->positions.end(), {p[0], p[1], p[2]});
    soup_->colors.insert(soup_->colors.end(), {0, 0, 0, 255});
    kernel_.resize(soup_->vertex_count(), soup_->face_count());
    return OM::VertexHandle(static_cast<int>(soup_->vertex_count() - 1));
  }
  OM::VertexHandle add_vertex() override { return add_vertex(OM::Vec3f(0.0f, 0.0f, 0.0f)); }

  OM::FaceHandle add_face(const VHandles& indices) override {
    for (const OM::VertexHandle& vh : indices) {
      soup_->face_indices.push_back(vh.idx());
    }
    soup_->face_offsets.push_back(static_cast<uint32_t>(soup_->face_indices.size()));
    kernel_.resize(soup_->vertex_count(), soup_->face_count());
    return OM::FaceHandle(static_cast<int>(soup_->face_count() - 1));
  }

  void set_point(OM::VertexHandle vh, const OM::Vec3f& p) override {
    if (valid(vh)) {
      std::copy(p.data(), p.data() + 3, &soup_->positions[3 * size_t(vh.idx())]);
    }
  }

  void set_color(OM::VertexHandle vh, const OM::Vec3uc& c) override {
    set_rgba(vh, c[0], c[1], c[2], 255, false);
  }
  void set_color(OM::VertexHandle vh, const OM::Vec4uc& c) override {
    set_rgba(vh, c[0], c[1], c[2], c[3], true);
  }
  void set_color(OM::VertexHandle vh, const OM::Vec3f& c) override {
    set_rgba(vh, color_byte(c[0]), color_byte(c[1]), color_byte(c[2]), 255, false);
  }
  void set_color(OM::VertexHandle vh, const OM::Vec4f& c) override {
    set_rgba(vh, color_byte(c[0]), color_byte(c[1]), color_byte(c[2]), color_byte(c[3]), true);
  }

  void reserve(unsigned int vertices, unsigned int /*edges*/, unsigned int faces) override {
    // A header may lie; only reserve what the file size makes plausible.
    if (vertices <= request_.max_reserve_vertices) {
      soup_->positions.reserve(3 * size_t{vertices});
      soup_->colors.reserve(4 * size_t{vertices});
    }
    if (faces <= request_.max_reserve_faces) {
      soup_->face_offsets.reserve(size_t{faces} + 1);
      soup_->face_indices.reserve(3 * size_t{faces});
    }
  }

  OM::BaseKernel* kernel() override { return &kernel_; }
  size_t n_vertices() const override { return soup_->vertex_count(); }
  size_t n_faces() const override { return soup_->face_count(); }
  size_t n_edges() const override { return 0; }

  // Copies the float and double vertex properties OpenMesh stored into named scalars.
  void collect_scalars() {
    for (auto it = kernel_.vprops_begin(); it != kernel_.vprops_end(); ++it) {
      const OM::BaseProperty* base = *it;
      if (base == nullptr || base->n_elements() != soup_->vertex_count()) {
        continue;
      }
      VertexScalarProperty scalar{base->name(), {}};
      if (const auto* f = dynamic_cast<const OM::PropertyT<float>*>(base)) {
        scalar.values.assign(f->data_vector().begin(), f->data_vector().end());
      } else if (const auto* d = dynamic_cast<const OM::PropertyT<double>*>(base)) {
        for (double value : d->data_vector()) {
          scalar.values.push_back(static_cast<float>(value));
        }
      } else {
        continue;  // integer and list properties are not scalars we keep
      }
      soup_->scalars.push_back(std::move(scalar));
    }
  }

  // Unused parts of the interface: accepted and dropped.
  OM::HalfedgeHandle add_edge(OM::VertexHandle, OM::VertexHandle) override {
    return OM::HalfedgeHandle();
  }
  OM::FaceHandle add_face(OM::HalfedgeHandle) override { return OM::FaceHandle(); }
  void add_face_texcoords(OM::FaceHandle, OM::VertexHandle,
                          const std::vector<OM::Vec2f>&) override {}
  void add_face_texcoords(OM::FaceHandle, OM::VertexHandle,
                          const std::vector<OM::Vec3f>&) override {}
  void set_face_texindex(OM::FaceHandle, int) override {}
  void set_halfedge(OM::VertexHandle, OM::HalfedgeHandle) override {}
  void set_normal(OM::VertexHandle, const OM::Vec3f&) override {}
  void set_normal(OM::VertexHandle, const OM::Vec3d&) override {}
  void set_texcoord(OM::VertexHandle, const OM::Vec2f&) override {}
  void set_status(OM::VertexHandle, const OM::Attributes::StatusInfo&) override {}
  void set_next(OM::HalfedgeHandle, OM::HalfedgeHandle) override {}
  void set_face(OM::HalfedgeHandle, OM::FaceHandle) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(OM::HalfedgeHandle, const OM::Vec2f&) override {}
  void set_texcoord(OM::VertexHandle, const OM::Vec3f&) override {}
  void set_texcoord(OM::HalfedgeHandle, const OM::Vec3f&) override {}
  void set_status(OM::HalfedgeHandle, const OM::Attributes::StatusInfo&) override {}
  void set_color(OM::EdgeHandle, const OM::Vec3uc&) override {}
  void set_color(OM::EdgeHandle, const OM::Vec4uc&) override {}
  void set_color(OM::EdgeHandle, const OM::Vec3f&) override {}
  void set_color(OM::EdgeHandle, const OM::Vec4f&) override {}
  void set_status(OM::EdgeHandle, const OM::Attributes::StatusInfo&) override {}
  void set_normal(OM::FaceHandle, const OM::Vec3f&) override {}
  void set_normal(OM::FaceHandle, const OM::Vec3d&) override {}
  void set_color(OM::FaceHandle, const OM::Vec3uc&) override {}
  void set_color(OM::FaceHandle, const OM::Vec4uc&) override {}
  void set_color(OM::FaceHandle, const OM::Vec3f&) override {}
  void set_color(OM::FaceHandle, const OM::Vec4f&) override {}
  void set_status(OM::FaceHandle, const OM::Attributes::StatusInfo&) override {}
  void add_texture_information(int, std::string) override {}

 private:
  bool valid(OM::VertexHandle vh) const {
    return vh.idx() >= 0 && size_t(vh.idx()) < soup_->vertex_count();
  }
  void set_rgba(OM::VertexHandle vh, uint8_t r, uint8_t g, uint8_t b, uint8_t a, bool alpha) {
    if (!valid(vh)) {
      return;
    }
    uint8_t* c = &soup_->colors[4 * size_t(vh.idx())];
    c[0] = r;
    c[1] = g;
    c[2] = b;
    c[3] = a;
    soup_->has_colors = true;
    soup_->colors_have_alpha = soup_->colors_have_alpha || alpha;
  }

  PolygonSoup* soup_;
  OpenMeshReadRequest request_;
  PropertyKernel kernel_;
};

// Serves a TriangleMesh to OpenMesh's writers.
class MeshExporter : public OMIO::BaseExporter {
 public:
  MeshExporter(const TriangleMesh& mesh, bool scalars) : mesh_(mesh) {
    kernel_.resize(mesh.vertex_count(), mesh.face_count());
    if (!scalars) {
      return;
    }
    for (const VertexScalarProperty& scalar : mesh.scalars) {
      OM::VPropHandleT<float> handle;
      kernel_.add_property(handle, scalar.name);
      OM::PropertyT<float>& property = kernel_.property(handle);
      property.set_persistent(true);  // the PLY writer writes persistent properties only
      std::copy(scalar.values.begin(), scalar.values.end(), property.data_vector().begin());
    }
  }

  OM::Vec3f point(OM::VertexHandle vh) const override {
    const float* p = &mesh_.positions[3 * size_t(vh.idx())];
    return OM::Vec3f(p[0], p[1], p[2]);
  }
  OM::Vec3d pointd(OM::VertexHandle vh) const override { return OM::Vec3d(point(vh)); }
  bool is_point_double() const override { return false; }

  OM::Vec4uc colorA(OM::VertexHandle vh) const override {
    if (!mesh_.has_colors()) {
      return OM::Vec4uc(0, 0, 0, 255);
    }
    const size_t channels = static_cast<size_t>(mesh_.color_channels);
    const uint8_t* c = &mesh_.colors[channels * size_t(vh.idx())];
    return OM::Vec4uc(c[0], c[1], c[2], channels == 4 ? c[3] : 255);
  }
  OM::Vec3uc color(OM::VertexHandle vh) const override {
    const OM::Vec4uc c = colorA(vh);
    return OM::Vec3uc(c[0], c[1], c[2]);
  }
  OM::Vec3ui colori(OM::VertexHandle vh) const override {
    const OM::Vec4uc c = colorA(vh);
    return OM::Vec3ui(c[0], c[1], c[2]);
  }
  OM::Vec4ui colorAi(OM::VertexHandle vh) const override {
    const OM::Vec4uc c = colorA(vh);
    return OM::Vec4ui(c[0], c[1], c[2], c[3]);
  }
  OM::Vec3f colorf(OM::VertexHandle vh) const override {
    const OM::Vec4uc c = colorA(vh);
    return OM::Vec3f(c[0] / 255.0f, c[1] / 255.0f, c[2] / 255.0f);
  }
  OM::Vec4f colorAf(OM::VertexHandle vh) const override {
    const OM::Vec4uc c = colorA(vh);
    return OM::Vec4f(c[0] / 255.0f, c[1] / 255.0f, c[2] / 255.0f, c[3] / 255.0f);
  }

  unsigned int get_vhandles(OM::FaceHandle fh,
                            std::vector<OM::VertexHandle>& handles) const override {
    handles.clear();
    for (int corner = 0; corner < 3; ++corner) {
      handles.emplace_back(static_cast<int>(mesh_.triangles[3 * size_t(fh.idx()) + corner]));
    }
    return 3;
  }

  // Face normals for STL (the format stores one per facet); zero for a degenerate face.
  OM::Vec3f normal(OM::FaceHandle fh) const override {
    const OM::Vec3f a = point(vertex_of(fh, 0));
    const OM::Vec3f n = OM::cross(point(vertex_of(fh, 1)) - a, point(vertex_of(fh, 2)) - a);
    const float length = n.norm();
    return length > 0.0f ? OM::Vec3f(n / length) : OM::Vec3f(0.0f, 0.0f, 0.0f);
  }
  OM::Vec3d normald(OM::FaceHandle fh) const override { return OM::Vec3d(normal(fh)); }

  const OM::BaseKernel* kernel() override { return &kernel_; }
  size_t n_vertices() const override { return mesh_.vertex_count(); }
  size_t n_faces() const override { return mesh_.face_count(); }
  size_t n_edges() const override { return 0; }
  bool is_triangle_mesh() const override { return true; }
  bool has_vertex_colors() const override { return mesh_.has_colors(); }

  // Unused parts of the interface (no normals, texture coordinates, edge data or status).
  OM::Vec3f normal(OM::VertexHandle) const override { return OM::Vec3f(0.0f, 0.0f, 0.0f); }
  OM::Vec3d normald(OM::VertexHandle) const override { return OM::Vec3d(0.0, 0.0, 0.0); }
  bool is_normal_double() const override { return false; }
  OM::Vec2f texcoord(OM::VertexHandle) const override { return OM::Vec2f(0.0f, 0.0f); }
  OM::Vec2f texcoord(OM::HalfedgeHandle) const override { return OM::Vec2f(0.0f, 0.0f); }
  OM::Attributes::StatusInfo status(OM::VertexHandle) const override { return {}; }
  OM::HalfedgeHandle getHeh(OM::FaceHandle, OM::VertexHandle) const override {
    return OM::HalfedgeHandle();
  }
  unsigned int get_face_texcoords(std::vector<OM::Vec2f>&) const override { return 0; }
  OM::Vec3uc color(OM::FaceHandle) const override { return OM::Vec3uc(0, 0, 0); }
  OM::Vec4uc colorA(OM::FaceHandle) const override { return OM::Vec4uc(0, 0, 0, 255); }
  OM::Vec3ui colori(OM::FaceHandle) const override { return OM::Vec3ui(0, 0, 0); }
  OM::Vec4ui colorAi(OM::FaceHandle) const override { return OM::Vec4ui(0, 0, 0, 255); }
  OM::Vec3f colorf(OM::FaceHandle) const override { return OM::Vec3f(0.0f, 0.0f, 0.0f); }
  OM::Vec4f colorAf(OM::FaceHandle) const override { return OM::Vec4f(0.0f, 0.0f, 0.0f, 1.0f); }
  OM::Attributes::StatusInfo status(OM::FaceHandle) const override { return {}; }
  OM::Vec3uc color(OM::EdgeHandle) const override { return OM::Vec3uc(0, 0, 0); }
  OM::Vec4uc colorA(OM::EdgeHandle) const override { return OM::Vec4uc(0, 0, 0, 255); }
  OM::Vec3ui colori(OM::EdgeHandle) const override { return OM::Vec3ui(0, 0, 0); }
  OM::Vec4ui colorAi(OM::EdgeHandle) const override { return OM::Vec4ui(0, 0, 0, 255); }
  OM::Vec3f colorf(OM::EdgeHandle) const override { return OM::Vec3f(0.0f, 0.0f, 0.0f); }
  OM::Vec4f colorAf(OM::EdgeHandle) const override { return OM::Vec4f(0.0f, 0.0f, 0.0f, 1.0f); }
  OM::Attributes::StatusInfo status(OM::EdgeHandle) const override { return {}; }
  int get_halfedge_id(OM::VertexHandle) override { return -1; }
  int get_halfedge_id(OM::FaceHandle) override { return -1; }
  int get_next_halfedge_id(OM::HalfedgeHandle) override { return -1; }
  int get_to_vertex_id(OM::HalfedgeHandle) override { return -1; }
  int get_face_id(OM::HalfedgeHandle) override { return -1; }
  OM::Attributes::StatusInfo status(OM::HalfedgeHandle) const override { return {}; }

 private:
  OM::VertexHandle vertex_of(OM::FaceHandle fh, int corner) const {
    return OM::VertexHandle(static_cast<int>(mesh_.triangles[3 * size_t(fh.idx()) + corner]));
  }

  const TriangleMesh& mesh_;
  PropertyKernel kernel_;
};

const char* extension_of(MeshFormat format) { return mesh_format_name(format); }

bool is_space(char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; }

// Describes where an ascii reader stopped: the line, the element and the token there. A token
// that strtod reads as NaN or infinity makes the error kNonFinite.
Status describe_stop(const char* path, std::string_view bytes, size_t offset,
                     const OpenMeshReadRequest& request, const SoupImporter& importer,
                     Diagnostics& diag) {
  offset = std::min(offset, bytes.size());
  // A failed extraction stops inside the offending token or just after it.
  size_t begin = offset;
  if (begin == bytes.size() || is_space(bytes[begin])) {
    while (begin > 0 && is_space(bytes[begin - 1]) && bytes[begin - 1] != '\n') {
      --begin;
    }
    if (begin > 0 && !is_space(bytes[begin - 1])) {
      --begin;
    } else {
      begin = offset;
      while (begin < bytes.size() && is_space(bytes[begin])) {
        ++begin;
      }
    }
  }
  while (begin > 0 && !is_space(bytes[begin - 1])) {
    --begin;
  }
  size_t end = begin;
  while (end < bytes.size() && !is_space(bytes[end]) && end - begin < 40) {
    ++end;
  }
  const size_t line =
      1 + static_cast<size_t>(std::count(bytes.begin(), bytes.begin() + begin, '\n'));
  if (begin >= bytes.size()) {
    return diag.fail(Status::kMalformed,
                     "%s: unexpected end of file at line %zu after %zu vertices and %zu faces "
                     "(truncated?)",
                     path, line, importer.n_vertices(), importer.n_faces());
  }

  // Which element: count the non-blank lines of data before this one.
  char where[64] = "";
  if (request.data_offset > 0 && request.data_offset <= begin) {
    size_t element = 0;
    bool blank = true;
    for (size_t i = request.data_offset; i < begin; ++i) {
      if (bytes[i] == '\n') {
        element += blank ? 0 : 1;
        blank = true;
      } else if (!is_space(bytes[i])) {
        blank = false;
      }
    }
    if (element < request.declared_vertices) {
      std::snprintf(where, sizeof where, " (vertex %zu)", element);
    } else {
      std::snprintf(where, sizeof where, " (face %llu)",
                    static_cast<unsigned long long>(element - request.declared_vertices));
    }
  }
  std::string token;
  for (char c : bytes.substr(begin, end - begin)) {
    token += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  }
  char* parsed_end = nullptr;
  const double value = std::strtod(token.c_str(), &parsed_end);
  if (parsed_end != token.c_str() && *parsed_end == '\0' && !std::isfinite(value)) {
    return diag.fail(Status::kNonFinite, "%s: line %zu%s: non-finite number '%s'", path, line,
                     where, token.c_str());
  }
  return diag.fail(Status::kMalformed, "%s: line %zu%s: cannot parse '%s'", path, line, where,
                   token.c_str());
}

}  // namespace

Status openmesh_read(const char* path, std::string_view bytes, const OpenMeshReadRequest& request,
                     PolygonSoup* out, Diagnostics& diag) {
  *out = PolygonSoup();
  std::lock_guard<std::mutex> lock(openmesh_io_mutex());
  OutputCapture capture;
  SoupImporter importer(out, request);
  std::istringstream in;
  const bool strict_stream =
      request.format == MeshFormat::kPly || request.format == MeshFormat::kOff;
  try {
    in.str(std::string(bytes));  // inside the try: the copy may run out of memory
    in.exceptions(strict_stream ? std::ios::failbit | std::ios::badbit : std::ios::badbit);
    OMIO::Options options;
    options += OMIO::Options::VertexColor;
    if (request.read_custom_properties) {
      options += OMIO::Options::Custom;
    }
    if (request.binary) {
      options += OMIO::Options::Binary;
    }
    // can_u_read opens `path` itself (a plain blocking open): refuse a FIFO or device there
    // before it can block, should the path have been replaced since read_whole_file.
    if (request.format == MeshFormat::kOff) {
      const Status regular = check_regular_file(path, diag);
      if (regular != Status::kOk) return regular;
    }
    if (request.format == MeshFormat::kOff && !OMIO::OFFReader().can_u_read(path)) {
      return diag.fail(Status::kMalformed, "%s: OpenMesh does not accept the OFF header (%s)", path,
                       capture.first_line().c_str());
    }
    if (!OMIO::IOManager().read(in, extension_of(request.format), importer, options)) {
      const std::string said = capture.first_line();
      return diag.fail(Status::kMalformed, "%s: OpenMesh could not read the %s data%s%s", path,
                       extension_of(request.format), said.empty() ? "" : ": ", said.c_str());
    }
    importer.collect_scalars();
  } catch (const std::ios_base::failure&) {
    const auto offset = in.rdbuf()->pubseekoff(0, std::ios::cur, std::ios::in);
    return describe_stop(path, bytes, offset < 0 ? bytes.size() : static_cast<size_t>(offset),
                         request, importer, diag);
  } catch (const std::bad_alloc&) {
    return diag.fail(Status::kOutOfMemory, "%s: out of memory while reading (%zu vertices read)",
                     path, importer.n_vertices());
  } catch (const std::exception& e) {
    return diag.fail(Status::kInternal, "%s: OpenMesh failed: %s", path, e.what());
  } catch (...) {
    return diag.fail(Status::kInternal, "%s: OpenMesh failed with an unknown exception", path);
  }
  return Status::kOk;
}

Status openmesh_write(const char* path, const TriangleMesh& mesh,
                      const OpenMeshWriteRequest& request, std::string* bytes, Diagnostics& diag) {
  std::lock_guard<std::mutex> lock(openmesh_io_mutex());
  OutputCapture capture;
  try {
    MeshExporter exporter(mesh, request.scalars);
    OMIO::Options options;
    if (request.binary) {
      options += OMIO::Options::Binary;
      options += request.big_endian ? OMIO::Options::MSB : OMIO::Options::LSB;
    }
    if (request.colors) {
      options += OMIO::Options::VertexColor;
      if (mesh.color_channels == 4) {
        options += OMIO::Options::ColorAlpha;
      }
    }
    if (request.scalars) {
      options += OMIO::Options::Custom;
    }
    std::ostringstream os;
    // Nine significant digits print every float32 so that it reads back exactly.
    if (!OMIO::IOManager().write(os, extension_of(request.format), exporter, options, 9)) {
      const std::string said = capture.first_line();
      return diag.fail(Status::kIo, "%s: OpenMesh could not write %s%s%s", path,
                       extension_of(request.format), said.empty() ? "" : ": ", said.c_str());
    }
    *bytes = std::move(os).str();
  } catch (const std::bad_alloc&) {
    return diag.fail(Status::kOutOfMemory, "%s: out of memory while formatting the mesh", path);
  } catch (const std::exception& e) {
    return diag.fail(Status::kInternal, "%s: OpenMesh failed: %s", path, e.what());
  } catch (...) {
    return diag.fail(Status::kInternal, "%s: OpenMesh failed with an unknown exception", path);
  }
  return Status::kOk;
}

}  // namespace ssm
