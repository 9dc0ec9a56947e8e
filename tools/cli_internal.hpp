// Private parts of the CLI layer shared by its files (cli.cpp, cli_session.cpp, cli_output.cpp,
// cli_doc.cpp). Not for the tools.
#pragma once

#include <sys/types.h>

#include <mutex>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "cli.hpp"

namespace wmcli::detail {

// The state of one run of a tool (one process).
struct RunState {
  std::string tool = "wm";
  bool quiet = false, verbose = false, in_place = false;
  std::string resource_root;  // --resource-root: where a glTF's external files may be read
  // (device, inode) of every input file: an output that is one of them is refused unless
  // --in-place.
  std::vector<std::pair<dev_t, ino_t>> inputs;
  std::mutex mutex;               // guards `claimed` and the sidecar records
  std::set<std::string> claimed;  // main outputs written in this run
};
RunState& state();

// Messages through the active console (around its progress bar), else straight to stderr.
void emit_stderr(const std::string& line);
using Emitter = void (*)(void*, const std::string&);
void set_console(Emitter emitter, void* console);

// Process set-up of run(): closed standard descriptors reopened on /dev/null (so that no file
// the tool opens becomes "stdout"), SIGPIPE ignored (a closed pipe is a failed write),
// SIGINT/SIGTERM/SIGHUP remove the live temporary files before the process dies.
void prepare_process();

// The "Examples / Exit codes / Environment / See also" part of --help.
std::string help_footer(const ToolInfo& info);
// The man page (roff, section 1), the bash and the zsh completion functions of a tool.
std::string man_page(const ToolInfo& info, const CLI::App& app);
std::string bash_completion(const ToolInfo& info, const CLI::App& app);
std::string zsh_completion(const ToolInfo& info, const CLI::App& app);

// "The following argument was not expected: --gama" → " (did you mean --gamma?)", or "".
std::string suggestion(const CLI::App& app, int argc, char** argv);

}  // namespace wmcli::detail
