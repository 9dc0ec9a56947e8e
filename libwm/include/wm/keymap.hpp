// wm/keymap.hpp — the watermarking map: key derivation, the sequence D and the cell rule.
//
// Implements paper §4.3.1 (the map W_MAP) and eqs. 8-9 (cell of an application point), with the
// decisions of docs/design.md §5-7. docs/keymap.md is the normative description of "map v1"; the golden
// vectors in tests/test_keymap.cpp pin it. Changing anything below that alters a value d_t or a
// cell index needs a new map version, because a file marked today must be detected by every later
// release.
//
// Map v1, exactly:
//   seed  = BLAKE2b-256( "map v1" || 0x00 || key bytes )      (unkeyed, libsodium crypto_generichash)
//   KS    = ChaCha20 keystream (original DJB variant, libsodium crypto_stream_chacha20: 64-bit nonce,
//           64-bit block counter) under key = seed, nonce = 8 zero bytes
//   u_t   = KS bytes [8t, 8t+8) read as a little-endian uint64, i.e. 64-byte block t/8, byte offset
//           8·(t mod 8)
//   m_t   = u_t >> 11                     (the top 53 bits, 0 ≤ m_t < 2^53)
//   d_t   = (2·m_t + 1 − 2^53) · 2^-53    (exact in double; in (−1, 1), symmetric, mean exactly 0
//                                           over the 2^53 lattice points, variance 1/3 − 2^-106/3)
// d_t depends on the key and t only (not on the map size), and any d_t is computed directly.
//
// A KeyMap holds only the 32-byte seed (wiped on destruction); the key itself is never stored,
// logged or copied by libwm.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace wm {

// The version string that prefixes every key before hashing ("map v1"). Part of the format.
inline constexpr std::string_view kMapContext = "map v1";

// Geometry of the map (paper §4.3.1-4.3.2; docs/design.md §6). Validated by validate(); a map
// size of 0 or a pole band outside [0°, 90°) throws wm::UsageError.
struct MapOptions {
  std::uint32_t n_theta = 360;  // Nθ: azimuth samples over [0°, 360°)
  std::uint32_t n_phi = 180;    // Nφ: elevation samples over [0°, 180°] (endpoints included)
  double pole_band_deg = 20.0;  // Δφ: only Δφ ≤ φ ≤ 180° − Δφ is marked or read (the set W̄^l)
};

// Throws wm::UsageError naming the offending option. Nθ·Nφ must be in [1, 2^31].
void validate(const MapOptions& options);

// Number of cells t = Nθ·Nφ.
inline std::uint64_t map_cells(const MapOptions& o) { return std::uint64_t(o.n_theta) * o.n_phi; }

// "No cell": the point is at the origin, not finite, or outside the pole band.
inline constexpr std::uint32_t kNoCell = 0xFFFFFFFFu;

// Polar angles of a point in degrees: θ = atan2(y, x) in [0°, 360°) (a value that rounds to
// 360° is kept; the cell rule wraps it), φ = acos(z / r) in [0°, 180°], r = hypot(x, y, z).
// Returns false, leaving the output untouched, when r == 0 (x = y = z = 0; hypot does not
// underflow) or a coordinate is not finite: such a point has no direction and is never marked
// or read.
bool polar_angles(const double p[3], double& theta_deg, double& phi_deg);

// Eq. 9 with the docs/design.md §6 index: θ_i = round(θ·(Nθ/360)) mod Nθ,
// φ_i = min(round(φ·((Nφ−1)/180)), Nφ−1), t = φ_i·Nθ + θ_i; round() is half away from zero.
// No pole-band test. Fig. 6: Nθ = 6, Nφ = 4, (110.2°, 73.5°) → 8 (d_9 in 1-based numbering).
// Preconditions: options valid. θ and φ are clamped to [0, 360] and [0, 180]; a non-finite
// angle gives kNoCell.
std::uint32_t cell_of_angles(double theta_deg, double phi_deg, const MapOptions& options);

// The cell of an application point p (normalized coordinates), or kNoCell when p has no
// direction (see polar_angles) or lies outside the pole band Δφ ≤ φ ≤ 180° − Δφ (inclusive).
std::uint32_t cell_of_point(const double p[3], const MapOptions& options);

// The exact 53-bit conversion of one keystream word to [-1, 1] (see the header comment).
double unit_from_word(std::uint64_t u);

// The key-derived sequence D = d_0, d_1, ... of map v1.
class KeyMap {
public:
  static constexpr std::size_t kBlockBytes = 64;     // one ChaCha20 block
  static constexpr std::size_t kValuesPerBlock = 8;  // d_t lives in block t / 8

  // Throws wm::UsageError if the key is empty. Calls sodium_init() once (thread-safe).
  explicit KeyMap(std::string_view key);
  KeyMap(const KeyMap&) = default;
  KeyMap& operator=(const KeyMap&) = default;
  ~KeyMap();

  // d_t, computed directly (one ChaCha20 block).
  double value(std::uint64_t t) const;

  // The raw keystream blocks [first_block, first_block + count): 64·count bytes into out.
  void keystream(std::uint64_t first_block, std::size_t count, unsigned char* out) const;

  // d_t for t in [first, first + count) into out (generates only the blocks needed).
  void values(std::uint64_t first, std::size_t count, double* out) const;

private:
  unsigned char seed_[32];
};

}  // namespace wm
