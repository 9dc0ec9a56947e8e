// tinygltf 2.7's loader (Debian libtinygltf-dev), called on a file as a reader built on it would
// call it: own file callbacks (files read from the asset's folder only), images kept undecoded.
// test_io_gltf uses it to keep the evidence of docs/gltf.md "tinygltf" current: the cases where
// that loader refuses a valid asset that io/gltf reads.
#pragma once

#include <string>

namespace wmtest {

struct TinygltfResult {
  bool ok = false;
  std::string error;  // tinygltf's err text (empty when ok)
  std::size_t buffers = 0, accessors = 0;
};

// Loads `path` (GLB by its magic, else glTF JSON) with TinyGLTF::LoadBinaryFromMemory or
// LoadASCIIFromString; external files are read only from the file's own folder.
TinygltfResult tinygltf_load(const std::string& path);

}  // namespace wmtest
