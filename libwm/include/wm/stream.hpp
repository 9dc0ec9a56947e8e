// wm/stream.hpp — a mesh at some stage of the method: its source document, current positions,
// and what the stages added (pose, hierarchy and coefficients, mark record).
//
// The method (wm/normalize.hpp, wm/watermark.hpp) works on a Stream; the .wmc container
// (wm/wmc.hpp) is one way to carry it between processes, never a requirement.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "wm/document.hpp"
#include "wm/hierarchy.hpp"
#include "wm/normalize.hpp"
#include "wm/wavelet.hpp"

namespace wm {

// The parameters of a marking (wm-embed), recorded so that a later tool knows what was done.
// The key is never recorded.
struct MarkRecord {
  std::int32_t level = 0;
  double gamma = 0.0;
  std::uint32_t n_theta = 360, n_phi = 180;
  double pole_band_deg = 20.0;
  std::uint64_t coefficients_marked = 0;
};

struct Stream {
  Document source;                     // re-parsed from its bytes on read (positions as in the file)
  std::vector<double> positions;       // current welded positions (normalized after wm-normalize)
  std::optional<Pose> pose;            // present when positions are normalized (POSE)
  std::optional<Hierarchy> hierarchy;  // present after wm-analyze (HIER)
  Wavelets wavelets;                   // coefficients of every level, with the hierarchy (COEF)
  std::optional<MarkRecord> mark;      // present after wm-embed (MARK)
};

// The positions a mesh writer should receive: the stream's positions mapped back through the
// inverse pose when the stream is normalized. A coordinate within roundoff (2^-43 of its
// component's size) of the one stored in the source is returned as stored, so that vertices
// nothing moved are written back bit for bit.
std::vector<double> positions_in_source_pose(const Stream& stream);

}  // namespace wm
