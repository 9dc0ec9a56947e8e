// glTF container, JSON access, URIs and accessors (the parts of io_gltf shared by the reader,
// the writer and the tests; see io/gltf/gltf.hpp). Bounds are checked against the data present, so
// that a malformed file gives an InputError naming its place and no allocation exceeds what
// the file can justify.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cerrno>
#include <cstdlib>
#include <cstring>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io/gltf/gltf.hpp"
#include "wm/error.hpp"

namespace wm::io::gltf {
namespace {

std::uint32_t load_u32(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}

const Json& empty_array() {
  static const Json a = Json::array();
  return a;
}

bool as_uint(const Json& v, std::uint64_t& out) {
  if (v.is_number_unsigned()) {
    out = v.get<std::uint64_t>();
    return true;
  }
  if (v.is_number_integer()) {
    auto s = v.get<std::int64_t>();
    if (s < 0) return false;
    out = std::uint64_t(s);
    return true;
  }
  if (v.is_number_float()) {  // 3.0 is tolerated where an integer is expected
    double d = v.get<double>();
    if (!(d >= 0 && d <= 9007199254740992.0) || d != std::floor(d)) return false;
    out = std::uint64_t(d);
    return true;
  }
  return false;
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

int base64_value(char c) {
  if (c >= 'A' && c <= 'Z') return c - 'A';
  if (c >= 'a' && c <= 'z') return c - 'a' + 26;
  if (c >= '0' && c <= '9') return c - '0' + 52;
  if (c == '+' || c == '-') return 62;
  if (c == '/' || c == '_') return 63;
  return -1;
}

std::string parse_error_text(const std::string& what) {
  // "[json.exception.parse_error.101] parse error at line 1, column 2: syntax error …"
  std::size_t p = what.find("parse error");
  std::string s = p == std::string::npos ? what : what.substr(p);
  if (s.compare(0, 15, "parse error at ") == 0) s = s.substr(15);
  return s;
}

// A buffer that only EXT_meshopt_compression views use: `"fallback": true` in its extension.
bool is_meshopt_fallback(const Json& buffer) {
  const Json* ext = member(buffer, "extensions");
  const Json* mo = ext ? member(*ext, "EXT_meshopt_compression") : nullptr;
  const Json* fb = mo ? member(*mo, "fallback") : nullptr;
  return fb && fb->is_boolean() && fb->get<bool>();
}

// JSON nesting is bounded before parsing: glTF needs a handful of levels, and a value nested
// tens of thousands deep would exhaust the stack of recursive code (the serializer) later.
constexpr std::size_t kMaxJsonDepth = 256;

void check_nesting(const std::vector<std::uint8_t>& bytes, std::size_t begin, std::size_t end,
                   const std::string& name) {
  std::size_t depth = 0;
  bool in_string = false;
  for (std::size_t i = begin; i < end; ++i) {
    const std::uint8_t c = bytes[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth)
        throw InputError(name, at_byte(i), "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
}

// Where the number that nlohmann's message quotes ("number overflow parsing '1e400'") starts.
std::size_t number_place(const std::vector<std::uint8_t>& bytes, std::size_t begin, std::size_t end,
                         const std::string& what) {
  const std::size_t q1 = what.find('\''), q2 = q1 == std::string::npos ? q1 : what.find('\'', q1 + 1);
  if (q2 == std::string::npos || q2 == q1 + 1) return begin;
  const std::string literal = what.substr(q1 + 1, q2 - q1 - 1);
  auto it = std::search(bytes.begin() + std::ptrdiff_t(begin), bytes.begin() + std::ptrdiff_t(end), literal.begin(),
                        literal.end());
  return std::size_t(it - bytes.begin());
}

}  // namespace

void append_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

std::string place_of(const char* what, std::size_t i) { return std::string(what) + " " + std::to_string(i); }
std::string prim_place(std::size_t mesh, std::size_t prim) {
  return "primitive " + std::to_string(prim) + " of mesh " + std::to_string(mesh);
}

// ---- JSON access with messages ------------------------------------------------------------

const Json* member(const Json& obj, const char* key) {
  if (!obj.is_object()) return nullptr;
  auto it = obj.find(key);
  return it == obj.end() ? nullptr : &*it;
}

// The array root[key], or an empty array if absent.
const Json& array_member(const Json& root, const char* key, const std::string& file) {
  const Json* a = member(root, key);
  if (!a) return empty_array();
  if (!a->is_array()) throw InputError(file, key, std::string("\"") + key + "\" is not an array");
  return *a;
}

const Json& object_at(const Json& arr, std::size_t i, const std::string& file, const std::string& place) {
  const Json& o = arr[i];
  if (!o.is_object()) throw InputError(file, place, "is not a JSON object");
  return o;
}

std::uint64_t uint_member(const Json& obj, const char* key, std::uint64_t def, const std::string& file,
                          const std::string& place) {
  const Json* v = member(obj, key);
  if (!v) return def;
  std::uint64_t out;
  if (!as_uint(*v, out)) throw InputError(file, place, std::string("\"") + key + "\" is not a non-negative integer");
  return out;
}

std::uint64_t required_uint(const Json& obj, const char* key, const std::string& file, const std::string& place) {
  if (!member(obj, key)) throw InputError(file, place, std::string("\"") + key + "\" is missing");
  return uint_member(obj, key, 0, file, place);
}

std::size_t required_index(const Json& obj, const char* key, std::size_t limit, const char* what,
                           const std::string& file, const std::string& place) {
  std::uint64_t i = required_uint(obj, key, file, place);
  if (i >= limit)
    throw InputError(file, place,
                     std::string("\"") + key + "\" refers to " + what + " " + std::to_string(i) +
                         ", which does not exist (" + std::to_string(limit) + " present)");
  return std::size_t(i);
}

std::string string_member(const Json& obj, const char* key, const std::string& file, const std::string& place) {
  const Json* v = member(obj, key);
  if (!v) return {};
  if (!v->is_string()) throw InputError(file, place, std::string("\"") + key + "\" is not a string");
  return v->get<std::string>();
}

// Sets obj[key] = value, leaving an absent member absent when value is its default.
void set_uint(Json& obj, const char* key, std::uint64_t value, std::uint64_t def) {
  if (!obj.contains(key) && value == def) return;
  obj[key] = value;
}

// ---- URIs ------------------------------------------------------------------------------------

bool has_scheme(const std::string& uri) {
  // RFC 3986 scheme ":" — but a one-letter "scheme" is a Windows drive letter.
  std::size_t i = 0;
  while (i < uri.size() &&
         (std::isalnum(static_cast<unsigned char>(uri[i])) || uri[i] == '+' || uri[i] == '-' || uri[i] == '.'))
    ++i;
  return i >= 2 && i < uri.size() && uri[i] == ':' && std::isalpha(static_cast<unsigned char>(uri[0]));
}

// A relative path that stays inside the folder of the .gltf (no "..", not absolute).
bool is_inside_path(const std::string& path) {
  if (path.empty() || path[0] == '/' || path[0] == '\\' || has_scheme(path)) return false;
  std::size_t start = 0;
  while (start <= path.size()) {
    std::size_t end = path.find_first_of("/\\", start);
    if (end == std::string::npos) end = path.size();
    if (path.compare(start, end - start, "..") == 0) return false;
    start = end + 1;
  }
  return true;
}

const char* guess_mime(const std::vector<std::uint8_t>& b) {
  auto starts = [&](const char* m, std::size_t n) { return b.size() >= n && std::memcmp(b.data(), m, n) == 0; };
  if (starts("\x89PNG", 4)) return "image/png";
  if (starts("\xFF\xD8\xFF", 3)) return "image/jpeg";
  if (b.size() >= 12 && std::memcmp(b.data(), "RIFF", 4) == 0 && std::memcmp(b.data() + 8, "WEBP", 4) == 0)
    return "image/webp";
  if (starts("\xABKTX 20\xBB", 8)) return "image/ktx2";
  return nullptr;
}

// ---- loading -----------------------------------------------------------------------------------

namespace {

// The canonical form of an existing path (symbolic links resolved), or "" if it has none.
std::string canonical(const std::string& path) {
  char* r = ::realpath(path.c_str(), nullptr);
  if (!r) return {};
  std::string out(r);
  std::free(r);
  return out;
}

bool is_within(const std::string& file, const std::string& root) {
  if (root == "/") return true;
  return file.size() > root.size() && file.compare(0, root.size(), root) == 0 && file[root.size()] == '/';
}

// Reads `path` (relative to ctx.base_dir) from disk if it resolves to a regular file inside the
// resource root; byte_length > 0 reads only that many bytes and requires them.
Fetch read_from_disk(const LoadContext& ctx, const std::string& path, std::uint64_t byte_length,
                     std::vector<std::uint8_t>& out, std::string& why) {
  // 1. The URI itself: relative, no NUL.
  if (path.empty() || path[0] == '/' || path[0] == '\\' ||
      (path.size() > 1 && std::isalpha(static_cast<unsigned char>(path[0])) && path[1] == ':')) {
    why = "it is an absolute path (only paths relative to the asset are read)";
    return Fetch::refused;
  }
  if (path.find('\0') != std::string::npos) {
    why = "it contains a NUL character";
    return Fetch::refused;
  }
  // 2. Where it leads, symbolic links followed, against the root.
  const std::string base = ctx.base_dir.empty() ? std::string(".") : ctx.base_dir;
  const std::string root_dir = ctx.resource_root.empty() ? base : ctx.resource_root;
  const std::string root = canonical(root_dir);
  if (root.empty()) {
    why = "the resource root '" + root_dir + "' does not exist";
    return Fetch::refused;
  }
  const std::string full = base + "/" + path;
  const std::string file = canonical(full);
  if (file.empty()) {
    why = "cannot read " + full + " (" + std::strerror(errno) + ")";
    return Fetch::missing;
  }
  if (!is_within(file, root)) {
    why = "it leads outside the resource root '" + root_dir + "'";
    return Fetch::refused;
  }
  // 3. A regular file, large enough, read without blocking on a FIFO or a device.
  struct stat st;
  if (::stat(file.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
    why = "it is not a regular file";
    return Fetch::refused;
  }
  const int fd = ::open(file.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0 || ::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    if (fd >= 0) ::close(fd);
    why = "cannot read " + full + " (" + std::strerror(errno) + ")";
    return Fetch::missing;
  }
  const std::uint64_t size = std::uint64_t(st.st_size);
  if (byte_length > size) {
    ::close(fd);
    why = full + " has " + std::to_string(size) + " bytes, fewer than the byteLength of " + std::to_string(byte_length);
    return Fetch::missing;
  }
  out.assign(std::size_t(byte_length ? byte_length : size), 0);
  std::size_t got = 0;
  while (got < out.size()) {
    const ssize_t n = ::read(fd, out.data() + got, out.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += std::size_t(n);
  }
  ::close(fd);
  if (got != out.size()) {
    why = "cannot read " + full + " (it changed while being read)";
    return Fetch::missing;
  }
  return Fetch::ok;
}

}  // namespace

// The bytes of an external file: from ctx.resources, else from disk (then recorded in ctx.loaded).
Fetch fetch(const LoadContext& ctx, const std::string& path, std::vector<std::uint8_t>& out, std::string& why,
            std::uint64_t byte_length) {
  if (ctx.resources)
    for (const Resource& r : *ctx.resources)
      if (r.uri == path) {
        out = r.bytes;
        return Fetch::ok;
      }
  if (ctx.loaded)
    for (const Resource& r : *ctx.loaded)
      if (r.uri == path) {
        out = r.bytes;
        return Fetch::ok;
      }
  if (!ctx.loaded) {
    why = "not among the document's resources";
    return Fetch::missing;
  }
  const Fetch f = read_from_disk(ctx, path, byte_length, out, why);
  if (f == Fetch::ok) ctx.loaded->push_back(Resource{path, out});
  return f;
}

std::size_t component_size(int t) {
  switch (t) {
    case kByte:
    case kUnsignedByte: return 1;
    case kShort:
    case kUnsignedShort: return 2;
    case kUnsignedInt:
    case kFloat: return 4;
    default: return 0;
  }
}

std::string percent_decode(const std::string& uri) {
  std::string out;
  out.reserve(uri.size());
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size()) {
      const int hi = hex_value(uri[i + 1]), lo = hex_value(uri[i + 2]);
      if (hi >= 0 && lo >= 0) {
        out.push_back(static_cast<char>(hi * 16 + lo));
        i += 2;
        continue;
      }
    }
    out.push_back(uri[i]);
  }
  return out;
}

std::string percent_encode(const std::string& path) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : path) {
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~' || c == '/') {
      out.push_back(static_cast<char>(c));
    } else {
      out.push_back('%');
      out.push_back(hex[c >> 4]);
      out.push_back(hex[c & 15]);
    }
  }
  return out;
}

bool is_data_uri(const std::string& uri) {
  if (uri.size() < 5) return false;
  for (int i = 0; i < 5; ++i)
    if (std::tolower(static_cast<unsigned char>(uri[std::size_t(i)])) != "data:"[i]) return false;
  return true;
}

bool decode_data_uri(const std::string& uri, std::vector<std::uint8_t>& out, std::string* prefix) {
  std::size_t comma = uri.find(',');
  if (!is_data_uri(uri) || comma == std::string::npos) return false;
  std::string head = uri.substr(0, comma);
  if (head.size() < 7 || head.compare(head.size() - 7, 7, ";base64") != 0) return false;
  if (prefix) *prefix = uri.substr(0, comma + 1);
  out.clear();
  out.reserve((uri.size() - comma) / 4 * 3 + 3);
  std::uint32_t acc = 0;
  int bits = 0;
  std::size_t i = comma + 1;
  for (; i < uri.size() && uri[i] != '='; ++i) {
    int v = base64_value(uri[i]);
    if (v < 0) return false;
    acc = (acc << 6) | std::uint32_t(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<std::uint8_t>(acc >> bits));
    }
  }
  for (; i < uri.size(); ++i)
    if (uri[i] != '=') return false;
  return true;
}

std::string base64_encode(const std::uint8_t* data, std::size_t size) {
  static const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 3 <= size; i += 3) {
    std::uint32_t v = std::uint32_t(data[i]) << 16 | std::uint32_t(data[i + 1]) << 8 | data[i + 2];
    for (int k = 3; k >= 0; --k) out.push_back(alphabet[(v >> (6 * k)) & 63]);
  }
  if (i < size) {
    std::uint32_t v = std::uint32_t(data[i]) << 16 | (i + 1 < size ? std::uint32_t(data[i + 1]) << 8 : 0);
    out.push_back(alphabet[(v >> 18) & 63]);
    out.push_back(alphabet[(v >> 12) & 63]);
    out.push_back(i + 1 < size ? alphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

// The parts of the file: the JSON text, and for a GLB its binary chunk (glTF 2.0 §4.4).
struct Chunks {
  bool glb = false;
  std::size_t json_begin = 0, json_end = 0;
  bool has_bin = false;
  std::size_t bin_begin = 0, bin_size = 0;
};

Chunks split_container(const std::vector<std::uint8_t>& bytes, const std::string& name, const LoadContext& ctx) {
  Chunks c;
  c.json_end = bytes.size();
  if (bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0) {
    c.glb = true;
    if (bytes.size() < 12) throw InputError(name, at_byte(bytes.size()), "truncated GLB header (12 bytes needed)");
    const std::uint32_t version = load_u32(&bytes[4]), length = load_u32(&bytes[8]);
    if (version != 2)
      throw InputError(name, at_byte(4), "GLB version " + std::to_string(version) + " is not supported (only 2)");
    if (length > bytes.size())
      throw InputError(name, at_byte(8),
                       "the GLB header gives a length of " + std::to_string(length) + " bytes but the file has only " +
                           std::to_string(bytes.size()) + " (truncated?)");
    if (length < bytes.size() && ctx.warnings)
      ctx.warnings->push_back(name + ": " + std::to_string(bytes.size() - length) +
                              " bytes after the GLB length are ignored");
    std::size_t pos = 12, chunk = 0;
    while (pos < length) {
      if (length - pos < 8) throw InputError(name, at_byte(pos), "truncated GLB chunk header");
      const std::size_t clen = load_u32(&bytes[pos]);
      const std::uint32_t ctype = load_u32(&bytes[pos + 4]);
      if (clen > length - pos - 8)
        throw InputError(name, at_byte(pos),
                         "GLB chunk " + std::to_string(chunk) + " of " + std::to_string(clen) +
                             " bytes runs past the end of the data (" + std::to_string(length) + " bytes)");
      if (chunk == 0) {
        if (ctype != kChunkJson) throw InputError(name, at_byte(pos + 4), "the first GLB chunk is not JSON");
        c.json_begin = pos + 8;
        c.json_end = pos + 8 + clen;
      } else if (chunk == 1 && ctype == kChunkBin) {
        c.has_bin = true;
        c.bin_begin = pos + 8;
        c.bin_size = clen;
      }  // other chunk types are ignored (glTF 2.0 §4.4.3.3)
      pos += 8 + clen;
      ++chunk;
    }
    if (chunk == 0) throw InputError(name, at_byte(12), "the GLB file has no JSON chunk");
    // GLB pads the JSON chunk with spaces; some writers pad with NULs.
    while (c.json_end > c.json_begin && (bytes[c.json_end - 1] == 0 || bytes[c.json_end - 1] == ' ')) --c.json_end;
  }
  return c;
}

Asset load_asset(const std::vector<std::uint8_t>& bytes, const std::string& name, const LoadContext& ctx) {
  Asset a;
  a.name = name;
  const Chunks chunks = split_container(bytes, name, ctx);
  a.glb = chunks.glb;
  const std::size_t json_begin = chunks.json_begin, json_end = chunks.json_end;
  const bool has_bin = chunks.has_bin;
  const std::size_t bin_begin = chunks.bin_begin, bin_size = chunks.bin_size;
  check_nesting(bytes, json_begin, json_end, name);
  try {
    a.json = Json::parse(bytes.begin() + std::ptrdiff_t(json_begin), bytes.begin() + std::ptrdiff_t(json_end));
  } catch (const Json::parse_error& e) {
    std::size_t off = json_begin + (e.byte > 0 ? std::size_t(e.byte) - 1 : 0);
    throw InputError(name, at_byte(std::min(off, bytes.size())), "invalid JSON: " + parse_error_text(e.what()));
  } catch (const Json::exception& e) {  // out_of_range: a number beyond the range of a double (1e400)
    throw InputError(name, at_byte(number_place(bytes, json_begin, json_end, e.what())),
                     "invalid JSON: " + parse_error_text(e.what()));
  }
  // Indentation: the white space that starts the first indented line.
  for (std::size_t i = json_begin; i < json_end; ++i)
    if (bytes[i] == '\n') {
      std::size_t k = i + 1;
      while (k < json_end && (bytes[k] == ' ' || bytes[k] == '\t')) ++k;
      a.indent = int(std::min<std::size_t>(k - i - 1, 16));
      if (a.indent > 0) a.indent_char = char(bytes[i + 1]);
      break;
    }
  if (!a.json.is_object()) throw InputError(name, "", "the glTF JSON is not an object");
  const Json* asset = member(a.json, "asset");
  if (!asset || !asset->is_object()) throw InputError(name, "asset", "\"asset\" is missing (not a glTF 2.0 file?)");
  const std::string version = string_member(*asset, "version", name, "asset");
  if (version.empty() || version[0] != '2' || (version.size() > 1 && version[1] != '.'))
    throw InputError(name, "asset", "glTF version '" + version + "' is not supported (only 2.x)");

  const Json& buffers = array_member(a.json, "buffers", name);
  for (std::size_t i = 0; i < buffers.size(); ++i) {
    const std::string place = place_of("buffer", i);
    const Json& b = object_at(buffers, i, name, place);
    const std::uint64_t length = required_uint(b, "byteLength", name, place);
    Buffer buf;
    if (is_meshopt_fallback(b)) {
      buf.kind = BufferKind::fallback;  // rebuilt by decode_meshopt; a uri, if any, is not read
      buf.uri = member(b, "uri") ? string_member(b, "uri", name, place) : std::string();
      a.buffers.push_back(std::move(buf));
      continue;
    }
    if (member(b, "uri")) {
      buf.uri = string_member(b, "uri", name, place);
      if (is_data_uri(buf.uri)) {
        buf.kind = BufferKind::data_uri;
        if (!decode_data_uri(buf.uri, buf.bytes, &buf.data_prefix))
          throw InputError(name, place, "the data URI is not valid base64 data");
      } else {
        buf.kind = BufferKind::external;
        buf.path = percent_decode(buf.uri);
        if (buf.path.empty() || has_scheme(buf.path))
          throw InputError(name, place,
                           "URI '" + buf.uri + "' is not a relative file reference (remote URIs are not supported)");
        std::string why;
        const Fetch f = fetch(ctx, buf.path, buf.bytes, why, length);
        if (f == Fetch::refused) throw InputError(name, place, "URI '" + buf.uri + "' is refused: " + why);
        if (f != Fetch::ok) throw InputError(name, place, "buffer file '" + buf.uri + "' is missing: " + why);
      }
    } else if (a.glb && i == 0 && has_bin) {
      buf.kind = BufferKind::glb_bin;
      buf.bytes.assign(bytes.begin() + std::ptrdiff_t(bin_begin), bytes.begin() + std::ptrdiff_t(bin_begin + bin_size));
    } else {
      throw InputError(name, place,
                       a.glb ? "has no uri and is not the GLB binary chunk (the file has none)" : "has no uri");
    }
    if (buf.bytes.size() < length)
      throw InputError(name, place,
                       "byteLength is " + std::to_string(length) + " but only " + std::to_string(buf.bytes.size()) +
                           " bytes are present");
    buf.bytes.resize(std::size_t(length));
    a.buffers.push_back(std::move(buf));
  }

  decode_meshopt(a);

  if (ctx.load_images) {
    const Json& images = array_member(a.json, "images", name);
    for (std::size_t i = 0; i < images.size(); ++i) {
      const std::string place = place_of("image", i);
      const Json& img = object_at(images, i, name, place);
      std::string uri = string_member(img, "uri", name, place);
      if (uri.empty() || is_data_uri(uri)) continue;
      std::string path = percent_decode(uri), why;
      std::vector<std::uint8_t> data;
      if (has_scheme(path)) {
        if (ctx.warnings) ctx.warnings->push_back(name + ":" + place + ": remote image '" + uri + "' is not loaded");
        continue;
      }
      const Fetch f = fetch(ctx, path, data, why);
      if (f == Fetch::refused) throw InputError(name, place, "URI '" + uri + "' is refused: " + why);
      if (f != Fetch::ok && ctx.warnings)
        ctx.warnings->push_back(name + ":" + place + ": image file '" + uri + "' is missing (" + why +
                                "); it is carried by reference only");
    }
  }
  return a;
}

namespace {

// A view [offset, offset+length) of a buffer, bounds checked.
struct View {
  int buffer;
  std::size_t offset, length, stride;
};

View view_of(const Asset& a, const Json& views, std::size_t v) {
  const std::string& file = a.name;
  const std::string vplace = place_of("bufferView", v);
  const Json& bv = object_at(views, v, file, vplace);
  View out;
  out.buffer = int(required_index(bv, "buffer", a.buffers.size(), "buffer", file, vplace));
  const std::uint64_t off = uint_member(bv, "byteOffset", 0, file, vplace);
  const std::uint64_t len = required_uint(bv, "byteLength", file, vplace);
  const std::size_t blen = a.buffers[std::size_t(out.buffer)].bytes.size();
  if (off > blen || len > blen - off)
    throw InputError(file, vplace,
                     "bytes " + std::to_string(off) + ".." + std::to_string(off + len) + " are outside buffer " +
                         std::to_string(out.buffer) + " (" + std::to_string(blen) + " bytes)");
  out.offset = std::size_t(off);
  out.length = std::size_t(len);
  out.stride = std::size_t(std::min<std::uint64_t>(uint_member(bv, "byteStride", 0, file, vplace), 1u << 20));
  return out;
}

// Whether n elements of `size` bytes, `stride` apart, from `offset` fit in `length` bytes.
bool fits(std::uint64_t offset, std::uint64_t n, std::uint64_t size, std::uint64_t stride, std::uint64_t length) {
  if (offset > length) return false;
  if (n == 0) return true;
  std::uint64_t room = length - offset;
  if (room < size) return false;
  return stride == 0 || (n - 1) <= (room - size) / stride;
}

// The "sparse" member of accessor `place` (count elements of esize bytes), bounds checked into info.
void resolve_sparse(const Asset& a, const Json& views, const Json* sp, std::uint64_t count, std::size_t esize,
                    const std::string& place, AccessorInfo& info) {
  const std::string& file = a.name;
  if (!sp->is_object()) throw InputError(file, place, "\"sparse\" is not an object");
  const std::uint64_t scount = required_uint(*sp, "count", file, place);
  if (scount == 0 || scount > count)
    throw InputError(file, place, "sparse count " + std::to_string(scount) + " is not in 1.." + std::to_string(count));
  const Json* ij = member(*sp, "indices");
  const Json* vj = member(*sp, "values");
  if (!ij || !ij->is_object() || !vj || !vj->is_object())
    throw InputError(file, place, "sparse accessor without \"indices\" or \"values\"");
  info.sparse_count = std::size_t(scount);
  info.sparse_index_type = int(std::min<std::uint64_t>(required_uint(*ij, "componentType", file, place), 1u << 20));
  if (info.sparse_index_type != kUnsignedByte && info.sparse_index_type != kUnsignedShort &&
      info.sparse_index_type != kUnsignedInt)
    throw InputError(
        file, place,
        "sparse indices componentType " + std::to_string(info.sparse_index_type) + " is not an unsigned integer type");
  View iv = view_of(a, views, required_index(*ij, "bufferView", views.size(), "bufferView", file, place));
  const std::uint64_t ioff = uint_member(*ij, "byteOffset", 0, file, place);
  const std::size_t isize = component_size(info.sparse_index_type);
  if (!fits(ioff, scount, isize, isize, iv.length))
    throw InputError(file, place, "sparse indices do not fit in their bufferView");
  info.sparse_index_buffer = iv.buffer;
  info.sparse_index_offset = iv.offset + std::size_t(ioff);
  View vv = view_of(a, views, required_index(*vj, "bufferView", views.size(), "bufferView", file, place));
  const std::uint64_t voff = uint_member(*vj, "byteOffset", 0, file, place);
  if (!fits(voff, scount, esize, esize, vv.length))
    throw InputError(file, place, "sparse values do not fit in their bufferView");
  info.sparse_value_buffer = vv.buffer;
  info.sparse_value_offset = vv.offset + std::size_t(voff);
}

}  // namespace

AccessorInfo resolve_accessor(const Asset& a, std::size_t index) {
  const std::string& file = a.name;
  const std::string place = place_of("accessor", index);
  const Json& accessors = array_member(a.json, "accessors", file);
  if (index >= accessors.size()) throw InputError(file, place, "does not exist");
  const Json& acc = object_at(accessors, index, file, place);
  AccessorInfo info;
  info.index = index;
  const std::uint64_t ctype = required_uint(acc, "componentType", file, place);
  info.component_type = int(std::min<std::uint64_t>(ctype, 1u << 20));
  const std::size_t csize = component_size(info.component_type);
  if (csize == 0) throw InputError(file, place, "componentType " + std::to_string(ctype) + " is not valid");
  const std::string type = string_member(acc, "type", file, place);
  static const std::pair<const char*, int> types[] = {{"SCALAR", 1}, {"VEC2", 2}, {"VEC3", 3}, {"VEC4", 4},
                                                      {"MAT2", 4},   {"MAT3", 9}, {"MAT4", 16}};
  for (const auto& t : types)
    if (type == t.first) info.components = t.second;
  if (info.components == 0) throw InputError(file, place, "type '" + type + "' is not valid");
  const std::uint64_t count = required_uint(acc, "count", file, place);
  if (count == 0) throw InputError(file, place, "count is 0");
  if (count > 0xFFFFFFFFull) throw InputError(file, place, "count " + std::to_string(count) + " is too large");
  info.count = std::size_t(count);
  if (const Json* n = member(acc, "normalized")) {
    if (!n->is_boolean()) throw InputError(file, place, "\"normalized\" is not a boolean");
    info.normalized = n->get<bool>();
  }
  const std::size_t esize = info.element_size();
  const std::uint64_t acc_offset = uint_member(acc, "byteOffset", 0, file, place);

  const Json& views = array_member(a.json, "bufferViews", file);

  if (const Json* bvj = member(acc, "bufferView")) {
    (void)bvj;
    const std::size_t v = required_index(acc, "bufferView", views.size(), "bufferView", file, place);
    View view = view_of(a, views, v);
    info.buffer = view.buffer;
    info.stride = view.stride ? view.stride : esize;
    if (info.stride < esize)
      throw InputError(file, place_of("bufferView", v),
                       "byteStride " + std::to_string(info.stride) + " is smaller than the " + std::to_string(esize) +
                           "-byte elements of accessor " + std::to_string(index));
    if (!fits(acc_offset, count, esize, info.stride, view.length))
      throw InputError(file, place,
                       std::to_string(count) + " elements of " + std::to_string(esize) + " bytes (stride " +
                           std::to_string(info.stride) + ") from byteOffset " + std::to_string(acc_offset) +
                           " do not fit in bufferView " + std::to_string(v) + " (" + std::to_string(view.length) +
                           " bytes)");
    info.offset = view.offset + std::size_t(acc_offset);
  } else {
    // Zeros (plus sparse values): bound the allocation by the data present.
    std::uint64_t present = 1u << 20;
    for (const Buffer& b : a.buffers) present += 16 * std::uint64_t(b.bytes.size());
    if (count * esize > present)
      throw InputError(file, place,
                       "count " + std::to_string(count) + " is implausibly large for an accessor without bufferView");
  }

  if (const Json* sp = member(acc, "sparse")) resolve_sparse(a, views, sp, count, esize, place, info);
  return info;
}

double load_component(const std::uint8_t* p, int t) {
  switch (t) {
    case kByte: {
      std::int8_t v;
      std::memcpy(&v, p, 1);
      return v;
    }
    case kUnsignedByte: return p[0];
    case kShort: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case kUnsignedShort: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case kUnsignedInt: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case kFloat: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    default: return 0.0;
  }
}

double normalize_component(double raw, int t) {
  switch (t) {
    case kByte: return std::max(raw / 127.0, -1.0);
    case kUnsignedByte: return raw / 255.0;
    case kShort: return std::max(raw / 32767.0, -1.0);
    case kUnsignedShort: return raw / 65535.0;
    case kUnsignedInt: return raw / 4294967295.0;
    default: return raw;
  }
}

std::vector<std::uint32_t> sparse_indices(const Asset& a, const AccessorInfo& info) {
  std::vector<std::uint32_t> idx(info.sparse_count);
  if (info.sparse_count == 0) return idx;
  const std::uint8_t* p = a.buffers[std::size_t(info.sparse_index_buffer)].bytes.data() + info.sparse_index_offset;
  const std::size_t isize = component_size(info.sparse_index_type);
  for (std::size_t j = 0; j < info.sparse_count; ++j) {
    double v = load_component(p + j * isize, info.sparse_index_type);
    if (v >= double(info.count))
      throw InputError(a.name, place_of("accessor", info.index),
                       "sparse index " + std::to_string(std::uint64_t(v)) + " (entry " + std::to_string(j) +
                           ") is out of range (count " + std::to_string(info.count) + ")");
    idx[j] = static_cast<std::uint32_t>(v);
  }
  return idx;
}

std::vector<double> read_accessor(const Asset& a, const AccessorInfo& info) {
  const std::size_t nc = std::size_t(info.components), cs = component_size(info.component_type);
  std::vector<double> out(info.count * nc, 0.0);
  if (info.has_view()) {
    const std::uint8_t* base = a.buffers[std::size_t(info.buffer)].bytes.data() + info.offset;
    if (info.component_type == kFloat) {
      for (std::size_t e = 0; e < info.count; ++e)
        for (std::size_t k = 0; k < nc; ++k) {
          float f;
          std::memcpy(&f, base + e * info.stride + 4 * k, 4);
          out[e * nc + k] = f;
        }
    } else {
      for (std::size_t e = 0; e < info.count; ++e)
        for (std::size_t k = 0; k < nc; ++k)
          out[e * nc + k] = load_component(base + e * info.stride + k * cs, info.component_type);
    }
  }
  if (info.sparse_count) {
    std::vector<std::uint32_t> idx = sparse_indices(a, info);
    const std::uint8_t* vals = a.buffers[std::size_t(info.sparse_value_buffer)].bytes.data() + info.sparse_value_offset;
    const std::size_t es = info.element_size();
    for (std::size_t j = 0; j < idx.size(); ++j)
      for (std::size_t k = 0; k < nc; ++k)
        out[std::size_t(idx[j]) * nc + k] = load_component(vals + j * es + k * cs, info.component_type);
  }
  return out;
}

}  // namespace wm::io::gltf
