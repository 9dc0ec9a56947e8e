// Fuzz target of the Draco path of the glTF reader (KHR_draco_mesh_compression). The input is
// "u32 vertex count, u32 index count (little endian), Draco bitstream": the harness wraps the
// bitstream into a one-primitive GLB whose accessors declare those counts, so that the fuzzer
// spends its time in the decoder and in the reader's checks of what the decoder returns, not in
// the JSON around it. Accepted files get the checks of the reader targets (harness.hpp).
#include <cstring>
#include <string>

#include "harness.hpp"

namespace {

std::uint32_t le32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}

void put32(std::vector<std::uint8_t>& o, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) o.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
}

std::vector<std::uint8_t> glb_around(const std::uint8_t* draco, std::size_t n, std::uint32_t vertices,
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

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  wmfuzz::one_thread();
  if (size < 9 || size > wmfuzz::kMaxInput) return 0;
  const std::vector<std::uint8_t> glb = glb_around(data + 8, size - 8, le32(data), le32(data + 4));
  wmfuzz::guarded([&] { wmfuzz::check_document(glb, wm::Format::glb); });
  return 0;
}
