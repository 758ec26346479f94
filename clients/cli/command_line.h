// The command line of each `hotfire` command: its own flags, parsed by CLI11.
//
// Why CLI11 (Debian's libcli11-dev, header-only) rather than Abseil's flags: Abseil flags are
// process-global, so every command saw every other command's flags (hence the old prefixes
// --eval_*, --sim_*), --help listed them all with the build machine's source paths and exited 1.
// CLI11 gives each command (and each verb of `sessions`, `config`, `tenants`) a parser of its own,
// with -h/--help, --version, `--flag=value` and `--flag value`, typed values and subcommands; the
// "did you mean" and the exit codes are ours (suggest.h, below).
//
// What every command's parser does (NewCommandApp):
//   -h, --help   print that command's flags on stdout, exit 0
//   --version    print hotfire::VersionLine("hotfire") on stdout, exit 0
//   a flag given twice: the last value wins (as it did under Abseil); a flag declared as a list
//   (tune's --recording) keeps every value instead
//   usage errors (unknown flag, bad value, missing flag, unknown verb, stray argument): one line
//   on stderr, "hotfire <command>: <what, naming the flag>[ (did you mean --xyz?)]", exit 2.
//
// Thread-compatible: one parser per command invocation.
#ifndef HOTFIRE_CLIENTS_CLI_COMMAND_LINE_H_
#define HOTFIRE_CLIENTS_CLI_COMMAND_LINE_H_

#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace hotfire::cli {

// A parser named `name` ("hotfire detect"), with `summary` as its description, --help, --version
// and the policies above.
std::unique_ptr<CLI::App> NewCommandApp(const std::string& name, const std::string& summary);

// A verb of `parent` ("list" of "hotfire sessions") with the same policies.
CLI::App* AddVerb(CLI::App& parent, const std::string& name, const std::string& summary);

// Parses `args` (what follows the command's name). nullopt: go on and run the command; else the
// exit code to return at once (0 after --help or --version, 2 after a usage error, printed).
// A parser with verbs must be given one of them.
std::optional<int> ParseCommandLine(CLI::App& app, const std::vector<std::string>& args);

// Whether `flag` ("--recording") was given on the command line of `app`.
bool Given(const CLI::App& app, const std::string& flag);

// Prints "<app's full name>: <message>" on stderr; returns 2 (a usage error).
int UsageError(const CLI::App& app, absl::string_view message);

// 2 after a usage error naming the first of `flags` not given ("--recording is required"), else
// nullopt.
std::optional<int> RequireFlags(const CLI::App& app, std::initializer_list<const char*> flags);

// A CLI11 check that a number is not negative: "--seed: must be >= 0, got -3".
CLI::Validator NonNegative();

// Creates the output folder `dir` (and its parents; an existing one is fine) that flag `flag`
// names: OK, or "cannot create <flag> '<dir>': <why>" for the command to print its way.
absl::Status CreateOutputDirectory(const std::string& dir, absl::string_view flag = "--out_dir");

// The output formats of the commands that print a table or a summary.
enum class OutputFormat { kText, kJson };

// Adds --format (text or json) to `app`.
void AddFormatFlag(CLI::App& app, OutputFormat* format);

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_COMMAND_LINE_H_
