// Watermarking map v1 (paper §4.3.1, eqs. 8-9; docs/design.md §5-7). See wm/keymap.hpp and
// docs/keymap.md; tests/test_keymap.cpp pins the values.
#include "wm/keymap.hpp"

#include <sodium.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "wm/error.hpp"

namespace wm {

namespace {

constexpr double kDegPerRad = 57.295779513082320876798154814105;  // 180/π

// sodium_init() is itself thread-safe; the static makes it run once and checks its result.
void ensure_sodium() {
  static const int status = sodium_init();
  if (status < 0) throw std::runtime_error("libsodium could not be initialised");
}

const unsigned char kZeroNonce[crypto_stream_chacha20_NONCEBYTES] = {};

std::uint64_t load_le64(const unsigned char* b) {
  std::uint64_t u = 0;
  for (int i = 7; i >= 0; --i) u = (u << 8) | b[i];
  return u;
}

}  // namespace

void validate(const MapOptions& o) {
  if (o.n_theta == 0) throw UsageError("map size: N_theta must be at least 1 (got 0)");
  if (o.n_phi == 0) throw UsageError("map size: N_phi must be at least 1 (got 0)");
  if (map_cells(o) > (std::uint64_t(1) << 31))
    throw UsageError("map size: " + std::to_string(o.n_theta) + "x" + std::to_string(o.n_phi) +
                     " has more than 2^31 cells");
  if (!(o.pole_band_deg >= 0.0 && o.pole_band_deg < 90.0))
    throw UsageError("pole band: must be in [0, 90) degrees (got " + std::to_string(o.pole_band_deg) + ")");
}

bool polar_angles(const double p[3], double& theta_deg, double& phi_deg) {
  const double x = p[0], y = p[1], z = p[2];
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) return false;
  // hypot: no underflow, so r == 0 exactly when x = y = z = 0 (the origin has no direction).
  const double r = std::hypot(x, y, z);
  if (!(r > 0.0) || !std::isfinite(r)) return false;
  double theta = std::atan2(y, x) * kDegPerRad;
  if (theta < 0.0) theta += 360.0;
  theta_deg = theta;
  phi_deg = std::acos(std::clamp(z / r, -1.0, 1.0)) * kDegPerRad;
  return true;
}

std::uint32_t cell_of_angles(double theta_deg, double phi_deg, const MapOptions& o) {
  // Eq. 9 as the paper writes it: θ·(m/360), φ·((n−1)/180). For the default map the θ factor is
  // exactly 1, so θ_i = round(θ).
  if (!std::isfinite(theta_deg) || !std::isfinite(phi_deg)) return kNoCell;
  theta_deg = std::clamp(theta_deg, 0.0, 360.0);
  phi_deg = std::clamp(phi_deg, 0.0, 180.0);
  const double ti = std::round(theta_deg * (double(o.n_theta) / 360.0));
  const double pi = std::round(phi_deg * (double(o.n_phi - 1) / 180.0));
  std::int64_t th = static_cast<std::int64_t>(ti) % std::int64_t(o.n_theta);
  if (th < 0) th += o.n_theta;
  const std::int64_t ph = std::clamp<std::int64_t>(static_cast<std::int64_t>(pi), 0, std::int64_t(o.n_phi) - 1);
  return static_cast<std::uint32_t>(ph * std::int64_t(o.n_theta) + th);
}

std::uint32_t cell_of_point(const double p[3], const MapOptions& o) {
  double theta = 0.0, phi = 0.0;
  if (!polar_angles(p, theta, phi)) return kNoCell;
  if (phi < o.pole_band_deg || phi > 180.0 - o.pole_band_deg) return kNoCell;
  return cell_of_angles(theta, phi, o);
}

double unit_from_word(std::uint64_t u) {
  const std::uint64_t m = u >> 11;                                           // 53 bits
  const std::int64_t k = std::int64_t(2 * m + 1) - (std::int64_t(1) << 53);  // odd, |k| < 2^53
  return double(k) * 0x1p-53;                                                // exact
}

KeyMap::KeyMap(std::string_view key) {
  ensure_sodium();
  if (key.empty()) throw UsageError("key: the key is empty");
  crypto_generichash_state st;
  crypto_generichash_init(&st, nullptr, 0, sizeof seed_);
  const unsigned char sep = 0;
  crypto_generichash_update(&st, reinterpret_cast<const unsigned char*>(kMapContext.data()), kMapContext.size());
  crypto_generichash_update(&st, &sep, 1);
  crypto_generichash_update(&st, reinterpret_cast<const unsigned char*>(key.data()), key.size());
  crypto_generichash_final(&st, seed_, sizeof seed_);
  sodium_memzero(&st, sizeof st);
}

KeyMap::~KeyMap() { sodium_memzero(seed_, sizeof seed_); }

void KeyMap::keystream(std::uint64_t first_block, std::size_t count, unsigned char* out) const {
  // crypto_stream_chacha20_xor_ic XORs the keystream from block `ic` into a message; a zero
  // message yields the keystream itself. Work in slices so that the zero buffer stays small.
  static const std::vector<unsigned char> zeros(256 * kBlockBytes, 0);
  const std::size_t slice = zeros.size() / kBlockBytes;
  while (count > 0) {
    const std::size_t c = std::min(count, slice);
    crypto_stream_chacha20_xor_ic(out, zeros.data(), static_cast<unsigned long long>(c * kBlockBytes), kZeroNonce,
                                  first_block, seed_);
    out += c * kBlockBytes;
    first_block += c;
    count -= c;
  }
}

double KeyMap::value(std::uint64_t t) const {
  unsigned char block[kBlockBytes];
  keystream(t / kValuesPerBlock, 1, block);
  const double d = unit_from_word(load_le64(block + 8 * (t % kValuesPerBlock)));
  sodium_memzero(block, sizeof block);
  return d;
}

void KeyMap::values(std::uint64_t first, std::size_t count, double* out) const {
  if (count == 0) return;
  const std::uint64_t b0 = first / kValuesPerBlock;
  const std::uint64_t b1 = (first + count - 1) / kValuesPerBlock;
  std::vector<unsigned char> ks(static_cast<std::size_t>(b1 - b0 + 1) * kBlockBytes);
  keystream(b0, ks.size() / kBlockBytes, ks.data());
  const std::size_t skip = static_cast<std::size_t>(first - b0 * kValuesPerBlock);
  for (std::size_t i = 0; i < count; ++i) out[i] = unit_from_word(load_le64(ks.data() + 8 * (skip + i)));
  sodium_memzero(ks.data(), ks.size());
}

}  // namespace wm
