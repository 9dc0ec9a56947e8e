// Private: the one PLY grammar (io/ply.cpp), shared by the reader and the topology rewrite
// (io/ply_rewrite.cpp), as Draco's io/ply_reader is shared by its decoders: the header parsed
// once into elements and properties, and the values of the data read with the reader's scalar
// loaders and ASCII tokenizer. The rewrite never parses a PLY file itself.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "io/formats.hpp"
#include "wm/document.hpp"

namespace wm::io::ply {

using Ty = PlyType;

std::size_t size_of(Ty t);                         // bytes of one binary value
bool is_integer(Ty t);                             // every type but float and double
void integer_range(Ty t, double& lo, double& hi);  // ±DBL_MAX for float and double

struct Property {
  std::string name;
  bool list = false;
  Ty count_type = Ty::u8;  // of a list
  Ty type = Ty::f32;
  std::size_t line = 0;  // header line (1: "ply")
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> props;
  std::size_t line = 0;  // header line (1: "ply")
  // Smallest number of bytes (binary) one item can take.
  std::uint64_t min_bytes() const;
  bool fixed_size() const;        // no list property
  int find(const char* n) const;  // index of the property called n, or -1
};

enum class Encoding { ascii, little, big };

struct Header {
  Encoding encoding = Encoding::ascii;
  std::vector<Element> elements;
  std::size_t data = 0;       // byte offset of the first data byte
  std::size_t data_line = 0;  // line number of the first data line (ascii)
  // The text of every header line, lines[n - 1] for line n, without its newline and without one
  // CR before it; views into the document's bytes.
  std::vector<std::string_view> lines;
};

// The header of doc.bytes; InputError (with the line) for anything the reader refuses.
Header parse_header(const Document& doc);

// The values of one element, item by item: item i is vals[start[i] .. start[i + 1]), its
// properties in declaration order, a list as its count followed by its values.
struct Values {
  std::vector<double> vals;
  std::vector<std::size_t> start{0};
};

// Every value of every element of a document that read_ply accepted (one Values per element of
// h, in order), read with the reader's grammar. An element without properties takes no bytes and
// no tokens: its Values stay empty whatever its count. Anything the reader would have refused is
// an internal error (wm::Error): the document does not come from these bytes.
std::vector<Values> read_values(const Document& doc, const Header& h);

}  // namespace wm::io::ply
