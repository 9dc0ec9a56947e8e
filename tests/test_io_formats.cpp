// OBJ, PLY, OFF and STL: reading, source-preserving writing, bare-mesh writing, bad input.
// docs/design.md §11-13; docs/formats.md.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <sstream>

#include "io/formats.hpp"
#include "io/text.hpp"
#include "test_support.hpp"
#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/rewrite.hpp"

namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes to_bytes(const std::string& s) { return Bytes(s.begin(), s.end()); }
std::string to_string(const Bytes& b) { return std::string(b.begin(), b.end()); }

wm::Document read_text(const std::string& text, const std::string& name) {
  return wm::read_document(to_bytes(text), name);
}

// Reads and returns the InputError, failing the test if there is none.
wm::InputError read_error(const Bytes& bytes, const std::string& name) {
  try {
    wm::read_document(bytes, name);
  } catch (const wm::InputError& e) {
    return e;
  }
  FAIL("no InputError for " << name);
  throw std::logic_error("unreachable");
}

// The error names the file and the place, and its message contains `what`.
#define CHECK_INPUT_ERROR(bytes, name, place_, what_)                            \
  do {                                                                           \
    wm::InputError e_ = read_error(bytes, name);                                 \
    CHECK(e_.file() == (name));                                                  \
    CHECK(e_.place() == (place_));                                               \
    CHECK_MESSAGE(e_.message().find(what_) != std::string::npos, e_.what());     \
    CHECK(std::string(e_.what()).find(std::string(name) + ":" + (place_)) == 0); \
  } while (0)

bool bit_equal(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), 8 * a.size()) == 0);
}

std::vector<double> as_float(const std::vector<double>& p) {
  std::vector<double> r(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) r[i] = double(float(p[i]));
  return r;
}

// Positions moved by a deterministic small amount (relative to `scale`), not float-representable.
std::vector<double> perturbed(const std::vector<double>& p, std::uint64_t seed, double scale) {
  wmtest::Rng rng(seed);
  std::vector<double> r = p;
  for (double& x : r) x += (rng.uniform() - 0.5) * 1e-3 * scale;
  return r;
}

std::vector<std::string> lines_of(const Bytes& b) {
  std::vector<std::string> lines;
  std::string s = to_string(b);
  std::size_t start = 0;
  for (;;) {
    std::size_t e = s.find('\n', start);
    if (e == std::string::npos) {
      lines.push_back(s.substr(start));
      return lines;
    }
    lines.push_back(s.substr(start, e - start));
    start = e + 1;
  }
}

// Little-endian or big-endian binary writer, independent of the host's byte order.
struct Bin {
  Bytes b;
  bool big = false;
  template <class T>
  void put(T v) {
    std::uint8_t t[sizeof(T)];
    std::memcpy(t, &v, sizeof(T));
    const std::uint16_t one = 1;
    const bool host_le = *reinterpret_cast<const std::uint8_t*>(&one) == 1;
    if (host_le == big) std::reverse(t, t + sizeof(T));
    b.insert(b.end(), t, t + sizeof(T));
  }
  void text(const std::string& s) { b.insert(b.end(), s.begin(), s.end()); }
};

// Each undirected edge is used by exactly two faces, once in each direction.
bool closed_manifold(const wm::Mesh& m) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (std::size_t f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) directed[{m.faces[3 * f + k], m.faces[3 * f + (k + 1) % 3]}]++;
  for (const auto& [e, n] : directed)
    if (n != 1 || directed.count({e.second, e.first}) == 0) return false;
  return true;
}

std::string ascii_stl(const wm::Mesh& m, const std::string& name) {
  std::string s = "solid " + name + "\n";
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    s += "  facet normal 0.0e+00 0.0e+00 1.0e+00\n    outer loop\n";
    for (int k = 0; k < 3; ++k) {
      s += "      vertex";
      for (int j = 0; j < 3; ++j) {
        s += ' ';
        wm::io::append_double(s, m.positions[3 * m.faces[3 * f + k] + j]);
      }
      s += "\n";
    }
    s += "    endloop\n  endfacet\n";
  }
  return s + "endsolid " + name + "\n";
}

Bytes binary_stl(const wm::Mesh& m, const std::string& header) {
  Bin b;
  std::string h = header;
  h.resize(80, ' ');
  b.text(h);
  b.put(std::uint32_t(m.num_faces()));
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) b.put(float(0.25 * k));  // a recognisable, wrong normal
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) b.put(float(m.positions[3 * m.faces[3 * f + k] + j]));
    b.put(std::uint16_t(0x8000 | f));  // attribute bytes, e.g. a colour
  }
  return b.b;
}

wm::Mesh float_icosahedron() {
  wm::Mesh m = wmtest::icosahedron();
  m.positions = as_float(m.positions);
  return m;
}

// Face corner positions of `read` match those of `orig` (connectivity equal up to welding).
void check_same_corners(const wm::Mesh& read, const wm::Mesh& orig) {
  REQUIRE(read.num_faces() == orig.num_faces());
  for (std::size_t f = 0; f < orig.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) CHECK(read.vertex(read.faces[3 * f + k]) == orig.vertex(orig.faces[3 * f + k]));
}

const char* kObj =
    "# test file\n"
    "mtllib test.mtl\n"
    "o thing\n"
    "v 0 0 0\n"
    "v 1.000000 0 0 0.5 0.25 0.125\n"
    "v 1 1 0\n"
    "v 0 1 0\n"
    "vt 0 0\n"
    "vt 1 0\n"
    "vn 0 0 1\n"
    "g side\n"
    "usemtl red\n"
    "s 1\n"
    "f 1/1/1 2/2/1 3/1/1 4/2/1\n"
    "f -4//1 -1//1 \\\n"
    "  -2//1\n"
    "v 0.5 0.5 \\\r\n"
    "  1e0\n"
    "f 3 4 5 # a comment\n"
    "l 1 2\n";

}  // namespace

// ---- OBJ ------------------------------------------------------------------------------------

TEST_CASE("OBJ: vertices, fan-triangulated polygons, relative and slashed indices, continuation") {
  wm::Document doc = read_text(kObj, "t.obj");
  CHECK(doc.format == wm::Format::obj);
  CHECK(doc.mesh.positions == std::vector<double>{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5, 0.5, 1});
  // quad 1 2 3 4 -> (0,1,2) (0,2,3); relative -4 -1 -2 -> 0 3 2; then 3 4 5 -> 2 3 4.
  CHECK(doc.mesh.faces == std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3, 0, 3, 2, 2, 3, 4});
  CHECK(doc.welded_of_source == std::vector<std::uint32_t>{0, 1, 2, 3, 4});
  CHECK(doc.warnings.empty());
}

TEST_CASE("OBJ: faces before vertices, unreferenced vertices kept, CRLF lines") {
  wm::Document doc = read_text("f 1 2 3\r\nv 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nv 9 9 9\r\n", "t.obj");
  CHECK(doc.mesh.num_vertices() == 4);
  CHECK(doc.mesh.faces == std::vector<std::uint32_t>{0, 1, 2});
  CHECK(doc.mesh.vertex(3) == std::array<double, 3>{9, 9, 9});
}

TEST_CASE("OBJ: write-back with unchanged positions is byte-identical, changed ones patch only x y z") {
  wm::Document doc = read_text(kObj, "t.obj");
  CHECK(wm::write_document(doc, doc.mesh.positions).bytes == to_bytes(kObj));
  std::vector<double> p = doc.mesh.positions;
  p[3 * 1 + 0] = 0.1;        // x of vertex 1; its y, z and colour stay as they were
  p[3 * 2 + 2] = 1.0 / 3.0;  // z of vertex 2
  p[3 * 4 + 2] = -0.0;       // -0.0 is a change from 1e0, written as "-0"
  p[3 * 0 + 1] = -2.5e-300;
  wm::Output out = wm::write_document(doc, p);
  std::string expect = kObj;
  auto replace = [&](const std::string& a, const std::string& b) {
    auto at = expect.find(a);
    REQUIRE(at != std::string::npos);
    expect.replace(at, a.size(), b);
  };
  replace("v 0 0 0\n", "v 0 -2.5e-300 0\n");
  replace("v 1.000000 0 0 0.5", "v 0.1 0 0 0.5");
  replace("v 1 1 0\n", "v 1 1 0.3333333333333333\n");
  replace("  1e0\n", "  -0\n");
  CHECK(to_string(out.bytes) == expect);
  wm::Document again = wm::read_document(out.bytes, "t.obj");
  CHECK(bit_equal(again.mesh.positions, p));
  CHECK(again.mesh.faces == doc.mesh.faces);
}

TEST_CASE("OBJ: bad input names the line") {
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  CHECK_INPUT_ERROR(to_bytes(tri + "f 1 2 4\n"), "a.obj", "line 4", "out of range");
  CHECK_INPUT_ERROR(to_bytes("f 1 2 3\nf 1 2 7\n" + tri), "a.obj", "line 2", "out of range");
  CHECK_INPUT_ERROR(to_bytes(tri + "f 1 2 -4\n"), "a.obj", "line 4", "before the first vertex");
  CHECK_INPUT_ERROR(to_bytes(tri + "f 0 1 2\n"), "a.obj", "line 4", "index 0");
  CHECK_INPUT_ERROR(to_bytes(tri + "f 1 2 1\n"), "a.obj", "line 4", "degenerate");
  CHECK_INPUT_ERROR(to_bytes(tri + "f 1 2 3 2\n"), "a.obj", "line 4", "degenerate");
  CHECK_INPUT_ERROR(to_bytes(tri + "f 1 2\n"), "a.obj", "line 4", "at least 3");
  CHECK_INPUT_ERROR(to_bytes(tri + "f 1 two 3\n"), "a.obj", "line 4", "not a face vertex");
  CHECK_INPUT_ERROR(to_bytes(tri + "f 1/x 2 3\n"), "a.obj", "line 4", "not a face vertex");
  CHECK_INPUT_ERROR(to_bytes("v 0 0 0\nv 1 abc 0\n"), "a.obj", "line 2", "not a number");
  CHECK_INPUT_ERROR(to_bytes("v 0 0 0\nv 1 0 0 junk\n"), "a.obj", "line 2", "not a number");
  CHECK_INPUT_ERROR(to_bytes("v 0 0 0\nv 1 0\n"), "a.obj", "line 2", "fewer than 3");
  CHECK_INPUT_ERROR(to_bytes("v 0 0 0\n\nv nan 0 0\n"), "a.obj", "line 3", "NaN");
  CHECK_INPUT_ERROR(to_bytes("v 0 0 0\nv 0 \\\n 1e999 0\n"), "a.obj", "line 3", "infinite");
  CHECK_INPUT_ERROR(to_bytes("v 0 0 0\nv 0 -inf 0\n"), "a.obj", "line 2", "infinite");
}

TEST_CASE("OBJ: unknown statements are kept and reported once") {
  wm::Document doc = read_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nfoo bar\nfoo baz\nf 1 2 3\n", "t.obj");
  REQUIRE(doc.warnings.size() == 1);
  CHECK(doc.warnings[0].find("line 4") != std::string::npos);
  CHECK(doc.mesh.num_faces() == 1);
}

// ---- OFF ------------------------------------------------------------------------------------

TEST_CASE("OFF: variants, comments, polygons, colours") {
  SUBCASE("OFF with comments and a quad") {
    const std::string t = "OFF\n# a cube side\n\n4 1 4\n0 0 0\n1 0 0 # first\n1 1 0\n0 1 0\n4 0 1 2 3\n";
    wm::Document doc = read_text(t, "q.off");
    CHECK(doc.format == wm::Format::off);
    CHECK(doc.mesh.faces == std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3});
    CHECK(doc.mesh.positions == std::vector<double>{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0});
    CHECK(wm::write_document(doc, doc.mesh.positions).bytes == to_bytes(t));
  }
  SUBCASE("COFF with vertex and face colours, counts on the keyword's line") {
    const std::string t =
        "COFF 4 2 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n1 1 0 0 0 255 255\n0 1 0 9 9 9 255\n"
        "3 0 1 2 0.5 0.5 0.5\n3 0 2 3 1 0 0 1\n";
    wm::Document doc = read_text(t, "c.off");
    CHECK(doc.mesh.faces == std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3});
    std::vector<double> p = doc.mesh.positions;
    p[0] = 0.125;
    p[11] = 7e-7;
    std::string out = to_string(wm::write_document(doc, p).bytes);
    CHECK(out ==
          "COFF 4 2 0\n0.125 0 0 255 0 0 255\n1 0 0 0 255 0 255\n1 1 0 0 0 255 255\n0 1 7e-07 9 9 9 255\n"
          "3 0 1 2 0.5 0.5 0.5\n3 0 2 3 1 0 0 1\n");
    CHECK(bit_equal(wm::read_document(to_bytes(out), "c.off").mesh.positions, p));
  }
  SUBCASE("NOFF, STCNOFF and nOFF of dimension 3") {
    wm::Document a = read_text("NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n", "n.off");
    CHECK(a.mesh.positions == std::vector<double>{0, 0, 0, 1, 0, 0, 0, 1, 0});
    wm::Document b = read_text(
        "STCNOFF\n3 1 0\n0 0 0 0 0 1 1 1 1 1 0 0\n1 0 0 0 0 1 1 1 1 1 1 0\n"
        "0 1 0 0 0 1 1 1 1 1 0 1\n3 0 1 2\n",
        "s.off");
    CHECK(b.mesh.positions == std::vector<double>{0, 0, 0, 1, 0, 0, 0, 1, 0});
    wm::Document c = read_text("nOFF\n3\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 2 1 0\n", "d.off");
    CHECK(c.mesh.faces == std::vector<std::uint32_t>{2, 1, 0});
  }
}

TEST_CASE("OFF: bad input names the line") {
  const std::string head = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n";
  CHECK_INPUT_ERROR(to_bytes(head + "3 0 1 3\n"), "b.off", "line 6", "out of range");
  CHECK_INPUT_ERROR(to_bytes(head + "3 0 1 1\n"), "b.off", "line 6", "degenerate");
  CHECK_INPUT_ERROR(to_bytes(head + "2 0 1\n"), "b.off", "line 6", "at least 3");
  CHECK_INPUT_ERROR(to_bytes(head + "3 0 1\n"), "b.off", "line 6", "fewer indices");
  CHECK_INPUT_ERROR(to_bytes(head + "3 0 x 2\n"), "b.off", "line 6", "not a vertex index");
  CHECK_INPUT_ERROR(to_bytes(head + "3 0 1 2 red\n"), "b.off", "line 6", "not a number");
  CHECK_INPUT_ERROR(to_bytes(head), "b.off", "line 2", "more than");  // 1 face cannot fit in 0 bytes
  CHECK_INPUT_ERROR(to_bytes(head + "# the faces are missing\n"), "b.off", "line 6", "file ends after 0 of 1 faces");
  CHECK_INPUT_ERROR(to_bytes("OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n"), "b.off", "line 4", "NaN");
  CHECK_INPUT_ERROR(to_bytes("OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n"), "b.off", "line 4", "fewer than 3");
  CHECK_INPUT_ERROR(to_bytes("OFF\n3 1 0\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n"), "b.off", "line 4", "not a number");
  CHECK_INPUT_ERROR(to_bytes("4OFF\n3 1 0\n0 0 0 1\n1 0 0 1\n0 1 0 1\n3 0 1 2\n"), "b.off", "line 1", "4OFF");
  CHECK_INPUT_ERROR(to_bytes("OFF BINARY\n"), "b.off", "line 1", "binary OFF");
  CHECK_INPUT_ERROR(to_bytes("OFF\nthree 1 0\n"), "b.off", "line 2", "not a vertex count");
  // A 40-byte file claiming 4 billion vertices fails at once, before any allocation.
  CHECK_INPUT_ERROR(to_bytes("OFF\n4000000000 1 0\n0 0 0\n1 0 0\n0 1 0\n"), "b.off", "line 2", "more than");
  CHECK_INPUT_ERROR(to_bytes("OFF\n3 4000000000 0\n0 0 0\n1 0 0\n0 1 0\n"), "b.off", "line 2", "more than");
}

// ---- PLY ------------------------------------------------------------------------------------

namespace {
const char* kAsciiPly =
    "ply\n"
    "format ascii 1.0\n"
    "comment made by hand\n"
    "obj_info some info\n"
    "element material 1\n"
    "property list uchar float coefficients\n"
    "property uchar kind\n"
    "element face 2\n"
    "property uchar flags\n"
    "property list uchar int vertex_index\n"
    "property uchar red\n"
    "element vertex 5\n"
    "property float confidence\n"
    "property float z\n"
    "property float y\n"
    "property double x\n"
    "property list uchar float extra\n"
    "end_header\n"
    "3 0.5 0.25 1 7\n"
    "1 4 0 1 2 3 255\n"
    "0 3 1 4 2 128 \n"
    "0.9 0 0 0 0\n"
    "0.8 0 0 1.0 2 5 6\n"
    "0.7 0 1 1 0\n"
    "0.6 0 1 0 1 3.5\n"
    "0.5 2 0.5 0.5 0\n";
}

TEST_CASE("PLY ascii: extra elements and properties, any property order, polygons") {
  wm::Document doc = read_text(kAsciiPly, "a.ply");
  CHECK(doc.format == wm::Format::ply);
  CHECK(doc.mesh.positions == std::vector<double>{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5, 0.5, 2});
  CHECK(doc.mesh.faces == std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3, 1, 4, 2});
  CHECK(wm::write_document(doc, doc.mesh.positions).bytes == to_bytes(kAsciiPly));
  std::vector<double> p = doc.mesh.positions;
  p[3] = 0.1;        // x of vertex 1 (declared last)
  p[3 * 4 + 2] = 3;  // z of vertex 4 (declared first)
  p[3 * 4 + 1] = -1.0 / 3;
  wm::Output out = wm::write_document(doc, p);
  std::vector<std::string> a = lines_of(to_bytes(kAsciiPly)), b = lines_of(out.bytes);
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    if (i != 22 && i != 25) CHECK(a[i] == b[i]);
  CHECK(b[22] == "0.8 0 0 0.1 2 5 6");
  CHECK(b[25] == "0.5 3 -0.3333333333333333 0.5 0");
  wm::Document again = wm::read_document(out.bytes, "a.ply");
  CHECK(bit_equal(again.mesh.positions, p));
  CHECK(again.mesh.faces == doc.mesh.faces);
}

TEST_CASE("PLY ascii: integer coordinates are written rounded, out of range is an OutputError") {
  const std::string t =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty short x\nproperty short y\nproperty uchar z\n"
      "element face 1\nproperty list uchar uint vertex_indices\nend_header\n0 0 0\n10 0 0\n0 10 5\n3 0 1 2\n";
  wm::Document doc = read_text(t, "i.ply");
  std::vector<double> p = doc.mesh.positions;
  p[0] = 2.6;
  p[8] = 200.4;
  wm::Document again = wm::read_document(wm::write_document(doc, p).bytes, "i.ply");
  CHECK(again.mesh.positions == std::vector<double>{3, 0, 0, 10, 0, 0, 0, 10, 200});
  p[8] = 256;
  CHECK_THROWS_AS(wm::write_document(doc, p), wm::OutputError);
  p[8] = -0.7;
  CHECK_THROWS_AS(wm::write_document(doc, p), wm::OutputError);
}

namespace {
// A binary PLY with the coordinates of mixed types and other properties around them, an extra
// element with lists before the vertices, faces with extra properties.
Bytes binary_ply(bool big, bool vertex_list) {
  Bin b;
  b.big = big;
  b.text(std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
         " 1.0\ncomment binary test\n"
         "element edge 2\nproperty int vertex1\nproperty list ushort int crease\n"
         "element vertex 4\nproperty float confidence\nproperty float x\nproperty double y\n" +
         (vertex_list ? "property list uchar short junk\n" : "") +
         "property float z\nproperty uchar red\n"
         "element face 2\nproperty list uchar int vertex_indices\nproperty ushort flags\nend_header\n");
  b.put(std::int32_t(0)), b.put(std::uint16_t(1)), b.put(std::int32_t(5));
  b.put(std::int32_t(1)), b.put(std::uint16_t(0));
  const double xyz[4][3] = {{0, 0, 0}, {1.5, 0, 0}, {1, 1.25, 0}, {0, 1, 0.0625}};
  for (int v = 0; v < 4; ++v) {
    b.put(0.5f * float(v));
    b.put(float(xyz[v][0]));
    b.put(double(xyz[v][1]));
    if (vertex_list) {
      b.put(std::uint8_t(v));
      for (int k = 0; k < v; ++k) b.put(std::int16_t(-k));
    }
    b.put(float(xyz[v][2]));
    b.put(std::uint8_t(200 + v));
  }
  b.put(std::uint8_t(4)), b.put(std::int32_t(0)), b.put(std::int32_t(1)), b.put(std::int32_t(2)),
      b.put(std::int32_t(3)), b.put(std::uint16_t(0xBEEF));
  b.put(std::uint8_t(3)), b.put(std::int32_t(1)), b.put(std::int32_t(3)), b.put(std::int32_t(2)),
      b.put(std::uint16_t(0xCAFE));
  return b.b;
}
}  // namespace

TEST_CASE("PLY binary: little and big endian, mixed types, lists anywhere, write-back patches only x y z") {
  for (bool big : {false, true})
    for (bool vertex_list : {false, true}) {
      CAPTURE(big);
      CAPTURE(vertex_list);
      const Bytes src = binary_ply(big, vertex_list);
      wm::Document doc = wm::read_document(src, "b.ply");
      CHECK(doc.mesh.positions == std::vector<double>{0, 0, 0, 1.5, 0, 0, 1, 1.25, 0, 0, 1, 0.0625});
      CHECK(doc.mesh.faces == std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3, 1, 3, 2});
      CHECK(wm::write_document(doc, doc.mesh.positions).bytes == src);
      std::vector<double> p = perturbed(doc.mesh.positions, 7, 1.0);
      p[4] = doc.mesh.positions[4];  // y of vertex 1 unchanged: its bytes must stay
      const Bytes out = wm::write_document(doc, p).bytes;
      REQUIRE(out.size() == src.size());
      std::size_t differing = 0;
      for (std::size_t i = 0; i < src.size(); ++i) differing += out[i] != src[i];
      // 4 vertices × (4-byte x + 8-byte y + 4-byte z) bytes at most change, the unchanged y none.
      CHECK(differing <= 4 * 16 - 8);
      CHECK(differing >= 20);
      wm::Document again = wm::read_document(out, "b.ply");
      for (std::size_t v = 0; v < 4; ++v) {
        CHECK(again.mesh.positions[3 * v] == double(float(p[3 * v])));  // float x: nearest float
        CHECK(again.mesh.positions[3 * v + 1] == p[3 * v + 1]);         // double y: exact
        CHECK(again.mesh.positions[3 * v + 2] == double(float(p[3 * v + 2])));
      }
      CHECK(again.mesh.faces == doc.mesh.faces);
      // Everything before the vertex element (header, edges) is untouched.
      const std::size_t header = to_string(src).find("end_header\n") + 11;
      CHECK(std::equal(src.begin(), src.begin() + long(header + 16 + 4), out.begin()));
    }
}

TEST_CASE("PLY binary: integer coordinates and float range on write") {
  Bin b;
  b.text(
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty int16 x\nproperty uint8 y\n"
      "property float z\nelement face 1\nproperty list uint8 uint16 vertex_indices\nend_header\n");
  for (int v = 0; v < 3; ++v) b.put(std::int16_t(-100 * v)), b.put(std::uint8_t(v)), b.put(float(v));
  b.put(std::uint8_t(3)), b.put(std::uint16_t(0)), b.put(std::uint16_t(1)), b.put(std::uint16_t(2));
  wm::Document doc = wm::read_document(b.b, "i.ply");
  CHECK(doc.mesh.positions == std::vector<double>{0, 0, 0, -100, 1, 1, -200, 2, 2});
  std::vector<double> p = doc.mesh.positions;
  p[0] = -1.5;  // rounds half away from zero
  p[4] = 254.6;
  CHECK(wm::read_document(wm::write_document(doc, p).bytes, "i.ply").mesh.positions ==
        std::vector<double>{-2, 0, 0, -100, 255, 1, -200, 2, 2});
  p[4] = 255.5;
  CHECK_THROWS_AS(wm::write_document(doc, p), wm::OutputError);
  p[4] = 1;
  p[3] = -40000;
  CHECK_THROWS_AS(wm::write_document(doc, p), wm::OutputError);
  p[3] = -100;
  p[2] = 1e39;
  CHECK_THROWS_AS(wm::write_document(doc, p), wm::OutputError);
}

TEST_CASE("PLY: triangle strips, -1 restarts, alternating orientation, joining triangles dropped") {
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 9\nproperty float x\nproperty float y\nproperty float z\n"
      "element tristrips 1\nproperty list int int vertex_indices\nend_header\n";
  std::string verts;
  for (int v = 0; v < 9; ++v)
    verts += std::to_string(v) + " " + std::to_string(v * v) + " " + std::to_string(v % 2) + "\n";
  wm::Document doc = read_text(head + verts + "12 0 1 2 3 4 -1 5 6 7 7 8 8\n", "s.ply");
  // 0 1 2 3 4: (0,1,2) (2,1,3) (2,3,4); 5 6 7 7 8 8: (5,6,7) then (7,6,7) (7,7,8) (8,7,8) dropped.
  CHECK(doc.mesh.faces == std::vector<std::uint32_t>{0, 1, 2, 2, 1, 3, 2, 3, 4, 5, 6, 7});
  // The same in binary big endian.
  Bin b;
  b.big = true;
  b.text(
      "ply\nformat binary_big_endian 1.0\nelement vertex 9\nproperty float x\nproperty float y\n"
      "property float z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n");
  for (int v = 0; v < 9; ++v) b.put(float(v)), b.put(float(v * v)), b.put(float(v % 2));
  b.put(std::int32_t(12));
  for (int i : {0, 1, 2, 3, 4, -1, 5, 6, 7, 7, 8, 8}) b.put(std::int32_t(i));
  wm::Document bd = wm::read_document(b.b, "s.ply");
  CHECK(bd.mesh.faces == doc.mesh.faces);
  CHECK(bd.mesh.positions == doc.mesh.positions);
  CHECK_INPUT_ERROR(to_bytes(head + verts + "4 0 1 2 -2\n"), "s.ply", "line 19", "out of range");
}

TEST_CASE("PLY: bad input names the line, element item or byte") {
  const std::string ascii_head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const std::string verts = "0 0 0\n1 0 0\n0 1 0\n";
  CHECK_INPUT_ERROR(to_bytes(ascii_head + verts + "3 0 1 3\n"), "p.ply", "line 13", "out of range");
  CHECK_INPUT_ERROR(to_bytes(ascii_head + verts + "3 0 1 1\n"), "p.ply", "line 13", "degenerate");
  CHECK_INPUT_ERROR(to_bytes(ascii_head + verts + "2 0 1\n"), "p.ply", "line 13", "fewer than 3");
  CHECK_INPUT_ERROR(to_bytes(ascii_head + verts + "3 0 1 2 9\n"), "p.ply", "line 13", "more values");
  CHECK_INPUT_ERROR(to_bytes(ascii_head + verts + "3 0 1\n"), "p.ply", "line 13", "file ends in face 0");
  CHECK_INPUT_ERROR(to_bytes(ascii_head + "0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n"), "p.ply", "line 11", "not a number");
  CHECK_INPUT_ERROR(to_bytes(ascii_head + "0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n"), "p.ply", "line 11", "infinite");
  CHECK_INPUT_ERROR(to_bytes(ascii_head + "0 0 0\n1 0 0\n0 1 nan\n3 0 1 2\n"), "p.ply", "line 12", "NaN");
  CHECK_INPUT_ERROR(to_bytes("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"), "p.ply", "line 4",
                    "no end_header");
  CHECK_INPUT_ERROR(to_bytes("ply\nformat utf8 1.0\nend_header\n"), "p.ply", "line 2", "unknown PLY format");
  CHECK_INPUT_ERROR(to_bytes("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n"), "p.ply",
                    "line 4", "unknown type");
  CHECK_INPUT_ERROR(to_bytes("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                             "end_header\n0 0\n"),
                    "p.ply", "line 3", "no z");
  CHECK_INPUT_ERROR(to_bytes("ply\nformat ascii 1.0\nelement point 1\nproperty float x\nend_header\n0\n"), "p.ply",
                    "line 1", "no vertex element");

  // Binary: truncated data, out-of-range index, NaN; the place is the element item.
  Bytes good = binary_ply(false, false);
  const std::size_t header = to_string(good).find("end_header\n") + 11;
  const std::size_t vertex_start = header + 16, vertex_size = 21, face_start = vertex_start + 4 * vertex_size;
  {
    Bytes t(good.begin(), good.begin() + long(vertex_start + 2 * vertex_size + 5));
    CHECK_INPUT_ERROR(t, "p.ply", "vertex 2", "truncated");
  }
  {
    Bytes t(good.begin(), good.begin() + long(face_start + 19 + 6));
    CHECK_INPUT_ERROR(t, "p.ply", "face 1", "file ends inside element 'face'");
  }
  {
    Bytes t(good.begin(), good.begin() + long(header + 3));
    CHECK_INPUT_ERROR(t, "p.ply", "edge 0", "truncated");
  }
  {
    Bytes t = good;
    t[face_start + 19 + 1 + 4] = 4;  // second face's second index 3 -> 4
    CHECK_INPUT_ERROR(t, "p.ply", "face 1", "out of range");
    t[face_start + 19 + 1 + 4] = 1;  // 1 3 2 -> 1 1 2
    CHECK_INPUT_ERROR(t, "p.ply", "face 1", "degenerate");
    t[face_start + 19] = 2;
    CHECK_INPUT_ERROR(t, "p.ply", "face 1", "fewer than 3");
  }
  {
    Bytes t = good;
    const float nan = std::nanf("");
    std::memcpy(&t[vertex_start + 2 * vertex_size + 4], &nan, 4);  // x of vertex 2 (little-endian host)
    CHECK_INPUT_ERROR(t, "p.ply", "vertex 2", "NaN");
  }
  // A 200-byte file that claims 4 billion vertices fails at once, before any allocation.
  for (const char* fmt : {"binary_little_endian", "ascii"}) {
    std::string s = std::string("ply\nformat ") + fmt +
                    " 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\n"
                    "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
    s.resize(200, '\0');
    wm::InputError e = read_error(to_bytes(s), "huge.ply");
    CHECK(e.message().find("4000000000") != std::string::npos);
  }
  {
    std::string s =
        "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
        "property float z\nelement face 4000000000\nproperty list uchar int vertex_indices\nend_header\n";
    const std::size_t left = 200 - s.size();  // each face takes at least its 1-byte count
    s.resize(200, '\0');
    CHECK_INPUT_ERROR(to_bytes(s), "huge.ply", "face " + std::to_string(left), "truncated");
  }
  {
    Bin b;
    b.text(
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n");
    for (int i = 0; i < 9; ++i) b.put(float(i));
    b.put(std::uint32_t(4000000000u));  // a list of 4 billion indices in a tiny file
    CHECK_INPUT_ERROR(b.b, "huge.ply", "face 0", "file ends inside element 'face'");
  }
}

// ---- STL ------------------------------------------------------------------------------------

TEST_CASE("STL ascii: corners welded by exact position into a closed mesh, write-back patches corners") {
  const wm::Mesh ico = wmtest::icosahedron();
  const std::string text = ascii_stl(ico, "ico sahedron");
  wm::Document doc = read_text(text, "i.stl");
  CHECK(doc.format == wm::Format::stl);
  CHECK(doc.mesh.num_vertices() == 12);
  CHECK(doc.welded_of_source.size() == 60);
  check_same_corners(doc.mesh, ico);
  CHECK(closed_manifold(doc.mesh));
  CHECK(doc.mesh.faces[0] == 0);  // numbered in order of first appearance
  CHECK(doc.mesh.faces[1] == 1);
  CHECK(wm::write_document(doc, doc.mesh.positions).bytes == to_bytes(text));
  const std::vector<double> p = perturbed(doc.mesh.positions, 3, 1.0);
  const Bytes out = wm::write_document(doc, p).bytes;
  wm::Document again = wm::read_document(out, "i.stl");
  CHECK(bit_equal(again.mesh.positions, p));  // same welding order, so same numbering
  CHECK(again.mesh.faces == doc.mesh.faces);
  std::vector<std::string> a = lines_of(to_bytes(text)), b = lines_of(out);
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].find("vertex") == std::string::npos) CHECK(a[i] == b[i]);  // normals, names, keywords
}

TEST_CASE("STL ascii: -0.0 welds with 0.0, polygons, case, several solids") {
  const std::string t =
      "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\n"
      "endfacet\nendsolid a\nSOLID b\nFACET NORMAL 0 0 -1\nOUTER LOOP\nVERTEX -0 -0.0 0\nVERTEX 0 1 0\n"
      "VERTEX 1 1 -0\nENDLOOP\nENDFACET\nENDSOLID b\n";
  wm::Document doc = read_text(t, "z.stl");
  CHECK(doc.mesh.num_vertices() == 4);
  CHECK(doc.mesh.faces == std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3, 0, 3, 2});
  CHECK(doc.welded_of_source == std::vector<std::uint32_t>{0, 1, 2, 3, 0, 3, 2});
  CHECK(wm::write_document(doc, doc.mesh.positions).bytes == to_bytes(t));
}

TEST_CASE("STL binary: header, normals and attribute bytes kept, float32 rounding, 'solid' headers") {
  const wm::Mesh ico = float_icosahedron();
  for (const char* header : {"binary by a test", "solid but really binary"}) {
    CAPTURE(header);
    const Bytes src = binary_stl(ico, header);
    wm::Document doc = wm::read_document(src, "b.stl");
    CHECK(doc.format == wm::Format::stl);
    CHECK(doc.mesh.num_vertices() == 12);
    check_same_corners(doc.mesh, ico);
    CHECK(closed_manifold(doc.mesh));
    CHECK(wm::write_document(doc, doc.mesh.positions).bytes == src);
    const std::vector<double> p = perturbed(doc.mesh.positions, 5, 1.0);
    const Bytes out = wm::write_document(doc, p).bytes;
    REQUIRE(out.size() == src.size());
    CHECK(std::equal(src.begin(), src.begin() + 84, out.begin()));
    for (std::size_t f = 0; f < 20; ++f) {
      const std::size_t at = 84 + 50 * f;
      CHECK(std::equal(src.begin() + long(at), src.begin() + long(at + 12), out.begin() + long(at)));  // normal
      CHECK(std::equal(src.begin() + long(at + 48), src.begin() + long(at + 50), out.begin() + long(at + 48)));
    }
    wm::Document again = wm::read_document(out, "b.stl");
    CHECK(again.mesh.positions == as_float(p));
    CHECK(again.mesh.faces == doc.mesh.faces);
  }
}

TEST_CASE("STL: bad input names the facet, byte or line") {
  const wm::Mesh ico = float_icosahedron();
  const Bytes good = binary_stl(ico, "x");
  CHECK_INPUT_ERROR(Bytes(good.begin(), good.begin() + 84 + 50 * 7 + 20), "t.stl", "facet 7", "truncated");
  CHECK_INPUT_ERROR(Bytes(good.begin(), good.begin() + 84), "t.stl", "facet 0", "truncated");
  {
    // Too short to be recognised by content; the reader itself names the byte.
    wm::Document d;
    d.name = "t.stl";
    d.bytes.assign(good.begin(), good.begin() + 83);
    try {
      wm::io::read_stl(d);
      FAIL("no error");
    } catch (const wm::InputError& e) {
      CHECK(e.place() == "byte 83");
      CHECK(e.message().find("84-byte header") != std::string::npos);
    }
  }
  {
    Bytes t = good;
    t[80] = 0xff, t[81] = 0xff, t[82] = 0xff, t[83] = 0xff;  // 4 billion facets in 1 kB
    CHECK_INPUT_ERROR(t, "t.stl", "facet 20", "4294967295 facets");
  }
  {
    Bytes t = good;
    const float inf = INFINITY;
    std::memcpy(&t[84 + 50 * 3 + 12 + 12 * 2 + 4], &inf, 4);
    CHECK_INPUT_ERROR(t, "t.stl", "facet 3", "infinite");
  }
  {
    Bytes t = good;
    std::memcpy(&t[84 + 50 * 4 + 24], &t[84 + 50 * 4 + 12], 12);  // corner 1 = corner 0
    CHECK_INPUT_ERROR(t, "t.stl", "facet 4", "degenerate");
  }
  const std::string f = "solid s\nfacet normal 0 0 1\nouter loop\n";
  CHECK_INPUT_ERROR(to_bytes(f + "vertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n"), "t.stl", "line 2",
                    "at least 3");
  CHECK_INPUT_ERROR(to_bytes(f + "vertex 0 0 0\nvertex 1 0 0\nvertex 0 0 0\nendloop\nendfacet\nendsolid\n"), "t.stl",
                    "line 2", "degenerate");
  CHECK_INPUT_ERROR(to_bytes(f + "vertex 0 0 0\nvertex 1 nan 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid\n"), "t.stl",
                    "line 5", "NaN");
  CHECK_INPUT_ERROR(to_bytes(f + "vertex 0 0 0\nvertex 1 O 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid\n"), "t.stl",
                    "line 5", "not a number");
  CHECK_INPUT_ERROR(to_bytes(f + "vertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nfoo\n"), "t.stl",
                    "line 9", "expected 'facet'");
  CHECK_INPUT_ERROR(to_bytes(f + "vertex 0 0 0\nvertex 1 0 0\n"), "t.stl", "line 5", "file ends inside a facet");
}

TEST_CASE("STL binary: bytes after the last facet are reported and kept") {
  Bytes src = binary_stl(float_icosahedron(), "trailing");
  src.insert(src.end(), {0, 1, 2, 3, 4, 5, 6});
  wm::Document doc = wm::read_document(src, "t.stl");
  REQUIRE(doc.warnings.size() == 1);
  CHECK(doc.warnings[0].find("7 bytes") != std::string::npos);
  CHECK(wm::write_document(doc, doc.mesh.positions).bytes == src);
}

// ---- bare meshes ---------------------------------------------------------------------------------

TEST_CASE("write_mesh then read gives the same mesh in every format") {
  wm::Mesh torus = wmtest::torus(12, 8);
  torus.positions.insert(torus.positions.end(), {0.1, 0.2, 1.0 / 3.0});  // unreferenced vertex
  for (wm::Format f : {wm::Format::obj, wm::Format::off, wm::Format::ply}) {
    CAPTURE(wm::format_name(f));
    wm::Output out = wm::write_mesh(torus, f);
    wm::Document doc = wm::read_document(out.bytes, "plain");
    CHECK(doc.format == f);
    CHECK(bit_equal(doc.mesh.positions, torus.positions));
    CHECK(doc.mesh.faces == torus.faces);
    // And the written document round-trips byte for byte.
    CHECK(wm::write_document(doc, doc.mesh.positions).bytes == out.bytes);
  }
  const std::string ply = to_string(wm::write_mesh(torus, wm::Format::ply).bytes);
  CHECK(ply.find("format binary_little_endian 1.0\n") != std::string::npos);
  CHECK(ply.find("property double x\n") != std::string::npos);
  CHECK(ply.find("property list uchar uint vertex_indices\n") != std::string::npos);

  // STL: float32 corners, welded on reading; unreferenced vertices cannot be stored.
  wm::Mesh t2 = wmtest::torus(12, 8);
  wm::Output out = wm::write_mesh(t2, wm::Format::stl);
  CHECK(out.bytes.size() == 84 + 50 * t2.num_faces());
  CHECK(std::string(out.bytes.begin(), out.bytes.begin() + 5) != "solid");
  wm::Document doc = wm::read_document(out.bytes, "plain.stl");
  CHECK(doc.mesh.num_vertices() == t2.num_vertices());
  wm::Mesh t2f = t2;
  t2f.positions = as_float(t2.positions);
  check_same_corners(doc.mesh, t2f);
  CHECK(closed_manifold(doc.mesh));
  // The stored normal is the unit normal of the facet.
  float n[3];
  std::memcpy(n, &out.bytes[84], 12);
  CHECK(std::fabs(n[0] * n[0] + n[1] * n[1] + n[2] * n[2] - 1.0f) < 1e-6f);
}

TEST_CASE("writers refuse non-finite positions") {
  wm::Document doc = read_text(kObj, "t.obj");
  std::vector<double> p = doc.mesh.positions;
  p[4] = std::nan("");
  CHECK_THROWS_AS(wm::write_document(doc, p), wm::OutputError);
  wm::Mesh m = wmtest::icosahedron();
  m.positions[0] = INFINITY;
  for (wm::Format f : {wm::Format::obj, wm::Format::off, wm::Format::ply, wm::Format::stl})
    CHECK_THROWS_AS(wm::write_mesh(m, f), wm::OutputError);
}

// ---- the whole read path, by content ------------------------------------------------------------

TEST_CASE("read_document_file reads each format by content, whatever the extension") {
  const std::string dir = wmtest::temp_dir();
  const wm::Mesh ico = float_icosahedron();
  struct Case {
    std::string file;
    Bytes bytes;
    wm::Format format;
  };
  const std::vector<Case> cases = {
      {"a.obj", wm::write_mesh(ico, wm::Format::obj).bytes, wm::Format::obj},
      {"a.ply", wm::write_mesh(ico, wm::Format::ply).bytes, wm::Format::ply},
      {"a.off", wm::write_mesh(ico, wm::Format::off).bytes, wm::Format::off},
      {"a.stl", wm::write_mesh(ico, wm::Format::stl).bytes, wm::Format::stl},
      {"ascii.stl", to_bytes(ascii_stl(ico, "x")), wm::Format::stl},
      {"ascii_ply.dat", to_bytes(kAsciiPly), wm::Format::ply},
      {"obj_named.stl", to_bytes(kObj), wm::Format::obj},
  };
  for (const Case& c : cases) {
    CAPTURE(c.file);
    wmtest::write_bytes(dir + "/" + c.file, c.bytes);
    wm::Document doc = wm::read_document_file(dir + "/" + c.file);
    CHECK(doc.format == c.format);
    CHECK(doc.name == dir + "/" + c.file);
    CHECK(doc.bytes == c.bytes);
    if (c.file.rfind("a.", 0) == 0 || c.file == "ascii.stl") {
      CHECK(doc.mesh.num_vertices() == 12);
      check_same_corners(doc.mesh, ico);
    }
  }
  // A truncated binary STL is recognised as STL and the error names the facet.
  Bytes trunc = wm::write_mesh(ico, wm::Format::stl).bytes;
  trunc.resize(84 + 50 * 5 + 10);
  wmtest::write_bytes(dir + "/t.stl", trunc);
  try {
    wm::read_document_file(dir + "/t.stl");
    FAIL("no error");
  } catch (const wm::InputError& e) {
    CHECK(e.file() == dir + "/t.stl");
    CHECK(e.place() == "facet 5");
  }
  std::system(("rm -rf '" + dir + "'").c_str());
}

TEST_CASE("empty and header-only files are refused") {
  CHECK_INPUT_ERROR(Bytes{}, "e.obj", "", "empty file");
  CHECK_INPUT_ERROR(to_bytes("OFF\n"), "e.off", "line 1", "file ends before the vertex and face counts");
  CHECK_INPUT_ERROR(to_bytes("ply\nformat ascii 1.0\nend_header\n"), "e.ply", "line 1", "no vertex element");
  CHECK_INPUT_ERROR(to_bytes("solid x\nfacet normal 0 0 1\n"), "e.stl", "line 2", "file ends where 'outer'");
}

TEST_CASE("detection: a truncated binary STL is STL, other binary data stays unrecognised") {
  Bytes b(1000, 0x01);
  wmtest::Rng rng(9);
  for (std::size_t i = 84; i < b.size(); ++i) b[i] = std::uint8_t(rng.next());
  b[80] = 3, b[81] = b[82] = b[83] = 0;  // 3 facets = 234 bytes, 766 left over: not an STL
  CHECK(wm::detect_format(b.data(), b.size()) == wm::Format::unknown);
  b[80] = 100;  // 100 facets = 5084 bytes: a truncated STL
  CHECK(wm::detect_format(b.data(), b.size()) == wm::Format::stl);
  b[80] = 18;  // 18 facets = 984 bytes and 16 bytes of padding
  CHECK(wm::detect_format(b.data(), b.size()) == wm::Format::stl);
}

// ---- robustness ---------------------------------------------------------------------------------

TEST_CASE("mutated and truncated files give InputError or a valid mesh, never a crash") {
  const wm::Mesh ico = float_icosahedron();
  const std::vector<Bytes> seeds = {to_bytes(kObj),
                                    to_bytes(kAsciiPly),
                                    binary_ply(false, true),
                                    binary_ply(true, false),
                                    wm::write_mesh(ico, wm::Format::off).bytes,
                                    wm::write_mesh(ico, wm::Format::stl).bytes,
                                    to_bytes(ascii_stl(ico, "f")),
                                    wm::write_mesh(ico, wm::Format::ply).bytes};
  wmtest::Rng rng(42);
  int ok = 0, rejected = 0;
  for (const Bytes& seed : seeds)
    for (int trial = 0; trial < 300; ++trial) {
      Bytes b = seed;
      const int edits = 1 + int(rng.next() % 4);
      for (int e = 0; e < edits; ++e) {
        const std::size_t at = rng.next() % b.size();
        switch (rng.next() % 4) {
          case 0: b[at] = std::uint8_t(rng.next()); break;
          case 1: b[at] = "0123456789 -.e\n/#"[rng.next() % 17]; break;
          case 2: b.resize(std::max<std::size_t>(1, at)); break;
          default: b.insert(b.begin() + long(at), std::uint8_t(rng.next())); break;
        }
      }
      try {
        wm::Document d = wm::read_document(b, "fuzz");
        wm::validate_mesh(d.mesh, "fuzz");
        CHECK(d.welded_of_source.size() >= d.mesh.num_vertices());
        CHECK(wm::write_document(d, d.mesh.positions).bytes == b);
        ++ok;
      } catch (const wm::InputError& e) {
        CHECK(e.file() == "fuzz");
        ++rejected;
      }
    }
  MESSAGE("fuzz: " << ok << " read, " << rejected << " rejected");
  CHECK(rejected > 0);
}

// ---- real files -------------------------------------------------------------------------------

TEST_CASE("shared data: read, write back byte-identical, and patch positions") {
  REQUIRE_MESSAGE(wmtest::have_shared_data(), "shared data missing: " << wmtest::shared_data());
  const std::string d = wmtest::shared_data();
  struct Case {
    const char* path;
    std::size_t vertices, faces;  // faces = 0: only check that there are some
    bool float_storage;
  };
  const Case cases[] = {
      {"draco-testdata-meshes/cube_subd.obj", 1538, 3072, false},
      {"neuralsubdiv-elephant/subd2/001.obj", 4706, 9408, false},
      {"common-3d-test-models/fandisk.obj", 6475, 12946, false},
      {"common-3d-test-models/spot.obj", 2930, 5856, false},
      {"common-3d-test-models/stanford-bunny.obj", 35947, 69451, false},
      {"draco-testdata-meshes/bun_zipper.ply", 35947, 69451, false},
      {"common-3d-test-models/igea.ply", 134345, 0, true},
  };
  for (const Case& c : cases) {
    CAPTURE(c.path);
    const std::string path = d + "/" + c.path;
    wm::Document doc = wm::read_document_file(path);
    CHECK(doc.mesh.num_vertices() == c.vertices);
    if (c.faces) CHECK(doc.mesh.num_faces() == c.faces);
    CHECK(doc.mesh.num_faces() > 0);
    CHECK(doc.warnings.empty());
    CHECK(wm::write_document(doc, doc.mesh.positions).bytes == doc.bytes);
    const std::vector<double> p = perturbed(doc.mesh.positions, 11, wm::bbox_diagonal(doc.mesh));
    const Bytes out = wm::write_document(doc, p).bytes;
    wm::Document again = wm::read_document(out, c.path);
    CHECK(again.mesh.faces == doc.mesh.faces);
    if (c.float_storage) CHECK(again.mesh.positions == as_float(p));
    else CHECK(bit_equal(again.mesh.positions, p));
    if (!c.float_storage) {
      // Text: every line but the vertex lines is unchanged, and so is the line count.
      std::vector<std::string> a = lines_of(doc.bytes), b = lines_of(out);
      REQUIRE(a.size() == b.size());
      std::size_t changed = 0;
      for (std::size_t i = 0; i < a.size(); ++i)
        if (a[i] != b[i]) {
          ++changed;
          if (doc.format == wm::Format::obj) CHECK(a[i].rfind("v ", 0) == 0);
        }
      CHECK(changed == c.vertices);
      if (doc.format == wm::Format::ply) {  // bun_zipper: confidence and intensity tokens kept
        const std::size_t first = 12;
        CHECK(b[first].substr(b[first].size() - 13) == a[first].substr(a[first].size() - 13));
      }
    } else {
      std::size_t differing = 0;
      for (std::size_t i = 0; i < out.size(); ++i) differing += out[i] != doc.bytes[i];
      CHECK(differing <= 12 * c.vertices);
    }
  }
  // igea's triangle strips give a mesh that uses every vertex.
  wm::Document igea = wm::read_document_file(d + "/common-3d-test-models/igea.ply");
  std::vector<char> used(igea.mesh.num_vertices(), 0);
  for (std::uint32_t v : igea.mesh.faces) used[v] = 1;
  CHECK(std::count(used.begin(), used.end(), 1) == long(igea.mesh.num_vertices()));
  MESSAGE("igea.ply: " << igea.mesh.num_faces() << " triangles from its strips");
}

// ---- a large file -----------------------------------------------------------------------
// (Throughput is measured by bench/wm-bench, never asserted in a test.)

TEST_CASE("large: a 1M-face binary PLY reads and writes back exactly") {
  const wm::Mesh big = wmtest::grid_patch(708);  // 1,002,528 triangles
  REQUIRE(big.num_faces() > 1000000);
  const Bytes file = wm::write_mesh(big, wm::Format::ply).bytes;
  const std::vector<double> p = perturbed(big.positions, 1, 1.0);
  wm::Document doc = wm::read_document(file, "big.ply");
  wm::Output out = wm::write_document(doc, p);
  CHECK(doc.mesh.faces == big.faces);
  CHECK(out.bytes.size() == file.size());
  CHECK(wm::read_document(out.bytes, "big2.ply").mesh.positions == p);
}

// ---- hardening regressions (issue 17: parsers; issue 11: detection; issue 15: one grammar) ----

TEST_CASE("OBJ: the most negative index is refused, not negated (UBSan: -LLONG_MIN)") {
  const std::string head = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  CHECK_INPUT_ERROR(to_bytes(head + "f -9223372036854775808 1 2\n"), "m.obj", "line 4",
                    "refers before the first vertex");
  CHECK_INPUT_ERROR(to_bytes(head + "f -9223372036854775807 1 2\n"), "m.obj", "line 4",
                    "refers before the first vertex");
  // One past the range of long long is not a number at all (from_chars reports the overflow).
  CHECK_INPUT_ERROR(to_bytes(head + "f -9223372036854775809 1 2\n"), "m.obj", "line 4", "is not a face vertex");
  CHECK_INPUT_ERROR(to_bytes(head + "f 99999999999999999999 1 2\n"), "m.obj", "line 4", "is not a face vertex");
  CHECK_INPUT_ERROR(to_bytes(head + "f 4294967296 1 2\n"), "m.obj", "line 4", "is too large");
  CHECK(read_text(head + "f -3 -2 -1\n", "m.obj").mesh.faces == std::vector<std::uint32_t>{0, 1, 2});
}

TEST_CASE("detection: images, archives and other binary files are not mesh files") {
  // PNG shares five of its eight magic bytes with .wmc; before the fix it was "a damaged .wmc".
  const std::vector<std::pair<Bytes, std::string>> foreign = {
      {{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R'}, "a PNG image"},
      {{0xff, 0xd8, 0xff, 0xe0, 0, 16, 'J', 'F', 'I', 'F', 0}, "a JPEG image"},
      {{'P', 'K', 3, 4, 20, 0, 0, 0, 8, 0}, "a ZIP archive"},
      {{0x1f, 0x8b, 8, 0, 0, 0, 0, 0}, "a gzip file"},
      {{'%', 'P', 'D', 'F', '-', '1', '.', '7', '\n'}, "a PDF document"},
  };
  for (const auto& item : foreign) {  // not a structured binding: clang cannot capture one
    const Bytes& head = item.first;
    const std::string& what = item.second;
    // Padded to look like a truncated binary STL too (control bytes after 84 bytes).
    for (std::size_t size : {head.size(), std::size_t(300), std::size_t(5000)}) {
      Bytes b = head;
      wmtest::Rng rng(size);
      while (b.size() < size) b.push_back(std::uint8_t(rng.next()));
      CAPTURE(what);
      CAPTURE(size);
      CHECK(wm::detect_format(b.data(), b.size()) == wm::Format::unknown);
      for (const char* name : {"x.png", "x.wmc", "x.stl", "x.obj"})
        CHECK_INPUT_ERROR(b, name, "byte 0", "not a mesh file: " + what);
    }
  }
  // Binary junk without a known signature: not a mesh file either (and not a .wmc stream).
  Bytes junk(64);
  wmtest::Rng rng(3);
  for (auto& c : junk) c = std::uint8_t(rng.next() | 0x80);
  CHECK_INPUT_ERROR(junk, "junk.bin", "", "not a mesh file: unrecognised format");
}

TEST_CASE("detection: a .wmc magic with one or two bytes damaged is still routed to the stream reader") {
  const Bytes magic = {0x89, 'W', 'M', 'C', '\r', '\n', 0x1a, '\n', 1, 0, 0, 0, 0, 0, 0, 0};
  for (std::size_t k = 0; k < 8; ++k) {
    Bytes b = magic;
    b[k] ^= 0x20;
    CHECK(wm::detect_format(b.data(), b.size()) == wm::Format::wmc);
  }
}

TEST_CASE("OBJ: one grammar: a comment ending in a backslash is read and rewritten alike (issue 15)") {
  // The reader ends a comment at its newline; the rewriter used to join the next line to it
  // (as a continuation), lose the `v` statement and fail with an internal error (exit 5).
  const std::string text =
      "# a comment that ends in a backslash \\\n"
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
      "g side # another \\\n"
      "f 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n"
      "bevel off\n57 0\n"  // kept; not statements detection opens an OBJ with: written after the vertices
      "vt 0 \\\n 0\n";     // a real continuation: vt 0 0
  const wm::Document doc = read_text(text, "c.obj");
  REQUIRE(doc.mesh.num_vertices() == 4);
  REQUIRE(doc.mesh.num_faces() == 4);
  // The identity rewrite and a reversal of the vertex order both give the same mesh back.
  wm::Rewrite id = wm::identity_rewrite(doc);
  wm::Rewrite rev;
  rev.offsets = {0};
  for (std::uint32_t v = 4; v-- > 0;) rev.add_vertex({{v, 1.0}}, &doc.mesh.positions[3 * v]);
  for (std::size_t f = 0; f < 4; ++f)
    rev.add_face(3 - doc.mesh.faces[3 * f], 3 - doc.mesh.faces[3 * f + 1], 3 - doc.mesh.faces[3 * f + 2],
                 static_cast<std::uint32_t>(f));
  for (const wm::Rewrite* r : {&id, &rev}) {
    wm::Output out = wm::rewrite_document(doc, *r);
    const wm::Document back = wm::read_document(out.bytes, "c.obj");
    CHECK(back.mesh.num_vertices() == 4);
    CHECK(back.mesh.faces == r->faces);
    CHECK(back.mesh.positions == r->positions);
    // The comments are kept, and a backslash that ends one is followed by a space: no reader
    // can take it for a continuation.
    const std::string o = to_string(out.bytes);
    CHECK(o.find("# a comment that ends in a backslash \\ \n") != std::string::npos);
  }
}

TEST_CASE("OFF and STL: one grammar: the rewrite reads what the reader read (issue 15)") {
  // STL: a solid named with the grammar's own keywords; the rewrite used to count its "facet"
  // and "vertex" words as facets and corners (internal error).
  const std::string stl =
      "solid facet vertex vertex\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 1 0\n"
      " endloop\nendfacet\nendsolid facet vertex vertex\n";
  // OFF: nOFF with its dimension and the counts on lines of their own, colours on vertex and
  // face lines, a comment; the rewrite used to take the dimension line for the counts.
  const std::string off =
      "nOFF\n3\n4 2 0\n0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255 # c\n1 1 0 9 9 9\n"
      "3 0 1 2 1 0 0\n3 1 3 2 0 1 0\n";
  for (const auto& item : {std::pair{stl, "n.stl"}, std::pair{off, "n.off"}}) {
    const std::string& text = item.first;
    const char* name = item.second;
    CAPTURE(name);
    const wm::Document doc = read_text(text, name);
    wm::Output out = wm::rewrite_document(doc, wm::identity_rewrite(doc));
    const wm::Document back = wm::read_document(out.bytes, name);
    CHECK(back.mesh.faces == doc.mesh.faces);
    CHECK(back.mesh.positions == doc.mesh.positions);
  }
  const wm::Document doc = read_text(off, "n.off");
  const std::string o = to_string(wm::rewrite_document(doc, wm::identity_rewrite(doc)).bytes);
  CHECK(o ==
        "nOFF\n3\n4 2 0\n0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n1 1 0 9 9 9\n3 0 1 2 1 0 0\n3 1 3 2 0 1 0\n");
}

TEST_CASE("PLY: one grammar: the rewrite reads the reader's header and values (issue 15)") {
  // An element without properties takes no bytes and no tokens: the reader accepts any count for
  // it, and the rewrite, which parsed the file a second time, refused a count beyond the file's
  // size with an internal error (exit 5). Header lines are kept as the reader split them (a CR
  // before the newline, tabs, comments, obj_info), elements in their order.
  const std::string head =
      "ply\r\nformat ascii 1.0\r\ncomment\tmade by hand\r\nobj_info x\r\nelement vertex 4\r\n"
      "property float x\r\nproperty float y\r\nproperty float z\r\nproperty uchar red\r\n"
      "element nothing 100000000\r\nelement material 1\r\nproperty list uchar short v\r\n"
      "element face 2\r\nproperty list uchar int vertex_indices\r\nend_header\r\n";
  const std::string text = head + "0 0 0 1\n1 0 0 2\n0 1 0 3\n1 1 0 4\n2 -5 7\n3 0 1 2\n3 1 3 2\n";
  const wm::Document doc = read_text(text, "g.ply");
  REQUIRE(doc.mesh.num_faces() == 2);
  const std::string o = to_string(wm::rewrite_document(doc, wm::identity_rewrite(doc)).bytes);
  CHECK(o ==
        "ply\nformat ascii 1.0\ncomment\tmade by hand\nobj_info x\nelement vertex 4\nproperty float x\n"
        "property float y\nproperty float z\nproperty uchar red\nelement nothing 100000000\nelement material 1\n"
        "property list uchar short v\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0 1\n1 0 0 2\n0 1 0 3\n1 1 0 4\n2 -5 7\n3 0 1 2\n3 1 3 2\n");
  // Binary: the same element, with a count beyond 64 bits' worth of the file, and the rewrite
  // reads back as the same mesh.
  const Bytes ply =
      wmtest::read_bytes(wmtest::source_dir() + "/fuzz/regressions/ply/rewrite-element-without-properties.ply");
  const wm::Document bin = wm::read_document(ply, "b.ply");
  REQUIRE(bin.mesh.num_faces() > 0);
  const wm::Document back = wm::read_document(wm::rewrite_document(bin, wm::identity_rewrite(bin)).bytes, "b.ply");
  CHECK(back.mesh.faces == bin.mesh.faces);
  CHECK(back.mesh.positions == bin.mesh.positions);
}

TEST_CASE("counts that promise more than the file holds, and counts beyond 64 bits, are refused") {
  // Each file is a few dozen bytes; a reader that allocated for its count first would ask for
  // gigabytes (the fuzz targets run with a 2 GB limit and would report it).
  const std::string ply_head = "ply\nformat binary_little_endian 1.0\nelement vertex ";
  const std::string ply_props = "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  CHECK_INPUT_ERROR(to_bytes(ply_head + "4294967295" + ply_props + "abcdefghijkl"), "c.ply", "vertex 1",
                    "announces 4294967295 items");
  CHECK_INPUT_ERROR(to_bytes(ply_head + "99999999999999999999" + ply_props), "c.ply", "line 3",
                    "is not an element count");
  CHECK_INPUT_ERROR(to_bytes("OFF\n4000000000 1 0\n0 0 0\n"), "c.off", "line 2", "more than the");
  CHECK_INPUT_ERROR(to_bytes("OFF\n3 4000000000 0\n0 0 0\n1 0 0\n0 1 0\n"), "c.off", "line 2", "more than the");
  CHECK_INPUT_ERROR(to_bytes("OFF\n18446744073709551616 1 0\n"), "c.off", "line 2", "is not a vertex count");
  Bytes stl(84 + 50, 0);
  stl[80] = stl[81] = stl[82] = stl[83] = 0xff;  // 4294967295 facets announced, 1 present
  CHECK_INPUT_ERROR(stl, "c.stl", "facet 1", "truncated binary STL");
}

TEST_CASE("fuzz regressions: every input kept in fuzz/regressions/ is refused or round-trips") {
  // The properties of the reader fuzz targets (fuzz/harness.hpp), on the inputs that broke them.
  std::size_t files = 0;
  for (const char* target : {"obj", "ply", "off", "stl"}) {
    const std::string dir = wmtest::source_dir() + "/fuzz/regressions/" + target;
    if (!wmtest::file_exists(dir)) continue;
    for (const std::string& name : wmtest::list_dir(dir)) {
      CAPTURE(name);
      ++files;
      const Bytes bytes = wmtest::read_bytes(dir + "/" + name);
      wm::Document doc;
      try {
        doc = wm::read_document(bytes, name);
      } catch (const wm::InputError&) {
        continue;  // refused with a message: fine
      }
      std::vector<double> moved = doc.mesh.positions;
      for (double& x : moved) x *= 2;
      for (const wm::Output& out :
           {wm::write_document(doc, moved), wm::rewrite_document(doc, wm::identity_rewrite(doc))}) {
        const wm::Document back = wm::read_document(out.bytes, name);
        CHECK(back.format == doc.format);
        CHECK(back.mesh.faces == doc.mesh.faces);
      }
    }
  }
  CHECK(files >= 2);
}
