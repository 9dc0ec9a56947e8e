// Portable random variates and elementary functions; see wm/random.hpp for the definitions.
#include "wm/random.hpp"

#include <cmath>
#include <limits>

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF  // a fused a·b+c would change the last bit on some machines
#endif

namespace wm {

namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;

// Coefficients 1/n! built by exact-order division at compile time (deterministic: constant
// folding rounds to nearest like the machine would).
struct Taylor {
  double sin[10];  // (−1)^k / (2k+1)!, k = 0…9
  double cos[10];  // (−1)^k / (2k)!,   k = 0…9
};

constexpr Taylor make_taylor() {
  Taylor t{};
  double f = 1.0;  // n!
  for (int n = 0; n < 20; ++n) {
    if (n > 0) f *= double(n);
    double term = ((n / 2) % 2 == 0 ? 1.0 : -1.0) / f;
    if (n % 2 == 0) t.cos[n / 2] = term;
    else t.sin[n / 2] = term;
  }
  return t;
}

constexpr Taylor kTaylor = make_taylor();

// fdlibm's split of ln 2: the high part has trailing zero bits, so e·hi is exact for |e| < 2^11.
constexpr double kLn2Hi = 6.93147180369123816490e-01;
constexpr double kLn2Lo = 1.90821492927058770002e-10;
constexpr double kSqrtHalf = 0.70710678118654752440;

}  // namespace

double unit_from_bits(std::uint64_t bits) noexcept { return double(bits >> 11) * 0x1.0p-53; }

double unit_open0_from_bits(std::uint64_t bits) noexcept { return double((bits >> 11) + 1) * 0x1.0p-53; }

double symmetric_from_bits(std::uint64_t bits) noexcept {
  // 2k+1 − 2^52 for k < 2^52 is an odd integer of magnitude < 2^52: exact, and the lattice of
  // values is symmetric about 0, so the mean of the distribution is exactly 0.
  auto k = std::int64_t(bits >> 12);
  return double(2 * k + 1 - (std::int64_t(1) << 52)) * 0x1.0p-52;
}

double gaussian_from_bits(std::uint64_t b1, std::uint64_t b2) noexcept {
  double u1 = unit_open0_from_bits(b1), u2 = unit_from_bits(b2);
  double s, c;
  portable_sincos_turns(u2, s, c);
  return std::sqrt(-2.0 * portable_log(u1)) * c;  // sqrt is correctly rounded by IEEE-754
}

double SplitMix64::uniform() noexcept { return unit_from_bits(next()); }
double SplitMix64::symmetric() noexcept { return symmetric_from_bits(next()); }
double SplitMix64::gaussian() noexcept {
  std::uint64_t b1 = next();
  std::uint64_t b2 = next();
  return gaussian_from_bits(b1, b2);
}

double portable_log(double x) noexcept {
  if (!(x > 0) || !std::isfinite(x)) return std::numeric_limits<double>::quiet_NaN();
  int e = 0;
  double m = std::frexp(x, &e);  // exact: x = m·2^e, m in [0.5, 1)
  if (m < kSqrtHalf) {
    m *= 2.0;  // exact
    --e;
  }
  double s = (m - 1.0) / (m + 1.0);  // |s| ≤ 0.1716; m − 1 is exact (Sterbenz)
  double z = s * s;
  // atanh series: 1 + z/3 + z²/5 + … + z^11/23, evaluated by Horner from the smallest term.
  double p = 1.0 / 23.0;
  for (int k = 21; k >= 1; k -= 2) p = 1.0 / double(k) + z * p;
  double ln_m = 2.0 * s * p;
  double de = double(e);
  return de * kLn2Hi + (de * kLn2Lo + ln_m);
}

void portable_sincos_turns(double t, double& s, double& c) noexcept {
  if (!std::isfinite(t)) {
    s = c = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  // Nearest quarter turn n/4; r = t − n/4 is exact (n = 0, or Sterbenz since |r| ≤ 1/8 + ε).
  double n = std::floor(4.0 * t + 0.5);
  double r = t - 0.25 * n;
  double q = std::fmod(n, 4.0);  // exact
  if (q < 0) q += 4.0;
  double x = kTwoPi * r;  // |x| ≤ π/4 (+ rounding)
  double z = x * x;
  double ps = kTaylor.sin[9];
  for (int k = 8; k >= 1; --k) ps = kTaylor.sin[k] + z * ps;
  double sr = x + x * (z * ps);
  double pc = kTaylor.cos[9];
  for (int k = 8; k >= 1; --k) pc = kTaylor.cos[k] + z * pc;
  double cr = 1.0 + z * pc;
  switch (int(q)) {
    case 0:
      s = sr;
      c = cr;
      break;
    case 1:
      s = cr;
      c = -sr;
      break;
    case 2:
      s = -sr;
      c = -cr;
      break;
    default:
      s = -cr;
      c = sr;
      break;
  }
  // Keep exact zeros positive (−0 would print as "-0" in text formats).
  if (s == 0) s = 0.0;
  if (c == 0) c = 0.0;
}

void portable_sincos_degrees(double degrees, double& s, double& c) noexcept {
  portable_sincos_turns(degrees / 360.0, s, c);
}

}  // namespace wm
