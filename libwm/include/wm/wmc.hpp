// wm/wmc.hpp — the .wmc stream that carries a mesh between the wm tools (docs/design.md §10).
//
// One binary, little-endian, versioned container, written and read front to back without
// seeking, so that tools chain through pipes. Byte layout: docs/wmc-format.md.
//
//   magic "\x89WMC\r\n\x1a\n" · u32 version · u32 flags(0) · sections… · END section
//   section = 4-byte tag · u64 payload length · payload · 16-byte BLAKE2b of (tag, length, payload)
//
// Sections of version 2: SRC (the source document: format, name, bytes, and every external
// resource, so that a stream is self-contained), MESH (the welded positions as the stream's
// stage left them, stored only when the reader cannot recompute them bit for bit from the
// source, its pose and the coefficients; faces and the map to source vertices are the re-parsed
// source's), POSE (per component frame, present after
// wm-normalize), HIER and COEF (hierarchy and wavelet coefficients, after wm-analyze), MARK
// (marking parameters, after wm-embed). The key is never stored. Version-1 streams (wm 0.1.0:
// MESH with faces and map, every coefficient stored) are read as well; the writer writes version 2.
//
// A stream with a wrong magic, a newer version, a bad checksum, an unknown section or a
// truncation is refused with InputError naming the place ("byte N", "section MESH").
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "wm/stream.hpp"

namespace wm {

inline constexpr std::uint32_t kWmcVersion = 2;  // version 1 streams (wm 0.1.0) are still read

// Stream and MarkRecord: wm/stream.hpp (the method works on a Stream without this container).

// Serializes the stream. Deterministic: the same stream gives the same bytes.
std::vector<std::uint8_t> write_wmc(const Stream& stream);

// Parses a stream; `name` is used in messages. Throws InputError.
Stream read_wmc(const std::vector<std::uint8_t>& bytes, const std::string& name);

}  // namespace wm
