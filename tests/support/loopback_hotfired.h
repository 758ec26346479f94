// LoopbackHotfired: the real hotfired as a child process on 127.0.0.1, for the C++ tests that
// drive it as a client would (replay, the streamer, the resume scenarios). It listens on a free
// port (or the one given: a second life on the same address), its metrics on a free port too,
// uses the example tenants, and writes its JSON-lines log to <dir>/<name>.log. The constructor
// waits for the port file (up to 60 s: sanitizer builds start slowly); port() is 0 if it did not
// start, and log() says why. The destructor stops it (SIGTERM twice: no drain), Kill() crashes
// it. Not thread-safe. tests/service/process_hotfired.h is the richer launcher of the process
// tests (health probes, TLS, signals).
#ifndef HOTFIRE_TESTS_SUPPORT_LOOPBACK_HOTFIRED_H_
#define HOTFIRE_TESTS_SUPPORT_LOOPBACK_HOTFIRED_H_

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace hotfire::testing {

class LoopbackHotfired {
 public:
  // `dir`: where the port and log files go (must exist); `name`: their names and
  // --instance_name; `port`: 0 for any free one; `extra_args`: more flags (later ones win).
  explicit LoopbackHotfired(std::filesystem::path dir, std::string name = "hotfired", int port = 0,
                            std::vector<std::string> extra_args = {})
      : options_{std::move(dir), std::move(name), port, std::move(extra_args)} {
    const std::filesystem::path port_file = options_.dir / (options_.name + ".port");
    log_ = options_.dir / (options_.name + ".log");
    std::filesystem::remove(port_file);
    std::vector<std::string> args = {
        HOTFIRE_HOTFIRED_PATH,
        "--listen=127.0.0.1:" + std::to_string(options_.port),
        "--metrics_listen=127.0.0.1:0",
        "--port_file=" + port_file.string(),
        "--tenants=" + std::string(HOTFIRE_SOURCE_DIR) + "/deploy/tenants.example.json",
        "--instance_name=" + options_.name,
        "--drain_timeout_s=1",
    };
    args.insert(args.end(), options_.extra_args.begin(), options_.extra_args.end());
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      std::vector<char*> argv;
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    for (int i = 0; i < 600 && port_ == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      std::ifstream in(port_file);
      if (int port = 0; in >> port && port > 0) port_ = port;
      int status;
      if (port_ == 0 && ::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;  // exited: log() says why
        break;
      }
    }
  }
  ~LoopbackHotfired() { Stop(); }
  LoopbackHotfired(const LoopbackHotfired&) = delete;
  LoopbackHotfired& operator=(const LoopbackHotfired&) = delete;

  int port() const { return port_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  std::string log() const {
    std::ifstream in(log_);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
  }

  // Ends it at once, as a crash would (no drain; its sessions are gone).
  void Kill() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    int status;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }

  // SIGTERM twice (the second skips the drain), then SIGKILL if it has not exited in 10 s.
  void Stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    ::kill(pid_, SIGTERM);
    int status;
    for (int i = 0; i < 200; ++i) {
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    Kill();
  }

 private:
  struct Options {
    std::filesystem::path dir;
    std::string name;
    int port;
    std::vector<std::string> extra_args;
  };
  const Options options_;
  pid_t pid_ = -1;
  int port_ = 0;
  std::filesystem::path log_;
};

}  // namespace hotfire::testing

#endif  // HOTFIRE_TESTS_SUPPORT_LOOPBACK_HOTFIRED_H_
