// Remesher step 1 (wm/remesh.hpp, docs/remesh.md "Features"): the edges the simplification must
// keep, the charts they bound, and the components that cannot be remeshed at all.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "method/remesh/parts.hpp"

namespace wm::detail::remesh {
namespace {

std::uint32_t find_root(std::vector<std::uint32_t>& parent, std::uint32_t x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

std::array<double, 3> face_normal(const Mesh& m, std::size_t f) {
  const double* a = &m.positions[3 * std::size_t(m.faces[3 * f])];
  const double* b = &m.positions[3 * std::size_t(m.faces[3 * f + 1])];
  const double* c = &m.positions[3 * std::size_t(m.faces[3 * f + 2])];
  const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  std::array<double, 3> n{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
  const double l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (l > 0)
    for (double& x : n) x /= l;
  return n;
}

void mark_unusable(Features& f, std::uint32_t vertex, const std::string& why) {
  const std::uint32_t c = f.component[vertex];
  if (c != kNone && f.unusable[c].empty()) f.unusable[c] = why;
}

void add_feature(Features& f, std::uint32_t a, std::uint32_t b) {
  if (!f.edges.insert(edge_key(a, b)).second) return;
  if (f.count[a] < 255) ++f.count[a];
  if (f.count[b] < 255) ++f.count[b];
}

// Every edge once: boundary, seam, dihedral and non-manifold edges; charts joined across the others.
void classify_edges(const Mesh& m, const std::vector<std::uint32_t>& sf, double feature_angle, Features& out) {
  const std::size_t nf = m.num_faces();
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> corners;  // edge → corners c (edge c → next(c))
  corners.reserve(2 * 3 * nf);
  for (std::size_t c = 0; c < 3 * nf; ++c) {
    const std::uint32_t a = m.faces[c], b = m.faces[c % 3 == 2 ? c - 2 : c + 1];
    corners[edge_key(a, b)].push_back(std::uint32_t(c));
  }
  // Sorted keys: the union order and the messages do not depend on the hash table.
  std::vector<std::uint64_t> keys;
  keys.reserve(corners.size());
  for (const auto& kv : corners) keys.push_back(kv.first);
  std::sort(keys.begin(), keys.end());
  std::vector<std::uint32_t> parent(nf);
  std::iota(parent.begin(), parent.end(), 0u);
  const double cos_limit = feature_angle > 0 && feature_angle < 180 ? std::cos(feature_angle * M_PI / 180) : -2.0;
  auto next = [](std::uint32_t c) { return c % 3 == 2 ? c - 2 : c + 1; };
  for (std::uint64_t key : keys) {
    const std::vector<std::uint32_t>& cs = corners[key];
    const std::uint32_t a = std::uint32_t(key >> 32), b = std::uint32_t(key);
    if (cs.size() == 1) {
      add_feature(out, a, b);
      out.boundary[a] = out.boundary[b] = 1;
      continue;
    }
    if (cs.size() > 2) {
      mark_unusable(out, a, "non-manifold edge between vertices " + std::to_string(a) + " and " + std::to_string(b));
      continue;
    }
    const std::uint32_t c0 = cs[0], c1 = cs[1];
    if (m.faces[c0] == m.faces[c1]) {
      mark_unusable(out, a,
                    "inconsistently oriented faces " + std::to_string(c0 / 3) + " and " + std::to_string(c1 / 3));
      continue;
    }
    // c0 runs p→q, c1 runs q→p: the same source copies on both sides, or a seam.
    const bool seam = sf[c0] != sf[next(c1)] || sf[next(c0)] != sf[c1];
    const std::array<double, 3> n0 = face_normal(m, c0 / 3), n1 = face_normal(m, c1 / 3);
    const bool sharp = n0[0] * n1[0] + n0[1] * n1[1] + n0[2] * n1[2] < cos_limit;
    if (seam || sharp) {
      add_feature(out, a, b);
    } else {
      const std::uint32_t r0 = find_root(parent, c0 / 3), r1 = find_root(parent, c1 / 3);
      if (r0 != r1) parent[std::max(r0, r1)] = std::min(r0, r1);
    }
  }
  out.chart.resize(nf);
  for (std::size_t f = 0; f < nf; ++f) out.chart[f] = find_root(parent, std::uint32_t(f));
}

// A vertex whose faces form more than one fan (two cones touching at a point) is non-manifold:
// it is kept in the base (a collapse would need one ring), the rest of its component is remeshed.
void check_vertex_fans(const Mesh& m, Features& out) {
  const std::size_t nv = m.num_vertices(), nf = m.num_faces();
  std::vector<std::uint32_t> first(nv + 1, 0), inc(3 * nf);
  for (std::uint32_t v : m.faces) ++first[v + 1];
  for (std::size_t v = 0; v < nv; ++v) first[v + 1] += first[v];
  std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
  for (std::size_t c = 0; c < 3 * nf; ++c) inc[fill[m.faces[c]]++] = std::uint32_t(c);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> link;  // (a, b) of each face (v, a, b)
  for (std::size_t v = 0; v < nv; ++v) {
    if (first[v] == first[v + 1] || !out.unusable[out.component[v]].empty()) continue;
    link.clear();
    for (std::uint32_t k = first[v]; k < first[v + 1]; ++k) {
      const std::uint32_t c = inc[k], f = c / 3, q = c % 3;
      link.push_back({m.faces[3 * f + (q + 1) % 3], m.faces[3 * f + (q + 2) % 3]});
    }
    // Walk one fan from a start (an `a` that is no `b`, or any) and count the faces reached.
    std::uint32_t start = link[0].first;
    for (const auto& e : link)
      if (std::none_of(link.begin(), link.end(), [&](const auto& g) { return g.second == e.first; })) start = e.first;
    std::size_t reached = 0;
    for (std::uint32_t x = start; reached <= link.size();) {
      auto it = std::find_if(link.begin(), link.end(), [&](const auto& g) { return g.first == x; });
      if (it == link.end()) break;
      ++reached;
      x = it->second;
      if (x == start) break;
    }
    if (reached != link.size()) out.count[v] = 255;  // never removed: the base keeps it
  }
}

// With a feature angle, a vertex where its feature path (a boundary, a seam, a sharp edge) turns
// by more than that angle is a corner: never removed, so the path keeps its shape.
void lock_corners(const Mesh& m, double feature_angle, Features& out) {
  if (!(feature_angle > 0 && feature_angle < 180)) return;
  const double cos_limit = std::cos(feature_angle * M_PI / 180);
  std::vector<std::array<std::uint32_t, 2>> ends(m.num_vertices(), {kNone, kNone});
  for (std::uint64_t key : out.edges) {
    const std::uint32_t a = std::uint32_t(key >> 32), b = std::uint32_t(key);
    if (out.count[a] == 2) ends[a][ends[a][0] == kNone ? 0 : 1] = b;
    if (out.count[b] == 2) ends[b][ends[b][0] == kNone ? 0 : 1] = a;
  }
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    if (out.count[v] != 2 || ends[v][1] == kNone) continue;
    double d0[3], d1[3], l0 = 0, l1 = 0, dp = 0;
    for (std::size_t k = 0; k < 3; ++k) {
      d0[k] = m.positions[3 * v + k] - m.positions[3 * std::size_t(ends[v][0]) + k];
      d1[k] = m.positions[3 * std::size_t(ends[v][1]) + k] - m.positions[3 * v + k];
      l0 += d0[k] * d0[k], l1 += d1[k] * d1[k], dp += d0[k] * d1[k];
    }
    if (dp < cos_limit * std::sqrt(l0 * l1)) out.count[v] = 255;
  }
}

}  // namespace

Features find_features(const Mesh& mesh, const std::vector<std::uint32_t>& source_faces, double feature_angle_degrees) {
  Features out;
  out.component = vertex_components(mesh, &out.num_components);
  out.unusable.assign(out.num_components, "");
  out.component_faces.assign(out.num_components, 0);
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) ++out.component_faces[out.component[mesh.faces[3 * f]]];
  out.count.assign(mesh.num_vertices(), 0);
  out.boundary.assign(mesh.num_vertices(), 0);
  classify_edges(mesh, source_faces, feature_angle_degrees, out);
  check_vertex_fans(mesh, out);
  lock_corners(mesh, feature_angle_degrees, out);
  return out;
}

}  // namespace wm::detail::remesh
