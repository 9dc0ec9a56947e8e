// The body of every fuzz target, one function each, shared by the libFuzzer entry points of
// fuzz/*.cpp and by the test that replays fuzz/regressions/ in the ordinary build
// (tests/test_faults.cpp). What counts as a finding: harness.hpp.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "harness.hpp"
#include "wm/normalize.hpp"
#include "wm/watermark.hpp"
#include "wm/wmc.hpp"

namespace wmfuzz {

// ---- reader targets (obj, ply, off, stl, gltf, glb) -------------------------------------------

// A file of `format` (inputs that content detection routes elsewhere are skipped): read, written
// back with moved positions, rewritten with the identity rewrite (harness.hpp).
inline void read_target(wm::Format format, const std::uint8_t* data, std::size_t size) {
  one_thread();
  if (size == 0 || size > kMaxInput) return;
  if (wm::detect_format(data, size) != format) return;
  guarded([&] { check_document(bytes_of(data, size), format); });
}

// ---- draco: a Draco bitstream inside a one-primitive GLB --------------------------------------

inline std::uint32_t le32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}

inline void put32(std::vector<std::uint8_t>& o, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) o.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
}

// A GLB of the JSON chunk `json` and the binary chunk `bin` (n bytes), both padded to 4 bytes.
inline std::vector<std::uint8_t> glb_of(std::string json, const std::uint8_t* bin, std::size_t n) {
  while (json.size() % 4) json.push_back(' ');
  const std::size_t padded = (n + 3) / 4 * 4;
  std::vector<std::uint8_t> o = {'g', 'l', 'T', 'F'};
  put32(o, 2);
  put32(o, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + padded));
  put32(o, static_cast<std::uint32_t>(json.size()));
  put32(o, 0x4E4F534Au);  // JSON
  o.insert(o.end(), json.begin(), json.end());
  put32(o, static_cast<std::uint32_t>(padded));
  put32(o, 0x004E4942u);  // BIN
  o.insert(o.end(), bin, bin + n);
  o.resize(o.size() + padded - n, 0);
  return o;
}

// A GLB whose one primitive is the Draco bitstream `draco` (KHR_draco_mesh_compression), with
// accessors declaring `vertices` positions and `indices` indices.
inline std::vector<std::uint8_t> glb_around(const std::uint8_t* draco, std::size_t n, std::uint32_t vertices,
                                            std::uint32_t indices) {
  const std::string len = std::to_string(n);
  const std::string json =
      R"({"asset":{"version":"2.0"},"extensionsUsed":["KHR_draco_mesh_compression"],)"
      R"("extensionsRequired":["KHR_draco_mesh_compression"],"buffers":[{"byteLength":)" +
      len + R"(}],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":)" + len +
      R"(}],"accessors":[{"componentType":5126,"count":)" + std::to_string(vertices) +
      R"(,"type":"VEC3","min":[-1,-1,-1],"max":[1,1,1]},{"componentType":5125,"count":)" + std::to_string(indices) +
      R"(,"type":"SCALAR"}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":4,)"
      R"("extensions":{"KHR_draco_mesh_compression":{"bufferView":0,"attributes":{"POSITION":0}}}}]}],)"
      R"("nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0})";
  return glb_of(json, draco, n);
}

// "u32 vertex count, u32 index count (little endian), Draco bitstream": wrapped by glb_around,
// so that the fuzzer spends its time in the decoder and in the reader's checks of what it returns,
// then checked as a GLB.
inline void draco_target(const std::uint8_t* data, std::size_t size) {
  one_thread();
  if (size < 9 || size > kMaxInput) return;
  const std::vector<std::uint8_t> glb = glb_around(data + 8, size - 8, le32(data), le32(data + 4));
  guarded([&] { check_document(glb, wm::Format::glb); });
}

// ---- meshopt: EXT_meshopt_compression streams inside a one-primitive GLB ----------------------

// The layouts of the meshopt target's first byte (bits 0-1: POSITION; bit 2: index mode INDICES
// instead of TRIANGLES; bit 3: 32-bit indices instead of 16-bit), the four that gltfpack and
// gltf-transform write: float (stride 12) plain or under the EXPONENTIAL filter, and
// KHR_mesh_quantization's unsigned and normalized signed 16-bit positions (stride 8).
struct MeshoptLayout {
  int position_type;  // glTF componentType of POSITION
  bool normalized;
  std::uint32_t position_stride;
  const char* filter;
  const char* index_mode;
  std::uint32_t index_stride;
};

inline MeshoptLayout meshopt_layout(std::uint8_t flags) {
  static const MeshoptLayout positions[4] = {{5126, false, 12, "NONE", "", 0},
                                             {5126, false, 12, "EXPONENTIAL", "", 0},
                                             {5123, false, 8, "NONE", "", 0},
                                             {5122, true, 8, "NONE", "", 0}};
  MeshoptLayout l = positions[flags & 3];
  l.index_mode = (flags & 4) ? "INDICES" : "TRIANGLES";
  l.index_stride = (flags & 8) ? 4 : 2;
  return l;
}

// A GLB whose one primitive has its positions (`vertices` of them, compressed in `vbytes`
// bytes) and its `indices` indices (the bytes after them) in EXT_meshopt_compression bufferViews
// of a fallback buffer, with the layout `flags` (meshopt_layout).
inline std::vector<std::uint8_t> glb_around_meshopt(const std::uint8_t* data, std::size_t n, std::uint8_t flags,
                                                    std::uint32_t vertices, std::uint32_t indices, std::size_t vbytes) {
  const MeshoptLayout l = meshopt_layout(flags);
  const std::uint64_t vsize = std::uint64_t(vertices) * l.position_stride;
  const std::uint64_t isize = std::uint64_t(indices) * l.index_stride;
  const std::uint64_t ioffset = (vsize + 3) / 4 * 4;
  const std::string s = std::to_string(l.position_stride), is = std::to_string(l.index_stride);
  const std::string quantized = l.position_type == 5126 ? "" : R"("KHR_mesh_quantization",)";
  const std::string json =
      R"({"asset":{"version":"2.0"},"extensionsUsed":[)" + quantized +
      R"("EXT_meshopt_compression"],)"
      R"("extensionsRequired":[)" +
      quantized + R"("EXT_meshopt_compression"],"buffers":[{"byteLength":)" + std::to_string(n) +
      R"(},{"byteLength":)" + std::to_string(ioffset + isize) +
      R"(,"extensions":{"EXT_meshopt_compression":{"fallback":true}}}],"bufferViews":[{"buffer":1,"byteOffset":0,)"
      R"("byteLength":)" +
      std::to_string(vsize) + R"(,"byteStride":)" + s +
      R"(,"extensions":{"EXT_meshopt_compression":{"buffer":0,"byteOffset":0,"byteLength":)" + std::to_string(vbytes) +
      R"(,"byteStride":)" + s + R"(,"mode":"ATTRIBUTES","filter":")" + l.filter + R"(","count":)" +
      std::to_string(vertices) + R"(}}},{"buffer":1,"byteOffset":)" + std::to_string(ioffset) + R"(,"byteLength":)" +
      std::to_string(isize) + R"(,"extensions":{"EXT_meshopt_compression":{"buffer":0,"byteOffset":)" +
      std::to_string(vbytes) + R"(,"byteLength":)" + std::to_string(n - vbytes) + R"(,"byteStride":)" + is +
      R"(,"mode":")" + l.index_mode + R"(","count":)" + std::to_string(indices) +
      R"(}}}],"accessors":[{"bufferView":0,"componentType":)" + std::to_string(l.position_type) +
      (l.normalized ? R"(,"normalized":true)" : "") + R"(,"count":)" + std::to_string(vertices) +
      R"(,"type":"VEC3","min":[-1,-1,-1],"max":[1,1,1]},{"bufferView":1,"componentType":)" +
      (l.index_stride == 4 ? "5125" : "5123") + R"(,"count":)" + std::to_string(indices) +
      R"(,"type":"SCALAR"}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":4}]}],)"
      R"("nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0})";
  return glb_of(json, data, n);
}

// "u8 layout flags, u32 vertex count, u32 index count, u32 length of the vertex stream (little
// endian), the vertex stream, the index stream": wrapped by glb_around_meshopt, so that the fuzzer
// spends its time in meshoptimizer's decoders and filters and in the reader's checks of what they
// return (and, on write, in the re-encoding), then checked as a GLB.
inline void meshopt_target(const std::uint8_t* data, std::size_t size) {
  one_thread();
  if (size < 13 || size > kMaxInput) return;
  const std::size_t vbytes = std::min<std::size_t>(le32(data + 9), size - 13);
  const std::vector<std::uint8_t> glb =
      glb_around_meshopt(data + 13, size - 13, data[0], le32(data + 1), le32(data + 5), vbytes);
  guarded([&] { check_document(glb, wm::Format::glb); });
}

// ---- wmc: a .wmc stream read, written and read back -------------------------------------------

inline void wmc_target(const std::uint8_t* data, std::size_t size) {
  one_thread();
  if (size > kMaxInput) return;
  guarded([&] {
    const wm::Stream s = wm::read_wmc(bytes_of(data, size), "fuzz.wmc");
    try {
      wm::read_wmc(wm::write_wmc(s), "again.wmc");
    } catch (const wm::InputError& e) {
      finding("write_wmc", std::string("an accepted stream does not read back: ") + e.what());
    }
  });
}

// ---- chain_ply, chain_glb: read → normalize → analyze → embed → write, read back ----------------

inline void chain(const std::vector<std::uint8_t>& bytes, wm::Format format) {
  wm::Stream s;
  s.source = wm::read_document(bytes, std::string("fuzz.") + wm::format_name(format), read_options());
  s.positions = s.source.mesh.positions;
  s.pose = wm::compute_pose(wm::Mesh{s.positions, s.source.mesh.faces}, {}, s.source.name);
  s.positions = wm::apply_pose(*s.pose, s.positions);
  wm::AnalyzeOptions ao;
  ao.relaxed_fallback = true;
  wm::analyze_stream(s, ao);
  wm::mark_stream(s, "fuzz key", wm::MarkOptions{});
  const wm::Output marked = wm::write_document(s.source, wm::positions_in_source_pose(s), {});
  const std::vector<std::uint8_t> stream = wm::write_wmc(s);
  try {
    wm::read_document(marked.bytes, s.source.name, read_options());
    wm::read_wmc(stream, "fuzz.wmc");
  } catch (const wm::InputError& e) {
    finding("chain", std::string("a marked output does not read back: ") + e.what());
  }
}

inline void chain_target(wm::Format format, const std::uint8_t* data, std::size_t size) {
  one_thread();
  if (size == 0 || size > kMaxInput) return;
  if (wm::detect_format(data, size) != format) return;
  guarded([&] { chain(bytes_of(data, size), format); });
}

// ---- by name ------------------------------------------------------------------------------------

// Runs the target called `name` (obj … glb, draco, meshopt, wmc, chain_ply, chain_glb) on one input;
// false if there is no such target.
inline bool run_target(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const char* readers[] = {"obj", "ply", "off", "stl", "gltf", "glb"};
  const wm::Format formats[] = {wm::Format::obj, wm::Format::ply,  wm::Format::off,
                                wm::Format::stl, wm::Format::gltf, wm::Format::glb};
  for (int i = 0; i < 6; ++i)
    if (name == readers[i]) {
      read_target(formats[i], data, size);
      return true;
    }
  if (name == "draco") {
    draco_target(data, size);
  } else if (name == "meshopt") {
    meshopt_target(data, size);
  } else if (name == "wmc") {
    wmc_target(data, size);
  } else if (name == "chain_ply" || name == "chain_glb") {
    chain_target(name == "chain_ply" ? wm::Format::ply : wm::Format::glb, data, size);
  } else {
    return false;
  }
  return true;
}

}  // namespace wmfuzz
