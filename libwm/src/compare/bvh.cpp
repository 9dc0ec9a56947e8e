// The closest-point structure of wm-compare and of reference detection; see compare/bvh.hpp.
#include "compare/bvh.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <new>
#include <type_traits>
#if defined(__linux__)
#include <sys/mman.h>
#endif
#include <limits>
#include <numeric>
#include <string>

#include "core/parallel.hpp"
#include "wm/error.hpp"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF  // bit-identical results on machines with fused multiply-add
#endif

namespace wm::detail {

template <class T>
UninitializedArray<T>::UninitializedArray(std::size_t n) : size_(n) {
  static_assert(std::is_trivially_default_constructible_v<T> && std::is_trivially_destructible_v<T>);
  if (n == 0) return;
  if (n > std::numeric_limits<std::size_t>::max() / sizeof(T)) throw std::bad_alloc();
  const std::size_t bytes = n * sizeof(T);
  constexpr std::size_t kHuge = std::size_t(1) << 21;
  void* p = nullptr;
  if (bytes >= kHuge) {
    if (posix_memalign(&p, kHuge, bytes) != 0) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
    madvise(p, bytes, MADV_HUGEPAGE);  // advice only: without huge pages nothing changes
#endif
  } else {
    p = std::malloc(bytes);
    if (!p) throw std::bad_alloc();
  }
  data_.reset(static_cast<T*>(p));
}

template <class T>
void UninitializedArray<T>::Free::operator()(T* p) const noexcept {
  std::free(p);
}

template class UninitializedArray<SurfaceBvh::Node>;
template class UninitializedArray<SurfaceBvh::BuildItem>;
template class UninitializedArray<double>;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint32_t kLeafSize = 4;
// Barycentric slack of the line-triangle test, so that a line through a shared edge or vertex
// is not lost to rounding between the triangles around it.
constexpr double kEdgeSlack = 1e-9;

inline double dot3(const double* u, const double* v) { return (u[0] * v[0] + u[1] * v[1]) + u[2] * v[2]; }
inline void sub3(const double* u, const double* v, double* r) {
  r[0] = u[0] - v[0];
  r[1] = u[1] - v[1];
  r[2] = u[2] - v[2];
}
double squared_to(const double* p, const std::array<double, 3>& q) {
  const double x = p[0] - q[0], y = p[1] - q[1], z = p[2] - q[2];
  return (x * x + y * y) + z * z;
}

std::array<double, 3> closest_on_segment(const double* p, const double* a, const double* b) {
  double ab[3], ap[3];
  sub3(b, a, ab);
  sub3(p, a, ap);
  const double len2 = dot3(ab, ab);
  double t = len2 > 0 ? dot3(ap, ab) / len2 : 0.0;
  t = std::min(1.0, std::max(0.0, t));
  return {a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]};
}

// A triangle of zero area: the nearest of the closest points on its three segments (the first
// on ties, in the order ab, bc, ca).
std::array<double, 3> closest_on_degenerate(const double* p, const double* a, const double* b, const double* c) {
  std::array<double, 3> best = closest_on_segment(p, a, b);
  double d = squared_to(p, best);
  for (const auto& q : {closest_on_segment(p, b, c), closest_on_segment(p, c, a)}) {
    const double e = squared_to(p, q);
    if (e < d) {
      d = e;
      best = q;
    }
  }
  return best;
}

double box_squared(const double* p, const float* lo, const float* hi) {
  double s = 0;
  for (int k = 0; k < 3; ++k) {
    const double a = lo[k], b = hi[k];
    const double d = p[k] < a ? a - p[k] : (p[k] > b ? p[k] - b : 0.0);
    s += d * d;
  }
  return s;
}

// x rounded to a float no greater (down) or no smaller (up) than x: a box of floats that
// contains the double box.
float float_down(double x) {
  const float f = static_cast<float>(x);
  return double(f) > x ? std::nextafter(f, -std::numeric_limits<float>::infinity()) : f;
}
float float_up(double x) {
  const float f = static_cast<float>(x);
  return double(f) < x ? std::nextafter(f, std::numeric_limits<float>::infinity()) : f;
}

// The interval of t in [-bound, bound] for which o + t·d is inside the box; false if empty.
// inv[k] = 1 / d[k] (unused where d[k] = 0): products instead of quotients, the same interval to
// an ulp of t (a NaN product, 0·∞ for a d[k] too small to invert, constrains nothing).
bool box_interval(const double* o, const double* d, const double* inv, double bound, const float* lo, const float* hi,
                  double* t0, double* t1) {
  double a = -bound, b = bound;
  for (int k = 0; k < 3; ++k) {
    if (d[k] == 0) {
      if (o[k] < double(lo[k]) || o[k] > double(hi[k])) return false;
      continue;
    }
    double u = (double(lo[k]) - o[k]) * inv[k], v = (double(hi[k]) - o[k]) * inv[k];
    if (u > v) std::swap(u, v);
    a = std::max(a, u);
    b = std::min(b, v);
    if (a > b) return false;
  }
  *t0 = a;
  *t1 = b;
  return true;
}

// Line o + t·d against triangle abc (Möller–Trumbore, both sides); false if parallel or missed.
bool line_triangle(const double* o, const double* d, const double* a, const double* b, const double* c, double* t) {
  double e1[3], e2[3], s[3];
  for (int k = 0; k < 3; ++k) {
    e1[k] = b[k] - a[k];
    e2[k] = c[k] - a[k];
    s[k] = o[k] - a[k];
  }
  const double h[3] = {d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2], d[0] * e2[1] - d[1] * e2[0]};
  const double det = dot3(e1, h);
  const double scale = std::sqrt(dot3(e1, e1) * dot3(e2, e2));
  if (!(std::fabs(det) > 1e-14 * scale)) return false;
  const double inv = 1.0 / det;
  const double u = dot3(s, h) * inv;
  if (u < -kEdgeSlack || u > 1 + kEdgeSlack) return false;
  const double q[3] = {s[1] * e1[2] - s[2] * e1[1], s[2] * e1[0] - s[0] * e1[2], s[0] * e1[1] - s[1] * e1[0]};
  const double v = dot3(d, q) * inv;
  if (v < -kEdgeSlack || u + v > 1 + kEdgeSlack) return false;
  *t = dot3(e2, q) * inv;
  return true;
}

}  // namespace

std::array<double, 3> closest_point_on_triangle(const double* p, const double* a, const double* b, const double* c) {
  double ab[3], ac[3], ap[3], bp[3], cp[3];
  sub3(b, a, ab);
  sub3(c, a, ac);
  const double n[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
  if (dot3(n, n) == 0) return closest_on_degenerate(p, a, b, c);
  sub3(p, a, ap);
  const double d1 = dot3(ab, ap), d2 = dot3(ac, ap);
  if (d1 <= 0 && d2 <= 0) return {a[0], a[1], a[2]};
  sub3(p, b, bp);
  const double d3 = dot3(ab, bp), d4 = dot3(ac, bp);
  if (d3 >= 0 && d4 <= d3) return {b[0], b[1], b[2]};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double t = d1 / (d1 - d3);  // d1 − d3 = |ab|² > 0
    return {a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]};
  }
  sub3(p, c, cp);
  const double d5 = dot3(ab, cp), d6 = dot3(ac, cp);
  if (d6 >= 0 && d5 <= d6) return {c[0], c[1], c[2]};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double t = d2 / (d2 - d6);  // = |ac|² > 0
    return {a[0] + t * ac[0], a[1] + t * ac[1], a[2] + t * ac[2]};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));  // = |bc|² > 0
    return {b[0] + t * (c[0] - b[0]), b[1] + t * (c[1] - b[1]), b[2] + t * (c[2] - b[2])};
  }
  const double sum = (va + vb) + vc;
  if (!(sum > 0)) return closest_on_degenerate(p, a, b, c);  // cancellation on a sliver
  const double v = vb / sum, w = vc / sum;
  return {(a[0] + ab[0] * v) + ac[0] * w, (a[1] + ab[1] * v) + ac[1] * w, (a[2] + ab[2] * v) + ac[2] * w};
}

namespace {

// Nodes below a node of m triangles. The tree's shape depends on m alone (leaves of at most
// kLeafSize, halves of ⌊m/2⌋ and ⌈m/2⌉), and the counts of one depth take at most two values:
// the table holds every count the tree has.
std::size_t descendants(const std::vector<std::pair<std::size_t, std::size_t>>& table, std::size_t m) {
  for (const auto& e : table)
    if (e.first == m) return e.second;
  return 0;
}

void count_descendants(std::size_t m, std::vector<std::pair<std::size_t, std::size_t>>& table) {
  for (const auto& e : table)
    if (e.first == m) return;
  std::size_t d = 0;
  if (m > kLeafSize) {
    count_descendants(m / 2, table);
    count_descendants(m - m / 2, table);
    d = 2 + descendants(table, m / 2) + descendants(table, m - m / 2);
  }
  table.push_back({m, d});
}

// Subtrees of more triangles than this build their two halves in parallel.
constexpr std::size_t kParallelBuild = 1u << 14;

}  // namespace

// Node `node` covers items[begin, end); its children go to base and base + 1, the left child's
// descendants to the block after them, the right child's after those. The split is the median
// of the centroids along their widest axis (a total order: coordinate, then face index), so the
// tree — and every query — is the same whatever thread builds which subtree.
void SurfaceBvh::build_node(const BuildInput& in, std::size_t node, std::size_t base, std::size_t begin,
                            std::size_t end) {
  const std::size_t m = end - begin;
  if (m <= kLeafSize) {
    nodes_[node].first = std::uint32_t(begin);
    nodes_[node].count = std::uint32_t(m);
    return;
  }
  BuildItem* items = in.items;
  constexpr float kFloatInf = std::numeric_limits<float>::infinity();
  float lo[3] = {kFloatInf, kFloatInf, kFloatInf}, hi[3] = {-kFloatInf, -kFloatInf, -kFloatInf};
  for (std::size_t i = begin; i < end; ++i)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], items[i].centroid[k]);
      hi[k] = std::max(hi[k], items[i].centroid[k]);
    }
  int axis = 0;
  for (int k = 1; k < 3; ++k)
    if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
  const std::size_t mid = begin + m / 2;
  // The centroids travel with the faces (no indirect look-up): the comparisons, hence the
  // permutation nth_element makes, are those of sorting face indices by their centroids.
  std::nth_element(items + begin, items + mid, items + end, [axis](const BuildItem& x, const BuildItem& y) {
    const float cx = x.centroid[axis], cy = y.centroid[axis];
    return cx != cy ? cx < cy : x.face < y.face;
  });
  nodes_[node].first = std::uint32_t(base);
  nodes_[node].count = 0;
  const std::size_t left_base = base + 2, right_base = left_base + descendants(*in.table, m / 2);
  auto half = [&](std::size_t i) {
    if (i == 0) build_node(in, base, left_base, begin, mid);
    else build_node(in, base + 1, right_base, mid, end);
  };
  if (m > kParallelBuild) detail::parallel_for(2, half, 1);
  else {
    half(0);
    half(1);
  }
}

SurfaceBvh::SurfaceBvh(const Mesh& mesh) : SurfaceBvh(mesh.positions, mesh.faces) {}

// Steps: check the indices; the faces' centroids; the tree (median splits); the triangles'
// corners gathered in leaf order; the boxes, leaves first, then bottom-up.
SurfaceBvh::SurfaceBvh(const std::vector<double>& P, const std::vector<std::uint32_t>& F) {
  const std::size_t nf = F.size() / 3, nv = P.size() / 3;
  if (nf == 0) return;
  if (nf >= std::numeric_limits<std::uint32_t>::max() / 4)
    throw InputError("", "", "too many faces for the surface structure (" + std::to_string(nf) + ")");
  for (std::size_t i = 0; i < 3 * nf; ++i)
    if (F[i] >= nv) throw InputError("", "face " + std::to_string(i / 3), "vertex index out of range");
  UninitializedArray<BuildItem> items(nf);
  detail::parallel_for(nf, [&](std::size_t f) {
    for (std::size_t k = 0; k < 3; ++k)
      items[f].centroid[k] =
          static_cast<float>((P[3 * F[3 * f] + k] + P[3 * F[3 * f + 1] + k]) + P[3 * F[3 * f + 2] + k]);
    items[f].face = std::uint32_t(f);
  });
  std::vector<std::pair<std::size_t, std::size_t>> table;
  count_descendants(nf, table);
  nodes_ = UninitializedArray<Node>(1 + descendants(table, nf));
  build_node(BuildInput{&items[0], &table}, 0, 1, 0, nf);
  tri_ = UninitializedArray<double>(9 * nf);
  detail::parallel_for(nf, [&](std::size_t i) {
    const std::size_t f = items[i].face;
    for (std::size_t c = 0; c < 3; ++c)
      for (std::size_t k = 0; k < 3; ++k) tri_[9 * i + 3 * c + k] = P[3 * F[3 * f + c] + k];
  });
  set_boxes();
}

// A leaf's box from its corners (rounded outwards), in parallel; then the inner nodes' boxes,
// bottom-up (children have larger indices than their parent): unions of floats, exact.
void SurfaceBvh::set_boxes() {
  detail::parallel_for(nodes_.size(), [&](std::size_t n) {
    Node& node = nodes_[n];
    if (node.count == 0) return;
    double lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf};
    for (std::size_t i = node.first; i < std::size_t(node.first) + node.count; ++i)
      for (std::size_t c = 0; c < 9; ++c) {
        lo[c % 3] = std::min(lo[c % 3], tri_[9 * i + c]);
        hi[c % 3] = std::max(hi[c % 3], tri_[9 * i + c]);
      }
    for (int k = 0; k < 3; ++k) {
      node.lo[k] = float_down(lo[k]);
      node.hi[k] = float_up(hi[k]);
    }
  });
  for (std::size_t n = nodes_.size(); n-- > 0;) {
    Node& node = nodes_[n];
    if (node.count > 0) continue;
    for (int k = 0; k < 3; ++k) {
      node.lo[k] = std::min(nodes_[node.first].lo[k], nodes_[node.first + 1].lo[k]);
      node.hi[k] = std::max(nodes_[node.first].hi[k], nodes_[node.first + 1].hi[k]);
    }
  }
}

template <class Leaf>
void SurfaceBvh::descend(const double* p, const double* best, Leaf&& leaf) const {
  struct Entry {
    std::uint32_t node;
    double bound;
  };
  Entry stack[96];  // median splits: depth ≤ log2(faces) + 1 < 32, one pending sibling per level
  int top = 0;
  stack[top++] = {0, box_squared(p, nodes_[0].lo, nodes_[0].hi)};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.bound >= *best) continue;
    const Node& n = nodes_[e.node];
    if (n.count > 0) {
      for (std::uint32_t i = n.first; i < n.first + n.count; ++i) leaf(i);
      continue;
    }
    const std::uint32_t l = n.first, r = n.first + 1;
    const double dl = box_squared(p, nodes_[l].lo, nodes_[l].hi), dr = box_squared(p, nodes_[r].lo, nodes_[r].hi);
    if (dl <= dr) {
      if (dr < *best) stack[top++] = {r, dr};
      if (dl < *best) stack[top++] = {l, dl};
    } else {
      if (dl < *best) stack[top++] = {l, dl};
      if (dr < *best) stack[top++] = {r, dr};
    }
  }
}

double SurfaceBvh::squared_distance(const double* p) const {
  double best = kInf;
  if (nodes_.empty()) return best;
  descend(p, &best, [&](std::uint32_t i) {
    const double* t = &tri_[9 * std::size_t(i)];
    best = std::min(best, squared_to(p, closest_point_on_triangle(p, t, t + 3, t + 6)));
  });
  return best;
}

SurfaceBvh::Closest SurfaceBvh::closest(const double* p, double max_squared) const {
  Closest best;
  best.squared = kInf;
  if (!(max_squared > 0) || nodes_.empty()) return best;
  std::uint32_t best_tri = 0;
  bool found = false;
  best.squared = max_squared;
  descend(p, &best.squared, [&](std::uint32_t i) {
    const double* t = &tri_[9 * std::size_t(i)];
    const std::array<double, 3> q = closest_point_on_triangle(p, t, t + 3, t + 6);
    const double s = squared_to(p, q);
    if (s < best.squared || (!found && s <= best.squared)) {
      found = true;
      best.point = q;
      best.squared = s;
      best_tri = i;
    }
  });
  if (!found) {
    best.squared = kInf;
    return best;
  }
  const double* t = &tri_[9 * std::size_t(best_tri)];
  double e1[3], e2[3];
  sub3(t + 3, t, e1);
  sub3(t + 6, t, e2);
  const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
  const double len = std::sqrt(dot3(n, n));
  if (len > 0)
    for (int k = 0; k < 3; ++k) best.normal[std::size_t(k)] = n[k] / len;
  return best;
}

bool SurfaceBvh::nearest_crossing(const double* o, const double* d, double bound, double* t_out) const {
  if (nodes_.empty() || !(bound >= 0)) return false;
  double best = kInf, best_t = 0;
  // The smallest |t| a box can hold: 0 if its interval contains 0, else its nearer end.
  const double inv[3] = {d[0] != 0 ? 1 / d[0] : 0.0, d[1] != 0 ? 1 / d[1] : 0.0, d[2] != 0 ? 1 / d[2] : 0.0};
  auto reach = [&](const Node& n, double* m) {
    double t0, t1;
    if (!box_interval(o, d, inv, bound, n.lo, n.hi, &t0, &t1)) return false;
    *m = (t0 <= 0 && t1 >= 0) ? 0.0 : std::min(std::fabs(t0), std::fabs(t1));
    return true;
  };
  struct Entry {
    std::uint32_t node;
    double bound;
  };
  Entry stack[96];
  int top = 0;
  double m0;
  if (!reach(nodes_[0], &m0)) return false;
  stack[top++] = {0, m0};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.bound >= best) continue;
    const Node& n = nodes_[e.node];
    if (n.count > 0) {
      for (std::uint32_t i = n.first; i < n.first + n.count; ++i) {
        const double* t = &tri_[9 * std::size_t(i)];
        double h;
        if (line_triangle(o, d, t, t + 3, t + 6, &h) && std::fabs(h) <= bound && std::fabs(h) < best) {
          best = std::fabs(h);
          best_t = h;
        }
      }
      continue;
    }
    double ml = 0, mr = 0;
    const bool hl = reach(nodes_[n.first], &ml), hr = reach(nodes_[n.first + 1], &mr);
    if (hl && hr && ml > mr) {
      if (ml < best) stack[top++] = {n.first, ml};
      if (mr < best) stack[top++] = {n.first + 1, mr};
    } else {
      if (hr && mr < best) stack[top++] = {n.first + 1, mr};
      if (hl && ml < best) stack[top++] = {n.first, ml};
    }
  }
  if (best == kInf) return false;
  *t_out = best_t;
  return true;
}

}  // namespace wm::detail
