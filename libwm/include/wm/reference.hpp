// wm/reference.hpp — detection against the owner's reference file (docs/reference.md).
//
// The blind detector of the paper (§5) needs the suspect's own semi-regular connectivity; any
// simplification or re-tessellation destroys it, and the paper puts such attacks out of scope.
// An owner who keeps the marked (or the original) semi-regular file REF can instead bring the
// suspect back onto REF's connectivity and read it with the same detector:
//
// 1. Alignment (suspect → REF), a similarity x ↦ s·R·x + t found by trimmed ICP with scale
//    (Chetverikov et al. 2002 trimming; each iteration a linearized point-to-plane step with a
//    scale unknown, Chen & Medioni 1992),
//    from the 24 starts that map the suspect's principal axes onto REF's (every signed
//    permutation with det +1, scale from the RMS radii, centroids matched). Each iteration pairs
//    icp_samples stratified area samples of the suspect with their closest points on REF and
//    keeps the `trim` fraction of the shortest pairs (never one longer than kPairRadius × REF's
//    bounding-box diagonal), so that a cropped suspect (all of its
//    points have a partner) and the regions a simplification moved most do not bias the fit.
//    Every start runs kStartIterations iterations on a sixteenth of the samples; the kKeptStarts
//    with the least trimmed RMS run twice as many on a quarter; the best of those is refined on
//    all samples until its RMS changes by less than 1e-4 of itself. The first two stages pair the
//    samples with REF's finest level M^c of at most kStartFaces faces (all of REF when it is that
//    small): M^c lies within its finer details of REF's surface, close enough to rank the starts
//    and bring the best near, and its closest points cost a fraction of REF's; the refinement
//    pairs them with REF itself.
// 2. Resampling, top-down over REF's hierarchy, in REF's coordinates:
//    - a vertex of the base mesh M^0 takes the closest point of the aligned suspect within
//      base_bound × REF's bounding-box diagonal, else keeps REF's position (the base is never
//      marked: marking W^l moves only the odd vertices of M^(l+1) and those they carry);
//    - an odd vertex v of level l, parents a, b (already resampled): the line through their
//      midpoint m along the normal n of REF's M^l at the edge ab (the sum of the unit
//      area-weighted vertex normals of M^l at a and b) is crossed with the suspect's surface;
//      the crossing nearest m within detail_bound × |REF's parent edge| gives v = m + t·n, i.e.
//      the coefficient t·n. Where there is none (a cropped region, a hole), or where a parent
//      found none, v = m: the coefficient is zero, so it carries no mark and adds nothing to
//      ρ nor to σ_ρ (eq. 11, 19).
//    Nothing of this depends on REF's coefficients at the level of the mark: m comes from
//    resampled coarser vertices and n from M^l, which marking W^l does not move (eq. 7-10 move
//    the odd vertices of M^(l+1) only). So the resampled coefficients carry the SUSPECT's mark
//    and none of REF's: a marked REF cannot lend its mark to an unmarked suspect. The two
//    alternatives of ResampleMode do lend it (the closest point keeps the tangential part of
//    REF's displacement; REF's own direction exists only where marking did not clamp |w| to 0,
//    and that set depends on the key): docs/reference.md measures all three.
// 3. The resampled mesh has REF's connectivity, hence REF's hierarchy, and is put in REF's
//    normalized frame: the standard detector (watermark.hpp StreamDetector, without
//    normalization) reads it with its exact threshold, which is conditional on
//    the features and so stays calibrated (false-alarm rates measured in docs/reference.md).
//
// Results are bit-identical for any thread count (parallel loops write disjoint entries; every
// sum runs serially in a fixed order).
#pragma once

#include <array>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "wm/hierarchy.hpp"
#include "wm/mesh.hpp"
#include "wm/wmc.hpp"

namespace wm {

namespace detail {
struct ReferenceData;
}

inline constexpr int kStartIterations = 5;                        // ICP iterations of each of the 24 starts
inline constexpr std::size_t kKeptStarts = 3;                     // starts carried to the second stage
inline constexpr double kPairRadius = 0.1;                        // ICP pairs: at most this × REF's bbox diagonal
inline constexpr std::size_t kStartFaces = std::size_t(1) << 15;  // the starts' level of REF: at most this

// How an odd vertex is placed from the midpoint m of its resampled parents (step 2 above).
enum class ResampleMode {
  normal_line,  // along the normal of REF's M^l at the parent edge (default, key-independent)
  detail_line,  // along REF's own coefficient direction ŵ (the closest point to m where w = 0)
  closest,      // the closest point of the suspect to REF's own vertex
};

struct ReferenceOptions {
  std::size_t icp_samples = 4000;  // suspect area samples per refinement iteration, ≥ 256
  int icp_iterations = 60;         // most refinement iterations, ≥ 1
  double trim = 0.8;               // fraction of the pairs kept each iteration, in (0, 1]
  double base_bound = 0.02;        // base vertices: × REF's bounding-box diagonal, > 0
  double detail_bound = 1.0;       // odd vertices: × their parent edge in REF, > 0
  ResampleMode mode = ResampleMode::normal_line;
  std::uint64_t seed = 0;  // of the area samples
};

// Throws UsageError naming the field when an option is out of range.
void validate(const ReferenceOptions& options);

struct ReferenceAlignment {
  // Suspect → REF: x ↦ scale·R·x + translation, R row-major, a rotation (det +1).
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
  double scale = 1.0;
  std::array<double, 3> translation{0, 0, 0};
  int iterations = 0;      // refinement iterations of the kept start (the starts are not counted)
  std::size_t starts = 0;  // starts tried (24)
  double residual = 0.0;   // RMS distance of the kept pairs at the end, / REF's bbox diagonal
};

struct ReferenceResampling {
  std::size_t vertices = 0;    // REF's vertices that a face uses
  std::size_t resolved = 0;    // of which placed on the suspect's surface
  std::size_t unresolved = 0;  // of which found no surface within the bound
  double share() const noexcept { return vertices ? double(resolved) / double(vertices) : 0.0; }
};

struct ReferenceResult {
  ReferenceAlignment alignment;
  ReferenceResampling resampling;
  std::vector<double> positions;  // 3 per vertex of REF, REF's coordinates (its file's pose)
};

// REF, prepared once for any number of suspects: its hierarchy (strict recovery), coefficients
// and closest-point structure.
class Reference {
public:
  // `reference` needs its source and positions (a pose, if any, is undone first). Throws
  // InputError naming the reference when it has no surface or is not semi-regular (with the
  // reason hierarchy recovery gave), UsageError for bad options.
  explicit Reference(const Stream& reference, const ReferenceOptions& options = {});
  ~Reference();
  Reference(Reference&&) noexcept;
  Reference& operator=(Reference&&) noexcept;

  // Aligns `suspect` (any connectivity) to REF and resamples REF's vertices on it. Throws
  // InputError naming `name` when the suspect has no face of non-zero area.
  ReferenceResult resample(const Mesh& suspect, const std::string& name) const;

  // REF's source document with the resampled positions in REF's normalized frame (REF's own
  // pose, paper §4.2, attached): what StreamDetector reads with DetectStreamOptions::normalize
  // = false. The document is REF's without its file's bytes and external resources (what the
  // detector reads is its name, format and mesh; a 1M-face file need not be copied for each
  // suspect): it is for detection, not for writing. REF's pose is the marker's frame; a pose recomputed on the
  // resampled mesh would move with every region the suspect lacks (a 20 % crop moves the moments enough to shift the
  // map cells). Its source name is `name` (the suspect's, for messages).
  Stream resampled_stream(const ReferenceResult& result, const std::string& name) const;

  const Hierarchy& hierarchy() const;
  const std::string& name() const;

private:
  std::unique_ptr<detail::ReferenceData> data_;
};

}  // namespace wm
