// EXT_meshopt_compression: decoding and re-encoding of compressed bufferViews with the
// meshoptimizer library (docs/gltf.md "EXT_meshopt_compression").
//
// A compressed bufferView keeps its ordinary members (buffer, byteOffset, byteLength, byteStride),
// which say where its decoded bytes live, and gains an extension object that says where the
// compressed bytes are (buffer, byteOffset, byteLength) and how to decode them (count, byteStride,
// mode, filter). The buffer of the decoded bytes is often a "fallback" buffer that the file does
// not carry: it is then allocated here, no larger than its views need.
//
// Hostile input: every count, stride and range is checked before anything is allocated, and the
// decoded size may not exceed what the compressed size can encode (the vertex codec stores at
// least 2 bits per 16 decoded bytes, i.e. at most 64 decoded bytes per compressed byte; the index
// codecs at least one byte per triangle or per index), so memory stays within a fixed multiple of
// the file's size. The library's decoders are documented as safe on untrusted data.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include <meshoptimizer.h>

#include "io/gltf/gltf.hpp"
#include "wm/error.hpp"

namespace wm::io::gltf {
namespace {

const Json* meshopt_extension(const Json& obj) {
  const Json* ext = member(obj, "extensions");
  return ext ? member(*ext, "EXT_meshopt_compression") : nullptr;
}

MeshoptMode parse_mode(const std::string& s, const std::string& file, const std::string& place) {
  if (s == "ATTRIBUTES") return MeshoptMode::attributes;
  if (s == "TRIANGLES") return MeshoptMode::triangles;
  if (s == "INDICES") return MeshoptMode::indices;
  throw InputError(file, place, "EXT_meshopt_compression mode '" + s + "' is not ATTRIBUTES, TRIANGLES or INDICES");
}

MeshoptFilter parse_filter(const std::string& s, const std::string& file, const std::string& place) {
  if (s.empty() || s == "NONE") return MeshoptFilter::none;
  if (s == "OCTAHEDRAL") return MeshoptFilter::octahedral;
  if (s == "QUATERNION") return MeshoptFilter::quaternion;
  if (s == "EXPONENTIAL") return MeshoptFilter::exponential;
  throw InputError(
      file, place,
      "EXT_meshopt_compression filter '" + s + "' is not supported (NONE, OCTAHEDRAL, QUATERNION or EXPONENTIAL)");
}

// The extension object of bufferView v, checked: modes, strides, counts, ranges.
MeshoptView parse_view(const Asset& a, std::size_t v, const Json& bv, const Json& ext) {
  const std::string& file = a.name;
  const std::string place = place_of("bufferView", v);
  MeshoptView m;
  m.view = v;
  m.source = required_index(ext, "buffer", a.buffers.size(), "buffer", file, place);
  m.source_offset = std::size_t(std::min<std::uint64_t>(uint_member(ext, "byteOffset", 0, file, place), 1ull << 40));
  m.source_length = std::size_t(std::min<std::uint64_t>(required_uint(ext, "byteLength", file, place), 1ull << 40));
  const std::uint64_t stride = required_uint(ext, "byteStride", file, place);
  const std::uint64_t count = required_uint(ext, "count", file, place);
  m.mode = parse_mode(string_member(ext, "mode", file, place), file, place);
  m.filter = parse_filter(string_member(ext, "filter", file, place), file, place);
  const Buffer& src = a.buffers[m.source];
  if (src.kind == BufferKind::fallback)
    throw InputError(file, place, "the compressed data are in a fallback buffer, which has no data");
  if (m.source_offset > src.bytes.size() || m.source_length > src.bytes.size() - m.source_offset)
    throw InputError(file, place,
                     "the compressed bytes " + std::to_string(m.source_offset) + ".." +
                         std::to_string(m.source_offset + m.source_length) + " are outside buffer " +
                         std::to_string(m.source) + " (" + std::to_string(src.bytes.size()) + " bytes)");
  if (m.mode == MeshoptMode::attributes) {
    if (stride == 0 || stride > 256 || stride % 4 != 0)
      throw InputError(file, place,
                       "byteStride " + std::to_string(stride) + " of mode ATTRIBUTES is not a multiple of 4 in 4..256");
  } else {
    if (stride != 2 && stride != 4)
      throw InputError(file, place, "byteStride " + std::to_string(stride) + " of an index mode is not 2 or 4");
    if (m.filter != MeshoptFilter::none) throw InputError(file, place, "index data cannot have a filter");
  }
  if (m.mode == MeshoptMode::triangles && count % 3 != 0)
    throw InputError(file, place, "count " + std::to_string(count) + " of mode TRIANGLES is not a multiple of 3");
  if ((m.filter == MeshoptFilter::octahedral && stride != 4 && stride != 8) ||
      (m.filter == MeshoptFilter::quaternion && stride != 8))
    throw InputError(file, place, "byteStride " + std::to_string(stride) + " does not suit the filter");
  // Before any allocation: what the compressed bytes can hold at most.
  const std::uint64_t per_byte = m.mode == MeshoptMode::attributes ? 64 : m.mode == MeshoptMode::triangles ? 12 : 4;
  if (count > (per_byte * m.source_length + 256) / stride)
    throw InputError(file, place,
                     "count " + std::to_string(count) + " of " + std::to_string(stride) +
                         "-byte elements cannot come from " + std::to_string(m.source_length) + " compressed bytes");
  m.count = std::size_t(count);
  m.stride = std::size_t(stride);
  m.target = required_index(bv, "buffer", a.buffers.size(), "buffer", file, place);
  m.target_offset = std::size_t(std::min<std::uint64_t>(uint_member(bv, "byteOffset", 0, file, place), 1ull << 40));
  const std::uint64_t length = required_uint(bv, "byteLength", file, place);
  if (length != m.size())
    throw InputError(file, place,
                     "byteLength " + std::to_string(length) +
                         " is not count × byteStride of the "
                         "EXT_meshopt_compression data (" +
                         std::to_string(m.size()) + ")");
  return m;
}

// Gives each fallback buffer the bytes its views need (zeros until decoded): no more than the end
// of its last view, which may not leave more room unused than its views fill.
void size_fallback_buffers(Asset& a) {
  std::vector<std::size_t> end(a.buffers.size(), 0), filled(a.buffers.size(), 0);
  for (const MeshoptView& m : a.meshopt) {
    end[m.target] = std::max(end[m.target], m.target_offset + m.size());
    filled[m.target] += m.size();
  }
  for (std::size_t b = 0; b < a.buffers.size(); ++b) {
    Buffer& buf = a.buffers[b];
    if (buf.kind != BufferKind::fallback) continue;
    const std::uint64_t declared = uint_member(a.json["buffers"][b], "byteLength", 0, a.name, place_of("buffer", b));
    if (end[b] > declared)
      throw InputError(a.name, place_of("buffer", b),
                       "its bufferViews end at byte " + std::to_string(end[b]) + ", past its byteLength " +
                           std::to_string(declared));
    if (end[b] > 2 * filled[b] + 65536)
      throw InputError(
          a.name, place_of("buffer", b),
          "its bufferViews end at byte " + std::to_string(end[b]) + " but fill only " + std::to_string(filled[b]));
    buf.bytes.assign(end[b], 0);
  }
  for (const MeshoptView& m : a.meshopt) {
    const std::size_t have = a.buffers[m.target].bytes.size();
    if (m.target_offset > have || m.size() > have - m.target_offset)
      throw InputError(a.name, place_of("bufferView", m.view), "is outside buffer " + std::to_string(m.target));
  }
}

// A bufferView without the extension may not point into a fallback buffer: it has no data.
void check_plain_views(const Asset& a) {
  const Json& views = array_member(a.json, "bufferViews", a.name);
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (!views[v].is_object() || meshopt_extension(views[v])) continue;
    const std::uint64_t b = uint_member(views[v], "buffer", 0, a.name, place_of("bufferView", v));
    if (b < a.buffers.size() && a.buffers[std::size_t(b)].kind == BufferKind::fallback)
      throw InputError(a.name, place_of("bufferView", v),
                       "refers to buffer " + std::to_string(b) +
                           ", a fallback buffer of EXT_meshopt_compression "
                           "that has no data, without being compressed itself");
  }
}

int bit_length(std::uint32_t v) {
  int n = 0;
  while (v) {
    ++n;
    v >>= 1;
  }
  return n;
}

// The precision of the filter, read from the filtered data before the filter is undone:
// octahedral and quaternion store "1.0" as the largest K-bit value; exponential mantissas are
// K-bit signed integers.
int filter_bits(const MeshoptView& m, const std::uint8_t* raw) {
  int bits = 0;
  for (std::size_t e = 0; e < m.count; ++e) {
    const std::uint8_t* p = raw + e * m.stride;
    if (m.filter == MeshoptFilter::octahedral) {
      std::int32_t z = 0;
      if (m.stride == 4) z = std::int8_t(p[2]);
      else {
        std::int16_t s;
        std::memcpy(&s, p + 4, 2);
        z = s;
      }
      bits = std::max(bits, bit_length(std::uint32_t(z < 0 ? -z : z)) + 1);
    } else if (m.filter == MeshoptFilter::quaternion) {
      std::int16_t s;
      std::memcpy(&s, p + 6, 2);
      bits = std::max(bits, bit_length(std::uint32_t(std::abs(int(s)) | 3)) + 1);
    } else if (m.filter == MeshoptFilter::exponential) {
      for (std::size_t k = 0; k < m.stride; k += 4) {
        std::uint32_t u;
        std::memcpy(&u, p + k, 4);
        const std::int32_t man = std::int32_t(u << 8) >> 8;
        // K-bit mantissas reach ±2^(K-1) when rounding carries over: that is still K bits.
        const std::uint32_t mag = std::uint32_t(man < 0 ? -man : man);
        bits = std::max(bits, bit_length(mag > 0 ? mag - 1 : 0) + 1);
      }
    }
  }
  return std::min(bits, m.filter == MeshoptFilter::exponential ? 24 : 16);
}

// Whether every element of an exponential view shares one exponent across its components.
bool shared_exponent(const MeshoptView& m, const std::uint8_t* raw) {
  for (std::size_t e = 0; e < m.count; ++e)
    for (std::size_t k = 4; k < m.stride; k += 4)
      if (raw[e * m.stride + k + 3] != raw[e * m.stride + 3]) return false;
  return true;
}

void decode_view(Asset& a, MeshoptView& m) {
  const std::string place = place_of("bufferView", m.view);
  const std::uint8_t* src = a.buffers[m.source].bytes.data() + m.source_offset;
  std::uint8_t* dst = a.buffers[m.target].bytes.data() + m.target_offset;
  std::vector<std::uint8_t> out(m.size());
  int rc = 0;
  if (m.mode == MeshoptMode::attributes) {
    if (m.source_length > 0 && src[0] != 0xA0)
      throw InputError(a.name, place,
                       "meshopt vertex data of version " + std::to_string(m.source_length ? src[0] & 15 : 0) +
                           " cannot be decoded (the meshoptimizer library decodes version 0)");
    rc = meshopt_decodeVertexBuffer(out.data(), m.count, m.stride, src, m.source_length);
  } else if (m.mode == MeshoptMode::triangles) {
    rc = meshopt_decodeIndexBuffer(out.data(), m.count, m.stride, src, m.source_length);
  } else {
    rc = meshopt_decodeIndexSequence(out.data(), m.count, m.stride, src, m.source_length);
  }
  if (rc != 0)
    throw InputError(a.name, place, "corrupt EXT_meshopt_compression data (decoder error " + std::to_string(rc) + ")");
  if (m.filter != MeshoptFilter::none) m.filter_bits = filter_bits(m, out.data());
  if (m.filter == MeshoptFilter::exponential) m.shared_exponent = shared_exponent(m, out.data());
  switch (m.filter) {
    case MeshoptFilter::octahedral: meshopt_decodeFilterOct(out.data(), m.count, m.stride); break;
    case MeshoptFilter::quaternion: meshopt_decodeFilterQuat(out.data(), m.count, m.stride); break;
    case MeshoptFilter::exponential: meshopt_decodeFilterExp(out.data(), m.count, m.stride); break;
    case MeshoptFilter::none: break;
  }
  if (m.size()) std::memcpy(dst, out.data(), m.size());
}

}  // namespace

void decode_meshopt(Asset& a) {
  const Json& views = array_member(a.json, "bufferViews", a.name);
  // 1. Parse and check every compressed view.
  for (std::size_t v = 0; v < views.size(); ++v) {
    const Json& bv = object_at(views, v, a.name, place_of("bufferView", v));
    const Json* ext = meshopt_extension(bv);
    if (!ext) continue;
    if (!ext->is_object())
      throw InputError(a.name, place_of("bufferView", v), "EXT_meshopt_compression is not an object");
    a.meshopt.push_back(parse_view(a, v, bv, *ext));
  }
  // 2. Room for the decoded bytes, then 3. the decoding itself.
  check_plain_views(a);
  size_fallback_buffers(a);
  for (MeshoptView& m : a.meshopt) decode_view(a, m);
}

std::vector<std::uint8_t> encode_meshopt(const MeshoptView& m, const std::uint8_t* data, const std::string& file) {
  const std::string place = place_of("bufferView", m.view);
  std::vector<std::uint8_t> filtered(data, data + m.size());
  // 1. The filter, with the input's precision.
  if (m.filter == MeshoptFilter::exponential) {
    std::vector<float> values(m.size() / 4);
    if (m.size()) std::memcpy(values.data(), data, m.size());
    for (float f : values)
      if (!std::isfinite(f))
        throw OutputError(file, place, "a value is not finite and cannot be stored with the EXPONENTIAL filter");
    // The input's exponent sharing: one per element, or one per component.
    const int bits = std::max(m.filter_bits, 1);
    if (m.shared_exponent) meshopt_encodeFilterExp(filtered.data(), m.count, m.stride, bits, values.data());
    else meshopt_encodeFilterExp(filtered.data(), m.size() / 4, 4, bits, values.data());
  } else if (m.filter != MeshoptFilter::none) {
    throw OutputError(file, place,
                      "changed data under the OCTAHEDRAL or QUATERNION filter (unit vectors) cannot be "
                      "re-encoded as positions");
  }
  // 2. The codec of the view's mode.
  std::vector<std::uint8_t> out;
  if (m.mode == MeshoptMode::attributes) {
    // Version 0 of the vertex codec, the only one EXT_meshopt_compression allows (the library's default).
    out.resize(meshopt_encodeVertexBufferBound(m.count, m.stride));
    out.resize(meshopt_encodeVertexBuffer(out.data(), out.size(), filtered.data(), m.count, m.stride));
  } else {
    std::vector<unsigned int> idx(m.count);
    for (std::size_t i = 0; i < m.count; ++i) {
      if (m.stride == 2) {
        std::uint16_t s;
        std::memcpy(&s, &filtered[2 * i], 2);
        idx[i] = s;
      } else std::memcpy(&idx[i], &filtered[4 * i], 4);
    }
    const std::size_t vertices = idx.empty() ? 0 : std::size_t(*std::max_element(idx.begin(), idx.end())) + 1;
    if (m.mode == MeshoptMode::triangles) {
      out.resize(meshopt_encodeIndexBufferBound(m.count, vertices));
      out.resize(meshopt_encodeIndexBuffer(out.data(), out.size(), idx.data(), m.count));
    } else {
      out.resize(meshopt_encodeIndexSequenceBound(m.count, vertices));
      out.resize(meshopt_encodeIndexSequence(out.data(), out.size(), idx.data(), m.count));
    }
  }
  if (out.empty()) throw OutputError(file, place, "EXT_meshopt_compression encoding failed");
  return out;
}

}  // namespace wm::io::gltf
