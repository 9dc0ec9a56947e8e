// OFF reader and writers (Geomview Object File Format; docs/formats.md "OFF").
//
// Read: the header keyword [ST][C][N]OFF (or nOFF with dimension 3), a counts line
// "vertices faces [edges]" (also accepted on the keyword's line), one vertex per line whose
// first three numbers are x y z (normals, colours and texture coordinates after them are kept
// as bytes), one face per line "n i0 … i(n-1) [colour]" with 0-based indices, triangulated as a
// fan. '#' starts a comment. Not welded: mesh vertex i is source vertex i. 4OFF (homogeneous
// coordinates), nOFF with another dimension and binary OFF are refused.
// Write: the source bytes with only the x y z tokens of changed vertices replaced.
#include <charconv>
#include <cmath>
#include <numeric>

#include "io/formats.hpp"
#include "io/text.hpp"
#include "io/text_rewrite.hpp"
#include "wm/error.hpp"

namespace wm::io {
namespace {

struct Span {
  std::size_t begin, end;  // bytes [begin, end) of the file
};

// What the reader records for the writer and the rewrite (one grammar: neither re-parses).
struct OffLayout : TextLayout {
  std::string_view keyword;        // "OFF", "COFF", … (a view into the document's bytes)
  std::vector<Span> vertex_extra;  // per vertex: the numbers after x y z
  std::vector<Span> face_extra;    // per mesh face (fan triangle): its polygon's colour
};

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f' || c == '\n'; }

// Yields the meaningful lines of the file (comments removed; blank lines skipped) and the
// tokens of the current line.
struct Lines {
  const char* begin;
  const char* p;
  const char* end;
  std::size_t next_line = 1;  // number of the line at p
  std::size_t line = 0;       // number of the current line
  const char* cur = nullptr;  // remaining part of the current line
  const char* cur_end = nullptr;

  // Advances to the next line with a token; false at the end of the file.
  bool next() {
    while (p < end) {
      const char* s = p;
      const char* e = s;
      while (e < end && *e != '\n') ++e;
      line = next_line++;
      p = e < end ? e + 1 : e;
      const char* hash = s;
      while (hash < e && *hash != '#') ++hash;
      cur = s;
      cur_end = hash;
      while (cur < cur_end && is_space(*cur)) ++cur;
      if (cur < cur_end) return true;
    }
    cur = cur_end = end;
    return false;
  }

  // Next token of the current line; false at its end.
  bool token(std::string_view& t) {
    while (cur < cur_end && is_space(*cur)) ++cur;
    if (cur == cur_end) return false;
    const char* s = cur;
    while (cur < cur_end && !is_space(*cur)) ++cur;
    t = std::string_view(s, static_cast<std::size_t>(cur - s));
    return true;
  }

  std::size_t offset(std::string_view t) const { return static_cast<std::size_t>(t.data() - begin); }
  std::size_t remaining() const { return static_cast<std::size_t>(end - p); }
};

// The numbers after the ones a line must have (a vertex's x y z, a face's indices): their byte
// span, each checked to be a number.
template <class Fail>
Span rest_of_line(Lines& in, const Fail& fail) {
  std::string_view t;
  Span span{0, 0};
  bool first = true;
  while (in.token(t)) {
    double x;
    if (!parse_double(t, x)) throw fail("'" + std::string(t) + "' is not a number");
    if (first) span.begin = in.offset(t);
    span.end = in.offset(t) + t.size();
    first = false;
  }
  return span;
}

bool parse_count(std::string_view t, unsigned long long& n) {
  auto r = std::from_chars(t.data(), t.data() + t.size(), n);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

}  // namespace

void read_off(Document& doc) {
  const char* b = reinterpret_cast<const char*>(doc.bytes.data());
  Lines in{b, b, b + doc.bytes.size()};
  const std::string& file = doc.name;
  std::string_view t;
  auto fail = [&](const std::string& what) -> InputError { return InputError(file, at_line(in.line), what); };

  // Header keyword.
  if (!in.next() || !in.token(t)) throw InputError(file, at_line(1), "missing OFF header");
  if (t.size() < 3 || t.substr(t.size() - 3) != "OFF")
    throw fail("expected an OFF header, found '" + std::string(t) + "'");
  const std::string_view header = t;
  const std::string_view prefix = t.substr(0, t.size() - 3);
  bool ndim = false;
  {
    std::size_t i = 0;
    if (prefix.substr(i, 2) == "ST") i += 2;
    if (i < prefix.size() && prefix[i] == 'C') ++i;
    if (i < prefix.size() && prefix[i] == 'N') ++i;
    if (i < prefix.size() && prefix[i] == '4') throw fail("4OFF (homogeneous coordinates) is not supported");
    if (i < prefix.size() && prefix[i] == 'n') {
      ndim = true;
      ++i;
    }
    if (i != prefix.size()) throw fail("unknown OFF header '" + std::string(t) + "'");
  }
  // Dimension (nOFF) and counts, on the keyword's line or the following ones.
  auto need_token = [&](const char* what) {
    if (in.token(t)) return;
    if (!in.next() || !in.token(t)) throw fail(std::string("file ends before the ") + what);
  };
  if (in.token(t)) {
    if (t == "BINARY") throw fail("binary OFF is not supported");
  } else {
    need_token("vertex and face counts");
  }
  if (ndim) {
    unsigned long long dim;
    if (!parse_count(t, dim)) throw fail("'" + std::string(t) + "' is not a dimension");
    if (dim != 3) throw fail("nOFF of dimension " + std::to_string(dim) + " is not supported (only 3)");
    need_token("vertex and face counts");
  }
  unsigned long long nv, nf;
  if (!parse_count(t, nv)) throw fail("'" + std::string(t) + "' is not a vertex count");
  if (!in.token(t) || !parse_count(t, nf)) throw fail("expected the face count after the vertex count");
  if (in.token(t)) {
    unsigned long long ne;
    if (!parse_count(t, ne)) throw fail("'" + std::string(t) + "' is not an edge count");
  }
  if (in.token(t)) throw fail("unexpected '" + std::string(t) + "' after the counts");
  // Each vertex line takes at least 6 bytes ("0 0 0\n"), each face line 8 ("3 0 1 2\n"):
  // refuse counts that the file cannot hold before allocating for them.
  const unsigned long long room = in.remaining() + 2;
  if (nv > 0xffffffffull || nf > room || nv > room / 6 || nv * 6 + nf * 8 > room)
    throw fail("header claims " + std::to_string(nv) + " vertices and " + std::to_string(nf) +
               " faces, more than the " + std::to_string(in.remaining()) + " remaining bytes can hold");

  auto layout = std::make_shared<OffLayout>();
  layout->keyword = header;
  Mesh& mesh = doc.mesh;
  mesh = Mesh{};
  mesh.positions.reserve(3 * nv);
  layout->offset.reserve(3 * nv);
  layout->length.reserve(3 * nv);
  for (unsigned long long v = 0; v < nv; ++v) {
    if (!in.next()) throw fail("file ends after " + std::to_string(v) + " of " + std::to_string(nv) + " vertices");
    for (int k = 0; k < 3; ++k) {
      double x;
      if (!in.token(t)) throw fail("vertex has fewer than 3 coordinates");
      if (!parse_double(t, x)) throw fail("'" + std::string(t) + "' is not a number");
      if (!std::isfinite(x))
        throw fail(std::string("coordinate ") + "xyz"[k] + " is " + (std::isnan(x) ? "NaN" : "infinite"));
      mesh.positions.push_back(x);
      layout->add(in.offset(t), t.size());
    }
    layout->vertex_extra.push_back(rest_of_line(in, fail));  // normal, colour, texture coordinates
  }
  std::vector<std::uint32_t> poly, scratch;
  mesh.faces.reserve(3 * nf);
  for (unsigned long long f = 0; f < nf; ++f) {
    if (!in.next()) throw fail("file ends after " + std::to_string(f) + " of " + std::to_string(nf) + " faces");
    unsigned long long n;
    if (!in.token(t) || !parse_count(t, n)) throw fail("'" + std::string(t) + "' is not a face vertex count");
    if (n < 3) throw fail("face has " + std::to_string(n) + " vertices (at least 3 needed)");
    poly.clear();
    for (unsigned long long k = 0; k < n; ++k) {
      unsigned long long i;
      if (!in.token(t)) throw fail("face has fewer indices than its count " + std::to_string(n));
      if (!parse_count(t, i)) throw fail("'" + std::string(t) + "' is not a vertex index");
      if (i >= nv)
        throw fail("vertex index " + std::to_string(i) + " is out of range (" + std::to_string(nv) + " vertices)");
      poly.push_back(static_cast<std::uint32_t>(i));
    }
    const Span colour = rest_of_line(in, fail);
    for (unsigned long long k = 2; k < n; ++k) layout->face_extra.push_back(colour);  // one per fan triangle
    if (has_repeated_index(poly.data(), poly.size(), scratch)) throw fail("degenerate face (a vertex is repeated)");
    append_fan(mesh.faces, poly.data(), poly.size());
  }
  if (in.next()) doc.warnings.push_back(file + ":" + at_line(in.line) + ": data after the last face ignored and kept");
  doc.welded_of_source.resize(nv);
  std::iota(doc.welded_of_source.begin(), doc.welded_of_source.end(), 0u);
  doc.layout = std::move(layout);
}

Output write_off(const Document& doc, const std::vector<double>& positions) {
  return patch_text(doc, positions, layout_as<TextLayout>(doc));
}

Output write_plain_off(const Mesh& mesh) {
  require_finite(mesh.positions, "<output>");
  Output out;
  std::vector<std::uint8_t>& o = out.bytes;
  const char* head = "OFF\n";
  o.assign(head, head + 4);
  o.reserve(mesh.num_vertices() * 40 + mesh.num_faces() * 24 + 32);
  char buf[24];
  auto put_uint = [&](unsigned long long n) {
    auto r = std::to_chars(buf, buf + sizeof buf, n);
    o.insert(o.end(), buf, r.ptr);
  };
  put_uint(mesh.num_vertices());
  o.push_back(' ');
  put_uint(mesh.num_faces());
  o.push_back(' ');
  o.push_back('0');
  o.push_back('\n');
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (k) o.push_back(' ');
      append_double(o, mesh.positions[3 * v + k]);
    }
    o.push_back('\n');
  }
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    o.push_back('3');
    for (int k = 0; k < 3; ++k) {
      o.push_back(' ');
      put_uint(mesh.faces[3 * f + k]);
    }
    o.push_back('\n');
  }
  return out;
}

// ---- rewrite (a topology change) -------------------------------------------------------------

namespace {

std::vector<std::string_view> tokens_in(const Document& doc, Span span) {
  std::vector<std::string_view> out;
  const char* b = reinterpret_cast<const char*>(doc.bytes.data());
  std::size_t i = span.begin;
  while (i < span.end) {
    while (i < span.end && is_space(b[i])) ++i;
    std::size_t j = i;
    while (j < span.end && !is_space(b[j])) ++j;
    if (j > i) out.emplace_back(b + i, j - i);
    i = j;
  }
  return out;
}

}  // namespace

Output rewrite_off(const Document& doc, const Rewrite& r) {
  const auto& layout = layout_as<OffLayout>(doc);
  const std::size_t ns = doc.welded_of_source.size();
  if (layout.vertex_extra.size() != ns || layout.face_extra.size() != doc.mesh.num_faces())
    throw Error(doc.name, "", "internal: OFF layout does not match the document");
  // 1. The extra numbers of every source vertex, as the reader found them.
  std::vector<std::vector<std::string_view>> extras(ns);
  for (std::size_t v = 0; v < ns; ++v) extras[v] = tokens_in(doc, layout.vertex_extra[v]);
  // 2. Header and counts, the new vertices, the new faces with their origin's colour.
  Output out;
  std::vector<std::uint8_t>& o = out.bytes;
  append_text(o, layout.keyword);
  o.push_back('\n');
  const std::string_view prefix = layout.keyword.substr(0, layout.keyword.size() - 3);
  if (!prefix.empty() && prefix.back() == 'n') append_text(o, "3\n");  // nOFF: the dimension
  append_uint(o, r.num_vertices());
  o.push_back(' ');
  append_uint(o, r.num_faces());
  append_text(o, " 0\n");
  for (std::size_t v = 0; v < r.num_vertices(); ++v) {
    for (std::size_t k = 0; k < 3; ++k) {
      if (k) o.push_back(' ');
      append_double(o, r.positions[3 * v + k]);
    }
    append_extras(o, r, v, extras, true);
    o.push_back('\n');
  }
  for (std::size_t f = 0; f < r.num_faces(); ++f) {
    o.push_back('3');
    for (std::size_t k = 0; k < 3; ++k) {
      o.push_back(' ');
      append_uint(o, r.faces[3 * f + k]);
    }
    for (std::string_view t : tokens_in(doc, layout.face_extra[r.face_origin[f]])) {
      o.push_back(' ');
      append_text(o, t);
    }
    o.push_back('\n');
  }
  return out;
}

}  // namespace wm::io
