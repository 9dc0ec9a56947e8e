// Private: welding the vertex copies that a file splits at seams, without joining distinct
// vertices that coarse quantization has moved onto one position (docs/robustness.md).
//
// A file that splits a vertex (UV or normal seams, flat shading, non-indexed triangles) gives
// each copy a ring that is open in the file's own connectivity (the index buffer): a copy lies on
// an edge that only one of its triangles uses. A vertex whose every edge is used by exactly two
// triangles of the file already has a closed ring: it is a whole vertex, and joining it to
// another element at the same position would make a non-manifold vertex. So: within one group
// (a glTF POSITION accessor), elements at exactly the same position (−0 = +0) become one vertex,
// except the elements whose ring is closed in the file, which stay vertices of their own.
// Without quantization this is the same weld as by exact position for every file whose copies
// are seams; with 8- or 9-bit positions, the distinct vertices that collapse stay distinct.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace wm::io {

struct SeamWeld {
  std::vector<std::uint32_t> vertex_of_element;  // one per element
  std::vector<double> positions;                 // 3 per vertex; vertices numbered in order of
                                                 // their first element
};

// element_positions: 3 doubles per element. group_first: the first element of each group,
// increasing, starting at 0 (elements of different groups are never joined). triangles: element
// indices, 3 per triangle (a triangle that repeats an element is ignored for the rings).
// Throws std::invalid_argument when an index is out of range or the groups are not increasing.
SeamWeld weld_seams(const std::vector<double>& element_positions, const std::vector<std::size_t>& group_first,
                    const std::vector<std::uint32_t>& triangles);

}  // namespace wm::io
