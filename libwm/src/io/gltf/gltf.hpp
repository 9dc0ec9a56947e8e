// Private: glTF 2.0 internals shared by io/gltf/gltf.cpp, io/gltf/draco.cpp and the tests.
//
// The document is kept as its JSON text (nlohmann::ordered_json, so that member order and unknown
// members survive) plus the bytes of every buffer; writing patches the position bytes of the
// buffers and nothing else (docs/design.md §11; docs/gltf.md). Nothing here includes Draco headers:
// the Draco side exchanges plain arrays with the rest (DracoData).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "wm/document.hpp"

namespace wm::io::gltf {

using Json = nlohmann::ordered_json;

// glTF componentType codes.
enum : int {
  kByte = 5120,
  kUnsignedByte = 5121,
  kShort = 5122,
  kUnsignedShort = 5123,
  kUnsignedInt = 5125,
  kFloat = 5126,
};
std::size_t component_size(int component_type);  // 0 for an unknown code

// fallback: a buffer marked `"extensions": {"EXT_meshopt_compression": {"fallback": true}}`, which
// the file need not carry (only meshopt-compressed bufferViews point into it): its bytes are
// rebuilt by decoding those views, and it is never written out.
enum class BufferKind { glb_bin, data_uri, external, fallback };

struct Buffer {
  BufferKind kind = BufferKind::external;
  std::string uri;                  // as written in the JSON (empty for the GLB binary chunk)
  std::string path;                 // external: the percent-decoded URI (the Resource key)
  std::string data_prefix;          // data URI: everything up to and including the comma
  std::vector<std::uint8_t> bytes;  // exactly byteLength bytes
};

// One bufferView compressed with EXT_meshopt_compression: its compressed bytes are
// [source_offset, source_offset + source_length) of buffer `source`; they decode to count ×
// stride bytes, which load_asset puts where the bufferView itself points (buffer `target`).
enum class MeshoptMode { attributes, triangles, indices };
enum class MeshoptFilter { none, octahedral, quaternion, exponential };
struct MeshoptView {
  std::size_t view = 0;
  std::size_t source = 0, source_offset = 0, source_length = 0;
  std::size_t target = 0, target_offset = 0;
  std::size_t count = 0, stride = 0;
  MeshoptMode mode = MeshoptMode::attributes;
  MeshoptFilter filter = MeshoptFilter::none;
  int filter_bits = 0;          // the filter's precision as found in the data (0: no filter)
  bool shared_exponent = true;  // EXPONENTIAL: one exponent per element (else per component)
  std::size_t size() const { return count * stride; }
};

struct Asset {
  std::string name;  // for messages
  bool glb = false;
  int indent = -1;  // the JSON text's indentation (-1: on one line)
  char indent_char = ' ';
  Json json;
  std::vector<Buffer> buffers;
  std::vector<MeshoptView> meshopt;  // in bufferView order; their data already decoded
};

// Where a .gltf's external files come from: `resources` first (a document restored from a
// .wmc stream), else base_dir on disk, in which case the file is appended to *loaded (if given).
// On disk a URI is read only if it resolves (symbolic links followed) to a regular file inside
// resource_root (empty: base_dir); absolute paths are refused.
struct LoadContext {
  std::string base_dir;
  std::string resource_root;
  const std::vector<Resource>* resources = nullptr;
  std::vector<Resource>* loaded = nullptr;  // null: a file not in `resources` is an error
  std::vector<std::string>* warnings = nullptr;
  bool load_images = false;  // also load external images into *loaded
};

// Parses the container (GLB chunks or JSON text) and the JSON, and loads every buffer (and,
// with ctx.load_images, every external image into *ctx.loaded; a missing image is a warning).
// Throws InputError naming `name` and the place ("byte N", "buffer 2", "asset").
Asset load_asset(const std::vector<std::uint8_t>& bytes, const std::string& name, const LoadContext& ctx);

// The bytes of an external file (percent-decoded path): from ctx.resources, else from disk
// (then recorded in ctx.loaded). `byte_length` > 0: the file must have at least that many bytes,
// and only those are read (the size is checked before reading). Returns ok, or missing or
// refused (a path that is absolute, leaves the resource root, or names no regular file) with
// the reason in `why`.
enum class Fetch { ok, missing, refused };
Fetch fetch(const LoadContext& ctx, const std::string& path, std::vector<std::uint8_t>& out, std::string& why,
            std::uint64_t byte_length = 0);

// GLB chunk types (glTF 2.0 §4.4.3).
inline constexpr std::uint32_t kChunkJson = 0x4E4F534A, kChunkBin = 0x004E4942;
void append_u32(std::vector<std::uint8_t>& out, std::uint32_t v);  // little endian

// ---- JSON access; each throws InputError(file, place, …) on a wrong type -------------------
std::string place_of(const char* what, std::size_t i);       // "accessor 3"
std::string prim_place(std::size_t mesh, std::size_t prim);  // "primitive 0 of mesh 1"
const Json* member(const Json& obj, const char* key);        // null if absent or not an object
const Json& array_member(const Json& root, const char* key, const std::string& file);  // [] if absent
const Json& object_at(const Json& arr, std::size_t i, const std::string& file, const std::string& place);
std::uint64_t uint_member(const Json& obj, const char* key, std::uint64_t def, const std::string& file,
                          const std::string& place);
std::uint64_t required_uint(const Json& obj, const char* key, const std::string& file, const std::string& place);
// A required index < limit into the array named `what` ("accessor", "bufferView", …).
std::size_t required_index(const Json& obj, const char* key, std::size_t limit, const char* what,
                           const std::string& file, const std::string& place);
std::string string_member(const Json& obj, const char* key, const std::string& file, const std::string& place);
// obj[key] = value, except that an absent member stays absent when value is its default.
void set_uint(Json& obj, const char* key, std::uint64_t value, std::uint64_t def);

// ---- URIs ------------------------------------------------------------------------------------
std::string percent_decode(const std::string& uri);
std::string percent_encode(const std::string& path);
bool is_data_uri(const std::string& uri);
bool has_scheme(const std::string& uri);                         // "http:", "file:" … (not a drive letter)
bool is_inside_path(const std::string& path);                    // relative, without ".." segments
const char* guess_mime(const std::vector<std::uint8_t>& bytes);  // by magic bytes; null if unknown
// Decodes a base64 data URI; returns false if it is not base64 or malformed.
bool decode_data_uri(const std::string& uri, std::vector<std::uint8_t>& out, std::string* prefix = nullptr);
std::string base64_encode(const std::uint8_t* data, std::size_t size);

// An accessor resolved against its bufferView and buffer, bounds checked.
struct AccessorInfo {
  std::size_t index = 0;
  std::size_t count = 0;
  int components = 0;  // 1 (SCALAR) … 16 (MAT4)
  int component_type = 0;
  bool normalized = false;
  int buffer = -1;         // base data; -1 = no bufferView (all zeros)
  std::size_t offset = 0;  // byte offset of element 0 in the buffer
  std::size_t stride = 0;  // bytes from one element to the next
  // Sparse substitution (sparse_count = 0: none).
  std::size_t sparse_count = 0;
  int sparse_index_buffer = -1, sparse_index_type = 0;
  std::size_t sparse_index_offset = 0;
  int sparse_value_buffer = -1;
  std::size_t sparse_value_offset = 0;  // tightly packed elements
  bool has_view() const { return buffer >= 0; }
  std::size_t element_size() const { return std::size_t(components) * component_size(component_type); }
};

// Throws InputError ("accessor N", "bufferView N") on a malformed accessor, one out of the
// bounds of its bufferView or buffer, or one whose data would exceed `max_implicit` elements
// without a bufferView (allocations stay bounded by the data present).
AccessorInfo resolve_accessor(const Asset& asset, std::size_t index);
// The element indices substituted by the sparse part, in sparse order; each is < count.
std::vector<std::uint32_t> sparse_indices(const Asset& asset, const AccessorInfo& info);
// Raw component values (no normalization applied), count × components, sparse substitution done.
std::vector<double> read_accessor(const Asset& asset, const AccessorInfo& info);
double load_component(const std::uint8_t* p, int component_type);
// Dequantizes a raw component value of a normalized integer accessor (glTF 2.0 §3.11).
double normalize_component(double raw, int component_type);

// ---- EXT_meshopt_compression (io/gltf/meshopt.cpp) -------------------------------------------

// Finds every bufferView with EXT_meshopt_compression, checks it (modes ATTRIBUTES, TRIANGLES,
// INDICES; filters NONE, OCTAHEDRAL, QUATERNION, EXPONENTIAL; strides and counts; the decoded size
// against what the compressed size can hold, before any allocation), sizes the fallback buffers,
// decodes each view with the meshoptimizer library into its target bytes and records it in
// a.meshopt. Throws InputError naming the bufferView.
void decode_meshopt(Asset& a);

// The compressed bytes of `view` for the decoded bytes `data` (view.size() bytes), encoded with
// the view's own mode, filter (and its precision) and stride. Throws OutputError.
std::vector<std::uint8_t> encode_meshopt(const MeshoptView& view, const std::uint8_t* data, const std::string& file);

// ---- Draco (io/gltf/draco.cpp) -------------------------------------------------------------

struct DracoAttribute {
  std::uint32_t unique_id = 0;
  int type = 0;       // draco::GeometryAttribute::Type
  int data_type = 0;  // draco::DataType
  int components = 0;
  std::vector<double> values;               // per point (num_points × components), raw; empty if not requested
  int quantization_bits = 0;                // 0 = stored losslessly
  bool octahedron = false;                  // normals: octahedral quantization
  double quantization_range = 0;            // quantization: the step is range / (2^bits - 1)
  bool normalized = false;                  // an integer attribute that stands for [0, 1] or [-1, 1]
  std::vector<double> quantization_origin;  // quantization: the grid's origin (one per component)
};

struct DracoData {
  std::size_t num_points = 0;
  std::vector<std::uint32_t> faces;  // 3 per face, point indices
  std::vector<DracoAttribute> attributes;
  int method = 0;  // 0 sequential, 1 edgebreaker
};

// Decodes a Draco mesh. values are filled for the attribute with unique id `values_of`
// (or for every attribute if values_of < 0). Throws InputError(file, place, …) on corrupt data.
DracoData decode_draco(const std::uint8_t* data, std::size_t size, int values_of, const std::string& file,
                       const std::string& place);

// Re-encodes the Draco mesh in `data` with the positions (attribute `position_id`) replaced by
// `values` (num_points × 3, in the attribute's own value space: floats, or integers for an integer
// attribute), keeping every other attribute, its unique id and its quantization, and the input's
// encoding method. `decoded` receives the positions as the new bytes decode them (num_points × 3,
// in the new point order). Throws OutputError if the result would not match the accessor counts.
std::vector<std::uint8_t> encode_draco(const std::uint8_t* data, std::size_t size, std::uint32_t position_id,
                                       const std::vector<double>& values, std::vector<double>& decoded,
                                       const std::string& file, const std::string& place);

// The draco::DataType of a glTF component type (DT_INVALID, 0, for an unknown one).
int draco_data_type(int component_type);

// Encodes a new Draco mesh (a topology rewrite): m's faces and every attribute of m (unique id,
// type, data type, components, values per point; float attributes quantized with their
// quantization_bits, 0 = lossless; Draco chooses the box) with m.method (sequential, or
// Edgebreaker; sequential if Edgebreaker changes the point count) at `encoding_speed` (0 best
// compression … 10 fastest, for encoding and decoding). POSITION keeps every distinct position
// distinct: on its input grid (quantization_origin and _range) while that does, else on that grid
// refined k times (bits + k, the range chosen so that the old grid points and the midpoints
// between them, and so on, are grid points: a midpoint subdivision needs k = its levels), else
// with more bits on Draco's own box; beyond 24 bits, OutputError.
// `decoded`
// receives the new bytes decoded (every attribute, in the decoder's point order). Throws
// OutputError for values outside their data type or counts the encoding cannot keep.
std::vector<std::uint8_t> encode_new_draco(const DracoData& m, int encoding_speed, DracoData& decoded,
                                           const std::string& file, const std::string& place);

}  // namespace wm::io::gltf
