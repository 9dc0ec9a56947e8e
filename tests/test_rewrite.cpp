// Tests of wm/rewrite.hpp (a document written with a new topology) and of the topology attacks
// of wm/attack.hpp (crop, reorder, subdivide), on every format and the glTF samples of
// /work/shared/data, with the Khronos validator.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <cstdio>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "io/gltf/gltf.hpp"
#include "test_support.hpp"
#include "wm/attack.hpp"
#include "wm/topology.hpp"
#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/gltf.hpp"
#include "wm/hierarchy.hpp"
#include "wm/rewrite.hpp"
#include "wm/subdivide.hpp"

namespace {

// Validator errors per file (one node process).
std::map<std::string, int> validator_errors(const std::vector<std::string>& files,
                                            std::map<std::string, std::string>* first = nullptr) {
  std::map<std::string, int> out;
  for (const auto& [file, v] : wmtest::validate_gltf(files)) {
    out[file] = v.errors;
    if (first && !v.messages.empty()) (*first)[file] = *v.messages.begin();
  }
  return out;
}

const std::vector<std::string>& gltf_assets() { return wmtest::gltf_assets(); }

std::string data_path(const std::string& rel) { return wmtest::shared_file(rel); }

std::string ext_of(const std::string& p) { return p.substr(p.find_last_of('.') + 1); }

std::string save(const std::string& dir, const std::string& name, const wm::Output& out) {
  REQUIRE(std::system(("mkdir -p '" + dir + "'").c_str()) == 0);
  wmtest::write_bytes(dir + "/" + name, out.bytes);
  for (const wm::Resource& r : out.sidecars) wmtest::write_bytes(dir + "/" + r.uri, r.bytes);
  return dir + "/" + name;
}

// The faces of a mesh as position triples (float-rounded when `as_float`), in face order.
std::vector<std::array<double, 9>> face_positions(const wm::Mesh& m, bool as_float) {
  std::vector<std::array<double, 9>> out(m.num_faces());
  for (std::size_t f = 0; f < m.num_faces(); ++f)
    for (std::size_t c = 0; c < 3; ++c)
      for (std::size_t k = 0; k < 3; ++k) {
        double x = m.positions[3 * std::size_t(m.faces[3 * f + c]) + k];
        out[f][3 * c + k] = as_float ? double(static_cast<float>(x)) : x;
      }
  return out;
}

std::size_t referenced_vertices(const wm::Mesh& m) {
  std::set<std::uint32_t> s(m.faces.begin(), m.faces.end());
  return s.size();
}

// An in-memory document of a text file.
wm::Document doc_of(const std::string& text, const std::string& name) {
  return wm::read_document(std::vector<std::uint8_t>(text.begin(), text.end()), name);
}
std::string text_of(const wm::Output& o) { return std::string(o.bytes.begin(), o.bytes.end()); }

std::vector<std::array<double, 9>> face_multiset(const wm::Mesh& m);  // (below)

}  // namespace

TEST_CASE("rewrite: identity topology gives the input mesh back, glTF output validates") {
  const std::string tmp = wmtest::temp_dir();
  std::vector<std::string> inputs, outputs;
  for (const std::string& rel : gltf_assets()) {
    const std::string in = data_path(rel);
    INFO(rel);
    wm::Document d = wm::read_document_file(in);
    const wm::Rewrite id = wm::identity_rewrite(d);
    CHECK(id.num_faces() == d.mesh.num_faces());
    const std::string dir = tmp + "/" + std::to_string(inputs.size());
    wm::WriteOptions wo;
    wo.output_stem = "out";
    const std::string out = save(dir, "out." + ext_of(in), wm::rewrite_document(d, id, wo));
    inputs.push_back(in);
    outputs.push_back(out);
    wm::Document r = wm::read_document_file(out);
    CHECK(r.mesh.num_faces() == d.mesh.num_faces());
    CHECK(referenced_vertices(r.mesh) == referenced_vertices(d.mesh));
    // A Draco primitive is compressed again: Edgebreaker renumbers its points and faces.
    if (std::string(d.bytes.begin(), d.bytes.end()).find("KHR_draco_mesh_compression") != std::string::npos)
      CHECK(face_multiset(r.mesh) == face_multiset(d.mesh));
    else CHECK(face_positions(r.mesh, true) == face_positions(d.mesh, true));
  }
  std::map<std::string, std::string> first;
  auto vin = validator_errors(inputs);
  auto vout = validator_errors(outputs, &first);
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    INFO(inputs[i] << " -> " << outputs[i] << ": " << first[outputs[i]]);
    if (vin[inputs[i]] == 0) CHECK(vout[outputs[i]] == 0);
    else CHECK(vout[outputs[i]] <= vin[inputs[i]]);
  }
}

TEST_CASE("rewrite: identity on OBJ, OFF, PLY (ascii and binary), STL (ascii and binary)") {
  const std::string obj =
      "# cube corner\nmtllib m.mtl\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nv 0 0 1 0.5 0.5 0.5\n"
      "vt 0 0\ng a\nusemtl red\nf 1/1 3/1 2/1\nf 1 2 4\ng b\nusemtl blue\nf 1 4 3\nf 2 3 4\n";
  const std::string off =
      "COFF\n4 2 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n1 1 0 9 9 9 255\n"
      "3 0 1 2 10 20 30\n3 1 3 2 40 50 60\n";
  const std::string ply_ascii =
      "ply\nformat ascii 1.0\ncomment kept\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar red\nproperty float u\nelement face 2\nproperty list uchar int "
      "vertex_indices\nproperty uchar flags\nelement camera 1\nproperty float fov\nend_header\n"
      "0 0 0 10 0\n1 0 0 20 1\n0 1 0 30 0.5\n1 1 0 40 0.25\n3 0 1 2 7\n3 1 3 2 8\n60\n";
  const std::string stl =
      "solid thing\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
      "facet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid thing\n";
  for (const auto& [text, name] : std::vector<std::pair<std::string, std::string>>{
           {obj, "a.obj"}, {off, "a.off"}, {ply_ascii, "a.ply"}, {stl, "a.stl"}}) {
    INFO(name);
    wm::Document d = doc_of(text, name);
    wm::Output o = wm::rewrite_document(d, wm::identity_rewrite(d));
    wm::Document r = wm::read_document(o.bytes, name);
    CHECK(r.mesh.positions == d.mesh.positions);
    CHECK(r.mesh.faces == d.mesh.faces);
    if (name == "a.obj") {
      const std::string t = text_of(o);
      CHECK(t.find("mtllib m.mtl") != std::string::npos);
      CHECK(t.find("usemtl red\nf 1/1 3/1 2/1\nf 1 2 4\n") != std::string::npos);
      CHECK(t.find("usemtl blue\nf 1 4 3\n") != std::string::npos);
      CHECK(t.find("v 0 0 1 0.5 0.5 0.5\n") != std::string::npos);
      CHECK(t.find("vt 0 0\n") != std::string::npos);
      CHECK(o.warnings.empty());
    }
    if (name == "a.off")
      CHECK(text_of(o) ==
            "COFF\n4 2 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n"
            "1 1 0 9 9 9 255\n3 0 1 2 10 20 30\n3 1 3 2 40 50 60\n");
    if (name == "a.ply") CHECK(text_of(o) == ply_ascii);
    if (name == "a.stl") CHECK(text_of(o).rfind("solid thing\n", 0) == 0);
  }
  // Binary PLY and STL: identity is byte for byte here (float data, no padding).
  wm::Document ply = doc_of(ply_ascii, "a.ply");
  wm::Mesh m = ply.mesh;
  for (wm::Format f : {wm::Format::ply, wm::Format::stl}) {
    wm::Output plain = wm::write_mesh(m, f);
    wm::Document d = wm::read_document(plain.bytes, f == wm::Format::ply ? "b.ply" : "b.stl");
    wm::Output o = wm::rewrite_document(d, wm::identity_rewrite(d));
    wm::Document r = wm::read_document(o.bytes, d.name);
    CHECK(r.mesh.positions == d.mesh.positions);
    CHECK(r.mesh.faces == d.mesh.faces);
    if (f == wm::Format::ply) CHECK(o.bytes == plain.bytes);
  }
}

TEST_CASE("rewrite: midpoints interpolate PLY properties, OBJ colours, OFF colours, faces keep their data") {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nproperty float u\nelement face 1\nproperty list uchar int vertex_indices\n"
      "property uchar flags\nend_header\n0 0 0 10 0\n2 0 0 21 1\n0 2 0 30 0.5\n3 0 1 2 7\n";
  wm::Document d = doc_of(ply, "m.ply");
  wm::Rewrite r;
  const double p0[3] = {0, 0, 0}, p1[3] = {2, 0, 0}, pm[3] = {1, 0, 0}, p2[3] = {0, 2, 0};
  r.add_vertex({{0, 1.0}}, p0);
  r.add_vertex({{0, 0.5}, {1, 0.5}}, pm);
  r.add_vertex({{1, 1.0}}, p1);
  r.add_vertex({{2, 1.0}}, p2);
  r.add_face(0, 1, 3, 0);
  r.add_face(1, 2, 3, 0);
  const std::string t = text_of(wm::rewrite_document(d, r));
  CHECK(t.find("element vertex 4\n") != std::string::npos);
  CHECK(t.find("element face 2\n") != std::string::npos);
  CHECK(t.find("\n1 0 0 16 0.5\n") != std::string::npos);  // 15.5 rounds to 16 (half away from zero)
  CHECK(t.find("\n3 0 1 3 7\n3 1 2 3 7\n") != std::string::npos);

  // Per-corner PLY texcoords (MeshLab's face property) follow the corners.
  wm::Document pt = doc_of(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
      "property list uchar float texcoord\nend_header\n0 0 0\n2 0 0\n0 2 0\n3 0 1 2 6 0 0 1 0 0 1\n",
      "t.ply");
  CHECK(text_of(wm::rewrite_document(pt, r)).find("\n3 0 1 3 6 0 0 0.5 0 0 1\n3 1 2 3 6 0.5 0 1 0 0 1\n") !=
        std::string::npos);

  wm::Document o = doc_of("v 0 0 0 1 0 0\nv 2 0 0 0 1 0\nv 0 2 0 0 0 1\nf 1 2 3\n", "m.obj");
  CHECK(text_of(wm::rewrite_document(o, r)).find("v 1 0 0 0.5 0.5 0\n") != std::string::npos);
  // OBJ texture coordinates and normals: kept for kept corners, interpolated (normals unit) for
  // the midpoint, appended after the input's lists.
  wm::Document ot = doc_of(
      "v 0 0 0\nv 2 0 0\nv 0 2 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 1 0 0\nvn 0 1 0\n"
      "f 1/1/1 2/2/2 3/3/2\n",
      "t.obj");
  wm::Output oto = wm::rewrite_document(ot, r);
  const std::string tt = text_of(oto);
  CHECK(tt.find("vt 0 1\nvt 0.5 0\n") != std::string::npos);
  CHECK(tt.find("vn 0 1 0\nvn 0.7071067811865475 0.7071067811865475 0\n") != std::string::npos);
  CHECK(tt.find("f 1/1/1 2/4/3 4/3/2\nf 2/4/3 3/2/2 4/3/2\n") != std::string::npos);
  CHECK(oto.warnings.empty());
  wm::Document otr = wm::read_document(oto.bytes, "t.obj");
  CHECK(otr.mesh.num_faces() == 2);
  wm::Document f =
      doc_of("COFF\n3 1 0\n0 0 0 255 0 0 255\n2 0 0 0 255 0 255\n0 2 0 0 0 255 255\n3 0 1 2 1 2 3\n", "m.off");
  const std::string ft = text_of(wm::rewrite_document(f, r));
  CHECK(ft.find("\n1 0 0 128 128 0 255\n") != std::string::npos);
  CHECK(ft.find("\n3 1 2 3 1 2 3\n") != std::string::npos);

  // A malformed rewrite is an internal error, never a crash.
  wm::Rewrite bad = r;
  bad.faces[0] = 99;
  CHECK_THROWS_AS(wm::rewrite_document(d, bad), wm::Error);
  bad = r;
  bad.sources[0] = 99;
  CHECK_THROWS_AS(wm::rewrite_document(d, bad), wm::Error);
}

// ================================================================================================
// Topology attacks
// ================================================================================================

namespace {

wm::Document doc_of_mesh(const wm::Mesh& m, wm::Format f, const std::string& name) {
  return wm::read_document(wm::write_mesh(m, f).bytes, name);
}

wm::Output attack(const wm::Document& d, const wm::TopologyAttack& a, wm::AttackReport* rep = nullptr) {
  return wm::rewrite_document(d, wm::topology_rewrite(d, d.mesh.positions, a, rep));
}

// Faces as position triples, each rotated to start at its smallest corner, sorted.
std::vector<std::array<double, 9>> face_multiset(const wm::Mesh& m) {
  std::vector<std::array<double, 9>> out = face_positions(m, false);
  for (auto& f : out) {
    std::array<double, 9> best = f;
    for (int r = 1; r < 3; ++r) {
      std::array<double, 9> g;
      for (int c = 0; c < 3; ++c)
        for (int k = 0; k < 3; ++k) g[std::size_t(3 * c + k)] = f[std::size_t(3 * ((c + r) % 3) + k)];
      best = std::min(best, g);
    }
    f = best;
  }
  std::sort(out.begin(), out.end());
  return out;
}

// A noisy torus: no two vertices share a coordinate.
wm::Mesh noisy_torus() {
  wm::Mesh m = wmtest::torus(24, 12);
  wmtest::Rng rng(7);
  for (double& x : m.positions) x += 1e-3 * (rng.uniform() - 0.5);
  return m;
}

}  // namespace

TEST_CASE("crop removes F of the vertices (within one), the faces that touch them and the orphans") {
  const wm::Mesh m = noisy_torus();
  for (int axis = 0; axis < 3; ++axis)
    for (double F : {0.0, 0.1, 0.37}) {
      INFO("axis " << axis << " F " << F);
      wm::Document d = doc_of_mesh(m, wm::Format::obj, "t.obj");
      wm::AttackReport rep;
      wm::Document r = wm::read_document(attack(d, wm::CropOptions{F, axis}, &rep).bytes, "t.obj");
      const double n = double(m.num_vertices());
      std::uint64_t removed = 0;
      double plane = 0;
      for (const auto& [k, v] : rep.integers)
        if (k == "vertices_removed") removed = v;
      for (const auto& [k, v] : rep.numbers)
        if (k == "plane") plane = v;
      CHECK(std::fabs(double(removed) - F * n) <= 1.0);
      // The kept faces are exactly those with every corner at or below the plane.
      std::size_t expect = 0;
      for (std::size_t f = 0; f < m.num_faces(); ++f) {
        bool below = true;
        for (int c = 0; c < 3; ++c)
          below = below && m.positions[3 * m.faces[3 * f + std::size_t(c)] + std::size_t(axis)] <= plane;
        expect += below;
      }
      CHECK(r.mesh.num_faces() == expect);
      CHECK(referenced_vertices(r.mesh) == r.mesh.num_vertices());  // orphans dropped
      CHECK(double(r.mesh.num_vertices()) <= n - double(removed));
      for (std::size_t v = 0; v < r.mesh.num_vertices(); ++v)
        CHECK(r.mesh.positions[3 * v + std::size_t(axis)] <= plane);
    }
  CHECK_THROWS_AS(wm::validate_attack(wm::TopologyAttack{wm::CropOptions{1.0, 0}}), wm::UsageError);
  CHECK_THROWS_AS(wm::validate_attack(wm::TopologyAttack{wm::CropOptions{-0.1, 0}}), wm::UsageError);
  CHECK_THROWS_AS(wm::validate_attack(wm::TopologyAttack{wm::CropOptions{0.1, 3}}), wm::UsageError);
}

TEST_CASE("reorder: the same mesh up to the permutation, seeded, and the same recovered hierarchy") {
  wm::Mesh base = wmtest::icosahedron();
  wm::Mesh m = wm::subdivide_midpoint(base, 2);
  for (wm::Format f : {wm::Format::obj, wm::Format::ply, wm::Format::off, wm::Format::stl, wm::Format::glb}) {
    INFO(wm::format_name(f));
    wm::Document d = doc_of_mesh(m, f, std::string("m.") + wm::format_name(f));
    wm::Output a = attack(d, wm::ReorderOptions{5});
    wm::Document r = wm::read_document(a.bytes, d.name);
    CHECK(r.mesh.num_vertices() == d.mesh.num_vertices());
    CHECK(r.mesh.faces != d.mesh.faces);
    CHECK(face_multiset(r.mesh) == face_multiset(d.mesh));
    CHECK(attack(d, wm::ReorderOptions{5}).bytes == a.bytes);
    CHECK(attack(d, wm::ReorderOptions{6}).bytes != a.bytes);
    CHECK(wm::recover_hierarchy(r.mesh).levels.size() == wm::recover_hierarchy(d.mesh).levels.size());
    CHECK(wm::recover_hierarchy(r.mesh).levels.size() == 2);
  }
}

TEST_CASE("subdivide midpoint: semi-regular with depth = levels over the input, UVs interpolated") {
  wm::Document d = doc_of_mesh(wmtest::icosahedron(), wm::Format::obj, "i.obj");
  REQUIRE(wm::recover_hierarchy(d.mesh).levels.empty());
  for (int levels : {1, 2, 3}) {
    wm::Document r = wm::read_document(attack(d, wm::SubdivideOptions{levels}).bytes, "i.obj");
    CHECK(r.mesh.num_faces() == d.mesh.num_faces() << (2 * levels));
    CHECK(wm::recover_hierarchy(r.mesh).levels.size() == std::size_t(levels));
  }
  CHECK_THROWS_AS(wm::validate_attack(wm::TopologyAttack{wm::SubdivideOptions{-1}}), wm::UsageError);
  CHECK_THROWS_AS(wm::validate_attack(wm::TopologyAttack{wm::SubdivideOptions{9}}), wm::UsageError);

  // A textured glTF: every edge midpoint of the input, position and UV together, is a vertex of
  // the output, and the glTF welded mesh is one level deeper.
  const std::string in = data_path("gltf-assimp-tests/BoxTextured-glTF-Embedded/BoxTextured.gltf");
  wm::Document g = wm::read_document_file(in);
  const std::string tmp = wmtest::temp_dir();
  const std::string out = save(tmp, "box.gltf", attack(g, wm::SubdivideOptions{1}));
  auto pos_uv = [](const std::string& path) {
    std::vector<wm::Resource> loaded;
    wm::io::gltf::LoadContext ctx;
    ctx.base_dir = path.substr(0, path.find_last_of('/'));
    ctx.loaded = &loaded;
    wm::io::gltf::Asset a = wm::io::gltf::load_asset(wmtest::read_bytes(path), path, ctx);
    std::vector<std::array<float, 5>> pu;
    for (const auto& mesh : a.json["meshes"])
      for (const auto& prim : mesh["primitives"]) {
        auto values = [&](const char* name) {
          return wm::io::gltf::read_accessor(
              a, wm::io::gltf::resolve_accessor(a, prim["attributes"][name].get<std::size_t>()));
        };
        const std::vector<double> p = values("POSITION"), t = values("TEXCOORD_0");
        for (std::size_t i = 0; 3 * i < p.size(); ++i)
          pu.push_back(
              {float(p[3 * i]), float(p[3 * i + 1]), float(p[3 * i + 2]), float(t[2 * i]), float(t[2 * i + 1])});
      }
    return pu;
  };
  const auto before = pos_uv(in);
  const auto after = pos_uv(out);
  std::set<std::array<float, 5>> have(after.begin(), after.end());
  const std::vector<std::uint32_t> sf = wm::source_faces(g);
  REQUIRE(before.size() == g.welded_of_source.size());
  std::size_t midpoints = 0;
  for (std::size_t f = 0; f < sf.size() / 3; ++f)
    for (int c = 0; c < 3; ++c) {
      const auto& a = before[sf[3 * f + std::size_t(c)]];
      const auto& b = before[sf[3 * f + std::size_t((c + 1) % 3)]];
      std::array<float, 5> mid;
      for (std::size_t k = 0; k < 5; ++k) mid[k] = float(0.5 * (double(a[k]) + double(b[k])));
      CHECK(have.count(mid) == 1);
      ++midpoints;
    }
  CHECK(midpoints == 3 * g.mesh.num_faces());
  wm::Document rg = wm::read_document_file(out);
  CHECK(rg.mesh.num_faces() == 4 * g.mesh.num_faces());
  CHECK(rg.mesh.num_vertices() == wm::subdivide_midpoint(g.mesh, 1).num_vertices());
}

TEST_CASE("simplify: edges down to the ratio, vertices a subset of the input, seeded-free determinism") {
  const wm::Mesh m = noisy_torus();
  for (wm::Format f : {wm::Format::obj, wm::Format::glb}) {
    wm::Document d = doc_of_mesh(m, f, std::string("t.") + wm::format_name(f));
    for (double R : {1.0, 0.5, 0.2}) {
      INFO(wm::format_name(f) << " R " << R);
      wm::AttackReport rep;
      wm::Output o = attack(d, wm::SimplifyOptions{R}, &rep);
      wm::Document r = wm::read_document(o.bytes, d.name);
      const std::size_t e0 = wm::vertex_adjacency(d.mesh).neighbours.size() / 2;
      const std::size_t e1 = wm::vertex_adjacency(r.mesh).neighbours.size() / 2;
      CHECK(double(e1) <= std::round(R * double(e0)));
      CHECK(double(e1) >= std::round(R * double(e0)) - 3);
      // Closed torus stays closed and of genus 1: V − E + F = 0.
      CHECK(double(r.mesh.num_vertices()) - double(e1) + double(r.mesh.num_faces()) == 0.0);
      std::set<std::array<double, 3>> input;
      for (std::size_t v = 0; v < d.mesh.num_vertices(); ++v) input.insert(d.mesh.vertex(v));
      for (std::size_t v = 0; v < r.mesh.num_vertices(); ++v) CHECK(input.count(r.mesh.vertex(v)) == 1);
      CHECK(attack(d, wm::SimplifyOptions{R}).bytes == o.bytes);
    }
  }
  CHECK_THROWS_AS(wm::validate_attack(wm::TopologyAttack{wm::SimplifyOptions{0.0}}), wm::UsageError);
  CHECK_THROWS_AS(wm::validate_attack(wm::TopologyAttack{wm::SimplifyOptions{1.5}}), wm::UsageError);
}

TEST_CASE("draco: positions on a 2^B grid per axis, the same faces up to order, attributes kept") {
  const wm::Mesh m = noisy_torus();
  for (wm::Format f : {wm::Format::obj, wm::Format::ply, wm::Format::glb}) {
    wm::Document d = doc_of_mesh(m, f, std::string("t.") + wm::format_name(f));
    for (int B : {14, 8}) {
      INFO(wm::format_name(f) << " B " << B);
      wm::AttackReport rep;
      wm::Rewrite rw = wm::topology_rewrite(d, d.mesh.positions, wm::DracoOptions{B}, &rep);
      wm::Document r = wm::read_document(wm::rewrite_document(d, rw).bytes, d.name);
      // At most 2^B distinct values per axis, moved by at most a grid step.
      double range = 0;
      for (int k = 0; k < 3; ++k) {
        double lo = HUGE_VAL, hi = -HUGE_VAL;
        for (std::size_t v = 0; v < d.mesh.num_vertices(); ++v) {
          lo = std::min(lo, d.mesh.positions[3 * v + std::size_t(k)]);
          hi = std::max(hi, d.mesh.positions[3 * v + std::size_t(k)]);
        }
        range = std::max(range, hi - lo);
        std::set<double> values;
        for (std::size_t v = 0; v < r.mesh.num_vertices(); ++v) values.insert(r.mesh.positions[3 * v + std::size_t(k)]);
        CHECK(values.size() <= (std::size_t(1) << B));
      }
      const double step = range / double((1 << B) - 1);
      // Every new vertex is an input vertex moved by at most a step per axis (1e-6 for float32).
      std::size_t faces_after = 0;
      for (const auto& [k, v] : rep.integers)
        if (k == "faces_after") faces_after = v;
      CHECK(r.mesh.num_faces() == faces_after);
      if (B == 14) CHECK(r.mesh.num_faces() == d.mesh.num_faces());
      for (std::size_t i = 0; i < rw.num_vertices(); ++i) {
        REQUIRE(rw.offsets[i + 1] - rw.offsets[i] == 1);
        const std::size_t s = rw.sources[rw.offsets[i]];
        for (std::size_t k = 0; k < 3; ++k)
          CHECK(std::fabs(rw.positions[3 * i + k] - d.mesh.positions[3 * std::size_t(d.welded_of_source[s]) + k]) <=
                step + 1e-6);
      }
    }
  }
  CHECK_THROWS_AS(wm::validate_attack(wm::TopologyAttack{wm::DracoOptions{0}}), wm::UsageError);
}

TEST_CASE("subdivide loop: OpenMesh's mesh, attributes follow the same stencils as the positions") {
  // A PLY whose u, v properties equal x and y + z: any subdivision whose attribute weights are
  // its position weights keeps u = x and v = y + z at every new vertex.
  wm::Mesh m = wmtest::grid_patch(4);
  wmtest::Rng rng(3);
  for (double& x : m.positions) x += 0.05 * rng.uniform();
  std::string text = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(m.num_vertices()) +
                     "\nproperty double x\nproperty double y\nproperty double z\nproperty double u\nproperty double v\n"
                     "element face " +
                     std::to_string(m.num_faces()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  char buf[256];
  for (std::size_t i = 0; i < m.num_vertices(); ++i) {
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %.17g %.17g\n", m.positions[3 * i], m.positions[3 * i + 1],
                  m.positions[3 * i + 2], m.positions[3 * i], m.positions[3 * i + 1] + m.positions[3 * i + 2]);
    text += buf;
  }
  for (std::size_t f = 0; f < m.num_faces(); ++f)
    text += "3 " + std::to_string(m.faces[3 * f]) + " " + std::to_string(m.faces[3 * f + 1]) + " " +
            std::to_string(m.faces[3 * f + 2]) + "\n";
  wm::Document d = doc_of(text, "g.ply");
  for (auto scheme : {wm::SubdivisionScheme::loop, wm::SubdivisionScheme::midpoint, wm::SubdivisionScheme::sqrt3})
    for (int levels : {1, 2}) {
      INFO("levels " << levels << " scheme " << int(scheme));
      wm::Rewrite rw = wm::topology_rewrite(d, d.mesh.positions, wm::SubdivideOptions{levels, scheme});
      for (std::size_t i = 0; i < rw.num_vertices(); ++i) {
        double sum = 0;
        for (std::size_t k = rw.offsets[i]; k < rw.offsets[i + 1]; ++k) sum += rw.weights[k];
        CHECK(std::fabs(sum - 1) < 1e-12);
      }
      const std::string out = text_of(wm::rewrite_document(d, rw));
      wm::Document r = wm::read_document(std::vector<std::uint8_t>(out.begin(), out.end()), "g.ply");
      const std::size_t split = scheme == wm::SubdivisionScheme::sqrt3 ? 3 : 4;
      CHECK(r.mesh.num_faces() == d.mesh.num_faces() * (levels == 1 ? split : split * split));
      std::istringstream in(out.substr(out.find("end_header\n") + 11));
      for (std::size_t i = 0; i < r.mesh.num_vertices(); ++i) {
        double x, y, z, u, v;
        in >> x >> y >> z >> u >> v;
        CHECK(std::fabs(u - x) < 1e-12);
        CHECK(std::fabs(v - (y + z)) < 1e-12);
      }
      if (scheme != wm::SubdivisionScheme::midpoint) {
        // Loop and sqrt3 move the old vertices (they approximate), midpoint does not.
        bool moved = false;
        for (std::size_t i = 0; i < 3 * d.mesh.num_vertices(); ++i)
          moved = moved || r.mesh.positions[i] != d.mesh.positions[i];
        CHECK(moved);
      } else {
        for (std::size_t i = 0; i < 3 * d.mesh.num_vertices(); ++i) CHECK(r.mesh.positions[i] == d.mesh.positions[i]);
      }
    }
  // Closed mesh: V' = V + E per level.
  wm::Document ico = doc_of_mesh(wmtest::icosahedron(), wm::Format::obj, "i.obj");
  wm::Document r = wm::read_document(attack(ico, wm::SubdivideOptions{1, wm::SubdivisionScheme::loop}).bytes, "i.obj");
  CHECK(r.mesh.num_vertices() == 12 + 30);
  CHECK(r.mesh.num_faces() == 80);
}

TEST_CASE(
    "subdivide --scheme sqrt3: Kobbelt's step on the icosahedron (centroids, relaxed old vertices, flipped edges)") {
  // One √3 step of a closed mesh: V' = V + F, F' = 3F; each new vertex is its face's centroid and
  // has valence 6; each old vertex keeps valence n and moves to (1 − α)v + (α/n)Σ ring with
  // α = (4 − 2 cos(2π/n))/9; every old edge is flipped, so no two old vertices stay adjacent.
  const wm::Mesh ico = wmtest::icosahedron();
  const wm::Document d = doc_of_mesh(ico, wm::Format::obj, "i.obj");
  wm::AttackReport rep;
  const wm::Document r =
      wm::read_document(attack(d, wm::SubdivideOptions{1, wm::SubdivisionScheme::sqrt3}, &rep).bytes, "i.obj");
  REQUIRE(r.mesh.num_vertices() == 12 + 20);
  REQUIRE(r.mesh.num_faces() == 60);
  CHECK(rep.words == std::vector<std::pair<std::string, std::string>>{{"scheme", "sqrt3"}});
  // Old vertices: the rewrite keeps the order of first use, so find each by its relaxed position.
  const double alpha = (4.0 - 2.0 * std::cos(2.0 * M_PI / 5.0)) / 9.0;
  std::vector<std::set<std::uint32_t>> ring(12);
  for (std::size_t f = 0; f < ico.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      ring[ico.faces[3 * f + k]].insert(ico.faces[3 * f + (k + 1) % 3]);
      ring[ico.faces[3 * f + k]].insert(ico.faces[3 * f + (k + 2) % 3]);
    }
  auto find = [&](const double* x) {
    for (std::size_t v = 0; v < r.mesh.num_vertices(); ++v) {
      const double* y = &r.mesh.positions[3 * v];
      if (std::fabs(x[0] - y[0]) + std::fabs(x[1] - y[1]) + std::fabs(x[2] - y[2]) < 1e-12) return int(v);
    }
    return -1;
  };
  std::vector<char> old(r.mesh.num_vertices(), 0);
  for (std::uint32_t v = 0; v < 12; ++v) {
    double x[3];
    for (int k = 0; k < 3; ++k) {
      double s = 0;
      for (std::uint32_t u : ring[v]) s += ico.positions[3 * u + k];
      x[k] = (1 - alpha) * ico.positions[3 * v + k] + alpha / 5.0 * s;
    }
    const int at = find(x);
    REQUIRE(at >= 0);
    old[std::size_t(at)] = 1;
  }
  for (std::size_t f = 0; f < ico.num_faces(); ++f) {
    double c[3];
    for (int k = 0; k < 3; ++k)
      c[k] = (ico.positions[3 * ico.faces[3 * f] + k] + ico.positions[3 * ico.faces[3 * f + 1] + k] +
              ico.positions[3 * ico.faces[3 * f + 2] + k]) /
             3.0;
    const int at = find(c);
    REQUIRE(at >= 0);
    CHECK(!old[std::size_t(at)]);
  }
  std::vector<std::set<std::uint32_t>> adj(r.mesh.num_vertices());
  for (std::size_t f = 0; f < r.mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) adj[r.mesh.faces[3 * f + k]].insert(r.mesh.faces[3 * f + (k + 1) % 3]);
  for (std::size_t v = 0; v < adj.size(); ++v) {
    CHECK(adj[v].size() == (old[v] ? 5u : 6u));
    if (old[v])
      for (std::uint32_t u : adj[v]) CHECK(!old[u]);
  }
}

TEST_CASE("every topology attack's glTF output passes the validator") {
  const std::string tmp = wmtest::temp_dir();
  std::vector<std::string> inputs, outputs;
  std::vector<std::pair<std::string, std::string>> pairs;
  const std::vector<wm::TopologyAttack> attacks = {wm::CropOptions{0.3, 1},
                                                   wm::ReorderOptions{3},
                                                   wm::SubdivideOptions{1},
                                                   wm::SimplifyOptions{0.5},
                                                   wm::DracoOptions{11},
                                                   wm::SubdivideOptions{1, wm::SubdivisionScheme::loop},
                                                   wm::SubdivideOptions{1, wm::SubdivisionScheme::sqrt3}};
  for (const std::string& rel : gltf_assets()) {
    const std::string in = data_path(rel);
    inputs.push_back(in);
    wm::Document d = wm::read_document_file(in);
    for (std::size_t a = 0; a < attacks.size(); ++a) {
      INFO(rel << " " << wm::attack_name(attacks[a]));
      if (std::holds_alternative<wm::SubdivideOptions>(attacks[a]) && d.mesh.num_faces() > 20000) continue;
      INFO(wm::attack_name(attacks[a]) << " " << a);
      const std::string dir = tmp + "/" + std::to_string(outputs.size());
      wm::WriteOptions wo;
      wo.output_stem = "out";
      const std::string out = save(dir, "out." + ext_of(in),
                                   wm::rewrite_document(d, wm::topology_rewrite(d, d.mesh.positions, attacks[a]), wo));
      outputs.push_back(out);
      pairs.emplace_back(in, out);
      wm::Document r = wm::read_document_file(out);  // reads back
      CHECK(r.mesh.num_faces() > 0);
    }
  }
  std::map<std::string, std::string> first;
  auto vin = validator_errors(inputs);
  auto vout = validator_errors(outputs, &first);
  for (const auto& [in, out] : pairs) {
    INFO(in << " -> " << out << ": " << first[out]);
    if (vin[in] == 0) CHECK(vout[out] == 0);
    else CHECK(vout[out] <= vin[in]);
  }
}

TEST_CASE("wm-attack: crop, reorder, subdivide, simplify, draco from the command line") {
  const std::string tmp = wmtest::temp_dir();
  wmtest::write_bytes(tmp + "/m.obj", wm::write_mesh(noisy_torus(), wm::Format::obj).bytes);
  const std::string t = wmtest::tool("wm-attack");
  auto r = wmtest::run(t + " crop --fraction 0.25 --axis z " + tmp + "/m.obj -o " + tmp + "/c.obj");
  CHECK(r.status == 0);
  CHECK(wm::read_document_file(tmp + "/c.obj").mesh.num_vertices() < noisy_torus().num_vertices());
  r = wmtest::run(t + " chain \"subdivide --levels 1\" \"reorder --seed 2\" \"noise --amplitude 0.05\" " + tmp +
                  "/m.obj -o " + tmp + "/s.glb --json");
  CHECK(r.status == 0);
  CHECK(r.out.find("\"attack\":\"subdivide\"") != std::string::npos);
  CHECK(wm::read_document_file(tmp + "/s.glb").mesh.num_faces() == 4 * noisy_torus().num_faces());
  // A .gltf with sidecar files through a chain that mixes topology and position steps.
  const std::string duck = data_path("gltf-draco-testdata/Duck/glTF/Duck.gltf");
  REQUIRE(std::system(("mkdir -p '" + tmp + "/duck'").c_str()) == 0);
  r = wmtest::run(t + " chain \"crop --fraction 0.2 --axis y\" \"taubin --iterations 2\" \"subdivide\" '" + duck +
                  "' -o " + tmp + "/duck/d.gltf");
  CHECK(r.status == 0);
  CHECK(validator_errors({tmp + "/duck/d.gltf"})[tmp + "/duck/d.gltf"] == 0);
  CHECK(wm::read_document_file(tmp + "/duck/d.gltf").mesh.num_faces() > wm::read_document_file(duck).mesh.num_faces());
  CHECK(wmtest::run(t + " crop --fraction 1.5 " + tmp + "/m.obj -o " + tmp + "/x.obj").status == 2);
  CHECK(wmtest::run(t + " subdivide --scheme loop " + tmp + "/m.obj -o " + tmp + "/x.obj").status == 0);
  CHECK(wmtest::run(t + " subdivide --scheme butterfly " + tmp + "/m.obj -o " + tmp + "/x.obj").status == 2);
  r = wmtest::run(t + " simplify --ratio 0.5 " + tmp + "/m.obj -o " + tmp + "/x.obj");
  CHECK(r.status == 0);
  CHECK(wmtest::run(t + " simplify --ratio 0 " + tmp + "/m.obj -o " + tmp + "/x.obj").status == 2);
  CHECK(wmtest::run(t + " draco --position-bits 11 " + tmp + "/m.obj -o " + tmp + "/x.obj").status == 0);
  CHECK(wmtest::run(t + " draco --position-bits 31 " + tmp + "/m.obj -o " + tmp + "/x.obj").status == 2);
}

TEST_CASE("rewrite of a KHR_mesh_quantization asset: normalized UVs interpolated and quantized again to their type") {
  // The Duck through gltf-transform quantize: normalized unsigned-short UVs, normalized short
  // normals (6-byte elements: padded to 8 on output).
  const std::string tmp = wmtest::temp_dir();
  const std::string in = data_path("gltf-draco-testdata/Duck/glTF-Binary/Duck.glb");
  const std::string quantized = tmp + "/q.glb";
  const std::string gt = wmtest::source_dir() + "/node_modules/.bin/gltf-transform";
  REQUIRE(wmtest::file_exists(gt));
  REQUIRE(wmtest::run(wmtest::node_binary() + " '" + gt + "' quantize '" + in + "' '" + quantized + "'").status == 0);
  const wm::Document d = wm::read_document_file(quantized);
  auto uv_accessor = [](const wm::io::gltf::Asset& a) {
    return a.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"].get<std::size_t>();
  };
  wm::io::gltf::LoadContext ctx;
  ctx.resources = &d.resources;
  const wm::io::gltf::Asset qa = wm::io::gltf::load_asset(d.bytes, quantized, ctx);
  REQUIRE(qa.json["meshes"][0]["primitives"].size() == 1);
  const auto qi = wm::io::gltf::resolve_accessor(qa, uv_accessor(qa));
  REQUIRE(qi.normalized);
  REQUIRE(qi.component_type != wm::io::gltf::kFloat);
  std::vector<double> uv_in = wm::io::gltf::read_accessor(qa, qi);
  for (double& x : uv_in) x = wm::io::gltf::normalize_component(x, qi.component_type);

  const wm::Rewrite r = wm::topology_rewrite(d, d.mesh.positions, wm::SubdivideOptions{1});
  const std::string out = save(tmp, "o.glb", wm::rewrite_document(d, r));
  CHECK(validator_errors({out})[out] == 0);
  const wm::Document o = wm::read_document_file(out);
  const wm::io::gltf::Asset oa = wm::io::gltf::load_asset(o.bytes, out, ctx);
  const auto oi = wm::io::gltf::resolve_accessor(oa, uv_accessor(oa));
  CHECK(oi.component_type == qi.component_type);  // still quantized, same type
  CHECK(oi.normalized);
  REQUIRE(oi.count == r.num_vertices());
  std::vector<double> uv_out = wm::io::gltf::read_accessor(oa, oi);
  // Against an independent float interpolation of the input's UVs with the rewrite's weights.
  double worst = 0;
  for (std::size_t v = 0; v < r.num_vertices(); ++v)
    for (std::size_t c = 0; c < 2; ++c) {
      double expected = 0;
      for (std::size_t k = r.offsets[v]; k < r.offsets[v + 1]; ++k)
        expected += r.weights[k] * uv_in[2 * r.sources[k] + c];
      worst = std::max(worst,
                       std::fabs(wm::io::gltf::normalize_component(uv_out[2 * v + c], oi.component_type) - expected));
    }
  const double step = wm::io::gltf::normalize_component(1.0, qi.component_type);
  MESSAGE("max UV error after midpoint subdivision: " << worst << " (" << worst / step << " quantization steps)");
  CHECK(worst <= 0.5 * step + 1e-12);
  // Normals: still normalized shorts, unit length within the quantization.
  auto normal_of = [](const wm::io::gltf::Asset& a) {
    return wm::io::gltf::resolve_accessor(
        a, a.json["meshes"][0]["primitives"][0]["attributes"]["NORMAL"].get<std::size_t>());
  };
  const auto ni = normal_of(qa), no = normal_of(oa);
  CHECK(no.component_type == ni.component_type);
  CHECK(no.normalized == ni.normalized);
  std::vector<double> n = wm::io::gltf::read_accessor(oa, no);
  double worst_length = 0;
  for (std::size_t v = 0; 3 * v < n.size(); ++v) {
    double len = 0;
    for (std::size_t c = 0; c < 3; ++c)
      len += std::pow(wm::io::gltf::normalize_component(n[3 * v + c], no.component_type), 2);
    worst_length = std::max(worst_length, std::fabs(std::sqrt(len) - 1));
  }
  CHECK(worst_length < 1e-3);
  const std::size_t before = wmtest::read_bytes(quantized).size(), after = wmtest::read_bytes(out).size();
  MESSAGE("quantized Duck: " << before << " bytes, after one midpoint subdivision " << after << " bytes (×"
                             << double(after) / double(before) << ")");
}

namespace {

// A GLB of `json` (text) and the binary chunk `bin`, both padded to 4 bytes.
std::vector<std::uint8_t> glb_of(const nlohmann::json& json, std::vector<std::uint8_t> bin) {
  std::string text = json.dump();
  while (text.size() % 4) text.push_back(' ');
  while (bin.size() % 4) bin.push_back(0);
  std::vector<std::uint8_t> out;
  auto u32 = [&out](std::size_t v) { wm::io::gltf::append_u32(out, std::uint32_t(v)); };
  u32(0x46546C67);  // "glTF"
  u32(2);
  u32(12 + 8 + text.size() + 8 + bin.size());
  u32(text.size());
  u32(0x4E4F534A);  // JSON
  out.insert(out.end(), text.begin(), text.end());
  u32(bin.size());
  u32(0x004E4942);  // BIN
  out.insert(out.end(), bin.begin(), bin.end());
  return out;
}

template <class T>
void append_le(std::vector<std::uint8_t>& bytes, T v) {
  std::uint8_t b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  bytes.insert(bytes.end(), b, b + sizeof(T));
}

// A GLB of one primitive: float positions (3 per element) and unsigned-short triangles.
std::vector<std::uint8_t> one_primitive_glb(const std::vector<float>& positions,
                                            const std::vector<std::uint16_t>& tris) {
  std::vector<std::uint8_t> bin;
  for (float x : positions) append_le(bin, x);
  const std::size_t plen = bin.size();
  for (std::uint16_t i : tris) append_le(bin, i);
  std::vector<float> lo(3, positions[0]), hi(3, positions[0]);
  for (std::size_t i = 0; i < positions.size(); ++i) {
    lo[i % 3] = std::min(lo[i % 3], positions[i]);
    hi[i % 3] = std::max(hi[i % 3], positions[i]);
  }
  nlohmann::json j = {{"asset", {{"version", "2.0"}}},
                      {"scene", 0},
                      {"scenes", {{{"nodes", {0}}}}},
                      {"nodes", {{{"mesh", 0}}}},
                      {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}}}}}},
                      {"accessors",
                       {{{"bufferView", 0},
                         {"componentType", 5126},
                         {"count", positions.size() / 3},
                         {"type", "VEC3"},
                         {"min", lo},
                         {"max", hi}},
                        {{"bufferView", 1}, {"componentType", 5123}, {"count", tris.size()}, {"type", "SCALAR"}}}},
                      {"bufferViews",
                       {{{"buffer", 0}, {"byteLength", plen}, {"target", 34962}},
                        {{"buffer", 0}, {"byteOffset", plen}, {"byteLength", bin.size() - plen}, {"target", 34963}}}},
                      {"buffers", {{{"byteLength", (bin.size() + 3) & ~std::size_t(3)}}}}};
  return glb_of(j, bin);
}

// The triangles stored in a glTF output (every primitive's indices), in file order.
std::size_t stored_triangles(const wm::Output& out, const std::string& name) {
  const std::vector<wm::Resource> res = out.sidecars;
  wm::io::gltf::LoadContext ctx;
  ctx.resources = &res;
  const wm::io::gltf::Asset a = wm::io::gltf::load_asset(out.bytes, name, ctx);
  std::size_t n = 0;
  for (const auto& mesh : a.json["meshes"])
    for (const auto& prim : mesh["primitives"])
      n += a.json["accessors"][prim["indices"].get<std::size_t>()]["count"].get<std::size_t>() / 3;
  return n;
}

}  // namespace

TEST_CASE("rewrite: the identity rewrite of a GLB whose positions coincide keeps the triangles the weld left out") {
  // An octahedron whose 7 elements (vertex 5 split by a seam copy, 6) all lie at one point: the
  // elements with open rings in the file (0, 1, 5, 6) weld into one vertex, so 4 of the 8
  // triangles repeat a vertex and are left out of the mesh. Written without them, the rings of
  // 2 and 3 open as well, and the read-back welds them too: no face left (the fuzz finding
  // fuzz/regressions/glb/rewrite-rewelds-coincident-positions.glb, 320 → 242 → 188 triangles).
  const std::vector<float> positions(7 * 3, 0.25f);
  const std::vector<std::uint16_t> tris = {4, 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 6, 2, 0, 6, 1, 2, 5, 3, 1, 5, 0, 3};
  const wm::Document d = wm::read_document(one_primitive_glb(positions, tris), "coincident.glb");
  REQUIRE(d.mesh.num_faces() == 4);
  const wm::Output out = wm::rewrite_document(d, wm::identity_rewrite(d));
  CHECK(stored_triangles(out, "coincident.glb") == 8);  // the file's triangles, all of them
  const wm::Document back = wm::read_document(out.bytes, "coincident.glb", wm::ReadOptions{}, out.sidecars);
  CHECK(back.welded_of_source == d.welded_of_source);
  CHECK(back.mesh.faces == d.mesh.faces);
  // The same with distinct positions (no weld at all): nothing was left out, nothing is added.
  std::vector<float> spread(positions.size());
  for (std::size_t i = 0; i < spread.size(); ++i) spread[i] = float(i * 7 % 11);
  const wm::Document e = wm::read_document(one_primitive_glb(spread, tris), "spread.glb");
  const wm::Output eo = wm::rewrite_document(e, wm::identity_rewrite(e));
  CHECK(stored_triangles(eo, "spread.glb") == 8);
  CHECK(wm::read_document(eo.bytes, "spread.glb", wm::ReadOptions{}, eo.sidecars).mesh.faces == e.mesh.faces);
}

namespace {

bool uses_extension(const wm::io::gltf::Asset& a, const std::string& ext) {
  if (!a.json.contains("extensionsUsed")) return false;
  for (const auto& e : a.json["extensionsUsed"])
    if (e.is_string() && e.get<std::string>() == ext) return true;
  return false;
}

wm::io::gltf::Asset asset_of(const wm::Document& d) {
  wm::io::gltf::LoadContext ctx;
  ctx.resources = &d.resources;
  return wm::io::gltf::load_asset(d.bytes, d.name, ctx);
}

// The quantization bits of every Draco-compressed attribute, as "mesh/primitive/NAME" -> bits.
std::map<std::string, int> draco_bits(const wm::io::gltf::Asset& a) {
  std::map<std::string, int> bits;
  for (std::size_t m = 0; m < a.json["meshes"].size(); ++m)
    for (std::size_t p = 0; p < a.json["meshes"][m]["primitives"].size(); ++p) {
      const auto& prim = a.json["meshes"][m]["primitives"][p];
      if (!prim.contains("extensions") || !prim["extensions"].contains("KHR_draco_mesh_compression")) continue;
      const auto& ext = prim["extensions"]["KHR_draco_mesh_compression"];
      const auto& bv = a.json["bufferViews"][ext["bufferView"].get<std::size_t>()];
      const auto& buf = a.buffers[bv["buffer"].get<std::size_t>()].bytes;
      const wm::io::gltf::DracoData dd = wm::io::gltf::decode_draco(buf.data() + bv.value("byteOffset", std::size_t(0)),
                                                                    bv["byteLength"].get<std::size_t>(), -1, "x", "x");
      for (auto it = ext["attributes"].begin(); it != ext["attributes"].end(); ++it)
        for (const auto& at : dd.attributes)
          if (at.unique_id == it.value().get<std::uint32_t>())
            bits[std::to_string(m) + "/" + std::to_string(p) + "/" + it.key()] = at.quantization_bits;
    }
  return bits;
}

// Each axis of the faces' corners, sorted: two meshes that are the same up to vertex and face
// order and a move of at most t per coordinate differ by at most t here.
// The Draco attributes of `out` are those of `in`, with the same bits; POSITION may have more
// (the rewrite adds bits where new vertices would share a grid point), or 0 (stored losslessly
// where 3 more bits did not keep them apart).
bool same_draco_bits(const std::map<std::string, int>& in, const std::map<std::string, int>& out) {
  if (in.size() != out.size()) return false;
  for (const auto& [key, bits] : in) {
    auto it = out.find(key);
    if (it == out.end()) return false;
    const bool position = key.size() >= 9 && key.compare(key.size() - 9, 9, "/POSITION") == 0;
    if (position ? it->second < bits && it->second != 0 : it->second != bits) return false;
    if (position && it->second != bits) MESSAGE(key << ": " << bits << " -> " << it->second << " position bits");
  }
  return true;
}

std::array<std::vector<double>, 3> sorted_corners(const std::vector<double>& positions,
                                                  const std::vector<std::uint32_t>& faces) {
  std::array<std::vector<double>, 3> axes;
  for (std::uint32_t v : faces)
    for (std::size_t k = 0; k < 3; ++k) axes[k].push_back(positions[3 * std::size_t(v) + k]);
  for (auto& a : axes) std::sort(a.begin(), a.end());
  return axes;
}

std::size_t document_bytes(const std::string& path) {
  const wm::Document d = wm::read_document_file(path);
  std::size_t n = d.bytes.size();
  for (const wm::Resource& r : d.resources) n += r.bytes.size();
  return n;
}

}  // namespace

TEST_CASE(
    "rewrite of a Draco asset: compressed again with the input's quantization bits, validator clean, the same mesh within the quantization step") {
  const std::string tmp = wmtest::temp_dir();
  std::vector<std::string> inputs, outputs;
  for (const std::string& rel : gltf_assets()) {
    const std::string in = data_path(rel);
    const wm::Document d = wm::read_document_file(in);
    const wm::io::gltf::Asset ia = asset_of(d);
    if (!uses_extension(ia, "KHR_draco_mesh_compression")) continue;
    INFO(rel);
    const wm::Rewrite r = wm::topology_rewrite(d, d.mesh.positions, wm::SubdivideOptions{1});
    const std::string out = save(tmp + "/" + std::to_string(inputs.size()), "o.glb", wm::rewrite_document(d, r));
    inputs.push_back(in);
    outputs.push_back(out);
    const wm::Document o = wm::read_document_file(out);
    const wm::io::gltf::Asset oa = asset_of(o);
    // Every Draco attribute still Draco-compressed, with the input's bits.
    CHECK(same_draco_bits(draco_bits(ia), draco_bits(oa)));
    // The same mesh up to vertex order, within the quantization step.
    REQUIRE(o.mesh.num_faces() == r.num_faces());
    const double step = wm::position_storage_step(o);
    const auto want = sorted_corners(r.positions, r.faces), got = sorted_corners(o.mesh.positions, o.mesh.faces);
    double worst = 0;
    for (std::size_t k = 0; k < 3; ++k)
      for (std::size_t i = 0; i < want[k].size(); ++i) worst = std::max(worst, std::fabs(want[k][i] - got[k][i]));
    CHECK(worst <= step);
    // Compressed: the growth well below the floats and indices of the new faces alone (plus 1 KB
    // for the JSON of the new accessors and views).
    const std::size_t raw = 12 * r.num_vertices() + 12 * r.num_faces();
    const std::size_t before = document_bytes(in), after = wmtest::read_bytes(out).size();
    MESSAGE(rel << ": " << before << " -> " << after << " bytes after one midpoint subdivision (x"
                << double(after) / double(before) << "; the new mesh as floats and 32-bit indices: " << raw
                << "); largest move " << worst << ", step " << step);
    CHECK(after < before + raw / 2 + 1024);
  }
  CHECK(inputs.size() >= 6);
  auto vin = validator_errors(inputs);
  std::map<std::string, std::string> first;
  auto vout = validator_errors(outputs, &first);
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    INFO(inputs[i] << " -> " << outputs[i] << ": " << first[outputs[i]]);
    if (vin[inputs[i]] == 0) CHECK(vout[outputs[i]] == 0);
  }
}

TEST_CASE("a Draco asset prepared (two midpoint levels), marked and detected, and it stays Draco-compressed") {
  // The Duck through gltf-transform draco (Edgebreaker, 14-bit positions).
  const std::string tmp = wmtest::temp_dir();
  const std::string gt = wmtest::source_dir() + "/node_modules/.bin/gltf-transform";
  REQUIRE(wmtest::file_exists(gt));
  const std::string in = tmp + "/duck_draco.glb", prepared = tmp + "/prepared.glb", marked = tmp + "/marked.glb";
  REQUIRE(wmtest::run(wmtest::node_binary() + " '" + gt + "' draco '" +
                      data_path("gltf-draco-testdata/Duck/glTF-Binary/Duck.glb") + "' '" + in + "'")
              .status == 0);
  REQUIRE(
      wmtest::run(wmtest::tool("wm-attack") + " -q '" + in + "' -o '" + prepared + "' subdivide --levels 2").status ==
      0);
  REQUIRE(wmtest::run(wmtest::tool("wm-embed") + " -q --key k1 '" + prepared + "' -o '" + marked + "'").status == 0);
  for (const std::string& f : {prepared, marked}) {
    const wm::io::gltf::Asset a = asset_of(wm::read_document_file(f));
    CHECK(same_draco_bits(draco_bits(asset_of(wm::read_document_file(in))), draco_bits(a)));
  }
  const auto present = wmtest::run(wmtest::tool("wm-detect") + " -q --key k1 '" + marked + "'");
  const auto absent = wmtest::run(wmtest::tool("wm-detect") + " -q --key k2 '" + marked + "'");
  CHECK(present.status == 0);
  CHECK(absent.status == 1);
  MESSAGE("Draco Duck: " << wmtest::read_bytes(in).size() << " bytes, prepared " << wmtest::read_bytes(prepared).size()
                         << ", marked " << wmtest::read_bytes(marked).size() << "; detection: " << present.out);
}
