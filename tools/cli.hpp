// The command-line layer shared by every wm tool (docs/cli.md is the contract it implements).
//
// A tool's main() describes itself (ToolInfo), builds a CLI::App with add_common() and its own
// options, and hands its body to run(). run() parses (with "did you mean" for a near miss),
// prints --help with its examples, exit codes and environment, validates, calls the body, and
// maps libwm's typed errors to the exit codes, printing "wm-TOOL: error: FILE:PLACE: what is
// wrong" on stderr.
//
// A body that processes inputs builds a Session and calls Session::each() once: the one
// per-input loop of every tool. It creates a missing --out-dir, refuses colliding outputs and
// outputs that would replace an input (unless --in-place), runs the inputs in parallel, goes on
// after a bad input, prints each input's report (or exactly one --json line, failures
// included) in input order, draws a progress bar on a terminal, ends a run of several inputs
// with one summary line, and returns the worst exit code.
//
// Outputs (write_output) are written to a temporary file named after the target and the tool,
// flushed to disk and renamed over the target; a target that is not a regular file is written
// into (a device, a FIFO) or refused (a directory, a symbolic link), never replaced; a replaced
// file keeps its mode; a .gltf and its sidecar files are published together under a lock of
// their folder, or not at all. Temporaries are removed on every error path, on SIGINT, SIGTERM
// and SIGHUP, and a later run removes those a killed run left. Every write to stdout is
// checked: a full disk, a closed stdout or a closed pipe (SIGPIPE) is exit 4 with a message.
#pragma once

#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "wm/document.hpp"
#include "wm/wmc.hpp"

namespace wmcli {

enum Exit : int { kOk = 0, kAbsent = 1, kUsage = 2, kInput = 3, kOutput = 4, kInternal = 5 };

// What a tool says about itself: the source of its --help, its man page and its completions.
struct Example {
  std::string command, what;
};
struct ToolInfo {
  std::string name;         // "wm-embed"
  std::string summary;      // one line (the man page's NAME)
  std::string description;  // the paragraph at the top of --help
  std::vector<Example> examples;
  bool uses_key = false;            // reads --key / --key-file / WM_KEY
  bool writes = true;               // writes files: has -o, --out-dir, --format and --in-place
  std::string counted = "written";  // the summary's word for an input that succeeded ("marked")
  std::string exit_one;             // the meaning of exit code 1, when the tool uses it
};

struct Common {
  std::vector<std::string> inputs;  // empty = stdin
  std::string output;               // -o; empty = stdout (or --out-dir)
  std::string format;               // --format
  std::string out_dir;              // --out-dir
  bool json = false, verbose = false, quiet = false, in_place = false;
  std::string resource_root;  // --resource-root; empty = the folder of each glTF
  int threads = 0;
};

// Adds the positional INPUT list, --json, -v/--verbose, -q/--quiet, --threads, --version and,
// for a tool that writes files, -o/--output, --format, --out-dir and --in-place.
void add_common(CLI::App& app, Common& common, const ToolInfo& info);

// Parses argv and runs body(); returns the process exit code. Also answers --help and the
// packagers' option --generate man|bash|zsh (the man page, the completion functions).
int run(const ToolInfo& info, CLI::App& app, int argc, char** argv, const Common& common,
        const std::function<int()>& body);

// The name of the running tool (for messages), set by run().
const std::string& tool_name();

// Logging on stderr, drawn around the progress bar.
void warn(const std::string& message);   // "wm-TOOL: warning: MESSAGE", unless --quiet
void alert(const std::string& message);  // "wm-TOOL: warning: MESSAGE", even with --quiet (what must
                                         // not go unseen, such as a weak mark)
void note(const std::string& message);   // "wm-TOOL: MESSAGE", unless --quiet
void info(const std::string& message);   // "wm-TOOL: MESSAGE", only with --verbose

std::string display_name(const std::string& path);  // "<stdin>" for "-"
std::string dir_of(const std::string& path);        // "." when there is no slash
std::string base_name(const std::string& path);
std::string stem(const std::string& path);  // base name without its last extension

// ---- the per-input loop -------------------------------------------------------------------

struct Input {
  std::size_t index = 0;
  std::string path;  // "-" for stdin
  std::string name;  // for messages: the path, or "<stdin>"
};

// What one input produced, printed by the loop in input order.
struct Result {
  std::string text;     // the report on stdout without --json (may be empty)
  std::string json;     // with --json: one JSON object (no newline); see json_head()
  bool counted = true;  // counts as the tool's `counted` word in the summary
  int code = kOk;       // kAbsent for wm-detect's verdict; errors are thrown instead
};

// Where a result goes and in which format.
struct Destination {
  std::string path;  // "-" = stdout
  wm::Format format = wm::Format::unknown;
};

// How the tool picks its output format when neither -o's extension nor --format decides.
enum class Natural {
  none,    // this run writes no file (a report on stdout): -o, --out-dir, --in-place refused
  stream,  // always .wmc (wm-normalize, wm-analyze)
  same,    // the input's own format: a mesh for a mesh, .wmc for a .wmc (wm-embed, wm-attack)
  source,  // a mesh in the format of the stream's source document (wm-synthesize)
};

class Session {
public:
  // Validates the output options against the inputs (several inputs need --out-dir, -o and
  // --out-dir exclude each other, --json needs the results written to files for a tool that
  // writes, no two inputs write one file, no output replaces an input unless --in-place),
  // creates a missing --out-dir. Throws UsageError / OutputError before any input is read.
  Session(const ToolInfo& info, const Common& common, Natural natural);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  const std::vector<std::string>& inputs() const { return inputs_; }

  // The destination of an input whose content is in format `own` and whose result the tool
  // would write in format `natural`: -o (its extension, else --format, else natural), or
  // --out-dir/NAME (the input's file name when the format is its own, else its stem and the
  // format's extension), or the input itself with --in-place alone, or stdout. A glTF on stdout
  // is written as GLB (a .gltf needs its sidecars beside it) unless --format gltf asks for it.
  Destination destination(const Input& input, wm::Format natural, wm::Format own) const;

  // Runs body for every input (in parallel, each on its own); an error in one is one line on
  // stderr (and its JSON line), the others go on. Returns the worst exit code (kOk < kAbsent <
  // kUsage < kInput < kOutput < kInternal).
  int each(const std::function<Result(const Input&)>& body);

private:
  struct Console;
  const ToolInfo& info_;
  const Common& common_;
  Natural natural_;
  std::vector<std::string> inputs_;
  std::unique_ptr<Console> console_;
};

// The beginning of a --json object for one input: {"tool":…,"version":…,"file":…,"status":"ok"
// (no closing brace: the tool appends its fields and "}").
std::string json_head(const std::string& file);

// ---- reading and writing ------------------------------------------------------------------

// Write options for a mesh output at `path`: the target format and, for .gltf, the stem that
// names its new buffer files after the output ("dir/model.gltf" → "model.bin").
wm::WriteOptions write_options(const std::string& path, wm::Format format);

// Writes out.bytes to `path` ("-" = stdout) with out.sidecars beside it, as described at the
// top of this header. Throws OutputError (exit 4), or UsageError for a target that is one of
// the inputs without --in-place, or binary data for a terminal.
void write_output(const std::string& path, const wm::Output& out);
void write_output(const std::string& path, const std::vector<std::uint8_t>& bytes);

// Writes text on stdout and flushes it; OutputError("<stdout>") when that fails.
void print_stdout(const std::string& text);

// The read options of an input: its folder for a .gltf's relative URIs, and --resource-root (or
// that folder) as the only place its external files may be read from.
wm::ReadOptions read_options(const std::string& path);

// Reads a whole input ("-" = stdin).
std::vector<std::uint8_t> read_input(const std::string& path);

// Reads an input as a mesh document (not a .wmc stream: InputError naming `why`, the tool's
// advice). .gltf resources are resolved beside the file.
wm::Document read_mesh_document(const std::string& path, const std::string& why);

// Reads an input as a stream: a .wmc as it is, a mesh file as a stream of its own positions
// (no pose, no hierarchy). "-" = stdin; .gltf resources are resolved beside the file.
wm::Stream read_stream(const std::string& path, bool* was_stream = nullptr);

// ---- keys ---------------------------------------------------------------------------------

// The key from --key, else --key-file (its first line), else the environment variable WM_KEY.
// UsageError when there is none or it is empty. A key is never printed or stored, and no
// message repeats the key file's name or text (a key given by mistake as the file name must
// not be echoed). A key file that other users can read gives a warning.
struct KeyOptions {
  std::string key, key_file;
};
void add_key_options(CLI::App& app, KeyOptions& k);
std::string resolve_key(const KeyOptions& k);

// ---- JSON ---------------------------------------------------------------------------------

// The JSON string literal of s.
std::string json_string(const std::string& s);
// Shortest round-trip text of a double ("null" for NaN and infinities).
std::string json_number(double v);

// ---- documentation ------------------------------------------------------------------------

// The closest of `candidates` to `word` (edits: insert, delete, substitute, swap neighbours)
// within 1 edit for up to 4 letters, 2 up to 9, else 3; "" when none is that close.
std::string closest(const std::string& word, const std::vector<std::string>& candidates);

// Long option names ("--key") of an app and, in order, of its subcommands.
std::vector<std::string> option_names(const CLI::App& app);

}  // namespace wmcli
