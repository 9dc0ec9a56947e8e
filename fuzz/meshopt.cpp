// Fuzz target of the EXT_meshopt_compression path of the glTF reader and writer
// (io/gltf/meshopt.cpp): meshopt_target of targets.hpp (input: u8 layout flags, u32 vertex count,
// u32 index count, u32 vertex-stream length, the vertex stream, the index stream).
#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  wmfuzz::meshopt_target(data, size);
  return 0;
}
