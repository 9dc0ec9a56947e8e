// wm/document.hpp — reading and writing mesh files so that nothing but positions changes.
//
// docs/design.md §11: output keeps the input's format, vertex count and order, face order and every
// other datum. A Document therefore keeps the file's bytes (and, for .gltf, every external
// resource it references) beside the welded mesh that the algorithms see, plus a format-private
// layout that says where each source coordinate lives. Writing patches those places only.
//
// Source vertices are what the format stores: an OBJ `v` line, a PLY/OFF vertex, an STL facet
// corner, a glTF POSITION accessor element (accessors taken in index order, Draco-decoded points
// in decoded order). welded_of_source maps each to its mesh vertex; all copies of a welded vertex
// get the same new position.
//
// Formats are recognised by content (detect_format), never by extension alone. Every reader
// throws InputError naming the file and the place (line, byte, vertex, face, accessor) and
// bounds each allocation by the size of the data actually present.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "wm/mesh.hpp"

namespace wm {

enum class Format { unknown, obj, ply, off, stl, gltf, glb, wmc };

const char* format_name(Format f);                                 // "obj", "ply", …, "unknown"
Format format_from_name(const std::string& name);                  // inverse of format_name; unknown if none
Format format_from_extension(const std::string& path);             // by the file name's extension
Format detect_format(const std::uint8_t* data, std::size_t size);  // by content (magic bytes; a .wmc
                                                                   // magic with ≤ 3 bytes damaged is still wmc)
bool is_mesh_format(Format f);                                     // every format but wmc and unknown

struct Resource {
  std::string uri;  // as written in the glTF (relative, percent-decoded)
  std::vector<std::uint8_t> bytes;
};

namespace detail {
// Format-private description of where the source coordinates live. Defined by each reader.
struct SourceLayout {
  virtual ~SourceLayout() = default;
};
}  // namespace detail

struct Document {
  Format format = Format::unknown;
  std::string name;                             // for messages: the path, or "<stdin>"
  std::vector<std::uint8_t> bytes;              // the file exactly as read
  std::vector<Resource> resources;              // external files of a .gltf
  Mesh mesh;                                    // welded triangles, in the file's coordinates
  std::vector<std::uint32_t> welded_of_source;  // source vertex → mesh vertex
  std::vector<std::string> warnings;            // things the reader tolerated (one line each)
  std::shared_ptr<const detail::SourceLayout> layout;
};

struct ReadOptions {
  // Folder against which a .gltf's relative URIs are resolved; empty = the current directory.
  std::string base_dir;
  // The folder that a .gltf's external files must lie in; empty = base_dir. A URI that is an
  // absolute path, or that leads outside this folder (through "..", percent-encoded or not, or a
  // symbolic link), or to anything but a regular file (a device, a FIFO), is refused with an
  // InputError naming the URI; nothing outside the root is opened. A buffer file is checked
  // against its declared byteLength before it is read, and only those bytes are read.
  std::string resource_root;
};

// Parses a document from its bytes. `resources` are used for a .gltf's external URIs when they
// are present there (a document restored from a .wmc stream); the others are read from base_dir.
Document read_document(std::vector<std::uint8_t> bytes, const std::string& name, const ReadOptions& options = {},
                       std::vector<Resource> resources = {});

// Reads a file ("-" = stdin), then read_document with base_dir = the file's folder.
Document read_document_file(const std::string& path);

struct WriteOptions {
  // Target format; unknown = the document's own. gltf <-> glb keeps everything (a .glb embeds
  // the resources, a .gltf references them as sidecar files); a conversion to another family
  // writes the welded mesh alone (positions and faces), which loses the other data.
  Format format = Format::unknown;
  // For a .gltf output: the file name stem used for new sidecar buffers ("out" → "out.bin").
  std::string output_stem = "out";
};

struct Output {
  std::vector<std::uint8_t> bytes;    // the main file
  std::vector<Resource> sidecars;     // files to write beside it (uri relative to it)
  std::vector<std::string> warnings;  // e.g. storage coarser than the mark
};

// Writes `doc` with its welded vertex positions replaced by `positions` (3 per mesh vertex).
// Throws OutputError if the data cannot be represented (for example a quantized glTF position
// outside the range of its integer type).
Output write_document(const Document& doc, const std::vector<double>& positions, const WriteOptions& options = {});

// Writes a bare mesh (positions and faces) in any mesh format.
Output write_mesh(const Mesh& mesh, Format format);

// Reads a whole file or stdin ("-") into memory. Throws InputError.
std::vector<std::uint8_t> read_file_bytes(const std::string& path);

}  // namespace wm
