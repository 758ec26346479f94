// ServerProcess: a server the load generator starts as a child process on a loopback port and
// always stops again. The child gets PR_SET_PDEATHSIG(SIGKILL), so it dies with the load
// generator even if that is killed outright; the destructor sends SIGTERM, waits, then SIGKILL;
// and KillAllChildren (async-signal-safe) is what the load generator's SIGINT/SIGTERM handler
// calls. Not thread-safe: one owner thread.
#ifndef HOTFIRE_BENCH_LOADGEN_PROCESSES_H_
#define HOTFIRE_BENCH_LOADGEN_PROCESSES_H_

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace hotfire::bench {

// The children alive now, for the signal handler (a fixed table: no allocation in a handler).
inline std::array<std::atomic<pid_t>, 8> g_children{};

inline void KillAllChildren() {
  for (auto& child : g_children) {
    const pid_t pid = child.load();
    if (pid > 0) ::kill(pid, SIGKILL);
  }
}

// User plus system CPU time of a process (0: this one), seconds, from /proc/<pid>/stat.
inline double ProcessCpuSeconds(pid_t pid) {
  std::ifstream in(pid == 0 ? std::string("/proc/self/stat") : absl::StrCat("/proc/", pid, "/stat"));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t paren = text.rfind(')');  // the command name may hold spaces
  if (paren == std::string::npos) return -1;
  std::vector<std::string> fields = absl::StrSplit(text.substr(paren + 2), ' ');
  if (fields.size() < 13) return -1;
  // Fields 14 and 15 of stat (utime, stime), counted from the state field (3).
  const double ticks = static_cast<double>(::sysconf(_SC_CLK_TCK));
  return (std::stod(fields[11]) + std::stod(fields[12])) / ticks;
}

class ServerProcess {
 public:
  // Starts `argv` (argv[0] the executable's path) with stdout and stderr appended to
  // `log_path`, and waits until it has written its port to `port_file` (its --port_file).
  static absl::StatusOr<std::unique_ptr<ServerProcess>> Start(std::string name, std::vector<std::string> argv,
                                                              const std::string& log_path,
                                                              const std::string& port_file,
                                                              absl::Duration timeout = absl::Seconds(20)) {
    if (::access(argv[0].c_str(), X_OK) != 0) {
      return absl::NotFoundError(absl::StrCat(name, ": cannot execute ", argv[0], " (build it, or pass its path)"));
    }
    std::vector<char*> args;
    for (std::string& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    const pid_t parent = ::getpid();
    const pid_t pid = ::fork();
    if (pid < 0) return absl::InternalError(absl::StrCat(name, ": fork failed, errno ", errno));
    if (pid == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != parent) ::_exit(127);  // the parent died before prctl
      const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
        ::close(fd);
      }
      sigset_t none;
      sigemptyset(&none);
      ::sigprocmask(SIG_SETMASK, &none, nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
    auto process = std::unique_ptr<ServerProcess>(new ServerProcess(std::move(name), pid, log_path));
    const absl::Time deadline = absl::Now() + timeout;
    while (absl::Now() < deadline) {
      if (!process->Alive()) {
        return absl::UnavailableError(absl::StrCat(process->name_, " exited during start-up; see ", log_path, ":\n",
                                                   process->LogTail()));
      }
      std::ifstream in(port_file);
      int port = 0;
      if (in >> port && port > 0) {
        process->port_ = port;
        return process;
      }
      absl::SleepFor(absl::Milliseconds(20));
    }
    return absl::DeadlineExceededError(
        absl::StrCat(process->name_, " wrote no port to ", port_file, " within ", absl::FormatDuration(timeout)));
  }

  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;
  ~ServerProcess() { Stop(absl::Seconds(10)); }

  // SIGTERM, then SIGKILL after `grace`. Returns the exit status (-1 if it had to be killed).
  int Stop(absl::Duration grace) {
    if (pid_ <= 0) return exit_status_;
    ::kill(pid_, SIGTERM);
    const absl::Time deadline = absl::Now() + grace;
    while (absl::Now() < deadline) {
      if (Reap(WNOHANG)) return exit_status_;
      absl::SleepFor(absl::Milliseconds(20));
    }
    ::kill(pid_, SIGKILL);
    Reap(0);
    exit_status_ = -1;
    return exit_status_;
  }

  bool Alive() { return pid_ > 0 && !Reap(WNOHANG); }

  // VmRSS of the process, bytes (-1 if unreadable).
  int64_t RssBytes() const {
    std::ifstream in(absl::StrCat("/proc/", pid_, "/status"));
    std::string key;
    while (in >> key) {
      if (key == "VmRSS:") {
        int64_t kb = 0;
        in >> kb;
        return kb * 1024;
      }
      in.ignore(1 << 16, '\n');
    }
    return -1;
  }

  // User plus system CPU time the process has used, seconds (-1 if unreadable).
  double CpuSeconds() const { return ProcessCpuSeconds(pid_); }

  const std::string& name() const { return name_; }
  pid_t pid() const { return pid_; }
  int port() const { return port_; }

  std::string LogTail(size_t bytes = 2000) const {
    std::ifstream in(log_path_);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return text.size() > bytes ? text.substr(text.size() - bytes) : text;
  }

 private:
  ServerProcess(std::string name, pid_t pid, std::string log_path)
      : name_(std::move(name)), pid_(pid), log_path_(std::move(log_path)) {
    for (auto& child : g_children) {
      pid_t empty = 0;
      if (child.compare_exchange_strong(empty, pid)) break;
    }
  }

  // True once the child has exited (and forgets its pid).
  bool Reap(int options) {
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, options);
    if (r == 0) return false;
    exit_status_ = (r == pid_ && WIFEXITED(status)) ? WEXITSTATUS(status) : -1;
    for (auto& child : g_children) {
      pid_t mine = pid_;
      child.compare_exchange_strong(mine, 0);
    }
    pid_ = -1;
    return true;
  }

  std::string name_;
  pid_t pid_;
  std::string log_path_;
  int port_ = 0;
  int exit_status_ = 0;
};

}  // namespace hotfire::bench

#endif  // HOTFIRE_BENCH_LOADGEN_PROCESSES_H_
