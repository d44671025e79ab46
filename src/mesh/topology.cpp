#include "mesh/topology.h"

#include <algorithm>
#include <numeric>

#include "mesh/edge_list.h"

namespace ssm {
namespace {

constexpr uint32_t kNoFace = 0xffffffffu;

class DisjointSets {
 public:
  explicit DisjointSets(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0u); }

  uint32_t find(uint32_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];  // path halving keeps the trees flat
      x = parent_[x];
    }
    return x;
  }
  void unite(uint32_t a, uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) {
      parent_[std::max(a, b)] = std::min(a, b);
    }
  }

 private:
  std::vector<uint32_t> parent_;
};

// Chains boundary edges (pairs of vertices) into loops. Each vertex's boundary edges are found
// through a CSR adjacency built by sorting; every edge is used once.
std::vector<std::vector<uint32_t>> trace_boundary_loops(
    size_t vertex_count, const std::vector<std::pair<uint32_t, uint32_t>>& edges) {
  std::vector<uint32_t> offsets(vertex_count + 1, 0);
  for (const auto& [a, b] : edges) {
    ++offsets[a + 1];
    ++offsets[b + 1];
  }
  for (size_t v = 0; v < vertex_count; ++v) {
    offsets[v + 1] += offsets[v];
  }
  std::vector<uint32_t> incident(offsets.back());
  std::vector<uint32_t> fill(offsets.begin(), offsets.end() - 1);
  for (uint32_t e = 0; e < edges.size(); ++e) {
    incident[fill[edges[e].first]++] = e;
    incident[fill[edges[e].second]++] = e;
  }

  std::vector<bool> used(edges.size(), false);
  std::vector<uint32_t> cursor(offsets.begin(), offsets.end() - 1);  // next candidate per vertex
  auto next_unused = [&](uint32_t v) -> int64_t {
    while (cursor[v] < offsets[v + 1]) {
      const uint32_t e = incident[cursor[v]++];
      if (!used[e]) {
        return e;
      }
    }
    return -1;
  };

  std::vector<std::vector<uint32_t>> loops;
  for (uint32_t start_edge = 0; start_edge < edges.size(); ++start_edge) {
    if (used[start_edge]) {
      continue;
    }
    used[start_edge] = true;
    const uint32_t start = edges[start_edge].first;
    std::vector<uint32_t> loop = {start};
    uint32_t current = edges[start_edge].second;
    while (current != start) {
      loop.push_back(current);
      const int64_t e = next_unused(current);
      if (e < 0) {
        break;  // an open chain: only possible around non-manifold configurations
      }
      used[e] = true;
      current = edges[e].first == current ? edges[e].second : edges[e].first;
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

}  // namespace

Status compute_topology(MeshView mesh, TopologyReport* out, Diagnostics& diag) {
  if (out == nullptr) {
    return diag.fail(Status::kNullArgument, "compute_topology: report is null");
  }
  const size_t n = mesh.vertex_count();
  const size_t face_count = mesh.face_count();
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    if (mesh.triangles[i] >= n) {
      return diag.fail(Status::kInvalidArgument,
                       "face %zu refers to vertex %u but the mesh has %zu vertices", i / 3,
                       mesh.triangles[i], n);
    }
  }
  TopologyReport report;
  report.faces = face_count;

  std::vector<bool> referenced(n, false);
  DisjointSets sets(n);
  for (size_t f = 0; f < face_count; ++f) {
    const uint32_t* t = &mesh.triangles[3 * f];
    referenced[t[0]] = referenced[t[1]] = referenced[t[2]] = true;
    sets.unite(t[0], t[1]);
    sets.unite(t[0], t[2]);
  }

  // Components are numbered in order of their smallest vertex.
  std::vector<int64_t> component_of_root(n, -1);
  auto component_of = [&](uint32_t v) -> size_t {
    const uint32_t root = sets.find(v);
    if (component_of_root[root] < 0) {
      component_of_root[root] = static_cast<int64_t>(report.components.size());
      report.components.emplace_back();
    }
    return static_cast<size_t>(component_of_root[root]);
  };
  for (uint32_t v = 0; v < n; ++v) {
    if (referenced[v]) {
      ++report.vertices;
      ++report.components[component_of(v)].vertices;
    } else {
      ++report.unreferenced_vertices;
    }
  }
  for (size_t f = 0; f < face_count; ++f) {
    ++report.components[component_of(mesh.triangles[3 * f])].faces;
  }

  // Edges; faces across each manifold interior edge become neighbours for the orientation walk.
  const std::vector<FaceSide> sides = sorted_face_sides(mesh);
  std::vector<std::pair<uint32_t, uint32_t>> boundary;
  struct Neighbour {
    uint32_t face;
    bool same_direction;  // both faces walk the shared edge the same way
  };
  // A face has three sides, so at most three manifold neighbours: fixed slots, no per-face lists.
  std::vector<Neighbour> neighbours(3 * face_count, Neighbour{kNoFace, false});
  auto add_neighbour = [&](uint32_t face, Neighbour nb) {
    for (int slot = 0; slot < 3; ++slot) {
      if (neighbours[3 * size_t{face} + slot].face == kNoFace) {
        neighbours[3 * size_t{face} + slot] = nb;
        return;
      }
    }
  };
  for_each_edge(sides, [&](size_t begin, size_t count) {
    const FaceSide& side = sides[begin];
    ComponentTopology& component = report.components[component_of(side.low())];
    ++report.edges;
    ++component.edges;
    if (count == 1) {
      ++report.boundary_edges;
      boundary.emplace_back(side.low(), side.high());
    } else if (count == 2) {
      const FaceSide& other = sides[begin + 1];
      const bool same = side.forward == other.forward;
      add_neighbour(side.face, Neighbour{other.face, same});
      add_neighbour(other.face, Neighbour{side.face, same});
    } else {
      ++report.non_manifold_edges;
      component.edge_manifold = false;
    }
  });

  // Orientability: flip faces breadth-first so neighbours agree; a contradiction means the
  // component cannot be oriented (Moebius strip, Klein bottle).
  std::vector<int8_t> flip(face_count, -1);
  std::vector<uint32_t> queue;
  for (size_t seed = 0; seed < face_count; ++seed) {
    if (flip[seed] >= 0) {
      continue;
    }
    flip[seed] = 0;
    queue.assign(1, static_cast<uint32_t>(seed));
    for (size_t head = 0; head < queue.size(); ++head) {
      const uint32_t f = queue[head];
      for (int slot = 0; slot < 3; ++slot) {
        const Neighbour& nb = neighbours[3 * size_t{f} + slot];
        if (nb.face == kNoFace) {
          break;
        }
        // Agreeing neighbours walk the shared edge in opposite directions once flips apply.
        const int8_t wanted = static_cast<int8_t>(flip[f] ^ (nb.same_direction ? 1 : 0));
        if (flip[nb.face] < 0) {
          flip[nb.face] = wanted;
          queue.push_back(nb.face);
        } else if (flip[nb.face] != wanted) {
          report.components[component_of(mesh.triangles[3 * f])].orientable = false;
        }
      }
    }
  }

  report.boundary_loops = trace_boundary_loops(n, boundary);
  for (const std::vector<uint32_t>& loop : report.boundary_loops) {
    ++report.components[component_of(loop.front())].boundary_loops;
  }

  report.genus_defined = true;
  for (ComponentTopology& c : report.components) {
    c.euler_characteristic = static_cast<int64_t>(c.vertices) - static_cast<int64_t>(c.edges) +
                             static_cast<int64_t>(c.faces);
    const int64_t twice_genus = 2 - c.euler_characteristic - static_cast<int64_t>(c.boundary_loops);
    c.genus_defined = c.edge_manifold && c.orientable && twice_genus >= 0 && twice_genus % 2 == 0;
    c.genus = c.genus_defined ? twice_genus / 2 : 0;
    report.genus_defined = report.genus_defined && c.genus_defined;
    report.genus += c.genus;
  }
  if (!report.genus_defined) {
    report.genus = 0;
  }
  report.euler_characteristic = static_cast<int64_t>(report.vertices) -
                                static_cast<int64_t>(report.edges) +
                                static_cast<int64_t>(report.faces);
  *out = std::move(report);
  return Status::kOk;
}

}  // namespace ssm
