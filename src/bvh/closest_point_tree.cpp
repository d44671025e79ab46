#include "bvh/closest_point_tree.h"

#include <algorithm>
#include <cmath>

#include "geometry/point_triangle.h"

namespace ssm::bvh {
namespace {

// Float bounds that still contain the double coordinates: one ulp outwards.
float round_down(double x) { return std::nextafter(static_cast<float>(x), -INFINITY); }
float round_up(double x) { return std::nextafter(static_cast<float>(x), INFINITY); }

// Median splits of more than kLeafSize elements leave at least two per leaf, so a tree over n
// elements has at most n nodes; the depth is at most log2(n) + 1 < 40 for 32-bit counts.
constexpr int kStackSize = 96;

double box_squared_distance(const float lo[3], const float hi[3], const double p[3]) {
  double sum = 0;
  for (int c = 0; c < 3; ++c) {
    const double below = double{lo[c]} - p[c];
    const double above = p[c] - double{hi[c]};
    const double gap = below > 0 ? below : (above > 0 ? above : 0.0);
    sum += gap * gap;
  }
  return sum;
}

}  // namespace

template <typename Real>
uint32_t ClosestPointTree<Real>::max_nodes(uint32_t elements) {
  return elements + 1;
}

template <typename Real>
size_t ClosestPointTree<Real>::bytes_required(uint32_t max_elements) {
  const size_t n = max_elements;
  return (size_t{max_nodes(max_elements)} * sizeof(Node) + alignof(Node)) +
         (n * sizeof(uint32_t) + alignof(uint32_t)) + (3 * n * sizeof(float) + alignof(float));
}

template <typename Real>
Status ClosestPointTree<Real>::init(uint32_t max_elements, Arena& arena) {
  std::span<Node> nodes;
  std::span<uint32_t> order;
  std::span<float> centroids;
  if (arena.allocate_array(max_nodes(max_elements), &nodes) != Status::kOk ||
      arena.allocate_array(max_elements, &order) != Status::kOk ||
      arena.allocate_array(3 * size_t{max_elements}, &centroids) != Status::kOk) {
    return Status::kOutOfMemory;
  }
  nodes_ = nodes.data();
  order_ = order.data();
  centroids_ = centroids.data();
  capacity_ = max_elements;
  element_count_ = 0;
  node_count_ = 0;
  return Status::kOk;
}

template <typename Real>
void ClosestPointTree<Real>::element_bounds(uint32_t element, double lo[3], double hi[3]) const {
  if (triangles_ == nullptr) {
    for (int c = 0; c < 3; ++c) lo[c] = hi[c] = positions_[3 * size_t{element} + c];
    return;
  }
  const uint32_t* t = &triangles_[3 * size_t{element}];
  for (int c = 0; c < 3; ++c) {
    const double a = positions_[3 * size_t{t[0]} + c];
    const double b = positions_[3 * size_t{t[1]} + c];
    const double d = positions_[3 * size_t{t[2]} + c];
    lo[c] = std::min({a, b, d});
    hi[c] = std::max({a, b, d});
  }
}

template <typename Real>
void ClosestPointTree<Real>::leaf_bounds(Node& node) const {
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (uint32_t i = node.first; i < node.first + node.count; ++i) {
    double elo[3], ehi[3];
    element_bounds(order_[i], elo, ehi);
    for (int c = 0; c < 3; ++c) {
      lo[c] = std::min(lo[c], elo[c]);
      hi[c] = std::max(hi[c], ehi[c]);
    }
  }
  for (int c = 0; c < 3; ++c) {
    node.lo[c] = round_down(lo[c]);
    node.hi[c] = round_up(hi[c]);
  }
}

template <typename Real>
void ClosestPointTree<Real>::build_topology() {
  // The topology only; the bounds come from refit().
  struct Range {
    uint32_t node, begin, end;
  };
  Range stack[kStackSize];
  int top = 0;
  for (uint32_t e = 0; e < element_count_; ++e) order_[e] = e;
  node_count_ = 1;
  stack[top++] = {0, 0, element_count_};
  while (top > 0) {
    const Range range = stack[--top];
    Node& node = nodes_[range.node];
    const uint32_t count = range.end - range.begin;
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t i = range.begin; i < range.end; ++i) {
      const float* c = &centroids_[3 * size_t{order_[i]}];
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], c[k]);
        hi[k] = std::max(hi[k], c[k]);
      }
    }
    int axis = 0;
    for (int k = 1; k < 3; ++k) {
      if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
    }
    // All centroids in one place cannot be split by position; such a cluster stays one leaf.
    if (count <= kLeafSize || !(hi[axis] > lo[axis]) || top + 2 > kStackSize) {
      node.first = range.begin;
      node.count = count;
      continue;
    }
    const uint32_t middle = range.begin + count / 2;
    const float* centroids = centroids_;
    std::nth_element(order_ + range.begin, order_ + middle, order_ + range.end,
                     [centroids, axis](uint32_t a, uint32_t b) {
                       return centroids[3 * size_t{a} + axis] < centroids[3 * size_t{b} + axis];
                     });
    node.first = node_count_;
    node.count = 0;
    node_count_ += 2;
    stack[top++] = {node.first + 1, middle, range.end};
    stack[top++] = {node.first, range.begin, middle};
  }
}

template <typename Real>
Status ClosestPointTree<Real>::build_triangles(const Real* positions, const uint32_t* triangles,
                                               uint32_t triangle_count) {
  if (triangle_count == 0 || triangle_count > capacity_ || positions == nullptr ||
      triangles == nullptr) {
    return Status::kInvalidArgument;
  }
  positions_ = positions;
  triangles_ = triangles;
  element_count_ = triangle_count;
  for (uint32_t e = 0; e < triangle_count; ++e) {
    const uint32_t* t = &triangles[3 * size_t{e}];
    for (int c = 0; c < 3; ++c) {
      centroids_[3 * size_t{e} + c] = static_cast<float>((double{positions[3 * size_t{t[0]} + c]} +
                                                          double{positions[3 * size_t{t[1]} + c]} +
                                                          double{positions[3 * size_t{t[2]} + c]}) /
                                                         3.0);
    }
  }
  build_topology();
  refit();
  return Status::kOk;
}

template <typename Real>
Status ClosestPointTree<Real>::build_points(const Real* positions, uint32_t point_count) {
  if (point_count == 0 || point_count > capacity_ || positions == nullptr) {
    return Status::kInvalidArgument;
  }
  // A point is a triangle with three equal corners for the build; queries special-case it.
  positions_ = positions;
  triangles_ = nullptr;
  element_count_ = point_count;
  for (uint32_t e = 0; e < point_count; ++e) {
    for (int c = 0; c < 3; ++c)
      centroids_[3 * size_t{e} + c] = static_cast<float>(positions[3 * size_t{e} + c]);
  }
  build_topology();
  refit();
  return Status::kOk;
}

template <typename Real>
void ClosestPointTree<Real>::refit() {
  // Children always come after their parent: one reverse sweep sees them first.
  for (uint32_t i = node_count_; i-- > 0;) {
    Node& node = nodes_[i];
    if (node.count > 0) {
      leaf_bounds(node);
      continue;
    }
    const Node& left = nodes_[node.first];
    const Node& right = nodes_[node.first + 1];
    for (int c = 0; c < 3; ++c) {
      node.lo[c] = std::min(left.lo[c], right.lo[c]);
      node.hi[c] = std::max(left.hi[c], right.hi[c]);
    }
  }
}

template <typename Real>
double ClosestPointTree<Real>::squared_distance_to(const double p[3], uint32_t element,
                                                   ClosestHit* hit) const {
  if (triangles_ == nullptr) {
    const Real* q = &positions_[3 * size_t{element}];
    double sum = 0;
    for (int c = 0; c < 3; ++c) {
      hit->point[c] = q[c];
      const double delta = p[c] - double{q[c]};
      sum += delta * delta;
    }
    hit->element = element;
    hit->squared_distance = sum;
    hit->u = hit->v = 0;
    return sum;
  }
  const uint32_t* t = &triangles_[3 * size_t{element}];
  auto corner = [&](int k) {
    const Real* q = &positions_[3 * size_t{t[k]}];
    return geometry::Vec3d{double{q[0]}, double{q[1]}, double{q[2]}};
  };
  const geometry::TrianglePoint closest =
      geometry::closest_point_on_triangle({p[0], p[1], p[2]}, corner(0), corner(1), corner(2));
  hit->element = element;
  hit->squared_distance = closest.squared_distance;
  hit->point[0] = closest.point.x;
  hit->point[1] = closest.point.y;
  hit->point[2] = closest.point.z;
  hit->u = closest.u;
  hit->v = closest.v;
  return closest.squared_distance;
}

template <typename Real>
bool ClosestPointTree<Real>::closest(const double p[3], double radius, ClosestHit* hit) const {
  hit->element = UINT32_MAX;
  if (node_count_ == 0) return false;
  // Elements exactly at the radius count too (a warm-start radius is attained by its partner).
  double best = radius < INFINITY ? radius * radius * (1 + 1e-12) + 1e-300 : INFINITY;
  struct Entry {
    uint32_t node;
    double distance;
  };
  Entry stack[kStackSize];
  int top = 0;
  const double root = box_squared_distance(nodes_[0].lo, nodes_[0].hi, p);
  if (!(root <= best)) return false;
  stack[top++] = {0, root};
  ClosestHit candidate;
  while (top > 0) {
    const Entry entry = stack[--top];
    if (entry.distance > best) continue;
    const Node& node = nodes_[entry.node];
    if (node.count > 0) {
      for (uint32_t i = node.first; i < node.first + node.count; ++i) {
        if (squared_distance_to(p, order_[i], &candidate) <= best) {
          best = candidate.squared_distance;
          *hit = candidate;
        }
      }
      continue;
    }
    const uint32_t a = node.first, b = node.first + 1;
    const double da = box_squared_distance(nodes_[a].lo, nodes_[a].hi, p);
    const double db = box_squared_distance(nodes_[b].lo, nodes_[b].hi, p);
    // The nearer child is popped first.
    if (da <= db) {
      if (db <= best) stack[top++] = {b, db};
      if (da <= best) stack[top++] = {a, da};
    } else {
      if (da <= best) stack[top++] = {a, da};
      if (db <= best) stack[top++] = {b, db};
    }
  }
  return hit->element != UINT32_MAX;
}

template class ClosestPointTree<float>;
template class ClosestPointTree<double>;

}  // namespace ssm::bvh
