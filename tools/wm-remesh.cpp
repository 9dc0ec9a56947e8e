// wm-remesh: any triangle mesh to a semi-regular one (wm/remesh.hpp, docs/remesh.md), written in
// the input's format with its attributes interpolated (wm/rewrite.hpp). Thin: parse, call libwm,
// report.
#include <sstream>

#include "cli.hpp"
#include "wm/compare.hpp"
#include "wm/error.hpp"
#include "wm/remesh.hpp"
#include "wm/rewrite.hpp"

namespace {

const wmcli::ToolInfo kInfo{
    "wm-remesh",
    "remesh a triangle mesh to subdivision connectivity (semi-regular), so that it can be marked",
    "Remesh a triangle mesh to subdivision connectivity: a base mesh made by flattened half-edge collapses, split J "
    "times 1-to-4, every vertex mapped back onto the input surface (MAPS-style parameterization). Output in the "
    "input's format with its attributes interpolated; components that cannot be remeshed are passed through and "
    "reported. The result is what wm-embed marks.",
    {{"wm-remesh model.obj -o remeshed.obj", "Remesh with the defaults (J = 4, about the input's face count)."},
     {"wm-remesh --levels 5 --faces 200000 scan.ply -o scan-sr.ply", "Five levels, a given output size."},
     {"wm-remesh in.glb | wm-embed --key-file key.txt > marked.glb", "Remesh, then mark, in a pipe."}},
    false,
    true,
    "remeshed",
    ""};

std::string report_json(const std::string& file, const std::string& out, const wm::RemeshResult& r,
                        const wm::Comparison* cmp, const wm::RemeshQuality& q) {
  using wmcli::json_number;
  std::ostringstream o;
  o << wmcli::json_head(file) << ",\"output\":" << wmcli::json_string(out) << ",\"levels\":" << r.levels
    << ",\"faces\":" << r.mesh.num_faces() << ",\"vertices\":" << r.mesh.num_vertices();
  if (cmp)
    o << ",\"mrms_percent\":" << json_number(cmp->mrms_percent)
      << ",\"hausdorff_percent\":" << json_number(100 * cmp->hausdorff / cmp->bbox_diagonal);
  o << ",\"flipped_faces\":" << q.flipped_faces << ",\"degenerate_faces\":" << q.degenerate_faces
    << ",\"min_angle_histogram\":[";
  for (std::size_t i = 0; i < q.min_angle_histogram.size(); ++i) o << (i ? "," : "") << q.min_angle_histogram[i];
  o << "],\"seconds\":{\"features\":" << json_number(r.times.features)
    << ",\"simplify\":" << json_number(r.times.simplify) << ",\"split\":" << json_number(r.times.split)
    << ",\"map\":" << json_number(r.times.map) << ",\"smooth\":" << json_number(r.times.smooth)
    << ",\"rewrite\":" << json_number(r.times.rewrite) << "},\"components\":[";
  for (std::size_t i = 0; i < r.components.size(); ++i) {
    const wm::RemeshComponentReport& c = r.components[i];
    o << (i ? "," : "") << "{\"component\":" << c.component << ",\"input_faces\":" << c.input_faces
      << ",\"remeshed\":" << (c.remeshed ? "true" : "false") << ",\"base_faces\":" << c.base_faces
      << ",\"levels\":" << (c.remeshed ? r.levels : 0) << ",\"output_faces\":" << c.output_faces
      << ",\"collapses\":" << c.collapses;
    if (!c.remeshed) o << ",\"reason\":" << wmcli::json_string(c.reason);
    o << "}";
  }
  o << "]}";
  return o.str();
}

// Remeshes one input and writes it where the session says.
wmcli::Result remesh_one(const wmcli::Session& session, const wmcli::Common& common, const wm::RemeshOptions& options,
                         const wmcli::Input& in) {
  const wm::Document doc =
      wmcli::read_mesh_document(in.path, "remeshing reads OBJ, PLY, OFF, STL or glTF, not a .wmc stream");
  const wm::RemeshResult r = wm::remesh_rewrite(doc, options);
  const wmcli::Destination dest = session.destination(in, doc.format, doc.format);
  if (!wm::is_mesh_format(dest.format))
    throw wm::UsageError(std::string("remeshing writes mesh files, not ") + wm::format_name(dest.format));
  const wm::Output o = wm::rewrite_document(doc, r.rewrite, wmcli::write_options(dest.path, dest.format));
  for (const auto& w : doc.warnings) wmcli::warn(in.name + ": " + w);
  for (const auto& w : o.warnings) wmcli::warn(in.name + ": " + w);
  for (const auto& c : r.components)
    if (!c.remeshed)
      wmcli::warn(in.name + ":component " + std::to_string(c.component) + ": passed through: " + c.reason);
  wmcli::write_output(dest.path, o);
  wmcli::Result res;
  if (common.json) {
    const wm::RemeshQuality q = wm::remesh_quality(doc, r);
    const wm::Comparison cmp = wm::compare_meshes(doc.mesh, r.mesh, {}, in.name, dest.path);
    res.json = report_json(in.name, wmcli::display_name(dest.path), r, &cmp, q);
  }
  return res;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{kInfo.description, kInfo.name};
  wmcli::Common common;
  wm::RemeshOptions options;
  wmcli::add_common(app, common, kInfo);
  app.add_option("--levels,-J", options.levels, "Number of 1-to-4 splits of the base (J)")
      ->check(CLI::Range(0, 8))
      ->capture_default_str();
  auto* base = app.add_option("--base-faces", options.base_faces, "Target base face count (all components together)");
  app.add_option("--faces", options.faces, "Target output face count (default: about the input's)")->excludes(base);
  app.add_option("--feature-angle", options.feature_angle_degrees,
                 "Also keep edges whose dihedral angle exceeds this many degrees (default: none)");
  app.add_option("--smoothing", options.smoothing_iterations, "Parameterization smoothing sweeps (0 = none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--repair-flips", options.flip_repair_rounds,
                 "Rounds of local relaxation around faces that face away from the input (0 = none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();

  return wmcli::run(kInfo, app, argc, argv, common, [&]() {
    wmcli::Session session(kInfo, common, wmcli::Natural::same);
    return session.each([&](const wmcli::Input& in) { return remesh_one(session, common, options, in); });
  });
}
