// Tests of the position-only attacks (wm/attack.hpp), the portable random numbers
// (wm/random.hpp) and the wm-attack tool.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <set>

#include "test_support.hpp"
#include "wm/attack.hpp"
#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/random.hpp"
#include "wm/threads.hpp"

using wmtest::run;
using wmtest::tool;

namespace {

const double kPi = 3.14159265358979323846;

std::string q(const std::string& s) { return "'" + s + "'"; }
std::string sample() { return wmtest::source_dir() + "/data/cube_subd.obj"; }

std::uint64_t bits_of(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, 8);
  return b;
}

// FNV-1a over the bit patterns of the positions: pins outputs across releases and machines.
std::uint64_t hash_positions(const std::vector<double>& p) {
  std::uint64_t h = 1469598103934665603ull;
  for (double x : p) {
    std::uint64_t b = bits_of(x);
    for (int i = 0; i < 8; ++i) {
      h ^= (b >> (8 * i)) & 0xff;
      h *= 1099511628211ull;
    }
  }
  return h;
}

// Mean edge length by an independent route (a std::set of sorted pairs).
double reference_mean_edge(const wm::Mesh& m) {
  std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
  for (std::size_t f = 0; f < m.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) {
      std::uint32_t a = m.faces[3 * f + c], b = m.faces[3 * f + (c + 1) % 3];
      edges.insert(std::minmax(a, b));
    }
  double s = 0;
  for (auto& e : edges) {
    auto p = m.vertex(e.first), r = m.vertex(e.second);
    s += std::sqrt((p[0] - r[0]) * (p[0] - r[0]) + (p[1] - r[1]) * (p[1] - r[1]) + (p[2] - r[2]) * (p[2] - r[2]));
  }
  return s / double(edges.size());
}

using wmtest::noisy_torus;

double dist(const wm::Mesh& m, std::size_t i, std::size_t j) {
  auto a = m.vertex(i), b = m.vertex(j);
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

}  // namespace

// ---- random numbers -------------------------------------------------------------------------

TEST_CASE("random: SplitMix64 matches the reference outputs and random access matches the stream") {
  // Reference values of Vigna's splitmix64.c with state 0.
  wm::SplitMix64 r(0);
  CHECK(r.next() == 0xE220A8397B1DCDAFull);
  CHECK(r.next() == 0x6E789E6AA1B965F4ull);
  CHECK(r.next() == 0x06C45D188009454Full);
  wm::SplitMix64 s(12345);
  wmtest::Rng t(12345);  // the test suite's own independent copy
  for (std::uint64_t i = 0; i < 100; ++i) {
    std::uint64_t v = s.next();
    CHECK(v == wm::random_bits(12345, i));
    CHECK(v == t.next());
  }
}

TEST_CASE("random: conversions are exact and in range") {
  CHECK(wm::unit_from_bits(0) == 0.0);
  CHECK(wm::unit_from_bits(~0ull) == 1.0 - 0x1.0p-53);
  CHECK(wm::unit_open0_from_bits(0) == 0x1.0p-53);
  CHECK(wm::unit_open0_from_bits(~0ull) == 1.0);
  CHECK(wm::symmetric_from_bits(0) == -1.0 + 0x1.0p-52);
  CHECK(wm::symmetric_from_bits(~0ull) == 1.0 - 0x1.0p-52);
  // Symmetry: the bits b and ~b give opposite values.
  for (std::uint64_t i = 0; i < 1000; ++i) {
    std::uint64_t b = wm::random_bits(7, i);
    CHECK(wm::symmetric_from_bits(b) == -wm::symmetric_from_bits(~b));
  }
}

TEST_CASE("random: portable log and sin/cos agree with the C library to a few ulp and are exact where they must be") {
  wmtest::Rng rng(5);
  for (int i = 0; i < 20000; ++i) {
    double x = std::ldexp(0.5 + rng.uniform(), int(rng.uniform() * 200) - 100);
    double ref = std::log(x);
    CHECK(std::fabs(wm::portable_log(x) - ref) <= 4e-16 * std::max(1.0, std::fabs(ref)));
  }
  CHECK(wm::portable_log(1.0) == 0.0);
  CHECK(std::isnan(wm::portable_log(0.0)));
  CHECK(std::isnan(wm::portable_log(-1.0)));
  for (int i = 0; i < 20000; ++i) {
    double t = (rng.uniform() - 0.5) * 6;  // turns
    double s, c;
    wm::portable_sincos_turns(t, s, c);
    // Reference in long double so that its own rounding of 2π·t does not dominate.
    const long double x = 2 * 3.14159265358979323846264338327950288L * (long double)t;
    CHECK(std::fabs((long double)s - std::sin(x)) <= 6e-16L);
    CHECK(std::fabs((long double)c - std::cos(x)) <= 6e-16L);
  }
  double s, c;
  wm::portable_sincos_degrees(90, s, c);
  CHECK(s == 1.0);
  CHECK(c == 0.0);
  wm::portable_sincos_degrees(-180, s, c);
  CHECK(s == 0.0);
  CHECK(c == -1.0);
  wm::portable_sincos_degrees(270, s, c);
  CHECK(s == -1.0);
  CHECK(c == 0.0);
  // Golden bits: any change of the evaluation order shows here (and would change attack outputs).
  CHECK(bits_of(wm::portable_log(0.1)) == bits_of(-2.3025850929940455));
  wm::portable_sincos_degrees(22, s, c);
  CHECK(std::fabs(s - 0.374606593415912) < 1e-15);
}

TEST_CASE("random: gaussian variates have mean 0, variance 1 and kurtosis 3") {
  wm::SplitMix64 r(99);
  const int n = 200000;
  double m1 = 0, m2 = 0, m4 = 0;
  for (int i = 0; i < n; ++i) {
    double z = r.gaussian();
    m1 += z;
    m2 += z * z;
    m4 += z * z * z * z;
  }
  m1 /= n;
  m2 /= n;
  m4 /= n;
  // 5σ bounds: sd(mean) = 1/√n, sd(mean z²) = √(2/n), sd(mean z⁴) = √(96/n).
  CHECK(std::fabs(m1) < 5 / std::sqrt(n));
  CHECK(std::fabs(m2 - 1) < 5 * std::sqrt(2.0 / n));
  CHECK(std::fabs(m4 - 3) < 5 * std::sqrt(96.0 / n));
}

// ---- neighbourhoods -------------------------------------------------------------------------

TEST_CASE("attack: adjacency and mean edge length") {
  wm::Mesh g = wmtest::grid_patch(4);
  wm::VertexAdjacency adj = wm::vertex_adjacency(g);
  CHECK(adj.num_vertices() == 25);
  CHECK(adj.neighbours.size() == 2 * (4 * 5 * 2 + 16));  // 40 axis edges + 16 diagonals, both directions
  CHECK(adj.boundary_vertex(0));
  CHECK(adj.boundary_vertex(2));
  CHECK_FALSE(adj.boundary_vertex(12));
  // Corner 0: neighbours 1 (boundary), 5 (boundary), 6 (diagonal, two faces).
  std::vector<std::uint32_t> n0(adj.neighbours.begin() + adj.offsets[0], adj.neighbours.begin() + adj.offsets[1]);
  CHECK(n0 == std::vector<std::uint32_t>{1, 5, 6});
  CHECK(adj.edge_faces[adj.offsets[0]] == 1);
  CHECK(adj.edge_faces[adj.offsets[0] + 1] == 1);
  CHECK(adj.edge_faces[adj.offsets[0] + 2] == 2);
  for (const wmtest::TestMesh& t : wmtest::test_meshes()) {  // every category
    CAPTURE(t.name);
    CHECK(wm::mean_edge_length(t.mesh) == doctest::Approx(reference_mean_edge(t.mesh)).epsilon(1e-14));
  }
  wm::Mesh t = wmtest::torus(10, 10);
  wm::VertexAdjacency ta = wm::vertex_adjacency(t);
  for (std::size_t v = 0; v < t.num_vertices(); ++v) {
    CHECK_FALSE(ta.boundary_vertex(v));
    CHECK(ta.offsets[v + 1] - ta.offsets[v] == 6);
  }
}

// ---- smoothing ------------------------------------------------------------------------------

TEST_CASE("attack: Taubin on a valence-6 torus grid follows the transfer function (1-λk)(1-μk) exactly") {
  // On the N×N torus grid every vertex has the neighbours (±1,0), (0,±1), (1,1), (−1,−1), so the
  // Fourier mode f(i,j) = cos(2π(a·i + b·j)/N) is an eigenvector of the umbrella operator W with
  // eigenvalue (cos α + cos β + cos(α+β))/3, α = 2πa/N, β = 2πb/N; k = 1 − that is its
  // eigenvalue of I − W. Each Taubin iteration multiplies the mode by (1−λk)(1−μk).
  const int N = 24;
  wm::Mesh m = wmtest::torus(N, N);
  struct Mode {
    int a, b;
  };
  for (Mode mode : {Mode{1, 0}, Mode{2, 3}, Mode{5, -4}, Mode{12, 12}, Mode{0, 7}}) {
    const double al = 2 * kPi * mode.a / N, be = 2 * kPi * mode.b / N;
    const double k = 1 - (std::cos(al) + std::cos(be) + std::cos(al + be)) / 3;
    for (std::size_t i = 0; i < std::size_t(N); ++i)
      for (std::size_t j = 0; j < std::size_t(N); ++j) {
        double ph = 2 * kPi * (mode.a * double(i) + mode.b * double(j)) / N;
        m.set_vertex(i * N + j, {std::cos(ph), std::sin(ph), 0.25});
      }
    const wm::Mesh start = m;
    wm::TaubinOptions o;  // paper: λ = 0.6307, μ = −0.6352
    o.iterations = 10;
    wm::taubin_smooth(m, o);
    const double gain = std::pow((1 - o.lambda * k) * (1 - o.mu * k), o.iterations);
    CAPTURE(mode.a);
    CAPTURE(mode.b);
    CAPTURE(gain);
    double worst = 0;
    for (std::size_t v = 0; v < m.num_vertices(); ++v) {
      worst = std::max(worst, std::fabs(m.positions[3 * v] - gain * start.positions[3 * v]));
      worst = std::max(worst, std::fabs(m.positions[3 * v + 1] - gain * start.positions[3 * v + 1]));
      worst = std::max(worst, std::fabs(m.positions[3 * v + 2] - 0.25));  // k = 0: kept
    }
    CHECK(worst < 1e-12);
    // Laplacian smoothing: (1 − λk)^n.
    wm::Mesh l = start;
    wm::LaplacianOptions lo;
    lo.lambda = 0.3;
    lo.iterations = 7;
    wm::laplacian_smooth(l, lo);
    const double lgain = std::pow(1 - lo.lambda * k, lo.iterations);
    double lworst = 0;
    for (std::size_t i = 0; i < l.positions.size(); ++i)
      lworst = std::max(lworst, std::fabs(l.positions[i] - (i % 3 == 2 ? 0.25 : lgain * start.positions[i])));
    CHECK(lworst < 1e-12);
  }
}

TEST_CASE("attack: the boundary policy averages a boundary vertex over itself and its boundary neighbours") {
  wm::Mesh g = wmtest::grid_patch(4);
  wmtest::Rng rng(3);
  for (double& x : g.positions) x += 0.05 * (rng.uniform() - 0.5);
  const wm::Mesh before = g;
  wm::LaplacianOptions o;
  o.lambda = 0.5;
  o.iterations = 1;
  wm::laplacian_smooth(g, o);
  auto expect = [&](std::size_t v, std::vector<std::size_t> stencil) {
    for (int k = 0; k < 3; ++k) {
      double s = 0;
      for (std::size_t u : stencil) s += before.positions[3 * u + k];
      double x = before.positions[3 * v + k];
      CHECK(g.positions[3 * v + k] == doctest::Approx(x + 0.5 * (s / double(stencil.size()) - x)).epsilon(1e-15));
    }
  };
  expect(0, {0, 1, 5});                // corner: itself + its two boundary neighbours (not the diagonal 6)
  expect(2, {2, 1, 3});                // bottom edge: itself + 1 and 3 (not 7, 8)
  expect(12, {6, 7, 11, 13, 17, 18});  // interior: all six neighbours
}

TEST_CASE("attack: smoothing is bit-identical for any thread count and leaves isolated vertices") {
  wm::Mesh m = noisy_torus(80, 4);                   // 6400 vertices: several parallel blocks
  m.positions.insert(m.positions.end(), {5, 6, 7});  // an unreferenced vertex
  wm::Mesh a = m, b = m;
  {
    wm::ThreadLimit one(1);
    wm::taubin_smooth(a, wm::TaubinOptions{});
  }
  wm::taubin_smooth(b, wm::TaubinOptions{});
  CHECK(a.positions == b.positions);
  CHECK(a.positions != m.positions);
  CHECK(a.vertex(a.num_vertices() - 1) == std::array<double, 3>{5, 6, 7});
}

// ---- noise ----------------------------------------------------------------------------------

TEST_CASE("attack: uniform noise stays within A·l and has the statistics of U(-A·l, A·l)") {
  for (wm::NoiseScale scale : {wm::NoiseScale::edge, wm::NoiseScale::centroid}) {
    wm::Mesh m = noisy_torus(64, 2), before = m;
    wm::NoiseOptions o;
    o.amplitude = 0.1;
    o.relative_to = scale;
    o.seed = 17;
    const double l = wm::add_noise(m, o);
    const double expected_l =
        scale == wm::NoiseScale::edge ? reference_mean_edge(before) : wm::mean_centroid_distance(before);
    CHECK(l == doctest::Approx(expected_l).epsilon(1e-13));
    const double a = o.amplitude * l;
    const std::size_t n = m.positions.size();
    double mean = 0, sq = 0, top = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double d = (m.positions[i] - before.positions[i]) / a;
      top = std::max(top, std::fabs(d));
      mean += d;
      sq += d * d;
    }
    mean /= double(n);
    sq /= double(n);
    CHECK(top <= 1.0 + 1e-9);
    CHECK(top > 0.999);  // the whole interval is used
    // 5σ: sd(mean) = 1/√(3n); E[u²] = 1/3, sd(mean u²) = √(4/45/n).
    CHECK(std::fabs(mean) < 5 / std::sqrt(3.0 * double(n)));
    CHECK(std::fabs(sq - 1.0 / 3) < 5 * std::sqrt(4.0 / 45 / double(n)));
  }
}

TEST_CASE("attack: gaussian noise has σ = A·l") {
  wm::Mesh m = noisy_torus(64, 2), before = m;
  wm::NoiseOptions o;
  o.amplitude = 0.05;
  o.distribution = wm::NoiseDistribution::gaussian;
  const double a = o.amplitude * wm::add_noise(m, o);
  const std::size_t n = m.positions.size();
  double mean = 0, sq = 0, q4 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double d = (m.positions[i] - before.positions[i]) / a;
    mean += d;
    sq += d * d;
    q4 += d * d * d * d;
  }
  mean /= double(n);
  sq /= double(n);
  q4 /= double(n);
  CHECK(std::fabs(mean) < 5 / std::sqrt(double(n)));
  CHECK(std::fabs(sq - 1) < 5 * std::sqrt(2.0 / double(n)));
  CHECK(std::fabs(q4 - 3) < 5 * std::sqrt(96.0 / double(n)));  // a uniform would give 1.8
}

TEST_CASE("attack: the same seed gives identical bits, another seed others, any thread count the same") {
  wm::Mesh m = noisy_torus(64, 9);
  for (wm::NoiseDistribution dist : {wm::NoiseDistribution::uniform, wm::NoiseDistribution::gaussian}) {
    wm::NoiseOptions o;
    o.amplitude = 0.2;
    o.distribution = dist;
    o.seed = 3;
    wm::Mesh a = m, b = m, c = m;
    {
      wm::ThreadLimit one(1);
      wm::add_noise(a, o);
    }
    wm::add_noise(b, o);
    o.seed = 4;
    wm::add_noise(c, o);
    CHECK(a.positions == b.positions);
    CHECK(a.positions != c.positions);
  }
  wm::SimilarityOptions s;
  s.seed = 8;
  wm::Mesh a = m, b = m;
  wm::similarity(a, s);
  wm::similarity(b, s);
  CHECK(a.positions == b.positions);
}

TEST_CASE("attack: golden outputs (same bits on every machine and in every release)") {
  wm::Mesh m = wmtest::icosahedron();
  wm::NoiseOptions o;
  o.amplitude = 0.1;
  o.seed = 3;
  wm::add_noise(m, o);
  const std::uint64_t h1 = hash_positions(m.positions);
  o.distribution = wm::NoiseDistribution::gaussian;
  wm::add_noise(m, o);
  const std::uint64_t h2 = hash_positions(m.positions);
  wm::rotate(m, wm::RotateOptions{22, 11, 5, wm::Pivot::origin});
  wm::similarity(m, wm::SimilarityOptions{});
  const std::uint64_t h3 = hash_positions(m.positions);
  CAPTURE(h1);
  CAPTURE(h2);
  CAPTURE(h3);
  CHECK(h1 == 0x45725d1e6cbc5c27ull);
  CHECK(h2 == 0x6f2284630dcab877ull);
  CHECK(h3 == 0xe831fa910bc10f1bull);
}

// ---- quantization ---------------------------------------------------------------------------

TEST_CASE("attack: quantize leaves at most 2^R values per axis, within half a step") {
  for (int bits : {1, 3, 7, 11}) {
    wm::Mesh m = noisy_torus(40, 5), before = m;
    wm::quantize(m, wm::QuantizeOptions{bits});
    for (int k = 0; k < 3; ++k) {
      std::set<double> values;
      double lo = 1e300, hi = -1e300;
      for (std::size_t v = 0; v < before.num_vertices(); ++v) {
        lo = std::min(lo, before.positions[3 * v + k]);
        hi = std::max(hi, before.positions[3 * v + k]);
      }
      const double step = (hi - lo) / (std::ldexp(1.0, bits) - 1);
      double worst = 0;
      for (std::size_t v = 0; v < m.num_vertices(); ++v) {
        values.insert(m.positions[3 * v + k]);
        worst = std::max(worst, std::fabs(m.positions[3 * v + k] - before.positions[3 * v + k]));
      }
      CAPTURE(bits);
      CHECK(values.size() <= (std::size_t(1) << bits));
      CHECK(worst <= 0.5 * step * (1 + 1e-9));
      CHECK(*values.begin() == lo);                                     // the box's minimum is a grid value
      if (bits <= 3) CHECK(values.size() == (std::size_t(1) << bits));  // and every level is used
    }
  }
  wm::Mesh flat = wmtest::grid_patch(3);  // z has zero extent: unchanged
  wm::quantize(flat, wm::QuantizeOptions{2});
  for (std::size_t v = 0; v < flat.num_vertices(); ++v) CHECK(flat.positions[3 * v + 2] == 0.0);
}

// ---- global transforms ----------------------------------------------------------------------

TEST_CASE("attack: rotate composes x, then y, then z, exactly at right angles") {
  wm::Mesh m;
  m.positions = {0, 1, 0, 1, 0, 0};
  wm::rotate(m, wm::RotateOptions{90, 90, 0, wm::Pivot::origin});
  // Rx(90): (0,1,0) → (0,0,1); Ry(90): (0,0,1) → (1,0,0). The reverse order would give (0,0,1).
  CHECK(m.vertex(0) == std::array<double, 3>{1, 0, 0});
  // (1,0,0): Rx leaves it, Ry(90) takes it to (0,0,−1).
  CHECK(m.vertex(1) == std::array<double, 3>{0, 0, -1});
  wm::Mesh z;
  z.positions = {1, 0, 0};
  wm::rotate(z, wm::RotateOptions{0, 0, 90, wm::Pivot::origin});
  CHECK(z.vertex(0) == std::array<double, 3>{0, 1, 0});
}

TEST_CASE("attack: rotation about the centroid keeps it, scale about origin/centroid, translate") {
  wm::Mesh m = noisy_torus(16, 6);
  for (auto& x : m.positions) x += 3;
  const auto c0 = wm::vertex_centroid(m);
  wm::Mesh r = m;
  wm::rotate(r, wm::RotateOptions{30, -40, 50, wm::Pivot::centroid});
  const auto c1 = wm::vertex_centroid(r);
  for (int k = 0; k < 3; ++k) CHECK(c1[k] == doctest::Approx(c0[k]).epsilon(1e-13));
  CHECK(dist(r, 0, 7) == doctest::Approx(dist(m, 0, 7)).epsilon(1e-13));
  wm::Mesh s = m;
  wm::scale(s, wm::ScaleOptions{2.0, wm::Pivot::origin});
  for (std::size_t i = 0; i < s.positions.size(); ++i) CHECK(s.positions[i] == 2 * m.positions[i]);
  wm::Mesh sc = m;
  wm::scale(sc, wm::ScaleOptions{0.5, wm::Pivot::centroid});
  const auto c2 = wm::vertex_centroid(sc);
  for (int k = 0; k < 3; ++k) CHECK(c2[k] == doctest::Approx(c0[k]).epsilon(1e-13));
  CHECK(dist(sc, 3, 9) == doctest::Approx(0.5 * dist(m, 3, 9)).epsilon(1e-13));
  wm::Mesh t = m;
  wm::translate(t, wm::TranslateOptions{{1, -2, 0.5}});
  for (std::size_t v = 0; v < t.num_vertices(); ++v) {
    CHECK(t.positions[3 * v] == m.positions[3 * v] + 1);
    CHECK(t.positions[3 * v + 1] == m.positions[3 * v + 1] - 2);
    CHECK(t.positions[3 * v + 2] == m.positions[3 * v + 2] + 0.5);
  }
}

TEST_CASE("attack: similarity keeps distance ratios, is a proper rotation, and respects its ranges") {
  wm::Mesh m = noisy_torus(20, 7);
  const double diag = wm::bbox_diagonal(m);
  std::set<double> scales;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    wm::Mesh s = m;
    wm::SimilarityOptions o;
    o.seed = seed;
    const wm::SimilarityTransform t = wm::similarity(s, o);
    CHECK(t.scale >= 0.5);
    CHECK(t.scale <= 2.0);
    scales.insert(t.scale);
    const auto& qq = t.rotation;
    CHECK(qq[0] * qq[0] + qq[1] * qq[1] + qq[2] * qq[2] + qq[3] * qq[3] == doctest::Approx(1.0).epsilon(1e-14));
    const auto& M = t.transform.matrix;
    const double det =
        M[0] * (M[4] * M[8] - M[5] * M[7]) - M[1] * (M[3] * M[8] - M[5] * M[6]) + M[2] * (M[3] * M[7] - M[4] * M[6]);
    CHECK(det == doctest::Approx(t.scale * t.scale * t.scale).epsilon(1e-12));  // no reflection
    for (int k = 0; k < 3; ++k) CHECK(std::fabs(t.transform.offset[k]) <= diag);
    wmtest::Rng rng(seed);
    for (int p = 0; p < 50; ++p) {
      std::size_t i = std::size_t(rng.uniform() * double(m.num_vertices()));
      std::size_t j = std::size_t(rng.uniform() * double(m.num_vertices()));
      if (i == j) continue;
      CHECK(dist(s, i, j) / dist(m, i, j) == doctest::Approx(t.scale).epsilon(1e-12));
    }
  }
  CHECK(scales.size() == 20);
}

// ---- validation and chains ------------------------------------------------------------------

TEST_CASE("attack: out-of-range options are UsageError, a mesh without edges is InputError naming the file") {
  wm::Mesh m = wmtest::icosahedron();
  auto usage = [&](const wm::Attack& a) {
    CAPTURE(wm::attack_name(a));
    CHECK_THROWS_AS(wm::validate_attack(a), wm::UsageError);
    wm::Mesh c = m;
    CHECK_THROWS_AS(wm::apply_attack(c, a), wm::UsageError);
    CHECK(c.positions == m.positions);  // nothing was done
  };
  usage(wm::NoiseOptions{-0.1});
  usage(wm::NoiseOptions{std::nan("")});
  usage(wm::TaubinOptions{0.5, -0.53, -1});
  usage(wm::TaubinOptions{0.5, std::nan(""), 3});
  usage(wm::LaplacianOptions{0.03, 2000000});
  usage(wm::QuantizeOptions{0});
  usage(wm::QuantizeOptions{33});
  usage(wm::RotateOptions{std::nan(""), 0, 0});
  usage(wm::ScaleOptions{0.0});
  usage(wm::TranslateOptions{{0, HUGE_VAL, 0}});
  usage(wm::SimilarityOptions{0, 2.0, 1.0});
  usage(wm::SimilarityOptions{0, 0.0, 1.0});
  wm::Mesh points;
  points.positions = {0, 0, 0, 1, 1, 1};
  try {
    wm::add_noise(points, wm::NoiseOptions{0.1}, "pts.obj");
    FAIL("no exception");
  } catch (const wm::InputError& e) {
    CHECK(std::string(e.what()).rfind("pts.obj:", 0) == 0);
    CHECK(std::string(e.what()).find("edge") != std::string::npos);
  }
  wm::NoiseOptions centroid{0.1};
  centroid.relative_to = wm::NoiseScale::centroid;
  CHECK_NOTHROW(wm::add_noise(points, centroid, "pts.obj"));  // defined without edges
}

TEST_CASE("attack: apply_attack runs each attack and reports its parameters") {
  wm::Mesh m = noisy_torus(16, 1);
  std::vector<wm::Attack> chain = {wm::TaubinOptions{}, wm::NoiseOptions{0.1}, wm::RotateOptions{22, 11, 0}};
  wm::Mesh direct = m;
  wm::taubin_smooth(direct, wm::TaubinOptions{});
  wm::add_noise(direct, wm::NoiseOptions{0.1});
  wm::rotate(direct, wm::RotateOptions{22, 11, 0});
  std::vector<std::string> names;
  for (const auto& a : chain) {
    wm::AttackReport r = wm::apply_attack(m, a);
    names.push_back(r.name);
    if (r.name == "noise") {
      CHECK(r.numbers.size() >= 3);
      CHECK(r.numbers[1].first == "scale_length");
      CHECK(r.numbers[1].second > 0);
    }
  }
  CHECK(names == std::vector<std::string>{"taubin", "noise", "rotate"});
  CHECK(m.positions == direct.positions);
}

// ---- the tool -------------------------------------------------------------------------------

TEST_CASE("wm-attack: help lists every attack, usage errors exit 2") {
  auto h = run(tool("wm-attack") + " --help");
  CHECK(h.status == 0);
  for (const char* a : {"noise", "taubin", "laplacian", "quantize", "rotate", "scale", "translate", "similarity",
                        "crop", "reorder", "subdivide", "simplify", "draco", "chain"})
    CHECK(h.out.find(std::string("  ") + a + " ") != std::string::npos);
  CHECK(h.out.find("planned") == std::string::npos);
  // The topology attacks' required options (their behaviour: tests/test_rewrite.cpp).
  CHECK(run(tool("wm-attack") + " crop " + q(sample()) + " -o /dev/null").status == 2);  // --fraction missing
  CHECK(run(tool("wm-attack") + " crop --fraction 0.1 --axis w " + q(sample()) + " -o /dev/null").status == 2);
  CHECK(run(tool("wm-attack") + " simplify " + q(sample()) + " -o /dev/null").status == 2);  // --ratio missing
  CHECK(run(tool("wm-attack") + " subdivide --levels 9 " + q(sample()) + " -o /dev/null").status == 2);
  CHECK(run(tool("wm-attack") + " " + q(sample())).status == 2);        // no attack
  CHECK(run(tool("wm-attack") + " noise " + q(sample())).status == 2);  // --amplitude missing
  CHECK(run(tool("wm-attack") + " noise --amplitude -1 " + q(sample())).status == 2);
  CHECK(run(tool("wm-attack") + " quantize --bits 40 " + q(sample())).status == 2);
  CHECK(run(tool("wm-attack") + " translate --by 1,2 " + q(sample())).status == 2);
  CHECK(run(tool("wm-attack") + " noise --amplitude 0.1 --relative-to face " + q(sample())).status == 2);
  auto c = run(tool("wm-attack") + " chain \"noise --amp 0.1\" " + q(sample()));
  CHECK(c.status == 2);
  CHECK(c.err.find("chain step 1") != std::string::npos);
  CHECK(run(tool("wm-attack") + " chain " + q(sample())).status == 2);  // no step
  auto v = run(tool("wm-attack") + " --version");
  CHECK(v.status == 0);
  CHECK(v.out.rfind("wm-attack ", 0) == 0);
}

TEST_CASE("wm-attack: input and output errors exit 3 and 4") {
  auto r = run(tool("wm-attack") + " taubin /nonexistent/m.obj -o /tmp/never.obj");
  CHECK(r.status == 3);
  // One line naming the file; the reason may follow (e.g. the system's "(No such file or directory)").
  CHECK(r.err.rfind("wm-attack: error: /nonexistent/m.obj: cannot open file", 0) == 0);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  std::string dir = wmtest::temp_dir();
  // A .wmc stream is refused with a clear message.
  auto n = run(tool("wm-normalize") + " " + q(sample()) + " -o " + q(dir + "/s.wmc"));
  REQUIRE(n.status == 0);
  auto w = run(tool("wm-attack") + " taubin " + q(dir + "/s.wmc") + " -o " + q(dir + "/x.obj"));
  CHECK(w.status == 3);
  CHECK(w.err.find(".wmc stream is not a mesh file") != std::string::npos);
  CHECK_FALSE(wmtest::file_exists(dir + "/x.obj"));
  auto o = run(tool("wm-attack") + " taubin " + q(sample()) + " -o /nonexistent-dir/x.obj");
  CHECK(o.status == 4);
  // A mesh with no edges cannot take edge-relative noise: input error, nothing written.
  wmtest::write_text(dir + "/pts.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n");
  auto p = run(tool("wm-attack") + " noise --amplitude 0.1 " + q(dir + "/pts.off") + " -o " + q(dir + "/y.off"));
  CHECK(p.status == 3);
  CHECK(p.err.rfind("wm-attack: error: " + dir + "/pts.off:", 0) == 0);
  CHECK_FALSE(wmtest::file_exists(dir + "/y.off"));
}

TEST_CASE("wm-attack: a pipe of three attacks equals one chain, byte for byte, other data is kept") {
  std::string dir = wmtest::temp_dir();
  auto p =
      run("cat " + q(sample()) + " | " + tool("wm-attack") + " taubin --iterations 5 | " + tool("wm-attack") +
          " noise --amplitude 0.1 --seed 3 | " + tool("wm-attack") + " rotate --x 22 --y 11 > " + q(dir + "/pipe.obj"));
  REQUIRE(p.status == 0);
  auto c = run(tool("wm-attack") +
               " chain \"taubin --iterations 5\" \"noise --amplitude 0.1 --seed 3\" \"rotate --x 22 --y 11\" " +
               q(sample()) + " -o " + q(dir + "/chain.obj"));
  REQUIRE(c.status == 0);
  auto a = wmtest::read_bytes(dir + "/pipe.obj"), b = wmtest::read_bytes(dir + "/chain.obj");
  CHECK(a == b);
  wm::Document in = wm::read_document_file(sample()), out = wm::read_document_file(dir + "/chain.obj");
  CHECK(out.mesh.faces == in.mesh.faces);
  CHECK(out.mesh.positions != in.mesh.positions);
  // Every line other than the vertex lines is unchanged.
  auto other_lines = [](const std::vector<std::uint8_t>& bytes) {
    std::string s(bytes.begin(), bytes.end()), line, kept;
    std::size_t start = 0;
    while (start < s.size()) {
      std::size_t end = s.find('\n', start);
      if (end == std::string::npos) end = s.size();
      line = s.substr(start, end - start);
      if (line.rfind("v ", 0) != 0) kept += line + "\n";
      start = end + 1;
    }
    return kept;
  };
  CHECK(other_lines(a) == other_lines(wmtest::read_bytes(sample())));
}

TEST_CASE("wm-attack: seeds and threads: same seed same bytes, other seed other bytes") {
  std::string dir = wmtest::temp_dir();
  auto go = [&](const std::string& args, const std::string& out) {
    auto r = run(tool("wm-attack") + " " + args + " " + q(sample()) + " -o " + q(dir + "/" + out));
    REQUIRE(r.status == 0);
    return wmtest::read_bytes(dir + "/" + out);
  };
  auto a = go("noise --amplitude 0.2 --seed 5 --threads 1", "a.obj");
  auto b = go("--threads 2 noise --seed 5 --amplitude 0.2", "b.obj");
  auto c = go("noise --amplitude 0.2 --seed 6", "c.obj");
  CHECK(a == b);
  CHECK(a != c);
  auto g1 = go("noise --amplitude 0.2 --distribution gaussian --relative-to centroid", "g1.ply");
  auto g2 = go("noise --amplitude 0.2 --distribution gaussian --relative-to centroid", "g2.ply");
  CHECK(g1 == g2);
  CHECK(g1.size() > 4);
  CHECK(std::string(g1.begin(), g1.begin() + 3) == "ply");  // -o extension chooses the format
  auto s1 = go("similarity --seed 1", "s1.obj");
  auto s2 = go("similarity --seed 2", "s2.obj");
  CHECK(s1 != s2);
}

TEST_CASE("wm-attack: --json reports the attacks") {
  std::string dir = wmtest::temp_dir();
  auto r = run(tool("wm-attack") + " --json chain --seed 9 \"taubin --iterations 2\" \"noise --amplitude 0.05\" " +
               q(sample()) + " -o " + q(dir + "/o.obj"));
  REQUIRE(r.status == 0);
  auto j = nlohmann::json::parse(r.out);
  CHECK(j["tool"] == "wm-attack");
  CHECK(j["file"] == sample());
  REQUIRE(j["attacks"].size() == 2);
  CHECK(j["attacks"][0]["attack"] == "taubin");
  CHECK(j["attacks"][0]["iterations"] == 2);
  CHECK(j["attacks"][1]["attack"] == "noise");
  CHECK(j["attacks"][1]["seed"] == 10);  // chain seed 9 + step index 1
  CHECK(j["attacks"][1]["scale_length"].get<double>() > 0);
  // --json on stdout together with the mesh on stdout is refused.
  CHECK(run(tool("wm-attack") + " --json taubin " + q(sample()) + " > /dev/null").status == 2);
}

TEST_CASE("wm-attack: glTF binary through a pipe keeps its format and everything but positions") {
  REQUIRE(wmtest::have_shared_data());
  const std::string duck = wmtest::shared_data() + "/gltf-draco-testdata/Duck/glTF-Binary/Duck.glb";
  std::string dir = wmtest::temp_dir();
  auto r = run(tool("wm-attack") + " taubin --iterations 3 < " + q(duck) + " | " + tool("wm-attack") +
               " rotate --z 90 > " + q(dir + "/duck.glb"));
  REQUIRE(r.status == 0);
  auto bytes = wmtest::read_bytes(dir + "/duck.glb");
  REQUIRE(bytes.size() > 12);
  CHECK(std::string(bytes.begin(), bytes.begin() + 4) == "glTF");
  wm::Document in = wm::read_document_file(duck), out = wm::read_document_file(dir + "/duck.glb");
  CHECK(out.mesh.faces == in.mesh.faces);
  CHECK(out.mesh.num_vertices() == in.mesh.num_vertices());
  CHECK(out.mesh.positions != in.mesh.positions);
}
