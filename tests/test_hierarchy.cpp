// Recovery of the 1-to-4 hierarchy (wm/hierarchy.hpp; docs/design.md §3; docs/algorithms.md §1).
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "test_support.hpp"
#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/hierarchy.hpp"
#include "wm/subdivide.hpp"
#include "wm/threads.hpp"
#include "wm/wavelet.hpp"

namespace {

using wm::Hierarchy;
using wm::Mesh;
using U32 = std::uint32_t;

// A mesh with a known hierarchy: `levels` midpoint splits of `base`, each new vertex displaced by
// a deterministic random vector of length ≤ amplitude·decay^l (a synthesis with random
// coefficients), so that coarse shape dominates fine detail, as on real semi-regular meshes.
struct Known {
  Mesh mesh;
  Hierarchy h;  // levels[l] = W^l in the mesh's index space
};

Known build_known(const Mesh& base, int levels, double amplitude, double decay, std::uint64_t seed) {
  Known k;
  k.mesh = base;
  wmtest::Rng rng(seed);
  double amp = amplitude;
  for (int l = 0; l < levels; ++l) {
    Hierarchy one;
    k.mesh = wm::subdivide_midpoint(k.mesh, 1, nullptr, &one);
    for (U32 v : one.levels[0].odd)
      for (int d = 0; d < 3; ++d) k.mesh.positions[3 * v + d] += amp * (2 * rng.uniform() - 1);
    k.h.levels.push_back(one.levels[0]);
    amp *= decay;
  }
  k.h.num_vertices = U32(k.mesh.num_vertices());
  return k;
}

// Random relabelling: vertex permutation, face permutation, corner rotation.
// old_of_new[v'] = v. Positions move with their vertices.
Mesh shuffled(const Mesh& m, std::uint64_t seed, std::vector<U32>& old_of_new) {
  wmtest::Rng rng(seed);
  const U32 nv = U32(m.num_vertices()), nf = U32(m.num_faces());
  old_of_new.resize(nv);
  for (U32 v = 0; v < nv; ++v) old_of_new[v] = v;
  for (U32 i = nv; i > 1; --i) std::swap(old_of_new[i - 1], old_of_new[rng.next() % i]);
  std::vector<U32> new_of_old(nv);
  for (U32 v = 0; v < nv; ++v) new_of_old[old_of_new[v]] = v;
  std::vector<U32> forder(nf);
  for (U32 f = 0; f < nf; ++f) forder[f] = f;
  for (U32 i = nf; i > 1; --i) std::swap(forder[i - 1], forder[rng.next() % i]);
  Mesh s;
  s.positions.resize(m.positions.size());
  for (U32 v = 0; v < nv; ++v)
    for (int d = 0; d < 3; ++d) s.positions[3 * v + d] = m.positions[3 * old_of_new[v] + d];
  for (U32 f : forder) {
    const U32 r = U32(rng.next() % 3);
    for (U32 k = 0; k < 3; ++k) s.faces.push_back(new_of_old[m.faces[3 * f + (k + r) % 3]]);
  }
  return s;
}

// Index-free form of a hierarchy, in a reference index space (map[v] = reference index of v).
struct Canon {
  std::vector<std::vector<std::array<U32, 3>>> odd;    // per level: sorted (m, p, q), p < q
  std::vector<std::vector<std::array<U32, 3>>> faces;  // per level: sorted, rotated smallest first
  bool operator==(const Canon& o) const { return odd == o.odd && faces == o.faces; }
};

std::array<U32, 3> canon_face(U32 a, U32 b, U32 c) {
  if (b < a && b < c) return {b, c, a};
  if (c < a && c < b) return {c, a, b};
  return {a, b, c};
}

Canon canon(const Hierarchy& h, const std::vector<U32>* map = nullptr) {
  auto M = [&](U32 v) { return map ? (*map)[v] : v; };
  Canon c;
  for (const wm::HierarchyLevel& L : h.levels) {
    std::vector<std::array<U32, 3>> o, f;
    for (std::size_t i = 0; i < L.odd.size(); ++i) {
      U32 p = M(L.parents[2 * i]), q = M(L.parents[2 * i + 1]);
      o.push_back({M(L.odd[i]), std::min(p, q), std::max(p, q)});
    }
    for (std::size_t i = 0; i < L.num_faces(); ++i)
      f.push_back(canon_face(M(L.faces[3 * i]), M(L.faces[3 * i + 1]), M(L.faces[3 * i + 2])));
    std::sort(o.begin(), o.end());
    std::sort(f.begin(), f.end());
    c.odd.push_back(o);
    c.faces.push_back(f);
  }
  return c;
}

// Recovers `m` and `shuffles` relabellings of it; each must give the same hierarchy.
void check_invariant(const Mesh& m, const Canon& expected, int shuffles, std::uint64_t seed,
                     const wm::HierarchyOptions& opt = {}) {
  for (int s = 0; s < shuffles; ++s) {
    std::vector<U32> old_of_new;
    Mesh sm = shuffled(m, seed + U32(s), old_of_new);
    Hierarchy h = wm::recover_hierarchy(sm, opt);
    CHECK(canon(h, &old_of_new) == expected);
  }
}

Mesh merge(const Mesh& a, const Mesh& b, double dx) {
  Mesh m = a;
  const U32 off = U32(a.num_vertices());
  for (std::size_t i = 0; i < b.positions.size(); ++i) m.positions.push_back(b.positions[i] + (i % 3 == 0 ? dx : 0.0));
  for (U32 x : b.faces) m.faces.push_back(x + off);
  return m;
}

// Flips the edge shared by face f and the face across its edge k.
void flip_edge(Mesh& m, U32 f, U32 k) {
  const U32 a = m.faces[3 * f + k], b = m.faces[3 * f + (k + 1) % 3], c = m.faces[3 * f + (k + 2) % 3];
  for (U32 g = 0; g < m.num_faces(); ++g)
    for (U32 j = 0; j < 3; ++j)
      if (m.faces[3 * g + j] == b && m.faces[3 * g + (j + 1) % 3] == a) {
        const U32 d = m.faces[3 * g + (j + 2) % 3];
        const U32 nf1[3] = {a, d, c}, nf2[3] = {b, c, d};
        std::copy(nf1, nf1 + 3, m.faces.begin() + 3 * f);
        std::copy(nf2, nf2 + 3, m.faces.begin() + 3 * g);
        return;
      }
  FAIL("no face across the edge");
}

// A regular 8×6 torus with two flipped diagonals: four valence-5 and four valence-7 vertices.
Mesh torus_with_flips() {
  Mesh t = wmtest::torus(8, 6, 1.0, 0.4);
  flip_edge(t, 0, 1);                // cell (0, 0)
  flip_edge(t, 2 * (4 * 6 + 3), 1);  // cell (4, 3)
  return t;
}

std::string shared_file(const std::string& rel) {
  REQUIRE_MESSAGE(wmtest::have_shared_data(), "shared data missing: " << wmtest::shared_data());
  return wmtest::shared_data() + "/" + rel;
}

}  // namespace

TEST_CASE("icosahedron subdivided 1-4 times: exact hierarchy, any vertex/face order and corner rotation") {
  for (int J = 1; J <= 4; ++J) {
    CAPTURE(J);
    Known k = build_known(wmtest::icosahedron(), J, 0.05, 0.5, 100 + U32(J));
    Hierarchy h = wm::recover_hierarchy(k.mesh);
    REQUIRE(h.depth() == J);
    CHECK(h.failed);
    // The icosahedron's 12 vertices all have valence 5: the base cannot be inverted.
    CHECK(h.stop_reason.find("both extraordinary and adjacent") != std::string::npos);
    CHECK(h.levels[0].num_faces() == 20);
    const Canon expected = canon(k.h);
    CHECK(canon(h) == expected);
    for (const wm::LevelReport& r : h.reports) {
      CHECK(r.covered_faces == r.faces);
      REQUIRE(r.components.size() == 1);
      CHECK(r.components[0].candidates == 1);
    }
    check_invariant(k.mesh, expected, 4, 7000 + U32(J));
  }
}

TEST_CASE("grid patch with a boundary, 3 levels") {
  Known k = build_known(wmtest::grid_patch(3), 3, 0.05, 0.5, 11);
  Hierarchy h = wm::recover_hierarchy(k.mesh);
  REQUIRE(h.depth() == 3);
  CHECK(h.stop_reason.find("face count 18 is not divisible by 4") != std::string::npos);
  const Canon expected = canon(k.h);
  CHECK(canon(h) == expected);
  check_invariant(k.mesh, expected, 4, 12);
  // M^2 is a 12×12 grid: 456 edges, hence 456 coefficients in W^2, 48 of them on the boundary
  // (odd vertices with 4 neighbours, whose parents are their two boundary neighbours).
  CHECK(h.levels[2].num_odd() == 456);
  std::vector<int> valence(k.mesh.num_vertices(), 0);
  std::set<std::pair<U32, U32>> edges;
  for (std::size_t f = 0; f < k.mesh.num_faces(); ++f)
    for (int e = 0; e < 3; ++e) {
      U32 a = k.mesh.faces[3 * f + e], b = k.mesh.faces[3 * f + (e + 1) % 3];
      if (edges.insert({std::min(a, b), std::max(a, b)}).second) ++valence[a], ++valence[b];
    }
  int boundary_odd = 0;
  for (U32 m : h.levels[2].odd) boundary_odd += valence[m] == 4;
  CHECK(boundary_odd == 48);
}

TEST_CASE("two edge components, and components touching at a vertex") {
  Known a = build_known(wmtest::icosahedron(), 2, 0.05, 0.5, 21);
  Known b = build_known(wmtest::grid_patch(3), 2, 0.05, 0.5, 22);
  Mesh m = merge(a.mesh, b.mesh, 3.0);
  Hierarchy h = wm::recover_hierarchy(m);
  REQUIRE(h.depth() == 2);
  CHECK(h.reports[1].components.size() == 2);
  check_invariant(m, canon(h), 3, 23);
  // Known hierarchy of the union.
  Known u;
  for (int l = 0; l < 2; ++l) {
    wm::HierarchyLevel L = a.h.levels[l];
    const U32 off = U32(a.mesh.num_vertices());
    const wm::HierarchyLevel& B = b.h.levels[l];
    for (std::size_t i = 0; i < B.odd.size(); ++i) {
      L.odd.push_back(B.odd[i] + off);
      L.parents.push_back(B.parents[2 * i] + off);
      L.parents.push_back(B.parents[2 * i + 1] + off);
    }
    for (U32 x : B.faces) L.faces.push_back(x + off);
    u.h.levels.push_back(L);
  }
  CHECK(canon(h) == canon(u.h));

  SUBCASE("different depths: J is the smallest, and the reason names the shallow component") {
    Known deep = build_known(wmtest::icosahedron(), 3, 0.05, 0.5, 24);
    Mesh m2 = merge(b.mesh, deep.mesh, 3.0);  // component 0: the grid (2 levels)
    Hierarchy h2 = wm::recover_hierarchy(m2);
    CHECK(h2.depth() == 2);
    CHECK(h2.stop_reason.find("level 3 below the input: component 0 (18 faces)") != std::string::npos);
  }
  SUBCASE("two subdivided icosahedra sharing one base vertex (docs/algorithms.md §1.5)") {
    Known c = build_known(wmtest::icosahedron(), 2, 0.05, 0.5, 25);
    Mesh g = merge(a.mesh, c.mesh, 2.0);
    // Weld vertex 0 of the second copy onto vertex 0 of the first (both base vertices).
    const U32 off = U32(a.mesh.num_vertices());
    for (U32& x : g.faces)
      if (x == off) x = 0;
    Hierarchy hg = wm::recover_hierarchy(g);
    CHECK(hg.depth() == 2);
    CHECK(hg.reports[1].components.size() == 2);
    check_invariant(g, canon(hg), 2, 26);
  }
}

TEST_CASE("torus: ambiguous, 4 candidates, the geometric choice is the true one and order-free") {
  Known k = build_known(wmtest::torus(8, 6, 1.0, 0.4), 2, 0.0, 0.5, 31);  // pure midpoint subdivision
  Hierarchy h = wm::recover_hierarchy(k.mesh);
  // 32×24 → 16×12 → 8×6 → 4×3: the regular 8×6 base inverts once more, 4×3 does not.
  REQUIRE(h.depth() == 3);
  for (int l = 0; l < 3; ++l) {
    REQUIRE(h.reports[l].components.size() == 1);
    const wm::ComponentReport& r = h.reports[l].components[0];
    MESSAGE("torus level " << l << ": " << r.candidates << " candidate labelings; " << r.note);
    CHECK(r.candidates == 4);
    CHECK(r.energies.size() == 4);
    for (std::size_t i = 1; i < r.energies.size(); ++i)  // ascending, up to the tie tolerance
      CHECK(r.energies[i] >= r.energies[i - 1] * (1 - 1e-9));
  }
  // The two finest levels are exact midpoints: energy 0 for the true labeling only.
  CHECK(h.reports[2].components[0].energies[0] == 0.0);
  CHECK(h.reports[2].components[0].energies[1] > 0.0);
  const Canon got = canon(h);
  Canon known = canon(k.h);
  CHECK(std::vector<std::vector<std::array<U32, 3>>>(got.odd.begin() + 1, got.odd.end()) == known.odd);
  CHECK(std::vector<std::vector<std::array<U32, 3>>>(got.faces.begin() + 1, got.faces.end()) == known.faces);
  // Level 0 (8×6 → 4×3) is ambiguous with equal energies up to rounding on a torus of
  // revolution: the choice is still independent of the index order.
  check_invariant(k.mesh, got, 5, 32);

  SUBCASE("every candidate can be selected, and gives a valid hierarchy") {
    std::set<std::vector<std::array<U32, 3>>> seen;
    for (U32 c = 0; c < 4; ++c) {
      wm::HierarchyOptions opt;
      opt.choices.push_back({0, 0, c});
      opt.max_levels = 1;
      Hierarchy hc = wm::recover_hierarchy(k.mesh, opt);
      REQUIRE(hc.depth() == 1);
      wm::validate_hierarchy(hc, "x");
      CHECK(hc.reports[0].components[0].chosen == c);
      seen.insert(canon(hc).odd[0]);
    }
    CHECK(seen.size() == 4);
    wm::HierarchyOptions bad;
    bad.choices.push_back({0, 0, 4});
    CHECK_THROWS_AS(wm::recover_hierarchy(k.mesh, bad), wm::UsageError);
  }
  SUBCASE("enumerate_hierarchies tries every combination") {
    std::vector<Hierarchy> one = wm::enumerate_hierarchies(k.mesh, {}, 1);
    REQUIRE(one.size() == 4);
    CHECK(canon(one[0]) == got);  // the first is the default choice
    std::set<std::vector<std::array<U32, 3>>> finest;
    for (const Hierarchy& x : one) finest.insert(canon(x).odd.back());
    CHECK(finest.size() == 4);
    bool truncated = true;
    std::vector<Hierarchy> two = wm::enumerate_hierarchies(k.mesh, {}, 2, 64, &truncated);
    CHECK(two.size() == 16);
    CHECK(!truncated);
    std::vector<Hierarchy> capped = wm::enumerate_hierarchies(k.mesh, {}, -1, 10, &truncated);
    CHECK(capped.size() == 10);
    CHECK(truncated);
    Known t = build_known(wmtest::icosahedron(), 2, 0.01, 0.5, 34);
    CHECK(wm::enumerate_hierarchies(t.mesh).size() == 1);
  }
  SUBCASE("a torus with extraordinary vertices is unique") {
    Known t = build_known(torus_with_flips(), 3, 0.03, 0.5, 33);
    Hierarchy ht = wm::recover_hierarchy(t.mesh);
    REQUIRE(ht.depth() == 3);
    CHECK(canon(ht) == canon(t.h));
    for (const wm::LevelReport& r : ht.reports) CHECK(r.components[0].candidates == 1);
  }
}

TEST_CASE("refusal: each reason names the level and what is wrong") {
  SUBCASE("face count not divisible by 4") {
    Hierarchy h = wm::recover_hierarchy(wmtest::grid_patch(3));
    CHECK(h.depth() == 0);
    CHECK(h.failed);
    CHECK(h.stop_reason == "level 1 below the input: component 0 (18 faces): face count 18 is not divisible by 4");
  }
  SUBCASE("adjacent extraordinary vertices") {
    Hierarchy h = wm::recover_hierarchy(wmtest::icosahedron());
    CHECK(h.depth() == 0);
    CHECK(h.stop_reason ==
          "level 1 below the input: component 0 (20 faces): vertices 0 and 11 are both extraordinary and adjacent");
  }
  SUBCASE("all vertices regular but no valid split (9×6 torus)") {
    Hierarchy h = wm::recover_hierarchy(wmtest::torus(9, 6));
    CHECK(h.depth() == 0);
    CHECK(h.stop_reason.find("no seed face yields a valid 1-to-4 split") != std::string::npos);
  }
  SUBCASE("non-manifold edge") {
    Mesh m;
    m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1};
    m.faces = {0, 1, 2, 1, 0, 3, 0, 1, 4};
    Hierarchy h = wm::recover_hierarchy(m);
    CHECK(h.depth() == 0);
    CHECK(h.stop_reason == "level 1 below the input: edge (0, 1) is shared by 3 faces (non-manifold)");
  }
  SUBCASE("inconsistent orientation") {
    Known k = build_known(wmtest::icosahedron(), 2, 0.0, 0.5, 41);
    std::swap(k.mesh.faces[3 * 17 + 1], k.mesh.faces[3 * 17 + 2]);
    Hierarchy h = wm::recover_hierarchy(k.mesh);
    CHECK(h.depth() == 0);
    CHECK(h.stop_reason.find("inconsistent orientation") != std::string::npos);
    CHECK(h.stop_reason.find("17") != std::string::npos);
    MESSAGE("flipped face: " << h.stop_reason);
  }
  SUBCASE("a split whose coarse mesh is not a split is refused one level down") {
    Known k = build_known(wmtest::icosahedron(), 2, 0.0, 0.5, 42);
    Mesh m = k.mesh;
    flip_edge(m, 5, 0);  // one flip breaks the finest level's structure
    Hierarchy h = wm::recover_hierarchy(m);
    CHECK(h.depth() == 0);
    CHECK(!h.stop_reason.empty());
    MESSAGE("flipped edge: " << h.stop_reason);
  }
  SUBCASE("max_levels is not a failure") {
    Known k = build_known(wmtest::icosahedron(), 3, 0.01, 0.5, 43);
    wm::HierarchyOptions opt;
    opt.max_levels = 2;
    Hierarchy h = wm::recover_hierarchy(k.mesh, opt);
    CHECK(h.depth() == 2);
    CHECK(!h.failed);
    CHECK(h.stop_reason == "stopped at max_levels = 2");
    std::vector<U32> lev = wm::vertex_levels(h);
    CHECK(std::count(lev.begin(), lev.end(), 0u) == 42);  // M^0 is the icosahedron split once
  }
  SUBCASE("require_levels, bad meshes and bad options") {
    Hierarchy h = wm::recover_hierarchy(wmtest::grid_patch(3));
    try {
      wm::require_levels(h, 1, "grid.obj");
      FAIL("no throw");
    } catch (const wm::InputError& e) {
      CHECK(std::string(e.what()).find("grid.obj") != std::string::npos);
      CHECK(std::string(e.what()).find("not a semi-regular mesh: level 1 below the input") != std::string::npos);
    }
    Mesh bad = wmtest::icosahedron();
    bad.faces[4] = 99;
    wm::HierarchyOptions named;
    named.name = "ico.obj";
    try {
      (void)wm::recover_hierarchy(bad, named);
      FAIL("no throw");
    } catch (const wm::InputError& e) {
      CHECK(e.file() == "ico.obj");
      CHECK(e.place() == "face 1");
    }
    Mesh degenerate = wmtest::icosahedron();
    degenerate.faces[1] = degenerate.faces[0];
    CHECK_THROWS_AS(wm::recover_hierarchy(degenerate), wm::InputError);
    wm::HierarchyOptions o;
    o.max_levels = -1;
    CHECK_THROWS_AS(wm::recover_hierarchy(wmtest::icosahedron(), o), wm::UsageError);
    Hierarchy empty = wm::recover_hierarchy(Mesh{});
    CHECK(empty.depth() == 0);
    CHECK(empty.stop_reason.find("no faces") != std::string::npos);
  }
}

TEST_CASE("validate_hierarchy and level_mesh") {
  Known k = build_known(wmtest::icosahedron(), 2, 0.02, 0.5, 51);
  Hierarchy h = wm::recover_hierarchy(k.mesh);
  wm::validate_hierarchy(h, "s.wmc");
  wm::validate_hierarchy(k.h, "s.wmc");
  std::vector<U32> in;
  Mesh base = wm::level_mesh(h, k.mesh, 0, &in);
  CHECK(base.num_vertices() == 12);
  CHECK(base.num_faces() == 20);
  CHECK(wm::level_mesh(h, k.mesh, 2).num_faces() == k.mesh.num_faces());
  CHECK(wm::recover_hierarchy(wm::level_mesh(h, k.mesh, 1)).depth() == 1);
  CHECK_THROWS_AS(wm::level_mesh(h, k.mesh, 3), wm::UsageError);

  // Unreferenced vertices are carried: not in the hierarchy, untouched by synthesis.
  Mesh extra = k.mesh;
  extra.positions.insert(extra.positions.end(), {9.0, 9.0, 9.0});
  Hierarchy he = wm::recover_hierarchy(extra);
  REQUIRE(he.depth() == 2);
  CHECK(canon(he) == canon(h));
  CHECK(wm::vertex_levels(he).back() == wm::kNotInHierarchy);
  std::vector<double> pe = extra.positions;
  wm::synthesize_lazy(he, wm::analyze_lazy(he, extra.positions), pe);
  CHECK(pe.back() == 9.0);

  auto expect_bad = [&](Hierarchy b, const char* what) {
    CAPTURE(what);
    try {
      wm::validate_hierarchy(b, "s.wmc");
      FAIL("accepted");
    } catch (const wm::InputError& e) {
      CHECK(e.file() == "s.wmc");
      CHECK(e.place().rfind("level ", 0) == 0);
      CHECK(std::string(e.what()).find(what) != std::string::npos);
    }
  };
  Hierarchy b = h;
  b.levels[1].parents[3] = 1u << 30;
  expect_bad(b, "out of range");
  b = h;
  b.levels[1].odd[0] = b.levels[0].odd[0];
  expect_bad(b, "already a vertex of a coarser level");
  b = h;
  b.levels[0].parents[1] = b.levels[0].parents[0];
  expect_bad(b, "twice the same parent");
  b = h;
  b.levels[0].parents.pop_back();
  expect_bad(b, "parent array length");
  b = h;
  b.levels[0].parents[0] = b.levels[1].odd[0];  // a parent from a finer level
  expect_bad(b, "not a vertex of this level");
}

namespace {

// Cuts a mesh by a plane so that `fraction` of its vertices are removed, drops the faces that
// touch them and the vertices left unreferenced, compacts and shuffles. orig[v'] = v.
Mesh crop(const Mesh& m, double fraction, std::array<double, 3> n, std::uint64_t seed, std::vector<U32>& orig) {
  const U32 nv = U32(m.num_vertices());
  std::vector<double> s(nv);
  for (U32 v = 0; v < nv; ++v)
    s[v] = n[0] * m.positions[3 * v] + n[1] * m.positions[3 * v + 1] + n[2] * m.positions[3 * v + 2];
  std::vector<double> sorted = s;
  std::sort(sorted.begin(), sorted.end());
  const double cut = sorted[std::size_t(double(nv) * (1.0 - fraction))];
  std::vector<U32> id(nv, 0xffffffffu);
  Mesh c;
  std::vector<U32> kept;
  for (U32 f = 0; f < m.num_faces(); ++f) {
    const U32* t = &m.faces[3 * f];
    if (s[t[0]] >= cut || s[t[1]] >= cut || s[t[2]] >= cut) continue;
    for (int k = 0; k < 3; ++k) {
      if (id[t[k]] == 0xffffffffu) {
        id[t[k]] = U32(kept.size());
        kept.push_back(t[k]);
        for (int d = 0; d < 3; ++d) c.positions.push_back(m.positions[3 * t[k] + d]);
      }
      c.faces.push_back(id[t[k]]);
    }
  }
  std::vector<U32> old_of_new;
  Mesh sh = shuffled(c, seed, old_of_new);
  orig.resize(old_of_new.size());
  for (std::size_t v = 0; v < orig.size(); ++v) orig[v] = kept[old_of_new[v]];
  return sh;
}

struct CropStats {
  std::size_t mislabels = 0, checked = 0;
  std::string coverage;
};

// Compares every recovered odd vertex, parent pair and coarse face with the known hierarchy.
CropStats compare_with_known(const Hierarchy& h, const Known& k, const std::vector<U32>& orig) {
  CropStats st;
  const int J = k.h.depth();
  std::vector<U32> level(k.mesh.num_vertices(), 0xffffffffu);
  std::vector<std::array<U32, 2>> par(k.mesh.num_vertices());
  std::vector<std::set<std::array<U32, 3>>> faces{std::size_t(J)};
  for (int l = 0; l < J; ++l) {
    const wm::HierarchyLevel& L = k.h.levels[std::size_t(l)];
    for (std::size_t i = 0; i < L.odd.size(); ++i) {
      level[L.odd[i]] = U32(l);
      par[L.odd[i]] = {L.parents[2 * i], L.parents[2 * i + 1]};
    }
    for (std::size_t i = 0; i < L.num_faces(); ++i)
      faces[std::size_t(l)].insert(canon_face(L.faces[3 * i], L.faces[3 * i + 1], L.faces[3 * i + 2]));
  }
  REQUIRE(h.depth() <= J);
  for (int s = 0; s < h.depth(); ++s) {  // step s from the finest
    const wm::HierarchyLevel& R = h.levels[std::size_t(h.depth() - 1 - s)];
    const int kl = J - 1 - s;
    for (std::size_t i = 0; i < R.odd.size(); ++i) {
      const U32 m = orig[R.odd[i]];
      U32 p = orig[R.parents[2 * i]], q = orig[R.parents[2 * i + 1]];
      if (p > q) std::swap(p, q);
      ++st.checked;
      if (level[m] != U32(kl) || par[m][0] != p || par[m][1] != q) ++st.mislabels;
    }
    for (std::size_t i = 0; i < R.num_faces(); ++i) {
      ++st.checked;
      if (!faces[std::size_t(kl)].count(
              canon_face(orig[R.faces[3 * i]], orig[R.faces[3 * i + 1]], orig[R.faces[3 * i + 2]])))
        ++st.mislabels;
    }
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s%.2f (%zu)", s ? ", " : "", h.reports[std::size_t(h.depth() - 1 - s)].coverage(),
                  R.odd.size());
    st.coverage += buf;
  }
  return st;
}

}  // namespace

TEST_CASE("relaxed recovery of cropped meshes: zero mislabels, coverage per level") {
  struct Case {
    std::string name;
    Known k;
  };
  std::vector<Case> cases;
  cases.push_back({"icosahedron x4", build_known(wmtest::icosahedron(), 4, 0.06, 0.4, 61)});
  {
    // A curved grid patch (no interior extraordinary vertex at all: ambiguous once cropped).
    Mesh g = wmtest::grid_patch(4);
    for (std::size_t v = 0; v < g.num_vertices(); ++v) {
      const double x = g.positions[3 * v] - 0.5, y = g.positions[3 * v + 1] - 0.5;
      g.positions[3 * v + 2] = 0.6 * (x * x - 0.5 * y * y) + 0.1 * std::sin(7 * x + 3 * y);
    }
    cases.push_back({"grid patch x3", build_known(g, 3, 0.03, 0.4, 62)});
  }
  cases.push_back({"torus with flips x3", build_known(torus_with_flips(), 3, 0.04, 0.4, 63)});
  const std::array<double, 3> dirs[2] = {{0.36, 0.48, 0.8}, {-0.8, 0.6, 0.0}};
  wm::HierarchyOptions relaxed;
  relaxed.relaxed = true;
  for (Case& c : cases) {
    // Uncropped: relaxed finds the whole hierarchy.
    Hierarchy full = wm::recover_hierarchy(c.k.mesh, relaxed);
    std::vector<U32> ident(c.k.mesh.num_vertices());
    for (U32 v = 0; v < ident.size(); ++v) ident[v] = v;
    CropStats fs = compare_with_known(full, c.k, ident);
    CHECK(fs.mislabels == 0);
    MESSAGE(c.name << " uncropped: J = " << full.depth() << ", coverage (odd count) fine -> coarse: " << fs.coverage);
    for (double frac : {0.10, 0.20, 0.30, 0.45})
      for (int d = 0; d < 2; ++d) {
        CAPTURE(c.name);
        CAPTURE(frac);
        std::vector<U32> orig;
        Mesh m = crop(c.k.mesh, frac, dirs[d], 1000 + U32(100 * frac) + U32(d), orig);
        Hierarchy h = wm::recover_hierarchy(m, relaxed);
        wm::validate_hierarchy(h, "crop");
        if (h.depth() > c.k.h.depth())
          for (const wm::ComponentReport& r : h.reports[0].components)
            MESSAGE("spurious level: component " << r.component << " faces " << r.faces << " covered "
                                                 << r.covered_faces << " candidates " << r.candidates << " note "
                                                 << r.note);
        CropStats st = compare_with_known(h, c.k, orig);
        CHECK(st.mislabels == 0);
        CHECK(h.depth() >= 2);
        CHECK(h.reports.back().coverage() >= 0.9);
        MESSAGE(c.name << ", " << int(100 * frac) << " % of the vertices cut (plane " << d << "): J = " << h.depth()
                       << ", coverage (kept coefficients) fine -> coarse: " << st.coverage << "; " << h.stop_reason);
        if (h.depth() == 0) continue;
        // The analysis of the cropped mesh reproduces the uncropped coefficients exactly.
        wm::Wavelets wc = wm::analyze_lazy(h, m.positions);
        wm::Wavelets wk = wm::analyze_lazy(c.k.h, c.k.mesh.positions);
        const int J = c.k.h.depth();
        std::vector<std::map<U32, std::size_t>> index{std::size_t(J)};
        for (int l = 0; l < J; ++l)
          for (std::size_t i = 0; i < c.k.h.levels[l].odd.size(); ++i) index[l][c.k.h.levels[l].odd[i]] = i;
        std::size_t differ = 0;
        for (int s = 0; s < h.depth(); ++s) {
          const std::size_t rl = std::size_t(h.depth() - 1 - s), kl = std::size_t(J - 1 - s);
          for (std::size_t i = 0; i < h.levels[rl].odd.size(); ++i) {
            auto it = index[kl].find(orig[h.levels[rl].odd[i]]);
            if (it == index[kl].end()) {
              ++differ;
              continue;
            }
            for (int x = 0; x < 3; ++x) differ += wc.levels[rl][3 * i + x] != wk.levels[kl][3 * it->second + x];
          }
        }
        CHECK(differ == 0);
      }
  }
}

TEST_CASE("parallel topology: the same hierarchy and the same first defect for 1 and 2 threads") {
  // 20,480 faces, 10,242 vertices: several blocks of 4096 vertices, in a shuffled order.
  wmtest::Rng rng(5);
  const Mesh m = wmtest::shuffled(wmtest::lumpy_sphere(5), rng);
  auto recover = [](const Mesh& mesh, int threads) {
    wm::ThreadLimit limit(threads);
    return wm::recover_hierarchy(mesh);
  };
  const Hierarchy one = recover(m, 1), two = recover(m, 2);
  REQUIRE(one.depth() == 5);
  REQUIRE(two.depth() == one.depth());
  for (int l = 0; l < one.depth(); ++l) {
    CHECK(two.levels[std::size_t(l)].odd == one.levels[std::size_t(l)].odd);
    CHECK(two.levels[std::size_t(l)].parents == one.levels[std::size_t(l)].parents);
    CHECK(two.levels[std::size_t(l)].faces == one.levels[std::size_t(l)].faces);
  }
  CHECK(two.stop_reason == one.stop_reason);
  // Two defects far apart in vertex order: every thread count names the first one.
  Mesh bad = m;
  for (std::size_t f : {std::size_t(17), m.num_faces() - 5})
    bad.faces.insert(bad.faces.end(), bad.faces.begin() + std::ptrdiff_t(3 * f),
                     bad.faces.begin() + std::ptrdiff_t(3 * f + 3));
  const Hierarchy b1 = recover(bad, 1), b2 = recover(bad, 2);
  CHECK(b1.failed);
  CHECK(b1.stop_reason.find("(non-manifold)") != std::string::npos);
  CHECK(b2.stop_reason == b1.stop_reason);
}

TEST_CASE("speed: recovery + analysis + synthesis of a ~1M-face mesh") {
  // Base: an icosahedron split 3 times (1280 faces), perturbed; 5 more splits: 1,310,720 faces.
  Known base = build_known(wmtest::icosahedron(), 3, 0.05, 0.5, 71);
  using clock = std::chrono::steady_clock;
  auto t0 = clock::now();
  Mesh m = wm::subdivide_midpoint(base.mesh, 5);
  auto t1 = clock::now();
  wm::HierarchyOptions opt;
  opt.max_levels = 5;
  Hierarchy h = wm::recover_hierarchy(m, opt);
  auto t2 = clock::now();
  wm::Wavelets w = wm::analyze_lazy(h, m.positions);
  auto t3 = clock::now();
  std::vector<double> p = m.positions;
  wm::synthesize_lazy(h, w, p);
  auto t4 = clock::now();
  auto ms = [](clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };
  REQUIRE(h.depth() == 5);
  CHECK(p == m.positions);  // zero coefficients (pure subdivision): synthesis is exact
  MESSAGE(m.num_faces() << " faces, " << m.num_vertices() << " vertices, " << wm::hardware_threads()
                        << " threads: subdivide " << ms(t1 - t0) << " ms, recover 5 levels " << ms(t2 - t1)
                        << " ms, analysis " << ms(t3 - t2) << " ms, synthesis " << ms(t4 - t3) << " ms");
}

// ---- shared data (real semi-regular and irregular meshes) ------------------------------------

namespace {
void check_file(const std::string& rel, int levels, std::size_t base_vertices, std::size_t base_faces) {
  CAPTURE(rel);
  const wm::Document doc = wm::read_document_file(shared_file(rel));
  Hierarchy h = wm::recover_hierarchy(doc.mesh);
  MESSAGE(rel << ": " << doc.mesh.num_vertices() << " V, " << doc.mesh.num_faces() << " F, J = " << h.depth() << "; "
              << h.stop_reason);
  REQUIRE(h.depth() == levels);
  std::vector<U32> in;
  Mesh base = wm::level_mesh(h, doc.mesh, 0, &in);
  if (base_vertices) CHECK(base.num_vertices() == base_vertices);
  if (base_faces) CHECK(base.num_faces() == base_faces);
  wm::validate_hierarchy(h, rel);
  check_invariant(doc.mesh, canon(h), 2, 81);
}
}  // namespace

TEST_CASE("shared data: semi-regular files recover their levels, in any order") {
  check_file("draco-testdata-meshes/cube_subd.obj", 4, 8, 12);
  for (const char* f : {"001", "002", "003"})
    check_file(std::string("neuralsubdiv-elephant/subd2/") + f + ".obj", 2, 0, 0);
  check_file("multigrid-subdiv-remesh-bunny/random_subdiv_remesh/output_s3.obj", 3, 0, 0);
}

TEST_CASE("shared data: relaxed recovery of cropped real meshes, against their strict hierarchy") {
  const std::array<double, 3> dir = {0.48, -0.6, 0.64};
  wm::HierarchyOptions relaxed;
  relaxed.relaxed = true;
  for (std::string rel : {"draco-testdata-meshes/cube_subd.obj", "neuralsubdiv-elephant/subd2/001.obj",
                          "multigrid-subdiv-remesh-bunny/random_subdiv_remesh/output_s3.obj"}) {
    Known k;
    k.mesh = wm::read_document_file(shared_file(rel)).mesh;
    k.h = wm::recover_hierarchy(k.mesh);
    REQUIRE(k.h.depth() >= 2);
    for (double frac : {0.1, 0.25, 0.45}) {
      CAPTURE(rel);
      CAPTURE(frac);
      std::vector<U32> orig;
      Mesh m = crop(k.mesh, frac, dir, 2000 + U32(100 * frac), orig);
      Hierarchy h = wm::recover_hierarchy(m, relaxed);
      CropStats st = compare_with_known(h, k, orig);
      CHECK(st.mislabels == 0);
      CHECK(h.depth() >= 1);
      if (h.depth() > 0) CHECK(h.reports.back().coverage() >= 0.8);
      MESSAGE(rel << ", " << int(100 * frac) << " % cut: J = " << h.depth() << " of " << k.h.depth()
                  << ", coverage (kept coefficients) fine -> coarse: " << st.coverage);
    }
  }
}

TEST_CASE("shared data: irregular meshes are refused with a reason") {
  const std::string dir = shared_file("common-3d-test-models");
  int tried = 0;
  for (const std::string& name : wmtest::list_dir(dir)) {
    const std::string ext = name.substr(name.find_last_of('.') + 1);
    if (ext != "obj" && ext != "ply") continue;  // fandisk.m is not a mesh format we read
    CAPTURE(name);
    const wm::Document doc = wm::read_document_file(dir + "/" + name);
    Hierarchy h = wm::recover_hierarchy(doc.mesh);
    MESSAGE(name << ": J = " << h.depth() << ": " << h.stop_reason);
    CHECK(h.depth() == 0);
    CHECK(h.failed);
    CHECK(h.stop_reason.rfind("level 1 below the input: ", 0) == 0);
    CHECK(h.stop_reason.size() > 40);
    ++tried;
  }
  CHECK(tried == 6);
}
