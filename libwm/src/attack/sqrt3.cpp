// subdivide --scheme sqrt3 (wm/topology.hpp): Kobbelt's √3 subdivision (L. Kobbelt, "√3-
// subdivision", SIGGRAPH 2000) by OpenMesh's Subdivider::Uniform::Sqrt3T, one step at a time,
// on the welded mesh: a new vertex at the centroid of every face, the face split into three
// around it, every old vertex relaxed, then every old interior edge flipped. Each step triples
// the face count and rotates the triangulation by 30°, so no vertex but the old ones keeps a
// place: a true re-tessellation, unlike the 1-to-4 schemes.
//
// The attributes use the same stencils (Sqrt3T.hh, its even-generation rules, since every step
// is a fresh one-step run): an interior old vertex (1 − α)·v + (α/n)·Σ ring with
// α = (4 − 2 cos(2π/n))/9 (Kobbelt's eq. 2); a boundary vertex stays; the centre of face f is
// the mean of its corners and is vertex n + f (Sqrt3T inserts them in face order). A face after
// the flips has one or two centres; its origin (per-face data, glTF primitive) is the input face
// of its first centre. Every step checks that the stencils reproduce OpenMesh's positions
// (attack/subdivision_mesh.hpp), and the rewrite is built as for Loop.
#include <algorithm>
#include <cmath>

#include "attack/subdivision_mesh.hpp"  // first: it includes attack/openmesh.hpp
#include <OpenMesh/Tools/Subdivider/Uniform/Sqrt3T.hh>

#include "attack/topology_parts.hpp"
#include "wm/error.hpp"

namespace wm::detail {
namespace {

// The stencils of the next step: old vertices keep their index, the centre of face f is n + f.
std::vector<Terms> sqrt3_stencils(const OMesh& om, const std::vector<Terms>& terms) {
  const std::size_t n = om.n_vertices();
  std::vector<Terms> fresh(n + om.n_faces());
  for (auto v : om.vertices()) {
    const std::size_t i = std::size_t(v.idx());
    if (om.is_boundary(v)) {
      fresh[i] = terms[i];
      continue;
    }
    const double k = double(om.valence(v));
    const double alpha = (4.0 - 2.0 * std::cos(2.0 * M_PI / k)) / 9.0;
    std::map<std::uint32_t, double> sum;
    accumulate(sum, terms[i], 1.0 - alpha);
    for (auto u : om.vv_range(v)) accumulate(sum, terms[std::size_t(u.idx())], alpha / k);
    fresh[i] = flatten(sum);
  }
  for (auto f : om.faces()) {
    std::map<std::uint32_t, double> sum;
    for (auto u : om.fv_range(f)) accumulate(sum, terms[std::size_t(u.idx())], 1.0 / 3.0);
    fresh[n + std::size_t(f.idx())] = flatten(sum);
  }
  return fresh;
}

// One step of Sqrt3T, its stencils checked against OpenMesh's positions.
void sqrt3_once(LoopMesh& lm, const std::vector<double>& positions, double scale, const std::string& file) {
  OMesh& om = lm.om;
  const std::size_t n = om.n_vertices(), nfl = om.n_faces();
  std::vector<Terms> fresh = sqrt3_stencils(om, lm.terms);
  subdivide_one_step<OpenMesh::Subdivider::Uniform::Sqrt3T<OMesh>>(om);
  if (om.n_vertices() != n + nfl || om.n_faces() != 3 * nfl)
    throw Error(file, "", "internal: sqrt(3) subdivision gave an unexpected mesh");
  check_stencils(om, fresh, positions, scale, file, "sqrt(3)");
  lm.terms = std::move(fresh);
  std::vector<std::uint32_t> origin(3 * nfl);
  for (auto f : om.faces()) {
    std::size_t centre = 0;
    for (auto u : om.fv_range(f))
      if (std::size_t(u.idx()) >= n) {
        centre = std::size_t(u.idx()) - n;
        break;
      }
    origin[std::size_t(f.idx())] = lm.origin[centre];
  }
  lm.origin = std::move(origin);
}

}  // namespace

Rewrite sqrt3_rewrite(const Document& doc, const std::vector<double>& positions, int levels, AttackReport& rep) {
  return subdivision_rewrite(doc, positions, levels, rep, sqrt3_once, "sqrt3");
}

}  // namespace wm::detail
