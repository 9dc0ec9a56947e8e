// Faults and hostile input (issue 17, docs/reliability.md): the fuzz regressions replayed in the
// ordinary build, concurrent writers of one .gltf, and peak memory measured on real files and on
// resource bombs (child processes, getrusage).
#include <doctest/doctest.h>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cctype>
#include <filesystem>
#include <map>
#include <thread>

#include "targets.hpp"  // fuzz/targets.hpp: the bodies of the fuzz targets
#include "test_support.hpp"
#include "wm/document.hpp"

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

struct Child {
  int status = -1;      // exit status, or 128 + signal
  double peak_mib = 0;  // ru_maxrss of the child
  double seconds = 0;
};

Child wait_child(pid_t pid, std::chrono::steady_clock::time_point t0) {
  int status = 0;
  struct rusage ru {};
  REQUIRE(::wait4(pid, &status, 0, &ru) == pid);
  Child c;
  c.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  c.peak_mib = double(ru.ru_maxrss) / 1024.0;
  c.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return c;
}

// The exit status a tool would give for what f() throws: 0 if it returns, 3 on wm::InputError,
// 4 on wm::OutputError, 5 on anything else.
template <class F>
int exit_code_of(F&& f) {
  try {
    f();
    return 0;
  } catch (const wm::InputError&) {
    return 3;
  } catch (const wm::OutputError&) {
    return 4;
  } catch (...) {
    return 5;
  }
}

// f() in a forked child, its exit status exit_code_of(f). The child starts with this process's
// resident pages: see baseline_mib().
template <class F>
Child forked(F&& f) {
  std::fflush(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const int code = exit_code_of(f);
    std::fflush(nullptr);
    ::_exit(code);
  }
  return wait_child(pid, t0);
}

// The peak of a forked child that does nothing: what forked() measures beyond it is f's.
double baseline_mib() {
  return forked([] {}).peak_mib;
}

// A program run without a shell (its own peak, not a shell's), stdout and stderr to /dev/null.
Child executed(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  std::fflush(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::dup2(null, 2);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  return wait_child(pid, t0);
}

std::string fuzz_dir() { return wmtest::source_dir() + "/fuzz/regressions"; }

// Under AddressSanitizer (the sanitizer stage of .ci/run) peak memory includes its shadow memory
// and its quarantine of freed blocks: the figures are printed, the memory bounds not checked.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kMemoryMeasured = false;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kMemoryMeasured = false;
#else
constexpr bool kMemoryMeasured = true;
#endif
#else
constexpr bool kMemoryMeasured = true;
#endif

}  // namespace

// ---- fuzz regressions -------------------------------------------------------------------------

TEST_CASE(
    "fuzz regressions: every input of fuzz/regressions/TARGET/ passes its target's checks, in bounded time and memory") {
  namespace fs = std::filesystem;
  const double base = baseline_mib();
  std::size_t replayed = 0;
  for (const auto& dir : fs::directory_iterator(fuzz_dir())) {
    const std::string target = dir.path().filename().string();
    if (!dir.is_directory() || target == "open") continue;  // open/: findings not fixed yet
    for (const auto& file : fs::directory_iterator(dir.path())) {
      CAPTURE(file.path().string());
      const std::vector<std::uint8_t> bytes = wmtest::read_bytes(file.path().string());
      // A finding aborts the child (harness.hpp): status 134; an unknown target is 2.
      const Child c = forked([&] {
        if (!wmfuzz::run_target(target, bytes.data(), bytes.size())) ::_exit(2);
      });
      CHECK(c.status == 0);
      CHECK(c.seconds < 20);  // the fuzz runs' timeout is 25 s per input
      if (kMemoryMeasured) CHECK(c.peak_mib - base < 256);
      MESSAGE(target << "/" << file.path().filename().string() << ": " << c.seconds << " s, " << c.peak_mib - base
                     << " MiB above the test process");
      ++replayed;
    }
  }
  CHECK(replayed >=
        12);  // obj (3), draco (2), gltf (1), glb (1), meshopt (2), chain_ply (1), ply (2), and what later runs add
}

// ---- concurrent writers of one .gltf ----------------------------------------------------------

namespace {

// Names in `dir` of the staged (not yet published) main files of wm-attack runs writing in.gltf.
std::size_t staged_gltf(const std::string& dir) {
  std::size_t n = 0;
  for (const std::string& name : wmtest::list_dir(dir))
    n += name.rfind(".in.gltf.wm-attack.", 0) == 0 && name.find(".tmp.") != std::string::npos;
  return n;
}

}  // namespace

// A .gltf and its .bin are renamed into place one after the other; a writer publishes them under
// an exclusive flock(2) of the folder (tools/cli_output.cpp). The test takes that lock itself
// while 8 writers run: each must stage its files and wait, publishing nothing; released
// together, the 8 race for the folder at the same instant, and the result must be one writer's
// .gltf with the same writer's .bin. Without the lock the writers publish while the test holds it
// (and, racing, mix their files): the test fails on every round.
TEST_CASE(
    "8 concurrent writers of one .gltf: each waits for the folder's lock, released together, one consistent result") {
  const std::string dir = wmtest::temp_dir(), race = dir + "/race";
  const std::string attack = wmtest::tool("wm-attack");
  REQUIRE(
      wmtest::run(attack + " reorder " + q(wmtest::source_dir() + "/data/cube_subd.obj") + " -o " + q(dir + "/in.glb"))
          .status == 0);
  REQUIRE(wmtest::run(attack + " reorder " + q(dir + "/in.glb") + " -o " + q(dir + "/in.gltf")).status == 0);
  REQUIRE(wmtest::file_exists(dir + "/in.bin"));
  auto writer = [&](int seed, const std::string& out) {
    return attack + " noise --amplitude 0.1 --seed " + std::to_string(seed) + " " + q(dir + "/in.gltf") +
           " --out-dir " + q(out) + " --threads 1";
  };
  // What each seed writes when alone.
  std::vector<std::pair<std::vector<std::uint8_t>, std::vector<std::uint8_t>>> alone;
  for (int s = 0; s < 8; ++s) {
    const std::string d = dir + "/alone" + std::to_string(s);
    REQUIRE(wmtest::run(writer(s, d)).status == 0);
    REQUIRE(wmtest::list_dir(d) == std::vector<std::string>{"in.gltf", "in_1.bin"});  // in.bin is the input's
    alone.emplace_back(wmtest::read_bytes(d + "/in.gltf"), wmtest::read_bytes(d + "/in_1.bin"));
  }
  REQUIRE(wmtest::run("mkdir " + q(race)).status == 0);
  std::string script;
  for (int s = 0; s < 8; ++s) script += writer(s, race) + " &\n";
  std::vector<std::uint8_t> before;  // race/in.gltf before the round (none in the first)
  for (int round = 0; round < 3; ++round) {
    CAPTURE(round);
    // 1. The folder locked as a writer would lock it (O_CLOEXEC: the writers do not inherit it).
    const int lock = ::open(race.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    REQUIRE(lock >= 0);
    REQUIRE(::flock(lock, LOCK_EX) == 0);
    std::atomic<bool> done{false};
    wmtest::RunResult result{};
    std::thread writers([&] {
      result = wmtest::run(script + "wait");
      done = true;
    });
    // 2. Every writer stages its files and waits; nothing is published meanwhile.
    std::size_t staged = 0;
    for (int i = 0; i < 3000 && !done && (staged = staged_gltf(race)) < 8; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    CHECK(staged == 8);
    CHECK(!done);
    if (before.empty()) CHECK(!wmtest::file_exists(race + "/in.gltf"));
    else CHECK(wmtest::read_bytes(race + "/in.gltf") == before);
    // 3. Released together: one writer's .gltf with the same writer's .bin.
    ::close(lock);
    writers.join();
    REQUIRE(result.status == 0);
    const auto gltf = wmtest::read_bytes(race + "/in.gltf"), bin = wmtest::read_bytes(race + "/in_1.bin");
    bool consistent = false;
    for (const auto& a : alone) consistent = consistent || (a.first == gltf && a.second == bin);
    CHECK(consistent);
    CHECK(wmtest::list_dir(race) == std::vector<std::string>{"in.gltf", "in_1.bin"});
    before = gltf;
  }
}

// ---- peak memory, measured ----------------------------------------------------------------------

namespace {

struct Sample {
  std::string format, path;
};

// blob.obj (2.9 MB, 40,962 vertices, 81,920 faces) in every format the readers know: written by
// the tools, and by gltf-transform for Draco and meshopt when the npm packages are installed.
std::vector<Sample> blob_in_every_format(const std::string& dir) {
  const std::string blob = wmtest::source_dir() + "/data/blob.obj", attack = wmtest::tool("wm-attack");
  std::vector<Sample> s = {{"OBJ", blob}};
  for (const char* ext : {"ply", "off", "stl", "glb", "gltf"}) {
    const std::string out = dir + "/blob." + ext;
    REQUIRE(wmtest::run(attack + " -q reorder " + q(blob) + " -o " + q(out)).status == 0);
    std::string name = ext;
    for (char& c : name) c = char(std::toupper(c));
    s.push_back({name == "GLTF" ? "glTF" : name, out});
  }
  REQUIRE(wmtest::run(wmtest::tool("wm-analyze") + " " + q(blob) + " -o " + q(dir + "/blob.wmc")).status == 0);
  s.push_back({"wmc", dir + "/blob.wmc"});
  const std::string gt = wmtest::source_dir() + "/node_modules/.bin/gltf-transform";
  if (wmtest::file_exists(gt)) {
    const std::string node = wmtest::node_binary() + " " + q(gt);
    REQUIRE(wmtest::run(node + " draco " + q(dir + "/blob.glb") + " " + q(dir + "/draco.glb")).status == 0);
    REQUIRE(wmtest::run(node + " meshopt " + q(dir + "/blob.glb") + " " + q(dir + "/meshopt.glb")).status == 0);
    s.push_back({"Draco GLB", dir + "/draco.glb"});
    s.push_back({"meshopt GLB", dir + "/meshopt.glb"});
  } else {
    MESSAGE("gltf-transform is not installed (npm ci): Draco and meshopt not measured");
  }
  return s;
}

// The bytes a document holds: the file and, for a .gltf, its buffers.
double input_mib(const Sample& s) {
  double bytes = double(std::filesystem::file_size(s.path));
  const std::string bin = s.path.substr(0, s.path.rfind('.')) + ".bin";
  if (s.format == "glTF" && wmtest::file_exists(bin)) bytes += double(std::filesystem::file_size(bin));
  return bytes / (1024.0 * 1024.0);
}

}  // namespace

// What any read takes beyond the test process whatever the input (the heap's arenas, the
// readers' tables): measured 2.6 to 3.1 MiB on the fuzz regressions of a few hundred bytes.
constexpr double kFixedMib = 4;

// docs/reliability.md "Peak memory": the multiples stated there are these measurements', rounded
// up; the bounds below are those figures. A compressed file (Draco, meshopt) is bounded per face
// it decodes to, since the decoded size, not the compressed one, is what the reader holds (the
// faces per byte of a compressed stream are capped before decoding: io/gltf/draco.cpp, meshopt.cpp).
TEST_CASE("peak memory: each reader and the marking chain within the documented multiple of the input size") {
  const std::string dir = wmtest::temp_dir();
  const double base = baseline_mib();
  struct Bound {
    double per_input_byte, per_face;
  };
  const std::map<std::string, Bound> bound = {{"OBJ", {4, 0}}, {"PLY", {4, 0}},         {"OFF", {4, 0}},
                                              {"STL", {4, 0}}, {"GLB", {8, 0}},         {"glTF", {10, 0}},
                                              {"wmc", {4, 0}}, {"Draco GLB", {0, 200}}, {"meshopt GLB", {0, 160}}};
  const double faces = double(wm::read_document_file(wmtest::source_dir() + "/data/blob.obj").mesh.num_faces());
  for (const Sample& s : blob_in_every_format(dir)) {
    CAPTURE(s.format);
    const Child c = forked([&] {
      if (s.format == "wmc") wm::read_wmc(wm::read_file_bytes(s.path), s.path);
      else wm::read_document_file(s.path);
    });
    REQUIRE(c.status == 0);
    const double used = c.peak_mib - base, size = input_mib(s);
    MESSAGE("read " << s.format << ": " << size << " MiB in, peak " << used << " MiB above the test process = "
                    << used / size << " x the input, " << used * 1024 * 1024 / faces << " bytes per face");
    const Bound& b = bound.at(s.format);
    if (kMemoryMeasured) CHECK(used <= b.per_input_byte * size + b.per_face * faces / (1024 * 1024) + kFixedMib);
  }
  // The chain, a process of its own: wm-embed reads, analyses, marks and writes the OBJ.
  const std::string blob = wmtest::source_dir() + "/data/blob.obj";
  const Child e =
      executed({wmtest::tool("wm-embed"), "-q", "--threads", "1", "--key", "k", blob, "-o", dir + "/marked.obj"});
  REQUIRE(e.status == 0);
  const double size = input_mib({"OBJ", blob});
  MESSAGE("wm-embed OBJ -> OBJ: " << size << " MiB in, peak " << e.peak_mib << " MiB = " << e.peak_mib / size
                                  << " x the input");
  if (kMemoryMeasured) CHECK(e.peak_mib <= 25 * size);
}

TEST_CASE("peak memory: resource bombs are refused in a few MiB") {
  const std::string dir = wmtest::temp_dir();
  // A 60-byte .gltf whose buffer is /dev/zero: refused before a byte is read.
  wmtest::write_text(dir + "/zero.gltf",
                     R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":4000000000,"uri":"/dev/zero"}]})");
  const Child z = executed({wmtest::tool("wm-analyze"), "--info", dir + "/zero.gltf"});
  CHECK(z.status == 3);
  if (kMemoryMeasured) CHECK(z.peak_mib < 32);
  MESSAGE("/dev/zero buffer URI: exit " << z.status << ", peak " << z.peak_mib << " MiB");
  // A 174-byte Draco stream of 28-bit positions: re-encoding it took 1 GB and 25 s in Draco's
  // encoder; refused before encoding (exit 4: the writer cannot store it).
  const std::vector<std::uint8_t> drc = wmtest::read_bytes(fuzz_dir() + "/draco/encode-28-bit-timeout.drc");
  wmtest::write_bytes(dir + "/bits28.glb", wmfuzz::glb_around(drc.data() + 8, drc.size() - 8, wmfuzz::le32(drc.data()),
                                                              wmfuzz::le32(drc.data() + 4)));
  const Child d =
      executed({wmtest::tool("wm-attack"), "scale", "--factor", "2", dir + "/bits28.glb", "-o", dir + "/out.glb"});
  CHECK(d.status == 4);
  if (kMemoryMeasured) CHECK(d.peak_mib < 64);
  CHECK(d.seconds < 5);
  CHECK(!wmtest::file_exists(dir + "/out.glb"));
  MESSAGE("28-bit Draco positions, re-encoded: exit " << d.status << ", peak " << d.peak_mib << " MiB, " << d.seconds
                                                      << " s");
}
