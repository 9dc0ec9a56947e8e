// Private: the one closest-point structure of the library, a bounding-volume hierarchy over the
// triangles of a fixed mesh. It serves wm-compare's metrics (wm/compare.hpp: TriangleBvh and
// the sampled surface distances) and reference detection (docs/reference.md: trimmed ICP, the
// resampling of REF's vertices on the suspect).
//
// Built by median splits of the triangle centroids (rounded to float: they only order the faces)
// along the widest axis (ties broken by face index, so the tree is the same on every run and for
// any thread count; the two halves of a large node are built in parallel, each into its own node
// block, and the blocks are joined in a fixed order). Every query returns the exact optimum over
// all triangles, whatever the tree's shape; queries are read-only, allocate nothing and are safe
// to call from several threads.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "wm/mesh.hpp"

namespace wm::detail {

// An array of a trivial type whose elements start uninitialized (std::vector would write every
// element once before the builder writes it again). Large arrays are placed on 2 MiB boundaries
// and, on Linux, offered transparent huge pages: a fresh 100 MB array then costs 50 page faults
// instead of 25,000.
template <class T>
class UninitializedArray {
public:
  UninitializedArray() = default;
  explicit UninitializedArray(std::size_t n);
  T& operator[](std::size_t i) noexcept { return data_.get()[i]; }
  const T& operator[](std::size_t i) const noexcept { return data_.get()[i]; }
  std::size_t size() const noexcept { return size_; }
  bool empty() const noexcept { return size_ == 0; }

private:
  struct Free {
    void operator()(T* p) const noexcept;
  };
  std::unique_ptr<T, Free> data_;
  std::size_t size_ = 0;
};

// The closest point of triangle abc to p: the exact region analysis (Voronoi regions of the
// vertices, then of the edges, then the face; Ericson, "Real-Time Collision Detection", §5.1.5).
// A triangle of zero area is measured as its three segments.
std::array<double, 3> closest_point_on_triangle(const double* p, const double* a, const double* b, const double* c);

class SurfaceBvh {
public:
  // Throws InputError when a face uses a vertex index out of range or there are too many faces.
  explicit SurfaceBvh(const Mesh& mesh);
  // The same for the triangles `faces` (3 vertex indices each) of `positions` (3 per vertex):
  // no Mesh needs to be assembled for a moved copy of a mesh's positions.
  SurfaceBvh(const std::vector<double>& positions, const std::vector<std::uint32_t>& faces);

  // ‖p − the nearest point of the surface‖² (+∞ for a mesh without faces): compare.hpp's
  // point_triangle_squared_distance minimized over every triangle.
  double squared_distance(const double* p) const;

  struct Closest {
    std::array<double, 3> point{};
    std::array<double, 3> normal{};  // unit normal of its triangle (zero if degenerate)
    double squared = 0.0;            // squared distance; +∞ when there is none
  };
  // The closest point of the surface to p, searched within √max_squared only (a far point visits
  // most of the tree): squared = +∞ when there is none. Among triangles at the same distance,
  // the first in the tree's order.
  Closest closest(const double* p, double max_squared = std::numeric_limits<double>::infinity()) const;

  // The crossing of the line o + t·d (d unit) with the surface of smallest |t| with |t| ≤ bound,
  // or false when there is none. On success *t receives it.
  bool nearest_crossing(const double* o, const double* d, double bound, double* t) const;

  bool empty() const noexcept { return nodes_.empty(); }
  std::size_t num_triangles() const noexcept { return tri_.size() / 9; }

private:
  // 32 bytes: the two children of a node share a cache line. The box is rounded outwards to
  // float, so it contains its triangles exactly and only ever prunes less than a double box; the
  // queries measure the triangles themselves in double.
  struct Node {
    float lo[3], hi[3];
    std::uint32_t first;  // leaf: first triangle; inner: first child (the second is first + 1)
    std::uint32_t count;  // leaf: triangles (> 0); inner: 0
  };
  // Depth-first descent towards p, nearer box first, skipping boxes at or beyond *best (a
  // squared distance); leaf(i) measures triangle i and may lower *best.
  template <class Leaf>
  void descend(const double* p, const double* best, Leaf&& leaf) const;
  struct BuildItem {
    float centroid[3];  // the sum of the face's corners, rounded to float (it only orders faces)
    std::uint32_t face;
  };
  struct BuildInput {
    BuildItem* items;  // one per face, partitioned in place into leaf order
    const std::vector<std::pair<std::size_t, std::size_t>>* table;  // (count, descendants)
  };
  void build_node(const BuildInput& in, std::size_t node, std::size_t base, std::size_t begin, std::size_t end);
  void set_boxes();

  UninitializedArray<Node> nodes_;
  UninitializedArray<double> tri_;  // 9 per triangle, in leaf order
};

}  // namespace wm::detail
