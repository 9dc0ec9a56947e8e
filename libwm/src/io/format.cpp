// Format names and detection by content (docs/cli.md: "recognised by content (magic bytes)").
#include <algorithm>
#include <cctype>
#include <cstring>
#include <string_view>

#include "io/formats.hpp"
#include "wm/document.hpp"

namespace wm {

const char* format_name(Format f) {
  switch (f) {
    case Format::obj: return "obj";
    case Format::ply: return "ply";
    case Format::off: return "off";
    case Format::stl: return "stl";
    case Format::gltf: return "gltf";
    case Format::glb: return "glb";
    case Format::wmc: return "wmc";
    case Format::unknown: break;
  }
  return "unknown";
}

Format format_from_name(const std::string& name) {
  std::string n = name;
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  for (Format f : {Format::obj, Format::ply, Format::off, Format::stl, Format::gltf, Format::glb, Format::wmc})
    if (n == format_name(f)) return f;
  return Format::unknown;
}

Format format_from_extension(const std::string& path) {
  auto slash = path.find_last_of('/');
  auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return Format::unknown;
  return format_from_name(path.substr(dot + 1));
}

bool is_mesh_format(Format f) { return f != Format::unknown && f != Format::wmc; }

namespace io {
bool opens_obj(std::string_view keyword);
}

namespace {

bool starts_with(const std::uint8_t* d, std::size_t n, const char* magic) {
  std::size_t m = std::strlen(magic);
  return n >= m && std::memcmp(d, magic, m) == 0;
}

// Skips a UTF-8 byte-order mark and leading white space.
std::size_t skip_space(const std::uint8_t* d, std::size_t n) {
  std::size_t i = 0;
  if (n >= 3 && d[0] == 0xEF && d[1] == 0xBB && d[2] == 0xBF) i = 3;
  while (i < n && std::isspace(d[i])) ++i;
  return i;
}

std::uint32_t le32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}

bool looks_like_obj(const std::uint8_t* d, std::size_t n) {
  // The first keyword of a non-comment line is one of OBJ's statements.
  std::size_t i = 0;
  while (i < n) {
    i += skip_space(d + i, n - i);
    if (i >= n) return false;
    if (d[i] == '#') {
      while (i < n && d[i] != '\n') ++i;
      continue;
    }
    std::size_t j = i;
    while (j < n && !std::isspace(d[j])) ++j;
    return io::opens_obj(std::string_view(reinterpret_cast<const char*>(d + i), j - i));
  }
  return false;
}

}  // namespace

namespace io {
bool opens_obj(std::string_view keyword) {
  static const char* const keywords[] = {"v", "vt", "vn",     "vp",     "f",      "l",      "p",      "o",
                                         "g", "s",  "mtllib", "usemtl", "usemap", "maplib", "cstype", "deg"};
  for (const char* k : keywords)
    if (keyword == k) return true;
  return false;
}

const char* foreign_signature(const std::uint8_t* d, std::size_t n) {
  // Signatures of the files most often given by mistake (images, archives, documents, programs).
  // PNG shares five of its eight magic bytes with .wmc (0x89 and the CR LF SUB LF tail).
  static const struct {
    const char* magic;
    std::size_t length;
    const char* what;
  } kKnown[] = {
      {"\x89PNG\r\n\x1a\n", 8, "a PNG image"},
      {"\xff\xd8\xff", 3, "a JPEG image"},
      {"GIF87a", 6, "a GIF image"},
      {"GIF89a", 6, "a GIF image"},
      {"RIFF", 4, "a RIFF file (WebP image, WAV or AVI)"},
      {"\xabKTX 20\xbb", 7, "a KTX2 texture"},
      {"DDS ", 4, "a DDS texture"},
      {"PK\x03\x04", 4, "a ZIP archive"},
      {"PK\x05\x06", 4, "a ZIP archive"},
      {"\x1f\x8b", 2, "a gzip file"},
      {"BZh", 3, "a bzip2 file"},
      {"\xfd"
       "7zXZ",
       6, "an xz file"},
      {"7z\xbc\xaf\x27\x1c", 6, "a 7-Zip archive"},
      {"\x28\xb5\x2f\xfd", 4, "a zstd file"},
      {"%PDF", 4, "a PDF document"},
      {"\x7f"
       "ELF",
       4, "an ELF program"},
      {"\x00\x00\x00\x0c"
       "jP  ",
       8, "a JPEG 2000 image"},
  };
  for (const auto& k : kKnown)
    if (n >= k.length && std::memcmp(d, k.magic, k.length) == 0) return k.what;
  return nullptr;
}
}  // namespace io

Format detect_format(const std::uint8_t* d, std::size_t n) {
  // A file of another kind (an image, an archive) is not a mesh, whatever its bytes after the
  // signature look like: checked first, so that a PNG is not taken for a damaged .wmc stream
  // nor for a truncated binary STL.
  if (io::foreign_signature(d, n)) return Format::unknown;
  // A stream whose magic is damaged is still a stream: five or more of its eight bytes in place
  // route it to the .wmc reader, which names the damage ("wrong magic"), whatever the bytes
  // after it look like (its header could otherwise pass for a truncated binary STL).
  if (n >= 8) {
    static const char kStreamMagic[9] = "\x89WMC\r\n\x1a\n";
    int same = 0;
    for (int k = 0; k < 8; ++k) same += d[k] == static_cast<std::uint8_t>(kStreamMagic[k]);
    if (same >= 5) return Format::wmc;
  }
  if (starts_with(d, n, "glTF")) return Format::glb;
  if (starts_with(d, n, "ply\n") || starts_with(d, n, "ply\r\n")) return Format::ply;
  // Binary STL: 80-byte header, a count, and exactly 50 bytes per facet. Checked before the
  // text formats because many binary STL headers begin with "solid".
  if (n >= 84 && 84 + 50ull * le32(d + 80) == n) return Format::stl;
  std::size_t i = skip_space(d, n);
  const std::uint8_t* t = d + i;
  std::size_t m = n - i;
  if (m > 0 && t[0] == '{') return Format::gltf;
  if (starts_with(t, m, "solid")) return Format::stl;
  // OFF and its variants: [ST][C][N][4][n]OFF
  {
    std::size_t k = 0;
    while (k < m && k < 6 && std::strchr("STCN4n", t[k]) && t[k] != 0) ++k;
    if (k + 3 <= m && std::memcmp(t + k, "OFF", 3) == 0 && (k + 3 == m || std::isspace(t[k + 3]))) return Format::off;
  }
  if (looks_like_obj(d, n)) return Format::obj;
  // A binary STL that is truncated (or padded by less than one facet) does not match its facet
  // count, but it is still binary data after an 84-byte header: let the STL reader say where it
  // is wrong rather than report an unrecognised format.
  if (n >= 84) {
    const std::uint64_t need = 84 + 50ull * le32(d + 80);
    if (need > n || n - need < 50)
      for (std::size_t k = 80; k < std::min<std::size_t>(n, 80 + 4096); ++k)
        if (d[k] < 32 && !std::isspace(d[k])) return Format::stl;
  }
  return Format::unknown;
}

}  // namespace wm
