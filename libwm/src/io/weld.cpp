// Seam welding that keeps the file's connectivity; see io/weld.hpp.
#include "io/weld.hpp"

#include <algorithm>
#include <array>
#include <stdexcept>

namespace wm::io {

namespace {

// closed[e]: element e has at least one edge and every edge of e is used by exactly two
// triangles of the file.
std::vector<char> closed_rings(std::size_t elements, const std::vector<std::uint32_t>& triangles) {
  std::vector<std::uint64_t> edges;
  edges.reserve(triangles.size());
  for (std::size_t t = 0; t + 3 <= triangles.size(); t += 3) {
    const std::uint32_t v[3] = {triangles[t], triangles[t + 1], triangles[t + 2]};
    if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) continue;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = std::min(v[k], v[(k + 1) % 3]), b = std::max(v[k], v[(k + 1) % 3]);
      edges.push_back((std::uint64_t(a) << 32) | b);
    }
  }
  std::sort(edges.begin(), edges.end());
  std::vector<char> has_edge(elements, 0), open(elements, 0);
  for (std::size_t s = 0; s < edges.size();) {
    std::size_t e = s;
    while (e < edges.size() && edges[e] == edges[s]) ++e;
    const std::uint32_t a = std::uint32_t(edges[s] >> 32), b = std::uint32_t(edges[s] & 0xFFFFFFFFu);
    has_edge[a] = has_edge[b] = 1;
    if (e - s != 2) open[a] = open[b] = 1;
    s = e;
  }
  std::vector<char> closed(elements, 0);
  for (std::size_t i = 0; i < elements; ++i) closed[i] = has_edge[i] && !open[i];
  return closed;
}

}  // namespace

SeamWeld weld_seams(const std::vector<double>& element_positions, const std::vector<std::size_t>& group_first,
                    const std::vector<std::uint32_t>& triangles) {
  const std::size_t n = element_positions.size() / 3;
  if (element_positions.size() != 3 * n)
    throw std::invalid_argument("weld: positions do not hold 3 doubles per element");
  for (std::uint32_t v : triangles)
    if (v >= n) throw std::invalid_argument("weld: a triangle index is out of range");
  for (std::size_t g = 0; g < group_first.size(); ++g)
    if ((g == 0 && group_first[g] != 0) || (g > 0 && group_first[g] < group_first[g - 1]) || group_first[g] > n)
      throw std::invalid_argument("weld: the groups are not increasing from 0");
  const std::vector<char> closed = closed_rings(n, triangles);
  SeamWeld out;
  out.vertex_of_element.resize(n);
  out.positions.reserve(3 * n);
  for (std::size_t g = 0; g < std::max<std::size_t>(group_first.size(), 1); ++g) {
    const std::size_t first = group_first.empty() ? 0 : group_first[g];
    const std::size_t last = g + 1 < group_first.size() ? group_first[g + 1] : n;
    // The open elements sorted by (position, index): each run of one position is one vertex,
    // represented by its first element.
    std::vector<std::array<double, 3>> key(last - first);
    std::vector<std::uint32_t> open;
    for (std::size_t e = first; e < last; ++e) {
      const double* p = &element_positions[3 * e];
      key[e - first] = {p[0] + 0.0, p[1] + 0.0, p[2] + 0.0};  // −0 = +0
      if (!closed[e]) open.push_back(static_cast<std::uint32_t>(e));
    }
    std::sort(open.begin(), open.end(), [&](std::uint32_t a, std::uint32_t b) {
      return key[a - first] != key[b - first] ? key[a - first] < key[b - first] : a < b;
    });
    std::vector<std::uint32_t> rep(last - first);
    for (std::size_t e = first; e < last; ++e) rep[e - first] = static_cast<std::uint32_t>(e);
    for (std::size_t s = 1; s < open.size(); ++s)
      if (key[open[s] - first] == key[open[s - 1] - first]) rep[open[s] - first] = rep[open[s - 1] - first];
    for (std::size_t e = first; e < last; ++e) {
      const std::uint32_t r = rep[e - first];
      if (r != e) {
        out.vertex_of_element[e] = out.vertex_of_element[r];
        continue;
      }
      out.vertex_of_element[e] = static_cast<std::uint32_t>(out.positions.size() / 3);
      out.positions.insert(out.positions.end(), &element_positions[3 * e], &element_positions[3 * e] + 3);
    }
  }
  return out;
}

}  // namespace wm::io
