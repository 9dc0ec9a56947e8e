// wm-detect: blind detection (paper §5; design.md §9). Every input is normalized, its relaxed
// hierarchy recovered and analysed; the correlation ρ of eq. 11 is compared with the threshold
// of the target false-alarm probability at every level (P_f divided by the number of levels),
// or at --level. Report modes (--keys, --random-keys) give the paper's false-alarm experiment
// (§6.2).
#include <atomic>
#include <cstdio>
#include <mutex>
#include <sstream>

#include "cli.hpp"
#include "map_options.hpp"
#include "wm/error.hpp"
#include "wm/threads.hpp"
#include "wm/watermark.hpp"

namespace {

const char* kTool = "wm-detect";

std::string level_json(const wm::Verdict& v) { return v.level < 0 ? "null" : std::to_string(v.level); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Detect the watermark of a key in meshes, blindly (paper §5). One line per input: verdict, ρ, threshold "
               "T, z = ρ/σ, n, level, file. Exit 0 if the mark is present in every input, 1 if absent from at least "
               "one. With --keys or --random-keys: the fraction of keys over the threshold (paper §6.2).",
               kTool};
  wmcli::Common common;
  wmcli::KeyOptions keys;
  wmcli::MapArgs map;
  int level = 0;
  std::string threshold = "exact", keys_file, feature = "residual", level_test = "each";
  std::size_t random_keys = 0;
  std::uint64_t seed = 1;
  bool strict = false, no_normalize = false;
  wm::DetectStreamOptions options;
  wmcli::add_common(app, common);
  wmcli::add_key_options(app, keys);
  auto* level_opt = app.add_option("--level", level, "Read only W^l (0 = coarsest, -1 = finest); default: every "
                                                     "level, with P_f divided by their number");
  app.add_option("--pf", options.detect.p_false, "Target false-alarm probability")->check(CLI::Range(1e-300, 0.4999));
  app.add_option("--threshold", threshold, "exact (cells shared by several coefficients accounted for) or paper (eq. 19)")
      ->check(CLI::IsMember({"exact", "paper"}));
  app.add_option("--feature", feature, "Feature correlated with the map: residual (modulus minus the mean of its 8 nearest "
                                       "in other cells) or modulus (the paper's |w|)")
      ->check(CLI::IsMember({"residual", "modulus"}))
      ->capture_default_str();
  app.add_option("--level-test", level_test, "Without --level: each (one test per level, Bonferroni), combined (one test "
                                             "of all levels) or both")
      ->check(CLI::IsMember({"each", "combined", "both"}))
      ->capture_default_str();
  app.add_flag("--no-normalize", no_normalize, "Detect in the file's own coordinates (the paper's cropping experiment, §6.3.4)");
  app.add_flag("--strict", strict, "Strict hierarchy recovery (default: relaxed, so that cropped meshes are read)");
  auto* keys_opt = app.add_option("--keys", keys_file, "Test one key per line of FILE and report the fraction over the threshold");
  auto* random_opt = app.add_option("--random-keys", random_keys, "Test N random keys and report the fraction over the threshold")
                         ->check(CLI::Range(std::size_t(1), std::size_t(100000000)));
  app.add_option("--seed", seed, "Seed of --random-keys (keys are \"random:SEED:I\")")->capture_default_str();
  wmcli::add_map_options(app, map);
  keys_opt->excludes(random_opt);

  return wmcli::run(kTool, app, argc, argv, common, [&]() {
    const bool scan = keys_opt->count() || random_opt->count();
    std::string key;
    std::vector<std::string> key_list;
    if (!scan) {
      key = wmcli::resolve_key(keys);
    } else {
      if (!keys.key.empty() || !keys.key_file.empty()) throw wm::UsageError("--keys/--random-keys replace --key/--key-file");
      if (keys_opt->count()) {
        std::vector<std::uint8_t> b;
        try {
          b = wm::read_file_bytes(keys_file);
        } catch (const wm::InputError&) {
          throw wm::UsageError("cannot read the key list " + keys_file);
        }
        std::string text(b.begin(), b.end()), line;
        std::istringstream in(text);
        while (std::getline(in, line)) {
          if (!line.empty() && line.back() == '\r') line.pop_back();
          if (!line.empty()) key_list.push_back(line);
        }
        if (key_list.empty()) throw wm::UsageError("the key list " + keys_file + " has no key");
      }
    }
    if (!common.output.empty() || !common.out_dir.empty()) throw wm::UsageError("wm-detect writes no file: drop -o/--out-dir");
    options.detect.threshold = threshold == "paper" ? wm::ThresholdMode::paper : wm::ThresholdMode::exact;
    options.detect.feature = feature == "modulus" ? wm::Feature::modulus : wm::Feature::residual;
    options.levels = level_test == "each" ? wm::LevelTest::each
                     : level_test == "combined" ? wm::LevelTest::combined : wm::LevelTest::both;
    options.detect.map = wmcli::map_options(map);
    options.normalize = !no_normalize;
    options.relaxed = !strict;
    if (level_opt->count()) options.level = level;
    auto inputs = wmcli::input_paths(common);
    std::vector<std::string> lines(inputs.size());
    std::atomic<bool> all_present{true};
    int status = wmcli::for_each_input(kTool, inputs.size(), [&](std::size_t i) {
      const std::string name = wmcli::display_name(inputs[i]);
      wm::Stream s = wmcli::read_stream(inputs[i]);
      s.positions = wm::positions_in_source_pose(s);
      s.pose.reset();
      wm::StreamDetector det(s, options);
      std::ostringstream o;
      const char* mode = wm::to_string(options.detect.threshold);
      if (scan) {
        std::size_t count = key_list.empty() ? random_keys : key_list.size();
        std::vector<char> over(count, 0);
        wm::parallel_each(count, [&](std::size_t k) {
          over[k] = det.detect(key_list.empty() ? wm::random_key(seed, k) : key_list[k]).detected;
        });
        std::size_t n_over = 0;
        for (char c : over) n_over += std::size_t(c);
        double rate = double(n_over) / double(count);
        if (common.json) {
          o << "{\"tool\":\"wm-detect\",\"version\":\"" << WM_VERSION << "\",\"file\":" << wmcli::json_string(name)
            << ",\"keys_tested\":" << count << ",\"over_threshold\":" << n_over << ",\"rate\":" << wmcli::json_number(rate)
            << ",\"level\":" << (options.level ? std::to_string(det.levels().empty() ? -1 : det.levels()[0]) : "null")
            << ",\"tests\":" << det.tests() << ",\"pf\":" << wmcli::json_number(options.detect.p_false)
            << ",\"threshold_mode\":\"" << mode << "\"}";
        } else {
          char line[256];
          std::snprintf(line, sizeof line, "keys %zu  over threshold %zu  rate %.6g  (P_f %g, %s threshold, %zu test%s)  ",
                        count, n_over, rate, options.detect.p_false, mode, det.tests(), det.tests() == 1 ? "" : "s");
          o << line << name;
        }
        lines[i] = o.str();
        return;
      }
      wm::Verdict v = det.detect(key);
      if (!v.detected) all_present = false;
      const wm::DetectResult& r = v.result;
      if (common.json) {
        o << "{\"tool\":\"wm-detect\",\"version\":\"" << WM_VERSION << "\",\"file\":" << wmcli::json_string(name)
          << ",\"detected\":" << (v.detected ? "true" : "false") << ",\"rho\":" << wmcli::json_number(r.rho)
          << ",\"threshold\":" << wmcli::json_number(r.threshold) << ",\"z\":" << wmcli::json_number(r.z)
          << ",\"n\":" << r.n << ",\"cells\":" << r.cells << ",\"level\":" << level_json(v)
          << ",\"tests\":" << v.levels_tried << ",\"pf\":" << wmcli::json_number(options.detect.p_false)
          << ",\"threshold_mode\":\"" << mode << "\",\"feature\":\"" << feature << "\",\"z_combined\":"
          << (v.has_combined ? wmcli::json_number(v.combined.z) : std::string("null")) << "}";
      } else {
        char line[256];
        std::snprintf(line, sizeof line, "%-8s rho=%.6g T=%.6g z=%.3f n=%zu level=%d  ", v.detected ? "present" : "absent",
                      r.rho, r.threshold, r.z, r.n, v.level);
        o << line;
        if (v.has_combined) {
          std::snprintf(line, sizeof line, "zc=%.3f  ", v.combined.z);
          o << line;
        }
        o << name;
      }
      lines[i] = o.str();
    });
    for (const auto& l : lines)
      if (!l.empty()) std::printf("%s\n", l.c_str());
    if (status != wmcli::kOk) return status;  // an error outweighs a verdict
    if (scan) return int(wmcli::kOk);
    return int(all_present ? wmcli::kOk : wmcli::kAbsent);
  });
}
