// Bulk marking and real-world survival (docs/bulk.md, docs/robustness.md).
//
// 1. A semi-regular GLB (data/blob.obj) marked with wm-embed is run through the everyday glTF
//    tools of the npm packages @gltf-transform/cli and gltfpack (copy, weld, reorder, draco,
//    quantize, dedup, prune; gltfpack without simplification): wm-detect must find the mark in
//    every result. Settings that destroy it (8-bit positions) are measured too: they must be
//    reported as absent or unreadable, never crash.
// 2. wm-embed with many inputs: --out-dir keeps each input's name and format, a broken file is
//    one error line and the others are written, exit code 3, --json lines in input order.
// 3. Makefile.examples: `mark` on a small library with subfolders and one broken file (relative
//    paths kept, incremental, -j8, a summary), then `verify`.
// Every glTF a wm tool writes here goes through the Khronos validator: zero errors.
#include <doctest/doctest.h>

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
  REQUIRE(run(tool("wm-embed") + " -q --key " + q(kKey) + " " + q(dir + "/blob.glb") + " -o " + q(dir + "/m.glb")).status == 0);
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

TEST_CASE("real-world tools: coarse position quantization destroys the mark, reported as absent or unreadable (never a crash)") {
  const std::string dir = wmtest::temp_dir();
  write_blob(dir + "/blob.glb", wm::Format::glb);
  REQUIRE(run(tool("wm-embed") + " -q --key " + q(kKey) + " " + q(dir + "/blob.glb") + " -o " + q(dir + "/m.glb")).status == 0);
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
  auto r = run(tool("wm-embed") + " --json --key-file " + q(dir + "/key.txt") + " --out-dir " + q(dir + "/marked/") + " " + files);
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
    r = run(tool("wm-embed") + " -q --json --level 0 --key k --out-dir " + q(dir + "/two") + " " + q(dir + "/in/two.obj"));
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

TEST_CASE("Makefile.examples: mark a library (relative paths, incremental, -j8, a broken file), then verify") {
  const std::string dir = wmtest::temp_dir();
  const std::string lib = dir + "/library", out = dir + "/marked";
  run("mkdir -p " + q(lib + "/cars/old") + " " + q(lib + "/props") + " " + q(lib + "/broken"));
  write_blob(lib + "/cars/blob.glb", wm::Format::glb);
  write_blob(lib + "/cars/old/blob2.glb", wm::Format::glb);
  write_blob(lib + "/props/blob3.gltf", wm::Format::gltf);
  wmtest::write_text(lib + "/broken/bad.glb", "not a glTF at all");
  wmtest::write_text(lib + "/props/readme.txt", "not a model");
  wmtest::write_text(dir + "/key.txt", "library key\n");
  const std::string make = "make --no-print-directory -f " + q(wmtest::source_dir() + "/Makefile.examples") +
                           " WM_BIN=" + q(tool("")) + " KEY_FILE=" + q(dir + "/key.txt");
  const std::string mark = make + " -j8 mark LIBRARY=" + q(lib) + " OUT=" + q(out);

  auto r = run(mark);
  INFO(r.out << r.err);
  CHECK(r.status != 0);  // one file failed
  CHECK(wmtest::file_exists(out + "/cars/blob.glb"));
  CHECK(wmtest::file_exists(out + "/cars/old/blob2.glb"));
  CHECK(wmtest::file_exists(out + "/props/blob3.gltf"));
  CHECK(!wmtest::file_exists(out + "/broken/bad.glb"));
  CHECK(!wmtest::file_exists(out + "/props/readme.txt"));
  CHECK(r.err.find("broken/bad.glb") != std::string::npos);
  CHECK(r.out.find("4 files: 3 marked, 1 failed") != std::string::npos);
  require_valid({out + "/cars/blob.glb", out + "/cars/old/blob2.glb", out + "/props/blob3.gltf"});

  // Incremental: nothing is marked again but the failing file (reported again); an output older
  // than its input is remade.
  r = run(mark);
  CHECK(r.out.find("marked  ") == std::string::npos);
  CHECK(r.err.find("broken/bad.glb") != std::string::npos);
  run("touch -d '2000-01-01' " + q(out + "/cars/old/blob2.glb"));
  r = run(mark);
  CHECK(r.out.find("marked  cars/old/blob2.glb") != std::string::npos);
  CHECK(r.out.find("marked  cars/blob.glb") == std::string::npos);
  // Once the broken file is repaired, everything is marked and make succeeds.
  write_blob(lib + "/broken/bad.glb", wm::Format::glb);
  r = run(mark);
  CHECK(r.status == 0);
  CHECK(r.out.find("4 files: 4 marked, 0 failed") != std::string::npos);

  // OUT inside LIBRARY is refused (the marked files would be sources of the next run).
  r = run(make + " mark LIBRARY=" + q(lib) + " OUT=" + q(lib + "/marked"));
  CHECK(r.status != 0);
  CHECK(r.err.find("must not be LIBRARY or inside it") != std::string::npos);
  CHECK(!wmtest::file_exists(lib + "/marked"));

  // verify: one row per file, with the verdict.
  r = run(make + " verify SUSPECTS=" + q(out));
  INFO(r.out << r.err);
  CHECK(r.status == 0);
  std::size_t present = 0;
  std::istringstream rows(r.out);
  for (std::string line; std::getline(rows, line);)
    if (line.rfind("present", 0) == 0) ++present;
  CHECK(present == 4);
  CHECK(r.out.find("4 files: 4 present, 0 absent, 0 errors") != std::string::npos);
  // The unmarked library: absent, and a file that is not a mesh is an error row.
  wmtest::write_text(lib + "/props/junk.glb", "junk");
  r = run(make + " verify SUSPECTS=" + q(lib));
  CHECK(r.out.find("5 files: 0 present, 4 absent, 1 errors") != std::string::npos);
}

// Real glTF assets of /work/shared/data are not semi-regular: Makefile.examples PREPARE=3 makes
// each one semi-regular first (wm-attack subdivide --scheme midpoint --levels 3, the input as the
// base mesh), then marks it. TwoSidedPlane (2 triangles → 128 at level 3) has fewer than 64
// coefficients in the pole band at every level: it must be reported as failed, and the others
// marked. ShapeCollection.glb is left out: it is marked but not detected, its shapes (sphere,
// cube, torus…) having no unique principal axes, so no stable normalized frame (docs/bulk.md).
TEST_CASE("Makefile.examples PREPARE=3: real glTF assets prepared by subdivision, marked, detected, valid") {
  REQUIRE_MESSAGE(wmtest::have_shared_data(), "shared data missing: " << wmtest::shared_data());
  const std::string data = wmtest::shared_data() + "/gltf-draco-testdata";
  const std::string dir = wmtest::temp_dir();
  const std::string lib = dir + "/library", out = dir + "/marked";
  run("mkdir -p " + q(lib + "/animals/ducks") + " " + q(lib + "/vehicles") + " " + q(lib + "/basic"));
  auto copy = [&](const std::string& from, const std::string& to_dir) {
    auto r = run("cp " + q(data + "/" + from) + " " + q(to_dir + "/"));
    INFO(from);
    REQUIRE(r.status == 0);
  };
  copy("Duck/glTF-Binary/Duck.glb", lib + "/animals");
  for (const char* f : {"Duck.gltf", "Duck0.bin", "DuckCM.png"}) copy(std::string("Duck/glTF/") + f, lib + "/animals/ducks");
  for (const char* f : {"CesiumMilkTruck.gltf", "CesiumMilkTruck0.bin", "CesiumMilkTruck.png"})
    copy(std::string("CesiumMilkTruck/glTF/") + f, lib + "/vehicles");
  copy("Box/glTF-Binary/Box.glb", lib + "/basic");
  for (const char* f : {"AnimatedMorphCube.gltf", "AnimatedMorphCube.bin"}) copy(std::string("AnimatedMorphCube/glTF/") + f, lib + "/basic");
  for (const char* f : {"TwoSidedPlane.gltf", "TwoSidedPlane.bin", "TwoSidedPlane_BaseColor.png",
                        "TwoSidedPlane_MetallicRoughness.png", "TwoSidedPlane_Normal.png"})
    copy(std::string("TwoSidedPlane/glTF/") + f, lib + "/basic");
  wmtest::write_text(dir + "/key.txt", "prepared library key");
  const std::vector<std::string> marked = {"animals/Duck.glb", "animals/ducks/Duck.gltf", "vehicles/CesiumMilkTruck.gltf",
                                           "basic/Box.glb", "basic/AnimatedMorphCube.gltf"};

  auto r = run("make --no-print-directory -f " + q(wmtest::source_dir() + "/Makefile.examples") + " WM_BIN=" +
               q(tool("")) + " KEY_FILE=" + q(dir + "/key.txt") + " mark LIBRARY=" + q(lib) + " OUT=" + q(out) +
               " PREPARE=3 -j4");
  INFO(r.out << r.err);
  // The plane cannot be marked: reported (naming the library file, not the temporary prepared
  // one), its error kept, no output, make fails at the end, and the others are marked.
  CHECK(r.status != 0);
  CHECK(r.out.find("6 files: 5 marked, 1 failed") != std::string::npos);
  CHECK(r.err.find("FAILED  basic/TwoSidedPlane.gltf: " + lib + "/basic/TwoSidedPlane.gltf:level") != std::string::npos);
  CHECK(r.err.find("fewer than 64") != std::string::npos);
  CHECK(wmtest::file_exists(out + "/.wm-errors/basic/TwoSidedPlane.gltf.err"));
  CHECK(!wmtest::file_exists(out + "/basic/TwoSidedPlane.gltf"));
  for (const auto& f : marked) {
    INFO(f);
    CHECK(r.out.find("marked  " + f) != std::string::npos);
  }
  // Only the marked files and their buffers and images are in OUT: no prepared file is kept.
  CHECK(wmtest::list_dir(out + "/basic") == std::vector<std::string>{"AnimatedMorphCube.gltf", "AnimatedMorphCube_0_1.bin", "AnimatedMorphCube_1_1.bin", "Box.glb"});
  CHECK(wmtest::list_dir(out + "/vehicles") ==
        std::vector<std::string>{"CesiumMilkTruck.gltf", "CesiumMilkTruck.png", "CesiumMilkTruck_0_1.bin", "CesiumMilkTruck_1_1.bin"});

  std::vector<std::string> outputs;
  for (const auto& f : marked) {
    outputs.push_back(out + "/" + f);
    Detection d = detect(out + "/" + f, "prepared library key");
    INFO(f << ": " << d.err);
    CHECK(d.status == 0);
    CHECK(d.detected);
    MESSAGE(f << ": z = " << d.z);
    // The same file prepared but not marked: absent.
    const std::string prepared = dir + "/prepared-" + f.substr(f.find_last_of('/') + 1);
    auto p = run(tool("wm-attack") + " -q subdivide --scheme midpoint --levels 3 " + q(lib + "/" + f) + " -o " + q(prepared));
    REQUIRE(p.status == 0);
    Detection u = detect(prepared, "prepared library key");
    CHECK(u.status == 1);
    CHECK(!u.detected);
  }
  require_valid(outputs);
}

TEST_CASE("real-world tools: a meshopt-compressed file (gltfpack -c) is read and the mark detected") {
  const std::string dir = wmtest::temp_dir();
  write_blob(dir + "/blob.glb", wm::Format::glb);
  REQUIRE(run(tool("wm-embed") + " -q --key " + q(kKey) + " " + q(dir + "/blob.glb") + " -o " + q(dir + "/m.glb")).status == 0);
  REQUIRE(run(npm_tool("gltfpack") + " -i " + q(dir + "/m.glb") + " -o " + q(dir + "/c.glb") + " -c").status == 0);
  Detection d = detect(dir + "/c.glb", kKey);
  INFO(d.err);
  CHECK(d.status == 0);
  CHECK(d.detected);
}
