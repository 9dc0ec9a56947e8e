// Tests of wm/keymap.hpp: map v1 golden vectors, the derivation restated with libsodium, the
// 53-bit conversion, uniformity, key separation, and the cell rule of eq. 9 / Fig. 6.
#include <doctest/doctest.h>
#include <sodium.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "wm/error.hpp"
#include "wm/keymap.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;

// The map v1 derivation written out from docs/keymap.md with libsodium calls only, independent of
// KeyMap: seed = BLAKE2b-256("map v1" 0x00 key); the whole ChaCha20 keystream from block 0.
std::vector<double> reference_map(const std::string& key, std::size_t count) {
  REQUIRE(sodium_init() >= 0);
  std::string msg = std::string("map v1") + '\0' + key;
  unsigned char seed[32];
  REQUIRE(crypto_generichash(seed, sizeof seed, reinterpret_cast<const unsigned char*>(msg.data()), msg.size(), nullptr,
                             0) == 0);
  std::vector<unsigned char> ks(8 * count);
  const unsigned char nonce[8] = {};
  REQUIRE(crypto_stream_chacha20(ks.data(), ks.size(), nonce, seed) == 0);
  std::vector<double> d(count);
  for (std::size_t t = 0; t < count; ++t) {
    std::uint64_t u = 0;
    for (int b = 7; b >= 0; --b) u = (u << 8) | ks[8 * t + std::size_t(b)];
    const std::int64_t k = std::int64_t(2 * (u >> 11) + 1) - (std::int64_t(1) << 53);
    d[t] = std::ldexp(double(k), -53);
  }
  return d;
}

std::vector<double> full_map(const std::string& key) {
  std::vector<double> d(64800);
  wm::KeyMap(key).values(0, d.size(), d.data());
  return d;
}

void point_at(double theta_deg, double phi_deg, double r, double p[3]) {
  const double th = theta_deg * kPi / 180.0, ph = phi_deg * kPi / 180.0;
  p[0] = r * std::sin(ph) * std::cos(th);
  p[1] = r * std::sin(ph) * std::sin(th);
  p[2] = r * std::cos(ph);
}

using wmtest::usage_message;

}  // namespace

TEST_CASE("map v1 golden vectors (must never change without a new map version)") {
  // Printed with 17 significant digits when map v1 was fixed; cross-checked against an
  // independent Python implementation (hashlib.blake2b + cryptography's ChaCha20).
  const wm::KeyMap k42("42");
  CHECK(k42.value(0) == 0.24095126415236712);
  CHECK(k42.value(1) == -0.14414139557552674);
  CHECK(k42.value(64799) == 0.22606889485950143);

  const wm::KeyMap pass("correct horse battery staple");
  CHECK(pass.value(0) == -0.18946048852288355);
  CHECK(pass.value(1) == -0.11917117464717875);
  CHECK(pass.value(64799) == 0.3742321832184764);
}

TEST_CASE("KeyMap equals the documented derivation written with libsodium directly") {
  for (const std::string key : {"42", "correct horse battery staple", "\xc3\xa9t\xc3\xa9 \x01 x"}) {
    const std::vector<double> ref = reference_map(key, 64800);
    const std::vector<double> got = full_map(key);
    REQUIRE(got.size() == ref.size());
    CHECK(std::memcmp(got.data(), ref.data(), ref.size() * sizeof(double)) == 0);
    // Direct access at any position, and ranges that start and end inside a block.
    const wm::KeyMap map(key);
    for (std::uint64_t t : {0ull, 7ull, 8ull, 9ull, 12345ull, 64799ull}) CHECK(map.value(t) == ref[t]);
    std::vector<double> part(21);
    map.values(8093, part.size(), part.data());
    for (std::size_t i = 0; i < part.size(); ++i) CHECK(part[i] == ref[8093 + i]);
  }
}

TEST_CASE("d_t far beyond the default map is computed directly and agrees with a range") {
  const wm::KeyMap map("42");
  const std::uint64_t t = 720ull * 360ull * 1000ull + 5;
  double v[3];
  map.values(t - 1, 3, v);
  CHECK(map.value(t - 1) == v[0]);
  CHECK(map.value(t) == v[1]);
  CHECK(map.value(t + 1) == v[2]);
}

TEST_CASE("the 53-bit conversion is exact, symmetric and inside (-1, 1)") {
  CHECK(wm::unit_from_word(0) == -1.0 + 0x1p-53);
  CHECK(wm::unit_from_word(~std::uint64_t(0)) == 1.0 - 0x1p-53);
  CHECK(wm::unit_from_word(std::uint64_t(1) << 63) == 0x1p-53);
  CHECK(wm::unit_from_word((std::uint64_t(1) << 63) - 1) == -0x1p-53);
  // Only the top 53 bits matter.
  CHECK(wm::unit_from_word(0x7ffull) == wm::unit_from_word(0));
  // Symmetry: the complement of a word gives the negated value.
  const std::uint64_t u = 0x0123456789abcdefull;
  CHECK(wm::unit_from_word(~u) == -wm::unit_from_word(u));
}

TEST_CASE("the map is uniform on [-1, 1]: mean 0, variance 1/3, flat histogram") {
  for (const std::string key : {"42", "correct horse battery staple"}) {
    const std::vector<double> d = full_map(key);
    const double n = double(d.size());
    double s = 0, s2 = 0;
    std::vector<double> bins(20, 0.0);
    for (double v : d) {
      REQUIRE(v > -1.0);
      REQUIRE(v < 1.0);
      s += v;
      s2 += v * v;
      bins[std::size_t((v + 1.0) * 10.0)] += 1.0;
    }
    const double mean = s / n, msq = s2 / n;
    // sd of the mean: sqrt(1/3 / n) = 0.00227; sd of the mean square: sqrt(4/45 / n) = 0.00117.
    CHECK(std::fabs(mean) < 5 * std::sqrt(1.0 / 3.0 / n));
    CHECK(std::fabs(msq - 1.0 / 3.0) < 5 * std::sqrt(4.0 / 45.0 / n));
    double chi2 = 0;
    for (double b : bins) chi2 += (b - n / 20) * (b - n / 20) / (n / 20);
    CHECK(chi2 < 43.8);  // χ²(19) at 99.9 %
  }
}

TEST_CASE("different keys give different, uncorrelated maps") {
  const std::vector<double> a = full_map("42");
  for (const std::string other : {"43", "42 ", " 42", "042", "4"}) {
    const std::vector<double> b = full_map(other);
    std::size_t equal = 0;
    double dot = 0;
    for (std::size_t t = 0; t < a.size(); ++t) {
      equal += a[t] == b[t];
      dot += a[t] * b[t];
    }
    CHECK(equal == 0);
    // Correlation coefficient: sd 1/sqrt(n) = 0.0039 for independent maps.
    const double corr = dot / (double(a.size()) / 3.0);
    CHECK(std::fabs(corr) < 5.0 / std::sqrt(double(a.size())));
  }
}

TEST_CASE("an empty key is refused") {
  const std::string msg = usage_message([] { wm::KeyMap m(""); });
  CHECK(msg.find("key") != std::string::npos);
}

TEST_CASE("paper Fig. 6: Ntheta = 6, Nphi = 4, (110.2, 73.5) maps to index 8 (d_9)") {
  wm::MapOptions o;
  o.n_theta = 6;
  o.n_phi = 4;
  CHECK(wm::cell_of_angles(110.2, 73.5, o) == 8u);
  double p[3];
  point_at(110.2, 73.5, 0.37, p);
  CHECK(wm::cell_of_point(p, o) == 8u);
  // Every cell centre of the 6x4 map maps to its own index t = phi_i * 6 + theta_i.
  o.pole_band_deg = 0.0;
  for (std::uint32_t j = 0; j < 4; ++j)
    for (std::uint32_t k = 0; k < 6; ++k) {
      CHECK(wm::cell_of_angles(60.0 * k, 60.0 * j, o) == j * 6 + k);
      if (j > 0 && j < 3) {
        point_at(60.0 * k, 60.0 * j, 2.5, p);
        CHECK(wm::cell_of_point(p, o) == j * 6 + k);
      }
    }
}

TEST_CASE("cell rule on the default 360x180 map") {
  const wm::MapOptions o;
  double p[3];
  point_at(200.0, 60.0, 0.4, p);  // theta_i = 200, phi_i = round(60 * 179/180) = 60
  CHECK(wm::cell_of_point(p, o) == 60u * 360u + 200u);
  CHECK(wm::cell_of_angles(359.6, 60.0, o) == 60u * 360u);  // round(359.6) = 360 wraps to 0
  CHECK(wm::cell_of_angles(360.0, 60.0, o) == 60u * 360u);
  CHECK(wm::cell_of_angles(0.49, 60.0, o) == 60u * 360u);
  CHECK(wm::cell_of_angles(0.51, 60.0, o) == 60u * 360u + 1u);
  // A point just below the x axis has theta close to 360, hence cell theta_i = 0.
  const double below[3] = {1.0, -1e-9, 0.2};
  double th = 0, ph = 0;
  REQUIRE(wm::polar_angles(below, th, ph));
  CHECK(th > 359.99);
  CHECK(th < 360.0);
  CHECK(wm::cell_of_point(below, o) % 360u == 0u);
  // Extremes of phi.
  wm::MapOptions all = o;
  all.pole_band_deg = 0.0;
  const double north[3] = {0, 0, 1}, south[3] = {0, 0, -0.5};
  CHECK(wm::cell_of_point(north, all) == 0u);
  CHECK(wm::cell_of_point(south, all) == 179u * 360u);
  // Non-finite angles have no cell.
  CHECK(wm::cell_of_angles(std::nan(""), 60.0, o) == wm::kNoCell);
}

TEST_CASE("pole band: only 20 <= phi <= 160 is marked or read") {
  const wm::MapOptions o;
  double p[3];
  for (double phi : {0.0, 5.0, 19.5, 160.5, 175.0, 180.0}) {
    point_at(33.0, phi, 0.3, p);
    CHECK_MESSAGE(wm::cell_of_point(p, o) == wm::kNoCell, "phi = " << phi);
  }
  for (double phi : {20.5, 45.0, 90.0, 159.5}) {
    point_at(33.0, phi, 0.3, p);
    CHECK_MESSAGE(wm::cell_of_point(p, o) != wm::kNoCell, "phi = " << phi);
  }
  wm::MapOptions wide = o;
  wide.pole_band_deg = 40.0;
  point_at(33.0, 30.0, 0.3, p);
  CHECK(wm::cell_of_point(p, wide) == wm::kNoCell);
  CHECK(wm::cell_of_point(p, o) != wm::kNoCell);
}

TEST_CASE("a point at the origin or with a non-finite coordinate has no cell") {
  wm::MapOptions o;
  o.pole_band_deg = 0.0;  // not excluded by the band: by the rule for r = 0
  const double origin[3] = {0.0, 0.0, 0.0};
  const double neg_origin[3] = {-0.0, 0.0, -0.0};
  const double nan_pt[3] = {std::nan(""), 0.1, 0.1};
  const double inf_pt[3] = {0.1, HUGE_VAL, 0.1};
  double th = -1, ph = -1;
  CHECK_FALSE(wm::polar_angles(origin, th, ph));
  CHECK(th == -1.0);
  CHECK(wm::cell_of_point(origin, o) == wm::kNoCell);
  CHECK(wm::cell_of_point(neg_origin, o) == wm::kNoCell);
  CHECK(wm::cell_of_point(nan_pt, o) == wm::kNoCell);
  CHECK(wm::cell_of_point(inf_pt, o) == wm::kNoCell);
  // A tiny but nonzero point still has a direction.
  const double tiny[3] = {1e-300, 1e-300, 0.0};
  CHECK(wm::cell_of_point(tiny, o) != wm::kNoCell);
}

TEST_CASE("bad map options throw wm::UsageError naming the option") {
  wm::MapOptions o;
  o.n_theta = 0;
  CHECK(usage_message([&] { wm::validate(o); }).find("map size") != std::string::npos);
  o = {};
  o.n_phi = 0;
  CHECK(usage_message([&] { wm::validate(o); }).find("map size") != std::string::npos);
  o = {};
  o.n_theta = 1u << 20;
  o.n_phi = 1u << 12;
  CHECK(usage_message([&] { wm::validate(o); }).find("map size") != std::string::npos);
  for (double band : {-1.0, 90.0, 120.0, std::nan("")}) {
    o = {};
    o.pole_band_deg = band;
    CHECK(usage_message([&] { wm::validate(o); }).find("pole band") != std::string::npos);
  }
  o = {};
  CHECK_NOTHROW(wm::validate(o));
}
