// wm/mesh.hpp — the triangle mesh every algorithm of libwm works on.
//
// Flat arrays (docs/design.md §12, "Speed and memory"): positions are x0 y0 z0 x1 y1 z1 … in double,
// faces are a0 b0 c0 a1 b1 c1 … as 32-bit vertex indices, counter-clockwise as stored in the
// source. The mesh is *welded*: one vertex per distinct position of a glTF primitive or STL file
// (docs/design.md §11), so that the connectivity is visible. Vertices referenced by no face are
// allowed (they are carried along unchanged).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace wm {

struct Mesh {
  std::vector<double> positions;     // 3 per vertex
  std::vector<std::uint32_t> faces;  // 3 per triangle

  std::size_t num_vertices() const noexcept { return positions.size() / 3; }
  std::size_t num_faces() const noexcept { return faces.size() / 3; }
  std::array<double, 3> vertex(std::size_t v) const {
    return {positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]};
  }
  void set_vertex(std::size_t v, const std::array<double, 3>& p) {
    positions[3 * v] = p[0];
    positions[3 * v + 1] = p[1];
    positions[3 * v + 2] = p[2];
  }
};

// Throws InputError (naming `file`) if a coordinate is NaN or infinite, a face index is out of
// range, or a face repeats a vertex (a degenerate face). Place: "vertex N" or "face N".
void validate_mesh(const Mesh& mesh, const std::string& file);

// Axis-aligned bounding box diagonal length of the referenced and unreferenced vertices alike.
double bbox_diagonal(const Mesh& mesh);

// Vertex-connected components of the faces: component[v] for every vertex, or
// kNoComponent for a vertex that no face references. Components are numbered in order of their
// smallest vertex index, so the numbering depends only on the mesh, never on scheduling.
inline constexpr std::uint32_t kNoComponent = 0xffffffffu;
std::vector<std::uint32_t> vertex_components(const Mesh& mesh, std::uint32_t* count = nullptr);

}  // namespace wm
