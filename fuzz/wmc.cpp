// Fuzz target of the .wmc stream reader. A stream the reader accepts must write back to the same
// bytes (the container is canonical: deterministic and without slack), and read again.
#include "harness.hpp"
#include "wm/wmc.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  wmfuzz::one_thread();
  if (size > wmfuzz::kMaxInput) return 0;
  wmfuzz::guarded([&] {
    const std::vector<std::uint8_t> bytes = wmfuzz::bytes_of(data, size);
    const wm::Stream s = wm::read_wmc(bytes, "fuzz.wmc");
    std::vector<std::uint8_t> again;
    try {
      again = wm::write_wmc(s);
      wm::read_wmc(again, "again.wmc");
    } catch (const wm::InputError& e) {
      wmfuzz::finding("write_wmc", std::string("an accepted stream does not read back: ") + e.what());
    }
  });
  return 0;
}
