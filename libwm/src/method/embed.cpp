// Embedding rule, paper eqs. 7 and 10 (with max), docs/design.md §8. See wm/embed.hpp.
#include "wm/embed.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "core/parallel.hpp"
#include "wm/error.hpp"

namespace wm {

namespace {

struct Tally {
  std::size_t marked = 0, skipped = 0, along_normal = 0, clamped = 0, no_normal = 0;
  Tally& operator+=(const Tally& o) {
    marked += o.marked;
    skipped += o.skipped;
    along_normal += o.along_normal;
    clamped += o.clamped;
    no_normal += o.no_normal;
    return *this;
  }
};

void check_band(const Band& band) {
  if (band.w.size() % 3 != 0) throw std::invalid_argument("embed: band.w does not hold 3 doubles per coefficient");
  if (band.points.size() != band.w.size()) throw std::invalid_argument("embed: band.points and band.w differ in size");
  if (band.normals.size() != band.w.size())
    throw std::invalid_argument("embed: band.normals and band.w differ in size");
}

}  // namespace

void validate(const EmbedOptions& o) {
  if (!(o.gamma >= 0.0) || !std::isfinite(o.gamma))
    throw UsageError("gamma: must be finite and >= 0 (got " + std::to_string(o.gamma) + ")");
  validate(o.map);
}

EmbedCounts embed(Band& band, std::string_view key, const EmbedOptions& options) {
  validate(options);  // before the key is hashed: options first (docs/style.md practice 5)
  return embed(band, KeyMap(key), options);
}

EmbedCounts embed(Band& band, const KeyMap& map, const EmbedOptions& options) {
  validate(options);
  check_band(band);
  const double gamma = options.gamma;
  double* w = band.w.data();
  const double* pts = band.points.data();
  const double* nrm = band.normals.data();

  const Tally t = detail::parallel_sum<Tally>(band.size(), [&](std::size_t i) {
    Tally r;
    const std::uint32_t c = cell_of_point(pts + 3 * i, options.map);
    if (c == kNoCell) {
      r.skipped = 1;
      return r;
    }
    double* wi = w + 3 * i;
    const double m = std::sqrt(wi[0] * wi[0] + wi[1] * wi[1] + wi[2] * wi[2]);
    const double target = m + gamma * map.value(c);
    const double m_new = target > 0.0 ? target : 0.0;  // eq. 10 with max: no negative modulus
    if (m > 0.0) {
      const double s = m_new / m;  // same direction, new length
      wi[0] *= s;
      wi[1] *= s;
      wi[2] *= s;
    } else {
      const double* ni = nrm + 3 * i;
      const double len = std::sqrt(ni[0] * ni[0] + ni[1] * ni[1] + ni[2] * ni[2]);
      if (!(len > 0.0) || !std::isfinite(len)) {  // no direction to move along
        r.skipped = 1;
        r.no_normal = 1;
        return r;
      }
      const double s = m_new / len;
      wi[0] = ni[0] * s;
      wi[1] = ni[1] * s;
      wi[2] = ni[2] * s;
      r.along_normal = 1;
    }
    r.marked = 1;
    if (target < 0.0) r.clamped = 1;
    return r;
  });

  EmbedCounts out;
  out.marked = t.marked;
  out.skipped = t.skipped;
  out.along_normal = t.along_normal;
  out.clamped = t.clamped;
  out.no_normal = t.no_normal;
  return out;
}

}  // namespace wm
