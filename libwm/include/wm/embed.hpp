// wm/embed.hpp — the embedding rule on a band of wavelet coefficients.
//
// Paper §4.3.2, eqs. 7 and 10 with max() where the paper misprints min() (docs/algorithms.md §6.2),
// docs/design.md §8. For each coefficient w_i whose application point p_i lies in the pole band
// (cell_of_point(p_i) != kNoCell):
//     |w_i*| = max(0, |w_i| + γ·d_c(p_i)),  direction of w_i unchanged;
// a coefficient with |w_i| == 0 has no direction, so it is displaced along the unit normal n_i of
// M^l at p_i: w_i* = max(0, γ·d_c)·n_i. Coefficients outside the pole band, or whose point is the
// origin (or not finite), are left untouched and counted as skipped. γ is in normalized
// (unit-cube) units. docs/embedding.md has the details.
//
// The band is built by the caller from the hierarchy: for coefficient i, its vector w_i, its
// application point p_i (the midpoint of its parent edge at level l, normalized coordinates,
// docs/design.md §5) and n_i, all as flat arrays of 3 doubles per coefficient. The result is
// bit-identical for any thread count (each coefficient is independent).
#pragma once

#include <cstddef>
#include <string_view>
#include <vector>

#include "wm/keymap.hpp"

namespace wm {

// One level's coefficients in the pole-band sense of the paper (W^l with their geometry).
struct Band {
  std::vector<double> w;        // 3 per coefficient; embed() modifies it in place
  std::vector<double> points;   // 3 per coefficient: application point, normalized coordinates
  std::vector<double> normals;  // 3 per coefficient: unit normal of M^l at the point (embed only;
                                // detection ignores it and accepts it empty)
  std::size_t size() const { return w.size() / 3; }
};

struct EmbedOptions {
  double gamma = 0.0004;  // γ of eq. 7, normalized units; must be finite and ≥ 0
  MapOptions map;         // map size and pole band
};

struct EmbedCounts {
  std::size_t marked = 0;        // coefficients in the pole band, modulated
  std::size_t skipped = 0;       // outside the pole band, at the origin, or no usable normal
  std::size_t along_normal = 0;  // of the marked: |w| was 0, displaced along the normal
  std::size_t clamped = 0;       // of the marked: |w| + γ·d < 0, set to the zero vector
  std::size_t no_normal = 0;     // of the skipped: |w| was 0 and the normal was zero/not finite
};

// Throws wm::UsageError naming the option (γ < 0 or not finite, bad map options).
void validate(const EmbedOptions& options);

// Embeds the map of `key` (or of an already derived KeyMap) into band.w.
// Throws wm::UsageError for bad options or an empty key, std::invalid_argument if the arrays
// of the band do not have 3 doubles per coefficient each.
EmbedCounts embed(Band& band, std::string_view key, const EmbedOptions& options = {});
EmbedCounts embed(Band& band, const KeyMap& map, const EmbedOptions& options = {});

}  // namespace wm
