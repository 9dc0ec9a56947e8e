// wm/topology.hpp — the attacks that change the topology (docs/attacks.md; code in
// libwm/src/attack/: topology.cpp, simplify.cpp, loop.cpp, draco.cpp).
//
// They work on a Document (its SOURCE vertices, wm/rewrite.hpp) so that every other datum of the
// file is rebuilt consistently, and return the Rewrite that rewrite_document writes. `positions`
// are the current welded positions (3 per doc.mesh vertex: doc.mesh.positions, or the result of
// earlier position attacks of a chain).
//
//   crop       docs/algorithms.md §4.3: the plane x_axis = d, d such that the k = round(F·n) welded
//              vertices with the largest coordinate lie above it (n = all welded vertices; ties
//              at d stay, so fewer than k may go); the vertices above go, every face that uses one
//              goes, unreferenced vertices are dropped, the rest keep their order.
//   reorder    Fisher-Yates permutations of the source vertices and of the faces, and a rotation
//              of each face's corners by 0, 1 or 2; step i of the vertex shuffle uses
//              random_bits(seed, i), of the face shuffle random_bits(seed, nv + i), the rotation
//              of new face f random_bits(seed, nv + nf + f). glTF faces stay in their primitive.
//   subdivide  midpoint: wm::subdivide_midpoint (wm/subdivide.hpp) applied `levels` times to the
//              source mesh; each new vertex is the mean of its edge's endpoints, every attribute
//              included (docs/design.md §2: the result is semi-regular with the input as its base).
//              loop: OpenMesh's Subdivider::Uniform::LoopT, one level at a time, on the welded
//              mesh (attack/loop.cpp); attributes interpolated with the same Loop stencils,
//              each welded vertex represented by one source copy (a glTF UV seam is closed).
//              Faces OpenMesh refuses as non-manifold are left out (reported).
//              sqrt3: OpenMesh's Subdivider::Uniform::Sqrt3T (Kobbelt's √3: a vertex at each
//              face's centroid, old vertices relaxed, old interior edges flipped; 3× the faces
//              per level), one level at a time on the welded mesh (attack/sqrt3.cpp), attributes
//              and refused faces as for loop.
//   simplify   quadric edge collapse (Garland–Heckbert) by OpenMesh's DecimaterT + ModQuadricT
//              (no error bound) on the welded mesh until at most round(R·E) edges remain (or no
//              collapse is legal). Collapses keep input vertices at their positions, so the kept
//              vertices are source copies with weight 1; each new face takes its corners' source
//              copies and its origin from the input face sharing most of its corners. Faces that
//              OpenMesh refuses as non-manifold are left out (reported).
//   draco      the welded mesh encoded by the Draco library (POSITION quantized to B bits,
//              edgebreaker, speed 3 = draco_encoder's default level 7) and decoded; a lossless
//              integer attribute maps the decoded points back to the input vertices, so the
//              faces come back in Draco's order with every other datum kept as for simplify.
//              Faces whose corners quantize onto one point are removed (reported).
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "wm/attack.hpp"  // AttackReport
#include "wm/document.hpp"
#include "wm/rewrite.hpp"

namespace wm {

struct CropOptions {
  double fraction = 0.1;  // F in [0, 1)
  int axis = 0;           // 0 x, 1 y, 2 z
};
struct ReorderOptions {
  std::uint64_t seed = 0;
};
enum class SubdivisionScheme { midpoint, loop, sqrt3 };
struct SubdivideOptions {
  int levels = 1;  // N in [0, 8]
  SubdivisionScheme scheme = SubdivisionScheme::midpoint;
};
struct SimplifyOptions {
  double ratio = 0.5;  // R in (0, 1]: collapse until at most round(R·E) of the E edges remain
};
struct DracoOptions {
  int position_bits = 11;  // B in [1, 30]
};
using TopologyAttack = std::variant<CropOptions, ReorderOptions, SubdivideOptions, SimplifyOptions, DracoOptions>;

// "crop", "reorder", "subdivide", "simplify", "draco"
const char* attack_name(const TopologyAttack& attack);
void validate_attack(const TopologyAttack& attack);  // UsageError if an option is out of range
// Validates, then builds the rewrite; `report` (if given) receives the parameters and figures.
Rewrite topology_rewrite(const Document& doc, const std::vector<double>& positions, const TopologyAttack& attack,
                         AttackReport* report = nullptr);

}  // namespace wm
