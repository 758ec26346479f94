// hotfire: the offline tool and the bench-side client of hotfired. `hotfire <command> [flags]`;
// `hotfire help` lists the commands.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/match.h"
#include "commands.h"

namespace {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(const std::vector<std::string>&);
  const char* source;  // the file defining the command's own flags, for --help
  bool client;         // talks to hotfired: --help also lists client_flags.cc's flags
};

constexpr Command kCommands[] = {
    {"simulate", "simulate a run of the water-cooling circuit: CSV recording + labels",
     hotfire::cli::SimulateCommand, "simulate_command.cc", false},
    {"detect", "run a configuration's detectors over a recording: per-sample outputs + episodes",
     hotfire::cli::DetectCommand, "detect_command.cc", false},
    {"evaluate", "score alarm episodes against labels (detection, delay, F1, FAR/MAR, NAB)",
     hotfire::cli::EvaluateCommand, "evaluate_command.cc", false},
    {"tune", "choose detector settings from fault-free recordings for a false-alarm target: tuned config + report",
     hotfire::cli::TuneCommand, "tune_command.cc", false},
    {"replay", "stream a recording to hotfired (real time, Nx or flat out); alarms live, summary, detect's files",
     hotfire::cli::ReplayCommand, "replay_command.cc", true},
    {"sessions", "list|get|close|export the sessions of your tenant on hotfired", hotfire::cli::SessionsCommand,
     "sessions_command.cc", true},
    {"watch", "follow a live session's flags and alarm events on hotfired", hotfire::cli::WatchCommand,
     "watch_command.cc", true},
    {"tenants", "hash-token: the SHA-256 a tenants file stores for a token (read from stdin)",
     hotfire::cli::TenantsCommand, "tenants_command.cc", true},
};

void PrintCommands(FILE* out) {
  std::fprintf(out, "usage: hotfire <command> [--flags]   (hotfire <command> --help for flags)\n\n");
  for (const Command& c : kCommands) std::fprintf(out, "  %-10s %s\n", c.name, c.summary);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "help") == 0 || std::strcmp(argv[1], "--help") == 0) {
    PrintCommands(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  for (const Command& c : kCommands) {
    if (std::strcmp(argv[1], c.name) != 0) continue;
    std::string program = std::string("hotfire ") + c.name;
    absl::SetProgramUsageMessage(std::string(c.summary) + "\nusage: " + program + " [--flags]");
    // --help lists the flags defined in the command's own file and the shared ones (Abseil's
    // default matches files named after the program, which a subcommand tool does not have).
    static const char* command_source = c.source;
    static bool command_is_client = c.client;
    absl::FlagsUsageConfig usage;
    usage.contains_help_flags = [](absl::string_view path) {
      return absl::EndsWith(path, command_source) || absl::EndsWith(path, "/cli_flags.cc") ||
             (command_is_client && absl::EndsWith(path, "client_flags.cc"));
    };
    usage.contains_helpshort_flags = usage.contains_help_flags;
    absl::SetFlagsUsageConfig(usage);
    // Parse the flags after the subcommand's name, as if it were the program.
    std::vector<char*> sub_argv{program.data()};
    for (int i = 2; i < argc; ++i) sub_argv.push_back(argv[i]);
    std::vector<char*> rest = absl::ParseCommandLine(static_cast<int>(sub_argv.size()), sub_argv.data());
    return c.run(std::vector<std::string>(rest.begin() + 1, rest.end()));
  }
  std::fprintf(stderr, "hotfire: unknown command '%s'\n\n", argv[1]);
  PrintCommands(stderr);
  return 2;
}
