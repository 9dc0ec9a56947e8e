// Wavefront OBJ reader and writers (design.md §11-13; docs/formats.md "OBJ").
//
// Read: `v` lines are the source vertices and, one for one, the mesh vertices (no welding; a
// vertex no face uses stays). `f` lines give polygons, triangulated as a fan; an index may be
// positive (1-based, also referring to a `v` later in the file), negative (relative to the `v`
// lines read so far), and of the forms v, v/vt, v//vn, v/vt/vn. A backslash at the end of a line
// continues the statement on the next one. Everything else (vt, vn, groups, materials, lines,
// comments, vertex colours after x y z) is kept as bytes and ignored.
// Write: the source bytes with only the x y z tokens of changed vertices replaced.
#include <charconv>
#include <cmath>
#include <numeric>

#include "io/formats.hpp"
#include "io/text.hpp"
#include "wm/error.hpp"

namespace wm::io {
namespace {

using ObjLayout = TextLayout;

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Scanner over the statements of an OBJ file. A statement ends at a newline that is not
// preceded by a continuation backslash; '#' starts a comment that runs to the end of the line.
struct Scanner {
  const char* begin;
  const char* p;
  const char* end;
  std::size_t line = 1;

  // A backslash followed by an optional '\r' and a newline: consumes it and counts the line.
  bool continuation() {
    if (*p != '\\') return false;
    const char* q = p + 1;
    if (q < end && *q == '\r') ++q;
    if (q < end && *q == '\n') {
      p = q + 1;
      ++line;
      return true;
    }
    if (q == end) {  // a backslash at the very end of the file continues into nothing
      p = q;
      return true;
    }
    return false;
  }

  // Next token of the current statement; false at its end (the newline is not consumed).
  bool token(std::string_view& tok) {
    for (;;) {
      while (p < end && is_blank(*p)) ++p;
      if (p == end || *p == '\n') return false;
      if (*p == '#') {
        while (p < end && *p != '\n') ++p;
        return false;
      }
      if (continuation()) continue;
      break;
    }
    const char* s = p;
    while (p < end && !is_blank(*p) && *p != '\n') {
      if (*p == '\\') {
        const char* q = p + 1;
        if (q < end && *q == '\r') ++q;
        if (q == end || *q == '\n') break;  // continuation ends the token
      }
      ++p;
    }
    tok = std::string_view(s, static_cast<std::size_t>(p - s));
    return true;
  }

  // Skips the rest of the statement, including its newline.
  void finish() {
    std::string_view t;
    while (token(t)) {
    }
    if (p < end) {
      ++p;  // the newline
      ++line;
    }
  }

  std::size_t offset(std::string_view t) const { return static_cast<std::size_t>(t.data() - begin); }
};

// The vertex part of a face corner "v", "v/vt", "v//vn" or "v/vt/vn". Returns false if the
// token is not of one of these forms.
bool parse_corner(std::string_view t, long long& v) {
  const char* s = t.data();
  const char* e = s + t.size();
  auto r = std::from_chars(s, e, v);
  if (r.ec != std::errc() || r.ptr == s) return false;
  const char* q = r.ptr;
  for (int part = 0; part < 2 && q < e; ++part) {
    if (*q != '/') return false;
    ++q;
    if (q < e && *q != '/') {
      long long ignored;
      auto r2 = std::from_chars(q, e, ignored);
      if (r2.ec != std::errc()) return false;
      q = r2.ptr;
    } else if (part == 1) {
      return false;  // "v/vt/" has an empty normal index
    }
  }
  return q == e;
}

bool is_known_keyword(std::string_view k) {
  static const char* const known[] = {"vt", "vn", "vp", "l", "p", "o", "g", "s", "mtllib", "usemtl", "usemap",
                                      "maplib", "cstype", "deg", "bmat", "step", "curv", "curv2", "surf", "parm",
                                      "trim", "hole", "scrv", "sp", "end", "con", "mg", "bevel", "c_interp",
                                      "d_interp", "lod", "shadow_obj", "trace_obj", "ctech", "stech", "call",
                                      "csh", "res"};
  for (const char* s : known)
    if (k == s) return true;
  return false;
}

}  // namespace

void read_obj(Document& doc) {
  const char* b = reinterpret_cast<const char*>(doc.bytes.data());
  Scanner sc{b, b, b + doc.bytes.size()};
  auto layout = std::make_shared<ObjLayout>();
  Mesh& mesh = doc.mesh;
  mesh = Mesh{};
  std::vector<std::uint32_t> poly, scratch;
  // Positive indices may refer forward; the largest one is checked once the count is known.
  long long max_index = 0;
  std::size_t max_index_line = 0;
  std::size_t unknown = 0, first_unknown_line = 0;
  std::string_view kw, t;

  while (sc.p < sc.end) {
    if (!sc.token(kw)) {
      sc.finish();
      continue;
    }
    const std::size_t line = sc.line;
    if (kw == "v") {
      for (int k = 0; k < 3; ++k) {
        double x;
        if (!sc.token(t))
          throw InputError(doc.name, at_line(sc.line), "vertex has fewer than 3 coordinates");
        if (!parse_double(t, x))
          throw InputError(doc.name, at_line(sc.line), "'" + std::string(t) + "' is not a number");
        if (!std::isfinite(x))
          throw InputError(doc.name, at_line(sc.line),
                           std::string("coordinate ") + "xyz"[k] + " is " + (std::isnan(x) ? "NaN" : "infinite"));
        mesh.positions.push_back(x);
        layout->add(sc.offset(t), t.size());
      }
      while (sc.token(t)) {  // w, or a vertex colour r g b
        double x;
        if (!parse_double(t, x))
          throw InputError(doc.name, at_line(sc.line), "'" + std::string(t) + "' is not a number");
      }
    } else if (kw == "f") {
      poly.clear();
      const long long nv_so_far = static_cast<long long>(mesh.positions.size() / 3);
      while (sc.token(t)) {
        long long i;
        if (!parse_corner(t, i))
          throw InputError(doc.name, at_line(sc.line), "'" + std::string(t) + "' is not a face vertex");
        if (i == 0) throw InputError(doc.name, at_line(sc.line), "face vertex index 0 (OBJ indices start at 1)");
        if (i < 0) {
          if (i < -nv_so_far)  // not -i > nv_so_far: -LLONG_MIN overflows
            throw InputError(doc.name, at_line(sc.line),
                             "relative vertex index " + std::to_string(i) + " refers before the first vertex");
          i = nv_so_far + i;
        } else {
          if (i > 0xffffffffll)
            throw InputError(doc.name, at_line(sc.line), "vertex index " + std::to_string(i) + " is too large");
          if (i > max_index) {
            max_index = i;
            max_index_line = sc.line;
          }
          i -= 1;
        }
        poly.push_back(static_cast<std::uint32_t>(i));
      }
      if (poly.size() < 3)
        throw InputError(doc.name, at_line(line),
                         "face has " + std::to_string(poly.size()) + " vertices (at least 3 needed)");
      if (has_repeated_index(poly.data(), poly.size(), scratch))
        throw InputError(doc.name, at_line(line), "degenerate face (a vertex is repeated)");
      append_fan(mesh.faces, poly.data(), poly.size());
    } else if (!is_known_keyword(kw)) {
      if (unknown++ == 0) first_unknown_line = line;
    }
    sc.finish();
  }

  const std::size_t nv = mesh.positions.size() / 3;
  if (static_cast<unsigned long long>(max_index) > nv)
    throw InputError(doc.name, at_line(max_index_line),
                     "vertex index " + std::to_string(max_index) + " is out of range (" + std::to_string(nv) +
                         " vertices)");
  if (unknown > 0)
    doc.warnings.push_back(doc.name + ":" + at_line(first_unknown_line) + ": " + std::to_string(unknown) +
                           " unknown OBJ statement(s) ignored and kept");
  doc.welded_of_source.resize(nv);
  std::iota(doc.welded_of_source.begin(), doc.welded_of_source.end(), 0u);
  doc.layout = std::move(layout);
}

Output write_obj(const Document& doc, const std::vector<double>& positions) {
  return patch_text(doc, positions, layout_as<ObjLayout>(doc));
}

Output write_plain_obj(const Mesh& mesh) {
  require_finite(mesh.positions, "<output>");
  Output out;
  std::vector<std::uint8_t>& o = out.bytes;
  o.reserve(mesh.num_vertices() * 40 + mesh.num_faces() * 24);
  char buf[16];
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    o.push_back('v');
    for (int k = 0; k < 3; ++k) {
      o.push_back(' ');
      append_double(o, mesh.positions[3 * v + k]);
    }
    o.push_back('\n');
  }
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    o.push_back('f');
    for (int k = 0; k < 3; ++k) {
      o.push_back(' ');
      auto r = std::to_chars(buf, buf + sizeof buf, static_cast<unsigned long long>(mesh.faces[3 * f + k]) + 1);
      o.insert(o.end(), buf, r.ptr);
    }
    o.push_back('\n');
  }
  return out;
}

}  // namespace wm::io
