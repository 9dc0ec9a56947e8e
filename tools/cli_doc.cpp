// Documentation generated from the same source as --help (the CLI::App and the ToolInfo): the
// help's footer, the man page, the bash and zsh completions, and "did you mean" suggestions.
#include <sys/stat.h>

#include <algorithm>
#include <cstring>
#include <sstream>

#include "cli.hpp"
#include "cli_internal.hpp"

namespace wmcli {

namespace {

// The options a reader sees: not positional, not hidden (group "").
std::vector<const CLI::Option*> visible_options(const CLI::App& app) {
  return app.get_options([](const CLI::Option* o) { return !o->get_positional() && !o->get_group().empty(); });
}

std::vector<const CLI::App*> subcommands(const CLI::App& app) {
  return app.get_subcommands([](const CLI::App*) { return true; });
}

bool is_flag(const CLI::Option& o) { return o.get_type_name().empty(); }

// "TEXT:{obj,ply}" → {"obj", "ply"}.
std::vector<std::string> choices(const CLI::Option& o) {
  std::vector<std::string> out;
  const std::string t = o.get_type_name();
  auto open = t.find('{'), close = t.rfind('}');
  if (open == std::string::npos || close == std::string::npos || close < open) return out;
  std::istringstream in(t.substr(open + 1, close - open - 1));
  for (std::string w; std::getline(in, w, ',');) out.push_back(w);
  return out;
}

bool takes_file(const std::string& lname) {
  for (const char* f : {"output", "key-file", "keys", "heatmap", "reference"})
    if (lname == f) return true;
  return false;
}
bool takes_folder(const std::string& lname) { return lname == "out-dir" || lname == "resource-root"; }

std::string roff(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '\\') o += "\\e";
    else if (c == '-') o += "\\-";
    else o += c;
  }
  if (!o.empty() && (o[0] == '.' || o[0] == '\'')) o = "\\&" + o;
  return o;
}

// ".TP" entries for the options of one app.
void man_options(std::ostringstream& m, const CLI::App& app) {
  for (const CLI::Option* o : visible_options(app)) {
    m << ".TP\n";
    bool first = true;
    for (const std::string& s : o->get_snames())
      m << (first ? "" : ", ") << "\\fB\\-" << roff(s) << "\\fR", first = false;
    for (const std::string& l : o->get_lnames())
      m << (first ? "" : ", ") << "\\fB\\-\\-" << roff(l) << "\\fR", first = false;
    if (!is_flag(*o)) m << " \\fI" << roff(o->get_type_name()) << "\\fR";
    m << "\n" << roff(o->get_description());
    if (!is_flag(*o) && !o->get_default_str().empty()) m << " (default: " << roff(o->get_default_str()) << ")";
    m << "\n";
  }
}

std::string upper(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::toupper(c)); });
  return s;
}

const char* const kExitCodes[] = {"success",
                                  "",
                                  "usage error: unknown option, value out of range, conflicting options",
                                  "bad input: unreadable, malformed, or not what the tool needs",
                                  "an output cannot be written (also a full disk or a closed stdout)",
                                  "internal error"};

// Edits (insert, delete, substitute, swap two neighbours) that turn a into b.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i)
    for (std::size_t j = 1; j <= b.size(); ++j) {
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[a.size()][b.size()];
}

}  // namespace

std::vector<std::string> option_names(const CLI::App& app) {
  std::vector<std::string> names;
  auto add = [&](const CLI::App& a) {
    for (const CLI::Option* o : visible_options(a))
      for (const std::string& l : o->get_lnames())
        if (std::find(names.begin(), names.end(), "--" + l) == names.end()) names.push_back("--" + l);
  };
  add(app);
  for (const CLI::App* s : subcommands(app)) add(*s);
  return names;
}

std::string closest(const std::string& word, const std::vector<std::string>& candidates) {
  const std::size_t limit = word.size() <= 4 ? 1 : word.size() <= 9 ? 2 : 3;
  std::string best;
  std::size_t best_d = limit + 1;
  for (const std::string& c : candidates) {
    std::size_t d = edit_distance(word, c);
    if (d < best_d) best_d = d, best = c;
  }
  return best;
}

std::string detail::help_footer(const ToolInfo& info) {
  std::ostringstream f;
  f << "Examples:\n";
  for (const Example& e : info.examples) f << "  " << e.command << "\n      " << e.what << "\n";
  f << "\nExit codes:\n";
  for (int c = 0; c <= 5; ++c) {
    const std::string what = c == 1 ? info.exit_one : kExitCodes[c];
    if (!what.empty()) f << "  " << c << "  " << what << "\n";
  }
  f << "\nEnvironment:\n";
  if (info.uses_key)
    f << "  WM_KEY  the key when neither --key nor --key-file is given. Prefer it or --key-file to --key,\n"
         "          whose value every user of the machine can see in `ps`.\n";
  f << "  (" << (info.uses_key ? "no other variable" : "no variable") << " is read)\n";
  f << "\nThe manual: man " << info.name << ".";
  return f.str();
}

std::string detail::man_page(const ToolInfo& info, const CLI::App& app) {
  std::ostringstream m;
  m << ".TH " << upper(info.name) << " 1 \"\" \"wm " WM_VERSION "\" \"User Commands\"\n"
    << ".SH NAME\n"
    << roff(info.name) << " \\- " << roff(info.summary) << "\n"
    << ".SH SYNOPSIS\n.B " << roff(info.name) << "\n"
    << (subcommands(app).empty() ? "" : "\\fICOMMAND\\fR [\\fICOMMAND OPTIONS\\fR] ")
    << "[\\fIOPTIONS\\fR] [\\fIINPUT\\fR...]\n"
    << ".SH DESCRIPTION\n"
    << roff(info.description) << "\n.SH OPTIONS\n";
  man_options(m, app);
  if (!subcommands(app).empty()) {
    m << ".SH COMMANDS\n";
    for (const CLI::App* s : subcommands(app)) {
      m << ".SS " << roff(s->get_name()) << "\n" << roff(s->get_description()) << "\n";
      man_options(m, *s);
    }
  }
  m << ".SH EXAMPLES\n";
  for (const Example& e : info.examples) m << ".TP\n\\fB" << roff(e.command) << "\\fR\n" << roff(e.what) << "\n";
  m << ".SH EXIT STATUS\n";
  for (int c = 0; c <= 5; ++c) {
    const std::string what = c == 1 ? info.exit_one : kExitCodes[c];
    if (!what.empty()) m << ".TP\n.B " << c << "\n" << roff(what) << "\n";
  }
  m << ".SH ENVIRONMENT\n";
  if (info.uses_key)
    m << ".TP\n.B WM_KEY\nThe key, when neither \\fB\\-\\-key\\fR nor \\fB\\-\\-key\\-file\\fR is given. Prefer it or "
         "\\fB\\-\\-key\\-file\\fR to \\fB\\-\\-key\\fR, whose value every user of the machine can see in \\fBps\\fR(1).\n";
  else m << "No environment variable is read.\n";
  m << ".SH SEE ALSO\n";
  bool first = true;
  for (const char* t :
       {"wm-normalize", "wm-analyze", "wm-embed", "wm-synthesize", "wm-detect", "wm-attack", "wm-compare"})
    if (info.name != t) m << (first ? "" : ",\n") << "\\fB" << roff(t) << "\\fR(1)", first = false;
  m << "\n";
  return m.str();
}

namespace {

std::string shell_function(const std::string& tool) {
  std::string f = "_" + tool;
  std::replace(f.begin(), f.end(), '-', '_');
  return f;
}

// The "case $prev in" arms of the bash completion: values for the options that take one.
void bash_value_cases(std::ostringstream& b, const CLI::App& app) {
  std::vector<std::string> done;
  auto arm = [&](const CLI::App& a) {
    for (const CLI::Option* o : visible_options(a)) {
      if (is_flag(*o) || o->get_lnames().empty()) continue;
      const std::string& l = o->get_lnames()[0];
      if (std::find(done.begin(), done.end(), l) != done.end()) continue;
      done.push_back(l);
      std::string pattern = "--" + l;
      for (const std::string& s : o->get_snames()) pattern += "|-" + s;
      const auto words = choices(*o);
      b << "    " << pattern << ") ";
      if (!words.empty()) {
        std::string w;
        for (const auto& x : words) w += (w.empty() ? "" : " ") + x;
        b << "COMPREPLY=($(compgen -W \"" << w << "\" -- \"$cur\")); return ;;\n";
      } else if (takes_file(l)) {
        b << "compopt -o filenames 2>/dev/null; COMPREPLY=($(compgen -f -- \"$cur\")); return ;;\n";
      } else if (takes_folder(l)) {
        b << "compopt -o filenames 2>/dev/null; COMPREPLY=($(compgen -d -- \"$cur\")); return ;;\n";
      } else {
        b << "return ;;\n";  // a number or a text: nothing to offer
      }
    }
  };
  arm(app);
  for (const CLI::App* s : subcommands(app)) arm(*s);
}

std::string long_names(const CLI::App& a) {
  std::string w;
  for (const CLI::Option* o : visible_options(a))
    for (const std::string& l : o->get_lnames()) w += (w.empty() ? "--" : " --") + l;
  return w;
}

}  // namespace

std::string detail::bash_completion(const ToolInfo& info, const CLI::App& app) {
  std::ostringstream b;
  const std::string fn = shell_function(info.name);
  std::string subs;
  for (const CLI::App* s : subcommands(app)) subs += (subs.empty() ? "" : " ") + s->get_name();
  b << "# bash completion of " << info.name << " (generated by " << info.name << " --generate bash)\n"
    << fn << "() {\n"
    << "  local cur=${COMP_WORDS[COMP_CWORD]} prev=${COMP_WORDS[COMP_CWORD-1]} sub= i\n";
  if (!subs.empty()) {
    std::string pattern = subs;
    std::replace(pattern.begin(), pattern.end(), ' ', '|');
    b << "  for ((i = 1; i < COMP_CWORD; i++)); do\n"
      << "    case ${COMP_WORDS[i]} in " << pattern << ") sub=${COMP_WORDS[i]}; break ;; esac\n"
      << "  done\n";
  }
  b << "  case $prev in\n";
  bash_value_cases(b, app);
  b << "  esac\n  local opts=\"" << long_names(app) << "\"\n";
  if (!subs.empty()) {
    b << "  case $sub in\n";
    for (const CLI::App* s : subcommands(app))
      b << "    " << s->get_name() << ") opts=\"$opts " << long_names(*s) << "\" ;;\n";
    b << "  esac\n";
  }
  b << "  if [[ $cur == -* ]]; then COMPREPLY=($(compgen -W \"$opts\" -- \"$cur\")); return; fi\n";
  if (!subs.empty())
    b << "  if [[ -z $sub ]]; then COMPREPLY=($(compgen -W \"" << subs << "\" -- \"$cur\")); return; fi\n";
  b << "  compopt -o filenames 2>/dev/null; COMPREPLY=($(compgen -f -- \"$cur\"))\n}\n"
    << "complete -F " << fn << " " << info.name << "\n";
  return b.str();
}

namespace {

std::string zsh_quote(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '\'') o += "'\\''";
    else if (c == '[' || c == ']' || c == ':' || c == '\\') o += std::string("\\") + c;
    else o += c;
  }
  return o;
}

void zsh_specs(std::ostringstream& z, const CLI::App& a, std::vector<std::string>& done) {
  for (const CLI::Option* o : visible_options(a)) {
    std::vector<std::string> names;
    for (const std::string& s : o->get_snames()) names.push_back("-" + s);
    for (const std::string& l : o->get_lnames()) names.push_back("--" + l);
    if (names.empty() || std::find(done.begin(), done.end(), names.back()) != done.end()) continue;
    done.push_back(names.back());
    std::string desc = zsh_quote(o->get_description().substr(0, o->get_description().find(". ")));
    for (const std::string& n : names) {
      z << "    '" << n << "[" << desc << "]";
      if (!is_flag(*o)) {
        const std::string l = o->get_lnames().empty() ? "" : o->get_lnames()[0];
        const auto words = choices(*o);
        if (!words.empty()) {
          z << ":value:(";
          for (std::size_t i = 0; i < words.size(); ++i) z << (i ? " " : "") << words[i];
          z << ")";
        } else if (takes_file(l)) {
          z << ":file:_files";
        } else if (takes_folder(l)) {
          z << ":folder:_files -/";
        } else {
          z << ":value: ";
        }
      }
      z << "' \\\n";
    }
  }
}

}  // namespace

std::string detail::zsh_completion(const ToolInfo& info, const CLI::App& app) {
  std::ostringstream z;
  z << "#compdef " << info.name << "\n# zsh completion of " << info.name << " (generated by " << info.name
    << " --generate zsh)\n_arguments -s \\\n";
  std::vector<std::string> done;
  zsh_specs(z, app, done);
  for (const CLI::App* s : subcommands(app)) zsh_specs(z, *s, done);
  if (!subcommands(app).empty()) {
    z << "    '1:command:((";
    for (const CLI::App* s : subcommands(app)) z << s->get_name() << "\\:" << zsh_quote(s->get_description()) << " ";
    z << "))' \\\n";
  }
  z << "    '*:input:_files'\n";
  return z.str();
}

std::string detail::suggestion(const CLI::App& app, int argc, char** argv) {
  const std::vector<std::string> names = option_names(app);
  std::vector<std::string> subs;
  for (const CLI::App* s : subcommands(app)) subs.push_back(s->get_name());
  bool any_sub = false;
  for (int i = 1; i < argc; ++i) any_sub = any_sub || std::find(subs.begin(), subs.end(), argv[i]) != subs.end();
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--") break;
    if (a.rfind("--", 0) == 0) {
      a = a.substr(0, a.find('='));
      if (std::find(names.begin(), names.end(), a) != names.end() || a == "--help" || a == "--version") continue;
      std::string c = closest(a, names);
      if (!c.empty()) return " (did you mean " + c + "?)";
    } else if (!any_sub && !subs.empty() && a[0] != '-') {
      struct stat st {};
      if (::stat(a.c_str(), &st) == 0) continue;  // an input file
      std::string c = closest(a, subs);
      if (!c.empty()) return " (unknown command \"" + a + "\": did you mean " + c + "?)";
    }
  }
  return "";
}

}  // namespace wmcli
