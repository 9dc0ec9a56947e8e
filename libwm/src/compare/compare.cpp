// Distortion metrics; see wm/compare.hpp for the definitions and docs/compare.md for sources.
#include "wm/compare.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

#include "core/parallel.hpp"
#include "wm/error.hpp"
#include "wm/random.hpp"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF  // bit-identical results on machines with fused multiply-add
#endif

namespace wm {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::size_t kLeafSize = 4;
constexpr std::size_t kMaxSamples = 1000000000;

inline double dot(const double* u, const double* v) { return (u[0] * v[0] + u[1] * v[1]) + u[2] * v[2]; }
inline void sub(const double* u, const double* v, double* r) {
  r[0] = u[0] - v[0];
  r[1] = u[1] - v[1];
  r[2] = u[2] - v[2];
}
inline double squared_to(const double* p, const double* q) {
  double d[3];
  sub(p, q, d);
  return dot(d, d);
}

double point_segment_squared(const double* p, const double* a, const double* b) {
  double ab[3], ap[3];
  sub(b, a, ab);
  sub(p, a, ap);
  const double len2 = dot(ab, ab);
  double t = len2 > 0 ? dot(ap, ab) / len2 : 0.0;
  t = std::min(1.0, std::max(0.0, t));
  const double q[3] = {a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]};
  return squared_to(p, q);
}

double degenerate_triangle_squared(const double* p, const double* a, const double* b, const double* c) {
  return std::min({point_segment_squared(p, a, b), point_segment_squared(p, b, c), point_segment_squared(p, c, a)});
}

double box_squared(const double* p, const double* lo, const double* hi) {
  double s = 0;
  for (int k = 0; k < 3; ++k) {
    double d = 0;
    if (p[k] < lo[k])
      d = lo[k] - p[k];
    else if (p[k] > hi[k])
      d = p[k] - hi[k];
    s += d * d;
  }
  return s;
}

// Sums of one direction: mean and RMS over area samples, max over everything.
struct Acc {
  double sum = 0, sum2 = 0, max = 0;
  Acc& operator+=(const Acc& o) {
    sum += o.sum;
    sum2 += o.sum2;
    max = std::max(max, o.max);
    return *this;
  }
};

bool has_surface(const Mesh& m) {
  const std::vector<double> c = cumulative_face_area(m);
  return !c.empty() && c.back() > 0;
}

}  // namespace

double point_triangle_squared_distance(const double* p, const double* a, const double* b, const double* c) {
  // Region analysis of the closest point (Voronoi regions of the vertices, edges and face).
  double ab[3], ac[3], ap[3], bp[3], cp[3];
  sub(b, a, ab);
  sub(c, a, ac);
  const double n[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
  if (dot(n, n) == 0) return degenerate_triangle_squared(p, a, b, c);
  sub(p, a, ap);
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return squared_to(p, a);
  sub(p, b, bp);
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return squared_to(p, b);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double t = d1 / (d1 - d3);  // d1 − d3 = |ab|² > 0
    const double q[3] = {a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]};
    return squared_to(p, q);
  }
  sub(p, c, cp);
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return squared_to(p, c);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double t = d2 / (d2 - d6);  // = |ac|² > 0
    const double q[3] = {a[0] + t * ac[0], a[1] + t * ac[1], a[2] + t * ac[2]};
    return squared_to(p, q);
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));  // = |bc|² > 0
    const double q[3] = {b[0] + t * (c[0] - b[0]), b[1] + t * (c[1] - b[1]), b[2] + t * (c[2] - b[2])};
    return squared_to(p, q);
  }
  const double sum = (va + vb) + vc;
  if (!(sum > 0)) return degenerate_triangle_squared(p, a, b, c);  // cancellation on a sliver
  const double v = vb / sum, w = vc / sum;
  const double q[3] = {(a[0] + ab[0] * v) + ac[0] * w, (a[1] + ab[1] * v) + ac[1] * w, (a[2] + ab[2] * v) + ac[2] * w};
  return squared_to(p, q);
}

// ---- BVH ------------------------------------------------------------------------------------

// Spreads the low 21 bits of x to every third bit (for a 63-bit Morton code).
static std::uint64_t spread3(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffull;
  x = (x | x << 16) & 0x1f0000ff0000ffull;
  x = (x | x << 8) & 0x100f00f00f00f00full;
  x = (x | x << 4) & 0x10c30c30c30c30c3ull;
  x = (x | x << 2) & 0x1249249249249249ull;
  return x;
}

TriangleBvh::TriangleBvh(const Mesh& mesh) {
  const std::size_t nf = mesh.num_faces(), nv = mesh.num_vertices();
  if (nf == 0) return;
  if (nf >= std::numeric_limits<std::uint32_t>::max() / 2)
    throw InputError("", "", "too many faces for the distance structure (" + std::to_string(nf) + ")");
  const auto& P = mesh.positions;
  const auto& F = mesh.faces;
  for (std::size_t i = 0; i < F.size(); ++i)
    if (F[i] >= nv) throw InputError("", "face " + std::to_string(i / 3), "vertex index out of range");
  // Triangles in Morton order of their centroids (ties broken by face index: a total order, so the
  // tree is the same with every standard library), then a binary radix tree over that order (each
  // node splits at the highest bit in which its codes differ); leaves hold at most kLeafSize
  // triangles. Bounds are computed bottom-up.
  std::vector<double> centroid(3 * nf);
  detail::parallel_for(nf, [&](std::size_t f) {
    for (int k = 0; k < 3; ++k)
      centroid[3 * f + k] = (P[3 * F[3 * f] + k] + P[3 * F[3 * f + 1] + k]) + P[3 * F[3 * f + 2] + k];
  });
  double clo[3] = {kInf, kInf, kInf}, chi[3] = {-kInf, -kInf, -kInf};
  for (std::size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      clo[k] = std::min(clo[k], centroid[3 * f + k]);
      chi[k] = std::max(chi[k], centroid[3 * f + k]);
    }
  std::vector<std::pair<std::uint64_t, std::uint32_t>> key(nf);
  detail::parallel_for(nf, [&](std::size_t f) {
    std::uint64_t code = 0;
    for (int k = 0; k < 3; ++k) {
      const double ext = chi[k] - clo[k];
      const double t = ext > 0 ? (centroid[3 * f + k] - clo[k]) / ext : 0.0;
      const auto cell = std::uint64_t(std::min(2097151.0, std::max(0.0, std::floor(t * 2097151.0))));
      code |= spread3(cell) << k;
    }
    key[f] = {code, std::uint32_t(f)};
  });
  std::sort(key.begin(), key.end());
  triangles_.resize(9 * nf);
  detail::parallel_for(nf, [&](std::size_t i) {
    const std::uint32_t f = key[i].second;
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) triangles_[9 * i + 3 * c + k] = P[3 * F[3 * f + c] + k];
  });
  // Topology, top-down: node n covers [begin, end) of the sorted triangles.
  struct Range {
    std::size_t begin, end;
  };
  std::vector<Range> range;
  range.reserve(2 * nf);  // a binary tree with at most nf leaves has < 2·nf nodes
  nodes_.reserve(2 * nf);
  range.push_back({0, nf});
  nodes_.push_back(Node{});
  for (std::size_t n = 0; n < nodes_.size(); ++n) {
    const Range r = range[n];
    if (r.end - r.begin <= kLeafSize) {
      nodes_[n].first = std::uint32_t(r.begin);
      nodes_[n].count = std::uint32_t(r.end - r.begin);
      continue;
    }
    // Split where the highest differing bit of the range's codes changes (the Morton cell
    // boundary, so that each child is a compact region); equal codes: at the middle.
    std::size_t mid = r.begin + (r.end - r.begin) / 2;
    const std::uint64_t first = key[r.begin].first, last = key[r.end - 1].first;
    if (first != last) {
      int bit = 63;
      while (!(((first ^ last) >> bit) & 1)) --bit;
      const std::uint64_t mask = ~std::uint64_t(0) << bit;  // the prefix up to and including `bit`
      const std::uint64_t target = (first & mask) | (std::uint64_t(1) << bit);
      mid = std::size_t(std::lower_bound(key.begin() + std::ptrdiff_t(r.begin), key.begin() + std::ptrdiff_t(r.end),
                                         std::make_pair(target, std::uint32_t(0))) -
                        key.begin());
    }
    nodes_[n].first = std::uint32_t(nodes_.size());
    nodes_[n].count = 0;
    nodes_.push_back(Node{});
    nodes_.push_back(Node{});
    range.push_back({r.begin, mid});
    range.push_back({mid, r.end});
  }
  nodes_.shrink_to_fit();
  // Bounds, bottom-up: children always have larger indices than their parent.
  for (std::size_t n = nodes_.size(); n-- > 0;) {
    Node& node = nodes_[n];
    for (int k = 0; k < 3; ++k) {
      node.lo[k] = kInf;
      node.hi[k] = -kInf;
    }
    if (node.count > 0) {
      for (std::size_t i = node.first; i < std::size_t(node.first) + node.count; ++i)
        for (int c = 0; c < 3; ++c)
          for (int k = 0; k < 3; ++k) {
            node.lo[k] = std::min(node.lo[k], triangles_[9 * i + 3 * c + k]);
            node.hi[k] = std::max(node.hi[k], triangles_[9 * i + 3 * c + k]);
          }
    } else {
      for (std::uint32_t child : {node.first, node.first + 1})
        for (int k = 0; k < 3; ++k) {
          node.lo[k] = std::min(node.lo[k], nodes_[child].lo[k]);
          node.hi[k] = std::max(node.hi[k], nodes_[child].hi[k]);
        }
    }
  }
}

double TriangleBvh::squared_distance(const double* p) const {
  if (nodes_.empty()) return kInf;
  double best = kInf;
  // Depth-first, nearer child first; a subtree is skipped when its box cannot hold anything
  // strictly nearer. The result is the minimum over all triangles whatever the visiting order.
  struct Entry {
    std::uint32_t node;
    double bound;
  };
  Entry stack[128];
  int top = 0;
  stack[top++] = {0, box_squared(p, nodes_[0].lo, nodes_[0].hi)};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.bound >= best) continue;
    const Node& n = nodes_[e.node];
    if (n.count > 0) {
      for (std::uint32_t i = n.first; i < n.first + n.count; ++i) {
        const double* t = &triangles_[9 * std::size_t(i)];
        best = std::min(best, point_triangle_squared_distance(p, t, t + 3, t + 6));
      }
      continue;
    }
    const std::uint32_t l = n.first, r = n.first + 1;
    const double dl = box_squared(p, nodes_[l].lo, nodes_[l].hi), dr = box_squared(p, nodes_[r].lo, nodes_[r].hi);
    // The depth is at most 63 (code bits) + 32 (halving equal codes), and the stack never holds
    // more than depth + 1 entries.
    if (dl <= dr) {
      if (dr < best) stack[top++] = {r, dr};
      if (dl < best) stack[top++] = {l, dl};
    } else {
      if (dl < best) stack[top++] = {l, dl};
      if (dr < best) stack[top++] = {r, dr};
    }
  }
  return best;
}

// ---- sampling -------------------------------------------------------------------------------

std::vector<double> cumulative_face_area(const Mesh& mesh) {
  const std::size_t nf = mesh.num_faces();
  const auto& P = mesh.positions;
  const auto& F = mesh.faces;
  std::vector<double> area(nf);
  detail::parallel_for(nf, [&](std::size_t f) {
    const double* a = &P[3 * F[3 * f]];
    const double* b = &P[3 * F[3 * f + 1]];
    const double* c = &P[3 * F[3 * f + 2]];
    double ab[3], ac[3];
    sub(b, a, ab);
    sub(c, a, ac);
    const double n[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
    area[f] = 0.5 * std::sqrt(dot(n, n));
  });
  for (std::size_t f = 1; f < nf; ++f) area[f] += area[f - 1];  // sequential: a fixed order
  return area;
}

std::array<double, 3> surface_sample(const Mesh& mesh, const std::vector<double>& cum, std::size_t i,
                                     std::size_t count, std::uint64_t seed) {
  const double total = cum.back();
  const double u0 = unit_from_bits(random_bits(seed, 3 * std::uint64_t(i)));
  const double r1 = unit_from_bits(random_bits(seed, 3 * std::uint64_t(i) + 1));
  const double r2 = unit_from_bits(random_bits(seed, 3 * std::uint64_t(i) + 2));
  const double target = (double(i) + u0) / double(count) * total;
  std::size_t f = std::size_t(std::upper_bound(cum.begin(), cum.end(), target) - cum.begin());
  if (f >= cum.size()) {  // target rounded up to the total: the last face of non-zero area
    f = cum.size() - 1;
    while (f > 0 && cum[f] == cum[f - 1]) --f;
  }
  const auto& P = mesh.positions;
  const double* a = &P[3 * mesh.faces[3 * f]];
  const double* b = &P[3 * mesh.faces[3 * f + 1]];
  const double* c = &P[3 * mesh.faces[3 * f + 2]];
  const double s = std::sqrt(r1);
  const double wa = 1.0 - s, wb = s * (1.0 - r2), wc = s * r2;
  return {(wa * a[0] + wb * b[0]) + wc * c[0], (wa * a[1] + wb * b[1]) + wc * c[1], (wa * a[2] + wb * b[2]) + wc * c[2]};
}

OneSidedDistance one_sided_distance(const Mesh& from, const TriangleBvh& to, std::size_t samples, std::uint64_t seed,
                                    std::vector<double>* vertex_distances) {
  if (samples == 0 || samples > kMaxSamples)
    throw UsageError("the sample count must be in [1, " + std::to_string(kMaxSamples) + "]");
  const std::vector<double> cum = cumulative_face_area(from);
  if (cum.empty() || !(cum.back() > 0)) throw InputError("", "", "no face of non-zero area: no surface to sample");
  OneSidedDistance r;
  Acc area = detail::parallel_sum<Acc>(samples, [&](std::size_t i) {
    const std::array<double, 3> p = surface_sample(from, cum, i, samples, seed);
    const double d = std::sqrt(to.squared_distance(p.data()));
    return Acc{d, d * d, d};
  });
  r.samples = samples;
  r.mean = area.sum / double(samples);
  r.rms = std::sqrt(area.sum2 / double(samples));
  r.max = area.max;
  // Vertices: every vertex is measured (for heat maps); those of a face also enter the max.
  const std::size_t nv = from.num_vertices();
  std::vector<std::uint8_t> used(nv, 0);
  for (std::uint32_t v : from.faces) used[v] = 1;
  std::vector<double> local;
  std::vector<double>& vd = vertex_distances ? *vertex_distances : local;
  vd.assign(nv, 0.0);
  detail::parallel_for(nv, [&](std::size_t v) {
    if (!used[v] && !vertex_distances) return;
    vd[v] = std::sqrt(to.squared_distance(&from.positions[3 * v]));
  });
  for (std::size_t v = 0; v < nv; ++v)
    if (used[v]) {
      r.max = std::max(r.max, vd[v]);
      ++r.vertex_samples;
    }
  return r;
}

// ---- comparison -----------------------------------------------------------------------------

bool same_connectivity(const Mesh& a, const Mesh& b) {
  return a.num_vertices() == b.num_vertices() && a.faces == b.faces;
}

Comparison compare_meshes(const Mesh& a, const Mesh& b, const CompareOptions& o, const std::string& name_a,
                          const std::string& name_b) {
  if (o.samples == 0 || o.samples > kMaxSamples)
    throw UsageError("--samples must be in [1, " + std::to_string(kMaxSamples) + "]");
  if (!has_surface(a)) throw InputError(name_a, "", "no face of non-zero area: no surface to compare");
  if (!has_surface(b)) throw InputError(name_b, "", "no face of non-zero area: no surface to compare");
  Comparison r;
  r.same_connectivity = same_connectivity(a, b);
  r.bbox_diagonal = bbox_diagonal(a);
  if (r.same_connectivity && a.positions == b.positions) {
    // The same mesh: every distance is 0. Sampling would report rounding noise (~1e-16 of the
    // size: a sample is never exactly on its own triangle's plane), so it is skipped.
    r.max = r.mean = r.rms = 0;
    r.vertex_values.assign(a.num_vertices(), 0.0);
    return r;
  }
  std::vector<double> a_vertex_distance;
  {
    TriangleBvh bvh_b(b);
    r.a_to_b = one_sided_distance(a, bvh_b, o.samples, o.seed, &a_vertex_distance);
  }
  {
    TriangleBvh bvh_a(a);
    r.b_to_a = one_sided_distance(b, bvh_a, o.samples, o.seed + 1);
  }
  r.hausdorff = std::max(r.a_to_b.max, r.b_to_a.max);
  r.mean_distance = std::max(r.a_to_b.mean, r.b_to_a.mean);
  r.rms_distance = std::max(r.a_to_b.rms, r.b_to_a.rms);
  r.mrms_percent = r.bbox_diagonal > 0 ? 100.0 * r.rms_distance / r.bbox_diagonal : 0.0;
  if (r.same_connectivity) {
    const std::size_t n = a.num_vertices();
    r.vertex_values.assign(n, 0.0);
    detail::parallel_for(n, [&](std::size_t v) {
      r.vertex_values[v] = std::sqrt(squared_to(&a.positions[3 * v], &b.positions[3 * v]));
    });
    Acc d = detail::parallel_sum<Acc>(n, [&](std::size_t v) {
      const double x = r.vertex_values[v];
      return Acc{x, x * x, x};
    });
    r.max = n ? d.max : 0.0;
    r.mean = n ? d.sum / double(n) : 0.0;
    r.rms = n ? std::sqrt(d.sum2 / double(n)) : 0.0;
  } else {
    r.vertex_values = std::move(a_vertex_distance);
  }
  return r;
}

// ---- heat map -------------------------------------------------------------------------------

namespace {

void put_le(std::vector<std::uint8_t>& out, std::uint64_t bits, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(std::uint8_t(bits >> (8 * i)));
}
void put_double(std::vector<std::uint8_t>& out, double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, 8);
  put_le(out, bits, 8);
}
void put_float(std::vector<std::uint8_t>& out, float v) {
  std::uint32_t bits;
  std::memcpy(&bits, &v, 4);
  put_le(out, bits, 4);
}

}  // namespace

std::vector<std::uint8_t> heatmap_ply(const Mesh& mesh, const std::vector<double>& values) {
  const std::size_t nv = mesh.num_vertices(), nf = mesh.num_faces();
  double top = 0;
  for (std::size_t v = 0; v < nv && v < values.size(); ++v)
    if (std::isfinite(values[v])) top = std::max(top, values[v]);
  std::string header = "ply\nformat binary_little_endian 1.0\ncomment wm-compare heat map: quality = distance, "
                       "colour ramp blue (0) - green - red (" + std::to_string(top) + ")\nelement vertex " +
                       std::to_string(nv) +
                       "\nproperty double x\nproperty double y\nproperty double z\nproperty float quality\n"
                       "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face " +
                       std::to_string(nf) + "\nproperty list uchar int vertex_indices\nend_header\n";
  std::vector<std::uint8_t> out(header.begin(), header.end());
  out.reserve(out.size() + nv * 31 + nf * 13);
  for (std::size_t v = 0; v < nv; ++v) {
    for (int k = 0; k < 3; ++k) put_double(out, mesh.positions[3 * v + k]);
    const double x = v < values.size() ? values[v] : std::numeric_limits<double>::quiet_NaN();
    put_float(out, float(x));
    std::uint8_t rgb[3] = {128, 128, 128};  // grey: no value
    if (std::isfinite(x)) {
      const double t = top > 0 ? std::min(1.0, std::max(0.0, x / top)) : 0.0;
      const double r = std::max(0.0, 2 * t - 1), g = 1 - std::fabs(2 * t - 1), b = std::max(0.0, 1 - 2 * t);
      rgb[0] = std::uint8_t(std::lround(255 * r));
      rgb[1] = std::uint8_t(std::lround(255 * g));
      rgb[2] = std::uint8_t(std::lround(255 * b));
    }
    out.insert(out.end(), rgb, rgb + 3);
  }
  for (std::size_t f = 0; f < nf; ++f) {
    out.push_back(3);
    for (int c = 0; c < 3; ++c) put_le(out, mesh.faces[3 * f + c], 4);
  }
  return out;
}

}  // namespace wm
