// wm/rewrite.hpp: the Rewrite helpers, the dispatch, and the OBJ, OFF and STL rewriters.
// PLY is in io/ply_rewrite.cpp, glTF in io/gltf/rewrite.cpp.
#include "wm/rewrite.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <map>
#include <string>
#include <string_view>

#include "io/formats.hpp"
#include "io/text.hpp"
#include "wm/error.hpp"

namespace wm {

namespace io {
// Defined in io/ply_rewrite.cpp and io/gltf/rewrite.cpp.
Output rewrite_ply(const Document& doc, const Rewrite& r);
Output rewrite_gltf(const Document& doc, const Rewrite& r, const WriteOptions& options);
std::vector<std::uint32_t> gltf_source_faces(const Document& doc);
}  // namespace io

std::uint32_t Rewrite::add_vertex(const std::vector<std::pair<std::uint32_t, double>>& terms, const double* position) {
  for (const auto& t : terms) {
    sources.push_back(t.first);
    weights.push_back(t.second);
  }
  offsets.push_back(static_cast<std::uint32_t>(sources.size()));
  positions.insert(positions.end(), position, position + 3);
  return static_cast<std::uint32_t>(offsets.size() - 2);
}

void Rewrite::add_face(std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t origin) {
  faces.insert(faces.end(), {a, b, c});
  face_origin.push_back(origin);
}

namespace {


// Whitespace tokens of a text.
std::vector<std::string_view> tokens_of(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    std::size_t j = i;
    while (j < s.size() && !std::isspace(static_cast<unsigned char>(s[j]))) ++j;
    if (j > i) out.push_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

// ASCII STL: number of corners of each facet, in order.
std::vector<std::size_t> ascii_stl_corners(const Document& doc) {
  std::string_view text(reinterpret_cast<const char*>(doc.bytes.data()), doc.bytes.size());
  std::vector<std::size_t> corners;
  bool in_facet = false;
  for (std::string_view t : tokens_of(text)) {
    if (t == "facet") {
      corners.push_back(0);
      in_facet = true;
    } else if (t == "endfacet") {
      in_facet = false;
    } else if (t == "vertex" && in_facet) {
      ++corners.back();
    }
  }
  return corners;
}

void check(const Document& doc, const Rewrite& r) {
  const std::size_t ns = doc.welded_of_source.size(), nv = r.num_vertices(), nf = doc.mesh.num_faces();
  if (r.offsets.empty() || r.offsets.front() != 0 || r.offsets.back() != r.sources.size() ||
      r.weights.size() != r.sources.size() || r.positions.size() != 3 * nv || r.faces.size() % 3 != 0 ||
      r.face_origin.size() != r.num_faces())
    throw Error(doc.name, "", "internal: inconsistent topology rewrite (array sizes)");
  for (std::size_t i = 0; i < nv; ++i)
    if (r.offsets[i + 1] <= r.offsets[i])
      throw Error(doc.name, "", "internal: new vertex " + std::to_string(i) + " has no source");
  for (std::uint32_t s : r.sources)
    if (s >= ns) throw Error(doc.name, "", "internal: source vertex " + std::to_string(s) + " out of range");
  for (std::uint32_t v : r.faces)
    if (v >= nv) throw Error(doc.name, "", "internal: face vertex " + std::to_string(v) + " out of range");
  for (std::uint32_t o : r.face_origin)
    if (o >= nf) throw Error(doc.name, "", "internal: origin face " + std::to_string(o) + " out of range");
  io::require_finite(r.positions, doc.name);
}

// The source term with the largest weight (the first of equals).
std::uint32_t dominant(const Rewrite& r, std::size_t i) {
  std::size_t best = r.offsets[i];
  for (std::size_t k = r.offsets[i] + 1; k < r.offsets[i + 1]; ++k)
    if (r.weights[k] > r.weights[best]) best = k;
  return r.sources[best];
}

// Σ w·value over the terms of vertex i, `value(s)` giving the old value; `integer` rounds.
template <class F>
double interpolate(const Rewrite& r, std::size_t i, F value) {
  double sum = 0;
  for (std::size_t k = r.offsets[i]; k < r.offsets[i + 1]; ++k) sum += r.weights[k] * value(r.sources[k]);
  return sum;
}

bool integer_token(std::string_view t) {
  for (char c : t)
    if (c == '.' || c == 'e' || c == 'E' || c == 'n' || c == 'N' || c == 'i' || c == 'I') return false;
  return true;
}

void append(std::vector<std::uint8_t>& o, std::string_view s) { o.insert(o.end(), s.begin(), s.end()); }
void append_uint(std::vector<std::uint8_t>& o, std::uint64_t v) { append(o, std::to_string(v)); }

// Extra numbers of a vertex line, interpolated per column (with `round_integers`, rounded if
// every source token of the column is an integer: OFF's 0-255 colours; OBJ colours are always
// 0-1 reals); a column missing in a source is taken from the dominant source.
void append_extras(std::vector<std::uint8_t>& o, const Rewrite& r, std::size_t i,
                   const std::vector<std::vector<std::string_view>>& extras, bool round_integers) {
  const std::vector<std::string_view>& dom = extras[dominant(r, i)];
  for (std::size_t c = 0; c < dom.size(); ++c) {
    bool ok = true, integer = true;
    for (std::size_t k = r.offsets[i]; k < r.offsets[i + 1]; ++k) {
      const auto& e = extras[r.sources[k]];
      double x;
      if (c >= e.size() || !io::parse_double(e[c], x)) ok = false;
      else if (!integer_token(e[c])) integer = false;
    }
    o.push_back(' ');
    if (!ok) {
      append(o, dom[c]);
      continue;
    }
    double v = interpolate(r, i, [&](std::uint32_t s) {
      double x = 0;
      io::parse_double(extras[s][c], x);
      return x;
    });
    if (integer && round_integers) append(o, std::to_string(static_cast<long long>(std::llround(v))));
    else io::append_double(o, v);
  }
}

// ---- OBJ ----------------------------------------------------------------------------------

// The vt or vn part of a corner token "v", "v/vt", "v//vn", "v/vt/vn" as a 0-based index into
// `count` entries read so far (negative indices are relative), or -1.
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
  if (t.empty() || !io::parse_int64(t, i) || i == 0) return -1;
  if (i < 0) i += static_cast<long long>(count);
  else i -= 1;
  return i >= 0 && static_cast<unsigned long long>(i) < count ? long(i) : -1;
}

Output rewrite_obj(const Document& doc, const Rewrite& r) {
  std::string_view text(reinterpret_cast<const char*>(doc.bytes.data()), doc.bytes.size());
  std::vector<std::string> kept;                       // statements written as they are
  std::vector<std::vector<std::string_view>> extras;   // per source vertex
  std::vector<std::array<std::string, 4>> states;      // distinct o, g, s, usemtl states
  std::vector<std::uint32_t> state_of_face;            // per mesh face
  std::array<std::string, 4> state;
  std::map<std::array<std::string, 4>, std::uint32_t> state_index;
  // Texture coordinates and normals: the lists, and per mesh face the index of each corner's
  // (or -1), so that a new corner can reuse or interpolate the values of its origin face.
  std::vector<std::vector<double>> lists[2];
  std::vector<std::string> list_lines[2];
  std::vector<std::array<long, 3>> corner[2];
  std::size_t dropped_l = 0;
  std::vector<std::string> lines;
  {
    std::size_t i = 0;
    std::string cur;
    while (i < text.size()) {
      std::size_t j = text.find('\n', i);
      if (j == std::string_view::npos) j = text.size();
      std::string_view line = text.substr(i, j - i);
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      i = j + 1;
      if (!line.empty() && line.back() == '\\') {
        cur.append(line.substr(0, line.size() - 1));
        cur.push_back(' ');
        continue;
      }
      cur.append(line);
      lines.push_back(std::move(cur));
      cur.clear();
    }
    if (!cur.empty()) lines.push_back(std::move(cur));
  }
  for (const std::string& line : lines) {
    std::string_view body(line);
    const std::size_t hash = body.find('#');
    auto tok = tokens_of(hash == std::string_view::npos ? body : body.substr(0, hash));
    if (tok.empty()) {
      kept.push_back(line);
      continue;
    }
    const std::string_view kw = tok[0];
    if (kw == "v") {
      extras.emplace_back(tok.begin() + std::min<std::size_t>(4, tok.size()), tok.end());
    } else if (kw == "f") {
      auto [it, fresh] = state_index.try_emplace(state, static_cast<std::uint32_t>(states.size()));
      if (fresh) states.push_back(state);
      for (std::size_t c = 3; c < tok.size(); ++c) {
        state_of_face.push_back(it->second);
        for (int q = 0; q < 2; ++q)
          corner[q].push_back({corner_part(tok[1], q + 1, lists[q].size()), corner_part(tok[c - 1], q + 1, lists[q].size()),
                               corner_part(tok[c], q + 1, lists[q].size())});
      }
    } else if (kw == "vt" || kw == "vn") {
      const int q = kw == "vt" ? 0 : 1;
      std::vector<double> values;
      for (std::size_t k = 1; k < tok.size(); ++k) {
        double x = 0;
        if (io::parse_double(tok[k], x)) values.push_back(x);
      }
      lists[q].push_back(std::move(values));
      list_lines[q].push_back(line);
    } else if (kw == "l" || kw == "p") {
      ++dropped_l;
    } else if (kw == "o" || kw == "g" || kw == "s" || kw == "usemtl") {
      const int slot = kw == "o" ? 0 : kw == "g" ? 1 : kw == "s" ? 2 : 3;
      state[std::size_t(slot)] = line;
    } else {
      kept.push_back(line);
    }
  }
  if (extras.size() != doc.welded_of_source.size() || state_of_face.size() != doc.mesh.num_faces())
    throw Error(doc.name, "", "internal: the OBJ file does not match its document");

  // A vertex's entry when all its corners agree on one (-2: they differ, a seam; -1: none).
  std::vector<long> unique_of[2];
  for (int q = 0; q < 2; ++q) {
    unique_of[q].assign(extras.size(), -1);
    for (std::size_t f = 0; f < corner[q].size(); ++f)
      for (std::size_t a = 0; a < 3; ++a) {
        long& u = unique_of[q][doc.mesh.faces[3 * f + a]];
        const long e = corner[q][f][a];
        if (e < 0 || u == -2) continue;
        u = u == -1 || u == e ? e : -2;
      }
  }

  // Faces first (into a buffer): they decide which texture coordinates and normals are new.
  std::vector<std::uint8_t> faces_text;
  std::size_t faces_without[2] = {0, 0};
  std::map<std::vector<std::pair<long, double>>, long> made[2];  // interpolated entry -> index
  std::array<std::string, 4> current;
  for (std::size_t f = 0; f < r.num_faces(); ++f) {
    const std::uint32_t of = r.face_origin[f];
    const auto& st = states[state_of_face[of]];
    for (std::size_t k = 0; k < 4; ++k)
      if (st[k] != current[k] && !st[k].empty()) {
        append(faces_text, st[k]);
        faces_text.push_back('\n');
      }
    current = st;
    // Per list: every corner's entry, or none for the whole face.
    long ref[2][3];
    for (int q = 0; q < 2; ++q) {
      bool ok = true;
      for (int c = 0; c < 3 && ok; ++c) {
        const std::size_t v = r.faces[3 * f + std::size_t(c)];
        std::vector<std::pair<long, double>> combo;
        for (std::size_t k = r.offsets[v]; k < r.offsets[v + 1] && ok; ++k) {
          long e = -1;
          for (int a = 0; a < 3; ++a)
            if (doc.mesh.faces[3 * std::size_t(of) + std::size_t(a)] == r.sources[k]) e = corner[q][of][std::size_t(a)];
          if (e < 0 && unique_of[q][r.sources[k]] >= 0) e = unique_of[q][r.sources[k]];  // not a seam vertex
          if (e < 0) ok = false;
          else combo.emplace_back(e, r.weights[k]);
        }
        if (!ok) break;
        if (combo.size() == 1 && combo[0].second == 1.0) {
          ref[q][c] = combo[0].first;
          continue;
        }
        auto [it, fresh] = made[q].try_emplace(combo, long(lists[q].size()));
        if (fresh) {
          std::vector<double> value;
          for (const auto& [e, w] : combo) {
            const auto& src = lists[q][std::size_t(e)];
            if (value.size() < src.size()) value.resize(src.size(), 0.0);
            for (std::size_t k = 0; k < src.size(); ++k) value[k] += w * src[k];
          }
          if (q == 1) {  // normals stay unit vectors
            double len = 0;
            for (double x : value) len += x * x;
            len = std::sqrt(len);
            if (len > 0)
              for (double& x : value) x /= len;
          }
          lists[q].push_back(value);
          std::string l = q == 0 ? "vt" : "vn";
          for (double x : value) {
            std::vector<std::uint8_t> num;
            io::append_double(num, x);
            l += " " + std::string(num.begin(), num.end());
          }
          list_lines[q].push_back(l);
        }
        ref[q][c] = it->second;
      }
      if (!ok) {
        for (int c = 0; c < 3; ++c) ref[q][c] = -1;
        bool had = false;
        for (int a = 0; a < 3; ++a) had = had || corner[q][of][std::size_t(a)] >= 0;
        if (had) ++faces_without[q];
      }
    }
    faces_text.push_back('f');
    for (int c = 0; c < 3; ++c) {
      faces_text.push_back(' ');
      append_uint(faces_text, std::uint64_t(r.faces[3 * f + std::size_t(c)]) + 1);
      if (ref[0][c] >= 0 || ref[1][c] >= 0) {
        faces_text.push_back('/');
        if (ref[0][c] >= 0) append_uint(faces_text, std::uint64_t(ref[0][c]) + 1);
        if (ref[1][c] >= 0) {
          faces_text.push_back('/');
          append_uint(faces_text, std::uint64_t(ref[1][c]) + 1);
        }
      }
    }
    faces_text.push_back('\n');
  }

  Output out;
  std::vector<std::uint8_t>& o = out.bytes;
  for (const std::string& k : kept) {
    append(o, k);
    o.push_back('\n');
  }
  for (std::size_t i = 0; i < r.num_vertices(); ++i) {
    o.push_back('v');
    for (int k = 0; k < 3; ++k) {
      o.push_back(' ');
      io::append_double(o, r.positions[3 * i + std::size_t(k)]);
    }
    append_extras(o, r, i, extras, false);
    o.push_back('\n');
  }
  for (int q = 0; q < 2; ++q)
    for (const std::string& l : list_lines[q]) {
      append(o, l);
      o.push_back('\n');
    }
  o.insert(o.end(), faces_text.begin(), faces_text.end());
  for (int q = 0; q < 2; ++q)
    if (faces_without[q] > 0)
      out.warnings.push_back(doc.name + ": " + std::to_string(faces_without[q]) + " OBJ face(s) lose their " +
                             (q == 0 ? "texture coordinates" : "normals") +
                             " (a new corner is not a combination of its origin face's corners or of seamless vertices)");
  if (dropped_l > 0)
    out.warnings.push_back(doc.name + ": " + std::to_string(dropped_l) +
                           " OBJ line/point elements (l, p) are dropped by a topology change");
  return out;
}

// ---- OFF ----------------------------------------------------------------------------------

Output rewrite_off(const Document& doc, const Rewrite& r) {
  std::string_view text(reinterpret_cast<const char*>(doc.bytes.data()), doc.bytes.size());
  std::vector<std::vector<std::string_view>> rows;  // meaningful lines, tokens
  std::size_t i = 0;
  while (i < text.size()) {
    std::size_t j = text.find('\n', i);
    if (j == std::string_view::npos) j = text.size();
    std::string_view line = text.substr(i, j - i);
    i = j + 1;
    const std::size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    auto tok = tokens_of(line);
    if (!tok.empty()) rows.push_back(std::move(tok));
  }
  const std::size_t ns = doc.welded_of_source.size();
  if (rows.empty()) throw Error(doc.name, "", "internal: empty OFF");
  std::string keyword(rows[0][0]);
  std::size_t row = 1;
  if (rows[0].size() == 1) ++row;  // the counts are on their own line
  std::vector<std::vector<std::string_view>> extras(ns);
  for (std::size_t v = 0; v < ns; ++v, ++row) {
    if (row >= rows.size() || rows[row].size() < 3) throw Error(doc.name, "", "internal: OFF vertex rows");
    extras[v].assign(rows[row].begin() + 3, rows[row].end());
  }
  // Face rows: colour tokens after the indices, one entry per triangle of the fan.
  std::vector<std::vector<std::string_view>> face_extra;
  for (; row < rows.size() && face_extra.size() < doc.mesh.num_faces(); ++row) {
    long long ln = 0;
    io::parse_int64(rows[row][0], ln);
    const std::size_t n = ln < 0 ? 0 : std::size_t(ln);
    if (n < 3 || n + 1 > rows[row].size()) throw Error(doc.name, "", "internal: OFF face rows");
    std::vector<std::string_view> colour(rows[row].begin() + std::ptrdiff_t(n + 1), rows[row].end());
    for (std::size_t t = 2; t < n; ++t) face_extra.push_back(colour);
  }
  if (face_extra.size() != doc.mesh.num_faces()) throw Error(doc.name, "", "internal: OFF face count");

  Output out;
  std::vector<std::uint8_t>& o = out.bytes;
  append(o, keyword);
  o.push_back('\n');
  append_uint(o, r.num_vertices());
  o.push_back(' ');
  append_uint(o, r.num_faces());
  append(o, " 0\n");
  for (std::size_t v = 0; v < r.num_vertices(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (k) o.push_back(' ');
      io::append_double(o, r.positions[3 * v + std::size_t(k)]);
    }
    append_extras(o, r, v, extras, true);
    o.push_back('\n');
  }
  for (std::size_t f = 0; f < r.num_faces(); ++f) {
    o.push_back('3');
    for (int k = 0; k < 3; ++k) {
      o.push_back(' ');
      append_uint(o, r.faces[3 * f + std::size_t(k)]);
    }
    for (std::string_view t : face_extra[r.face_origin[f]]) {
      o.push_back(' ');
      append(o, t);
    }
    o.push_back('\n');
  }
  return out;
}

// ---- STL ----------------------------------------------------------------------------------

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

Output rewrite_stl(const Document& doc, const Rewrite& r) {
  Output out;
  std::vector<std::uint8_t>& o = out.bytes;
  const std::vector<std::uint8_t>& d = doc.bytes;
  if (io::is_binary_stl(d)) {
    if (d.size() < 84) throw Error(doc.name, "", "internal: short STL");
    o.assign(d.begin(), d.begin() + 80);
    if (r.num_faces() > 0xFFFFFFFFull) throw OutputError(doc.name, "", "too many facets for a binary STL");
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
      for (int c = 0; c < 3; ++c)
        for (int k = 0; k < 3; ++k) put(r.positions[3 * std::size_t(r.faces[3 * f + std::size_t(c)]) + std::size_t(k)]);
      const std::size_t at = 84 + 50 * std::size_t(r.face_origin[f]) + 48;  // binary facet = mesh face
      o.push_back(at + 1 < d.size() ? d[at] : 0);
      o.push_back(at + 1 < d.size() ? d[at + 1] : 0);
    }
    return out;
  }
  // ASCII: "solid NAME" as in the source.
  std::string_view text(reinterpret_cast<const char*>(d.data()), d.size());
  std::size_t s = text.find("solid");
  std::size_t e = text.find('\n', s);
  std::string_view first = text.substr(s, e == std::string_view::npos ? std::string_view::npos : e - s);
  if (!first.empty() && first.back() == '\r') first.remove_suffix(1);
  std::string_view name = first.substr(5);
  while (!name.empty() && std::isspace(static_cast<unsigned char>(name.front()))) name.remove_prefix(1);
  append(o, first);
  o.push_back('\n');
  for (std::size_t f = 0; f < r.num_faces(); ++f) {
    append(o, "facet normal");
    for (double x : facet_normal(r, f)) {
      o.push_back(' ');
      io::append_double(o, x);
    }
    append(o, "\n outer loop\n");
    for (int c = 0; c < 3; ++c) {
      append(o, "  vertex");
      for (int k = 0; k < 3; ++k) {
        o.push_back(' ');
        io::append_double(o, r.positions[3 * std::size_t(r.faces[3 * f + std::size_t(c)]) + std::size_t(k)]);
      }
      o.push_back('\n');
    }
    append(o, " endloop\nendfacet\n");
  }
  append(o, "endsolid ");
  append(o, name);
  o.push_back('\n');
  return out;
}

}  // namespace

std::vector<std::uint32_t> source_faces(const Document& doc) {
  switch (doc.format) {
    case Format::gltf:
    case Format::glb: return io::gltf_source_faces(doc);
    case Format::stl: {
      std::vector<std::uint32_t> out;
      out.reserve(doc.mesh.faces.size());
      if (io::is_binary_stl(doc.bytes)) {
        for (std::uint32_t i = 0; i < doc.mesh.faces.size(); ++i) out.push_back(i);
      } else {
        std::uint32_t first = 0;
        for (std::size_t n : ascii_stl_corners(doc)) {
          for (std::size_t t = 1; t + 1 < n; ++t)
            out.insert(out.end(), {first, first + std::uint32_t(t), first + std::uint32_t(t + 1)});
          first += static_cast<std::uint32_t>(n);
        }
      }
      if (out.size() != doc.mesh.faces.size()) throw Error(doc.name, "", "internal: STL facets do not match");
      return out;
    }
    default: return doc.mesh.faces;
  }
}

std::vector<double> source_positions(const Document& doc) {
  std::vector<double> p(3 * doc.welded_of_source.size());
  for (std::size_t s = 0; s < doc.welded_of_source.size(); ++s)
    for (std::size_t k = 0; k < 3; ++k) p[3 * s + k] = doc.mesh.positions[3 * std::size_t(doc.welded_of_source[s]) + k];
  return p;
}

Rewrite identity_rewrite(const Document& doc) {
  Rewrite r;
  const std::size_t ns = doc.welded_of_source.size();
  r.offsets.resize(ns + 1);
  r.sources.resize(ns);
  r.weights.assign(ns, 1.0);
  for (std::size_t s = 0; s < ns; ++s) {
    r.offsets[s + 1] = static_cast<std::uint32_t>(s + 1);
    r.sources[s] = static_cast<std::uint32_t>(s);
  }
  r.positions = source_positions(doc);
  r.faces = source_faces(doc);
  r.face_origin.resize(r.num_faces());
  for (std::size_t f = 0; f < r.face_origin.size(); ++f) r.face_origin[f] = static_cast<std::uint32_t>(f);
  return r;
}

Output rewrite_document(const Document& doc, const Rewrite& r, const WriteOptions& options) {
  check(doc, r);
  const Format target = options.format == Format::unknown ? doc.format : options.format;
  const bool gltf_family = (doc.format == Format::gltf || doc.format == Format::glb) &&
                           (target == Format::gltf || target == Format::glb);
  if (target == doc.format || gltf_family) {
    switch (doc.format) {
      case Format::obj: return rewrite_obj(doc, r);
      case Format::off: return rewrite_off(doc, r);
      case Format::stl: return rewrite_stl(doc, r);
      case Format::ply: return io::rewrite_ply(doc, r);
      case Format::gltf:
      case Format::glb: {
        WriteOptions o = options;
        o.format = target;
        return io::rewrite_gltf(doc, r, o);
      }
      default: break;
    }
  }
  // Another family: the welded result (exact positions) alone.
  Mesh m;
  std::map<std::array<double, 3>, std::uint32_t> weld;
  std::vector<std::uint32_t> of(r.num_vertices());
  for (std::size_t v = 0; v < r.num_vertices(); ++v) {
    std::array<double, 3> p = {r.positions[3 * v] + 0.0, r.positions[3 * v + 1] + 0.0, r.positions[3 * v + 2] + 0.0};
    auto [it, fresh] = weld.try_emplace(p, static_cast<std::uint32_t>(m.num_vertices()));
    if (fresh) m.positions.insert(m.positions.end(), p.begin(), p.end());
    of[v] = it->second;
  }
  for (std::size_t f = 0; f < r.num_faces(); ++f) {
    const std::uint32_t a = of[r.faces[3 * f]], b = of[r.faces[3 * f + 1]], c = of[r.faces[3 * f + 2]];
    if (a != b && b != c && a != c) m.faces.insert(m.faces.end(), {a, b, c});
  }
  Output out = write_mesh(m, target);
  out.warnings.push_back(std::string("converting ") + format_name(doc.format) + " to " + format_name(target) +
                         ": only positions and faces are written");
  return out;
}

}  // namespace wm
