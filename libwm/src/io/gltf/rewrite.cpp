// wm/rewrite.hpp for glTF and GLB (docs/attacks.md "Topology rewrite"; docs/gltf.md).
//
// The asset is re-read (io/gltf/gltf.hpp) and its triangle primitives enumerated exactly as the reader
// does (io/gltf/gltf.cpp: POSITION accessors in index order give the source-vertex blocks; faces in
// primitive order, triangles that repeat a welded vertex left out). Each primitive that keeps
// faces gets new, dense, uncompressed accessors for every attribute and morph target, and new
// indices; a primitive left without faces is removed, and a mesh left without primitives too
// (with the nodes' references to it). The result is assembled as an intermediate asset, read
// back with read_document (which checks it) and written with write_document, so that the
// gltf <-> glb conversion, sidecar naming and image handling are those of the position writer.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>

#include "io/gltf/gltf.hpp"
#include "wm/error.hpp"
#include "wm/rewrite.hpp"

namespace wm::io {
namespace {

using gltf::Asset;
using gltf::Json;

struct Prim {
  std::size_t mesh = 0, prim = 0;
  std::size_t position = 0;          // POSITION accessor
  std::size_t first = 0, count = 0;  // its source block
  long draco_view = -1;
  std::size_t face_begin = 0, face_end = 0;  // its faces in doc.mesh
  // The triangles the weld left out of doc.mesh (they repeat a welded vertex; the file keeps
  // them): source vertices, 3 each, and each one's ordinal among the primitive's triangles.
  std::vector<std::uint32_t> left_out;
  std::vector<std::uint32_t> left_out_ordinal;
};

struct Scan {
  std::vector<Prim> prims;
  std::vector<std::uint32_t> source_faces;  // 3 per doc.mesh face
  std::vector<std::uint32_t> prim_of_face;
  std::vector<std::uint32_t> ordinal_of_face;  // per doc.mesh face: its ordinal in its primitive
  std::size_t num_sources = 0;                 // source vertices of the document
  std::map<long, gltf::DracoData> draco;       // decoded payloads, every attribute
};

std::pair<const std::uint8_t*, std::size_t> view_bytes(const Asset& a, std::size_t v, const std::string& file) {
  const Json& views = gltf::array_member(a.json, "bufferViews", file);
  const std::string place = gltf::place_of("bufferView", v);
  if (v >= views.size()) throw InputError(file, place, "does not exist");
  const Json& bv = gltf::object_at(views, v, file, place);
  const std::size_t b = gltf::required_index(bv, "buffer", a.buffers.size(), "buffer", file, place);
  const std::uint64_t off = gltf::uint_member(bv, "byteOffset", 0, file, place);
  const std::uint64_t len = gltf::required_uint(bv, "byteLength", file, place);
  const std::size_t blen = a.buffers[b].bytes.size();
  if (off > blen || len > blen - off) throw InputError(file, place, "is outside its buffer");
  return {a.buffers[b].bytes.data() + off, std::size_t(len)};
}

const Json* draco_of(const Json& prim) {
  const Json* ext = gltf::member(prim, "extensions");
  return ext ? gltf::member(*ext, "KHR_draco_mesh_compression") : nullptr;
}

Scan scan(const Document& doc, const Asset& a) {
  const std::string& file = doc.name;
  Scan sc;
  const Json& accessors = gltf::array_member(a.json, "accessors", file);
  const Json& meshes = gltf::array_member(a.json, "meshes", file);
  std::map<std::size_t, std::size_t> block;  // POSITION accessor -> first source vertex
  std::vector<std::pair<Prim, long>> found;  // with indices accessor
  std::vector<unsigned> modes;
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const Json& prims = gltf::array_member(meshes[m], "primitives", file);
    for (std::size_t p = 0; p < prims.size(); ++p) {
      const Json& prim = prims[p];
      const std::uint64_t mode = gltf::uint_member(prim, "mode", 4, file, gltf::prim_place(m, p));
      const Json* attrs = gltf::member(prim, "attributes");
      if (mode < 4 || !attrs || !gltf::member(*attrs, "POSITION")) continue;
      Prim t;
      t.mesh = m;
      t.prim = p;
      t.position = gltf::required_index(*attrs, "POSITION", accessors.size(), "accessor", file, gltf::prim_place(m, p));
      long indices = -1;
      if (gltf::member(prim, "indices"))
        indices =
            long(gltf::required_index(prim, "indices", accessors.size(), "accessor", file, gltf::prim_place(m, p)));
      if (const Json* d = draco_of(prim))
        t.draco_view = long(gltf::uint_member(*d, "bufferView", 0, file, gltf::prim_place(m, p)));
      block[t.position] = 0;
      found.emplace_back(t, indices);
      modes.push_back(unsigned(mode));
    }
  }
  std::size_t next = 0;
  for (auto& [acc, first] : block) {
    first = next;
    next += std::size_t(gltf::uint_member(accessors[acc], "count", 0, file, gltf::place_of("accessor", acc)));
  }
  if (next != doc.welded_of_source.size()) throw Error(file, "", "internal: glTF source vertices do not match");
  sc.num_sources = next;
  for (std::size_t i = 0; i < found.size(); ++i) {
    Prim t = found[i].first;
    const long indices = found[i].second;
    t.first = block[t.position];
    t.count = std::size_t(gltf::uint_member(accessors[t.position], "count", 0, file, ""));
    std::vector<std::uint32_t> idx;
    if (t.draco_view >= 0) {
      auto it = sc.draco.find(t.draco_view);
      if (it == sc.draco.end()) {
        auto [data, size] = view_bytes(a, std::size_t(t.draco_view), file);
        it = sc.draco
                 .emplace(t.draco_view, gltf::decode_draco(data, size, -1, file,
                                                           gltf::place_of("bufferView", std::size_t(t.draco_view))))
                 .first;
      }
      idx = it->second.faces;
    } else if (indices >= 0) {
      std::vector<double> raw = gltf::read_accessor(a, gltf::resolve_accessor(a, std::size_t(indices)));
      idx.resize(raw.size());
      for (std::size_t k = 0; k < raw.size(); ++k) idx[k] = static_cast<std::uint32_t>(raw[k]);
    } else {
      idx.resize(t.count);
      for (std::size_t k = 0; k < t.count; ++k) idx[k] = static_cast<std::uint32_t>(k);
    }
    t.face_begin = sc.prim_of_face.size();
    std::uint32_t ordinal = 0;
    auto emit = [&](std::uint32_t i0, std::uint32_t i1, std::uint32_t i2) {
      if (i0 >= t.count || i1 >= t.count || i2 >= t.count) throw Error(file, "", "internal: glTF index");
      const std::uint32_t s0 = std::uint32_t(t.first + i0), s1 = std::uint32_t(t.first + i1),
                          s2 = std::uint32_t(t.first + i2);
      const std::uint32_t w0 = doc.welded_of_source[s0], w1 = doc.welded_of_source[s1], w2 = doc.welded_of_source[s2];
      if (w0 == w1 || w1 == w2 || w0 == w2) {
        t.left_out.insert(t.left_out.end(), {s0, s1, s2});
        t.left_out_ordinal.push_back(ordinal++);
        return;
      }
      sc.source_faces.insert(sc.source_faces.end(), {s0, s1, s2});
      sc.prim_of_face.push_back(std::uint32_t(sc.prims.size()));
      sc.ordinal_of_face.push_back(ordinal++);
    };
    const std::size_t n = idx.size();
    const unsigned mode = modes[i];
    if (mode == 4 || t.draco_view >= 0) {
      for (std::size_t k = 0; k + 3 <= n; k += 3) emit(idx[k], idx[k + 1], idx[k + 2]);
    } else if (mode == 5) {
      for (std::size_t k = 0; k + 3 <= n; ++k)
        if (k % 2 == 0) emit(idx[k], idx[k + 1], idx[k + 2]);
        else emit(idx[k + 1], idx[k], idx[k + 2]);
    } else {
      for (std::size_t k = 1; k + 2 <= n; ++k) emit(idx[k], idx[k + 1], idx[0]);
    }
    t.face_end = sc.prim_of_face.size();
    sc.prims.push_back(t);
  }
  if (sc.source_faces.size() != doc.mesh.faces.size()) throw Error(file, "", "internal: glTF faces do not match");
  for (std::size_t i = 0; i < sc.source_faces.size(); ++i)
    if (doc.welded_of_source[sc.source_faces[i]] != doc.mesh.faces[i])
      throw Error(file, "", "internal: glTF faces do not match");
  return sc;
}

int components_of(const std::string& type) {
  if (type == "SCALAR") return 1;
  if (type == "VEC2") return 2;
  if (type == "VEC3") return 3;
  if (type == "VEC4") return 4;
  if (type == "MAT2") return 4;
  if (type == "MAT3") return 9;
  if (type == "MAT4") return 16;
  return 0;
}

// Old values of one attribute of a primitive, count × components, normalized ints as floats.
struct Values {
  int components = 0;
  int component_type = gltf::kFloat;
  bool normalized = false;
  std::string type;
  std::vector<double> v;
};

Values old_values(const Asset& a, const Scan& sc, const Prim& p, const Json& prim, const std::string& name,
                  std::size_t acc_index, bool from_draco, const std::string& file) {
  const std::string place = gltf::place_of("accessor", acc_index);
  const Json& acc = gltf::object_at(gltf::array_member(a.json, "accessors", file), acc_index, file, place);
  Values out;
  out.type = gltf::string_member(acc, "type", file, place);
  out.components = components_of(out.type);
  out.component_type = int(gltf::required_uint(acc, "componentType", file, place));
  if (const Json* n = gltf::member(acc, "normalized")) out.normalized = n->is_boolean() && n->get<bool>();
  const std::size_t count = std::size_t(gltf::required_uint(acc, "count", file, place));
  if (count != p.count)
    throw InputError(file, gltf::prim_place(p.mesh, p.prim),
                     name + " has " + std::to_string(count) + " elements but POSITION has " + std::to_string(p.count));
  const Json* d = from_draco ? draco_of(prim) : nullptr;
  const Json* dattrs = d ? gltf::member(*d, "attributes") : nullptr;
  if (dattrs && gltf::member(*dattrs, name.c_str())) {
    const std::uint64_t id = gltf::required_uint(*dattrs, name.c_str(), file, gltf::prim_place(p.mesh, p.prim));
    const gltf::DracoData& dd = sc.draco.at(p.draco_view);
    const gltf::DracoAttribute* at = nullptr;
    for (const auto& x : dd.attributes)
      if (x.unique_id == id) at = &x;
    if (!at || at->components != out.components || at->values.size() != count * std::size_t(out.components))
      throw InputError(file, gltf::prim_place(p.mesh, p.prim), "the Draco data do not match attribute " + name);
    out.v = at->values;
  } else {
    gltf::AccessorInfo info = gltf::resolve_accessor(a, acc_index);
    out.v = gltf::read_accessor(a, info);
  }
  if (out.normalized && out.component_type != gltf::kFloat)
    for (double& x : out.v) x = gltf::normalize_component(x, out.component_type);
  return out;
}

void put_f32(std::vector<std::uint8_t>& o, double x, const std::string& file, const std::string& place) {
  const float f = static_cast<float>(x);
  if (!std::isfinite(f)) throw OutputError(file, place, "a value is not finite as a 32-bit float");
  std::uint8_t b[4];
  std::memcpy(b, &f, 4);
  o.insert(o.end(), b, b + 4);
}

void put_int(std::vector<std::uint8_t>& o, double x, int t) {
  switch (t) {
    case gltf::kUnsignedByte: o.push_back(static_cast<std::uint8_t>(x)); break;
    case gltf::kByte: o.push_back(static_cast<std::uint8_t>(static_cast<std::int8_t>(x))); break;
    case gltf::kUnsignedShort:
    case gltf::kShort: {
      const auto v = static_cast<std::uint16_t>(t == gltf::kShort ? std::uint16_t(std::int16_t(x)) : std::uint16_t(x));
      o.push_back(std::uint8_t(v & 0xff));
      o.push_back(std::uint8_t(v >> 8));
      break;
    }
    default: gltf::append_u32(o, static_cast<std::uint32_t>(x)); break;
  }
}

bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

// The integer of normalized type t nearest to value v (glTF 2.0 §3.11, the inverse of
// normalize_component), clamped to the type's range.
double quantize_normalized(double v, int t) {
  switch (t) {
    case gltf::kByte: return std::round(std::clamp(v, -1.0, 1.0) * 127.0);
    case gltf::kUnsignedByte: return std::round(std::clamp(v, 0.0, 1.0) * 255.0);
    case gltf::kShort: return std::round(std::clamp(v, -1.0, 1.0) * 32767.0);
    case gltf::kUnsignedShort: return std::round(std::clamp(v, 0.0, 1.0) * 65535.0);
    default: return v;
  }
}

// ---- the steps of rewrite_gltf --------------------------------------------------------------

// The new data while the rewrite builds them: bufferViews and accessors appended to the JSON,
// their bytes to `extra` (the GLB binary chunk grown, or the bytes of one new buffer).
struct Out {
  Json& json;
  bool into_bin = false;         // the new data go into the GLB binary chunk (buffer 0)
  std::size_t buffer_index = 0;  // the buffer the new bufferViews point into
  std::vector<std::uint8_t> extra;

  std::size_t add_view(const std::vector<std::uint8_t>& bytes, int target) {
    extra.resize((extra.size() + 3) & ~std::size_t(3), 0);
    Json bv = Json::object();
    bv["buffer"] = buffer_index;
    bv["byteOffset"] = extra.size();
    bv["byteLength"] = bytes.size();
    if (target) bv["target"] = target;  // (0: none, as for a Draco payload)
    extra.insert(extra.end(), bytes.begin(), bytes.end());
    json["bufferViews"].push_back(bv);
    return json["bufferViews"].size() - 1;
  }
  std::size_t add_accessor(Json acc) {
    json["accessors"].push_back(std::move(acc));
    return json["accessors"].size() - 1;
  }
};

Out start_output(Asset& a) {
  Out out{a.json, false, 0, {}};
  if (!a.json.contains("bufferViews")) a.json["bufferViews"] = Json::array();
  if (!a.json.contains("accessors")) a.json["accessors"] = Json::array();
  out.into_bin = a.glb && !a.buffers.empty() && a.buffers[0].kind == gltf::BufferKind::glb_bin;
  if (out.into_bin) out.extra = a.buffers[0].bytes;
  out.buffer_index = out.into_bin ? 0 : a.buffers.size();
  return out;
}

// The new vertex that keeps each old source vertex alone with weight 1 (none: 0xFFFFFFFF).
std::vector<std::uint32_t> kept_vertices(const Rewrite& r, std::size_t num_sources) {
  std::vector<std::uint32_t> kept(num_sources, 0xFFFFFFFFu);
  for (std::size_t v = r.num_vertices(); v-- > 0;)
    if (r.offsets[v + 1] == r.offsets[v] + 1 && r.weights[r.offsets[v]] == 1.0 && r.sources[r.offsets[v]] < num_sources)
      kept[r.sources[r.offsets[v]]] = std::uint32_t(v);
  return kept;
}

// The new triangles of each primitive, 3 new vertices each: the rewrite's faces in their order,
// and, as write_document keeps them, the triangles the weld left out of doc.mesh whose source
// vertices the rewrite keeps, each before the first new face whose origin came after it in the
// file (so that an identity rewrite writes the file's triangles in the file's order, and the
// read-back welds as the input did: dropping them would open rings the weld saw closed).
std::vector<std::vector<std::uint32_t>> faces_by_primitive(const Scan& sc, const Rewrite& r, std::size_t num_sources) {
  std::vector<std::vector<std::uint32_t>> new_faces(sc.prims.size());
  for (std::size_t f = 0; f < r.num_faces(); ++f)
    new_faces[sc.prim_of_face[r.face_origin[f]]].push_back(std::uint32_t(f));
  std::vector<std::uint32_t> kept;
  for (const Prim& p : sc.prims)
    if (!p.left_out.empty() && kept.empty()) kept = kept_vertices(r, num_sources);
  std::vector<std::vector<std::uint32_t>> tris(sc.prims.size());
  for (std::size_t pi = 0; pi < sc.prims.size(); ++pi) {
    const Prim& p = sc.prims[pi];
    std::vector<std::uint32_t>& out = tris[pi];
    std::size_t next = 0;  // the next left-out triangle
    auto left_out_before = [&](std::uint32_t ordinal) {
      for (; next < p.left_out_ordinal.size() && p.left_out_ordinal[next] < ordinal; ++next) {
        const std::uint32_t* s = &p.left_out[3 * next];
        if (kept[s[0]] != 0xFFFFFFFFu && kept[s[1]] != 0xFFFFFFFFu && kept[s[2]] != 0xFFFFFFFFu)
          out.insert(out.end(), {kept[s[0]], kept[s[1]], kept[s[2]]});
      }
    };
    for (std::uint32_t f : new_faces[pi]) {
      left_out_before(sc.ordinal_of_face[r.face_origin[f]]);
      out.insert(out.end(),
                 {r.faces[3 * std::size_t(f)], r.faces[3 * std::size_t(f) + 1], r.faces[3 * std::size_t(f) + 2]});
    }
    left_out_before(0xFFFFFFFFu);
  }
  return tris;
}

// Primitives with the same POSITION accessor, attributes, targets and Draco data share their
// new accessors (so that the welded mesh stays connected across them, as the reader welds).
std::vector<std::vector<std::size_t>> group_primitives(const Json& json, const Scan& sc) {
  std::vector<std::vector<std::size_t>> groups;
  std::map<std::string, std::size_t> group_of;
  for (std::size_t pi = 0; pi < sc.prims.size(); ++pi) {
    const Json& prim = json["meshes"][sc.prims[pi].mesh]["primitives"][sc.prims[pi].prim];
    std::string key = prim["attributes"].dump();
    if (prim.contains("targets")) key += "|" + prim["targets"].dump();
    if (const Json* d = draco_of(prim)) key += "|" + d->dump();
    auto [it, fresh] = group_of.try_emplace(key, groups.size());
    if (fresh) groups.emplace_back();
    groups[it->second].push_back(pi);
  }
  return groups;
}

// One group of primitives being rebuilt: its first primitive (whose attributes all share), the
// new vertices its faces use (in order of the new vertex index) and their local indices.
struct Group {
  const Asset& a;
  const Scan& sc;
  const Rewrite& r;
  const Prim& p;
  std::string file, place;
  Json prim0;  // a copy of the first primitive, as it was
  bool draco = false;
  std::vector<std::uint32_t> verts;
  std::vector<double> weight_sum;  // per old vertex, over every WEIGHTS_n set

  // The old vertex (relative to p.first) with the largest weight in new vertex v.
  std::size_t dominant(std::uint32_t v) const {
    std::size_t best = r.offsets[v];
    for (std::size_t k = best + 1; k < r.offsets[v + 1]; ++k)
      if (r.weights[k] > r.weights[best]) best = k;
    return std::size_t(r.sources[best]) - p.first;
  }
};

// The group's vertices: those its faces use, sorted; local[v] set to each one's new index.
// Primitives of the group left without faces are added to `emptied`.
std::vector<std::uint32_t> group_vertices(const std::vector<std::size_t>& group, const Scan& sc, const Rewrite& r,
                                          const std::vector<std::vector<std::uint32_t>>& tris_of,
                                          std::vector<std::uint32_t>& local,
                                          std::set<std::pair<std::size_t, std::size_t>>& emptied,
                                          const std::string& file) {
  const Prim& p = sc.prims[group[0]];
  std::vector<std::uint32_t> verts;
  for (std::size_t pi : group) {
    if (tris_of[pi].empty()) emptied.insert({sc.prims[pi].mesh, sc.prims[pi].prim});
    verts.insert(verts.end(), tris_of[pi].begin(), tris_of[pi].end());
  }
  if (verts.empty()) return verts;
  std::sort(verts.begin(), verts.end());
  verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
  for (std::size_t i = 0; i < verts.size(); ++i) {
    local[verts[i]] = std::uint32_t(i);
    for (std::size_t k = r.offsets[verts[i]]; k < r.offsets[verts[i] + 1]; ++k)
      if (r.sources[k] < p.first || r.sources[k] >= p.first + p.count)
        throw Error(file, gltf::prim_place(p.mesh, p.prim),
                    "internal: a new vertex of this primitive has a source in another POSITION accessor");
  }
  return verts;
}

// Sum of the skin weights of each old vertex over every WEIGHTS_n set: the copied weights are
// divided by it, so that they sum to 1 (glTF 2.0 §3.7.3.3) even where the input's do not.
std::vector<double> skin_weight_sums(const Group& g) {
  std::vector<double> weight_sum(g.p.count, 0.0);
  for (auto it = g.prim0["attributes"].begin(); it != g.prim0["attributes"].end(); ++it)
    if (starts_with(it.key(), "WEIGHTS_") && it.value().is_number_unsigned()) {
      const Values w = old_values(g.a, g.sc, g.p, g.prim0, it.key(), it.value().get<std::size_t>(), g.draco, g.file);
      if (w.components <= 0) continue;
      for (std::size_t e = 0; e < g.p.count; ++e)
        for (std::size_t c = 0; c < std::size_t(w.components); ++c)
          weight_sum[e] += w.v[e * std::size_t(w.components) + c];
    }
  return weight_sum;
}

// A coordinate stored in integer type `t` (KHR_mesh_quantization): normalized, or the integer
// itself; rounded to the nearest and clamped to the type's range.
double quantize_position(double x, int t, bool normalized) {
  if (normalized) return quantize_normalized(x, t);
  switch (t) {
    case gltf::kByte: return std::clamp(std::round(x), -128.0, 127.0);
    case gltf::kUnsignedByte: return std::clamp(std::round(x), 0.0, 255.0);
    case gltf::kShort: return std::clamp(std::round(x), -32768.0, 32767.0);
    default: return std::clamp(std::round(x), 0.0, 65535.0);
  }
}

// The new positions with their min and max (required for POSITION): as 32-bit floats, or in the
// input accessor's integer type when it had one (KHR_mesh_quantization, also under Draco), so
// that a quantized asset stays quantized; elements padded to 4 bytes (*stride then set).
Json position_accessor(const Group& g, std::vector<std::uint8_t>& bytes, std::size_t& stride,
                       const std::string& aplace) {
  const std::string place = gltf::place_of("accessor", g.p.position);
  const Json& old = gltf::object_at(gltf::array_member(g.a.json, "accessors", g.file), g.p.position, g.file, place);
  const int t = int(gltf::required_uint(old, "componentType", g.file, place));
  const bool integer = t == gltf::kByte || t == gltf::kUnsignedByte || t == gltf::kShort || t == gltf::kUnsignedShort;
  const Json* nj = gltf::member(old, "normalized");
  const bool normalized = integer && nj && nj->is_boolean() && nj->get<bool>();
  double lo[3], hi[3];
  for (std::size_t i = 0; i < g.verts.size(); ++i) {
    const std::size_t element_start = bytes.size();
    for (std::size_t k = 0; k < 3; ++k) {
      const double p = g.r.positions[3 * std::size_t(g.verts[i]) + k];
      double x = double(static_cast<float>(p));
      if (integer) {
        x = quantize_position(p, t, normalized);
        put_int(bytes, x, t);
      } else {
        put_f32(bytes, x, g.file, aplace);
      }
      if (i == 0 || x < lo[k]) lo[k] = x;
      if (i == 0 || x > hi[k]) hi[k] = x;
    }
    while ((bytes.size() - element_start) % 4) bytes.push_back(0);
    if (i == 0) stride = bytes.size();
  }
  Json acc = Json::object();
  acc["componentType"] = integer ? t : gltf::kFloat;
  if (normalized) acc["normalized"] = true;
  acc["count"] = g.verts.size();
  acc["type"] = "VEC3";
  acc["min"] = {lo[0], lo[1], lo[2]};
  acc["max"] = {hi[0], hi[1], hi[2]};
  return acc;
}

// The value of attribute `name` at new vertex v: its sources' values blended by their weights;
// normals and tangents renormalized (a tangent keeps its dominant source's handedness).
void blend_value(const Group& g, const Values& old, const std::string& name, bool target, std::uint32_t v,
                 std::vector<double>& val) {
  const std::size_t nc = val.size();
  const Rewrite& r = g.r;
  std::fill(val.begin(), val.end(), 0.0);
  for (std::size_t k = r.offsets[v]; k < r.offsets[v + 1]; ++k)
    for (std::size_t c = 0; c < nc; ++c)
      val[c] += r.weights[k] * old.v[(std::size_t(r.sources[k]) - g.p.first) * nc + c];
  if (target || (name != "NORMAL" && name != "TANGENT") || nc < 3) return;
  double len = std::sqrt(val[0] * val[0] + val[1] * val[1] + val[2] * val[2]);
  if (!(len > 1e-6)) {  // opposite normals cancel (a Loop vertex at a cube corner): take the dominant one
    for (std::size_t c = 0; c < 3; ++c) val[c] = old.v[g.dominant(v) * nc + c];
    len = std::sqrt(val[0] * val[0] + val[1] * val[1] + val[2] * val[2]);
  }
  if (len > 0)
    for (std::size_t c = 0; c < 3; ++c) val[c] /= len;
  if (name == "TANGENT" && nc == 4) val[3] = old.v[g.dominant(v) * nc + 3];
}

// Any attribute but the primitive's POSITION: values copied from the dominant source or blended,
// written as floats or in their own integer type; elements padded to 4 bytes (*stride then set).
Json attribute_accessor(const Group& g, const std::string& name, std::size_t acc_index, bool from_draco, bool target,
                        std::vector<std::uint8_t>& bytes, std::size_t& stride, const std::string& aplace) {
  Values old = old_values(g.a, g.sc, g.p, g.prim0, name, acc_index, from_draco, g.file);
  const std::size_t nc = std::size_t(old.components);
  if (nc == 0) throw InputError(g.file, gltf::place_of("accessor", acc_index), "unknown accessor type");
  // Integer data that are not normalized (JOINTS_n, ids) and skin weights are copied from
  // the dominant source: a joint index cannot be averaged, and WEIGHTS_n belong to it.
  const bool integer = old.component_type != gltf::kFloat && !old.normalized;
  const bool copy = integer || starts_with(name, "JOINTS_") || starts_with(name, "WEIGHTS_");
  const bool keep_type = starts_with(name, "JOINTS_") && integer;
  // Normalized integers (KHR_mesh_quantization UVs, normals, colours) are interpolated as
  // the values they stand for, then quantized again to their own type.
  const bool requantize = !copy && old.normalized && old.component_type != gltf::kFloat;
  std::vector<double> val(nc);
  stride = 0;
  std::vector<double> lo(nc, 0), hi(nc, 0);
  for (std::size_t i = 0; i < g.verts.size(); ++i) {
    const std::uint32_t v = g.verts[i];
    if (copy) {
      const std::size_t s = g.dominant(v);
      for (std::size_t c = 0; c < nc; ++c) val[c] = old.v[s * nc + c];
      if (starts_with(name, "WEIGHTS_") && !target && g.weight_sum[s] > 0)
        for (std::size_t c = 0; c < nc; ++c) val[c] /= g.weight_sum[s];
    } else {
      blend_value(g, old, name, target, v, val);
    }
    const std::size_t element_start = bytes.size();
    for (std::size_t c = 0; c < nc; ++c) {
      const double q = requantize ? quantize_normalized(val[c], old.component_type) : val[c];
      if (keep_type || requantize) put_int(bytes, q, old.component_type);
      else put_f32(bytes, val[c], g.file, aplace);
      const double x = keep_type || requantize ? q : double(static_cast<float>(val[c]));
      if (i == 0 || x < lo[c]) lo[c] = x;
      if (i == 0 || x > hi[c]) hi[c] = x;
    }
    while ((bytes.size() - element_start) % 4) bytes.push_back(0);  // vertex attributes: 4-byte aligned elements
    if (i == 0) stride = bytes.size();
  }
  Json acc = Json::object();
  acc["componentType"] = keep_type || requantize ? old.component_type : gltf::kFloat;
  if (requantize) acc["normalized"] = true;
  acc["count"] = g.verts.size();
  acc["type"] = old.type;
  if (name == "POSITION") {  // a morph target's displacements: min/max are required
    acc["min"] = Json(lo);
    acc["max"] = Json(hi);
  }
  return acc;
}

// The values of dense attribute bytes: `count` elements of `nc` components of type `t`, each
// element `stride` bytes after the previous one.
std::vector<double> values_of_bytes(const std::vector<std::uint8_t>& bytes, int t, std::size_t nc, std::size_t stride,
                                    std::size_t count) {
  const std::size_t cs = gltf::component_size(t);
  std::vector<double> v(count * nc);
  for (std::size_t e = 0; e < count; ++e)
    for (std::size_t c = 0; c < nc; ++c) {
      const std::uint8_t* q = bytes.data() + e * stride + c * cs;
      switch (t) {
        case gltf::kByte: v[e * nc + c] = double(std::int8_t(q[0])); break;
        case gltf::kUnsignedByte: v[e * nc + c] = q[0]; break;
        case gltf::kShort: v[e * nc + c] = double(std::int16_t(std::uint16_t(q[0] | q[1] << 8))); break;
        case gltf::kUnsignedShort: v[e * nc + c] = double(std::uint16_t(q[0] | q[1] << 8)); break;
        case gltf::kFloat: {
          float f;
          std::memcpy(&f, q, 4);
          v[e * nc + c] = f;
          break;
        }
        default: {
          std::uint32_t u;
          std::memcpy(&u, q, 4);
          v[e * nc + c] = u;
          break;
        }
      }
    }
  return v;
}

// The Draco attribute that carries a rebuilt attribute (accessor `acc`, its dense `bytes`): the
// input's attribute of that name gives the unique id, the type and the quantization bits.
gltf::DracoAttribute draco_attribute(const Group& g, const std::string& name, const Json& acc,
                                     const std::vector<std::uint8_t>& bytes, std::size_t stride) {
  const Json& ids = *gltf::member(*draco_of(g.prim0), "attributes");
  const std::uint64_t id = gltf::required_uint(ids, name.c_str(), g.file, g.place);
  gltf::DracoAttribute d;
  for (const gltf::DracoAttribute& x : g.sc.draco.at(g.p.draco_view).attributes)
    if (x.unique_id == id) d = x;
  d.unique_id = std::uint32_t(id);
  d.values.clear();
  const int t = acc["componentType"].get<int>();
  const std::size_t nc = std::size_t(components_of(acc["type"].get<std::string>()));
  d.components = int(nc);
  d.data_type = gltf::draco_data_type(t);
  d.normalized = acc.contains("normalized") && acc["normalized"].get<bool>();
  d.values = values_of_bytes(bytes, t, nc, stride ? stride : nc * gltf::component_size(t), g.verts.size());
  return d;
}

// Rebuilds one attribute set (the attributes, or one morph target) into new accessors; returns
// the new set (name -> accessor index). With `draco`, the attributes of the input's Draco map
// get accessors without data and go into *draco instead (the primitive is compressed again).
Json rebuild_set(const Group& g, Out& out, const Json& set, bool from_draco, bool target,
                 std::vector<gltf::DracoAttribute>* draco = nullptr) {
  const Json* ids = draco ? gltf::member(*draco_of(g.prim0), "attributes") : nullptr;
  Json fresh = Json::object();
  for (auto it = set.begin(); it != set.end(); ++it) {
    const std::string name = it.key();
    const std::string aplace = g.place + " " + name;
    if (!it.value().is_number_unsigned())
      throw InputError(g.file, g.place, "attribute " + name + " is not an accessor index");
    const std::size_t acc_index = it.value().get<std::size_t>();
    if (acc_index >= out.json["accessors"].size())
      throw InputError(g.file, g.place, "attribute " + name + " does not exist");
    std::vector<std::uint8_t> bytes;
    std::size_t stride = 0;  // set when elements are padded to 4 bytes
    const Json acc = name == "POSITION" && !target
                         ? position_accessor(g, bytes, stride, aplace)
                         : attribute_accessor(g, name, acc_index, from_draco, target, bytes, stride, aplace);
    Json a2 = Json::object();
    if (ids && ids->is_object() && gltf::member(*ids, name.c_str())) {
      draco->push_back(draco_attribute(g, name, acc, bytes, stride));
    } else {
      // Element sizes are multiples of 4 except small JOINTS, which are VEC4 (4 or 8 bytes).
      a2["bufferView"] = out.add_view(bytes, 34962);
      const std::size_t element = std::size_t(components_of(acc["type"].get<std::string>())) *
                                  gltf::component_size(acc["componentType"].get<int>());
      if (stride > element) out.json["bufferViews"].back()["byteStride"] = stride;
    }
    for (auto jt = acc.begin(); jt != acc.end(); ++jt) a2[jt.key()] = jt.value();
    fresh[name] = out.add_accessor(a2);
  }
  return fresh;
}

// New indices of one primitive's triangles (new vertices, 3 each; 16-bit while the group's
// vertices fit), its new attributes and targets; mode dropped.
void rewrite_primitive(Out& out, Json& prim, const Group& g, const std::vector<std::uint32_t>& tris,
                       const std::vector<std::uint32_t>& local, const Json& attributes, const Json& targets) {
  prim["attributes"] = attributes;
  if (!targets.is_null()) prim["targets"] = targets;
  std::vector<std::uint8_t> ib;
  const bool wide = g.verts.size() > 65535;
  for (std::uint32_t v : tris) {
    const std::uint32_t li = local[v];
    if (wide) gltf::append_u32(ib, li);
    else put_int(ib, li, gltf::kUnsignedShort);
  }
  Json ia = Json::object();
  ia["bufferView"] = out.add_view(ib, 34963);
  ia["componentType"] = wide ? gltf::kUnsignedInt : gltf::kUnsignedShort;
  ia["count"] = tris.size();
  ia["type"] = "SCALAR";
  prim["indices"] = out.add_accessor(ia);
  prim.erase("mode");
}

// Draco's encoding and decoding speed for a primitive compressed again after a topology change
// (0 smallest … 10 fastest): 5, the default of Draco's encoder and of gltf-transform's draco.
constexpr int kDracoSpeed = 5;

// One primitive of a Draco group compressed again (KHR_draco_mesh_compression): its triangles and
// the group's Draco attributes in a new payload (the input's method, unique ids and quantization
// bits), an indices accessor without data, the extension pointed at the payload, and POSITION's
// min/max taken from the payload as it decodes.
void rewrite_draco_primitive(Out& out, Json& prim, const Group& g, const std::vector<std::uint32_t>& tris,
                             const std::vector<std::uint32_t>& local, const Json& attributes, const Json& targets,
                             const std::vector<gltf::DracoAttribute>& draco, bool shared) {
  prim["attributes"] = attributes;
  if (!targets.is_null()) prim["targets"] = targets;
  gltf::DracoData m;
  m.num_points = g.verts.size();
  m.attributes = draco;
  // Primitives sharing the new accessors must decode their points in one order: sequential.
  m.method = shared ? 0 : g.sc.draco.at(g.p.draco_view).method;
  m.faces.reserve(tris.size());
  for (std::uint32_t v : tris) m.faces.push_back(local[v]);
  gltf::DracoData decoded;
  const std::vector<std::uint8_t> payload = gltf::encode_new_draco(m, kDracoSpeed, decoded, g.file, g.place);
  Json ia = Json::object();
  ia["componentType"] = m.num_points > 65535 ? gltf::kUnsignedInt : gltf::kUnsignedShort;
  ia["count"] = tris.size();
  ia["type"] = "SCALAR";
  prim["indices"] = out.add_accessor(ia);
  prim.erase("mode");
  prim["extensions"]["KHR_draco_mesh_compression"]["bufferView"] = out.add_view(payload, 0);
  const std::uint64_t pid =
      gltf::required_uint(prim["extensions"]["KHR_draco_mesh_compression"]["attributes"], "POSITION", g.file, g.place);
  for (const gltf::DracoAttribute& d : decoded.attributes)
    if (d.unique_id == pid && d.components == 3 && !d.values.empty()) {
      std::vector<double> lo(d.values.begin(), d.values.begin() + 3), hi = lo;
      for (std::size_t i = 0; i < d.values.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], d.values[i]);
        hi[i % 3] = std::max(hi[i % 3], d.values[i]);
      }
      Json& pa = out.json["accessors"][attributes["POSITION"].get<std::size_t>()];
      pa["min"] = Json(lo);
      pa["max"] = Json(hi);
    }
}

// Rebuilds every group of primitives that keeps faces; returns the (mesh, primitive) pairs left
// without faces.
std::set<std::pair<std::size_t, std::size_t>> rebuild_primitives(const Asset& a, const Scan& sc, const Rewrite& r,
                                                                 Out& out, const std::string& file) {
  const std::vector<std::vector<std::uint32_t>> tris_of = faces_by_primitive(sc, r, sc.num_sources);
  std::vector<std::uint32_t> local(r.num_vertices(), 0xFFFFFFFFu);
  std::set<std::pair<std::size_t, std::size_t>> emptied;
  for (const std::vector<std::size_t>& group : group_primitives(out.json, sc)) {
    const Prim& p = sc.prims[group[0]];
    Group g{a, sc, r, p, file, gltf::prim_place(p.mesh, p.prim), Json(), p.draco_view >= 0, {}, {}};
    g.verts = group_vertices(group, sc, r, tris_of, local, emptied, file);
    if (g.verts.empty()) continue;
    g.prim0 = out.json["meshes"][p.mesh]["primitives"][p.prim];
    g.weight_sum = skin_weight_sums(g);
    std::vector<gltf::DracoAttribute> draco;  // the attributes a Draco group compresses again
    const Json attributes = rebuild_set(g, out, g.prim0["attributes"], g.draco, false, g.draco ? &draco : nullptr);
    Json targets;
    if (g.prim0.contains("targets") && g.prim0["targets"].is_array()) {
      targets = Json::array();
      for (const Json& t : g.prim0["targets"]) targets.push_back(rebuild_set(g, out, t, false, true));
    }
    for (std::size_t pi : group) {
      if (tris_of[pi].empty()) continue;
      Json& prim = out.json["meshes"][sc.prims[pi].mesh]["primitives"][sc.prims[pi].prim];
      if (g.draco)
        rewrite_draco_primitive(out, prim, g, tris_of[pi], local, attributes, targets, draco, group.size() > 1);
      else rewrite_primitive(out, prim, g, tris_of[pi], local, attributes, targets);
    }
    for (std::uint32_t v : g.verts) local[v] = 0xFFFFFFFFu;
  }
  return emptied;
}

// Primitives left without faces go; then meshes left without primitives, and the nodes' uses
// of them (with their skin and morph weights).
void drop_emptied(Json& json, const std::set<std::pair<std::size_t, std::size_t>>& emptied) {
  if (emptied.empty()) return;
  Json& meshes = json["meshes"];
  std::vector<long> new_index(meshes.size(), -1);
  Json kept = Json::array();
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    Json mesh = meshes[m];
    Json prims = Json::array();
    for (std::size_t p = 0; p < mesh["primitives"].size(); ++p)
      if (!emptied.count({m, p})) prims.push_back(mesh["primitives"][p]);
    if (prims.empty()) continue;
    mesh["primitives"] = prims;
    new_index[m] = long(kept.size());
    kept.push_back(mesh);
  }
  meshes = kept;
  if (meshes.empty()) json.erase("meshes");
  if (!json.contains("nodes")) return;
  for (Json& node : json["nodes"]) {
    if (!node.contains("mesh") || !node["mesh"].is_number_unsigned()) continue;
    const std::size_t m = node["mesh"].get<std::size_t>();
    if (m < new_index.size() && new_index[m] >= 0) {
      node["mesh"] = new_index[m];
    } else {
      node.erase("mesh");
      node.erase("skin");
      node.erase("weights");
    }
  }
}

// The Draco extension stays declared only while a primitive uses it.
void drop_unused_draco(Json& json, const std::string& file) {
  if (json.contains("meshes"))
    for (const Json& mesh : json["meshes"])
      for (const Json& prim : gltf::array_member(mesh, "primitives", file))
        if (draco_of(prim)) return;
  for (const char* key : {"extensionsUsed", "extensionsRequired"})
    if (json.contains(key) && json[key].is_array()) {
      Json list = Json::array();
      for (const Json& e : json[key])
        if (!(e.is_string() && e.get<std::string>() == "KHR_draco_mesh_compression")) list.push_back(e);
      if (list.empty()) json.erase(key);
      else json[key] = list;
    }
}

// Declares where the new data live: the GLB binary chunk grown, a new data-URI buffer (GLB
// without one) or a new external file (.gltf, named to clash with no resource). Returns the
// resources of the intermediate asset.
std::vector<Resource> attach_new_data(Out& out, bool glb, const std::vector<Resource>& old_resources) {
  Json& json = out.json;
  std::vector<Resource> resources = old_resources;
  if (!json.contains("buffers")) json["buffers"] = Json::array();
  if (out.into_bin) {
    json["buffers"][0]["byteLength"] = out.extra.size();
    return resources;
  }
  if (out.extra.empty()) return resources;  // (every face gone: no new data, and a 0-byte buffer is invalid)
  Json b = Json::object();
  if (glb) {
    b["uri"] = "data:application/octet-stream;base64," + gltf::base64_encode(out.extra.data(), out.extra.size());
  } else {
    std::set<std::string> taken;
    for (const Resource& res : resources) taken.insert(res.uri);
    std::string name = "wm_rewrite.bin";
    for (int i = 1; taken.count(name); ++i) name = "wm_rewrite_" + std::to_string(i) + ".bin";
    b["uri"] = gltf::percent_encode(name);
    resources.push_back(Resource{name, out.extra});
  }
  b["byteLength"] = out.extra.size();
  json["buffers"].push_back(b);
  return resources;
}

// The intermediate asset's bytes: the JSON text in the input's indentation, in a GLB container
// (with the grown binary chunk) when the input was one.
std::vector<std::uint8_t> serialize(const Asset& a, const Out& out, const std::string& file) {
  std::vector<std::uint8_t> bytes;
  const std::string text = a.json.dump(a.indent, a.indent_char, false, Json::error_handler_t::replace);
  if (!a.glb) return std::vector<std::uint8_t>(text.begin(), text.end());
  const std::size_t jlen = (text.size() + 3) & ~std::size_t(3);
  const std::size_t blen = out.into_bin ? (out.extra.size() + 3) & ~std::size_t(3) : 0;
  const std::size_t total = 12 + 8 + jlen + (out.into_bin ? 8 + blen : 0);
  if (total > 0xFFFFFFFFull) throw OutputError(file, "", "the GLB would exceed 4 GiB");
  bytes.insert(bytes.end(), {'g', 'l', 'T', 'F'});
  gltf::append_u32(bytes, 2);
  gltf::append_u32(bytes, std::uint32_t(total));
  gltf::append_u32(bytes, std::uint32_t(jlen));
  gltf::append_u32(bytes, gltf::kChunkJson);
  bytes.insert(bytes.end(), text.begin(), text.end());
  bytes.resize(bytes.size() + jlen - text.size(), ' ');
  if (out.into_bin) {
    gltf::append_u32(bytes, std::uint32_t(blen));
    gltf::append_u32(bytes, gltf::kChunkBin);
    bytes.insert(bytes.end(), out.extra.begin(), out.extra.end());
    bytes.resize(bytes.size() + blen - out.extra.size(), 0);
  }
  return bytes;
}

}  // namespace

std::vector<std::uint32_t> gltf_source_faces(const Document& doc) {
  gltf::LoadContext ctx;
  ctx.resources = &doc.resources;
  Asset a = gltf::load_asset(doc.bytes, doc.name, ctx);
  return scan(doc, a).source_faces;
}

Output rewrite_gltf(const Document& doc, const Rewrite& r, const WriteOptions& options) {
  const std::string& file = doc.name;
  // The asset re-read and its primitives enumerated as the reader did (checks they match doc).
  gltf::LoadContext ctx;
  ctx.resources = &doc.resources;
  Asset a = gltf::load_asset(doc.bytes, file, ctx);
  const Scan sc = scan(doc, a);
  // New accessors and indices for every primitive that keeps faces.
  Out out = start_output(a);
  const auto emptied = rebuild_primitives(a, sc, r, out, file);
  // Primitives, meshes and the Draco declaration that nothing uses any more go.
  drop_emptied(a.json, emptied);
  drop_unused_draco(a.json, file);
  // The new data attached and the intermediate asset assembled.
  std::vector<Resource> resources = attach_new_data(out, a.glb, doc.resources);
  std::vector<std::uint8_t> bytes = serialize(a, out, file);
  // Read back (which checks it) and written as the position writer writes.
  Document nd = read_document(std::move(bytes), doc.name, ReadOptions{}, std::move(resources));
  return write_document(nd, nd.mesh.positions, options);
}

}  // namespace wm::io
