// hotfire: the offline tool and the bench-side client of hotfired. `hotfire <command> [flags]`;
// `hotfire help` lists the commands, `hotfire <command> --help` a command's flags. Each command
// parses its own flags (command_line.h); main only picks the command.
#include <cstdio>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "commands.h"
#include "hotfire/version.h"
#include "suggest.h"

namespace {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(const std::vector<std::string>&);
};

constexpr Command kCommands[] = {
    {"simulate", "simulate a run of the water-cooling circuit: CSV recording + labels", hotfire::cli::SimulateCommand},
    {"detect", "run a configuration's detectors over a recording: per-sample outputs + episodes",
     hotfire::cli::DetectCommand},
    {"evaluate", "score alarm episodes against labels (detection, delay, F1, FAR/MAR, NAB)",
     hotfire::cli::EvaluateCommand},
    {"tune", "choose detector settings from fault-free recordings for a false-alarm target: tuned config + report",
     hotfire::cli::TuneCommand},
    {"config", "check FILE...: validate run configurations as detect would load them", hotfire::cli::ConfigCommand},
    {"replay", "stream a recording to hotfired (real time, Nx or flat out); alarms live, summary, detect's files",
     hotfire::cli::ReplayCommand},
    {"stream", "stream CSV samples piped on stdin (e.g. from a DAQ program) live into a session; alarms live, detect's files",
     hotfire::cli::StreamCommand},
    {"sessions", "list|get|close|export the sessions of your tenant on hotfired", hotfire::cli::SessionsCommand},
    {"watch", "follow a live session's flags and alarm events on hotfired", hotfire::cli::WatchCommand},
    {"tenants", "hash-token: the SHA-256 a tenants file stores for a token (read from stdin)",
     hotfire::cli::TenantsCommand},
};

void PrintCommands(FILE* out) {
  std::fprintf(out, "usage: hotfire <command> [flags]   (hotfire <command> --help: the command's flags)\n\n");
  for (const Command& c : kCommands) std::fprintf(out, "  %-10s %s\n", c.name, c.summary);
  std::fprintf(out, "\n  hotfire --version: the version and build\n"
                    "exit codes: 0 done, 1 an error (on stderr), 2 a usage error; replay, stream, sessions and watch add 3 "
                    "(taken over) and 4 (hotfired unreachable): docs/client.md\n");
}

const Command* Find(const std::string& name) {
  for (const Command& c : kCommands) {
    if (name == c.name) return &c;
  }
  return nullptr;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    PrintCommands(stderr);
    return 2;
  }
  const std::string first = argv[1];
  std::vector<std::string> args(argv + 2, argv + argc);
  if (first == "--version") {
    std::printf("%s\n", hotfire::VersionLine("hotfire").c_str());
    return 0;
  }
  if (first == "help" || first == "--help" || first == "-h") {
    // `hotfire help detect` is `hotfire detect --help`.
    if (first == "help" && args.size() == 1 && Find(args[0]) != nullptr) return Find(args[0])->run({"--help"});
    PrintCommands(stdout);
    return 0;
  }
  if (const Command* c = Find(first); c != nullptr) return c->run(args);
  std::vector<std::string> names;
  for (const Command& c : kCommands) names.emplace_back(c.name);
  if (first.size() > 1 && first[0] == '-') {
    std::fprintf(stderr, "hotfire: '%s' before a command: flags go after it (hotfire <command> %s); "
                         "'hotfire help' lists the commands\n", first.c_str(), first.c_str());
    return 2;
  }
  const std::optional<std::string> suggestion = hotfire::cli::Suggest(first, names);
  std::fprintf(stderr, "hotfire: unknown command '%s'%s; 'hotfire help' lists the commands\n", first.c_str(),
               suggestion ? (" (did you mean '" + *suggestion + "'?)").c_str() : "");
  return 2;
}
