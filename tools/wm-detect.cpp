// wm-detect: blind detection (paper §5; design.md §9). Every input is normalized, its relaxed
// hierarchy recovered and analysed; the correlation ρ of eq. 11 is compared with the threshold
// of the target false-alarm probability at every level (P_f divided by the number of levels),
// or at --level. Report modes (--keys, --random-keys) give the paper's false-alarm experiment
// (§6.2).
#include <atomic>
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

const char* kTool = "wm-detect";

std::string level_json(const wm::Verdict& v) { return v.level < 0 ? "null" : std::to_string(v.level); }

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
      if (best.empty()) throw wm::InputError(wmcli::display_name(path), "", "no reference in " + ref_ + " matches its name");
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
    << ",\"icp_residual\":" << wmcli::json_number(r.alignment.residual) << ",\"icp_scale\":"
    << wmcli::json_number(r.alignment.scale) << ",\"resampled\":" << wmcli::json_number(r.resampling.share())
    << ",\"unresolved\":" << r.resampling.unresolved;
  return o.str();
}
std::string reference_text(const wm::ReferenceResult& r) {
  char line[128];
  std::snprintf(line, sizeof line, "icp=%d residual=%.3g resampled=%.4f  ", r.alignment.iterations, r.alignment.residual,
                r.resampling.share());
  return line;
}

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
  std::string threshold = "exact", keys_file;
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
  app.add_flag("--no-normalize", no_normalize, "Detect in the file's own coordinates (the paper's cropping experiment, §6.3.4)");
  app.add_flag("--strict", strict, "Strict hierarchy recovery (default: relaxed, so that cropped meshes are read)");
  auto* keys_opt = app.add_option("--keys", keys_file, "Test one key per line of FILE and report the fraction over the threshold");
  auto* random_opt = app.add_option("--random-keys", random_keys, "Test N random keys and report the fraction over the threshold")
                         ->check(CLI::Range(std::size_t(1), std::size_t(100000000)));
  std::string reference, embed_report;
  auto* ref_opt = app.add_option("--reference", reference, "Resample each input on the connectivity of the owner's "
                                 "semi-regular file REF (marked or original) after aligning it, then detect: for "
                                 "simplified or re-tessellated copies. REF may be a folder (matched by file name)");
  app.add_option("--embed-report", embed_report, "With a --reference folder: the wm-embed --json report that lists "
                 "the references (its output, else file, fields)")->needs(ref_opt);
  std::string resample = "normal";
  app.add_option("--resample", resample, "With --reference: how REF's detail vertices are placed on the suspect: along "
                 "REF's normal (default; never takes REF's own mark), along REF's detail direction (stronger, for an "
                 "unmarked REF only), or closest point (for comparison)")
      ->check(CLI::IsMember({"normal", "detail", "closest"}))->needs(ref_opt);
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
    options.detect.map = wmcli::map_options(map);
    options.normalize = !no_normalize;
    options.relaxed = !strict;
    if (level_opt->count()) options.level = level;
    auto inputs = wmcli::input_paths(common);
    std::unique_ptr<ReferenceSet> refs;
    wm::ReferenceOptions ref_options;
    ref_options.mode = resample == "detail" ? wm::ResampleMode::detail_line
                       : resample == "closest" ? wm::ResampleMode::closest : wm::ResampleMode::normal_line;
    if (ref_opt->count()) refs = std::make_unique<ReferenceSet>(reference, embed_report, ref_options);
    std::vector<std::string> lines(inputs.size());
    std::atomic<bool> all_present{true};
    int status = wmcli::for_each_input(kTool, inputs.size(), [&](std::size_t i) {
      const std::string name = wmcli::display_name(inputs[i]);
      wm::Stream s = wmcli::read_stream(inputs[i]);
      s.positions = wm::positions_in_source_pose(s);
      s.pose.reset();
      std::string ref_json, ref_text;
      if (refs) {
        std::shared_ptr<const wm::Reference> ref = refs->get(inputs[i]);
        const wm::ReferenceResult r = ref->resample(wm::Mesh{s.positions, s.source.mesh.faces}, name);
        ref_json = reference_json(*ref, r);
        ref_text = reference_text(r);
        s = ref->resampled_stream(r, name);
      }
      wm::DetectStreamOptions detect_options = options;
      if (refs) detect_options.normalize = false;  // in REF's frame already (the marker's)
      wm::StreamDetector det(s, detect_options);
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
            << ",\"threshold_mode\":\"" << mode << "\"" << ref_json << "}";
        } else {
          char line[256];
          std::snprintf(line, sizeof line, "keys %zu  over threshold %zu  rate %.6g  (P_f %g, %s threshold, %zu test%s)  ",
                        count, n_over, rate, options.detect.p_false, mode, det.tests(), det.tests() == 1 ? "" : "s");
          o << line << ref_text << name;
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
          << ",\"threshold_mode\":\"" << mode << "\"" << ref_json << "}";
      } else {
        char line[256];
        std::snprintf(line, sizeof line, "%-8s rho=%.6g T=%.6g z=%.3f n=%zu level=%d  ", v.detected ? "present" : "absent",
                      r.rho, r.threshold, r.z, r.n, v.level);
        o << line << ref_text << name;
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
