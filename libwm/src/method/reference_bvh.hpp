// Private: the surface queries of reference detection (docs/reference.md) on a fixed triangle
// mesh: the closest point (trimmed ICP, resampling of base vertices) and the nearest crossing of
// a bounded line (resampling of the detail vertices along their detail direction).
//
// A bounding-volume hierarchy over the triangles, built serially (median split of the centroids
// along the widest axis, ties broken by face index, so the tree is the same on every run). Both
// queries return the exact optimum over all triangles, whatever the tree's shape; they are
// read-only and safe to call from several threads.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "wm/mesh.hpp"

namespace wm::detail {

class SurfaceBvh {
public:
  explicit SurfaceBvh(const Mesh& mesh);

  struct Closest {
    std::array<double, 3> point{};
    std::array<double, 3> normal{};  // unit normal of its triangle (zero if degenerate)
    double squared = 0.0;  // squared distance; +∞ when the mesh has no face
  };
  // The closest point of the surface to p, searched within √max_squared only (a far point visits
  // most of the tree): squared = +∞ when there is none.
  Closest closest(const double* p, double max_squared = std::numeric_limits<double>::infinity()) const;

  // The crossing of the line o + t·d (d unit) with the surface of smallest |t| with |t| ≤ bound,
  // or false when there is none. On success *t receives it.
  bool nearest_crossing(const double* o, const double* d, double bound, double* t) const;

  bool empty() const noexcept { return nodes_.empty(); }

private:
  struct Node {
    double lo[3], hi[3];
    std::uint32_t first;  // leaf: first triangle; inner: first child (the second is first + 1)
    std::uint32_t count;  // leaf: triangles (> 0); inner: 0
  };
  std::vector<Node> nodes_;
  std::vector<double> tri_;  // 9 per triangle, in leaf order
};

}  // namespace wm::detail
