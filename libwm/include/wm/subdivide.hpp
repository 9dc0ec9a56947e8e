// wm/subdivide.hpp — polyhedral (midpoint) 1-to-4 subdivision.
//
// The split of docs/design.md §2 and paper §4.1 (Fig. 3, the P^(j-1) of eq. 3): one new vertex per
// edge at its midpoint, each face (a, b, c) replaced by the four faces
//   (a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)
// (so orientation is kept). Synthesis of zero wavelet coefficients gives exactly this.
//
// Deterministic output order, per split:
// - vertices: the input's vertices keep their indices (unreferenced ones too); the new vertices
//   follow, one per undirected edge, in order of first appearance when the faces are scanned in
//   order and each face's edges in the order (a, b), (b, c), (c, a);
// - faces: the four faces above for input face 0, then face 1, and so on.
// The new position is 0.5·(p_a + p_b) (bit-identical whatever the edge direction). Edges with
// more than two faces get one midpoint like any other. Linear time (no map).
#pragma once

#include <vector>

#include "wm/hierarchy.hpp"
#include "wm/mesh.hpp"

namespace wm {

// A per-vertex attribute interpolated like the positions (UVs, normals, colours, …): the new
// value of an edge's vertex is the mean of its endpoints' values, component by component
// (normals are not renormalized).
struct VertexAttribute {
  int components = 0;          // values per vertex, ≥ 1
  std::vector<double> values;  // components × vertices, vertex-major
};

// Applies `levels` (≥ 0) successive splits. `attributes`, if given, are extended in place: each
// must hold components × mesh.num_vertices() values. `hierarchy`, if given, receives the known
// hierarchy of the result (M^0 = `mesh`, J = levels, no reports), in the form recover_hierarchy
// returns. Throws InputError for an invalid mesh (face index out of range, degenerate face) or a
// result too large for 32-bit indices, UsageError for a negative level count or an attribute of
// the wrong size.
Mesh subdivide_midpoint(const Mesh& mesh, int levels = 1, std::vector<VertexAttribute>* attributes = nullptr,
                        Hierarchy* hierarchy = nullptr);

}  // namespace wm
