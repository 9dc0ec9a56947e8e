// Polyhedral 1-to-4 subdivision (docs/design.md §2; paper §4.1, Fig. 3). See wm/subdivide.hpp.
#include "wm/subdivide.hpp"

#include <algorithm>
#include <cstdint>

#include "wm/error.hpp"

namespace wm {
namespace {

constexpr std::uint32_t kNone = 0xffffffffu;

// Edge number of every corner c (edge faces[c] -> faces[next(c)]), new vertices numbered from nv
// in order of first appearance. Buckets the corners by their smaller endpoint (counting sort),
// then sorts each small bucket by (larger endpoint, corner).
std::uint32_t number_edges(const std::vector<std::uint32_t>& faces, std::uint32_t nv,
                           std::vector<std::uint32_t>& edge) {
  const std::size_t nc = faces.size();
  auto lo_hi = [&](std::size_t c) {
    const std::uint32_t a = faces[c], b = faces[c % 3 == 2 ? c - 2 : c + 1];
    return std::make_pair(std::min(a, b), std::max(a, b));
  };
  std::vector<std::uint32_t> start(std::size_t(nv) + 1, 0);
  for (std::size_t c = 0; c < nc; ++c) ++start[lo_hi(c).first + 1];
  for (std::uint32_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<std::uint64_t> entry(nc);  // (hi << 32) | corner, in buckets of lo
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t c = 0; c < nc; ++c) {
      const auto e = lo_hi(c);
      entry[fill[e.first]++] = (std::uint64_t(e.second) << 32) | std::uint64_t(c);
    }
  }
  std::vector<std::uint32_t> rep(nc);  // the first corner of each corner's edge
  for (std::uint32_t v = 0; v < nv; ++v) {
    const auto b = entry.begin() + start[v], e = entry.begin() + start[v + 1];
    if (e - b > 1) std::sort(b, e);
    for (auto it = b; it != e;) {
      auto j = it;
      const std::uint32_t first = std::uint32_t(*it);
      while (j != e && (*j >> 32) == (*it >> 32)) rep[std::uint32_t(*j++)] = first;
      it = j;
    }
  }
  edge.assign(nc, kNone);
  std::uint64_t next = nv;
  for (std::size_t c = 0; c < nc; ++c) {
    if (rep[c] == c) {
      if (next >= kNone) throw InputError("", "", "subdivided mesh too large for 32-bit indices");
      edge[c] = std::uint32_t(next++);
    } else {
      edge[c] = edge[rep[c]];
    }
  }
  return std::uint32_t(next - nv);
}

}  // namespace

Mesh subdivide_midpoint(const Mesh& mesh, int levels, std::vector<VertexAttribute>* attributes, Hierarchy* hierarchy) {
  if (levels < 0) throw UsageError("subdivide_midpoint: negative level count");
  if (mesh.faces.size() % 3 != 0 || mesh.positions.size() % 3 != 0)
    throw InputError("", "", "face or position array length is not a multiple of 3");
  validate_mesh(mesh, "");
  if (attributes)
    for (std::size_t i = 0; i < attributes->size(); ++i) {
      const VertexAttribute& a = (*attributes)[i];
      if (a.components < 1 || a.values.size() != std::size_t(a.components) * mesh.num_vertices())
        throw UsageError("subdivide_midpoint: attribute " + std::to_string(i) + " has " +
                         std::to_string(a.values.size()) + " values, not components × " +
                         std::to_string(mesh.num_vertices()));
    }
  if (mesh.num_vertices() >= kNone) throw InputError("", "", "mesh too large for 32-bit indices");
  if (hierarchy) {
    *hierarchy = Hierarchy{};
    hierarchy->stop_reason = "built by subdivide_midpoint";
  }
  Mesh cur = mesh;
  std::vector<std::uint32_t> edge;
  for (int l = 0; l < levels; ++l) {
    if (cur.faces.size() > std::size_t(kNone) / 4)
      throw InputError("", "", "subdivided mesh too large for 32-bit indices");
    const std::uint32_t nv = std::uint32_t(cur.num_vertices());
    const std::uint32_t ne = number_edges(cur.faces, nv, edge);
    const std::size_t nc = cur.faces.size();
    // New vertices: each at its edge's first corner.
    cur.positions.resize(3 * (std::size_t(nv) + ne));
    HierarchyLevel known;
    if (hierarchy) {
      known.odd.resize(ne);
      known.parents.resize(2 * std::size_t(ne));
      known.faces = cur.faces;
    }
    if (attributes)
      for (VertexAttribute& at : *attributes) at.values.resize(std::size_t(at.components) * (std::size_t(nv) + ne));
    std::vector<char> done(ne, 0);  // the first corner of each edge writes its vertex
    for (std::size_t c = 0; c < nc; ++c) {
      const std::uint32_t k = edge[c] - nv;
      if (done[k]) continue;
      done[k] = 1;
      const std::uint32_t a = cur.faces[c], b = cur.faces[c % 3 == 2 ? c - 2 : c + 1];
      for (int d = 0; d < 3; ++d)
        cur.positions[3 * std::size_t(edge[c]) + d] =
            0.5 * (cur.positions[3 * std::size_t(a) + d] + cur.positions[3 * std::size_t(b) + d]);
      if (attributes)
        for (VertexAttribute& at : *attributes) {
          const std::size_t n = std::size_t(at.components);
          for (std::size_t d = 0; d < n; ++d)
            at.values[n * edge[c] + d] = 0.5 * (at.values[n * a + d] + at.values[n * b + d]);
        }
      if (hierarchy) {
        known.odd[k] = edge[c];
        known.parents[2 * std::size_t(k)] = std::min(a, b);
        known.parents[2 * std::size_t(k) + 1] = std::max(a, b);
      }
    }
    std::vector<std::uint32_t> faces(4 * nc);
    for (std::size_t f = 0; f < nc / 3; ++f) {
      const std::uint32_t a = cur.faces[3 * f], b = cur.faces[3 * f + 1], c = cur.faces[3 * f + 2];
      const std::uint32_t ab = edge[3 * f], bc = edge[3 * f + 1], ca = edge[3 * f + 2];
      const std::uint32_t q[12] = {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca};
      std::copy(q, q + 12, faces.begin() + std::ptrdiff_t(12 * f));
    }
    cur.faces.swap(faces);
    if (hierarchy) hierarchy->levels.push_back(std::move(known));
  }
  if (hierarchy) hierarchy->num_vertices = std::uint32_t(cur.num_vertices());
  return cur;
}

}  // namespace wm
