// The experiments of pipelines/ (docs/results.md) in their reduced QUICK=1 form, one test case
// per Makefile.examples target, each run into its own folder. Besides "it ran and wrote its CSV
// and PNG", every case checks properties that the paper's claims and our detector's contract
// imply on the bundled meshes: a calibrated false-alarm rate, a miss rate that falls as P_f
// rises, a mark that weakens with the attack's strength, a cut read in absolute coordinates.
// The verdict of every row must agree with its own ρ and T.
#include <doctest/doctest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace {

using Row = std::map<std::string, std::string>;

std::string q(const std::string& s) { return "'" + s + "'"; }

// Runs one target of Makefile.examples with QUICK=1 into a fresh folder; returns the folder.
std::string run_experiment(const std::string& target) {
  const std::string dir = wmtest::temp_dir();
  const std::string embed = wmtest::tool("wm-embed");
  const std::string cmd = "make --no-print-directory -f " + q(wmtest::source_dir() + "/Makefile.examples") +
                          " QUICK=1 WM_BIN=" + q(embed.substr(0, embed.rfind('/'))) + " RESULTS=" + q(dir) + " " +
                          target;
  auto r = wmtest::run(cmd);
  INFO(cmd);
  INFO(r.err);
  REQUIRE(r.status == 0);
  return dir;
}

std::vector<Row> read_csv(const std::string& path) {
  std::ifstream in(path);
  REQUIRE_MESSAGE(in.good(), path << " was not written");
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) header.push_back(f);
  }
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    Row row;
    std::stringstream ss(line);
    std::string f;
    std::size_t i = 0;
    while (std::getline(ss, f, ',')) {
      if (i < header.size()) row[header[i]] = f;
      ++i;
    }
    REQUIRE_MESSAGE(i >= header.size() - 1, path << ": short row: " << line);
    rows.push_back(row);
  }
  REQUIRE_MESSAGE(!rows.empty(), path << " has no rows");
  return rows;
}

double num(const Row& r, const std::string& k) {
  auto it = r.find(k);
  REQUIRE_MESSAGE(it != r.end(), "no column " << k);
  return std::stod(it->second);  // "nan" parses as NaN
}

void check_png(const std::string& path) {
  auto b = wmtest::read_bytes(path);
  INFO(path);
  REQUIRE(b.size() > 1000);
  CHECK(b[1] == 'P');
  CHECK(b[2] == 'N');
  CHECK(b[3] == 'G');
}

// The decision is ρ > T: a row's verdict must follow from its own numbers.
void check_verdicts(const std::vector<Row>& rows) {
  for (const auto& r : rows) {
    double rho = num(r, "rho"), t = num(r, "threshold");
    if (std::isnan(rho)) {
      CHECK(r.at("detected") == "false");
      continue;
    }
    CHECK((r.at("detected") == "true") == (rho > t));
  }
}

const Row& find(const std::vector<Row>& rows, const std::map<std::string, std::string>& where) {
  for (const auto& r : rows) {
    bool ok = true;
    for (const auto& [k, v] : where) ok = ok && r.count(k) && r.at(k) == v;
    if (ok) return r;
  }
  FAIL("no row with the requested values");
  return rows.front();
}

}  // namespace

TEST_CASE("experiments QUICK: table2, false alarms over random keys stay near the target P_f") {
  auto dir = run_experiment("table2");
  auto rows = read_csv(dir + "/table2.csv");
  check_png(dir + "/table2.png");
  // blob and cube: levels 1-3 × two P_f × two features × two thresholds, and the combined test
  // of all levels × two P_f × two features.
  CHECK(rows.size() == 2 * (3 * 2 * 2 * 2 + 2 * 2));
  CHECK(find(rows, {{"mesh", "blob"}, {"level", "all"}, {"pf", "0.001"}, {"feature", "residual"}}).at("threshold") ==
        "exact");
  for (const auto& r : rows) {
    double pf = num(r, "pf"), keys = num(r, "keys"), rate = num(r, "rate");
    CHECK(keys == 500);
    CHECK(rate == doctest::Approx(num(r, "over") / keys));
    // Deterministic keys; a bound that a calibrated detector meets with room (3 P_f + 4σ).
    CHECK(rate <= 3 * pf + 4 * std::sqrt(pf / keys));
  }
  // Without shared cells the two thresholds are the same number.
  for (const auto& r : rows)
    if (r.at("n") == r.at("cells") && r.at("threshold") == "exact" && r.at("level") != "all")
      CHECK(find(rows, {{"mesh", r.at("mesh")},
                        {"level", r.at("level")},
                        {"pf", r.at("pf")},
                        {"threshold", "paper"},
                        {"feature", r.at("feature")}})
                .at("over") == r.at("over"));
}

TEST_CASE("experiments QUICK: roc, the miss rate falls as P_f rises, beside eq. 21") {
  auto dir = run_experiment("roc");
  check_png(dir + "/roc.png");
  auto cases = read_csv(dir + "/roc_cases.csv");
  REQUIRE(cases.size() == 1);  // the blob; the cube's 48 frames are left out
  CHECK(num(cases[0], "z_mean") == doctest::Approx(4).epsilon(0.4));
  CHECK(num(cases[0], "z_sd") == doctest::Approx(1).epsilon(0.5));
  auto curve = read_csv(dir + "/roc_curve.csv");
  CHECK(curve.size() == 33);
  for (std::size_t i = 1; i < curve.size(); ++i) {
    CHECK(num(curve[i], "pf") > num(curve[i - 1], "pf"));
    CHECK(num(curve[i], "miss_exact") <= num(curve[i - 1], "miss_exact"));
    CHECK(num(curve[i], "miss_theory") < num(curve[i - 1], "miss_theory"));
  }
  CHECK(num(curve.back(), "miss_exact") < num(curve.front(), "miss_exact"));
}

TEST_CASE("experiments QUICK: fig8, uniform noise weakens the mark, weak noise leaves it") {
  auto dir = run_experiment("fig8");
  check_png(dir + "/fig8.png");
  auto rows = read_csv(dir + "/fig8.csv");
  check_verdicts(rows);
  auto weak = find(rows, {{"mesh", "blob"}, {"level", "5"}, {"lmed_over_delta", "100"}});
  auto strong = find(rows, {{"mesh", "blob"}, {"level", "5"}, {"lmed_over_delta", "2"}});
  CHECK(weak.at("detected") == "true");
  CHECK(strong.at("detected") == "false");
  CHECK(num(weak, "z") > num(strong, "z") + 10);
  auto s = read_csv(dir + "/fig8_strongest.csv");
  // The residual feature (the default detector) reads blob l5 through noise of l_med/10; the
  // paper's modulus feature lost it beyond l_med/30 (docs/detection.md).
  CHECK(find(s, {{"mesh", "blob"}, {"level", "5"}}).at("strongest_lmed_over_delta") == "10");
}

TEST_CASE("experiments QUICK: fig10, Taubin smoothing lowers z step by step") {
  auto dir = run_experiment("fig10");
  check_png(dir + "/fig10.png");
  auto rows = read_csv(dir + "/fig10.csv");
  check_verdicts(rows);
  auto z0 = num(find(rows, {{"mesh", "blob"}, {"level", "5"}, {"iterations", "0"}}), "z");
  auto z1 = num(find(rows, {{"mesh", "blob"}, {"level", "5"}, {"iterations", "1"}}), "z");
  auto z4 = num(find(rows, {{"mesh", "blob"}, {"level", "5"}, {"iterations", "4"}}), "z");
  CHECK(z0 > 50);
  CHECK(z1 > 5.61);  // still detected after one iteration (τ(1e-8) = 5.61)
  CHECK(z4 < z1);
  CHECK(z1 < z0);
}

TEST_CASE("experiments QUICK: fig12, the combined attack gives numbers consistent with their verdicts") {
  auto dir = run_experiment("fig12");
  check_png(dir + "/fig12.png");
  auto rows = read_csv(dir + "/fig12.csv");
  check_verdicts(rows);
  CHECK(rows.size() == 3 * 2);  // blob l=3, blob l=5, cube l=3; two seeds
  for (const auto& r : rows) CHECK(std::isfinite(num(r, "z")));
  auto sum = read_csv(dir + "/fig12_summary.csv");
  CHECK(sum.size() == 3);
}

TEST_CASE("experiments QUICK: fig13, a cut is read in absolute coordinates, not after re-normalizing") {
  auto dir = run_experiment("fig13");
  check_png(dir + "/fig13.png");
  auto rows = read_csv(dir + "/fig13.csv");
  check_verdicts(rows);
  for (const char* f : {"0", "0.2", "0.4"})
    CHECK(find(rows, {{"mesh", "blob"}, {"level", "5"}, {"fraction", f}, {"mode", "no-normalize"}}).at("detected") ==
          "true");
  CHECK(find(rows, {{"mesh", "blob"}, {"level", "5"}, {"fraction", "0"}, {"mode", "normalize"}}).at("detected") ==
        "true");
  CHECK(find(rows, {{"mesh", "blob"}, {"level", "5"}, {"fraction", "0.2"}, {"mode", "normalize"}}).at("detected") ==
        "false");
  // The cut removes vertices and, with them, coefficients.
  CHECK(num(find(rows, {{"mesh", "blob"}, {"level", "5"}, {"fraction", "0.4"}, {"mode", "no-normalize"}}), "n") <
        num(find(rows, {{"mesh", "blob"}, {"level", "5"}, {"fraction", "0"}, {"mode", "no-normalize"}}), "n"));
}

TEST_CASE("experiments QUICK: table1, γ_max meets the MRMS budget, and renders are made") {
  auto dir = run_experiment("table1");
  check_png(dir + "/table1.png");
  auto rows = read_csv(dir + "/table1.csv");
  CHECK(rows.size() == 6);  // blob and cube, levels 1-3
  auto sweep = read_csv(dir + "/table1_sweep.csv");
  for (const auto& r : rows) {
    CAPTURE(r.at("mesh"));
    CAPTURE(r.at("level"));
    double g = num(r, "gamma_max");
    // Checked with 200,000 samples: within the budget up to the 20,000-sample noise of the search.
    CHECK(num(r, "mrms_percent_compare") <= 0.02 * 1.03);
    CHECK(num(r, "mrms_percent_compare") >= 0.02 * 0.8);
    // The sweep has a γ above γ_max that breaks the budget, and MRMS grows with γ.
    bool over = false;
    double last = -1;
    for (const auto& s : sweep) {
      if (s.at("mesh") != r.at("mesh") || s.at("level") != r.at("level")) continue;
      if (num(s, "gamma") > g && num(s, "mrms_percent") > 0.02) over = true;
      CHECK(num(s, "mrms_percent") > last);
      last = num(s, "mrms_percent");
    }
    CHECK(over);
  }
  // The finest level of the blob carries a mark that is found at γ_max.
  CHECK(find(rows, {{"mesh", "blob"}, {"level", "3"}}).at("detected") == "true");
  if (wmtest::run("command -v f3d && command -v xvfb-run").status == 0) check_png(dir + "/fig7_blob.png");
}

TEST_CASE("experiments QUICK: liris, the benchmark grid: invariances hold, simplification is unreadable") {
  auto dir = run_experiment("liris");
  check_png(dir + "/liris.png");
  auto rows = read_csv(dir + "/liris.csv");
  for (const char* mesh : {"blob", "cube"}) {
    CAPTURE(mesh);
    auto none = find(rows, {{"mesh", mesh}, {"attack", "none"}});
    CHECK(num(none, "rate") == 1);
    // Similarity, reorder and midpoint subdivision leave the detector's input unchanged up to
    // the last bits of the normalized frame, and the residual feature takes every neighbour tied
    // at the k-th distance (the cube's regular grid), so z is the same on both meshes.
    for (const char* a : {"similarity", "reorder", "subdivide_midpoint"})
      CHECK(num(find(rows, {{"mesh", mesh}, {"attack", a}}), "mean_z") ==
            doctest::Approx(num(none, "mean_z")).epsilon(1e-6));
    CHECK(num(find(rows, {{"mesh", mesh}, {"attack", "unmarked"}}), "rate") == 0);
    auto simp = find(rows, {{"mesh", mesh}, {"attack", "simplify"}});
    CHECK(num(simp, "rate") == 0);
    CHECK(simp.at("errors") == simp.at("keys"));
    CHECK(num(find(rows, {{"mesh", mesh}, {"attack", "quantize"}, {"parameter", "11"}}), "rate") == 1);
  }
  // Stronger attacks of a family never give a larger z (blob, marked at level 5).
  CHECK(num(find(rows, {{"mesh", "blob"}, {"attack", "noise"}, {"parameter", "0.30"}}), "mean_z") <
        num(find(rows, {{"mesh", "blob"}, {"attack", "noise"}, {"parameter", "0.05"}}), "mean_z"));
  CHECK(num(find(rows, {{"mesh", "blob"}, {"attack", "laplacian"}, {"parameter", "50"}}), "mean_z") <
        num(find(rows, {{"mesh", "blob"}, {"attack", "laplacian"}, {"parameter", "5"}}), "mean_z"));
}
