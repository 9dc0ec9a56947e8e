#include "wm/mesh.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "wm/error.hpp"

namespace wm {

void validate_mesh(const Mesh& mesh, const std::string& file) {
  const std::size_t nv = mesh.num_vertices();
  for (std::size_t i = 0; i < mesh.positions.size(); ++i)
    if (!std::isfinite(mesh.positions[i]))
      throw InputError(
          file, "vertex " + std::to_string(i / 3),
          std::string("coordinate ") + "xyz"[i % 3] + " is " + (std::isnan(mesh.positions[i]) ? "NaN" : "infinite"));
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const std::uint32_t* t = &mesh.faces[3 * f];
    for (int k = 0; k < 3; ++k)
      if (t[k] >= nv)
        throw InputError(
            file, "face " + std::to_string(f),
            "vertex index " + std::to_string(t[k]) + " is out of range (" + std::to_string(nv) + " vertices)");
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
      throw InputError(
          file, "face " + std::to_string(f),
          "degenerate face (vertex " + std::to_string(t[0] == t[1] || t[0] == t[2] ? t[0] : t[1]) + " repeated)");
  }
}

double bbox_diagonal(const Mesh& mesh) {
  if (mesh.num_vertices() == 0) return 0.0;
  double lo[3], hi[3];
  for (int k = 0; k < 3; ++k) lo[k] = hi[k] = mesh.positions[k];
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], mesh.positions[3 * v + k]);
      hi[k] = std::max(hi[k], mesh.positions[3 * v + k]);
    }
  return std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                   (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

namespace {
std::uint32_t find(std::vector<std::uint32_t>& parent, std::uint32_t x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}
}  // namespace

std::vector<std::uint32_t> vertex_components(const Mesh& mesh, std::uint32_t* count) {
  const std::size_t nv = mesh.num_vertices();
  std::vector<std::uint32_t> parent(nv);
  std::iota(parent.begin(), parent.end(), 0u);
  std::vector<char> used(nv, 0);
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const std::uint32_t* t = &mesh.faces[3 * f];
    for (int k = 0; k < 3; ++k) used[t[k]] = 1;
    for (int k = 1; k < 3; ++k) {
      std::uint32_t a = find(parent, t[0]), b = find(parent, t[k]);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);  // the root is the smallest index
    }
  }
  std::vector<std::uint32_t> comp(nv, kNoComponent);
  std::uint32_t n = 0;
  for (std::size_t v = 0; v < nv; ++v) {
    if (!used[v]) continue;
    std::uint32_t r = find(parent, static_cast<std::uint32_t>(v));
    if (comp[r] == kNoComponent) comp[r] = n++;
    comp[v] = comp[r];
  }
  if (count) *count = n;
  return comp;
}

}  // namespace wm
