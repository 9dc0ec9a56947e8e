// The .wmc container (docs/design.md §10, docs/wmc-format.md): exact round trip, determinism, a
// golden stream, and one test per class of corrupt stream.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

#include "test_support.hpp"
#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/normalize.hpp"
#include "wm/pipeline.hpp"
#include "wm/watermark.hpp"
#include "wm/wmc.hpp"

namespace {

const char* kTriangleObj = "# a triangle\nv 0 0 0\nv 1 0 0\nv 0 1 0.5\nf 1 2 3\n";

wm::Stream stream_of(const std::string& text, bool with_pose) {
  wm::Stream s;
  s.source = wm::read_document(std::vector<std::uint8_t>(text.begin(), text.end()), "tri.obj");
  s.positions = s.source.mesh.positions;
  if (with_pose) {
    s.pose = wm::compute_pose(s.source.mesh);
    s.positions = wm::apply_pose(*s.pose, s.positions);
  }
  return s;
}

std::uint64_t fnv1a(const std::vector<std::uint8_t>& b) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::uint8_t c : b) h = (h ^ c) * 1099511628211ull;
  return h;
}

std::string error_of(const std::vector<std::uint8_t>& bytes) {
  try {
    wm::read_wmc(bytes, "s.wmc");
  } catch (const wm::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("wmc: round trip keeps source, positions and pose exactly, bytes are deterministic") {
  wm::Mesh m = wmtest::subdivide_midpoint_simple(wmtest::icosahedron());
  std::string obj;
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    char line[128];
    std::snprintf(line, sizeof line, "v %.17g %.17g %.17g\n", m.positions[3 * v] * 3 + 1, m.positions[3 * v + 1],
                  m.positions[3 * v + 2] * 0.5);
    obj += line;
  }
  for (std::size_t f = 0; f < m.num_faces(); ++f)
    obj += "f " + std::to_string(m.faces[3 * f] + 1) + " " + std::to_string(m.faces[3 * f + 1] + 1) + " " +
           std::to_string(m.faces[3 * f + 2] + 1) + "\n";
  wm::Stream s = stream_of(obj, true);
  auto bytes = wm::write_wmc(s);
  wm::Stream r = wm::read_wmc(bytes, "s.wmc");
  CHECK(r.source.bytes == s.source.bytes);
  CHECK(r.source.format == wm::Format::obj);
  CHECK(r.positions == s.positions);
  REQUIRE(r.pose.has_value());
  CHECK(r.pose->component == s.pose->component);
  CHECK(r.pose->components[0].rotation == s.pose->components[0].rotation);
  CHECK(r.pose->components[0].scale == s.pose->components[0].scale);
  CHECK(wm::write_wmc(r) == bytes);
  // Undoing the pose gives back the file's own coordinates, bit for bit.
  CHECK(wm::positions_in_source_pose(r) == s.source.mesh.positions);
}

TEST_CASE("wmc: golden stream (format version 2 must never change silently)") {
  auto bytes = wm::write_wmc(stream_of(kTriangleObj, false));
  CHECK(bytes.size() == 190);
  CHECK(fnv1a(bytes) == 7438766419852298966ull);
}

TEST_CASE("wmc: a version-1 stream of wm 0.1.0 reads, written again as version 2 it is smaller and the same stream") {
  std::ifstream f(std::string(WM_SOURCE_DIR) + "/tests/golden/marked.wmc", std::ios::binary);
  const std::vector<std::uint8_t> v1((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  REQUIRE(v1.size() > 16);
  REQUIRE(v1[8] == 1);
  const wm::Stream a = wm::read_wmc(v1, "marked.wmc");
  REQUIRE(a.hierarchy.has_value());
  REQUIRE(a.mark.has_value());
  const std::vector<std::uint8_t> v2 = wm::write_wmc(a);
  CHECK(v2[8] == 2);
  CHECK(v2.size() < v1.size());
  const wm::Stream b = wm::read_wmc(v2, "marked.wmc");
  CHECK(b.source.bytes == a.source.bytes);
  CHECK(b.positions == a.positions);
  CHECK(b.wavelets.levels == a.wavelets.levels);
  CHECK(b.pose->component == a.pose->component);
  CHECK(b.mark->level == a.mark->level);
  CHECK(b.mark->gamma == a.mark->gamma);
  CHECK(wm::write_wmc(b) == v2);
}

TEST_CASE("wmc: version 2 stores positions only when they are not the (posed) source's, and always reads them back") {
  wm::Stream plain = stream_of(kTriangleObj, false), posed = stream_of(kTriangleObj, true);
  wm::Stream moved = posed;
  moved.positions[4] = std::nextafter(moved.positions[4], 10.0);  // one ulp: no longer recomputable
  const auto bp = wm::write_wmc(plain), bq = wm::write_wmc(posed), bm = wm::write_wmc(moved);
  CHECK(bq.size() < bm.size());  // the posed positions are recomputed, not stored
  CHECK(bm.size() - bq.size() >= 9 * sizeof(double));
  CHECK(wm::read_wmc(bp, "p.wmc").positions == plain.positions);
  CHECK(wm::read_wmc(bq, "q.wmc").positions == posed.positions);
  CHECK(wm::read_wmc(bm, "m.wmc").positions == moved.positions);
  CHECK(wm::write_wmc(wm::read_wmc(bm, "m.wmc")) == bm);
}

namespace {

// The stream through a .wmc file (write, read), as between two stages of the staged chain.
wm::Stream through_wmc(const wm::Stream& s) { return wm::read_wmc(wm::write_wmc(s), s.source.name); }

}  // namespace

TEST_CASE("wmc: the staged chain writes the same bytes as one-shot marking (one synthesis path)") {
  // data/blob.obj at the default MRMS budget (level 5): a re-synthesis of the staged stream from
  // level 0 rounded the coarser vertices differently (v ≠ mid + (v − mid)) and changed 65 of its
  // written coordinates by one ulp; every reader now synthesizes from the marked level.
  const std::string path = wmtest::source_dir() + "/data/blob.obj";
  const wm::MarkOptions options = [] {
    wm::MarkOptions o;
    o.mrms_percent = wm::kDefaultMrmsPercent;
    return o;
  }();
  wm::Stream one = wm::stream_of_document(wm::read_document_file(path));
  const wm::DocumentMark m = wm::mark_document(one, "chain", options);
  const std::vector<std::uint8_t> one_shot = wm::write_document(one.source, m.positions).bytes;

  // wm-normalize | wm-analyze | wm-embed | wm-synthesize, each stage reading the last one's .wmc.
  wm::Stream s = wm::stream_of_document(wm::read_document_file(path));
  wm::normalize_stream(s);
  s = through_wmc(s);
  wm::AnalyzeOptions ao;
  ao.relaxed_fallback = true;
  wm::analyze_stream(s, ao);
  s = through_wmc(s);
  const wm::MarkReport rep = wm::mark_stream(s, "chain", options);
  CHECK(rep.gamma == m.report.gamma);
  s = through_wmc(s);
  REQUIRE(s.mark.has_value());
  CHECK(wm::synthesis_level(s) == rep.level);
  CHECK(wm::synthesize_positions(s) == s.positions);  // the stream's geometry is its synthesis
  s.positions = wm::synthesize_positions(s);
  const std::vector<std::uint8_t> staged = wm::write_document(s.source, wm::positions_in_source_pose(s)).bytes;
  CHECK(staged.size() == one_shot.size());
  CHECK(staged == one_shot);
  // The route the old code took: synthesis from level 0 moves coordinates by rounding.
  std::vector<double> from_zero = s.positions;
  wm::synthesize_lazy(*s.hierarchy, s.wavelets, from_zero, 0);
  CHECK(from_zero != s.positions);
}

TEST_CASE("wmc: wrong magic") {
  auto b = wm::write_wmc(stream_of(kTriangleObj, false));
  b[1] = 'X';
  CHECK(error_of(b) == "s.wmc:byte 0: not a .wmc stream (wrong magic)");
}

TEST_CASE("wmc: a newer version is refused with a message to upgrade") {
  auto b = wm::write_wmc(stream_of(kTriangleObj, false));
  b[8] = 3;
  CHECK(error_of(b).find("stream version 3 is newer than this wm reads (2)") != std::string::npos);
}

TEST_CASE("wmc: a flipped payload byte fails the section checksum") {
  auto b = wm::write_wmc(stream_of(kTriangleObj, true));
  b[40] ^= 0x10;
  std::string e = error_of(b);
  CHECK(e.find("s.wmc:byte 16: checksum mismatch in section SRC") == 0);
}

TEST_CASE("wmc: every truncation is refused, never a crash") {
  auto b = wm::write_wmc(stream_of(kTriangleObj, true));
  for (std::size_t n = 0; n < b.size(); ++n) {
    std::vector<std::uint8_t> cut(b.begin(), b.begin() + std::ptrdiff_t(n));
    CAPTURE(n);
    CHECK_FALSE(error_of(cut).empty());
  }
}

TEST_CASE("wmc: a huge section length in a small stream fails without allocating it") {
  auto b = wm::write_wmc(stream_of(kTriangleObj, false));
  std::uint64_t huge = 0xFFFFFFFFFFull;
  std::memcpy(b.data() + 20, &huge, 8);  // the SRC section's length
  CHECK(error_of(b).find("truncated stream: section SRC  claims") != std::string::npos);
}

TEST_CASE("wmc: an unknown section and trailing garbage are refused") {
  auto b = wm::write_wmc(stream_of(kTriangleObj, false));
  auto extra = b;
  extra.push_back(0);
  CHECK(error_of(extra).find("unexpected data after the END section") != std::string::npos);
  auto unknown = b;
  std::memcpy(unknown.data() + 16, "XYZW", 4);
  CHECK_FALSE(error_of(unknown).empty());
}

TEST_CASE("wmc: a stream with empty arrays reads back (UBSan: no memcpy from a null pointer)") {
  // A triangle's stream analysed to no level has empty hierarchy arrays; the byte reader used to
  // memcpy 0 bytes from the null data() of an empty vector. Under UBSan (the sanitizer run of
  // .ci/run) this test fails without the fix; in any build it checks the round trip.
  wm::Stream s = stream_of(kTriangleObj, true);
  s.hierarchy = wm::Hierarchy{};
  s.hierarchy->num_vertices = 3;
  auto bytes = wm::write_wmc(s);
  wm::Stream r = wm::read_wmc(bytes, "s.wmc");
  REQUIRE(r.hierarchy.has_value());
  CHECK(r.hierarchy->levels.empty());
  CHECK(wm::write_wmc(r) == bytes);
}
