// wm-normalize: pose normalization (paper §4.2; docs/normalize.md). Thin: the pose step is
// wm::normalize_stream (wm/pipeline.hpp), the loop over inputs the CLI layer's (docs/cli.md).
#include <sstream>

#include "cli.hpp"
#include "wm/error.hpp"
#include "wm/normalize.hpp"
#include "wm/pipeline.hpp"
#include "wm/wmc.hpp"

namespace {

const wmcli::ToolInfo kInfo{
    "wm-normalize",
    "normalize the pose of meshes (the first stage of the staged chain)",
    "Normalize the pose of a mesh, per connected component: area-weighted barycentre, continuous PCA axes, "
    "third-moment signs, uniform scale into the unit cube (paper §4.2). Writes a .wmc stream (the mesh and its pose): "
    "the first stage of the staged chain wm-normalize | wm-analyze | wm-embed | wm-synthesize. With a mesh extension "
    "on -o (or --format), the normalized geometry itself. --inverse maps a normalized stream back to the original "
    "pose. A mesh without faces is refused (its pose is not defined).",
    {{"wm-normalize model.obj -o model.wmc", "Start the staged chain: the mesh and its pose in a .wmc stream."},
     {"wm-normalize --json model.glb -o normalized.glb", "The normalized geometry, and each component's pose as JSON."},
     {"wm-normalize < model.ply | wm-normalize --inverse -o same.ply", "There and back: the input, byte for byte."}},
    false,
    true,
    "written",
    ""};

std::string pose_json(const std::string& file, const wm::Pose& pose) {
  using wmcli::json_number;
  std::ostringstream o;
  o << wmcli::json_head(file) << ",\"components\":[";
  for (std::size_t c = 0; c < pose.components.size(); ++c) {
    const wm::ComponentPose& p = pose.components[c];
    auto arr = [&](const double* v, int n) {
      o << "[";
      for (int i = 0; i < n; ++i) o << (i ? "," : "") << json_number(v[i]);
      o << "]";
    };
    o << (c ? "," : "") << "{\"vertices\":" << p.vertices << ",\"faces\":" << p.faces
      << ",\"area\":" << json_number(p.area) << ",\"centre\":";
    arr(p.centre.data(), 3);
    o << ",\"rotation\":";
    arr(p.rotation.data(), 9);
    o << ",\"scale\":" << json_number(p.scale) << ",\"eigenvalues\":";
    arr(p.eigenvalues.data(), 3);
    o << ",\"skewness\":";
    arr(p.skewness.data(), 3);
    o << ",\"kurtosis\":";
    arr(p.kurtosis.data(), 3);
    o << ",\"sign_unstable\":" << (p.sign_unstable ? "true" : "false")
      << ",\"axes_degenerate\":" << (p.axes_unstable ? "true" : "false")
      << ",\"quartic_degenerate\":" << (p.quartic_degenerate ? "true" : "false")
      << ",\"frame_variants\":" << wm::frame_variants(p).size() << "}";
  }
  o << "]}";
  return o.str();
}

std::string pose_text(const std::string& file, const wm::Pose& pose) {
  std::ostringstream o;
  o.precision(9);
  o << file << ": " << pose.components.size() << " component(s)\n";
  for (std::size_t c = 0; c < pose.components.size(); ++c) {
    const wm::ComponentPose& p = pose.components[c];
    o << "  component " << c << ": " << p.vertices << " vertices, " << p.faces << " faces, area " << p.area << "\n"
      << "    barycentre  " << p.centre[0] << " " << p.centre[1] << " " << p.centre[2] << "\n";
    for (int k = 0; k < 3; ++k)
      o << "    axis " << k + 1 << "      " << p.rotation[3 * k] << " " << p.rotation[3 * k + 1] << " "
        << p.rotation[3 * k + 2] << "   (eigenvalue " << p.eigenvalues[k] << ", skewness " << p.skewness[k]
        << ", kurtosis " << p.kurtosis[k] << ")\n";
    o << "    scale       " << p.scale << "\n";
    if (p.axes_unstable && !p.quartic_degenerate)
      o << "    note: equal eigenvalues; the axes in that plane or space are fixed by the fourth moment\n";
    if (p.quartic_degenerate)
      o << "    warning: the shape is nearly rotationally symmetric; its frame is not defined by its geometry\n";
    std::size_t variants = wm::frame_variants(p).size();
    if (variants > 1)
      o << "    note: " << variants << " frames are indistinguishable (symmetry); wm-detect tries them all\n";
  }
  std::string t = o.str();
  t.pop_back();  // the last newline: info() ends the line
  return t;
}
// Whatever the stream's stage, start again from its geometry in the source's pose.
void reset_to_source(wm::Stream& s) {
  s.positions = wm::positions_in_source_pose(s);
  s.pose.reset();
  s.hierarchy.reset();
  s.wavelets = {};
  s.mark.reset();
}

wmcli::Result normalize_one(const wmcli::Session& session, const wmcli::Input& in, bool inverse, bool json) {
  // 1. Read (a mesh file, or a .wmc at any stage).
  bool stream_input = false;
  wm::Stream s = wmcli::read_stream(in.path, &stream_input);
  if (inverse && !stream_input)
    throw wm::InputError(in.name, "", "--inverse needs a normalized .wmc stream, not a mesh file");
  if (inverse && !s.pose) throw wm::InputError(in.name, "", "stream is not normalized: nothing to invert");
  for (const auto& w : s.source.warnings) wmcli::warn(in.name + ": " + w);
  const wm::Format own = stream_input ? wm::Format::wmc : s.source.format;
  const wmcli::Destination dest = session.destination(in, wm::Format::wmc, own);
  // 2. The pose step, or its inverse.
  wmcli::Result r;
  if (inverse) {
    wmcli::info(pose_text(in.name, *s.pose));
    reset_to_source(s);
    if (json)
      r.json = wmcli::json_head(in.name) +
               ",\"inverse\":true,\"vertices\":" + std::to_string(s.source.mesh.num_vertices()) + "}";
  } else {
    reset_to_source(s);
    wm::normalize_stream(s);
    wmcli::info(pose_text(in.name, *s.pose));
    if (json) r.json = pose_json(in.name, *s.pose);
  }
  // 3. Write the stream, or the geometry in a mesh format.
  if (dest.format == wm::Format::wmc) {
    wmcli::write_output(dest.path, wm::write_wmc(s));
  } else {
    wm::Output o = wm::write_document(s.source, s.positions, wmcli::write_options(dest.path, dest.format));
    for (const auto& w : o.warnings) wmcli::warn(in.name + ": " + w);
    wmcli::write_output(dest.path, o);
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{kInfo.description, kInfo.name};
  wmcli::Common common;
  bool inverse = false;
  wmcli::add_common(app, common, kInfo);
  app.add_flag("--inverse", inverse, "Map a normalized .wmc stream back to its original pose");
  app.add_flag("--print-pose", common.verbose, "Print each component's pose on stderr (same as -v)");

  return wmcli::run(kInfo, app, argc, argv, common, [&]() {
    wmcli::Session session(kInfo, common, wmcli::Natural::stream);
    return session.each([&](const wmcli::Input& in) { return normalize_one(session, in, inverse, common.json); });
  });
}
