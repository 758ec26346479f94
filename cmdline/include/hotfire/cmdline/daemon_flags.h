// The command line of Hotfire's single-purpose programs (hotfired, hotfire-health-probe,
// hotfire-dashboard), which define their flags with Abseil (ABSL_FLAG) in their main file.
//
// ParseDaemonCommandLine gives them the conventions people expect, around absl::ParseCommandLine
// (which still does the parsing, so --flagfile=FILE, --fromenv and --undefok work as Abseil
// documents them):
//   -h, --help      the program's usage and its own flags with their help and defaults, exit 0
//   --version       hotfire::VersionLine(program), exit 0
//   a bad command line: one line on stderr naming the flag (and the flag file and line it came
//                   from), with "did you mean --xyz?" for a near miss, exit 2 (kUsageExit)
// Abseil's own parser would exit 1, list the flags of every linked library with build-machine
// paths, and find no flags at all when the main file's name is not the program's.
//
// Not thread-safe: call once, first thing in main, before other threads start.
#ifndef HOTFIRE_CMDLINE_DAEMON_FLAGS_H_
#define HOTFIRE_CMDLINE_DAEMON_FLAGS_H_

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace hotfire::cmdline {

inline constexpr int kUsageExit = 2;  // a malformed command line (BSD sysexits' EX_USAGE is 64; 2 is the shell's)

struct Program {
  std::string_view name;        // "hotfired": in messages and the --version line
  std::string_view usage;       // the synopsis and what the program does, printed first by --help
  std::string_view flags_file;  // __FILE__ of the file holding the program's ABSL_FLAGs: --help lists those
};

enum class Request { kRun, kHelp, kVersion };

// Checks `args` (argv without argv[0]) against the registered flags without exiting: every
// flag known (a bool also as --noNAME), every value parsable, the files of --flagfile readable
// and their lines checked the same way, no positional argument. The first -h/--help or
// --version wins over any error after it. Values are parsed into the flags (as
// absl::ParseCommandLine does again). Errors are INVALID_ARGUMENT: "unknown flag --drain_timeout
// (did you mean --drain_timeout_s?)", "flags.txt:3: --max_sessions=x: Illegal value ...".
absl::StatusOr<Request> CheckCommandLine(const std::vector<std::string>& args, const Program& program);

// The --help text: usage, then the program's flags (those defined in program.flags_file) sorted
// by name, each with its default and help, then the flags every program takes.
std::string HelpText(const Program& program);

// The flags --help lists and suggestions are taken from: the program's own and flagfile, help,
// version.
std::vector<std::string> ProgramFlagNames(const Program& program);

// CheckCommandLine, then absl::ParseCommandLine; prints and exits as above for help, version
// and errors. Returns only when the program is to run.
void ParseDaemonCommandLine(int argc, char** argv, const Program& program);

}  // namespace hotfire::cmdline

#endif  // HOTFIRE_CMDLINE_DAEMON_FLAGS_H_
