// STL reader and writers, ASCII and binary (docs/formats.md "STL").
//
// Source vertices are the facet corners (3 per binary facet; an ASCII loop with more corners is
// a polygon, triangulated as a fan). They are welded by exact position (-0.0 equals 0.0), mesh
// vertices numbered in order of first appearance, so that a closed STL gives a closed mesh
// (docs/design.md §11). Write: the source bytes with only the corner coordinates replaced; facet
// normals, attribute bytes, the header and the solid names stay as in the source.
#include <algorithm>
#include <array>
#include <cctype>
#include <cfloat>
#include <cmath>
#include <cstring>

#include "io/formats.hpp"
#include "io/text.hpp"
#include "io/text_rewrite.hpp"
#include "wm/error.hpp"

namespace wm::io {
namespace {

constexpr std::size_t kHeader = 84, kFacet = 50;

struct StlBinaryLayout : detail::SourceLayout {
  std::size_t facets = 0;  // corner c of facet f: x at 84 + 50 f + 12 + 12 c
};

std::uint32_t load_u32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}
float load_f32(const std::uint8_t* p) {
  std::uint32_t u = load_u32(p);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
void store_u32(std::uint8_t* p, std::uint32_t u) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(u >> (8 * i));
}
void store_f32(std::uint8_t* p, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  store_u32(p, u);
}

// Welds points by exact position into mesh.positions (open addressing on flat arrays).
class Welder {
public:
  explicit Welder(std::vector<double>& positions, std::size_t expected) : pos_(positions) {
    std::size_t cap = 64;
    while (cap < 2 * expected) cap *= 2;
    table_.assign(cap, 0);
  }

  std::uint32_t add(double x, double y, double z) {
    if (2 * (count_ + 1) > table_.size()) grow();
    std::size_t h = hash(x, y, z) & (table_.size() - 1);
    for (;;) {
      std::uint32_t e = table_[h];
      if (e == 0) break;
      const double* q = &pos_[3 * std::size_t(e - 1)];
      if (q[0] == x && q[1] == y && q[2] == z) return e - 1;  // == makes -0.0 equal 0.0
      h = (h + 1) & (table_.size() - 1);
    }
    const std::uint32_t id = static_cast<std::uint32_t>(count_++);
    table_[h] = id + 1;
    pos_.push_back(x);
    pos_.push_back(y);
    pos_.push_back(z);
    return id;
  }

private:
  static std::uint64_t bits(double v) {
    v += 0.0;  // -0.0 becomes +0.0, so that both hash alike
    std::uint64_t u;
    std::memcpy(&u, &v, 8);
    return u;
  }
  static std::size_t hash(double x, double y, double z) {
    std::uint64_t h = bits(x) * 0x9E3779B97F4A7C15ull;
    h ^= bits(y) + 0x7F4A7C159E3779B9ull + (h << 6) + (h >> 2);
    h ^= bits(z) + 0x94D049BB133111EBull + (h << 6) + (h >> 2);
    h ^= h >> 31;
    h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 29;
    return static_cast<std::size_t>(h);
  }
  void grow() {
    std::vector<std::uint32_t> old(table_.size() * 2, 0);
    old.swap(table_);
    for (std::uint32_t e : old) {
      if (e == 0) continue;
      const double* q = &pos_[3 * std::size_t(e - 1)];
      std::size_t h = hash(q[0], q[1], q[2]) & (table_.size() - 1);
      while (table_[h] != 0) h = (h + 1) & (table_.size() - 1);
      table_[h] = e;
    }
  }

  std::vector<double>& pos_;
  std::vector<std::uint32_t> table_;  // mesh vertex + 1; 0 = empty
  std::size_t count_ = 0;
};

void read_binary(Document& doc) {
  const std::vector<std::uint8_t>& d = doc.bytes;
  const std::string& file = doc.name;
  if (d.size() < kHeader)
    throw InputError(file, at_byte(d.size()),
                     "binary STL ends inside its 84-byte header (" + std::to_string(d.size()) + " bytes)");
  const std::uint64_t n = load_u32(&d[80]);
  const std::uint64_t need = kHeader + kFacet * n;
  if (need > d.size())
    throw InputError(file, at_item("facet", (d.size() - kHeader) / kFacet),
                     "truncated binary STL: the header announces " + std::to_string(n) + " facets (" +
                         std::to_string(need) + " bytes), the file has " + std::to_string(d.size()) + " bytes");
  if (need < d.size())
    doc.warnings.push_back(file + ": " + std::to_string(d.size() - need) +
                           " bytes after the last facet of the binary STL ignored and kept");
  Mesh& mesh = doc.mesh;
  mesh = Mesh{};
  mesh.positions.reserve(3 * n);  // bounded: n * 50 <= file size
  mesh.faces.reserve(3 * n);
  doc.welded_of_source.resize(3 * n);
  Welder weld(mesh.positions, static_cast<std::size_t>(n / 2 + 1));
  for (std::size_t f = 0; f < n; ++f) {
    const std::uint8_t* p = &d[kHeader + kFacet * f + 12];
    std::uint32_t c[3];
    for (int k = 0; k < 3; ++k) {
      double x[3];
      for (int j = 0; j < 3; ++j) {
        x[j] = load_f32(p + 12 * k + 4 * j);
        if (!std::isfinite(x[j]))
          throw InputError(file, at_item("facet", f),
                           "corner " + std::to_string(k) + " coordinate " + "xyz"[j] + " is " +
                               (std::isnan(x[j]) ? "NaN" : "infinite") + " (" +
                               at_byte(kHeader + kFacet * f + 12 + 12 * k + 4 * j) + ")");
      }
      c[k] = weld.add(x[0], x[1], x[2]);
      doc.welded_of_source[3 * f + k] = c[k];
    }
    if (c[0] == c[1] || c[1] == c[2] || c[0] == c[2])
      throw InputError(file, at_item("facet", f), "degenerate facet (two corners at the same position)");
    mesh.faces.insert(mesh.faces.end(), c, c + 3);
  }
  auto layout = std::make_shared<StlBinaryLayout>();
  layout->facets = static_cast<std::size_t>(n);
  doc.layout = std::move(layout);
}

// ---- ASCII ----------------------------------------------------------------------------------

struct Tokens {
  const char* begin;
  const char* p;
  const char* end;
  std::size_t line = 1;

  bool next(std::string_view& t) {
    const std::size_t before = line;
    while (p < end && std::isspace(static_cast<unsigned char>(*p))) {
      if (*p == '\n') ++line;
      ++p;
    }
    if (p == end) {
      line = before;  // the file ended: name the line of the last token
      return false;
    }
    const char* s = p;
    while (p < end && !std::isspace(static_cast<unsigned char>(*p))) ++p;
    t = std::string_view(s, static_cast<std::size_t>(p - s));
    return true;
  }
  void skip_line() {
    while (p < end && *p != '\n') ++p;
  }
  std::size_t offset(std::string_view t) const { return static_cast<std::size_t>(t.data() - begin); }
};

bool keyword_is(std::string_view t, const char* kw) {
  std::size_t n = std::strlen(kw);
  if (t.size() != n) return false;
  for (std::size_t i = 0; i < n; ++i)
    if (std::tolower(static_cast<unsigned char>(t[i])) != kw[i]) return false;
  return true;
}

// What the ASCII reader records for the writer and the rewrite (one grammar: neither re-parses).
struct StlAsciiLayout : TextLayout {
  std::vector<std::uint32_t> corners;          // per facet, its corner count (a polygon has more than 3)
  std::size_t solid_begin = 0, solid_end = 0;  // the first "solid NAME" line, without its newline
};

void read_ascii(Document& doc) {
  const char* b = reinterpret_cast<const char*>(doc.bytes.data());
  Tokens in{b, b, b + doc.bytes.size()};
  const std::string& file = doc.name;
  auto layout = std::make_shared<StlAsciiLayout>();
  Mesh& mesh = doc.mesh;
  mesh = Mesh{};
  // Each corner takes at least 13 bytes ("vertex 0 0 0\n"); a rough guess is enough here.
  Welder weld(mesh.positions, doc.bytes.size() / 200 + 16);
  std::vector<std::uint32_t> poly, scratch;
  std::string_view t;
  std::size_t facet = 0;

  auto expect = [&](const char* kw) {
    if (!in.next(t)) throw InputError(file, at_line(in.line), std::string("file ends where '") + kw + "' is expected");
    if (!keyword_is(t, kw))
      throw InputError(file, at_line(in.line),
                       std::string("expected '") + kw + "', found '" + std::string(t.substr(0, 40)) + "'");
  };
  auto number = [&](double& x) {
    if (!in.next(t)) throw InputError(file, at_line(in.line), "file ends where a number is expected");
    if (!parse_double(t, x))
      throw InputError(file, at_line(in.line), "'" + std::string(t.substr(0, 40)) + "' is not a number");
  };

  expect("solid");
  layout->solid_begin = in.offset(t);
  in.skip_line();  // the solid's name
  layout->solid_end = static_cast<std::size_t>(in.p - in.begin);
  if (layout->solid_end > layout->solid_begin && in.p[-1] == '\r') --layout->solid_end;
  bool ended = false;
  while (in.next(t)) {
    if (ended) {
      if (!keyword_is(t, "solid"))
        throw InputError(file, at_line(in.line),
                         "expected 'solid' after 'endsolid', found '" + std::string(t.substr(0, 40)) + "'");
      in.skip_line();
      ended = false;
      continue;
    }
    if (keyword_is(t, "endsolid")) {
      in.skip_line();
      ended = true;
      continue;
    }
    if (!keyword_is(t, "facet"))
      throw InputError(file, at_line(in.line),
                       "expected 'facet' or 'endsolid', found '" + std::string(t.substr(0, 40)) + "'");
    const std::size_t facet_line = in.line;
    expect("normal");
    double nrm;
    for (int k = 0; k < 3; ++k) number(nrm);  // kept as in the source, not recomputed
    expect("outer");
    expect("loop");
    poly.clear();
    for (;;) {
      if (!in.next(t)) throw InputError(file, at_line(in.line), "file ends inside a facet");
      if (keyword_is(t, "endloop")) break;
      if (!keyword_is(t, "vertex"))
        throw InputError(file, at_line(in.line),
                         "expected 'vertex' or 'endloop', found '" + std::string(t.substr(0, 40)) + "'");
      double x[3];
      for (int k = 0; k < 3; ++k) {
        number(x[k]);
        if (!std::isfinite(x[k]))
          throw InputError(file, at_line(in.line),
                           std::string("coordinate ") + "xyz"[k] + " is " + (std::isnan(x[k]) ? "NaN" : "infinite"));
        layout->add(in.offset(t), t.size());
      }
      const std::uint32_t v = weld.add(x[0], x[1], x[2]);
      poly.push_back(v);
      doc.welded_of_source.push_back(v);
    }
    if (poly.size() < 3)
      throw InputError(
          file, at_line(facet_line),
          "facet " + std::to_string(facet) + " has " + std::to_string(poly.size()) + " vertices (at least 3 needed)");
    if (has_repeated_index(poly.data(), poly.size(), scratch))
      throw InputError(file, at_line(facet_line),
                       "degenerate facet " + std::to_string(facet) + " (two corners at the same position)");
    append_fan(mesh.faces, poly.data(), poly.size());
    layout->corners.push_back(static_cast<std::uint32_t>(poly.size()));
    expect("endfacet");
    ++facet;
  }
  if (!ended) doc.warnings.push_back(file + ": ASCII STL has no final 'endsolid'");
  doc.layout = std::move(layout);
}

}  // namespace

void read_stl(Document& doc) {
  doc.welded_of_source.clear();
  if (is_binary_stl(doc.bytes)) read_binary(doc);
  else read_ascii(doc);
}

Output write_stl(const Document& doc, const std::vector<double>& positions) {
  if (const auto* text = dynamic_cast<const TextLayout*>(doc.layout.get())) return patch_text(doc, positions, *text);
  const auto& layout = layout_as<StlBinaryLayout>(doc);
  if (doc.welded_of_source.size() != 3 * layout.facets || doc.bytes.size() < kHeader + kFacet * layout.facets)
    throw Error(doc.name, "", "internal: STL layout does not match the document");
  require_finite(positions, doc.name);
  Output out;
  out.bytes = doc.bytes;
  for (std::size_t s = 0; s < 3 * layout.facets; ++s) {
    const std::size_t v = doc.welded_of_source[s];
    std::uint8_t* p = &out.bytes[kHeader + kFacet * (s / 3) + 12 + 12 * (s % 3)];
    for (int k = 0; k < 3; ++k) {
      const double x = positions[3 * v + k];
      if (same_bits(x, doc.mesh.positions[3 * v + k])) continue;  // unchanged: keep the bytes
      if (std::fabs(x) > FLT_MAX)
        throw OutputError(doc.name, at_item("vertex", v),
                          std::string("new coordinate ") + "xyz"[k] + " does not fit in a 32-bit float");
      store_f32(p + 4 * k, static_cast<float>(x));
    }
  }
  return out;
}

Output write_plain_stl(const Mesh& mesh) {
  require_finite(mesh.positions, "<output>");
  for (std::size_t i = 0; i < mesh.positions.size(); ++i)
    if (std::fabs(mesh.positions[i]) > FLT_MAX)
      throw OutputError("<output>", at_item("vertex", i / 3), "coordinate does not fit in a 32-bit float");
  const std::size_t nf = mesh.num_faces();
  if (nf > 0xffffffffull) throw OutputError("<output>", "", "too many faces for binary STL");
  Output out;
  std::vector<std::uint8_t>& o = out.bytes;
  o.assign(kHeader + kFacet * nf, 0);
  const char header[] = "binary STL written by wm";
  std::memset(o.data(), ' ', 80);
  std::memcpy(o.data(), header, sizeof header - 1);
  store_u32(&o[80], static_cast<std::uint32_t>(nf));
  for (std::size_t f = 0; f < nf; ++f) {
    std::uint8_t* p = &o[kHeader + kFacet * f];
    const double* a = &mesh.positions[3 * std::size_t(mesh.faces[3 * f])];
    const double* b = &mesh.positions[3 * std::size_t(mesh.faces[3 * f + 1])];
    const double* c = &mesh.positions[3 * std::size_t(mesh.faces[3 * f + 2])];
    const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int k = 0; k < 3; ++k) store_f32(p + 4 * k, len > 0 && std::isfinite(len) ? float(n[k] / len) : 0.0f);
    const double* corner[3] = {a, b, c};
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) store_f32(p + 12 + 12 * j + 4 * k, static_cast<float>(corner[j][k]));
    // attribute byte count stays 0
  }
  return out;
}

bool is_binary_stl(const std::vector<std::uint8_t>& d) {
  if (d.size() >= kHeader && kHeader + kFacet * std::uint64_t(load_u32(&d[80])) == d.size()) return true;
  std::size_t i = 0;
  while (i < d.size() && std::isspace(d[i])) ++i;
  if (d.size() - i < 5 || std::memcmp(&d[i], "solid", 5) != 0) return true;
  // Many binary headers begin with "solid" too: text has no control bytes.
  for (std::size_t j = i, e = std::min(d.size(), i + 4096); j < e; ++j)
    if (d[j] < 32 && !std::isspace(d[j])) return true;
  return false;
}

// ---- rewrite (a topology change) -------------------------------------------------------------

std::vector<std::uint32_t> stl_source_faces(const Document& doc) {
  std::vector<std::uint32_t> out;
  out.reserve(doc.mesh.faces.size());
  if (const auto* ascii = dynamic_cast<const StlAsciiLayout*>(doc.layout.get())) {
    std::uint32_t first = 0;
    for (std::uint32_t n : ascii->corners) {
      for (std::uint32_t t = 1; t + 1 < n; ++t) out.insert(out.end(), {first, first + t, first + t + 1});
      first += n;
    }
  } else {
    for (std::uint32_t i = 0; i < doc.mesh.faces.size(); ++i) out.push_back(i);
  }
  if (out.size() != doc.mesh.faces.size()) throw Error(doc.name, "", "internal: STL facets do not match");
  return out;
}

namespace {

std::array<double, 3> facet_normal(const Rewrite& r, std::size_t f) {
  const double* a = &r.positions[3 * std::size_t(r.faces[3 * f])];
  const double* b = &r.positions[3 * std::size_t(r.faces[3 * f + 1])];
  const double* c = &r.positions[3 * std::size_t(r.faces[3 * f + 2])];
  const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  std::array<double, 3> n = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
  const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (len > 0)
    for (double& x : n) x /= len;
  return n;
}

// Binary: the source's 80-byte header, new facets with computed normals, each facet's attribute
// bytes taken from its origin facet (a binary facet is a mesh face).
Output rewrite_binary(const Document& doc, const Rewrite& r) {
  const std::vector<std::uint8_t>& d = doc.bytes;
  if (d.size() < kHeader) throw Error(doc.name, "", "internal: short STL");
  if (r.num_faces() > 0xFFFFFFFFull) throw OutputError(doc.name, "", "too many facets for a binary STL");
  Output out;
  std::vector<std::uint8_t>& o = out.bytes;
  o.assign(d.begin(), d.begin() + 80);
  const std::uint32_t n = static_cast<std::uint32_t>(r.num_faces());
  for (int k = 0; k < 4; ++k) o.push_back(static_cast<std::uint8_t>(n >> (8 * k)));
  auto put = [&](double x) {
    const float f = static_cast<float>(x);
    if (!std::isfinite(f)) throw OutputError(doc.name, "", "a coordinate is not finite as a 32-bit float");
    std::uint8_t b[4];
    std::memcpy(b, &f, 4);
    o.insert(o.end(), b, b + 4);
  };
  for (std::size_t f = 0; f < r.num_faces(); ++f) {
    for (double x : facet_normal(r, f)) put(x);
    for (std::size_t c = 0; c < 3; ++c)
      for (std::size_t k = 0; k < 3; ++k) put(r.positions[3 * std::size_t(r.faces[3 * f + c]) + k]);
    const std::size_t at = kHeader + kFacet * std::size_t(r.face_origin[f]) + 48;
    o.push_back(at + 1 < d.size() ? d[at] : 0);
    o.push_back(at + 1 < d.size() ? d[at + 1] : 0);
  }
  return out;
}

// ASCII: the source's first "solid NAME" line, new facets, "endsolid NAME".
Output rewrite_ascii(const Document& doc, const Rewrite& r, const StlAsciiLayout& layout) {
  std::string_view first(reinterpret_cast<const char*>(doc.bytes.data()) + layout.solid_begin,
                         layout.solid_end - layout.solid_begin);
  std::string_view name = first.substr(5);
  while (!name.empty() && std::isspace(static_cast<unsigned char>(name.front()))) name.remove_prefix(1);
  Output out;
  std::vector<std::uint8_t>& o = out.bytes;
  append_text(o, first);
  o.push_back('\n');
  for (std::size_t f = 0; f < r.num_faces(); ++f) {
    append_text(o, "facet normal");
    for (double x : facet_normal(r, f)) {
      o.push_back(' ');
      append_double(o, x);
    }
    append_text(o, "\n outer loop\n");
    for (std::size_t c = 0; c < 3; ++c) {
      append_text(o, "  vertex");
      for (std::size_t k = 0; k < 3; ++k) {
        o.push_back(' ');
        append_double(o, r.positions[3 * std::size_t(r.faces[3 * f + c]) + k]);
      }
      o.push_back('\n');
    }
    append_text(o, " endloop\nendfacet\n");
  }
  append_text(o, "endsolid ");
  append_text(o, name);
  o.push_back('\n');
  return out;
}

}  // namespace

Output rewrite_stl(const Document& doc, const Rewrite& r) {
  if (const auto* ascii = dynamic_cast<const StlAsciiLayout*>(doc.layout.get())) return rewrite_ascii(doc, r, *ascii);
  return rewrite_binary(doc, r);
}

}  // namespace wm::io
