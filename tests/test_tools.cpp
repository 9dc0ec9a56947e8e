// End-to-end tests of the tools: exit codes, error lines, safe outputs, pipes, help, man pages,
// completions (docs/cli.md).
#include <doctest/doctest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>
#include <sstream>
#include <nlohmann/json.hpp>

#include "test_support.hpp"
#include "wm/detect.hpp"
#include "wm/document.hpp"

using wmtest::run;
using wmtest::tool;

namespace {

std::string sample() { return wmtest::source_dir() + "/data/cube_subd.obj"; }

std::string q(const std::string& s) { return "'" + s + "'"; }

int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// Writes `bytes` as `name` into a fresh folder, runs wm-normalize on it with -o, and checks the
// contract for bad input: exit 3, one line "wm-normalize: error: FILE:…", no output file.
void expect_input_error(const std::string& name, const std::vector<std::uint8_t>& bytes, const std::string& needle) {
  std::string dir = wmtest::temp_dir();
  std::string in = dir + "/" + name, out = dir + "/out.wmc";
  wmtest::write_bytes(in, bytes);
  auto r = run(tool("wm-normalize") + " " + q(in) + " -o " + q(out));
  CAPTURE(name);
  CAPTURE(r.err);
  CHECK(r.status == 3);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.rfind("wm-normalize: error: " + in + ":", 0) == 0);
  CHECK(r.err.find(needle) != std::string::npos);
  CHECK_FALSE(wmtest::file_exists(out));
  CHECK(wmtest::list_dir(dir) == std::vector<std::string>{name});  // no temporary left behind
}

std::vector<std::uint8_t> text(const std::string& s) { return {s.begin(), s.end()}; }

}  // namespace

TEST_CASE("tools: --help and --version exit 0, unknown options exit 2") {
  auto h = run(tool("wm-normalize") + " --help");
  CHECK(h.status == 0);
  CHECK(h.out.find("--inverse") != std::string::npos);
  auto v = run(tool("wm-normalize") + " --version");
  CHECK(v.status == 0);
  CHECK(v.out.rfind("wm-normalize ", 0) == 0);
  auto u = run(tool("wm-normalize") + " --no-such-option");
  CHECK(u.status == 2);
  CHECK(u.err.rfind("wm-normalize: error: ", 0) == 0);
  auto t = run(tool("wm-normalize") + " --threads -3 " + q(sample()) + " -o /dev/null");
  CHECK(t.status == 2);
  auto c = run(tool("wm-normalize") + " --format obj -o x.ply " + q(sample()));
  CHECK(c.status == 2);
}

TEST_CASE("tools: a missing input is exit 3 naming the file") {
  auto r = run(tool("wm-normalize") + " /nonexistent/mesh.obj -o /tmp/never.wmc");
  CHECK(r.status == 3);
  CHECK(r.err == "wm-normalize: error: /nonexistent/mesh.obj: cannot open file (No such file or directory)\n");
}

TEST_CASE("tools: an unwritable output is exit 4, and an existing output is never damaged") {
  auto r = run(tool("wm-normalize") + " " + q(sample()) + " -o /nonexistent-dir/out.wmc");
  CHECK(r.status == 4);
  CHECK(r.err.rfind("wm-normalize: error: /nonexistent-dir/out.wmc:", 0) == 0);
  // A failing run leaves a previous output as it was.
  std::string dir = wmtest::temp_dir();
  wmtest::write_text(dir + "/out.wmc", "previous");
  wmtest::write_text(dir + "/bad.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n");
  auto bad = run(tool("wm-normalize") + " " + q(dir + "/bad.obj") + " -o " + q(dir + "/out.wmc"));
  CHECK(bad.status == 3);
  auto kept = wmtest::read_bytes(dir + "/out.wmc");
  CHECK(std::string(kept.begin(), kept.end()) == "previous");
}

TEST_CASE("tools: normalize | normalize --inverse restores the sample byte for byte") {
  std::string dir = wmtest::temp_dir();
  auto r = run(tool("wm-normalize") + " < " + q(sample()) + " | " + tool("wm-normalize") + " --inverse -o " +
               q(dir + "/back.obj"));
  REQUIRE(r.status == 0);
  CHECK(wmtest::read_bytes(dir + "/back.obj") == wmtest::read_bytes(sample()));
}

TEST_CASE("tools: normalized geometry lies in the unit cube, --json reports the pose") {
  std::string dir = wmtest::temp_dir();
  auto r = run(tool("wm-normalize") + " --json " + q(sample()) + " -o " + q(dir + "/n.ply"));
  REQUIRE(r.status == 0);
  auto j = nlohmann::json::parse(r.out);
  CHECK(j["file"] == sample());
  REQUIRE(j["components"].size() == 1);
  CHECK(j["components"][0]["faces"] == 3072);
  CHECK(j["components"][0]["scale"].get<double>() > 0);
  wm::Document d = wm::read_document_file(dir + "/n.ply");
  double ext = 0;
  for (double v : d.mesh.positions) ext = std::max(ext, std::abs(v));
  CHECK(ext == doctest::Approx(0.5).epsilon(1e-12));
}

TEST_CASE("tools: several inputs in parallel with --out-dir, several without it is a usage error") {
  std::string dir = wmtest::temp_dir();
  wmtest::write_bytes(dir + "/a.obj", wmtest::read_bytes(sample()));
  wmtest::write_bytes(dir + "/b.obj", wmtest::read_bytes(sample()));
  // The folder does not exist yet: it is created (with its parents).
  auto r = run(tool("wm-normalize") + " --threads 2 " + q(dir + "/a.obj") + " " + q(dir + "/b.obj") + " --out-dir " +
               q(dir + "/out"));
  CHECK(r.status == 0);
  CHECK(wmtest::list_dir(dir + "/out") == std::vector<std::string>{"a.wmc", "b.wmc"});
  r = run(tool("wm-normalize") + " " + q(dir + "/a.obj") + " " + q(dir + "/b.obj") + " --out-dir " +
          q(dir + "/deep/er/out"));
  CHECK(r.status == 0);
  CHECK(wmtest::list_dir(dir + "/deep/er/out") == std::vector<std::string>{"a.wmc", "b.wmc"});
  r = run(tool("wm-normalize") + " " + q(dir + "/a.obj") + " " + q(dir + "/b.obj") + " --out-dir " + q(dir + "/out"));
  CHECK(r.status == 0);
  CHECK(wmtest::list_dir(dir + "/out") == std::vector<std::string>{"a.wmc", "b.wmc"});
  CHECK(wmtest::read_bytes(dir + "/out/a.wmc").size() > 0);
  auto u = run(tool("wm-normalize") + " " + q(dir + "/a.obj") + " " + q(dir + "/b.obj") + " -o " + q(dir + "/x.wmc"));
  CHECK(u.status == 2);
}

TEST_CASE("tools: --inverse of a mesh file or of a stream without pose is an input error") {
  auto r = run(tool("wm-normalize") + " --inverse " + q(sample()) + " -o /tmp/never.obj");
  CHECK(r.status == 3);
  CHECK(r.err.find("--inverse needs a normalized .wmc stream") != std::string::npos);
}

// ---- one test per class of bad input, through the tool (exit 3, one line, no output) --------

TEST_CASE("bad input: empty file") { expect_input_error("empty.obj", {}, "empty file"); }

TEST_CASE("bad input: NaN and Inf coordinates") {
  expect_input_error("nan.obj", text("v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n"), "NaN");
  expect_input_error("inf.off", text("OFF\n3 1 0\n0 0 0\n1 0 inf\n0 1 0\n3 0 1 2\n"), "inf");
}

TEST_CASE("bad input: face index out of range") {
  expect_input_error("range.obj", text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"), "range");
}

TEST_CASE("bad input: degenerate face") {
  expect_input_error("degenerate.obj", text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2\n"), "degenerate");
}

TEST_CASE("bad input: header counts larger than the data") {
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
      "end_header\n";
  expect_input_error("huge.ply", text(ply + std::string(64, '\0')), "");
  expect_input_error("huge.off", text("OFF\n4000000000 1 0\n0 0 0\n"), "");
}

TEST_CASE("bad input: truncated binary PLY, STL and GLB") {
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
      "end_header\n";
  auto b = text(ply);
  b.resize(b.size() + 3 * 12 + 5, 0);  // the face record is cut short
  expect_input_error("cut.ply", b, "");
  std::vector<std::uint8_t> stl(84 + 50 * 2 - 20, 0);
  std::uint32_t n = 2;
  std::memcpy(stl.data() + 80, &n, 4);
  expect_input_error("cut.stl", stl, "");
  REQUIRE(wmtest::have_shared_data());
  auto glb = wmtest::read_bytes(wmtest::shared_data() + "/gltf-draco-testdata/Box/glTF-Binary/Box.glb");
  glb.resize(glb.size() / 2);
  expect_input_error("cut.glb", glb, "");
}

TEST_CASE("bad input: a glTF whose buffer file is missing") {
  REQUIRE(wmtest::have_shared_data());
  auto gltf = wmtest::read_bytes(wmtest::shared_data() + "/gltf-draco-testdata/Box/glTF/Box.gltf");
  expect_input_error("Box.gltf", gltf, "Box0.bin");
}

TEST_CASE("bad input: a corrupt Draco buffer") {
  REQUIRE(wmtest::have_shared_data());
  auto glb = wmtest::read_bytes(wmtest::shared_data() + "/gltf-draco-testdata/Box/glTF-Draco-Binary/Box_Draco.glb");
  // Zero the second half of the BIN chunk, which holds the Draco bitstream.
  std::uint32_t json_len;
  std::memcpy(&json_len, glb.data() + 12, 4);
  std::size_t bin = 20 + json_len + 8;
  for (std::size_t i = bin + (glb.size() - bin) / 3; i < glb.size(); ++i) glb[i] = 0xA5;
  expect_input_error("corrupt_draco.glb", glb, "raco");
}

TEST_CASE("bad input: .wmc with wrong magic, newer version, bad checksum, truncated") {
  std::string dir = wmtest::temp_dir();
  auto r = run(tool("wm-normalize") + " " + q(sample()) + " -o " + q(dir + "/s.wmc"));
  REQUIRE(r.status == 0);
  auto good = wmtest::read_bytes(dir + "/s.wmc");
  // A broken magic byte, wherever it is, is named as such; the bytes after it (which hold the
  // source path, so they differ between machines) must not make it pass for another format.
  for (int k = 0; k < 8; ++k) {
    auto magic = good;
    magic[k] ^= 0x20;
    CAPTURE(k);
    expect_input_error("magic.wmc", magic, "not a .wmc stream (wrong magic)");
  }
  auto version = good;
  version[8] = 9;
  expect_input_error("version.wmc", version, "newer");
  auto sum = good;
  sum[100] ^= 1;
  expect_input_error("checksum.wmc", sum, "checksum mismatch");
  auto cut = good;
  cut.resize(good.size() - 7);
  expect_input_error("truncated.wmc", cut, "truncated");
}

TEST_CASE("bad input: polygons are triangulated, not refused") {
  std::string dir = wmtest::temp_dir();
  wmtest::write_text(dir + "/quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0.2\nv 0 1 0\nf 1 2 3 4\n");
  auto r = run(tool("wm-normalize") + " " + q(dir + "/quad.obj") + " -o " + q(dir + "/n.obj"));
  CHECK(r.status == 0);
  auto out = wmtest::read_bytes(dir + "/n.obj");
  CHECK(std::string(out.begin(), out.end()).find("f 1 2 3 4") != std::string::npos);
}

// ---- wm-analyze, wm-synthesize, wm-embed, wm-detect ----------------------------------------

namespace {

std::string shared(const std::string& rel) {
  REQUIRE_MESSAGE(wmtest::have_shared_data(), "../shared/data is needed by this test");
  return wmtest::shared_data() + "/" + rel;
}

const char* kElephant = "neuralsubdiv-elephant/subd2/001.obj";
const char* kBunny = "multigrid-subdiv-remesh-bunny/random_subdiv_remesh/output_s3.obj";

}  // namespace

TEST_CASE("wm-analyze --info: levels of a semi-regular mesh in any order and format") {
  std::string dir = wmtest::temp_dir();
  wm::Mesh m = wm::read_document_file(shared(kElephant)).mesh;
  wmtest::Rng rng(11);
  wm::Mesh sh = wmtest::shuffled(m, rng);
  wmtest::write_bytes(dir + "/shuffled.obj", wm::write_mesh(sh, wm::Format::obj).bytes);
  wmtest::write_bytes(dir + "/elephant.stl", wm::write_mesh(m, wm::Format::stl).bytes);  // split per facet
  wmtest::write_bytes(dir + "/elephant.glb", wm::write_mesh(sh, wm::Format::glb).bytes);
  for (const char* f : {"shuffled.obj", "elephant.stl", "elephant.glb"}) {
    auto r = run(tool("wm-analyze") + " --info --json " + q(dir + "/" + f));
    CAPTURE(f);
    CAPTURE(r.err);
    REQUIRE(r.status == 0);
    auto j = nlohmann::json::parse(r.out);
    CHECK(j["levels"] == 2);
    REQUIRE(j["per_level"].size() == 3);
    CHECK(j["per_level"][0]["vertices"] == 296);
    CHECK(j["per_level"][0]["faces"] == 588);
    CHECK(j["per_level"][1]["faces"] == 2352);
    CHECK(j["per_level"][2]["faces"] == 9408);
    CHECK(j["per_level"][0]["coefficients"] == 1178 - 296);
    CHECK(j["per_level"][1]["coefficients"] == 4706 - 1178);
    CHECK(j["per_level"][0]["coverage"] == 1.0);
    CHECK(j["per_level"][0]["ambiguous"] == 0);
  }
  auto t = run(tool("wm-analyze") + " --info " + q(shared("draco-testdata-meshes/cube_subd.obj")));
  CHECK(t.status == 0);
  CHECK(t.out.find("J = 4 levels") != std::string::npos);
}

TEST_CASE("wm-analyze: a mesh without subdivision connectivity is exit 3 saying which level failed and why") {
  auto r = run(tool("wm-analyze") + " " + q(shared("common-3d-test-models/stanford-bunny.obj")) + " -o /tmp/never.wmc");
  CHECK(r.status == 3);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.find("level 1 below the input") != std::string::npos);
  CHECK(r.err.find("face count 69451 is not divisible by 4") != std::string::npos);
  auto s = run(tool("wm-analyze") + " " + q(shared("common-3d-test-models/spot.obj")) + " -o /tmp/never.wmc");
  CHECK(s.status == 3);
  CHECK(s.err.find("not a semi-regular mesh") != std::string::npos);
}

TEST_CASE("normalize | analyze | synthesize reproduces the input") {
  std::string dir = wmtest::temp_dir();
  // OBJ (text, double): byte for byte.
  auto r = run(tool("wm-normalize") + " < " + q(sample()) + " | " + tool("wm-analyze") + " | " + tool("wm-synthesize") +
               " > " + q(dir + "/back.obj"));
  REQUIRE(r.status == 0);
  CHECK(wmtest::read_bytes(dir + "/back.obj") == wmtest::read_bytes(sample()));
  // GLB (float32): positions to float rounding, everything else as before.
  wm::Mesh m = wm::read_document_file(shared(kBunny)).mesh;
  wmtest::write_bytes(dir + "/bunny.glb", wm::write_mesh(m, wm::Format::glb).bytes);
  r = run(tool("wm-normalize") + " < " + q(dir + "/bunny.glb") + " | " + tool("wm-analyze") + " | " +
          tool("wm-synthesize") + " > " + q(dir + "/back.glb"));
  REQUIRE(r.status == 0);
  wm::Document a = wm::read_document_file(dir + "/bunny.glb"), b = wm::read_document_file(dir + "/back.glb");
  REQUIRE(a.mesh.positions.size() == b.mesh.positions.size());
  CHECK(a.mesh.faces == b.mesh.faces);
  double worst = 0;
  for (std::size_t i = 0; i < a.mesh.positions.size(); ++i)
    worst = std::max(worst, std::abs(a.mesh.positions[i] - b.mesh.positions[i]));
  CHECK(worst <= 1e-12 * wm::bbox_diagonal(a.mesh));
  CHECK(a.bytes.size() == b.bytes.size());
}

TEST_CASE("wm-embed in one command equals the pipe normalize | analyze | embed | synthesize, byte for byte") {
  std::string dir = wmtest::temp_dir();
  wm::Mesh m = wm::read_document_file(shared(kBunny)).mesh;
  wmtest::write_bytes(dir + "/in.glb", wm::write_mesh(m, wm::Format::glb).bytes);
  auto a = run(tool("wm-embed") + " -q --key 'my key' " + q(dir + "/in.glb") + " -o " + q(dir + "/one.glb"));
  REQUIRE(a.status == 0);
  auto b = run(tool("wm-normalize") + " < " + q(dir + "/in.glb") + " | " + tool("wm-analyze") + " | " +
               tool("wm-embed") + " -q --key 'my key' | " + tool("wm-synthesize") + " > " + q(dir + "/pipe.glb"));
  REQUIRE(b.status == 0);
  CHECK(wmtest::read_bytes(dir + "/one.glb") == wmtest::read_bytes(dir + "/pipe.glb"));
  CHECK(wmtest::read_bytes(dir + "/one.glb") != wmtest::read_bytes(dir + "/in.glb"));
  // 1 thread and all threads: the same bytes.
  auto c = run(tool("wm-embed") + " -q --threads 1 --key 'my key' " + q(dir + "/in.glb") + " -o " + q(dir + "/t1.glb"));
  REQUIRE(c.status == 0);
  CHECK(wmtest::read_bytes(dir + "/t1.glb") == wmtest::read_bytes(dir + "/one.glb"));
}

TEST_CASE("wm-detect: present exit 0, absent exit 1, JSON fields, several files in parallel") {
  std::string dir = wmtest::temp_dir();
  std::string in = shared(kBunny);
  auto e = run("printf 'secret\\n' | " + tool("wm-embed") + " --json --key-file /dev/stdin --gamma 0.001 " + q(in) +
               " -o " + q(dir + "/m.obj"));
  REQUIRE(e.status == 0);
  auto ej = nlohmann::json::parse(e.out);
  CHECK(ej["level"] == 2);
  CHECK(ej["coefficients_marked"].get<int>() > 10000);
  CHECK(e.out.find("secret") == std::string::npos);
  auto yes = run("WM_KEY=secret " + tool("wm-detect") + " --json " + q(dir + "/m.obj"));
  CHECK(yes.status == 0);
  auto j = nlohmann::json::parse(yes.out);
  for (const char* f : {"file", "detected", "rho", "threshold", "z", "n", "cells", "level", "pf", "threshold_mode"})
    CHECK(j.contains(f));
  CHECK(j["detected"] == true);
  CHECK(j["level"] == 2);
  CHECK(j["pf"] == 1e-8);
  auto no = run(tool("wm-detect") + " --key secret " + q(in));
  CHECK(no.status == 1);
  CHECK(no.out.rfind("absent", 0) == 0);
  auto wrong = run(tool("wm-detect") + " --key Secret " + q(dir + "/m.obj"));
  CHECK(wrong.status == 1);
  auto both = run(tool("wm-detect") + " --key secret " + q(dir + "/m.obj") + " " + q(in));
  CHECK(both.status == 1);
  CHECK(count_lines(both.out) == 2);
  CHECK(both.out.find("present") == 0);
  auto nokey = run(tool("wm-detect") + " " + q(in));
  CHECK(nokey.status == 2);
}

TEST_CASE("wm-detect --random-keys: the false-alarm experiment in one command") {
  auto r = run(tool("wm-detect") + " --json --random-keys 2000 --seed 7 --pf 1e-2 --level 2 " + q(shared(kBunny)));
  REQUIRE(r.status == 0);
  auto j = nlohmann::json::parse(r.out);
  CHECK(j["keys_tested"] == 2000);
  CHECK(j["level"] == 2);
  MESSAGE("false-alarm rate over 2000 random keys at P_f = 1e-2: " << j["rate"].get<double>());
  CHECK(j["over_threshold"].get<int>() >= 10);  // binomial 99 % interval [10, 32]
  CHECK(j["over_threshold"].get<int>() <= 32);
  std::string dir = wmtest::temp_dir();
  wmtest::write_text(dir + "/keys.txt", "a\nb\nc\n");
  auto k = run(tool("wm-detect") + " --keys " + q(dir + "/keys.txt") + " " + q(shared(kBunny)));
  CHECK(k.status == 0);
  CHECK(k.out.find("keys 3") == 0);
}

TEST_CASE("wm-analyze: byte-identical .wmc with 1 thread and with all threads") {
  std::string dir = wmtest::temp_dir();
  std::string in = wmtest::source_dir() + "/data/blob.obj";
  auto a = run(tool("wm-normalize") + " --threads 1 " + q(in) + " | " + tool("wm-analyze") + " --threads 1 -o " +
               q(dir + "/one.wmc"));
  auto b = run(tool("wm-normalize") + " " + q(in) + " | " + tool("wm-analyze") + " -o " + q(dir + "/all.wmc"));
  REQUIRE(a.status == 0);
  REQUIRE(b.status == 0);
  CHECK(wmtest::read_bytes(dir + "/one.wmc") == wmtest::read_bytes(dir + "/all.wmc"));
}

TEST_CASE("the bundled sample: marked, attacked (similarity, noise, smoothing), detected") {
  std::string dir = wmtest::temp_dir();
  std::string in = wmtest::source_dir() + "/data/blob.obj";
  REQUIRE(run(tool("wm-embed") + " -q --key k " + q(in) + " -o " + q(dir + "/m.obj")).status == 0);
  REQUIRE(run(tool("wm-attack") +
              " chain 'rotate --x 22 --y 11' 'scale --factor 3.5' 'noise --amplitude 0.03 --seed 7' "
              "'taubin --iterations 1' " +
              q(dir + "/m.obj") + " -o " + q(dir + "/a.obj"))
              .status == 0);
  auto yes = run(tool("wm-detect") + " --json --key k " + q(dir + "/a.obj"));
  CHECK(yes.status == 0);
  MESSAGE("attacked sample: " << yes.out);
  CHECK(run(tool("wm-detect") + " --key k " + q(in)).status == 1);
}

// A Draco-compressed GLB of a mesh, made with the Draco library directly (16-bit positions).
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>

namespace {

std::vector<std::uint8_t> draco_glb(const wm::Mesh& m) {
  draco::Mesh dm;
  const std::size_t n = m.num_vertices();
  dm.set_num_points(std::uint32_t(n));
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, sizeof(float) * 3, 0);
  const int id = dm.AddAttribute(ga, true, std::uint32_t(n));
  float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
  for (std::size_t i = 0; i < n; ++i) {
    float p[3];
    for (int k = 0; k < 3; ++k) {
      p[k] = float(m.positions[3 * i + std::size_t(k)]);
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
    dm.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(std::uint32_t(i)), p);
  }
  for (std::size_t f = 0; f < m.num_faces(); ++f)
    dm.AddFace({draco::PointIndex(m.faces[3 * f]), draco::PointIndex(m.faces[3 * f + 1]),
                draco::PointIndex(m.faces[3 * f + 2])});
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 16);
  draco::EncoderBuffer buf;
  REQUIRE(enc.EncodeMeshToBuffer(dm, &buf).ok());
  std::vector<std::uint8_t> bin(buf.data(), buf.data() + buf.size());
  const std::size_t payload = bin.size();
  while (bin.size() % 4) bin.push_back(0);
  nlohmann::json j = {
      {"asset", {{"version", "2.0"}}},
      {"extensionsUsed", {"KHR_draco_mesh_compression"}},
      {"extensionsRequired", {"KHR_draco_mesh_compression"}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0}}}}},
      {"nodes", {{{"mesh", 0}}}},
      {"meshes",
       {{{"primitives",
          {{{"attributes", {{"POSITION", 0}}},
            {"indices", 1},
            {"mode", 4},
            {"extensions",
             {{"KHR_draco_mesh_compression",
               {{"bufferView", 0}, {"attributes", {{"POSITION", dm.attribute(id)->unique_id()}}}}}}}}}}}}},
      {"accessors",
       {{{"componentType", 5126},
         {"count", n},
         {"type", "VEC3"},
         {"min", {lo[0], lo[1], lo[2]}},
         {"max", {hi[0], hi[1], hi[2]}}},
        {{"componentType", 5125}, {"count", 3 * m.num_faces()}, {"type", "SCALAR"}}}},
      {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", payload}}}},
      {"buffers", {{{"byteLength", bin.size()}}}}};
  std::string js = j.dump();
  while (js.size() % 4) js.push_back(' ');
  std::vector<std::uint8_t> glb;
  glb.reserve(28 + js.size() + bin.size());
  auto u32 = [&](std::uint32_t v) {
    for (int k = 0; k < 4; ++k) glb.push_back(std::uint8_t(v >> (8 * k)));
  };
  u32(0x46546C67);  // "glTF"
  u32(2);
  u32(std::uint32_t(12 + 8 + js.size() + 8 + bin.size()));
  u32(std::uint32_t(js.size()));
  u32(0x4E4F534A);  // JSON
  glb.insert(glb.end(), js.begin(), js.end());
  u32(std::uint32_t(bin.size()));
  u32(0x004E4942);  // BIN
  glb.insert(glb.end(), bin.begin(), bin.end());
  return glb;
}

}  // namespace

TEST_CASE("wm-analyze --info and wm-embed/wm-detect on a Draco-compressed semi-regular GLB") {
  std::string dir = wmtest::temp_dir();
  wm::Mesh m = wm::read_document_file(wmtest::source_dir() + "/data/blob.obj").mesh;
  wmtest::write_bytes(dir + "/blob_draco.glb", draco_glb(m));
  auto r = run(tool("wm-analyze") + " --info --json " + q(dir + "/blob_draco.glb"));
  CAPTURE(r.err);
  REQUIRE(r.status == 0);
  auto j = nlohmann::json::parse(r.out);
  CHECK(j["levels"] == 6);
  CHECK(j["per_level"][0]["vertices"] == 12);
  CHECK(j["per_level"][6]["faces"] == 81920);
  // Marked through Draco (re-encoded with the input's 16-bit quantization), then detected.
  REQUIRE(
      run(tool("wm-embed") + " -q --key k " + q(dir + "/blob_draco.glb") + " -o " + q(dir + "/marked.glb")).status ==
      0);
  auto d = run(tool("wm-detect") + " --key k " + q(dir + "/marked.glb"));
  MESSAGE("Draco 16-bit: " << d.out);
  CHECK(d.status == 0);
}

TEST_CASE("a marked .wmc stream holds the marked geometry: wm-detect finds the mark in it") {
  std::string dir = wmtest::temp_dir();
  std::string in = wmtest::source_dir() + "/data/blob.obj";
  REQUIRE(run(tool("wm-embed") + " -q --key k " + q(in) + " -o " + q(dir + "/m.wmc")).status == 0);
  CHECK(run(tool("wm-detect") + " --key k " + q(dir + "/m.wmc")).status == 0);
  // Re-analysing a marked stream keeps the mark in the geometry.
  REQUIRE(run(tool("wm-analyze") + " " + q(dir + "/m.wmc") + " | " + tool("wm-synthesize") + " > " + q(dir + "/r.obj"))
              .status == 0);
  CHECK(run(tool("wm-detect") + " --key k " + q(dir + "/r.obj")).status == 0);
}

TEST_CASE("wm-embed refuses a stream analysed without normalization") {
  auto r = run(tool("wm-analyze") + " " + q(wmtest::source_dir() + "/data/blob.obj") + " | " + tool("wm-embed") +
               " --key k --format obj > /dev/null");
  CHECK(r.status == 3);
  CHECK(r.err.find("stream is not normalized") != std::string::npos);
}

TEST_CASE("several inputs: one bad input is reported, the others go on, colliding outputs are refused") {
  std::string dir = wmtest::temp_dir();
  std::string in = wmtest::source_dir() + "/data/blob.obj";
  REQUIRE(run(tool("wm-embed") + " -q --key k " + q(in) + " -o " + q(dir + "/m.obj")).status == 0);
  auto r = run(tool("wm-detect") + " --key k " + q(dir + "/m.obj") + " " + q(dir + "/missing.obj"));
  CHECK(r.status == 3);
  CHECK(r.out.rfind("present", 0) == 0);
  CHECK(count_lines(r.err) == 1);
  run("mkdir -p " + q(dir + "/a") + " " + q(dir + "/b") + " " + q(dir + "/od"));
  run("cp " + q(sample()) + " " + q(dir + "/a/x.obj") + " && cp " + q(sample()) + " " + q(dir + "/b/x.obj"));
  auto c = run(tool("wm-normalize") + " --out-dir " + q(dir + "/od") + " " + q(dir + "/a/x.obj") + " " +
               q(dir + "/b/x.obj"));
  CHECK(c.status == 2);
  CHECK(c.err.find("would both be written to") != std::string::npos);
  CHECK(wmtest::list_dir(dir + "/od").empty());
}

TEST_CASE("wm-embed: a mesh that mixes a semi-regular and an irregular component marks the first, leaves the second") {
  std::string dir = wmtest::temp_dir();
  wm::Mesh blob = wm::read_document_file(wmtest::source_dir() + "/data/blob.obj").mesh;
  wm::Mesh spot = wm::read_document_file(shared("common-3d-test-models/spot.obj")).mesh;
  wm::Mesh both = blob;
  const std::uint32_t off = std::uint32_t(blob.num_vertices());
  for (std::size_t i = 0; i < spot.positions.size(); ++i)
    both.positions.push_back(spot.positions[i] + (i % 3 == 0 ? 10.0 : 0.0));
  for (std::uint32_t f : spot.faces) both.faces.push_back(f + off);
  wmtest::write_bytes(dir + "/mixed.ply", wm::write_mesh(both, wm::Format::ply).bytes);
  auto e = run(tool("wm-embed") + " --json --key k " + q(dir + "/mixed.ply") + " -o " + q(dir + "/m.ply"));
  CAPTURE(e.err);
  REQUIRE(e.status == 0);
  auto j = nlohmann::json::parse(e.out);
  CHECK(j["components_marked"] == 1);
  CHECK(j["components_skipped"] == 1);
  CHECK(j["skipped_reason"].get<std::string>().find("not semi-regular") != std::string::npos);
  wm::Mesh marked = wm::read_document_file(dir + "/m.ply").mesh;
  REQUIRE(marked.positions.size() == both.positions.size());
  // The irregular component is written back bit for bit; the semi-regular one carries the mark.
  CHECK(std::equal(marked.positions.begin() + 3 * off, marked.positions.end(), both.positions.begin() + 3 * off));
  CHECK(run(tool("wm-detect") + " --key k " + q(dir + "/m.ply")).status == 0);
  CHECK(run(tool("wm-detect") + " --key k " + q(dir + "/mixed.ply")).status == 1);
}

TEST_CASE("wm-embed reports the z of the mark it made, and warns when the margin is small") {
  const std::string dir = wmtest::temp_dir();
  const std::string blob = wmtest::source_dir() + "/data/blob.obj";
  auto strong = run(tool("wm-embed") + " --json --key k " + q(blob) + " -o " + q(dir + "/strong.obj"));
  REQUIRE(strong.status == 0);
  auto js = nlohmann::json::parse(strong.out);
  CHECK(strong.err.find("weak mark") == std::string::npos);
  CHECK(js["warnings"].empty());
  auto det = run(tool("wm-detect") + " --json --key k " + q(dir + "/strong.obj"));
  auto jd = nlohmann::json::parse(det.out);
  // The embedder reads its mark back as the detector reads the written file: the marked mesh
  // normalized again (the mark moves its pose), so an unattacked copy written with every digit
  // (OBJ) shows the detector the same z to the bit.
  CHECK(js["z"].get<double>() == jd["z"].get<double>());
  // z_needed is the default detector's threshold in z: its tests are the levels × frames.
  CHECK(js["z_needed"].get<double>() ==
        doctest::Approx(wm::z_threshold(wm::bonferroni(1e-8, jd["tests"].get<std::size_t>()))));
  // A fortieth of the default strength leaves z ≈ 3.9, under the threshold: the warning says so
  // on stderr and in the JSON, and the file is still written (the user decides).
  auto weak = run(tool("wm-embed") + " --json --gamma 0.000003 --key k " + q(blob) + " -o " + q(dir + "/weak.obj"));
  REQUIRE(weak.status == 0);
  auto jw = nlohmann::json::parse(weak.out);
  CHECK(jw["z"].get<double>() < jw["z_needed"].get<double>() + 2);
  CHECK(weak.err.find("warning: " + blob + ": weak mark: z = ") != std::string::npos);
  REQUIRE(jw["warnings"].size() == 1);
  CHECK(jw["warnings"][0].get<std::string>().rfind("weak mark", 0) == 0);
  CHECK(wmtest::file_exists(dir + "/weak.obj"));
}

// ---- natural stdout, pipes (issue 18) ---------------------------------------------------------

namespace {

std::string blob() { return wmtest::source_dir() + "/data/blob.obj"; }

wm::Format format_of(const std::string& bytes) {
  return wm::detect_format(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
}

// Runs a bash script (pipes, traps, background jobs) and returns its result.
wmtest::RunResult bash(const std::string& script) {
  const std::string file = wmtest::temp_dir() + "/script.sh";
  wmtest::write_text(file, "set -u\n" + script + "\n");
  return run("bash " + q(file));
}

// The seven tools and, for each, a command that writes on stdout (IN = a mesh, KEY set).
struct StdoutCase {
  const char* tool;
  std::string command;
};
std::vector<StdoutCase> stdout_cases(const std::string& mesh, const std::string& marked) {
  return {{"wm-normalize", tool("wm-normalize") + " " + q(mesh)},
          {"wm-analyze", tool("wm-analyze") + " --info " + q(mesh)},
          {"wm-embed", tool("wm-embed") + " -q --key k " + q(mesh)},
          {"wm-synthesize",
           tool("wm-normalize") + " " + q(mesh) + " | " + tool("wm-analyze") + " | " + tool("wm-synthesize")},
          {"wm-detect", tool("wm-detect") + " --key k " + q(marked)},
          {"wm-attack", tool("wm-attack") + " noise --amplitude 0.01 " + q(mesh)},
          {"wm-compare", tool("wm-compare") + " --samples 1000 " + q(mesh) + " " + q(marked)}};
}

}  // namespace

TEST_CASE("stdout keeps the input's kind: a mesh for a mesh (glTF as GLB), .wmc for a .wmc, --format decides") {
  const std::string dir = wmtest::temp_dir();
  const std::string in = blob();
  REQUIRE(run(tool("wm-attack") + " -q reorder --seed 0 " + q(in) + " -o " + q(dir + "/a.ply")).status == 0);
  REQUIRE(run(tool("wm-attack") + " -q reorder --seed 0 " + q(in) + " -o " + q(dir + "/a.glb")).status == 0);
  // A .gltf with its buffer beside it: on stdout it becomes a GLB (a .gltf needs its sidecars).
  REQUIRE(run(tool("wm-attack") + " -q reorder --seed 0 " + q(dir + "/a.glb") + " -o " + q(dir + "/a.gltf")).status ==
          0);
  REQUIRE(wmtest::file_exists(dir + "/a.bin"));
  struct Case {
    std::string command;
    wm::Format expected;
  } cases[] = {
      {tool("wm-embed") + " -q --key k < " + q(dir + "/a.ply"), wm::Format::ply},
      {tool("wm-embed") + " -q --key k < " + q(in), wm::Format::obj},
      {tool("wm-embed") + " -q --key k < " + q(dir + "/a.glb"), wm::Format::glb},
      {tool("wm-embed") + " -q --key k " + q(dir + "/a.gltf"), wm::Format::glb},
      {tool("wm-embed") + " -q --key k --format off < " + q(dir + "/a.ply"), wm::Format::off},
      {tool("wm-normalize") + " < " + q(in) + " | " + tool("wm-analyze") + " | " + tool("wm-embed") + " -q --key k",
       wm::Format::wmc},
      {tool("wm-attack") + " noise --amplitude 0.01 < " + q(dir + "/a.ply"), wm::Format::ply},
      {tool("wm-attack") + " noise --amplitude 0.01 " + q(dir + "/a.gltf"), wm::Format::glb},
      {tool("wm-attack") + " --format stl noise --amplitude 0.01 < " + q(dir + "/a.ply"), wm::Format::stl},
      {tool("wm-normalize") + " < " + q(dir + "/a.ply"), wm::Format::wmc},
      {tool("wm-normalize") + " < " + q(in) + " | " + tool("wm-analyze"), wm::Format::wmc},
      {tool("wm-normalize") + " < " + q(dir + "/a.ply") + " | " + tool("wm-analyze") + " | " + tool("wm-synthesize"),
       wm::Format::ply},
      {tool("wm-normalize") + " " + q(dir + "/a.gltf") + " | " + tool("wm-analyze") + " | " + tool("wm-synthesize"),
       wm::Format::glb},
  };
  for (const Case& c : cases) {
    CAPTURE(c.command);
    auto r = run(c.command);
    CAPTURE(r.err);
    REQUIRE(r.status == 0);
    CHECK(format_of(r.out) == c.expected);
  }
}

TEST_CASE("the pipe embed | attack | detect says present, and absent for another key") {
  auto r = run(tool("wm-embed") + " -q --key K < " + q(blob()) + " | " + tool("wm-attack") +
               " noise --amplitude 0.05 --seed 1 | " + tool("wm-detect") + " --key K");
  CAPTURE(r.err);
  CHECK(r.status == 0);
  CHECK(r.out.rfind("present ", 0) == 0);
  auto other = run(tool("wm-embed") + " -q --key K < " + q(blob()) + " | " + tool("wm-attack") +
                   " noise --amplitude 0.05 --seed 1 | " + tool("wm-detect") + " --key L");
  CHECK(other.status == 1);
  CHECK(other.out.rfind("absent ", 0) == 0);
}

// ---- help, man pages, completions, "did you mean" (issue 18) -------------------------------

namespace {

const char* const kTools[] = {"wm-normalize", "wm-analyze", "wm-embed",  "wm-synthesize",
                              "wm-detect",    "wm-attack",  "wm-compare"};
const char* const kAttacks[] = {"noise",      "taubin", "laplacian", "quantize",  "rotate",   "scale", "translate",
                                "similarity", "crop",   "reorder",   "subdivide", "simplify", "draco", "chain"};

std::string share(const std::string& rel) { return std::string(WM_TOOL_DIR) + "/share/" + rel; }

// The long options of an option list, in --help's form ("  -o,--output TEXT  …") or the man
// page's (".TP" then "\fB\-o\fR, \fB\-\-output\fR …").
std::set<std::string> help_options(const std::string& help) {
  std::set<std::string> names;
  std::istringstream in(help);
  bool options = false;
  for (std::string line; std::getline(in, line);) {
    if (line == "Options:") options = true;
    else if (line.empty() || line.back() == ':') options = options && line.empty();
    if (!options || line.rfind("  -", 0) != 0) continue;
    std::istringstream words(line.substr(2, line.find(' ', 2) - 2));
    for (std::string w; std::getline(words, w, ',');)
      if (w.rfind("--", 0) == 0) names.insert(w);
  }
  return names;
}

std::map<std::string, std::set<std::string>> man_options(const std::string& roff) {
  std::map<std::string, std::set<std::string>> sections;  // "" = OPTIONS, else the command
  std::istringstream in(roff);
  std::string section = "?", prev;
  for (std::string line; std::getline(in, line); prev = line) {
    if (line == ".SH OPTIONS") section = "";
    else if (line.rfind(".SS ", 0) == 0) section = line.substr(4);
    else if (line.rfind(".SH ", 0) == 0) section = "?";
    if (section == "?" || prev != ".TP") continue;
    for (std::size_t at = line.find("\\fB\\-\\-"); at != std::string::npos; at = line.find("\\fB\\-\\-", at + 1)) {
      std::size_t end = line.find("\\fR", at);
      std::string name = line.substr(at + 3, end - at - 3);
      std::string plain;
      for (std::size_t k = 0; k < name.size(); ++k)
        if (name.compare(k, 2, "\\-") == 0) plain += '-', ++k;
        else plain += name[k];
      sections[section].insert(plain);
    }
  }
  return sections;
}

}  // namespace

TEST_CASE("--help of every tool: a paragraph, defaults, examples, exit codes, environment, the manual") {
  for (const char* t : kTools) {
    CAPTURE(t);
    auto h = run(tool(t) + " --help");
    REQUIRE(h.status == 0);
    CHECK(h.out.find("Examples:\n  " + std::string(t)) != std::string::npos);
    CHECK(h.out.find("Exit codes:\n  0  success") != std::string::npos);
    CHECK(h.out.find("Environment:") != std::string::npos);
    CHECK(h.out.find("man " + std::string(t)) != std::string::npos);
    CHECK(h.out.find("--threads INT:INT in [0 - 1024]=0") != std::string::npos);  // a default shown
    CHECK(h.out.size() > 1500);
  }
  auto e = run(tool("wm-embed") + " --help");
  CHECK(e.out.find("--gamma FLOAT:FLOAT in [0 - 1]=0.0004") != std::string::npos);
  CHECK(e.out.find("WM_KEY") != std::string::npos);
  CHECK(e.out.find("`ps`") != std::string::npos);  // --key is visible to other users
  auto d = run(tool("wm-detect") + " --help");
  CHECK(d.out.find("--pf FLOAT:FLOAT in [1e-300 - 0.4999]=1e-08") != std::string::npos);
  CHECK(d.out.find("  1  absent") != std::string::npos);
  auto n = run(tool("wm-attack") + " noise --help");
  CHECK(n.status == 0);
  CHECK(n.out.find("--distribution TEXT:{uniform,gaussian}=uniform") != std::string::npos);
}

TEST_CASE("man pages: every tool's renders with man -l, and lists the options of its --help") {
  for (const char* t : kTools) {
    CAPTURE(t);
    const std::string page = share("man/man1/" + std::string(t) + ".1");
    REQUIRE(wmtest::file_exists(page));
    auto m = run("MANWIDTH=100 man -l " + q(page));
    CHECK(m.status == 0);
    CHECK(m.out.find("NAME") != std::string::npos);
    CHECK(m.out.find("EXIT STATUS") != std::string::npos);
    CHECK(m.err.find("warning") == std::string::npos);
    auto bytes = wmtest::read_bytes(page);
    auto sections = man_options(std::string(bytes.begin(), bytes.end()));
    auto h = run(tool(t) + " --help");
    CHECK(!sections[""].empty());
    CHECK(sections[""] == help_options(h.out));
    if (std::string(t) == "wm-attack")
      for (const char* a : kAttacks) {
        CAPTURE(a);
        auto ha = run(tool(t) + " " + a + " --help");
        CHECK(sections[a] == help_options(ha.out));
      }
  }
}

TEST_CASE("bash and zsh completions: the tools, their options, wm-attack's attacks") {
  for (const char* t : kTools) {
    CAPTURE(t);
    const std::string f = share("bash-completion/completions/" + std::string(t));
    auto c = run("bash -c " + q("source " + f + "; complete -p " + t));
    CHECK(c.status == 0);
    std::string fn = std::string("_") + t;
    std::replace(fn.begin(), fn.end(), '-', '_');
    CHECK(c.out == "complete -F " + fn + " " + t + "\n");
  }
  // COMP_WORDS as bash fills them for "wm-attack <TAB>", "wm-embed --ga<TAB>", "wm-attack noise --<TAB>".
  auto complete = [](const std::string& t, const std::string& words, int cword) {
    std::string fn = "_" + t;
    std::replace(fn.begin(), fn.end(), '-', '_');
    return run("bash -c " +
               q("source " + share("bash-completion/completions/" + t) + "; COMP_WORDS=(" + words +
                 "); COMP_CWORD=" + std::to_string(cword) + "; " + fn + "; printf \"%s\\n\" \"${COMPREPLY[@]}\""))
        .out;
  };
  std::string attacks;
  for (const char* a : kAttacks) attacks += std::string(a) + "\n";
  CHECK(complete("wm-attack", "wm-attack ''", 1) == attacks);
  CHECK(complete("wm-embed", "wm-embed --ga", 1) == "--gamma\n");
  CHECK(complete("wm-embed", "wm-embed --format ''", 2) == "obj\nply\noff\nstl\ngltf\nglb\nwmc\n");
  const std::string noise = complete("wm-attack", "wm-attack noise --", 2);
  CHECK(noise.find("--amplitude\n") != std::string::npos);
  CHECK(noise.find("--out-dir\n") != std::string::npos);
  CHECK(noise.find("--iterations") == std::string::npos);  // taubin's, not noise's
  if (run("command -v zsh").status == 0) {
    for (const char* t : kTools) {
      CAPTURE(t);
      const std::string f = share("zsh/site-functions/_" + std::string(t));
      auto z = run("zsh -n " + q(f));
      CHECK(z.status == 0);
      auto bytes = wmtest::read_bytes(f);
      CHECK(std::string(bytes.begin(), bytes.end()).rfind("#compdef " + std::string(t) + "\n", 0) == 0);
    }
  }
}

TEST_CASE("unknown options and attack names get \"did you mean\"") {
  auto g = run(tool("wm-embed") + " --gama 0.001 --key k " + q(blob()));
  CHECK(g.status == 2);
  CHECK(g.err.find("--gama (did you mean --gamma?)") != std::string::npos);
  auto a = run(tool("wm-attack") + " nosie " + q(blob()));
  CHECK(a.status == 2);
  CHECK(a.err.find("did you mean noise?") != std::string::npos);
  auto s = run(tool("wm-attack") + " noise --amplitude 0.1 --sed 3 " + q(blob()));
  CHECK(s.status == 2);
  CHECK(s.err.find("did you mean --seed?") != std::string::npos);
  auto far = run(tool("wm-detect") + " --completely-different --key k " + q(blob()));
  CHECK(far.status == 2);
  CHECK(far.err.find("did you mean") == std::string::npos);
}

TEST_CASE("wm-bench --version") {
  auto v = run(std::string(WM_TOOL_DIR) + "/wm-bench --version");
  CHECK(v.status == 0);
  CHECK(v.out.rfind("wm-bench ", 0) == 0);
}

// ---- outputs that cannot clobber (issue 17) ------------------------------------------------

TEST_CASE("special targets are written into or refused, never replaced, a replaced file keeps its mode") {
  const std::string dir = wmtest::temp_dir();
  const std::string in = sample();
  // Copies of /dev/null and /dev/full made with mknod (the tests run as root in CI).
  REQUIRE(run("mknod " + q(dir + "/null") + " c 1 3 && mknod " + q(dir + "/full") + " c 1 7").status == 0);
  auto n = run(tool("wm-attack") + " reorder " + q(in) + " -o " + q(dir + "/null"));
  CHECK(n.status == 0);
  auto f = run(tool("wm-attack") + " reorder " + q(in) + " -o " + q(dir + "/full"));
  CHECK(f.status == 4);
  CHECK(f.err == "wm-attack: error: " + dir + "/full: write failed: No space left on device\n");
  CHECK(run("test -c " + q(dir + "/null") + " && test -c " + q(dir + "/full")).status == 0);
  // A symbolic link is refused, and neither it nor the file it points to changes.
  wmtest::write_text(dir + "/target.obj", "precious\n");
  REQUIRE(run("ln -s target.obj " + q(dir + "/link.obj")).status == 0);
  auto l = run(tool("wm-attack") + " reorder " + q(in) + " -o " + q(dir + "/link.obj"));
  CHECK(l.status == 4);
  CHECK(l.err.find("is a symbolic link") != std::string::npos);
  CHECK(run("test -L " + q(dir + "/link.obj")).status == 0);
  CHECK(wmtest::read_bytes(dir + "/target.obj") == text("precious\n"));
  // A FIFO is written into: its reader gets the mesh.
  auto fifo = bash("mkfifo " + q(dir + "/fifo") + "; cat " + q(dir + "/fifo") + " > " + q(dir + "/got") + " & " +
                   tool("wm-attack") + " reorder " + q(in) + " -o " + q(dir + "/fifo") + "; s=$?; wait; exit $s");
  CHECK(fifo.status == 0);
  CHECK(run("test -p " + q(dir + "/fifo")).status == 0);
  CHECK(wm::read_document_file(dir + "/got").mesh.num_faces() == 3072);
  // A directory is refused.
  run("mkdir " + q(dir + "/folder.obj"));
  auto d = run(tool("wm-attack") + " reorder " + q(in) + " -o " + q(dir + "/folder.obj"));
  CHECK(d.status == 4);
  CHECK(d.err.find("is a directory") != std::string::npos);
  // The mode of a replaced output is kept; a new one gets 0666 minus the umask.
  wmtest::write_text(dir + "/private.obj", "old\n");
  run("chmod 0640 " + q(dir + "/private.obj"));
  REQUIRE(run(tool("wm-attack") + " reorder " + q(in) + " -o " + q(dir + "/private.obj")).status == 0);
  CHECK(run("stat -c %a " + q(dir + "/private.obj")).out == "640\n");
  REQUIRE(run("umask 027; " + tool("wm-attack") + " reorder " + q(in) + " -o " + q(dir + "/new.obj")).status == 0);
  CHECK(run("stat -c %a " + q(dir + "/new.obj")).out == "640\n");
  // Nothing else was left in the folder (no temporary).
  CHECK(wmtest::list_dir(dir) == std::vector<std::string>{"fifo", "folder.obj", "full", "got", "link.obj", "new.obj",
                                                          "null", "private.obj", "target.obj"});
}

TEST_CASE(
    "temporaries: removed on SIGTERM and SIGINT, named after target and tool, and a killed run's removed by the next") {
  const std::string dir = wmtest::temp_dir();
  const std::string in = blob();
  // A stale temporary of a process that no longer exists, and one of a live process (this one).
  auto dead = run("sh -c 'echo $$'");
  const std::string stale = ".m.obj.wm-embed." + dead.out.substr(0, dead.out.size() - 1) + ".tmp.0badc0de";
  const std::string live = ".m.obj.wm-embed." + std::to_string(::getpid()) + ".tmp.0000beef";
  wmtest::write_text(dir + "/" + stale, "partial");
  wmtest::write_text(dir + "/" + live, "being written");
  wmtest::write_text(dir + "/.notes.tmp.txt", "not ours");
  REQUIRE(run(tool("wm-attack") + " reorder " + q(sample()) + " -o " + q(dir + "/other.obj")).status == 0);
  CHECK(wmtest::list_dir(dir) ==
        std::vector<std::string>{".m.obj.wm-embed." + std::to_string(::getpid()) + ".tmp.0000beef", ".notes.tmp.txt",
                                 "other.obj"});
  run("rm -f " + q(dir + "/" + live));
  // Interrupted runs, at different moments: no temporary is left, an old output stays whole.
  REQUIRE(run(tool("wm-embed") + " -q --key k " + q(in) + " -o " + q(dir + "/m.obj")).status == 0);
  const auto before = wmtest::read_bytes(dir + "/m.obj");
  for (const char* sig : {"TERM", "INT", "KILL"})
    for (const char* delay : {"0.3", "0.8", "1.5"}) {
      CAPTURE(sig);
      CAPTURE(delay);
      bash(tool("wm-embed") + " -q --key other " + q(in) + " -o " + q(dir + "/m.obj") + " & p=$!; sleep " + delay +
           "; kill -" + sig + " $p; wait $p");
      const auto names = wmtest::list_dir(dir);
      if (std::string(sig) != "KILL") CHECK(names == std::vector<std::string>{".notes.tmp.txt", "m.obj", "other.obj"});
      const auto now = wmtest::read_bytes(dir + "/m.obj");
      CHECK(now.size() > 1000000);  // the old output or the new one, never a part
      for (const auto& n : names)
        if (n.find(".tmp.") != std::string::npos && n != ".notes.tmp.txt") CHECK(n.rfind(".m.obj.wm-embed.", 0) == 0);
    }
  // After a SIGKILL the next run into the folder cleans up.
  REQUIRE(run(tool("wm-attack") + " reorder " + q(sample()) + " -o " + q(dir + "/other.obj")).status == 0);
  CHECK(wmtest::list_dir(dir) == std::vector<std::string>{".notes.tmp.txt", "m.obj", "other.obj"});
  (void)before;
}

TEST_CASE(
    "text and data on stdout: a full disk, a closed stdout, a closed pipe are exit 4 with a message, in every tool") {
  const std::string dir = wmtest::temp_dir();
  const std::string mesh = dir + "/m.obj", marked = dir + "/marked.obj";
  wmtest::write_bytes(mesh, wmtest::read_bytes(blob()));
  REQUIRE(run(tool("wm-embed") + " -q --key k " + q(mesh) + " -o " + q(marked)).status == 0);
  for (const StdoutCase& c : stdout_cases(mesh, marked)) {
    CAPTURE(c.tool);
    const std::string prefix = std::string(c.tool) + ": error: <stdout>: ";
    auto full = bash(c.command + " > /dev/full");
    CHECK(full.status == 4);
    CHECK(full.err.find(prefix + "write failed: No space left on device") != std::string::npos);
    auto closed = bash(c.command + " >&-");
    CHECK(closed.status == 4);
    CHECK(closed.err.find(prefix + "stdout is closed") != std::string::npos);
    // The reader is gone before the tool writes (SIGPIPE is a failed write, not a silent death).
    auto pipe = bash("{ sleep 0.5; " + c.command + "; echo $? > " + q(dir + "/status") + "; } | true; cat " +
                     q(dir + "/status"));
    CHECK(pipe.out == "4\n");
    CHECK(pipe.err.find(prefix + "write failed: the reader of the pipe has gone (Broken pipe)") != std::string::npos);
  }
  // | head -c 10 on an output larger than a pipe's buffer.
  for (const char* t : {"wm-normalize", "wm-embed", "wm-attack", "wm-synthesize"})
    for (const StdoutCase& c : stdout_cases(mesh, marked))
      if (c.tool == std::string(t)) {
        CAPTURE(t);
        auto h = bash("set -o pipefail; " + c.command + " | head -c 10 > /dev/null");
        CHECK(h.status == 4);
        CHECK(h.err.find(std::string(t) + ": error: <stdout>: write failed") != std::string::npos);
      }
  // --help through a closed stdout.
  CHECK(run(tool("wm-embed") + " --help > /dev/full").status == 4);
}

TEST_CASE("keys: a key file readable by others warns, a key passed as --key-file's path is never echoed") {
  const std::string dir = wmtest::temp_dir();
  REQUIRE(run(tool("wm-embed") + " -q --key k " + q(blob()) + " -o " + q(dir + "/m.obj")).status == 0);
  wmtest::write_text(dir + "/key.txt", "k\n");
  run("chmod 644 " + q(dir + "/key.txt"));
  auto open = run(tool("wm-detect") + " --key-file " + q(dir + "/key.txt") + " " + q(dir + "/m.obj"));
  CHECK(open.status == 0);
  CHECK(open.err.find("wm-detect: warning: the key file given to --key-file can be read by other users") !=
        std::string::npos);
  CHECK(run(tool("wm-detect") + " -q --key-file " + q(dir + "/key.txt") + " " + q(dir + "/m.obj")).err.empty());
  run("chmod 600 " + q(dir + "/key.txt"));
  auto priv = run(tool("wm-detect") + " --key-file " + q(dir + "/key.txt") + " " + q(dir + "/m.obj"));
  CHECK(priv.status == 0);
  CHECK(priv.err.empty());
  // The key typed where its file's name belongs.
  auto typo = run(tool("wm-detect") + " --key-file 'correct horse battery staple' " + q(dir + "/m.obj"));
  CHECK(typo.status == 2);
  CHECK(typo.err.find("horse") == std::string::npos);
  CHECK(typo.err.find("cannot read the file given to --key-file (No such file or directory)") != std::string::npos);
  auto none = run("env -u WM_KEY " + tool("wm-detect") + " " + q(dir + "/m.obj"));
  CHECK(none.status == 2);
  CHECK(none.err.find("--key-file FILE, the environment variable WM_KEY, or --key TEXT") != std::string::npos);
  CHECK(run("WM_KEY=k " + tool("wm-detect") + " " + q(dir + "/m.obj")).status == 0);
}

TEST_CASE("wm-normalize refuses a mesh without faces like every other tool") {
  expect_input_error("points.obj", text("v 0 0 0\nv 1 0 0\nv 0 1 0\n"), "no faces");
}

// ---- originals are never replaced by accident (issue 11) -----------------------------------

TEST_CASE("an output equal to an input is refused unless --in-place, which replaces it atomically") {
  const std::string dir = wmtest::temp_dir();
  wmtest::write_bytes(dir + "/a.obj", wmtest::read_bytes(sample()));
  wmtest::write_bytes(dir + "/b.obj", wmtest::read_bytes(sample()));
  run("chmod 600 " + q(dir + "/a.obj"));
  const auto original = wmtest::read_bytes(sample());
  auto same = run(tool("wm-attack") + " noise --amplitude 0.1 " + q(dir + "/a.obj") + " -o " + q(dir + "/a.obj"));
  CHECK(same.status == 2);
  CHECK(same.err == "wm-attack: error: " + dir +
                        "/a.obj: is one of the inputs: give --in-place to replace it, or another output name\n");
  // Through another spelling of the same file.
  auto other = run("cd " + q(dir) + " && " + tool("wm-attack") + " noise --amplitude 0.1 a.obj -o ./a.obj");
  CHECK(other.status == 2);
  auto folder = run(tool("wm-attack") + " noise --amplitude 0.1 " + q(dir + "/a.obj") + " " + q(dir + "/b.obj") +
                    " --out-dir " + q(dir));
  CHECK(folder.status == 2);
  CHECK(wmtest::read_bytes(dir + "/a.obj") == original);
  CHECK(wmtest::read_bytes(dir + "/b.obj") == original);
  // --out-dir of the input's folder with another format is no replacement.
  CHECK(run(tool("wm-normalize") + " " + q(dir + "/a.obj") + " --out-dir " + q(dir)).status == 0);
  CHECK(wmtest::file_exists(dir + "/a.wmc"));
  // --in-place with -o, and --in-place alone (every input, in its own format).
  CHECK(run(tool("wm-attack") + " --in-place noise --amplitude 0.1 " + q(dir + "/a.obj") + " -o " + q(dir + "/a.obj"))
            .status == 0);
  CHECK(wmtest::read_bytes(dir + "/a.obj") != original);
  CHECK(run("stat -c %a " + q(dir + "/a.obj")).out == "600\n");
  auto alone = run(tool("wm-normalize") + " --in-place " + q(dir + "/b.obj") + " " + q(dir + "/a.wmc"));
  CHECK(alone.status == 0);
  CHECK(wm::read_document_file(dir + "/b.obj").format == wm::Format::obj);
  CHECK(wm::read_document_file(dir + "/b.obj").mesh.num_faces() == 3072);
  CHECK(wmtest::read_bytes(dir + "/b.obj") != original);
  CHECK(wmtest::list_dir(dir) == std::vector<std::string>{"a.obj", "a.wmc", "b.obj"});
  CHECK(run(tool("wm-attack") + " --in-place noise --amplitude 0.1 < " + q(dir + "/b.obj")).status == 2);
}

// ---- one loop, one behaviour (issues 15 and 11) --------------------------------------------

TEST_CASE("every tool: a bad input is reported, the others go on, the outputs do not depend on the thread count") {
  const std::string dir = wmtest::temp_dir();
  run("mkdir -p " + q(dir + "/in"));
  for (const char* n : {"a", "b", "c", "d"})
    wmtest::write_bytes(dir + "/in/" + n + ".obj", wmtest::read_bytes(sample()));
  wmtest::write_text(dir + "/in/bad.obj", "v 0 0 0\nf 1 2 3\n");
  const std::string inputs = q(dir + "/in/a.obj") + " " + q(dir + "/in/bad.obj") + " " + q(dir + "/in/b.obj") + " " +
                             q(dir + "/in/c.obj") + " " + q(dir + "/in/d.obj");
  for (const char* t : {"wm-normalize", "wm-attack"}) {
    CAPTURE(t);
    std::vector<std::string> listing;
    std::vector<std::vector<std::uint8_t>> first;
    for (int threads : {1, 2, 0}) {
      const std::string out = dir + "/" + t + std::to_string(threads);
      auto r = run(tool(t) + " --threads " + std::to_string(threads) +
                   (std::string(t) == "wm-attack" ? " reorder" : "") + " --out-dir " + q(out) + " " + inputs);
      CAPTURE(r.err);
      CHECK(r.status == 3);
      CHECK(count_lines(r.err) == 1);
      CHECK(r.err.find(dir + "/in/bad.obj") != std::string::npos);
      const auto names = wmtest::list_dir(out);
      CHECK(names.size() == 4);
      if (listing.empty()) {
        listing = names;
        for (const auto& n : names) first.push_back(wmtest::read_bytes(out + "/" + n));
      } else {
        CHECK(names == listing);
        for (std::size_t k = 0; k < names.size(); ++k) CHECK(wmtest::read_bytes(out + "/" + names[k]) == first[k]);
      }
    }
  }
}

TEST_CASE("--json: exactly one line per input, failures included, in input order, then a summary line") {
  const std::string dir = wmtest::temp_dir();
  REQUIRE(run(tool("wm-embed") + " -q --key k " + q(blob()) + " -o " + q(dir + "/m.obj")).status == 0);
  const std::string three = q(dir + "/m.obj") + " " + q(dir + "/missing.obj") + " " + q(blob());
  struct Case {
    std::string command, counted;
    int status;
  } cases[] = {
      {tool("wm-detect") + " --json --key k " + three, "present", 3},
      {tool("wm-analyze") + " --info --json " + three, "analysed", 3},
      {tool("wm-normalize") + " --json --out-dir " + q(dir + "/n") + " " + three, "written", 3},
      {tool("wm-attack") + " --json --out-dir " + q(dir + "/a") + " reorder " + three, "attacked", 3},
      {tool("wm-embed") + " --json --key k --out-dir " + q(dir + "/e") + " " + three, "marked", 3},
  };
  for (const Case& c : cases) {
    CAPTURE(c.command);
    auto r = run(c.command);
    CHECK(r.status == c.status);
    std::vector<nlohmann::json> lines;
    std::istringstream in(r.out);
    for (std::string line; std::getline(in, line);) lines.push_back(nlohmann::json::parse(line));
    REQUIRE(lines.size() == 4);
    CHECK(lines[0]["file"] == dir + "/m.obj");
    CHECK(lines[0]["status"] == "ok");
    CHECK(lines[1]["file"] == dir + "/missing.obj");
    CHECK(lines[1]["status"] == "error");
    CHECK(lines[1]["exit_code"] == 3);
    CHECK(lines[1]["error"].get<std::string>().find("cannot open file") != std::string::npos);
    CHECK(lines[2]["file"] == blob());
    const nlohmann::json& s = lines[3]["summary"];
    CHECK(s["files"] == 3);
    CHECK(s["failed"] == 1);
    CHECK(s[c.counted] == (c.counted == "present" ? 1 : 2));
  }
  // One input: its line alone, as before (scripts parse it as one object).
  auto one = run(tool("wm-detect") + " --json --key k " + q(dir + "/m.obj"));
  CHECK(count_lines(one.out) == 1);
}

TEST_CASE("on a terminal a run of several inputs ends with one summary line") {
  const std::string dir = wmtest::temp_dir();
  REQUIRE(run(tool("wm-embed") + " -q --key k " + q(blob()) + " -o " + q(dir + "/m.obj")).status == 0);
  auto r = run("script -qec " +
               q(tool("wm-detect") + " --key k " + dir + "/m.obj " + blob() + " " + dir + "/none.obj") + " /dev/null");
  CHECK(r.out.find("wm-detect: 3 files, 1 present, 1 absent, 1 failed, ") != std::string::npos);
  // Not on a pipe.
  auto p = run(tool("wm-detect") + " --key k " + q(dir + "/m.obj") + " " + q(blob()));
  CHECK(p.err.empty());
}

TEST_CASE("cmake --install puts the man pages and completions where man and the shells find them") {
  const std::string prefix = wmtest::temp_dir();
  auto i = run("cmake --install " + q(WM_TOOL_DIR) + " --prefix " + q(prefix));
  CAPTURE(i.err);
  REQUIRE(i.status == 0);
  for (const char* t : kTools) {
    CAPTURE(t);
    CHECK(wmtest::file_exists(prefix + "/bin/" + t));
    CHECK(run("MANPATH=" + q(prefix + "/share/man") + " man -w " + t).out == prefix + "/share/man/man1/" + t + ".1\n");
    CHECK(run("man -l " + q(prefix + "/share/man/man1/" + std::string(t) + ".1")).status == 0);
    CHECK(wmtest::file_exists(prefix + "/share/bash-completion/completions/" + t));
    CHECK(wmtest::file_exists(prefix + "/share/zsh/site-functions/_" + std::string(t)));
  }
}

TEST_CASE("every tool reads and writes an OBJ whose comment lines end in a backslash (issue 15)") {
  // The sample with a comment ending in `\` just before its first `v` and one after a `g` just
  // before its first `f`: a reader or rewriter that took the backslash for a continuation would
  // swallow a vertex or a face (wm-attack reorder used to exit 5 on such a file).
  const std::string dir = wmtest::temp_dir();
  std::string obj;
  bool v_done = false, f_done = false;
  const std::vector<std::uint8_t> sample_bytes = wmtest::read_bytes(sample());
  std::istringstream lines(std::string(sample_bytes.begin(), sample_bytes.end()));
  for (std::string line; std::getline(lines, line);) {
    if (!v_done && line.rfind("v ", 0) == 0) obj += "# a comment that ends in a backslash \\\n", v_done = true;
    if (!f_done && line.rfind("f ", 0) == 0) obj += "g side # another one \\\n", f_done = true;
    obj += line + "\n";
  }
  REQUIRE((v_done && f_done));
  const std::string in = dir + "/c.obj";
  wmtest::write_text(in, obj);
  const wm::Document src = wm::read_document(sample_bytes, "cube_subd.obj");
  const std::string t = wmtest::tool("");
  // What each run must give: its exit status, and the OBJ it writes (read back) with the
  // input's connectivity (same), or any non-empty mesh (a topology attack or the remesher).
  enum class Out { none, same, mesh };
  struct Case {
    const char* what;
    std::string command;
    int status;
    Out out;
  };
  const std::string k = " --key k ", o = " -o " + q(dir + "/out.obj");
  std::vector<Case> all = {
      {"wm-normalize", t + "wm-normalize " + q(in) + " | " + t + "wm-analyze | " + t + "wm-synthesize" + o, 0,
       Out::same},
      {"wm-analyze", t + "wm-analyze " + q(in) + " | " + t + "wm-synthesize" + o, 0, Out::same},
      {"wm-analyze --info", t + "wm-analyze --info " + q(in), 0, Out::none},
      {"wm-synthesize", t + "wm-analyze " + q(in) + " | " + t + "wm-synthesize" + o, 0, Out::same},
      {"wm-embed", t + "wm-embed -q" + k + q(in) + o, 0, Out::same},
      {"wm-detect (unmarked)", t + "wm-detect" + k + q(in), 1, Out::none},
      {"wm-detect (marked)", t + "wm-embed -q" + k + q(in) + " | " + t + "wm-detect" + k, 0, Out::none},
      {"wm-compare", t + "wm-compare " + q(in) + " " + q(in), 0, Out::none},
      {"wm-remesh", t + "wm-remesh -q -J 1 " + q(in) + o, 0, Out::mesh},
  };
  // wm-attack: every attack, the position attacks (which patch the positions) and the topology
  // attacks (which rewrite the file).
  for (const char* a : {"noise --amplitude 0.01", "taubin", "laplacian", "quantize --bits 12", "rotate --x 10",
                        "scale --factor 2", "translate --by 1,2,3", "similarity --seed 2"})
    all.push_back({a, t + "wm-attack " + a + " " + q(in) + o, 0, Out::same});
  for (const char* a :
       {"crop --fraction 0.2", "reorder --seed 3", "subdivide --levels 1", "simplify --ratio 0.5", "draco"})
    all.push_back({a, t + "wm-attack " + a + " " + q(in) + o, 0, Out::mesh});
  for (const Case& c : all) {
    CAPTURE(c.what);
    std::remove((dir + "/out.obj").c_str());
    const auto r = run(c.command);
    CAPTURE(r.err);
    CHECK(r.status == c.status);
    CHECK(r.err.find("internal") == std::string::npos);
    if (c.out == Out::none) continue;
    REQUIRE(wmtest::file_exists(dir + "/out.obj"));
    const wm::Document back = wm::read_document(wmtest::read_bytes(dir + "/out.obj"), "out.obj");
    if (c.out == Out::same) {
      CHECK(back.mesh.faces == src.mesh.faces);
      CHECK(back.mesh.num_vertices() == src.mesh.num_vertices());
    } else {
      CHECK(back.mesh.num_faces() > 0);
    }
    // The comment is carried (a rewriter may add a space after its backslash).
    const std::vector<std::uint8_t> bytes = wmtest::read_bytes(dir + "/out.obj");
    CHECK(std::string(bytes.begin(), bytes.end()).find("# a comment that ends in a backslash \\") != std::string::npos);
  }
}
