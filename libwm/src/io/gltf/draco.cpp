// KHR_draco_mesh_compression: decoding and re-encoding with the Draco library (docs/design.md §11).
//
// Re-encoding keeps every attribute with its unique id (the extension's "attributes" map refers
// to them), the input's encoding method (sequential or Edgebreaker, and the Edgebreaker variant
// when the header shows it) and each attribute's quantization: the bits, and for a quantized
// attribute the exact origin and range of the input. With the same grid, requantizing an
// unchanged attribute gives back the same integers, so normals, UVs, tangents, weights … decode
// bit for bit as before. Positions keep the input's grid when they still fit in its box, else
// Draco computes a new box with the same number of bits.
//
// Draco's option store keeps numbers as text written with std::to_string (6 decimals), which
// would move the grid; the origin and range are therefore passed as full-precision text.
//
// Edgebreaker renumbers points and faces: the new bytes decode in another order (the accessor
// counts stay right; the mesh is the same). encode_draco checks the counts by decoding.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <new>
#include <stdexcept>

#include <draco/attributes/attribute_octahedron_transform.h>
#include <draco/attributes/attribute_quantization_transform.h>
#include <draco/compression/config/compression_shared.h>
#include <draco/compression/decode.h>
#include <draco/compression/expert_encode.h>
#include <draco/core/options.h>
#include <draco/mesh/mesh.h>

#include "io/gltf/gltf.hpp"
#include "wm/error.hpp"

namespace wm::io::gltf {
namespace {

// ---- declared counts, checked before the decoder allocates for them ----------------------------
//
// A Draco stream states its face and vertex counts up front and the decoder sizes its tables from
// them; a small stream declaring millions of faces would take gigabytes before failing. Real
// streams need well over a bit per face (the assets of the test data: 0.02 to 0.8 faces per
// byte), so counts above kMaxPerByte per byte of stream are refused before decoding.
constexpr std::uint64_t kMaxPerByte = 4, kMaxSlack = 4096;

struct StreamReader {
  const std::uint8_t* data;
  std::size_t size, pos;
  bool byte(std::uint64_t& v) {
    if (pos >= size) return false;
    v = data[pos++];
    return true;
  }
  bool varint(std::uint64_t& v) {  // LEB128, at most 5 bytes for a 32-bit value
    v = 0;
    for (int shift = 0; shift < 35; shift += 7) {
      std::uint64_t b;
      if (!byte(b)) return false;
      v |= (b & 0x7F) << shift;
      if (!(b & 0x80)) return true;
    }
    return false;
  }
  bool skip(std::uint64_t n) {
    if (n > size - pos) return false;
    pos += std::size_t(n);
    return true;
  }
  bool name() {
    std::uint64_t n;
    return byte(n) && skip(n);
  }
  // One metadata tree: entries (name, size, bytes) and sub-metadata, read iteratively.
  bool metadata() {
    std::uint64_t pending = 0;
    bool root = true;
    while (root || pending > 0) {
      if (!root) {
        --pending;
        if (!name()) return false;
      }
      root = false;
      std::uint64_t entries, subs, value_size;
      if (!varint(entries)) return false;
      for (std::uint64_t i = 0; i < entries; ++i)
        if (!name() || !varint(value_size) || !skip(value_size)) return false;
      if (!varint(subs) || subs > size - pos) return false;
      pending += subs;
    }
    return true;
  }
};

void check_declared_counts(const std::uint8_t* data, std::size_t size, const std::string& file,
                           const std::string& place) {
  if (data[5] != 2 || data[6] != 2)
    throw InputError(file, place,
                     "Draco bitstream version " + std::to_string(data[5]) + "." + std::to_string(data[6]) +
                         " is not 2.2, the version KHR_draco_mesh_compression specifies");
  StreamReader r{data, size, 11};
  const bool has_metadata = (data[9] | data[10] << 8) & 0x8000;
  bool ok = true;
  if (has_metadata) {
    std::uint64_t attribute_metadata, id;
    ok = r.varint(attribute_metadata) && attribute_metadata <= size;
    for (std::uint64_t i = 0; ok && i < attribute_metadata; ++i) ok = r.varint(id) && r.metadata();
    ok = ok && r.metadata();
  }
  std::uint64_t faces = 0, vertices = 0, traversal, attribute_data, symbols, splits;
  if (ok && data[8] == draco::MESH_EDGEBREAKER_ENCODING)
    ok = r.byte(traversal) && r.varint(vertices) && r.varint(faces) && r.byte(attribute_data) && r.varint(symbols) &&
         r.varint(splits) && (vertices += splits, true);
  else if (ok) ok = r.varint(faces) && r.varint(vertices);
  if (!ok) throw InputError(file, place, "corrupt Draco data: truncated header");
  const std::uint64_t limit = kMaxPerByte * size + kMaxSlack;
  if (faces > limit || vertices > 3 * limit)
    throw InputError(file, place,
                     "corrupt Draco data: " + std::to_string(faces) + " faces and " + std::to_string(vertices) +
                         " vertices declared in " + std::to_string(size) + " bytes (more than " +
                         std::to_string(kMaxPerByte) + " faces per byte)");
}

std::unique_ptr<draco::Mesh> decode_mesh(const std::uint8_t* data, std::size_t size, bool skip_transforms,
                                         const std::string& file, const std::string& place) {
  if (size < 11 || std::memcmp(data, "DRACO", 5) != 0)
    throw InputError(file, place, "corrupt Draco data: no DRACO header");
  if (data[7] != 1) throw InputError(file, place, "the Draco data is a point cloud, not a triangle mesh");
  check_declared_counts(data, size, file, place);
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(data), size);
  draco::Decoder decoder;
  if (skip_transforms)
    for (auto t :
         {draco::GeometryAttribute::POSITION, draco::GeometryAttribute::NORMAL, draco::GeometryAttribute::COLOR,
          draco::GeometryAttribute::TEX_COORD, draco::GeometryAttribute::GENERIC})
      decoder.SetSkipAttributeTransform(t);
  std::unique_ptr<draco::Mesh> mesh;
  try {
    auto result = decoder.DecodeMeshFromBuffer(&buffer);
    if (!result.ok()) throw InputError(file, place, std::string("corrupt Draco data: ") + result.status().error_msg());
    mesh = std::move(result).value();
  } catch (const std::bad_alloc&) {  // a corrupt count that Draco believed
    throw InputError(file, place, "corrupt Draco data: implausible sizes");
  } catch (const std::length_error&) {
    throw InputError(file, place, "corrupt Draco data: implausible sizes");
  }
  if (!mesh) throw InputError(file, place, "corrupt Draco data");
  return mesh;
}

double load_value(const std::uint8_t* p, draco::DataType t) {
  switch (t) {
    case draco::DT_INT8: {
      std::int8_t v;
      std::memcpy(&v, p, 1);
      return v;
    }
    case draco::DT_UINT8: return p[0];
    case draco::DT_INT16: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case draco::DT_UINT16: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case draco::DT_INT32: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case draco::DT_UINT32: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case draco::DT_FLOAT32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case draco::DT_FLOAT64: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
    case draco::DT_BOOL: return p[0] != 0;
    default: return 0.0;
  }
}

// Stores `v` (already rounded for an integer type and checked against its range by the caller).
void store_value(std::uint8_t* p, draco::DataType t, double v) {
  switch (t) {
    case draco::DT_INT8: {
      auto x = static_cast<std::int8_t>(v);
      std::memcpy(p, &x, 1);
      break;
    }
    case draco::DT_UINT8: {
      auto x = static_cast<std::uint8_t>(v);
      std::memcpy(p, &x, 1);
      break;
    }
    case draco::DT_INT16: {
      auto x = static_cast<std::int16_t>(v);
      std::memcpy(p, &x, 2);
      break;
    }
    case draco::DT_UINT16: {
      auto x = static_cast<std::uint16_t>(v);
      std::memcpy(p, &x, 2);
      break;
    }
    case draco::DT_INT32: {
      auto x = static_cast<std::int32_t>(v);
      std::memcpy(p, &x, 4);
      break;
    }
    case draco::DT_UINT32: {
      auto x = static_cast<std::uint32_t>(v);
      std::memcpy(p, &x, 4);
      break;
    }
    case draco::DT_FLOAT32: {
      auto x = static_cast<float>(v);
      std::memcpy(p, &x, 4);
      break;
    }
    case draco::DT_FLOAT64: std::memcpy(p, &v, 8); break;
    default: break;
  }
}

bool value_fits(draco::DataType t, double v) {
  switch (t) {
    case draco::DT_INT8: return v >= -128 && v <= 127;
    case draco::DT_UINT8: return v >= 0 && v <= 255;
    case draco::DT_INT16: return v >= -32768 && v <= 32767;
    case draco::DT_UINT16: return v >= 0 && v <= 65535;
    case draco::DT_INT32: return v >= -2147483648.0 && v <= 2147483647.0;
    case draco::DT_UINT32: return v >= 0 && v <= 4294967295.0;
    case draco::DT_FLOAT32: return std::isfinite(static_cast<float>(v));
    case draco::DT_FLOAT64: return std::isfinite(v);
    default: return false;
  }
}

std::string exact_text(float v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", static_cast<double>(v));
  return buf;
}

struct Quantization {
  int bits = 0;
  bool octahedron = false;
  std::vector<float> origin;
  float range = 0;
};

// Quantization of each attribute (by attribute index), read from a decode that skipped the
// attribute transforms.
std::vector<Quantization> quantization_of(const draco::Mesh& raw) {
  std::vector<Quantization> q(std::size_t(raw.num_attributes()));
  for (int i = 0; i < raw.num_attributes(); ++i) {
    const draco::PointAttribute* a = raw.attribute(i);
    const draco::AttributeTransformData* td = a->GetAttributeTransformData();
    if (!td) continue;
    if (td->transform_type() == draco::ATTRIBUTE_QUANTIZATION_TRANSFORM) {
      draco::AttributeQuantizationTransform t;
      if (!t.InitFromAttribute(*a)) continue;
      q[std::size_t(i)].bits = t.quantization_bits();
      q[std::size_t(i)].origin = t.min_values();
      q[std::size_t(i)].range = t.range();
    } else if (td->transform_type() == draco::ATTRIBUTE_OCTAHEDRON_TRANSFORM) {
      draco::AttributeOctahedronTransform t;
      if (!t.InitFromAttribute(*a)) continue;
      q[std::size_t(i)].bits = t.quantization_bits();
      q[std::size_t(i)].octahedron = true;
    }
  }
  return q;
}

std::vector<double> attribute_values(const draco::Mesh& mesh, const draco::PointAttribute& a) {
  const std::size_t n = mesh.num_points(), nc = std::size_t(a.num_components());
  const std::size_t csize = draco::DataTypeLength(a.data_type());
  std::vector<double> values(n * nc);
  for (std::size_t p = 0; p < n; ++p) {
    const std::uint8_t* src = a.GetAddressOfMappedIndex(draco::PointIndex(static_cast<std::uint32_t>(p)));
    for (std::size_t k = 0; k < nc; ++k) values[p * nc + k] = load_value(src + k * csize, a.data_type());
  }
  return values;
}

// ---- re-encoding: the work bounded before, the mesh checked after -----------------------------
//
// Draco's encoder entropy-codes every integer attribute (a quantized one, or one stored as
// integers) with tables of one entry per possible symbol (ComputeShannonEntropy, the rANS
// frequency table): after its wrap-around prediction a symbol is below the span of the integers,
// so a B-bit quantization takes 2^B entries whatever the size of the mesh. Measured
// (docs/reliability.md): 24 bits 82 MB and 0.3 s, 26 bits 269 MB, 28 bits 1 GB, 30 bits 4 GB and
// 10 s of CPU; a 174-byte stream declaring 28-bit positions took 25 s under the sanitizers. Spans
// beyond 2^kMaxSymbolBits are refused before encoding.
constexpr int kMaxSymbolBits = 24;

bool is_integer_type(draco::DataType t) {
  return t == draco::DT_INT8 || t == draco::DT_UINT8 || t == draco::DT_INT16 || t == draco::DT_UINT16 ||
         t == draco::DT_INT32 || t == draco::DT_UINT32 || t == draco::DT_BOOL;
}

// The bits of the symbols attribute i takes in Draco's encoder: its quantization, or for integers
// stored losslessly the bits of their span.
int symbol_bits(const draco::Mesh& mesh, int i, const Quantization& q) {
  const draco::PointAttribute& a = *mesh.attribute(i);
  if (q.bits > 0 || !is_integer_type(a.data_type())) return q.bits;
  const std::vector<double> v = attribute_values(mesh, a);
  if (v.empty()) return 0;
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  return int(std::ceil(std::log2(*hi - *lo + 1)));
}

void check_encoder_work(const draco::Mesh& mesh, const std::vector<Quantization>& q, const std::string& file,
                        const std::string& place) {
  for (int i = 0; i < mesh.num_attributes(); ++i) {
    const int bits = symbol_bits(mesh, i, q[std::size_t(i)]);
    if (bits > kMaxSymbolBits)
      throw OutputError(file, place,
                        "Draco attribute " + std::to_string(mesh.attribute(i)->unique_id()) + " takes " +
                            std::to_string(bits) + "-bit symbols: re-encoding it needs tables of 2^" +
                            std::to_string(bits) + " entries in Draco's encoder; at most " +
                            std::to_string(kMaxSymbolBits) + " bits are supported");
  }
}

std::size_t distinct_triples(const std::vector<double>& xyz) {
  std::vector<std::array<double, 3>> t(xyz.size() / 3);
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]};
  std::sort(t.begin(), t.end());
  return std::size_t(std::unique(t.begin(), t.end()) - t.begin());
}

// The new positions must stay as distinct as they were: quantization is one grid for every point,
// so two equal values stay equal, and fewer distinct decoded positions means that two different
// points fell on one grid point. The reader would weld them and drop the triangles they share:
// the mesh read back would not be the one written. Compared as sets, since Edgebreaker reorders
// the points.
void check_positions_kept(const std::vector<double>& values, const std::vector<double>& decoded, int bits,
                          const std::string& file, const std::string& place) {
  const std::size_t wanted = distinct_triples(values), got = distinct_triples(decoded);
  if (got != wanted)
    throw OutputError(file, place,
                      std::to_string(wanted - got) + " of the " + std::to_string(wanted) +
                          " distinct new positions fall on a point of the " + std::to_string(bits) +
                          "-bit Draco grid that another one takes: the mesh would change");
}

}  // namespace

DracoData decode_draco(const std::uint8_t* data, std::size_t size, int values_of, const std::string& file,
                       const std::string& place) {
  std::unique_ptr<draco::Mesh> mesh = decode_mesh(data, size, false, file, place);
  std::unique_ptr<draco::Mesh> raw = decode_mesh(data, size, true, file, place);
  if (raw->num_attributes() != mesh->num_attributes())
    throw InputError(file, place, "corrupt Draco data: inconsistent attributes");
  std::vector<Quantization> q = quantization_of(*raw);
  DracoData d;
  d.method = data[8];
  d.num_points = mesh->num_points();
  d.faces.resize(3 * std::size_t(mesh->num_faces()));
  for (std::uint32_t f = 0; f < mesh->num_faces(); ++f) {
    const draco::Mesh::Face& face = mesh->face(draco::FaceIndex(f));
    for (int k = 0; k < 3; ++k) d.faces[3 * std::size_t(f) + std::size_t(k)] = face[k].value();
  }
  for (std::uint32_t p : d.faces)
    if (p >= d.num_points) throw InputError(file, place, "corrupt Draco data: point index out of range");
  for (int i = 0; i < mesh->num_attributes(); ++i) {
    const draco::PointAttribute* a = mesh->attribute(i);
    DracoAttribute da;
    da.unique_id = a->unique_id();
    da.type = a->attribute_type();
    da.data_type = a->data_type();
    da.components = a->num_components();
    da.quantization_bits = q[std::size_t(i)].bits;
    da.octahedron = q[std::size_t(i)].octahedron;
    da.quantization_range = q[std::size_t(i)].range;
    da.quantization_origin.assign(q[std::size_t(i)].origin.begin(), q[std::size_t(i)].origin.end());
    if (draco::DataTypeLength(a->data_type()) == 0 || a->num_components() == 0)
      throw InputError(
          file, place,
          "corrupt Draco data: attribute " + std::to_string(da.unique_id) + " has an unsupported data type");
    if (values_of < 0 || std::uint32_t(values_of) == da.unique_id) da.values = attribute_values(*mesh, *a);
    d.attributes.push_back(std::move(da));
  }
  return d;
}

std::vector<std::uint8_t> encode_draco(const std::uint8_t* data, std::size_t size, std::uint32_t position_id,
                                       const std::vector<double>& values, std::vector<double>& decoded,
                                       const std::string& file, const std::string& place) {
  std::unique_ptr<draco::Mesh> mesh = decode_mesh(data, size, false, file, place);
  std::unique_ptr<draco::Mesh> raw = decode_mesh(data, size, true, file, place);
  std::vector<Quantization> q = quantization_of(*raw);
  const int pos_index = mesh->GetAttributeIdByUniqueId(position_id);
  if (pos_index < 0) throw OutputError(file, place, "internal: Draco position attribute vanished");
  draco::PointAttribute* pos = mesh->attribute(pos_index);
  const std::size_t n = mesh->num_points();
  const int nc = pos->num_components();
  if (nc != 3 || values.size() != 3 * n) throw OutputError(file, place, "internal: Draco position count");
  const std::size_t csize = draco::DataTypeLength(pos->data_type());
  for (std::size_t p = 0; p < n; ++p) {
    std::uint8_t* dst = pos->GetAddress(pos->mapped_index(draco::PointIndex(static_cast<std::uint32_t>(p))));
    for (std::size_t k = 0; k < 3; ++k) {
      const double v = values[3 * p + k];
      if (!value_fits(pos->data_type(), v))
        throw OutputError(file, place, "a position does not fit the Draco attribute's data type");
      store_value(dst + k * csize, pos->data_type(), v);
    }
  }

  // Whether the positions still fit the input's quantization box.
  const Quantization& pq = q[std::size_t(pos_index)];
  bool keep_position_grid = pq.bits > 0 && !pq.octahedron && pq.origin.size() == 3;
  if (keep_position_grid)
    for (std::size_t i = 0; i < values.size() && keep_position_grid; ++i) {
      const float v = static_cast<float>(values[i]), lo = pq.origin[i % 3];
      if (!(v >= lo && v - lo <= pq.range)) keep_position_grid = false;
    }

  const int method = data[8];
  // Edgebreaker variant: the byte after the 11-byte header, unless a metadata block comes first.
  const bool has_metadata = (data[9] | data[10] << 8) & 0x8000;
  int submethod = -1;
  if (method == draco::MESH_EDGEBREAKER_ENCODING && !has_metadata && size > 11 &&
      (data[11] == draco::MESH_EDGEBREAKER_STANDARD_ENCODING || data[11] == draco::MESH_EDGEBREAKER_VALENCE_ENCODING))
    submethod = data[11];

  auto encode = [&](int m, int sub) {
    draco::ExpertEncoder encoder(*mesh);
    for (int i = 0; i < mesh->num_attributes(); ++i) {
      const Quantization& aq = q[std::size_t(i)];
      if (aq.bits <= 0) continue;
      if (aq.octahedron || (i == pos_index && !keep_position_grid)) {
        encoder.SetAttributeQuantization(i, aq.bits);
        continue;
      }
      draco::Options o;
      o.SetInt("quantization_bits", aq.bits);
      std::string origin;
      for (float v : aq.origin) origin += (origin.empty() ? "" : " ") + exact_text(v);
      o.SetString("quantization_origin", origin);
      o.SetString("quantization_range", exact_text(aq.range));
      encoder.options().SetAttributeOptions(i, o);
    }
    encoder.SetEncodingMethod(m);
    if (sub >= 0) encoder.SetEncodingSubmethod(sub);
    draco::EncoderBuffer out;
    const draco::Status st = encoder.EncodeToBuffer(&out);
    if (!st.ok()) throw OutputError(file, place, std::string("Draco encoding failed: ") + st.error_msg());
    return std::vector<std::uint8_t>(reinterpret_cast<const std::uint8_t*>(out.data()),
                                     reinterpret_cast<const std::uint8_t*>(out.data()) + out.size());
  };

  // One encoding, decoded again: the method of the input, or sequential encoding (which keeps the
  // points as they are) when Edgebreaker changed the number of points or faces.
  auto encode_checked = [&]() {
    check_encoder_work(*mesh, q, file, place);
    std::vector<std::uint8_t> bytes = encode(method, submethod);
    for (int attempt = 0; attempt < 2; ++attempt) {
      std::unique_ptr<draco::Mesh> check = decode_mesh(bytes.data(), bytes.size(), false, file, place);
      if (check->num_points() == mesh->num_points() && check->num_faces() == mesh->num_faces()) {
        const int id = check->GetAttributeIdByUniqueId(position_id);
        if (id < 0) throw OutputError(file, place, "internal: Draco position attribute lost on encoding");
        decoded = attribute_values(*check, *check->attribute(id));
        return bytes;
      }
      bytes = encode(draco::MESH_SEQUENTIAL_ENCODING, -1);
    }
    throw OutputError(file, place, "Draco re-encoding changed the number of points or faces");
  };

  // New positions (a mark) can fall together on the input's grid, two distinct points on one
  // grid point that the reader would weld: the position grid is then refined a bit at a time in
  // the same box (at most kMaxPositionRefinements bits), and positions are stored unquantized
  // after that.
  constexpr int kMaxPositionRefinements = 3;
  const std::size_t wanted = distinct_triples(values);
  const int input_bits = q[std::size_t(pos_index)].bits;
  for (int extra = 0;; ++extra) {
    std::vector<std::uint8_t> bytes = encode_checked();
    int& bits = q[std::size_t(pos_index)].bits;
    if (bits <= 0 || distinct_triples(decoded) == wanted) {
      check_positions_kept(values, decoded, bits, file, place);
      return bytes;
    }
    const bool refine = extra < kMaxPositionRefinements && input_bits + extra + 1 <= kMaxSymbolBits;
    bits = refine ? input_bits + extra + 1 : 0;
  }
}

// ---- a new Draco mesh (a topology rewrite) ------------------------------------------------------

namespace {

// The Draco mesh of `m`: its faces, and every attribute with identity point mapping.
std::unique_ptr<draco::Mesh> build_mesh(const DracoData& m, const std::string& file, const std::string& place) {
  auto mesh = std::make_unique<draco::Mesh>();
  mesh->set_num_points(static_cast<std::uint32_t>(m.num_points));
  mesh->SetNumFaces(m.faces.size() / 3);
  for (std::size_t f = 0; 3 * f + 2 < m.faces.size(); ++f) {
    draco::Mesh::Face face;
    for (std::size_t k = 0; k < 3; ++k) {
      if (m.faces[3 * f + k] >= m.num_points) throw OutputError(file, place, "internal: Draco face index");
      face[k] = draco::PointIndex(m.faces[3 * f + k]);
    }
    mesh->SetFace(draco::FaceIndex(static_cast<std::uint32_t>(f)), face);
  }
  for (const DracoAttribute& a : m.attributes) {
    const auto dt = static_cast<draco::DataType>(a.data_type);
    const std::size_t csize = draco::DataTypeLength(dt), nc = std::size_t(a.components);
    if (csize == 0 || nc == 0 || nc > 4 || a.values.size() != m.num_points * nc)
      throw OutputError(file, place, "internal: Draco attribute " + std::to_string(a.unique_id));
    draco::GeometryAttribute ga;
    ga.Init(static_cast<draco::GeometryAttribute::Type>(a.type), nullptr, static_cast<std::uint8_t>(nc), dt,
            a.normalized, static_cast<std::int64_t>(csize * nc), 0);
    const int id = mesh->AddAttribute(ga, true, static_cast<std::uint32_t>(m.num_points));
    draco::PointAttribute* pa = mesh->attribute(id);
    pa->set_unique_id(a.unique_id);
    std::vector<std::uint8_t> element(csize * nc);
    for (std::size_t p = 0; p < m.num_points; ++p) {
      for (std::size_t k = 0; k < nc; ++k) {
        const double v = a.values[p * nc + k];
        if (!value_fits(dt, v)) throw OutputError(file, place, "a value does not fit its Draco attribute's data type");
        store_value(element.data() + k * csize, dt, v);
      }
      pa->SetAttributeValue(draco::AttributeValueIndex(static_cast<std::uint32_t>(p)), element.data());
    }
  }
  return mesh;
}

}  // namespace

int draco_data_type(int component_type) {
  switch (component_type) {
    case kByte: return draco::DT_INT8;
    case kUnsignedByte: return draco::DT_UINT8;
    case kShort: return draco::DT_INT16;
    case kUnsignedShort: return draco::DT_UINT16;
    case kUnsignedInt: return draco::DT_UINT32;
    case kFloat: return draco::DT_FLOAT32;
    default: return draco::DT_INVALID;
  }
}

namespace {

// Refinements of a position grid tried before positions are stored losslessly: 3 (a midpoint
// subdivision of 3 levels keeps its midpoints on the grid).
constexpr int kMaxRefinements = 3;

// Whether every value of a quantized attribute lies in its input grid's box.
bool inside_grid(const DracoAttribute& a) {
  const std::size_t nc = std::size_t(a.components);
  if (a.quantization_bits <= 0 || a.quantization_origin.size() != nc || !(a.quantization_range > 0)) return false;
  for (std::size_t i = 0; i < a.values.size(); ++i) {
    const double lo = a.quantization_origin[i % nc];
    if (!(a.values[i] >= lo && a.values[i] <= lo + a.quantization_range)) return false;
  }
  return true;
}

}  // namespace

std::vector<std::uint8_t> encode_new_draco(const DracoData& m, int encoding_speed, DracoData& decoded,
                                           const std::string& file, const std::string& place) {
  std::unique_ptr<draco::Mesh> mesh = build_mesh(m, file, place);
  // The encoder's work is bounded as for a re-encoding: quantized attributes take 2^bits symbols.
  std::vector<Quantization> q(m.attributes.size());
  for (std::size_t i = 0; i < m.attributes.size(); ++i)
    if (m.attributes[i].data_type == draco::DT_FLOAT32) q[i].bits = m.attributes[i].quantization_bits;
  check_encoder_work(*mesh, q, file, place);
  // The position grid tried: the input's refined `refine` times (-1: Draco's own box).
  int refine = 0;
  auto encode = [&](int method, long pos) {
    draco::ExpertEncoder encoder(*mesh);
    for (std::size_t i = 0; i < q.size(); ++i) {
      if (q[i].bits <= 0) continue;
      if (long(i) != pos || refine < 0) {
        encoder.SetAttributeQuantization(int(i), q[i].bits);
        continue;
      }
      const DracoAttribute& a = m.attributes[i];
      const double cells = std::ldexp(1.0, a.quantization_bits) - 1;  // of the input grid
      const double range = a.quantization_range * (std::ldexp(1.0, q[i].bits) - 1) / (cells * std::ldexp(1.0, refine));
      draco::Options o;
      o.SetInt("quantization_bits", q[i].bits);
      std::string origin;
      for (double v : a.quantization_origin) origin += (origin.empty() ? "" : " ") + exact_text(static_cast<float>(v));
      o.SetString("quantization_origin", origin);
      o.SetString("quantization_range", exact_text(static_cast<float>(range)));
      encoder.options().SetAttributeOptions(int(i), o);
    }
    encoder.SetSpeedOptions(encoding_speed, encoding_speed);
    encoder.SetEncodingMethod(method);
    draco::EncoderBuffer out;
    const draco::Status st = encoder.EncodeToBuffer(&out);
    if (!st.ok()) throw OutputError(file, place, std::string("Draco encoding failed: ") + st.error_msg());
    return std::vector<std::uint8_t>(reinterpret_cast<const std::uint8_t*>(out.data()),
                                     reinterpret_cast<const std::uint8_t*>(out.data()) + out.size());
  };
  // Positions: new vertices between old ones (midpoints) may fall on a grid point that another
  // one takes, which the reader would weld: the grid is refined (a bit more each time, at most
  // kMaxRefinements) until every distinct position stays distinct, else stored losslessly.
  long pos = -1;
  for (std::size_t i = 0; i < m.attributes.size(); ++i)
    if (m.attributes[i].type == draco::GeometryAttribute::POSITION && m.attributes[i].components == 3) pos = long(i);
  const std::vector<double> no_values;
  const std::vector<double>& want = pos >= 0 ? m.attributes[std::size_t(pos)].values : no_values;
  const std::size_t wanted = distinct_triples(want);
  if (pos < 0 || !inside_grid(m.attributes[std::size_t(pos)])) refine = -1;
  int method = m.method;
  for (;;) {
    check_encoder_work(*mesh, q, file, place);
    std::vector<std::uint8_t> bytes = encode(method, pos);
    decoded = decode_draco(bytes.data(), bytes.size(), -1, file, place);
    // Edgebreaker may split points (a non-manifold vertex): then sequential, which keeps them.
    if (decoded.num_points != m.num_points || decoded.faces.size() != m.faces.size()) {
      if (method == draco::MESH_SEQUENTIAL_ENCODING) break;
      method = draco::MESH_SEQUENTIAL_ENCODING;
      continue;
    }
    if (pos < 0) return bytes;
    const std::vector<double>* got = &no_values;
    for (const DracoAttribute& a : decoded.attributes)
      if (a.unique_id == m.attributes[std::size_t(pos)].unique_id) got = &a.values;
    if (distinct_triples(*got) == wanted) return bytes;
    Quantization& pq = q[std::size_t(pos)];
    if (pq.bits <= 0) check_positions_kept(want, *got, 0, file, place);  // (throws)
    if (pq.bits >= m.attributes[std::size_t(pos)].quantization_bits + kMaxRefinements || pq.bits >= kMaxSymbolBits) {
      pq.bits = 0;  // lossless: every float as it is
      continue;
    }
    ++pq.bits;
    if (refine >= 0) ++refine;
  }
  throw OutputError(file, place, "Draco encoding changed the number of points or faces");
}

}  // namespace wm::io::gltf
