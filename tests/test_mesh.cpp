// The mesh model (wm/mesh.hpp): validation, bounding-box diagonal, vertex components.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <string>

#include "wm/error.hpp"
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
