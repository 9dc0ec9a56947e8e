// Correlation detector and Neyman–Pearson threshold, paper §5 (eqs. 11-19), docs/design.md §9,
// docs/algorithms.md §6. See wm/detect.hpp.
#include "wm/detect.hpp"

#include <sodium.h>

#include <algorithm>
#include <boost/math/special_functions/erf.hpp>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <utility>

#include "core/parallel.hpp"
#include "wm/error.hpp"

namespace wm {

namespace {

// Chunking of the keystream: at most kMaxChunkBlocks blocks (16 KiB) per ChaCha20 call, and a
// gap of up to kMaxGap unused blocks is generated rather than starting a new call.
constexpr std::uint64_t kMaxChunkBlocks = 256;
constexpr std::uint64_t kMaxGap = 2;

std::uint64_t load_le64(const unsigned char* b) {
  std::uint64_t u = 0;
  for (int i = 7; i >= 0; --i) u = (u << 8) | b[i];
  return u;
}

std::string pf_text(double p) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", p);
  return buf;
}

}  // namespace

const char* to_string(ThresholdMode mode) { return mode == ThresholdMode::paper ? "paper" : "exact"; }

const char* to_string(Feature feature) { return feature == Feature::modulus ? "modulus" : "residual"; }

void validate(const DetectOptions& o) {
  if (!(o.p_false > 0.0 && o.p_false < 0.5))
    throw UsageError("pf: the false-alarm probability must be in (0, 0.5) (got " + pf_text(o.p_false) + ")");
  if (o.threshold != ThresholdMode::exact && o.threshold != ThresholdMode::paper)
    throw UsageError("threshold: unknown threshold mode");
  if (o.feature != Feature::modulus && o.feature != Feature::residual) throw UsageError("feature: unknown feature");
  validate(o.map);
}

std::vector<double> features(const Band& band) {
  if (band.w.size() % 3 != 0) throw std::invalid_argument("detect: band.w does not hold 3 doubles per coefficient");
  std::vector<double> f(band.size());
  const double* w = band.w.data();
  detail::parallel_for(f.size(), [&](std::size_t i) {
    const double* wi = w + 3 * i;
    f[i] = std::sqrt(wi[0] * wi[0] + wi[1] * wi[1] + wi[2] * wi[2]);  // |w_i|, eq. 11
  });
  return f;
}

std::vector<std::uint32_t> band_cells(const Band& band, const MapOptions& map) {
  if (band.points.size() % 3 != 0)
    throw std::invalid_argument("detect: band.points does not hold 3 doubles per coefficient");
  std::vector<std::uint32_t> c(band.points.size() / 3);
  const double* pts = band.points.data();
  detail::parallel_for(c.size(), [&](std::size_t i) { c[i] = cell_of_point(pts + 3 * i, map); });
  return c;
}

std::vector<double> features(const Band& band, Feature feature, const MapOptions& map) {
  if (feature == Feature::modulus) return features(band);
  return features(band, feature, band_cells(band, map));
}

std::vector<double> features(const Band& band, Feature feature, const std::vector<std::uint32_t>& cells) {
  std::vector<double> f = features(band);
  if (feature == Feature::modulus) return f;
  if (band.points.size() != band.w.size()) throw std::invalid_argument("detect: band.points and band.w differ in size");
  if (cells.size() != f.size()) throw std::invalid_argument("detect: cells do not hold one entry per coefficient");
  return residual_features(f, band.points, cells);
}

double erfc_inv(double z) { return boost::math::erfc_inv(z); }

double z_threshold(double p_false) {
  if (!(p_false > 0.0 && p_false < 0.5))
    throw UsageError("pf: the false-alarm probability must be in (0, 0.5) (got " + pf_text(p_false) + ")");
  return std::sqrt(2.0) * erfc_inv(2.0 * p_false);
}

double bonferroni(double p_false, std::size_t tests) {
  if (!(p_false > 0.0 && p_false < 0.5))
    throw UsageError("pf: the false-alarm probability must be in (0, 0.5) (got " + pf_text(p_false) + ")");
  if (tests == 0) throw UsageError("bonferroni: the number of tests must be at least 1");
  return p_false / double(tests);
}

Detector::Detector(const Band& band, const DetectOptions& options) : options_(options) {
  validate(options_);
  if (band.points.size() != band.w.size()) throw std::invalid_argument("detect: band.points and band.w differ in size");
  const std::vector<std::uint32_t> c = band_cells(band, options_.map);
  build(features(band, options_.feature, c), c);
}

Detector::Detector(const std::vector<double>& f, const std::vector<std::uint32_t>& c, const DetectOptions& options)
    : options_(options) {
  validate(options_);
  if (f.size() != c.size()) throw std::invalid_argument("detect: features and cells differ in size");
  const std::uint64_t t = map_cells(options_.map);
  for (std::uint32_t ci : c)
    if (ci != kNoCell && ci >= t) throw std::invalid_argument("detect: a cell index is outside the map");
  build(f, c);
}

void Detector::build(const std::vector<double>& f, const std::vector<std::uint32_t>& c) {
  // Coefficients of the pole band sorted by (cell, index): S_c is then summed in index order,
  // a fixed order whatever the thread count.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> order;
  order.reserve(f.size());
  if (f.size() >= kNoCell) throw std::invalid_argument("detect: too many coefficients in one band");
  for (std::size_t i = 0; i < f.size(); ++i)
    if (c[i] != kNoCell) order.emplace_back(c[i], static_cast<std::uint32_t>(i));
  std::sort(order.begin(), order.end());
  n_ = order.size();

  double sum_f2 = 0.0;  // Σ f_i² (eq. 19), in (cell, index) order
  for (std::size_t k = 0; k < order.size();) {
    const std::uint32_t cell = order[k].first;
    double s = 0.0;
    for (; k < order.size() && order[k].first == cell; ++k) {
      const double fi = f[order[k].second];
      s += fi;
      sum_f2 += fi * fi;
    }
    cell_.push_back(cell);
    sum_.push_back(s);
  }
  double sum_s2 = 0.0;  // Σ S_c²
  for (double s : sum_) sum_s2 += s * s;

  // Chunks of consecutive keystream blocks covering the cells used.
  for (std::size_t k = 0; k < cell_.size(); ++k) {
    const std::uint64_t b = cell_[k] / KeyMap::kValuesPerBlock;
    if (!chunks_.empty()) {
      Chunk& last = chunks_.back();
      const std::uint64_t last_block = last.first_block + last.blocks - 1;
      if (b == last_block) {
        last.end = static_cast<std::uint32_t>(k + 1);
        continue;
      }
      if (b <= last_block + 1 + kMaxGap && b - last.first_block < kMaxChunkBlocks) {
        last.blocks = static_cast<std::uint32_t>(b - last.first_block + 1);
        last.end = static_cast<std::uint32_t>(k + 1);
        continue;
      }
    }
    chunks_.push_back(Chunk{b, 1, static_cast<std::uint32_t>(k), static_cast<std::uint32_t>(k + 1)});
  }

  if (n_ > 0) {
    const double nn = double(n_);
    const double s2 = options_.threshold == ThresholdMode::paper ? sum_f2 : sum_s2;
    sigma_ = std::sqrt(s2 / 3.0) / nn;  // σ_d² = 1/3 for d uniform in [-1, 1]
  }
  threshold_ = sigma_ * z_threshold(options_.p_false);
}

DetectResult Detector::detect(std::string_view key) const { return detect(KeyMap(key)); }

DetectResult Detector::detect(const KeyMap& map) const {
  // Σ_c S_c·d_c: each chunk sums its cells in increasing order, and parallel_sum adds the chunk
  // sums in chunk order, so the value does not depend on the thread count.
  const double total = detail::parallel_sum<double>(chunks_.size(), [&](std::size_t j) {
    const Chunk& ch = chunks_[j];
    unsigned char ks[kMaxChunkBlocks * KeyMap::kBlockBytes];
    map.keystream(ch.first_block, ch.blocks, ks);
    const std::uint64_t base = ch.first_block * KeyMap::kValuesPerBlock;
    double acc = 0.0;
    for (std::uint32_t k = ch.begin; k < ch.end; ++k)
      acc += sum_[k] * unit_from_word(load_le64(ks + 8 * (cell_[k] - base)));
    sodium_memzero(ks, std::size_t(ch.blocks) * KeyMap::kBlockBytes);
    return acc;
  });

  DetectResult r;
  r.n = n_;
  r.cells = cell_.size();
  r.p_false = options_.p_false;
  r.threshold_mode = options_.threshold;
  r.sigma = sigma_;
  r.threshold = threshold_;
  if (n_ > 0 && sigma_ > 0.0) {
    r.rho = total / double(n_);
    r.z = r.rho / sigma_;
    r.detected = r.rho > threshold_;
  }
  return r;
}

DetectResult detect(const Band& band, std::string_view key, const DetectOptions& options) {
  return Detector(band, options).detect(key);
}

std::string random_key(std::uint64_t seed, std::uint64_t i) {
  return "random:" + std::to_string(seed) + ":" + std::to_string(i);
}

namespace {

template <class KeyOf>
ScanResult scan(const Detector& det, std::size_t count, KeyOf&& key_of) {
  ScanResult s;
  s.keys = count;
  s.z.assign(count, 0.0);
  std::vector<unsigned char> over(count, 0);
  detail::parallel_for(
      count,
      [&](std::size_t i) {
        const DetectResult r = det.detect(KeyMap(key_of(i)));
        s.z[i] = r.z;
        over[i] = r.detected ? 1 : 0;
      },
      1);
  for (unsigned char o : over) s.over_threshold += o;
  s.rate = count ? double(s.over_threshold) / double(count) : 0.0;
  return s;
}

}  // namespace

ScanResult scan_random_keys(const Detector& detector, std::uint64_t seed, std::size_t count) {
  return scan(detector, count, [&](std::size_t i) { return random_key(seed, i); });
}

ScanResult scan_keys(const Detector& detector, const std::vector<std::string>& keys) {
  return scan(detector, keys.size(), [&](std::size_t i) -> std::string_view { return keys[i]; });
}

}  // namespace wm
