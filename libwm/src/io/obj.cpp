// Wavefront OBJ reader and writers (docs/design.md §11-13; docs/formats.md "OBJ").
//
// Read: `v` lines are the source vertices and, one for one, the mesh vertices (no welding; a
// vertex no face uses stays). `f` lines give polygons, triangulated as a fan; an index may be
// positive (1-based, also referring to a `v` later in the file), negative (relative to the `v`
// lines read so far), and of the forms v, v/vt, v//vn, v/vt/vn. A backslash at the end of a line
// continues the statement on the next one. Everything else (vt, vn, groups, materials, lines,
// comments, vertex colours after x y z) is kept as bytes and ignored.
// Write: the source bytes with only the x y z tokens of changed vertices replaced.
// Rewrite (a topology change, wm/rewrite.hpp): the file rebuilt from the same statements.
//
// One grammar: read_obj and rewrite_obj both walk the file with Scanner::statement, so that a
// file the reader accepts is split into the same statements by the rewriter (a comment line
// ending in a backslash is a comment: the backslash continues nothing).
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <map>
#include <numeric>

#include "io/formats.hpp"
#include "io/text.hpp"
#include "io/text_rewrite.hpp"
#include "wm/error.hpp"

namespace wm::io {
namespace {

using ObjLayout = TextLayout;

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// One statement: a keyword and its arguments, or a blank or comment-only line (empty keyword).
struct Statement {
  std::string_view keyword;
  std::vector<std::string_view> args;
  std::vector<std::size_t> arg_line;  // the line of each argument (continuations move it)
  std::size_t line = 0;               // the line of the keyword
  std::size_t end_line = 0;           // the line the statement ends on
  std::string_view text;              // its bytes, continuations and comment included, without
                                      // the newline and a CR before it
};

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

  // The next statement, newline included; false at the end of the file.
  bool statement(Statement& st) {
    if (p >= end) return false;
    const char* start = p;
    st.keyword = {};
    st.args.clear();
    st.arg_line.clear();
    std::string_view t;
    if (token(t)) {
      st.keyword = t;
      st.line = line;
      while (token(t)) {
        st.args.push_back(t);
        st.arg_line.push_back(line);
      }
    } else {
      st.line = line;
    }
    st.end_line = line;
    const char* stop = p;  // at the newline or the end of the file
    if (stop > start && stop[-1] == '\r') --stop;
    st.text = std::string_view(start, static_cast<std::size_t>(stop - start));
    if (p < end) {
      ++p;  // the newline
      ++line;
    }
    return true;
  }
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
  static const char* const known[] = {
      "vt",     "vn",         "vp",        "l",     "p",     "o",    "g",    "s",     "mtllib",   "usemtl",
      "usemap", "maplib",     "cstype",    "deg",   "bmat",  "step", "curv", "curv2", "surf",     "parm",
      "trim",   "hole",       "scrv",      "sp",    "end",   "con",  "mg",   "bevel", "c_interp", "d_interp",
      "lod",    "shadow_obj", "trace_obj", "ctech", "stech", "call", "csh",  "res"};
  for (const char* s : known)
    if (k == s) return true;
  return false;
}

// What read_obj collects while it walks the statements.
struct ObjReader {
  explicit ObjReader(Document& d) : doc(d) {}
  Document& doc;
  std::shared_ptr<ObjLayout> layout = std::make_shared<ObjLayout>();
  std::vector<std::uint32_t> poly, scratch;
  long long max_index = 0;  // positive indices may refer forward: checked at the end
  std::size_t max_index_line = 0;
  std::size_t unknown = 0, first_unknown_line = 0;

  InputError fail(std::size_t line, const std::string& what) const { return InputError(doc.name, at_line(line), what); }

  void vertex(const Statement& st) {
    for (std::size_t k = 0; k < 3; ++k) {
      if (k >= st.args.size()) throw fail(st.end_line, "vertex has fewer than 3 coordinates");
      const std::string_view t = st.args[k];
      double x;
      if (!parse_double(t, x)) throw fail(st.arg_line[k], "'" + std::string(t) + "' is not a number");
      if (!std::isfinite(x))
        throw fail(st.arg_line[k],
                   std::string("coordinate ") + "xyz"[k] + " is " + (std::isnan(x) ? "NaN" : "infinite"));
      doc.mesh.positions.push_back(x);
      layout->add(static_cast<std::size_t>(t.data() - reinterpret_cast<const char*>(doc.bytes.data())), t.size());
    }
    for (std::size_t k = 3; k < st.args.size(); ++k) {  // w, or a vertex colour r g b
      double x;
      if (!parse_double(st.args[k], x)) throw fail(st.arg_line[k], "'" + std::string(st.args[k]) + "' is not a number");
    }
  }

  void face(const Statement& st) {
    poly.clear();
    const long long nv_so_far = static_cast<long long>(doc.mesh.positions.size() / 3);
    for (std::size_t k = 0; k < st.args.size(); ++k) {
      const std::size_t line = st.arg_line[k];
      long long i;
      if (!parse_corner(st.args[k], i)) throw fail(line, "'" + std::string(st.args[k]) + "' is not a face vertex");
      if (i == 0) throw fail(line, "face vertex index 0 (OBJ indices start at 1)");
      if (i < 0) {
        if (i < -nv_so_far)  // not -i > nv_so_far: -LLONG_MIN overflows
          throw fail(line, "relative vertex index " + std::to_string(i) + " refers before the first vertex");
        i = nv_so_far + i;
      } else {
        if (i > 0xffffffffll) throw fail(line, "vertex index " + std::to_string(i) + " is too large");
        if (i > max_index) {
          max_index = i;
          max_index_line = line;
        }
        i -= 1;
      }
      poly.push_back(static_cast<std::uint32_t>(i));
    }
    if (poly.size() < 3)
      throw fail(st.line, "face has " + std::to_string(poly.size()) + " vertices (at least 3 needed)");
    if (has_repeated_index(poly.data(), poly.size(), scratch))
      throw fail(st.line, "degenerate face (a vertex is repeated)");
    append_fan(doc.mesh.faces, poly.data(), poly.size());
  }

  void finish() {
    const std::size_t nv = doc.mesh.positions.size() / 3;
    if (static_cast<unsigned long long>(max_index) > nv)
      throw fail(max_index_line, "vertex index " + std::to_string(max_index) + " is out of range (" +
                                     std::to_string(nv) + " vertices)");
    if (unknown > 0)
      doc.warnings.push_back(doc.name + ":" + at_line(first_unknown_line) + ": " + std::to_string(unknown) +
                             " unknown OBJ statement(s) ignored and kept");
    doc.welded_of_source.resize(nv);
    std::iota(doc.welded_of_source.begin(), doc.welded_of_source.end(), 0u);
    doc.layout = std::move(layout);
  }
};

}  // namespace

void read_obj(Document& doc) {
  const char* b = reinterpret_cast<const char*>(doc.bytes.data());
  Scanner sc{b, b, b + doc.bytes.size()};
  doc.mesh = Mesh{};
  ObjReader reader(doc);
  Statement st;
  while (sc.statement(st)) {
    if (st.keyword == "v") {
      reader.vertex(st);
    } else if (st.keyword == "f") {
      reader.face(st);
    } else if (!st.keyword.empty() && !is_known_keyword(st.keyword)) {
      if (reader.unknown++ == 0) reader.first_unknown_line = st.line;
    }
  }
  reader.finish();
}

// ---- rewrite (a topology change) -------------------------------------------------------------

namespace {

// The vt or vn part (part 1 or 2) of a corner token "v", "v/vt", "v//vn", "v/vt/vn" as a 0-based
// index into the `count` entries read so far (negative indices are relative), or -1.
long corner_part(std::string_view tok, int part, std::size_t count) {
  std::size_t at = 0;
  for (int k = 0; k < part; ++k) {
    at = tok.find('/', at);
    if (at == std::string_view::npos) return -1;
    ++at;
  }
  std::size_t end = tok.find('/', at);
  std::string_view t = tok.substr(at, end == std::string_view::npos ? std::string_view::npos : end - at);
  long long i = 0;
  if (t.empty() || !parse_int64(t, i) || i == 0) return -1;
  if (i < 0) {
    if (i < -static_cast<long long>(count)) return -1;
    i += static_cast<long long>(count);
  } else {
    i -= 1;
  }
  return static_cast<unsigned long long>(i) < count ? long(i) : -1;
}

using ObjState = std::array<std::string_view, 4>;  // the o, g, s and usemtl statements in force

// What the rewrite takes from the source, in one walk of the grammar.
struct ObjSource {
  std::vector<std::string_view> kept;                 // statements written as they are
  std::vector<std::vector<std::string_view>> extras;  // per source vertex: tokens after x y z
  std::vector<ObjState> states;                       // distinct states, in order of first use
  std::vector<std::uint32_t> state_of_face;           // per mesh face
  // Texture coordinates (q = 0) and normals (q = 1): the values, the lines to write, and per
  // mesh face the entry of each corner (or -1).
  std::vector<std::vector<double>> lists[2];
  std::vector<std::string> list_lines[2];
  std::vector<std::array<long, 3>> corner[2];
  std::size_t dropped_l = 0;  // l and p statements
};

ObjSource scan_source(const Document& doc) {
  const char* b = reinterpret_cast<const char*>(doc.bytes.data());
  Scanner sc{b, b, b + doc.bytes.size()};
  ObjSource src;
  ObjState state;
  std::map<ObjState, std::uint32_t> state_index;
  Statement st;
  while (sc.statement(st)) {
    const std::string_view kw = st.keyword;
    const auto& a = st.args;
    if (kw == "v") {
      src.extras.emplace_back(a.begin() + std::ptrdiff_t(std::min<std::size_t>(3, a.size())), a.end());
    } else if (kw == "f") {
      auto [it, fresh] = state_index.try_emplace(state, static_cast<std::uint32_t>(src.states.size()));
      if (fresh) src.states.push_back(state);
      for (std::size_t c = 2; c < a.size(); ++c) {  // the fan (a0, a(c-1), ac)
        src.state_of_face.push_back(it->second);
        for (int q = 0; q < 2; ++q) {
          const std::size_t n = src.lists[q].size();
          src.corner[q].push_back(
              {corner_part(a[0], q + 1, n), corner_part(a[c - 1], q + 1, n), corner_part(a[c], q + 1, n)});
        }
      }
    } else if (kw == "vt" || kw == "vn") {
      const int q = kw == "vt" ? 0 : 1;
      std::vector<double> values;
      for (std::string_view t : a) {
        double x = 0;
        if (parse_double(t, x)) values.push_back(x);
      }
      src.lists[q].push_back(std::move(values));
      src.list_lines[q].emplace_back(st.text);
    } else if (kw == "l" || kw == "p") {
      ++src.dropped_l;
    } else if (kw == "o" || kw == "g" || kw == "s" || kw == "usemtl") {
      state[kw == "o" ? 0 : kw == "g" ? 1 : kw == "s" ? 2 : 3] = st.text;
    } else {
      src.kept.push_back(st.text);
    }
  }
  if (src.extras.size() != doc.welded_of_source.size() || src.state_of_face.size() != doc.mesh.num_faces())
    throw Error(doc.name, "", "internal: the OBJ file does not match its document");
  return src;
}

// Per list, per source vertex: the entry all its corners agree on (-1: none, -2: a seam).
void unique_entries(const Document& doc, const ObjSource& src, std::vector<long> (&unique_of)[2]) {
  for (int q = 0; q < 2; ++q) {
    unique_of[q].assign(src.extras.size(), -1);
    for (std::size_t f = 0; f < src.corner[q].size(); ++f)
      for (std::size_t a = 0; a < 3; ++a) {
        long& u = unique_of[q][doc.mesh.faces[3 * f + a]];
        const long e = src.corner[q][f][a];
        if (e < 0 || u == -2) continue;
        u = u == -1 || u == e ? e : -2;
      }
  }
}

// Builds the face statements of the rewrite, deciding which vt/vn entries are new.
struct ObjFaceWriter {
  const Document& doc;
  const Rewrite& r;
  ObjSource& src;
  std::vector<long> unique_of[2];
  std::map<std::vector<std::pair<long, double>>, long> made[2];  // interpolated entry -> index
  std::size_t faces_without[2] = {0, 0};
  std::vector<std::uint8_t> text;

  ObjFaceWriter(const Document& d, const Rewrite& rw, ObjSource& s) : doc(d), r(rw), src(s) {
    unique_entries(d, s, unique_of);
  }

  // The entry of list q for the corner of new vertex v in new face f (origin face of), a new
  // interpolated one if needed; -1 if a source term has no entry.
  long corner_entry(int q, std::size_t v, std::uint32_t of) {
    std::vector<std::pair<long, double>> combo;
    for (std::size_t k = r.offsets[v]; k < r.offsets[v + 1]; ++k) {
      long e = -1;
      for (std::size_t a = 0; a < 3; ++a)
        if (doc.mesh.faces[3 * std::size_t(of) + a] == r.sources[k]) e = src.corner[q][of][a];
      if (e < 0 && unique_of[q][r.sources[k]] >= 0) e = unique_of[q][r.sources[k]];  // not a seam vertex
      if (e < 0) return -1;
      combo.emplace_back(e, r.weights[k]);
    }
    if (combo.size() == 1 && combo[0].second == 1.0) return combo[0].first;
    auto [it, fresh] = made[q].try_emplace(combo, long(src.lists[q].size()));
    if (fresh) add_entry(q, combo);
    return it->second;
  }

  // Appends the interpolated entry (normals renormalized) to list q and its line.
  void add_entry(int q, const std::vector<std::pair<long, double>>& combo) {
    std::vector<double> value;
    for (const auto& [e, w] : combo) {
      const auto& from = src.lists[q][std::size_t(e)];
      if (value.size() < from.size()) value.resize(from.size(), 0.0);
      for (std::size_t k = 0; k < from.size(); ++k) value[k] += w * from[k];
    }
    if (q == 1) {  // normals stay unit vectors
      double len = 0;
      for (double x : value) len += x * x;
      len = std::sqrt(len);
      if (len > 0)
        for (double& x : value) x /= len;
    }
    std::string line = q == 0 ? "vt" : "vn";
    for (double x : value) {
      line += ' ';
      append_double(line, x);
    }
    src.lists[q].push_back(std::move(value));
    src.list_lines[q].push_back(std::move(line));
  }

  // The corners' entries of list q for new face f, or -1 for all three.
  void face_entries(int q, std::size_t f, long (&ref)[3]) {
    const std::uint32_t of = r.face_origin[f];
    for (std::size_t c = 0; c < 3; ++c) {
      ref[c] = corner_entry(q, r.faces[3 * f + c], of);
      if (ref[c] < 0) {
        bool had = false;
        for (std::size_t a = 0; a < 3; ++a) had = had || src.corner[q][of][a] >= 0;
        if (had) ++faces_without[q];
        ref[0] = ref[1] = ref[2] = -1;
        return;
      }
    }
  }

  void write_all() {
    ObjState current;
    for (std::size_t f = 0; f < r.num_faces(); ++f) {
      const ObjState& st = src.states[src.state_of_face[r.face_origin[f]]];
      for (std::size_t k = 0; k < 4; ++k)
        if (st[k] != current[k] && !st[k].empty()) {
          append_text(text, st[k]);
          text.push_back('\n');
        }
      current = st;
      long ref[2][3];
      for (int q = 0; q < 2; ++q) face_entries(q, f, ref[q]);
      text.push_back('f');
      for (std::size_t c = 0; c < 3; ++c) {
        text.push_back(' ');
        append_uint(text, std::uint64_t(r.faces[3 * f + c]) + 1);
        if (ref[0][c] < 0 && ref[1][c] < 0) continue;
        text.push_back('/');
        if (ref[0][c] >= 0) append_uint(text, std::uint64_t(ref[0][c]) + 1);
        if (ref[1][c] >= 0) {
          text.push_back('/');
          append_uint(text, std::uint64_t(ref[1][c]) + 1);
        }
      }
      text.push_back('\n');
    }
  }
};

// A kept statement on a line of its own. A comment ending in a backslash gets a space after it,
// so that no reader takes the backslash for a continuation of the next line.
void append_statement(std::vector<std::uint8_t>& o, std::string_view text) {
  append_text(o, text);
  if (!text.empty() && text.back() == '\\') o.push_back(' ');
  o.push_back('\n');
}

}  // namespace

Output rewrite_obj(const Document& doc, const Rewrite& r) {
  // 1. The source's statements, through the reader's grammar.
  ObjSource src = scan_source(doc);
  // 2. The faces first: they decide which texture coordinates and normals are new.
  ObjFaceWriter faces(doc, r, src);
  faces.write_all();
  // 3. Kept statements, the new vertices with their extra numbers, vt and vn, the faces.
  Output out;
  std::vector<std::uint8_t>& o = out.bytes;
  // A statement that content detection does not take for OBJ (an unknown one, kept) goes after
  // the vertices, so that the file written is still recognised as OBJ.
  std::vector<std::string_view> later;
  for (std::string_view k : src.kept) {
    const std::string_view body = k.substr(std::min(k.size(), k.find_first_not_of(" \t\r\v\f")));
    const std::string_view kw = body.substr(0, body.find_first_of(" \t\r\v\f\n"));
    // First: blank lines, comments, and statements whose first word, as content detection reads
    // it (up to white space), is an OBJ keyword: not "v#" nor a continuation "\\\n mtllib".
    if (body.empty() || body.front() == '#' || (!kw.empty() && opens_obj(kw))) append_statement(o, k);
    else later.push_back(k);
  }
  for (std::size_t i = 0; i < r.num_vertices(); ++i) {
    o.push_back('v');
    for (std::size_t k = 0; k < 3; ++k) {
      o.push_back(' ');
      append_double(o, r.positions[3 * i + k]);
    }
    append_extras(o, r, i, src.extras, false);
    o.push_back('\n');
  }
  for (std::string_view k : later) append_statement(o, k);
  for (int q = 0; q < 2; ++q)
    for (const std::string& l : src.list_lines[q]) append_statement(o, l);
  o.insert(o.end(), faces.text.begin(), faces.text.end());
  // 4. What was lost.
  for (int q = 0; q < 2; ++q)
    if (faces.faces_without[q] > 0)
      out.warnings.push_back(
          doc.name + ": " + std::to_string(faces.faces_without[q]) + " OBJ face(s) lose their " +
          (q == 0 ? "texture coordinates" : "normals") +
          " (a new corner is not a combination of its origin face's corners or of seamless vertices)");
  if (src.dropped_l > 0)
    out.warnings.push_back(doc.name + ": " + std::to_string(src.dropped_l) +
                           " OBJ line/point elements (l, p) are dropped by a topology change");
  return out;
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
