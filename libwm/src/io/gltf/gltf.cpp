// glTF 2.0 reader and writer (.gltf with external or data-URI buffers, .glb), with
// KHR_mesh_quantization and KHR_draco_mesh_compression (docs/design.md §4, §10, §11; docs/gltf.md).
//
// Read: every triangle primitive (mode 4, or strips and fans turned into triangles) of every
// mesh. Source vertices are the elements of each distinct POSITION accessor used by such a
// primitive, accessors in index order (Draco: the decoded points). Vertices split at UV or normal
// seams are welded by exact position, per accessor, so that the topology is visible, but a vertex
// whose ring the index buffer closes stays whole (io/weld.hpp: quantized copies). Node
// transforms are ignored: the mesh is in the coordinates stored in the accessors (docs/design.md §4).
// A triangle that repeats a vertex after welding is left out of the mesh (it stays in the file)
// with a warning. Points and lines are passed through untouched.
//
// Write: the JSON is kept as parsed (member order and unknown members included) and only
// position bytes change: the base bufferView or the sparse values of each POSITION accessor,
// requantized for integer types, or the re-encoded Draco payload. The only JSON edits are the
// POSITION accessors' min/max, bufferView offsets and lengths and buffer lengths when a Draco
// payload changes size, and what a gltf <-> glb conversion needs (buffers merged into the GLB
// binary chunk, images embedded, or the binary chunk written as a sidecar file).
#include <algorithm>
#include <iterator>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>

#include "io/formats.hpp"
#include "io/gltf/gltf.hpp"
#include "io/weld.hpp"
#include "wm/error.hpp"
#include "wm/gltf.hpp"

namespace wm::io {

// ================================================================================================
// Reader
// ================================================================================================

namespace {

using gltf::Asset;
using gltf::Json;

// Where the positions of one POSITION accessor are stored.
struct PositionSource {
  std::size_t accessor = 0;
  std::size_t first = 0, count = 0;  // source vertices [first, first + count)
  int component_type = gltf::kFloat;
  bool normalized = false;
  long draco_view = -1;        // bufferView of the Draco payload, or -1
  std::uint32_t draco_id = 0;  // unique id of the Draco position attribute
  int draco_data_type = 0;
  PositionStorage storage;
};

struct GltfLayout : detail::SourceLayout {
  std::vector<PositionSource> sources;
};

const char* component_name(int t) {
  switch (t) {
    case gltf::kByte: return "byte";
    case gltf::kUnsignedByte: return "unsigned byte";
    case gltf::kShort: return "short";
    case gltf::kUnsignedShort: return "unsigned short";
    case gltf::kUnsignedInt: return "unsigned int";
    default: return "float";
  }
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::fabs(x));
  return m;
}

// Spacing of 32-bit floats near |x| = m.
double float_step(double m) {
  if (!(m > 0) || !std::isfinite(m)) return std::ldexp(1.0, -149);
  int e;
  std::frexp(m, &e);  // m in [2^(e-1), 2^e)
  return std::max(std::ldexp(1.0, e - 24), std::ldexp(1.0, -149));
}

double integer_step(int t, bool normalized) {
  if (!normalized) return 1.0;
  switch (t) {
    case gltf::kByte: return 1.0 / 127;
    case gltf::kUnsignedByte: return 1.0 / 255;
    case gltf::kShort: return 1.0 / 32767;
    case gltf::kUnsignedShort: return 1.0 / 65535;
    default: return 1.0;
  }
}

std::string storage_kind(int t, bool normalized) {
  return t == gltf::kFloat ? std::string("float") : std::string(normalized ? "normalized " : "") + component_name(t);
}

struct TrianglePrimitive {
  std::size_t mesh, prim;
  unsigned mode;
  std::size_t position;
  long indices = -1;
  long draco_view = -1;
  std::uint32_t draco_position = 0;
};

const Json* draco_extension(const Json& prim) {
  const Json* ext = gltf::member(prim, "extensions");
  return ext ? gltf::member(*ext, "KHR_draco_mesh_compression") : nullptr;
}

// The bytes of bufferView v.
std::pair<const std::uint8_t*, std::size_t> view_bytes(const Asset& a, std::size_t v, const std::string& file) {
  const Json& views = gltf::array_member(a.json, "bufferViews", file);
  const std::string place = gltf::place_of("bufferView", v);
  if (v >= views.size()) throw InputError(file, place, "does not exist");
  const Json& bv = gltf::object_at(views, v, file, place);
  std::size_t b = gltf::required_index(bv, "buffer", a.buffers.size(), "buffer", file, place);
  std::uint64_t off = gltf::uint_member(bv, "byteOffset", 0, file, place);
  std::uint64_t len = gltf::required_uint(bv, "byteLength", file, place);
  const std::size_t blen = a.buffers[b].bytes.size();
  if (off > blen || len > blen - off)
    throw InputError(file, place,
                     "bytes " + std::to_string(off) + ".." + std::to_string(off + len) + " are outside buffer " +
                         std::to_string(b) + " (" + std::to_string(blen) + " bytes)");
  return {a.buffers[b].bytes.data() + off, std::size_t(len)};
}

// Step 1: the triangle primitives of every mesh (points and lines are passed through).
std::vector<TrianglePrimitive> triangle_primitives(const Asset& a) {
  const std::string& file = a.name;
  const Json& accessors = gltf::array_member(a.json, "accessors", file);
  const Json& views = gltf::array_member(a.json, "bufferViews", file);
  const Json& meshes = gltf::array_member(a.json, "meshes", file);
  std::vector<TrianglePrimitive> prims;
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const Json& mesh = gltf::object_at(meshes, m, file, gltf::place_of("mesh", m));
    const Json& primitives = gltf::array_member(mesh, "primitives", file);
    for (std::size_t p = 0; p < primitives.size(); ++p) {
      const std::string place = gltf::prim_place(m, p);
      const Json& prim = gltf::object_at(primitives, p, file, place);
      const std::uint64_t mode = gltf::uint_member(prim, "mode", 4, file, place);
      if (mode > 6) throw InputError(file, place, "mode " + std::to_string(mode) + " is not a glTF primitive mode");
      if (mode < 4) continue;  // points and lines are not part of the mesh
      const Json* attributes = gltf::member(prim, "attributes");
      if (!attributes || !attributes->is_object()) throw InputError(file, place, "\"attributes\" is missing");
      if (!gltf::member(*attributes, "POSITION")) continue;  // nothing to render (glTF 2.0 §3.7.2.1)
      TrianglePrimitive t;
      t.mesh = m;
      t.prim = p;
      t.mode = unsigned(mode);
      t.position = gltf::required_index(*attributes, "POSITION", accessors.size(), "accessor", file, place);
      if (gltf::member(prim, "indices"))
        t.indices = long(gltf::required_index(prim, "indices", accessors.size(), "accessor", file, place));
      if (const Json* draco = draco_extension(prim)) {
        t.draco_view = long(gltf::required_index(*draco, "bufferView", views.size(), "bufferView", file, place));
        const Json* dattr = gltf::member(*draco, "attributes");
        if (!dattr || !gltf::member(*dattr, "POSITION"))
          throw InputError(file, place, "KHR_draco_mesh_compression has no POSITION attribute");
        t.draco_position = static_cast<std::uint32_t>(
            std::min<std::uint64_t>(gltf::required_uint(*dattr, "POSITION", file, place), 0xFFFFFFFFu));
      }
      prims.push_back(t);
    }
  }
  return prims;
}

// Step 2: the distinct POSITION accessors, in index order, each with its Draco payload if any.
std::map<std::size_t, PositionSource> position_accessors(const Asset& a, const std::vector<TrianglePrimitive>& prims) {
  const std::string& file = a.name;
  std::map<std::size_t, PositionSource> by_accessor;
  std::map<long, std::size_t> accessor_of_draco_view;
  for (const TrianglePrimitive& t : prims) {
    if (t.draco_view >= 0) {
      auto [dv, fresh_view] = accessor_of_draco_view.try_emplace(t.draco_view, t.position);
      if (!fresh_view && dv->second != t.position)
        throw InputError(
            file, gltf::prim_place(t.mesh, t.prim),
            "Draco bufferView " + std::to_string(t.draco_view) + " is decoded into two different POSITION accessors");
    }
    auto [it, fresh] = by_accessor.try_emplace(t.position);
    PositionSource& s = it->second;
    if (fresh) {
      s.accessor = t.position;
      s.draco_view = t.draco_view;
      s.draco_id = t.draco_position;
    } else if (s.draco_view != t.draco_view || s.draco_id != t.draco_position) {
      throw InputError(file, gltf::prim_place(t.mesh, t.prim),
                       "POSITION accessor " + std::to_string(t.position) +
                           " is shared with a primitive that is compressed differently (Draco)");
    }
  }
  return by_accessor;
}

// The Draco payload of bufferView v, decoded once.
const gltf::DracoData& draco_payload(const Asset& a, long v, std::uint32_t values_of,
                                     std::map<long, gltf::DracoData>& cache) {
  auto it = cache.find(v);
  if (it == cache.end()) {
    auto [data, size] = view_bytes(a, std::size_t(v), a.name);
    it = cache
             .emplace(v, gltf::decode_draco(data, size, int(values_of), a.name,
                                            gltf::place_of("bufferView", std::size_t(v))))
             .first;
  }
  return it->second;
}

// The positions of a Draco POSITION accessor, and their storage.
std::vector<double> draco_positions(const Asset& a, PositionSource& s, std::map<long, gltf::DracoData>& cache,
                                    std::vector<std::string>& warnings) {
  const std::string& file = a.name;
  const std::string place = gltf::place_of("accessor", s.accessor);
  const Json& acc = gltf::array_member(a.json, "accessors", file)[s.accessor];
  const gltf::DracoData& d = draco_payload(a, s.draco_view, s.draco_id, cache);
  const gltf::DracoAttribute* pa = nullptr;
  for (const auto& at : d.attributes)
    if (at.unique_id == s.draco_id) pa = &at;
  if (!pa || pa->components != 3 || pa->values.size() != 3 * d.num_points)
    throw InputError(
        file, gltf::place_of("bufferView", std::size_t(s.draco_view)),
        "the Draco data has no 3-component attribute with id " + std::to_string(s.draco_id) + " for POSITION");
  const std::uint64_t count = gltf::required_uint(acc, "count", file, place);
  if (count != d.num_points)
    throw InputError(file, place,
                     "count " + std::to_string(count) + " does not match the " + std::to_string(d.num_points) +
                         " points of the Draco data in bufferView " + std::to_string(s.draco_view));
  if (s.component_type == gltf::kFloat && pa->data_type != 9 /* DT_FLOAT32 */)
    throw InputError(file, place, "a float POSITION accessor over integer Draco data is not supported");
  if (gltf::member(acc, "bufferView"))
    warnings.push_back(file + ":" + place +
                       ": the uncompressed fallback of this Draco POSITION accessor is not updated on write");
  s.count = d.num_points;
  s.draco_data_type = pa->data_type;
  s.storage.kind = pa->quantization_bits > 0 ? "draco " + std::to_string(pa->quantization_bits) + "-bit"
                                             : storage_kind(s.component_type, s.normalized);
  if (pa->quantization_bits > 0) s.storage.step = pa->quantization_range / (std::ldexp(1.0, pa->quantization_bits) - 1);
  return pa->values;
}

// Step 3a: the values of one POSITION accessor (dequantized); fills s's count and storage.
std::vector<double> position_values(const Asset& a, PositionSource& s, std::map<long, gltf::DracoData>& cache,
                                    std::vector<std::string>& warnings) {
  const std::string& file = a.name;
  const std::string place = gltf::place_of("accessor", s.accessor);
  const Json& acc = gltf::object_at(gltf::array_member(a.json, "accessors", file), s.accessor, file, place);
  if (gltf::string_member(acc, "type", file, place) != "VEC3")
    throw InputError(file, place, "a POSITION accessor must be of type VEC3");
  s.component_type = int(std::min<std::uint64_t>(gltf::required_uint(acc, "componentType", file, place), 1u << 20));
  if (const Json* n = gltf::member(acc, "normalized")) s.normalized = n->is_boolean() && n->get<bool>();
  const int ct = s.component_type;
  if (ct != gltf::kFloat && ct != gltf::kByte && ct != gltf::kUnsignedByte && ct != gltf::kShort &&
      ct != gltf::kUnsignedShort)
    throw InputError(
        file, place,
        "POSITION componentType " + std::to_string(ct) + " is neither float nor a KHR_mesh_quantization integer type");
  std::vector<double> values;
  if (s.draco_view >= 0) {
    values = draco_positions(a, s, cache, warnings);
  } else {
    gltf::AccessorInfo info = gltf::resolve_accessor(a, s.accessor);
    s.count = info.count;
    values = gltf::read_accessor(a, info);
    s.storage.kind = storage_kind(ct, s.normalized);
  }
  if (s.normalized && ct != gltf::kFloat)
    for (double& v : values) v = gltf::normalize_component(v, ct);
  if (s.storage.step == 0)
    s.storage.step = ct == gltf::kFloat ? float_step(max_abs(values)) : integer_step(ct, s.normalized);
  s.storage.accessor = s.accessor;
  return values;
}

// Step 3: the positions of every POSITION accessor, one group of elements each (welded in step
// 5); the sources into the layout.
void collect_positions(Document& doc, const Asset& a, std::map<std::size_t, PositionSource>& by_accessor,
                       GltfLayout& layout, std::map<long, gltf::DracoData>& cache,
                       std::map<std::size_t, std::size_t>& source_index, std::vector<double>& elements,
                       std::vector<std::size_t>& group_first) {
  std::size_t next_source = 0;
  for (auto& [acc_index, s] : by_accessor) {
    const std::vector<double> values = position_values(a, s, cache, doc.warnings);
    s.first = next_source;
    next_source += s.count;
    if (next_source > 0xFFFFFFFFull)
      throw InputError(doc.name, gltf::place_of("accessor", acc_index), "too many vertices");
    group_first.push_back(s.first);
    elements.insert(elements.end(), values.begin(), values.begin() + std::ptrdiff_t(3 * s.count));
    source_index[acc_index] = layout.sources.size();
    layout.sources.push_back(s);
  }
}

// Step 4a: the corner indices of one primitive (Draco faces, its indices accessor, or 0..n-1).
std::vector<std::uint32_t> primitive_indices(const Asset& a, const TrianglePrimitive& t, const PositionSource& s,
                                             std::map<long, gltf::DracoData>& cache,
                                             std::vector<std::string>& warnings) {
  const std::string& file = a.name;
  const std::string place = gltf::prim_place(t.mesh, t.prim);
  std::vector<std::uint32_t> idx;
  if (t.draco_view >= 0) {
    idx = draco_payload(a, t.draco_view, s.draco_id, cache).faces;
    if (t.indices >= 0) {
      const Json& acc = gltf::array_member(a.json, "accessors", file)[std::size_t(t.indices)];
      if (gltf::uint_member(acc, "count", 0, file, gltf::place_of("accessor", std::size_t(t.indices))) != idx.size())
        warnings.push_back(file + ":" + place + ": the indices accessor count does not match the " +
                           std::to_string(idx.size() / 3) + " Draco faces");
    }
  } else if (t.indices >= 0) {
    gltf::AccessorInfo info = gltf::resolve_accessor(a, std::size_t(t.indices));
    const std::string iplace = gltf::place_of("accessor", info.index);
    if (info.components != 1 ||
        (info.component_type != gltf::kUnsignedByte && info.component_type != gltf::kUnsignedShort &&
         info.component_type != gltf::kUnsignedInt))
      throw InputError(file, iplace, "indices must be SCALAR unsigned byte, short or int");
    std::vector<double> raw = gltf::read_accessor(a, info);
    idx.resize(raw.size());
    for (std::size_t k = 0; k < raw.size(); ++k) {
      if (raw[k] >= double(s.count))
        throw InputError(file, place,
                         "index " + std::to_string(std::uint64_t(raw[k])) + " at position " + std::to_string(k) +
                             " of accessor " + std::to_string(info.index) + " is out of range (POSITION accessor " +
                             std::to_string(s.accessor) + " has " + std::to_string(s.count) + " elements)");
      idx[k] = static_cast<std::uint32_t>(raw[k]);
    }
  } else {
    idx.resize(s.count);
    for (std::size_t k = 0; k < s.count; ++k) idx[k] = static_cast<std::uint32_t>(k);
  }
  return idx;
}

// The faces of one primitive as source vertices (elements), in [begin, end) of the face list.
struct PrimitiveFaces {
  std::string place;
  std::size_t begin = 0, end = 0;
};

// Step 4: the triangles of one primitive (strips and fans turned into triangles) as source
// vertices.
PrimitiveFaces source_triangles(Document& doc, const TrianglePrimitive& t, const PositionSource& s,
                                const std::vector<std::uint32_t>& idx, std::vector<std::uint32_t>& faces) {
  PrimitiveFaces pf{gltf::prim_place(t.mesh, t.prim), faces.size(), 0};
  auto emit = [&](std::uint32_t i0, std::uint32_t i1, std::uint32_t i2) {
    faces.insert(faces.end(), {std::uint32_t(s.first + i0), std::uint32_t(s.first + i1), std::uint32_t(s.first + i2)});
  };
  const std::size_t n = idx.size();
  if (t.mode == 4 || t.draco_view >= 0) {
    if (n % 3 != 0)
      doc.warnings.push_back(doc.name + ":" + pf.place + ": " + std::to_string(n % 3) +
                             " trailing indices that make no triangle are ignored");
    for (std::size_t k = 0; k + 3 <= n; k += 3) emit(idx[k], idx[k + 1], idx[k + 2]);
  } else if (t.mode == 5) {  // strip: odd triangles are flipped to keep the winding
    for (std::size_t k = 0; k + 3 <= n; ++k)
      if (k % 2 == 0) emit(idx[k], idx[k + 1], idx[k + 2]);
      else emit(idx[k + 1], idx[k], idx[k + 2]);
  } else {  // fan
    for (std::size_t k = 1; k + 2 <= n; ++k) emit(idx[k], idx[k + 1], idx[0]);
  }
  pf.end = faces.size();
  return pf;
}

// Step 5: seam copies welded with the connectivity of the file kept (io/weld.hpp), and the faces
// of each primitive on the welded vertices; triangles that repeat a welded vertex are left out.
void weld_and_emit(Document& doc, const std::vector<double>& elements, const std::vector<std::size_t>& group_first,
                   const std::vector<std::uint32_t>& faces, const std::vector<PrimitiveFaces>& prims) {
  io::SeamWeld weld = io::weld_seams(elements, group_first, faces);
  doc.mesh.positions = std::move(weld.positions);
  doc.welded_of_source = std::move(weld.vertex_of_element);
  doc.mesh.faces.reserve(faces.size());
  for (const PrimitiveFaces& pf : prims) {
    std::size_t degenerate = 0;
    for (std::size_t k = pf.begin; k < pf.end; k += 3) {
      const std::uint32_t w0 = doc.welded_of_source[faces[k]], w1 = doc.welded_of_source[faces[k + 1]],
                          w2 = doc.welded_of_source[faces[k + 2]];
      if (w0 == w1 || w1 == w2 || w0 == w2) {
        ++degenerate;
        continue;
      }
      doc.mesh.faces.insert(doc.mesh.faces.end(), {w0, w1, w2});
    }
    if (degenerate)
      doc.warnings.push_back(doc.name + ":" + pf.place + ": " + std::to_string(degenerate) + " of " +
                             std::to_string((pf.end - pf.begin) / 3) +
                             " triangles repeat a vertex after welding; they are left out of the mesh (the file "
                             "keeps them)");
  }
}

void read_gltf_steps(Document& doc, const ReadOptions& options) {
  // 0. The container, the JSON, every buffer (decoded where compressed) and image.
  std::vector<Resource> loaded;
  gltf::LoadContext ctx;
  ctx.base_dir = options.base_dir;
  ctx.resource_root = options.resource_root;
  ctx.resources = &doc.resources;
  ctx.loaded = &loaded;
  ctx.warnings = &doc.warnings;
  ctx.load_images = true;
  Asset a = gltf::load_asset(doc.bytes, doc.name, ctx);
  for (Resource& r : loaded) doc.resources.push_back(std::move(r));
  // 1.-2. The triangle primitives and their POSITION accessors.
  const std::vector<TrianglePrimitive> prims = triangle_primitives(a);
  std::map<std::size_t, PositionSource> by_accessor = position_accessors(a, prims);
  // 3. Positions, one group of elements per accessor.
  auto layout = std::make_shared<GltfLayout>();
  std::map<long, gltf::DracoData> draco_cache;
  std::map<std::size_t, std::size_t> source_index;  // accessor -> index in layout->sources
  std::vector<double> elements;                     // the positions of every source vertex
  std::vector<std::size_t> group_first;             // first source vertex of each accessor
  collect_positions(doc, a, by_accessor, *layout, draco_cache, source_index, elements, group_first);
  // 4. Faces, in primitive order, as source vertices.
  std::vector<std::uint32_t> faces;
  std::vector<PrimitiveFaces> prim_faces;
  for (const TrianglePrimitive& t : prims) {
    const PositionSource& s = layout->sources[source_index[t.position]];
    prim_faces.push_back(source_triangles(doc, t, s, primitive_indices(a, t, s, draco_cache, doc.warnings), faces));
  }
  // 5. Seams welded, faces on the welded vertices.
  weld_and_emit(doc, elements, group_first, faces, prim_faces);
  doc.layout = layout;
}

}  // namespace

void read_gltf(Document& doc, const ReadOptions& options) {
  try {
    read_gltf_steps(doc, options);
  } catch (const Json::exception& e) {  // a JSON value of a type the code did not check: still bad input
    throw InputError(doc.name, "JSON", std::string("unexpected JSON value: ") + e.what());
  }
}

// ================================================================================================
// Writer
// ================================================================================================

namespace {

// The raw value of coordinate p in component type t: false if p is not finite (or t unknown).
// A value beyond the type's range is clamped to it and counted in `clamped`: an integer grid that
// spans the whole range (quantized copies do) cannot hold a vertex that the mark moves outward.
bool encode_component(double p, int t, bool normalized, double& raw, std::size_t& clamped) {
  if (t == gltf::kFloat) {
    const float f = static_cast<float>(p);
    raw = f;
    return std::isfinite(f);
  }
  // The integer types' scale (of a normalized value) and range.
  struct Range {
    int type;
    double scale, lo, hi;
  };
  static const Range ranges[] = {{gltf::kByte, 127, -128, 127},
                                 {gltf::kUnsignedByte, 255, 0, 255},
                                 {gltf::kShort, 32767, -32768, 32767},
                                 {gltf::kUnsignedShort, 65535, 0, 65535}};
  const Range* r = std::find_if(std::begin(ranges), std::end(ranges), [&](const Range& x) { return x.type == t; });
  if (r == std::end(ranges)) return false;
  double scale = r->scale, lo = r->lo, hi = r->hi;
  if (normalized) {
    if (lo < 0) lo = -scale;  // -128 and -32768 would read back as -1 too: keep them unused
  } else {
    scale = 1.0;
  }
  if (!std::isfinite(p)) return false;
  raw = std::round(p * scale);
  if (raw < lo || raw > hi) {
    raw = std::clamp(raw, lo, hi);
    ++clamped;
  }
  return true;
}

void store_component(std::uint8_t* dst, int t, double raw) {
  switch (t) {
    case gltf::kFloat: {
      float f = static_cast<float>(raw);
      std::memcpy(dst, &f, 4);
      break;
    }
    case gltf::kByte: {
      auto v = static_cast<std::int8_t>(raw);
      std::memcpy(dst, &v, 1);
      break;
    }
    case gltf::kUnsignedByte: dst[0] = static_cast<std::uint8_t>(raw); break;
    case gltf::kShort: {
      auto v = static_cast<std::int16_t>(raw);
      std::memcpy(dst, &v, 2);
      break;
    }
    case gltf::kUnsignedShort: {
      auto v = static_cast<std::uint16_t>(raw);
      std::memcpy(dst, &v, 2);
      break;
    }
    default: break;
  }
}

Json number_json(double raw, int t) {
  if (t == gltf::kFloat) return Json(raw);
  return Json(static_cast<std::int64_t>(raw));
}

// Min and max of raw element values (count × 3) into accessor JSON.
void set_min_max(Json& acc, const std::vector<double>& raw, int t) {
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  for (std::size_t e = 0; 3 * e < raw.size(); ++e)
    for (std::size_t k = 0; k < 3; ++k) {
      const double v = raw[3 * e + k];
      if (e == 0 || v < lo[k]) lo[k] = v;
      if (e == 0 || v > hi[k]) hi[k] = v;
    }
  Json mn = Json::array(), mx = Json::array();
  for (int k = 0; k < 3; ++k) {
    mn.push_back(number_json(lo[k], t));
    mx.push_back(number_json(hi[k], t));
  }
  acc["min"] = mn;
  acc["max"] = mx;
}

std::vector<std::uint8_t> make_glb(const std::string& json, const std::vector<std::uint8_t>* bin) {
  std::vector<std::uint8_t> out;
  const std::size_t jlen = (json.size() + 3) & ~std::size_t(3);
  const std::size_t blen = bin ? (bin->size() + 3) & ~std::size_t(3) : 0;
  const std::size_t total = 12 + 8 + jlen + (bin ? 8 + blen : 0);
  if (total > 0xFFFFFFFFull) throw OutputError("", "", "the GLB would exceed 4 GiB");
  out.reserve(total);
  out.insert(out.end(), {'g', 'l', 'T', 'F'});
  gltf::append_u32(out, 2);
  gltf::append_u32(out, static_cast<std::uint32_t>(total));
  gltf::append_u32(out, static_cast<std::uint32_t>(jlen));
  gltf::append_u32(out, gltf::kChunkJson);
  out.insert(out.end(), json.begin(), json.end());
  out.resize(out.size() + jlen - json.size(), ' ');
  if (bin) {
    gltf::append_u32(out, static_cast<std::uint32_t>(blen));
    gltf::append_u32(out, gltf::kChunkBin);
    out.insert(out.end(), bin->begin(), bin->end());
    out.resize(out.size() + blen - bin->size(), 0);
  }
  return out;
}

std::string dump_json(const Json& j, int indent, char indent_char = ' ') {
  std::string s = j.dump(indent, indent_char, false, Json::error_handler_t::replace);
  if (indent >= 0) s += "\n";
  return s;
}

std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

void align4(std::vector<std::uint8_t>& v) { v.resize((v.size() + 3) & ~std::size_t(3), 0); }

// A byte range of a buffer that the writer may replace: the data of bufferView `view`, or
// (compressed) the range its EXT_meshopt_compression extension points to.
struct RangeKey {
  std::size_t view = 0;
  bool compressed = false;
  bool operator<(const RangeKey& o) const { return view != o.view ? view < o.view : compressed < o.compressed; }
};
using Replaced = std::map<std::size_t, std::map<RangeKey, std::vector<std::uint8_t>>>;  // buffer -> range -> bytes

Json* meshopt_json(Json& bv) {
  if (!bv.is_object() || !bv.contains("extensions") || !bv["extensions"].is_object()) return nullptr;
  Json& ext = bv["extensions"];
  return ext.contains("EXT_meshopt_compression") && ext["EXT_meshopt_compression"].is_object()
             ? &ext["EXT_meshopt_compression"]
             : nullptr;
}

// Rebuilds buffer b from the ranges that point into it (bufferViews and compressed ranges, in
// order of their old offsets), with `replaced` substituting some; offsets are 4-byte aligned.
void rebuild_buffer(Asset& a, Json& json, std::size_t b,
                    const std::map<RangeKey, std::vector<std::uint8_t>>& replaced) {
  Json& views = json["bufferViews"];
  struct Range {
    std::uint64_t offset;
    RangeKey key;
    Json* obj;
  };
  std::vector<Range> order;
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (gltf::uint_member(views[v], "buffer", 0, a.name, "") == b)
      order.push_back({gltf::uint_member(views[v], "byteOffset", 0, a.name, ""), {v, false}, &views[v]});
    if (Json* mo = meshopt_json(views[v]); mo && gltf::uint_member(*mo, "buffer", 0, a.name, "") == b)
      order.push_back({gltf::uint_member(*mo, "byteOffset", 0, a.name, ""), {v, true}, mo});
  }
  std::stable_sort(order.begin(), order.end(), [](const Range& x, const Range& y) { return x.offset < y.offset; });
  const std::vector<std::uint8_t>& old = a.buffers[b].bytes;
  std::vector<std::uint8_t> fresh;
  fresh.reserve(old.size() + 64);
  for (const Range& r : order) {
    align4(fresh);
    const std::uint64_t len = gltf::uint_member(*r.obj, "byteLength", 0, a.name, "");
    const std::size_t at = fresh.size();
    auto it = replaced.find(r.key);
    if (it != replaced.end()) fresh.insert(fresh.end(), it->second.begin(), it->second.end());
    else
      fresh.insert(fresh.end(), old.begin() + std::ptrdiff_t(r.offset), old.begin() + std::ptrdiff_t(r.offset + len));
    gltf::set_uint(*r.obj, "byteOffset", at, 0);
    (*r.obj)["byteLength"] = fresh.size() - at;
  }
  a.buffers[b].bytes = std::move(fresh);
  json["buffers"][b]["byteLength"] = a.buffers[b].bytes.size();
}

std::string unique_uri(const std::string& wanted, const std::set<std::string>& taken) {
  if (!taken.count(wanted)) return wanted;
  std::string stem = wanted.substr(0, wanted.size() - 4);
  for (int i = 1;; ++i) {
    std::string c = stem + "_" + std::to_string(i) + ".bin";
    if (!taken.count(c)) return c;
  }
}

// A clamp can make distinct new positions of an accessor equal: the reader would weld them and
// drop the faces between them (fuzz_meshopt, docs/reliability.md). Refused, as the Draco writer
// refuses a grid that merges points.
void require_distinct_after_clamp(const Document& doc, const PositionSource& s, const std::vector<double>& positions,
                                  const std::vector<double>& raw) {
  std::vector<std::size_t> order(s.count);
  for (std::size_t e = 0; e < s.count; ++e) order[e] = e;
  auto raw_less = [&](std::size_t a, std::size_t b) {
    return std::lexicographical_compare(&raw[3 * a], &raw[3 * a + 3], &raw[3 * b], &raw[3 * b + 3]);
  };
  std::sort(order.begin(), order.end(), raw_less);
  for (std::size_t i = 1; i < order.size(); ++i) {
    const std::size_t a = order[i - 1], b = order[i];
    if (raw_less(a, b)) continue;
    const double* pa = &positions[3 * std::size_t(doc.welded_of_source[s.first + a])];
    const double* pb = &positions[3 * std::size_t(doc.welded_of_source[s.first + b])];
    if (std::equal(pa, pa + 3, pb)) continue;
    throw OutputError(doc.name, gltf::place_of("accessor", s.accessor),
                      "elements " + std::to_string(a) + " and " + std::to_string(b) +
                          " have distinct new positions that "
                          "fall on one point once clamped to the range of " +
                          s.storage.kind);
  }
}

// The new positions of one accessor as raw component values (count × 3); coordinates beyond the
// range of an integer type are clamped to it, with a warning.
std::vector<double> raw_positions(const Document& doc, const PositionSource& s, const std::vector<double>& positions,
                                  std::vector<std::string>& warnings) {
  std::vector<double> raw(3 * s.count);
  std::size_t clamped = 0;
  for (std::size_t e = 0; e < s.count; ++e)
    for (std::size_t k = 0; k < 3; ++k) {
      const double p = positions[3 * std::size_t(doc.welded_of_source[s.first + e]) + k];
      if (!encode_component(p, s.component_type, s.normalized, raw[3 * e + k], clamped))
        throw OutputError(doc.name, gltf::place_of("accessor", s.accessor),
                          "the new position of element " + std::to_string(e) + " cannot be stored as " +
                              s.storage.kind + " (not finite)");
    }
  if (clamped) require_distinct_after_clamp(doc, s, positions, raw);
  if (clamped)
    warnings.push_back(doc.name + ":" + gltf::place_of("accessor", s.accessor) + ": " + std::to_string(clamped) +
                       " coordinates beyond the range of " + s.storage.kind +
                       " were clamped to it (the quantization grid spans the whole range)");
  return raw;
}

// A Draco POSITION accessor: the payload re-encoded (in place if its size is unchanged).
void patch_draco(Asset& a, const PositionSource& s, const std::vector<double>& raw, Replaced& replaced) {
  const std::string& file = a.name;
  const std::string vplace = gltf::place_of("bufferView", std::size_t(s.draco_view));
  if (s.component_type == gltf::kFloat && s.draco_data_type != 9)
    throw OutputError(file, vplace, "float positions over integer Draco data are not supported");
  auto [data, size] = view_bytes(a, std::size_t(s.draco_view), file);
  std::vector<double> decoded;
  std::vector<std::uint8_t> bytes = gltf::encode_draco(data, size, s.draco_id, raw, decoded, file, vplace);
  set_min_max(a.json["accessors"][s.accessor], decoded, s.component_type);
  const Json& bv = a.json["bufferViews"][std::size_t(s.draco_view)];
  const std::size_t b = std::size_t(gltf::uint_member(bv, "buffer", 0, file, vplace));
  if (bytes.size() == size)
    std::memcpy(const_cast<std::uint8_t*>(data), bytes.data(), size);  // data points into a.buffers
  else replaced[b][RangeKey{std::size_t(s.draco_view), false}] = std::move(bytes);
}

// A plain or sparse POSITION accessor: the new values where the old ones were.
void patch_plain(Asset& a, const PositionSource& s, const std::vector<double>& raw) {
  gltf::AccessorInfo info = gltf::resolve_accessor(a, s.accessor);
  std::vector<std::uint32_t> sparse = gltf::sparse_indices(a, info);
  std::vector<char> substituted(s.count, 0);
  for (std::uint32_t e : sparse) substituted[e] = 1;
  const std::size_t cs = gltf::component_size(s.component_type), es = info.element_size();
  if (info.has_view()) {
    std::uint8_t* base = a.buffers[std::size_t(info.buffer)].bytes.data() + info.offset;
    for (std::size_t e = 0; e < s.count; ++e)
      if (!substituted[e])
        for (std::size_t k = 0; k < 3; ++k)
          store_component(base + e * info.stride + k * cs, s.component_type, raw[3 * e + k]);
  } else {
    for (std::size_t e = 0; e < s.count; ++e)
      if (!substituted[e] && (raw[3 * e] != 0 || raw[3 * e + 1] != 0 || raw[3 * e + 2] != 0))
        throw OutputError(a.name, gltf::place_of("accessor", s.accessor),
                          "element " + std::to_string(e) +
                              " is an implicit zero of a sparse accessor without bufferView; it cannot move");
  }
  if (!sparse.empty()) {
    std::uint8_t* vals = a.buffers[std::size_t(info.sparse_value_buffer)].bytes.data() + info.sparse_value_offset;
    for (std::size_t j = 0; j < sparse.size(); ++j)
      for (std::size_t k = 0; k < 3; ++k)
        store_component(vals + j * es + k * cs, s.component_type, raw[3 * std::size_t(sparse[j]) + k]);
  }
  set_min_max(a.json["accessors"][s.accessor], raw, s.component_type);
}

// The decoded bytes of every compressed view, before the positions change.
std::vector<std::vector<std::uint8_t>> meshopt_snapshot(const Asset& a) {
  std::vector<std::vector<std::uint8_t>> out;
  for (const gltf::MeshoptView& m : a.meshopt) {
    const std::uint8_t* p = a.buffers[m.target].bytes.data() + m.target_offset;
    out.emplace_back(p, p + m.size());
  }
  return out;
}

// Every compressed view whose decoded bytes changed is compressed again with its own settings;
// the others keep their compressed bytes exactly.
void reencode_meshopt(Asset& a, const std::vector<std::vector<std::uint8_t>>& before, Replaced& replaced) {
  for (std::size_t i = 0; i < a.meshopt.size(); ++i) {
    const gltf::MeshoptView& m = a.meshopt[i];
    const std::uint8_t* now = a.buffers[m.target].bytes.data() + m.target_offset;
    if (m.size() == 0 || std::memcmp(now, before[i].data(), m.size()) == 0) continue;
    std::vector<std::uint8_t> bytes = gltf::encode_meshopt(m, now, a.name);
    if (bytes.size() == m.source_length)
      std::memcpy(a.buffers[m.source].bytes.data() + m.source_offset, bytes.data(), bytes.size());
    else replaced[m.source][RangeKey{m.view, true}] = std::move(bytes);
  }
}

// A warning when the storage is too coarse for the change asked for.
void warn_if_coarse(const Document& doc, const GltfLayout& layout, const std::vector<double>& positions, Output& out) {
  double change = 0;
  for (std::size_t i = 0; i < positions.size(); ++i)
    change = std::max(change, std::fabs(positions[i] - doc.mesh.positions[i]));
  if (change > 0)
    for (const PositionSource& s : layout.sources)
      if (s.storage.step > change / 4) {
        out.warnings.push_back(doc.name + ":accessor " + std::to_string(s.accessor) + ": positions are stored as " +
                               s.storage.kind + " with a step of " + short_number(s.storage.step) +
                               ", coarser than a quarter of the largest position change (" + short_number(change) +
                               "); part of the change is lost");
        break;
      }
}

// .glb: every buffer that has data merged into the binary chunk (a fallback buffer stays a
// buffer without data, renumbered after it); bufferViews and compressed ranges re-pointed.
std::vector<std::uint8_t> merge_buffers(Asset& a, Json& json) {
  const std::string& file = a.name;
  Json& buffers_json = json["buffers"];
  std::vector<std::size_t> with_data, fallback;
  for (std::size_t b = 0; b < a.buffers.size(); ++b)
    (a.buffers[b].kind == gltf::BufferKind::fallback ? fallback : with_data).push_back(b);
  if (with_data.size() == 1 && with_data[0] == 0 && a.buffers[0].kind == gltf::BufferKind::glb_bin)
    return std::move(a.buffers[0].bytes);
  if (with_data.empty()) return {};
  std::vector<std::uint8_t> bin;
  std::vector<std::size_t> base(a.buffers.size(), 0), index(a.buffers.size(), 0);
  for (std::size_t b : with_data) {
    align4(bin);
    base[b] = bin.size();
    bin.insert(bin.end(), a.buffers[b].bytes.begin(), a.buffers[b].bytes.end());
  }
  Json fresh = Json::array();
  Json first = buffers_json[with_data[0]];
  first.erase("uri");
  fresh.push_back(first);
  for (std::size_t b : fallback) {
    index[b] = fresh.size();
    fresh.push_back(buffers_json[b]);
  }
  auto repoint = [&](Json& obj) {
    const std::size_t b = std::size_t(gltf::uint_member(obj, "buffer", 0, file, ""));
    if (b >= a.buffers.size()) return;
    if (a.buffers[b].kind != gltf::BufferKind::fallback)
      gltf::set_uint(obj, "byteOffset", gltf::uint_member(obj, "byteOffset", 0, file, "") + base[b], 0);
    obj["buffer"] = index[b];
  };
  if (json.contains("bufferViews"))
    for (Json& bv : json["bufferViews"]) {
      repoint(bv);
      if (Json* mo = meshopt_json(bv)) repoint(*mo);
    }
  buffers_json = fresh;
  return bin;
}

// .glb: every image that has a URI or a data URI embedded as a new bufferView of the chunk.
void embed_images(Json& json, const gltf::LoadContext& ctx, const std::string& file, std::vector<std::uint8_t>& bin,
                  Output& out) {
  if (!json.contains("images")) return;
  std::size_t i = 0;
  std::map<std::string, std::pair<std::size_t, std::string>> view_of_uri;  // a file used twice is embedded once
  for (Json& img : json["images"]) {
    const std::string place = gltf::place_of("image", i++);
    if (!img.contains("uri") || !img["uri"].is_string()) continue;
    const std::string uri = img["uri"].get<std::string>();
    if (auto seen = view_of_uri.find(uri); seen != view_of_uri.end()) {
      img.erase("uri");
      img["bufferView"] = seen->second.first;
      if (!img.contains("mimeType")) img["mimeType"] = seen->second.second;
      continue;
    }
    std::vector<std::uint8_t> data;
    std::string prefix, mime;
    if (gltf::is_data_uri(uri)) {
      if (!gltf::decode_data_uri(uri, data, &prefix)) {
        out.warnings.push_back(file + ":" + place + ": data URI is not base64; kept as is");
        continue;
      }
      mime = prefix.substr(5, prefix.size() - 5 - 8);  // between "data:" and ";base64,"
    } else {
      std::string why;
      if (gltf::fetch(ctx, gltf::percent_decode(uri), data, why) != gltf::Fetch::ok) {
        out.warnings.push_back(file + ":" + place + ": image '" + uri + "' is not available (" + why +
                               "); the .glb refers to it by URI");
        continue;
      }
    }
    if (img.contains("mimeType") && img["mimeType"].is_string()) mime = img["mimeType"].get<std::string>();
    if (mime.rfind("image/", 0) != 0) {  // none, or a data URI's application/octet-stream
      const char* g = gltf::guess_mime(data);
      if (!g) {
        out.warnings.push_back(file + ":" + place + ": unknown image type; the .glb refers to it by URI");
        continue;
      }
      mime = g;
    }
    align4(bin);
    Json bv = Json::object();
    bv["buffer"] = 0;
    bv["byteOffset"] = bin.size();
    bv["byteLength"] = data.size();
    bin.insert(bin.end(), data.begin(), data.end());
    if (!json.contains("bufferViews")) json["bufferViews"] = Json::array();
    json["bufferViews"].push_back(bv);
    img.erase("uri");
    img["bufferView"] = json["bufferViews"].size() - 1;
    view_of_uri[uri] = {json["bufferViews"].size() - 1, mime};
    img["mimeType"] = mime;
  }
}

// .gltf: every external image written beside the output under its own URI (unchanged bytes);
// one outside the folder stays a reference, with a warning.
void write_image_sidecars(const Json& json, const gltf::LoadContext& ctx, const std::string& file, Output& out) {
  if (!json.contains("images")) return;
  std::size_t i = 0;
  std::set<std::string> written;
  for (const Json& img : json["images"]) {
    const std::string place = gltf::place_of("image", i++);
    if (!img.contains("uri") || !img["uri"].is_string()) continue;
    const std::string uri = img["uri"].get<std::string>();
    if (gltf::is_data_uri(uri)) continue;
    const std::string path = gltf::percent_decode(uri);
    if (written.count(path)) continue;
    std::vector<std::uint8_t> data;
    std::string why;
    if (!gltf::is_inside_path(path) || gltf::fetch(ctx, path, data, why) != gltf::Fetch::ok) {
      out.warnings.push_back(file + ":" + place + ": image '" + uri + "' is not written beside the .gltf");
      continue;
    }
    written.insert(path);
    out.sidecars.push_back(Resource{path, std::move(data)});
  }
}

void assemble_glb(Asset& a, const gltf::LoadContext& ctx, Output& out) {
  Json& json = a.json;
  bool has_data = false;
  for (const gltf::Buffer& b : a.buffers) has_data |= b.kind != gltf::BufferKind::fallback;
  std::vector<std::uint8_t> bin = merge_buffers(a, json);  // buffer 0 is the chunk when has_data
  if (has_data || a.buffers.empty()) embed_images(json, ctx, a.name, bin, out);
  else if (json.contains("images"))
    out.warnings.push_back(a.name +
                           ": the file has no buffer with data (only meshopt fallback buffers); its images "
                           "stay referenced by URI");
  Json& buffers_json = json["buffers"];
  if (!bin.empty() || has_data) {
    if (buffers_json.empty()) buffers_json = Json::array({Json::object()});
    const std::uint64_t old = gltf::uint_member(buffers_json[0], "byteLength", 0, a.name, "");
    if (old != bin.size()) buffers_json[0]["byteLength"] = bin.size();
    out.bytes = make_glb(dump_json(json, a.indent, a.indent_char), &bin);
  } else {
    if (buffers_json.empty()) json.erase("buffers");
    out.bytes = make_glb(dump_json(json, a.indent, a.indent_char), nullptr);
  }
}

// .gltf: buffers as sidecars (renamed after the output: their bytes changed) or data URIs; a
// fallback buffer stays as it is; images written beside the output under their own URI.
void assemble_gltf(Asset& a, const gltf::LoadContext& ctx, const WriteOptions& options, Output& out) {
  const std::string& file = a.name;
  Json& json = a.json;
  Json& buffers_json = json["buffers"];
  std::set<std::string> taken;
  for (const auto& b : a.buffers)
    if (b.kind == gltf::BufferKind::external || b.kind == gltf::BufferKind::fallback)
      taken.insert(gltf::percent_decode(b.uri));
  if (json.contains("images"))
    for (const Json& img : json["images"])
      if (img.contains("uri") && img["uri"].is_string())
        taken.insert(gltf::percent_decode(img["uri"].get<std::string>()));
  std::size_t with_data = 0;
  for (const auto& b : a.buffers) with_data += b.kind != gltf::BufferKind::fallback;
  for (std::size_t b = 0; b < a.buffers.size(); ++b) {
    gltf::Buffer& buf = a.buffers[b];
    switch (buf.kind) {
      case gltf::BufferKind::glb_bin: {
        const std::string name = unique_uri(options.output_stem + ".bin", taken);
        taken.insert(name);
        // "uri" goes first, as most writers put it.
        Json fresh = Json::object();
        fresh["uri"] = gltf::percent_encode(name);
        for (auto it = buffers_json[b].begin(); it != buffers_json[b].end(); ++it) fresh[it.key()] = it.value();
        buffers_json[b] = fresh;
        out.sidecars.push_back(Resource{name, std::move(buf.bytes)});
        break;
      }
      case gltf::BufferKind::data_uri:
        buffers_json[b]["uri"] = buf.data_prefix + gltf::base64_encode(buf.bytes.data(), buf.bytes.size());
        break;
      case gltf::BufferKind::external: {
        // A changed buffer never goes back under the input's name: written beside the input,
        // that would replace the input's own .bin. It is named after the output instead.
        const std::string wanted = options.output_stem + (with_data > 1 ? "_" + std::to_string(b) : "") + ".bin";
        const std::string name = unique_uri(wanted, taken);
        taken.insert(name);
        buffers_json[b]["uri"] = gltf::percent_encode(name);
        out.sidecars.push_back(Resource{name, std::move(buf.bytes)});
        break;
      }
      case gltf::BufferKind::fallback: break;  // no data: the JSON says all there is
    }
  }
  write_image_sidecars(json, ctx, file, out);
  if (buffers_json.empty()) json.erase("buffers");
  std::string text = dump_json(json, a.indent, a.indent_char);
  out.bytes.assign(text.begin(), text.end());
}

}  // namespace

Output write_gltf(const Document& doc, const std::vector<double>& positions, const WriteOptions& options) {
  const auto* layout = dynamic_cast<const GltfLayout*>(doc.layout.get());
  if (!layout) throw Error(doc.name, "", "internal: not a glTF document");
  // 1. The input again, with every compressed view decoded.
  gltf::LoadContext ctx;
  ctx.resources = &doc.resources;
  Asset a = gltf::load_asset(doc.bytes, doc.name, ctx);
  const std::vector<std::vector<std::uint8_t>> decoded_before = meshopt_snapshot(a);
  // 2. The new positions where the old ones were: Draco payloads, plain and sparse accessors.
  Replaced replaced;
  std::vector<std::string> clamp_warnings;
  for (const PositionSource& s : layout->sources) {
    const std::vector<double> raw = raw_positions(doc, s, positions, clamp_warnings);
    if (s.draco_view >= 0) patch_draco(a, s, raw, replaced);
    else patch_plain(a, s, raw);
  }
  // 3. Compressed views that changed, compressed again; buffers whose ranges changed size rebuilt.
  reencode_meshopt(a, decoded_before, replaced);
  for (const auto& [b, ranges] : replaced) rebuild_buffer(a, a.json, b, ranges);
  // 4. A warning if the storage is coarser than the change.
  Output out;
  out.warnings = std::move(clamp_warnings);
  warn_if_coarse(doc, *layout, positions, out);
  // 5. The container of the target format.
  if (!a.json.contains("buffers")) a.json["buffers"] = Json::array();  // removed again if it stays empty
  const Format target = options.format == Format::unknown ? doc.format : options.format;
  if (target == Format::glb) assemble_glb(a, ctx, out);
  else assemble_gltf(a, ctx, options, out);
  return out;
}

Output write_plain_gltf(const Mesh& mesh, Format format) {
  const std::size_t nv = mesh.num_vertices(), nf = mesh.num_faces();
  std::vector<std::uint8_t> bin(12 * nv + 12 * nf);
  float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  for (std::size_t v = 0; v < nv; ++v)
    for (std::size_t k = 0; k < 3; ++k) {
      const float f = static_cast<float>(mesh.positions[3 * v + k]);
      if (!std::isfinite(f))
        throw OutputError("", "vertex " + std::to_string(v), "coordinate is not finite as a 32-bit float");
      std::memcpy(&bin[12 * v + 4 * k], &f, 4);
      if (v == 0 || f < lo[k]) lo[k] = f;
      if (v == 0 || f > hi[k]) hi[k] = f;
    }
  for (std::size_t i = 0; i < 3 * nf; ++i) std::memcpy(&bin[12 * nv + 4 * i], &mesh.faces[i], 4);

  Json j = Json::object();
  j["asset"] = {{"version", "2.0"}, {"generator", "wm"}};
  j["scene"] = 0;
  if (nv == 0) {
    j["scenes"] = Json::array({Json::object()});
  } else {
    j["scenes"] = Json::array({{{"nodes", {0}}}});
    j["nodes"] = Json::array({{{"mesh", 0}}});
    Json prim = {{"attributes", {{"POSITION", 0}}}};
    if (nf > 0) {
      prim["indices"] = 1;
      prim["mode"] = 4;
    } else {
      prim["mode"] = 0;  // no faces: the vertices as points
    }
    j["meshes"] = Json::array({{{"primitives", Json::array({prim})}}});
    Json pos = {{"bufferView", 0}, {"componentType", gltf::kFloat}, {"count", nv}, {"type", "VEC3"}};
    pos["min"] = {double(lo[0]), double(lo[1]), double(lo[2])};
    pos["max"] = {double(hi[0]), double(hi[1]), double(hi[2])};
    j["accessors"] = Json::array({pos});
    j["bufferViews"] = Json::array({{{"buffer", 0}, {"byteLength", 12 * nv}, {"target", 34962}}});
    if (nf > 0) {
      j["accessors"].push_back(
          {{"bufferView", 1}, {"componentType", gltf::kUnsignedInt}, {"count", 3 * nf}, {"type", "SCALAR"}});
      j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", 12 * nv}, {"byteLength", 12 * nf}, {"target", 34963}});
    }
    Json buffer = Json::object();
    if (format == Format::gltf)
      buffer["uri"] = "data:application/octet-stream;base64," + gltf::base64_encode(bin.data(), bin.size());
    buffer["byteLength"] = bin.size();
    j["buffers"] = Json::array({buffer});
  }
  Output out;
  if (format == Format::glb) {
    out.bytes = make_glb(dump_json(j, -1), nv ? &bin : nullptr);
  } else {
    std::string text = dump_json(j, 2);
    out.bytes.assign(text.begin(), text.end());
  }
  return out;
}

}  // namespace wm::io

namespace wm {

std::vector<PositionStorage> position_storage(const Document& doc) {
  std::vector<PositionStorage> out;
  if (const auto* layout = dynamic_cast<const io::GltfLayout*>(doc.layout.get()))
    for (const auto& s : layout->sources) out.push_back(s.storage);
  return out;
}

double position_storage_step(const Document& doc) {
  double step = 0;
  for (const PositionStorage& s : position_storage(doc)) step = std::max(step, s.step);
  return step;
}

}  // namespace wm
