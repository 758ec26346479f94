// hotfire: the offline tool. `hotfire <command> [flags]`; `hotfire help` lists the commands.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "commands.h"

namespace {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(const std::vector<std::string>&);
};

constexpr Command kCommands[] = {
    {"simulate", "simulate a run of the water-cooling circuit: CSV recording + labels",
     hotfire::cli::SimulateCommand},
    {"detect", "run a configuration's detectors over a recording: per-sample outputs + episodes",
     hotfire::cli::DetectCommand},
    {"evaluate", "score alarm episodes against labels (detection, delay, F1, FAR/MAR, NAB)",
     hotfire::cli::EvaluateCommand},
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
