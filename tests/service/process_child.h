// A child process for the process tests: hotfired, its health probe, openssl. Started with
// posix_spawn (safe in a process that already runs gRPC's threads), with stdout and stderr sent
// to files, a clean signal mask and default signal dispositions; waited for with a timeout;
// killed (SIGKILL) and reaped by the destructor if it is still running, so that a failing test
// leaves no process behind. Not thread-safe: one owner.
#ifndef HOTFIRE_TESTS_SERVICE_PROCESS_CHILD_H_
#define HOTFIRE_TESTS_SERVICE_PROCESS_CHILD_H_

#include <signal.h>
#include <spawn.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"

extern char** environ;

namespace hotfire::service::testing {

class ChildProcess {
 public:
  // Starts argv[0] (a path) with `argv`; its stdout and stderr go to the files named ("": to
  // /dev/null), which are truncated first.
  static absl::StatusOr<std::unique_ptr<ChildProcess>> Start(const std::vector<std::string>& argv,
                                                             const std::string& stdout_path,
                                                             const std::string& stderr_path) {
    if (argv.empty()) return absl::InvalidArgumentError("argv: empty");
    posix_spawn_file_actions_t files;
    posix_spawn_file_actions_init(&files);
    const std::string out = stdout_path.empty() ? "/dev/null" : stdout_path;
    const std::string err = stderr_path.empty() ? "/dev/null" : stderr_path;
    posix_spawn_file_actions_addopen(&files, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&files, STDERR_FILENO, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawnattr_t attributes;
    posix_spawnattr_init(&attributes);
    sigset_t none, defaults;
    sigemptyset(&none);
    sigemptyset(&defaults);
    for (int sig : {SIGHUP, SIGINT, SIGTERM, SIGPIPE}) sigaddset(&defaults, sig);
    posix_spawnattr_setsigmask(&attributes, &none);
    posix_spawnattr_setsigdefault(&attributes, &defaults);
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_t pid = 0;
    const int error = posix_spawn(&pid, argv[0].c_str(), &files, &attributes, args.data(), environ);
    posix_spawn_file_actions_destroy(&files);
    posix_spawnattr_destroy(&attributes);
    if (error != 0) {
      return absl::InternalError(absl::StrCat("posix_spawn ", argv[0], ": ", std::strerror(error)));
    }
    return std::unique_ptr<ChildProcess>(new ChildProcess(pid, absl::StrJoin(argv, " ")));
  }

  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  ~ChildProcess() {
    if (!status_.has_value()) {
      ::kill(pid_, SIGKILL);
      int raw = 0;
      while (::waitpid(pid_, &raw, 0) < 0 && errno == EINTR) {
      }
    }
  }

  pid_t pid() const { return pid_; }
  const std::string& command() const { return command_; }
  bool Signal(int sig) { return !status_.has_value() && ::kill(pid_, sig) == 0; }

  // The exit code once the process has ended (128 + the signal if a signal ended it), or
  // nullopt if it is still running after `timeout`.
  std::optional<int> Wait(absl::Duration timeout) {
    const absl::Time deadline = absl::Now() + timeout;
    while (!status_.has_value()) {
      int raw = 0;
      const pid_t done = ::waitpid(pid_, &raw, WNOHANG);
      if (done == pid_) {
        status_ = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
        break;
      }
      if (done < 0 && errno != EINTR) {
        status_ = -1;
        break;
      }
      if (absl::Now() >= deadline) break;
      absl::SleepFor(absl::Milliseconds(10));
    }
    return status_;
  }
  bool running() { return !Wait(absl::ZeroDuration()).has_value(); }

 private:
  ChildProcess(pid_t pid, std::string command) : pid_(pid), command_(std::move(command)) {}

  const pid_t pid_;
  const std::string command_;
  std::optional<int> status_;
};

// Runs a program to its end: its exit code (-1 if it could not start or was killed after
// `timeout`) and what it wrote on stdout, read back from `stdout_path`.
struct ProcessResult {
  int exit_code = -1;
  std::string out;
};

inline std::string ReadWholeFile(const std::string& path) {
  std::string text;
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return text;
  char buffer[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    text.append(buffer, static_cast<size_t>(n));
  }
  ::close(fd);
  return text;
}

inline ProcessResult RunProcess(const std::vector<std::string>& argv, const std::string& stdout_path,
                                const std::string& stderr_path, absl::Duration timeout = absl::Seconds(60)) {
  ProcessResult result;
  absl::StatusOr<std::unique_ptr<ChildProcess>> child = ChildProcess::Start(argv, stdout_path, stderr_path);
  if (!child.ok()) return result;
  const std::optional<int> code = (*child)->Wait(timeout);
  result.exit_code = code.value_or(-1);  // still running: the destructor kills it
  result.out = ReadWholeFile(stdout_path);
  return result;
}

}  // namespace hotfire::service::testing

#endif  // HOTFIRE_TESTS_SERVICE_PROCESS_CHILD_H_
