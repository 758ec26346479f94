// What the end-to-end tests read back from a program they ran: its exit code and its output, and
// a file's whole contents; and running one through the shell. One place for what every test that runs the real `hotfire` needs.
#ifndef HOTFIRE_TESTS_SUPPORT_COMMAND_RESULT_H_
#define HOTFIRE_TESTS_SUPPORT_COMMAND_RESULT_H_

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace hotfire::testing {

struct CommandResult {
  int exit_code;  // -1 when the program did not exit normally
  std::string out;
  std::string err;
};

// The file's bytes; "" when it cannot be read (the caller's expectations then fail and say so).
inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs `command_line` through the shell with its standard output and error redirected into
// `out` and `err`, and reads them back.
inline CommandResult RunShell(const std::string& command_line, const std::filesystem::path& out,
                              const std::filesystem::path& err) {
  const std::string command = command_line + " >" + out.string() + " 2>" + err.string();
  const int status = std::system(command.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ReadFile(out), ReadFile(err)};
}

}  // namespace hotfire::testing

#endif  // HOTFIRE_TESTS_SUPPORT_COMMAND_RESULT_H_
