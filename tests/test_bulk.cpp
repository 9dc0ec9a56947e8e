// Bulk marking and real-world survival (docs/bulk.md, docs/robustness.md).
//
// 1. A semi-regular GLB (data/blob.obj) marked with wm-embed is run through the everyday glTF
//    tools of the npm packages @gltf-transform/cli and gltfpack (copy, weld, reorder, draco,
//    quantize, dedup, prune; gltfpack without simplification): wm-detect must find the mark in
//    every result. Settings that destroy it (8-bit positions) are measured too: they must be
//    reported as absent or unreadable, never crash.
// 2. wm-embed with many inputs: --out-dir keeps each input's name and format, a broken file is
//    one error line and the others are written, exit code 3, --json lines in input order.
// 3. Makefile.examples (scripts/wm-bulk): `mark` on a small library (names with spaces and
//    Unicode, a broken file, an unmarkable mesh, a file that is not a mesh): every file in OUT,
//    marks verified, the report and summary, incremental runs, the exit status; then `verify`;
//    and the same on every shared glTF asset with PREPARE=2.
// Every glTF a wm tool writes here goes through the Khronos validator: zero errors.
#include <doctest/doctest.h>

#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "test_support.hpp"
#include "wm/document.hpp"

namespace {

using wmtest::run;
using wmtest::tool;

std::string q(const std::string& s) { return "'" + s + "'"; }

std::string node() { return wmtest::node_binary(); }

// An npm command-line tool of package.json, run with node.
std::string npm_tool(const std::string& name) {
  const std::string bin = wmtest::source_dir() + "/node_modules/.bin/" + name;
  INFO(bin << " is missing: run `npm ci` in " << wmtest::source_dir());
  REQUIRE(wmtest::file_exists(bin));
  return node() + " " + q(bin);
}

// Khronos validator (tests/gltf_validate.mjs): number of errors per file.
std::map<std::string, int> validate(const std::vector<std::string>& files) {
  std::map<std::string, int> out;
  for (const auto& [file, v] : wmtest::validate_gltf(files)) {
    out[file] = v.errors;
    if (v.errors != 0) MESSAGE(file << ": " << *v.messages.begin());
  }
  return out;
}

void require_valid(const std::vector<std::string>& files) {
  for (const auto& [file, errors] : validate(files)) {
    INFO(file);
    CHECK(errors == 0);
  }
}

// data/blob.obj (semi-regular, 81,920 faces) as a plain GLB or glTF.
void write_blob(const std::string& path, wm::Format format) {
  wm::Document d = wm::read_document_file(wmtest::source_dir() + "/data/blob.obj");
  wmtest::write_bytes(path, wm::write_mesh(d.mesh, format).bytes);
}

struct Detection {
  int status = -1;
  bool detected = false;
  double z = 0.0;
  std::string err;
};

Detection detect(const std::string& file, const std::string& key) {
  auto r = run(tool("wm-detect") + " -q --json --key " + q(key) + " " + q(file));
  Detection d;
  d.status = r.status;
  d.err = r.err;
  if (!r.out.empty()) {
    auto j = nlohmann::json::parse(r.out.substr(0, r.out.find('\n')));
    d.detected = j.value("detected", false);  // a failure's line has "status":"error" and no verdict
    d.z = j["z"].is_number() ? j["z"].get<double>() : 0.0;
  }
  return d;
}

const char* kKey = "bulk test key";

}  // namespace

TEST_CASE("real-world tools: a marked GLB survives gltf-transform and gltfpack with default settings") {
  const std::string dir = wmtest::temp_dir();
  write_blob(dir + "/blob.glb", wm::Format::glb);
  REQUIRE(
      run(tool("wm-embed") + " -q --key " + q(kKey) + " " + q(dir + "/blob.glb") + " -o " + q(dir + "/m.glb")).status ==
      0);
  require_valid({dir + "/m.glb"});
  // Negative control: the unmarked file, and the marked one with another key.
  CHECK(detect(dir + "/blob.glb", kKey).status == 1);
  CHECK(detect(dir + "/m.glb", "another key").status == 1);
  Detection marked = detect(dir + "/m.glb", kKey);
  REQUIRE(marked.detected);
  MESSAGE("marked: z = " << marked.z);

  const std::string gt = npm_tool("gltf-transform"), gp = npm_tool("gltfpack");
  const std::string in = q(dir + "/m.glb");
  struct Case {
    std::string name, command;
    bool must_change;  // the tool rewrites the geometry (so that the test would notice a no-op)
  };
  std::vector<Case> cases = {
      {"copy", gt + " copy " + in + " " + q(dir + "/copy.glb"), false},
      {"weld", gt + " weld " + in + " " + q(dir + "/weld.glb"), true},
      {"reorder", gt + " reorder " + in + " " + q(dir + "/reorder.glb"), true},
      {"draco", gt + " draco " + in + " " + q(dir + "/draco.glb"), true},
      {"quantize", gt + " quantize " + in + " " + q(dir + "/quantize.glb"), true},
      {"dedup", gt + " dedup " + in + " " + q(dir + "/dedup.glb"), false},
      {"prune", gt + " prune " + in + " " + q(dir + "/prune.glb"), false},
      // gltfpack without -si: no simplification; its defaults quantize positions to 14 bits
      // (KHR_mesh_quantization), reorder vertices and faces for the GPU caches.
      {"gltfpack", gp + " -i " + in + " -o " + q(dir + "/gltfpack.glb"), true},
  };
  const auto original = wmtest::read_bytes(dir + "/m.glb");
  for (const Case& c : cases) {
    INFO(c.name);
    auto r = run(c.command);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    const std::string out = dir + "/" + c.name + ".glb";
    REQUIRE(wmtest::file_exists(out));
    if (c.must_change) CHECK(wmtest::read_bytes(out) != original);
    Detection d = detect(out, kKey);
    INFO(d.err);
    CHECK(d.status == 0);
    CHECK(d.detected);
    MESSAGE(c.name << ": detected " << d.detected << ", z = " << d.z);
  }
}

TEST_CASE(
    "real-world tools: coarse position quantization destroys the mark, reported as absent or unreadable (never a crash)") {
  const std::string dir = wmtest::temp_dir();
  write_blob(dir + "/blob.glb", wm::Format::glb);
  REQUIRE(
      run(tool("wm-embed") + " -q --key " + q(kKey) + " " + q(dir + "/blob.glb") + " -o " + q(dir + "/m.glb")).status ==
      0);
  const std::string gt = npm_tool("gltf-transform"), gp = npm_tool("gltfpack");
  const std::string in = q(dir + "/m.glb");
  struct Case {
    std::string name, command;
    bool survives;  // measured: docs/robustness.md
  };
  std::vector<Case> cases = {
      {"draco-qp10", gt + " draco --quantize-position 10 " + in + " " + q(dir + "/draco-qp10.glb"), true},
      {"draco-qp8", gt + " draco --quantize-position 8 " + in + " " + q(dir + "/draco-qp8.glb"), false},
      {"quantize-qp8", gt + " quantize --quantize-position 8 " + in + " " + q(dir + "/quantize-qp8.glb"), false},
      {"gltfpack-vp8", gp + " -vp 8 -i " + in + " -o " + q(dir + "/gltfpack-vp8.glb"), false},
  };
  for (const Case& c : cases) {
    INFO(c.name);
    auto r = run(c.command);
    INFO(r.out << r.err);
    REQUIRE(r.status == 0);
    Detection d = detect(dir + "/" + c.name + ".glb", kKey);
    INFO(d.err);
    MESSAGE(c.name << ": status " << d.status << ", detected " << d.detected << ", z = " << d.z << " " << d.err);
    if (c.survives) {
      CHECK(d.status == 0);
    } else {
      // 1 = absent, 3 = no longer semi-regular (vertices merged by the 8-bit grid).
      CHECK((d.status == 1 || d.status == 3));
      CHECK(!d.detected);
    }
  }
}

TEST_CASE("wm-embed --out-dir: names and formats kept, a broken file reported, the others written, JSON lines") {
  const std::string dir = wmtest::temp_dir();
  run("mkdir -p " + q(dir + "/in/sub"));
  write_blob(dir + "/in/a.glb", wm::Format::glb);
  // A .gltf with an external buffer b.bin (written by gltf-transform).
  auto conv = run(npm_tool("gltf-transform") + " copy " + q(dir + "/in/a.glb") + " " + q(dir + "/in/sub/b.gltf"));
  REQUIRE(conv.status == 0);
  REQUIRE(wmtest::file_exists(dir + "/in/sub/b.bin"));
  wmtest::write_bytes(dir + "/in/c.obj", wmtest::read_bytes(wmtest::source_dir() + "/data/blob.obj"));
  wmtest::write_text(dir + "/in/broken.glb", "glTF this is not a GLB");
  wmtest::write_text(dir + "/key.txt", "a bulk key\n");
  const std::string files = q(dir + "/in/a.glb") + " " + q(dir + "/in/broken.glb") + " " + q(dir + "/in/sub/b.gltf") +
                            " " + q(dir + "/in/c.obj");
  // The output folder does not exist yet: it is created.
  auto r = run(tool("wm-embed") + " --json --key-file " + q(dir + "/key.txt") + " --out-dir " + q(dir + "/marked/") +
               " " + files);
  INFO(r.err);
  CHECK(r.status == 3);
  // One error line for the broken file, naming it; no progress bar (stderr is not a terminal).
  std::size_t errors = 0;
  std::istringstream err(r.err);
  for (std::string line; std::getline(err, line);)
    if (line.rfind("wm-embed: error: ", 0) == 0) {
      ++errors;
      CHECK(line.find("broken.glb") != std::string::npos);
    }
  CHECK(errors == 1);
  CHECK(r.err.find('\r') == std::string::npos);
  CHECK(wmtest::list_dir(dir + "/marked") == std::vector<std::string>{"a.glb", "b.gltf", "b_1.bin", "c.obj"});
  // The new buffer is named after the output (b_1: the input already uses b.bin), not "out.bin".
  CHECK(wmtest::read_bytes(dir + "/marked/b.gltf").size() > 0);
  {
    auto text = wmtest::read_bytes(dir + "/marked/b.gltf");
    auto j = nlohmann::json::parse(std::string(text.begin(), text.end()));
    CHECK(j["buffers"][0]["uri"] == "b_1.bin");
  }

  // JSON: one line per input, in input order, then the summary line.
  std::vector<nlohmann::json> lines;
  std::istringstream out(r.out);
  for (std::string line; std::getline(out, line);) lines.push_back(nlohmann::json::parse(line));
  REQUIRE(lines.size() == 5);
  CHECK(lines[4]["summary"]["files"] == 4);
  CHECK(lines[4]["summary"]["marked"] == 3);
  CHECK(lines[4]["summary"]["failed"] == 1);
  lines.pop_back();
  const char* names[] = {"a.glb", "broken.glb", "b.gltf", "c.obj"};
  for (std::size_t i = 0; i < 4; ++i) {
    INFO(lines[i].dump());
    CHECK(lines[i]["file"].get<std::string>().find(names[i]) != std::string::npos);
    if (i == 1) {
      CHECK(lines[i]["status"] == "error");
      CHECK(lines[i]["exit_code"] == 3);
      CHECK(lines[i]["error"].get<std::string>().find("broken.glb") != std::string::npos);
      continue;
    }
    CHECK(lines[i]["status"] == "ok");
    CHECK(lines[i]["output"] == dir + "/marked/" + names[i]);
    CHECK(lines[i]["level"] == 5);
    CHECK(lines[i]["coefficients_marked"].get<int>() > 10000);
    CHECK(lines[i]["components_marked"] == 1);
    CHECK(lines[i]["components_skipped"] == 0);
    CHECK(!lines[i].contains("skipped_reason"));
    // MRMS of the marked file against its input (sampled): small but not zero.
    CHECK(lines[i]["mrms_samples"] == 20000);
    CHECK(lines[i]["mrms_percent"].get<double>() > 0.0);
    CHECK(lines[i]["mrms_percent"].get<double>() < 0.05);
  }
  // The same figure as wm-compare (200,000 samples) to within sampling noise.
  {
    auto c = run(tool("wm-compare") + " --json " + q(dir + "/in/a.glb") + " " + q(dir + "/marked/a.glb"));
    INFO(c.out << c.err);
    REQUIRE(c.status == 0);
    auto j = nlohmann::json::parse(c.out.substr(0, c.out.find('\n')));
    REQUIRE(j.contains("mrms_percent"));
    CHECK(lines[0]["mrms_percent"].get<double>() == doctest::Approx(j["mrms_percent"].get<double>()).epsilon(0.05));
  }
  CHECK(lines[0]["format"] == "glb");
  CHECK(lines[2]["format"] == "gltf");
  CHECK(lines[3]["format"] == "obj");

  require_valid({dir + "/marked/a.glb", dir + "/marked/b.gltf"});
  for (const char* f : {"a.glb", "b.gltf", "c.obj"}) {
    INFO(f);
    CHECK(detect(dir + "/marked/" + f, "a bulk key").detected);
  }

  // --format still wins over the input's format; two inputs with the same output name are refused.
  r = run(tool("wm-embed") + " -q --key k --format ply --out-dir " + q(dir + "/ply") + " " + q(dir + "/in/a.glb"));
  CHECK(r.status == 0);
  CHECK(wmtest::list_dir(dir + "/ply") == std::vector<std::string>{"a.ply"});
  wmtest::write_bytes(dir + "/in/sub/a.glb", wmtest::read_bytes(dir + "/in/a.glb"));
  r = run(tool("wm-embed") + " -q --key k --out-dir " + q(dir + "/dup") + " " + q(dir + "/in/a.glb") + " " +
          q(dir + "/in/sub/a.glb"));
  CHECK(r.status == 2);
  CHECK(r.err.find("would both be written") != std::string::npos);
  // A component too small for the level is skipped, and the JSON says why.
  {
    wm::Mesh m = wm::read_document_file(wmtest::source_dir() + "/data/blob.obj").mesh;
    wm::Mesh ico = wmtest::icosahedron();
    for (int k = 0; k < 3; ++k) ico = wmtest::subdivide_midpoint_simple(ico);
    const auto base = std::uint32_t(m.positions.size() / 3);
    for (std::size_t v = 0; v < ico.positions.size(); ++v)
      m.positions.push_back(ico.positions[v] * 0.05 + (v % 3 == 0 ? 10.0 : 0.0));
    for (std::uint32_t f : ico.faces) m.faces.push_back(f + base);
    wmtest::write_bytes(dir + "/in/two.obj", wm::write_mesh(m, wm::Format::obj).bytes);
    r = run(tool("wm-embed") + " -q --json --level 0 --key k --out-dir " + q(dir + "/two") + " " +
            q(dir + "/in/two.obj"));
    INFO(r.err);
    REQUIRE(r.status == 0);
    auto j = nlohmann::json::parse(r.out);
    CHECK(j["components_marked"] == 1);
    CHECK(j["components_skipped"] == 1);
    CHECK(j["skipped_reason"] == "fewer than 64 coefficients in the pole band at level 0");
  }
  // On a terminal (script(1) gives the command a pseudo-terminal) a progress bar is drawn.
  r = run("script -qec " +
          q(tool("wm-embed") + " --key k --out-dir " + dir + "/tty " + dir + "/in/a.glb " + dir + "/in/c.obj") +
          " /dev/null");
  INFO(r.out);
  CHECK(r.status == 0);
  CHECK(r.out.find("] 2/2 files") != std::string::npos);
  CHECK(r.out.find('\r') != std::string::npos);
  // Several inputs without --out-dir: a usage error before anything is read.
  r = run(tool("wm-embed") + " -q --key k " + q(dir + "/in/a.glb") + " " + q(dir + "/in/c.obj"));
  CHECK(r.status == 2);
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);)
    if (!line.empty()) out.push_back(line);
  return out;
}

// The report of a `mark` run: one JSON object per mesh file, by relative path.
std::map<std::string, nlohmann::json> read_report(const std::string& path) {
  std::map<std::string, nlohmann::json> out;
  const auto bytes = wmtest::read_bytes(path);
  for (const auto& line : split_lines(std::string(bytes.begin(), bytes.end()))) {
    auto j = nlohmann::json::parse(line);
    out[j["file"].get<std::string>()] = j;
  }
  return out;
}

bool same_file(const std::string& a, const std::string& b) { return run("cmp -s " + q(a) + " " + q(b)).status == 0; }

std::string bulk_make() {
  return "make --no-print-directory -f " + q(wmtest::source_dir() + "/Makefile.examples") + " WM_BIN=" + q(tool(""));
}

TEST_CASE(
    "Makefile.examples mark: every file in OUT (marked, passed through or copied), verified, reported, incremental") {
  const std::string dir = wmtest::temp_dir();
  const std::string lib = dir + "/library", out = dir + "/marked";
  run("mkdir -p " + q(lib + "/cars/old ones") + " " + q(lib + "/props/Ünïcødé") + " " + q(lib + "/broken"));
  write_blob(lib + "/cars/blob.glb", wm::Format::glb);
  write_blob(lib + "/cars/old ones/blob 2.glb", wm::Format::glb);
  write_blob(lib + "/props/Ünïcødé/blob3.gltf", wm::Format::gltf);
  wmtest::write_text(lib + "/props/quad.obj",
                     "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n");  // not semi-regular
  wmtest::write_text(lib + "/broken/bad.glb", "not a glTF at all");
  wmtest::write_text(lib + "/props/readme.txt", "not a model");
  wmtest::write_text(dir + "/key.txt", "library key\n");
  const std::string make = bulk_make() + " KEY_FILE=" + q(dir + "/key.txt");
  const std::string mark = make + " -j2 mark LIBRARY=" + q(lib) + " OUT=" + q(out);
  const std::vector<std::string> marked = {"cars/blob.glb", "cars/old ones/blob 2.glb", "props/Ünïcødé/blob3.gltf"};
  const std::vector<std::string> passed = {"broken/bad.glb", "props/quad.obj"};

  auto r = run(mark);
  INFO(r.out << r.err);
  CHECK(r.status == 0);  // nothing failed that should not have: unmarkable files are passed through
  CHECK(r.out.find("mark: 5 files: 3 marked, 2 passed through, 0 failed; 1 other files copied") != std::string::npos);
  // The reasons, in words a user can act on.
  CHECK(r.out.find("not semi-regular") != std::string::npos);
  CHECK(r.out.find("what to do: prepare it: PREPARE=remesh") != std::string::npos);
  CHECK(r.out.find("not a mesh file") != std::string::npos);
  auto report = read_report(out + "/wm-report.jsonl");
  CHECK(report.size() == 5);
  for (const auto& f : marked) {
    INFO(f);
    REQUIRE(report.count(f) == 1);
    CHECK(report[f]["status"] == "marked");
    CHECK(report[f]["verified"] == true);
    CHECK(report[f]["z_verify"].get<double>() > report[f]["z_needed"].get<double>());
    CHECK(report[f]["bytes_out"].get<double>() > 0);
    Detection mine = detect(out + "/" + f, "library key");  // the key file without its newline
    CHECK(mine.detected);
    Detection other = detect(out + "/" + f, "another key");
    CHECK(!other.detected);
  }
  for (const auto& f : passed) {
    INFO(f);
    CHECK(report[f]["status"] == "passed");
    CHECK(report[f]["identical"] == true);
    CHECK(same_file(lib + "/" + f, out + "/" + f));
  }
  CHECK(same_file(lib + "/props/readme.txt", out + "/props/readme.txt"));
  CHECK(wmtest::list_dir(out + "/props") == std::vector<std::string>{"quad.obj", "readme.txt", "Ünïcødé"});
  require_valid({out + "/cars/blob.glb", out + "/cars/old ones/blob 2.glb", out + "/props/Ünïcødé/blob3.gltf"});

  // Incremental: a second run redoes nothing; a touched input is redone, alone; new options redo all.
  r = run(mark);
  CHECK(r.out.find("; 0 redone in") != std::string::npos);
  run("touch " + q(lib + "/cars/old ones/blob 2.glb"));
  r = run(mark);
  CHECK(r.out.find("; 1 redone in") != std::string::npos);
  CHECK(r.err.find("marked  cars/old ones/blob 2.glb") != std::string::npos);
  r = run(mark + " EMBED_FLAGS='--mrms 0.01'");
  CHECK(r.out.find("; 5 redone in") != std::string::npos);

  // Something that should not fail makes `mark` fail: here the verification cannot run.
  r = run(mark + " DETECT_FLAGS='--level 9'");
  CHECK(r.status != 0);
  CHECK(r.out.find("3 marked") == std::string::npos);
  CHECK(r.out.find("the written file cannot be read back") != std::string::npos);

  // OUT must not be LIBRARY or inside it: refused before anything is written.
  r = run(make + " mark LIBRARY=" + q(lib) + " OUT=" + q(lib + "/marked"));
  CHECK(r.status != 0);
  CHECK(r.err.find("must not be the library or inside it") != std::string::npos);
  CHECK(!wmtest::file_exists(lib + "/marked"));
  r = run(make + " mark LIBRARY=" + q(lib) + " OUT=" + q(lib));
  CHECK(r.status != 0);

  // verify: one row per mesh file with the verdict (an unreadable file, or one that is not
  // semi-regular, is an error row); the unmarked library: absent.
  run(mark);
  r = run(make + " verify SUSPECTS=" + q(out));
  INFO(r.out << r.err);
  CHECK(r.status == 0);
  CHECK(r.out.find("verify: 5 files: 3 present, 0 absent, 2 errors") != std::string::npos);
  r = run(make + " verify SUSPECTS=" + q(lib));
  CHECK(r.out.find("verify: 5 files: 0 present, 3 absent, 2 errors") != std::string::npos);
}

// The test library: every glTF asset of ../shared/data, in subfolders whose names have spaces
// and Unicode, marked with PREPARE=2 (two midpoint splits: the input becomes the base mesh).
// Every file ends in OUT; every mark that is verified is found with the key and not with
// another; passed-through files are byte-identical; the outputs are valid glTF. The shapes
// with rotational symmetry (DenseSphere, ShapeCollection: spheres, a torus, a cylinder) are
// found again through their base frame (docs/normalize.md "Continuous symmetries"), so no file
// fails and `mark` exits 0.
TEST_CASE("Makefile.examples PREPARE=2 on every shared glTF asset: each file in OUT, marks verified, report, valid") {
  REQUIRE_MESSAGE(wmtest::have_shared_data(), "shared data missing: " << wmtest::shared_data());
  const std::string dir = wmtest::temp_dir();
  const std::string lib = dir + "/library", out = dir + "/marked";
  run("mkdir -p " + q(lib));
  for (const char* d : {"gltf-draco-testdata", "gltf-transform-tests", "gltf-assimp-tests"}) {
    auto c = run("cp -r " + q(wmtest::shared_data() + "/" + d) + " " + q(lib + "/" + d + " (ünï)") +
                 " && chmod -R u+w " + q(lib));
    REQUIRE(c.status == 0);
  }
  wmtest::write_text(dir + "/key.txt", "prepared library key");
  auto r = run(bulk_make() + " KEY_FILE=" + q(dir + "/key.txt") + " mark LIBRARY=" + q(lib) + " OUT=" + q(out) +
               " PREPARE=2 -j2");
  INFO(r.out << r.err);
  MESSAGE(r.out);
  auto report = read_report(out + "/wm-report.jsonl");
  std::size_t meshes = 0;
  std::vector<std::string> outputs;
  for (const auto& f : split_lines(
           run("cd " + q(lib) + " && find . -type f \\( -name '*.glb' -o -name '*.gltf' \\) | sed 's|^\\./||'").out)) {
    INFO(f);
    ++meshes;
    REQUIRE(report.count(f) == 1);
    CHECK(wmtest::file_exists(out + "/" + f));
    const auto& rec = report[f];
    const std::string status = rec["status"];
    if (status == "passed") {
      CHECK(same_file(lib + "/" + f, out + "/" + f));
    } else if (status == "marked") {
      outputs.push_back(out + "/" + f);
      CHECK(rec["verified"] == true);
      CHECK(!detect(out + "/" + f, "another key").detected);
    } else {
      FAIL_CHECK(f << " failed: " << rec.dump());
    }
  }
  CHECK(meshes == report.size());
  CHECK(meshes >= 20);
  CHECK(outputs.size() >= 15);
  CHECK(r.status == 0);                                             // nothing failed, the symmetric shapes included
  CHECK(run("find " + q(out) + " -name '.wm-bulk*'").out.empty());  // no prepared or temporary file kept
  // The outputs add no validator error: some inputs have their own (Fox.gltf: byteStride on
  // animation buffer views, 127 errors), which a marked copy may keep but not add to.
  std::vector<std::string> inputs;
  for (const auto& o : outputs) inputs.push_back(lib + o.substr(out.size()));
  auto in_errors = validate(inputs);
  auto out_errors = validate(outputs);
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    INFO(outputs[i]);
    CHECK(out_errors[outputs[i]] <= in_errors[inputs[i]]);
  }
}

// render-compare's figure: "rmse R (0-255), pixels differing P %".
double render_rmse(const std::string& a, const std::string& b, const std::string& env = "") {
  auto r = run(env + " " + q(wmtest::source_dir() + "/scripts/render-compare") + " " + q(a) + " " + q(b));
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  double rmse = -1.0;
  REQUIRE(std::sscanf(r.out.c_str(), "rmse %lf", &rmse) == 1);
  return rmse;
}

// An Avocado-like asset: the Duck quantized by gltf-transform (KHR_mesh_quantization:
// normalized-integer positions, normals and UVs), prepared by two midpoint splits. The UVs of
// the new vertices must be interpolated (not copied from one endpoint): the prepared file renders
// like the input with the same fixed camera (f3d, textures on). Control: the same file rendered
// without its texture differs by far more, so the figure does see the texture.
TEST_CASE("Makefile.examples PREPARE on a quantized asset: renders like the input (fixed camera, image RMSE)") {
  REQUIRE_MESSAGE(wmtest::have_shared_data(), "shared data missing: " << wmtest::shared_data());
  REQUIRE_MESSAGE(run("command -v f3d && command -v xvfb-run").status == 0,
                  "f3d/xvfb-run missing: run pipelines/setup.sh");
  const std::string dir = wmtest::temp_dir();
  const std::string quantized = dir + "/duck-q.glb", prepared = dir + "/duck-q2.glb", marked = dir + "/duck-q2m.glb";
  auto r = run(npm_tool("gltf-transform") + " quantize " +
               q(wmtest::shared_data() + "/gltf-draco-testdata/Duck/glTF-Binary/Duck.glb") + " " + q(quantized));
  REQUIRE(r.status == 0);
  const auto bytes = wmtest::read_bytes(quantized);
  REQUIRE(std::string(bytes.begin(), bytes.end()).find("KHR_mesh_quantization") != std::string::npos);
  REQUIRE(run(tool("wm-attack") + " -q subdivide --scheme midpoint --levels 2 " + q(quantized) + " -o " + q(prepared))
              .status == 0);
  REQUIRE(run(tool("wm-embed") + " -q --key " + q(kKey) + " " + q(prepared) + " -o " + q(marked)).status == 0);
  const double prep = render_rmse(quantized, prepared);
  const double mark = render_rmse(quantized, marked);
  const double untextured = render_rmse(quantized, quantized, "F3D_FLAGS_B=--geometry-only");
  MESSAGE("image RMSE (0-255) against the quantized input: prepared " << prep << ", prepared and marked " << mark
                                                                      << ", the input without texture " << untextured);
  CHECK(prep < 0.5);
  CHECK(mark < 2.0);
  CHECK(untextured > 10.0);
  require_valid({prepared, marked});
}

TEST_CASE("real-world tools: a meshopt-compressed file (gltfpack -c) is read and the mark detected") {
  const std::string dir = wmtest::temp_dir();
  write_blob(dir + "/blob.glb", wm::Format::glb);
  REQUIRE(
      run(tool("wm-embed") + " -q --key " + q(kKey) + " " + q(dir + "/blob.glb") + " -o " + q(dir + "/m.glb")).status ==
      0);
  REQUIRE(run(npm_tool("gltfpack") + " -i " + q(dir + "/m.glb") + " -o " + q(dir + "/c.glb") + " -c").status == 0);
  Detection d = detect(dir + "/c.glb", kKey);
  INFO(d.err);
  CHECK(d.status == 0);
  CHECK(d.detected);
}
