#include "correspond/decompose.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include <Eigen/Geometry>

#include "core/result.h"
#include "geodesic/gauss_curvature.h"
#include "geodesic/geodesic_mesh.h"
#include "geodesic/shortest_path.h"
#include "geometry/point_triangle.h"

namespace ssm::correspond {

namespace {

using Vec3 = Eigen::Vector3d;
using geodesic::GeodesicMesh;
using geodesic::PointKind;
using geodesic::SurfacePoint;

constexpr uint32_t kNo = 0xffffffffu;
constexpr double kPi = 3.14159265358979323846;

uint64_t pair_key(uint32_t a, uint32_t b) { return (static_cast<uint64_t>(a) << 32) | b; }
uint64_t edge_key(uint32_t a, uint32_t b) { return a < b ? pair_key(a, b) : pair_key(b, a); }

// Working mesh in double precision.
struct WorkMesh {
  std::vector<Vec3> pos;
  std::vector<uint32_t> tri;
  size_t faces() const { return tri.size() / 3; }
  Vec3 corner(size_t f, int k) const { return pos[tri[3 * f + static_cast<size_t>(k)]]; }
};

WorkMesh from_triangle_mesh(const TriangleMesh& m) {
  WorkMesh w;
  w.pos.resize(m.vertex_count());
  for (size_t i = 0; i < w.pos.size(); ++i) {
    w.pos[i] = Vec3(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]);
  }
  w.tri = m.triangles;
  return w;
}

TriangleMesh to_triangle_mesh(const WorkMesh& w) {
  TriangleMesh m;
  m.positions.resize(3 * w.pos.size());
  for (size_t i = 0; i < w.pos.size(); ++i) {
    for (int k = 0; k < 3; ++k)
      m.positions[3 * i + static_cast<size_t>(k)] = static_cast<float>(w.pos[i][k]);
  }
  m.triangles = w.tri;
  return m;
}

// Smallest interior angle (radians) of a triangle; 0 for a degenerate one.
double min_angle(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 e[3] = {b - a, c - b, a - c};
  double best = kPi;
  for (int k = 0; k < 3; ++k) {
    const Vec3 u = e[k];
    const Vec3 v = -e[(k + 2) % 3];
    const double nu = u.norm(), nv = v.norm();
    if (nu == 0.0 || nv == 0.0) return 0.0;
    const double ang = std::atan2(u.cross(v).norm(), u.dot(v));
    best = std::min(best, ang);
  }
  return best;
}

Vec3 face_normal(const Vec3& a, const Vec3& b, const Vec3& c) { return (b - a).cross(c - a); }

// A point of a mesh in simplest form: a vertex, a point on the edge (v[0] < v[1]) at parameter
// s from v[0] to v[1], or a point inside face f with barycentric weights.
struct MeshPoint {
  PointKind kind = PointKind::kVertex;
  uint32_t v0 = kNo, v1 = kNo, face = kNo;
  double s = 0.0;
  double bary[3] = {0, 0, 0};
};

// Face + barycentrics -> simplest form, weights below `snap` snapped to zero.
MeshPoint simplify(const WorkMesh& m, uint32_t f, const double in[3], double snap, bool* snapped) {
  double b[3] = {in[0], in[1], in[2]};
  for (double& x : b) x = std::max(0.0, x);
  double sum = b[0] + b[1] + b[2];
  for (double& x : b) x /= sum;
  int nonzero = 0;
  for (double& x : b) {
    if (x < snap) {
      if (x > 0.0) *snapped = true;
      x = 0.0;
    } else {
      ++nonzero;
    }
  }
  sum = b[0] + b[1] + b[2];
  for (double& x : b) x /= sum;
  MeshPoint p;
  if (nonzero == 1) {
    for (int k = 0; k < 3; ++k) {
      if (b[k] > 0) p.v0 = m.tri[3 * f + static_cast<uint32_t>(k)];
    }
    p.kind = PointKind::kVertex;
  } else if (nonzero == 2) {
    int k0 = -1, k1 = -1;
    for (int k = 0; k < 3; ++k) {
      if (b[k] > 0) (k0 < 0 ? k0 : k1) = k;
    }
    uint32_t a = m.tri[3 * f + static_cast<uint32_t>(k0)],
             c = m.tri[3 * f + static_cast<uint32_t>(k1)];
    double wc = b[k1];
    if (a > c) {
      std::swap(a, c);
      wc = b[k0];
    }
    p.kind = PointKind::kEdge;
    p.v0 = a;
    p.v1 = c;
    p.s = wc;
  } else {
    p.kind = PointKind::kFace;
    p.face = f;
    for (int k = 0; k < 3; ++k) p.bary[k] = b[k];
  }
  return p;
}

// A geodesic SurfacePoint (on the GeodesicMesh built from m) -> MeshPoint.
MeshPoint from_surface_point(const GeodesicMesh& g, const WorkMesh& m, const SurfacePoint& sp,
                             double snap, bool* snapped) {
  if (sp.kind == PointKind::kVertex) {
    MeshPoint p;
    p.v0 = sp.index;
    return p;
  }
  uint32_t f = 0;
  double b[3] = {0, 0, 0};
  if (sp.kind == PointKind::kEdge) {
    f = GeodesicMesh::face_of(sp.index);
    const int k = static_cast<int>(sp.index % 3);
    b[k] = 1.0 - sp.t;
    b[(k + 1) % 3] = sp.t;
  } else {
    f = sp.index;
    for (int k = 0; k < 3; ++k) b[k] = sp.bary[k];
  }
  (void)g;
  return simplify(m, f, b, snap, snapped);
}

// Inserts points into a mesh and retriangulates the faces they lie on so that given chords
// (segments between two inserted or existing points inside one face) become edges.
class Refiner {
 public:
  Refiner(const WorkMesh& m, double snap) : m_(m), snap_(snap) {}

  // Vertex id of the point in the refined mesh (existing vertices keep their ids).
  uint32_t add(const MeshPoint& p) {
    if (p.kind == PointKind::kVertex) return p.v0;
    if (p.kind == PointKind::kEdge) {
      auto& list = on_edge_[pair_key(p.v0, p.v1)];
      for (const auto& e : list) {
        if (std::fabs(e.first - p.s) < snap_) return e.second;
      }
      const uint32_t id = next_id();
      list.emplace_back(p.s, id);
      pos_.push_back((1.0 - p.s) * m_.pos[p.v0] + p.s * m_.pos[p.v1]);
      return id;
    }
    auto& list = in_face_[p.face];
    for (const auto& e : list) {
      const double d = std::fabs(e.second[0] - p.bary[0]) + std::fabs(e.second[1] - p.bary[1]) +
                       std::fabs(e.second[2] - p.bary[2]);
      if (d < snap_) return e.first;
    }
    const uint32_t id = next_id();
    list.emplace_back(id, std::array<double, 3>{p.bary[0], p.bary[1], p.bary[2]});
    pos_.push_back(p.bary[0] * m_.corner(p.face, 0) + p.bary[1] * m_.corner(p.face, 1) +
                   p.bary[2] * m_.corner(p.face, 2));
    return id;
  }

  // A segment a-b lying in face f that must become an edge; `owner` is the complex edge (for
  // messages).
  void chord(uint32_t f, uint32_t a, uint32_t b, int32_t owner) {
    if (a == b) return;
    chords_[f].push_back(Chord{a, b, owner});
  }

  // Owner (complex edge, 0-based) of each point, for messages about touching curves.
  void set_owner(uint32_t id, int32_t owner) { owner_.emplace(id, owner); }

  size_t faces_split() const { return faces_split_; }

  // Some point inserted on mesh edge u-w, or kNo.
  uint32_t point_on_edge(uint32_t u, uint32_t w) const {
    auto it = on_edge_.find(pair_key(std::min(u, w), std::max(u, w)));
    return it == on_edge_.end() || it->second.empty() ? kNo : it->second.front().second;
  }
  int32_t owner(uint32_t id) const {
    auto it = owner_.find(id);
    return it == owner_.end() ? -1 : it->second;
  }

  Status build(WorkMesh* out, const std::vector<std::string>& edge_names, Diagnostics& diag) {
    out->pos = m_.pos;
    out->pos.insert(out->pos.end(), pos_.begin(), pos_.end());
    out->tri.clear();
    out->tri.reserve(m_.tri.size() + 6 * pos_.size());
    for (uint32_t f = 0; f < m_.faces(); ++f) SSM_TRY(refine_face(f, out, edge_names, diag));
    return Status::kOk;
  }

 private:
  struct Chord {
    uint32_t a, b;
    int32_t owner;
  };
  struct Local {
    uint32_t id;
    double b[3];  // barycentrics in the face
    int side;     // 0..2: on side k (corner k -> k+1); 3 + k: corner k; -1 interior
  };

  uint32_t next_id() const { return static_cast<uint32_t>(m_.pos.size() + pos_.size()); }

  const std::string& owner_name(uint32_t id, const std::vector<std::string>& names) const {
    static const std::string unknown = "(no curve)";
    auto it = owner_.find(id);
    return it == owner_.end() || it->second < 0 ? unknown : names[static_cast<size_t>(it->second)];
  }

  static double orient(const double a[3], const double b[3], const double c[3]) {
    // 2D coordinates (b1, b2) of the barycentric plane: an affine image of the face.
    return (b[1] - a[1]) * (c[2] - a[2]) - (b[2] - a[2]) * (c[1] - a[1]);
  }

  Status refine_face(uint32_t f, WorkMesh* out, const std::vector<std::string>& names,
                     Diagnostics& diag) {
    const uint32_t c[3] = {m_.tri[3 * f], m_.tri[3 * f + 1], m_.tri[3 * f + 2]};
    std::vector<Local> ring;  // boundary points in counter-clockwise order
    for (int k = 0; k < 3; ++k) {
      Local corner{c[k], {0, 0, 0}, 3 + k};
      corner.b[k] = 1.0;
      ring.push_back(corner);
      const uint32_t u = c[k], w = c[(k + 1) % 3];
      auto it = on_edge_.find(pair_key(std::min(u, w), std::max(u, w)));
      if (it == on_edge_.end()) continue;
      std::vector<std::pair<double, uint32_t>> pts;
      for (const auto& e : it->second) pts.emplace_back(u < w ? e.first : 1.0 - e.first, e.second);
      std::sort(pts.begin(), pts.end());
      for (const auto& e : pts) {
        Local l{e.second, {0, 0, 0}, k};
        l.b[k] = 1.0 - e.first;
        l.b[(k + 1) % 3] = e.first;
        ring.push_back(l);
      }
    }
    auto interior_it = in_face_.find(f);
    auto chord_it = chords_.find(f);
    const bool has_interior = interior_it != in_face_.end();
    const bool has_chords = chord_it != chords_.end();
    if (ring.size() == 3 && !has_interior) {
      // Chords here can only be the face's own sides.
      out->tri.insert(out->tri.end(), c, c + 3);
      return Status::kOk;
    }
    ++faces_split_;
    if (has_interior && has_chords) {
      return diag.fail(Status::kInternal, "cut: face %u has both interior points and chords", f);
    }
    std::vector<Vec3> p3(ring.size());
    for (size_t i = 0; i < ring.size(); ++i) p3[i] = out->pos[ring[i].id];
    auto on_same_side = [&](const Local& a, const Local& b) {
      for (int k = 0; k < 3; ++k) {
        const bool a_on = a.side == k || a.side == 3 + k || a.side == 3 + (k + 1) % 3;
        const bool b_on = b.side == k || b.side == 3 + k || b.side == 3 + (k + 1) % 3;
        if (a_on && b_on) return true;
      }
      return false;
    };
    // Chords as ring positions; those along a side must join neighbouring ring points.
    std::vector<std::pair<size_t, size_t>> cuts;
    std::vector<int32_t> cut_owner;
    if (has_chords) {
      for (const Chord& ch : chord_it->second) {
        size_t ia = kNo, ib = kNo;
        for (size_t i = 0; i < ring.size(); ++i) {
          if (ring[i].id == ch.a) ia = i;
          if (ring[i].id == ch.b) ib = i;
        }
        if (ia == kNo || ib == kNo) {
          return diag.fail(Status::kInternal,
                           "cut: a segment of %s does not end on the sides of face %u",
                           names[static_cast<size_t>(ch.owner)].c_str(), f);
        }
        const size_t n = ring.size();
        if (on_same_side(ring[ia], ring[ib])) {
          if ((ia + 1) % n == ib || (ib + 1) % n == ia) continue;
          // Another curve's point lies on this segment: the ring point after one end that is on
          // the same side as both.
          size_t mid = (ia + 1) % n;
          if (!on_same_side(ring[mid], ring[ia]) || !on_same_side(ring[mid], ring[ib]))
            mid = (ib + 1) % n;
          const uint32_t other = ring[mid].id;
          return diag.fail(
              Status::kInvalidArgument,
              "cut: curves touch: %s runs along a mesh edge through a point of %s (vertex %u)",
              names[static_cast<size_t>(ch.owner)].c_str(), owner_name(other, names).c_str(),
              other);
        }
        cuts.emplace_back(ia, ib);
        cut_owner.push_back(ch.owner);
      }
      // Two chords cross when their ends interleave round the ring.
      for (size_t i = 0; i < cuts.size(); ++i) {
        for (size_t j = i + 1; j < cuts.size(); ++j) {
          const size_t lo = std::min(cuts[i].first, cuts[i].second),
                       hi = std::max(cuts[i].first, cuts[i].second);
          const size_t x = cuts[j].first, y = cuts[j].second;
          if (x == lo || x == hi || y == lo || y == hi)
            continue;  // shared ends: checked by the caller
          const bool xin = x > lo && x<hi, yin = y> lo && y < hi;
          if (xin != yin) {
            return diag.fail(Status::kInvalidArgument,
                             "cut: curves cross: %s and %s cross inside face %u",
                             names[static_cast<size_t>(cut_owner[i])].c_str(),
                             names[static_cast<size_t>(cut_owner[j])].c_str(), f);
          }
        }
      }
    }
    // Split the (convex) ring along the chords into convex polygons.
    std::vector<std::vector<size_t>> polys(1);
    for (size_t i = 0; i < ring.size(); ++i) polys[0].push_back(i);
    for (const auto& cut : cuts) {
      for (size_t pi = 0; pi < polys.size(); ++pi) {
        auto& poly = polys[pi];
        auto fa = std::find(poly.begin(), poly.end(), cut.first);
        auto fb = std::find(poly.begin(), poly.end(), cut.second);
        if (fa == poly.end() || fb == poly.end()) continue;
        size_t ia = static_cast<size_t>(fa - poly.begin()),
               ib = static_cast<size_t>(fb - poly.begin());
        if (ia > ib) std::swap(ia, ib);
        if (ib == ia + 1 || (ia == 0 && ib + 1 == poly.size())) break;  // already a side
        std::vector<size_t> first(poly.begin() + static_cast<std::ptrdiff_t>(ia),
                                  poly.begin() + static_cast<std::ptrdiff_t>(ib) + 1);
        std::vector<size_t> second(poly.begin() + static_cast<std::ptrdiff_t>(ib), poly.end());
        second.insert(second.end(), poly.begin(),
                      poly.begin() + static_cast<std::ptrdiff_t>(ia) + 1);
        poly = std::move(first);
        polys.push_back(std::move(second));
        break;
      }
    }
    // Ear clipping of each convex polygon: only non-degenerate ears that do not leave a flat
    // remainder, the one with the largest smallest angle first.
    std::vector<std::array<size_t, 3>> tris;
    for (auto& poly : polys) {
      while (poly.size() > 3) {
        size_t best = kNo;
        double best_angle = -1.0;
        const size_t n = poly.size();
        for (size_t i = 0; i < n; ++i) {
          const size_t a = poly[(i + n - 1) % n], b = poly[i], cc = poly[(i + 1) % n];
          if (orient(ring[a].b, ring[b].b, ring[cc].b) <= 1e-13) continue;
          bool flat_rest = true;
          for (size_t j = 0; j < n && flat_rest; ++j) {
            if (j == i) continue;
            if (std::fabs(orient(ring[a].b, ring[cc].b, ring[poly[j]].b)) > 1e-13)
              flat_rest = false;
          }
          if (flat_rest) continue;
          const double ang = min_angle(p3[a], p3[b], p3[cc]);
          if (ang > best_angle) {
            best_angle = ang;
            best = i;
          }
        }
        if (best == kNo) {
          return diag.fail(Status::kInternal,
                           "cut: face %u could not be retriangulated (degenerate polygon)", f);
        }
        tris.push_back({poly[(best + n - 1) % n], poly[best], poly[(best + 1) % n]});
        poly.erase(poly.begin() + static_cast<std::ptrdiff_t>(best));
      }
      tris.push_back({poly[0], poly[1], poly[2]});
    }
    // Interior points: split the sub-triangle containing each (or the two sharing its edge).
    if (has_interior) {
      for (const auto& item : interior_it->second) {
        Local q{item.first, {item.second[0], item.second[1], item.second[2]}, -1};
        ring.push_back(q);
        p3.push_back(out->pos[q.id]);
        const size_t qi = ring.size() - 1;
        size_t host = kNo;
        int on_side = -1;
        for (size_t t = 0; t < tris.size() && host == kNo; ++t) {
          double o[3];
          for (int k = 0; k < 3; ++k) {
            o[k] = orient(ring[tris[t][static_cast<size_t>(k)]].b,
                          ring[tris[t][static_cast<size_t>(k + 1) % 3]].b, ring[qi].b);
          }
          if (o[0] >= -1e-14 && o[1] >= -1e-14 && o[2] >= -1e-14) {
            host = t;
            for (int k = 0; k < 3; ++k) {
              if (std::fabs(o[k]) <= 1e-12) on_side = k;
            }
          }
        }
        if (host == kNo)
          return diag.fail(Status::kInternal, "cut: point %u is not inside face %u", q.id, f);
        const auto t = tris[host];
        size_t twin = kNo;
        int twin_side = -1;
        if (on_side >= 0) {
          const size_t a = t[static_cast<size_t>(on_side)],
                       b = t[static_cast<size_t>(on_side + 1) % 3];
          for (size_t u = 0; u < tris.size(); ++u) {
            for (int k = 0; k < 3 && u != host; ++k) {
              if (tris[u][static_cast<size_t>(k)] == b &&
                  tris[u][static_cast<size_t>(k + 1) % 3] == a) {
                twin = u;
                twin_side = k;
              }
            }
          }
        }
        if (twin != kNo) {
          const size_t a = t[static_cast<size_t>(on_side)],
                       b = t[static_cast<size_t>(on_side + 1) % 3],
                       x = t[static_cast<size_t>(on_side + 2) % 3];
          const size_t y = tris[twin][static_cast<size_t>(twin_side + 2) % 3];
          tris[host] = {a, qi, x};
          tris.push_back({qi, b, x});
          tris[twin] = {b, qi, y};
          tris.push_back({qi, a, y});
        } else {
          tris[host] = {t[0], t[1], qi};
          tris.push_back({t[1], t[2], qi});
          tris.push_back({t[2], t[0], qi});
        }
      }
    }
    for (const auto& t : tris) {
      for (size_t k = 0; k < 3; ++k) out->tri.push_back(ring[t[k]].id);
    }
    return Status::kOk;
  }

  const WorkMesh& m_;
  double snap_;
  std::vector<Vec3> pos_;
  std::unordered_map<uint64_t, std::vector<std::pair<double, uint32_t>>> on_edge_;
  std::unordered_map<uint32_t, std::vector<std::pair<uint32_t, std::array<double, 3>>>> in_face_;
  std::unordered_map<uint32_t, std::vector<Chord>> chords_;
  std::unordered_map<uint32_t, int32_t> owner_;
  size_t faces_split_ = 0;
};

// Directed half-edge (u -> w) -> face.
std::unordered_map<uint64_t, uint32_t> halfedge_faces(const WorkMesh& m) {
  std::unordered_map<uint64_t, uint32_t> he;
  he.reserve(m.tri.size() * 2);
  for (uint32_t f = 0; f < m.faces(); ++f) {
    if (m.tri[3 * f] == kNo) continue;
    for (uint32_t k = 0; k < 3; ++k) he[pair_key(m.tri[3 * f + k], m.tri[3 * f + (k + 1) % 3])] = f;
  }
  return he;
}

double mesh_min_angle(const WorkMesh& m) {
  double best = kPi;
  for (size_t f = 0; f < m.faces(); ++f) {
    if (m.tri[3 * f] == kNo) continue;
    best = std::min(best, min_angle(m.corner(f, 0), m.corner(f, 1), m.corner(f, 2)));
  }
  return best;
}

size_t small_angle_faces(const WorkMesh& m, double limit_deg) {
  size_t n = 0;
  for (size_t f = 0; f < m.faces(); ++f) {
    if (m.tri[3 * f] == kNo) continue;
    if (min_angle(m.corner(f, 0), m.corner(f, 1), m.corner(f, 2)) < limit_deg * kPi / 180.0) ++n;
  }
  return n;
}

// ---- Remeshing near the cuts ----

struct Remesher {
  WorkMesh& m;
  const std::vector<uint8_t>& fixed;              // cut, landmark or boundary vertex
  const std::unordered_set<uint64_t>& cut_edges;  // undirected
  const WorkMesh& original;                       // the input surface, for projection
  const GeodesicMesh& original_g;
  const DecomposeOptions& opt;
  DecomposeReport& report;
  std::vector<uint32_t> home;  // per vertex: a face of the original mesh near it

  double face_min_angle(uint32_t f) const {
    return min_angle(m.corner(f, 0), m.corner(f, 1), m.corner(f, 2));
  }

  size_t flips(double edge_scale) {
    auto he = halfedge_faces(m);
    size_t count = 0;
    for (uint32_t f1 = 0; f1 < m.faces(); ++f1) {
      for (uint32_t k = 0; k < 3; ++k) {
        if (m.tri[3 * f1] == kNo) break;
        const uint32_t u = m.tri[3 * f1 + k], w = m.tri[3 * f1 + (k + 1) % 3],
                       x = m.tri[3 * f1 + (k + 2) % 3];
        if (cut_edges.count(edge_key(u, w))) continue;
        auto it = he.find(pair_key(w, u));
        if (it == he.end()) continue;
        const uint32_t f2 = it->second;
        uint32_t y = kNo;
        for (uint32_t j = 0; j < 3; ++j) {
          if (m.tri[3 * f2 + j] == w && m.tri[3 * f2 + (j + 1) % 3] == u)
            y = m.tri[3 * f2 + (j + 2) % 3];
        }
        if (y == kNo || y == x || he.count(pair_key(x, y)) || he.count(pair_key(y, x))) continue;
        const Vec3 n1 = face_normal(m.pos[u], m.pos[w], m.pos[x]);
        const Vec3 n2 = face_normal(m.pos[w], m.pos[u], m.pos[y]);
        if (n1.norm() == 0.0 || n2.norm() == 0.0) continue;
        // Distance between the lines of the old diagonal u-w and the new one x-y.
        const Vec3 common = (m.pos[w] - m.pos[u]).cross(m.pos[y] - m.pos[x]);
        if (common.norm() == 0.0) continue;
        const double gap = std::fabs((m.pos[x] - m.pos[u]).dot(common)) / common.norm();
        if (gap > opt.flip_deviation * edge_scale) continue;
        const Vec3 a1 = face_normal(m.pos[x], m.pos[u], m.pos[y]);
        const Vec3 a2 = face_normal(m.pos[y], m.pos[w], m.pos[x]);
        if (a1.dot(n1) <= 0.0 || a2.dot(n1) <= 0.0) continue;  // not convex
        const double before = std::min(face_min_angle(f1), face_min_angle(f2));
        const double after = std::min(min_angle(m.pos[x], m.pos[u], m.pos[y]),
                                      min_angle(m.pos[y], m.pos[w], m.pos[x]));
        if (after <= before + 1e-9) continue;
        for (uint32_t j = 0; j < 3; ++j) {
          he.erase(pair_key(m.tri[3 * f1 + j], m.tri[3 * f1 + (j + 1) % 3]));
          he.erase(pair_key(m.tri[3 * f2 + j], m.tri[3 * f2 + (j + 1) % 3]));
        }
        const uint32_t t1[3] = {x, u, y}, t2[3] = {y, w, x};
        for (uint32_t j = 0; j < 3; ++j) {
          m.tri[3 * f1 + j] = t1[j];
          m.tri[3 * f2 + j] = t2[j];
        }
        for (uint32_t j = 0; j < 3; ++j) {
          he[pair_key(m.tri[3 * f1 + j], m.tri[3 * f1 + (j + 1) % 3])] = f1;
          he[pair_key(m.tri[3 * f2 + j], m.tri[3 * f2 + (j + 1) % 3])] = f2;
        }
        ++count;
        k = 3;  // face changed: move on
      }
    }
    return count;
  }

  std::vector<std::vector<uint32_t>> vertex_faces() const {
    std::vector<std::vector<uint32_t>> vf(m.pos.size());
    for (uint32_t f = 0; f < m.faces(); ++f) {
      if (m.tri[3 * f] == kNo) continue;
      for (uint32_t k = 0; k < 3; ++k) vf[m.tri[3 * f + k]].push_back(f);
    }
    return vf;
  }

  static void neighbours(const WorkMesh& mm, const std::vector<uint32_t>& faces, uint32_t v,
                         std::vector<uint32_t>* out) {
    out->clear();
    for (uint32_t f : faces) {
      for (uint32_t k = 0; k < 3; ++k) {
        const uint32_t x = mm.tri[3 * f + k];
        if (x != v && std::find(out->begin(), out->end(), x) == out->end()) out->push_back(x);
      }
    }
  }

  double mean_edge() const {
    double sum = 0;
    size_t n = 0;
    for (size_t f = 0; f < m.faces(); ++f) {
      if (m.tri[3 * f] == kNo) continue;
      for (int k = 0; k < 3; ++k) {
        sum += (m.corner(f, k) - m.corner(f, (k + 1) % 3)).norm();
        ++n;
      }
    }
    return n ? sum / static_cast<double>(n) : 0.0;
  }

  size_t collapses(double limit) {
    auto vf = vertex_faces();
    std::vector<uint8_t> locked(m.pos.size(), 0);
    std::vector<uint32_t> nu, np;
    size_t count = 0;
    for (uint32_t u = 0; u < m.pos.size(); ++u) {
      if (fixed[u] || locked[u] || vf[u].empty()) continue;
      neighbours(m, vf[u], u, &nu);
      uint32_t p = kNo;
      double best = limit;
      for (uint32_t x : nu) {
        const double d = (m.pos[x] - m.pos[u]).norm();
        if (fixed[x] && d < best && !locked[x]) {
          best = d;
          p = x;
        }
      }
      if (p == kNo) continue;
      bool touched = false;
      for (uint32_t x : nu) touched = touched || locked[x];
      if (touched) continue;
      // Link condition: u and p share exactly the two opposite vertices of their two faces.
      neighbours(m, vf[p], p, &np);
      size_t common = 0;
      for (uint32_t x : nu) common += std::count(np.begin(), np.end(), x);
      std::vector<uint32_t> shared;
      for (uint32_t f : vf[u]) {
        for (uint32_t k = 0; k < 3; ++k) {
          if (m.tri[3 * f + k] == p) shared.push_back(f);
        }
      }
      if (shared.size() != 2 || common != 2) continue;
      double before = kPi, after = kPi;
      bool ok_move = true;
      for (uint32_t f : vf[u]) {
        before = std::min(before, face_min_angle(f));
        if (std::find(shared.begin(), shared.end(), f) != shared.end()) continue;
        Vec3 c[3];
        for (int k = 0; k < 3; ++k) {
          const uint32_t x = m.tri[3 * f + static_cast<uint32_t>(k)];
          c[k] = m.pos[x == u ? p : x];
        }
        const Vec3 n_old = face_normal(m.corner(f, 0), m.corner(f, 1), m.corner(f, 2));
        const Vec3 n_new = face_normal(c[0], c[1], c[2]);
        if (n_new.dot(n_old) <= 0.25 * n_old.norm() * n_new.norm()) ok_move = false;
        after = std::min(after, min_angle(c[0], c[1], c[2]));
      }
      if (!ok_move || after <= before) continue;
      for (uint32_t f : shared) {
        for (uint32_t k = 0; k < 3; ++k) m.tri[3 * f + k] = kNo;
      }
      for (uint32_t f : vf[u]) {
        if (m.tri[3 * f] == kNo) continue;
        for (uint32_t k = 0; k < 3; ++k) {
          if (m.tri[3 * f + k] == u) m.tri[3 * f + k] = p;
        }
      }
      locked[u] = locked[p] = 1;
      for (uint32_t x : nu) locked[x] = 1;
      ++count;
    }
    return count;
  }

  Vec3 project(uint32_t v, const Vec3& x) {
    // Closest point on the original faces around the vertex's home face.
    const uint32_t f0 = home[v];
    double best = 1e300;
    Vec3 out = x;
    uint32_t best_face = f0;
    for (int k = 0; k < 3; ++k) {
      for (uint32_t f : original_g.vertex_faces(original.tri[3 * f0 + static_cast<uint32_t>(k)])) {
        const Vec3 a = original.corner(f, 0), b = original.corner(f, 1), c = original.corner(f, 2);
        const auto cp = geometry::closest_point_on_triangle({x[0], x[1], x[2]}, {a[0], a[1], a[2]},
                                                            {b[0], b[1], b[2]}, {c[0], c[1], c[2]});
        if (cp.squared_distance < best) {
          best = cp.squared_distance;
          out = Vec3(cp.point.x, cp.point.y, cp.point.z);
          best_face = f;
        }
      }
    }
    home[v] = best_face;
    return out;
  }

  size_t smooth() {
    auto vf = vertex_faces();
    // Non-fixed vertices within smoothing_ring rings of a fixed (cut) vertex.
    std::vector<int> ring(m.pos.size(), -1);
    std::vector<uint32_t> frontier, next, nb;
    for (uint32_t v = 0; v < m.pos.size(); ++v) {
      if (fixed[v] && !vf[v].empty()) {
        ring[v] = 0;
        frontier.push_back(v);
      }
    }
    for (int r = 1; r <= opt.smoothing_ring; ++r) {
      next.clear();
      for (uint32_t v : frontier) {
        neighbours(m, vf[v], v, &nb);
        for (uint32_t x : nb) {
          if (ring[x] < 0) {
            ring[x] = r;
            next.push_back(x);
          }
        }
      }
      frontier.swap(next);
    }
    size_t count = 0;
    for (uint32_t v = 0; v < m.pos.size(); ++v) {
      if (fixed[v] || ring[v] <= 0 || vf[v].empty() || home[v] == kNo) continue;
      neighbours(m, vf[v], v, &nb);
      Vec3 centroid = Vec3::Zero();
      for (uint32_t x : nb) centroid += m.pos[x];
      centroid /= static_cast<double>(nb.size());
      Vec3 normal = Vec3::Zero();
      double before = kPi;
      for (uint32_t f : vf[v]) {
        normal += face_normal(m.corner(f, 0), m.corner(f, 1), m.corner(f, 2));
        before = std::min(before, face_min_angle(f));
      }
      if (normal.norm() == 0.0) continue;
      normal.normalize();
      Vec3 d = opt.smoothing_step * (centroid - m.pos[v]);
      d -= d.dot(normal) * normal;
      const Vec3 old = m.pos[v];
      const uint32_t old_home = home[v];
      std::vector<Vec3> old_normals;
      for (uint32_t f : vf[v])
        old_normals.push_back(face_normal(m.corner(f, 0), m.corner(f, 1), m.corner(f, 2)));
      m.pos[v] = project(v, old + d);
      double after = kPi;
      bool ok_move = true;
      for (size_t i = 0; i < vf[v].size(); ++i) {
        const uint32_t f = vf[v][i];
        const Vec3 n = face_normal(m.corner(f, 0), m.corner(f, 1), m.corner(f, 2));
        if (n.dot(old_normals[i]) <= 0.5 * n.norm() * old_normals[i].norm()) ok_move = false;
        after = std::min(after, face_min_angle(f));
      }
      if (!ok_move || after <= before) {
        m.pos[v] = old;
        home[v] = old_home;
        continue;
      }
      ++count;
    }
    return count;
  }
};

// Removes dead faces (marked kNo) and vertices that lost all faces while remeshing (`dropped`),
// returning old -> new vertex ids.
std::vector<uint32_t> compact(WorkMesh* m, const std::vector<uint8_t>& droppable) {
  std::vector<uint8_t> used(m->pos.size(), 0);
  std::vector<uint32_t> tri;
  tri.reserve(m->tri.size());
  for (size_t f = 0; f < m->faces(); ++f) {
    if (m->tri[3 * f] == kNo) continue;
    for (size_t k = 0; k < 3; ++k) {
      used[m->tri[3 * f + k]] = 1;
      tri.push_back(m->tri[3 * f + k]);
    }
  }
  std::vector<uint32_t> remap(m->pos.size(), kNo);
  std::vector<Vec3> pos;
  for (uint32_t v = 0; v < m->pos.size(); ++v) {
    if (!used[v] && droppable[v]) continue;
    remap[v] = static_cast<uint32_t>(pos.size());
    pos.push_back(m->pos[v]);
  }
  for (uint32_t& v : tri) v = remap[v];
  m->pos.swap(pos);
  m->tri.swap(tri);
  return remap;
}

// Splits every interior, non-cut edge whose two ends lie on one common curve of `lines`;
// returns how many. New vertices are appended, so existing vertex ids stay valid.
size_t split_dividing_edges(WorkMesh* m, const std::vector<std::vector<uint32_t>>& lines,
                            const std::unordered_set<uint64_t>& cut_edges) {
  std::unordered_map<uint32_t, std::vector<uint32_t>> curves_of;  // vertex -> curves through it
  for (size_t e = 0; e < lines.size(); ++e) {
    for (uint32_t v : lines[e]) {
      auto& list = curves_of[v];
      if (list.empty() || list.back() != e) list.push_back(static_cast<uint32_t>(e));
    }
  }
  const auto share_a_curve = [&](uint32_t a, uint32_t b) {
    const auto ia = curves_of.find(a), ib = curves_of.find(b);
    if (ia == curves_of.end() || ib == curves_of.end()) return false;
    for (uint32_t x : ia->second) {
      if (std::find(ib->second.begin(), ib->second.end(), x) != ib->second.end()) return true;
    }
    return false;
  };
  const auto he = halfedge_faces(*m);
  std::vector<std::pair<uint32_t, uint32_t>> dividing;
  for (const auto& h : he) {
    const uint32_t a = static_cast<uint32_t>(h.first >> 32),
                   b = static_cast<uint32_t>(h.first & 0xffffffffu);
    if (a > b || !he.count(pair_key(b, a)) || cut_edges.count(edge_key(a, b))) continue;
    if (share_a_curve(a, b)) dividing.push_back({a, b});
  }
  std::sort(dividing.begin(), dividing.end());  // deterministic order
  // The face holding half-edge a -> b, rotated so that it reads (a, b, c); found by a scan
  // because earlier splits change faces (there are only a few such edges).
  const auto rotate_to = [&](uint32_t a, uint32_t b) -> size_t {
    for (size_t f = 0; f < m->faces(); ++f) {
      uint32_t* t = &m->tri[3 * f];
      for (int k = 0; k < 3; ++k) {
        if (t[k] == a && t[(k + 1) % 3] == b) {
          std::rotate(t, t + k, t + 3);
          return f;
        }
      }
    }
    return SIZE_MAX;
  };
  size_t split = 0;
  for (const auto& [a, b] : dividing) {
    const size_t f1 = rotate_to(a, b), f2 = rotate_to(b, a);
    if (f1 == SIZE_MAX || f2 == SIZE_MAX) continue;  // already split through another edge
    const uint32_t c = m->tri[3 * f1 + 2], d = m->tri[3 * f2 + 2];
    const uint32_t n = static_cast<uint32_t>(m->pos.size());
    m->pos.push_back(0.5 * (m->pos[a] + m->pos[b]));
    m->tri[3 * f1 + 1] = n;  // (a, n, c)
    m->tri[3 * f2 + 1] = n;  // (b, n, d)
    m->tri.insert(m->tri.end(), {n, b, c, n, a, d});
    ++split;
  }
  return split;
}

std::string edge_title(const CellComplex& k, size_t e) {
  const ComplexEdge& edge = k.edges[e];
  std::string s = "edge " + std::to_string(e + 1);
  if (!edge.name.empty()) s += " '" + edge.name + "'";
  s += " (" + k.vertices[edge.a] + " - " + k.vertices[edge.b] + ")";
  return s;
}

double polyline_length(const WorkMesh& m, const std::vector<uint32_t>& line) {
  double len = 0;
  for (size_t i = 1; i < line.size(); ++i) len += (m.pos[line[i]] - m.pos[line[i - 1]]).norm();
  return len;
}

// ---- Patches ----

Status build_patches(const WorkMesh& m, const CellComplex& k,
                     const std::vector<std::vector<uint32_t>>& edge_lines,
                     const std::unordered_set<uint64_t>& cut_edges,
                     const std::vector<double>& edge_len, Decomposition* out, Diagnostics& diag) {
  const uint32_t nf = static_cast<uint32_t>(m.faces());
  auto he = halfedge_faces(m);
  // Regions: faces joined across non-cut edges.
  std::vector<int32_t> region(nf, -1);
  int32_t regions = 0;
  std::vector<uint32_t> stack;
  for (uint32_t s = 0; s < nf; ++s) {
    if (region[s] >= 0) continue;
    region[s] = regions;
    stack.push_back(s);
    while (!stack.empty()) {
      const uint32_t f = stack.back();
      stack.pop_back();
      for (uint32_t j = 0; j < 3; ++j) {
        const uint32_t u = m.tri[3 * f + j], w = m.tri[3 * f + (j + 1) % 3];
        if (cut_edges.count(edge_key(u, w))) continue;
        auto it = he.find(pair_key(w, u));
        if (it == he.end() || region[it->second] >= 0) continue;
        region[it->second] = regions;
        stack.push_back(it->second);
      }
    }
    ++regions;
  }
  // Each cell: the region on the left of every one of its boundary segments.
  std::vector<int32_t> region_cell(static_cast<size_t>(regions), -1);
  std::vector<int32_t> cell_region(k.cells.size(), -1);
  for (size_t c = 0; c < k.cells.size(); ++c) {
    const ComplexCell& cell = k.cells[c];
    for (int32_t id : cell.edges) {
      const auto& line = edge_lines[static_cast<size_t>(std::abs(id)) - 1];
      for (size_t i = 0; i + 1 < line.size(); ++i) {
        const uint32_t u = id > 0 ? line[i] : line[i + 1];
        const uint32_t w = id > 0 ? line[i + 1] : line[i];
        auto it = he.find(pair_key(u, w));
        if (it == he.end()) {
          return diag.fail(Status::kInvalidArgument,
                           "cell '%s': no face on the left of %s traversed %s (the cell lies "
                           "outside the surface; "
                           "are its edges listed counter-clockwise seen from the front?)",
                           cell.name.c_str(),
                           edge_title(k, static_cast<size_t>(std::abs(id)) - 1).c_str(),
                           id > 0 ? "forwards" : "backwards");
        }
        const int32_t r = region[it->second];
        if (cell_region[c] < 0) cell_region[c] = r;
        if (cell_region[c] != r) {
          return diag.fail(Status::kInvalidArgument,
                           "cell '%s': its boundary curves do not enclose one region (%s borders "
                           "another part of "
                           "the surface; is the cell cycle complete and counter-clockwise?)",
                           cell.name.c_str(),
                           edge_title(k, static_cast<size_t>(std::abs(id)) - 1).c_str());
        }
      }
    }
    if (cell_region[c] < 0) {
      return diag.fail(Status::kInvalidArgument, "cell '%s': its boundary curves have no segments",
                       cell.name.c_str());
    }
    const int32_t r = cell_region[c];
    if (region_cell[static_cast<size_t>(r)] >= 0) {
      return diag.fail(
          Status::kInvalidArgument,
          "cells '%s' and '%s' are the same region of the surface (the cuts between them are "
          "missing "
          "or open)",
          k.cells[static_cast<size_t>(region_cell[static_cast<size_t>(r)])].name.c_str(),
          cell.name.c_str());
    }
    region_cell[static_cast<size_t>(r)] = static_cast<int32_t>(c);
  }
  for (int32_t r = 0; r < regions; ++r) {
    if (region_cell[static_cast<size_t>(r)] < 0) {
      uint32_t f0 = 0;
      size_t n = 0;
      for (uint32_t f = 0; f < nf; ++f) {
        if (region[f] == r) {
          if (n == 0) f0 = f;
          ++n;
        }
      }
      return diag.fail(
          Status::kInvalidArgument,
          "the complex does not cover the surface: %zu faces (e.g. face %u) belong to no cell", n,
          f0);
    }
  }
  out->face_cell.assign(nf, -1);
  for (uint32_t f = 0; f < nf; ++f) out->face_cell[f] = region_cell[static_cast<size_t>(region[f])];

  out->patches.assign(k.cells.size(), Patch{});
  for (size_t c = 0; c < k.cells.size(); ++c) {
    const ComplexCell& cell = k.cells[c];
    Patch& patch = out->patches[c];
    for (uint32_t f = 0; f < nf; ++f) {
      if (out->face_cell[f] == static_cast<int32_t>(c)) patch.faces.push_back(f);
    }
    // Patch vertices: face corners joined across the patch's non-cut edges (union-find), so a
    // vertex on a cut with this cell on both sides (or a pinch) becomes several patch vertices.
    const size_t nc = 3 * patch.faces.size();
    std::vector<uint32_t> parent(nc);
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](uint32_t x) {
      while (parent[x] != x) x = parent[x] = parent[parent[x]];
      return x;
    };
    std::unordered_map<uint64_t, uint32_t> local_he;  // directed half-edge -> local face index
    for (uint32_t i = 0; i < patch.faces.size(); ++i) {
      const uint32_t f = patch.faces[i];
      for (uint32_t j = 0; j < 3; ++j)
        local_he[pair_key(m.tri[3 * f + j], m.tri[3 * f + (j + 1) % 3])] = i;
    }
    for (uint32_t i = 0; i < patch.faces.size(); ++i) {
      const uint32_t f = patch.faces[i];
      for (uint32_t j = 0; j < 3; ++j) {
        const uint32_t u = m.tri[3 * f + j], w = m.tri[3 * f + (j + 1) % 3];
        if (cut_edges.count(edge_key(u, w))) continue;
        auto it = local_he.find(pair_key(w, u));
        if (it == local_he.end()) continue;
        const uint32_t g = patch.faces[it->second];
        uint32_t gu = 0, gw = 0;
        for (uint32_t q = 0; q < 3; ++q) {
          if (m.tri[3 * g + q] == u) gu = q;
          if (m.tri[3 * g + q] == w) gw = q;
        }
        parent[find(3 * i + j)] = find(3 * it->second + gu);
        parent[find(3 * i + (j + 1) % 3)] = find(3 * it->second + gw);
      }
    }
    std::vector<uint32_t> corner_vertex(nc, kNo);
    std::unordered_map<uint32_t, uint32_t> root_vertex;
    for (uint32_t q = 0; q < nc; ++q) {
      const uint32_t r = find(q);
      auto ins = root_vertex.emplace(r, static_cast<uint32_t>(patch.to_cut_vertex.size()));
      if (ins.second) patch.to_cut_vertex.push_back(m.tri[3 * patch.faces[q / 3] + q % 3]);
      corner_vertex[q] = ins.first->second;
    }
    const size_t pv = patch.to_cut_vertex.size();
    patch.mesh.positions.resize(3 * pv);
    for (size_t v = 0; v < pv; ++v) {
      for (int a = 0; a < 3; ++a) {
        patch.mesh.positions[3 * v + static_cast<size_t>(a)] =
            static_cast<float>(m.pos[patch.to_cut_vertex[v]][a]);
      }
    }
    patch.mesh.triangles = corner_vertex;
    for (uint32_t f : patch.faces) {
      patch.area += 0.5 * face_normal(m.corner(f, 0), m.corner(f, 1), m.corner(f, 2)).norm();
    }
    // Topology of the patch mesh: edges, boundary half-edges, loops.
    std::unordered_map<uint64_t, uint32_t> phe;
    for (uint32_t q = 0; q < nc; ++q) {
      const uint32_t base = q - q % 3;
      phe[pair_key(corner_vertex[q], corner_vertex[base + (q % 3 + 1) % 3])] = q;
    }
    size_t edges = 0;
    std::unordered_map<uint32_t, uint32_t> boundary_next;  // patch vertex -> next on the boundary
    bool pinched = false;
    for (const auto& h : phe) {
      const uint32_t a = static_cast<uint32_t>(h.first >> 32),
                     b = static_cast<uint32_t>(h.first & 0xffffffffu);
      const bool has_twin = phe.count(pair_key(b, a)) != 0;
      edges += has_twin ? (a < b ? 1 : 0) : 1;
      if (!has_twin) {
        if (!boundary_next.emplace(a, b).second) pinched = true;
      }
    }
    const int64_t chi = static_cast<int64_t>(pv) - static_cast<int64_t>(edges) +
                        static_cast<int64_t>(patch.faces.size());
    size_t loops = 0;
    std::unordered_set<uint32_t> visited;
    for (const auto& e : boundary_next) {
      if (visited.count(e.first)) continue;
      ++loops;
      uint32_t v = e.first;
      while (!visited.count(v)) {
        visited.insert(v);
        auto it = boundary_next.find(v);
        if (it == boundary_next.end()) break;
        v = it->second;
      }
    }
    if (pinched || loops != 1 || chi != 1) {
      return diag.fail(
          Status::kInvalidArgument,
          "cell '%s' is not a topological disc: %zu boundary loop(s), Euler characteristic %lld%s "
          "(%zu faces)",
          cell.name.c_str(), loops, static_cast<long long>(chi),
          pinched ? ", a pinched boundary vertex" : "", patch.faces.size());
    }
    // The loop, counter-clockwise (each boundary half-edge has the patch on its left).
    const uint32_t start = boundary_next.begin()->first;
    uint32_t v = start;
    do {
      patch.loop.push_back(v);
      v = boundary_next[v];
    } while (v != start && patch.loop.size() <= boundary_next.size());
    // Corners: the loop must be the cell's curves in order. Try each place the first curve can
    // start.
    const size_t n = patch.loop.size();
    auto curve = [&](int32_t id) {
      std::vector<uint32_t> line = edge_lines[static_cast<size_t>(std::abs(id)) - 1];
      if (id < 0) std::reverse(line.begin(), line.end());
      return line;
    };
    bool matched = false;
    for (size_t s0 = 0; s0 < n && !matched; ++s0) {
      size_t at = s0;
      std::vector<uint32_t> corners;
      bool good = true;
      size_t walked = 0;
      for (int32_t id : cell.edges) {
        const auto line = curve(id);
        corners.push_back(static_cast<uint32_t>(at % n));
        for (size_t i = 0; i < line.size() && good; ++i) {
          if (patch.to_cut_vertex[patch.loop[(at + i) % n]] != line[i]) good = false;
        }
        if (!good) break;
        at += line.size() - 1;
        walked += line.size() - 1;
      }
      if (good && walked == n && at % n == s0) {
        matched = true;
        patch.corners = std::move(corners);
      }
    }
    if (!matched) {
      return diag.fail(Status::kInvalidArgument,
                       "cell '%s': its boundary loop (%zu vertices) does not run through its "
                       "curves in the cell's "
                       "order",
                       cell.name.c_str(), n);
    }
    for (int32_t id : cell.edges)
      patch.edge_lengths.push_back(edge_len[static_cast<size_t>(std::abs(id)) - 1]);
  }
  return Status::kOk;
}

}  // namespace

double min_face_angle_deg(const TriangleMesh& mesh) {
  if (mesh.face_count() == 0) return 180.0;
  return mesh_min_angle(from_triangle_mesh(mesh)) * 180.0 / kPi;
}

Status decompose(const TriangleMesh& mesh, std::span<const SurfacePoint> landmarks,
                 const CellComplex& complex, const DecomposeOptions& options, Decomposition* out,
                 Diagnostics& diag) {
  if (out == nullptr) return diag.fail(Status::kNullArgument, "decompose: out is null");
  *out = Decomposition{};
  SSM_TRY(validate_complex(complex, diag));
  if (landmarks.size() != complex.vertices.size()) {
    return diag.fail(Status::kInvalidArgument,
                     "decompose: %zu landmark points for %zu complex vertices", landmarks.size(),
                     complex.vertices.size());
  }
  const double curve_snap = std::max(options.snap_distance, options.curve_snap);
  if (!(options.snap_distance >= 0.0 && options.snap_distance < 0.1) ||
      !(options.curve_snap >= 0.0 && options.curve_snap <= 0.25) ||
      !std::isfinite(options.curvature_weight) || options.curvature_weight < 0.0) {
    return diag.fail(Status::kInvalidArgument,
                     "decompose: snap_distance must be in [0, 0.1), curve_snap in "
                     "[0, 0.25] and curvature_weight >= 0 (got %g, %g, %g)",
                     options.snap_distance, options.curve_snap, options.curvature_weight);
  }
  GeodesicMesh g0;
  SSM_TRY(g0.build(mesh.view(), diag));
  for (size_t i = 0; i < landmarks.size(); ++i) {
    if (geodesic::validate_point(g0, landmarks[i], diag) != Status::kOk) {
      return diag.add_context("landmark '%s': ", complex.vertices[i].c_str());
    }
  }
  DecomposeReport& report = out->report;
  const WorkMesh m0 = from_triangle_mesh(mesh);
  report.min_angle_input_deg = mesh_min_angle(m0) * 180.0 / kPi;
  report.small_angle_faces_input = small_angle_faces(m0, 10.0);
  std::vector<std::string> names(complex.edges.size());
  for (size_t e = 0; e < names.size(); ++e) names[e] = edge_title(complex, e);

  // 1. Landmarks become vertices.
  Refiner r1(m0, options.snap_distance);
  std::vector<uint32_t> lm(landmarks.size());
  for (size_t i = 0; i < landmarks.size(); ++i) {
    bool snapped = false;
    const MeshPoint p = from_surface_point(g0, m0, landmarks[i], options.snap_distance, &snapped);
    report.points_snapped += snapped ? 1 : 0;
    if (p.kind != PointKind::kVertex) ++report.landmarks_inserted;
    lm[i] = r1.add(p);
    for (size_t j = 0; j < i; ++j) {
      if (lm[j] == lm[i]) {
        return diag.fail(Status::kInvalidArgument,
                         "decompose: landmarks '%s' and '%s' are the same point",
                         complex.vertices[j].c_str(), complex.vertices[i].c_str());
      }
    }
  }
  WorkMesh m1;
  SSM_TRY(r1.build(&m1, names, diag));
  const TriangleMesh t1 = to_triangle_mesh(m1);
  m1 = from_triangle_mesh(t1);  // positions exactly as the geodesic mesh sees them

  // 2. Curves.
  GeodesicMesh g1;
  SSM_TRY(g1.build(t1.view(), diag));
  if (options.curvature_weight > 0.0) {
    std::vector<double> defect(g1.vertex_count());
    SSM_TRY(geodesic::angle_defects(g1, defect, diag));
    const std::vector<double> area = geodesic::lumped_mass(g1);
    double mean = 0;
    for (size_t e = 0; e < g1.edge_count(); ++e) mean += g1.edge_length(static_cast<uint32_t>(e));
    mean /= static_cast<double>(std::max<size_t>(1, g1.edge_count()));
    std::vector<double> w(g1.vertex_count(), 1.0);
    for (size_t v = 0; v < w.size(); ++v) {
      if (area[v] > 0.0)
        w[v] = 1.0 + options.curvature_weight * std::fabs(defect[v]) / area[v] * mean * mean;
    }
    SSM_TRY(g1.set_vertex_weights(w, diag));
  }
  // Boundary: the outgoing boundary half-edge of each boundary vertex.
  std::unordered_map<uint32_t, uint32_t> boundary_out;
  std::unordered_set<uint32_t> pinched;
  for (uint32_t h = 0; h < g1.halfedge_count(); ++h) {
    if (g1.twin(h) != geodesic::kNone) continue;
    if (!boundary_out.emplace(g1.origin(h), h).second) pinched.insert(g1.origin(h));
  }
  std::vector<uint8_t> is_landmark(m1.pos.size(), 0);
  for (uint32_t v : lm) is_landmark[v] = 1;

  std::vector<std::vector<uint32_t>> lines(
      complex.edges.size());  // m1 vertex ids for boundary edges
  std::vector<std::vector<MeshPoint>> curve_points(complex.edges.size());
  std::vector<std::vector<uint32_t>> curve_faces(complex.edges.size());
  geodesic::ShortestPath sp;
  bool sp_ready = false;
  geodesic::SurfaceCurve curve;
  for (size_t e = 0; e < complex.edges.size(); ++e) {
    const ComplexEdge& edge = complex.edges[e];
    if (edge.boundary) {
      const uint32_t a = lm[edge.a], b = lm[edge.b];
      for (uint32_t v : {a, b}) {
        if (!boundary_out.count(v) || pinched.count(v)) {
          return diag.fail(Status::kInvalidArgument,
                           "%s: landmark '%s' is not on a (simple) mesh boundary", names[e].c_str(),
                           complex.vertices[v == a ? edge.a : edge.b].c_str());
        }
      }
      std::vector<uint32_t> loop;
      uint32_t v = a;
      do {
        loop.push_back(v);
        auto it = boundary_out.find(v);
        if (it == boundary_out.end() || pinched.count(v) || loop.size() > boundary_out.size()) {
          return diag.fail(Status::kInvalidArgument,
                           "%s: the mesh boundary through '%s' is not a simple loop",
                           names[e].c_str(), complex.vertices[edge.a].c_str());
        }
        v = g1.target(it->second);
      } while (v != a);
      const auto ib = std::find(loop.begin(), loop.end(), b);
      if (ib == loop.end()) {
        return diag.fail(Status::kInvalidArgument,
                         "%s: '%s' and '%s' are on different boundary loops", names[e].c_str(),
                         complex.vertices[edge.a].c_str(), complex.vertices[edge.b].c_str());
      }
      std::vector<uint32_t> forward(loop.begin(), ib + 1);
      std::vector<uint32_t> backward(1, a);
      for (size_t i = loop.size() - 1; i >= static_cast<size_t>(ib - loop.begin()); --i)
        backward.push_back(loop[i]);
      auto acceptable = [&](const std::vector<uint32_t>& arc) {
        size_t next_via = 0;
        for (size_t i = 1; i + 1 < arc.size(); ++i) {
          if (!is_landmark[arc[i]]) continue;
          if (next_via < edge.via.size() && arc[i] == lm[edge.via[next_via]]) {
            ++next_via;
            continue;
          }
          return false;
        }
        return next_via == edge.via.size();
      };
      const bool fa = acceptable(forward), fb = acceptable(backward);
      if (!fa && !fb) {
        return diag.fail(Status::kInvalidArgument,
                         "%s: both boundary arcs between its ends pass another landmark (or miss "
                         "its via points)",
                         names[e].c_str());
      }
      lines[e] = fa ? forward : backward;
      continue;
    }
    if (!sp_ready) {
      SSM_TRY(sp.create(g1, diag, options.steiner_points));
      sp.reserve_curve(&curve);
      sp_ready = true;
    }
    std::vector<uint32_t> stops = {edge.a};
    stops.insert(stops.end(), edge.via.begin(), edge.via.end());
    stops.push_back(edge.b);
    for (size_t s = 0; s + 1 < stops.size(); ++s) {
      geodesic::ShortestPathReport rep;
      const Status st = sp.run(SurfacePoint::vertex(lm[stops[s]]),
                               SurfacePoint::vertex(lm[stops[s + 1]]), &curve, &rep, diag);
      if (st != Status::kOk && st != Status::kNotConverged) {
        return diag.add_context("%s: geodesic from '%s' to '%s': ", names[e].c_str(),
                                complex.vertices[stops[s]].c_str(),
                                complex.vertices[stops[s + 1]].c_str());
      }
      for (size_t i = 0; i < curve.points.size(); ++i) {
        if (s > 0 && i == 0) continue;  // the join point is already there
        bool snapped = false;
        curve_points[e].push_back(
            from_surface_point(g1, m1, curve.points[i], curve_snap, &snapped));
        report.points_snapped += snapped ? 1 : 0;
        if (i > 0) curve_faces[e].push_back(curve.segment_faces[i - 1]);
      }
    }
  }
  diag.clear();

  // 3. Cut.
  Refiner r2(m1, options.snap_distance);
  std::unordered_map<uint32_t, int32_t> first_user;  // point -> first complex edge through it
  std::vector<std::vector<uint32_t>> edge_lines(complex.edges.size());
  for (size_t e = 0; e < complex.edges.size(); ++e) {
    std::vector<uint32_t>& line = edge_lines[e];
    if (complex.edges[e].boundary) {
      line = lines[e];
    } else {
      std::vector<uint32_t> ids(curve_points[e].size());
      for (size_t i = 0; i < ids.size(); ++i) ids[i] = r2.add(curve_points[e][i]);
      for (size_t i = 0; i < ids.size(); ++i) {
        if (i > 0) r2.chord(curve_faces[e][i - 1], ids[i - 1], ids[i], static_cast<int32_t>(e));
        if (line.empty() || line.back() != ids[i]) line.push_back(ids[i]);
      }
    }
    const ComplexEdge& edge = complex.edges[e];
    std::unordered_set<uint32_t> seen;
    for (size_t i = 0; i < line.size(); ++i) {
      const uint32_t v = line[i];
      const bool end = i == 0 || i + 1 == line.size();
      if (!seen.insert(v).second && !(end && edge.a == edge.b)) {
        return diag.fail(Status::kInvalidArgument, "cut: %s visits mesh vertex %u twice",
                         names[e].c_str(), v);
      }
      r2.set_owner(v, static_cast<int32_t>(e));
      if (v < is_landmark.size() && is_landmark[v]) {
        // Landmarks may be shared, but only as an end or via point of every curve through them.
        size_t which = 0;
        while (lm[which] != v) ++which;
        const bool allowed = which == edge.a || which == edge.b ||
                             std::find(edge.via.begin(), edge.via.end(), which) != edge.via.end();
        if (!allowed) {
          return diag.fail(Status::kInvalidArgument, "cut: %s passes through landmark '%s'",
                           names[e].c_str(), complex.vertices[which].c_str());
        }
        continue;
      }
      auto ins = first_user.emplace(v, static_cast<int32_t>(e));
      if (!ins.second && ins.first->second != static_cast<int32_t>(e)) {
        return diag.fail(
            Status::kInvalidArgument, "cut: curves touch: %s and %s share a point (mesh vertex %u)",
            names[static_cast<size_t>(ins.first->second)].c_str(), names[e].c_str(), v);
      }
    }
  }
  // A geodesic touching a boundary curve between two of its vertices splits that boundary edge.
  for (size_t e = 0; e < complex.edges.size(); ++e) {
    if (!complex.edges[e].boundary) continue;
    for (size_t i = 1; i < edge_lines[e].size(); ++i) {
      const uint32_t p = r2.point_on_edge(edge_lines[e][i - 1], edge_lines[e][i]);
      if (p == kNo) continue;
      const int32_t other = r2.owner(p);
      return diag.fail(
          Status::kInvalidArgument, "cut: curves touch: %s reaches the boundary curve of %s",
          other >= 0 ? names[static_cast<size_t>(other)].c_str() : "a curve", names[e].c_str());
    }
  }
  WorkMesh m2;
  SSM_TRY(r2.build(&m2, names, diag));
  report.faces_split = r2.faces_split();
  report.vertices_added = m2.pos.size() - m1.pos.size();

  std::unordered_set<uint64_t> cut_edges;
  std::vector<uint8_t> fixed(m2.pos.size(), 0);
  for (const auto& line : edge_lines) {
    for (size_t i = 0; i < line.size(); ++i) {
      fixed[line[i]] = 1;
      if (i > 0) cut_edges.insert(edge_key(line[i - 1], line[i]));
    }
  }
  for (uint32_t v : lm) fixed[v] = 1;
  {
    // Every cut segment must now be a mesh edge.
    auto he = halfedge_faces(m2);
    for (size_t e = 0; e < edge_lines.size(); ++e) {
      for (size_t i = 1; i < edge_lines[e].size(); ++i) {
        const uint32_t a = edge_lines[e][i - 1], b = edge_lines[e][i];
        if (!he.count(pair_key(a, b)) && !he.count(pair_key(b, a))) {
          return diag.fail(Status::kInternal,
                           "cut: segment %u-%u of %s is not a mesh edge after cutting", a, b,
                           names[e].c_str());
        }
      }
    }
    for (const auto& h : he) {
      const uint32_t a = static_cast<uint32_t>(h.first >> 32),
                     b = static_cast<uint32_t>(h.first & 0xffffffffu);
      if (!he.count(pair_key(b, a))) fixed[a] = fixed[b] = 1;  // mesh boundary stays put
    }
  }
  report.min_angle_before_deg = mesh_min_angle(m2) * 180.0 / kPi;
  report.small_angle_faces_before = small_angle_faces(m2, 10.0);

  // 4. Remeshing.
  std::vector<uint32_t> remap(m2.pos.size());
  std::iota(remap.begin(), remap.end(), 0u);
  if (options.remesh) {
    Remesher rm{m2, fixed, cut_edges, m0, g0, options, report, {}};
    rm.home.assign(m2.pos.size(), kNo);
    for (uint32_t v = 0; v < m0.pos.size() && v < m2.pos.size(); ++v) {
      const auto vf = g0.vertex_faces(v);
      if (!vf.empty()) rm.home[v] = vf[0];
    }
    const double mean_edge = rm.mean_edge();
    const double limit = options.collapse_fraction * mean_edge;
    for (int round = 0; round < options.remesh_rounds; ++round) {
      const size_t c = rm.collapses(limit);
      const size_t f = rm.flips(mean_edge);
      const size_t s = rm.smooth();
      report.collapses += c;
      report.flips += f;
      report.smoothed += s;
      if (c + f + s == 0) break;
    }
    std::vector<uint8_t> droppable(m2.pos.size(), 0);
    for (uint32_t v = 0; v < m2.pos.size(); ++v) droppable[v] = fixed[v] ? 0 : 1;
    remap = compact(&m2, droppable);
    for (auto& line : edge_lines) {
      for (uint32_t& v : line) v = remap[v];
    }
    std::unordered_set<uint64_t> remapped;
    for (const auto& line : edge_lines) {
      for (size_t i = 1; i < line.size(); ++i) remapped.insert(edge_key(line[i - 1], line[i]));
    }
    cut_edges.swap(remapped);
  }
  report.min_angle_after_deg = mesh_min_angle(m2) * 180.0 / kPi;
  report.small_angle_faces_after = small_angle_faces(m2, 10.0);

  // 4b. Dividing edges: an interior edge whose two ends lie on the same curve joins two points of
  // one straight side of the base polygon, so its mean-value image is a chord along that side and
  // the map is not one-to-one there (Floater's condition; e.g. an interior vertex whose
  // neighbours all lie on one side lands on the side). Splitting such an edge at its midpoint
  // gives the vertices behind it an interior neighbour.
  report.dividing_edges_split = split_dividing_edges(&m2, edge_lines, cut_edges);

  out->landmark_vertex.resize(lm.size());
  for (size_t i = 0; i < lm.size(); ++i) out->landmark_vertex[i] = remap[lm[i]];
  out->edge_vertices = edge_lines;
  out->edge_lengths.resize(edge_lines.size());
  for (size_t e = 0; e < edge_lines.size(); ++e)
    out->edge_lengths[e] = polyline_length(m2, edge_lines[e]);
  out->cut_vertex.assign(m2.pos.size(), 0);
  for (const auto& line : edge_lines) {
    for (uint32_t v : line) out->cut_vertex[v] = 1;
  }
  for (uint32_t v : out->landmark_vertex) out->cut_vertex[v] = 1;
  out->mesh = to_triangle_mesh(m2);

  // 5. Patches.
  SSM_TRY(build_patches(m2, complex, edge_lines, cut_edges, out->edge_lengths, out, diag));
  return Status::kOk;
}

}  // namespace ssm::correspond
