// The commands of the `hotfire` command-line tool. Each parses its own flags (command_line.h)
// from `args`, everything after the command's name, and returns the process exit code: 0 on
// success, 1 on a failure it has reported on stderr, 2 on a usage error (the client commands add
// 3 and 4: client_flags.h).
#ifndef HOTFIRE_CLIENTS_CLI_COMMANDS_H_
#define HOTFIRE_CLIENTS_CLI_COMMANDS_H_

#include <string>
#include <vector>

namespace hotfire::cli {

int SimulateCommand(const std::vector<std::string>& args);  // simulate_command.cc
int DetectCommand(const std::vector<std::string>& args);    // detect_command.cc
int EvaluateCommand(const std::vector<std::string>& args);  // evaluate_command.cc
int ReplayCommand(const std::vector<std::string>& args);    // replay_command.cc
int StreamCommand(const std::vector<std::string>& args);    // stream_command.cc
int SessionsCommand(const std::vector<std::string>& args);  // sessions_command.cc
int WatchCommand(const std::vector<std::string>& args);     // watch_command.cc
int TenantsCommand(const std::vector<std::string>& args);   // tenants_command.cc
int TuneCommand(const std::vector<std::string>& args);      // tune_command.cc
int ConfigCommand(const std::vector<std::string>& args);    // config_command.cc

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_COMMANDS_H_
