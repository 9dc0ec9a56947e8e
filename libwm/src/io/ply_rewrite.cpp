// wm/rewrite.hpp for PLY: the file re-serialized in its own encoding with a new vertex element
// (every scalar property interpolated, integers rounded and clamped to their type, list
// properties copied from the weight-dominant source) and a new face element (triangles; the face
// element's other properties copied from the origin face). A tristrips element is folded into
// the faces. Comments, obj_info and every other element are kept. The source is read with the
// reader's grammar (io/ply.hpp: its header parse and its value loaders, never a second parser);
// the reader has already accepted these bytes, so a mismatch here is an internal error.
#include <charconv>
#include <cmath>
#include <cstring>
#include <string>
#include <string_view>

#include "io/formats.hpp"
#include "io/ply.hpp"
#include "io/text.hpp"
#include "io/text_rewrite.hpp"
#include "wm/error.hpp"
#include "wm/rewrite.hpp"

namespace wm::io {
namespace {

using ply::Property;
using ply::size_of;
using ply::Ty;

// An element of the source: its declaration, from the reader's header, and its values, read with
// the reader's grammar (io/ply.hpp).
struct Element : ply::Element {
  std::vector<double> vals;
  std::vector<std::size_t> start{0};
};

struct Ply {
  ply::Encoding encoding = ply::Encoding::ascii;
  std::vector<std::string_view> header;  // the header's lines (io/ply.hpp Header::lines)
  std::vector<Element> elements;
};

Ply parse(const Document& doc) {
  ply::Header h = ply::parse_header(doc);
  std::vector<ply::Values> values = ply::read_values(doc, h);
  Ply out;
  out.encoding = h.encoding;
  out.header = std::move(h.lines);
  out.elements.resize(h.elements.size());
  for (std::size_t e = 0; e < h.elements.size(); ++e) {
    static_cast<ply::Element&>(out.elements[e]) = std::move(h.elements[e]);
    out.elements[e].vals = std::move(values[e].vals);
    out.elements[e].start = std::move(values[e].start);
  }
  return out;
}

void put_binary(std::vector<std::uint8_t>& o, Ty t, double v, bool big) {
  std::uint8_t b[8];
  const std::size_t n = size_of(t);
  switch (t) {
    case Ty::i8: {
      auto x = std::int8_t(v);
      std::memcpy(b, &x, 1);
      break;
    }
    case Ty::u8: {
      auto x = std::uint8_t(v);
      std::memcpy(b, &x, 1);
      break;
    }
    case Ty::i16: {
      auto x = std::int16_t(v);
      std::memcpy(b, &x, 2);
      break;
    }
    case Ty::u16: {
      auto x = std::uint16_t(v);
      std::memcpy(b, &x, 2);
      break;
    }
    case Ty::i32: {
      auto x = std::int32_t(v);
      std::memcpy(b, &x, 4);
      break;
    }
    case Ty::u32: {
      auto x = std::uint32_t(v);
      std::memcpy(b, &x, 4);
      break;
    }
    case Ty::f32: {
      auto x = float(v);
      std::memcpy(b, &x, 4);
      break;
    }
    case Ty::f64: std::memcpy(b, &v, 8); break;
  }
  for (std::size_t k = 0; k < n; ++k) o.push_back(big ? b[n - 1 - k] : b[k]);
}

void put_ascii(std::vector<std::uint8_t>& o, Ty t, double v) {
  char buf[64];
  std::to_chars_result r;
  if (ply::is_integer(t)) r = std::to_chars(buf, buf + sizeof buf, static_cast<long long>(v));
  else if (t == Ty::f32) r = std::to_chars(buf, buf + sizeof buf, static_cast<float>(v));
  else r = std::to_chars(buf, buf + sizeof buf, v);
  o.insert(o.end(), buf, r.ptr);
}

// Rounds and range-checks a value for type t.
double fit(Ty t, double v, const Document& doc, const std::string& what) {
  if (ply::is_integer(t)) {
    double lo, hi;
    ply::integer_range(t, lo, hi);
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
  int vi = -1, fi = -1;                // the vertex and face elements
  const Element* old_face = nullptr;   // the source's face element, if any
  Element fe;                          // the new face element's declaration
  int li = -1;                         // its index list
  std::vector<std::size_t> face_item;  // mesh face -> item of the face element, or kFromStrip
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
    binary = ply.encoding != ply::Encoding::ascii;
    big = ply.encoding == ply::Encoding::big;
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
            if (idx[q] != idx[q + 1] && idx[q + 1] != idx[q + 2] && idx[q] != idx[q + 2])
              face_item.push_back(kFromStrip);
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
      Property pr;
      pr.name = "vertex_indices";
      pr.list = true;
      pr.count_type = Ty::u8;
      pr.type = Ty::i32;
      fe.props.push_back(pr);
      li = 0;
    }
    Property& lp = fe.props[std::size_t(li)];
    double lo, hi;
    ply::integer_range(lp.type, lo, hi);
    if (double(r.num_vertices()) - 1 > hi || !ply::is_integer(lp.type)) lp.type = Ty::u32;
  }

  void line(std::string_view s) {
    out.bytes.insert(out.bytes.end(), s.begin(), s.end());
    out.bytes.push_back('\n');
  }
  static std::string prop_line(const Property& pr) {
    return pr.list ? "property list " + type_name(pr.count_type) + " " + type_name(pr.type) + " " + pr.name
                   : "property " + type_name(pr.type) + " " + pr.name;
  }

  // The replacement of header line n (1: "ply"), if it declares the vertex or face element or a
  // face property; false to keep the line.
  bool replace_header_line(std::size_t n) {
    for (std::size_t e = 0; e < ply.elements.size(); ++e) {
      const Element& el = ply.elements[e];
      if (el.line == n && int(e) == vi) {
        line("element vertex " + std::to_string(r.num_vertices()));
        return true;
      }
      if (el.line == n && int(e) == fi) {
        line("element face " + std::to_string(r.num_faces()));
        return true;
      }
      if (int(e) != fi) continue;
      for (std::size_t k = 0; k < el.props.size(); ++k)
        if (el.props[k].line == n) {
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
        skip[e.line - 1] = 1;
        for (const Property& pr : e.props) skip[pr.line - 1] = 1;
      }
    for (std::size_t h = 0; h < ply.header.size(); ++h) {
      if (skip[h] || replace_header_line(h + 1)) continue;
      const std::string_view text = ply.header[h];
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
  void copy_list(const Property& pr, const Element& e, std::size_t at) {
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
        const Property& pr = ve.props[k];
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
  void write_texcoord(const Property& pr, std::size_t f, std::size_t item, std::size_t at) {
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
        const Property& pr = fe.props[k];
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

  // Every other element, copied item by item. Items without properties take no bytes and no
  // tokens (the reader's grammar): such an element keeps its declaration and writes nothing.
  void copy_element(const Element& el) {
    if (el.props.empty()) return;
    for (std::size_t i = 0; i < el.count; ++i) {
      for (std::size_t k = 0; k < el.props.size(); ++k) {
        const Property& pr = el.props[k];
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
