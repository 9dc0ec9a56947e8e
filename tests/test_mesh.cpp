// The mesh model (wm/mesh.hpp): validation, bounding-box diagonal, vertex components.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>

#include "test_support.hpp"
#include "wm/error.hpp"
#include "wm/hierarchy.hpp"
#include "wm/mesh.hpp"

namespace {
// Two triangles sharing an edge (vertices 0-3), a lone triangle (4-6), an unreferenced vertex 7.
wm::Mesh two_parts() {
  wm::Mesh m;
  m.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 5, 5, 5, 6, 5, 5, 5, 6, 5, -2, 3, 4};
  m.faces = {0, 1, 2, 2, 1, 3, 4, 5, 6};
  return m;
}

std::string message_of(const wm::Mesh& m) {
  try {
    wm::validate_mesh(m, "m.obj");
  } catch (const wm::InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("mesh: counts and vertex access") {
  wm::Mesh m = two_parts();
  CHECK(m.num_vertices() == 8);
  CHECK(m.num_faces() == 3);
  m.set_vertex(3, {7, 8, 9});
  CHECK(m.vertex(3) == std::array<double, 3>{7, 8, 9});
  CHECK(m.positions[9] == 7);
}

TEST_CASE("mesh: validation accepts a good mesh and names the place of each defect") {
  wm::Mesh m = two_parts();
  CHECK(message_of(m).empty());

  wm::Mesh nan = m;
  nan.positions[3 * 5 + 1] = std::numeric_limits<double>::quiet_NaN();
  const std::string a = message_of(nan);
  CHECK(a.find("m.obj") != std::string::npos);
  CHECK(a.find("vertex 5") != std::string::npos);
  CHECK(a.find("coordinate y is NaN") != std::string::npos);

  wm::Mesh inf = m;
  inf.positions[0] = -std::numeric_limits<double>::infinity();
  CHECK(message_of(inf).find("coordinate x is infinite") != std::string::npos);

  wm::Mesh range = m;
  range.faces[7] = 8;
  const std::string b = message_of(range);
  CHECK(b.find("face 2") != std::string::npos);
  CHECK(b.find("vertex index 8 is out of range (8 vertices)") != std::string::npos);

  wm::Mesh degenerate = m;
  degenerate.faces[5] = 2;
  const std::string c = message_of(degenerate);
  CHECK(c.find("face 1") != std::string::npos);
  CHECK(c.find("degenerate face (vertex 2 repeated)") != std::string::npos);
}

TEST_CASE("mesh: bounding-box diagonal counts unreferenced vertices, and is 0 for no vertex") {
  wm::Mesh m = two_parts();
  // x in [-2, 6], y in [0, 6], z in [0, 5].
  CHECK(wm::bbox_diagonal(m) == doctest::Approx(std::sqrt(64.0 + 36.0 + 25.0)).epsilon(1e-15));
  CHECK(wm::bbox_diagonal(wm::Mesh{}) == 0.0);
}

TEST_CASE("mesh: vertex components are numbered by smallest vertex, whatever the face order") {
  wm::Mesh m = two_parts();
  std::uint32_t count = 0;
  const auto comp = wm::vertex_components(m, &count);
  CHECK(count == 2);
  CHECK(comp == std::vector<std::uint32_t>{0, 0, 0, 0, 1, 1, 1, wm::kNoComponent});

  // The lone triangle first, the shared-edge pair reversed: the numbering does not change.
  wm::Mesh r = m;
  r.faces = {6, 4, 5, 3, 2, 1, 2, 0, 1};
  CHECK(wm::vertex_components(r) == comp);

  // A face joining the two parts makes one component.
  r.faces.insert(r.faces.end(), {3, 4, 1});
  CHECK(wm::vertex_components(r, &count) == std::vector<std::uint32_t>{0, 0, 0, 0, 0, 0, 0, wm::kNoComponent});
  CHECK(count == 1);
}

TEST_CASE("test meshes: every mesh of the table has the categories it claims, and no other") {
  REQUIRE(wmtest::test_meshes().size() == 11);
  for (const wmtest::TestMesh& t : wmtest::test_meshes()) {
    CAPTURE(t.name);
    const wm::Mesh& m = t.mesh;
    wm::validate_mesh(m, t.name);
    // Faces per undirected edge, and zero-area faces.
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> uses;
    bool zero_area = false;
    for (std::size_t f = 0; f < m.num_faces(); ++f) {
      for (int c = 0; c < 3; ++c) ++uses[std::minmax(m.faces[3 * f + c], m.faces[3 * f + (c + 1) % 3])];
      const auto a = m.vertex(m.faces[3 * f]), b = m.vertex(m.faces[3 * f + 1]), c = m.vertex(m.faces[3 * f + 2]);
      const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      const double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
      zero_area = zero_area || (n[0] == 0 && n[1] == 0 && n[2] == 0);
    }
    int once = 0, thrice = 0;
    for (const auto& e : uses) once += e.second == 1, thrice += e.second >= 3;
    std::uint32_t components = 0;
    (void)wm::vertex_components(m, &components);
    const bool on_grid =
        std::all_of(m.positions.begin(), m.positions.end(), [](double x) { return x * 64.0 == std::round(x * 64.0); });
    CHECK(bool(t.categories & wmtest::kClosed) == (once == 0 && thrice == 0));
    CHECK(bool(t.categories & wmtest::kBoundary) == (once > 0));
    CHECK(bool(t.categories & wmtest::kNonManifold) == (thrice > 0));
    CHECK(bool(t.categories & wmtest::kMultiComponent) == (components > 1));
    CHECK(bool(t.categories & wmtest::kDegenerate) == zero_area);
    if (t.categories & wmtest::kQuantized) CHECK(on_grid);
    // Semi-regular: the recovery finds at least the J levels it was built with (more where the
    // base is itself a split: the 8×6 torus grid is one of 4×3, so that torus has 3).
    CHECK(bool(t.categories & wmtest::kSemiRegular) == (t.levels > 0));
    if (t.categories & wmtest::kSemiRegular) CHECK(wm::recover_hierarchy(m).depth() >= t.levels);
    if (t.name == "icosahedron J=4") CHECK(wm::recover_hierarchy(m).depth() == 4);
  }
  // Selection by category keeps the table's order.
  const auto semi = wmtest::test_meshes(wmtest::kSemiRegular);
  REQUIRE(semi.size() == 3);
  CHECK(semi[0]->name == "icosahedron J=4");
  CHECK(wmtest::test_meshes(wmtest::kClosed, wmtest::kSemiRegular).size() == 5);
}
