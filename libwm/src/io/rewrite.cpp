// wm/rewrite.hpp: the Rewrite helpers, the checks and the dispatch. Each format's rewriter is
// beside its reader (io/obj.cpp, io/off.cpp, io/stl.cpp, io/ply_rewrite.cpp, io/gltf/rewrite.cpp)
// and reads the source through the reader's grammar (io/text_rewrite.hpp).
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

}  // namespace

std::vector<std::uint32_t> source_faces(const Document& doc) {
  switch (doc.format) {
    case Format::gltf:
    case Format::glb: return io::gltf_source_faces(doc);
    case Format::stl: return io::stl_source_faces(doc);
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
  const bool gltf_family =
      (doc.format == Format::gltf || doc.format == Format::glb) && (target == Format::gltf || target == Format::glb);
  if (target == doc.format || gltf_family) {
    switch (doc.format) {
      case Format::obj: return io::rewrite_obj(doc, r);
      case Format::off: return io::rewrite_off(doc, r);
      case Format::stl: return io::rewrite_stl(doc, r);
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
