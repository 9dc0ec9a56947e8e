// End-to-end tests of the tools: exit codes, error lines, atomic output, pipes (cli.md).
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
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
  r = run(tool("wm-normalize") + " " + q(dir + "/a.obj") + " " + q(dir + "/b.obj") + " --out-dir " + q(dir + "/deep/er/out"));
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
  std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
                    "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                    "end_header\n";
  expect_input_error("huge.ply", text(ply + std::string(64, '\0')), "");
  expect_input_error("huge.off", text("OFF\n4000000000 1 0\n0 0 0\n"), "");
}

TEST_CASE("bad input: truncated binary PLY, STL and GLB") {
  std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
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
  auto b = run(tool("wm-normalize") + " < " + q(dir + "/in.glb") + " | " + tool("wm-analyze") + " | " + tool("wm-embed") +
               " -q --key 'my key' | " + tool("wm-synthesize") + " > " + q(dir + "/pipe.glb"));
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
  REQUIRE(run(tool("wm-attack") + " chain 'rotate --x 22 --y 11' 'scale --factor 3.5' 'noise --amplitude 0.03 --seed 7' "
                                  "'taubin --iterations 1' " + q(dir + "/m.obj") + " -o " + q(dir + "/a.obj"))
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
             {{"KHR_draco_mesh_compression", {{"bufferView", 0}, {"attributes", {{"POSITION", dm.attribute(id)->unique_id()}}}}}}}}}}}}},
      {"accessors",
       {{{"componentType", 5126}, {"count", n}, {"type", "VEC3"}, {"min", {lo[0], lo[1], lo[2]}}, {"max", {hi[0], hi[1], hi[2]}}},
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
  REQUIRE(run(tool("wm-embed") + " -q --key k " + q(dir + "/blob_draco.glb") + " -o " + q(dir + "/marked.glb")).status == 0);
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
  REQUIRE(run(tool("wm-analyze") + " " + q(dir + "/m.wmc") + " | " + tool("wm-synthesize") + " > " + q(dir + "/r.obj")).status == 0);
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
  auto c = run(tool("wm-normalize") + " --out-dir " + q(dir + "/od") + " " + q(dir + "/a/x.obj") + " " + q(dir + "/b/x.obj"));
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
  for (std::size_t i = 0; i < spot.positions.size(); ++i) both.positions.push_back(spot.positions[i] + (i % 3 == 0 ? 10.0 : 0.0));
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
  // The embedder reads its own band before synthesis; the detector re-normalizes the written
  // file: the two z agree to within the drift of the pose.
  CHECK(js["z"].get<double>() == doctest::Approx(jd["z"].get<double>()).epsilon(0.05));
  // z_needed is the default detector's threshold in z: its tests are the levels × frames.
  CHECK(js["z_needed"].get<double>() == doctest::Approx(wm::z_threshold(wm::bonferroni(1e-8, jd["tests"].get<std::size_t>()))));
  // A fortieth of the default strength leaves z ≈ 3.9, under the threshold: the warning says so
  // on stderr and in the JSON, and the file is still written (the user decides).
  auto weak = run(tool("wm-embed") + " --json --gamma 0.00001 --key k " + q(blob) + " -o " + q(dir + "/weak.obj"));
  REQUIRE(weak.status == 0);
  auto jw = nlohmann::json::parse(weak.out);
  CHECK(jw["z"].get<double>() < jw["z_needed"].get<double>() + 2);
  CHECK(weak.err.find("warning: " + blob + ": weak mark: z = ") != std::string::npos);
  REQUIRE(jw["warnings"].size() == 1);
  CHECK(jw["warnings"][0].get<std::string>().rfind("weak mark", 0) == 0);
  CHECK(wmtest::file_exists(dir + "/weak.obj"));
}
