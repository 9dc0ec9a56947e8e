// PLY reader and writers: ascii, binary_little_endian, binary_big_endian (docs/formats.md "PLY").
//
// Read: the `vertex` element gives the source vertices and, one for one, the mesh vertices (no
// welding); its x, y, z properties may have any scalar type and any place among the other
// properties. Faces come from the `face` element's list `vertex_indices` (or `vertex_index`),
// any count and index type, polygons triangulated as a fan, and from a `tristrips` element
// (-1 restarts a strip; orientation alternates; the degenerate triangles that join strips are
// dropped). Elements may come in any order; other elements and properties are skipped and kept.
// Every count is checked against the bytes left before anything is allocated for it.
// Write: the source bytes with only the x, y, z of changed vertices replaced, in their declared
// type (float: the nearest float; integers: rounded, OutputError when out of range).
#include <cfloat>
#include <charconv>
#include <cmath>
#include <cstring>
#include <numeric>

#include "io/formats.hpp"
#include "io/ply.hpp"
#include "io/text.hpp"
#include "wm/error.hpp"

namespace wm::io {

// ---- types, header: the one grammar of io/ply.hpp -----------------------------------------

namespace ply {

std::size_t size_of(Ty t) {
  switch (t) {
    case Ty::i8:
    case Ty::u8: return 1;
    case Ty::i16:
    case Ty::u16: return 2;
    case Ty::i32:
    case Ty::u32:
    case Ty::f32: return 4;
    case Ty::f64: return 8;
  }
  return 0;
}
bool is_integer(Ty t) { return t != Ty::f32 && t != Ty::f64; }

void integer_range(Ty t, double& lo, double& hi) {
  switch (t) {
    case Ty::i8: lo = -128, hi = 127; break;
    case Ty::u8: lo = 0, hi = 255; break;
    case Ty::i16: lo = -32768, hi = 32767; break;
    case Ty::u16: lo = 0, hi = 65535; break;
    case Ty::i32: lo = -2147483648.0, hi = 2147483647.0; break;
    case Ty::u32: lo = 0, hi = 4294967295.0; break;
    default: lo = -DBL_MAX, hi = DBL_MAX; break;
  }
}

std::uint64_t Element::min_bytes() const {
  std::uint64_t n = 0;
  for (const Property& p : props) n += size_of(p.list ? p.count_type : p.type);
  return n;
}

bool Element::fixed_size() const {
  for (const Property& p : props)
    if (p.list) return false;
  return true;
}

int Element::find(const char* n) const {
  for (std::size_t i = 0; i < props.size(); ++i)
    if (props[i].name == n) return static_cast<int>(i);
  return -1;
}

Header parse_header(const Document& doc) {
  const char* b = reinterpret_cast<const char*>(doc.bytes.data());
  const char* end = b + doc.bytes.size();
  const std::string& file = doc.name;
  Header h;
  const char* p = b;
  std::size_t line = 0;
  bool have_format = false;
  std::vector<std::string_view> tok;
  for (;;) {
    if (p == end) throw InputError(file, at_line(line), "PLY header has no end_header");
    ++line;
    const char* s = p;
    while (p < end && *p != '\n') ++p;
    const char* e = p;
    if (p < end) ++p;
    {
      const char* t = e > s && e[-1] == '\r' ? e - 1 : e;
      h.lines.emplace_back(s, static_cast<std::size_t>(t - s));
    }
    tok.clear();
    for (const char* q = s; q < e;) {
      while (q < e && (*q == ' ' || *q == '\t' || *q == '\r')) ++q;
      const char* t0 = q;
      while (q < e && !(*q == ' ' || *q == '\t' || *q == '\r')) ++q;
      if (q > t0) tok.emplace_back(t0, static_cast<std::size_t>(q - t0));
    }
    auto fail = [&](const std::string& what) { return InputError(file, at_line(line), what); };
    if (line == 1) {
      if (tok.size() != 1 || tok[0] != "ply") throw fail("not a PLY file (first line is not 'ply')");
      continue;
    }
    if (tok.empty()) continue;
    const std::string_view kw = tok[0];
    if (kw == "comment" || kw == "obj_info") continue;
    if (kw == "end_header") {
      if (!have_format) throw fail("PLY header has no format line");
      h.data = static_cast<std::size_t>(p - b);
      h.data_line = line + 1;
      return h;
    }
    if (kw == "format") {
      if (tok.size() < 2) throw fail("format line without a format");
      if (tok[1] == "ascii") h.encoding = Encoding::ascii;
      else if (tok[1] == "binary_little_endian") h.encoding = Encoding::little;
      else if (tok[1] == "binary_big_endian") h.encoding = Encoding::big;
      else throw fail("unknown PLY format '" + std::string(tok[1]) + "'");
      if (tok.size() > 2 && tok[2] != "1.0") throw fail("unsupported PLY version '" + std::string(tok[2]) + "'");
      have_format = true;
    } else if (kw == "element") {
      if (tok.size() != 3) throw fail("expected 'element NAME COUNT'");
      Element el;
      el.name = std::string(tok[1]);
      el.line = line;
      auto r = std::from_chars(tok[2].data(), tok[2].data() + tok[2].size(), el.count);
      if (r.ec != std::errc() || r.ptr != tok[2].data() + tok[2].size())
        throw fail("'" + std::string(tok[2]) + "' is not an element count");
      for (const Element& o : h.elements)
        if (o.name == el.name) throw fail("element '" + el.name + "' is declared twice");
      h.elements.push_back(std::move(el));
    } else if (kw == "property") {
      if (h.elements.empty()) throw fail("property before any element");
      Property pr;
      pr.line = line;
      if (tok.size() >= 2 && tok[1] == "list") {
        if (tok.size() != 5) throw fail("expected 'property list COUNT_TYPE TYPE NAME'");
        pr.list = true;
        if (!ply_type_from_name(tok[2], pr.count_type)) throw fail("unknown type '" + std::string(tok[2]) + "'");
        if (!is_integer(pr.count_type)) throw fail("a list count must have an integer type");
        if (!ply_type_from_name(tok[3], pr.type)) throw fail("unknown type '" + std::string(tok[3]) + "'");
        pr.name = std::string(tok[4]);
      } else {
        if (tok.size() != 3) throw fail("expected 'property TYPE NAME'");
        if (!ply_type_from_name(tok[1], pr.type)) throw fail("unknown type '" + std::string(tok[1]) + "'");
        pr.name = std::string(tok[2]);
      }
      h.elements.back().props.push_back(std::move(pr));
    } else {
      throw fail("unknown PLY header line '" + std::string(kw) + "'");
    }
  }
}

}  // namespace ply

namespace {

using namespace ply;

// ---- binary scalars, in either byte order, independent of the host's ----------------------

template <class U>
U load_uint(const std::uint8_t* p, bool big) {
  U u = 0;
  constexpr std::size_t n = sizeof(U);
  for (std::size_t i = 0; i < n; ++i) u = static_cast<U>(u | U(p[big ? n - 1 - i : i]) << (8 * i));
  return u;
}
template <class U>
void store_uint(std::uint8_t* p, U u, bool big) {
  constexpr std::size_t n = sizeof(U);
  for (std::size_t i = 0; i < n; ++i) p[big ? n - 1 - i : i] = static_cast<std::uint8_t>(u >> (8 * i));
}

// Integer-typed value (list counts, indices). Not called for float types.
long long load_int(const std::uint8_t* p, Ty t, bool big) {
  switch (t) {
    case Ty::i8: return static_cast<std::int8_t>(p[0]);
    case Ty::u8: return p[0];
    case Ty::i16: return static_cast<std::int16_t>(load_uint<std::uint16_t>(p, big));
    case Ty::u16: return load_uint<std::uint16_t>(p, big);
    case Ty::i32: return static_cast<std::int32_t>(load_uint<std::uint32_t>(p, big));
    case Ty::u32: return load_uint<std::uint32_t>(p, big);
    default: return 0;
  }
}

double load_number(const std::uint8_t* p, Ty t, bool big) {
  if (t == Ty::f32) {
    std::uint32_t u = load_uint<std::uint32_t>(p, big);
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }
  if (t == Ty::f64) {
    std::uint64_t u = load_uint<std::uint64_t>(p, big);
    double d;
    std::memcpy(&d, &u, 8);
    return d;
  }
  return static_cast<double>(load_int(p, t, big));
}

// ---- what the reader takes from the elements ------------------------------------------------

enum class Role { other, vertex, face, strips };

struct Plan {
  int vertex = -1;              // element index
  int coord[3] = {-1, -1, -1};  // property index of x, y, z in the vertex element
  std::uint64_t nv = 0;
};

int index_list(const Element& e, const std::string& file) {
  int i = e.find("vertex_indices");
  if (i < 0) i = e.find("vertex_index");
  if (i < 0) throw InputError(file, at_line(e.line), "element '" + e.name + "' has no vertex_indices list");
  const Property& p = e.props[static_cast<std::size_t>(i)];
  if (!p.list) throw InputError(file, at_line(e.line), "'" + p.name + "' of element '" + e.name + "' is not a list");
  if (!is_integer(p.type)) throw InputError(file, at_line(e.line), "'" + p.name + "' must have an integer type");
  return i;
}

Role role_of(const Element& e) {
  if (e.name == "vertex") return Role::vertex;
  if (e.name == "face") return Role::face;
  if (e.name == "tristrips") return Role::strips;
  return Role::other;
}

Plan make_plan(const Header& h, const std::string& file) {
  Plan plan;
  for (std::size_t i = 0; i < h.elements.size(); ++i)
    if (h.elements[i].name == "vertex") plan.vertex = static_cast<int>(i);
  if (plan.vertex < 0) throw InputError(file, at_line(1), "PLY file has no vertex element");
  const Element& v = h.elements[static_cast<std::size_t>(plan.vertex)];
  for (int k = 0; k < 3; ++k) {
    const char name[2] = {"xyz"[k], 0};
    plan.coord[k] = v.find(name);
    if (plan.coord[k] < 0) throw InputError(file, at_line(v.line), std::string("vertex element has no ") + name);
    if (v.props[static_cast<std::size_t>(plan.coord[k])].list)
      throw InputError(file, at_line(v.line), std::string("vertex property ") + name + " is a list");
  }
  if (v.count > 0xffffffffull) throw InputError(file, at_line(v.line), "too many vertices");
  plan.nv = v.count;
  return plan;
}

// Turns one face polygon or one triangle strip into triangles, shared by both encodings.
struct FaceSink {
  std::vector<std::uint32_t>& faces;
  std::vector<std::uint32_t> poly, scratch;

  // Returns an error message, or nullptr.
  const char* polygon() {
    if (poly.size() < 3) return "face has fewer than 3 vertices";
    if (has_repeated_index(poly.data(), poly.size(), scratch)) return "degenerate face (a vertex is repeated)";
    append_fan(faces, poly.data(), poly.size());
    return nullptr;
  }
  // poly holds one strip; kRestart entries separate sub-strips.
  static constexpr std::uint32_t kRestart = 0xffffffffu;
  void strip() {
    std::size_t start = 0;
    for (std::size_t i = 0; i <= poly.size(); ++i) {
      if (i < poly.size() && poly[i] != kRestart) continue;
      for (std::size_t j = start; j + 2 < i; ++j) {
        std::uint32_t a = poly[j], b = poly[j + 1], c = poly[j + 2];
        if ((j - start) & 1) std::swap(a, b);      // every other triangle is reversed
        if (a == b || b == c || a == c) continue;  // joins strips; not a face
        faces.push_back(a);
        faces.push_back(b);
        faces.push_back(c);
      }
      start = i + 1;
    }
  }
};

std::string item_place(const Element& e, std::uint64_t i) { return e.name + " " + std::to_string(i); }

// ---- binary -------------------------------------------------------------------------------

struct PlyBinaryLayout : detail::SourceLayout {
  bool big = false;
  Ty type[3] = {Ty::f32, Ty::f32, Ty::f32};
  std::uint64_t count = 0;
  // Fixed-size vertex records: x of vertex v at base + v·stride + intra[0]. Otherwise `offsets`
  // holds 3 absolute offsets per vertex.
  std::uint64_t base = 0, stride = 0, intra[3] = {0, 0, 0};
  std::vector<std::uint64_t> offsets;
  std::uint64_t offset(std::size_t v, int k) const {
    return offsets.empty() ? base + v * stride + intra[k] : offsets[3 * v + std::size_t(k)];
  }
};

// One pass over the data of a binary PLY, element by element, in named steps.
class BinaryReader {
public:
  BinaryReader(Document& doc, const Header& h, const Plan& plan)
      : doc_(doc),
        d_(doc.bytes.data()),
        size_(doc.bytes.size()),
        big_(h.encoding == Encoding::big),
        h_(h),
        plan_(plan),
        sink_{doc.mesh.faces, {}, {}},
        pos_(h.data),
        layout_(std::make_shared<PlyBinaryLayout>()) {
    layout_->big = big_;
    layout_->count = plan.nv;
    const Element& ve = h.elements[static_cast<std::size_t>(plan.vertex)];
    for (int k = 0; k < 3; ++k) layout_->type[k] = ve.props[static_cast<std::size_t>(plan.coord[k])].type;
  }

  void read() {
    for (const Element& e : h_.elements) {
      require_room(e);
      const Role role = role_of(e);
      if (role == Role::vertex) {
        if (e.fixed_size()) read_fixed_vertices(e);
        else read_varied_vertices(e);
        require_finite_positions();
      } else if (role == Role::other && e.fixed_size()) {
        pos_ += static_cast<std::size_t>(e.count * e.min_bytes());
      } else if (role == Role::face && is_plain_triangles(e)) {
        read_plain_triangles(e);
      } else {
        read_items(e, role);
      }
    }
    if (pos_ < size_)
      doc_.warnings.push_back(doc_.name + ": " + std::to_string(size_ - pos_) +
                              " bytes after the last PLY element ignored and kept");
    doc_.layout = std::move(layout_);
  }

private:
  Document& doc_;
  const std::uint8_t* d_;
  std::size_t size_;
  bool big_;
  const Header& h_;
  const Plan& plan_;
  FaceSink sink_;
  std::size_t pos_;
  std::shared_ptr<PlyBinaryLayout> layout_;

  InputError truncated(const Element& e, std::uint64_t i, std::size_t at) const {
    return InputError(doc_.name, item_place(e, i),
                      "file ends inside element '" + e.name + "' (" + at_byte(at) + ", file has " +
                          std::to_string(size_) + " bytes)");
  }

  // Fail before allocating: the items must fit in what is left of the file.
  void require_room(const Element& e) const {
    const std::uint64_t min = e.min_bytes();
    const std::size_t left = size_ - pos_;
    if (min == 0 || e.count <= left / min) return;
    throw InputError(doc_.name, item_place(e, left / min),
                     "truncated: element '" + e.name + "' announces " + std::to_string(e.count) +
                         " items of at least " + std::to_string(min) + " bytes from " + at_byte(pos_) +
                         ", the file has " + std::to_string(size_) + " bytes");
  }

  // Fixed-size records: x, y, z at constant offsets; one loop per coordinate type.
  void read_fixed_vertices(const Element& e) {
    const std::uint64_t stride = e.min_bytes();
    layout_->base = pos_;
    layout_->stride = stride;
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < plan_.coord[k]; ++j) layout_->intra[k] += size_of(e.props[static_cast<std::size_t>(j)].type);
    std::vector<double>& out = doc_.mesh.positions;
    out.resize(3 * e.count);
    for (int k = 0; k < 3; ++k) {
      const std::uint8_t* src = d_ + pos_ + layout_->intra[k];
      const Ty t = layout_->type[k];
      if (t == Ty::f32 && !big_) {  // the common case (MeshLab, Blender): a float load per value
        for (std::size_t v = 0; v < e.count; ++v, src += stride) {
          float f;
          std::memcpy(&f, src, 4);
          out[3 * v + std::size_t(k)] = f;
        }
      } else {
        for (std::size_t v = 0; v < e.count; ++v, src += stride)
          out[3 * v + std::size_t(k)] = load_number(src, t, big_);
      }
    }
    pos_ += static_cast<std::size_t>(e.count * stride);
  }

  // Records with lists: every property walked, the offsets of x, y, z kept per vertex.
  void read_varied_vertices(const Element& e) {
    doc_.mesh.positions.resize(3 * e.count);
    layout_->offsets.resize(3 * e.count);
    for (std::size_t v = 0; v < e.count; ++v)
      for (std::size_t j = 0; j < e.props.size(); ++j) {
        const Property& pr = e.props[j];
        if (pr.list) {
          skip_list(e, pr, v);
          continue;
        }
        const std::size_t n = size_of(pr.type);
        if (pos_ + n > size_) throw truncated(e, v, pos_);
        for (int k = 0; k < 3; ++k)
          if (plan_.coord[k] == int(j)) {
            layout_->offsets[3 * v + std::size_t(k)] = pos_;
            doc_.mesh.positions[3 * v + std::size_t(k)] = load_number(d_ + pos_, pr.type, big_);
          }
        pos_ += n;
      }
  }

  void require_finite_positions() const {
    const std::vector<double>& p = doc_.mesh.positions;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (!std::isfinite(p[i]))
        throw InputError(doc_.name, at_item("vertex", i / 3),
                         std::string("coordinate ") + "xyz"[i % 3] + " is " + (std::isnan(p[i]) ? "NaN" : "infinite") +
                             " (" + at_byte(layout_->offset(i / 3, int(i % 3))) + ")");
  }

  // The count of the list at pos_, checked against the bytes left; pos_ moves past the count.
  std::size_t list_length(const Element& e, const Property& pr, std::uint64_t i) {
    const std::size_t cs = size_of(pr.count_type), is = size_of(pr.type);
    if (pos_ + cs > size_) throw truncated(e, i, pos_);
    const long long n = load_int(d_ + pos_, pr.count_type, big_);
    if (n < 0) throw InputError(doc_.name, item_place(e, i), "negative list length at " + at_byte(pos_));
    pos_ += cs;
    if (static_cast<std::uint64_t>(n) > (size_ - pos_) / is) throw truncated(e, i, pos_);
    return static_cast<std::size_t>(n);
  }

  void skip_list(const Element& e, const Property& pr, std::uint64_t i) {
    const std::size_t n = list_length(e, pr, i);
    pos_ += n * size_of(pr.type);
  }

  InputError index_out_of_range(const Element& e, std::uint64_t i, long long idx, std::size_t at) const {
    return InputError(doc_.name, item_place(e, i),
                      "vertex index " + std::to_string(idx) + " is out of range (" + std::to_string(plan_.nv) +
                          " vertices; " + at_byte(at) + ")");
  }

  // A face element of one property, `list uchar int|uint vertex_indices`, little endian. A list
  // of another name goes the general way, which refuses it (the fast path used to take it, and
  // the rewrite, which looks the list up by name, failed: fuzz_ply).
  bool is_plain_triangles(const Element& e) const {
    if (big_ || e.props.size() != 1) return false;
    const Property& pr = e.props[0];
    if (pr.name != "vertex_indices" && pr.name != "vertex_index") return false;
    return pr.list && pr.count_type == Ty::u8 && (pr.type == Ty::i32 || pr.type == Ty::u32);
  }

  // The plain face element read 13 bytes per triangle; any other polygon goes the general way.
  void read_plain_triangles(const Element& e) {
    std::vector<std::uint32_t>& faces = doc_.mesh.faces;
    faces.reserve(faces.size() + 3 * e.count);
    const bool is_signed = e.props[0].type == Ty::i32;
    for (std::uint64_t i = 0; i < e.count; ++i) {
      if (pos_ + 13 > size_ || d_[pos_] != 3) {
        read_face_item(e, i, 0, Role::face);
        continue;
      }
      std::uint32_t t[3];
      std::memcpy(t, d_ + pos_ + 1, 12);
      for (int k = 0; k < 3; ++k)
        if ((is_signed && std::int32_t(t[k]) < 0) || t[k] >= plan_.nv)
          throw index_out_of_range(e, i, is_signed ? std::int32_t(t[k]) : (long long)t[k],
                                   pos_ + 1 + 4 * std::size_t(k));
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
        throw InputError(doc_.name, item_place(e, i), "degenerate face (a vertex is repeated)");
      faces.insert(faces.end(), t, t + 3);
      pos_ += 13;
    }
  }

  // The index list of face or strip item i at pos_, into the mesh's faces.
  void read_face_item(const Element& e, std::uint64_t i, std::size_t j, Role role) {
    const Property& pr = e.props[j];
    const std::size_t n = list_length(e, pr, i), is = size_of(pr.type);
    sink_.poly.clear();
    for (std::size_t k = 0; k < n; ++k, pos_ += is) {
      const long long idx = load_int(d_ + pos_, pr.type, big_);
      if (role == Role::strips && idx == -1) {
        sink_.poly.push_back(FaceSink::kRestart);
        continue;
      }
      if (idx < 0 || static_cast<std::uint64_t>(idx) >= plan_.nv) throw index_out_of_range(e, i, idx, pos_);
      sink_.poly.push_back(static_cast<std::uint32_t>(idx));
    }
    if (role == Role::strips) {
      sink_.strip();
    } else if (const char* err = sink_.polygon()) {
      throw InputError(doc_.name, item_place(e, i), err);
    }
  }

  // Items of any element with lists: the index list of a face or strip element is read, every
  // other property skipped.
  void read_items(const Element& e, Role role) {
    const int list = role == Role::other ? -1 : index_list(e, doc_.name);
    if (role == Role::face) doc_.mesh.faces.reserve(doc_.mesh.faces.size() + 3 * e.count);
    for (std::uint64_t i = 0; i < e.count; ++i)
      for (std::size_t j = 0; j < e.props.size(); ++j) {
        const Property& pr = e.props[j];
        if (int(j) == list) {
          read_face_item(e, i, j, role);
        } else if (pr.list) {
          skip_list(e, pr, i);
        } else {
          pos_ += size_of(pr.type);
          if (pos_ > size_) throw truncated(e, i, size_);
        }
      }
  }
};

void read_binary(Document& doc, const Header& h, const Plan& plan) { BinaryReader(doc, h, plan).read(); }

// ---- ascii --------------------------------------------------------------------------------

struct AsciiTokens {
  const char* begin;
  const char* p;
  const char* end;
  std::size_t line;

  bool next(std::string_view& t) {
    const std::size_t before = line;
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n' || *p == '\v' || *p == '\f')) {
      if (*p == '\n') ++line;
      ++p;
    }
    if (p == end) {
      line = before;  // the file ended: name the line of the last value
      return false;
    }
    const char* s = p;
    while (p < end && !(*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n' || *p == '\v' || *p == '\f')) ++p;
    t = std::string_view(s, static_cast<std::size_t>(p - s));
    return true;
  }
  // True if the current line has no further token (the next one is on a later line or absent).
  bool at_line_end() const {
    for (const char* q = p; q < end; ++q) {
      if (*q == '\n') return true;
      if (!(*q == ' ' || *q == '\t' || *q == '\r' || *q == '\v' || *q == '\f')) return false;
    }
    return true;
  }
  std::size_t offset(std::string_view t) const { return static_cast<std::size_t>(t.data() - begin); }
};

void read_ascii(Document& doc, const Header& h, const Plan& plan) {
  const char* b = reinterpret_cast<const char*>(doc.bytes.data());
  AsciiTokens in{b, b + h.data, b + doc.bytes.size(), h.data_line};
  const std::string& file = doc.name;
  Mesh& mesh = doc.mesh;
  auto layout = std::make_shared<TextLayout>();
  const Element& ve = h.elements[static_cast<std::size_t>(plan.vertex)];
  for (int k = 0; k < 3; ++k) {
    const Ty t = ve.props[static_cast<std::size_t>(plan.coord[k])].type;
    layout->integer[k] = is_integer(t);
    integer_range(t, layout->lo[k], layout->hi[k]);
  }
  FaceSink sink{mesh.faces, {}, {}};
  std::string_view t;

  for (const Element& e : h.elements) {
    const Role role = role_of(e);
    if (e.props.empty()) continue;  // items without properties take no tokens
    // Every property takes at least one token and a separator: bound the counts by the bytes left.
    const std::uint64_t left = static_cast<std::uint64_t>(in.end - in.p) + 1;
    const std::uint64_t min = 2 * e.props.size();
    if (min > 0 && e.count > left / min)
      throw InputError(file, at_line(in.line),
                       "element '" + e.name + "' announces " + std::to_string(e.count) +
                           " items, more than the rest of the file can hold");
    const int list = (role == Role::face || role == Role::strips) ? index_list(e, file) : -1;
    if (role == Role::vertex) {
      mesh.positions.resize(3 * e.count);
      layout->offset.resize(3 * e.count);
      layout->length.resize(3 * e.count);
    } else if (role == Role::face) {
      mesh.faces.reserve(mesh.faces.size() + 3 * e.count);
    }
    for (std::uint64_t i = 0; i < e.count; ++i) {
      auto need = [&](const Property& pr) {
        if (!in.next(t))
          throw InputError(file, at_line(in.line), "file ends in " + item_place(e, i) + " (property " + pr.name + ")");
      };
      for (std::size_t j = 0; j < e.props.size(); ++j) {
        const Property& pr = e.props[j];
        if (!pr.list) {
          need(pr);
          double x;
          if (!parse_double(t, x))
            throw InputError(file, at_line(in.line), "'" + std::string(t.substr(0, 40)) + "' is not a number");
          if (role == Role::vertex)
            for (int k = 0; k < 3; ++k)
              if (plan.coord[k] == int(j)) {
                if (!std::isfinite(x))
                  throw InputError(file, at_line(in.line),
                                   std::string("vertex ") + std::to_string(i) + " coordinate " + "xyz"[k] + " is " +
                                       (std::isnan(x) ? "NaN" : "infinite"));
                mesh.positions[3 * i + k] = x;
                layout->offset[3 * i + k] = in.offset(t);
                layout->length[3 * i + k] = static_cast<std::uint32_t>(t.size());
              }
          continue;
        }
        need(pr);
        long long n;
        if (!parse_int64(t, n) || n < 0)
          throw InputError(file, at_line(in.line), "'" + std::string(t.substr(0, 40)) + "' is not a list length");
        if (static_cast<std::uint64_t>(n) > static_cast<std::uint64_t>(in.end - in.p))
          throw InputError(file, at_line(in.line),
                           "list length " + std::to_string(n) + " exceeds the rest of the file");
        if (int(j) == list) sink.poly.clear();
        for (long long k = 0; k < n; ++k) {
          need(pr);
          if (int(j) != list) {
            double x;
            if (!parse_double(t, x))
              throw InputError(file, at_line(in.line), "'" + std::string(t.substr(0, 40)) + "' is not a number");
            continue;
          }
          long long idx;
          if (!parse_int64(t, idx))
            throw InputError(file, at_line(in.line), "'" + std::string(t.substr(0, 40)) + "' is not a vertex index");
          if (role == Role::strips && idx == -1) {
            sink.poly.push_back(FaceSink::kRestart);
            continue;
          }
          if (idx < 0 || static_cast<std::uint64_t>(idx) >= plan.nv)
            throw InputError(
                file, at_line(in.line),
                "vertex index " + std::to_string(idx) + " is out of range (" + std::to_string(plan.nv) + " vertices)");
          sink.poly.push_back(static_cast<std::uint32_t>(idx));
        }
        if (int(j) == list) {
          if (role == Role::face) {
            if (const char* err = sink.polygon()) throw InputError(file, at_line(in.line), err);
          } else {
            sink.strip();
          }
        }
      }
      if (!in.at_line_end())
        throw InputError(file, at_line(in.line),
                         "more values than element '" + e.name + "' declares (" + item_place(e, i) + ")");
    }
  }
  if (in.next(t))
    doc.warnings.push_back(file + ":" + at_line(in.line) + ": data after the last PLY element ignored and kept");
  doc.layout = std::move(layout);
}

}  // namespace

// ---- every value, for the topology rewrite (io/ply.hpp) -----------------------------------

namespace ply {
namespace {

[[noreturn]] void mismatch(const Document& doc) {
  throw Error(doc.name, "", "internal: the PLY file does not match its document");
}

// The values of a binary PLY: the reader's loaders (load_int for list counts, load_number for
// values), every read bounded by the file.
void binary_values(const Document& doc, const Header& h, std::vector<Values>& out) {
  const std::uint8_t* d = doc.bytes.data();
  const std::size_t size = doc.bytes.size();
  const bool big = h.encoding == Encoding::big;
  std::size_t pos = h.data;
  auto take = [&](Ty t) {
    if (size_of(t) > size - pos) mismatch(doc);
    const double x = load_number(d + pos, t, big);
    pos += size_of(t);
    return x;
  };
  for (std::size_t e = 0; e < h.elements.size(); ++e) {
    const Element& el = h.elements[e];
    if (el.props.empty()) continue;
    if (el.count > (size - pos) / el.min_bytes()) mismatch(doc);
    Values& v = out[e];
    v.start.reserve(std::size_t(el.count) + 1);
    for (std::uint64_t i = 0; i < el.count; ++i) {
      for (const Property& pr : el.props) {
        if (!pr.list) {
          v.vals.push_back(take(pr.type));
          continue;
        }
        if (size_of(pr.count_type) > size - pos) mismatch(doc);
        const long long n = load_int(d + pos, pr.count_type, big);
        pos += size_of(pr.count_type);
        if (n < 0 || std::uint64_t(n) > (size - pos) / size_of(pr.type)) mismatch(doc);
        v.vals.push_back(double(n));
        for (long long k = 0; k < n; ++k) v.vals.push_back(take(pr.type));
      }
      v.start.push_back(v.vals.size());
    }
  }
}

// The values of an ASCII PLY: the reader's tokenizer (AsciiTokens), list counts as integers
// (parse_int64), every other value as a number (parse_double).
void ascii_values(const Document& doc, const Header& h, std::vector<Values>& out) {
  const char* b = reinterpret_cast<const char*>(doc.bytes.data());
  AsciiTokens in{b, b + h.data, b + doc.bytes.size(), h.data_line};
  std::string_view t;
  auto number = [&] {
    double x;
    if (!in.next(t) || !parse_double(t, x)) mismatch(doc);
    return x;
  };
  for (std::size_t e = 0; e < h.elements.size(); ++e) {
    const Element& el = h.elements[e];
    if (el.props.empty()) continue;
    // Every value takes a token and a separator.
    if (el.count > (doc.bytes.size() - h.data + 1) / (2 * el.props.size())) mismatch(doc);
    Values& v = out[e];
    v.start.reserve(std::size_t(el.count) + 1);
    for (std::uint64_t i = 0; i < el.count; ++i) {
      for (const Property& pr : el.props) {
        if (!pr.list) {
          v.vals.push_back(number());
          continue;
        }
        long long n;
        if (!in.next(t) || !parse_int64(t, n) || n < 0 || std::uint64_t(n) > std::uint64_t(in.end - in.p))
          mismatch(doc);
        v.vals.push_back(double(n));
        for (long long k = 0; k < n; ++k) v.vals.push_back(number());
      }
      v.start.push_back(v.vals.size());
    }
  }
}

}  // namespace

std::vector<Values> read_values(const Document& doc, const Header& h) {
  std::vector<Values> out(h.elements.size());
  if (h.encoding == Encoding::ascii) ascii_values(doc, h, out);
  else binary_values(doc, h, out);
  return out;
}

}  // namespace ply

void read_ply(Document& doc) {
  const Header h = parse_header(doc);
  const Plan plan = make_plan(h, doc.name);
  doc.mesh = Mesh{};
  if (h.encoding == Encoding::ascii) read_ascii(doc, h, plan);
  else read_binary(doc, h, plan);
  doc.welded_of_source.resize(plan.nv);
  std::iota(doc.welded_of_source.begin(), doc.welded_of_source.end(), 0u);
}

Output write_ply(const Document& doc, const std::vector<double>& positions) {
  if (const auto* text = dynamic_cast<const TextLayout*>(doc.layout.get())) return patch_text(doc, positions, *text);
  const auto& layout = layout_as<PlyBinaryLayout>(doc);
  if (layout.count != doc.mesh.num_vertices() || positions.size() != 3 * layout.count)
    throw Error(doc.name, "", "internal: PLY layout does not match the document");
  require_finite(positions, doc.name);
  Output out;
  out.bytes = doc.bytes;
  std::uint8_t* o = out.bytes.data();
  for (std::size_t v = 0; v < layout.count; ++v)
    for (int k = 0; k < 3; ++k) {
      const double x = positions[3 * v + k];
      if (same_bits(x, doc.mesh.positions[3 * v + k])) continue;  // unchanged: keep the bytes
      std::uint8_t* p = o + layout.offset(v, k);
      const Ty t = layout.type[k];
      auto range_error = [&] {
        return OutputError(doc.name, at_item("vertex", v),
                           std::string("new coordinate ") + "xyz"[k] + " does not fit in the file's type");
      };
      if (t == Ty::f64) {
        std::uint64_t u;
        std::memcpy(&u, &x, 8);
        store_uint(p, u, layout.big);
      } else if (t == Ty::f32) {
        if (std::fabs(x) > FLT_MAX) throw range_error();
        const float f = static_cast<float>(x);
        std::uint32_t u;
        std::memcpy(&u, &f, 4);
        store_uint(p, u, layout.big);
      } else {
        double lo, hi;
        integer_range(t, lo, hi);
        const double r = std::round(x);
        if (!(r >= lo && r <= hi)) throw range_error();
        const long long n = static_cast<long long>(r);
        switch (size_of(t)) {
          case 1: p[0] = static_cast<std::uint8_t>(n); break;
          case 2: store_uint(p, static_cast<std::uint16_t>(n), layout.big); break;
          default: store_uint(p, static_cast<std::uint32_t>(n), layout.big); break;
        }
      }
    }
  return out;
}

Output write_plain_ply(const Mesh& mesh) {
  require_finite(mesh.positions, "<output>");
  const std::size_t nv = mesh.num_vertices(), nf = mesh.num_faces();
  std::string head = "ply\nformat binary_little_endian 1.0\ncomment written by wm\nelement vertex " +
                     std::to_string(nv) + "\nproperty double x\nproperty double y\nproperty double z\nelement face " +
                     std::to_string(nf) + "\nproperty list uchar uint vertex_indices\nend_header\n";
  Output out;
  std::vector<std::uint8_t>& o = out.bytes;
  o.resize(head.size() + 24 * nv + 13 * nf);
  std::memcpy(o.data(), head.data(), head.size());
  std::uint8_t* p = o.data() + head.size();
  for (std::size_t i = 0; i < 3 * nv; ++i, p += 8) {
    std::uint64_t u;
    std::memcpy(&u, &mesh.positions[i], 8);
    store_uint(p, u, false);
  }
  for (std::size_t f = 0; f < nf; ++f) {
    *p++ = 3;
    for (int k = 0; k < 3; ++k, p += 4) store_uint(p, mesh.faces[3 * f + k], false);
  }
  return out;
}

bool ply_type_from_name(std::string_view n, PlyType& t) {
  static const struct {
    const char* name;
    Ty type;
  } names[] = {{"char", PlyType::i8},   {"int8", PlyType::i8},     {"uchar", PlyType::u8},   {"uint8", PlyType::u8},
               {"short", PlyType::i16}, {"int16", PlyType::i16},   {"ushort", PlyType::u16}, {"uint16", PlyType::u16},
               {"int", PlyType::i32},   {"int32", PlyType::i32},   {"uint", PlyType::u32},   {"uint32", PlyType::u32},
               {"float", PlyType::f32}, {"float32", PlyType::f32}, {"double", PlyType::f64}, {"float64", PlyType::f64}};
  for (const auto& e : names)
    if (n == e.name) {
      t = e.type;
      return true;
    }
  return false;
}

}  // namespace wm::io
