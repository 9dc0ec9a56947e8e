// Marks a semi-regular mesh with a key and reads the mark back blind, with libwm alone
// (the recipe of wm-embed and wm-detect: paper §4.2 pose, §3 analysis, §4.3 embedding, §5).
#include <cstdio>

#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/normalize.hpp"
#include "wm/watermark.hpp"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: mark_and_detect MESH KEY\n");
    return 2;
  }
  try {
    wm::Stream s;
    s.source = wm::read_document_file(argv[1]);
    s.pose = wm::compute_pose(s.source.mesh, {}, s.source.name);
    s.positions = wm::apply_pose(*s.pose, s.source.mesh.positions);
    wm::analyze_stream(s);
    const wm::MarkReport mark = wm::mark_stream(s, argv[2], {});

    wm::Stream suspect;  // the marked mesh back in the file's pose, as a reader would see it
    suspect.source = s.source;
    suspect.positions = wm::positions_in_source_pose(s);
    const wm::Verdict v = wm::StreamDetector(suspect, {}).detect(argv[2]);
    std::printf("marked level %d gamma %g z %.2f; detected %s z %.2f\n", mark.level, mark.gamma, mark.z,
                v.detected ? "yes" : "no", v.result.z);
    return v.detected ? 0 : 1;
  } catch (const wm::Error& e) {
    std::fprintf(stderr, "mark_and_detect: %s\n", e.what());
    return 3;
  }
}
