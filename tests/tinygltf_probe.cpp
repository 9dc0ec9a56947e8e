// tests/tinygltf_probe.hpp: tinygltf's loader with file callbacks confined to the asset's folder.
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#include "tinygltf_probe.hpp"

#include <cstring>
#include <filesystem>

#include <tiny_gltf.h>

#include "test_support.hpp"

namespace wmtest {
namespace {

struct Folder {
  std::string dir;  // the asset's folder: the only place files are read from
};

std::string canonical(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::canonical(path, ec);
  return ec ? std::string() : p.string();
}
// Symbolic links and ".." resolved: the file must lie in the asset's folder (or below).
bool inside(const std::string& path, const Folder& f) {
  const std::string file = canonical(path), dir = canonical(f.dir);
  return !file.empty() && !dir.empty() && file.compare(0, dir.size() + 1, dir + "/") == 0;
}
bool exists(const std::string& path, void* user) {
  return inside(path, *static_cast<Folder*>(user)) && file_exists(path);
}
std::string expand(const std::string& path, void*) { return path; }
bool read_whole(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  if (!exists(path, user)) {
    *err = "refused";
    return false;
  }
  *out = read_bytes(path);
  return true;
}
bool no_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  *err = "no writing";
  return false;
}
// Images are kept as their bytes, never decoded.
bool keep_image(tinygltf::Image* image, const int, std::string*, std::string*, int, int, const unsigned char* bytes,
                int size, void*) {
  image->image.assign(bytes, bytes + size);
  return true;
}

}  // namespace

TinygltfResult tinygltf_load(const std::string& path) {
  const std::vector<std::uint8_t> bytes = read_bytes(path);
  const std::size_t slash = path.find_last_of('/');
  Folder folder{slash == std::string::npos ? std::string(".") : path.substr(0, slash)};
  tinygltf::TinyGLTF loader;
  loader.SetFsCallbacks({exists, expand, read_whole, no_write, &folder});
  loader.SetImageLoader(keep_image, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  const bool glb = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
  TinygltfResult r;
  r.ok = glb ? loader.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(), unsigned(bytes.size()), folder.dir)
             : loader.LoadASCIIFromString(&model, &err, &warn, reinterpret_cast<const char*>(bytes.data()),
                                          unsigned(bytes.size()), folder.dir);
  r.error = err;
  r.buffers = model.buffers.size();
  r.accessors = model.accessors.size();
  return r;
}

}  // namespace wmtest
