// Fuzz target of the Draco path of the glTF reader and writer (KHR_draco_mesh_compression):
// draco_target of targets.hpp (input: u32 vertex count, u32 index count, Draco bitstream).
#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  wmfuzz::draco_target(data, size);
  return 0;
}
