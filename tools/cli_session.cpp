// The one per-input loop of every tool (Session) and the console that prints its results in
// input order, its progress bar and its summary.
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>
#include <new>
#include <optional>
#include <sstream>

#include "cli.hpp"
#include "cli_internal.hpp"
#include "wm/error.hpp"
#include "wm/threads.hpp"

namespace wmcli {

// ---- stderr through the console --------------------------------------------------------------

namespace {
std::mutex g_console_mutex;
detail::Emitter g_emitter = nullptr;
void* g_console = nullptr;
}  // namespace

void detail::set_console(Emitter emitter, void* console) {
  std::lock_guard<std::mutex> lock(g_console_mutex);
  g_emitter = emitter;
  g_console = console;
}

void detail::emit_stderr(const std::string& line) {
  {
    std::lock_guard<std::mutex> lock(g_console_mutex);
    if (g_emitter) return g_emitter(g_console, line);
  }
  std::fprintf(stderr, "%s\n", line.c_str());
}

// ---- the console ----------------------------------------------------------------------------

// Serializes stderr and stdout while inputs run in parallel: messages are printed around the
// progress bar (a terminal only), results in input order as soon as they and the ones before
// them are done.
struct Session::Console {
  struct Done {
    Result result;
    bool failed = false;
    int code = kOk;
  };

  Console(const ToolInfo& info, const Common& common, std::size_t total)
      : info_(info),
        json_(common.json),
        total_(total),
        done_(total),
        bar_(total > 1 && !common.quiet && ::isatty(STDERR_FILENO)),
        start_(std::chrono::steady_clock::now()) {}

  static void emit(void* self, const std::string& line) { static_cast<Console*>(self)->message(line); }

  void message(const std::string& line) {
    std::lock_guard<std::mutex> lock(mutex_);
    erase_bar();
    std::fprintf(stderr, "%s\n", line.c_str());
    draw_bar();
  }

  void finish(std::size_t i, Done d) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++finished_;
    if (d.failed) ++failed_;
    else if (d.result.counted && d.code == kOk) ++counted_;
    worst_ = std::max(worst_, d.code);
    done_[i] = std::move(d);
    erase_bar();
    print_due();
    draw_bar();
  }

  // The summary of a run of several inputs; returns the worst exit code.
  int close() {
    std::lock_guard<std::mutex> lock(mutex_);
    erase_bar();
    bar_ = false;
    if (total_ > 1) print_summary();
    return worst_;
  }

private:
  void print_due() {
    for (; next_ < total_ && done_[next_]; ++next_) {
      const Result& r = done_[next_]->result;
      const std::string& text = json_ ? r.json : r.text;
      if (!text.empty()) out(text.back() == '\n' ? text : text + "\n");
      done_[next_].reset();  // printed: free it
    }
  }

  // A failed write on stdout is reported once and makes the run exit 4.
  void out(const std::string& text) {
    if (stdout_failed_) return;
    try {
      print_stdout(text);
    } catch (const wm::OutputError& e) {
      stdout_failed_ = true;
      worst_ = std::max(worst_, int(kOutput));
      std::fprintf(stderr, "%s: error: %s\n", info_.name.c_str(), e.what());
    }
  }

  void print_summary() {
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const std::size_t other = total_ - counted_ - failed_;
    if (json_) {
      std::ostringstream o;
      o << "{\"summary\":{\"tool\":" << json_string(info_.name) << ",\"files\":" << total_ << ","
        << json_string(info_.counted) << ":" << counted_;
      if (!info_.exit_one.empty()) o << "," << json_string(info_.exit_one) << ":" << other;
      o << ",\"failed\":" << failed_ << ",\"seconds\":" << json_number(double(long(secs * 1000)) / 1000) << "}}\n";
      out(o.str());
    } else if (::isatty(STDERR_FILENO) && !detail::state().quiet) {
      std::fprintf(stderr, "%s: %zu files, %zu %s", info_.name.c_str(), total_, counted_, info_.counted.c_str());
      if (!info_.exit_one.empty()) std::fprintf(stderr, ", %zu %s", other, info_.exit_one.c_str());
      std::fprintf(stderr, ", %zu failed, %.1f s\n", failed_, secs);
    }
  }

  void erase_bar() {
    if (bar_) std::fprintf(stderr, "\r\033[K");
  }
  void draw_bar() {
    if (!bar_) return;
    const int width = 30;
    int filled = total_ ? int(finished_ * std::size_t(width) / total_) : width;
    std::string bar(std::size_t(filled), '#');
    bar.resize(std::size_t(width), '.');
    std::fprintf(stderr, "%s: [%s] %zu/%zu files", info_.name.c_str(), bar.c_str(), finished_, total_);
    if (failed_) std::fprintf(stderr, ", %zu failed", failed_);
    std::fflush(stderr);
  }

  const ToolInfo& info_;
  bool json_;
  std::mutex mutex_;
  std::size_t total_, finished_ = 0, failed_ = 0, counted_ = 0, next_ = 0;
  std::vector<std::optional<Done>> done_;
  bool bar_, stdout_failed_ = false;
  int worst_ = kOk;
  std::chrono::steady_clock::time_point start_;
};

// ---- the session ----------------------------------------------------------------------------

namespace {

// mkdir -p: the folder of --out-dir is created when missing.
void make_dirs(const std::string& dir) {
  for (std::size_t pos = 1; pos <= dir.size(); ++pos) {
    if (pos != dir.size() && dir[pos] != '/') continue;
    std::string part = dir.substr(0, pos);
    if (::mkdir(part.c_str(), 0777) != 0 && errno != EEXIST)
      throw wm::OutputError(dir, "", std::string("cannot create folder: ") + std::strerror(errno));
  }
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) throw wm::OutputError(dir, "", "not a folder");
}

// The format an input's name promises (the precheck runs before anything is read).
wm::Format guessed_format(const std::string& input) {
  return input == "-" ? wm::Format::unknown : wm::format_from_extension(input);
}

bool same_file(const struct stat& st, const std::vector<std::pair<dev_t, ino_t>>& ids) {
  for (const auto& id : ids)
    if (id.first == st.st_dev && id.second == st.st_ino) return true;
  return false;
}

void check_options(const Common& c, std::size_t count) {
  if (!c.output.empty() && !c.out_dir.empty()) throw wm::UsageError("-o and --out-dir exclude each other");
  if (count > 1 && !c.output.empty() && c.output != "-") throw wm::UsageError("several inputs need --out-dir, not -o");
  const bool to_files = !c.out_dir.empty() || (!c.output.empty() && c.output != "-") || c.in_place;
  if (count > 1 && !to_files) throw wm::UsageError("several inputs need --out-dir (or --in-place)");
  if (c.json && !to_files) throw wm::UsageError("--json prints on stdout: write the result with -o or --out-dir");
}

}  // namespace

Session::Session(const ToolInfo& info, const Common& common, Natural natural)
    : info_(info), common_(common), natural_(natural), inputs_(common.inputs) {
  if (inputs_.empty()) inputs_.push_back("-");
  if (natural == Natural::none) {
    if (!common.output.empty() || !common.out_dir.empty() || common.in_place)
      throw wm::UsageError(info.writes ? "this mode writes no file: drop -o, --out-dir and --in-place"
                                       : info.name + " writes no file: drop -o and --out-dir");
    return;
  }
  check_options(common, inputs_.size());
  detail::RunState& st = detail::state();
  for (const std::string& in : inputs_) {
    struct stat s {};
    if (in != "-" && ::stat(in.c_str(), &s) == 0 && S_ISREG(s.st_mode)) st.inputs.emplace_back(s.st_dev, s.st_ino);
  }
  if (common.in_place && common.output.empty() && common.out_dir.empty())
    for (const std::string& in : inputs_)
      if (in == "-") throw wm::UsageError("--in-place replaces input files: stdin cannot be replaced");
  // No two inputs write one file; no output replaces an input by accident (by the names).
  std::map<std::string, std::string> seen;
  for (std::size_t i = 0; i < inputs_.size(); ++i) {
    const wm::Format own = guessed_format(inputs_[i]);
    const wm::Format nat = natural == Natural::stream ? wm::Format::wmc
                           : natural == Natural::same ? own
                                                      : wm::Format::unknown;
    Destination d = destination(Input{i, inputs_[i], display_name(inputs_[i])}, nat, own);
    if (d.path == "-") continue;
    if (d.format == wm::Format::unknown) d.path = dir_of(d.path) + "/" + stem(d.path) + ".*";
    auto [it, fresh] = seen.emplace(d.path, inputs_[i]);
    if (!fresh)
      throw wm::UsageError("inputs " + it->second + " and " + inputs_[i] + " would both be written to " + d.path);
    struct stat s {};
    if (!common.in_place && ::stat(d.path.c_str(), &s) == 0 && same_file(s, st.inputs))
      throw wm::UsageError(d.path + ": is one of the inputs: give --in-place to replace it, or another output name");
  }
  if (!common.out_dir.empty()) make_dirs(common.out_dir);
}

Session::~Session() { detail::set_console(nullptr, nullptr); }

Destination Session::destination(const Input& in, wm::Format natural, wm::Format own) const {
  const Common& c = common_;
  Destination d;
  // The path: -o, --out-dir/NAME, the input itself (--in-place alone), or stdout.
  const bool replace = c.in_place && c.output.empty() && c.out_dir.empty();
  if (!c.output.empty()) d.path = c.output;
  else if (replace) d.path = in.path;
  else d.path = c.out_dir.empty() ? "-" : "";
  // The format: -o's extension, else --format, else the input's own (--in-place alone), else
  // the tool's rule; a glTF on stdout is a GLB unless asked for.
  wm::Format from_ext = d.path.empty() || d.path == "-" ? wm::Format::unknown : wm::format_from_extension(d.path);
  if (from_ext != wm::Format::unknown) {
    if (!c.format.empty() && wm::format_from_name(c.format) != from_ext)
      throw wm::UsageError("--format " + c.format + " contradicts the extension of " + d.path);
    d.format = from_ext;
  } else if (!c.format.empty()) {
    d.format = wm::format_from_name(c.format);
  } else {
    d.format = replace && own != wm::Format::unknown ? own : natural;
  }
  if (d.path == "-" && d.format == wm::Format::gltf && c.format.empty()) d.format = wm::Format::glb;
  if (d.path.empty()) {  // --out-dir: the input's name, or its stem with the format's extension
    std::string dir = c.out_dir;
    while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
    const bool keep =
        in.path != "-" && d.format != wm::Format::unknown && wm::format_from_extension(in.path) == d.format;
    const std::string name = in.path == "-" ? "stdin" : keep ? base_name(in.path) : stem(in.path);
    d.path = dir + "/" + name +
             (keep || d.format == wm::Format::unknown ? "" : std::string(".") + wm::format_name(d.format));
  }
  return d;
}

namespace {

// The message and exit code of an exception escaping one input's body.
std::pair<int, std::string> classify(const std::string& name) {
  try {
    throw;
  } catch (const wm::UsageError& e) {
    return {kUsage, e.what()};
  } catch (const wm::InputError& e) {
    return {kInput, e.what()};
  } catch (const wm::OutputError& e) {
    return {kOutput, e.what()};
  } catch (const std::bad_alloc&) {
    return {kInternal, name + ": out of memory"};
  } catch (const std::exception& e) {
    return {kInternal, std::string("internal: ") + name + ": " + e.what()};
  } catch (...) {
    return {kInternal, std::string("internal: ") + name + ": unknown exception"};
  }
}

std::string json_error(const std::string& name, int code, const std::string& message) {
  return "{\"tool\":" + json_string(tool_name()) + ",\"version\":\"" WM_VERSION "\",\"file\":" + json_string(name) +
         ",\"status\":\"error\",\"exit_code\":" + std::to_string(code) + ",\"error\":" + json_string(message) + "}";
}

}  // namespace

int Session::each(const std::function<Result(const Input&)>& body) {
  console_ = std::make_unique<Console>(info_, common_, inputs_.size());
  detail::set_console(&Console::emit, console_.get());
  wm::parallel_each(inputs_.size(), [&](std::size_t i) {
    const Input in{i, inputs_[i], display_name(inputs_[i])};
    Console::Done d;
    try {
      d.result = body(in);
      d.code = d.result.code;
    } catch (...) {
      auto [code, message] = classify(in.name);
      console_->message(tool_name() + ": error: " + message);
      d.failed = true;
      d.code = code;
      d.result.json = json_error(in.name, code, message);
    }
    console_->finish(i, std::move(d));
  });
  int code = console_->close();
  detail::set_console(nullptr, nullptr);
  return code;
}

}  // namespace wmcli
