// Lazy polyhedral wavelet (wm/wavelet.hpp; paper eqs. 1-4) and midpoint subdivision
// (wm/subdivide.hpp).
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <vector>

#include "test_support.hpp"
#include "wm/error.hpp"
#include "wm/hierarchy.hpp"
#include "wm/mesh.hpp"
#include "wm/subdivide.hpp"
#include "wm/threads.hpp"
#include "wm/wavelet.hpp"

namespace {

using wm::Hierarchy;
using wm::Mesh;
using U32 = std::uint32_t;

using wmtest::detailed;

double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

std::vector<std::array<double, 3>> sorted_points(const std::vector<double>& p) {
  std::vector<std::array<double, 3>> v(p.size() / 3);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = {p[3 * i], p[3 * i + 1], p[3 * i + 2]};
  std::sort(v.begin(), v.end());
  return v;
}

// The semi-regular meshes of the test table (closed and with boundary, J = 2 to 4).
std::vector<Mesh> test_meshes() {
  std::vector<Mesh> out;
  for (const wmtest::TestMesh* t : wmtest::test_meshes(wmtest::kSemiRegular)) out.push_back(t->mesh);
  return out;
}

}  // namespace

TEST_CASE("subdivide_midpoint: the reference split, deterministic order, attributes, known hierarchy") {
  const Mesh ico = wmtest::icosahedron();
  Mesh a = wm::subdivide_midpoint(ico, 1);
  Mesh b = wmtest::subdivide_midpoint_simple(ico);
  CHECK(a.faces == b.faces);
  CHECK(a.positions == b.positions);
  Mesh three = wm::subdivide_midpoint(ico, 3);
  CHECK(three.positions == wmtest::subdivide_midpoint_simple(wmtest::subdivide_midpoint_simple(b)).positions);
  CHECK(three.num_faces() == 20 * 64);
  CHECK(three.num_vertices() == 642);  // V^0 + E^0·(4^3 − 1)/3 (docs/algorithms.md §1.1)
  CHECK(wm::subdivide_midpoint(ico, 0).faces == ico.faces);

  // Unreferenced vertices are carried; attributes are interpolated like the positions.
  Mesh g = wmtest::grid_patch(2);
  g.positions.insert(g.positions.end(), {5, 5, 5});
  std::vector<wm::VertexAttribute> attrs(2);
  attrs[0].components = 2;
  attrs[1].components = 4;
  for (std::size_t v = 0; v < g.num_vertices(); ++v) {
    attrs[0].values.insert(attrs[0].values.end(), {g.positions[3 * v], 2 * g.positions[3 * v + 1]});
    attrs[1].values.insert(attrs[1].values.end(), {double(v), 1.0, 0.5, -double(v)});
  }
  Hierarchy known;
  Mesh s = wm::subdivide_midpoint(g, 2, &attrs, &known);
  CHECK(s.positions[3 * 9] == 5.0);
  REQUIRE(attrs[0].values.size() == 2 * s.num_vertices());
  REQUIRE(attrs[1].values.size() == 4 * s.num_vertices());
  for (std::size_t v = 0; v < s.num_vertices(); ++v) {
    if (v == 9) continue;
    CHECK(attrs[0].values[2 * v] == s.positions[3 * v]);
    CHECK(attrs[0].values[2 * v + 1] == 2 * s.positions[3 * v + 1]);
  }
  REQUIRE(known.depth() == 2);
  CHECK(known.num_vertices == s.num_vertices());
  wm::validate_hierarchy(known, "known");
  for (int l = 0; l < 2; ++l) {
    const wm::HierarchyLevel& L = known.levels[l];
    for (std::size_t i = 0; i < L.odd.size(); ++i)
      for (int d = 0; d < 4; ++d)
        CHECK(attrs[1].values[4 * L.odd[i] + d] ==
              0.5 * (attrs[1].values[4 * L.parents[2 * i] + d] + attrs[1].values[4 * L.parents[2 * i + 1] + d]));
  }
  // New vertices follow the first appearance of their edge: face 0 = (0, 1, 4) gives 10, 11, 12.
  CHECK(known.levels[0].odd[0] == 10);
  CHECK(known.levels[0].parents[0] == 0);
  CHECK(known.levels[0].parents[1] == 1);
  // The recovered hierarchy is the known one (grid_patch(2) is itself one split of 2 triangles).
  Hierarchy rec = wm::recover_hierarchy(s, [] {
    wm::HierarchyOptions o;
    o.max_levels = 2;
    return o;
  }());
  REQUIRE(rec.depth() == 2);
  for (int l = 0; l < 2; ++l) {
    CHECK(rec.levels[l].odd == known.levels[l].odd);
    CHECK(rec.levels[l].parents == known.levels[l].parents);
  }

  SUBCASE("bad arguments") {
    CHECK_THROWS_AS(wm::subdivide_midpoint(ico, -1), wm::UsageError);
    std::vector<wm::VertexAttribute> wrong(1);
    wrong[0].components = 3;
    wrong[0].values.assign(5, 0.0);
    CHECK_THROWS_AS(wm::subdivide_midpoint(ico, 1, &wrong), wm::UsageError);
    Mesh bad = ico;
    bad.faces[7] = 12;
    try {
      (void)wm::subdivide_midpoint(bad, 1);
      FAIL("no throw");
    } catch (const wm::InputError& e) {
      CHECK(e.place() == "face 2");
    }
  }
}

TEST_CASE("perfect reconstruction: analysis then synthesis within 1e-12 of the bbox diagonal") {
  for (const Mesh& m : test_meshes()) {
    Hierarchy h = wm::recover_hierarchy(m);
    REQUIRE(h.depth() >= 2);
    wm::Wavelets w = wm::analyze_lazy(h, m.positions);
    REQUIRE(w.levels.size() == std::size_t(h.depth()));
    for (int l = 0; l < h.depth(); ++l) CHECK(w.levels[l].size() == 3 * h.levels[l].num_odd());
    // Start from garbage at every odd vertex: synthesis must rebuild all of them.
    std::vector<double> p = m.positions;
    for (const wm::HierarchyLevel& L : h.levels)
      for (U32 v : L.odd)
        for (int d = 0; d < 3; ++d) p[3 * v + d] = 1e3;
    wm::synthesize_lazy(h, w, p);
    const double diag = wm::bbox_diagonal(m);
    CHECK(max_abs_diff(p, m.positions) <= 1e-12 * diag);
    // Partial synthesis from level l gives the same positions.
    for (int from = 0; from <= h.depth(); ++from) {
      std::vector<double> q = m.positions;
      for (int l = from; l < h.depth(); ++l)
        for (U32 v : h.levels[l].odd)
          for (int d = 0; d < 3; ++d) q[3 * v + d] = -7.0;
      wm::synthesize_lazy(h, w, q, from);
      CHECK(max_abs_diff(q, m.positions) <= 1e-12 * diag);
    }
    // Each coefficient is the vector from its parent-edge midpoint to its odd vertex.
    const wm::HierarchyLevel& L = h.levels.back();
    for (std::size_t i = 0; i < L.odd.size(); i += 97)
      for (int d = 0; d < 3; ++d)
        CHECK(w.levels.back()[3 * i + d] ==
              m.positions[3 * L.odd[i] + d] -
                  0.5 * (m.positions[3 * L.parents[2 * i] + d] + m.positions[3 * L.parents[2 * i + 1] + d]));
  }
}

TEST_CASE("synthesis of zero coefficients is midpoint subdivision") {
  for (const Mesh& m : test_meshes()) {
    Hierarchy h = wm::recover_hierarchy(m);
    REQUIRE(h.depth() >= 2);
    wm::Wavelets zero;
    for (const wm::HierarchyLevel& L : h.levels) zero.levels.emplace_back(3 * L.num_odd(), 0.0);
    std::vector<double> p = wm::synthesized_lazy(h, zero, m.positions);
    Mesh base = wm::level_mesh(h, m, 0);
    Mesh sub = wm::subdivide_midpoint(base, h.depth());
    CHECK(sorted_points(sub.positions) == sorted_points(p));  // bit-identical, up to vertex order
    // And the analysis of a midpoint-subdivided mesh is exactly zero.
    Mesh plain = m;
    plain.positions = p;
    wm::Wavelets w = wm::analyze_lazy(h, plain.positions);
    for (const std::vector<double>& lv : w.levels)
      CHECK(std::all_of(lv.begin(), lv.end(), [](double x) { return x == 0.0; }));
  }
}

TEST_CASE("affine covariance: the coefficients of A·x + t are A·(coefficients)") {
  const double A[3][3] = {{0.8, -1.3, 0.25}, {0.4, 0.9, -2.1}, {1.7, 0.05, 0.6}};
  const double t[3] = {12.5, -3.25, 0.875};
  for (const Mesh& m : test_meshes()) {
    Hierarchy h = wm::recover_hierarchy(m);
    Mesh mt = m;
    for (std::size_t v = 0; v < m.num_vertices(); ++v)
      for (int r = 0; r < 3; ++r) {
        double s = t[r];
        for (int c = 0; c < 3; ++c) s += A[r][c] * m.positions[3 * v + c];
        mt.positions[3 * v + r] = s;
      }
    // Connectivity alone decides a unique hierarchy: the same for both (an ambiguous level's
    // energy-based choice may change under a non-similarity map, so those are not compared).
    Hierarchy ht = wm::recover_hierarchy(mt);
    REQUIRE(ht.depth() >= 2);
    for (int s = 0; s < 2; ++s) {
      const std::size_t l = std::size_t(h.depth() - 1 - s), lt = std::size_t(ht.depth() - 1 - s);
      if (h.reports[l].components[0].candidates == 1) CHECK(ht.levels[lt].odd == h.levels[l].odd);
    }
    wm::Wavelets w = wm::analyze_lazy(h, m.positions), wt = wm::analyze_lazy(h, mt.positions);
    for (int l = 0; l < h.depth(); ++l) {
      std::vector<double> aw(w.levels[l].size());
      double scale = 0;
      for (std::size_t i = 0; i < aw.size() / 3; ++i)
        for (int r = 0; r < 3; ++r) {
          double s = 0;
          for (int c = 0; c < 3; ++c) s += A[r][c] * w.levels[l][3 * i + c];
          aw[3 * i + r] = s;
          scale = std::max(scale, std::abs(s));
        }
      REQUIRE(scale > 0);
      CHECK(max_abs_diff(aw, wt.levels[l]) <= 1e-12 * scale);
    }
  }
}

TEST_CASE("determinism: identical hierarchy and bit-identical coefficients with 1 thread and all") {
  const Mesh m = detailed(detailed(wmtest::icosahedron(), 3, 0.05, 4), 3, 0.002, 5);  // 81920 faces
  Hierarchy h1, hn;
  wm::Wavelets w1, wn;
  std::vector<double> p1, pn;
  {
    wm::ThreadLimit one(1);
    h1 = wm::recover_hierarchy(m);
    w1 = wm::analyze_lazy(h1, m.positions);
    p1 = wm::synthesized_lazy(h1, w1, m.positions);
  }
  hn = wm::recover_hierarchy(m);
  wn = wm::analyze_lazy(hn, m.positions);
  pn = wm::synthesized_lazy(hn, wn, m.positions);
  REQUIRE(h1.depth() == 6);
  REQUIRE(hn.depth() == h1.depth());
  for (int l = 0; l < h1.depth(); ++l) {
    CHECK(h1.levels[l].odd == hn.levels[l].odd);
    CHECK(h1.levels[l].parents == hn.levels[l].parents);
    CHECK(h1.levels[l].faces == hn.levels[l].faces);
    REQUIRE(w1.levels[l].size() == wn.levels[l].size());
    CHECK(std::memcmp(w1.levels[l].data(), wn.levels[l].data(), w1.levels[l].size() * sizeof(double)) == 0);
  }
  CHECK(std::memcmp(p1.data(), pn.data(), p1.size() * sizeof(double)) == 0);
  MESSAGE("determinism checked with 1 and " << wm::hardware_threads() << " threads");
}

TEST_CASE("wavelet calls reject inconsistent sizes") {
  const Mesh m = detailed(wmtest::icosahedron(), 2, 0.05, 6);
  Hierarchy h = wm::recover_hierarchy(m);
  std::vector<double> shorter(m.positions.begin(), m.positions.end() - 3);
  CHECK_THROWS_AS(wm::analyze_lazy(h, shorter), wm::InputError);
  wm::Wavelets w = wm::analyze_lazy(h, m.positions);
  std::vector<double> p = m.positions;
  wm::Wavelets missing = w;
  missing.levels.pop_back();
  CHECK_THROWS_AS(wm::synthesize_lazy(h, missing, p), wm::InputError);
  wm::Wavelets cut = w;
  cut.levels[0].pop_back();
  try {
    wm::synthesize_lazy(h, cut, p);
    FAIL("no throw");
  } catch (const wm::InputError& e) {
    CHECK(e.place() == "level 0");
  }
  CHECK_THROWS_AS(wm::synthesize_lazy(h, w, p, 3), wm::UsageError);
  Hierarchy bad = h;
  bad.levels[1].odd[2] = 1u << 31;
  CHECK_THROWS_AS(wm::analyze_lazy(bad, m.positions), wm::InputError);
}
