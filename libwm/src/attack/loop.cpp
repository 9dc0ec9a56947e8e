// subdivide --scheme loop (wm/attack.hpp): Loop subdivision (C. Loop, "Smooth subdivision
// surfaces based on triangles", M.S. thesis, Utah 1987) by OpenMesh's
// Subdivider::Uniform::LoopT, one level at a time, on the welded mesh.
//
// OpenMesh gives the new mesh and its positions; the attributes need the stencils as weights.
// They are built here from LoopT's own rules (LoopT.hh): an interior even vertex
// (1 − α)·v + (α/n)·Σ ring, α = (40 − (3 + 2 cos 2π/n)²)/64; a boundary vertex (v_l + 6v + v_r)/8;
// an interior edge (3a + 3b + c + d)/8; a boundary edge (a + b)/2. The new vertex of edge e is
// vertex n + e (LoopT splits the edges in index order), the three new faces of face i are
// faces F + 3i … F + 3i + 2. Every level checks that the weights reproduce OpenMesh's positions,
// so a change in OpenMesh's numbering cannot go unnoticed. Each welded vertex is represented
// by one of its source copies: a glTF UV seam is closed (the copies on the other side lose their
// own UVs; docs/attacks.md).
#include <algorithm>
#include <cmath>
#include <map>

#include "attack/subdivision_mesh.hpp"  // first: it includes attack/openmesh.hpp
#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>

#include "wm/attack.hpp"
#include "wm/topology.hpp"
#include "wm/error.hpp"
#include "attack/topology_parts.hpp"

namespace wm::detail {

void accumulate(std::map<std::uint32_t, double>& sum, const Terms& t, double w) {
  for (const auto& [v, x] : t) sum[v] += w * x;
}
Terms flatten(const std::map<std::uint32_t, double>& sum) { return Terms(sum.begin(), sum.end()); }

LoopMesh build_loop_mesh(const Mesh& m, const std::vector<double>& positions) {
  static const bool quiet = [] {
    omerr().disable();  // refused faces are counted in the report instead
    return true;
  }();
  (void)quiet;
  LoopMesh lm;
  std::vector<int> om_of(m.num_vertices(), -1);
  std::vector<OMesh::VertexHandle> vh;
  for (std::uint32_t v : m.faces)
    if (om_of[v] < 0) {
      om_of[v] = int(vh.size());
      vh.push_back(lm.om.add_vertex(OMesh::Point(positions[3 * v], positions[3 * v + 1], positions[3 * v + 2])));
      lm.terms.push_back({{v, 1.0}});
    }
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    auto fh = lm.om.add_face(vh[std::size_t(om_of[m.faces[3 * f]])], vh[std::size_t(om_of[m.faces[3 * f + 1]])],
                             vh[std::size_t(om_of[m.faces[3 * f + 2]])]);
    if (fh.is_valid()) lm.origin.push_back(std::uint32_t(f));
    else ++lm.refused;
  }
  return lm;
}

namespace {

// The stencils of the next level by LoopT's rules: even vertices first (index v), then the edge
// vertices (index n + e).
std::vector<Terms> next_stencils(const OMesh& om, const std::vector<Terms>& terms) {
  const std::size_t n = om.n_vertices();
  std::vector<Terms> fresh(n + om.n_edges());
  for (auto v : om.vertices()) {
    std::map<std::uint32_t, double> sum;
    if (om.is_boundary(v)) {
      auto heh = om.halfedge_handle(v);
      if (!heh.is_valid()) {
        fresh[std::size_t(v.idx())] = terms[std::size_t(v.idx())];  // isolated: no face uses it
        continue;
      }
      auto prev = om.prev_halfedge_handle(heh);
      accumulate(sum, terms[std::size_t(v.idx())], 6.0 / 8.0);
      accumulate(sum, terms[std::size_t(om.to_vertex_handle(heh).idx())], 1.0 / 8.0);
      accumulate(sum, terms[std::size_t(om.from_vertex_handle(prev).idx())], 1.0 / 8.0);
    } else {
      const double k = double(om.valence(v));
      const double t = 3.0 + 2.0 * std::cos(2.0 * M_PI * (1.0 / k));
      const double alpha = (40.0 - t * t) / 64.0;
      accumulate(sum, terms[std::size_t(v.idx())], 1.0 - alpha);
      for (auto u : om.vv_range(v)) accumulate(sum, terms[std::size_t(u.idx())], (1.0 / k) * alpha);
    }
    fresh[std::size_t(v.idx())] = flatten(sum);
  }
  for (auto e : om.edges()) {
    std::map<std::uint32_t, double> sum;
    auto h0 = om.halfedge_handle(e, 0), h1 = om.halfedge_handle(e, 1);
    const std::size_t a = std::size_t(om.to_vertex_handle(h0).idx()), b = std::size_t(om.to_vertex_handle(h1).idx());
    if (om.is_boundary(e)) {
      accumulate(sum, terms[a], 0.5);
      accumulate(sum, terms[b], 0.5);
    } else {
      accumulate(sum, terms[a], 3.0 / 8.0);
      accumulate(sum, terms[b], 3.0 / 8.0);
      accumulate(sum, terms[std::size_t(om.to_vertex_handle(om.next_halfedge_handle(h0)).idx())], 1.0 / 8.0);
      accumulate(sum, terms[std::size_t(om.to_vertex_handle(om.next_halfedge_handle(h1)).idx())], 1.0 / 8.0);
    }
    fresh[n + std::size_t(e.idx())] = flatten(sum);
  }
  return fresh;
}

// One level of LoopT; the stencils must reproduce OpenMesh's positions, so that a change in
// OpenMesh's numbering cannot go unnoticed.
void subdivide_once(LoopMesh& lm, const std::vector<double>& positions, double scale, const std::string& file) {
  OMesh& om = lm.om;
  const std::size_t n = om.n_vertices(), ne = om.n_edges(), nfl = om.n_faces();
  std::vector<Terms> fresh = next_stencils(om, lm.terms);
  subdivide_one_step<OpenMesh::Subdivider::Uniform::LoopT<OMesh>>(om);
  if (om.n_vertices() != n + ne || om.n_faces() != 4 * nfl)
    throw Error(file, "", "internal: Loop subdivision gave an unexpected mesh");
  check_stencils(om, fresh, positions, scale, file, "Loop");
  lm.terms = std::move(fresh);
  lm.origin.resize(4 * nfl);
  for (std::size_t i = 0; i < nfl; ++i)
    for (std::size_t j = 0; j < 3; ++j) lm.origin[nfl + 3 * i + j] = lm.origin[i];
}

}  // namespace

void check_stencils(const OMesh& om, const std::vector<Terms>& terms, const std::vector<double>& positions,
                    double scale, const std::string& file, const char* scheme) {
  for (auto v : om.vertices()) {
    double p[3] = {0, 0, 0};
    for (const auto& [w, x] : terms[std::size_t(v.idx())])
      for (std::size_t k = 0; k < 3; ++k) p[k] += x * positions[3 * std::size_t(w) + k];
    const auto q = om.point(v);
    for (int k = 0; k < 3; ++k)
      if (std::fabs(p[k] - q[k]) > 1e-9 * std::max(1.0, scale))
        throw Error(file, "", std::string("internal: ") + scheme + " weights do not reproduce OpenMesh's positions");
  }
}

Rewrite loop_to_rewrite(const Document& doc, const LoopMesh& lm) {
  const Mesh& m = doc.mesh;
  const std::vector<std::uint32_t> sf = source_faces(doc);
  std::vector<std::uint32_t> copy(m.num_vertices(), 0xFFFFFFFFu);
  for (std::size_t i = 0; i < sf.size(); ++i)
    if (copy[m.faces[i]] == 0xFFFFFFFFu) copy[m.faces[i]] = sf[i];
  Rewrite r;
  std::vector<std::uint32_t> new_of(lm.om.n_vertices(), 0xFFFFFFFFu);
  for (auto fh : lm.om.faces()) {
    std::uint32_t c[3];
    int q = 0;
    for (auto v : lm.om.fv_range(fh)) {
      const std::size_t i = std::size_t(v.idx());
      if (new_of[i] == 0xFFFFFFFFu) {
        std::map<std::uint32_t, double> sum;
        for (const auto& [w, x] : lm.terms[i]) sum[copy[w]] += x;
        const auto p = lm.om.point(v);
        const double xyz[3] = {p[0], p[1], p[2]};
        new_of[i] = r.add_vertex(flatten(sum), xyz);
      }
      c[q++] = new_of[i];
    }
    r.add_face(c[0], c[1], c[2], lm.origin[std::size_t(fh.idx())]);
  }
  return r;
}

Rewrite subdivision_rewrite(const Document& doc, const std::vector<double>& positions, int levels, AttackReport& rep,
                            SubdivisionStep step, const char* scheme) {
  LoopMesh lm = build_loop_mesh(doc.mesh, positions);
  double scale = 0;
  for (double x : positions) scale = std::max(scale, std::fabs(x));
  for (int level = 0; level < levels; ++level) step(lm, positions, scale, doc.name);
  Rewrite r = loop_to_rewrite(doc, lm);
  rep.integers = {{"levels", std::uint64_t(levels)}, {"nonmanifold_faces_left_out", lm.refused}};
  rep.words = {{"scheme", scheme}};
  return r;
}

Rewrite loop_rewrite(const Document& doc, const std::vector<double>& positions, int levels, AttackReport& rep) {
  return subdivision_rewrite(doc, positions, levels, rep, subdivide_once, "loop");
}

}  // namespace wm::detail
