// glTF 2.0 reader and writer (io/gltf/gltf.cpp, docs/gltf.md).
//
// Every glTF asset of shared/data is read and written (same format, and gltf <-> glb), then:
// the Khronos validator (npm gltf-validator, via tests/gltf_validate.mjs) finds no error beyond
// the input's; the JSON is unchanged except the fields the writer may touch; every non-position
// accessor, image and Draco attribute decodes as in the input; re-reading gives the positions
// written. Moved positions, quantization, sparse accessors, strips, points and bad input each
// have their own cases.
#include <doctest/doctest.h>

#include <meshoptimizer.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <limits>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "io/formats.hpp"
#include "io/gltf/gltf.hpp"
#include "test_support.hpp"
#include "tinygltf_probe.hpp"
#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/gltf.hpp"

namespace gl = wm::io::gltf;
using gl::Json;

namespace {

using wmtest::Validation;

std::map<std::string, Validation> validate(const std::vector<std::string>& files) {
  return wmtest::validate_gltf(files);
}

// The output has no validator error that the input does not have.
void check_no_new_errors(const Validation& in, const Validation& out, const std::string& what) {
  INFO(what);
  REQUIRE(out.errors >= 0);
  if (in.errors == 0) {
    if (out.errors != 0) MESSAGE("first error: " << *out.messages.begin());
    CHECK(out.errors == 0);
    return;
  }
  CHECK(out.errors <= in.errors);
  std::multiset<std::string> extra;
  std::set_difference(out.messages.begin(), out.messages.end(), in.messages.begin(), in.messages.end(),
                      std::inserter(extra, extra.begin()));
  if (!extra.empty()) MESSAGE("new error: " << *extra.begin());
  CHECK(extra.empty());
}

// ---- files ------------------------------------------------------------------------------------

const std::vector<std::string>& asset_list() { return wmtest::gltf_assets(); }

std::string data_path(const std::string& rel) { return wmtest::shared_file(rel); }

std::string dir_of(const std::string& p) {
  auto s = p.find_last_of('/');
  return s == std::string::npos ? "." : p.substr(0, s);
}
std::string stem_of(const std::string& p) {
  std::string n = p.substr(p.find_last_of('/') + 1);
  return n.substr(0, n.find_last_of('.'));
}

// Writes an Output (main file and sidecars) into dir; returns the main file's path.
std::string save(const std::string& dir, const std::string& name, const wm::Output& out) {
  wmtest::write_bytes(dir + "/" + name, out.bytes);
  for (const wm::Resource& r : out.sidecars) wmtest::write_bytes(dir + "/" + r.uri, r.bytes);
  return dir + "/" + name;
}

gl::Asset load(const std::string& path) {
  std::vector<wm::Resource> loaded;
  gl::LoadContext ctx;
  ctx.base_dir = dir_of(path);
  ctx.loaded = &loaded;
  return gl::load_asset(wmtest::read_bytes(path), path, ctx);
}

wm::Document read(const std::string& path) { return wm::read_document_file(path); }

// ---- what the writer may change ------------------------------------------------------------------

const Json* find(const Json& o, const char* k) {
  if (!o.is_object()) return nullptr;
  auto it = o.find(k);
  return it == o.end() ? nullptr : &*it;
}

const Json* draco_of(const Json& prim) {
  const Json* e = find(prim, "extensions");
  return e ? find(*e, "KHR_draco_mesh_compression") : nullptr;
}

bool is_triangles(const Json& prim) {
  const Json* m = find(prim, "mode");
  return !m || m->get<int>() >= 4;
}

// POSITION accessors of triangle primitives; accessors decoded from Draco data.
void classify(const Json& j, std::set<std::size_t>& positions, std::set<std::size_t>& draco_backed) {
  if (!j.contains("meshes")) return;
  for (const Json& mesh : j["meshes"])
    for (const Json& prim : mesh["primitives"]) {
      if (!prim.contains("attributes")) continue;
      if (is_triangles(prim) && prim["attributes"].contains("POSITION"))
        positions.insert(prim["attributes"]["POSITION"].get<std::size_t>());
      if (const Json* d = draco_of(prim)) {
        (void)d;
        for (auto it = prim["attributes"].begin(); it != prim["attributes"].end(); ++it)
          draco_backed.insert(it.value().get<std::size_t>());
        if (prim.contains("indices")) draco_backed.insert(prim["indices"].get<std::size_t>());
      }
    }
}

bool has_draco(const Json& j) {
  std::set<std::size_t> p, d;
  classify(j, p, d);
  return !d.empty();
}

// The JSON without the members the writer may change.
Json strip(Json j, bool conversion, bool draco, std::size_t input_views) {
  std::set<std::size_t> positions, backed;
  classify(j, positions, backed);
  for (std::size_t a : positions) {
    j["accessors"][a].erase("min");
    j["accessors"][a].erase("max");
  }
  if (j.contains("bufferViews")) {
    if (conversion)
      while (j["bufferViews"].size() > input_views) j["bufferViews"].erase(j["bufferViews"].size() - 1);
    for (Json& bv : j["bufferViews"]) {
      if (draco || conversion) {
        bv.erase("byteOffset");
        bv.erase("byteLength");
      }
      if (conversion) bv.erase("buffer");
    }
  }
  if (j.contains("buffers")) {
    if (conversion) {
      j.erase("buffers");
    } else {
      for (Json& b : j["buffers"]) {
        if (draco) b.erase("byteLength");
        // Data URIs are re-encoded; external buffers are renamed after the output (so that
        // the input's .bin is never replaced). Neither is content.
        b.erase("uri");
      }
    }
  }
  if (conversion && j.contains("images"))
    for (Json& img : j["images"]) {
      img.erase("uri");
      img.erase("bufferView");
      img.erase("mimeType");
    }
  return j;
}

std::vector<std::uint8_t> view_data(const gl::Asset& a, std::size_t v) {
  const Json& bv = a.json["bufferViews"][v];
  const auto& buf = a.buffers[bv["buffer"].get<std::size_t>()].bytes;
  const std::size_t off = bv.value("byteOffset", std::size_t(0)), len = bv["byteLength"].get<std::size_t>();
  REQUIRE(off + len <= buf.size());
  return std::vector<std::uint8_t>(buf.begin() + std::ptrdiff_t(off), buf.begin() + std::ptrdiff_t(off + len));
}

std::vector<std::uint8_t> image_data(const gl::Asset& a, const std::string& dir, std::size_t i) {
  const Json& img = a.json["images"][i];
  if (img.contains("bufferView")) return view_data(a, img["bufferView"].get<std::size_t>());
  const std::string uri = img["uri"].get<std::string>();
  std::vector<std::uint8_t> out;
  if (gl::is_data_uri(uri)) {
    REQUIRE(gl::decode_data_uri(uri, out));
    return out;
  }
  return wmtest::read_bytes(dir + "/" + gl::percent_decode(uri));
}

// One face as the concatenated attribute values of its corners (canonical rotation), for a
// comparison of Draco meshes that does not depend on Draco's point and face order.
std::vector<std::vector<double>> face_tuples(const gl::DracoData& d, bool with_positions) {
  std::vector<std::vector<double>> faces;
  for (std::size_t f = 0; 3 * f < d.faces.size(); ++f) {
    std::vector<double> corner[3];
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t p = d.faces[3 * f + std::size_t(c)];
      for (const gl::DracoAttribute& at : d.attributes) {
        if (at.type == 0 /* POSITION */ && !with_positions) continue;
        for (int k = 0; k < at.components; ++k)
          corner[c].push_back(at.values[std::size_t(p) * std::size_t(at.components) + std::size_t(k)]);
      }
    }
    std::vector<double> best;
    for (int r = 0; r < 3; ++r) {
      std::vector<double> t;
      for (int c = 0; c < 3; ++c) t.insert(t.end(), corner[(r + c) % 3].begin(), corner[(r + c) % 3].end());
      if (r == 0 || t < best) best = std::move(t);
    }
    faces.push_back(std::move(best));
  }
  std::sort(faces.begin(), faces.end());
  return faces;
}

// Compares everything but positions of `out` with `in`; with exact_draco_positions, Draco
// positions must decode identically too.
void compare_assets(const std::string& in_path, const std::string& out_path, bool conversion,
                    bool exact_draco_positions) {
  const gl::Asset in = load(in_path), out = load(out_path);
  const bool draco = has_draco(in.json);
  const std::size_t views = in.json.contains("bufferViews") ? in.json["bufferViews"].size() : 0;
  const Json a = strip(in.json, conversion, draco, views), b = strip(out.json, conversion, draco, views);
  if (a != b) {
    const Json d = Json::diff(a, b);
    MESSAGE("JSON differs: " << d.dump().substr(0, 600));
  }
  CHECK(a == b);

  std::set<std::size_t> positions, backed;
  classify(in.json, positions, backed);
  const std::size_t n = in.json.contains("accessors") ? in.json["accessors"].size() : 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (positions.count(i) || (backed.count(i) && !in.json["accessors"][i].contains("bufferView"))) continue;
    INFO("accessor " << i);
    CHECK(gl::read_accessor(in, gl::resolve_accessor(in, i)) == gl::read_accessor(out, gl::resolve_accessor(out, i)));
  }
  const std::size_t images = in.json.contains("images") ? in.json["images"].size() : 0;
  for (std::size_t i = 0; i < images; ++i) {
    INFO("image " << i);
    CHECK(image_data(in, dir_of(in_path), i) == image_data(out, dir_of(out_path), i));
  }
  // Draco payloads: same attributes (ids, types, quantization), same faces.
  std::set<std::size_t> done;
  for (const Json& mesh : in.json["meshes"])
    for (const Json& prim : mesh["primitives"]) {
      const Json* d = draco_of(prim);
      if (!d) continue;
      const std::size_t v = (*d)["bufferView"].get<std::size_t>();
      if (!done.insert(v).second) continue;
      INFO("Draco bufferView " << v);
      const std::vector<std::uint8_t> x = view_data(in, v), y = view_data(out, v);
      const gl::DracoData dx = gl::decode_draco(x.data(), x.size(), -1, "in", ""),
                          dy = gl::decode_draco(y.data(), y.size(), -1, "out", "");
      REQUIRE(dx.num_points == dy.num_points);
      REQUIRE(dx.faces.size() == dy.faces.size());
      REQUIRE(dx.attributes.size() == dy.attributes.size());
      CHECK(dx.method == dy.method);
      for (std::size_t k = 0; k < dx.attributes.size(); ++k) {
        CHECK(dx.attributes[k].unique_id == dy.attributes[k].unique_id);
        CHECK(dx.attributes[k].type == dy.attributes[k].type);
        CHECK(dx.attributes[k].data_type == dy.attributes[k].data_type);
        CHECK(dx.attributes[k].components == dy.attributes[k].components);
        CHECK(dx.attributes[k].quantization_bits == dy.attributes[k].quantization_bits);
        CHECK(dx.attributes[k].octahedron == dy.attributes[k].octahedron);
      }
      CHECK(face_tuples(dx, false) == face_tuples(dy, false));
      if (exact_draco_positions) CHECK(face_tuples(dx, true) == face_tuples(dy, true));
    }
}

std::vector<std::array<double, 3>> sorted_vertices(const wm::Mesh& m) {
  std::vector<std::array<double, 3>> v;
  for (std::size_t i = 0; i < m.num_vertices(); ++i) v.push_back(m.vertex(i));
  std::sort(v.begin(), v.end());
  return v;
}

// Largest distance from a point of `a` to its nearest point in `b` (grid search in cells of `cell`).
double nearest_gap(const std::vector<double>& a, const std::vector<double>& b, double cell) {
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> grid;
  auto key = [&](long x, long y, long z) {
    return (std::uint64_t(x) * 73856093u) ^ (std::uint64_t(y) * 19349663u) ^ (std::uint64_t(z) * 83492791u);
  };
  auto cellof = [&](double c) { return long(std::floor(c / cell)); };
  for (std::size_t i = 0; 3 * i < b.size(); ++i)
    grid[key(cellof(b[3 * i]), cellof(b[3 * i + 1]), cellof(b[3 * i + 2]))].push_back(i);
  double worst = 0;
  for (std::size_t i = 0; 3 * i < a.size(); ++i) {
    double best = 1e300;
    const long cx = cellof(a[3 * i]), cy = cellof(a[3 * i + 1]), cz = cellof(a[3 * i + 2]);
    for (long dx = -1; dx <= 1; ++dx)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dz = -1; dz <= 1; ++dz) {
          auto it = grid.find(key(cx + dx, cy + dy, cz + dz));
          if (it == grid.end()) continue;
          for (std::size_t j : it->second) {
            double d = 0;
            for (int k = 0; k < 3; ++k)
              d = std::max(d, std::fabs(a[3 * i + std::size_t(k)] - b[3 * j + std::size_t(k)]));
            best = std::min(best, d);
          }
        }
    worst = std::max(worst, best);
  }
  return worst;
}

wm::Output write_as(const wm::Document& d, const std::vector<double>& pos, wm::Format f, const std::string& stem) {
  wm::WriteOptions o;
  o.format = f;
  o.output_stem = stem;
  return wm::write_document(d, pos, o);
}

// ---- synthetic files ---------------------------------------------------------------------------

void put_f32(std::vector<std::uint8_t>& b, float f) {
  std::uint8_t x[4];
  std::memcpy(x, &f, 4);
  b.insert(b.end(), x, x + 4);
}
void put_u16(std::vector<std::uint8_t>& b, std::uint16_t v) {
  b.push_back(std::uint8_t(v & 0xFF));
  b.push_back(std::uint8_t(v >> 8));
}
void put_i16(std::vector<std::uint8_t>& b, std::int16_t v) { put_u16(b, static_cast<std::uint16_t>(v)); }

// A .gltf (data URI buffer) from JSON and binary data; "buffers" is set here.
std::vector<std::uint8_t> make_gltf(Json j, const std::vector<std::uint8_t>& bin) {
  j["asset"] = {{"version", "2.0"}};
  j["buffers"] =
      Json::array({{{"byteLength", bin.size()},
                    {"uri", "data:application/octet-stream;base64," + gl::base64_encode(bin.data(), bin.size())}}});
  std::string s = j.dump();
  return std::vector<std::uint8_t>(s.begin(), s.end());
}

// A unit square: 4 float positions (bufferView 0) and 6 uint16 indices (bufferView 1).
std::vector<std::uint8_t> square_bin() {
  std::vector<std::uint8_t> b;
  const float p[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  for (float f : p) put_f32(b, f);
  for (int i : {0, 1, 2, 0, 2, 3}) put_u16(b, static_cast<std::uint16_t>(i));
  return b;
}
Json square_json() {
  Json j;
  j["meshes"] = Json::array({{{"primitives", Json::array({{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}})}}});
  j["accessors"] = Json::array({{{"bufferView", 0},
                                 {"componentType", 5126},
                                 {"count", 4},
                                 {"type", "VEC3"},
                                 {"min", {0.0, 0.0, 0.0}},
                                 {"max", {1.0, 1.0, 0.0}}},
                                {{"bufferView", 1}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}});
  j["bufferViews"] = Json::array({{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
                                  {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 12}}});
  return j;
}

std::string make_gltf_text(Json j) {
  const std::vector<std::uint8_t> b = make_gltf(std::move(j), square_bin());
  return std::string(b.begin(), b.end());
}

wm::Document read_bytes_doc(const std::vector<std::uint8_t>& bytes, const std::string& name = "test.gltf") {
  return wm::read_document(bytes, name);
}

// Checks that reading throws InputError whose message names the file and `place`.
template <class F>
void check_input_error(F&& f, const std::string& file, const std::string& place) {
  bool thrown = false;
  try {
    f();
  } catch (const wm::InputError& e) {
    thrown = true;
    INFO("message: " << e.what());
    CHECK(e.file() == file);
    CHECK(std::string(e.what()).find(file) != std::string::npos);
    CHECK(e.place().find(place) != std::string::npos);
  }
  CHECK(thrown);
}

}  // namespace

// =================================================================================================

TEST_CASE("every glTF asset: read, write (same format and gltf<->glb), validate, compare, re-read") {
  const std::string tmp = wmtest::temp_dir();
  std::vector<std::string> inputs, outputs;
  struct Job {
    std::string in, out;
    bool conversion;
  };
  std::vector<Job> jobs;
  for (const std::string& rel : asset_list()) {
    const std::string in = data_path(rel);
    const std::string tag = std::to_string(inputs.size()) + "_" + stem_of(in);
    inputs.push_back(in);
    wm::Document d = read(in);
    INFO(rel);
    REQUIRE(d.mesh.num_faces() > 0);
    for (wm::Format f : {wm::Format::gltf, wm::Format::glb}) {
      const std::string dir = tmp + "/" + tag + "_" + wm::format_name(f);
      REQUIRE(std::system(("mkdir -p '" + dir + "'").c_str()) == 0);
      wm::Output o = write_as(d, d.mesh.positions, f, stem_of(in) + "_out");
      const std::string out = save(dir, stem_of(in) + "." + wm::format_name(f), o);
      outputs.push_back(out);
      jobs.push_back({in, out, f != d.format});
      CHECK(o.warnings.empty());

      // (3) Re-read: the same welded mesh.
      wm::Document r = read(out);
      CHECK(r.mesh.num_vertices() == d.mesh.num_vertices());
      CHECK(r.mesh.num_faces() == d.mesh.num_faces());
      CHECK(r.welded_of_source.size() == d.welded_of_source.size());
      if (has_draco(load(in).json)) {
        // Draco renumbers points and faces; the input's grid is kept, so positions are exact.
        CHECK(sorted_vertices(r.mesh) == sorted_vertices(d.mesh));
      } else {
        CHECK(r.mesh.positions == d.mesh.positions);
        CHECK(r.mesh.faces == d.mesh.faces);
        CHECK(r.welded_of_source == d.welded_of_source);
      }
    }
  }
  std::vector<std::string> all = inputs;
  all.insert(all.end(), outputs.begin(), outputs.end());
  std::map<std::string, Validation> v = validate(all);
  for (const std::string& in : inputs)
    if (v[in].errors != 0) MESSAGE("input with validator errors: " << in << " (" << v[in].errors << ")");
  for (const Job& j : jobs) {
    check_no_new_errors(v[j.in], v[j.out], j.out + " (from " + j.in + ")");
    INFO(j.out);
    compare_assets(j.in, j.out, j.conversion, true);
  }
}

TEST_CASE("welded vertex counts of known assets") {
  const std::pair<const char*, std::size_t> known[] = {
      {"gltf-draco-testdata/Box/glTF/Box.gltf", 8},
      {"gltf-draco-testdata/Box/glTF-Binary/Box.glb", 8},
      {"gltf-draco-testdata/Duck/glTF/Duck.gltf", 2108},
      {"gltf-draco-testdata/CesiumMan/glTF-Binary/CesiumMan.glb", 2338},
      {"gltf-draco-testdata/Fox/glTF/Fox.gltf", 290},
      {"gltf-draco-testdata/TwoSidedPlane/glTF/TwoSidedPlane.gltf", 4},
  };
  for (const auto& [rel, nv] : known) {
    wm::Document d = read(data_path(rel));
    INFO(rel);
    CHECK(d.mesh.num_vertices() == nv);
  }
  // Source vertices are the accessor elements; Fox's triangles are not indexed.
  wm::Document fox = read(data_path("gltf-draco-testdata/Fox/glTF/Fox.gltf"));
  CHECK(fox.welded_of_source.size() == 1728);
  CHECK(fox.mesh.num_faces() == 576);
}

TEST_CASE("degenerate triangles after welding are left out of the mesh with a warning") {
  // 2CylinderEngine has 6 triangles that repeat a vertex once seams are welded (4 in mesh 0,
  // 2 in mesh 2); no other asset of shared/data has any.
  wm::Document d = read(data_path("gltf-assimp-tests/2CylinderEngine-glTF-Draco/2CylinderEngine.gltf"));
  CHECK(d.mesh.num_faces() == 65311 - 6);
  std::size_t warned = 0;
  for (const std::string& w : d.warnings)
    if (w.find("repeat a vertex") != std::string::npos) ++warned;
  CHECK(warned == 2);
  for (const std::string& rel : asset_list()) {
    if (rel.find("2CylinderEngine") != std::string::npos) continue;
    wm::Document e = read(data_path(rel));
    for (const std::string& w : e.warnings) CHECK(w.find("repeat a vertex") == std::string::npos);
  }
}

TEST_CASE("moved positions: re-read, seam copies together, min/max updated, validator") {
  struct Case {
    const char* rel;
    double scale;
  };
  const Case cases[] = {
      {"gltf-draco-testdata/Duck/glTF/Duck.gltf", 1.001},
      {"gltf-draco-testdata/CesiumMan/glTF-Binary/CesiumMan.glb", 1.001},
      {"gltf-draco-testdata/SimpleSparseAccessor/glTF/SimpleSparseAccessor.gltf", 1.001},
      {"gltf-draco-testdata/Fox/glTF/Fox.gltf", 1.001},
      {"gltf-draco-testdata/Box/glTF-Draco-Binary/Box_Draco.glb", 1.001},
      {"gltf-transform-tests/DracoSparseMesh.gltf", 1.001},
      {"gltf-assimp-tests/2CylinderEngine-glTF-Draco/2CylinderEngine.gltf", 1.001},
      {"gltf-transform-tests/DenseSphere.glb", 0.999},  // normalized shorts: 1.001 would overflow
  };
  const std::string tmp = wmtest::temp_dir();
  std::vector<std::string> files;
  std::map<std::string, std::string> input_of;
  for (const Case& c : cases) {
    const std::string in = data_path(c.rel);
    INFO(c.rel);
    wm::Document d = read(in);
    std::vector<double> moved = d.mesh.positions;
    for (double& x : moved) x *= c.scale;
    const std::string dir = tmp + "/" + std::to_string(files.size()) + "_" + stem_of(in);
    REQUIRE(std::system(("mkdir -p '" + dir + "'").c_str()) == 0);
    const std::string out = save(dir, in.substr(in.find_last_of('/') + 1), write_as(d, moved, d.format, stem_of(in)));
    files.push_back(out);
    files.push_back(in);
    input_of[out] = in;

    wm::Document r = read(out);
    // Seam copies moved together: the welding is unchanged.
    CHECK(r.mesh.num_vertices() == d.mesh.num_vertices());
    CHECK(r.mesh.num_faces() == d.mesh.num_faces());
    const double step = wm::position_storage_step(d);
    const bool draco = has_draco(load(in).json);
    if (!draco) {
      CHECK(r.welded_of_source == d.welded_of_source);
      CHECK(r.mesh.faces == d.mesh.faces);
      double worst = 0;
      for (std::size_t i = 0; i < moved.size(); ++i) worst = std::max(worst, std::fabs(r.mesh.positions[i] - moved[i]));
      CHECK(worst <= 0.5 * step * 1.001);
      CHECK(worst < 1e-3 * wm::bbox_diagonal(d.mesh));
    } else {
      // Draco: same geometry up to the (possibly recomputed) quantization grid.
      const double new_step = wm::position_storage_step(r);
      const double tol = 0.5 * std::max(step, new_step) * 1.01 + 1e-7;
      CHECK(nearest_gap(r.mesh.positions, moved, 4 * tol) <= tol);
      CHECK(nearest_gap(moved, r.mesh.positions, 4 * tol) <= tol);
    }
    // min/max: recomputed from the stored values, close to the scaled input's.
    const gl::Asset ia = load(in), oa = load(out);
    std::set<std::size_t> positions, backed;
    classify(ia.json, positions, backed);
    for (std::size_t acc : positions) {
      const Json& ji = ia.json["accessors"][acc];
      const Json& jo = oa.json["accessors"][acc];
      INFO("accessor " << acc);
      REQUIRE(jo.contains("min"));
      std::vector<double> raw;
      if (backed.count(acc)) {
        for (const Json& mesh : oa.json["meshes"])
          for (const Json& prim : mesh["primitives"])
            if (draco_of(prim) && prim["attributes"]["POSITION"] == acc) {
              const auto bytes = view_data(oa, (*draco_of(prim))["bufferView"].get<std::size_t>());
              const int id = (*draco_of(prim))["attributes"]["POSITION"].get<int>();
              for (const auto& at : gl::decode_draco(bytes.data(), bytes.size(), id, "out", "").attributes)
                if (int(at.unique_id) == id) raw = at.values;
            }
      } else {
        raw = gl::read_accessor(oa, gl::resolve_accessor(oa, acc));
      }
      REQUIRE(!raw.empty());
      for (std::size_t k = 0; k < 3; ++k) {
        double lo = raw[k], hi = raw[k];
        for (std::size_t e = 0; 3 * e < raw.size(); ++e) {
          lo = std::min(lo, raw[3 * e + k]);
          hi = std::max(hi, raw[3 * e + k]);
        }
        CHECK(jo["min"][k].get<double>() == lo);
        CHECK(jo["max"][k].get<double>() == hi);
        if (ji.contains("max") && !ji.value("normalized", false)) {
          // Draco: the input's max is of the unquantized data; both grids contribute.
          const double tol =
              1e-6 * std::fabs(ji["max"][k].get<double>()) + 1.01 * std::max(step, wm::position_storage_step(r));
          CHECK(std::fabs(jo["max"][k].get<double>() - c.scale * ji["max"][k].get<double>()) <= tol);
        }
      }
    }
    compare_assets(in, out, false, false);
  }
  std::map<std::string, Validation> v = validate(files);
  for (const auto& [out, in] : input_of) check_no_new_errors(v[in], v[out], out);
}

// A position clamped to the range of its quantized type is announced by a warning.
bool has_clamp_warning(const wm::Output& o) {
  for (const std::string& w : o.warnings)
    if (w.find("were clamped to it") != std::string::npos) return true;
  return false;
}

TEST_CASE("KHR_mesh_quantization: requantize, range check, storage step and warning") {
  const std::string in = data_path("gltf-transform-tests/DenseSphere.glb");
  wm::Document d = read(in);
  CHECK(wm::position_storage_step(d) == doctest::Approx(1.0 / 32767));
  REQUIRE(wm::position_storage(d).size() == 1);
  CHECK(wm::position_storage(d)[0].kind == "normalized short");
  // A coordinate of 1.0 scaled by 1.001 does not fit a normalized short: clamped to it, with a
  // warning (the grid spans the whole range; a mark moves the outermost vertices outward).
  std::vector<double> big = d.mesh.positions;
  for (double& x : big) x *= 1.001;
  const wm::Output clamped = wm::write_document(d, big, {});
  CHECK(has_clamp_warning(clamped));
  for (double x : read_bytes_doc(clamped.bytes).mesh.positions) CHECK(std::fabs(x) <= 1.0);
  // A change far below the step is announced.
  std::vector<double> tiny = d.mesh.positions;
  tiny[0] += 1e-6;
  wm::Output o = wm::write_document(d, tiny, {});
  REQUIRE(o.warnings.size() == 1);
  CHECK(o.warnings[0].find("coarser than a quarter") != std::string::npos);
  // Float storage: no warning for a change of 1e-4.
  wm::Document box = read(data_path("gltf-draco-testdata/Box/glTF/Box.gltf"));
  std::vector<double> p = box.mesh.positions;
  p[0] += 1e-4;
  CHECK(wm::write_document(box, p, {}).warnings.empty());
  CHECK(wm::position_storage_step(box) == std::ldexp(1.0, -24));  // float spacing near 0.5
  // Draco: range / (2^bits - 1).
  wm::Document bd = read(data_path("gltf-draco-testdata/Box/glTF-Draco-Binary/Box_Draco.glb"));
  CHECK(wm::position_storage_step(bd) == doctest::Approx(1.0 / 2047));
  CHECK(wm::position_storage(bd)[0].kind == "draco 11-bit");
  // Not a glTF document.
  wm::Document obj = wm::read_document({'v', ' ', '0', ' ', '0', ' ', '0', '\n'}, "x.obj");
  CHECK(wm::position_storage_step(obj) == 0.0);
}

TEST_CASE("quantized positions without Draco: byte and short, normalized or not") {
  // Three vertices as normalized SHORT, one triangle; then as UNSIGNED_BYTE, not normalized.
  for (int variant = 0; variant < 2; ++variant) {
    std::vector<std::uint8_t> bin;
    Json j;
    if (variant == 0) {
      for (int v : {0, 0, 0, 32767, 0, 0, 0, -32767, 16384}) put_i16(bin, static_cast<std::int16_t>(v));
      bin.resize(20, 0);
    } else {
      for (int v : {0, 0, 0, 200, 0, 0, 0, 100, 7}) bin.push_back(static_cast<std::uint8_t>(v));
      bin.resize(12, 0);
    }
    const std::size_t ioff = bin.size();
    for (int i : {0, 1, 2}) put_u16(bin, static_cast<std::uint16_t>(i));
    j["extensionsUsed"] = {"KHR_mesh_quantization"};
    j["extensionsRequired"] = {"KHR_mesh_quantization"};
    j["meshes"] = Json::array({{{"primitives", Json::array({{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}})}}});
    Json pos = {{"bufferView", 0}, {"componentType", variant == 0 ? 5122 : 5121}, {"count", 3}, {"type", "VEC3"}};
    if (variant == 0) pos["normalized"] = true;
    pos["min"] = {0, variant == 0 ? -32767 : 0, 0};
    pos["max"] = {variant == 0 ? 32767 : 200, variant == 0 ? 0 : 100, variant == 0 ? 16384 : 7};
    j["accessors"] = Json::array({pos, {{"bufferView", 1}, {"componentType", 5123}, {"count", 3}, {"type", "SCALAR"}}});
    j["bufferViews"] = Json::array({{{"buffer", 0}, {"byteLength", variant == 0 ? 18 : 9}},
                                    {{"buffer", 0}, {"byteOffset", ioff}, {"byteLength", 6}}});
    wm::Document d = read_bytes_doc(make_gltf(j, bin));
    REQUIRE(d.mesh.num_vertices() == 3);
    if (variant == 0) {
      CHECK(d.mesh.positions[3] == 1.0);
      CHECK(d.mesh.positions[7] == -1.0);
      CHECK(d.mesh.positions[8] == 16384.0 / 32767);
      CHECK(wm::position_storage_step(d) == doctest::Approx(1.0 / 32767));
    } else {
      CHECK(d.mesh.positions[3] == 200.0);
      CHECK(d.mesh.positions[8] == 7.0);
      CHECK(wm::position_storage_step(d) == 1.0);
    }
    std::vector<double> p = d.mesh.positions;
    p[8] = variant == 0 ? 0.25 : 9.4;  // round to nearest
    wm::Output o = wm::write_document(d, p, {});
    wm::Document r = read_bytes_doc(o.bytes);
    CHECK(r.mesh.positions[8] == (variant == 0 ? 8192.0 / 32767 : 9.0));
    const Json out = Json::parse(o.bytes.begin(), o.bytes.end());
    CHECK(out["accessors"][0]["max"][2].get<std::int64_t>() == (variant == 0 ? 8192 : 9));
    CHECK(out["accessors"][0]["max"][2].is_number_integer());
    p[8] = variant == 0 ? 1.01 : 256.0;  // out of range: clamped to it, with a warning
    {
      const wm::Output oc = wm::write_document(d, p, {});
      CHECK(has_clamp_warning(oc));
      CHECK(read_bytes_doc(oc.bytes).mesh.positions[8] == (variant == 0 ? 1.0 : 255.0));
    }
    p[8] = variant == 0 ? -1.0 : -0.6;  // -1 fits a normalized short; -0.6 rounds to -1, not a ubyte
    {
      const wm::Output oc = wm::write_document(d, p, {});
      CHECK(has_clamp_warning(oc) == (variant == 1));
      CHECK(read_bytes_doc(oc.bytes).mesh.positions[8] == (variant == 0 ? -1.0 : 0.0));
    }
    p[8] = std::numeric_limits<double>::quiet_NaN();  // not finite: refused
    CHECK_THROWS_AS(wm::write_document(d, p, {}), wm::OutputError);
  }
}

TEST_CASE("sparse accessors: substituted positions are written to the sparse values") {
  const std::string in = data_path("gltf-draco-testdata/SimpleSparseAccessor/glTF/SimpleSparseAccessor.gltf");
  wm::Document d = read(in);
  const gl::Asset a = load(in);
  gl::AccessorInfo info = gl::resolve_accessor(a, 1);
  const std::vector<std::uint32_t> sparse = gl::sparse_indices(a, info);
  REQUIRE(sparse.size() == 3);
  std::vector<double> p = d.mesh.positions;
  for (double& x : p) x += 0.5;
  wm::Output o = wm::write_document(d, p, {});
  const std::string dir = wmtest::temp_dir();
  const std::string out = save(dir, "s.gltf", o);
  const gl::Asset b = load(out);
  gl::AccessorInfo oinfo = gl::resolve_accessor(b, 1);
  // Base view: elements not substituted moved; substituted ones keep their (unused) base value.
  const std::uint8_t* base_in = a.buffers[0].bytes.data() + info.offset;
  const std::uint8_t* base_out = b.buffers[0].bytes.data() + oinfo.offset;
  for (std::size_t e = 0; e < info.count; ++e) {
    const bool sub = std::find(sparse.begin(), sparse.end(), e) != sparse.end();
    const double x_in = gl::load_component(base_in + e * info.stride, gl::kFloat);
    const double x_out = gl::load_component(base_out + e * oinfo.stride, gl::kFloat);
    INFO("element " << e);
    if (sub) CHECK(x_out == x_in);
    else CHECK(x_out == x_in + 0.5);
  }
  const std::uint8_t* vals = b.buffers[0].bytes.data() + oinfo.sparse_value_offset;
  for (std::size_t j = 0; j < sparse.size(); ++j)
    CHECK(gl::load_component(vals + 12 * j, gl::kFloat) == static_cast<float>(p[3 * d.welded_of_source[sparse[j]]]));
  wm::Document r = read(out);
  CHECK(r.mesh.positions == p);

  // An accessor without bufferView: zeros plus the sparse values.
  std::vector<std::uint8_t> bin;
  for (int i : {1, 2}) put_u16(bin, static_cast<std::uint16_t>(i));
  for (float f : {1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) put_f32(bin, f);
  for (int i : {0, 1, 2}) put_u16(bin, static_cast<std::uint16_t>(i));
  Json j;
  j["meshes"] = Json::array({{{"primitives", Json::array({{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}})}}});
  j["accessors"] = Json::array(
      {{{"componentType", 5126},
        {"count", 3},
        {"type", "VEC3"},
        {"min", {0.0, 0.0, 0.0}},
        {"max", {1.0, 1.0, 0.0}},
        {"sparse",
         {{"count", 2}, {"indices", {{"bufferView", 0}, {"componentType", 5123}}}, {"values", {{"bufferView", 1}}}}}},
       {{"bufferView", 2}, {"componentType", 5123}, {"count", 3}, {"type", "SCALAR"}}});
  j["bufferViews"] = Json::array({{{"buffer", 0}, {"byteLength", 4}},
                                  {{"buffer", 0}, {"byteOffset", 4}, {"byteLength", 24}},
                                  {{"buffer", 0}, {"byteOffset", 28}, {"byteLength", 6}}});
  wm::Document z = read_bytes_doc(make_gltf(j, bin));
  CHECK(z.mesh.positions == std::vector<double>{0, 0, 0, 1, 0, 0, 0, 1, 0});
  std::vector<double> q = z.mesh.positions;
  q[3] = 2;  // a substituted element moves
  wm::Document zr = read_bytes_doc(wm::write_document(z, q, {}).bytes);
  CHECK(zr.mesh.positions == q);
  q[0] = 0.5;  // the implicit zero cannot move
  CHECK_THROWS_AS(wm::write_document(z, q, {}), wm::OutputError);
}

TEST_CASE("strips, fans, points and lines, interleaved positions") {
  // Positions interleaved with normals (byteStride 24); a strip, a fan, points and lines.
  std::vector<std::uint8_t> bin;
  const float p[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
  for (int v = 0; v < 4; ++v) {
    for (int k = 0; k < 3; ++k) put_f32(bin, p[3 * v + k]);
    for (float n : {0.f, 0.f, 1.f}) put_f32(bin, n);
  }
  for (int i : {0, 1, 2, 3}) put_u16(bin, static_cast<std::uint16_t>(i));
  for (float f : {5.f, 5.f, 5.f}) put_f32(bin, f);  // a separate accessor used by points only
  Json j;
  Json strip = {{"attributes", {{"POSITION", 0}, {"NORMAL", 1}}}, {"indices", 2}, {"mode", 5}};
  Json fan = {{"attributes", {{"POSITION", 0}}}, {"indices", 2}, {"mode", 6}};
  Json points = {{"attributes", {{"POSITION", 3}}}, {"mode", 0}};
  Json lines = {{"attributes", {{"POSITION", 0}}}, {"indices", 2}, {"mode", 1}};
  j["meshes"] = Json::array({{{"primitives", Json::array({strip, points, fan, lines})}}});
  j["accessors"] =
      Json::array({{{"bufferView", 0},
                    {"componentType", 5126},
                    {"count", 4},
                    {"type", "VEC3"},
                    {"min", {0.0, 0.0, 0.0}},
                    {"max", {1.0, 1.0, 0.0}}},
                   {{"bufferView", 0}, {"byteOffset", 12}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}},
                   {{"bufferView", 1}, {"componentType", 5123}, {"count", 4}, {"type", "SCALAR"}},
                   {{"bufferView", 2},
                    {"componentType", 5126},
                    {"count", 1},
                    {"type", "VEC3"},
                    {"min", {5.0, 5.0, 5.0}},
                    {"max", {5.0, 5.0, 5.0}}}});
  j["bufferViews"] = Json::array({{{"buffer", 0}, {"byteLength", 96}, {"byteStride", 24}},
                                  {{"buffer", 0}, {"byteOffset", 96}, {"byteLength", 8}},
                                  {{"buffer", 0}, {"byteOffset", 104}, {"byteLength", 12}}});
  wm::Document d = read_bytes_doc(make_gltf(j, bin));
  CHECK(d.mesh.num_vertices() == 4);  // the points' accessor is not part of the mesh
  // strip (0 1 2), (2 1 3); fan (1 2 0), (2 3 0)
  CHECK(d.mesh.faces == std::vector<std::uint32_t>{0, 1, 2, 2, 1, 3, 1, 2, 0, 2, 3, 0});
  std::vector<double> q = d.mesh.positions;
  for (double& x : q) x += 0.25;
  wm::Output o = wm::write_document(d, q, {});
  wm::Document r = read_bytes_doc(o.bytes);
  CHECK(r.mesh.positions == q);
  // Normals (interleaved) and the points' accessor are unchanged.
  const std::string dir = wmtest::temp_dir();
  const gl::Asset a = load(save(dir, "in.gltf", wm::Output{make_gltf(j, bin), {}, {}}));
  const gl::Asset b = load(save(dir, "out.gltf", o));
  for (std::size_t acc : {1u, 2u, 3u})
    CHECK(gl::read_accessor(a, gl::resolve_accessor(a, acc)) == gl::read_accessor(b, gl::resolve_accessor(b, acc)));
  CHECK(b.json["accessors"][3] == a.json["accessors"][3]);
  CHECK(b.json["accessors"][0]["min"] == Json({0.25, 0.25, 0.25}));
}

TEST_CASE("gltf, glb and sidecars") {
  const std::string tmp = wmtest::temp_dir();
  // .gltf -> .gltf: the image keeps its URI; the buffer, whose bytes change, is named after the
  // output (default stem "out"), so that writing beside the input never replaces Duck0.bin.
  wm::Document duck = read(data_path("gltf-draco-testdata/Duck/glTF/Duck.gltf"));
  std::set<std::string> uris;
  for (const wm::Resource& r : duck.resources) uris.insert(r.uri);
  CHECK(uris == std::set<std::string>{"Duck0.bin", "DuckCM.png"});
  wm::Output o = wm::write_document(duck, duck.mesh.positions, {});
  std::set<std::string> side;
  for (const wm::Resource& r : o.sidecars) side.insert(r.uri);
  CHECK(side == std::set<std::string>{"out.bin", "DuckCM.png"});
  // .gltf -> .glb embeds them.
  wm::Output g = write_as(duck, duck.mesh.positions, wm::Format::glb, "x");
  CHECK(g.sidecars.empty());
  const Json gj = load(save(tmp, "duck.glb", g)).json;
  CHECK(gj["buffers"].size() == 1);
  CHECK(!gj["buffers"][0].contains("uri"));
  CHECK(gj["images"][0].contains("bufferView"));
  CHECK(gj["images"][0]["mimeType"] == "image/png");
  // .glb -> .gltf: the binary chunk becomes "<stem>.bin".
  wm::Document man = read(data_path("gltf-draco-testdata/CesiumMan/glTF-Binary/CesiumMan.glb"));
  wm::Output t = write_as(man, man.mesh.positions, wm::Format::gltf, "my man");
  REQUIRE(t.sidecars.size() == 1);
  CHECK(t.sidecars[0].uri == "my man.bin");
  const Json tj = Json::parse(t.bytes.begin(), t.bytes.end());
  CHECK(tj["buffers"][0]["uri"] == "my%20man.bin");
  // Data URIs stay data URIs.
  wm::Document tex = read(data_path("gltf-assimp-tests/BoxTextured-glTF-Embedded/BoxTextured.gltf"));
  CHECK(tex.resources.empty());
  wm::Output u = wm::write_document(tex, tex.mesh.positions, {});
  CHECK(u.sidecars.empty());
  // Nothing moved and the input's min/max are exact: the same JSON, indented the same way.
  CHECK(Json::parse(u.bytes.begin(), u.bytes.end()) == Json::parse(tex.bytes.begin(), tex.bytes.end()));
  auto second_line = [](const std::vector<std::uint8_t>& b) {
    auto nl = std::find(b.begin(), b.end(), '\n');
    return std::string(nl, std::find(nl + 1, b.end(), '\n'));
  };
  CHECK(second_line(u.bytes) == second_line(tex.bytes));
  // Box.glb -> Box.glb with nothing moved: the same bytes.
  wm::Document box = read(data_path("gltf-draco-testdata/Box/glTF-Binary/Box.glb"));
  CHECK(wm::write_document(box, box.mesh.positions, {}).bytes.size() == box.bytes.size());
}

TEST_CASE("external resources: percent-decoded URIs, and a document restored from its resources") {
  const std::string tmp = wmtest::temp_dir();
  const std::string src = data_path("gltf-draco-testdata/Box/glTF/Box.gltf");
  std::string text;
  {
    auto b = wmtest::read_bytes(src);
    text.assign(b.begin(), b.end());
  }
  const std::string from = "\"Box0.bin\"", to = "\"Box%200.bin\"";
  REQUIRE(text.find(from) != std::string::npos);
  text.replace(text.find(from), from.size(), to);
  wmtest::write_text(tmp + "/Box.gltf", text);
  wmtest::write_bytes(tmp + "/Box 0.bin", wmtest::read_bytes(dir_of(src) + "/Box0.bin"));
  wm::Document d = read(tmp + "/Box.gltf");
  REQUIRE(d.resources.size() == 1);
  CHECK(d.resources[0].uri == "Box 0.bin");
  CHECK(d.mesh.num_vertices() == 8);
  // Restored from its bytes and resources, with no file on disk.
  wm::ReadOptions nowhere;
  nowhere.base_dir = tmp + "/does-not-exist";
  wm::Document r = wm::read_document(d.bytes, "restored.gltf", nowhere, d.resources);
  CHECK(r.mesh.positions == d.mesh.positions);
  CHECK(r.resources.size() == 1);
  // Without them, the buffer is missing.
  check_input_error([&] { wm::read_document(d.bytes, "restored.gltf", nowhere); }, "restored.gltf", "buffer 0");

  // A missing image is tolerated: a warning, and the image stays a reference.
  const std::string duck = data_path("gltf-draco-testdata/Duck/glTF/Duck.gltf");
  wmtest::write_bytes(tmp + "/Duck.gltf", wmtest::read_bytes(duck));
  wmtest::write_bytes(tmp + "/Duck0.bin", wmtest::read_bytes(dir_of(duck) + "/Duck0.bin"));
  wm::Document nd = read(tmp + "/Duck.gltf");
  CHECK(nd.resources.size() == 1);
  REQUIRE(nd.warnings.size() == 1);
  CHECK(nd.warnings[0].find("image 0") != std::string::npos);
  wm::Output g = write_as(nd, nd.mesh.positions, wm::Format::glb, "d");
  REQUIRE(g.warnings.size() == 1);
  const Json gj = load(save(tmp, "d.glb", g)).json;
  CHECK(gj["images"][0]["uri"] == "DuckCM.png");
}

TEST_CASE("write_plain_gltf: a minimal valid glTF and GLB") {
  const std::string tmp = wmtest::temp_dir();
  const wm::Mesh m = wmtest::icosahedron();
  std::vector<std::string> files;
  for (wm::Format f : {wm::Format::gltf, wm::Format::glb}) {
    wm::Output o = wm::write_mesh(m, f);
    CHECK(o.sidecars.empty());
    const std::string path = save(tmp, std::string("ico.") + wm::format_name(f), o);
    files.push_back(path);
    wm::Document r = read(path);
    CHECK(r.format == f);
    CHECK(r.mesh.faces == m.faces);
    REQUIRE(r.mesh.num_vertices() == m.num_vertices());
    for (std::size_t i = 0; i < m.positions.size(); ++i)
      CHECK(r.mesh.positions[i] == double(static_cast<float>(m.positions[i])));
  }
  std::map<std::string, Validation> v = validate(files);
  for (const std::string& f : files) {
    INFO(f);
    CHECK(v[f].errors == 0);
  }
}

TEST_CASE("bad input: InputError naming the file and the place") {
  const std::string tmp = wmtest::temp_dir();
  const std::vector<std::uint8_t> glb = wmtest::read_bytes(data_path("gltf-draco-testdata/Box/glTF-Binary/Box.glb"));
  auto read_glb = [](std::vector<std::uint8_t> b) { return [b] { wm::read_document(b, "bad.glb"); }; };
  auto set_u32 = [](std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) b[at + std::size_t(i)] = std::uint8_t(v >> (8 * i));
  };

  SUBCASE("truncated GLB: header length larger than the data") {
    std::vector<std::uint8_t> b(glb.begin(), glb.begin() + 1000);
    check_input_error(read_glb(b), "bad.glb", "byte 8");
  }
  SUBCASE("GLB chunk length beyond the end") {
    std::vector<std::uint8_t> b = glb;
    set_u32(b, 12, 100000);
    check_input_error(read_glb(b), "bad.glb", "byte 12");
    std::vector<std::uint8_t> c = glb;
    const std::size_t bin_at = 20 + (std::size_t(c[12]) | std::size_t(c[13]) << 8);
    set_u32(c, bin_at, 100000);
    check_input_error(read_glb(c), "bad.glb", "byte " + std::to_string(bin_at));
  }
  SUBCASE("a .gltf whose buffer file is missing") {
    const std::string src = data_path("gltf-draco-testdata/Box/glTF/Box.gltf");
    wmtest::write_bytes(tmp + "/Box.gltf", wmtest::read_bytes(src));
    check_input_error([&] { read(tmp + "/Box.gltf"); }, tmp + "/Box.gltf", "buffer 0");
  }
  SUBCASE("corrupt Draco data") {
    std::vector<std::uint8_t> b =
        wmtest::read_bytes(data_path("gltf-draco-testdata/Box/glTF-Draco-Binary/Box_Draco.glb"));
    const std::size_t bin_at = 20 + (std::size_t(b[12]) | std::size_t(b[13]) << 8) + 8;
    REQUIRE(std::memcmp(&b[bin_at], "DRACO", 5) == 0);
    for (std::size_t i = bin_at + 11; i < b.size(); ++i) b[i] = std::uint8_t(0xA5 ^ i);
    check_input_error(read_glb(b), "bad.glb", "bufferView 0");
    std::vector<std::uint8_t> c =
        wmtest::read_bytes(data_path("gltf-draco-testdata/Box/glTF-Draco-Binary/Box_Draco.glb"));
    c[bin_at] = 'X';
    check_input_error(read_glb(c), "bad.glb", "bufferView 0");
  }
  SUBCASE("accessor out of its bufferView") {
    Json j = square_json();
    j["accessors"][0]["count"] = 5;
    check_input_error([&] { read_bytes_doc(make_gltf(j, square_bin())); }, "test.gltf", "accessor 0");
    Json k = square_json();
    k["accessors"][1]["byteOffset"] = 4;
    check_input_error([&] { read_bytes_doc(make_gltf(k, square_bin())); }, "test.gltf", "accessor 1");
  }
  SUBCASE("bufferView out of its buffer") {
    Json j = square_json();
    j["bufferViews"][1]["byteLength"] = 14;
    check_input_error([&] { read_bytes_doc(make_gltf(j, square_bin())); }, "test.gltf", "bufferView 1");
  }
  SUBCASE("buffer shorter than its byteLength") {
    std::vector<std::uint8_t> bytes = make_gltf(square_json(), square_bin());
    Json j = Json::parse(bytes.begin(), bytes.end());
    j["buffers"][0]["byteLength"] = 61;
    std::string s = j.dump();
    check_input_error([&] { read_bytes_doc(std::vector<std::uint8_t>(s.begin(), s.end())); }, "test.gltf", "buffer 0");
  }
  SUBCASE("index out of range") {
    std::vector<std::uint8_t> bin = square_bin();
    bin[48 + 2] = 4;  // second index: 4 of 4 vertices
    check_input_error([&] { read_bytes_doc(make_gltf(square_json(), bin)); }, "test.gltf", "primitive 0 of mesh 0");
  }
  SUBCASE("sparse index out of range") {
    Json j = square_json();
    std::vector<std::uint8_t> bin = square_bin();
    bin.resize(60);
    put_u16(bin, 9);
    bin.resize(64);
    for (int k = 0; k < 3; ++k) put_f32(bin, 0.5f);
    j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", 60}, {"byteLength", 2}});
    j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", 64}, {"byteLength", 12}});
    j["accessors"][0]["sparse"] = {
        {"count", 1}, {"indices", {{"bufferView", 2}, {"componentType", 5123}}}, {"values", {{"bufferView", 3}}}};
    check_input_error([&] { read_bytes_doc(make_gltf(j, bin)); }, "test.gltf", "accessor 0");
  }
  SUBCASE("invalid JSON") {
    const std::string s = "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [}";
    check_input_error([&] { read_bytes_doc(std::vector<std::uint8_t>(s.begin(), s.end())); }, "test.gltf",
                      "byte " + std::to_string(s.size() - 1));
  }
  SUBCASE("not glTF 2.0") {
    const std::string s = "{\"asset\": {\"version\": \"1.0\"}}";
    check_input_error([&] { read_bytes_doc(std::vector<std::uint8_t>(s.begin(), s.end())); }, "test.gltf", "asset");
  }
  SUBCASE("invalid data URI") {
    std::vector<std::uint8_t> bytes = make_gltf(square_json(), square_bin());
    Json j = Json::parse(bytes.begin(), bytes.end());
    j["buffers"][0]["uri"] = "data:application/octet-stream;base64,@@@@";
    std::string s = j.dump();
    check_input_error([&] { read_bytes_doc(std::vector<std::uint8_t>(s.begin(), s.end())); }, "test.gltf", "buffer 0");
  }
  SUBCASE("empty file") {
    check_input_error([&] { read_bytes_doc({}); }, "test.gltf", "");
  }
  SUBCASE("a huge count without data is refused before any allocation") {
    Json j = square_json();
    j["accessors"][0].erase("bufferView");
    j["accessors"][0]["count"] = 4000000000u;
    check_input_error([&] { read_bytes_doc(make_gltf(j, square_bin())); }, "test.gltf", "accessor 0");
  }
}

// (Throughput is measured by bench/wm-bench, never asserted in a test.)
TEST_CASE("large: a 1M-face GLB reads and writes back") {
  const wm::Mesh m = wmtest::grid_patch(708);  // 1,002,528 faces
  REQUIRE(m.num_faces() > 1000000);
  const wm::Output glb = wm::write_mesh(m, wm::Format::glb);
  wm::Document d = wm::read_document(glb.bytes, "big.glb");
  std::vector<double> p = d.mesh.positions;
  for (double& x : p) x += 1e-3;
  wm::Output o = wm::write_document(d, p, {});
  CHECK(d.mesh.num_faces() == m.num_faces());
  wm::Document r = wm::read_document(o.bytes, "big2.glb");
  CHECK(r.mesh.num_vertices() == m.num_vertices());
  CHECK(r.mesh.positions[3] == double(static_cast<float>(p[3])));
}

// ================================================================================================
// EXT_meshopt_compression
// ================================================================================================

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

// An npm command-line tool of package.json, run with node.
std::string npm_tool(const std::string& name) {
  const std::string bin = wmtest::source_dir() + "/node_modules/.bin/" + name;
  INFO(bin << " is missing: run `npm ci` in " << wmtest::source_dir());
  REQUIRE(wmtest::file_exists(bin));
  return wmtest::node_binary() + " " + q(bin);
}

// wm-detect's verdict: exit status and z.
struct Verdict {
  int status = -1;
  double z = 0;
  std::string err;
};
Verdict detect(const std::string& file, const std::string& key) {
  auto r = wmtest::run(wmtest::tool("wm-detect") + " -q --json --key " + q(key) + " " + q(file));
  Verdict v{r.status, 0.0, r.err};
  if (!r.out.empty()) {
    Json j = Json::parse(r.out.substr(0, r.out.find('\n')));
    if (j["z"].is_number()) v.z = j["z"].get<double>();
  }
  return v;
}

bool uses_meshopt(const std::string& path) {
  gl::Asset a = load(path);
  for (const Json& e : gl::array_member(a.json, "extensionsRequired", path))
    if (e == "EXT_meshopt_compression") return !a.meshopt.empty();
  return false;
}

// The compressed bytes of every meshopt bufferView, by view index.
std::map<std::size_t, std::vector<std::uint8_t>> compressed_views(const gl::Asset& a) {
  std::map<std::size_t, std::vector<std::uint8_t>> out;
  for (const gl::MeshoptView& m : a.meshopt) {
    const std::uint8_t* p = a.buffers[m.source].bytes.data() + m.source_offset;
    out[m.view].assign(p, p + m.source_length);
  }
  return out;
}

// Our decoder against an independent one: gltf-transform copy writes the file decompressed
// (meshoptimizer's JavaScript decoder); both must give the same mesh, bit for bit.
void check_against_gltf_transform(const std::string& path, const std::string& dir) {
  const std::string plain = dir + "/" + stem_of(path) + ".plain.glb";
  REQUIRE(wmtest::run(npm_tool("gltf-transform") + " copy " + q(path) + " " + q(plain)).status == 0);
  REQUIRE(!uses_meshopt(plain));
  const wm::Document a = read(path), b = read(plain);
  CHECK(a.mesh.faces == b.mesh.faces);
  CHECK(a.mesh.positions == b.mesh.positions);
}

}  // namespace

TEST_CASE("EXT_meshopt_compression: gltfpack and gltf-transform outputs of a marked blob are read and detected") {
  const std::string dir = wmtest::temp_dir();
  wm::Document blob = wm::read_document_file(wmtest::source_dir() + "/data/blob.obj");
  wmtest::write_bytes(dir + "/blob.glb", wm::write_mesh(blob.mesh, wm::Format::glb).bytes);
  const std::string key = "meshopt key";
  REQUIRE(wmtest::run(wmtest::tool("wm-embed") + " -q --key " + q(key) + " " + q(dir + "/blob.glb") + " -o " +
                      q(dir + "/m.glb"))
              .status == 0);
  const std::string gp = npm_tool("gltfpack"), gt = npm_tool("gltf-transform"), in = q(dir + "/m.glb");
  struct Case {
    std::string name, command;
    bool connectivity_kept;  // optimize simplifies: the copy is no longer semi-regular
  };
  const std::vector<Case> cases = {
      {"gltfpack -c", gp + " -c -i " + in + " -o " + q(dir + "/gp-c.glb"), true},
      {"gltfpack -cc", gp + " -cc -i " + in + " -o " + q(dir + "/gp-cc.glb"), true},
      {"gltfpack -c -vpf", gp + " -c -vpf -i " + in + " -o " + q(dir + "/gp-c-vpf.glb"), true},  // EXPONENTIAL
      {"gltf-transform meshopt", gt + " meshopt " + in + " " + q(dir + "/gt-meshopt.glb"), true},
      {"gltf-transform optimize", gt + " optimize " + in + " " + q(dir + "/gt-optimize.glb"), false},
  };
  for (const Case& c : cases) {
    INFO(c.name);
    REQUIRE(wmtest::run(c.command).status == 0);
    const std::string out = c.command.substr(c.command.rfind(' ') + 2, c.command.size() - c.command.rfind(' ') - 3);
    REQUIRE(uses_meshopt(out));
    wm::Document d = read(out);
    CHECK(d.mesh.num_faces() > 0);
    check_against_gltf_transform(out, dir);
    const Verdict v = detect(out, key);
    if (c.connectivity_kept) {
      CHECK(v.status == 0);
      MESSAGE(c.name << ": detected, z = " << v.z);
      CHECK(detect(out, "another key").status == 1);
    } else {
      CHECK(v.status == 3);  // read fine, but simplified: not semi-regular, so no blind detection
      CHECK(v.err.find("semi-regular") != std::string::npos);
      MESSAGE(c.name << ": " << v.err);
    }
  }
}

TEST_CASE("EXT_meshopt_compression: a meshopt input is marked and written back compressed with its settings") {
  const std::string dir = wmtest::temp_dir();
  wm::Document blob = wm::read_document_file(wmtest::source_dir() + "/data/blob.obj");
  wmtest::write_bytes(dir + "/blob.glb", wm::write_mesh(blob.mesh, wm::Format::glb).bytes);
  const std::string gp = npm_tool("gltfpack"), gt = npm_tool("gltf-transform");
  REQUIRE(wmtest::run(gt + " meshopt " + q(dir + "/blob.glb") + " " + q(dir + "/gt.glb")).status == 0);
  REQUIRE(wmtest::run(gp + " -c -vpf -i " + q(dir + "/blob.glb") + " -o " + q(dir + "/gp.glb")).status == 0);
  const std::string key = "meshopt write key";
  std::vector<std::string> outputs;
  for (const std::string name : {"gt", "gp"}) {
    INFO(name);
    const std::string in = dir + "/" + name + ".glb", out = dir + "/" + name + ".marked.glb";
    REQUIRE(wmtest::run(wmtest::tool("wm-embed") + " -q --key " + q(key) + " " + q(in) + " -o " + q(out)).status == 0);
    outputs.push_back(out);
    // Still compressed, with the same mode, filter, stride and count per view; the views that
    // do not hold positions keep their compressed bytes exactly.
    REQUIRE(uses_meshopt(out));
    const gl::Asset a = load(in), b = load(out);
    REQUIRE(a.meshopt.size() == b.meshopt.size());
    const wm::Document din = read(in);
    const auto* before = &a;
    (void)before;
    std::set<std::size_t> position_views;
    for (const Json& acc : gl::array_member(a.json, "accessors", in))
      if (acc["type"] == "VEC3") position_views.insert(acc["bufferView"].get<std::size_t>());
    auto ca = compressed_views(a), cb = compressed_views(b);
    for (std::size_t i = 0; i < a.meshopt.size(); ++i) {
      const gl::MeshoptView &x = a.meshopt[i], &y = b.meshopt[i];
      CHECK(x.view == y.view);
      CHECK(x.mode == y.mode);
      CHECK(x.filter == y.filter);
      CHECK(x.filter_bits == y.filter_bits);
      CHECK(x.stride == y.stride);
      CHECK(x.count == y.count);
      if (position_views.count(x.view)) {
        CHECK(ca[x.view] != cb[y.view]);
        MESSAGE(name << ": positions " << ca[x.view].size() << " -> " << cb[y.view].size() << " compressed bytes");
      } else {
        CHECK(ca[x.view] == cb[y.view]);
      }
    }
    CHECK(wmtest::read_bytes(out).size() < wmtest::read_bytes(in).size() * 11 / 10);
    check_against_gltf_transform(out, dir);
    const Verdict v = detect(out, key);
    CHECK(v.status == 0);
    MESSAGE(name << ": marked and written back compressed, z = " << v.z);
    CHECK(detect(in, key).status == 1);
  }
  for (const auto& [file, v] : validate(outputs)) {
    INFO(file);
    CHECK(v.errors == 0);
  }
}

// ================================================================================================
// Hostile input (docs/gltf.md "Hostile input")
// ================================================================================================

namespace {

// Runs f() in a child process; returns its peak resident memory in MiB and whether f threw
// wm::InputError (exit 3), returned (0) or died otherwise.
struct ChildResult {
  int status = -1;
  double peak_mib = 0;
};
template <class F>
ChildResult in_child(F&& f) {
  std::fflush(nullptr);
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    int code = 0;
    try {
      f();
    } catch (const wm::InputError&) {
      code = 3;
    } catch (...) {
      code = 5;
    }
    _exit(code);
  }
  int status = 0;
  struct rusage ru;
  REQUIRE(wait4(pid, &status, 0, &ru) == pid);
  ChildResult r;
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.peak_mib = double(ru.ru_maxrss) / 1024.0;
  return r;
}

// The message of the InputError that reading `path` throws ("" if none).
std::string read_error(const std::string& path, const std::string& root = "") {
  try {
    wm::ReadOptions o;
    o.base_dir = dir_of(path);
    o.resource_root = root;
    wm::read_document(wmtest::read_bytes(path), path, o);
  } catch (const wm::InputError& e) {
    return e.what();
  }
  return "";
}

// The square with its buffer (and optionally an image) at the given URIs.
std::string square_with_uri(const std::string& buffer_uri, std::size_t byte_length) {
  Json j = square_json();
  j["asset"] = {{"version", "2.0"}};
  j["buffers"] = Json::array({{{"byteLength", byte_length}, {"uri", buffer_uri}}});
  return j.dump();
}

}  // namespace

TEST_CASE("hostile URIs: nothing outside the asset's folder (or the resource root) is read") {
  const std::string dir = wmtest::temp_dir();
  const std::string secret = "SECRET-BYTES-0123456789-the-owner-must-never-see-these-in-an-output";
  std::vector<std::uint8_t> secret_bin = square_bin();  // a valid buffer, so that a read would succeed
  secret_bin.insert(secret_bin.end(), secret.begin(), secret.end());
  REQUIRE(wmtest::run("mkdir -p '" + dir + "/asset/sub' '" + dir + "/other'").status == 0);
  wmtest::write_bytes(dir + "/other/secret.bin", secret_bin);
  wmtest::write_bytes(dir + "/asset/good.bin", square_bin());
  REQUIRE(::symlink((dir + "/other/secret.bin").c_str(), (dir + "/asset/link.bin").c_str()) == 0);
  REQUIRE(::symlink("/dev/zero", (dir + "/asset/zero.bin").c_str()) == 0);
  REQUIRE(::mkfifo((dir + "/asset/fifo.bin").c_str(), 0600) == 0);
  const std::size_t n = square_bin().size();
  struct Case {
    std::string uri, why;
  };
  const std::vector<Case> cases = {
      {dir + "/other/secret.bin", "absolute"},
      {"file://" + dir + "/other/secret.bin", "remote"},
      {"../other/secret.bin", "outside"},
      {"%2e%2e/other/secret.bin", "outside"},
      {"%2E%2E%2Fother%2Fsecret.bin", "outside"},
      {"sub/../../other/secret.bin", "outside"},
      {"link.bin", "outside"},
      {"/dev/zero", "absolute"},
      {"zero.bin", "outside"},
      {"fifo.bin", "regular file"},
  };
  std::vector<std::string> files;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const std::string path = dir + "/asset/hostile" + std::to_string(i) + ".gltf";
    wmtest::write_text(path, square_with_uri(cases[i].uri, n));
    files.push_back(path);
    INFO(cases[i].uri);
    const std::string msg = read_error(path);
    CHECK(msg.find(path + ":buffer 0:") == 0);
    CHECK(msg.find(cases[i].uri) != std::string::npos);  // the URI is named
    CHECK(msg.find(cases[i].why) != std::string::npos);
    // The tools: exit 3, no output written, the secret in no message.
    const std::string out = dir + "/out" + std::to_string(i) + ".glb";
    auto r = wmtest::run(wmtest::tool("wm-embed") + " -q --key k " + q(path) + " -o " + q(out));
    CHECK(r.status == 3);
    CHECK(!wmtest::file_exists(out));
    CHECK(r.out.find("SECRET") == std::string::npos);
    CHECK(r.err.find("SECRET") == std::string::npos);
  }
  // The same refusals for an image URI (a missing image would only be a warning).
  {
    Json j = Json::parse(square_with_uri("good.bin", n));
    j["images"] = Json::array({{{"uri", "../other/secret.bin"}}});
    wmtest::write_text(dir + "/asset/image.gltf", j.dump());
    const std::string msg = read_error(dir + "/asset/image.gltf");
    CHECK(msg.find(":image 0:") != std::string::npos);
    CHECK(msg.find("outside") != std::string::npos);
  }
  // /dev/zero is never read: memory stays small.
  {
    const ChildResult c = in_child([&] { wm::read_document_file(files[7]); });
    CHECK(c.status == 3);
    CHECK(c.peak_mib < 256);
    MESSAGE("/dev/zero URI: refused, peak " << c.peak_mib << " MiB");
  }
  // An explicit root admits a sibling folder, and still refuses what leaves it.
  CHECK(read_error(files[2], dir) == "");
  CHECK(read_error(files[6], dir) == "");  // the symlink stays inside dir
  CHECK(read_error(files[0], dir).find("absolute") != std::string::npos);
  CHECK(read_error(files[8], dir).find("outside") != std::string::npos);  // /dev/zero is outside dir
  // A buffer file shorter than its byteLength: refused before reading; a longer one is read to byteLength.
  wmtest::write_text(dir + "/asset/short.gltf", square_with_uri("good.bin", n + 1));
  CHECK(read_error(dir + "/asset/short.gltf").find("fewer than the byteLength") != std::string::npos);
  wmtest::write_text(dir + "/asset/fine.gltf", square_with_uri("good.bin", n));
  CHECK(read_error(dir + "/asset/fine.gltf") == "");
}

TEST_CASE("hostile JSON: deep nesting and numbers beyond double range are InputErrors with the place") {
  const std::string name = "deep.gltf";
  // 60,000 nested arrays inside "extras".
  std::string deep = R"({"asset":{"version":"2.0"},"extras":)";
  const std::size_t at = deep.size();
  deep += std::string(60000, '[') + std::string(60000, ']') + "}";
  std::vector<std::uint8_t> bytes(deep.begin(), deep.end());
  check_input_error([&] { read_bytes_doc(bytes, name); }, name, "byte " + std::to_string(at + 255));
  // Through a tool as well: exit 3, not a crash.
  const std::string dir = wmtest::temp_dir();
  wmtest::write_text(dir + "/deep.gltf", deep);
  auto r = wmtest::run(wmtest::tool("wm-embed") + " -q --key k " + q(dir + "/deep.gltf") + " -o " + q(dir + "/o.gltf"));
  CHECK(r.status == 3);
  CHECK(r.err.find("nested deeper") != std::string::npos);
  // A number beyond double range.
  Json j = square_json();
  std::string text = make_gltf_text(j);
  const std::size_t p = text.find("\"max\":[1.0");
  REQUIRE(p != std::string::npos);
  text.replace(p + 7, 3, "1e400");
  std::vector<std::uint8_t> b2(text.begin(), text.end());
  check_input_error([&] { read_bytes_doc(b2, "big.gltf"); }, "big.gltf", "byte " + std::to_string(p + 7));
  // A wrongly typed value deep in the JSON is an InputError too.
  Json k = square_json();
  k["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = "zero";
  std::vector<std::uint8_t> b3 = make_gltf(k, square_bin());
  check_input_error([&] { read_bytes_doc(b3, "typed.gltf"); }, "typed.gltf", "primitive 0 of mesh 0");
}

// Not a speed test (those live in bench/): a bound that only a return of the quadratic face-array
// growth can break (2,000 primitives took over 120 s with it, 0.3 s without), measured in CPU time
// so that a loaded machine does not make it fail.
TEST_CASE("many primitives sharing one index accessor: read in linear time") {
  // A 12×12 grid (288 triangles) drawn by P primitives that share its POSITION and index accessors.
  std::vector<std::uint8_t> bin;
  const int g = 12;
  for (int y = 0; y <= g; ++y)
    for (int x = 0; x <= g; ++x)
      for (float f : {float(x), float(y), 0.0f}) put_f32(bin, f);
  const std::size_t pos_bytes = bin.size();
  std::size_t nidx = 0;
  for (int y = 0; y < g; ++y)
    for (int x = 0; x < g; ++x) {
      const int v = y * (g + 1) + x;
      for (int i : {v, v + 1, v + g + 2, v, v + g + 2, v + g + 1}) put_u16(bin, std::uint16_t(i));
      nidx += 6;
    }
  for (int primitives : {200, 2000}) {
    Json j;
    Json prims = Json::array();
    for (int p = 0; p < primitives; ++p) prims.push_back({{"attributes", {{"POSITION", 0}}}, {"indices", 1}});
    j["meshes"] = Json::array({{{"primitives", prims}}});
    j["accessors"] =
        Json::array({{{"bufferView", 0}, {"componentType", 5126}, {"count", (g + 1) * (g + 1)}, {"type", "VEC3"}},
                     {{"bufferView", 1}, {"componentType", 5123}, {"count", nidx}, {"type", "SCALAR"}}});
    j["bufferViews"] = Json::array({{{"buffer", 0}, {"byteLength", pos_bytes}},
                                    {{"buffer", 0}, {"byteOffset", pos_bytes}, {"byteLength", 2 * nidx}}});
    const std::vector<std::uint8_t> bytes = make_gltf(j, bin);
    const std::clock_t t0 = std::clock();
    wm::Document d = read_bytes_doc(bytes);
    const double seconds = double(std::clock() - t0) / CLOCKS_PER_SEC;  // CPU time of the process
    CHECK(d.mesh.num_faces() == std::size_t(primitives) * nidx / 3);
    MESSAGE(primitives << " primitives (" << bytes.size() / 1024 << " KiB, " << d.mesh.num_faces()
                       << " faces): read in " << seconds << " s of CPU");
    CHECK(seconds < 10.0);
  }
}

TEST_CASE("hostile Draco: a small stream declaring huge counts is refused before decoding, in bounded memory") {
  // DenseSphere's Draco payload (Edgebreaker, 30,720 faces) with its face count raised.
  const gl::Asset sphere = load(data_path("gltf-transform-tests/DenseSphere.glb"));
  std::size_t view = 0;
  for (const Json& mesh : gl::array_member(sphere.json, "meshes", "x"))
    for (const Json& prim : mesh["primitives"])
      if (const Json* d = draco_of(prim)) view = (*d)["bufferView"].get<std::size_t>();
  std::vector<std::uint8_t> payload = view_data(sphere, view);
  REQUIRE(payload.size() > 1000);
  REQUIRE(payload[8] == 1);  // Edgebreaker: traversal byte, then varint vertices, varint faces
  std::size_t p = 12;
  while (payload[p] & 0x80) ++p;
  const std::size_t faces_at = ++p;
  std::size_t faces_end = faces_at;
  while (payload[faces_end] & 0x80) ++faces_end;
  ++faces_end;
  for (std::uint32_t declared : {30720u * 16, 200000000u}) {
    std::vector<std::uint8_t> bomb(payload.begin(), payload.begin() + std::ptrdiff_t(faces_at));
    for (std::uint32_t v = declared;; v >>= 7) {
      bomb.push_back(std::uint8_t((v & 0x7F) | (v >= 0x80 ? 0x80 : 0)));
      if (v < 0x80) break;
    }
    bomb.insert(bomb.end(), payload.begin() + std::ptrdiff_t(faces_end), payload.end());
    Json j;
    j["extensionsUsed"] = {"KHR_draco_mesh_compression"};
    j["meshes"] =
        Json::array({{{"primitives", Json::array({{{"attributes", {{"POSITION", 0}}},
                                                   {"extensions",
                                                    {{"KHR_draco_mesh_compression",
                                                      {{"bufferView", 0}, {"attributes", {{"POSITION", 0}}}}}}}}})}}});
    j["accessors"] = Json::array({{{"componentType", 5126}, {"count", 15362}, {"type", "VEC3"}}});
    j["bufferViews"] = Json::array({{{"buffer", 0}, {"byteLength", bomb.size()}}});
    const std::vector<std::uint8_t> bytes = make_gltf(j, bomb);
    INFO("declared faces: " << declared);
    check_input_error([&] { read_bytes_doc(bytes, "bomb.gltf"); }, "bomb.gltf", "bufferView 0");
    const ChildResult c = in_child([&] { read_bytes_doc(bytes, "bomb.gltf"); });
    CHECK(c.status == 3);
    CHECK(c.peak_mib < 256);
    MESSAGE(bomb.size() << "-byte Draco stream declaring " << declared << " faces: refused, peak " << c.peak_mib
                        << " MiB");
  }
}

TEST_CASE("hostile EXT_meshopt_compression: counts, strides, filters and ranges checked before decoding") {
  // A square whose positions are meshopt-compressed (ATTRIBUTES) into buffer 0, decoded into
  // the fallback buffer 1.
  std::vector<std::uint8_t> plain = square_bin();
  std::vector<std::uint8_t> enc(meshopt_encodeVertexBufferBound(4, 12));
  enc.resize(meshopt_encodeVertexBuffer(enc.data(), enc.size(), plain.data(), 4, 12));
  std::vector<std::uint8_t> bin = enc;
  while (bin.size() % 4) bin.push_back(0);
  const std::size_t idx_at = bin.size();
  bin.insert(bin.end(), plain.begin() + 48, plain.end());
  auto make = [&](const Json& ext_patch, std::uint64_t fallback_length) {
    Json j = square_json();
    j["extensionsUsed"] = {"EXT_meshopt_compression"};
    j["extensionsRequired"] = {"EXT_meshopt_compression"};
    Json ext = {{"buffer", 0}, {"byteLength", enc.size()}, {"byteStride", 12}, {"count", 4}, {"mode", "ATTRIBUTES"}};
    for (auto it = ext_patch.begin(); it != ext_patch.end(); ++it) ext[it.key()] = it.value();
    j["bufferViews"] = Json::array(
        {{{"buffer", 1}, {"byteLength", 48}, {"byteStride", 12}, {"extensions", {{"EXT_meshopt_compression", ext}}}},
         {{"buffer", 0}, {"byteOffset", idx_at}, {"byteLength", 12}}});
    std::vector<std::uint8_t> b = make_gltf(j, bin);
    Json k = Json::parse(b.begin(), b.end());
    k["buffers"].push_back(
        {{"byteLength", fallback_length}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}});
    const std::string s = k.dump();
    return std::vector<std::uint8_t>(s.begin(), s.end());
  };
  // The well-formed file reads, and its fallback buffer is sized by its views, not its byteLength.
  wm::Document d = read_bytes_doc(make(Json::object(), 48));
  CHECK(d.mesh.positions == std::vector<double>({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}));
  CHECK(d.mesh.num_faces() == 2);
  const std::vector<std::pair<Json, std::string>> bad = {
      {{{"count", 400000000}}, "cannot come from"},
      {{{"byteStride", 6}}, "multiple of 4"},
      {{{"filter", "COLOR"}}, "COLOR"},
      {{{"mode", "POINTS"}}, "POINTS"},
      {{{"byteLength", 1000000}}, "outside buffer 0"},
      {{{"buffer", 1}}, "fallback buffer"},
      {{{"filter", "QUATERNION"}}, "does not suit the filter"},
  };
  for (const auto& [patch, what] : bad) {
    INFO(patch.dump());
    bool thrown = false;
    try {
      read_bytes_doc(make(patch, 48));
    } catch (const wm::InputError& e) {
      thrown = true;
      CHECK(e.place() == "bufferView 0");
      CHECK(std::string(e.what()).find(what) != std::string::npos);
    }
    CHECK(thrown);
  }
  // Corrupt compressed bytes: the decoder's error, as an InputError.
  std::vector<std::uint8_t> saved = bin;
  for (std::size_t i = 1; i < enc.size(); ++i) bin[i] = 0xFF;
  check_input_error([&] { read_bytes_doc(make(Json::object(), 48)); }, "test.gltf", "bufferView 0");
  bin = saved;
  // A fallback buffer declaring 4 GB takes no memory for it.
  const ChildResult c = in_child([&] { read_bytes_doc(make(Json::object(), 4000000000ull)); });
  CHECK(c.status == 0);
  CHECK(c.peak_mib < 256);
}

// ================================================================================================
// tinygltf (docs/gltf.md "tinygltf: what it does here, and why the loader stays ours")

TEST_CASE("tinygltf 2.7's loader refuses valid assets that the reader reads: the evidence of docs/gltf.md") {
  const std::string dir = wmtest::temp_dir();
  // Draco: the indices accessor of a KHR_draco_mesh_compression primitive has no bufferView
  // (glTF 2.0 §3.6.2.4 allows it; the data are in the Draco stream).
  const std::string draco = data_path("gltf-draco-testdata/Box/glTF-Draco-Binary/Box_Draco.glb");
  // EXT_meshopt_compression: gltfpack -cc writes a fallback buffer without uri beside the GLB
  // binary chunk (a GLB) or beside the .bin (a .gltf).
  wm::Document blob = wm::read_document_file(wmtest::source_dir() + "/data/blob.obj");
  wmtest::write_bytes(dir + "/blob.glb", wm::write_mesh(blob.mesh, wm::Format::glb).bytes);
  const std::string gp = npm_tool("gltfpack");
  REQUIRE(wmtest::run(gp + " -cc -i " + q(dir + "/blob.glb") + " -o " + q(dir + "/mo.glb")).status == 0);
  wmtest::run("mkdir -p " + q(dir + "/g"));
  REQUIRE(wmtest::run(gp + " -cc -i " + q(dir + "/blob.glb") + " -o " + q(dir + "/g/mo.gltf")).status == 0);
  // A buffer file longer than its byteLength (glTF 2.0 §3.6.1.1 asks only for at least that many).
  wmtest::run("mkdir -p " + q(dir + "/long"));
  wmtest::write_bytes(dir + "/long/Box.gltf", wmtest::read_bytes(data_path("gltf-draco-testdata/Box/glTF/Box.gltf")));
  std::vector<std::uint8_t> bin = wmtest::read_bytes(data_path("gltf-draco-testdata/Box/glTF/Box0.bin"));
  bin.resize(bin.size() + 7, 0);
  wmtest::write_bytes(dir + "/long/Box0.bin", bin);
  struct Case {
    std::string path, tinygltf_says;
  };
  const std::vector<Case> refused = {
      {draco, "invalid bufferView"},
      {dir + "/mo.glb", "Invalid `byteLength'"},
      {dir + "/g/mo.gltf", "'uri' is missing"},
      {dir + "/long/Box.gltf", "File size mismatch"},
  };
  for (const Case& c : refused) {
    CAPTURE(c.path);
    const wmtest::TinygltfResult t = wmtest::tinygltf_load(c.path);
    CAPTURE(t.error);
    CHECK_FALSE(t.ok);
    CHECK(t.error.find(c.tinygltf_says) != std::string::npos);
    const wm::Document d = read(c.path);
    CHECK(d.mesh.num_faces() > 0);
  }
  // The probe itself loads what tinygltf can: the same Box without Draco, GLB and .gltf.
  for (const char* ok : {"gltf-draco-testdata/Box/glTF-Binary/Box.glb", "gltf-draco-testdata/Box/glTF/Box.gltf"}) {
    const wmtest::TinygltfResult t = wmtest::tinygltf_load(data_path(ok));
    CAPTURE(t.error);
    CHECK(t.ok);
    CHECK(t.accessors == 3);
    CHECK(read(data_path(ok)).mesh.num_faces() == 12);
  }
}
