#include "io/text.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

#include "wm/error.hpp"

namespace wm::io {

void append_double(std::string& out, double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void append_double(std::vector<std::uint8_t>& out, double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.insert(out.end(), buf, r.ptr);
}

bool parse_double(std::string_view t, double& value) {
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  auto r = std::from_chars(t.data(), t.data() + t.size(), value);
  if (r.ec == std::errc::result_out_of_range) {
    // from_chars leaves value unchanged on overflow; report it as infinite so that the reader's
    // finiteness check names it, and underflow as zero.
    bool neg = !t.empty() && t.front() == '-';
    bool tiny = t.find_first_of("eE") != std::string_view::npos && t.find("e-") != std::string_view::npos;
    value = tiny ? (neg ? -0.0 : 0.0)
                 : (neg ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity());
    return r.ptr == t.data() + t.size();
  }
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

bool parse_int64(std::string_view t, long long& value) {
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  auto r = std::from_chars(t.data(), t.data() + t.size(), value);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

// ---- layouts, patching, polygons ------------------------------------------------------------

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

std::string at_item(const char* what, std::size_t index) { return std::string(what) + " " + std::to_string(index); }

void require_finite(const std::vector<double>& positions, const std::string& file) {
  for (std::size_t i = 0; i < positions.size(); ++i)
    if (!std::isfinite(positions[i]))
      throw OutputError(file, at_item("vertex", i / 3),
                        std::string("new coordinate ") + "xyz"[i % 3] + " is not finite");
}

bool has_repeated_index(const std::uint32_t* idx, std::size_t n, std::vector<std::uint32_t>& scratch) {
  if (n <= 16) {
    for (std::size_t i = 1; i < n; ++i)
      for (std::size_t j = 0; j < i; ++j)
        if (idx[i] == idx[j]) return true;
    return false;
  }
  scratch.assign(idx, idx + n);
  std::sort(scratch.begin(), scratch.end());
  return std::adjacent_find(scratch.begin(), scratch.end()) != scratch.end();
}

Output patch_text(const Document& doc, const std::vector<double>& positions, const TextLayout& layout) {
  const std::size_t ns = layout.offset.size() / 3;
  if (doc.welded_of_source.size() != ns) throw Error(doc.name, "", "internal: text layout does not match the document");
  require_finite(positions, doc.name);
  const std::uint8_t* src = doc.bytes.data();
  Output out;
  std::vector<std::uint8_t>& o = out.bytes;
  o.reserve(doc.bytes.size() + doc.bytes.size() / 8 + 64);
  std::size_t cursor = 0;
  char buf[32];
  for (std::size_t s = 0; s < ns; ++s) {
    const std::size_t v = doc.welded_of_source[s];
    // The three tokens in file order (PLY may declare the coordinates in any order).
    int order[3] = {0, 1, 2};
    const std::uint64_t* off = &layout.offset[3 * s];
    if (off[order[0]] > off[order[1]]) std::swap(order[0], order[1]);
    if (off[order[1]] > off[order[2]]) std::swap(order[1], order[2]);
    if (off[order[0]] > off[order[1]]) std::swap(order[0], order[1]);
    for (int k : order) {
      const double nv = positions[3 * v + k];
      if (same_bits(nv, doc.mesh.positions[3 * v + k])) continue;  // unchanged: keep the token
      const std::size_t start = off[k], len = layout.length[3 * s + k];
      o.insert(o.end(), src + cursor, src + start);
      if (layout.integer[k]) {
        const double r = std::round(nv);
        if (!(r >= layout.lo[k] && r <= layout.hi[k]))
          throw OutputError(
              doc.name, at_item("vertex", s),
              std::string("new coordinate ") + "xyz"[k] + " is outside the range of the file's integer type");
        auto res = std::to_chars(buf, buf + sizeof buf, static_cast<long long>(r));
        o.insert(o.end(), buf, res.ptr);
      } else {
        append_double(o, nv);
      }
      cursor = start + len;
    }
  }
  o.insert(o.end(), src + cursor, src + doc.bytes.size());
  return out;
}

}  // namespace wm::io
