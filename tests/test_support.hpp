// Shared helpers of the test suite: meshes built in code, paths, running the tools.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wm/mesh.hpp"

namespace wmtest {

// Paths. shared_data() is ../shared/data next to the checkout (present in CI); tests that need
// it call require_shared_data(), which fails loudly rather than skipping silently.
std::string source_dir();
std::string shared_data();
bool have_shared_data();
std::string tool(const std::string& name);  // full path of a built wm-* tool
std::string temp_dir();                     // a fresh empty folder for this test

// Meshes built in code.
wm::Mesh icosahedron();      // 12 V, 20 F, closed, radius 1
wm::Mesh grid_patch(int n);  // n×n quads split in two, open, in z = 0
wm::Mesh torus(int major, int minor, double R = 1.0, double r = 0.3);
wm::Mesh subdivide_midpoint_simple(const wm::Mesh& m);  // test-only 1-to-4 split (reference)

// Deterministic random numbers for tests (splitmix64; no std:: distributions).
struct Rng {
  std::uint64_t state;
  explicit Rng(std::uint64_t seed) : state(seed) {}
  std::uint64_t next();
  double uniform();  // [0, 1)
};

// Run a shell command; returns the exit status, captures stdout and stderr.
struct RunResult {
  int status;
  std::string out, err;
};
RunResult run(const std::string& command);

std::vector<std::uint8_t> read_bytes(const std::string& path);
void write_bytes(const std::string& path, const std::vector<std::uint8_t>& bytes);
void write_text(const std::string& path, const std::string& text);
bool file_exists(const std::string& path);
std::vector<std::string> list_dir(const std::string& dir);  // names, sorted

}  // namespace wmtest

namespace wmtest {
// Random vertex and face order with rotated corners; perm[new] = old vertex.
wm::Mesh shuffled(const wm::Mesh& m, Rng& rng, std::vector<std::uint32_t>* perm = nullptr);
// An asymmetric closed shape: an icosahedron split `levels` times, then displaced radially by a
// smooth deterministic function (distinct PCA eigenvalues, non-zero skewness on every axis).
wm::Mesh lumpy_sphere(int levels);
// `levels` midpoint splits of `base` (wm::subdivide_midpoint), each level's new vertices moved by
// up to ±amplitude (halved per level; Rng(seed)): a semi-regular mesh with detail at every level.
wm::Mesh detailed(const wm::Mesh& base, int levels, double amplitude, std::uint64_t seed);
// torus(n, n) with every coordinate moved by up to ±0.005 (Rng(seed)).
wm::Mesh noisy_torus(int n, std::uint64_t seed);

// ---- test meshes by category (geometry-central's load_test_meshes is the model) ---------------
// Categories of a test mesh; a mesh has one or more. Tests that loop over meshes take them by
// category from test_meshes(), so that a new mesh of a category reaches every such test.
enum Category : unsigned {
  kClosed = 1u << 0,          // every edge in two faces, consistently oriented
  kBoundary = 1u << 1,        // manifold, with boundary edges
  kNonManifold = 1u << 2,     // an edge in three faces
  kMultiComponent = 1u << 3,  // more than one connected component
  kDegenerate = 1u << 4,      // zero-area faces (collinear corners)
  kQuantized = 1u << 5,       // coordinates on a coarse grid (multiples of 1/64)
  kSemiRegular = 1u << 6,     // `levels` midpoint splits of a base mesh, with detail (detailed())
};
struct TestMesh {
  std::string name;
  unsigned categories = 0;  // Category bits
  int levels = 0;           // J, the splits of a kSemiRegular mesh (0 otherwise)
  wm::Mesh mesh;
};
// The table, built once, in a fixed order: icosahedron, noisy torus, grid patch, lumpy sphere,
// two icosahedra, fin (non-manifold), sliver (degenerate), quantized icosahedron, then the
// semi-regular icosahedron J=4, grid patch J=3 and torus J=2.
const std::vector<TestMesh>& test_meshes();
// The meshes that have every category of `all_of` and none of `none_of`, in table order.
std::vector<const TestMesh*> test_meshes(unsigned all_of, unsigned none_of = 0);
}  // namespace wmtest

#include <map>
#include <set>

namespace wmtest {
// Node.js and the Khronos glTF validator (npm gltf-validator via tests/gltf_validate.mjs).
std::string node_binary();
struct Validation {
  int errors = -1;
  std::multiset<std::string> messages;
};
// Validates all files in one node process; result by path. REQUIREs node and the validator
// (run `npm ci`), and one result per file.
std::map<std::string, Validation> validate_gltf(const std::vector<std::string>& files);

// Every glTF asset of ../shared/data, relative to it.
const std::vector<std::string>& gltf_assets();
// The path of a file of ../shared/data; REQUIREs that it exists.
std::string shared_file(const std::string& rel);
}  // namespace wmtest

#include <doctest/doctest.h>

#include "wm/error.hpp"

namespace wmtest {
// The message of the wm::UsageError that f() throws; fails the test if it throws none.
template <class F>
std::string usage_message(F&& f) {
  try {
    f();
  } catch (const wm::UsageError& e) {
    return e.what();
  }
  FAIL("no wm::UsageError thrown");
  return {};
}
}  // namespace wmtest
