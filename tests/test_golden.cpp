// Golden compatibility (issue 17): files marked by release 0.1.0 with fixed keys must be detected
// by every later build with exactly the ρ, T and z that 0.1.0's detector printed. The files, keys,
// options and figures are in tests/golden/ (README.md says how they were made). A change of the
// watermarking map or of the detector that moves these figures must be explicit: a new map
// version, a new golden set, and a note in docs/reliability.md — never an edit of expected.jsonl
// alone.
#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace {

struct Golden {
  std::string file, key, options;
  bool detected = false;
  std::string z, rho, threshold;  // as 0.1.0 printed them (shortest round-trip digits)
  long n = 0;
};

std::vector<Golden> load_expected() {
  std::ifstream in(wmtest::source_dir() + "/tests/golden/expected.jsonl");
  REQUIRE_MESSAGE(in.good(), "tests/golden/expected.jsonl is missing");
  std::vector<Golden> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    auto j = nlohmann::json::parse(line);
    Golden g;
    g.file = j.at("file");
    g.key = j.at("key");
    g.options = j.at("options");
    g.detected = j.at("detected");
    g.z = j.at("z");
    g.rho = j.at("rho");
    g.threshold = j.at("threshold");
    g.n = j.at("n");
    out.push_back(g);
  }
  return out;
}

// The printed digits are the shortest that round-trip, so equal text means an equal double.
void check_same(const std::string& what, const std::string& expected, double got, const Golden& g) {
  double want = std::strtod(expected.c_str(), nullptr);
  char now[64];
  std::snprintf(now, sizeof now, "%.17g", got);
  INFO(g.file << " key " << g.key << ": " << what << " was " << expected << " in 0.1.0, now " << std::string(now));
  CHECK(got == want);
}

}  // namespace

TEST_CASE("golden: every file marked by 0.1.0 is detected with the same rho, T and z") {
  auto cases = load_expected();
  REQUIRE(cases.size() == 10);  // 5 files (OBJ, PLY, GLB, Draco GLB, .wmc) x (own key, wrong key)
  const std::string dir = wmtest::source_dir() + "/tests/golden/";
  for (const Golden& g : cases) {
    std::string key_file = wmtest::temp_dir() + "/key";
    wmtest::write_text(key_file, g.key + "\n");
    // 0.1.0 had one detector, the paper's feature |w| (--feature modulus since the residual
    // feature became the default): the same feature must give the same figures.
    auto r = wmtest::run(wmtest::tool("wm-detect") + " " + g.options + " --feature modulus --key-file '" + key_file +
                         "' --json '" + dir + g.file + "'");
    INFO(g.file << ": " << r.err);
    REQUIRE((r.status == 0 || r.status == 1));
    CHECK(r.status == (g.detected ? 0 : 1));
    auto j = nlohmann::json::parse(r.out);
    CHECK(j.at("detected").get<bool>() == g.detected);
    CHECK(j.at("n").get<long>() == g.n);
    check_same("z", g.z, j.at("z").get<double>(), g);
    check_same("rho", g.rho, j.at("rho").get<double>(), g);
    check_same("threshold", g.threshold, j.at("threshold").get<double>(), g);
  }
}
