// Shared by the fuzz targets: what counts as a finding.
//
// A reader may refuse any input, but only with wm::InputError (the typed "bad input" of exit 3);
// a writer may refuse data it cannot store only with wm::OutputError. Any other exception (an
// internal wm::Error, std::bad_alloc, std::out_of_range, a third-party exception) is a finding:
// the harness aborts, and libFuzzer saves the input. Sanitizer reports (ASan, UBSan, LeakSanitizer)
// and timeouts are findings too.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/rewrite.hpp"
#include "wm/threads.hpp"

namespace wmfuzz {

// Inputs larger than this are skipped: the targets look for logic errors, not for the time a
// legitimately large mesh takes (resource bounds have their own tests).
inline constexpr std::size_t kMaxInput = 1 << 20;

[[noreturn]] inline void finding(const char* what, const std::string& detail) {
  std::fprintf(stderr, "wm fuzz finding: %s: %s\n", what, detail.c_str());
  std::abort();
}

// Runs f; InputError and OutputError are expected refusals, anything else is a finding.
template <class F>
void guarded(F&& f) {
  try {
    f();
  } catch (const wm::InputError&) {
  } catch (const wm::OutputError&) {
  } catch (const wm::Error& e) {
    finding("wm::Error that is neither InputError nor OutputError", e.what());
  } catch (const std::exception& e) {
    finding("foreign exception", e.what());
  } catch (...) {
    finding("unknown exception", "");
  }
}

// libwm on one thread: the fuzzer runs one input at a time and results do not depend on it.
inline void one_thread() { static wm::ThreadLimit limit(1); }

inline std::vector<std::uint8_t> bytes_of(const std::uint8_t* data, std::size_t size) {
  return std::vector<std::uint8_t>(data, data + size);
}

}  // namespace wmfuzz

namespace wmfuzz {

// For glTF: a folder with nothing in it, so that external URIs resolve to nothing readable.
inline wm::ReadOptions read_options() {
  wm::ReadOptions o;
  o.base_dir = "/nonexistent-wm-fuzz";
  return o;
}

// The output, with its sidecar files (a .gltf's buffers), reads back as the same format with the
// same face count.
inline void check_reads_back(const wm::Output& out, const wm::Document& doc, const char* what) {
  wm::Document back;
  try {
    back = wm::read_document(out.bytes, doc.name, read_options(), out.sidecars);
  } catch (const wm::InputError& e) {
    finding(what, std::string("output does not read back: ") + e.what());
  }
  if (back.format != doc.format) finding(what, "output changed format");
  if (back.mesh.num_faces() != doc.mesh.num_faces()) finding(what, "output changed the face count");
}

// Reads `bytes` and checks the two properties of a reader target (read.cpp) on what it accepts.
inline void check_document(const std::vector<std::uint8_t>& bytes, wm::Format format) {
  const wm::Document doc = wm::read_document(bytes, std::string("fuzz.") + wm::format_name(format), read_options());
  // A document without faces (a file of comments, a truncated OBJ) is read, but every tool refuses
  // it and its rewrite is rightly empty: nothing to check.
  if (doc.mesh.num_faces() == 0) return;
  // 1. Positions moved (doubled: exact in float and double, so distinct corners stay distinct
  // in STL and glTF, which weld equal positions): only the coordinate tokens change.
  std::vector<double> moved = doc.mesh.positions;
  for (double& x : moved) x *= 2;
  guarded([&] { check_reads_back(wm::write_document(doc, moved, {}), doc, "write_document"); });
  // 2. The identity topology rewrite.
  guarded([&] { check_reads_back(wm::rewrite_document(doc, wm::identity_rewrite(doc), {}), doc, "rewrite"); });
}

}  // namespace wmfuzz
