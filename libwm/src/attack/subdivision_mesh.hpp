// Private: the welded mesh in OpenMesh with a stencil per vertex, shared by the OpenMesh
// subdivision attacks (attack/loop.cpp: Loop; attack/sqrt3.cpp: Kobbelt's √3). Each scheme
// computes the stencils of its next level from its own rules, checks them against OpenMesh's
// positions, and the result becomes a Rewrite here (definitions in attack/loop.cpp).
#pragma once

#include <algorithm>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "attack/openmesh.hpp"  // first: it silences a false GCC warning inside OpenMesh
#include "wm/attack.hpp"
#include "wm/document.hpp"
#include "wm/rewrite.hpp"

namespace wm::detail {

using Terms = std::vector<std::pair<std::uint32_t, double>>;  // welded input vertex, weight

// sum += w · t, term by term.
void accumulate(std::map<std::uint32_t, double>& sum, const Terms& t, double w);
// The terms of `sum`, in increasing vertex order.
Terms flatten(const std::map<std::uint32_t, double>& sum);

// The welded mesh in OpenMesh, with the stencil of each vertex (initially itself) and the input
// face of each OpenMesh face. Only referenced vertices go in: the subdividers leave an isolated
// vertex's new position undefined.
struct LoopMesh {
  OMesh om;
  std::vector<Terms> terms;           // per OpenMesh vertex: welded input vertices and weights
  std::vector<std::uint32_t> origin;  // per OpenMesh face: the input face
  std::size_t refused = 0;            // faces OpenMesh refused (non-manifold)
};

// The welded mesh `m` at `positions` (3 per vertex of m) in OpenMesh; faces OpenMesh refuses as
// non-manifold are counted in `refused` and left out.
LoopMesh build_loop_mesh(const Mesh& m, const std::vector<double>& positions);

// The subdivided mesh as a Rewrite of `doc`: each welded vertex represented by one source copy,
// the first that a face uses; vertex i of the OpenMesh mesh has the stencil lm.terms[i].
Rewrite loop_to_rewrite(const Document& doc, const LoopMesh& lm);

// Throws Error naming `file` unless every vertex's stencil over `positions` (the welded input)
// gives OpenMesh's position to 1e-9 × max(1, scale): a change in OpenMesh's numbering or rules
// cannot go unnoticed. `scheme` names the subdivision in the message.
void check_stencils(const OMesh& om, const std::vector<Terms>& terms, const std::vector<double>& positions,
                    double scale, const std::string& file, const char* scheme);

// One step of an OpenMesh uniform subdivider (LoopT, Sqrt3T) on `om`, its weight table sized
// for the mesh's largest valence (the default table has 50 entries).
template <class Subdivider>
void subdivide_one_step(OMesh& om) {
  std::size_t max_valence = 0;
  for (auto v : om.vertices()) max_valence = std::max<std::size_t>(max_valence, om.valence(v));
  Subdivider subdivider;
  subdivider.init_weights(max_valence + 1);
  subdivider.attach(om);
  subdivider(1);
  subdivider.detach();
}

// One level of a scheme: subdivides lm.om, and updates lm.terms (checked with check_stencils)
// and lm.origin. `scale` = the largest |coordinate| of `positions`.
using SubdivisionStep = void (*)(LoopMesh& lm, const std::vector<double>& positions, double scale,
                                 const std::string& file);

// The welded mesh of `doc` at `positions`, `levels` steps of `step`, as a Rewrite; the report
// gets the levels, the faces left out and the scheme's name.
Rewrite subdivision_rewrite(const Document& doc, const std::vector<double>& positions, int levels, AttackReport& rep,
                            SubdivisionStep step, const char* scheme);

}  // namespace wm::detail
