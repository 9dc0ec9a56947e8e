// Shapes whose moments cannot fix their frame (continuous symmetries): the base frame of
// refine_by_base (wm/normalize.hpp, docs/normalize.md "Continuous symmetries: the base frame")
// makes their marks found again on the written file, and only with their key.
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "test_support.hpp"
#include "wm/document.hpp"
#include "wm/normalize.hpp"
#include "wm/pipeline.hpp"
#include "wm/watermark.hpp"

namespace {

// 1-to-4 midpoint splits, each new vertex moved onto the exact surface by `onto`: semi-regular over
// the (symmetric) base, with detail coefficients that are not zero.
template <class F>
wm::Mesh refined(wm::Mesh m, int levels, F onto) {
  for (int l = 0; l < levels; ++l) {
    const std::size_t before = m.num_vertices();
    m = wmtest::subdivide_midpoint_simple(m);
    for (std::size_t v = before; v < m.num_vertices(); ++v) onto(&m.positions[3 * v]);
  }
  return m;
}

wm::Mesh icosphere() {
  return refined(wmtest::icosahedron(), 4, [](double* p) {
    const double n = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    for (int k = 0; k < 3; ++k) p[k] /= n;
  });
}

wm::Mesh round_torus() {
  return refined(wmtest::torus(8, 4, 1.0, 0.35), 4, [](double* p) {
    const double d = std::hypot(p[0], p[1]), c[3] = {p[0] / d, p[1] / d, 0.0};
    double q[3] = {p[0] - c[0], p[1] - c[1], p[2]};
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    for (int k = 0; k < 3; ++k) p[k] = c[k] + 0.35 * q[k] / n;
  });
}

// A closed 8-gon prism (a centre vertex on each cap), its side split onto the round cylinder.
wm::Mesh cylinder() {
  wm::Mesh m;
  const double pi = std::acos(-1.0);
  m.positions = {0, 0, 1};
  for (double z : {1.0, 1.0 / 3, -1.0 / 3, -1.0})
    for (int j = 0; j < 8; ++j)
      m.positions.insert(m.positions.end(), {0.5 * std::cos(pi * j / 4), 0.5 * std::sin(pi * j / 4), z});
  m.positions.insert(m.positions.end(), {0, 0, -1});
  auto ring = [](int i, int j) { return std::uint32_t(1 + 8 * i + (j % 8)); };
  for (int j = 0; j < 8; ++j) m.faces.insert(m.faces.end(), {0, ring(0, j), ring(0, j + 1)});
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 8; ++j) {
      m.faces.insert(m.faces.end(), {ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      m.faces.insert(m.faces.end(), {ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  for (int j = 0; j < 8; ++j) m.faces.insert(m.faces.end(), {33, ring(3, j + 1), ring(3, j)});
  return refined(m, 4, [](double* p) {
    if (std::abs(std::abs(p[2]) - 1.0) < 1e-12) return;  // cap points stay in their plane
    const double d = std::hypot(p[0], p[1]);
    p[0] *= 0.5 / d;
    p[1] *= 0.5 / d;
  });
}

wm::Stream stream_of(const wm::Mesh& m, const std::string& name) {
  return wm::stream_of_document(wm::read_document(wm::write_mesh(m, wm::Format::ply).bytes, name));
}

// Marked with the defaults, written as a GLB and read back: the untouched written file.
wm::Stream marked_file(const wm::Mesh& m, const std::string& key, double& z_embed) {
  wm::Stream s = stream_of(m, "shape.ply");
  const wm::DocumentMark dm = wm::mark_document(s, key, {});
  z_embed = dm.report.z;
  wm::Mesh out = m;
  out.positions = dm.positions;
  return wm::stream_of_document(wm::read_document(wm::write_mesh(out, wm::Format::glb).bytes, "marked.glb"));
}

// The base frames a shape gets once its hierarchy is known.
std::size_t base_frame_count(const wm::Mesh& m) {
  wm::Stream s = stream_of(m, "shape.ply");
  wm::normalize_stream(s);
  wm::analyze_stream(s);
  return s.pose->components.front().base_frames.size();
}

}  // namespace

TEST_CASE("symmetry: an icosphere, a torus and a cylinder are detected on the written file, and only with their key") {
  struct Shape {
    const char* name;
    wm::Mesh mesh;
    std::size_t frames;  // the base's frames: |I_h| = 120; 8-gon about a free-sign axis: 8 × 2 × 2
  };
  const Shape shapes[] = {{"icosphere", icosphere(), 120}, {"torus", round_torus(), 32}, {"cylinder", cylinder(), 32}};
  for (const Shape& sh : shapes) {
    INFO(std::string(sh.name));
    CHECK(wm::compute_pose(sh.mesh).components.front().quartic_degenerate);  // the moments do not fix the frame
    CHECK(base_frame_count(sh.mesh) == sh.frames);
    double z_embed = 0;
    const wm::Stream file = marked_file(sh.mesh, "symmetric key", z_embed);
    const wm::StreamDetector det(file, {});
    const wm::Verdict v = det.detect("symmetric key");
    MESSAGE(std::string(sh.name) << ": z " << z_embed << " at embedding, " << v.result.z << " on the written file, "
                                 << v.levels_tried << " tests");
    CHECK(v.detected);
    CHECK(v.result.z > 0.9 * z_embed);  // the embedder's frame found again, not a neighbour of it
    CHECK_FALSE(det.detect("another key").detected);
    CHECK_FALSE(wm::StreamDetector(stream_of(sh.mesh, "unmarked.ply"), {}).detect("symmetric key").detected);
  }
}

TEST_CASE("symmetry: asymmetric shapes keep compute_pose's frame bit for bit") {
  for (wm::Mesh m : {wmtest::detailed(wmtest::icosahedron(), 3, 0.05, 11), wmtest::noisy_torus(16, 7)}) {
    for (std::size_t i = 0; i < m.positions.size(); ++i) m.positions[i] *= 1.0 + 0.3 * double(i % 3);  // 1 : 1.3 : 1.6
    wm::Stream s = stream_of(m, "shape.ply");
    wm::normalize_stream(s);
    const wm::Pose before = *s.pose;
    const std::vector<double> y = s.positions;
    wm::analyze_stream(s);
    REQUIRE_FALSE(before.components.front().quartic_degenerate);
    CHECK(s.pose->components.front().rotation == before.components.front().rotation);
    CHECK(s.pose->components.front().scale == before.components.front().scale);
    CHECK(s.positions == y);
    CHECK(s.pose->components.front().base_frames.empty());
  }
}
