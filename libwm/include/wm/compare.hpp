// wm/compare.hpp — distortion between two meshes (docs/cli.md "wm-compare"; docs/compare.md).
//
// Two families of figures, so that imperceptibility is measured, not guessed:
//
// 1. Per-vertex displacement, defined only when A and B have the same connectivity (the same
//    number of welded vertices and identical face arrays): d_i = ‖a_i − b_i‖ over every vertex;
//    max, mean = (1/n)Σd_i, rms = √((1/n)Σd_i²).
//
// 2. Sampled surface distance, for any two meshes (METRO: Cignoni, Rocchini, Scopigno, "Metro:
//    measuring error on simplified surfaces", CGF 17(2), 1998). The one-sided distance from
//    surface X to surface Y is d(p, Y) = min over the triangles of Y of the Euclidean distance,
//    for p on X. Its
//      mean and RMS are estimated from `samples` points drawn on X with probability proportional
//      to area (stratified: sample s picks the face at cumulative area (s + u)/S·area(X), then a
//      uniform point in it, p = (1−√r1)·a + √r1(1−r2)·b + √r1·r2·c, Osada et al. TOG 2002);
//      max is taken over those samples and every vertex of X that a face uses.
//    Symmetric figures take the larger direction:
//      hausdorff     = max(max(A→B), max(B→A))
//      mean_distance = max(mean(A→B), mean(B→A))
//      rms_distance  = max(rms(A→B), rms(B→A))
//      mrms_percent  = 100 · rms_distance / bbox_diagonal(A)
//    MRMS is the "maximum root mean square error" of the LIRIS watermarking benchmark (Wang,
//    Lavoué, Denis, Baskurt, "A benchmark for 3D mesh watermarking", SMI 2010), which computes
//    the two one-sided RMS distances with METRO and normalises by the bounding-box diagonal.
//
// Identical meshes (same faces, same positions bit for bit) are reported as 0 everywhere without
// sampling (samples = 0 in both directions).
//
// Sampling is seeded (SplitMix64; A→B uses `seed`, B→A uses seed + 1) and every sum uses fixed
// blocks, so the figures are bit-identical for any thread count. Point-to-triangle distances go
// through a bounding-volume hierarchy over the target's triangles (median splits of their
// centroids; the library's one closest-point structure, shared with reference detection); the
// answer is the exact minimum over all triangles, whatever the tree's shape.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "wm/mesh.hpp"

namespace wm {

namespace detail {
class SurfaceBvh;
}

struct CompareOptions {
  std::size_t samples = 200000;  // area samples per direction, ≥ 1
  std::uint64_t seed = 0;
};

struct OneSidedDistance {
  double max = 0, mean = 0, rms = 0;
  std::size_t samples = 0;         // area samples (mean, rms)
  std::size_t vertex_samples = 0;  // vertices also used for max
};

struct Comparison {
  bool same_connectivity = false;
  // Per-vertex displacement; NaN when the connectivity differs.
  double max = std::numeric_limits<double>::quiet_NaN();
  double mean = std::numeric_limits<double>::quiet_NaN();
  double rms = std::numeric_limits<double>::quiet_NaN();
  OneSidedDistance a_to_b, b_to_a;
  double hausdorff = 0, mean_distance = 0, rms_distance = 0, mrms_percent = 0, bbox_diagonal = 0;
  // Per vertex of A: its displacement when the connectivity is the same, else its distance to
  // the surface of B (for heat maps).
  std::vector<double> vertex_values;
};

// Throws InputError naming name_a or name_b if a mesh has no face of non-zero area (there is no
// surface to sample or to measure against), UsageError if options.samples is 0.
Comparison compare_meshes(const Mesh& a, const Mesh& b, const CompareOptions& options = {},
                          const std::string& name_a = "A", const std::string& name_b = "B");

bool same_connectivity(const Mesh& a, const Mesh& b);

// ‖p − closest point of triangle abc‖², exact region analysis (vertex, edge or face region);
// a triangle of zero area is measured as its three segments.
double point_triangle_squared_distance(const double* p, const double* a, const double* b, const double* c);

// Nearest-triangle queries on a fixed mesh. Throws InputError when a face uses a vertex index
// out of range.
class TriangleBvh {
public:
  explicit TriangleBvh(const Mesh& mesh);
  ~TriangleBvh();
  TriangleBvh(TriangleBvh&&) noexcept;
  TriangleBvh& operator=(TriangleBvh&&) noexcept;
  // Squared distance from p to the nearest triangle (point_triangle_squared_distance minimized
  // over every triangle); +∞ for a mesh without faces. Safe to call from several threads.
  double squared_distance(const double* p) const;
  std::size_t num_triangles() const noexcept;

private:
  std::unique_ptr<detail::SurfaceBvh> bvh_;
};

// One-sided distance from the surface of `from` to the triangles in `to`. If vertex_distances is
// given, it receives the distance of every vertex of `from` (used or not by a face) to `to`.
OneSidedDistance one_sided_distance(const Mesh& from, const TriangleBvh& to, std::size_t samples, std::uint64_t seed,
                                    std::vector<double>* vertex_distances = nullptr);

// A mesh A prepared once for many comparisons with meshes B (the MRMS budget search of marking
// compares one original with several marked copies): what depends on A alone is built once —
// the check that A has a surface, its bounding-box diagonal, its cumulative face areas (the
// samples A→B are drawn from them) and the BVH over its triangles (the samples B→A are measured
// against it). Only B's side is built per comparison. Read-only after construction: safe to use
// from several threads.
class DistanceReference {
public:
  // Throws what compare_meshes throws for A: UsageError for options.samples 0 or too large,
  // InputError naming `name` when A has no face of non-zero area or a face uses a vertex index
  // out of range.
  DistanceReference(Mesh a, const CompareOptions& options = {}, std::string name = "A");
  ~DistanceReference();
  DistanceReference(DistanceReference&&) noexcept;
  DistanceReference& operator=(DistanceReference&&) noexcept;

  // compare_meshes(A, b, options, name, name_b), bit for bit.
  Comparison compare(const Mesh& b, const std::string& name_b = "B") const;
  // compare(b, name_b).mrms_percent, bit for bit, without the per-vertex figures: the vertices
  // enter only the max and the heat map, never the RMS, so only the 2 × samples area samples
  // are measured (with identical meshes, 0 as compare_meshes says).
  double mrms_percent(const Mesh& b, const std::string& name_b = "B") const;

  const Mesh& mesh() const noexcept { return a_; }

private:
  Comparison compare_sampled(const Mesh& b, const std::string& name_b, bool per_vertex) const;
  Mesh a_;
  CompareOptions options_;
  std::string name_;
  std::vector<double> cumulative_area_;
  double diagonal_ = 0;
  TriangleBvh bvh_;
};

// The i-th of `count` stratified area samples of `mesh` (see above), for tests and tools.
// Precondition: cumulative_area from cumulative_face_area(mesh), its last value > 0.
std::vector<double> cumulative_face_area(const Mesh& mesh);
std::array<double, 3> surface_sample(const Mesh& mesh, const std::vector<double>& cumulative_area, std::size_t i,
                                     std::size_t count, std::uint64_t seed);

// A binary little-endian PLY of `mesh` with, per vertex, double x y z, float quality = values[v]
// and uchar red green blue from a blue-green-red ramp over [0, max value]. For viewers (MeshLab
// reads "quality" as vertex quality).
std::vector<std::uint8_t> heatmap_ply(const Mesh& mesh, const std::vector<double>& values);

}  // namespace wm
