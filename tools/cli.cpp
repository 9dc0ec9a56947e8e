// The CLI layer: common options, run() (parse, help, errors → exit codes), keys, JSON, names.
#include "cli.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "cli_internal.hpp"
#include "wm/error.hpp"
#include "wm/threads.hpp"

namespace wmcli {

namespace detail {
RunState& state() {
  static RunState s;
  return s;
}
}  // namespace detail

const std::string& tool_name() { return detail::state().tool; }

void add_common(CLI::App& app, Common& c, const ToolInfo& info) {
  // Every option's default is shown in --help and the man page.
  app.option_defaults()->always_capture_default();
  app.add_option("inputs", c.inputs, "Input files (none, or '-': stdin)");
  if (info.writes) {
    app.add_option("-o,--output", c.output, "Output file (default: stdout)");
    app.add_option("--format", c.format, "Output format (default: by the -o extension, else the tool's own rule)")
        ->check(CLI::IsMember({"obj", "ply", "off", "stl", "gltf", "glb", "wmc"}));
    app.add_option("--out-dir", c.out_dir,
                   "Write each result into this folder (created if missing), under the "
                   "input's name");
    app.add_flag("--in-place", c.in_place,
                 "Allow an output to replace an input (alone: each input is replaced, "
                 "atomically, in its own format)");
  }
  app.add_option("--resource-root", c.resource_root,
                 "A glTF's buffers and images may be read from this folder "
                 "(and below) only; default: the glTF's own folder")
      ->check(CLI::ExistingDirectory);
  app.add_flag("--json", c.json,
               "Machine-readable results on stdout: one JSON object per input, one line each "
               "(a last {\"summary\":…} line after several inputs)");
  app.add_flag("-v,--verbose", c.verbose, "More messages on stderr");
  app.add_flag("-q,--quiet", c.quiet, "No warnings on stderr");
  app.add_option("--threads", c.threads, "Worker threads (0 = all cores); results do not depend on it")
      ->check(CLI::Range(0, 1024));
  app.set_version_flag("--version", info.name + " " + WM_VERSION);
}

namespace {

int print_error(const std::string& message, int code) {
  detail::emit_stderr(tool_name() + ": error: " + message);
  return code;
}

// --help, --version: printed through the checked stdout (a closed stdout is exit 4).
int answer_success(CLI::App& app, const CLI::ParseError& e) {
  std::ostringstream out, err;
  app.exit(e, out, err);
  try {
    print_stdout(out.str());
  } catch (const wm::OutputError& x) {
    return print_error(x.what(), kOutput);
  }
  return kOk;
}

// --generate man|bash|zsh: the documentation generated from the same source as --help.
int generate(const ToolInfo& info, const CLI::App& app, const std::string& what) {
  std::string text = what == "man"    ? detail::man_page(info, app)
                     : what == "bash" ? detail::bash_completion(info, app)
                                      : detail::zsh_completion(info, app);
  print_stdout(text);
  return kOk;
}

// The body, with libwm's typed errors mapped to the exit codes.
int guarded(const std::function<int()>& body) {
  try {
    return body();
  } catch (const wm::UsageError& e) {
    return print_error(e.what(), kUsage);
  } catch (const wm::InputError& e) {
    return print_error(e.what(), kInput);
  } catch (const wm::OutputError& e) {
    return print_error(e.what(), kOutput);
  } catch (const std::bad_alloc&) {
    return print_error("out of memory", kInternal);
  } catch (const std::exception& e) {
    return print_error(std::string("internal: ") + e.what(), kInternal);
  } catch (...) {
    return print_error("internal: unknown exception", kInternal);
  }
}

}  // namespace

int run(const ToolInfo& info, CLI::App& app, int argc, char** argv, const Common& common,
        const std::function<int()>& body) {
  detail::state().tool = info.name;
  detail::prepare_process();
  app.footer(detail::help_footer(info));
  // The packagers' --generate WHAT, alone on the command line (a tool with required
  // subcommands would not parse without one).
  if (argc == 3 && std::strcmp(argv[1], "--generate") == 0) {
    const std::string what = argv[2];
    if (what != "man" && what != "bash" && what != "zsh") return print_error("--generate man, bash or zsh", kUsage);
    return guarded([&] { return generate(info, app, what); });
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return answer_success(app, e);  // --help, --version
    print_error(std::string(e.what()) + detail::suggestion(app, argc, argv), kUsage);
    detail::emit_stderr("Run '" + info.name + " --help' for the options, 'man " + info.name + "' for the manual.");
    return kUsage;
  }
  detail::RunState& st = detail::state();
  st.quiet = common.quiet;
  st.resource_root = common.resource_root;
  st.verbose = common.verbose;
  st.in_place = common.in_place;
  return guarded([&] {
    wm::ThreadLimit limit(common.threads);
    int code = body();
    if (std::fflush(stdout) != 0)
      throw wm::OutputError("<stdout>", "", std::string("write failed: ") + std::strerror(errno));
    return code;
  });
}

void warn(const std::string& message) {
  if (!detail::state().quiet) detail::emit_stderr(tool_name() + ": warning: " + message);
}

void alert(const std::string& message) { detail::emit_stderr(tool_name() + ": warning: " + message); }

void note(const std::string& message) {
  if (!detail::state().quiet) detail::emit_stderr(tool_name() + ": " + message);
}

void info(const std::string& message) {
  const detail::RunState& st = detail::state();
  if (st.verbose && !st.quiet) detail::emit_stderr(tool_name() + ": " + message);
}

std::string display_name(const std::string& path) { return path == "-" ? "<stdin>" : path; }

std::string dir_of(const std::string& path) {
  auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

std::string base_name(const std::string& path) {
  auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

std::string stem(const std::string& path) {
  std::string b = base_name(path);
  auto dot = b.find_last_of('.');
  return dot == std::string::npos || dot == 0 ? b : b.substr(0, dot);
}

std::string json_head(const std::string& file) {
  return "{\"tool\":" + json_string(tool_name()) + ",\"version\":\"" WM_VERSION "\",\"file\":" + json_string(file) +
         ",\"status\":\"ok\"";
}

wm::WriteOptions write_options(const std::string& path, wm::Format format) {
  wm::WriteOptions wo;
  wo.format = format;
  if (path != "-" && !path.empty()) wo.output_stem = stem(path);
  return wo;
}

std::vector<std::uint8_t> read_input(const std::string& path) { return wm::read_file_bytes(path); }

wm::ReadOptions read_options(const std::string& path) {
  wm::ReadOptions ro;
  if (path != "-") ro.base_dir = dir_of(path);
  ro.resource_root = detail::state().resource_root;
  return ro;
}

wm::Document read_mesh_document(const std::string& path, const std::string& why) {
  const std::string name = display_name(path);
  auto bytes = read_input(path);
  if (!bytes.empty() && wm::detect_format(bytes.data(), bytes.size()) == wm::Format::wmc)
    throw wm::InputError(name, "", "a .wmc stream is not a mesh file: " + why);
  return wm::read_document(std::move(bytes), name, read_options(path));
}

wm::Stream read_stream(const std::string& path, bool* was_stream) {
  const std::string name = display_name(path);
  auto bytes = read_input(path);
  bool stream = !bytes.empty() && wm::detect_format(bytes.data(), bytes.size()) == wm::Format::wmc;
  if (was_stream) *was_stream = stream;
  if (stream) return wm::read_wmc(bytes, name);
  wm::Stream s;
  s.source = wm::read_document(std::move(bytes), name, read_options(path));
  s.positions = s.source.mesh.positions;
  return s;
}

// ---- keys ---------------------------------------------------------------------------------

void add_key_options(CLI::App& app, KeyOptions& k) {
  app.add_option("--key", k.key, "The key, any text. Visible to every user in `ps`: prefer --key-file or WM_KEY");
  app.add_option("--key-file", k.key_file, "Read the key from the first line of this file (keep it chmod 600)");
}

namespace {

std::string key_from_file(const std::string& path) {
  // The file's name is never repeated: a key typed here by mistake must not reach a log.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    throw wm::UsageError(std::string("cannot read the file given to --key-file (") + std::strerror(errno) + ")");
  std::string text;
  char buf[4096];
  for (;;) {  // the first line is the key: 64 KiB are plenty
    ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      int err = errno;
      ::close(fd);
      throw wm::UsageError(std::string("cannot read the file given to --key-file (") + std::strerror(err) + ")");
    }
    text.append(buf, std::size_t(n));
    if (n == 0 || text.find('\n') != std::string::npos || text.size() > 65536) break;
  }
  struct stat st {};
  const bool shared = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && (st.st_mode & (S_IRGRP | S_IROTH));
  ::close(fd);
  if (shared) warn("the key file given to --key-file can be read by other users (chmod 600 it)");
  std::string key = text.substr(0, text.find('\n'));
  if (!key.empty() && key.back() == '\r') key.pop_back();
  if (key.empty()) throw wm::UsageError("the first line of the file given to --key-file is empty");
  return key;
}

}  // namespace

std::string resolve_key(const KeyOptions& k) {
  if (!k.key.empty() && !k.key_file.empty()) throw wm::UsageError("--key and --key-file exclude each other");
  if (!k.key.empty()) return k.key;
  if (!k.key_file.empty()) return key_from_file(k.key_file);
  if (const char* env = std::getenv("WM_KEY"); env && *env) return env;
  throw wm::UsageError("no key: give --key-file FILE, the environment variable WM_KEY, or --key TEXT");
}

// ---- JSON ---------------------------------------------------------------------------------

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (unsigned char ch : s) {
    switch (ch) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\t': o += "\\t"; break;
      case '\r': o += "\\r"; break;
      default:
        if (ch < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", ch);
          o += buf;
        } else {
          o += char(ch);
        }
    }
  }
  return o + "\"";
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace wmcli
