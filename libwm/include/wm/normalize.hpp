// wm/normalize.hpp — pose normalization (paper §4.2; docs/design.md §4; docs/algorithms.md §3).
//
// For each vertex-connected component of the welded mesh, in the coordinates stored in the file:
//   area-weighted barycentre   m = (1/A) Σ_T A_T g_T        (paper eq. 5 with its missing 1/A)
//   continuous covariance      C = (1/A) ∫ (x−m)(x−m)ᵀ dA    (exact triangle integrals, §3.1;
//                                                             the paper's eq. 6 samples face centres)
//   rotation R                 rows = eigenvectors of C by decreasing eigenvalue, refined inside
//                              degenerate clusters by the fourth moment (below)
//   axis signs                 the third moment ∫ y_k³ dA of each axis is made positive
//   uniform scale s            fits the component in the 1×1×1 cube centred at m:
//                              s = 1 / (2·max_{i,k} |y_ik|)
// The normalized position is y = s·R·(x − m); the inverse is x = Rᵀ·y / s + m.
// Components are the unit because later tools (gltfpack…) may merge, split or re-transform
// primitives; each component's frame survives that. Vertices of no face are left as they are.
//
// Degenerate clusters (not in the paper; docs/normalize.md). Eigenvalues whose relative gap
// (λ_k − λ_{k+1})/λ_1 is below gap_tolerance form a cluster (a cube: one cluster of three; a square
// prism: two). There the eigenvectors are arbitrary and a tiny change of the mesh turns them at
// random, so the rotation inside the cluster is chosen from the fourth moment
// F(Q) = Σ_k ∫ (Q·z)_k⁴ dA, z = R_pca(x − m), over the rotations Q that mix only the cluster's axes:
//   two axes: F(θ) = c + a·cos 4θ + b·sin 4θ exactly; its maximum θ = atan2(b, a)/4 (closed form);
//   three:    a fixed grid over the fundamental zone of the cube group in Rodrigues space, then
//             Newton on SO(3) to machine precision, for the maximum and for the minimum of F; the
//             one farther from the mean of F over SO(3) is kept (for a cube the maximum is not
//             a symmetric frame, the minimum is; docs/normalize.md).
// If F is (nearly) flat (a sphere, a cylinder's round section), the PCA axes are kept and
// quartic_degenerate is set. Inside a cluster the axes are ordered by their fourth moment,
// decreasing. The frame is deterministic and continuous in the vertex positions, up to the
// variants that frame_variants lists.
//
// Setting all three signs by skewness makes the frame independent of reflections as well, so
// det R may be −1: the frame is internal and the inverse restores the input, never a mirror.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "wm/mesh.hpp"

namespace wm {

struct NormalizeOptions {
  // |skewness| below this marks an axis sign as unstable (reported, not an error).
  double skew_tolerance = 0.02;
  // (λ_k − λ_{k+1}) / λ_1 below this puts axes k and k+1 in one degenerate cluster, whose
  // rotation the fourth moment then fixes (and sets axes_unstable, as before).
  double gap_tolerance = 0.01;
  // Inside a cluster: the fourth moment is "flat" (quartic_degenerate, PCA axes kept) when the
  // curvature of F at its extremum, relative to ∫|z_cluster|⁴ dA, is below this; two axes'
  // fourth moments are tied (interchangeable) when they differ by less than this, relatively.
  double quartic_tolerance = 0.01;
};

struct ComponentPose {
  std::array<double, 3> centre{};       // m
  std::array<double, 9> rotation{};     // R, row-major; row k is the k-th principal axis
  double scale = 1.0;                   // s
  double area = 0.0;                    // A
  std::array<double, 3> eigenvalues{};  // λ1 ≥ λ2 ≥ λ3 of C (world units²)
  std::array<double, 3> skewness{};     // third moment / λ_k^{3/2}, after the sign fix (≥ 0)
  std::array<double, 3> kurtosis{};     // (1/A)∫ y_k⁴ dA / λ_k² along each axis of R
  std::uint32_t vertices = 0, faces = 0;
  bool sign_unstable = false;       // some |skewness| < skew_tolerance (= any of sign_free)
  bool axes_unstable = false;       // some eigen-gap < gap_tolerance (a degenerate cluster)
  bool quartic_degenerate = false;  // in some cluster the fourth moment does not fix the
                                    // rotation either: a continuum of frames remains
  std::array<bool, 3> sign_free{};  // per axis: |skewness| < skew_tolerance
  // Per axis, the first axis of its eigenvalue cluster ({0,1,2}: none; {0,0,0}: a cube), and
  // the first axis of the set it may be permuted with (same cluster, fourth moments tied).
  // Both are contiguous runs: cluster[k] ≤ k, tie[k] ≥ cluster[k].
  std::array<std::uint8_t, 3> cluster{{0, 1, 2}};
  std::array<std::uint8_t, 3> tie{{0, 1, 2}};
  // Set by refine_by_base (quartic_degenerate components only): the rotations M (row-major,
  // orthogonal, det ±1, in the refined normalized frame) for which the frames M·R are the ones
  // the base mesh cannot tell apart; the identity first. Empty: frame_variants lists the signed
  // permutations above. Not stored in a stream (a stream read back lists the signed permutations).
  std::vector<std::array<double, 9>> base_frames;
};

struct Pose {
  std::vector<std::uint32_t> component;  // per vertex; kNoComponent for vertices of no face
  std::vector<ComponentPose> components;
};

// Throws InputError (naming `file`) if a component has zero area (its frame is undefined).
Pose compute_pose(const Mesh& mesh, const NormalizeOptions& options = {}, const std::string& file = "");

// y = s·R·(x − m) per vertex of a component; other vertices copied.
std::vector<double> apply_pose(const Pose& pose, const std::vector<double>& positions);
// x = Rᵀ·y / s + m per vertex of a component; other vertices copied.
std::vector<double> apply_inverse_pose(const Pose& pose, const std::vector<double>& positions);

// The continuous symmetries (not in the paper; docs/normalize.md "Continuous symmetries: the base
// frame"). For each quartic_degenerate component (a sphere, a cylinder, a cone, a torus, a lathe:
// a continuum of frames has the same moments), the rotation inside the degenerate cluster is taken
// from the vertices of the base mesh M^0, which a mark never moves (only detail coefficients
// change), so an unattacked marked copy gives its embedder's frame again:
//   two axes (rotation about the distinct axis a): the first angular harmonic m ≤ 64 of the base
//     vertices about a that is not zero, c_m = Σ r_v e^{i m φ_v}, gives the in-plane axis at angle
//     arg(c_m)/m, up to the m directions 2π/m apart, the axis' sign when it is sign_free, and a
//     mirror: 2m or 4m frames;
//   three axes: the covariance of the base vertices (unit weights) if its eigenvalues are
//     distinct (axes up to free signs) or leave one distinct axis (then as two axes); if it is
//     isotropic too (an icosahedron, an octahedron, a cube), the frames (u1, u2⊥, ±u1×u2⊥) of each
//     base vertex u1 of the largest radius and the rarest valence with its nearest such
//     vertices u2: |G| frames for a regular polyhedron (120 for an icosahedron).
// Where several frames tie, the first is the one nearest the lowest-indexed base vertex of the
// largest radius (geometry cannot break an exact symmetry; an unmodified file keeps its order,
// and a detector tries them all). `positions` are the normalized positions (apply_pose), turned
// in place with the component's rotation; the scale is refitted to the unit cube. base_faces are
// M^0's faces (3 per face, indices into the mesh). Components with no cluster, a fourth moment
// that fixes the frame, fewer than 3 base vertices, or a base as round as the surface (no
// harmonic up to 64; more than 480 frames) keep their frame, and base_frames stays empty.
void refine_by_base(Pose& pose, std::vector<double>& positions, const std::vector<std::uint32_t>& base_faces);

// The frames the detector tries: base_frames when refine_by_base listed them, otherwise the
// signed permutation matrices P (row-major, entries 0 or ±1) for which the frames P·R are
// indistinguishable from R by the moments used: the identity first, then every combination of
// a flip of a sign_free axis and a permutation inside a tie set (lexicographic permutations
// outside, sign masks inside). A cube gives all 48 signed permutations, a box with distinct
// sides and no skewness the 8 flips, an asymmetric shape the identity alone. A detector that
// recomputes the frame tries y ↦ P·y for each. quartic_degenerate without base_frames means more
// (a continuum) is ambiguous than this lists.
std::vector<std::array<double, 9>> frame_variants(const ComponentPose& pose);

// ∫_T z_a z_b z_c z_d dA over the triangle (p, q, r), exact, for the 15 index tuples a≤b≤c≤d in
// the order 0000 0001 0002 0011 0012 0022 0111 0112 0122 0222 1111 1112 1122 1222 2222. For a
// linear u with vertex values u1..u3, ∫_T u⁴ dA = (A/15)·h4(u1, u2, u3), h4 the complete
// homogeneous symmetric polynomial of degree 4; this is its polarization (computed about the
// centroid for accuracy).
std::array<double, 15> triangle_moment4(const std::array<double, 3>& p, const std::array<double, 3>& q,
                                        const std::array<double, 3>& r);

}  // namespace wm
