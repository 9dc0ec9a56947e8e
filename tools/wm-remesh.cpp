// wm-remesh: any triangle mesh to a semi-regular one (wm/remesh.hpp, docs/remesh.md), written in
// the input's format with its attributes interpolated (wm/rewrite.hpp). Thin: parse, call libwm,
// report.
#include <cstdio>
#include <mutex>
#include <sstream>

#include "cli.hpp"
#include "wm/compare.hpp"
#include "wm/error.hpp"
#include "wm/remesh.hpp"
#include "wm/rewrite.hpp"
#include "wm/threads.hpp"

namespace {

const char* kTool = "wm-remesh";

std::string stem_of(const std::string& path) {
  std::string base = path.substr(path.find_last_of('/') == std::string::npos ? 0 : path.find_last_of('/') + 1);
  const auto dot = base.find_last_of('.');
  return dot == std::string::npos ? base : base.substr(0, dot);
}

std::string report_json(const std::string& file, const std::string& out, const wm::RemeshResult& r,
                        const wm::Comparison* cmp, const wm::RemeshQuality& q) {
  using wmcli::json_number;
  std::ostringstream o;
  o << "{\"tool\":\"wm-remesh\",\"version\":\"" << WM_VERSION << "\",\"file\":" << wmcli::json_string(file)
    << ",\"output\":" << wmcli::json_string(out) << ",\"levels\":" << r.levels << ",\"faces\":" << r.mesh.num_faces()
    << ",\"vertices\":" << r.mesh.num_vertices();
  if (cmp)
    o << ",\"mrms_percent\":" << json_number(cmp->mrms_percent)
      << ",\"hausdorff_percent\":" << json_number(100 * cmp->hausdorff / cmp->bbox_diagonal);
  o << ",\"flipped_faces\":" << q.flipped_faces << ",\"degenerate_faces\":" << q.degenerate_faces
    << ",\"min_angle_histogram\":[";
  for (std::size_t i = 0; i < q.min_angle_histogram.size(); ++i) o << (i ? "," : "") << q.min_angle_histogram[i];
  o << "],\"seconds\":{\"features\":" << json_number(r.times.features) << ",\"simplify\":"
    << json_number(r.times.simplify) << ",\"split\":" << json_number(r.times.split)
    << ",\"map\":" << json_number(r.times.map) << ",\"smooth\":" << json_number(r.times.smooth) << ",\"rewrite\":" << json_number(r.times.rewrite)
    << "},\"components\":[";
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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Remesh a triangle mesh to subdivision connectivity: a base mesh made by flattened half-edge "
               "collapses, split J times 1-to-4, every vertex mapped back onto the input surface (MAPS-style "
               "parameterization). Output in the input's format with its attributes interpolated.",
               kTool};
  wmcli::Common common;
  wm::RemeshOptions options;
  wmcli::add_common(app, common);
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

  return wmcli::run(kTool, app, argc, argv, common, [&]() {
    auto inputs = wmcli::input_paths(common);
    if (common.json && common.out_dir.empty() && (common.output.empty() || common.output == "-"))
      throw wm::UsageError("--json prints on stdout: write the result with -o or --out-dir");
    std::vector<std::string> json(inputs.size());
    std::mutex log;
    int status = wmcli::for_each_input(kTool, inputs.size(), [&](std::size_t i) {
      const std::string& path = inputs[i];
      const std::string name = wmcli::display_name(path);
      auto bytes = wmcli::read_input(path);
      if (!bytes.empty() && wm::detect_format(bytes.data(), bytes.size()) == wm::Format::wmc)
        throw wm::InputError(name, "", "a .wmc stream is not a mesh file: remeshing reads OBJ, PLY, OFF, STL or glTF");
      wm::ReadOptions ro;
      if (path != "-") {
        auto slash = path.find_last_of('/');
        ro.base_dir = slash == std::string::npos ? "." : path.substr(0, slash);
      }
      const wm::Document doc = wm::read_document(std::move(bytes), name, ro);
      const wm::RemeshResult r = wm::remesh_rewrite(doc, options);
      const wm::Format format = wmcli::output_format(common, doc.format);
      if (!wm::is_mesh_format(format))
        throw wm::UsageError(std::string("wm-remesh writes mesh files, not ") + wm::format_name(format));
      const std::string out = wmcli::output_path(common, path, format, inputs.size());
      wm::WriteOptions wo;
      wo.format = format;
      if (out != "-") wo.output_stem = stem_of(out);
      const wm::Output o = wm::rewrite_document(doc, r.rewrite, wo);
      {
        std::lock_guard<std::mutex> lock(log);
        if (!common.quiet) {
          for (const auto& w : doc.warnings) wmcli::warn(kTool, name + ": " + w);
          for (const auto& w : o.warnings) wmcli::warn(kTool, name + ": " + w);
          for (const auto& c : r.components)
            if (!c.remeshed)
              wmcli::warn(kTool, name + ":component " + std::to_string(c.component) + ": passed through: " + c.reason);
        }
      }
      wmcli::write_output(out, o);
      if (common.json) {
        const wm::RemeshQuality q = wm::remesh_quality(doc, r);
        const wm::Comparison cmp = wm::compare_meshes(doc.mesh, r.mesh, {}, name, out);
        json[i] = report_json(name, out, r, &cmp, q);
      }
    });
    for (const auto& j : json)
      if (!j.empty()) std::printf("%s\n", j.c_str());
    return status;
  });
}
