// wm-embed: mark the wavelet coefficients of one level (paper §4.3, eqs. 7 and 10 with max).
// Thin: the recipe is wm::mark_document (wm/pipeline.hpp: pose, hierarchy, mark), the loop over
// inputs and the output rules are the CLI layer's (docs/cli.md).
//
// A mesh file in gives the same kind of mesh file out (synthesis runs inside); a .wmc stream in
// gives a .wmc out; -o's extension or --format decides otherwise. With --json each line also
// gives the MRMS of the marked file against its input (wm/compare.hpp, 20,000 seeded samples
// per direction, in percent of the input's bounding-box diagonal); it is left out (null, with
// the reason) above kMrmsMaxFaces faces, where sampling would cost more than marking.
#include <cstdio>
#include <sstream>

#include "cli.hpp"
#include "map_options.hpp"
#include "wm/compare.hpp"
#include "wm/error.hpp"
#include "wm/pipeline.hpp"

namespace {

constexpr std::size_t kMrmsSamples = 20000;
constexpr std::size_t kMrmsMaxFaces = 2000000;

const wmcli::ToolInfo kInfo{
    "wm-embed",
    "embed the watermark of a key into semi-regular meshes",
    "Embed the watermark of a key into a semi-regular mesh: the moduli of the wavelet coefficients of one level are "
    "modulated by the keyed watermarking map (paper §4.3). Input: a mesh file (OBJ, PLY, OFF, STL, glTF, GLB; "
    "normalized and analysed inside), or a .wmc stream from wm-normalize and wm-analyze. Output: the same kind of file "
    "as the input (a mesh file for a mesh file, with only the vertex positions changed; a .wmc for a .wmc), unless -o's "
    "extension or --format says otherwise; a glTF written on stdout is a GLB. Several inputs are marked in parallel; a "
    "file that fails is reported and the others go on.",
    {{"wm-embed --key-file key.txt model.glb -o marked.glb", "Mark one file; the key is the first line of key.txt."},
     {"WM_KEY=\"$(cat key.txt)\" wm-embed < model.ply > marked.ply", "Mark through a pipe: a PLY in, a PLY out."},
     {"wm-embed --key-file key.txt --json --out-dir marked/ assets/*.glb",
      "Mark a library: each file keeps its name and format in marked/, one JSON line per file, then a summary."},
     {"wm-normalize m.obj | wm-analyze | wm-embed --key-file key.txt | wm-synthesize -o marked.obj",
      "The staged chain through .wmc streams (the same bytes as the one command)."}},
    true,
    true,
    "marked",
    ""};

struct Options {
  wmcli::KeyOptions keys;
  wmcli::MapArgs map;
  int level = 0;
  CLI::Option *level_option = nullptr, *levels_option = nullptr, *gamma_option = nullptr, *mrms_option = nullptr;
  std::string levels_text, split = "equal";
  double mrms = 0.0;
  wm::MarkOptions mark;
};

// --levels L1,L2,…: the levels to mark together.
std::vector<int> parse_levels(const std::string& text) {
  std::vector<int> levels;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::size_t used = 0;
    int l = 0;
    try {
      l = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (item.empty() || used != item.size())
      throw wm::UsageError("--levels: '" + text + "' is not a comma-separated list of levels");
    levels.push_back(l);
  }
  if (levels.empty()) throw wm::UsageError("--levels: no level given");
  return levels;
}

// "fewer than 64 coefficients …; not semi-regular …": why components were left unmarked.
std::string skipped_reason(const wm::MarkReport& rep) {
  std::string why;
  if (rep.components_skipped)
    why = "fewer than " + std::to_string(wm::kMinComponentCoefficients) + " coefficients in the pole band at level " +
          std::to_string(rep.level);
  if (rep.components_outside)
    why += std::string(why.empty() ? "" : "; ") + "not semi-regular to that level (left unchanged)";
  return why;
}

// The report line on stderr and, when the mark has little margin, the warning: a mark with
// little margin is missed after the mildest attack (2 of z is a miss rate of about 2 % on an
// unattacked copy), so say so while the user can still choose a larger γ.
void report(const std::string& name, const wm::MarkReport& rep, std::vector<std::string>& warnings) {
  char line[512];
  std::snprintf(
      line, sizeof line,
      "%s: level %d, gamma %g: %zu coefficients marked (%zu along the normal), %zu components marked, %zu skipped",
      name.c_str(), rep.level, rep.gamma, rep.counts.marked, rep.counts.along_normal, rep.components_marked,
      rep.components_skipped + rep.components_outside);
  wmcli::note(line);
  if (rep.z < rep.z_needed + 2.0) {
    std::snprintf(
        line, sizeof line,
        "weak mark: z = %.1f at level %d, the default detector needs z > %.1f; a larger --gamma (now %g), --mrms, or a level with more coefficients gives a margin",
        rep.z, rep.level, rep.z_needed, rep.gamma);
    warnings.push_back(line);
    wmcli::alert(name + ": " + line);  // never hidden by -q: the file is written, but its mark may not be found
  }
}

// The MRMS fields of the JSON line (the marked file against its input).
std::string mrms_json(const wm::Stream& s, const std::vector<double>& before, const std::vector<double>& after,
                      const std::string& name, const std::string& output) {
  using wmcli::json_number;
  if (before.empty())
    return ",\"mrms_percent\":null,\"mrms_note\":" +
           wmcli::json_string("not computed above " + std::to_string(kMrmsMaxFaces) + " faces (use wm-compare)");
  wm::CompareOptions co;
  co.samples = kMrmsSamples;
  wm::Comparison c =
      wm::compare_meshes(wm::Mesh{before, s.source.mesh.faces}, wm::Mesh{after, s.source.mesh.faces}, co, name, output);
  return ",\"mrms_percent\":" + json_number(c.mrms_percent) + ",\"mrms_samples\":" + std::to_string(kMrmsSamples);
}

std::string mark_json(const wm::Stream& s, const wm::DocumentMark& m, const wmcli::Destination& dest,
                      const std::string& name, const std::vector<double>& before, const Options& opt,
                      const std::vector<std::string>& warnings) {
  using wmcli::json_number;
  const wm::MarkReport& rep = m.report;
  const std::size_t skipped = rep.components_skipped + rep.components_outside;
  std::ostringstream o;
  o << wmcli::json_head(name) << ",\"output\":" << wmcli::json_string(wmcli::display_name(dest.path))
    << ",\"format\":\"" << wm::format_name(dest.format) << "\",\"level\":" << rep.level
    << ",\"gamma\":" << json_number(rep.gamma) << ",\"levels\":[";
  for (std::size_t k = 0; k < rep.levels.size(); ++k) o << (k ? "," : "") << rep.levels[k];
  o << "],\"gammas\":[";
  for (std::size_t k = 0; k < rep.gammas.size(); ++k) o << (k ? "," : "") << json_number(rep.gammas[k]);
  o << "],\"weak\":" << (rep.z < rep.z_needed + 2.0 ? "true" : "false")
    << ",\"coefficients_marked\":" << rep.counts.marked << ",\"coefficients_along_normal\":" << rep.counts.along_normal
    << ",\"coefficients_clamped\":" << rep.counts.clamped << ",\"z\":" << json_number(rep.z)
    << ",\"z_needed\":" << json_number(rep.z_needed) << ",\"primitives_marked\":" << rep.components_marked
    << ",\"primitives_skipped\":" << skipped << ",\"components_marked\":" << rep.components_marked
    << ",\"components_skipped\":" << skipped;
  if (skipped) o << ",\"skipped_reason\":" << wmcli::json_string(skipped_reason(rep));
  o << mrms_json(s, before, m.positions, name, dest.path);
  o << ",\"map\":\"" << opt.mark.embed.map.n_theta << "x" << opt.mark.embed.map.n_phi
    << "\",\"pole_band\":" << json_number(opt.mark.embed.map.pole_band_deg) << ",\"warnings\":[";
  for (std::size_t k = 0; k < warnings.size(); ++k) o << (k ? "," : "") << wmcli::json_string(warnings[k]);
  o << "]}";
  return o.str();
}

wmcli::Result embed_one(const wmcli::Session& session, const wmcli::Input& in, const std::string& key,
                        const Options& opt, bool json) {
  // 1. Read; the destination follows the input's kind.
  bool was_stream = false;
  wm::Stream s = wmcli::read_stream(in.path, &was_stream);
  const wm::Format own = was_stream ? wm::Format::wmc : s.source.format;
  const wmcli::Destination dest = session.destination(in, own, own);
  std::vector<std::string> warnings = s.source.warnings;
  for (const auto& w : s.source.warnings) wmcli::warn(in.name + ": " + w);
  // A stream analysed without a pose cannot be marked: the library refuses it, the tool names the fix.
  if (was_stream && s.hierarchy && !s.pose)
    throw wm::InputError(
        in.name, "", "stream is not normalized: run wm-normalize before wm-analyze, or give wm-embed the mesh file");
  // 2. The input geometry in the file's own frame, for the MRMS of the JSON line.
  std::vector<double> before;
  if (json && s.source.mesh.num_faces() <= kMrmsMaxFaces) before = wm::positions_in_source_pose(s);
  // 3. The recipe: pose, hierarchy, mark (wm/pipeline.hpp).
  wm::DocumentMark m = wm::mark_document(s, key, opt.mark);
  report(in.name, m.report, warnings);
  // 4. Write: the marked stream, or the document with only its positions changed.
  if (dest.format == wm::Format::wmc) {
    wmcli::write_output(dest.path, wm::write_wmc(s));
  } else {
    wm::Output o = wm::write_document(s.source, m.positions, wmcli::write_options(dest.path, dest.format));
    for (const auto& w : o.warnings) {
      warnings.push_back(w);
      wmcli::warn(in.name + ": " + w);
    }
    wmcli::write_output(dest.path, o);
  }
  wmcli::Result r;
  if (json) r.json = mark_json(s, m, dest, in.name, before, opt, warnings);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{kInfo.description, kInfo.name};
  wmcli::Common common;
  Options opt;
  wmcli::add_common(app, common, kInfo);
  wmcli::add_key_options(app, opt.keys);
  opt.level_option = app.add_option("--level", opt.level,
                                    "Level l of W^l to mark: 0 = the coarsest, -1 = the finest "
                                    "(default: the coarsest with at least 10,000 coefficients in "
                                    "the pole band, else the finest)")
                         ->default_str("auto");
  opt.gamma_option = app.add_option("--gamma", opt.mark.embed.gamma,
                                    "Strength γ in unit-cube units (default: chosen "
                                    "for --mrms; with --mrms: the first guess)")
                         ->check(CLI::Range(0.0, 1.0));
  opt.levels_option = app.add_option("--levels", opt.levels_text,
                                     "Mark several levels at once (e.g. --levels 2,3,4), "
                                     "the strength shared between them (see --split)");
  app.add_option("--split", opt.split, "How --levels share the strength: equal (γ/√L each) or coarse (γ_l ∝ 2^-l)")
      ->check(CLI::IsMember({"equal", "coarse"}))
      ->capture_default_str();
  opt.mrms_option = app.add_option("--mrms", opt.mrms,
                                   "Choose γ so that the MRMS of the marked mesh is at most P % of "
                                   "the bounding-box diagonal (default without --gamma: 0.02, the LIRIS benchmark's "
                                   "budget)")
                        ->check(CLI::Range(1e-9, 100.0));
  opt.levels_option->excludes(opt.level_option);
  wmcli::add_map_options(app, opt.map);

  return wmcli::run(kInfo, app, argc, argv, common, [&]() {
    const std::string key = wmcli::resolve_key(opt.keys);
    opt.mark.embed.map = wmcli::map_options(opt.map);
    if (opt.level_option->count()) opt.mark.level = opt.level;
    if (opt.levels_option->count()) opt.mark.levels = parse_levels(opt.levels_text);
    opt.mark.split = opt.split == "coarse" ? wm::LevelSplit::coarse : wm::LevelSplit::equal;
    if (opt.mrms_option->count()) opt.mark.mrms_percent = opt.mrms;
    else if (!opt.gamma_option->count()) opt.mark.mrms_percent = wm::kDefaultMrmsPercent;
    wmcli::Session session(kInfo, common, wmcli::Natural::same);
    return session.each([&](const wmcli::Input& in) { return embed_one(session, in, key, opt, common.json); });
  });
}
