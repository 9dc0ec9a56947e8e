// wm/wavelet.hpp — the lazy polyhedral wavelet (Lounsbery et al.), the paper's transform.
//
// Paper §4.1, eqs. 1-4; docs/design.md decision 2; docs/algorithms.md §2.1-2.2. With the lazy wavelet
// (Q = [0; I]) and polyhedral prediction (P = [I; O], O with two ½ per row):
//   analysis (M^(l+1) -> M^l):  V^l_i = V^(l+1)_i for every vertex of M^l (even vertices do not
//                               move), w_m = v_m − (v_p + v_q)/2 for each odd vertex m of W^l
//                               with parents p, q;
//   synthesis (M^l -> M^(l+1)): v_m = (v_p + v_q)/2 + w_m, from the base level upwards.
// So every coarse position equals the input position of the same vertex, and a coefficient is
// the vector from its parent-edge midpoint to its odd vertex: translation invariant, linear
// under any linear map (affine covariance), independent of the parents' order. Synthesis of
// zero coefficients is midpoint subdivision (subdivide.hpp).
//
// Coefficients are stored per level, 3 doubles (x, y, z) per odd vertex, in the order of
// Hierarchy::levels[l].odd. Both directions are parallel over the odd vertices of a level and
// bit-identical for any thread count (each value is computed by one fixed expression).
#pragma once

#include <vector>

#include "wm/hierarchy.hpp"

namespace wm {

struct Wavelets {
  // levels[l] holds W^l: 3 × hierarchy.levels[l].num_odd() doubles.
  std::vector<std::vector<double>> levels;
};

// Analysis of `positions` (3 per input vertex) down to M^0, level by level from fine to coarse.
// Throws InputError if positions.size() != 3 × h.num_vertices or an index is out of range.
Wavelets analyze_lazy(const Hierarchy& h, const std::vector<double>& positions);

// Synthesis, in place: for l = from_level … J-1, overwrites the positions of the odd vertices of
// W^l from their parents' (already synthesized) positions and w.levels[l]. Every other position
// (M^0's vertices, vertices outside the hierarchy, odd vertices of levels below from_level) is
// read, never written. from_level > 0 re-synthesizes only the finer levels (e.g. after marking
// W^from_level alone), with the same result as from 0 since the coarser positions are unchanged.
// Throws InputError on a size mismatch or an index out of range, UsageError on a bad
// from_level. A hierarchy that did not come from recover_hierarchy or subdivide_midpoint (one read
// from a stream) must pass validate_hierarchy first: synthesis relies on the level order.
void synthesize_lazy(const Hierarchy& h, const Wavelets& w, std::vector<double>& positions, int from_level = 0);

// Convenience: a copy of `positions` with the synthesis applied.
std::vector<double> synthesized_lazy(const Hierarchy& h, const Wavelets& w, std::vector<double> positions);

}  // namespace wm
