// wm/watermark.hpp — the whole method on a stream: analysis, marking and blind detection.
//
// Ties together normalize.hpp (paper §4.2), hierarchy.hpp + wavelet.hpp (§4.1), embed.hpp
// (§4.3, eqs. 7-10) and detect.hpp (§5, eqs. 11-19) with the decisions of docs/design.md §4, §5, §8
// and §9 that concern the mesh as a whole:
// - the unit of normalization and hierarchy is the connected component; every component's
//   coefficients feed ONE band (cells shared by components sum into the same S_c);
// - a component with fewer than kMinComponentCoefficients coefficients in the pole band at the
//   level is neither marked nor read (reported);
// - the application point of a coefficient of W^l is the midpoint of its parent edge in
//   normalized coordinates; its normal is the unit normal of M^l there (the area-weighted mean
//   of the normals of the faces of M^l on that edge), used where |w| = 0;
// - the default level is the coarsest with at least kDefaultLevelCoefficients coefficients in
//   the band, else the finest; detection without a level tries every level with P_f divided by
//   their number (Bonferroni).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "wm/detect.hpp"
#include "wm/embed.hpp"
#include "wm/hierarchy.hpp"
#include "wm/wavelet.hpp"
#include "wm/stream.hpp"

namespace wm {

inline constexpr std::size_t kMinComponentCoefficients = 64;
inline constexpr std::size_t kDefaultLevelCoefficients = 10000;

struct AnalyzeOptions {
  int max_levels = 64;   // --levels J
  bool relaxed = false;  // --relaxed (cropped or damaged meshes)
  // Strict first; if not one level exists (some component is not semi-regular), relaxed:
  // the components that do not invert are left out of the hierarchy and pass through
  // unchanged (wm-embed on a file that mixes semi-regular and other primitives).
  bool relaxed_fallback = false;
};

// Recovers the hierarchy of the stream's mesh and computes its lazy wavelet coefficients from
// the stream's positions. Throws InputError (naming the source) when not even one level exists,
// with the reason recovery gave.
void analyze_stream(Stream& stream, const AnalyzeOptions& options = {});

// The positions of the stream rebuilt from its coefficients (synthesis, paper eq. 3), still in
// the stream's frame: synthesized from synthesis_level(stream) over stream.positions, the one
// synthesis path of the library (marking, the stream reader, the last stage of the staged chain),
// so that a staged mark and a one-shot mark give the same bytes. Requires stream.hierarchy.
std::vector<double> synthesize_positions(const Stream& stream);

// The level synthesis starts from: the (first) marked level of a marked stream, 0 otherwise.
// Below it the coefficients are the analysis of the positions, which stay as they are: a
// re-synthesis from level 0 would move them by rounding (v ≠ mid + (v − mid) in floating point).
int synthesis_level(const Stream& stream);

// Level argument of the tools: l ≥ 0 counts from the base, l < 0 from the finest (−1 = J−1).
// Throws UsageError (naming `file` when given) when out of range for a hierarchy of depth J.
int resolve_level(int level, int depth, const std::string& file = "");

// The band of W^level: coefficients, application points and normals, for the components that
// have at least kMinComponentCoefficients coefficients in the pole band. coefficient[i] is the
// index in hierarchy.levels[level].odd of band entry i.
struct LevelBand {
  int level = 0;
  Band band;
  std::vector<std::uint32_t> coefficient;
  std::size_t components_used = 0;
  std::size_t components_skipped = 0;  // with coefficients, but fewer than the minimum in the band
  std::size_t components_outside = 0;  // with faces but no coefficient at this level (not
                                       // semi-regular, or fewer levels than this one)
};
LevelBand make_band(const Stream& stream, int level, const MapOptions& map, bool with_normals);

// docs/design.md §8: the coarsest level whose band has ≥ kDefaultLevelCoefficients, else the finest.
int default_level(const Stream& stream, const MapOptions& map);

// How several marked levels share the strength (docs/embedding.md "Several levels"): γ_l =
// γ·s_l with Σ s_l² = 1, so that the distortions of the levels (independent in sign) add up to
// about that of one level marked at γ.
// - equal: s_l = 1/√L;
// - coarse: s_l ∝ 2^(−l) over the levels marked, more strength where smoothing hurts less.
enum class LevelSplit { equal, coarse };
const char* to_string(LevelSplit split);  // "equal" / "coarse"

// The default budget of MarkOptions::mrms_percent in the documentation and the tools: the LIRIS
// benchmark's geometric constraint, MRMS ≤ 0.02 % of the bounding-box diagonal.
inline constexpr double kDefaultMrmsPercent = 0.02;

struct MarkOptions {
  std::optional<int> level;  // default: default_level
  // Several levels marked at once (each as resolve_level reads it); non-empty: replaces `level`.
  std::vector<int> levels;
  LevelSplit split = LevelSplit::equal;
  // γ chosen so that the MRMS of the marked mesh against the input (compare.hpp, 20,000 seeded
  // samples a direction) is this percentage of the input's bounding-box diagonal, at most:
  // embed.gamma is the first guess, then scaled (displacement is linear in γ but for the
  // clamped moduli), the largest γ tried within the budget is kept. Unset: embed.gamma as given.
  std::optional<double> mrms_percent;
  EmbedOptions embed;
};

struct MarkReport {
  int level = 0;               // the (first) level marked
  double gamma = 0.0;          // γ of the strength budget (one level: its γ)
  std::vector<int> levels;     // every level marked, increasing
  std::vector<double> gammas;  // γ_l of each of them
  double mrms_percent = -1.0;  // MRMS reached (percent of the diagonal); −1 when not measured
  EmbedCounts counts;          // summed over the levels marked
  std::size_t components_marked = 0, components_skipped = 0, components_outside = 0;
  // The mark read back at once (the exact-threshold z of eq. 11): what the default detector
  // shows on an unattacked copy of the marked geometry in double precision — the marked mesh
  // normalized again (the mark moves its pose a little), analysed with the embedder's
  // hierarchy, the default detector's tests (every usable level × the frame variants of the
  // pose), the best z. z_needed is that detector's threshold, τ(P_f / J) with P_f = 1e-8 over
  // its J tests. A file written in single precision is read from rounded positions.
  double z = 0.0, z_needed = 0.0;
};

// Marks the coefficients of the chosen level(s) in place, synthesizes the stream's positions
// from them (so that the stream holds the marked geometry), and records the parameters (never
// the key) in stream.mark (several levels: the first level and its γ). Requires
// stream.hierarchy and stream.pose (InputError otherwise); UsageError for a level out of range,
// a level given twice, or an MRMS budget that is not positive and finite.
MarkReport mark_stream(Stream& stream, std::string_view key, const MarkOptions& options);

// How the levels are tested when no level is given (docs/detection.md "Several levels"):
// - each: one test per level (the paper's statistic per level), P_f shared by Bonferroni;
// - combined: one test of all levels together, Z = Σ_l z_l / σ(Σ_l z_l), whose variance under
//   key randomness is exact (the levels share the map's cells: Σ_c (Σ_l S_lc/(n_l·σ_l))² / 3);
// - both: the tests of `each` and the combined one, P_f shared by Bonferroni over all of them.
// With one level (or --level) every mode is the single test of that level.
enum class LevelTest { each, combined, both };
const char* to_string(LevelTest mode);  // "each" / "combined" / "both"

struct DetectStreamOptions {
  std::optional<int> level;            // default: every level, tested as `levels` says
  DetectOptions detect;                // P_f, threshold mode, feature, map
  LevelTest levels = LevelTest::each;  // measured: the combined test wins only for marks on
                                       // several levels (docs/detection.md)
  bool normalize = true;               // false: the file's own coordinates (paper §6.3.4)
  bool relaxed = true;                 // relaxed hierarchy, so that cropped meshes are read
};

struct Verdict {
  DetectResult result;           // of the reported level (the best z among the per-level tests);
                                 // the combined test when it is the only one (LevelTest::combined)
  int level = -1;                // -1: no level had a usable band (or only the combined test ran)
  DetectResult combined;         // the combined test of the best frame variant (zero if none ran)
  bool has_combined = false;     // a combined test ran
  std::size_t levels_tried = 0;  // tests made: per-level tests × frame variants, plus the
                                 // combined tests (the Bonferroni factor)
  bool detected = false;         // some test has ρ > T at P_f / levels_tried
};

// Everything that does not depend on the key, computed once: normalization, hierarchy,
// coefficients, and one Detector per level. Each key then costs only its map look-ups.
class StreamDetector {
public:
  // `stream` needs only its source and positions (in the source's pose); any pose, hierarchy
  // or coefficients in it are ignored and recomputed as the options say.
  StreamDetector(const Stream& stream, const DetectStreamOptions& options);

  // ---- a hierarchy known in advance (reference detection, docs/reference.md) ----
  // As above, but `hierarchy` is used instead of recovering one: it must be the hierarchy of
  // the stream's connectivity (the resampled mesh of wm/reference.hpp has REF's connectivity
  // by construction, so REF's hierarchy is its own, the one strict recovery would find again).
  // Throws std::invalid_argument when its vertex count is not the stream's, InputError (naming
  // the source) when it has no level.
  StreamDetector(const Stream& stream, const Hierarchy& hierarchy, const DetectStreamOptions& options);
  // ---- end of the known-hierarchy form ----

  Verdict detect(std::string_view key) const;
  // The level of each per-level test (a level appears once per frame variant); empty in
  // LevelTest::combined mode when the combined test replaces them.
  const std::vector<int>& levels() const { return levels_; }
  std::size_t tests() const { return tests_; }
  int depth() const { return depth_; }

private:
  void build_tests(const std::vector<std::vector<LevelBand>>& bands, const DetectStreamOptions& options);
  // The stream's positions and source, in the normalized frame when options.normalize says so.
  static Stream start(const Stream& input, const DetectStreamOptions& options);
  // Everything after the hierarchy: the candidate levels, the frame variants, the tests.
  void prepare(Stream& s, const DetectStreamOptions& options);

  std::vector<int> levels_;
  std::size_t tests_ = 0;
  std::vector<Detector> detectors_;
  std::vector<Detector> combined_;  // one per frame variant with at least two levels
  int depth_ = 0;
};

}  // namespace wm
