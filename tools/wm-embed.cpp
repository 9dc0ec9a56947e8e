// wm-embed: mark the wavelet coefficients of one level (paper §4.3, eqs. 7 and 10 with max;
// design.md §8). A mesh file is normalized and analysed inside; a mesh output is synthesized
// inside, so one command marks a file.
//
// Bulk marking (docs/bulk.md): with several inputs every file is processed on its own (in
// parallel across files): a failing file is one error line on stderr and the others go on; the
// exit code at the end is 3 if any file had bad input, else that of the first failure. With
// --out-dir and no --format a mesh keeps its format and file name. --json prints one line per
// file, in input order, as soon as it and the files before it are done. A progress bar is drawn
// on stderr only when stderr is a terminal. With --json each line also gives the MRMS of the
// marked file against its input (wm/compare.hpp, 20,000 seeded samples per direction, in percent
// of the input's bounding-box diagonal); it is left out (null, with the reason) above
// kMrmsMaxFaces faces, where sampling would cost more than marking.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <cstdio>
#include <map>
#include <mutex>
#include <new>
#include <sstream>

#include "cli.hpp"
#include "map_options.hpp"
#include "wm/compare.hpp"
#include "wm/error.hpp"
#include "wm/threads.hpp"
#include "wm/watermark.hpp"

namespace {
const char* kTool = "wm-embed";
constexpr std::size_t kMrmsSamples = 20000;
constexpr std::size_t kMrmsMaxFaces = 2000000;

std::string base_name(const std::string& path) {
  auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// The outcome of one input file.
struct FileResult {
  bool done = false;
  int code = wmcli::kOk;
  std::string output, json;
};

// Serializes everything written on stderr and the JSON lines on stdout, and draws the progress
// bar (a terminal only: the bar is erased before each message and drawn again after it).
class Console {
public:
  Console(std::size_t total, bool bar) : total_(total), bar_(bar) {}

  void message(const std::string& line) {
    std::lock_guard<std::mutex> lock(mutex_);
    erase_bar();
    std::fprintf(stderr, "%s\n", line.c_str());
    draw_bar();
  }

  // Records a finished file and prints the JSON lines that are now due, in input order.
  void finish(std::vector<FileResult>& results, std::size_t i, FileResult r) {
    std::lock_guard<std::mutex> lock(mutex_);
    results[i] = std::move(r);
    results[i].done = true;
    ++finished_;
    if (results[i].code != wmcli::kOk) ++failed_;
    while (next_json_ < results.size() && results[next_json_].done) {
      if (!results[next_json_].json.empty()) {
        std::printf("%s\n", results[next_json_].json.c_str());
        std::fflush(stdout);
      }
      ++next_json_;
    }
    erase_bar();
    draw_bar();
  }

  void close() {
    std::lock_guard<std::mutex> lock(mutex_);
    erase_bar();
    bar_ = false;
  }

private:
  void erase_bar() {
    if (bar_) std::fprintf(stderr, "\r\033[K");
  }
  void draw_bar() {
    if (!bar_) return;
    const int width = 30;
    int filled = total_ ? int(finished_ * std::size_t(width) / total_) : width;
    std::string bar(std::size_t(filled), '#');
    bar.resize(std::size_t(width), '.');
    std::fprintf(stderr, "%s: [%s] %zu/%zu files", kTool, bar.c_str(), finished_, total_);
    if (failed_) std::fprintf(stderr, ", %zu failed", failed_);
    std::fflush(stderr);
  }

  std::mutex mutex_;
  std::size_t total_, finished_ = 0, failed_ = 0, next_json_ = 0;
  bool bar_;
};

// mkdir -p: the folder of --out-dir is created when missing.
void make_dirs(const std::string& dir) {
  for (std::size_t pos = 1; pos <= dir.size(); ++pos) {
    if (pos != dir.size() && dir[pos] != '/') continue;
    std::string part = dir.substr(0, pos);
    if (::mkdir(part.c_str(), 0777) != 0 && errno != EEXIST)
      throw wm::OutputError(dir, "", std::string("cannot create folder: ") + std::strerror(errno));
  }
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) throw wm::OutputError(dir, "", "not a folder");
}

std::string json_error(const std::string& name, int code, const std::string& message) {
  std::ostringstream o;
  o << "{\"tool\":\"wm-embed\",\"version\":\"" << WM_VERSION << "\",\"file\":" << wmcli::json_string(name)
    << ",\"status\":\"error\",\"exit_code\":" << code << ",\"error\":" << wmcli::json_string(message) << "}";
  return o.str();
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Embed the watermark of a key into a semi-regular mesh: the moduli of the wavelet coefficients of one "
               "level are modulated by the keyed watermarking map (paper §4.3). Input: a mesh file, or a .wmc from "
               "wm-normalize/wm-analyze. Output: a .wmc stream, or a mesh when -o has a mesh extension or --format "
               "names one; with --out-dir and no --format, each mesh file keeps its format and file name. Several "
               "inputs are marked in parallel; a file that fails is reported and the others go on.",
               kTool};
  wmcli::Common common;
  wmcli::KeyOptions keys;
  wmcli::MapArgs map;
  int level = 0;
  wm::MarkOptions options;
  wmcli::add_common(app, common);
  wmcli::add_key_options(app, keys);
  auto* level_opt = app.add_option("--level", level, "Level l of W^l to mark: 0 = the coarsest, -1 = the finest "
                                                     "(default: the coarsest with at least 10,000 coefficients in the "
                                                     "pole band, else the finest)");
  auto* gamma_opt = app.add_option("--gamma", options.embed.gamma, "Strength γ in unit-cube units (default: chosen for "
                                                                   "--mrms; with --mrms: the first guess)")
                        ->check(CLI::Range(0.0, 1.0));
  std::string levels_text, split = "equal";
  double mrms = 0.0;
  auto* levels_opt = app.add_option("--levels", levels_text, "Mark several levels at once (e.g. --levels 2,3,4), the "
                                                             "strength shared between them (see --split)");
  app.add_option("--split", split, "How --levels share the strength: equal (γ/√L each) or coarse (γ_l ∝ 2^-l)")
      ->check(CLI::IsMember({"equal", "coarse"}))
      ->capture_default_str();
  auto* mrms_opt = app.add_option("--mrms", mrms, "Choose γ so that the MRMS of the marked mesh is at most P % of the "
                                                  "bounding-box diagonal (default without --gamma: 0.02, the LIRIS "
                                                  "benchmark's budget)")
                       ->check(CLI::Range(1e-9, 100.0));
  levels_opt->excludes(level_opt);
  wmcli::add_map_options(app, map);

  return wmcli::run(kTool, app, argc, argv, common, [&]() {
    const std::string key = wmcli::resolve_key(keys);
    options.embed.map = wmcli::map_options(map);
    if (level_opt->count()) options.level = level;
    if (levels_opt->count()) {
      std::stringstream in(levels_text);
      std::string item;
      while (std::getline(in, item, ',')) {
        std::size_t used = 0;
        int l = 0;
        try {
          l = std::stoi(item, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (item.empty() || used != item.size()) throw wm::UsageError("--levels: '" + levels_text + "' is not a comma-separated list of levels");
        options.levels.push_back(l);
      }
      if (options.levels.empty()) throw wm::UsageError("--levels: no level given");
    }
    options.split = split == "coarse" ? wm::LevelSplit::coarse : wm::LevelSplit::equal;
    if (mrms_opt->count()) options.mrms_percent = mrms;
    else if (!gamma_opt->count()) options.mrms_percent = wm::kDefaultMrmsPercent;
    auto inputs = wmcli::input_paths(common);
    while (common.out_dir.size() > 1 && common.out_dir.back() == '/') common.out_dir.pop_back();
    // --out-dir without --format: a mesh input is written in its own format, under its own name.
    const bool keep_format = !common.out_dir.empty() && common.format.empty();
    const wm::Format fixed_format = wmcli::output_format(common, wm::Format::wmc);
    if (common.json && common.out_dir.empty() && (common.output.empty() || common.output == "-"))
      throw wm::UsageError("--json prints on stdout: write the result with -o or --out-dir");
    if (inputs.size() > 1 && common.out_dir.empty()) throw wm::UsageError("several inputs need --out-dir");
    if (!common.out_dir.empty()) {
      // Two inputs must not write the same file (the second would silently replace the first).
      std::map<std::string, std::string> seen;
      for (const std::string& in : inputs) {
        std::string out = keep_format && in != "-" ? common.out_dir + "/" + base_name(in)
                                                  : wmcli::output_path(common, in, fixed_format, inputs.size());
        auto [it, fresh] = seen.emplace(out, in);
        if (!fresh) throw wm::UsageError("inputs " + it->second + " and " + in + " would both be written to " + out);
      }
    }

    if (!common.out_dir.empty()) make_dirs(common.out_dir);
    const bool bar = inputs.size() > 1 && !common.quiet && ::isatty(STDERR_FILENO);
    Console console(inputs.size(), bar);
    std::vector<FileResult> results(inputs.size());

    wm::parallel_each(inputs.size(), [&](std::size_t i) {
      const std::string name = wmcli::display_name(inputs[i]);
      FileResult r;
      auto fail = [&](int code, const std::string& message) {
        r.code = code;
        console.message(std::string(kTool) + ": error: " + message);
        if (common.json) r.json = json_error(name, code, message);
      };
      try {
        bool was_stream = false;
        wm::Stream s = wmcli::read_stream(inputs[i], &was_stream);
        wm::Format format = fixed_format;
        if (keep_format) format = was_stream ? wm::Format::wmc : s.source.format;
        if (keep_format && inputs[i] != "-" && wm::format_from_extension(inputs[i]) == format)
          r.output = common.out_dir + "/" + base_name(inputs[i]);
        else
          r.output = wmcli::output_path(common, inputs[i], format, inputs.size());

        if (!s.hierarchy) {
          if (!s.pose) {
            s.pose = wm::compute_pose(wm::Mesh{s.positions, s.source.mesh.faces}, {}, name);
            s.positions = wm::apply_pose(*s.pose, s.positions);
          }
          wm::AnalyzeOptions ao;
          ao.relaxed_fallback = true;  // non-semi-regular components pass through, listed
          wm::analyze_stream(s, ao);
        }
        // The input geometry in the file's own frame, for the MRMS of the JSON report.
        std::vector<double> before;
        if (common.json && s.source.mesh.num_faces() <= kMrmsMaxFaces) before = wm::positions_in_source_pose(s);
        wm::MarkReport rep = wm::mark_stream(s, key, options);
        if (rep.counts.marked == 0) throw wm::InputError(name, "level " + std::to_string(rep.level), "no coefficient could be marked (every component has fewer than 64 in the pole band)");
        std::vector<std::string> warnings = s.source.warnings;
        if (!common.quiet) {
          for (const auto& w : s.source.warnings) console.message(std::string(kTool) + ": warning: " + name + ": " + w);
          char line[512];
          std::snprintf(line, sizeof line, "%s: %s: level %d, gamma %g: %zu coefficients marked (%zu along the normal), %zu components marked, %zu skipped",
                        kTool, name.c_str(), rep.level, rep.gamma, rep.counts.marked, rep.counts.along_normal,
                        rep.components_marked, rep.components_skipped + rep.components_outside);
          console.message(line);
        }
        // A mark with little margin is missed after the mildest attack: say so while the user
        // can still choose a larger γ (2 of z is a miss rate of about 2 % on an unattacked copy).
        if (rep.z < rep.z_needed + 2.0) {
          char line[512];
          std::snprintf(line, sizeof line,
                        "weak mark: z = %.1f at level %d, the default detector needs z > %.1f; a larger --gamma (now %g), --mrms, or a level with more coefficients gives a margin",
                        rep.z, rep.level, rep.z_needed, rep.gamma);
          warnings.push_back(line);
          // Never hidden by -q: the file is written, but its mark may not be found.
          console.message(std::string(kTool) + ": warning: " + name + ": " + line);
        }

        // mark_stream left the marked geometry in s.positions.
        std::vector<double> after = wm::positions_in_source_pose(s);
        if (format == wm::Format::wmc) {
          wmcli::write_output(r.output, wm::write_wmc(s));
        } else {
          // New .gltf buffers are named after the output, so that files written into one folder
          // never share one.
          wm::Output o = wm::write_document(s.source, after, wmcli::write_options(r.output, format));
          for (const auto& w : o.warnings) {
            warnings.push_back(w);
            if (!common.quiet) console.message(std::string(kTool) + ": warning: " + name + ": " + w);
          }
          wmcli::write_output(r.output, o);
        }

        if (common.json) {
          std::ostringstream o;
          o << "{\"tool\":\"wm-embed\",\"version\":\"" << WM_VERSION << "\",\"file\":" << wmcli::json_string(name)
            << ",\"status\":\"ok\",\"output\":" << wmcli::json_string(wmcli::display_name(r.output))
            << ",\"format\":\"" << wm::format_name(format) << "\""
            << ",\"level\":" << rep.level << ",\"gamma\":" << wmcli::json_number(rep.gamma) << ",\"levels\":[";
          for (std::size_t k = 0; k < rep.levels.size(); ++k) o << (k ? "," : "") << rep.levels[k];
          o << "],\"gammas\":[";
          for (std::size_t k = 0; k < rep.gammas.size(); ++k) o << (k ? "," : "") << wmcli::json_number(rep.gammas[k]);
          o << "],\"weak\":" << (rep.z < rep.z_needed + 2.0 ? "true" : "false")
            << ",\"coefficients_marked\":" << rep.counts.marked << ",\"coefficients_along_normal\":" << rep.counts.along_normal
            << ",\"coefficients_clamped\":" << rep.counts.clamped << ",\"z\":" << wmcli::json_number(rep.z)
            << ",\"z_needed\":" << wmcli::json_number(rep.z_needed) << ",\"primitives_marked\":" << rep.components_marked
            << ",\"primitives_skipped\":" << rep.components_skipped + rep.components_outside
            << ",\"components_marked\":" << rep.components_marked
            << ",\"components_skipped\":" << rep.components_skipped + rep.components_outside;
          if (rep.components_skipped + rep.components_outside) {
            std::string why;
            if (rep.components_skipped)
              why = "fewer than " + std::to_string(wm::kMinComponentCoefficients) +
                    " coefficients in the pole band at level " + std::to_string(rep.level);
            if (rep.components_outside)
              why += std::string(why.empty() ? "" : "; ") + "not semi-regular to that level (left unchanged)";
            o << ",\"skipped_reason\":" << wmcli::json_string(why);
          }
          if (!before.empty()) {
            wm::CompareOptions co;
            co.samples = kMrmsSamples;
            wm::Comparison c = wm::compare_meshes(wm::Mesh{before, s.source.mesh.faces}, wm::Mesh{after, s.source.mesh.faces}, co, name, r.output);
            o << ",\"mrms_percent\":" << wmcli::json_number(c.mrms_percent) << ",\"mrms_samples\":" << kMrmsSamples;
          } else {
            o << ",\"mrms_percent\":null,\"mrms_note\":"
              << wmcli::json_string("not computed above " + std::to_string(kMrmsMaxFaces) + " faces (use wm-compare)");
          }
          o << ",\"map\":\"" << options.embed.map.n_theta << "x" << options.embed.map.n_phi
            << "\",\"pole_band\":" << wmcli::json_number(options.embed.map.pole_band_deg) << ",\"warnings\":[";
          for (std::size_t k = 0; k < warnings.size(); ++k) o << (k ? "," : "") << wmcli::json_string(warnings[k]);
          o << "]}";
          r.json = o.str();
        }
      } catch (const wm::UsageError& e) {
        fail(wmcli::kUsage, e.what());
      } catch (const wm::InputError& e) {
        fail(wmcli::kInput, e.what());
      } catch (const wm::OutputError& e) {
        fail(wmcli::kOutput, e.what());
      } catch (const std::bad_alloc&) {
        fail(wmcli::kInternal, name + ": out of memory");
      } catch (const std::exception& e) {
        fail(wmcli::kInternal, std::string("internal: ") + name + ": " + e.what());
      }
      console.finish(results, i, std::move(r));
    });
    console.close();

    int code = wmcli::kOk;
    for (const FileResult& r : results) {
      if (r.code == wmcli::kInput) return int(wmcli::kInput);
      if (code == wmcli::kOk) code = r.code;
    }
    return code;
  });
}
