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
#include "io/text_rewrite.hpp"
#include "wm/error.hpp"

namespace wm {

namespace io {
// The source term with the largest weight (the first of equals).
std::uint32_t dominant_source(const Rewrite& r, std::size_t i) {
  std::size_t best = r.offsets[i];
  for (std::size_t k = r.offsets[i] + 1; k < r.offsets[i + 1]; ++k)
    if (r.weights[k] > r.weights[best]) best = k;
  return r.sources[best];
}

// Σ w·value over the terms of vertex i, `value(s)` giving the old value; `integer` rounds.
namespace {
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

}  // namespace

void append_text(std::vector<std::uint8_t>& o, std::string_view s) { o.insert(o.end(), s.begin(), s.end()); }
void append_uint(std::vector<std::uint8_t>& o, std::uint64_t v) { append_text(o, std::to_string(v)); }

// Extra numbers of a vertex line, interpolated per column (with `round_integers`, rounded if
// every source token of the column is an integer: OFF's 0-255 colours; OBJ colours are always
// 0-1 reals); a column missing in a source is taken from the dominant source.
void append_extras(std::vector<std::uint8_t>& o, const Rewrite& r, std::size_t i,
                   const std::vector<std::vector<std::string_view>>& extras, bool round_integers) {
  const std::vector<std::string_view>& dom = extras[dominant_source(r, i)];
  for (std::size_t c = 0; c < dom.size(); ++c) {
    bool ok = true, integer = true;
    for (std::size_t k = r.offsets[i]; k < r.offsets[i + 1]; ++k) {
      const auto& e = extras[r.sources[k]];
      double x;
      if (c >= e.size() || !parse_double(e[c], x)) ok = false;
      else if (!integer_token(e[c])) integer = false;
    }
    o.push_back(' ');
    if (!ok) {
      append_text(o, dom[c]);
      continue;
    }
    double v = interpolate(r, i, [&](std::uint32_t s) {
      double x = 0;
      parse_double(extras[s][c], x);
      return x;
    });
    if (integer && round_integers) append_text(o, std::to_string(static_cast<long long>(std::llround(v))));
    else append_double(o, v);
  }
}


// Defined in io/gltf/rewrite.cpp.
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
  io::append_text(o, keyword);
  o.push_back('\n');
  io::append_uint(o, r.num_vertices());
  o.push_back(' ');
  io::append_uint(o, r.num_faces());
  io::append_text(o, " 0\n");
  for (std::size_t v = 0; v < r.num_vertices(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (k) o.push_back(' ');
      io::append_double(o, r.positions[3 * v + std::size_t(k)]);
    }
    io::append_extras(o, r, v, extras, true);
    o.push_back('\n');
  }
  for (std::size_t f = 0; f < r.num_faces(); ++f) {
    o.push_back('3');
    for (int k = 0; k < 3; ++k) {
      o.push_back(' ');
      io::append_uint(o, r.faces[3 * f + std::size_t(k)]);
    }
    for (std::string_view t : face_extra[r.face_origin[f]]) {
      o.push_back(' ');
      io::append_text(o, t);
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
  io::append_text(o, first);
  o.push_back('\n');
  for (std::size_t f = 0; f < r.num_faces(); ++f) {
    io::append_text(o, "facet normal");
    for (double x : facet_normal(r, f)) {
      o.push_back(' ');
      io::append_double(o, x);
    }
    io::append_text(o, "\n outer loop\n");
    for (int c = 0; c < 3; ++c) {
      io::append_text(o, "  vertex");
      for (int k = 0; k < 3; ++k) {
        o.push_back(' ');
        io::append_double(o, r.positions[3 * std::size_t(r.faces[3 * f + std::size_t(c)]) + std::size_t(k)]);
      }
      o.push_back('\n');
    }
    io::append_text(o, " endloop\nendfacet\n");
  }
  io::append_text(o, "endsolid ");
  io::append_text(o, name);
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
      case Format::obj: return io::rewrite_obj(doc, r);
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
