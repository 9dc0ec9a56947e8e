// Fuzz target of the whole marking chain on one format (WM_FUZZ_FORMAT: ply or glb): read →
// normalize (pose, paper §4.2) → analyze (hierarchy and lazy wavelets, §4.1) → embed (§4.3) →
// write the marked document and the .wmc stream, and read both back. What wm-embed does to a
// file, without the tool around it. Every step may refuse the input with InputError (a mesh that
// is not semi-regular, a band too small); nothing may crash, leak, or throw anything else.
#include <string>

#include "harness.hpp"
#include "wm/normalize.hpp"
#include "wm/watermark.hpp"
#include "wm/wmc.hpp"

#ifndef WM_FUZZ_FORMAT
#error "define WM_FUZZ_FORMAT (ply or glb)"
#endif

namespace {

constexpr wm::Format kFormat = wm::Format::WM_FUZZ_FORMAT;

void chain(const std::vector<std::uint8_t>& bytes) {
  wm::Stream s;
  s.source = wm::read_document(bytes, std::string("fuzz.") + wm::format_name(kFormat), wmfuzz::read_options());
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
    wm::read_document(marked.bytes, s.source.name, wmfuzz::read_options());
    wm::read_wmc(stream, "fuzz.wmc");
  } catch (const wm::InputError& e) {
    wmfuzz::finding("chain", std::string("a marked output does not read back: ") + e.what());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  wmfuzz::one_thread();
  if (size == 0 || size > wmfuzz::kMaxInput) return 0;
  if (wm::detect_format(data, size) != kFormat) return 0;
  wmfuzz::guarded([&] { chain(wmfuzz::bytes_of(data, size)); });
  return 0;
}
