// Fuzz targets of the whole marking chain on PLY and GLB (WM_FUZZ_FORMAT: ply or glb):
// chain_target of targets.hpp.
#include "targets.hpp"

#ifndef WM_FUZZ_FORMAT
#error "define WM_FUZZ_FORMAT (ply or glb)"
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  wmfuzz::chain_target(wm::Format::WM_FUZZ_FORMAT, data, size);
  return 0;
}
