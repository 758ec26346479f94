#include "hotfire/cmdline/daemon_flags.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "absl/flags/commandlineflag.h"
#include "absl/flags/parse.h"
#include "absl/flags/reflection.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "hotfire/cmdline/suggest.h"
#include "hotfire/version.h"

namespace hotfire::cmdline {
namespace {

// Abseil's flags that every program takes and that are not the program's own.
bool IsAbseilPassThrough(std::string_view name) {
  return name == "fromenv" || name == "tryfromenv" || name == "undefok" || name == "only_check_args";
}
bool IsHelp(std::string_view name) {
  return name == "h" || name == "help" || name == "helpfull" || name == "helpshort";
}

constexpr int kMaxFlagfileDepth = 8;

// Debian's Abseil has its own absl::string_view, not std::string_view.
absl::string_view Absl(std::string_view s) { return absl::string_view(s.data(), s.size()); }

class Checker {
 public:
  explicit Checker(const Program& program) : program_(program) {}

  // `where`: "" for the command line, "FILE:LINE: " for a flag file's line (set per argument).
  absl::StatusOr<Request> CheckList(const std::vector<std::string>& args, const std::vector<std::string>& where,
                                    int depth) {
    // --undefok=a,b lets unknown flags a and b through wherever it stands, as in Abseil.
    for (const std::string& arg : args) {
      for (absl::string_view prefix : {"--undefok=", "-undefok="}) {
        if (!absl::StartsWith(arg, prefix)) continue;
        for (absl::string_view name : absl::StrSplit(absl::string_view(arg).substr(prefix.size()), ',', absl::SkipEmpty())) {
          undefok_.emplace_back(name);
        }
      }
    }
    for (size_t i = 0; i < args.size(); ++i) {
      const std::string& arg = args[i];
      if (arg == "--") {
        if (i + 1 < args.size()) return Error(where[i], absl::StrCat("unexpected argument '", args[i + 1], "'"));
        break;
      }
      if (arg.size() < 2 || arg[0] != '-') {
        return Error(where[i], absl::StrCat("unexpected argument '", arg, "' (flags are --name=value)"));
      }
      std::string_view body = arg;
      body.remove_prefix(arg[1] == '-' ? 2 : 1);
      const size_t eq = body.find('=');
      const std::string name(body.substr(0, eq));
      const bool has_value = eq != std::string_view::npos;
      const std::string value = has_value ? std::string(body.substr(eq + 1)) : "";
      if (IsHelp(name)) return Request::kHelp;
      if (name == "version") return Request::kVersion;
      if (IsAbseilPassThrough(name)) continue;
      if (name == "flagfile") {
        std::string files = value;
        if (!has_value) {
          if (i + 1 >= args.size()) return Error(where[i], "--flagfile needs a file (--flagfile=FILE)");
          files = args[++i];
        }
        for (absl::string_view file : absl::StrSplit(files, ',', absl::SkipEmpty())) {
          absl::StatusOr<Request> r = CheckFile(std::string(file), where[i], depth + 1);
          if (!r.ok() || *r != Request::kRun) return r;
        }
        continue;
      }
      absl::CommandLineFlag* flag = absl::FindCommandLineFlag(name);
      std::string bool_value = "true";
      if ((flag == nullptr || flag->IsRetired()) && absl::StartsWith(name, "no") && !has_value) {
        absl::CommandLineFlag* negated = absl::FindCommandLineFlag(name.substr(2));
        if (negated != nullptr && negated->IsOfType<bool>()) {
          flag = negated;
          bool_value = "false";
        }
      }
      if (flag == nullptr || flag->IsRetired()) {
        if (std::find(undefok_.begin(), undefok_.end(), name) != undefok_.end() ||
            (absl::StartsWith(name, "no") && std::find(undefok_.begin(), undefok_.end(), name.substr(2)) != undefok_.end())) {
          continue;
        }
        std::string message = absl::StrCat("unknown flag --", name);
        const std::vector<std::string> near = ClosestMatches(name, ProgramFlagNames(program_));
        if (!near.empty()) {
          absl::StrAppend(&message, " (did you mean ", absl::StrJoin(near, " or ", [](std::string* out, const std::string& n) {
                            absl::StrAppend(out, "--", n);
                          }), "?)");
        }
        return Error(where[i], message);
      }
      std::string v = value;
      if (!has_value) {
        if (flag->IsOfType<bool>()) {
          v = bool_value;
        } else if (i + 1 < args.size()) {
          v = args[++i];
        } else {
          return Error(where[i], absl::StrCat("--", name, " needs a value (--", name, "=VALUE)"));
        }
      }
      std::string error;
      if (!flag->ParseFrom(v, &error)) return Error(where[i], absl::StrCat("--", name, "=", v, ": ", error));
    }
    return Request::kRun;
  }

 private:
  absl::StatusOr<Request> CheckFile(const std::string& path, const std::string& from, int depth) {
    if (depth > kMaxFlagfileDepth) return Error(from, absl::StrCat("--flagfile=", path, ": flag files nested too deep"));
    std::ifstream in(path);
    if (!in) return Error(from, absl::StrCat("--flagfile=", path, ": cannot read the file"));
    std::vector<std::string> args, where;
    int line_number = 0;
    for (std::string line; std::getline(in, line);) {
      ++line_number;
      const absl::string_view stripped = absl::StripAsciiWhitespace(line);
      if (stripped.empty() || stripped[0] == '#') continue;
      args.emplace_back(stripped);
      where.push_back(absl::StrCat(path, ":", line_number, ": "));
    }
    return CheckList(args, where, depth);
  }

  absl::Status Error(const std::string& where, std::string_view what) const {
    return absl::InvalidArgumentError(absl::StrCat(where, Absl(what)));
  }

  const Program& program_;
  std::vector<std::string> undefok_;
};

std::vector<absl::CommandLineFlag*> OwnFlags(const Program& program) {
  std::vector<absl::CommandLineFlag*> own;
  // Filename() is the defining file's __FILE__ after the usage config's normalize_filename
  // (ParseDaemonCommandLine's keeps the base name; Abseil's default, a suffix): a suffix of it.
  for (const auto& [name, flag] : absl::GetAllFlags()) {
    const std::string file = flag->Filename();
    if (!flag->IsRetired() && !file.empty() && absl::EndsWith(Absl(program.flags_file), file)) own.push_back(flag);
  }
  std::sort(own.begin(), own.end(), [](auto* a, auto* b) { return a->Name() < b->Name(); });
  return own;
}

std::string ValueName(const absl::CommandLineFlag& flag) {
  if (flag.IsOfType<int32_t>() || flag.IsOfType<int64_t>()) return "=N";
  if (flag.IsOfType<double>()) return "=X";
  if (flag.IsOfType<bool>()) return "";
  return "=VALUE";
}

}  // namespace

absl::StatusOr<Request> CheckCommandLine(const std::vector<std::string>& args, const Program& program) {
  Checker checker(program);
  return checker.CheckList(args, std::vector<std::string>(args.size()), 0);
}

std::vector<std::string> ProgramFlagNames(const Program& program) {
  std::vector<std::string> names;
  for (const absl::CommandLineFlag* flag : OwnFlags(program)) names.emplace_back(flag->Name());
  for (const char* name : {"flagfile", "help", "version"}) names.emplace_back(name);
  return names;
}

std::string HelpText(const Program& program) {
  std::string text = absl::StrCat("Usage: ", Absl(program.usage), "\n\nFlags:\n");
  for (const absl::CommandLineFlag* flag : OwnFlags(program)) {
    const std::string default_value = flag->DefaultValue();
    absl::StrAppend(&text, "  --", flag->Name(), ValueName(*flag), "  (default: ",
                    default_value.empty() ? "\"\"" : default_value, ")\n      ", flag->Help(), "\n");
  }
  absl::StrAppend(&text,
                  "\nEvery Hotfire program also takes:\n"
                  "  --flagfile=FILE  more flags from FILE, one --name=value a line ('#' starts a comment)\n"
                  "  -h, --help       this text\n"
                  "  --version        the version and build\n"
                  "Exit status 2: a malformed command line.\n");
  return text;
}

void ParseDaemonCommandLine(int argc, char** argv, const Program& program) {
  // Abseil's own usage paths (--helpon, --helpmatch) then name files without the build's paths.
  absl::FlagsUsageConfig config;
  config.version_string = [name = std::string(program.name)] { return hotfire::VersionLine(name) + "\n"; };
  config.normalize_filename = [](absl::string_view path) {
    return std::filesystem::path(std::string(path)).filename().string();
  };
  absl::SetFlagsUsageConfig(config);
  absl::SetProgramUsageMessage(Absl(program.usage));

  const std::vector<std::string> args(argv + std::min(argc, 1), argv + argc);
  const absl::StatusOr<Request> request = CheckCommandLine(args, program);
  if (!request.ok()) {
    std::fprintf(stderr, "%.*s: %.*s\n%.*s --help lists the flags.\n", static_cast<int>(program.name.size()),
                 program.name.data(), static_cast<int>(request.status().message().size()),
                 request.status().message().data(), static_cast<int>(program.name.size()), program.name.data());
    std::exit(kUsageExit);
  }
  if (*request == Request::kHelp) {
    std::fputs(HelpText(program).c_str(), stdout);
    std::exit(0);
  }
  if (*request == Request::kVersion) {
    std::printf("%s\n", hotfire::VersionLine(program.name).c_str());
    std::exit(0);
  }
  absl::ParseCommandLine(argc, argv);
}

}  // namespace hotfire::cmdline
