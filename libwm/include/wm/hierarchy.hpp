// wm/hierarchy.hpp — recovery of the 1-to-4 subdivision hierarchy from connectivity alone.
//
// docs/design.md §1 and §3, docs/algorithms.md §1 (docs/hierarchy.md explains the algorithm and the choices).
// Given a triangle mesh M^J that is the result of J successive 1-to-4 splits (every edge split
// at a new "odd" vertex, every face into four) of an unknown base mesh M^0, recover the levels
// M^0 … M^(J-1), and for every odd vertex its two parents, from the faces alone. Positions are
// used only to choose, deterministically, among several valid labelings of an ambiguous
// component (all vertices regular: tori, strips), never to decide validity.
//
// Contract:
// - The result does not depend on vertex order, face order or corner rotation: a relabelled
//   input gives the same coarse meshes and parent pairs, relabelled (component numbers and the
//   order of the lists follow the input order, their content does not).
// - Recovery works per edge-connected component and repeats until a level fails or
//   options.max_levels levels are recovered. Strict mode (default): every component must invert
//   at a level, else recovery stops there, with Hierarchy::stop_reason saying which level
//   failed, in which component, and why. J = 0 means "not a 1-to-4 subdivision at all".
// - Relaxed mode (options.relaxed) is for cropped or damaged meshes: a component keeps every
//   coefficient whose odd vertex and both parents survive; components or parts that cannot be
//   labelled with certainty are left out (reported), never guessed (docs/algorithms.md §1.11).
// - Non-manifold edges (more than two faces), inconsistently oriented neighbours: level 1 fails
//   (J = 0) with a reason. Indices out of range, degenerate faces, NaN coordinates: InputError
//   (from validate_mesh, naming options.name).
//
// Every index below is a vertex index of the INPUT mesh (the M^J index space): the hierarchy is
// plain uint32/double vectors, trivial to serialize (the .wmc "hierarchy" section).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wm/mesh.hpp"

namespace wm {

inline constexpr std::uint32_t kNotInHierarchy = 0xffffffffu;

// W^l: what takes M^l to M^(l+1) (docs/design.md decision 1).
struct HierarchyLevel {
  // The odd vertices of M^(l+1), ascending input index. This is the order of the coefficients of
  // W^l (wavelet.hpp: 3 doubles per odd vertex).
  std::vector<std::uint32_t> odd;
  // Two per odd vertex, parents[2i] < parents[2i+1]: the endpoints of odd[i]'s edge in M^l.
  std::vector<std::uint32_t> parents;
  // The faces of M^l, 3 per face, oriented like the input. A face of M^l is listed in the order of
  // its central face in M^(l+1) (for l = J-1: the input's face order), its first corner being
  // the vertex across the central face's first edge.
  std::vector<std::uint32_t> faces;

  std::size_t num_odd() const noexcept { return odd.size(); }
  std::size_t num_faces() const noexcept { return faces.size() / 3; }
};

// What recovery found for one edge-connected component at one level. Components are numbered
// 0, 1, … in order of their first face in the input; a component keeps its number at every level.
struct ComponentReport {
  std::uint32_t component = 0;
  std::uint32_t faces = 0;          // its faces in M^(l+1)
  std::uint32_t covered_faces = 0;  // faces explained by the kept labeling (all of them if strict)
  // Valid labelings found (1 = unique). Several only for components whose vertices are all
  // regular (docs/algorithms.md §1.6): at most 4. Candidates are numbered in the geometric order of
  // docs/hierarchy.md (0 = the lowest lazy-wavelet energy), independent of the index order.
  std::uint32_t candidates = 0;
  std::uint32_t chosen = 0;      // the candidate used (0 unless HierarchyOptions::choices says)
  std::vector<double> energies;  // when candidates > 1: mean ‖w‖² per odd vertex, per candidate
  bool kept = true;              // false: relaxed recovery left this component out here
  std::string note;              // why it was left out, or "" (also set for ambiguity)
};

struct LevelReport {
  std::uint32_t faces = 0;          // faces of M^(l+1) that entered this inversion
  std::uint32_t covered_faces = 0;  // of which explained by the kept labelings
  double coverage() const noexcept { return faces ? double(covered_faces) / double(faces) : 0.0; }
  std::vector<ComponentReport> components;
};

struct Hierarchy {
  std::uint32_t num_vertices = 0;      // vertex count of the input mesh
  std::vector<HierarchyLevel> levels;  // levels[l] = W^l, l = 0 … J-1 (levels[0] holds M^0's faces)
  // reports[l] describes the inversion that produced levels[l]. May be empty for hierarchies
  // that were not recovered (built by subdivide_midpoint, read from a stream).
  std::vector<LevelReport> reports;
  // Why there is no level below M^0: "level 3 below the input: component 0: face count 69451 is
  // not divisible by 4", or "stopped at max_levels = 4". failed says which of the two it is.
  std::string stop_reason;
  bool failed = false;

  int depth() const noexcept { return static_cast<int>(levels.size()); }  // J
};

// Overrides the candidate chosen for one ambiguous component at one inversion step, so that a
// detector can try every candidate (docs/design.md §9, Bonferroni). step counts inversions from the
// input: step 0 produces W^(J-1), step s produces W^(J-1-s).
struct HierarchyChoice {
  int step = 0;
  std::uint32_t component = 0;
  std::uint32_t candidate = 0;
};

struct HierarchyOptions {
  int max_levels = 64;   // stop after this many levels (J ≤ max_levels); ≥ 0
  bool relaxed = false;  // cropped / damaged meshes (docs/algorithms.md §1.11)
  // Relaxed: a component's labeling is kept only if it explains at least this fraction of the
  // component's faces at that level.
  double min_coverage = 0.5;
  // Relaxed: an ambiguous component is kept only if the best candidate's mean wavelet energy is
  // at most this times the second best's; otherwise it is left out (never guess). Strict
  // recovery always takes the best candidate.
  double ambiguity_ratio = 0.5;
  // Relaxed: a component's labeling is kept only if it gives at least this many coefficients.
  // A small cropped region is weak evidence (a few regular faces of a base mesh can look like a
  // split by chance), and docs/design.md §4 does not mark fewer than 64 coefficients anyway.
  std::uint32_t min_odd = 64;
  std::vector<HierarchyChoice> choices;  // candidate overrides (UsageError if one does not exist)
  std::string name;                      // file name for messages
};

// Recovers as many levels as exist (up to options.max_levels). Never throws for a mesh that is
// merely not semi-regular: the result then has fewer levels and says why (stop_reason).
// Throws InputError for invalid meshes (validate_mesh), UsageError for invalid options.
Hierarchy recover_hierarchy(const Mesh& mesh, const HierarchyOptions& options = {});

// Every hierarchy obtained by trying each candidate of each ambiguous component at inversion
// steps 0 … steps-1 (steps < 0: every step), depth first, so the first result is
// recover_hierarchy(mesh, options). At most max_count results (*truncated tells whether some
// were left out). For a detector that tries every labeling (docs/hierarchy.md): detection at
// level l needs steps = J - l.
std::vector<Hierarchy> enumerate_hierarchies(const Mesh& mesh, const HierarchyOptions& options = {}, int steps = -1,
                                             std::size_t max_count = 64, bool* truncated = nullptr);

// Throws InputError(file, "", "not a semi-regular mesh: " + stop_reason) if h.depth() < min_levels.
void require_levels(const Hierarchy& h, int min_levels, const std::string& file);

// For each input vertex, the coarsest level whose mesh contains it: 0 for a vertex of M^0, l+1
// for an odd vertex of W^l. A relaxed hierarchy may also give l to a vertex of M^l that is in no
// coarser mesh and is no odd vertex (its part of M^(l-1) was left out): synthesis keeps its
// position, like a base vertex's. kNotInHierarchy: in no level's faces (unreferenced, or only in
// the input's uncovered faces). Throws InputError on an inconsistent hierarchy.
std::vector<std::uint32_t> vertex_levels(const Hierarchy& h);

// Checks a hierarchy read from a stream before it is used: indices in range, two distinct
// parents per odd vertex, every vertex introduced once, faces and parents of level l made only
// of vertices of M^0 … M^l. Throws InputError(file, "level l", …).
void validate_hierarchy(const Hierarchy& h, const std::string& file);

// M^level as a compact mesh (level = J gives the input's faces), positions taken from
// `positions` (3 per input vertex; with the lazy wavelet, coarse positions equal the fine ones).
// input_vertex, if given, receives the input index of each vertex of the result (ascending).
Mesh level_mesh(const Hierarchy& h, const Mesh& input, int level, std::vector<std::uint32_t>* input_vertex = nullptr);

}  // namespace wm
