// wm-synthesize: rebuild the full-resolution mesh from a stream's base and coefficients (paper
// eq. 3), undo the pose, and write the source document with only the positions changed.
// Thin: parse, call libwm; the loop over inputs is the CLI layer's (docs/cli.md).
#include "cli.hpp"
#include "wm/error.hpp"
#include "wm/watermark.hpp"

namespace {

const wmcli::ToolInfo kInfo{
    "wm-synthesize",
    "rebuild meshes from .wmc streams (the last stage of the staged chain)",
    "Rebuild the full-resolution mesh from a .wmc stream (wavelet synthesis, paper eq. 3), undo its pose and write the "
    "source document in its own format with only the vertex positions changed: the last stage of the staged chain. "
    "-o's extension or --format chooses another format; a glTF written on stdout is a GLB.",
    {{"wm-synthesize marked.wmc -o marked.glb", "The mesh of a marked stream, as a GLB."},
     {"wm-normalize m.obj | wm-analyze | wm-embed --key-file key.txt | wm-synthesize > marked.obj",
      "The end of the staged chain: the source's format (OBJ) on stdout."}},
    false,
    true,
    "written",
    ""};

// The JSON line of one input: where its mesh went.
wmcli::Result written(const wmcli::Input& in, const wmcli::Destination& dest) {
  wmcli::Result r;
  r.json = wmcli::json_head(in.name) + ",\"output\":" + wmcli::json_string(wmcli::display_name(dest.path)) +
           ",\"format\":\"" + wm::format_name(dest.format) + "\"}";
  return r;
}

wmcli::Result synthesize_one(const wmcli::Session& session, const wmcli::Input& in) {
  bool stream_input = false;
  wm::Stream s = wmcli::read_stream(in.path, &stream_input);
  if (!stream_input)
    throw wm::InputError(in.name, "", "a mesh file is not a .wmc stream: give the stream of wm-analyze or wm-embed");
  if (!s.hierarchy) throw wm::InputError(in.name, "", "the stream has no coefficients: analyse it first");
  s.positions = wm::synthesize_positions(s);
  const wmcli::Destination dest = session.destination(in, s.source.format, wm::Format::wmc);
  if (dest.format == wm::Format::wmc) {
    s.hierarchy.reset();
    s.wavelets = {};
    s.mark.reset();
    wmcli::write_output(dest.path, wm::write_wmc(s));
    return written(in, dest);
  }
  wm::Output o =
      wm::write_document(s.source, wm::positions_in_source_pose(s), wmcli::write_options(dest.path, dest.format));
  for (const auto& w : o.warnings) wmcli::warn(in.name + ": " + w);
  wmcli::write_output(dest.path, o);
  return written(in, dest);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{kInfo.description, kInfo.name};
  wmcli::Common common;
  wmcli::add_common(app, common, kInfo);
  return wmcli::run(kInfo, app, argc, argv, common, [&]() {
    wmcli::Session session(kInfo, common, wmcli::Natural::source);
    return session.each([&](const wmcli::Input& in) { return synthesize_one(session, in); });
  });
}
