// Private: the topology attacks that live in their own files (they pull in OpenMesh or Draco),
// called by topology_rewrite in attack/topology.cpp. One declaration each, here.
#pragma once

#include <cstdint>
#include <vector>

#include "wm/attack.hpp"
#include "wm/topology.hpp"

namespace wm::detail {

// attack/simplify.cpp: a Rewrite from new faces over the welded vertices, each face given the
// source copies and origin face of the input face sharing most of its corners.
Rewrite rewrite_from_welded_faces(const Document& doc, const std::vector<std::uint32_t>& faces,
                                  const std::vector<double>& positions);
// attack/simplify.cpp (OpenMesh Decimater).
Rewrite simplify_rewrite(const Document& doc, const std::vector<double>& positions, const SimplifyOptions& o,
                         AttackReport& rep);
// attack/loop.cpp (OpenMesh LoopT).
Rewrite loop_rewrite(const Document& doc, const std::vector<double>& positions, int levels, AttackReport& rep);
// attack/sqrt3.cpp (OpenMesh Sqrt3T).
Rewrite sqrt3_rewrite(const Document& doc, const std::vector<double>& positions, int levels, AttackReport& rep);
// attack/draco.cpp (Draco encode and decode).
Rewrite draco_rewrite(const Document& doc, const std::vector<double>& positions, const DracoOptions& o,
                      AttackReport& rep);

}  // namespace wm::detail
