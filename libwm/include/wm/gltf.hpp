// wm/gltf.hpp — what a glTF document can store of a position change (docs/design.md §11).
//
// glTF positions are stored as 32-bit floats, as KHR_mesh_quantization integers (byte or short,
// normalized or not) or as Draco-quantized integers. A mark whose amplitude is not well above
// the storage step is partly lost when the file is written; the tools compare the mark's
// amplitude with position_storage_step() and warn when the step is coarser than a quarter of it.
// write_document() also adds such a warning to Output::warnings by itself when the step is
// coarser than a quarter of the largest position change it is asked to write.
//
// Steps are in the coordinates stored in the file (node transforms are ignored, docs/design.md §4).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "wm/document.hpp"

namespace wm {

struct PositionStorage {
  std::size_t accessor = 0;  // the POSITION accessor
  std::string kind;          // "float", "normalized short", "byte", "draco 14-bit", …
  double step = 0.0;         // the spacing of representable values near the largest coordinate
};

// One entry per POSITION accessor of the document's mesh, in accessor order. Empty for a
// document that is not glTF.
std::vector<PositionStorage> position_storage(const Document& doc);

// The coarsest step of position_storage(doc), 0 if there is none (not a glTF document).
double position_storage_step(const Document& doc);

}  // namespace wm
