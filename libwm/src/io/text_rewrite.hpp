// Private: the topology rewriters of the text formats (wm/rewrite.hpp) and their shared helpers.
//
// Each rewriter lives beside its reader (obj.cpp, off.cpp, stl.cpp, ply_rewrite.cpp) and reads
// the source through the same grammar as the reader, or through what the reader recorded in the
// document's layout, never through a second parser: a file the reader accepts is one the
// rewriter understands. The helpers below are defined in rewrite.cpp.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include "wm/document.hpp"
#include "wm/rewrite.hpp"

namespace wm::io {

Output rewrite_obj(const Document& doc, const Rewrite& r);
Output rewrite_off(const Document& doc, const Rewrite& r);
Output rewrite_stl(const Document& doc, const Rewrite& r);
Output rewrite_ply(const Document& doc, const Rewrite& r);
// The source corners of every face of an STL document (3 per face), from the reader's layout.
std::vector<std::uint32_t> stl_source_faces(const Document& doc);

// The source term of new vertex i with the largest weight (the first of equals).
std::uint32_t dominant_source(const Rewrite& r, std::size_t i);

void append_text(std::vector<std::uint8_t>& o, std::string_view s);
void append_uint(std::vector<std::uint8_t>& o, std::uint64_t v);

// Extra numbers of a vertex line (extras[s]: the tokens after x y z of source vertex s), for new
// vertex i, each preceded by a space: interpolated per column with the rewrite's weights (with
// `round_integers`, rounded if every source token of the column is an integer, as OFF's 0-255
// colours); a column missing or not numeric in a source is copied from the dominant source.
void append_extras(std::vector<std::uint8_t>& o, const Rewrite& r, std::size_t i,
                   const std::vector<std::vector<std::string_view>>& extras, bool round_integers);

}  // namespace wm::io
