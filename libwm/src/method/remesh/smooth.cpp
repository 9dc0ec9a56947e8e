// Remesher step 5 (wm/remesh.hpp, docs/remesh.md "Smoothing"): the dyadic points are uniform in
// each base face's parameter domain, which the chain of flattenings stretches; sweeps of
// tangential relaxation even the sampling out. A vertex moves halfway to the mean of its
// neighbours and lands at the closest point of the input faces around its own and its
// neighbours' faces, in its chart, so it stays an (input face, barycentric) pair on the surface.
#include <algorithm>
#include <cmath>

#include "core/parallel.hpp"
#include "method/remesh/parts.hpp"

namespace wm::detail::remesh {
namespace {

using Vec3 = std::array<double, 3>;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Closest point of triangle abc to p as barycentric coordinates (Ericson, Real-Time Collision
// Detection, §5.1.5: Voronoi regions of the vertices, then the edges, else the interior).
std::array<double, 3> closest_barycentric(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Vec3 bp = sub(p, b);
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double t = d1 / (d1 - d3);
    return {1 - t, t, 0};
  }
  const Vec3 cp = sub(p, c);
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double t = d2 / (d2 - d6);
    return {1 - t, 0, t};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - t, t};
  }
  const double den = va + vb + vc;
  if (!(std::fabs(den) > 0)) return {1.0 / 3, 1.0 / 3, 1.0 / 3};
  const double v = vb / den, w = vc / den;
  return {1 - v - w, v, w};
}

struct Csr {
  std::vector<std::uint32_t> first, items;
};

// Neighbours of every vertex of the split mesh (each edge once per endpoint).
Csr vertex_neighbours(const Mesh& m) {
  Csr c;
  c.first.assign(m.num_vertices() + 1, 0);
  for (std::size_t k = 0; k < m.faces.size(); ++k) c.first[m.faces[k] + 1] += 2;
  for (std::size_t v = 0; v + 1 < c.first.size(); ++v) c.first[v + 1] += c.first[v];
  c.items.resize(c.first.back());
  std::vector<std::uint32_t> fill(c.first.begin(), c.first.end() - 1);
  for (std::size_t f = 0; f < m.num_faces(); ++f)
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t v = m.faces[3 * f + k];
      c.items[fill[v]++] = m.faces[3 * f + (k + 1) % 3];
      c.items[fill[v]++] = m.faces[3 * f + (k + 2) % 3];
    }
  return c;
}

Csr vertex_faces(const Mesh& m) {
  Csr c;
  c.first.assign(m.num_vertices() + 1, 0);
  for (std::uint32_t v : m.faces) ++c.first[v + 1];
  for (std::size_t v = 0; v + 1 < c.first.size(); ++v) c.first[v + 1] += c.first[v];
  c.items.resize(m.faces.size());
  std::vector<std::uint32_t> fill(c.first.begin(), c.first.end() - 1);
  for (std::size_t k = 0; k < m.faces.size(); ++k) c.items[fill[m.faces[k]]++] = std::uint32_t(k / 3);
  return c;
}

Vec3 position(const Mesh& m, const SurfacePoint& p) {
  Vec3 x{0, 0, 0};
  for (std::size_t q = 0; q < 3; ++q)
    for (std::size_t d = 0; d < 3; ++d)
      x[d] += p.bary[q] * m.positions[3 * std::size_t(m.faces[3 * std::size_t(p.face) + q]) + d];
  return x;
}

// Area-weighted vertex normals of the input (not normalized).
std::vector<Vec3> input_vertex_normals(const Mesh& mesh) {
  std::vector<Vec3> vn(mesh.num_vertices(), Vec3{0, 0, 0});
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const std::uint32_t* t = &mesh.faces[3 * f];
    const Vec3 a = mesh.vertex(t[0]), e1 = sub(mesh.vertex(t[1]), a), e2 = sub(mesh.vertex(t[2]), a);
    const Vec3 c{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    for (int k = 0; k < 3; ++k)
      for (std::size_t d = 0; d < 3; ++d) vn[t[k]][d] += c[d];
  }
  return vn;
}

// The input's unit normal at a point: its vertex normals interpolated (zero if they cancel).
Vec3 normal_at(const Mesh& m, const std::vector<Vec3>& vn, const SurfacePoint& p) {
  Vec3 n{0, 0, 0};
  for (std::size_t q = 0; q < 3; ++q) {
    const Vec3& x = vn[m.faces[3 * std::size_t(p.face) + q]];
    const double l = std::sqrt(dot(x, x));
    if (l > 0)
      for (std::size_t d = 0; d < 3; ++d) n[d] += p.bary[q] * x[d] / l;
  }
  const double l = std::sqrt(dot(n, n));
  if (l > 0)
    for (double& x : n) x /= l;
  return n;
}

// The new point of vertex v: halfway to the mean of its neighbours in the input's tangent plane
// at v (the normal part of the move dropped, so that protrusions are not drained), projected
// onto the candidate faces.
SurfacePoint relax(const Mesh& m, const Features& f, const Csr& nbr, const Csr& vf, const std::vector<Vec3>& vn,
                   const std::vector<SurfacePoint>& pts, const std::vector<Vec3>& pos, std::uint32_t v,
                   std::vector<std::uint32_t>& cand) {
  Vec3 mean{0, 0, 0};
  const std::uint32_t b = nbr.first[v], e = nbr.first[v + 1];
  for (std::uint32_t k = b; k < e; ++k)
    for (std::size_t d = 0; d < 3; ++d) mean[d] += pos[nbr.items[k]][d];
  Vec3 move;
  for (std::size_t d = 0; d < 3; ++d) move[d] = 0.5 * (mean[d] / double(e - b) - pos[v][d]);
  const Vec3 n = normal_at(m, vn, pts[v]);
  const double along = dot(move, n);
  Vec3 target;
  for (std::size_t d = 0; d < 3; ++d) target[d] = pos[v][d] + move[d] - along * n[d];
  const std::uint32_t chart = f.chart[pts[v].face];
  cand.clear();
  auto around = [&](std::uint32_t face) {
    for (std::size_t q = 0; q < 3; ++q) {
      const std::uint32_t w = m.faces[3 * std::size_t(face) + q];
      for (std::uint32_t k = vf.first[w]; k < vf.first[w + 1]; ++k) cand.push_back(vf.items[k]);
    }
  };
  around(pts[v].face);
  for (std::uint32_t k = b; k < e; ++k) cand.push_back(pts[nbr.items[k]].face);
  std::sort(cand.begin(), cand.end());
  cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
  SurfacePoint best = pts[v];
  double best_d = HUGE_VAL;
  for (std::uint32_t g : cand) {
    if (f.chart[g] != chart) continue;
    const std::uint32_t* t = &m.faces[3 * std::size_t(g)];
    SurfacePoint p;
    p.face = g;
    p.bary = closest_barycentric(target, m.vertex(t[0]), m.vertex(t[1]), m.vertex(t[2]));
    const Vec3 d = sub(position(m, p), target);
    const double d2 = dot(d, d);
    if (d2 < best_d) best_d = d2, best = p;
  }
  return best;
}

}  // namespace

void smooth_on_surface(const Mesh& mesh, const Features& features, const Mesh& split, const std::vector<char>& frozen,
                       int iterations, std::vector<SurfacePoint>& points) {
  if (iterations <= 0) return;
  const Csr nbr = vertex_neighbours(split), vf = vertex_faces(mesh);
  const std::vector<Vec3> vn = input_vertex_normals(mesh);
  const std::size_t nv = split.num_vertices();
  std::vector<Vec3> pos(nv);
  std::vector<SurfacePoint> next = points;
  for (int it = 0; it < iterations; ++it) {
    parallel_for(
        nv, [&](std::size_t v) { pos[v] = position(mesh, points[v]); }, 1024);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 512), [&](const tbb::blocked_range<std::size_t>& r) {
      std::vector<std::uint32_t> cand;
      for (std::size_t v = r.begin(); v != r.end(); ++v)
        if (!frozen[v] && nbr.first[v] != nbr.first[v + 1])
          next[v] = relax(mesh, features, nbr, vf, vn, points, pos, std::uint32_t(v), cand);
    });
    points.swap(next);
    next = points;
  }
}

std::size_t repair_flips(const Mesh& mesh, const Features& features, const Mesh& split, const std::vector<char>& frozen,
                         int rounds, std::vector<SurfacePoint>& points) {
  // The input's area-weighted vertex normals, interpolated at each point.
  const std::vector<Vec3> vn = input_vertex_normals(mesh);
  const Csr nbr = vertex_neighbours(split);
  std::size_t flipped = 0;
  for (int round = 0; round <= rounds; ++round) {
    const std::size_t nv = split.num_vertices();
    std::vector<Vec3> pos(nv), normal(nv, Vec3{0, 0, 0});
    for (std::size_t v = 0; v < nv; ++v) {
      pos[v] = position(mesh, points[v]);
      for (std::size_t q = 0; q < 3; ++q) {
        const Vec3& n = vn[mesh.faces[3 * std::size_t(points[v].face) + q]];
        const double l = std::sqrt(dot(n, n));
        if (l > 0)
          for (std::size_t d = 0; d < 3; ++d) normal[v][d] += points[v].bary[q] * n[d] / l;
      }
    }
    std::vector<char> mask(nv, 1);
    flipped = 0;
    for (std::size_t g = 0; g < split.num_faces(); ++g) {
      const std::uint32_t* t = &split.faces[3 * g];
      const Vec3 e1 = sub(pos[t[1]], pos[t[0]]), e2 = sub(pos[t[2]], pos[t[0]]);
      const Vec3 c{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
      Vec3 ref{0, 0, 0};
      for (int k = 0; k < 3; ++k)
        for (std::size_t d = 0; d < 3; ++d) ref[d] += normal[t[k]][d];
      if (dot(c, ref) > 0) continue;
      ++flipped;
      for (int k = 0; k < 3; ++k) {
        mask[t[k]] = frozen[t[k]];
        for (std::uint32_t j = nbr.first[t[k]]; j < nbr.first[t[k] + 1]; ++j) mask[nbr.items[j]] = frozen[nbr.items[j]];
      }
    }
    if (flipped == 0 || round == rounds) break;
    smooth_on_surface(mesh, features, split, mask, 2, points);
  }
  return flipped;
}

}  // namespace wm::detail::remesh
