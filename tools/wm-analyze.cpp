// wm-analyze: recover the subdivision hierarchy and compute the lazy wavelet coefficients
// (paper §4.1; docs/hierarchy.md, docs/wavelet.md). Thin: parse, call libwm, report.
#include <cstdio>
#include <sstream>

#include "cli.hpp"
#include "wm/error.hpp"
#include "wm/watermark.hpp"

namespace {

const wmcli::ToolInfo kInfo{
    "wm-analyze",
    "recover the subdivision hierarchy and the wavelet coefficients of meshes",
    "Recover the 1-to-4 subdivision hierarchy of a semi-regular mesh from its connectivity and compute the lazy "
    "wavelet coefficients of every level (paper §4.1). Input: a .wmc from wm-normalize, or a mesh file (then analysed "
    "in its own coordinates). Output: a .wmc stream, the second stage of the staged chain. --info prints the levels "
    "instead (a table, or one JSON line per input with --json).",
    {{"wm-analyze --info model.obj", "How many levels a mesh has, with vertex, face and coefficient counts."},
     {"wm-analyze --info --json assets/*.glb", "The same, one JSON line per file, then a summary line."},
     {"wm-normalize model.obj | wm-analyze -o model.wmc", "The second stage of the staged chain."}},
    false,
    true,
    "analysed",
    ""};

struct LevelRow {
  int level;
  std::size_t vertices, faces, coefficients;
  double coverage;
  std::size_t ambiguous;
};

// Per level l = 0 (base) … J (the input): vertex and face counts of M^l, the coefficients of W^l
// (none at J), the coverage of the inversion that produced M^l, and its ambiguous components.
std::vector<LevelRow> level_table(const wm::Stream& s) {
  const wm::Hierarchy& h = *s.hierarchy;
  const int J = h.depth();
  std::vector<LevelRow> rows;
  for (int l = 0; l <= J; ++l) {
    wm::Mesh m = wm::level_mesh(h, s.source.mesh, l);
    LevelRow r{l, m.num_vertices(), m.num_faces(), l < J ? h.levels[std::size_t(l)].num_odd() : 0, 1.0, 0};
    if (l < J && std::size_t(l) < h.reports.size()) {
      r.coverage = h.reports[std::size_t(l)].coverage();
      for (const auto& c : h.reports[std::size_t(l)].components) r.ambiguous += c.candidates > 1;
    }
    rows.push_back(r);
  }
  return rows;
}

std::string info_json(const std::string& file, const wm::Stream& s) {
  std::ostringstream o;
  o << wmcli::json_head(file) << ",\"levels\":" << s.hierarchy->depth() << ",\"per_level\":[";
  bool first = true;
  for (const LevelRow& r : level_table(s)) {
    o << (first ? "" : ",") << "{\"level\":" << r.level << ",\"vertices\":" << r.vertices << ",\"faces\":" << r.faces
      << ",\"coefficients\":" << r.coefficients << ",\"coverage\":" << wmcli::json_number(r.coverage)
      << ",\"ambiguous\":" << r.ambiguous << "}";
    first = false;
  }
  o << "],\"stop_reason\":" << wmcli::json_string(s.hierarchy->stop_reason) << "}";
  return o.str();
}

std::string info_text(const std::string& file, const wm::Stream& s) {
  std::ostringstream o;
  const wm::Hierarchy& h = *s.hierarchy;
  o << file << ": J = " << h.depth() << " level" << (h.depth() == 1 ? "" : "s") << " above the base mesh\n";
  o << "  level  vertices     faces  coefficients  coverage  ambiguous\n";
  char line[160];
  for (const LevelRow& r : level_table(s)) {
    std::snprintf(line, sizeof line, "  %5d  %8zu  %8zu  %12zu  %8.4f  %9zu%s\n", r.level, r.vertices, r.faces,
                  r.coefficients, r.coverage, r.ambiguous,
                  r.level == 0           ? "   (base)"
                  : r.level == h.depth() ? "   (input)"
                                         : "");
    o << line;
  }
  for (std::size_t l = 0; l < h.reports.size(); ++l)
    for (const auto& c : h.reports[l].components)
      if (c.candidates > 1 || !c.kept)
        o << "  level " << l << ", component " << c.component << ": " << c.candidates << " valid labeling"
          << (c.candidates == 1 ? "" : "s")
          << (c.kept ? ", candidate " + std::to_string(c.chosen) + " used" : ", left out")
          << (c.note.empty() ? "" : " (" + c.note + ")") << "\n";
  o << "  below the base: " << h.stop_reason << "\n";
  return o.str();
}

wmcli::Result analyze_one(const wmcli::Session& session, const wmcli::Input& in, const wm::AnalyzeOptions& options,
                          bool info, bool json) {
  wm::Stream s = wmcli::read_stream(in.path);
  wm::analyze_stream(s, options);
  for (const auto& w : s.source.warnings) wmcli::warn(in.name + ": " + w);
  wmcli::Result r;
  if (info) {
    if (json) r.json = info_json(in.name, s);
    else r.text = info_text(in.name, s);
    return r;
  }
  wmcli::info(in.name + ": " + std::to_string(s.hierarchy->depth()) + " levels");
  const wmcli::Destination dest = session.destination(in, wm::Format::wmc, wm::Format::wmc);
  if (dest.format != wm::Format::wmc)
    throw wm::UsageError("wm-analyze writes .wmc streams (use wm-synthesize for meshes)");
  wmcli::write_output(dest.path, wm::write_wmc(s));
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{kInfo.description, kInfo.name};
  wmcli::Common common;
  wm::AnalyzeOptions options;
  bool info = false;
  wmcli::add_common(app, common, kInfo);
  app.add_option("--levels", options.max_levels, "Recover at most this many levels")->check(CLI::Range(1, 64));
  app.add_flag("--relaxed", options.relaxed,
               "Accept cropped or damaged meshes: keep every coefficient whose odd vertex "
               "and parents survive, and report the coverage per level");
  app.add_flag("--info", info,
               "Print levels, vertex, face and coefficient counts, coverage and ambiguities instead "
               "of writing a stream");

  return wmcli::run(kInfo, app, argc, argv, common, [&]() {
    if (!info && common.json) throw wm::UsageError("--json goes with --info");
    if (!info && !common.format.empty() && common.format != "wmc")
      throw wm::UsageError("wm-analyze writes .wmc streams (use wm-synthesize for meshes)");
    wmcli::Session session(kInfo, common, info ? wmcli::Natural::none : wmcli::Natural::stream);
    return session.each([&](const wmcli::Input& in) { return analyze_one(session, in, options, info, common.json); });
  });
}
