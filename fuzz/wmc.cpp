// Fuzz target of the .wmc reader and writer: wmc_target of targets.hpp.
#include "targets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  wmfuzz::wmc_target(data, size);
  return 0;
}
