// wm-detect: blind detection (paper §5; docs/detection.md). Every input is normalized, its
// relaxed hierarchy recovered and analysed; the correlation ρ of eq. 11 is compared with the
// threshold of the target false-alarm probability at every level (P_f divided by the number of
// levels), or at --level. Report modes (--keys, --random-keys) give the paper's false-alarm
// experiment (§6.2). The loop over inputs is the CLI layer's (docs/cli.md).
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "map_options.hpp"
#include "wm/error.hpp"
#include "wm/reference.hpp"
#include "wm/threads.hpp"
#include "wm/watermark.hpp"

namespace {

const wmcli::ToolInfo kInfo{
    "wm-detect",
    "detect the watermark of a key in meshes, blindly",
    "Detect the watermark of a key in meshes, blindly (paper §5): no original is needed. One line per input: verdict, "
    "ρ, threshold T, z = ρ/σ, n, level, file. Exit 0 if the mark is present in every input, 1 if absent from at least "
    "one. With --keys or --random-keys: the fraction of keys over the threshold (the false-alarm experiment of paper "
    "§6.2).",
    {{"wm-detect --key-file key.txt suspect.glb", "Is the mark of this key in this file? (exit 0: present, 1: absent)"},
     {"wm-embed --key K < a.ply | wm-attack noise --amplitude 0.05 --seed 1 | wm-detect --key K",
      "Mark, attack and detect through a pipe."},
     {"wm-detect --key-file key.txt --json suspects/*", "One JSON line per file, then a summary line."},
     {"wm-detect --random-keys 10000 --level 3 marked.obj", "The false-alarm rate of 10,000 random keys at level 3."}},
    true,
    false,
    "present",
    "absent"};

struct Options {
  wmcli::KeyOptions keys;
  wmcli::MapArgs map;
  int level = 0;
  std::string threshold = "exact", keys_file;
  std::size_t random_keys = 0;
  std::uint64_t seed = 1;
  bool strict = false, no_normalize = false;
  CLI::Option *level_option = nullptr, *keys_option = nullptr, *random_option = nullptr, *reference_option = nullptr;
  std::string reference, embed_report, resample = "normal";  // --reference (docs/reference.md)
  std::string feature = "residual", level_test = "each";
  wm::DetectStreamOptions detect;
};

// ---- --reference (docs/reference.md) ----------------------------------------------------------
// REF is one file (every input against it) or a folder of references; a suspect is matched to
// the reference whose file stem is the longest prefix of the suspect's stem. With
// --embed-report, the candidate stems are those of the report's "output" (else "file") fields
// of wm-embed --json, looked up by base name in the folder.
class ReferenceSet {
public:
  ReferenceSet(const std::string& ref, const std::string& report, const wm::ReferenceOptions& options)
      : ref_(ref), options_(options) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!fs::is_directory(ref, ec)) {
      if (!report.empty()) throw wm::UsageError("--embed-report needs --reference to be a folder");
      return;
    }
    folder_ = true;
    if (report.empty()) {
      for (const auto& e : fs::directory_iterator(ref, ec))
        if (e.is_regular_file()) candidates_.push_back(e.path().filename().string());
    } else {
      std::vector<std::uint8_t> b;
      try {
        b = wm::read_file_bytes(report);
      } catch (const wm::InputError&) {
        throw wm::UsageError("cannot read the embed report " + report);
      }
      std::istringstream in(std::string(b.begin(), b.end()));
      std::string line;
      for (std::size_t n = 1; std::getline(in, line); ++n) {
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        auto j = nlohmann::json::parse(line, nullptr, false);
        if (j.is_discarded() || !j.is_object())
          throw wm::InputError(report, wm::at_line(n), "not a JSON object (expected the output of wm-embed --json)");
        for (const char* field : {"output", "file"})
          if (j.contains(field) && j[field].is_string()) {
            std::string name = fs::path(j[field].get<std::string>()).filename().string();
            if (fs::exists(fs::path(ref) / name, ec)) {
              candidates_.push_back(name);
              break;
            }
          }
      }
    }
    if (ec) throw wm::UsageError("cannot list the reference folder " + ref);
    if (candidates_.empty()) throw wm::UsageError("no reference file in " + ref);
  }

  // The prepared reference for suspect `path` (built once per reference file).
  std::shared_ptr<const wm::Reference> get(const std::string& path) {
    namespace fs = std::filesystem;
    std::string file = ref_;
    if (folder_) {
      const std::string stem = fs::path(path).stem().string();
      std::string best;
      for (const std::string& c : candidates_) {
        const std::string cs = fs::path(c).stem().string();
        if (stem.compare(0, cs.size(), cs) == 0 && cs.size() > fs::path(best).stem().string().size()) best = c;
      }
      if (best.empty())
        throw wm::InputError(wmcli::display_name(path), "", "no reference in " + ref_ + " matches its name");
      file = (fs::path(ref_) / best).string();
    }
    std::shared_ptr<Slot> slot;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto& p = slots_[file];
      if (!p) p = std::make_shared<Slot>();
      slot = p;
    }
    std::lock_guard<std::mutex> lock(slot->mutex);
    if (!slot->reference) slot->reference = std::make_shared<const wm::Reference>(wmcli::read_stream(file), options_);
    return slot->reference;
  }

private:
  struct Slot {
    std::mutex mutex;
    std::shared_ptr<const wm::Reference> reference;
  };
  std::string ref_;
  wm::ReferenceOptions options_;
  bool folder_ = false;
  std::vector<std::string> candidates_;
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Slot>> slots_;
};

// The JSON fields and the text of the reference path.
std::string reference_json(const wm::Reference& ref, const wm::ReferenceResult& r) {
  std::ostringstream o;
  o << ",\"reference\":" << wmcli::json_string(ref.name()) << ",\"icp_iterations\":" << r.alignment.iterations
    << ",\"icp_residual\":" << wmcli::json_number(r.alignment.residual)
    << ",\"icp_scale\":" << wmcli::json_number(r.alignment.scale)
    << ",\"resampled\":" << wmcli::json_number(r.resampling.share()) << ",\"unresolved\":" << r.resampling.unresolved;
  return o.str();
}
std::string reference_text(const wm::ReferenceResult& r) {
  char line[128];
  std::snprintf(line, sizeof line, "icp=%d residual=%.3g resampled=%.4f  ", r.alignment.iterations,
                r.alignment.residual, r.resampling.share());
  return line;
}

// The keys of --keys FILE: one per line, empty lines skipped.
std::vector<std::string> read_key_list(const std::string& path) {
  std::vector<std::uint8_t> b;
  try {
    b = wm::read_file_bytes(path);
  } catch (const wm::InputError&) {
    throw wm::UsageError("cannot read the key list given to --keys");
  }
  std::vector<std::string> keys;
  std::string text(b.begin(), b.end()), line;
  std::istringstream in(text);
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!line.empty()) keys.push_back(line);
  }
  if (keys.empty()) throw wm::UsageError("the key list given to --keys has no key");
  return keys;
}

// --keys / --random-keys: the fraction of keys over the threshold.
wmcli::Result scan_keys(const wm::StreamDetector& det, const std::string& name,
                        const std::vector<std::string>& key_list, const Options& opt, bool json,
                        const std::string& ref_json, const std::string& ref_text) {
  const std::size_t count = key_list.empty() ? opt.random_keys : key_list.size();
  std::vector<char> over(count, 0);
  wm::parallel_each(count, [&](std::size_t k) {
    over[k] = det.detect(key_list.empty() ? wm::random_key(opt.seed, k) : key_list[k]).detected;
  });
  std::size_t n_over = 0;
  for (char c : over) n_over += std::size_t(c);
  const double rate = double(n_over) / double(count);
  const char* mode = wm::to_string(opt.detect.detect.threshold);
  wmcli::Result r;
  std::ostringstream o;
  if (json) {
    o << wmcli::json_head(name) << ",\"keys_tested\":" << count << ",\"over_threshold\":" << n_over
      << ",\"rate\":" << wmcli::json_number(rate)
      << ",\"level\":" << (opt.detect.level ? std::to_string(det.levels().empty() ? -1 : det.levels()[0]) : "null")
      << ",\"tests\":" << det.tests() << ",\"pf\":" << wmcli::json_number(opt.detect.detect.p_false)
      << ",\"threshold_mode\":\"" << mode << "\"" << ref_json << "}";
    r.json = o.str();
  } else {
    char line[256];
    std::snprintf(line, sizeof line, "keys %zu  over threshold %zu  rate %.6g  (P_f %g, %s threshold, %zu test%s)  ",
                  count, n_over, rate, opt.detect.detect.p_false, mode, det.tests(), det.tests() == 1 ? "" : "s");
    r.text = line + ref_text + name;
  }
  return r;
}

// One key: the verdict.
wmcli::Result verdict(const wm::StreamDetector& det, const std::string& name, const std::string& key,
                      const Options& opt, bool json, const std::string& ref_json, const std::string& ref_text) {
  const wm::Verdict v = det.detect(key);
  const wm::DetectResult& d = v.result;
  wmcli::Result r;
  r.counted = v.detected;
  r.code = v.detected ? wmcli::kOk : wmcli::kAbsent;
  if (json) {
    std::ostringstream o;
    o << wmcli::json_head(name) << ",\"detected\":" << (v.detected ? "true" : "false")
      << ",\"rho\":" << wmcli::json_number(d.rho) << ",\"threshold\":" << wmcli::json_number(d.threshold)
      << ",\"z\":" << wmcli::json_number(d.z) << ",\"n\":" << d.n << ",\"cells\":" << d.cells
      << ",\"level\":" << (v.level < 0 ? "null" : std::to_string(v.level)) << ",\"tests\":" << v.levels_tried
      << ",\"pf\":" << wmcli::json_number(opt.detect.detect.p_false) << ",\"threshold_mode\":\""
      << wm::to_string(opt.detect.detect.threshold) << "\",\"feature\":\"" << opt.feature
      << "\",\"z_combined\":" << (v.has_combined ? wmcli::json_number(v.combined.z) : std::string("null")) << ref_json
      << "}";
    r.json = o.str();
  } else {
    char line[256];
    std::snprintf(line, sizeof line, "%-8s rho=%.6g T=%.6g z=%.3f n=%zu level=%d  ", v.detected ? "present" : "absent",
                  d.rho, d.threshold, d.z, d.n, v.level);
    std::string combined;
    if (v.has_combined) {
      char zc[64];
      std::snprintf(zc, sizeof zc, "zc=%.3f  ", v.combined.z);
      combined = zc;
    }
    r.text = line + combined + ref_text + name;
  }
  return r;
}

void add_options(CLI::App& app, Options& opt) {
  wmcli::add_key_options(app, opt.keys);
  opt.level_option = app.add_option("--level", opt.level,
                                    "Read only W^l (0 = coarsest, -1 = finest); default: every "
                                    "level, with P_f divided by their number")
                         ->default_str("all");
  app.add_option("--pf", opt.detect.detect.p_false, "Target false-alarm probability")
      ->check(CLI::Range(1e-300, 0.4999));
  app.add_option("--threshold", opt.threshold,
                 "exact (cells shared by several coefficients accounted for) or paper (eq. 19)")
      ->check(CLI::IsMember({"exact", "paper"}));
  app.add_option("--feature", opt.feature,
                 "Feature correlated with the map: residual (modulus minus the mean of its 8 "
                 "nearest in other cells) or modulus (the paper's |w|)")
      ->check(CLI::IsMember({"residual", "modulus"}))
      ->capture_default_str();
  app.add_option("--level-test", opt.level_test,
                 "Without --level: each (one test per level, Bonferroni), combined (one "
                 "test of all levels) or both")
      ->check(CLI::IsMember({"each", "combined", "both"}))
      ->capture_default_str();
  app.add_flag("--no-normalize", opt.no_normalize,
               "Detect in the file's own coordinates (the paper's cropping experiment, §6.3.4)");
  app.add_flag("--strict", opt.strict, "Strict hierarchy recovery (default: relaxed, so that cropped meshes are read)");
  opt.keys_option = app.add_option("--keys", opt.keys_file,
                                   "Test one key per line of FILE and report the fraction over the threshold");
  opt.random_option =
      app.add_option("--random-keys", opt.random_keys, "Test N random keys and report the fraction over the threshold")
          ->check(CLI::Range(std::size_t(1), std::size_t(100000000)));
  app.add_option("--seed", opt.seed, "Seed of --random-keys (keys are \"random:SEED:I\")");
  opt.reference_option =
      app.add_option("--reference", opt.reference,
                     "Resample each input on the connectivity of the owner's semi-regular "
                     "file REF (marked or original) after aligning it, then detect: for simplified or re-tessellated "
                     "copies. REF may be a folder (matched by file name)");
  app.add_option("--embed-report", opt.embed_report,
                 "With a --reference folder: the wm-embed --json report that lists "
                 "the references (its output, else file, fields)")
      ->needs(opt.reference_option);
  app.add_option("--resample", opt.resample,
                 "With --reference: how REF's detail vertices are placed on the suspect: "
                 "normal (along REF's normal; never takes REF's own mark), detail (along REF's detail direction; "
                 "stronger, for an unmarked REF only) or closest (closest point, for comparison)")
      ->check(CLI::IsMember({"normal", "detail", "closest"}))
      ->capture_default_str()
      ->needs(opt.reference_option);
  wmcli::add_map_options(app, opt.map);
  opt.keys_option->excludes(opt.random_option);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{kInfo.description, kInfo.name};
  wmcli::Common common;
  Options opt;
  wmcli::add_common(app, common, kInfo);
  add_options(app, opt);

  return wmcli::run(kInfo, app, argc, argv, common, [&]() {
    const bool scan = opt.keys_option->count() || opt.random_option->count();
    std::string key;
    std::vector<std::string> key_list;
    if (!scan) key = wmcli::resolve_key(opt.keys);
    else if (!opt.keys.key.empty() || !opt.keys.key_file.empty())
      throw wm::UsageError("--keys/--random-keys replace --key/--key-file");
    else if (opt.keys_option->count()) key_list = read_key_list(opt.keys_file);
    opt.detect.detect.threshold = opt.threshold == "paper" ? wm::ThresholdMode::paper : wm::ThresholdMode::exact;
    opt.detect.detect.feature = opt.feature == "modulus" ? wm::Feature::modulus : wm::Feature::residual;
    opt.detect.levels = opt.level_test == "each"       ? wm::LevelTest::each
                        : opt.level_test == "combined" ? wm::LevelTest::combined
                                                       : wm::LevelTest::both;
    opt.detect.detect.map = wmcli::map_options(opt.map);
    opt.detect.normalize = !opt.no_normalize;
    opt.detect.relaxed = !opt.strict;
    if (opt.level_option->count()) opt.detect.level = opt.level;
    std::unique_ptr<ReferenceSet> refs;
    if (opt.reference_option->count()) {
      wm::ReferenceOptions ref_options;
      ref_options.mode = opt.resample == "detail"    ? wm::ResampleMode::detail_line
                         : opt.resample == "closest" ? wm::ResampleMode::closest
                                                     : wm::ResampleMode::normal_line;
      refs = std::make_unique<ReferenceSet>(opt.reference, opt.embed_report, ref_options);
    }
    wmcli::Session session(kInfo, common, wmcli::Natural::none);
    return session.each([&](const wmcli::Input& in) {
      wm::Stream s = wmcli::read_stream(in.path);
      s.positions = wm::positions_in_source_pose(s);
      s.pose.reset();
      std::string ref_json, ref_text;
      wm::DetectStreamOptions detect_options = opt.detect;
      std::shared_ptr<const wm::Reference> ref;
      if (refs) {
        ref = refs->get(in.path);
        // The suspect's positions and faces are not needed after the resampling: moved, not copied.
        const wm::ReferenceResult r =
            ref->resample(wm::Mesh{std::move(s.positions), std::move(s.source.mesh.faces)}, in.name);
        ref_json = reference_json(*ref, r);
        ref_text = reference_text(r);
        s = ref->resampled_stream(r, in.name);
        detect_options.normalize = false;  // in REF's frame already (the marker's)
      }
      // The resampled mesh has REF's connectivity: REF's hierarchy is its own (not recovered again).
      const wm::StreamDetector det =
          ref ? wm::StreamDetector(s, ref->hierarchy(), detect_options) : wm::StreamDetector(s, detect_options);
      return scan ? scan_keys(det, in.name, key_list, opt, common.json, ref_json, ref_text)
                  : verdict(det, in.name, key, opt, common.json, ref_json, ref_text);
    });
  });
}
