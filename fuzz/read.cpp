// Fuzz target of one reader (WM_FUZZ_FORMAT: obj, ply, off, stl, gltf, glb), through the public
// entry point read_document. An input that content detection does not route to that reader is
// skipped (the seeds and the dictionary keep the fuzzer inside the format).
//
// On every input the reader accepts, two properties are checked:
// 1. write_document with every position moved writes a file of the same format that reads back
//    with the same face count (the writer patches what the reader parsed: one grammar);
// 2. rewrite_document of the identity rewrite (the topology rewrite's parser) writes a file that
//    reads back with the same face count. An internal error there is the reader and the
//    rewriter disagreeing on the grammar (issue 15's OBJ comment ending in a backslash).
#include <string>

#include "harness.hpp"

#ifndef WM_FUZZ_FORMAT
#error "define WM_FUZZ_FORMAT (obj, ply, off, stl, gltf or glb)"
#endif

namespace {
constexpr wm::Format kFormat = wm::Format::WM_FUZZ_FORMAT;
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  wmfuzz::one_thread();
  if (size == 0 || size > wmfuzz::kMaxInput) return 0;
  const wm::Format f = wm::detect_format(data, size);
  if (f != kFormat) return 0;
  wmfuzz::guarded([&] { wmfuzz::check_document(wmfuzz::bytes_of(data, size), kFormat); });
  return 0;
}
