// wm-compare: distortion between two meshes (docs/compare.md). Thin: read both, call
// wm::compare_meshes (wm/compare.hpp), print the figures, optionally write a heat map. One
// result for a pair of inputs, so no per-input loop; its output rules are the CLI layer's.
#include <cstdio>
#include <sstream>

#include "cli.hpp"
#include "wm/compare.hpp"
#include "wm/error.hpp"

namespace {

const wmcli::ToolInfo kInfo{
    "wm-compare",
    "distortion between two meshes",
    "Distortion between two meshes A and B: per-vertex displacement when the connectivity is the same, and sampled "
    "surface distances (Hausdorff, mean, RMS, MRMS as % of A's bounding-box diagonal; METRO and LIRIS-benchmark "
    "definitions, see docs/compare.md). Results on stdout; --heatmap writes A with the distance of each vertex.",
    {{"wm-compare model.obj marked.obj", "How far the mark moved the surface."},
     {"wm-compare --json --samples 1000000 a.glb b.glb", "More samples, the figures as one JSON line."},
     {"wm-compare --heatmap diff.ply model.obj marked.obj", "A PLY of A coloured by the distance to B."}},
    false,
    false,
    "compared",
    ""};

wm::Mesh read_mesh(const std::string& path) {
  return wmcli::read_mesh_document(path, "compare mesh files (OBJ, PLY, OFF, STL, glTF)").mesh;
}

std::string one_sided_json(const wm::OneSidedDistance& d) {
  using wmcli::json_number;
  std::ostringstream o;
  o << "{\"max\":" << json_number(d.max) << ",\"mean\":" << json_number(d.mean) << ",\"rms\":" << json_number(d.rms)
    << ",\"samples\":" << d.samples << ",\"vertex_samples\":" << d.vertex_samples << "}";
  return o.str();
}

std::string result_json(const std::string& a, const std::string& b, const wm::Comparison& r,
                        const wm::CompareOptions& o) {
  using wmcli::json_number;
  using wmcli::json_string;
  std::ostringstream s;
  // json_number prints NaN as null: the displacement fields when the connectivity differs.
  s << "{\"tool\":\"wm-compare\",\"version\":\"" << WM_VERSION << "\",\"status\":\"ok\",\"a\":" << json_string(a)
    << ",\"b\":" << json_string(b) << ",\"same_connectivity\":" << (r.same_connectivity ? "true" : "false")
    << ",\"max\":" << json_number(r.max) << ",\"mean\":" << json_number(r.mean) << ",\"rms\":" << json_number(r.rms)
    << ",\"hausdorff\":" << json_number(r.hausdorff) << ",\"mean_distance\":" << json_number(r.mean_distance)
    << ",\"rms_distance\":" << json_number(r.rms_distance) << ",\"mrms_percent\":" << json_number(r.mrms_percent)
    << ",\"bbox_diagonal\":" << json_number(r.bbox_diagonal) << ",\"a_to_b\":" << one_sided_json(r.a_to_b)
    << ",\"b_to_a\":" << one_sided_json(r.b_to_a) << ",\"samples\":" << o.samples << ",\"seed\":" << o.seed << "}";
  return s.str();
}

std::string result_text(const std::string& a, const std::string& b, const wm::Comparison& r) {
  std::ostringstream s;
  s.precision(9);
  s << "A: " << a << "\nB: " << b << "\n";
  if (r.same_connectivity)
    s << "displacement (same connectivity): max " << r.max << "  mean " << r.mean << "  rms " << r.rms << "\n";
  else s << "displacement: not defined (the connectivity differs)\n";
  s << "surface distance A->B: max " << r.a_to_b.max << "  mean " << r.a_to_b.mean << "  rms " << r.a_to_b.rms << "\n"
    << "surface distance B->A: max " << r.b_to_a.max << "  mean " << r.b_to_a.mean << "  rms " << r.b_to_a.rms << "\n"
    << "hausdorff " << r.hausdorff << "  mean " << r.mean_distance << "  rms " << r.rms_distance << "\n"
    << "MRMS " << r.mrms_percent << " % of the bounding-box diagonal of A (" << r.bbox_diagonal << ")\n";
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{kInfo.description, kInfo.name};
  wmcli::Common common;
  wm::CompareOptions options;
  std::string heatmap;
  wmcli::add_common(app, common, kInfo);
  app.add_option("--samples", options.samples, "Area-proportional surface samples per direction")
      ->check(CLI::Range(std::size_t(1), std::size_t(1000000000)));
  app.add_option("--seed", options.seed, "Seed of the sampling");
  app.add_option("--heatmap", heatmap,
                 "Write A as a binary PLY with a per-vertex \"quality\" (displacement, or distance to B) and colours");

  return wmcli::run(kInfo, app, argc, argv, common, [&]() {
    if (common.inputs.size() != 2) throw wm::UsageError("give two meshes: wm-compare A B");
    if (common.inputs[0] == "-" && common.inputs[1] == "-") throw wm::UsageError("only one of A and B can be stdin");
    if (!heatmap.empty() && heatmap != "-" && wm::format_from_extension(heatmap) != wm::Format::ply &&
        wm::format_from_extension(heatmap) != wm::Format::unknown)
      throw wm::UsageError("--heatmap writes a PLY file: " + heatmap);
    const std::string na = wmcli::display_name(common.inputs[0]), nb = wmcli::display_name(common.inputs[1]);
    wm::Mesh a = read_mesh(common.inputs[0]);
    wm::Mesh b = read_mesh(common.inputs[1]);
    wm::Comparison r = wm::compare_meshes(a, b, options, na, nb);
    if (!heatmap.empty()) wmcli::write_output(heatmap, wm::heatmap_ply(a, r.vertex_values));
    if (heatmap != "-")
      wmcli::print_stdout(common.json ? result_json(na, nb, r, options) + "\n" : result_text(na, nb, r));
    return int(wmcli::kOk);
  });
}
