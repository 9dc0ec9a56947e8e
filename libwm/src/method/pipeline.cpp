// The recipes of wm/pipeline.hpp: each one a short list of calls into normalize.hpp and
// watermark.hpp, in the order of the paper's §4.
#include "wm/pipeline.hpp"

#include <string>
#include <utility>

#include "wm/error.hpp"

namespace wm {

Stream stream_of_document(Document document) {
  Stream s;
  s.source = std::move(document);
  s.positions = s.source.mesh.positions;
  return s;
}

void normalize_stream(Stream& s, const NormalizeOptions& options) {
  if (s.pose) return;
  if (s.source.mesh.num_faces() == 0)
    throw InputError(s.source.name, "",
                     "the mesh has no faces: its pose is not defined (a point cloud, or a truncated file?)");
  s.pose = compute_pose(Mesh{s.positions, s.source.mesh.faces}, options, s.source.name);
  s.positions = apply_pose(*s.pose, s.positions);
}

DocumentMark mark_document(Stream& s, std::string_view key, const MarkOptions& options) {
  // 1. Pose (§4.2), unless an earlier stage normalized the stream.
  if (!s.hierarchy) normalize_stream(s);
  // 2. Hierarchy and lazy wavelet coefficients (§4.1); components that are not semi-regular
  //    pass through unchanged.
  if (!s.hierarchy) {
    AnalyzeOptions ao;
    ao.relaxed_fallback = true;
    analyze_stream(s, ao);
  }
  // 3. The mark (§4.3), read back at once; mark_stream leaves the marked geometry in s.positions.
  DocumentMark m;
  m.report = mark_stream(s, key, options);
  if (m.report.counts.marked == 0)
    throw InputError(s.source.name, "level " + std::to_string(m.report.level),
                     "no coefficient could be marked (every component has fewer than " +
                         std::to_string(kMinComponentCoefficients) + " in the pole band)");
  // 4. Back to the source's frame for the writers.
  m.positions = positions_in_source_pose(s);
  return m;
}

}  // namespace wm
