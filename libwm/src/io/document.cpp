// Dispatch of wm/document.hpp to the per-format readers and writers.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <sys/stat.h>

#include "io/formats.hpp"
#include "wm/error.hpp"

namespace wm {

std::vector<std::uint8_t> read_file_bytes(const std::string& path) {
  std::vector<std::uint8_t> bytes;
  std::FILE* f = path == "-" ? stdin : std::fopen(path.c_str(), "rb");
  const std::string name = path == "-" ? "<stdin>" : path;
  if (!f) throw InputError(name, "", std::string("cannot open file (") + std::strerror(errno) + ")");
  struct stat st;
  if (::fstat(::fileno(f), &st) == 0) {
    if (S_ISDIR(st.st_mode)) {
      if (f != stdin) std::fclose(f);
      throw InputError(name, "", "is a directory");
    }
    if (S_ISREG(st.st_mode)) bytes.reserve(static_cast<std::size_t>(st.st_size));
  }
  // Read to the end whatever it is: a regular file, a pipe, a terminal, /dev/stdin.
  std::uint8_t buf[1 << 16];
  std::size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, f)) > 0) bytes.insert(bytes.end(), buf, buf + got);
  bool failed = std::ferror(f) != 0;
  if (f != stdin) std::fclose(f);
  if (failed) throw InputError(name, "", "read error");
  return bytes;
}

Document read_document(std::vector<std::uint8_t> bytes, const std::string& name, const ReadOptions& options,
                       std::vector<Resource> resources) {
  Document doc;
  doc.name = name;
  doc.bytes = std::move(bytes);
  doc.resources = std::move(resources);
  if (doc.bytes.empty()) throw InputError(name, "", "empty file");
  doc.format = detect_format(doc.bytes.data(), doc.bytes.size());
  switch (doc.format) {
    case Format::obj: io::read_obj(doc); break;
    case Format::ply: io::read_ply(doc); break;
    case Format::off: io::read_off(doc); break;
    case Format::stl: io::read_stl(doc); break;
    case Format::gltf:
    case Format::glb: io::read_gltf(doc, options); break;
    case Format::wmc: throw InputError(name, "", "this is a .wmc stream, not a mesh file");
    case Format::unknown:
      if (const char* what = io::foreign_signature(doc.bytes.data(), doc.bytes.size()))
        throw InputError(name, "byte 0",
                         std::string("not a mesh file: ") + what + " (expected OBJ, PLY, OFF, STL, glTF, GLB or .wmc)");
      if (format_from_extension(name) == Format::wmc)
        throw InputError(name, "byte 0", "not a .wmc stream (wrong magic)");
      throw InputError(name, "",
                       "not a mesh file: unrecognised format (expected OBJ, PLY, OFF, STL, glTF, GLB or .wmc)");
  }
  validate_mesh(doc.mesh, name);
  return doc;
}

Document read_document_file(const std::string& path) {
  ReadOptions options;
  if (path != "-") {
    auto slash = path.find_last_of('/');
    options.base_dir = slash == std::string::npos ? std::string(".")
                       : slash == 0               ? std::string("/")
                                                  : path.substr(0, slash);
  }
  return read_document(read_file_bytes(path), path == "-" ? "<stdin>" : path, options);
}

Output write_document(const Document& doc, const std::vector<double>& positions, const WriteOptions& options) {
  if (positions.size() != doc.mesh.positions.size())
    throw Error(doc.name, "", "internal: position count does not match the document");
  Format target = options.format == Format::unknown ? doc.format : options.format;
  bool gltf_family =
      (doc.format == Format::gltf || doc.format == Format::glb) && (target == Format::gltf || target == Format::glb);
  if (target == doc.format || gltf_family) {
    switch (doc.format) {
      case Format::obj: return io::write_obj(doc, positions);
      case Format::ply: return io::write_ply(doc, positions);
      case Format::off: return io::write_off(doc, positions);
      case Format::stl: return io::write_stl(doc, positions);
      case Format::gltf:
      case Format::glb: {
        WriteOptions o = options;
        o.format = target;
        return io::write_gltf(doc, positions, o);
      }
      default: break;
    }
  }
  Mesh m;
  m.positions = positions;
  m.faces = doc.mesh.faces;
  Output out = write_mesh(m, target);
  out.warnings.push_back(std::string("converting ") + format_name(doc.format) + " to " + format_name(target) +
                         ": only positions and faces are written");
  return out;
}

Output write_mesh(const Mesh& mesh, Format format) {
  switch (format) {
    case Format::obj: return io::write_plain_obj(mesh);
    case Format::ply: return io::write_plain_ply(mesh);
    case Format::off: return io::write_plain_off(mesh);
    case Format::stl: return io::write_plain_stl(mesh);
    case Format::gltf:
    case Format::glb: return io::write_plain_gltf(mesh, format);
    default: break;
  }
  throw UsageError(std::string("cannot write a mesh as ") + format_name(format));
}

}  // namespace wm
