// wm/attack.hpp — the attacks that move vertex positions only (docs/attacks.md); those that
// change the topology are in wm/topology.hpp.
//
// Each attack is a free function on a Mesh's positions with an options struct; the faces are
// never touched, so the result can be written back into the source document (docs/design.md §11).
// Every attack is deterministic: the random ones take a seed and draw the numbers of vertex v at
// fixed indices of a SplitMix64 stream (wm/random.hpp), and every parallel loop writes
// per-vertex results or uses fixed-block reductions, so the output is bit-identical for any
// thread count and on every IEEE-754 machine (docs/design.md §12).
//
//   noise       x += A·l·U(−1,1) per coordinate, or A·l·N(0,1) (paper §6.3.1, with
//               l = l_med, the mean edge length; or the LIRIS benchmark's mean distance to the
//               centroid, Wang et al., SMI 2010). A is a fraction in both cases.
//   laplacian   x ← x + λ·(L̄(x) − x), Jacobi (every vertex reads the old positions).
//   taubin      a λ step then a μ step per iteration (Taubin, SIGGRAPH 1995; docs/algorithms.md §4.1).
//               L̄ is the uniform umbrella mean: an interior vertex averages all its neighbours; a
//               boundary vertex averages itself and its boundary neighbours (vcglib's policy).
//   quantize    per axis, the bounding box split into 2^R − 1 equal intervals, coordinates
//               snapped to the nearest of the 2^R grid values (benchmark: R = 11…7).
//   rotate      R = Rz·Ry·Rx (first about x, then y, then z, fixed axes), about the origin or the
//               centroid.  scale: x ← c + s·(x − c).  translate: x ← x + t.
//   similarity  x ← s·Q·x + t with Q uniform on SO(3), s uniform in [min_scale, max_scale], each
//               t_k uniform in [−1, 1]·translation·(bounding-box diagonal).
//
// Vertices referenced by no face move with the global transforms and get noise and
// quantization; smoothing leaves them (they have no neighbours) where they are.
// Invalid options throw UsageError (exit 2); a mesh on which an attack is undefined (noise
// relative to the edge length of a mesh without edges) throws InputError naming `file`.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "wm/mesh.hpp"

namespace wm {

// ---- neighbourhoods -------------------------------------------------------------------------

// Unique undirected neighbours of every vertex, sorted by index (CSR), with the number of faces
// on each edge. An edge is a boundary edge when exactly one face uses it; a vertex with at least
// one boundary edge is a boundary vertex.
struct VertexAdjacency {
  std::vector<std::uint32_t> offsets;     // num_vertices + 1
  std::vector<std::uint32_t> neighbours;  // neighbours of v: [offsets[v], offsets[v+1])
  std::vector<std::uint32_t> edge_faces;  // faces on the edge {v, neighbours[k]}, parallel array
  std::size_t num_vertices() const noexcept { return offsets.empty() ? 0 : offsets.size() - 1; }
  bool boundary_edge(std::size_t k) const noexcept { return edge_faces[k] == 1; }
  bool boundary_vertex(std::size_t v) const noexcept;
};
VertexAdjacency vertex_adjacency(const Mesh& mesh);

// l_med of paper §6.3.1: the mean length of the unique undirected edges. 0 for a mesh without faces.
double mean_edge_length(const Mesh& mesh);
double mean_edge_length(const Mesh& mesh, const VertexAdjacency& adjacency);
// Mean distance of all vertices to their centroid (the arithmetic mean of the vertices).
double mean_centroid_distance(const Mesh& mesh);
std::array<double, 3> vertex_centroid(const Mesh& mesh);

// ---- noise ----------------------------------------------------------------------------------

enum class NoiseScale { edge, centroid };  // l = mean edge length | mean centroid distance
enum class NoiseDistribution { uniform, gaussian };

struct NoiseOptions {
  double amplitude = 0.0;  // A ≥ 0, a fraction of l (0.1 = 10 %)
  NoiseScale relative_to = NoiseScale::edge;
  NoiseDistribution distribution = NoiseDistribution::uniform;  // uniform: δ in [−A·l, A·l];
                                                                // gaussian: σ = A·l
  std::uint64_t seed = 0;
};
// Adds the noise to every vertex; returns the scale length l (the absolute amplitude is A·l).
// Coordinate k of vertex v uses stream index 3v+k (uniform) or 2(3v+k) and 2(3v+k)+1 (gaussian)
// of SplitMix64(seed).
double add_noise(Mesh& mesh, const NoiseOptions& options, const std::string& file = "");

// ---- smoothing ------------------------------------------------------------------------------

struct LaplacianOptions {
  double lambda = 0.03;  // benchmark smoothing (Wang et al.): λ = 0.03, 5/10/30/50 iterations
  int iterations = 10;
};
struct TaubinOptions {
  double lambda = 0.6307;  // paper §6.3.2 and Fig. 10
  double mu = -0.6352;
  int iterations = 10;
};
void laplacian_smooth(Mesh& mesh, const LaplacianOptions& options);
void taubin_smooth(Mesh& mesh, const TaubinOptions& options);
// The same with a neighbourhood built once (for benchmarks and repeated calls on one mesh).
void laplacian_smooth(Mesh& mesh, const VertexAdjacency& adjacency, const LaplacianOptions& options);
void taubin_smooth(Mesh& mesh, const VertexAdjacency& adjacency, const TaubinOptions& options);

// ---- quantization ---------------------------------------------------------------------------

struct QuantizeOptions {
  int bits = 10;  // R in [1, 32]: at most 2^R distinct values per axis
};
// Per axis with extent e = max − min > 0: q = floor((x − min)/step + ½) clamped to [0, 2^R − 1],
// x ← min + q·step, step = e / (2^R − 1). An axis of zero extent is left as it is.
void quantize(Mesh& mesh, const QuantizeOptions& options);

// ---- global transforms ----------------------------------------------------------------------

enum class Pivot { origin, centroid };  // centroid = vertex_centroid(mesh), before the transform

struct RotateOptions {
  double x_degrees = 0, y_degrees = 0, z_degrees = 0;
  Pivot about = Pivot::origin;
};
struct ScaleOptions {
  double factor = 1.0;  // finite, non-zero
  Pivot about = Pivot::origin;
};
struct TranslateOptions {
  std::array<double, 3> by{};
};
struct SimilarityOptions {
  std::uint64_t seed = 0;
  double min_scale = 0.5, max_scale = 2.0;  // 0 < min_scale ≤ max_scale
  double translation = 1.0;                 // each component in [−1, 1]·translation·bbox diagonal
};

// x ← M·x + t, M row-major.
struct Affine {
  std::array<double, 9> matrix{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<double, 3> offset{};
};
Affine rotation_matrix(double x_degrees, double y_degrees, double z_degrees);  // Rz·Ry·Rx
void apply_affine(Mesh& mesh, const Affine& transform);

void rotate(Mesh& mesh, const RotateOptions& options);
void scale(Mesh& mesh, const ScaleOptions& options);
void translate(Mesh& mesh, const TranslateOptions& options);
struct SimilarityTransform {
  Affine transform;                            // matrix = s·Q, offset = t
  double scale = 1.0;                          // s
  std::array<double, 4> rotation{0, 0, 0, 1};  // Q as a unit quaternion (x, y, z, w)
};
// Draws s, Q, t from SplitMix64(seed) (indices 0-2: Q, 3: s, 4-6: t) and applies x ← s·Q·x + t.
SimilarityTransform similarity(Mesh& mesh, const SimilarityOptions& options);

// ---- one attack as data (wm-attack, chains, benchmarks) ---------------------------------------

using Attack = std::variant<NoiseOptions, TaubinOptions, LaplacianOptions, QuantizeOptions, RotateOptions, ScaleOptions,
                            TranslateOptions, SimilarityOptions>;

// What was done: the attack's name and its parameters plus derived figures (for --json).
struct AttackReport {
  std::string name;
  std::vector<std::pair<std::string, double>> numbers;          // e.g. {"amplitude", 0.1}, {"scale_length", l}
  std::vector<std::pair<std::string, std::uint64_t>> integers;  // e.g. {"seed", 3}, {"iterations", 10}
  std::vector<std::pair<std::string, std::string>> words;       // e.g. {"relative_to", "edge"}
};

const char* attack_name(const Attack& attack);  // "noise", "taubin", …
// Throws UsageError if an option is out of range. apply_attack calls it first.
void validate_attack(const Attack& attack);
AttackReport apply_attack(Mesh& mesh, const Attack& attack, const std::string& file = "");

}  // namespace wm
