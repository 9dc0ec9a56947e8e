#include "test_support.hpp"

#include "wm/subdivide.hpp"

#include <doctest/doctest.h>

#include <sys/stat.h>
#include <sys/wait.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <dirent.h>
#include <fstream>
#include <map>
#include <stdexcept>
#include <unistd.h>

namespace wmtest {

std::string source_dir() { return WM_SOURCE_DIR; }
std::string shared_data() { return WM_SHARED_DATA; }
bool have_shared_data() { return file_exists(shared_data() + "/MANIFEST.tsv"); }
std::string tool(const std::string& name) { return std::string(WM_TOOL_DIR) + "/" + name; }

std::string temp_dir() {
  static std::atomic<int> counter{0};
  const char* base = std::getenv("TMPDIR");
  std::string dir =
      std::string(base ? base : "/tmp") + "/wm-test-" + std::to_string(getpid()) + "-" + std::to_string(counter++);
  std::string cmd = "rm -rf '" + dir + "' && mkdir -p '" + dir + "'";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("cannot create " + dir);
  return dir;
}

wm::Mesh icosahedron() {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0, s = 1.0 / std::sqrt(1.0 + t * t);
  wm::Mesh m;
  m.positions = {-1, t,  0,  1, t, 0,  -1, -t, 0,  1, -t, 0, 0,  -1, t,  0,  1, t,
                 0,  -1, -t, 0, 1, -t, t,  0,  -1, t, 0,  1, -t, 0,  -1, -t, 0, 1};
  for (double& x : m.positions) x *= s;
  m.faces = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4,  11, 10, 2,  10, 7, 6, 7, 1, 8,
             3, 9,  4, 3, 4, 2, 3, 2, 6, 3, 6, 8,  3, 8,  9,  4, 9, 5, 2, 4,  11, 6,  2,  10, 8,  6, 7, 9, 8, 1};
  return m;
}

wm::Mesh grid_patch(int n) {
  wm::Mesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      m.positions.push_back(double(i) / n);
      m.positions.push_back(double(j) / n);
      m.positions.push_back(0.0);
    }
  auto id = [n](int i, int j) { return std::uint32_t(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      m.faces.insert(m.faces.end(), {id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.insert(m.faces.end(), {id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

wm::Mesh torus(int major, int minor, double R, double r) {
  wm::Mesh m;
  const double pi = 3.14159265358979323846;
  for (int i = 0; i < major; ++i)
    for (int j = 0; j < minor; ++j) {
      double u = 2 * pi * i / major, v = 2 * pi * j / minor;
      m.positions.push_back((R + r * std::cos(v)) * std::cos(u));
      m.positions.push_back((R + r * std::cos(v)) * std::sin(u));
      m.positions.push_back(r * std::sin(v));
    }
  auto id = [&](int i, int j) { return std::uint32_t(((i + major) % major) * minor + (j + minor) % minor); };
  for (int i = 0; i < major; ++i)
    for (int j = 0; j < minor; ++j) {
      m.faces.insert(m.faces.end(), {id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.insert(m.faces.end(), {id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

wm::Mesh subdivide_midpoint_simple(const wm::Mesh& in) {
  wm::Mesh out = in;
  out.faces.clear();
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
  auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
    auto key = std::minmax(a, b);
    auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    auto id = std::uint32_t(out.num_vertices());
    for (int k = 0; k < 3; ++k) out.positions.push_back(0.5 * (in.positions[3 * a + k] + in.positions[3 * b + k]));
    mid.emplace(key, id);
    return id;
  };
  for (std::size_t f = 0; f < in.num_faces(); ++f) {
    std::uint32_t a = in.faces[3 * f], b = in.faces[3 * f + 1], c = in.faces[3 * f + 2];
    std::uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    out.faces.insert(out.faces.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
  }
  return out;
}

std::uint64_t Rng::next() {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
double Rng::uniform() { return double(next() >> 11) * 0x1.0p-53; }

static std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

RunResult run(const std::string& command) {
  std::string dir = temp_dir();
  std::string full = "(" + command + ") >'" + dir + "/out' 2>'" + dir + "/err'";
  int st = std::system(full.c_str());
  RunResult r;
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : 128;
  r.out = slurp(dir + "/out");
  r.err = slurp(dir + "/err");
  std::system(("rm -rf '" + dir + "'").c_str());
  return r;
}

std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path);
}

void write_text(const std::string& path, const std::string& text) {
  write_bytes(path, std::vector<std::uint8_t>(text.begin(), text.end()));
}

bool file_exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

std::vector<std::string> list_dir(const std::string& dir) {
  std::vector<std::string> names;
  if (DIR* d = opendir(dir.c_str())) {
    while (dirent* e = readdir(d)) {
      std::string n = e->d_name;
      if (n != "." && n != "..") names.push_back(n);
    }
    closedir(d);
  }
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace wmtest

namespace wmtest {

wm::Mesh shuffled(const wm::Mesh& m, Rng& rng, std::vector<std::uint32_t>* perm_out) {
  std::size_t nv = m.num_vertices(), nf = m.num_faces();
  std::vector<std::uint32_t> perm(nv);
  for (std::size_t i = 0; i < nv; ++i) perm[i] = std::uint32_t(i);
  for (std::size_t i = nv; i > 1; --i) std::swap(perm[i - 1], perm[rng.next() % i]);
  std::vector<std::uint32_t> inv(nv);
  for (std::size_t i = 0; i < nv; ++i) inv[perm[i]] = std::uint32_t(i);
  std::vector<std::uint32_t> order(nf);
  for (std::size_t i = 0; i < nf; ++i) order[i] = std::uint32_t(i);
  for (std::size_t i = nf; i > 1; --i) std::swap(order[i - 1], order[rng.next() % i]);
  wm::Mesh o;
  o.positions.resize(3 * nv);
  for (std::size_t i = 0; i < nv; ++i)
    for (int k = 0; k < 3; ++k) o.positions[3 * i + k] = m.positions[3 * perm[i] + k];
  for (std::uint32_t f : order) {
    int r = int(rng.next() % 3);
    for (int k = 0; k < 3; ++k) o.faces.push_back(inv[m.faces[3 * f + (k + r) % 3]]);
  }
  if (perm_out) *perm_out = perm;
  return o;
}

wm::Mesh lumpy_sphere(int levels) {
  wm::Mesh m = icosahedron();
  for (int l = 0; l < levels; ++l) m = subdivide_midpoint_simple(m);
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    double* p = &m.positions[3 * v];
    double r = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    double x = p[0] / r, y = p[1] / r, z = p[2] / r;
    double f = 1.0 + 0.3 * x + 0.4 * x * x * x + 0.25 * y * y * y + 0.2 * z * z * z + 0.1 * x * y + 0.15 * y * z +
               0.03 * std::sin(9 * x) * std::cos(7 * y);
    p[0] = 2.0 * f * x;
    p[1] = 1.3 * f * y;
    p[2] = 0.7 * f * z;
  }
  return m;
}

wm::Mesh detailed(const wm::Mesh& base, int levels, double amplitude, std::uint64_t seed) {
  wm::Mesh m = base;
  Rng rng(seed);
  for (int l = 0; l < levels; ++l) {
    const std::size_t nv = m.num_vertices();
    m = wm::subdivide_midpoint(m, 1);
    for (std::size_t i = 3 * nv; i < m.positions.size(); ++i) m.positions[i] += amplitude * (2 * rng.uniform() - 1);
    amplitude *= 0.5;
  }
  return m;
}

wm::Mesh noisy_torus(int n, std::uint64_t seed) {
  wm::Mesh m = torus(n, n);
  Rng rng(seed);
  for (double& x : m.positions) x += 0.01 * (rng.uniform() - 0.5);
  return m;
}

namespace {

// Two icosahedra, the second moved by 3 along x.
wm::Mesh two_icosahedra() {
  wm::Mesh a = icosahedron(), m = a;
  const auto n = static_cast<std::uint32_t>(a.num_vertices());
  for (std::size_t v = 0; v < a.num_vertices(); ++v)
    m.positions.insert(m.positions.end(), {a.positions[3 * v] + 3.0, a.positions[3 * v + 1], a.positions[3 * v + 2]});
  for (std::uint32_t i : a.faces) m.faces.push_back(i + n);
  return m;
}

// Three triangles on the edge 0-1 (a non-manifold edge).
wm::Mesh fin() {
  wm::Mesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1};
  m.faces = {0, 1, 2, 1, 0, 3, 0, 1, 4};
  return m;
}

// A strip of four triangles and one more on three collinear vertices: a zero-area face.
wm::Mesh sliver() {
  wm::Mesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0, 1, 1, 0, 2, 1, 0};
  m.faces = {0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4, 0, 2, 1};
  return m;
}

wm::Mesh quantized(wm::Mesh m) {
  for (double& x : m.positions) x = std::round(x * 64.0) / 64.0;
  return m;
}

std::vector<TestMesh> build_table() {
  std::vector<TestMesh> t;
  t.push_back({"icosahedron", kClosed, 0, icosahedron()});
  t.push_back({"noisy torus 12x12", kClosed, 0, noisy_torus(12, 1)});
  t.push_back({"grid patch 7", kBoundary, 0, grid_patch(7)});
  t.push_back({"lumpy sphere 2", kClosed, 0, lumpy_sphere(2)});
  t.push_back({"two icosahedra", kClosed | kMultiComponent, 0, two_icosahedra()});
  t.push_back({"fin", kNonManifold | kBoundary, 0, fin()});
  t.push_back({"sliver", kDegenerate | kBoundary, 0, sliver()});
  t.push_back({"quantized icosahedron", kClosed | kQuantized, 0, quantized(icosahedron())});
  t.push_back({"icosahedron J=4", kClosed | kSemiRegular, 4, detailed(icosahedron(), 4, 0.05, 1)});
  t.push_back({"grid patch 3 J=3", kBoundary | kSemiRegular, 3, detailed(grid_patch(3), 3, 0.05, 2)});
  t.push_back({"torus 8x6 J=2", kClosed | kSemiRegular, 2, detailed(torus(8, 6, 1.0, 0.4), 2, 0.03, 3)});
  return t;
}

}  // namespace

const std::vector<TestMesh>& test_meshes() {
  static const std::vector<TestMesh> table = build_table();
  return table;
}

std::vector<const TestMesh*> test_meshes(unsigned all_of, unsigned none_of) {
  std::vector<const TestMesh*> out;
  for (const TestMesh& m : test_meshes())
    if ((m.categories & all_of) == all_of && (m.categories & none_of) == 0) out.push_back(&m);
  return out;
}

}  // namespace wmtest

#include <nlohmann/json.hpp>
#include <sstream>

namespace wmtest {

std::string node_binary() { return file_exists("/usr/bin/node") ? "/usr/bin/node" : "node"; }

std::map<std::string, Validation> validate_gltf(const std::vector<std::string>& files) {
  const std::string pkg = source_dir() + "/node_modules/gltf-validator/package.json";
  INFO("the Khronos glTF validator is missing: run `npm ci` in " << source_dir());
  REQUIRE(file_exists(pkg));
  std::string cmd = "cd '" + source_dir() + "' && " + node_binary() + " tests/gltf_validate.mjs";
  for (const std::string& f : files) cmd += " '" + f + "'";
  RunResult r = run(cmd);
  INFO("validator: " << r.err);
  REQUIRE(r.status == 0);
  std::map<std::string, Validation> out;
  std::istringstream lines(r.out);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty()) continue;
    nlohmann::json j = nlohmann::json::parse(line);
    Validation v;
    v.errors = j["errors"].get<int>();
    for (const auto& m : j["messages"]) v.messages.insert(m.get<std::string>());
    out[j["file"].get<std::string>()] = v;
  }
  REQUIRE(out.size() == std::set<std::string>(files.begin(), files.end()).size());
  return out;
}

const std::vector<std::string>& gltf_assets() {
  static const std::vector<std::string> list = {
      "gltf-assimp-tests/2CylinderEngine-glTF-Draco/2CylinderEngine.gltf",
      "gltf-assimp-tests/BoxTextured-glTF-Embedded/BoxTextured.gltf",
      "gltf-draco-testdata/AnimatedMorphCube/glTF/AnimatedMorphCube.gltf",
      "gltf-draco-testdata/Box/glTF-Binary/Box.glb",
      "gltf-draco-testdata/Box/glTF-Draco-Binary/Box_Draco.glb",
      "gltf-draco-testdata/Box/glTF/Box.gltf",
      "gltf-draco-testdata/BoxMetaDraco/glTF/BoxMetaDraco.gltf",
      "gltf-draco-testdata/CesiumMan/glTF-Binary/CesiumMan.glb",
      "gltf-draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf",
      "gltf-draco-testdata/Duck/glTF-Binary/Duck.glb",
      "gltf-draco-testdata/Duck/glTF/Duck.gltf",
      "gltf-draco-testdata/Fox/glTF/Fox.gltf",
      "gltf-draco-testdata/MultiUVTest/glTF/MultiUVTest.gltf",
      "gltf-draco-testdata/SheenCloth/glTF-Binary/SheenCloth.glb",
      "gltf-draco-testdata/SimpleSparseAccessor/glTF/SimpleSparseAccessor.gltf",
      "gltf-draco-testdata/TwoSidedPlane/glTF/TwoSidedPlane.gltf",
      "gltf-transform-tests/BoxDraco.gltf",
      "gltf-transform-tests/DenseSphere.glb",
      "gltf-transform-tests/DracoSparseMesh.gltf",
      "gltf-transform-tests/ShapeCollection.glb",
      "gltf-transform-tests/TwoCubes.glb",
  };
  return list;
}

std::string shared_file(const std::string& rel) {
  INFO("shared test data is missing: " << shared_data());
  REQUIRE(have_shared_data());
  const std::string p = shared_data() + "/" + rel;
  INFO("missing " << p);
  REQUIRE(file_exists(p));
  return p;
}

}  // namespace wmtest
