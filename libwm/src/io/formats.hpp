// Private: the per-format readers and writers behind wm/document.hpp.
//
// Each read_X fills a Document (format, mesh, welded_of_source, layout) from doc.bytes, which
// the caller has already set together with doc.name and doc.resources. Each write_X patches the
// positions of a document of its own format; write_plain_X writes a bare mesh.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "wm/document.hpp"

namespace wm::io {

void read_obj(Document& doc);
void read_ply(Document& doc);
void read_off(Document& doc);
void read_stl(Document& doc);
void read_gltf(Document& doc, const ReadOptions& options);  // .gltf and .glb

Output write_obj(const Document& doc, const std::vector<double>& positions);
Output write_ply(const Document& doc, const std::vector<double>& positions);
Output write_off(const Document& doc, const std::vector<double>& positions);
Output write_stl(const Document& doc, const std::vector<double>& positions);
// Writes a .gltf or .glb (options.format) from a gltf/glb document.
Output write_gltf(const Document& doc, const std::vector<double>& positions, const WriteOptions& options);

// Shared by the readers and the topology rewrite (rewrite*.cpp).
enum class PlyType : std::uint8_t { i8, u8, i16, u16, i32, u32, f32, f64 };
bool ply_type_from_name(std::string_view name, PlyType& type);  // "uchar", "float32", …
// Binary STL: the size is 84 + 50 × the facet count, or the text does not begin with "solid",
// or a "solid" header is followed by control bytes.
bool is_binary_stl(const std::vector<std::uint8_t>& bytes);

// True for the OBJ statements that make content detection take a file for OBJ when one is its
// first statement (v, vt, vn, f, o, g, mtllib, …).
bool opens_obj(std::string_view keyword);

// The kind of a file that is certainly not a mesh ("a PNG image", "a ZIP archive"), recognised by
// its signature, or nullptr. detect_format returns Format::unknown for such a file.
const char* foreign_signature(const std::uint8_t* data, std::size_t size);

Output write_plain_obj(const Mesh& mesh);
Output write_plain_ply(const Mesh& mesh);  // binary little endian, double coordinates
Output write_plain_off(const Mesh& mesh);
Output write_plain_stl(const Mesh& mesh);                  // binary
Output write_plain_gltf(const Mesh& mesh, Format format);  // gltf (data URI buffer) or glb

}  // namespace wm::io
