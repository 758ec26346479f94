#include "command_line.h"

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "hotfire/version.h"
#include "suggest.h"

namespace hotfire::cli {
namespace {

void Configure(CLI::App& app) {
  app.set_help_flag("-h,--help", "Print this command's flags and exit");
  app.set_version_flag("--version", std::string(VersionLine("hotfire")), "Print hotfire's version and build and exit");
  app.allow_extras();  // unknown flags are collected and reported by ParseCommandLine, with a suggestion
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)->always_capture_default();
  app.get_formatter()->column_width(34);
}

std::string FullName(const CLI::App& app) {
  const CLI::App* parent = app.get_parent();
  return parent == nullptr ? app.get_name() : absl::StrCat(FullName(*parent), " ", app.get_name());
}

// The verb chain as parsed: the command's app, then its selected verb, if any.
std::vector<CLI::App*> Selected(CLI::App& app) {
  std::vector<CLI::App*> chain{&app};
  while (!chain.back()->get_subcommands().empty()) chain.push_back(chain.back()->get_subcommands().front());
  return chain;
}

bool IsFlagLike(const std::string& arg) {
  return arg.size() > 1 && arg[0] == '-' && !std::isdigit(static_cast<unsigned char>(arg[1])) && arg[1] != '.';
}

// "--foo=3" -> "foo"; "-x" -> "x".
std::string FlagName(const std::string& arg) {
  std::string name = arg.substr(arg.find_first_not_of('-'));
  if (const size_t eq = name.find('='); eq != std::string::npos) name.resize(eq);
  return name;
}

std::vector<std::string> LongNames(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::Option* option : app.get_options()) {
    for (const std::string& n : option->get_lnames()) names.push_back(n);
  }
  return names;
}

std::vector<std::string> VerbNames(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* verb : app.get_subcommands([](const CLI::App*) { return true; })) names.push_back(verb->get_name());
  return names;
}

std::string Describe(const CLI::App& app, const CLI::ParseError& e) {
  const std::string what = e.what();
  const std::string conversion = "Could not convert: ";
  if (what.rfind(conversion, 0) == 0) {  // "Could not convert: --speed = abc"
    const std::string rest = what.substr(conversion.size());
    const size_t eq = rest.find(" = ");
    if (eq != std::string::npos) {
      const std::string flag = rest.substr(0, eq);
      std::string type = "a value of this flag";
      if (const CLI::Option* option = app.get_option_no_throw(flag); option != nullptr) {
        type = option->get_type_name();
        if (type == "FLOAT") type = "a number";
        if (type == "INT" || type == "UINT") type = "an integer";
        if (type.empty()) type = "true or false";
      }
      return absl::StrCat(flag, ": cannot read '", rest.substr(eq + 3), "' as ", type);
    }
  }
  return what;
}

}  // namespace

std::unique_ptr<CLI::App> NewCommandApp(const std::string& name, const std::string& summary) {
  auto app = std::make_unique<CLI::App>(summary, name);
  Configure(*app);
  return app;
}

CLI::App* AddVerb(CLI::App& parent, const std::string& name, const std::string& summary) {
  CLI::App* verb = parent.add_subcommand(name, summary);
  Configure(*verb);
  return verb;
}

int UsageError(const CLI::App& app, absl::string_view message) {
  std::fprintf(stderr, "%s: %.*s\n", FullName(app).c_str(), static_cast<int>(message.size()), message.data());
  return 2;
}

bool Given(const CLI::App& app, const std::string& flag) { return app.count(flag) > 0; }

std::optional<int> RequireFlags(const CLI::App& app, std::initializer_list<const char*> flags) {
  for (const char* flag : flags) {
    if (!Given(app, flag)) return UsageError(app, absl::StrCat(flag, " is required"));
  }
  return std::nullopt;
}

CLI::Validator NonNegative() {
  return CLI::Validator(
      [](std::string& value) { return value.rfind('-', 0) == 0 ? absl::StrCat("must be >= 0, got ", value) : std::string(); },
      "", "NonNegative");
}

void AddFormatFlag(CLI::App& app, OutputFormat* format) {
  app.add_option_function<std::string>(
         "--format", [format](const std::string& v) { *format = v == "json" ? OutputFormat::kJson : OutputFormat::kText; },
         "text (a table for people) or json (one JSON document on stdout)")
      ->check(CLI::IsMember({"text", "json"}))
      ->default_str("text");
}

std::optional<int> ParseCommandLine(CLI::App& app, const std::vector<std::string>& args) {
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes them last first
  try {
    app.parse(reversed);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const CLI::CallForVersion& e) {
    std::printf("%s\n", e.what());
    return 0;
  } catch (const CLI::ParseError& e) {
    CLI::App& where = *Selected(app).back();
    return UsageError(where, Describe(where, e));
  }
  const std::vector<CLI::App*> chain = Selected(app);
  CLI::App& deepest = *chain.back();
  // Unknown flags first, wherever they were left: they are the likeliest mistake.
  for (CLI::App* level : chain) {
    for (const std::string& arg : level->remaining()) {
      if (!IsFlagLike(arg)) continue;
      const std::string name = FlagName(arg);
      const std::string shown = absl::StrCat(arg[1] == '-' ? "--" : "-", name);
      if (level != &deepest && deepest.get_option_no_throw("--" + name) != nullptr) {
        return UsageError(deepest, absl::StrCat(shown, " goes after '", deepest.get_name(), "'"));
      }
      std::string message = absl::StrCat("unknown flag ", shown);
      if (std::optional<std::string> s = Suggest(name, LongNames(deepest)); s.has_value()) {
        absl::StrAppend(&message, " (did you mean --", *s, "?)");
      }
      absl::StrAppend(&message, "; '", FullName(deepest), " --help' lists the flags");
      return UsageError(deepest, message);
    }
  }
  const std::vector<std::string> verbs = VerbNames(deepest);
  const std::vector<std::string> stray = deepest.remaining();
  if (!verbs.empty()) {
    if (stray.empty()) return UsageError(deepest, absl::StrCat("a verb is required: ", absl::StrJoin(verbs, ", ")));
    std::string message = absl::StrCat("unknown verb '", stray.front(), "'");
    if (std::optional<std::string> s = Suggest(stray.front(), verbs); s.has_value()) {
      absl::StrAppend(&message, " (did you mean '", *s, "'?)");
    }
    absl::StrAppend(&message, "; verbs: ", absl::StrJoin(verbs, ", "));
    return UsageError(deepest, message);
  }
  for (CLI::App* level : chain) {
    if (!level->remaining().empty()) {
      return UsageError(deepest, absl::StrCat("unexpected argument '", level->remaining().front(), "'"));
    }
  }
  return std::nullopt;
}

absl::Status CreateOutputDirectory(const std::string& dir, absl::string_view flag) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (!error) return absl::OkStatus();
  return absl::FailedPreconditionError(absl::StrCat("cannot create ", flag, " '", dir, "': ", error.message()));
}

}  // namespace hotfire::cli
