// Tests of wm/remesh.hpp and wm-remesh (docs/remesh.md): the output is semi-regular (strict
// recovery finds J levels), lies on the input surface, has no degenerate or flipped faces,
// keeps boundaries and sharp features, is the same for any thread count, reports what it cannot
// remesh, and can be marked and detected with real detail at the marked level.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>

#include "test_support.hpp"
#include "wm/compare.hpp"
#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/hierarchy.hpp"
#include "wm/remesh.hpp"
#include "wm/subdivide.hpp"
#include "wm/threads.hpp"
#include "wm/wavelet.hpp"

namespace {

wm::Document document_of(const wm::Mesh& m, const std::string& name = "test.obj") {
  wm::Output o = wm::write_mesh(m, wm::Format::obj);
  return wm::read_document(std::move(o.bytes), name);
}

// A cube [0,1]³ of 6·2n² triangles whose vertices inside each side are jittered in its plane:
// irregular, with 12 sharp edges and 8 corners.
wm::Mesh jittered_cube(int n, std::uint64_t seed) {
  wm::Mesh m;
  std::map<std::array<int, 3>, std::uint32_t> index;
  wmtest::Rng rng(seed);
  auto vertex = [&](std::array<int, 3> g) {
    auto it = index.find(g);
    if (it != index.end()) return it->second;
    std::array<double, 3> p;
    for (int k = 0; k < 3; ++k) {
      p[std::size_t(k)] = double(g[std::size_t(k)]) / n;
      if (g[std::size_t(k)] > 0 && g[std::size_t(k)] < n) p[std::size_t(k)] += (rng.uniform() - 0.5) * 0.4 / n;
    }
    const std::uint32_t v = std::uint32_t(m.num_vertices());
    for (double x : p) m.positions.push_back(x);
    index[g] = v;
    return v;
  };
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side)
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          auto at = [&](int a, int b) {
            std::array<int, 3> g;
            g[std::size_t(axis)] = side * n;
            g[std::size_t((axis + 1) % 3)] = a;
            g[std::size_t((axis + 2) % 3)] = b;
            return vertex(g);
          };
          std::uint32_t q[4] = {at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)};
          if (side == 0) std::swap(q[1], q[3]);  // outward normals
          const bool flip = ((i + j) % 2) != 0;
          if (!flip) {
            for (std::uint32_t v : {q[0], q[1], q[2], q[0], q[2], q[3]}) m.faces.push_back(v);
          } else {
            for (std::uint32_t v : {q[0], q[1], q[3], q[1], q[2], q[3]}) m.faces.push_back(v);
          }
        }
  return m;
}

// A bumpy sphere with irregular connectivity: an icosahedron split 3 times, vertices pushed by
// a smooth function, then the faces of a random subset of edges flipped (Delaunay-free).
wm::Mesh bumpy_irregular_sphere() {
  wm::Mesh m = wm::subdivide_midpoint(wmtest::icosahedron(), 3);
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    double* p = &m.positions[3 * v];
    const double r = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    const double s = (1 + 0.15 * std::sin(3 * p[0] / r) * std::cos(2 * p[1] / r)) / r;
    for (int k = 0; k < 3; ++k) p[k] *= s;
  }
  // Edge flips: faces (a,b,c),(b,a,d) → (a,d,c),(d,b,c), on every 5th shared edge found.
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> owner;
  std::vector<char> touched(m.num_faces(), 0);
  std::size_t count = 0;
  for (std::size_t f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = m.faces[3 * f + std::size_t(k)], b = m.faces[3 * f + std::size_t((k + 1) % 3)];
      auto it = owner.find({b, a});
      if (it == owner.end()) {
        owner[{a, b}] = f;
        continue;
      }
      const std::size_t g = it->second;
      if (touched[f] || touched[g] || (count++ % 5) != 0) continue;
      const std::uint32_t c = m.faces[3 * f + std::size_t((k + 2) % 3)];
      std::uint32_t d = 0;
      for (int q = 0; q < 3; ++q) {
        const std::uint32_t x = m.faces[3 * g + std::size_t(q)];
        if (x != a && x != b) d = x;
      }
      const std::uint32_t nf[6] = {a, d, c, d, b, c};
      std::copy(nf, nf + 3, m.faces.begin() + std::ptrdiff_t(3 * f));
      std::copy(nf + 3, nf + 6, m.faces.begin() + std::ptrdiff_t(3 * g));
      touched[f] = touched[g] = 1;
    }
  return m;
}

double max_distance_to(const wm::Mesh& surface, const wm::Mesh& points) {
  const wm::TriangleBvh bvh(surface);
  double worst = 0;
  for (std::size_t v = 0; v < points.num_vertices(); ++v)
    worst = std::max(worst, std::sqrt(bvh.squared_distance(&points.positions[3 * v])));
  return worst;
}

// The checks of issue item 1 that hold for every remesh.
void check_valid(const wm::Document& doc, const wm::RemeshResult& r, int levels) {
  const wm::Mesh& input = doc.mesh;
  const wm::Hierarchy h = wm::recover_hierarchy(r.mesh);
  CHECK(h.depth() >= levels);
  CHECK(max_distance_to(input, r.mesh) <= 1e-6 * wm::bbox_diagonal(input));
  const wm::RemeshQuality q = wm::remesh_quality(doc, r);
  CHECK(q.degenerate_faces == 0);
  CHECK(q.flipped_faces == 0);
  // The Rewrite says what the mesh says: each new vertex is its terms' combination.
  REQUIRE(r.rewrite.num_faces() == r.mesh.num_faces());
  for (std::size_t i = 0; i < r.rewrite.num_vertices(); i += 7) {
    double s = 0;
    for (std::uint32_t k = r.rewrite.offsets[i]; k < r.rewrite.offsets[i + 1]; ++k) s += r.rewrite.weights[k];
    CHECK(s == doctest::Approx(1.0).epsilon(1e-12));
  }
}

}  // namespace

TEST_CASE("remesh: an irregular closed surface becomes J complete levels on the surface") {
  const wm::Mesh in = bumpy_irregular_sphere();
  REQUIRE(wm::recover_hierarchy(in).depth() == 0);  // really irregular
  wm::RemeshOptions o;
  o.levels = 3;
  o.faces = 2 * in.num_faces();
  const wm::Document doc = document_of(in);
  const wm::RemeshResult r = wm::remesh_rewrite(doc, o);
  REQUIRE(r.components.size() == 1);
  CHECK(r.components[0].remeshed);
  CHECK(r.mesh.num_faces() == r.components[0].base_faces * 64);
  CHECK(r.mesh.num_faces() >= in.num_faces());
  check_valid(doc, r, 3);
  // The same base split more often samples the same parameterization more finely: the error
  // to the input falls (by about 4 per level for a smooth surface, at least 2 here per level).
  o.faces = 0;
  o.base_faces = r.components[0].base_faces;
  o.levels = 1;
  const wm::RemeshResult coarse = wm::remesh_rewrite(document_of(in), o);
  REQUIRE(coarse.components[0].base_faces == r.components[0].base_faces);
  const double e3 = wm::compare_meshes(in, r.mesh, {20000, 1}).mrms_percent;
  const double e1 = wm::compare_meshes(in, coarse.mesh, {20000, 1}).mrms_percent;
  CHECK(e3 < e1 / 4);
}

TEST_CASE("remesh: the same bytes for any thread count") {
  const wm::Mesh in = bumpy_irregular_sphere();
  const wm::Document doc = document_of(in);
  wm::RemeshOptions o;
  o.levels = 2;
  o.smoothing_iterations = 2;  // the parallel sweeps too
  o.flip_repair_rounds = 2;
  wm::Output a, b;
  {
    wm::ThreadLimit one(1);
    a = wm::rewrite_document(doc, wm::remesh_rewrite(doc, o).rewrite);
  }
  {
    wm::ThreadLimit two(2);
    b = wm::rewrite_document(doc, wm::remesh_rewrite(doc, o).rewrite);
  }
  CHECK(a.bytes == b.bytes);
}

TEST_CASE("remesh: sharp edges kept with a feature angle make the cube exact") {
  const wm::Mesh in = jittered_cube(8, 3);
  wm::RemeshOptions o;
  o.levels = 3;
  o.feature_angle_degrees = 45;
  const wm::Document doc = document_of(in);
  const wm::RemeshResult r = wm::remesh_rewrite(doc, o);
  REQUIRE(r.components[0].remeshed);
  check_valid(doc, r, 3);
  // Every output face lies in one side of the cube: its vertices share a coordinate at 0 or 1.
  std::size_t crossing = 0;
  for (std::size_t f = 0; f < r.mesh.num_faces(); ++f) {
    bool in_side = false;
    for (int k = 0; k < 3; ++k)
      for (double side : {0.0, 1.0}) {
        bool all = true;
        for (int q = 0; q < 3; ++q)
          all = all &&
                std::fabs(r.mesh.positions[3 * std::size_t(r.mesh.faces[3 * f + std::size_t(q)]) + std::size_t(k)] -
                          side) < 1e-9;
        in_side = in_side || all;
      }
    crossing += !in_side;
  }
  CHECK(crossing == 0);
  const wm::Comparison c = wm::compare_meshes(in, r.mesh, {20000, 1});
  CHECK(c.hausdorff < 1e-9);
  // Without the feature angle the corners are cut.
  o.feature_angle_degrees = 0;
  const wm::RemeshResult cut = wm::remesh_rewrite(document_of(in), o);
  CHECK(wm::compare_meshes(in, cut.mesh, {20000, 1}).hausdorff > 1e-3);
}

TEST_CASE("remesh: an open surface keeps its boundary on the input boundary") {
  wm::Mesh in = wmtest::grid_patch(16);
  wmtest::Rng rng(5);
  for (std::size_t v = 0; v < in.num_vertices(); ++v) {
    double* p = &in.positions[3 * v];
    p[2] = 0.1 * std::sin(3 * p[0]) * std::cos(2 * p[1]);
  }
  wm::RemeshOptions o;
  o.levels = 2;
  const wm::Document doc = document_of(in);
  const wm::RemeshResult r = wm::remesh_rewrite(doc, o);
  REQUIRE(r.components[0].remeshed);
  check_valid(doc, r, 2);
  // The input's boundary is the square's border; so is every output boundary vertex.
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  for (std::size_t v = 0; v < in.num_vertices(); ++v)
    for (int k = 0; k < 2; ++k) {
      lo[k] = std::min(lo[k], in.positions[3 * v + std::size_t(k)]);
      hi[k] = std::max(hi[k], in.positions[3 * v + std::size_t(k)]);
    }
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  for (std::size_t f = 0; f < r.mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = r.mesh.faces[3 * f + std::size_t(k)], b = r.mesh.faces[3 * f + std::size_t((k + 1) % 3)];
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  std::size_t boundary = 0, off = 0;
  for (const auto& [e, n] : edges) {
    if (n != 1) continue;
    ++boundary;
    for (std::uint32_t v : {e.first, e.second}) {
      const double x = r.mesh.positions[3 * std::size_t(v)], y = r.mesh.positions[3 * std::size_t(v) + 1];
      const double d =
          std::min({std::fabs(x - lo[0]), std::fabs(x - hi[0]), std::fabs(y - lo[1]), std::fabs(y - hi[1])});
      off += d > 1e-9;
    }
  }
  CHECK(boundary >= 4 * 16 / 2);
  CHECK(off == 0);
}

TEST_CASE("remesh: flip repair removes flipped faces of a real mesh without losing accuracy") {
  REQUIRE(wmtest::have_shared_data());
  const wm::Document doc = wm::read_document_file(wmtest::shared_data() + "/common-3d-test-models/alligator.obj");
  wm::RemeshOptions o;
  o.levels = 4;
  o.faces = 2 * doc.mesh.num_faces();
  const wm::RemeshResult plain = wm::remesh_rewrite(doc, o);
  o.flip_repair_rounds = 3;
  const wm::RemeshResult repaired = wm::remesh_rewrite(doc, o);
  const wm::RemeshQuality q0 = wm::remesh_quality(doc, plain), q1 = wm::remesh_quality(doc, repaired);
  CHECK(q0.flipped_faces > 0);
  CHECK(q1.flipped_faces * 2 < q0.flipped_faces);
  CHECK(q1.degenerate_faces == 0);
  CHECK(max_distance_to(doc.mesh, repaired.mesh) <= 1e-6 * wm::bbox_diagonal(doc.mesh));
  const double e0 = wm::compare_meshes(doc.mesh, plain.mesh, {20000, 1}).mrms_percent;
  const double e1 = wm::compare_meshes(doc.mesh, repaired.mesh, {20000, 1}).mrms_percent;
  CHECK(e1 <= 1.05 * e0);
}

TEST_CASE("remesh: boundary corners kept with a feature angle, and by the distance term without") {
  const wm::Mesh in = wmtest::grid_patch(12);  // flat: only the corners can be lost
  wm::RemeshOptions o;
  o.levels = 2;
  o.feature_angle_degrees = 30;
  const wm::Document doc = document_of(in);
  const wm::RemeshResult r = wm::remesh_rewrite(doc, o);
  REQUIRE(r.components[0].remeshed);
  check_valid(doc, r, 2);
  CHECK(wm::compare_meshes(in, r.mesh, {20000, 1}).hausdorff < 1e-9);
  // Without it the distance term of the collapse cost (a cut corner moves the tracked vertices
  // near it off the input) keeps them too, at the same base size.
  o.feature_angle_degrees = 0;
  const wm::RemeshResult plain = wm::remesh_rewrite(doc, o);
  REQUIRE(plain.components[0].remeshed);
  CHECK(plain.components[0].base_faces == r.components[0].base_faces);
  check_valid(doc, plain, 2);
  CHECK(wm::compare_meshes(in, plain.mesh, {20000, 1}).hausdorff < 1e-9);
}

TEST_CASE("remesh: what cannot be remeshed is passed through and reported") {
  // A good component and a non-manifold one (three faces on one edge).
  wm::Mesh in = bumpy_irregular_sphere();
  const std::uint32_t base = std::uint32_t(in.num_vertices());
  for (double x : {5.0, 0.0, 0.0, 6.0, 0.0, 0.0, 5.5, 1.0, 0.0, 5.5, -1.0, 0.0, 5.5, 0.0, 1.0})
    in.positions.push_back(x);
  for (std::uint32_t v : {0u, 1u, 2u, 1u, 0u, 3u, 0u, 1u, 4u}) in.faces.push_back(base + v);
  wm::RemeshOptions o;
  o.levels = 2;
  const wm::Document doc = document_of(in, "two.obj");
  const wm::RemeshResult r = wm::remesh_rewrite(doc, o);
  REQUIRE(r.components.size() == 2);
  CHECK(r.components[0].remeshed);
  CHECK_FALSE(r.components[1].remeshed);
  CHECK(r.components[1].reason.find("non-manifold edge") != std::string::npos);
  // The passed-through part is the input's, bit for bit.
  std::size_t kept = 0;
  for (std::size_t i = 0; i < r.rewrite.num_vertices(); ++i)
    if (r.rewrite.offsets[i + 1] - r.rewrite.offsets[i] == 1 && r.rewrite.sources[r.rewrite.offsets[i]] >= base &&
        r.rewrite.weights[r.rewrite.offsets[i]] == 1.0)
      ++kept;
  CHECK(kept == 5);
  // Alone, it is an input error that names the file and the reason.
  wm::Mesh bad;
  bad.positions.assign(in.positions.begin() + 3 * std::ptrdiff_t(base), in.positions.end());
  for (std::uint32_t v : {0u, 1u, 2u, 1u, 0u, 3u, 0u, 1u, 4u}) bad.faces.push_back(v);
  try {
    wm::remesh_rewrite(document_of(bad, "bad.obj"), o);
    FAIL("no error");
  } catch (const wm::InputError& e) {
    CHECK(e.file() == "bad.obj");
    CHECK(std::string(e.what()).find("non-manifold edge") != std::string::npos);
  }
  o.levels = 9;
  CHECK_THROWS_AS(wm::remesh_rewrite(doc, o), wm::UsageError);
}

TEST_CASE("remesh: a base that cannot get small enough is refused with what limits it") {
  // Fox is flat-shaded: every face has its own normals, so every edge is a seam and every face
  // its own chart; no collapse can keep the charts apart.
  REQUIRE(wmtest::have_shared_data());
  const std::string path = wmtest::shared_data() + "/gltf-draco-testdata/Fox/glTF/Fox.gltf";
  const wm::Document doc = wm::read_document_file(path);
  try {
    wm::remesh_rewrite(doc, {});
    FAIL("no error");
  } catch (const wm::InputError& e) {
    const std::string what = e.what();
    CHECK(what.find("base cannot get small enough: 576 faces left") != std::string::npos);
    CHECK(what.find(": 576 charts") != std::string::npos);
    CHECK(what.find(" 0 other vertices") != std::string::npos);
  }
}

TEST_CASE("remesh: a single triangle is its own base") {
  wm::Mesh t;
  t.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  t.faces = {0, 1, 2};
  wm::RemeshOptions o;
  o.levels = 3;
  const wm::Document doc = document_of(t);
  const wm::RemeshResult r = wm::remesh_rewrite(doc, o);
  REQUIRE(r.components[0].remeshed);
  CHECK(r.components[0].base_faces == 1);
  CHECK(r.mesh.num_faces() == 64);
  check_valid(doc, r, 3);
}

TEST_CASE(
    "wm-remesh: a real mesh remeshed then marked with defaults and detected with real detail at the marked level") {
  if (!wmtest::have_shared_data()) {
    FAIL("shared data missing");
    return;
  }
  const std::string dir = wmtest::temp_dir();
  const std::string in = wmtest::shared_data() + "/common-3d-test-models/stanford-bunny.obj";
  const std::string out = dir + "/bunny.obj", marked = dir + "/marked.obj";
  auto r =
      wmtest::run(wmtest::tool("wm-remesh") + " -q --levels 5 --faces 140000 --json '" + in + "' -o '" + out + "'");
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK(r.out.find("\"degenerate_faces\":0,") != std::string::npos);
  r = wmtest::run(wmtest::tool("wm-analyze") + " --info '" + out + "'");
  CHECK(r.out.find("J = 5 levels") != std::string::npos);
  r = wmtest::run(wmtest::tool("wm-embed") + " --key remesh-test '" + out + "' -o '" + marked + "'");
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const auto at = r.err.find(": level ");
  REQUIRE(at != std::string::npos);
  const int marked_level = std::atoi(r.err.c_str() + at + 8);
  r = wmtest::run(wmtest::tool("wm-detect") + " --key remesh-test '" + marked + "'");
  CHECK(r.status == 0);
  r = wmtest::run(wmtest::tool("wm-detect") + " --key another-key '" + marked + "'");
  CHECK(r.status == 1);
  r = wmtest::run(wmtest::tool("wm-detect") + " --key remesh-test '" + out + "'");
  CHECK(r.status == 1);
  // Real detail: almost no zero coefficients at any level, and the remesh is far from the
  // midpoint subdivision of its own base (re-subdividing the base is no way to erase a mark).
  const wm::Document doc = wm::read_document_file(out), mk = wm::read_document_file(marked);
  const wm::Hierarchy h = wm::recover_hierarchy(doc.mesh);
  REQUIRE(h.depth() == 5);
  const wm::Wavelets w = wm::analyze_lazy(h, doc.mesh.positions);
  const double diag = wm::bbox_diagonal(doc.mesh);
  for (int l = 0; l <= marked_level; ++l) {
    CAPTURE(l);
    std::size_t zero = 0, n = w.levels[std::size_t(l)].size() / 3;
    for (std::size_t i = 0; i < n; ++i) {
      const double* c = &w.levels[std::size_t(l)][3 * i];
      zero += std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) < 1e-9 * diag;
    }
    CHECK(double(zero) < 0.01 * double(n));
  }
  wm::Wavelets none = w;
  for (auto& lv : none.levels) std::fill(lv.begin(), lv.end(), 0.0);
  wm::Mesh flat = doc.mesh;
  flat.positions = wm::synthesized_lazy(h, none, doc.mesh.positions);
  const double resub = wm::compare_meshes(doc.mesh, flat, {20000, 1}).mrms_percent;
  const double mark = wm::compare_meshes(doc.mesh, mk.mesh, {20000, 1}).mrms_percent;
  CHECK(resub >= 10 * mark);
}

TEST_CASE("wm-remesh: exit codes and messages for bad input and stdin to stdout") {
  const std::string dir = wmtest::temp_dir();
  {
    std::ofstream(dir + "/empty.obj") << "v 0 0 0\nv 1 0 0\n";
    std::ofstream(dir + "/twisted.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nf 1 2 3\nf 1 2 4\n";
    std::ofstream(dir + "/quad.obj") << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n";
  }
  auto r = wmtest::run(wmtest::tool("wm-remesh") + " '" + dir + "/empty.obj' -o '" + dir + "/out.obj'");
  CHECK(r.status == 3);
  CHECK(r.err.find("empty.obj: nothing could be remeshed: no faces") != std::string::npos);
  r = wmtest::run(wmtest::tool("wm-remesh") + " '" + dir + "/twisted.obj' -o '" + dir + "/out.obj'");
  CHECK(r.status == 3);
  CHECK(r.err.find("inconsistently oriented faces 0 and 1") != std::string::npos);
  CHECK_FALSE(std::ifstream(dir + "/out.obj").good());  // no partial output
  r = wmtest::run(wmtest::tool("wm-remesh") + " --levels 9 '" + dir + "/quad.obj'");
  CHECK(r.status == 2);
  // A two-face quad is its own base (a vertex on a boundary path keeps two faces: the one face
  // left by a collapse would span its whole side), 2·4^3 faces after the splits, read from stdin
  // and written to stdout.
  r = wmtest::run(wmtest::tool("wm-remesh") + " -q --levels 3 < '" + dir + "/quad.obj' | " +
                  wmtest::tool("wm-analyze") + " --info");
  CHECK(r.status == 0);
  CHECK(r.out.find("J = 3 levels") != std::string::npos);
  CHECK(r.out.find("      3        81       128") != std::string::npos);
}
