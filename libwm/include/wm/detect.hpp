// wm/detect.hpp — blind correlation detector, Neyman–Pearson threshold, many-key scans.
//
// Paper §5 (eqs. 11-19), docs/design.md §9, docs/algorithms.md §6. Over the coefficients of the band whose
// application point lies in the pole band (n of them, cell c(i) = cell_of_point(p_i)):
//     ρ   = (1/n) Σ_i f_i · d_c(i)                  (eq. 11; f_i the feature, see Feature)
//         = (1/n) Σ_c S_c · d_c,  S_c = Σ_{i in cell c} f_i
//     σ_ρ² = (1/3) Σ_c S_c² / n²                     (exact under key randomness, shared cells;
//                                                     holds for any key-independent feature)
//         or (1/3) Σ_i f_i² / n²                     (the paper's eq. 19, ThresholdMode::paper)
//     T   = √2 · σ_ρ · erfc⁻¹(2·P_f)                 (eq. 18-19),  z = ρ / σ_ρ,
//     decision: ρ > T.
// With n == 0 or σ_ρ == 0 (nothing to correlate) the result is ρ = T = z = 0, not detected.
//
// Detector is built once from a band (features, cells, S_c) so that each further key costs one
// key derivation plus the ChaCha20 blocks of the distinct cells used; detect(band, key) is the
// one-off form. All sums run in a fixed order: results are bit-identical for any thread count.
// docs/detection.md has the details and the calibration figures.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "wm/embed.hpp"
#include "wm/keymap.hpp"

namespace wm {

// The per-coefficient feature f_i correlated with the map (docs/detection.md).
// - modulus: f_i = |w_i|, the paper's eq. 11.
// - residual: f_i = |w_i| − mean_{j in N(i)} |w_j|, N(i) the application points of the band
//   (Euclidean, normalized frame) whose map cell differs from c(i) and whose distance is at most
//   d_k + δ, d_k the distance of the k-th nearest of them (k = kResidualNeighbours) and
//   δ = 1e-9 × the points' largest extent: points tied at the k-th distance (a regular grid) are
//   all taken, so N(i) is the same under a similarity or a reorder, which change only the last
//   bits of the distances. The host's smooth modulus field cancels while the mark γ·d_c(i) stays
//   whole (no neighbour shares its map value). N(i) depends on the mesh and the map geometry
//   only, never on the key, so the exact variance below holds unchanged.
// The embedder is the same for both: a mark made for one is read by the other.
enum class Feature { modulus, residual };
const char* to_string(Feature feature);  // "modulus" / "residual"

// Neighbours of the residual feature.
inline constexpr std::size_t kResidualNeighbours = 8;

enum class ThresholdMode {
  exact,  // σ_ρ from the cell sums S_c (default; docs/design.md §9)
  paper,  // σ_ρ from eq. 19, which ignores shared cells and so over-alarms (paper Table 2)
};
const char* to_string(ThresholdMode mode);  // "exact" / "paper"

struct DetectOptions {
  double p_false = 1e-8;  // target false-alarm probability, in (0, 0.5)
  ThresholdMode threshold = ThresholdMode::exact;
  Feature feature = Feature::residual;  // f_i of eq. 11
  MapOptions map;                       // must equal the embedder's map options
};

// Throws wm::UsageError naming the option (P_f outside (0, 0.5) or not finite, bad map options).
void validate(const DetectOptions& options);

struct DetectResult {
  double rho = 0.0;        // ρ, eq. 11
  double threshold = 0.0;  // T
  double z = 0.0;          // ρ / σ_ρ
  double sigma = 0.0;      // σ_ρ of the threshold mode
  std::size_t n = 0;       // coefficients in the pole band (|W̄^l|)
  std::size_t cells = 0;   // distinct map cells they occupy
  double p_false = 0.0;    // the P_f the threshold was computed for
  ThresholdMode threshold_mode = ThresholdMode::exact;
  bool detected = false;  // ρ > T
};

// The paper's feature |w_i| (eq. 11) for every coefficient of the band (in or out of the pole
// band). Throws std::invalid_argument unless band.w holds 3 doubles per coefficient.
std::vector<double> features(const Band& band);

// The map cell of every application point of the band (cell_of_point; kNoCell outside the pole
// band). Throws std::invalid_argument unless band.points holds 3 doubles per coefficient.
std::vector<std::uint32_t> band_cells(const Band& band, const MapOptions& map);

// The residual of Feature::residual from moduli (one per coefficient), points (3 per
// coefficient) and cells (band_cells): entries with kNoCell are computed too (they serve as
// neighbours, and the detector ignores their own value). Fewer than k candidates in other cells:
// the mean over those there are; none: the modulus itself. The mean is summed in increasing
// order of modulus. Exact search on a uniform grid; the result does not depend on the thread
// count or on the order of the coefficients.
// Throws std::invalid_argument if the sizes do not match or k == 0.
std::vector<double> residual_features(const std::vector<double>& moduli, const std::vector<double>& points,
                                      const std::vector<std::uint32_t>& cells, std::size_t k = kResidualNeighbours);

// The feature `feature` of every coefficient of the band: features(band) or its residual.
std::vector<double> features(const Band& band, Feature feature, const MapOptions& map);

// The same from the band's cells (band_cells(band, map)) when the caller has them already.
// Throws std::invalid_argument if cells does not hold one entry per coefficient.
std::vector<double> features(const Band& band, Feature feature, const std::vector<std::uint32_t>& cells);

// erfc⁻¹ (boost::math::erfc_inv), z in (0, 2); throws std::domain_error/std::overflow_error
// outside.
double erfc_inv(double z);

// τ = √2·erfc⁻¹(2·P_f) = Φ⁻¹(1 − P_f), the z-threshold. Throws wm::UsageError unless
// 0 < P_f < 0.5.
double z_threshold(double p_false);

// Bonferroni: the P_f for each of `tests` tests (levels tried × candidate labelings) so that
// the global false-alarm rate stays ≤ p_false. Throws wm::UsageError for a bad P_f or tests == 0.
double bonferroni(double p_false, std::size_t tests);

class Detector {
public:
  // Band: w and points are used (normals ignored, may be empty); the feature is options.feature.
  // Throws wm::UsageError for bad options, std::invalid_argument if w and points do not both
  // hold 3 doubles per coefficient.
  explicit Detector(const Band& band, const DetectOptions& options = {});

  // From per-coefficient features and cells (cell_of_point, kNoCell = not in the band); the
  // two vectors have one entry per coefficient. Cells must be < map_cells(options.map). The
  // features are used as given (options.feature is not applied): this is also how a combined
  // statistic over several bands is built (features scaled per band, cells of one map).
  Detector(const std::vector<double>& features, const std::vector<std::uint32_t>& cells,
           const DetectOptions& options = {});

  // Throws wm::UsageError for an empty key.
  DetectResult detect(std::string_view key) const;
  DetectResult detect(const KeyMap& map) const;

  std::size_t n() const { return n_; }
  std::size_t cells() const { return cell_.size(); }
  double sigma() const { return sigma_; }          // σ_ρ of the threshold mode
  double threshold() const { return threshold_; }  // T
  const DetectOptions& options() const { return options_; }

private:
  struct Chunk {  // consecutive ChaCha20 blocks generated in one call, and the cells they serve
    std::uint64_t first_block;
    std::uint32_t blocks;
    std::uint32_t begin, end;  // range in cell_ / sum_
  };
  void build(const std::vector<double>& f, const std::vector<std::uint32_t>& c);

  DetectOptions options_;
  std::size_t n_ = 0;
  std::vector<std::uint32_t> cell_;  // distinct cells, increasing
  std::vector<double> sum_;          // S_c for each entry of cell_
  std::vector<Chunk> chunks_;
  double sigma_ = 0.0, threshold_ = 0.0;
};

// One-off detection of one key on one band.
DetectResult detect(const Band& band, std::string_view key, const DetectOptions& options = {});

// Many-key scans (paper §6.2 false-alarm experiment; docs/cli.md --keys / --random-keys).
struct ScanResult {
  std::size_t keys = 0;            // keys tested
  std::size_t over_threshold = 0;  // keys with ρ > T
  double rate = 0.0;               // over_threshold / keys (0 if no key)
  std::vector<double> z;           // z of each key, in the order tested
};

// The i-th random key of a scan with this seed: the decimal text "random:SEED:I", e.g.
// random_key(7, 0) == "random:7:0". Documented so that a scan can be repeated elsewhere.
std::string random_key(std::uint64_t seed, std::uint64_t i);

ScanResult scan_random_keys(const Detector& detector, std::uint64_t seed, std::size_t count);
ScanResult scan_keys(const Detector& detector, const std::vector<std::string>& keys);

}  // namespace wm
