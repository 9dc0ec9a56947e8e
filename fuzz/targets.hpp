// The body of every fuzz target, one function each, shared by the libFuzzer entry points of
// fuzz/*.cpp and by the test that replays fuzz/regressions/ in the ordinary build
// (tests/test_faults.cpp). What counts as a finding: harness.hpp.
#pragma once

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

// A GLB whose one primitive is the Draco bitstream `draco` (KHR_draco_mesh_compression), with
// accessors declaring `vertices` positions and `indices` indices.
inline std::vector<std::uint8_t> glb_around(const std::uint8_t* draco, std::size_t n, std::uint32_t vertices,
                                            std::uint32_t indices) {
  const std::string len = std::to_string(n);
  std::string json =
      R"({"asset":{"version":"2.0"},"extensionsUsed":["KHR_draco_mesh_compression"],)"
      R"("extensionsRequired":["KHR_draco_mesh_compression"],"buffers":[{"byteLength":)" + len +
      R"(}],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":)" + len +
      R"(}],"accessors":[{"componentType":5126,"count":)" + std::to_string(vertices) +
      R"(,"type":"VEC3","min":[-1,-1,-1],"max":[1,1,1]},{"componentType":5125,"count":)" +
      std::to_string(indices) +
      R"(,"type":"SCALAR"}],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":4,)"
      R"("extensions":{"KHR_draco_mesh_compression":{"bufferView":0,"attributes":{"POSITION":0}}}}]}],)"
      R"("nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0})";
  while (json.size() % 4) json.push_back(' ');
  std::vector<std::uint8_t> bin(draco, draco + n);
  while (bin.size() % 4) bin.push_back(0);
  std::vector<std::uint8_t> o = {'g', 'l', 'T', 'F'};
  put32(o, 2);
  put32(o, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  put32(o, static_cast<std::uint32_t>(json.size()));
  put32(o, 0x4E4F534Au);  // JSON
  o.insert(o.end(), json.begin(), json.end());
  put32(o, static_cast<std::uint32_t>(bin.size()));
  put32(o, 0x004E4942u);  // BIN
  o.insert(o.end(), bin.begin(), bin.end());
  return o;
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

// Runs the target called `name` (obj … glb, draco, wmc, chain_ply, chain_glb) on one input;
// false if there is no such target.
inline bool run_target(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const char* readers[] = {"obj", "ply", "off", "stl", "gltf", "glb"};
  const wm::Format formats[] = {wm::Format::obj, wm::Format::ply, wm::Format::off,
                                wm::Format::stl, wm::Format::gltf, wm::Format::glb};
  for (int i = 0; i < 6; ++i)
    if (name == readers[i]) {
      read_target(formats[i], data, size);
      return true;
    }
  if (name == "draco") {
    draco_target(data, size);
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
