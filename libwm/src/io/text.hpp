// Private: helpers shared by the readers and writers of OBJ, PLY, OFF and STL.
//
// Text formats record, per source vertex, the byte span of each coordinate token (TextLayout);
// writing copies the source bytes and replaces only those tokens (docs/design.md §11). The polygon
// helpers implement the one triangulation rule of every reader: a fan (v0, vi, vi+1).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "wm/document.hpp"
#include "wm/error.hpp"

namespace wm::io {

// Appends the shortest text that reads back as exactly `v` (std::to_chars, round-trip form).
void append_double(std::string& out, double v);
void append_double(std::vector<std::uint8_t>& out, double v);

// Parses a whole token as a double (std::from_chars; accepts "nan"/"inf" so that the caller can
// reject them with a precise message). Returns false if the token is not a number.
bool parse_double(std::string_view token, double& value);
bool parse_int64(std::string_view token, long long& value);

// ---- source layout of a text file ---------------------------------------------------------

// Where each source vertex's coordinates are in the file: the byte span of the x, y and z token
// (3 per source vertex, in coordinate order; the spans of one vertex need not be in file order,
// a PLY may declare z before x). integer[k] marks a coordinate whose declared type is an integer
// (ASCII PLY): it is written rounded, and OutputError is thrown outside [lo[k], hi[k]].
struct TextLayout : detail::SourceLayout {
  std::vector<std::uint64_t> offset;  // 3 per source vertex
  std::vector<std::uint32_t> length;  // 3 per source vertex
  bool integer[3] = {false, false, false};
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};

  void add(std::size_t off, std::size_t len) {
    offset.push_back(off);
    length.push_back(static_cast<std::uint32_t>(len));
  }
};

// Copies doc.bytes, replacing each coordinate token of source vertex s by the new value of mesh
// vertex doc.welded_of_source[s] in `positions`. A coordinate whose new value is bit-identical to
// the value read (doc.mesh.positions) keeps its token byte for byte; any other is written in
// shortest round-trip form (or as a rounded integer, see TextLayout). Throws OutputError for a
// non-finite position or an integer out of range.
Output patch_text(const Document& doc, const std::vector<double>& positions, const TextLayout& layout);

// Throws OutputError (naming doc/place) unless every value of `positions` is finite.
void require_finite(const std::vector<double>& positions, const std::string& file);

// Returns the layout of `doc` as T, or throws wm::Error (an internal error) if it is not one.
template <class T>
const T& layout_as(const Document& doc) {
  const T* l = dynamic_cast<const T*>(doc.layout.get());
  if (!l) throw Error(doc.name, "", std::string("internal: document has no ") + format_name(doc.format) + " layout");
  return *l;
}

// ---- polygons -----------------------------------------------------------------------------

// True if the n indices contain a repeat (a degenerate face). `scratch` avoids allocations.
bool has_repeated_index(const std::uint32_t* idx, std::size_t n, std::vector<std::uint32_t>& scratch);

// Appends the fan triangulation (idx0, idxi, idxi+1), i = 1..n-2, of an n-gon (n >= 3).
inline void append_fan(std::vector<std::uint32_t>& faces, const std::uint32_t* idx, std::size_t n) {
  for (std::size_t i = 1; i + 1 < n; ++i) {
    faces.push_back(idx[0]);
    faces.push_back(idx[i]);
    faces.push_back(idx[i + 1]);
  }
}

// Bit-identical (so that -0.0 and 0.0 differ, and "unchanged" means what was read).
bool same_bits(double a, double b);

// "vertex 12" / "face 3" / "facet 7" style places.
std::string at_item(const char* what, std::size_t index);

}  // namespace wm::io
