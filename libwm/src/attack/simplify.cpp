// The simplify attack of wm/attack.hpp: quadric edge collapse (Garland, Heckbert, SIGGRAPH 1997)
// with OpenMesh's Decimater::DecimaterT and ModQuadricT, on the welded mesh. OpenMesh's
// collapse moves the removed vertex onto the kept one, so every vertex of the result is an input
// vertex at its input position: the Rewrite keeps source vertices with weight 1 (no
// interpolation is needed), and gives each new face the source copies and the origin face of the
// input face that shares most of its corners (so that glTF UV seams stay where they were).
#include <algorithm>
#include <cmath>

#include "attack/openmesh.hpp"  // first: it silences a false GCC warning inside OpenMesh
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include "wm/attack.hpp"
#include "wm/topology.hpp"
#include "wm/error.hpp"
#include "attack/topology_parts.hpp"

namespace wm::detail {

Rewrite rewrite_from_welded_faces(const Document& doc, const std::vector<std::uint32_t>& faces,
                                  const std::vector<double>& positions) {
  const Mesh& m = doc.mesh;
  const std::size_t nv = m.num_vertices(), nf = m.num_faces();
  // Faces incident to each input vertex, to find a new face's origin.
  std::vector<std::uint32_t> first(nv + 1, 0), inc(3 * nf);
  for (std::uint32_t v : m.faces) ++first[v + 1];
  for (std::size_t v = 0; v < nv; ++v) first[v + 1] += first[v];
  {
    std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
    for (std::size_t f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c) inc[fill[m.faces[3 * f + std::size_t(c)]]++] = std::uint32_t(f);
  }
  const std::vector<std::uint32_t> sf = source_faces(doc);
  std::vector<std::uint32_t> new_of(doc.welded_of_source.size(), 0xFFFFFFFFu);
  // A source copy of welded vertex w: the first that a face uses.
  std::vector<std::uint32_t> any_copy(nv, 0xFFFFFFFFu);
  for (std::size_t i = 0; i < sf.size(); ++i)
    if (any_copy[m.faces[i]] == 0xFFFFFFFFu) any_copy[m.faces[i]] = sf[i];

  Rewrite r;
  for (std::size_t nf_i = 0; 3 * nf_i < faces.size(); ++nf_i) {
    const std::uint32_t w[3] = {faces[3 * nf_i], faces[3 * nf_i + 1], faces[3 * nf_i + 2]};
    // Origin: the face around w[0], w[1] or w[2] with the most corners among w.
    std::uint32_t best = 0xFFFFFFFFu;
    int best_shared = -1;
    for (int q = 0; q < 3; ++q)
      for (std::uint32_t k = first[w[q]]; k < first[w[q] + 1]; ++k) {
        const std::uint32_t f = inc[k];
        int shared = 0;
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) shared += m.faces[3 * f + std::size_t(a)] == w[b];
        if (shared > best_shared) best_shared = shared, best = f;
      }
    std::uint32_t nvx[3];
    for (int q = 0; q < 3; ++q) {
      std::uint32_t s = any_copy[w[q]];
      for (int a = 0; a < 3; ++a)
        if (m.faces[3 * best + std::size_t(a)] == w[q]) s = sf[3 * best + std::size_t(a)];
      if (new_of[s] == 0xFFFFFFFFu) new_of[s] = r.add_vertex({{s, 1.0}}, &positions[3 * std::size_t(w[q])]);
      nvx[q] = new_of[s];
    }
    r.add_face(nvx[0], nvx[1], nvx[2], best);
  }
  return r;
}

Rewrite simplify_rewrite(const Document& doc, const std::vector<double>& positions, const SimplifyOptions& o,
                         AttackReport& rep) {
  const Mesh& m = doc.mesh;
  const std::size_t nv = m.num_vertices(), nf = m.num_faces();
  // OpenMesh prints every refused face on its error stream; they are counted in the report
  // instead. Disabled once, never re-enabled (a process-wide flag; only this file uses OpenMesh).
  static const bool quiet = [] {
    omerr().disable();
    return true;
  }();
  (void)quiet;
  OMesh om;
  std::vector<OMesh::VertexHandle> vh(nv);
  OpenMesh::VPropHandleT<int> orig;
  om.add_property(orig);
  for (std::size_t v = 0; v < nv; ++v) {
    vh[v] = om.add_vertex(OMesh::Point(positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]));
    om.property(orig, vh[v]) = int(v);
  }
  std::size_t refused = 0;
  for (std::size_t f = 0; f < nf; ++f) {
    // OpenMesh refuses faces that would make an edge or a vertex non-manifold; they are left out.
    if (!om.add_face(vh[m.faces[3 * f]], vh[m.faces[3 * f + 1]], vh[m.faces[3 * f + 2]]).is_valid()) ++refused;
  }
  const std::size_t edges0 = om.n_edges();
  const std::size_t target = static_cast<std::size_t>(std::llround(o.ratio * double(edges0)));
  {
    OpenMesh::Decimater::DecimaterT<OMesh> dec(om);
    OpenMesh::Decimater::ModQuadricT<OMesh>::Handle hq;
    dec.add(hq);
    dec.module(hq).unset_max_err();
    dec.initialize();
    // An interior collapse removes 3 edges, a boundary one 2: ask for a third of the excess,
    // count, and repeat while collapses happen.
    for (std::size_t edges = edges0; edges > target;) {
      const std::size_t want = std::max<std::size_t>(1, (edges - target) / 3);
      const std::size_t done = dec.decimate(want);
      if (done == 0) break;
      edges = 0;
      for (auto e : om.edges())
        if (!om.status(e).deleted()) ++edges;
    }
    om.garbage_collection();  // while the decimater still holds the status flags it requested
  }

  std::vector<std::uint32_t> faces;
  faces.reserve(3 * om.n_faces());
  for (auto fh : om.faces())
    for (auto v : om.fv_range(fh)) faces.push_back(std::uint32_t(om.property(orig, v)));
  Rewrite r = rewrite_from_welded_faces(doc, faces, positions);
  std::size_t edges = om.n_edges();
  rep.numbers = {{"ratio", o.ratio}};
  rep.integers = {{"edges_before", edges0},
                  {"edges_after", edges},
                  {"faces_after", om.n_faces()},
                  {"nonmanifold_faces_left_out", refused}};
  return r;
}

}  // namespace wm::detail
