// wm/rewrite.hpp for PLY: the file re-serialized in its own encoding with a new vertex element
// (every scalar property interpolated, integers rounded and clamped to their type, list
// properties copied from the weight-dominant source) and a new face element (triangles; the face
// element's other properties copied from the origin face). A tristrips element is folded into
// the faces. Comments, obj_info and every other element are kept. The reader (io/ply.cpp) has
// already validated the document, so a mismatch here is an internal error.
#include <charconv>
#include <cmath>
#include <cstring>
#include <string>
#include <string_view>

#include "io/formats.hpp"
#include "io/text.hpp"
#include "io/text_rewrite.hpp"
#include "wm/error.hpp"
#include "wm/rewrite.hpp"

namespace wm::io {
namespace {

using Ty = PlyType;
bool type_of(std::string_view n, Ty& t) { return ply_type_from_name(n, t); }
std::size_t size_of(Ty t) {
  switch (t) {
    case Ty::i8: case Ty::u8: return 1;
    case Ty::i16: case Ty::u16: return 2;
    case Ty::i32: case Ty::u32: case Ty::f32: return 4;
    case Ty::f64: return 8;
  }
  return 0;
}
bool is_int(Ty t) { return t != Ty::f32 && t != Ty::f64; }
void range_of(Ty t, double& lo, double& hi) {
  switch (t) {
    case Ty::i8: lo = -128; hi = 127; break;
    case Ty::u8: lo = 0; hi = 255; break;
    case Ty::i16: lo = -32768; hi = 32767; break;
    case Ty::u16: lo = 0; hi = 65535; break;
    case Ty::i32: lo = -2147483648.0; hi = 2147483647.0; break;
    case Ty::u32: lo = 0; hi = 4294967295.0; break;
    default: lo = -HUGE_VAL; hi = HUGE_VAL; break;
  }
}

struct Prop {
  std::string name;
  bool list = false;
  Ty count_type = Ty::u8, type = Ty::f32;
  std::size_t header_line = 0;
};
struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Prop> props;
  std::size_t header_line = 0;
  // Items: the values of item i are vals[start[i] .. start[i+1]) (a list: its count, then its values).
  std::vector<double> vals;
  std::vector<std::size_t> start{0};
  int find(const char* n) const {
    for (std::size_t i = 0; i < props.size(); ++i)
      if (props[i].name == n) return int(i);
    return -1;
  }
};

struct Ply {
  int encoding = 0;  // 0 ascii, 1 little, 2 big
  std::vector<std::string> header;  // lines, without newline
  std::vector<Element> elements;
};

struct Reader {
  const Document& doc;
  const std::uint8_t* p;
  const std::uint8_t* end;
  bool big;
  [[noreturn]] void fail() { throw Error(doc.name, "", "internal: the PLY file does not match its document"); }
  double binary(Ty t) {
    const std::size_t n = size_of(t);
    if (std::size_t(end - p) < n) fail();
    std::uint8_t b[8];
    for (std::size_t k = 0; k < n; ++k) b[k] = big ? p[n - 1 - k] : p[k];
    p += n;
    switch (t) {
      case Ty::i8: return double(std::int8_t(b[0]));
      case Ty::u8: return double(b[0]);
      case Ty::i16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
      case Ty::u16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
      case Ty::i32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
      case Ty::u32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
      case Ty::f32: { float v; std::memcpy(&v, b, 4); return double(v); }
      case Ty::f64: { double v; std::memcpy(&v, b, 8); return v; }
    }
    return 0;
  }
  double ascii() {
    while (p < end && std::isspace(*p)) ++p;
    const std::uint8_t* s = p;
    while (p < end && !std::isspace(*p)) ++p;
    double v;
    if (p == s || !parse_double(std::string_view(reinterpret_cast<const char*>(s), std::size_t(p - s)), v)) fail();
    return v;
  }
  double value(Ty t) { return big || encoding_binary ? binary(t) : ascii(); }
  bool encoding_binary = false;
};

Ply parse(const Document& doc) {
  Ply ply;
  const std::uint8_t* b = doc.bytes.data();
  const std::uint8_t* end = b + doc.bytes.size();
  const std::uint8_t* p = b;
  for (;;) {
    if (p == end) throw Error(doc.name, "", "internal: PLY header");
    const std::uint8_t* s = p;
    while (p < end && *p != '\n') ++p;
    std::string line(reinterpret_cast<const char*>(s), std::size_t(p - s));
    if (p < end) ++p;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::vector<std::string> tok;
    {
      std::size_t i = 0;
      while (i < line.size()) {
        // The reader's header grammar (io/ply.cpp parse_header): space, tab and CR separate.
        auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
        while (i < line.size() && blank(line[i])) ++i;
        std::size_t j = i;
        while (j < line.size() && !blank(line[j])) ++j;
        if (j > i) tok.push_back(line.substr(i, j - i));
        i = j;
      }
    }
    const std::size_t at = ply.header.size();
    ply.header.push_back(line);
    if (tok.empty()) continue;
    if (tok[0] == "end_header") break;
    if (tok[0] == "format" && tok.size() >= 2)
      ply.encoding = tok[1] == "ascii" ? 0 : tok[1] == "binary_little_endian" ? 1 : 2;
    if (tok[0] == "element" && tok.size() == 3) {
      Element e;
      e.name = tok[1];
      auto r = std::from_chars(tok[2].data(), tok[2].data() + tok[2].size(), e.count);
      if (r.ec != std::errc() || r.ptr != tok[2].data() + tok[2].size()) throw Error(doc.name, "", "internal: PLY count");
      e.header_line = at;
      ply.elements.push_back(std::move(e));
    }
    if (tok[0] == "property" && !ply.elements.empty()) {
      Prop pr;
      pr.header_line = at;
      if (tok.size() == 5 && tok[1] == "list") {
        pr.list = true;
        if (!type_of(tok[2], pr.count_type) || !type_of(tok[3], pr.type)) throw Error(doc.name, "", "internal: PLY type");
        pr.name = tok[4];
      } else if (tok.size() == 3) {
        if (!type_of(tok[1], pr.type)) throw Error(doc.name, "", "internal: PLY type");
        pr.name = tok[2];
      }
      ply.elements.back().props.push_back(pr);
    }
  }
  Reader rd{doc, p, end, ply.encoding == 2};
  rd.encoding_binary = ply.encoding != 0;
  for (Element& e : ply.elements) {
    // Bounded by the data: every value takes at least one byte (or one token).
    if (e.count > doc.bytes.size()) rd.fail();
    e.start.reserve(std::size_t(e.count) + 1);
    for (std::uint64_t i = 0; i < e.count; ++i) {
      for (const Prop& pr : e.props) {
        if (pr.list) {
          const double n = rd.value(pr.count_type);
          if (n < 0 || n > double(end - rd.p)) rd.fail();
          e.vals.push_back(n);
          for (std::size_t k = 0; k < std::size_t(n); ++k) e.vals.push_back(rd.value(pr.type));
        } else {
          e.vals.push_back(rd.value(pr.type));
        }
      }
      e.start.push_back(e.vals.size());
    }
  }
  return ply;
}

void put_binary(std::vector<std::uint8_t>& o, Ty t, double v, bool big) {
  std::uint8_t b[8];
  const std::size_t n = size_of(t);
  switch (t) {
    case Ty::i8: { auto x = std::int8_t(v); std::memcpy(b, &x, 1); break; }
    case Ty::u8: { auto x = std::uint8_t(v); std::memcpy(b, &x, 1); break; }
    case Ty::i16: { auto x = std::int16_t(v); std::memcpy(b, &x, 2); break; }
    case Ty::u16: { auto x = std::uint16_t(v); std::memcpy(b, &x, 2); break; }
    case Ty::i32: { auto x = std::int32_t(v); std::memcpy(b, &x, 4); break; }
    case Ty::u32: { auto x = std::uint32_t(v); std::memcpy(b, &x, 4); break; }
    case Ty::f32: { auto x = float(v); std::memcpy(b, &x, 4); break; }
    case Ty::f64: std::memcpy(b, &v, 8); break;
  }
  for (std::size_t k = 0; k < n; ++k) o.push_back(big ? b[n - 1 - k] : b[k]);
}

void put_ascii(std::vector<std::uint8_t>& o, Ty t, double v) {
  char buf[64];
  std::to_chars_result r;
  if (is_int(t)) r = std::to_chars(buf, buf + sizeof buf, static_cast<long long>(v));
  else if (t == Ty::f32) r = std::to_chars(buf, buf + sizeof buf, static_cast<float>(v));
  else r = std::to_chars(buf, buf + sizeof buf, v);
  o.insert(o.end(), buf, r.ptr);
}

// Rounds and range-checks a value for type t.
double fit(Ty t, double v, const Document& doc, const std::string& what) {
  if (is_int(t)) {
    double lo, hi;
    range_of(t, lo, hi);
    v = std::round(v);
    if (!(v >= lo && v <= hi))
      throw OutputError(doc.name, what, "the new value " + std::to_string(v) + " does not fit the declared type");
  } else if (t == Ty::f32 && !std::isfinite(float(v))) {
    throw OutputError(doc.name, what, "the new value is not finite as a 32-bit float");
  }
  return v;
}

std::string type_name(Ty t) {
  static const char* const n[] = {"char", "uchar", "short", "ushort", "int", "uint", "float", "double"};
  return n[int(t)];
}

}  // namespace

namespace {

constexpr std::size_t kFromStrip = std::size_t(-1);

// Offset in e.vals of property k of item i.
std::size_t prop_at(const Element& e, std::size_t i, std::size_t k) {
  std::size_t at = e.start[i];
  for (std::size_t q = 0; q < k; ++q) at += e.props[q].list ? 1 + std::size_t(e.vals[at]) : 1;
  return at;
}

int index_list_of(const Element& e) {
  int li = e.find("vertex_indices");
  return li < 0 ? e.find("vertex_index") : li;
}

// The rewrite of one PLY document, as named steps (rewrite_ply below lists them).
struct PlyRewriter {
  const Document& doc;
  const Rewrite& r;
  Ply ply;
  int vi = -1, fi = -1;                  // the vertex and face elements
  const Element* old_face = nullptr;     // the source's face element, if any
  Element fe;                            // the new face element's declaration
  int li = -1;                           // its index list
  std::vector<std::size_t> face_item;    // mesh face -> item of the face element, or kFromStrip
  bool binary = false, big = false;
  Output out;

  PlyRewriter(const Document& d, const Rewrite& rw) : doc(d), r(rw), ply(parse(d)) {}

  const Element& vertex_element() const { return ply.elements[std::size_t(vi)]; }

  // 1. Which elements are the vertices and the faces.
  void locate_elements() {
    for (std::size_t e = 0; e < ply.elements.size(); ++e) {
      if (ply.elements[e].name == "vertex") vi = int(e);
      if (ply.elements[e].name == "face") fi = int(e);
    }
    if (vi < 0) throw Error(doc.name, "", "internal: PLY without vertex element");
    if (vertex_element().count != doc.welded_of_source.size()) throw Error(doc.name, "", "internal: PLY vertex count");
    if (fi >= 0) old_face = &ply.elements[std::size_t(fi)];
    binary = ply.encoding != 0;
    big = ply.encoding == 2;
  }

  // 2. Mesh face -> the face item it comes from (kFromStrip: a triangle of a strip), in the
  // reader's order: polygons as fans, strips without their joining triangles.
  void map_faces() {
    for (const Element& e : ply.elements) {
      const bool face = e.name == "face", strips = e.name == "tristrips";
      if (!face && !strips) continue;
      const int list = index_list_of(e);
      if (list < 0) throw Error(doc.name, "", "internal: PLY face list");
      for (std::size_t i = 0; i < e.count; ++i) {
        const std::size_t at = prop_at(e, i, std::size_t(list));
        const std::size_t n = std::size_t(e.vals[at]);
        const double* idx = &e.vals[at + 1];
        if (face) {
          for (std::size_t t = 2; t < n; ++t) face_item.push_back(i);
          continue;
        }
        std::size_t s0 = 0;
        for (std::size_t j = 0; j <= n; ++j) {
          if (j < n && idx[j] >= 0) continue;
          for (std::size_t q = s0; q + 2 < j; ++q)
            if (idx[q] != idx[q + 1] && idx[q + 1] != idx[q + 2] && idx[q] != idx[q + 2]) face_item.push_back(kFromStrip);
          s0 = j + 1;
        }
      }
    }
    if (face_item.size() != doc.mesh.num_faces()) throw Error(doc.name, "", "internal: PLY face count");
  }

  // 3. The new face element: the old one's declaration (index type widened when needed), or a
  // plain one.
  void declare_faces() {
    if (old_face) {
      fe = *old_face;
      li = index_list_of(fe);
    } else {
      fe.name = "face";
      Prop pr;
      pr.name = "vertex_indices";
      pr.list = true;
      pr.count_type = Ty::u8;
      pr.type = Ty::i32;
      fe.props.push_back(pr);
      li = 0;
    }
    Prop& lp = fe.props[std::size_t(li)];
    double lo, hi;
    range_of(lp.type, lo, hi);
    if (double(r.num_vertices()) - 1 > hi || !is_int(lp.type)) lp.type = Ty::u32;
  }

  void line(const std::string& s) {
    out.bytes.insert(out.bytes.end(), s.begin(), s.end());
    out.bytes.push_back('\n');
  }
  static std::string prop_line(const Prop& pr) {
    return pr.list ? "property list " + type_name(pr.count_type) + " " + type_name(pr.type) + " " + pr.name
                   : "property " + type_name(pr.type) + " " + pr.name;
  }

  // The replacement of header line h, if it declares the vertex or face element or a face
  // property; false to keep the line.
  bool replace_header_line(std::size_t h) {
    for (std::size_t e = 0; e < ply.elements.size(); ++e) {
      const Element& el = ply.elements[e];
      if (el.header_line == h && int(e) == vi) {
        line("element vertex " + std::to_string(r.num_vertices()));
        return true;
      }
      if (el.header_line == h && int(e) == fi) {
        line("element face " + std::to_string(r.num_faces()));
        return true;
      }
      if (int(e) != fi) continue;
      for (std::size_t k = 0; k < el.props.size(); ++k)
        if (el.props[k].header_line == h) {
          line(prop_line(fe.props[k]));
          return true;
        }
    }
    return false;
  }

  // 4. Header: the old lines, the vertex and face counts updated, tristrips left out, a face
  // element added at the end if there was none.
  void write_header() {
    std::vector<char> skip(ply.header.size(), 0);
    for (const Element& e : ply.elements)
      if (e.name == "tristrips") {
        skip[e.header_line] = 1;
        for (const Prop& pr : e.props) skip[pr.header_line] = 1;
      }
    for (std::size_t h = 0; h < ply.header.size(); ++h) {
      if (skip[h] || replace_header_line(h)) continue;
      const std::string& text = ply.header[h];
      if (text.rfind("end_header", 0) == 0 && fi < 0 && r.num_faces() > 0) {
        // A face element at the end of the header (its data follow the other elements).
        line("element face " + std::to_string(r.num_faces()));
        line(prop_line(fe.props[0]));
      }
      line(text);
    }
  }

  void put(Ty t, double v) {
    if (binary) put_binary(out.bytes, t, v, big);
    else put_ascii(out.bytes, t, v);
  }
  void sep(bool first) {
    if (!binary && !first) out.bytes.push_back(' ');
  }
  void end_item() {
    if (!binary) out.bytes.push_back('\n');
  }
  // A list property copied: its count, then its values.
  void copy_list(const Prop& pr, const Element& e, std::size_t at) {
    const std::size_t n = std::size_t(e.vals[at]);
    put(pr.count_type, double(n));
    for (std::size_t q = 0; q < n; ++q) {
      sep(false);
      put(pr.type, e.vals[at + 1 + q]);
    }
  }

  // 5. The new vertices: x y z from the rewrite, other scalars interpolated, lists copied from
  // the dominant source.
  void write_vertices() {
    const Element& ve = vertex_element();
    const int xyz[3] = {ve.find("x"), ve.find("y"), ve.find("z")};
    for (std::size_t v = 0; v < r.num_vertices(); ++v) {
      const std::size_t ds = dominant_source(r, v);
      const std::string place = "vertex " + std::to_string(v);
      for (std::size_t k = 0; k < ve.props.size(); ++k) {
        const Prop& pr = ve.props[k];
        sep(k == 0);
        if (pr.list) {
          copy_list(pr, ve, prop_at(ve, ds, k));
          continue;
        }
        double value = 0;
        int coord = -1;
        for (int c = 0; c < 3; ++c)
          if (xyz[c] == int(k)) coord = c;
        if (coord >= 0) {
          value = r.positions[3 * v + std::size_t(coord)];
        } else {
          for (std::size_t q = r.offsets[v]; q < r.offsets[v + 1]; ++q)
            value += r.weights[q] * ve.vals[prop_at(ve, r.sources[q], k)];
        }
        put(pr.type, fit(pr.type, value, doc, place));
      }
      end_item();
    }
  }

  // Per-corner (u, v) pairs of new face f: each new corner gets the weighted sum of the pairs of
  // its sources among the origin polygon's corners; none for the face if one is missing.
  void write_texcoord(const Prop& pr, std::size_t f, std::size_t item, std::size_t at) {
    const std::size_t vat = prop_at(*old_face, item, std::size_t(li));
    const std::size_t nc = std::size_t(old_face->vals[vat]);
    const std::size_t n = std::size_t(old_face->vals[at]);
    double uv[6] = {0, 0, 0, 0, 0, 0};
    bool ok = n == 2 * nc;
    for (std::size_t c = 0; c < 3 && ok; ++c) {
      const std::size_t v = r.faces[3 * f + c];
      for (std::size_t q = r.offsets[v]; q < r.offsets[v + 1] && ok; ++q) {
        std::size_t found = nc;
        for (std::size_t j = 0; j < nc; ++j)
          if (old_face->vals[vat + 1 + j] == double(r.sources[q])) found = j;
        if (found == nc) ok = false;
        else
          for (std::size_t t = 0; t < 2; ++t) uv[2 * c + t] += r.weights[q] * old_face->vals[at + 1 + 2 * found + t];
      }
    }
    put(pr.count_type, ok ? 6 : 0);
    if (!ok) return;
    for (double x : uv) {
      sep(false);
      put(pr.type, fit(pr.type, x, doc, "face " + std::to_string(f)));
    }
  }

  // 6. The new faces: triangles, the other properties from the origin face (none from a strip).
  void write_faces() {
    for (std::size_t f = 0; f < r.num_faces(); ++f) {
      const std::size_t item = face_item[r.face_origin[f]];
      for (std::size_t k = 0; k < fe.props.size(); ++k) {
        const Prop& pr = fe.props[k];
        sep(k == 0);
        if (int(k) == li) {
          put(pr.count_type, 3);
          for (std::size_t c = 0; c < 3; ++c) {
            sep(false);
            put(pr.type, r.faces[3 * f + c]);
          }
        } else if (!old_face || item == kFromStrip) {
          put(pr.list ? pr.count_type : pr.type, 0);
        } else if (pr.list && pr.name == "texcoord" && li >= 0) {
          write_texcoord(pr, f, item, prop_at(*old_face, item, k));
        } else if (pr.list) {
          copy_list(pr, *old_face, prop_at(*old_face, item, k));
        } else {
          put(pr.type, old_face->vals[prop_at(*old_face, item, k)]);
        }
      }
      end_item();
    }
  }

  // Every other element, copied item by item.
  void copy_element(const Element& el) {
    for (std::size_t i = 0; i < el.count; ++i) {
      for (std::size_t k = 0; k < el.props.size(); ++k) {
        const Prop& pr = el.props[k];
        sep(k == 0);
        const std::size_t at = prop_at(el, i, k);
        if (pr.list) copy_list(pr, el, at);
        else put(pr.type, el.vals[at]);
      }
      end_item();
    }
  }

  // 7. The elements in their order (tristrips folded into the faces).
  void write_elements() {
    for (std::size_t e = 0; e < ply.elements.size(); ++e) {
      const Element& el = ply.elements[e];
      if (int(e) == vi) write_vertices();
      else if (int(e) == fi) write_faces();
      else if (el.name != "tristrips") copy_element(el);
    }
    if (fi < 0 && r.num_faces() > 0) write_faces();
  }
};

}  // namespace

Output rewrite_ply(const Document& doc, const Rewrite& r) {
  PlyRewriter w(doc, r);  // parses the source
  w.locate_elements();
  w.map_faces();
  w.declare_faces();
  w.write_header();
  w.write_elements();
  return std::move(w.out);
}

}  // namespace wm::io
