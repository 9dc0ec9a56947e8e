// Fuzz targets of the readers, one per format (WM_FUZZ_FORMAT: obj, ply, off, stl, gltf, glb):
// read_target of targets.hpp.
#include "targets.hpp"

#ifndef WM_FUZZ_FORMAT
#error "define WM_FUZZ_FORMAT (obj, ply, off, stl, gltf or glb)"
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  wmfuzz::read_target(wm::Format::WM_FUZZ_FORMAT, data, size);
  return 0;
}
