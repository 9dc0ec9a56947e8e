// The whole method on meshes (paper §4-§6; docs/design.md §4-§9): detection power at the default
// level, invariance, calibration of the false-alarm rate, imperceptibility, determinism.
#include <doctest/doctest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "io/weld.hpp"
#include "test_support.hpp"
#include "wm/compare.hpp"
#include "wm/attack.hpp"
#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/subdivide.hpp"
#include "wm/threads.hpp"
#include "wm/watermark.hpp"

namespace {

wm::Stream stream_of(const wm::Mesh& m) {
  wm::Stream s;
  s.source = wm::read_document(wm::write_mesh(m, wm::Format::ply).bytes, "mesh.ply");
  s.positions = s.source.mesh.positions;
  return s;
}

struct Marked {
  wm::Mesh mesh;
  wm::MarkReport report;
  double scale = 0;  // of the (first) component's pose
};

Marked mark(const wm::Mesh& m, const std::string& key, double gamma, std::optional<int> level = {}) {
  wm::Stream s = stream_of(m);
  s.pose = wm::compute_pose(wm::Mesh{s.positions, s.source.mesh.faces});
  s.positions = wm::apply_pose(*s.pose, s.positions);
  wm::analyze_stream(s);
  wm::MarkOptions o;
  o.level = level;
  o.embed.gamma = gamma;
  Marked out;
  out.report = wm::mark_stream(s, key, o);
  s.positions = wm::synthesize_positions(s);
  out.mesh = m;
  out.mesh.positions = wm::positions_in_source_pose(s);
  out.scale = s.pose->components[0].scale;
  return out;
}

wm::Verdict detect(const wm::Mesh& m, const std::string& key, wm::DetectStreamOptions o = {}) {
  return wm::StreamDetector(stream_of(m), o).detect(key);
}

wm::Mesh big_mesh() {
  // An icosahedron split 3 times and displaced, split 4 more times and displaced again:
  // 327,680 faces, J = 7.
  wm::Mesh m = wm::subdivide_midpoint(wmtest::lumpy_sphere(3), 4);
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    double* p = &m.positions[3 * v];
    double s = 1.0 + 0.01 * std::sin(40 * p[0]) * std::cos(31 * p[1]) * std::sin(23 * p[2]);
    for (int k = 0; k < 3; ++k) p[k] *= s;
  }
  return m;
}

wm::Mesh read_shared(const std::string& rel) {
  REQUIRE_MESSAGE(wmtest::have_shared_data(), "../shared/data is needed by this test");
  return wm::read_document_file(wmtest::shared_data() + "/" + rel).mesh;
}

void check_power(const std::string& what, const wm::Mesh& m, double gamma) {
  Marked mk = mark(m, "owner key", gamma);
  wm::Verdict yes = detect(mk.mesh, "owner key");
  wm::Verdict wrong = detect(mk.mesh, "owner kez");
  wm::Verdict unmarked = detect(m, "owner key");
  MESSAGE(what << ": marked level " << mk.report.level << ", " << mk.report.counts.marked << " coefficients, gamma "
               << gamma << ": z = " << yes.result.z << " (T/sigma = " << yes.result.threshold / yes.result.sigma
               << ", level " << yes.level << "), wrong key z = " << wrong.result.z
               << ", unmarked z = " << unmarked.result.z);
  CHECK(yes.detected);
  CHECK(yes.level == mk.report.level);
  CHECK_FALSE(wrong.detected);
  CHECK_FALSE(unmarked.detected);
}

}  // namespace

TEST_CASE("watermark: a 327k-face displaced subdivided shape, gamma 0.0004, default level") {
  wm::Mesh m = big_mesh();
  REQUIRE(m.num_faces() >= 100000);
  check_power("327k-face shape", m, 0.0004);
}

TEST_CASE("watermark: the semi-regular meshes of ../shared/data, gamma 0.001") {
  for (const char* f :
       {"neuralsubdiv-elephant/subd2/001.obj", "neuralsubdiv-elephant/subd2/002.obj",
        "neuralsubdiv-elephant/subd2/003.obj", "multigrid-subdiv-remesh-bunny/random_subdiv_remesh/output_s3.obj",
        "multigrid-subdiv-remesh-bunny/subdiv_remesh/output_s2.obj"}) {
    CAPTURE(f);
    check_power(f, read_shared(f), 0.001);
  }
}

TEST_CASE("watermark: cube_subd.obj (a cube: symmetric frame, coefficients nearly zero), gamma 0.0004") {
  check_power("cube_subd.obj", read_shared("draco-testdata-meshes/cube_subd.obj"), 0.0004);
}

TEST_CASE("watermark: a midpoint-subdivided mesh (all coefficients zero), gamma 0.0004") {
  wm::Mesh m = wm::subdivide_midpoint(wmtest::lumpy_sphere(2), 3);
  check_power("midpoint-subdivided", m, 0.0004);
}

TEST_CASE("watermark: default level is the coarsest with 10,000 coefficients in the band") {
  wm::Mesh m = big_mesh();  // base: the icosahedron; W^3 1920, W^4 7680, W^5 30720, W^6 122880 coefficients
  Marked mk = mark(m, "k", 0.0004);
  CHECK(mk.report.level == 5);
  wm::Mesh small = read_shared("neuralsubdiv-elephant/subd2/001.obj");  // no level reaches 10,000
  CHECK(mark(small, "k", 0.001).report.level == 1);
}

TEST_CASE("watermark: rotated, translated, scaled or reordered, z stays within 1 %") {
  wm::Mesh m = read_shared("multigrid-subdiv-remesh-bunny/random_subdiv_remesh/output_s3.obj");
  Marked mk = mark(m, "k", 0.001);
  wm::DetectStreamOptions o;
  o.level = mk.report.level;
  double z0 = detect(mk.mesh, "k", o).result.z;
  REQUIRE(z0 > 6);
  wm::Mesh rot = mk.mesh;
  wm::rotate(rot, {22, 11, 0, wm::Pivot::origin});
  wm::Mesh moved = mk.mesh;
  wm::translate(moved, {{120.0, -7.5, 3.25}});
  wm::Mesh scaled = mk.mesh;
  wm::scale(scaled, {7.3, wm::Pivot::origin});
  wmtest::Rng rng(5);
  wm::Mesh reordered = wmtest::shuffled(mk.mesh, rng);
  for (auto* t : {&rot, &moved, &scaled, &reordered}) {
    wm::Verdict v = detect(*t, "k", o);
    MESSAGE("z = " << v.result.z << " (untouched " << z0 << ")");
    CHECK(v.detected);
    CHECK(std::abs(v.result.z - z0) <= 0.01 * z0);
  }
}

TEST_CASE("watermark: false alarms over 2000 random keys match P_f = 1e-2 (exact threshold)") {
  wm::Mesh m = read_shared("multigrid-subdiv-remesh-bunny/random_subdiv_remesh/output_s3.obj");
  wm::Stream s = stream_of(m);
  std::size_t over[2] = {0, 0};
  for (int mode = 0; mode < 2; ++mode) {
    wm::DetectStreamOptions o;
    o.level = 2;
    o.detect.p_false = 1e-2;
    o.detect.threshold = mode == 0 ? wm::ThresholdMode::exact : wm::ThresholdMode::paper;
    wm::StreamDetector det(s, o);
    for (std::uint64_t k = 0; k < 2000; ++k) over[mode] += det.detect(wm::random_key(2004, k)).detected;
  }
  // Binomial(2000, 0.01): the central 99 % interval is [10, 32].
  MESSAGE("exact threshold: " << over[0] << " / 2000 over; paper threshold (eq. 19): " << over[1] << " / 2000");
  CHECK(over[0] >= 10);
  CHECK(over[0] <= 32);
  CHECK(over[1] >= over[0]);  // the paper's threshold ignores shared cells and over-alarms
}

TEST_CASE("watermark: imperceptibility — displacement bounded by gamma, printed as a fraction of the diagonal") {
  wm::Mesh m = read_shared("neuralsubdiv-elephant/subd2/001.obj");
  const double diag = wm::bbox_diagonal(m);
  for (double gamma : {0.0002, 0.0004, 0.002}) {
    Marked mk = mark(m, "k", gamma, 1);
    double mx = 0, ss = 0;
    for (std::size_t v = 0; v < m.num_vertices(); ++v) {
      double d2 = 0;
      for (int k = 0; k < 3; ++k) d2 += std::pow(mk.mesh.positions[3 * v + k] - m.positions[3 * v + k], 2);
      mx = std::max(mx, std::sqrt(d2));
      ss += d2;
    }
    double rms = std::sqrt(ss / double(m.num_vertices()));
    MESSAGE("gamma " << gamma << ": max displacement " << mx / diag << " of the diagonal, RMS " << rms / diag);
    // A coefficient's modulus moves by at most gamma (|d| ≤ 1) in unit-cube units, and midpoint
    // prediction never amplifies a move.
    CHECK(mx <= gamma / mk.scale * (1 + 1e-9));
    CHECK(mx > 0.1 * gamma / mk.scale);
  }
}

TEST_CASE("watermark: marked positions are bit-identical for 1 thread and for all threads") {
  wm::Mesh m = wm::subdivide_midpoint(wmtest::lumpy_sphere(2), 2);
  std::vector<double> a, b;
  {
    wm::ThreadLimit one(1);
    a = mark(m, "k", 0.0004).mesh.positions;
  }
  b = mark(m, "k", 0.0004).mesh.positions;
  CHECK(a == b);
}

TEST_CASE("watermark: levels out of range, bad gamma, bad P_f are usage errors") {
  wm::Mesh m = wm::subdivide_midpoint(wmtest::lumpy_sphere(1), 2);
  CHECK_THROWS_AS(mark(m, "k", 0.0004, 5), wm::UsageError);
  CHECK_THROWS_AS(mark(m, "k", -1.0), wm::UsageError);
  wm::DetectStreamOptions o;
  o.detect.p_false = 0.7;
  CHECK_THROWS_AS(detect(m, "k", o), wm::UsageError);
  CHECK(wm::resolve_level(-1, 3) == 2);
  CHECK(wm::resolve_level(0, 3) == 0);
  CHECK_THROWS_AS(wm::resolve_level(-4, 3), wm::UsageError);
}

namespace {

// Marks with any options; the marked mesh in the source pose and the report.
Marked mark_with(const wm::Mesh& m, const std::string& key, const wm::MarkOptions& o) {
  wm::Stream s = stream_of(m);
  s.pose = wm::compute_pose(wm::Mesh{s.positions, s.source.mesh.faces});
  s.positions = wm::apply_pose(*s.pose, s.positions);
  wm::analyze_stream(s);
  Marked out;
  out.report = wm::mark_stream(s, key, o);
  out.mesh = m;
  out.mesh.positions = wm::positions_in_source_pose(s);
  out.scale = s.pose->components[0].scale;
  return out;
}

double mrms_percent(const wm::Mesh& a, const wm::Mesh& b) {
  wm::CompareOptions co;
  co.samples = 20000;
  return wm::compare_meshes(a, b, co, "a", "b").mrms_percent;
}

}  // namespace

TEST_CASE("watermark: --mrms chooses gamma so that the MRMS lands just under the budget") {
  const wm::Mesh m = wm::read_document_file(wmtest::source_dir() + "/data/blob.obj").mesh;
  for (double budget : {0.01, 0.02}) {
    wm::MarkOptions o;
    o.mrms_percent = budget;
    const Marked mk = mark_with(m, "budget", o);
    const double measured = mrms_percent(m, mk.mesh);
    MESSAGE("budget " << budget << " %: gamma " << mk.report.gamma << ", MRMS " << mk.report.mrms_percent
                      << " % (measured again: " << measured << " %), z " << mk.report.z);
    CHECK(mk.report.mrms_percent <= budget);
    CHECK(mk.report.mrms_percent >= 0.98 * budget);
    CHECK(measured == doctest::Approx(mk.report.mrms_percent).epsilon(1e-9));  // same seeded samples
    CHECK(detect(mk.mesh, "budget").detected);
  }
  wm::MarkOptions bad;
  bad.mrms_percent = -1.0;
  CHECK_THROWS_AS(mark_with(m, "k", bad), wm::UsageError);
}

TEST_CASE("watermark: the MRMS of the budget search through a prepared reference is compare_meshes' to the bit") {
  const wm::Mesh m = wm::read_document_file(wmtest::source_dir() + "/data/blob.obj").mesh;
  wm::MarkOptions o;
  o.embed.gamma = 0.001;
  const Marked mk = mark_with(m, "ref", o);
  wm::CompareOptions co;
  co.samples = 20000;
  const wm::DistanceReference ref(m, co, "a");
  const wm::Comparison full = wm::compare_meshes(m, mk.mesh, co, "a", "b");
  const wm::Comparison prepared = ref.compare(mk.mesh, "b");
  REQUIRE(full.mrms_percent > 0.0);
  CHECK(prepared.mrms_percent == full.mrms_percent);
  CHECK(prepared.hausdorff == full.hausdorff);
  CHECK(prepared.mean_distance == full.mean_distance);
  CHECK(prepared.rms == full.rms);
  CHECK(prepared.vertex_values == full.vertex_values);
  CHECK(ref.mrms_percent(mk.mesh, "b") == full.mrms_percent);
  CHECK(ref.mrms_percent(m, "b") == 0.0);  // identical meshes, as compare_meshes says
  // The same figures when the reference serves several comparisons, in any order.
  wm::Mesh other = mk.mesh;
  for (double& x : other.positions) x *= 1.0001;
  CHECK(ref.mrms_percent(other, "c") == wm::compare_meshes(m, other, co).mrms_percent);
  CHECK(ref.mrms_percent(mk.mesh, "b") == full.mrms_percent);
  wm::Mesh flat = m;
  for (std::size_t v = 0; v < flat.num_vertices(); ++v) flat.positions[3 * v] = flat.positions[3 * v + 1] = 0.0;
  CHECK_THROWS_AS(ref.mrms_percent(flat, "flat"), wm::InputError);
  CHECK_THROWS_AS(wm::DistanceReference(flat, co, "flat"), wm::InputError);
  CHECK_THROWS_AS(wm::DistanceReference(m, wm::CompareOptions{0, 0}), wm::UsageError);
}

TEST_CASE("watermark: the z read back at marking is the z a detector finds on the unattacked copy") {
  // The mark moves the marked mesh's pose (band points up to 1.7e-3 on the blob at the default
  // budget, thousands of coefficients change map cell): the read-back normalizes the marked
  // geometry again, as a detector does, so both read the same bands. Reading in the unmarked
  // mesh's frame (the old read-back) gave z 98.3 against the detector's 90.8 on the blob.
  const wm::Mesh blob = wm::read_document_file(wmtest::source_dir() + "/data/blob.obj").mesh;
  wm::MarkOptions budget;
  budget.mrms_percent = wm::kDefaultMrmsPercent;
  const Marked bk = mark_with(blob, "read back", budget);
  const wm::Verdict bv = detect(bk.mesh, "read back");
  MESSAGE("report z " << bk.report.z << ", detector z " << bv.result.z << " (" << bv.levels_tried << " tests)");
  CHECK(bv.detected);
  CHECK(bk.report.z == bv.result.z);  // the same number, to the bit
  CHECK(bk.report.z_needed == wm::z_threshold(wm::bonferroni(1e-8, bv.levels_tried)));
  // Several levels: the report is the best of the default detector's tests.
  wm::MarkOptions o;
  o.levels = {-1, -2};
  o.embed.gamma = 0.0004;
  const Marked mk = mark_with(big_mesh(), "levels", o);
  const wm::Verdict v = detect(mk.mesh, "levels");
  CHECK(mk.report.z == v.result.z);
}

TEST_CASE("watermark: --levels marks several levels, the budget shared, the combined test reads them") {
  const wm::Mesh m = big_mesh();
  wm::MarkOptions o;
  o.levels = {-1, -2};
  o.embed.gamma = 0.0004;
  for (wm::LevelSplit split : {wm::LevelSplit::equal, wm::LevelSplit::coarse}) {
    o.split = split;
    const Marked mk = mark_with(m, "levels", o);
    REQUIRE(mk.report.levels.size() == 2);
    CHECK(mk.report.levels[0] + 1 == mk.report.levels[1]);
    const double g0 = mk.report.gammas[0], g1 = mk.report.gammas[1];
    CHECK(g0 * g0 + g1 * g1 == doctest::Approx(0.0004 * 0.0004).epsilon(1e-12));  // Σ γ_l² = γ²
    if (split == wm::LevelSplit::equal) CHECK(g0 == doctest::Approx(g1).epsilon(1e-15));
    if (split == wm::LevelSplit::coarse) CHECK(g0 == doctest::Approx(2 * g1).epsilon(1e-15));
    wm::DetectStreamOptions each, both;
    both.levels = wm::LevelTest::both;
    for (int l : mk.report.levels) {
      wm::DetectStreamOptions one;
      one.level = l;
      CHECK(detect(mk.mesh, "levels", one).result.z > 8.0);  // each marked level carries the mark
    }
    const wm::Verdict v = detect(mk.mesh, "levels", both);
    MESSAGE(std::string(wm::to_string(split))
            << ": gammas " << g0 << ", " << g1 << "; best level z " << v.result.z << ", combined z " << v.combined.z
            << " (" << v.levels_tried << " tests)");
    CHECK(v.detected);
    CHECK(v.has_combined);
    CHECK(v.levels_tried == detect(mk.mesh, "levels", each).levels_tried + 1);
    CHECK(mk.report.z >= v.combined.z * 0.9);
  }
  o.levels = {1, 1};
  CHECK_THROWS_AS(mark_with(m, "k", o), wm::UsageError);
}

TEST_CASE("watermark: the combined test of all levels is calibrated (2000 random keys, P_f = 1e-2)") {
  const wm::Mesh m = wm::subdivide_midpoint(wmtest::lumpy_sphere(3), 3);
  wm::Mesh host = m;  // displaced so that every level has nonzero coefficients
  for (std::size_t v = 0; v < host.num_vertices(); ++v) {
    double* p = &host.positions[3 * v];
    const double s = 1.0 + 0.004 * std::sin(53 * p[0] + 1) * std::cos(47 * p[1]) * std::sin(41 * p[2] + 2);
    for (int k = 0; k < 3; ++k) p[k] *= s;
  }
  for (wm::Feature feature : {wm::Feature::modulus, wm::Feature::residual}) {
    wm::DetectStreamOptions o;
    o.levels = wm::LevelTest::combined;
    o.detect.p_false = 1e-2;
    o.detect.feature = feature;
    const wm::StreamDetector det(stream_of(host), o);
    REQUIRE(det.tests() == 1);
    REQUIRE(det.levels().empty());
    std::size_t over = 0;
    const std::size_t keys = 2000;
    for (std::size_t i = 0; i < keys; ++i) over += det.detect(wm::random_key(9, i)).detected;
    MESSAGE(std::string(wm::to_string(feature))
            << ": combined test of " << det.depth() << " levels: " << over << " of " << keys
            << " keys over the threshold (binomial 99 % interval [10, 32])");
    CHECK(over >= 10);
    CHECK(over <= 32);
  }
}

TEST_CASE("watermark: the paper's detector stays available, and a modulus mark is read by both features") {
  const wm::Mesh m = big_mesh();
  const Marked mk = mark(m, "paper", 0.0004);
  wm::DetectStreamOptions paper;
  paper.detect.feature = wm::Feature::modulus;
  paper.detect.threshold = wm::ThresholdMode::paper;
  const wm::Verdict vp = detect(mk.mesh, "paper", paper);
  const wm::Verdict vr = detect(mk.mesh, "paper");
  MESSAGE("paper detector z " << vp.result.z << ", default (residual, exact) z " << vr.result.z);
  CHECK(vp.detected);
  CHECK(vr.detected);
  CHECK(vp.level == vr.level);
  CHECK_FALSE(vp.has_combined);  // `each` is the default level test
}

TEST_CASE("watermark: glTF copies quantized to 9 and 8 bits are read, not refused as non-manifold") {
  // Quantization moves distinct vertices onto one position; the reader keeps the file's
  // connectivity (io/weld.hpp), so the hierarchy survives and the mark is read.
  const wm::Mesh m = wm::read_document_file(wmtest::source_dir() + "/data/blob.obj").mesh;
  wm::MarkOptions o;
  o.mrms_percent = 0.02;
  const Marked mk = mark_with(m, "quantized", o);
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (std::size_t v = 0; v < mk.mesh.num_vertices(); ++v)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], mk.mesh.positions[3 * v + k]);
      hi[k] = std::max(hi[k], mk.mesh.positions[3 * v + k]);
    }
  for (int bits : {9, 8}) {
    wm::Mesh q = mk.mesh;
    const double steps = std::ldexp(1.0, bits) - 1;
    for (std::size_t v = 0; v < q.num_vertices(); ++v)
      for (int k = 0; k < 3; ++k) {
        double& x = q.positions[3 * v + k];
        x = lo[k] + std::round((x - lo[k]) / (hi[k] - lo[k]) * steps) / steps * (hi[k] - lo[k]);
      }
    std::size_t collapsed = 0;  // vertices that share their position with another
    {
      std::vector<std::array<double, 3>> p(q.num_vertices());
      for (std::size_t v = 0; v < p.size(); ++v)
        p[v] = {q.positions[3 * v], q.positions[3 * v + 1], q.positions[3 * v + 2]};
      std::sort(p.begin(), p.end());
      for (std::size_t v = 1; v < p.size(); ++v) collapsed += p[v] == p[v - 1];
    }
    const wm::Document d = wm::read_document(wm::write_mesh(q, wm::Format::glb).bytes, "quantized.glb");
    if (bits == 8) CHECK(collapsed > 100);  // at 9 bits this grid moves no two vertices together
    CHECK(d.mesh.num_vertices() == q.num_vertices());
    CHECK(d.mesh.num_faces() == q.num_faces());
    wm::Stream s;
    s.source = d;
    s.positions = d.mesh.positions;
    const wm::Verdict v = wm::StreamDetector(s, {}).detect("quantized");
    MESSAGE(bits << " bits: " << collapsed << " vertices on another's position; z = " << v.result.z << " at level "
                 << v.level << std::string(v.detected ? " (present)" : " (absent)"));
    if (bits == 9) CHECK(v.detected);
  }
}

TEST_CASE("seam weld: copies on open rings joined, vertices whose ring the file closes kept") {
  // A cube as 6 quads with 4 elements each (24 elements): 8 vertices.
  const double c[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const int quads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {2, 3, 7, 6}, {1, 2, 6, 5}, {0, 4, 7, 3}};
  std::vector<double> pos;
  std::vector<std::uint32_t> tris;
  for (const auto& qd : quads) {
    const std::uint32_t b = std::uint32_t(pos.size() / 3);
    for (int k = 0; k < 4; ++k) pos.insert(pos.end(), c[qd[k]], c[qd[k]] + 3);
    tris.insert(tris.end(), {b, b + 1, b + 2, b, b + 2, b + 3});
  }
  pos[0] = -0.0;  // −0 = +0
  const wm::io::SeamWeld cube = wm::io::weld_seams(pos, {0}, tris);
  CHECK(cube.positions.size() == 3 * 8);
  CHECK(cube.vertex_of_element[0] == 0);
  // Two indexed tetrahedra (closed rings) with one vertex at the same position: not joined.
  const double t[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  std::vector<double> two;
  for (int r = 0; r < 2; ++r)
    for (int v = 0; v < 4; ++v)
      for (int k = 0; k < 3; ++k) two.push_back(r == 1 && v > 0 ? -t[v][k] : t[v][k]);
  std::vector<std::uint32_t> tt;
  for (std::uint32_t b : {0u, 4u})
    tt.insert(tt.end(), {b, b + 2, b + 1, b, b + 1, b + 3, b, b + 3, b + 2, b + 1, b + 2, b + 3});
  const wm::io::SeamWeld kept = wm::io::weld_seams(two, {0}, tt);
  CHECK(kept.positions.size() == 3 * 8);
  // Triangle soup of one tetrahedron (every element open): welded to 4 vertices; in two groups
  // (elements 0-5 and 6-11) nothing is joined across the groups.
  std::vector<double> soup;
  std::vector<std::uint32_t> st;
  const int faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  for (const auto& f : faces)
    for (int k = 0; k < 3; ++k) {
      st.push_back(std::uint32_t(soup.size() / 3));
      soup.insert(soup.end(), t[f[k]], t[f[k]] + 3);
    }
  CHECK(wm::io::weld_seams(soup, {0}, st).positions.size() == 3 * 4);
  const wm::io::SeamWeld groups = wm::io::weld_seams(soup, {0, 6}, st);
  CHECK(groups.positions.size() == 3 * 8);  // 4 positions in each half, nothing shared
  for (std::size_t e = 6; e < 12; ++e) CHECK(groups.vertex_of_element[e] >= 4);
  CHECK_THROWS_AS(wm::io::weld_seams(two, {0}, {0, 1, 99}), std::invalid_argument);
  CHECK_THROWS_AS(wm::io::weld_seams(two, {1}, tt), std::invalid_argument);
}
