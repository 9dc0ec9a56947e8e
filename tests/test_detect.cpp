// Tests of wm/embed.hpp and wm/detect.hpp on synthetic bands: the embedding rule (eq. 7/10 with
// max, zero-length coefficients along the normal, pole band), embed → detect, false-alarm
// calibration of the exact and the paper threshold, Bonferroni, scale invariance, erfc⁻¹
// reference values, determinism across thread counts, bad options.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "test_support.hpp"
#include "wm/detect.hpp"
#include "wm/embed.hpp"
#include "wm/error.hpp"
#include "wm/keymap.hpp"
#include "wm/threads.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;

void random_unit(wmtest::Rng& rng, double out[3]) {
  const double z = 2.0 * rng.uniform() - 1.0, th = 2.0 * kPi * rng.uniform();
  const double s = std::sqrt(1.0 - z * z);
  out[0] = s * std::cos(th);
  out[1] = s * std::sin(th);
  out[2] = z;
}

// n coefficients with application points uniform on a sphere of radius 0.4 (normalized
// coordinates), random directions, moduli uniform in [0.2, 1.2]·1e-3, normals radial.
wm::Band sphere_band(std::size_t n, std::uint64_t seed) {
  wmtest::Rng rng(seed);
  wm::Band b;
  b.w.resize(3 * n);
  b.points.resize(3 * n);
  b.normals.resize(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    double u[3], e[3];
    random_unit(rng, u);
    random_unit(rng, e);
    const double m = 1e-3 * (0.2 + rng.uniform());
    for (int k = 0; k < 3; ++k) {
      b.points[3 * i + k] = 0.4 * u[k];
      b.normals[3 * i + k] = u[k];
      b.w[3 * i + k] = m * e[k];
    }
  }
  return b;
}

double norm3(const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

// Equal-tailed binomial interval [lo, hi] with P(X < lo) ≤ α/2 and P(X > hi) ≤ α/2.
std::pair<std::size_t, std::size_t> binomial_interval(std::size_t trials, double p, double confidence) {
  const double tail = (1.0 - confidence) / 2.0, nn = double(trials);
  double cdf = 0.0;
  std::size_t lo = 0, hi = trials;
  bool have_lo = false;
  for (std::size_t k = 0; k <= trials; ++k) {
    const double kk = double(k);
    cdf += std::exp(std::lgamma(nn + 1) - std::lgamma(kk + 1) - std::lgamma(nn - kk + 1) + kk * std::log(p) +
                    (nn - kk) * std::log1p(-p));
    if (!have_lo && cdf > tail) {
      lo = k;
      have_lo = true;
    }
    if (cdf >= 1.0 - tail) {
      hi = k;
      break;
    }
  }
  return {lo, hi};
}

using wmtest::usage_message;

wm::DetectOptions at_pf(double pf, wm::ThresholdMode mode = wm::ThresholdMode::exact,
                        wm::Feature feature = wm::Feature::residual) {
  wm::DetectOptions o;
  o.p_false = pf;
  o.threshold = mode;
  o.feature = feature;
  return o;
}

// The residual feature by brute force: for each coefficient, every other coefficient of another
// map cell at distance ≤ d_k + δ (d_k the k-th smallest distance, δ = 1e-9 × the largest extent
// of the points: ties all taken), the mean of their moduli (summed in increasing order) subtracted.
std::vector<double> brute_residual(const std::vector<double>& f, const std::vector<double>& p,
                                   const std::vector<std::uint32_t>& c, std::size_t k) {
  const std::size_t n = f.size();
  double extent = 0;
  for (int a = 0; a < 3; ++a) {
    double lo = INFINITY, hi = -INFINITY;
    for (std::size_t i = 0; i < n; ++i) {
      lo = std::min(lo, p[3 * i + a]);
      hi = std::max(hi, p[3 * i + a]);
    }
    extent = std::max(extent, hi - lo);
  }
  const double delta = 1e-9 * extent;
  std::vector<double> r(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<std::pair<double, double>> cand;
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i || (c[i] != wm::kNoCell && c[j] == c[i])) continue;
      const double dx = p[3 * j] - p[3 * i], dy = p[3 * j + 1] - p[3 * i + 1], dz = p[3 * j + 2] - p[3 * i + 2];
      cand.emplace_back(dx * dx + dy * dy + dz * dz, f[j]);
    }
    std::sort(cand.begin(), cand.end());
    const double radius = cand.size() >= k ? std::sqrt(cand[k - 1].first) + delta : INFINITY;
    std::vector<double> taken;
    for (const auto& [d2, fj] : cand)
      if (d2 <= radius * radius) taken.push_back(fj);
    std::sort(taken.begin(), taken.end());
    double s = 0;
    for (double v : taken) s += v;
    r[i] = f[i] - (taken.empty() ? 0.0 : s / double(taken.size()));
  }
  return r;
}

}  // namespace

TEST_CASE("erfc_inv and the z threshold match the reference values of docs/algorithms.md 6.1 / 6.4") {
  struct Ref {
    double pf, erfcinv, tau;
  };
  const Ref refs[] = {{1e-3, 2.185124219133004, 3.090232306168}, {1e-4, 2.629741776210273, 3.719016485456},
                      {1e-6, 3.361178562625650, 4.753424308823}, {1e-8, 3.968284135783334, 5.612001244175},
                      {1e-9, 4.241090012560180, 5.997807015008}, {1e-12, 4.974131215017515, 7.034483825301}};
  for (const Ref& r : refs) {
    CHECK(wm::erfc_inv(2 * r.pf) == doctest::Approx(r.erfcinv).epsilon(1e-14));
    CHECK(std::fabs(wm::z_threshold(r.pf) - r.tau) < 1e-11);
  }
  CHECK(wm::erfc_inv(0.5) == doctest::Approx(0.4769362762044699).epsilon(1e-15));
  for (double z : {1e-300, 1e-100, 2e-16, 1e-8, 0.02, 0.5, 0.9, 1.2, 1.5, 1.9, 1.999999})
    CHECK(std::erfc(wm::erfc_inv(z)) == doctest::Approx(z).epsilon(1e-14));
}

TEST_CASE("embedding rule: |w*| = |w| + gamma*d in the pole band, direction kept, rest untouched") {
  const wm::Band before = sphere_band(20000, 11);
  wm::Band band = before;
  wm::EmbedOptions eo;
  eo.gamma = 2e-4;
  const wm::EmbedCounts c = wm::embed(band, "owner key", eo);
  const wm::KeyMap map("owner key");
  std::size_t in_band = 0;
  for (std::size_t i = 0; i < band.size(); ++i) {
    const double* w0 = before.w.data() + 3 * i;
    const double* w1 = band.w.data() + 3 * i;
    const std::uint32_t cell = wm::cell_of_point(before.points.data() + 3 * i, eo.map);
    if (cell == wm::kNoCell) {
      REQUIRE(std::memcmp(w0, w1, 3 * sizeof(double)) == 0);
      continue;
    }
    ++in_band;
    const double m0 = norm3(w0), m1 = norm3(w1);
    REQUIRE(std::fabs(m1 - (m0 + eo.gamma * map.value(cell))) < 1e-18);
    const double cosang = (w0[0] * w1[0] + w0[1] * w1[1] + w0[2] * w1[2]) / (m0 * m1);
    REQUIRE(cosang > 1.0 - 1e-14);
  }
  CHECK(c.marked == in_band);
  CHECK(c.marked + c.skipped == band.size());
  CHECK(c.clamped == 0);
  CHECK(c.along_normal == 0);
  // Outside 20..160 degrees lies a fraction 1 - cos 20° = 0.0603 of a uniform sphere (sd 34).
  CHECK(std::fabs(double(c.skipped) - 0.0603 * 20000) < 5 * 34);
  // The points, normals and the other arrays are not touched.
  CHECK(band.points == before.points);
  CHECK(band.normals == before.normals);
}

TEST_CASE("max(0, .) rule: no negative modulus, the vector becomes zero") {
  wm::Band band = sphere_band(5000, 12);
  for (double& x : band.w) x *= 1e-2;  // |w| ~ 1e-5, far below gamma
  const wm::Band before = band;
  wm::EmbedOptions eo;
  eo.gamma = 1e-3;
  const wm::EmbedCounts c = wm::embed(band, "k", eo);
  const wm::KeyMap map("k");
  std::size_t expect_clamped = 0;
  for (std::size_t i = 0; i < band.size(); ++i) {
    const std::uint32_t cell = wm::cell_of_point(band.points.data() + 3 * i, eo.map);
    if (cell == wm::kNoCell) continue;
    const double target = norm3(before.w.data() + 3 * i) + eo.gamma * map.value(cell);
    const double* w1 = band.w.data() + 3 * i;
    if (target < 0) {
      ++expect_clamped;
      REQUIRE(w1[0] == 0.0);
      REQUIRE(w1[1] == 0.0);
      REQUIRE(w1[2] == 0.0);
    } else {
      REQUIRE(std::fabs(norm3(w1) - target) < 1e-18);
    }
  }
  CHECK(expect_clamped > 2000);  // about half of the band
  CHECK(c.clamped == expect_clamped);
}

TEST_CASE("zero-length coefficients are displaced along the unit normal") {
  wm::Band band = sphere_band(3000, 13);
  wmtest::Rng rng(99);
  for (std::size_t i = 0; i < band.size(); ++i) {
    random_unit(rng, band.normals.data() + 3 * i);  // any unit normal, not the radial one
    band.w[3 * i] = band.w[3 * i + 1] = band.w[3 * i + 2] = 0.0;
  }
  band.normals[0] = band.normals[1] = band.normals[2] = 0.0;  // coefficient 0: no usable normal
  const double p0[3] = {0.4, 0.0, 0.0};                       // ... and put it in the band
  std::memcpy(band.points.data(), p0, sizeof p0);
  wm::EmbedOptions eo;
  eo.gamma = 5e-4;
  const wm::EmbedCounts c = wm::embed(band, "normal key", eo);
  const wm::KeyMap map("normal key");
  std::size_t in_band = 0, moved = 0;
  for (std::size_t i = 1; i < band.size(); ++i) {
    const std::uint32_t cell = wm::cell_of_point(band.points.data() + 3 * i, eo.map);
    if (cell == wm::kNoCell) continue;
    ++in_band;
    const double* w = band.w.data() + 3 * i;
    const double* n = band.normals.data() + 3 * i;
    const double expect = std::max(0.0, eo.gamma * map.value(cell));
    REQUIRE(std::fabs(norm3(w) - expect) < 1e-18);
    if (expect > 0) {
      ++moved;
      const double cosang = (w[0] * n[0] + w[1] * n[1] + w[2] * n[2]) / norm3(w);
      REQUIRE(cosang > 1.0 - 1e-14);  // along +n, not -n
    }
  }
  CHECK(band.w[0] == 0.0);
  CHECK(c.no_normal == 1);
  CHECK(c.along_normal == in_band);
  CHECK(c.marked == in_band);
  CHECK(moved > in_band / 3);
  CHECK(c.marked + c.skipped == band.size());
}

TEST_CASE("embed then detect: marked is detected with a large z, unmarked and wrong key are not") {
  const wm::Band host = sphere_band(20000, 21);
  wm::Band marked = host;
  wm::EmbedOptions eo;
  eo.gamma = 2e-4;
  wm::embed(marked, "the owner's passphrase", eo);
  const wm::DetectOptions o = at_pf(1e-8);
  const double tau = wm::z_threshold(1e-8);

  const wm::Detector on_marked(marked, o);
  const wm::DetectResult hit = on_marked.detect("the owner's passphrase");
  MESSAGE("marked: rho=" << hit.rho << " T=" << hit.threshold << " z=" << hit.z << " n=" << hit.n
                         << " cells=" << hit.cells);
  CHECK(hit.detected);
  CHECK(hit.z > 12.0);
  CHECK(hit.rho > hit.threshold);
  CHECK(hit.threshold == doctest::Approx(tau * hit.sigma).epsilon(1e-15));
  CHECK(hit.n > 18000);
  CHECK(hit.n < 20000);
  CHECK(hit.cells < hit.n);  // some cells are shared
  CHECK(hit.p_false == 1e-8);
  CHECK(hit.threshold_mode == wm::ThresholdMode::exact);

  const wm::DetectResult wrong = on_marked.detect("the owner's passphrasE");
  CHECK_FALSE(wrong.detected);
  CHECK(std::fabs(wrong.z) < tau);

  const wm::DetectResult clean = wm::detect(host, "the owner's passphrase", o);
  CHECK_FALSE(clean.detected);
  CHECK(std::fabs(clean.z) < tau);
  MESSAGE("wrong key z=" << wrong.z << ", unmarked z=" << clean.z);

  // The one-off function and the reusable Detector agree bit for bit.
  const wm::DetectResult again = wm::detect(marked, "the owner's passphrase", o);
  CHECK(again.rho == hit.rho);
  CHECK(again.z == hit.z);
}

TEST_CASE("the detector equals the direct formulas of eq. 11 and the exact variance") {
  // Maps of several resolutions: coarse (many shared cells, dense blocks) and fine (sparse cells,
  // gaps between keystream chunks).
  const wm::Band band = sphere_band(4000, 31);
  for (std::uint32_t nt : {36u, 360u, 3600u}) {
    wm::DetectOptions o = at_pf(1e-3, wm::ThresholdMode::exact, wm::Feature::modulus);
    o.map.n_theta = nt;
    o.map.n_phi = nt / 2;
    const wm::KeyMap map("direct");
    const std::vector<double> f = wm::features(band);
    double rho = 0, sum_f2 = 0;
    std::size_t n = 0;
    std::map<std::uint32_t, double> s;
    std::vector<std::uint32_t> cells(band.size());
    for (std::size_t i = 0; i < band.size(); ++i) {
      cells[i] = wm::cell_of_point(band.points.data() + 3 * i, o.map);
      if (cells[i] == wm::kNoCell) continue;
      CHECK(f[i] == norm3(band.w.data() + 3 * i));
      rho += f[i] * map.value(cells[i]);
      sum_f2 += f[i] * f[i];
      s[cells[i]] += f[i];
      ++n;
    }
    rho /= double(n);
    double sum_s2 = 0;
    for (const auto& kv : s) sum_s2 += kv.second * kv.second;
    const double sigma_exact = std::sqrt(sum_s2 / 3.0) / double(n);
    const double sigma_paper = std::sqrt(sum_f2 / 3.0) / double(n);

    const wm::Detector exact(band, o);
    const wm::DetectResult r = exact.detect(map);
    CHECK(r.n == n);
    CHECK(r.cells == s.size());
    CHECK(r.rho == doctest::Approx(rho).epsilon(1e-12));
    CHECK(r.sigma == doctest::Approx(sigma_exact).epsilon(1e-13));
    CHECK(r.z == doctest::Approx(rho / sigma_exact).epsilon(1e-12));

    o.threshold = wm::ThresholdMode::paper;
    const wm::DetectResult rp = wm::Detector(band, o).detect(map);
    CHECK(rp.threshold_mode == wm::ThresholdMode::paper);
    CHECK(rp.rho == r.rho);
    CHECK(rp.sigma == doctest::Approx(sigma_paper).epsilon(1e-13));
    CHECK(rp.sigma <= r.sigma * (1 + 1e-15));     // Σ S_c² ≥ Σ f_i² for positive features
    if (nt == 36) CHECK(rp.sigma < r.sigma / 2);  // many shared cells on a coarse map

    // The features+cells constructor is the same detector.
    o.threshold = wm::ThresholdMode::exact;
    const wm::DetectResult rf = wm::Detector(f, cells, o).detect(map);
    CHECK(rf.rho == r.rho);
    CHECK(rf.sigma == r.sigma);
  }
}

TEST_CASE("calibration under H0: exact threshold hits P_f = 1e-2 over 2000 random keys") {
  // 30,000 coefficients on the default 360x180 map: many share a cell.
  const wm::Band band = sphere_band(30000, 41);
  const std::size_t keys = 2000;
  const wm::Detector exact(band, at_pf(1e-2, wm::ThresholdMode::exact, wm::Feature::modulus));
  const wm::Detector paper(band, at_pf(1e-2, wm::ThresholdMode::paper, wm::Feature::modulus));
  const wm::ScanResult se = wm::scan_random_keys(exact, 2024, keys);
  const wm::ScanResult sp = wm::scan_random_keys(paper, 2024, keys);
  const auto [lo, hi] = binomial_interval(keys, 1e-2, 0.99);
  MESSAGE("n=" << exact.n() << " cells=" << exact.cells()
               << " sigma_exact/sigma_paper=" << exact.sigma() / paper.sigma());
  MESSAGE("false alarms at P_f=1e-2 over " << keys << " keys: exact " << se.over_threshold << " (rate " << se.rate
                                           << "), paper " << sp.over_threshold << " (rate " << sp.rate
                                           << "); binomial 99% interval [" << lo << ", " << hi << "]");
  CHECK(se.keys == keys);
  CHECK(se.z.size() == keys);
  CHECK(se.over_threshold >= lo);
  CHECK(se.over_threshold <= hi);
  CHECK(se.rate == doctest::Approx(double(se.over_threshold) / double(keys)));
  CHECK(exact.cells() < exact.n() * 4 / 5);    // a band with many shared cells
  CHECK(paper.sigma() < exact.sigma() / 1.1);  // ... which the paper's eq. 19 ignores
  CHECK(sp.over_threshold > hi);               // and so over-alarms

  // z under H0 is approximately N(0, 1).
  double s = 0, s2 = 0;
  for (double z : se.z) {
    s += z;
    s2 += z * z;
  }
  const double mean = s / double(keys), var = s2 / double(keys) - mean * mean;
  MESSAGE("z under H0: mean " << mean << ", variance " << var);
  CHECK(std::fabs(mean) < 4.0 / std::sqrt(double(keys)));
  CHECK(std::fabs(var - 1.0) < 5.0 * std::sqrt(2.0 / double(keys)));

  // The same z values come from the documented key strings through the key-list mode.
  std::vector<std::string> list;
  for (std::size_t i = 0; i < 50; ++i) list.push_back(wm::random_key(2024, i));
  const wm::ScanResult sl = wm::scan_keys(exact, list);
  for (std::size_t i = 0; i < list.size(); ++i) CHECK(sl.z[i] == se.z[i]);
  CHECK(wm::random_key(7, 0) == "random:7:0");
}

TEST_CASE("residual feature: equals the brute-force definition, whatever the order of the coefficients") {
  // A coarse map (many coefficients per cell, so that neighbours in the same cell must be
  // skipped), exactly coincident points with different moduli, and points at a pole.
  wm::Band band = sphere_band(3000, 33);
  for (std::size_t i = 0; i < 40; ++i)  // 40 duplicates of earlier points
    for (int k = 0; k < 3; ++k) band.points[3 * (2000 + i) + k] = band.points[3 * (7 * i) + k];
  band.points[3 * 5 + 0] = band.points[3 * 5 + 1] = 0.0;  // on the axis: no cell, still a neighbour
  wm::MapOptions map;
  map.n_theta = 36;
  map.n_phi = 18;
  const std::vector<double> f = wm::features(band);
  const std::vector<std::uint32_t> c = wm::band_cells(band, map);
  for (std::size_t k : {std::size_t(1), std::size_t(8), std::size_t(20)}) {
    const std::vector<double> r = wm::residual_features(f, band.points, c, k);
    const std::vector<double> b = brute_residual(f, band.points, c, k);
    std::size_t diff = 0;
    for (std::size_t i = 0; i < r.size(); ++i) diff += r[i] != b[i];
    INFO("k = " << k);
    CHECK(diff == 0);
  }
  // Reversed order: each coefficient keeps its value (the feature is a function of the geometry).
  const std::size_t n = f.size();
  std::vector<double> fr(n), pr(3 * n);
  std::vector<std::uint32_t> cr(n);
  for (std::size_t i = 0; i < n; ++i) {
    fr[i] = f[n - 1 - i];
    cr[i] = c[n - 1 - i];
    for (int k = 0; k < 3; ++k) pr[3 * i + k] = band.points[3 * (n - 1 - i) + k];
  }
  const std::vector<double> r = wm::residual_features(f, band.points, c);
  const std::vector<double> rr = wm::residual_features(fr, pr, cr);
  std::size_t moved = 0;
  for (std::size_t i = 0; i < n; ++i) moved += r[i] != rr[n - 1 - i];
  CHECK(moved == 0);
  // features(band, residual, map) is the same, and a band of one coefficient keeps its modulus.
  CHECK(wm::features(band, wm::Feature::residual, map) == r);
  CHECK(wm::residual_features({2.5}, {0.1, 0.2, 0.3}, {7}) == std::vector<double>{2.5});
  CHECK_THROWS_AS(wm::residual_features({1.0}, {0.0, 0.0}, {0}), std::invalid_argument);
  CHECK_THROWS_AS(wm::residual_features({1.0}, {0.1, 0.2, 0.3}, {0}, 0), std::invalid_argument);
}

TEST_CASE("residual feature: a function of the geometry under a similarity, ties included (regular grid)") {
  // Points on the 6 faces of a cube, a regular 24 × 24 grid on each: every point has several
  // neighbours at exactly equal distances. Under a rotation, a scale and a translation the
  // distances are equal only up to the last bits; the tie rule (every candidate within δ of the
  // k-th distance) takes the same set whatever those bits, so each value moves by rounding only.
  // (Breaking ties by coordinates, as before, moved values by up to the whole modulus spread.)
  std::vector<double> p, f;
  for (int face = 0; face < 6; ++face)
    for (int a = 0; a < 24; ++a)
      for (int b = 0; b < 24; ++b) {
        const double u = -0.5 + (a + 0.5) / 24.0, v = -0.5 + (b + 0.5) / 24.0, w = face % 2 ? 0.5 : -0.5;
        const double q[3] = {face / 2 == 0 ? w : u, face / 2 == 1 ? w : (face / 2 == 0 ? u : v), face / 2 == 2 ? w : v};
        p.insert(p.end(), q, q + 3);
        f.push_back(1e-3 * (1.0 + 0.3 * std::sin(5 * q[0] + 2 * q[1]) + 0.2 * std::cos(7 * q[2] - q[0]) +
                            0.1 * ((a * 7 + b * 3) % 5)));
      }
  const std::size_t n = f.size();
  wm::Band band;
  band.points = p;
  band.w.assign(3 * n, 0.0);
  wm::MapOptions map;
  map.n_theta = 36;
  map.n_phi = 18;
  const std::vector<std::uint32_t> c = wm::band_cells(band, map);
  // A similarity: rotation about (1, 2, 3) by 0.7 rad, scale 3.7, translation (0.3, -1.1, 2.0).
  const double ax[3] = {1 / std::sqrt(14.0), 2 / std::sqrt(14.0), 3 / std::sqrt(14.0)}, t = 0.7;
  const double co = std::cos(t), si = std::sin(t);
  double R[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const double cross = i == j ? 0.0 : ((j == (i + 1) % 3) ? -1.0 : 1.0) * ax[3 - i - j];
      R[3 * i + j] = (i == j ? co : 0.0) + (1 - co) * ax[i] * ax[j] + si * cross;
    }
  std::vector<double> moved(3 * n);
  const double shift[3] = {0.3, -1.1, 2.0};
  for (std::size_t i = 0; i < n; ++i)
    for (int r = 0; r < 3; ++r)
      moved[3 * i + r] =
          3.7 * (R[3 * r] * p[3 * i] + R[3 * r + 1] * p[3 * i + 1] + R[3 * r + 2] * p[3 * i + 2]) + shift[r];
  for (std::size_t k : {std::size_t(1), std::size_t(4), std::size_t(8)}) {
    const std::vector<double> r0 = wm::residual_features(f, p, c, k);
    const std::vector<double> r1 = wm::residual_features(f, moved, c, k);
    double worst = 0.0;
    for (std::size_t i = 0; i < n; ++i) worst = std::max(worst, std::fabs(r0[i] - r1[i]));
    INFO("k = " << k);
    CHECK(worst < 1e-15);  // moduli are ~1e-3: a relative change below 1e-12
    CHECK(r0 == brute_residual(f, p, c, k));
  }
  // Bit-identical with one thread and with all.
  std::vector<double> one, all;
  {
    wm::ThreadLimit limit(1);
    one = wm::residual_features(f, moved, c);
  }
  all = wm::residual_features(f, moved, c);
  CHECK(std::memcmp(one.data(), all.data(), n * sizeof(double)) == 0);
}

TEST_CASE("residual feature: calibrated like the modulus, and stronger on a smooth host") {
  // Host moduli that vary smoothly over the sphere (as real coefficients do) plus a little
  // noise: the modulus carries the smooth field into ρ's variance, the residual removes it.
  wm::Band band = sphere_band(30000, 43);
  wmtest::Rng rng(44);
  for (std::size_t i = 0; i < band.size(); ++i) {
    const double* p = &band.points[3 * i];
    const double m = 1e-3 * (1.0 + 0.6 * std::sin(9.0 * p[0]) * std::cos(7.0 * p[2]) + 0.05 * rng.uniform());
    double* w = &band.w[3 * i];
    const double len = norm3(w);
    for (int k = 0; k < 3; ++k) w[k] *= m / len;
  }
  const std::size_t keys = 2000;
  const auto [lo, hi] = binomial_interval(keys, 1e-2, 0.99);
  for (wm::Feature feature : {wm::Feature::modulus, wm::Feature::residual}) {
    const wm::Detector det(band, at_pf(1e-2, wm::ThresholdMode::exact, feature));
    const wm::ScanResult sc = wm::scan_random_keys(det, 2025, keys);
    MESSAGE(std::string(wm::to_string(feature)) << ": false alarms at P_f=1e-2 over " << keys << " keys: "
                                                << sc.over_threshold << " (99% interval [" << lo << ", " << hi << "])");
    CHECK(sc.over_threshold >= lo);
    CHECK(sc.over_threshold <= hi);
  }
  wm::Band marked = band;
  wm::EmbedOptions eo;
  eo.gamma = 5e-5;
  wm::embed(marked, "smooth", eo);
  const double zm = wm::detect(marked, "smooth", at_pf(1e-8, wm::ThresholdMode::exact, wm::Feature::modulus)).z;
  const double zr = wm::detect(marked, "smooth", at_pf(1e-8, wm::ThresholdMode::exact, wm::Feature::residual)).z;
  MESSAGE("gamma 5e-5 on a smooth host: z modulus " << zm << ", residual " << zr);
  CHECK(zr > 3.0 * zm);
  CHECK(zr > 10.0);
  // The other key stays unmarked for the residual too.
  CHECK(std::fabs(wm::detect(marked, "other", at_pf(1e-8)).z) < 4.5);
}

TEST_CASE("Bonferroni: any-of-K detection at P_f/K keeps the global false-alarm rate") {
  CHECK(wm::bonferroni(1e-8, 4 * 3) == 1e-8 / 12);
  CHECK(wm::bonferroni(1e-2, 1) == 1e-2);
  const std::size_t k_tests = 4, keys = 2000;
  const double global = 0.04;
  std::vector<wm::ScanResult> scans;
  for (std::size_t j = 0; j < k_tests; ++j) {
    const wm::Band band = sphere_band(5000, 500 + j);
    scans.push_back(wm::scan_random_keys(wm::Detector(band, at_pf(wm::bonferroni(global, k_tests))), 77, keys));
  }
  const double tau = wm::z_threshold(wm::bonferroni(global, k_tests));
  std::size_t any = 0;
  for (std::size_t i = 0; i < keys; ++i) {
    bool hit = false;
    for (const wm::ScanResult& s : scans) hit = hit || s.z[i] > tau;
    any += hit ? 1 : 0;
  }
  const auto [lo, hi] = binomial_interval(keys, global, 0.99);
  MESSAGE("any-of-4 false alarms at global P_f=0.04: " << any << " of " << keys << " (99% upper bound " << hi << ")");
  CHECK(any <= hi);
  CHECK(any >= 1);
}

TEST_CASE("z is invariant to a global scale of the coefficients (x 7.3)") {
  wm::Band band = sphere_band(20000, 51);
  wm::EmbedOptions eo;
  eo.gamma = 2e-4;
  wm::embed(band, "scale", eo);
  wm::Band scaled = band;
  for (double& x : scaled.w) x *= 7.3;
  for (wm::ThresholdMode mode : {wm::ThresholdMode::exact, wm::ThresholdMode::paper})
    for (const char* key : {"scale", "other"}) {
      const wm::DetectResult a = wm::detect(band, key, at_pf(1e-8, mode));
      const wm::DetectResult b = wm::detect(scaled, key, at_pf(1e-8, mode));
      CHECK(std::fabs(a.z - b.z) < 1e-12);
      CHECK(a.detected == b.detected);
      CHECK(b.rho == doctest::Approx(7.3 * a.rho).epsilon(1e-13));
    }
}

TEST_CASE("a band with nothing to correlate gives rho = T = z = 0, not detected") {
  wm::Band polar = sphere_band(100, 61);
  for (std::size_t i = 0; i < polar.size(); ++i) {  // every point at a pole
    polar.points[3 * i] = polar.points[3 * i + 1] = 0.0;
    polar.points[3 * i + 2] = (i % 2) ? 0.3 : -0.3;
  }
  const wm::DetectResult r = wm::detect(polar, "k", at_pf(1e-8));
  CHECK(r.n == 0);
  CHECK(r.cells == 0);
  CHECK(r.z == 0.0);
  CHECK(r.threshold == 0.0);
  CHECK_FALSE(r.detected);

  wm::Band flat = sphere_band(100, 62);
  for (double& x : flat.w) x = 0.0;
  const wm::DetectResult f = wm::detect(flat, "k", at_pf(1e-8));
  CHECK(f.n > 80);
  CHECK(f.sigma == 0.0);
  CHECK(f.z == 0.0);
  CHECK_FALSE(f.detected);
}

TEST_CASE("results are bit-identical with 1 thread and with all threads") {
  const wm::Band host = sphere_band(30000, 71);
  wm::EmbedOptions eo;
  eo.gamma = 2e-4;
  auto run = [&](int threads) {
    wm::ThreadLimit limit(threads);
    wm::Band b = host;
    const wm::EmbedCounts c = wm::embed(b, "det", eo);
    const wm::Detector det(b, at_pf(1e-6));
    const wm::DetectResult r = det.detect("det");
    const wm::ScanResult s = wm::scan_random_keys(det, 5, 64);
    return std::make_tuple(b.w, c.marked, r.rho, r.z, r.threshold, s.z);
  };
  const auto one = run(1);
  const auto all = run(0);
  const std::vector<double>& w1 = std::get<0>(one);
  const std::vector<double>& wa = std::get<0>(all);
  REQUIRE(w1.size() == wa.size());
  CHECK(std::memcmp(w1.data(), wa.data(), w1.size() * sizeof(double)) == 0);
  CHECK(std::get<1>(one) == std::get<1>(all));
  CHECK(std::memcmp(&std::get<2>(one), &std::get<2>(all), sizeof(double)) == 0);
  CHECK(std::memcmp(&std::get<3>(one), &std::get<3>(all), sizeof(double)) == 0);
  CHECK(std::memcmp(&std::get<4>(one), &std::get<4>(all), sizeof(double)) == 0);
  CHECK(std::memcmp(std::get<5>(one).data(), std::get<5>(all).data(), 64 * sizeof(double)) == 0);
  MESSAGE("hardware threads: " << wm::hardware_threads());
}

TEST_CASE("bad P_f throws wm::UsageError naming the option") {
  const wm::Band band = sphere_band(100, 81);
  for (double pf : {0.0, 0.5, 0.7, -1e-3, 1.0, std::nan(""), HUGE_VAL}) {
    CHECK(usage_message([&] { wm::Detector d(band, at_pf(pf)); }).find("pf") != std::string::npos);
    CHECK(usage_message([&] { wm::detect(band, "k", at_pf(pf)); }).find("pf") != std::string::npos);
    CHECK(usage_message([&] { wm::z_threshold(pf); }).find("pf") != std::string::npos);
    CHECK(usage_message([&] { wm::bonferroni(pf, 3); }).find("pf") != std::string::npos);
  }
  CHECK(usage_message([&] { wm::bonferroni(1e-8, 0); }).find("tests") != std::string::npos);
}

TEST_CASE("bad gamma throws wm::UsageError naming the option, before any change") {
  for (double g : {-1e-4, -0.0 - 1e-300, std::nan(""), HUGE_VAL}) {
    wm::Band band = sphere_band(100, 82);
    const wm::Band before = band;
    wm::EmbedOptions eo;
    eo.gamma = g;
    CHECK(usage_message([&] { wm::embed(band, "k", eo); }).find("gamma") != std::string::npos);
    CHECK(band.w == before.w);
  }
  wm::Band band = sphere_band(100, 82);
  wm::EmbedOptions zero;
  zero.gamma = 0.0;  // allowed: a no-op
  const wm::Band before = band;
  CHECK_NOTHROW(wm::embed(band, "k", zero));
  CHECK(band.w == before.w);
}

TEST_CASE("map size 0 throws wm::UsageError in embedding and detection") {
  wm::Band band = sphere_band(100, 83);
  wm::EmbedOptions eo;
  eo.map.n_theta = 0;
  CHECK(usage_message([&] { wm::embed(band, "k", eo); }).find("map size") != std::string::npos);
  wm::DetectOptions o;
  o.map.n_phi = 0;
  CHECK(usage_message([&] { wm::Detector d(band, o); }).find("map size") != std::string::npos);
}

TEST_CASE("an empty key throws wm::UsageError in embedding and detection") {
  wm::Band band = sphere_band(100, 84);
  CHECK(usage_message([&] { wm::embed(band, "", wm::EmbedOptions{}); }).find("key") != std::string::npos);
  const wm::Detector d(band);
  CHECK(usage_message([&] { d.detect(""); }).find("key") != std::string::npos);
  CHECK(usage_message([&] { wm::scan_keys(d, {"a", ""}); }).find("key") != std::string::npos);
}

TEST_CASE("a band whose arrays do not match is refused with std::invalid_argument") {
  wm::Band band = sphere_band(10, 85);
  band.normals.pop_back();
  CHECK_THROWS_AS(wm::embed(band, "k", wm::EmbedOptions{}), std::invalid_argument);
  band.normals.clear();
  CHECK_NOTHROW(wm::Detector{band});  // detection does not need normals
  band.points.pop_back();
  CHECK_THROWS_AS(wm::Detector{band}, std::invalid_argument);
  band = sphere_band(10, 85);
  band.w.pop_back();
  CHECK_THROWS_AS(wm::Detector{band}, std::invalid_argument);
  std::vector<double> f(3, 1.0);
  std::vector<std::uint32_t> cells = {0, 1, 64800};
  CHECK_THROWS_AS(wm::Detector(f, cells), std::invalid_argument);
  cells.pop_back();
  CHECK_THROWS_AS(wm::Detector(f, cells), std::invalid_argument);
}
