// wm/random.hpp — seeded random numbers and elementary functions that give the same bits on every
// machine (docs/design.md §12: "byte-identical output whatever the thread count"; §7: "no std::
// distribution anywhere").
//
// Generator: SplitMix64 (Steele, Lea, Flood, "Fast splittable pseudorandom number generators",
// OOPSLA 2014; the constants of Vigna's public-domain splitmix64.c). Its n-th output is a pure
// function of (seed, n): output(n) = mix(seed + (n+1)·0x9E3779B97F4A7C15), so a parallel loop
// draws the numbers of element i at fixed indices and the result cannot depend on scheduling.
// SplitMix64 is the sequential view of the same stream.
//
// Conversions use only exact operations (shifts, integer-to-double of < 2^53, multiplication
// by a power of two), so they are identical everywhere:
//   unit(b)       = (b >> 11)·2^-53                     ∈ [0, 1), 2^53 equally likely values
//   unit_open0(b) = ((b >> 11) + 1)·2^-53               ∈ (0, 1]
//   symmetric(b)  = (2·(b >> 12) + 1 − 2^52)·2^-52      ∈ [−1+2^-52, 1−2^-52], symmetric about 0
//   gaussian(b1, b2) = √(−2·ln u1)·cos(2π·u2)  (Box–Muller, cosine branch; Box & Muller, Ann.
//                      Math. Stat. 29, 1958), u1 = unit_open0(b1), u2 = unit(b2).
//
// ln and cos are computed here (portable_log, portable_sincos_turns) from + − × ÷ and frexp
// alone, in a fixed order, instead of by the C library, whose results differ in the last bit
// between implementations. They are accurate to a few ulp, which is all a random variate or a
// rotation matrix needs; their point is that they are the same on every IEEE-754 binary64
// machine (round to nearest, no fused multiply-add contraction: GCC's ISO mode, which CMake
// selects, does not contract; the sources ask clang not to).
#pragma once

#include <cstdint>

namespace wm {

inline constexpr std::uint64_t kSplitMixGamma = 0x9E3779B97F4A7C15ull;

// The SplitMix64 output function (a bijection of 64-bit words).
constexpr std::uint64_t splitmix64_mix(std::uint64_t z) noexcept {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// The value the (index+1)-th call of SplitMix64(seed).next() returns: random access into the
// stream, for parallel loops.
constexpr std::uint64_t random_bits(std::uint64_t seed, std::uint64_t index) noexcept {
  return splitmix64_mix(seed + (index + 1) * kSplitMixGamma);
}

class SplitMix64 {
public:
  explicit SplitMix64(std::uint64_t seed) noexcept : state_(seed) {}
  std::uint64_t next() noexcept {
    state_ += kSplitMixGamma;
    return splitmix64_mix(state_);
  }
  double uniform() noexcept;    // unit(next())
  double symmetric() noexcept;  // symmetric(next())
  double gaussian() noexcept;   // gaussian(next(), next()): two draws per variate

private:
  std::uint64_t state_;
};

double unit_from_bits(std::uint64_t bits) noexcept;                      // [0, 1)
double unit_open0_from_bits(std::uint64_t bits) noexcept;                // (0, 1]
double symmetric_from_bits(std::uint64_t bits) noexcept;                 // [−1+2^-52, 1−2^-52]
double gaussian_from_bits(std::uint64_t b1, std::uint64_t b2) noexcept;  // N(0, 1), |z| ≤ 8.6

// Natural logarithm of a finite x > 0 (returns NaN otherwise): x = m·2^e with m in [√½, √2),
// ln m = 2·atanh((m−1)/(m+1)) by its odd series to s^23, plus e·ln 2 split in two parts.
double portable_log(double x) noexcept;

// sin and cos of the angle t turns (1 turn = 360° = 2π): t is reduced exactly to r in
// [−1/8, 1/8] and a quadrant, then Taylor polynomials (to x^19 and x^18) on x = 2π·r. Exact at
// multiples of a quarter turn: sin and cos of 0.25 turn are exactly 1 and 0.
void portable_sincos_turns(double t, double& s, double& c) noexcept;
// The same for an angle in degrees (t = degrees / 360).
void portable_sincos_degrees(double degrees, double& s, double& c) noexcept;

}  // namespace wm
