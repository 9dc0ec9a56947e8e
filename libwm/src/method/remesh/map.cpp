// Remesher steps 3-4 (wm/remesh.hpp, docs/remesh.md "Mapping back"): the dyadic points of the
// split base mapped back through the collapse records,
// newest first, to (input face, barycentric) pairs.
#include <algorithm>
#include <cmath>

#include "core/parallel.hpp"
#include "method/remesh/parts.hpp"

namespace wm::detail::remesh {
namespace {

using Bary = std::array<double, 3>;

// Barycentric coordinates of q in the 2D triangle abc (not clamped).
Bary barycentric_2d(const double* a, const double* b, const double* c, const double* q) {
  const double d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
  if (!(std::fabs(d) > 0)) return {1.0 / 3, 1.0 / 3, 1.0 / 3};
  const double l1 = ((q[0] - a[0]) * (c[1] - a[1]) - (q[1] - a[1]) * (c[0] - a[0])) / d;
  const double l2 = ((b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])) / d;
  return {1 - l1 - l2, l1, l2};
}

// Clamps to the triangle: negative coordinates to 0, then renormalized.
Bary clamp(Bary b) {
  double s = 0;
  for (double& x : b) s += (x = std::max(0.0, x));
  if (!(s > 0)) return {1.0 / 3, 1.0 / 3, 1.0 / 3};
  for (double& x : b) x /= s;
  return b;
}

const double* point_uv(const Records& r, const Collapse& c, std::uint32_t vertex) {
  for (std::uint32_t k = 0; k < c.num_points; ++k)
    if (r.vertex[c.first_point + k] == vertex) return &r.uv[2 * std::size_t(c.first_point + k)];
  return nullptr;
}

// Corner barycentrics (in the base face) of every face of the split, in subdivide_midpoint's
// order: the four children of (A, B, C) are (A, AB, CA), (B, BC, AB), (C, CA, BC), (AB, BC, CA).
std::array<Bary, 3> split_corners(std::size_t sub_index, int levels) {
  std::array<Bary, 3> t{Bary{1, 0, 0}, Bary{0, 1, 0}, Bary{0, 0, 1}};
  for (int l = levels - 1; l >= 0; --l) {
    const std::size_t q = (sub_index >> (2 * l)) & 3;
    Bary ab, bc, ca;
    for (int k = 0; k < 3; ++k) {
      ab[k] = 0.5 * (t[0][k] + t[1][k]);
      bc[k] = 0.5 * (t[1][k] + t[2][k]);
      ca[k] = 0.5 * (t[2][k] + t[0][k]);
    }
    if (q == 0) t = {t[0], ab, ca};
    else if (q == 1) t = {t[1], bc, ab};
    else if (q == 2) t = {t[2], ca, bc};
    else t = {ab, bc, ca};
  }
  return t;
}

}  // namespace

SurfacePoint map_to_input(const Simplified& s, SurfacePoint p) {
  for (;;) {
    const std::int32_t k = s.created_by[p.face];
    if (k < 0) return p;
    const Collapse& c = s.records.collapses[std::size_t(k)];
    // The point in the flattened ring of collapse k …
    double q[2] = {0, 0};
    const auto& t = s.faces[p.face];
    for (int i = 0; i < 3; ++i) {
      const double* uv = point_uv(s.records, c, t[std::size_t(i)]);
      q[0] += p.bary[std::size_t(i)] * uv[0];
      q[1] += p.bary[std::size_t(i)] * uv[1];
    }
    // … located among the faces it removed (the most inside one, for points on shared edges).
    SurfacePoint best;
    double best_score = -HUGE_VAL;
    for (std::uint32_t j = 0; j < c.num_old; ++j) {
      const std::uint32_t g = s.records.old_faces[c.first_old + j];
      const auto& o = s.faces[g];
      const Bary b =
          barycentric_2d(point_uv(s.records, c, o[0]), point_uv(s.records, c, o[1]), point_uv(s.records, c, o[2]), q);
      const double score = std::min({b[0], b[1], b[2]});
      if (score > best_score) best_score = score, best.face = g, best.bary = b;
    }
    best.bary = clamp(best.bary);
    p = best;
  }
}

std::vector<SurfacePoint> place_vertices(const Simplified& s, const std::vector<std::uint32_t>& base_face_ids,
                                         const Mesh& split, int levels, std::vector<char>& frozen) {
  // Step 3: one base point per split vertex, from the first face that uses it.
  const std::size_t nv = split.num_vertices();
  std::vector<SurfacePoint> pts(nv);
  std::vector<char> seen(nv, 0);
  for (std::size_t g = 0; g < split.num_faces(); ++g) {
    const std::size_t base = g >> (2 * levels), sub = g & ((std::size_t(1) << (2 * levels)) - 1);
    bool all = true;
    for (int k = 0; k < 3; ++k) all = all && seen[split.faces[3 * g + std::size_t(k)]];
    if (all) continue;
    const std::array<Bary, 3> t = split_corners(sub, levels);
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = split.faces[3 * g + std::size_t(k)];
      if (seen[v]) continue;
      seen[v] = 1;
      pts[v].face = base_face_ids[base];
      pts[v].bary = t[std::size_t(k)];
    }
  }
  // Base vertices and points on feature base edges stay where they are in step 5.
  frozen.assign(nv, 1);
  for (std::size_t v = 0; v < nv; ++v) {
    if (!seen[v]) continue;
    int zeros = 0;
    std::size_t zero = 0;
    for (std::size_t k = 0; k < 3; ++k)
      if (pts[v].bary[k] == 0) ++zeros, zero = k;
    const auto& t = s.faces[pts[v].face];
    frozen[v] = zeros >= 2 || (zeros == 1 && s.features.count(edge_key(t[(zero + 1) % 3], t[(zero + 2) % 3])));
  }
  // Step 4: every point back to the input, independently (any thread count, same result).
  parallel_for(
      nv,
      [&](std::size_t v) {
        if (seen[v]) pts[v] = map_to_input(s, pts[v]);
      },
      256);
  return pts;
}

}  // namespace wm::detail::remesh
